//! Settling cases on a sine share their excitation (issue 13): the part of
//! every case before the earliest stop runs once per experiment and each case
//! is forked from it. The acceptance is bit-identity with every case run
//! whole from t = 0: `summary.json` (but for the wall time and the ticks
//! actually stepped), every CSV, every SVG, the profile and the marker.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use avc_tui::bench::sim::SimBench;
use avc_tui::bench::{BaseMotion, Bench};
use avc_tui::control::{ControlLoop, Frame};
use avc_tui::excitation::sine::{Sine, DEFAULT_STOP_RAMP_S};
use avc_tui::experiment::settling::{
    shared_excitation_ticks, stop_time, Settling, SettlingSpec, SettlingStart, SharedExcitation,
};
use avc_tui::experiment::Signal;
use avc_tui::headless::{run_plan, run_plan_unshared, HeadlessOptions, Summary};
use avc_tui::model::build::build_model;
use avc_tui::profile::{load_profile, resolve_profile_path, Chain, ExperimentKind, Noise, Profile};

/// Every file under `dir`, by path relative to it.
fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for entry in std::fs::read_dir(&d).expect("readable output") {
            let path = entry.expect("entry").path();
            if path.is_dir() {
                todo.push(path);
            } else {
                let rel = path.strip_prefix(dir).expect("inside").to_path_buf();
                out.insert(rel, std::fs::read(&path).expect("readable file"));
            }
        }
    }
    out
}

/// The summary without what may differ: the wall time and the ticks stepped.
fn comparable_summary(bytes: &[u8]) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_slice(bytes).expect("summary.json");
    let run = v["run"].as_object_mut().expect("run");
    assert!(run.remove("wall_s").is_some() && run.remove("simulated_ticks").is_some());
    v
}

/// The marker without its times (start, files' modification) and the size
/// of `summary.json` (its wall time and ticks stepped differ).
fn comparable_marker(bytes: &[u8]) -> String {
    let text = String::from_utf8(bytes.to_vec()).expect("text");
    let mut kept = Vec::new();
    let mut in_summary = false;
    for line in text.lines() {
        if line.starts_with("name = ") {
            in_summary = line == "name = \"summary.json\"";
        }
        let skip = line.starts_with("started_unix_s")
            || line.starts_with("modified")
            || (in_summary && line.starts_with("bytes"));
        if !skip {
            kept.push(line);
        }
    }
    kept.join("\n")
}

/// Run `profile` with and without sharing; assert both outputs equal, and
/// return the shared run's summary and the number of files compared.
fn assert_same_both_ways(profile: &Profile, jobs: usize) -> (Summary, Summary, usize) {
    let path = resolve_profile_path("bench_shaker").expect("shipped profile path");
    let dir = tempfile::tempdir().expect("temp dir");
    let (a, b) = (dir.path().join("shared"), dir.path().join("whole"));
    let shared = run_plan(profile, &path, &HeadlessOptions { out_dir: a.clone(), jobs, progress: false })
        .expect("shared");
    let whole =
        run_plan_unshared(profile, &path, &HeadlessOptions { out_dir: b.clone(), jobs, progress: false })
            .expect("whole");
    let (fa, fb) = (files(&a), files(&b));
    assert_eq!(fa.keys().collect::<Vec<_>>(), fb.keys().collect::<Vec<_>>(), "the same files");
    for (name, bytes) in &fa {
        let other = &fb[name];
        let file = name.to_string_lossy();
        if file == "summary.json" {
            assert_eq!(comparable_summary(bytes), comparable_summary(other), "summary.json");
        } else if file == ".avc-tui-result" {
            assert_eq!(comparable_marker(bytes), comparable_marker(other), "marker");
        } else {
            assert!(bytes == other, "{file} differs ({} against {} bytes)", bytes.len(), other.len());
        }
    }
    assert_eq!(shared.run.control_ticks, whole.run.control_ticks, "each case's own ticks, prefix included");
    assert_eq!(whole.run.simulated_ticks, whole.run.control_ticks, "nothing shared when sharing is off");
    (shared, whole, fa.len())
}

fn settling_mut(p: &mut Profile) -> &mut avc_tui::profile::Experiment {
    p.experiments.iter_mut().find(|e| e.kind == ExperimentKind::Settling).expect("a settling experiment")
}

#[test]
fn the_shipped_bench_shaker_plan_is_the_same_bit_for_bit() {
    let profile = load_profile("bench_shaker").expect("shipped profile");
    let (shared, _, n) = assert_same_both_ways(&profile, 2);
    // 15 gains × 8 phases, 3.59 Hz, 40 s + 40 s at 1500 Hz. The earliest
    // stop is phase 5/8: ⌈40·3.59 − 5/8⌉ = 143 cycles, 143.625/3.59 s; the
    // meter counts from one period (1/3.59 s) and two ticks before it, so
    // the last waiting frame is ⌊(142.625/3.59)·1500 − 2⌋ = ⌊59590.5⌋ =
    // 59590, and the fork is 4 ticks earlier: 59586. 120 cases share it,
    // which is run once: 119 · 59586 ticks fewer.
    assert_eq!(shared.run.control_ticks - shared.run.simulated_ticks, 119 * 59_586);
    assert!(n > 20, "CSVs, SVGs, summary, profile and marker: {n} files");
}

/// A small settling plan: 3 stop phases, short excitation and record.
fn small(chain: Chain, excite_s: f64, phases: usize, kp: Vec<f64>) -> Profile {
    let mut p = load_profile("bench_shaker").expect("shipped profile");
    p.chain = chain;
    let e = settling_mut(&mut p);
    e.excite_s = Some(excite_s);
    e.record_s = Some(3.0);
    e.stop_phases = Some(phases);
    e.kp = kp;
    p.experiments.retain(|e| e.kind == ExperimentKind::Settling);
    p
}

#[test]
fn variants_are_the_same_bit_for_bit() {
    let shipped = load_profile("bench_shaker").expect("shipped profile");
    let Chain::Rpi(mut rpi) = shipped.chain.clone() else { panic!("bench_shaker has the Pi chain") };
    rpi.noise = Some(Noise { rms_v: 0.05, seed: 7 });
    let dspace = load_profile("bench_dspace").expect("shipped profile").chain;
    let ideal = Chain::Ideal(avc_tui::profile::IdealChain { noise: Some(Noise { rms_v: 0.02, seed: 3 }) });
    for (what, chain) in
        [("pi chain with noise", Chain::Rpi(rpi)), ("dspace", dspace), ("ideal with noise", ideal)]
    {
        let p = small(chain, 2.0, 3, vec![0.0, 120.0, 3040.0]);
        let (shared, _, _) = assert_same_both_ways(&p, 2);
        assert!(shared.run.simulated_ticks < shared.run.control_ticks, "{what}: shared");
    }
}

#[test]
fn stops_close_to_the_excitation_end_and_one_thread() {
    // 3.59 Hz from 0.5 s: the phases' stops fall 0.5..0.78 s; the earliest,
    // phase 0 at ⌈1.795⌉ = 2 cycles = 0.557 s, leaves 0.557 − 0.279 s of
    // waiting. A sensor-voltage criterion, and one worker (the forks wait
    // for their shared excitation on the same thread).
    let mut p = small(load_profile("bench_shaker").expect("shipped").chain, 0.5, 3, vec![0.0, 520.0]);
    settling_mut(&mut p).criterion = Some(avc_tui::profile::SettlingCriterion::SensorVoltage { band_v: 0.3 });
    let (shared, _, _) = assert_same_both_ways(&p, 1);
    assert!(shared.run.simulated_ticks < shared.run.control_ticks);
    // Excitation too short to share anything: 0.2 s at 3.59 Hz stops before
    // a period has passed, so the meter counts from the start.
    let p = small(load_profile("bench_shaker").expect("shipped").chain, 0.2, 3, vec![0.0, 520.0]);
    let (shared, _, _) = assert_same_both_ways(&p, 2);
    assert_eq!(shared.run.simulated_ticks, shared.run.control_ticks, "nothing to share");
}

#[test]
fn a_shared_time_series_too_long_to_hold_is_not_shared() {
    use avc_tui::headless::cases::SHARED_CSV_MAX_ROWS;
    // Rows at every tick of 1500 Hz: 12 s of excitation is 17 500 rows
    // before the stop, over the 16 384 held; 10 s is under.
    assert_eq!(SHARED_CSV_MAX_ROWS, 16_384);
    for (excite_s, shared) in [(12.0, false), (10.0, true)] {
        let mut p =
            small(load_profile("bench_shaker").expect("shipped").chain, excite_s, 2, vec![0.0, 520.0]);
        settling_mut(&mut p).csv_rate_hz = Some(1500.0);
        let (s, _, _) = assert_same_both_ways(&p, 2);
        assert_eq!(s.run.simulated_ticks < s.run.control_ticks, shared, "excite {excite_s} s");
    }
}

fn spec(kp: f64, excite_s: f64, phase: f64) -> SettlingSpec {
    SettlingSpec {
        kp,
        signal: Signal::RelativeTip,
        band: 3.5e-4,
        record_s: 2.0,
        min_inside_s: 0.5,
        limit_v: 350.0,
        start: SettlingStart::StopSine {
            frequency_hz: 3.59,
            amplitude_m: 7.0223e-5,
            excite_s,
            stop_phase_rad: phase,
        },
        end_when_settled: false,
    }
}

#[test]
fn a_fork_runs_on_exactly_as_the_case_from_the_start() {
    // bench_shaker's plant and Pi chain (with noise: the generator is part
    // of the forked state) at 1500 Hz; two phases, the later stop forked.
    let mut profile = load_profile("bench_shaker").expect("shipped profile");
    if let Chain::Rpi(r) = &mut profile.chain {
        r.noise = Some(Noise { rms_v: 0.05, seed: 11 });
    }
    let model = build_model(&profile).expect("model");
    let specs = [spec(0.0, 2.0, 0.0), spec(520.0, 2.0, std::f64::consts::PI)];
    let period_s = 1.0 / 1500.0;
    let refs: Vec<&SettlingSpec> = specs.iter().collect();
    let shared = SharedExcitation::new(&refs, period_s).expect("they share");
    let f = shared.ticks();
    // The earlier stop is phase π: ⌈2·3.59 − 1/2⌉ = 7 cycles, 7.5/3.59 s; the
    // meter counts from a period (1/3.59 s) and two ticks before it:
    // ⌊(6.5/3.59)·1500 − 2⌋ = ⌊2713.88⌋ = 2713, and the fork is 4 ticks earlier.
    assert_eq!(f, 2709);
    assert_eq!(shared_excitation_ticks(&refs, period_s), Some(f));

    // The shared excitation for F ticks.
    let mut prefix = ControlLoop::simulated(&model, &profile).expect("loop");
    let mut excitation = shared.clone();
    let mut before: Vec<Frame> = Vec::new();
    prefix.start_procedure(&mut excitation, f, &mut |fr: &Frame| before.push(*fr)).expect("prefix");
    assert_eq!(before.len() as u64, f);

    for (kp, phase) in [(520.0, std::f64::consts::PI), (0.0, 0.0)] {
        // The case from the start, every frame kept.
        let mut whole = ControlLoop::simulated(&model, &profile).expect("loop");
        let mut reference = Settling::new(spec(kp, 2.0, phase)).expect("settling");
        let mut frames: Vec<Frame> = Vec::new();
        let value = whole.run_procedure(&mut reference, &mut |fr: &Frame| frames.push(*fr)).expect("runs");
        for (a, b) in before.iter().zip(&frames) {
            // Only the gain differs before the stop (disarmed: 0 V either way).
            assert_eq!(Frame { kp: b.kp, ..*a }, *b, "shared frame {}", a.tick);
        }
        let (stop_s, ramp_s) = (stop_time(3.59, 2.0, phase), DEFAULT_STOP_RAMP_S);
        let mut fork = prefix.fork_restopped(kp, stop_s, ramp_s).expect("fork");
        let mut settling =
            Settling::after_shared_excitation(spec(kp, 2.0, phase), period_s, f).expect("waiting at F");
        assert_eq!(settling.sine_stop(), Some((stop_s, ramp_s)));
        let mut after: Vec<Frame> = Vec::new();
        let forked =
            fork.resume_procedure(&mut settling, 0, &mut |fr: &Frame| after.push(*fr)).expect("fork runs");
        assert_eq!(forked, value, "Kp {kp}: the same result");
        assert_eq!(after.len() + f as usize, frames.len());
        // Frames F+1.. through the stop, its ramp, the arming and the record.
        assert!(
            after.as_slice() == &frames[f as usize..],
            "Kp {kp}: every frame after the fork, bit for bit"
        );
        assert_eq!(fork.ticks(), whole.ticks());
        assert_eq!(fork.clock(), whole.clock(), "the clock caught up as the whole run's");
        assert_eq!(fork.stats().snapshot(), whole.stats().snapshot(), "loop statistics");
        assert_eq!(fork.bench().state(), whole.bench().state());
        assert_eq!(fork.bench().truth(), whole.bench().truth());
        assert_eq!(fork.controller(), whole.controller());
    }
    // One frame more would feed phase π's meter: refused.
    assert!(Settling::after_shared_excitation(spec(0.0, 2.0, std::f64::consts::PI), period_s, f + 5).is_err());
}

#[test]
fn a_forked_bench_steps_as_the_bench_that_had_the_stop_from_the_start() {
    let profile = load_profile("bench_shaker").expect("shipped profile");
    let model = build_model(&profile).expect("model");
    let stop_s = 1.0;
    let mut from_start = SimBench::from_profile(&model, &profile).expect("bench");
    let stopping =
        Sine::new(3.59, 7.0223e-5).expect("sine").stopping_at(stop_s, DEFAULT_STOP_RAMP_S).expect("stop");
    from_start.set_base_motion(Some(Box::new(stopping))).expect("starts");
    let mut unstopped = SimBench::from_profile(&model, &profile).expect("bench");
    unstopped.set_base_motion(Some(Box::new(Sine::new(3.59, 7.0223e-5).expect("sine")))).expect("starts");
    // 1 s at 1500 Hz: the grid instant 2k·T/2 reaches the stop at k = 1500.
    let f = 1499;
    for _ in 0..f {
        assert_eq!(from_start.read().expect("reads"), unstopped.read().expect("reads"));
    }
    let mut fork = unstopped.restopped(stop_s, DEFAULT_STOP_RAMP_S).expect("still before the stop");
    // Through the stop, the 50 ms ramp (75 ticks), the end and after.
    for k in f + 1..=f + 200 {
        let (a, b) = (from_start.read().expect("reads"), fork.read().expect("reads"));
        assert_eq!(a, b, "tick {k}");
        assert_eq!(from_start.truth(), fork.truth(), "tick {k}");
        assert_eq!(from_start.state(), fork.state(), "tick {k}");
    }
    // One tick later the stop would be in the past: refused.
    unstopped.read().expect("reads");
    assert!(unstopped.restopped(stop_s, DEFAULT_STOP_RAMP_S).is_err(), "the bench has reached the stop");
    assert!(unstopped.restopped(stop_s + 0.1, DEFAULT_STOP_RAMP_S).is_ok());
    // A stopped sine, no motion, an ended motion: refused.
    assert!(from_start.restopped(2.0, DEFAULT_STOP_RAMP_S).is_err(), "the motion has ended");
    let idle = SimBench::from_profile(&model, &profile).expect("bench");
    assert!(idle.restopped(1.0, DEFAULT_STOP_RAMP_S).is_err(), "no motion");
    let stopped = Sine::new(3.59, 1e-4).expect("sine").stopping_at(5.0, DEFAULT_STOP_RAMP_S).expect("stop");
    assert!(stopped.restopped(6.0, DEFAULT_STOP_RAMP_S).is_none(), "a sine with a stop already");
}

#[test]
fn the_identification_gets_the_sharing_and_the_same_outcomes() {
    // `fit --figures` runs its settling cases through `run_all`.
    use avc_tui::headless::cases::{run_all, run_one};
    let p = small(load_profile("bench_shaker").expect("shipped").chain, 1.0, 3, vec![0.0, 1040.0]);
    let model = build_model(&p).expect("model");
    let base_dir = resolve_profile_path("bench_shaker").expect("path").parent().expect("dir").to_path_buf();
    let cases = avc_tui::headless::plan_cases(&p);
    assert_eq!(cases.len(), 6);
    let all = run_all(&p, &model, &base_dir, &cases, 2);
    for (case, run) in cases.iter().zip(&all) {
        let run = run.as_ref().expect("runs");
        let alone = run_one(&p, &model, &base_dir, case).expect("runs alone");
        assert_eq!(run.outcome, alone.outcome, "{case:?}");
        assert_eq!(run.trace, alone.trace, "{case:?}");
        assert_eq!((run.ticks, run.simulated_s), (alone.ticks, alone.simulated_s));
        assert!(run.shared_ticks > 0 && alone.shared_ticks == 0, "{case:?} forked");
    }
}

#[test]
fn a_run_without_control_that_has_settled_for_good_ends_early_with_the_same_result() {
    // The figures fit's settling cases (`Case::end_when_settled`): bench_shaker's
    // 40 s excitation and 40 s record, 8 stop phases, at Kp 0 and 1040.
    use avc_tui::headless::cases::run_all;
    use avc_tui::profile::ControlLaw;
    let mut p = load_profile("bench_shaker").expect("shipped profile");
    settling_mut(&mut p).kp = vec![0.0, 1040.0];
    p.experiments.retain(|e| e.kind == ExperimentKind::Settling);
    let model = build_model(&p).expect("model");
    let base_dir = resolve_profile_path("bench_shaker").expect("path").parent().expect("dir").to_path_buf();
    let whole = avc_tui::headless::plan_cases(&p);
    assert_eq!(whole.len(), 16);
    let early: Vec<_> = whole
        .iter()
        .map(|c| avc_tui::headless::cases::Case { end_when_settled: true, ..c.clone() })
        .collect();
    let runs = |cases| -> Vec<_> {
        run_all(&p, &model, &base_dir, cases, 2).into_iter().map(|r| r.expect("runs")).collect()
    };
    let (a, b) = (runs(&whole), runs(&early));
    let record_ticks = 40 * 1500;
    for ((case, a), b) in whole.iter().zip(&a).zip(&b) {
        assert_eq!(a.outcome, b.outcome, "Kp {}: the same result", case.kp);
        let avc_tui::headless::cases::CaseOutcome::Settling(s) = &a.outcome else {
            panic!("a settling outcome")
        };
        let settled = s.settling_time_s.expect("settles within the record");
        if case.kp == 0.0 {
            // It settles in about 22.7 s and its energy bound is inside the
            // band within about a period of the last peak outside: about
            // 23 s of the 40 s record run.
            let saved = a.ticks - b.ticks;
            assert!(saved > 15 * 1500 && saved < record_ticks, "Kp 0: {} ticks fewer", saved);
            assert!(b.simulated_s > s.stop_time_s + settled, "ends after the last entry");
            assert!(s.free_decay_damping_ratio.is_some());
        } else {
            assert_eq!(a.ticks, b.ticks, "Kp {}: with control the record runs whole", case.kp);
        }
    }
    // A record too short for the 2 s margin after a 22.7 s settle: the
    // whole record says "not settled" on some phases, and so does the early end.
    let mut short = p.clone();
    settling_mut(&mut short).record_s = Some(24.0);
    settling_mut(&mut short).kp = vec![0.0];
    let whole = avc_tui::headless::plan_cases(&short);
    let early: Vec<_> = whole
        .iter()
        .map(|c| avc_tui::headless::cases::Case { end_when_settled: true, ..c.clone() })
        .collect();
    let (a, b) =
        (run_all(&short, &model, &base_dir, &whole, 2), run_all(&short, &model, &base_dir, &early, 2));
    let mut unsettled = 0;
    for (a, b) in a.iter().zip(&b) {
        let (a, b) = (a.as_ref().expect("runs"), b.as_ref().expect("runs"));
        assert_eq!(a.outcome, b.outcome, "a short record: the same result");
        if let avc_tui::headless::cases::CaseOutcome::Settling(s) = &a.outcome {
            unsettled += usize::from(s.settling_time_s.is_none());
        }
    }
    assert!(unsettled > 0, "some phases need more than 22 s: the margin decides");
    // The observer law at Kp 0 runs its record whole (its fall-back could
    // still come later).
    p.controller.law = ControlLaw::Observer;
    let model = build_model(&p).expect("model");
    let one: Vec<_> = early.iter().filter(|c| c.kp == 0.0).take(2).cloned().collect();
    let unshared: Vec<_> = whole.iter().filter(|c| c.kp == 0.0).take(2).cloned().collect();
    let obs_early = run_all(&p, &model, &base_dir, &one, 2);
    let obs_whole = run_all(&p, &model, &base_dir, &unshared, 2);
    for (x, y) in obs_early.iter().zip(&obs_whole) {
        let (x, y) = (x.as_ref().expect("runs"), y.as_ref().expect("runs"));
        assert_eq!((&x.outcome, x.ticks), (&y.outcome, y.ticks), "the observer law: no early end");
    }
}
