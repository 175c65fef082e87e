//! `avc-tui --headless`: run a profile's experiment plan on the simulated
//! bench, write the results directory and print a summary table (or the
//! summary JSON with `--json`).

use std::path::PathBuf;

use avc_tui::experiment::sweep::SweepPoint;
use avc_tui::headless::cost::{self, CostCaps, PlanCost};
use avc_tui::headless::{run_plan_until, HeadlessError, HeadlessOptions, ResultRow, Summary};
use avc_tui::profile::{load_profile, resolve_profile_path, ExperimentKind};
use avc_tui::report::Table;

use super::signals::Interrupts;
use super::{print_out, RunArgs, UsageError};

pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    // First, so that a signal at any moment of the run is caught.
    let interrupts = Interrupts::install()?;
    let Some(name) = &args.profile else {
        return Err(UsageError("--headless needs --profile NAME (see profiles/)".into()).into());
    };
    if args.jobs == Some(0) {
        return Err(UsageError("--jobs must be at least 1".into()).into());
    }
    // Each worker is a thread with its own bench; more than 256 is no machine here.
    if let Some(n) = args.jobs.filter(|&n| n > 256) {
        return Err(UsageError(format!("--jobs {n}: at most 256 worker threads")).into());
    }
    let profile = load_profile(name)?;
    if args.backend == super::Backend::Rpi {
        return super::rpi_cmd::headless(&profile, args.allow_no_rt);
    }
    let path = resolve_profile_path(name)?;
    let out_dir = args.out.clone().unwrap_or_else(|| PathBuf::from("out").join(&profile.name));
    let jobs = args.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    preflight(&profile, &path, jobs, args, &interrupts, &out_dir)?;
    let options = HeadlessOptions { out_dir: out_dir.clone(), jobs, progress: true };
    let summary = match run_plan_until(&profile, &path, &options, interrupts.stop_flag()) {
        Ok(s) => s,
        // A bad recording named by the profile is bad input, like the profile itself.
        Err(e @ (HeadlessError::Input { .. } | HeadlessError::EmptyPlan)) => {
            return Err(UsageError(format!("{}: {e}", avc_tui::profile::builtin::label(&path))).into())
        }
        // So is an --out that cannot be used; refused before any case ran.
        // A failure to write there (a full disk) is not bad input: exit 1.
        Err(HeadlessError::Output(e)) if e.is_unusable_output() => {
            return Err(UsageError(format!("--out: {e}")).into())
        }
        Err(HeadlessError::Cancelled) => {
            return Err(interrupts
                .interrupted(format!(
                    "the run stopped and removed what it had written; {} is as it was",
                    super::shown(&out_dir)
                ))
                .into())
        }
        Err(e) => return Err(e.into()),
    };
    let printed = if args.json {
        print_out(&(avc_tui::report::json::to_string_pretty(&summary)? + "\n"))
    } else {
        print_out(&render(&summary, &out_dir))
    };
    // The result is committed: a failure to print it (a full or failing
    // stdout) is exit 1, and the message says the result is there (README
    // "Exit status").
    printed.map_err(|e| {
        e.context(format!(
            "the run succeeded and its result is complete in {}, but its summary could not be printed",
            super::shown(&out_dir)
        ))
    })
}

/// Everything about the plan that is bad input, found before anything is
/// written: no experiments, a bad recording, a cost above the caps (raised by
/// `--allow-*`), a recording whose spline leaves the robot's limits.
fn preflight(
    profile: &avc_tui::profile::Profile,
    path: &std::path::Path,
    jobs: usize,
    args: &RunArgs,
    interrupts: &Interrupts,
    out_dir: &std::path::Path,
) -> anyhow::Result<PlanCost> {
    let bad = |m: String| UsageError(format!("{}: {m}", avc_tui::profile::builtin::label(path)));
    if profile.experiments.is_empty() {
        return Err(bad(HeadlessError::EmptyPlan.to_string()).into());
    }
    let base_dir = path.parent().unwrap_or(std::path::Path::new("."));
    let plan = cost::plan_cost(profile, base_dir, jobs).map_err(|e| bad(e.to_string()))?;
    let mb = |n: u64| n.saturating_mul(1 << 20);
    let defaults = CostCaps::default();
    let caps = CostCaps {
        control_ticks: args.allow_ticks.unwrap_or(defaults.control_ticks).max(defaults.control_ticks),
        memory_bytes: args.allow_memory_mb.map_or(defaults.memory_bytes, mb).max(defaults.memory_bytes),
        output_bytes: args.allow_output_mb.map_or(defaults.output_bytes, mb).max(defaults.output_bytes),
    };
    plan.check(&caps).map_err(|e| bad(e.to_string()))?;
    // The spline through a recording's rows can overshoot between rows that
    // are each inside Table 1; the motion is built (and refused) here, within
    // the memory just estimated, rather than by the first case.
    if let Some(robot) = &profile.robot {
        for e in &profile.experiments {
            if let avc_tui::profile::Excitation::JointCsv { path: file } = &e.excitation {
                // A long recording takes seconds to generate: say so, and
                // stop at once on a signal (nothing is written yet).
                errln!(
                    "avc-tui: experiment {:?}: checking the spline through the recording against Table 1; \
                     Ctrl-C stops it",
                    e.name
                );
                let stop = interrupts.stop_flag();
                match avc_tui::robot::joint_csv_motion_until(robot, &base_dir.join(file), stop) {
                    Ok(_) => {}
                    Err(avc_tui::robot::RobotError::Cancelled) => {
                        return Err(interrupts
                            .interrupted(format!(
                                "the run stopped before writing anything; {} is as it was",
                                super::shown(out_dir)
                            ))
                            .into())
                    }
                    Err(err) => return Err(bad(format!("experiment {:?}: {err}", e.name)).into()),
                }
            }
        }
    }
    Ok(plan)
}

fn num(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "-".into(), |x| format!("{x:.digits$}"))
}

fn reference_at(summary: &Summary, row: &ResultRow) -> String {
    summary
        .references
        .iter()
        .find(|r| r.experiment == row.experiment)
        .and_then(|r| r.points.iter().find(|p| p[0] == row.kp))
        .map_or_else(String::new, |p| format!("{}", p[1]))
}

/// The reference cell, only when the experiment has a reference column.
fn reference_or_none(summary: &Summary, row: &ResultRow, label: &Option<String>) -> Option<String> {
    label.as_ref().map(|_| reference_at(summary, row))
}

fn render(summary: &Summary, out_dir: &std::path::Path) -> String {
    use std::fmt::Write;
    let m = &summary.model;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{}: first mode {:.3} Hz (Table 2 alone: {:.3} Hz), {} chain at {} Hz, {}",
        summary.profile,
        summary.natural_frequency_hz,
        m.report.calibration.uncalibrated_first_mode_hz,
        m.chain,
        m.report.stability.sample_rate_hz,
        super::plural(m.report.modes.len(), "mode")
    );
    let mut experiments: Vec<&str> = Vec::new();
    for r in &summary.results {
        if !experiments.contains(&r.experiment.as_str()) {
            experiments.push(&r.experiment);
        }
    }
    for name in experiments {
        let rows: Vec<&ResultRow> = summary.results.iter().filter(|r| r.experiment == name).collect();
        let Some(first) = rows.first() else { continue };
        let label = summary.references.iter().find(|r| r.experiment == name).map(|r| r.label.clone());
        // A note column only when some row cannot be taken at face value.
        let notes = rows.iter().any(|r| !r.notes.is_empty()).then_some(());
        let note_of = |r: &ResultRow| notes.map(|()| r.notes.join("; "));
        let _ = writeln!(s);
        match first.kind {
            ExperimentKind::Settling => {
                let band = first.band.map_or(String::new(), |b| match first.unit {
                    Some("m") => format!("|tip − base| < {} mm", b * 1e3),
                    _ => format!("|sensor| < {b} V"),
                });
                let _ = writeln!(s, "{name}: settling time, {band}, mean over stop phases");
                let mut headers: Vec<String> =
                    ["Kp", "settling (s)", "std (s)", "min (s)", "max (s)", "unsettled", "peak V"]
                        .map(String::from)
                        .to_vec();
                headers.extend(label.clone());
                headers.extend(notes.map(|()| "note".to_string()));
                let mut t = Table::new(headers);
                for r in &rows {
                    let sp = r.settling_spread_s.as_ref();
                    t.row(
                        [
                            Some(format!("{}", r.kp)),
                            Some(num(r.settling_time_s, 2)),
                            Some(num(sp.map(|x| x.std), 2)),
                            Some(num(sp.map(|x| x.min), 2)),
                            Some(num(sp.map(|x| x.max), 2)),
                            Some(format!(
                                "{}/{}",
                                r.unsettled_phases.unwrap_or(0),
                                r.stop_phases.unwrap_or(0)
                            )),
                            Some(format!("{:.0}", r.peak_actuator_v)),
                            reference_or_none(summary, r, &label),
                            note_of(r),
                        ]
                        .into_iter()
                        .flatten(),
                    );
                }
                let _ = write!(s, "{t}");
                if let (Some(z), Some(mode)) = (first.damping_ratio, m.report.modes.first()) {
                    let _ = writeln!(
                        s,
                        "  free decay at Kp {}: zeta = {z:.5} by logarithmic decrement (model {:.5})",
                        first.kp, mode.damping_ratio
                    );
                }
            }
            ExperimentKind::Sustained | ExperimentKind::Response => {
                let unit = first.unit.unwrap_or("m");
                let what = if first.kind == ExperimentKind::Response {
                    "peak response over the motion"
                } else {
                    "steady amplitude with the excitation on"
                };
                let on = if unit == "m" { "|tip − base|" } else { "the sensor reading" };
                let _ = writeln!(s, "{name}: {what}, decrease of {on} against Kp = 0");
                let amp = if unit == "m" { "peak (mm)" } else { "peak (V)" };
                let mut headers =
                    vec!["Kp".to_string(), amp.to_string(), "decrease (%)".into(), "saturated".into()];
                if unit == "m" {
                    headers.push("reading (V)".into());
                }
                headers.extend(label.clone());
                headers.extend(notes.map(|()| "note".to_string()));
                let mut t = Table::new(headers);
                for r in &rows {
                    let scale = if unit == "m" { 1e3 } else { 1.0 };
                    let mut cells = vec![
                        format!("{}", r.kp),
                        num(r.amplitude.map(|a| a * scale), 3),
                        num(r.percent_decrease, 1),
                        format!("{:.0} %", 100.0 * r.saturated_fraction),
                    ];
                    if unit == "m" {
                        cells.push(num(r.sensor_reading_peak_v, 3));
                    }
                    cells.extend(reference_or_none(summary, r, &label));
                    cells.extend(note_of(r));
                    t.row(cells);
                }
                let _ = write!(s, "{t}");
            }
            ExperimentKind::Sweep => {
                let _ = writeln!(s, "{name}: measured FRF, peak of |tip/base| and half-power damping");
                let mut t = Table::new(
                    ["Kp", "f_n (Hz)", "zeta", "peak |tip/base|", "peak |v/base| (V/mm)", "points"]
                        .into_iter()
                        .chain(notes.map(|()| "note")),
                );
                for r in &rows {
                    let peak = |f: fn(&SweepPoint) -> f64| {
                        r.frf.as_ref().map(|p| p.iter().map(f).fold(0.0, f64::max))
                    };
                    let n = r.frf.as_ref().map_or(0, Vec::len);
                    let added = r.refined_points.unwrap_or(0);
                    t.row(
                        [
                            format!("{}", r.kp),
                            num(r.natural_frequency_hz, 3),
                            num(r.damping_ratio, 4),
                            num(peak(|q| q.tip_over_base), 2),
                            num(peak(|q| q.sensor_volts_per_m).map(|v| v / 1e3), 3),
                            format!("{}+{added}", n - added),
                        ]
                        .into_iter()
                        .chain(note_of(r)),
                    );
                }
                let _ = write!(s, "{t}");
            }
        }
    }
    let run = &summary.run;
    let _ = writeln!(
        s,
        "\n{}, {:.0} s simulated ({:.1} M control ticks) in {:.2} s on {}; results in {}",
        super::plural(run.cases, "case"),
        run.simulated_s,
        run.control_ticks as f64 / 1e6,
        run.wall_s,
        super::plural(run.jobs, "thread"),
        super::shown(out_dir)
    );
    if let Some(c) = &summary.cost {
        let _ = writeln!(
            s,
            "cost estimated before the run: {} control ticks, peak memory ≤ {}, output ≤ {} \
             (caps {} ticks, {}, {})",
            cost::ticks(c.control_ticks),
            cost::mb(c.peak_memory_bytes),
            cost::mb(c.output_bytes),
            cost::ticks(cost::MAX_TICKS),
            cost::mb(cost::MAX_MEMORY_BYTES),
            cost::mb(cost::MAX_OUTPUT_BYTES)
        );
    }
    s
}
