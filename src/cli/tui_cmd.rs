//! `avc-tui --profile NAME` (no `--headless`): the terminal UI on the
//! profile's simulated bench (or, with `--backend rpi`, the Raspberry Pi
//! bench), paced by the wall clock at the profile's sample rate, disarmed at
//! the start.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

use avc_tui::bench::chain::SignalChain;
use avc_tui::bench::sim::SimBench;
use avc_tui::bench::Bench;
use avc_tui::control::{
    spin_margin, ControlLoop, Controller, CpuRequest, Observer, PinRefused, SpawnOptions, WallClock,
};
use avc_tui::model::build::build_model;
use avc_tui::model::ModalModel;
use avc_tui::profile::{load_profile, resolve_profile_path, ControlLaw, Excitation, Profile};
use avc_tui::tui::actuator_log::LoggedBench;
use avc_tui::tui::measure::{build_procedure_live, MeasureSetup};
use avc_tui::tui::run::{run as run_tui, Factories, MotionFactory};
use avc_tui::tui::{App, Config, Predictor, Theme};

use super::signals::{Interrupted, Signal};
use super::{Backend, RunArgs, UsageError};

/// Frames sent to the UI per second (the loop's rate divided down to about this).
const UI_FRAME_RATE_HZ: f64 = 500.0;
/// The wall clock's spin margin on the simulated bench when `--spin-us` is
/// not given, µs (at most half a period): twice the p99 wake-up latency of a
/// sleeping thread measured on a quiet virtual machine (about 150 µs). It
/// pays where the loop has a core; on a machine whose cores are all busy it
/// makes the jitter worse (benches/README.md, "Spin margin").
const DEFAULT_SPIN_US: u64 = 300;
/// Sine level when the profile has no sine experiment, m.
const FALLBACK_AMPLITUDE_M: f64 = 5.0e-5;

pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    let Some(name) = &args.profile else {
        return Err(UsageError(
            "the terminal UI needs --profile NAME (see profiles/); `avc-tui --help` lists the other modes"
                .into(),
        )
        .into());
    };
    let profile = load_profile(name)?;
    let path = resolve_profile_path(name)?;
    // Checked before the hardware is touched or the terminal looked at.
    let allowed = avc_tui::control::thread::allowed_cpus();
    let spin = spin_for(args, profile.controller.sample_rate_hz, allowed.len())?;
    let loop_cpu = loop_cpu_for(args, &allowed, rt_cpu(&profile))?;
    let outputs = check_outputs(args, &profile, &path)?;
    // The hardware is opened first, so that off a Pi (or with SPI or the PWM
    // overlay not enabled) the message names the device whatever the terminal.
    let hardware = match args.backend {
        Backend::Rpi => {
            // Before anything is opened: above the low limit only a passed
            // commissioning of this very profile lets the hardware be armed.
            avc_tui::commission::gate(&profile, &path, args.commissioning.as_deref(), name)
                .map_err(|e| UsageError(e.0))?;
            Some(super::rpi_cmd::open(&profile, args.allow_no_rt)?)
        }
        Backend::Sim => None,
    };
    if !std::io::stdout().is_terminal() {
        return Err(UsageError(
            "standard output is not a terminal: the interactive UI needs one; use --headless for runs without a terminal"
                .into(),
        )
        .into());
    }
    if !(args.fps.is_finite() && (1.0..=60.0).contains(&args.fps)) {
        return Err(
            UsageError(format!("--fps {}: give a number of redraws per second in 1..=60", args.fps)).into()
        );
    }
    if !(args.dead_man_s.is_finite() && (0.1..=60.0).contains(&args.dead_man_s)) {
        return Err(UsageError(format!("--dead-man-s {}: give seconds in 0.1..=60", args.dead_man_s)).into());
    }
    let files = files_and_prediction(args, &profile, outputs)?;
    let model = build_model(&profile)?;
    // The predictions before a gain is applied come from the profile's chain,
    // the one the twin simulates and the hardware's conversions share.
    let chain = SignalChain::for_profile(&profile.chain, &profile.controller)?;
    let mut predictor = Predictor::new(
        &model,
        profile.controller.sample_rate_hz,
        &chain,
        profile.controller.actuator_limit_v,
    )?;
    let observer = offered_observer(args, &profile, &model, &path, name);
    if let Ok(o) = &observer {
        predictor = predictor.with_observer(&model, o)?;
    }
    predictor.set_observer_law(profile.controller.law == ControlLaw::Observer);
    let settings = LoopSettings { spin, cpu: loop_cpu, profile_path: path, observer };
    if let Some(bench) = hardware {
        return with_log(bench, false, &profile, &model, predictor, args, settings, files);
    }
    let bench = SimBench::with_chain(&model, chain, profile.controller.sample_rate_hz)?;
    with_log(bench, true, &profile, &model, predictor, args, settings, files)
}

/// How the control loop runs, checked before anything starts.
struct LoopSettings {
    /// The wall clock's spin margin.
    spin: Duration,
    /// Where the control thread is to run.
    cpu: CpuRequest,
    /// The profile's file (its directory resolves the profile's paths).
    profile_path: PathBuf,
    /// The observer law the UI's `g` switches to, or why it is not offered.
    observer: Result<Observer, String>,
}

/// The observer law for the UI's `g` key: built on the profile's model, and
/// on the hardware bench only if the commissioning gate would let that law
/// arm (the same gate the profile's own law passed before anything was
/// opened; the observer needs a passed record at any limit).
fn offered_observer(
    args: &RunArgs,
    profile: &Profile,
    model: &ModalModel,
    path: &Path,
    name: &str,
) -> Result<Observer, String> {
    if args.backend == Backend::Rpi && profile.controller.law != ControlLaw::Observer {
        let mut with = profile.clone();
        with.controller.law = ControlLaw::Observer;
        avc_tui::commission::gate(&with, path, args.commissioning.as_deref(), name).map_err(|e| e.0)?;
    }
    Controller::observer_for_profile(model, profile).map_err(|e| e.to_string())
}

/// The wall clock's spin margin: `--spin-us` checked against the period, or
/// the default (zero when the process may use only `cpus` < 2); always zero
/// on the Raspberry Pi bench.
fn spin_for(args: &RunArgs, rate_hz: f64, cpus: usize) -> anyhow::Result<Duration> {
    match (args.backend, args.spin_us) {
        (Backend::Rpi, None | Some(0)) => Ok(Duration::ZERO),
        (Backend::Rpi, Some(n)) => Err(UsageError(format!(
            "--spin-us {n}: not with --backend rpi: the Pi's control thread runs SCHED_FIFO, which the kernel \
             throttles when it spins, so its clock always sleeps to the deadline (give 0 or leave it out)"
        ))
        .into()),
        (Backend::Sim, Some(n)) => {
            spin_margin(n, rate_hz).map_err(|e| UsageError(format!("--spin-us {n}: {e}")).into())
        }
        // One CPU: a spinning loop would take it from the UI and from itself.
        (Backend::Sim, None) if cpus < 2 => Ok(Duration::ZERO),
        (Backend::Sim, None) => {
            let half_period_us = (0.5e6 / rate_hz) as u64;
            Ok(spin_margin(DEFAULT_SPIN_US.min(half_period_us), rate_hz)?)
        }
    }
}

/// The CPU the control thread runs on alone: `--loop-cpu N` (one this
/// process may use), `off`, or by default on the simulated bench the last
/// allowed CPU when there are two or more (the UI's threads then keep off
/// it: with the spin margin, the loop's p99 jitter at 1.5 kHz with the UI
/// drawing fell from 389 µs to 10.6 µs on a quiet 2-CPU virtual machine,
/// benches/README.md). With `--backend rpi` the profile's
/// `[chain.hardware] rt_cpu` pins the loop; a CPU number is refused there
/// (`off` is accepted, and changes nothing).
///
/// When the kernel refuses the pin: a CPU someone chose (`--loop-cpu N`,
/// `rt_cpu`) is part of the set-up asked for (an isolated core for the
/// hardware's loop, a measurement of the pinned loop), and a loop silently
/// elsewhere would not be it, so the run does not start
/// ([`CpuRequest::Require`], exit 2, before any tick). The simulated bench's
/// default pin only trims jitter: refused, it warns and the loop runs
/// unpinned ([`CpuRequest::Prefer`]).
fn loop_cpu_for(args: &RunArgs, allowed: &[usize], rt_cpu: Option<usize>) -> anyhow::Result<CpuRequest> {
    let list = allowed.iter().map(ToString::to_string).collect::<Vec<_>>().join(", ");
    match (args.backend, args.loop_cpu.as_deref()) {
        // Not checked against `allowed`: a core kept free with `isolcpus` is
        // not in the process's default set, and pinning to it is allowed.
        (Backend::Rpi, None | Some("off")) => Ok(rt_cpu.map_or(CpuRequest::Any, CpuRequest::Require)),
        (Backend::Sim, Some("off")) => Ok(CpuRequest::Any),
        (Backend::Rpi, Some(n)) => Err(UsageError(format!(
            "--loop-cpu {n}: not with --backend rpi: pin the Pi's control thread with `rt_cpu` in \
             [chain.hardware] (with the real-time setup), or give --loop-cpu off"
        ))
        .into()),
        (Backend::Sim, Some(n)) => match n.parse::<usize>() {
            Ok(c) if allowed.contains(&c) => Ok(CpuRequest::Require(c)),
            _ => Err(UsageError(format!(
                "--loop-cpu {n}: give one of the CPUs this process may run on ({list}) or off"
            ))
            .into()),
        },
        (Backend::Sim, None) => Ok(match allowed {
            [_, .., last] => CpuRequest::Prefer(*last),
            _ => CpuRequest::Any,
        }),
    }
}

/// `[chain.hardware] rt_cpu` of a Pi chain.
fn rt_cpu(profile: &Profile) -> Option<usize> {
    match &profile.chain {
        avc_tui::profile::Chain::Rpi(r) => r.hardware.rt_cpu.map(usize::from),
        _ => None,
    }
}

/// The error of a required CPU the kernel refused at the start, naming the
/// setting that asked for it (exit 2; the loop never ticked).
fn pin_refused(args: &RunArgs, profile_path: &Path, refused: &PinRefused, allowed: &[usize]) -> UsageError {
    let list = allowed.iter().map(ToString::to_string).collect::<Vec<_>>().join(", ");
    let cpu = refused.cpu;
    match args.backend {
        Backend::Rpi => UsageError(format!(
            "{}: [chain.hardware] rt_cpu = {cpu}: the control thread was not started: {refused}; \
             give a CPU this machine has (a Pi 3 B+ has 0..=3), or leave rt_cpu out to run the loop unpinned",
            avc_tui::profile::builtin::label(profile_path)
        )),
        Backend::Sim => UsageError(format!(
            "--loop-cpu {cpu}: the control thread was not started: {refused}; give another of the CPUs \
             this process may run on ({list}) or off"
        )),
    }
}

/// Where the TUI's files go, and the headless prediction of settling vs Kp.
struct Files {
    record_dir: PathBuf,
    outputs: Outputs,
    prediction: Option<avc_tui::tui::headless_result::HeadlessSettling>,
    /// Why the default directory gave none.
    note: Option<String>,
}

/// The TUI's outputs, checked before anything starts (the output layer,
/// `avc_tui::report`): made only once every other check has passed, and
/// removed again if the control thread then does not start.
struct Outputs {
    /// `--record-dir`, or the state directory (made with mode 0700).
    record_dir: avc_tui::report::FilesDir,
    default_dir: bool,
    actuator_log: Option<avc_tui::report::NewFile>,
}

/// A refusal of the output layer as bad input (exit 2), any other failure as is.
fn output_error(e: avc_tui::report::ReportError) -> anyhow::Error {
    if e.is_unusable_output() {
        UsageError(e.to_string()).into()
    } else {
        e.into()
    }
}

/// `--record-dir` (or the state directory) and `--actuator-log` checked before
/// the hardware is touched or the terminal looked at: lengths, a directory
/// (or a path under one) the program can create files in, an actuator log
/// that is new (never over anything), is no input of the run (the profile,
/// its recordings) and is not the record directory itself. Nothing is made yet.
fn check_outputs(args: &RunArgs, profile: &Profile, profile_path: &Path) -> anyhow::Result<Outputs> {
    use avc_tui::report::{check_not_input, FilesDir, NewFile};
    let (dir, default_dir) = match &args.record_dir {
        Some(dir) => (dir.clone(), false),
        None => (
            default_record_dir(std::env::var_os("XDG_STATE_HOME"), std::env::var_os("HOME")).ok_or_else(
                || {
                    UsageError(
                    "neither XDG_STATE_HOME nor HOME is set (as an absolute path): give --record-dir DIR \
                     for the run log and the recordings"
                        .into(),
                )
                },
            )?,
            true,
        ),
    };
    let flag = if default_dir { "the state directory (give --record-dir DIR)" } else { "--record-dir" };
    let record_dir = FilesDir::check(flag, &dir).map_err(output_error)?;
    let actuator_log = match &args.actuator_log {
        Some(path) => {
            let base_dir = profile_path.parent().unwrap_or(Path::new("."));
            let recordings: Vec<PathBuf> = profile
                .experiments
                .iter()
                .filter_map(|e| match &e.excitation {
                    Excitation::Csv { path } | Excitation::JointCsv { path } => Some(base_dir.join(path)),
                    _ => None,
                })
                .collect();
            let mut inputs: Vec<(&str, &Path)> = vec![("--profile", profile_path)];
            inputs.extend(recordings.iter().map(|p| ("recording", p.as_path())));
            check_not_input("--actuator-log", path, &inputs).map_err(output_error)?;
            let log = NewFile::check("--actuator-log", path).map_err(output_error)?;
            record_dir.check_apart(&log).map_err(output_error)?;
            Some(log)
        }
        None => None,
    };
    Ok(Outputs { record_dir, default_dir, actuator_log })
}

/// The per-user directory of the TUI's files when `--record-dir` is not
/// given (the XDG base directory rule for state): `$XDG_STATE_HOME/avc-tui`
/// when that is an absolute path, else `$HOME/.local/state/avc-tui`; `None`
/// when neither is set (the user must then give `--record-dir`).
pub(crate) fn default_record_dir(
    xdg_state_home: Option<std::ffi::OsString>,
    home: Option<std::ffi::OsString>,
) -> Option<PathBuf> {
    let absolute = |v: Option<std::ffi::OsString>| v.map(PathBuf::from).filter(|p| p.is_absolute());
    absolute(xdg_state_home)
        .map(|d| d.join("avc-tui"))
        .or_else(|| absolute(home).map(|h| h.join(".local/state/avc-tui")))
}

/// The record directory (checked, not yet made) and `--prediction` (or the
/// default `out/<profile>`), checked before anything starts: a bad one exits 2.
fn files_and_prediction(args: &RunArgs, profile: &Profile, outputs: Outputs) -> anyhow::Result<Files> {
    let record_dir = outputs.record_dir.path().to_path_buf();
    let settling = profile.experiments.iter().find(|e| e.kind == avc_tui::profile::ExperimentKind::Settling);
    let simulated = args.backend == Backend::Sim;
    let load = |dir: &Path| match settling {
        Some(e) => avc_tui::tui::headless_result::load(dir, &profile.name, &e.name),
        None => Err("the profile has no settling experiment".into()),
    };
    let (prediction, note) = match (&args.prediction, simulated) {
        (Some(_), false) => {
            return Err(UsageError(
                "--prediction: the headless prediction is of the simulated bench; not with --backend rpi"
                    .into(),
            )
            .into())
        }
        (Some(dir), true) => match load(dir) {
            Ok(p) => (Some(p), None),
            Err(e) => return Err(UsageError(format!("--prediction {}: {e}", dir.display())).into()),
        },
        (None, true) if settling.is_some() => {
            let dir = Path::new("out").join(&profile.name);
            if dir.exists() {
                match load(&dir) {
                    Ok(p) => (Some(p), None),
                    Err(e) => (None, Some(e)),
                }
            } else {
                let name = &profile.name;
                (
                    None,
                    Some(format!(
                        "run `avc-tui --headless --profile {name}` (out/{name}) or give --prediction DIR"
                    )),
                )
            }
        }
        (None, _) => (None, None),
    };
    Ok(Files { record_dir, outputs, prediction, note })
}

/// Start the UI on `bench`, wrapped in the actuator log when one is asked for.
#[allow(clippy::too_many_arguments)]
fn with_log<B: Bench + 'static>(
    bench: B,
    simulated: bool,
    profile: &Profile,
    model: &ModalModel,
    predictor: Predictor,
    args: &RunArgs,
    settings: LoopSettings,
    files: Files,
) -> anyhow::Result<()> {
    // Made now, every check passed; removed again (`Made`) unless the
    // control thread starts.
    let outputs = &files.outputs;
    let made = outputs.record_dir.create(outputs.default_dir.then_some(0o700)).map_err(output_error)?;
    match &outputs.actuator_log {
        Some(log) => {
            let (file, made_log) = log.create().map_err(output_error)?;
            let logged = LoggedBench::to_file(bench, file);
            start(logged, simulated, profile, model, predictor, args, settings, files, made.and(made_log))
        }
        None => start(bench, simulated, profile, model, predictor, args, settings, files, made),
    }
}

/// The largest gain the profile mentions (its controller and its plans).
fn kp_max(profile: &Profile) -> f64 {
    profile
        .experiments
        .iter()
        .flat_map(|e| e.kp.iter().copied())
        .fold(profile.controller.kp, f64::max)
        .max(1.0)
}

/// The profile's first mode and the level of its first sine experiment.
fn default_excitation(profile: &Profile, model: &ModalModel) -> (f64, f64) {
    let level = profile
        .experiments
        .iter()
        .find_map(|e| match e.excitation {
            Excitation::Sine { amplitude_m, .. } => Some(amplitude_m),
            _ => None,
        })
        .unwrap_or(FALLBACK_AMPLITUDE_M);
    (model.first().frequency_hz, level)
}

/// One factory per experiment with a base motion: shaker kinds from
/// `excitation`, robot kinds from `robot` (for the experiment's excite plus
/// record time, or 60 s).
fn profile_motions(profile: &Profile, base_dir: &Path) -> Vec<(String, MotionFactory)> {
    let mut out: Vec<(String, MotionFactory)> = Vec::new();
    for e in &profile.experiments {
        let exc = e.excitation.clone();
        let dir = base_dir.to_path_buf();
        let duration_s = e.excite_s.unwrap_or(0.0) + e.record_s.unwrap_or(0.0);
        let duration_s = if duration_s > 0.0 { duration_s } else { 60.0 };
        let robot = profile.robot.clone();
        let make: MotionFactory = Box::new(move || {
            if let Some(m) = avc_tui::excitation::from_profile(&exc, &dir).map_err(|e| e.to_string())? {
                return Ok(m);
            }
            let robot = robot.as_ref().ok_or("this motion needs the profile's [robot] table")?;
            avc_tui::robot::from_profile(&exc, robot, duration_s, &dir)
                .map_err(|e| e.to_string())?
                .ok_or_else(|| "not a base motion".to_string())
        });
        out.push((e.name.clone(), make));
    }
    out
}

#[allow(clippy::too_many_arguments)]
fn start<B: Bench + 'static>(
    bench: B,
    simulated: bool,
    profile: &Profile,
    model: &ModalModel,
    predictor: Predictor,
    args: &RunArgs,
    settings: LoopSettings,
    files: Files,
    mut made: avc_tui::report::Made,
) -> anyhow::Result<()> {
    let LoopSettings { spin, cpu, profile_path, observer } = settings;
    let path_dir = profile_path.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    let rate = profile.controller.sample_rate_hz;
    let backend = bench.describe();
    let motions = profile_motions(profile, &path_dir);
    let controller = Controller::for_profile(model, profile)?;
    let lp = ControlLoop::new(bench, WallClock::with_spin(spin), controller, rate)?;
    let options = SpawnOptions {
        telemetry_capacity: 4096,
        frame_every: (rate / UI_FRAME_RATE_HZ).round().max(1.0) as u64,
        stats_every_s: 0.25,
        dead_man: Some(Duration::from_secs_f64(args.dead_man_s)),
        cpu,
        ..SpawnOptions::default()
    };
    let handle = lp.spawn(options).map_err(|e| match PinRefused::of(&e) {
        Some(refused) => {
            let allowed = avc_tui::control::thread::allowed_cpus();
            anyhow::Error::new(pin_refused(args, &profile_path, refused, &allowed))
        }
        None => e.into(),
    })?;
    // The control thread runs: its log and the record directory are the run's.
    made.keep();
    // What the control thread got, not what was asked.
    let loop_cpu = handle.cpu().clone();
    if let Some(cpu) = loop_cpu.pinned() {
        // This thread (the UI) and those it starts later (the signal
        // catcher) keep off the loop's CPU.
        let others: Vec<usize> =
            avc_tui::control::thread::allowed_cpus().into_iter().filter(|&c| c != cpu).collect();
        if !others.is_empty() {
            let _ = avc_tui::control::thread::pin_current_thread(&others);
        }
    }
    let config = Config {
        profile: profile.name.clone(),
        backend,
        simulated,
        sample_rate_hz: rate,
        actuator_limit_v: profile.controller.actuator_limit_v,
        kp_initial: profile.controller.kp,
        kp_max: kp_max(profile),
        excitation: default_excitation(profile, model),
        motions: motions.iter().map(|(name, _)| name.clone()).collect(),
        dead_man_s: args.dead_man_s,
        fps: args.fps,
        theme: Theme::from_env(args.ascii),
        measure: MeasureSetup::from_profile(profile)
            .with_sensor_sensitivity(&predictor, model.first().frequency_hz),
        loop_cpu,
        observer,
    };
    let mut app = App::new(config, predictor, (80, 24));
    (app.headless, app.headless_note) = (files.prediction, files.note);
    let (measured, dir, live) = (profile.clone(), path_dir, app.live_sender());
    let factories = Factories {
        motions: motions.into_iter().map(|(_, make)| make).collect(),
        procedure: Some(Box::new(move |r| build_procedure_live(&measured, &dir, r, &live))),
        files_dir: files.record_dir.clone(),
    };
    let outcome = run_tui(app, handle, factories)?;
    // After a hang-up there may be no terminal left to tell: ignore write errors.
    let mut err = std::io::stderr();
    let _ = writeln!(err, "avc-tui: run log and recordings (if any) in {}", super::shown(&files.record_dir));
    let safe = match &outcome.make_safe_error {
        None => "actuators at 0 V".to_string(),
        Some(e) => format!("COULD NOT MAKE THE BENCH SAFE: {e}"),
    };
    let counts = format!(
        "{} ticks, jitter p99 {:.1} us, {} missed deadlines, {} dropped frames, spin {} us, loop CPU {}",
        outcome.stats.ticks,
        outcome.stats.jitter_p99_us,
        outcome.stats.missed_deadlines,
        outcome.stats.dropped_frames,
        spin.as_micros(),
        outcome.cpu
    );
    // A caught signal ends with 128 + N like headless (main prints the line);
    // unless the bench could not be made safe, or the loop had already
    // stopped on a bench error or a panic: those say so and exit 1.
    let failed = matches!(
        outcome.reason,
        avc_tui::control::StopReason::BenchError(_) | avc_tui::control::StopReason::Panicked
    );
    if let (Some(sig), None, false) = (outcome.signal, &outcome.make_safe_error, failed) {
        return Err(Interrupted {
            signal: Signal::from_raw(sig),
            what: format!("disarmed, {safe}; {counts}"),
        }
        .into());
    }
    let why = match outcome.signal {
        Some(sig) => Signal::from_raw(sig).name(),
        None => outcome.reason.to_string(),
    };
    let _ = writeln!(err, "avc-tui: stopped ({why}); disarmed, {safe}; {counts}");
    if let Some(e) = outcome.make_safe_error {
        anyhow::bail!("the bench could not be made safe: {e}");
    }
    match outcome.reason {
        avc_tui::control::StopReason::BenchError(e) => {
            anyhow::bail!("the control loop stopped on a bench error: {e}")
        }
        avc_tui::control::StopReason::Panicked => {
            anyhow::bail!("the control thread panicked (the bench was made safe)")
        }
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    fn args(extra: &[&str]) -> RunArgs {
        super::super::Cli::try_parse_from(std::iter::once("avc-tui").chain(extra.iter().copied()))
            .unwrap()
            .run
    }

    #[test]
    fn the_record_dir_defaults_to_the_xdg_state_directory() {
        let os = |s: &str| Some(std::ffi::OsString::from(s));
        let dir = |x, h| default_record_dir(x, h).map(|p| p.display().to_string());
        assert_eq!(dir(os("/x/state"), os("/home/u")).as_deref(), Some("/x/state/avc-tui"));
        assert_eq!(dir(None, os("/home/u")).as_deref(), Some("/home/u/.local/state/avc-tui"));
        // A relative XDG_STATE_HOME is to be ignored (the XDG rule), as is an empty one.
        assert_eq!(dir(os("state"), os("/home/u")).as_deref(), Some("/home/u/.local/state/avc-tui"));
        assert_eq!(dir(os(""), os("/home/u")).as_deref(), Some("/home/u/.local/state/avc-tui"));
        assert_eq!(dir(None, os("")), None);
        assert_eq!(dir(None, None), None);
    }

    #[test]
    fn the_default_margin_is_300_us_at_most_half_a_period_and_off_on_the_pi() {
        let us = Duration::from_micros;
        assert_eq!(spin_for(&args(&[]), 1500.0, 2).unwrap(), us(300));
        // 10 kHz: 100 µs periods, half of one.
        assert_eq!(spin_for(&args(&[]), 10_000.0, 2).unwrap(), us(50));
        // One CPU: no default spin (an explicit one is still honoured).
        assert_eq!(spin_for(&args(&[]), 1500.0, 1).unwrap(), Duration::ZERO);
        assert_eq!(spin_for(&args(&["--spin-us", "120"]), 1500.0, 1).unwrap(), us(120));
        assert_eq!(spin_for(&args(&["--backend", "rpi"]), 1500.0, 2).unwrap(), Duration::ZERO);
        assert_eq!(
            spin_for(&args(&["--backend", "rpi", "--spin-us", "0"]), 1500.0, 2).unwrap(),
            Duration::ZERO
        );
        assert_eq!(spin_for(&args(&["--spin-us", "0"]), 1500.0, 2).unwrap(), Duration::ZERO);
        assert_eq!(spin_for(&args(&["--spin-us", "120"]), 1500.0, 2).unwrap(), us(120));
        let e = spin_for(&args(&["--spin-us", "100"]), 10_000.0, 2).unwrap_err().to_string();
        assert!(e.starts_with("--spin-us 100: ") && e.contains("up to 99 µs"), "{e}");
    }

    #[test]
    fn the_loop_takes_the_last_cpu_by_default_when_there_are_two_or_more() {
        use CpuRequest::{Any, Prefer, Require};
        let cpu = |extra: &[&str], allowed: &[usize]| loop_cpu_for(&args(extra), allowed, None);
        // The default only trims jitter: a refusal warns. A chosen CPU must be had.
        assert_eq!(cpu(&[], &[0, 1]).unwrap(), Prefer(1));
        assert_eq!(cpu(&[], &[0, 2, 5]).unwrap(), Prefer(5));
        assert_eq!(cpu(&[], &[3]).unwrap(), Any, "one CPU: nothing to keep the UI off");
        assert_eq!(cpu(&["--loop-cpu", "0"], &[0, 1]).unwrap(), Require(0));
        assert_eq!(cpu(&["--loop-cpu", "off"], &[0, 1]).unwrap(), Any);
        assert_eq!(cpu(&["--backend", "rpi"], &[0, 1, 2, 3]).unwrap(), Any);
        let e = cpu(&["--loop-cpu", "4"], &[0, 1]).unwrap_err().to_string();
        assert_eq!(e, "--loop-cpu 4: give one of the CPUs this process may run on (0, 1) or off");
        let e = cpu(&["--loop-cpu", "x"], &[0, 1]).unwrap_err().to_string();
        assert!(e.starts_with("--loop-cpu x: give one of"), "{e}");
        let e = cpu(&["--backend", "rpi", "--loop-cpu", "3"], &[0, 1, 2, 3]).unwrap_err().to_string();
        assert!(e.contains("rt_cpu"), "{e}");
        // The Pi: `[chain.hardware] rt_cpu` is required, `off` changes
        // nothing; a CPU outside the process's set may be an isolated one.
        let rpi = |extra: &[&str], rt: Option<usize>| {
            let a = args(&[&["--backend", "rpi"], extra].concat());
            loop_cpu_for(&a, &[0, 1, 2], rt).unwrap()
        };
        assert_eq!(rpi(&[], Some(3)), Require(3));
        assert_eq!(rpi(&["--loop-cpu", "off"], Some(3)), Require(3));
        assert_eq!(rpi(&[], None), Any);
    }

    #[test]
    fn a_refused_pin_names_the_setting_that_asked_for_it() {
        let toml = Path::new("profiles/p.toml");
        let refused = PinRefused { cpu: 3, reason: "EPERM: Operation not permitted".into() };
        let e = pin_refused(&args(&["--backend", "rpi"]), toml, &refused, &[0, 1, 2, 3]).0;
        assert_eq!(
            e,
            "profiles/p.toml: [chain.hardware] rt_cpu = 3: the control thread was not started: not pinned to \
             CPU 3: EPERM: Operation not permitted; give a CPU this machine has (a Pi 3 B+ has 0..=3), or leave \
             rt_cpu out to run the loop unpinned"
        );
        let refused = PinRefused { cpu: 1, reason: "EINVAL: Invalid argument".into() };
        let e = pin_refused(&args(&["--loop-cpu", "1"]), toml, &refused, &[0, 1]).0;
        assert_eq!(
            e,
            "--loop-cpu 1: the control thread was not started: not pinned to CPU 1: EINVAL: Invalid argument; \
             give another of the CPUs this process may run on (0, 1) or off"
        );
    }
}
