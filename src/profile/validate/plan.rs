//! Range checks of the robot mount and the experiment plan.
//!
//! Joint limits are paper Table 1 (KUKA iiwa 7 R800): range of motion
//! ±170, 120, 170, 120, 170, 120, 175° and maximum joint velocities 98, 98,
//! 100, 130, 140, 180, 180 °/s, joints numbered 1..7 as in the table.

use std::collections::HashMap;

use super::{num, quoted, Checker, End, Interval};
use crate::profile::schema::{Excitation, Experiment, ExperimentKind, Profile, Robot, SettlingCriterion};

/// Table 1 maximum joint velocity, degrees per second, joints 1..7.
pub use crate::robot::limits::MAX_JOINT_VELOCITY_DEG_S as JOINT_MAX_VELOCITY_DEG_S;
/// Table 1 range of motion, ± degrees, joints 1..7 (the robot module's).
pub use crate::robot::limits::RANGE_OF_MOTION_DEG as JOINT_ROM_DEG;

pub(super) fn robot(c: &mut Checker, r: &Robot) {
    if !crate::robot::is_supported_model(&r.model) {
        c.problem(
            "robot.model",
            quoted(&r.model),
            "the KUKA iiwa 7 R800, the only robot built in (write \"kuka_iiwa7_r800\")",
        );
    }
    if r.mount_joints_deg.len() != JOINT_ROM_DEG.len() {
        c.problem(
            "robot.mount_joints_deg",
            format!("{} angles", r.mount_joints_deg.len()),
            "a list of exactly 7 joint angles in degrees, joint 1 first",
        );
    }
    for (i, (&q, &rom)) in r.mount_joints_deg.iter().zip(JOINT_ROM_DEG.iter()).enumerate() {
        c.within(
            format!("robot.mount_joints_deg[{i}]"),
            q,
            Interval { lo: End::Closed(-rom), hi: End::Closed(rom), unit: "deg" },
            &format!("the range of motion of joint {} (Table 1)", i + 1),
        );
    }
    let axis = r.bending_axis_flange;
    let norm = axis.iter().map(|a| a * a).sum::<f64>().sqrt();
    let tol = crate::robot::BENDING_AXIS_UNIT_TOLERANCE;
    if norm.is_nan() || (norm - 1.0).abs() > tol {
        c.problem(
            "robot.bending_axis_flange",
            format!("[{}, {}, {}]", num(axis[0]), num(axis[1]), num(axis[2])),
            format!(
                "a unit vector (length within {tol} of 1): the link's bending direction in the flange frame"
            ),
        );
    }
    // The iiwa's joints accelerate at hundreds to a few thousand deg/s² (the
    // shipped profiles: about 3000, fitted); 10⁴ is beyond what its drives
    // deliver, and below 1 deg/s² a move would take hours to ramp.
    c.between(
        "robot.joint_acceleration_deg_s2",
        r.joint_acceleration_deg_s2,
        (1.0, 1e4),
        "deg/s²",
        "what the iiwa's joint drives deliver (shipped: about 3000 deg/s², fitted to the paper's figures)",
    );
}

/// Most experiments in a plan: the shipped plans have up to 6; each is run at
/// every gain, so the count multiplies the run's cost.
pub const MAX_EXPERIMENTS: usize = 64;
/// Most gains per experiment: the paper's longest list has 15 (Fig 5).
pub const MAX_GAINS: usize = 64;
/// Longest experiment or profile name, in characters: it becomes part of file
/// names (`NAME_kpK.csv`, `NAME_time.svg`), which file systems cut at 255 bytes.
pub const MAX_NAME_CHARS: usize = 64;
/// Longest excitation or record time, s: an hour is longer than any bench
/// experiment here (the longest shipped: 60 s) and still finishes on a Pi.
pub const MAX_PHASE_S: f64 = 3600.0;
/// Most stop phases averaged: the shipped plans use 8 over one period.
pub const MAX_STOP_PHASES: u64 = 64;
/// Most steps of a stepped sweep: the shipped sweep has 264 (20 mHz apart).
pub const MAX_SWEEP_STEPS: u64 = 2000;
/// Longest dwell at one frequency, s: ten minutes is past the settling of any
/// lightly damped link (ζ = 0.006 at 1.5 Hz decays by e in 18 s).
pub const MAX_DWELL_S: f64 = 600.0;
/// Frequencies of a base excitation, Hz: a shaker's range. The lower end
/// keeps a period (and a stop phase) under 100 s.
pub const EXCITATION_HZ: (f64, f64) = (0.01, 1000.0);
/// Largest base displacement amplitude, m: an electrodynamic shaker's stroke
/// is a few centimetres (the shipped sine: 0.07 mm).
pub const MAX_BASE_AMPLITUDE_M: f64 = 0.05;
/// Largest constant base acceleration, m/s²: 10 g, beyond the link's strength.
pub const MAX_BASE_ACCELERATION_M_S2: f64 = 100.0;
/// Longest excitation file path, characters.
const MAX_PATH_CHARS: usize = 1024;
/// Most reference points per experiment.
const MAX_REFERENCE_POINTS: usize = 1000;

pub(super) fn name_length(c: &mut Checker, field: &str, name: &str) {
    let n = name.chars().count();
    if n > MAX_NAME_CHARS {
        c.problem(
            field,
            quoted(name),
            format!(
                "at most {MAX_NAME_CHARS} characters, has {n} (results are written to files named after it)"
            ),
        );
    }
}

/// The files of the output directory an experiment's results are written
/// to (as the headless runner names them): `NAME.svg`, `NAME_sensor.svg`
/// (sweeps), `NAME_time.svg`, and `NAME_kpK.csv` per gain (K as Rust prints
/// the number; the reference gain 0 included).
pub fn result_files(e: &Experiment) -> Vec<String> {
    let mut files = vec![format!("{}.svg", e.name), format!("{}_time.svg", e.name)];
    if e.kind == ExperimentKind::Sweep {
        files.push(format!("{}_sensor.svg", e.name));
    }
    let mut gains = e.kp.clone();
    if !gains.contains(&0.0) {
        gains.push(0.0);
    }
    files.extend(gains.iter().map(|kp| format!("{}_kp{kp}.csv", e.name)));
    files
}

/// Two experiments whose result files would have the same name: the later
/// would overwrite the earlier (an experiment `settling_time` and the
/// `settling` experiment's time plot `settling_time.svg`).
fn file_collisions(c: &mut Checker, p: &Profile) {
    let mut owner: HashMap<String, usize> = HashMap::new();
    for name in ["summary.json", "profile.toml"] {
        owner.insert(name.to_string(), usize::MAX);
    }
    for (i, e) in p.experiments.iter().enumerate() {
        if !is_file_stem(&e.name) || e.name.trim().is_empty() {
            continue;
        }
        for file in result_files(e) {
            match owner.get(&file) {
                Some(&j) if j != i && j != usize::MAX => {
                    c.problem(
                        format!("experiment[{i}].name"),
                        quoted(&e.name),
                        format!(
                            "a name whose result files differ from experiment[{j}]'s ({:?}): both would write \
                             {file}",
                            p.experiments[j].name
                        ),
                    );
                    break;
                }
                _ => {
                    owner.insert(file, i);
                }
            }
        }
    }
}

pub(super) fn experiments(c: &mut Checker, p: &Profile) {
    if p.experiments.len() > MAX_EXPERIMENTS {
        c.problem(
            "experiment",
            format!("{} experiments", p.experiments.len()),
            format!("at most {MAX_EXPERIMENTS} [[experiment]] tables (each runs at every gain)"),
        );
    }
    let mut seen: HashMap<&str, usize> = HashMap::new();
    for (i, e) in p.experiments.iter().enumerate().take(MAX_EXPERIMENTS) {
        let f = |k: &str| format!("experiment[{i}].{k}");
        if e.name.trim().is_empty() {
            c.problem(f("name"), quoted(&e.name), "a non-empty name (results are written under it)");
        } else if !is_file_stem(&e.name) {
            c.problem(f("name"), quoted(&e.name), FILE_STEM_RULE);
        } else if e.name.chars().count() > MAX_NAME_CHARS {
            name_length(c, &f("name"), &e.name);
        } else if let Some(first) = seen.get(e.name.as_str()) {
            c.problem(
                f("name"),
                quoted(&e.name),
                format!("unique: experiment[{first}] has this name already (results are written under it)"),
            );
        } else {
            seen.insert(&e.name, i);
        }
        if e.kp.is_empty() {
            c.problem(f("kp"), "[]", "a non-empty list of gains, each ≥ 0 V/V (0 runs without control)");
        }
        if e.kp.len() > MAX_GAINS {
            c.problem(
                f("kp"),
                format!("{} gains", e.kp.len()),
                format!("at most {MAX_GAINS} gains (the paper's longest list has 15; each gain is a run)"),
            );
        }
        for (j, &kp) in e.kp.iter().enumerate().take(MAX_GAINS) {
            super::chain::gain(c, format!("experiment[{i}].kp[{j}]"), kp);
            if let Some(first) = e.kp[..j].iter().position(|&k| k == kp) {
                c.problem(
                    format!("experiment[{i}].kp[{j}]"),
                    num(kp),
                    format!(
                        "a gain not already in the list (kp[{first}] is {}: each gain is one result)",
                        num(kp)
                    ),
                );
            }
        }
        excitation(c, i, &e.excitation, p.robot.as_ref());
        settling_parts(c, i, e);
        kind_parts(c, i, e);
        for (key, t) in [("excite_s", e.excite_s), ("record_s", e.record_s)] {
            if let Some(t) = t {
                c.up_to(f(key), t, MAX_PHASE_S, "s", "an hour is longer than any bench experiment here");
            }
        }
        if let Some(rate) = e.csv_rate_hz {
            let fs = p.controller.sample_rate_hz;
            c.positive(f("csv_rate_hz"), rate, "Hz");
            if rate > 0.0 && fs > 0.0 && fs.is_finite() && rate > fs {
                c.problem(
                    f("csv_rate_hz"),
                    num(rate),
                    format!(
                        "in (0, {}] Hz: the CSV is decimated from the loop, controller.sample_rate_hz = {} Hz",
                        num(fs),
                        num(fs)
                    ),
                );
            }
        }
    }
    file_collisions(c, p);
}

/// The criterion and the stop phases belong to settling experiments only: on
/// any other kind they would be silently ignored, so they are refused.
fn settling_parts(c: &mut Checker, i: usize, e: &Experiment) {
    let f = |k: &str| format!("experiment[{i}].{k}");
    let settling = e.kind == ExperimentKind::Settling;
    match (&e.criterion, settling) {
        (None, true) => c.problem(
            f("criterion"),
            "missing",
            "given for a settling experiment: criterion = { on = \"relative_tip\", band_m = 0.00035 } \
             or { on = \"sensor_voltage\", band_v = ... }",
        ),
        (Some(_), false) => {
            c.problem(f("criterion"), "given", "absent: only kind = \"settling\" uses a settling criterion")
        }
        // A laser displacement sensor resolves about 0.1 µm (the paper's band: 0.35 mm).
        (Some(SettlingCriterion::RelativeTip { band_m }), true) => {
            c.between(f("criterion.band_m"), *band_m, (1e-7, 0.1), "m", "a band a laser sensor resolves")
        }
        // A band under a microvolt is below any ADC's step; 100 V above any sensor reading.
        (Some(SettlingCriterion::SensorVoltage { band_v }), true) => {
            c.between(f("criterion.band_v"), *band_v, (1e-6, 100.0), "V", "a band the ADC resolves");
        }
        (None, false) => {}
    }
    if e.measure.is_some() && !matches!(e.kind, ExperimentKind::Sustained | ExperimentKind::Response) {
        c.problem(
            f("measure"),
            "given",
            "absent: only kind = \"sustained\" or \"response\" measures an amplitude (settling uses criterion)",
        );
    }
    if let Some(r) = &e.reference {
        if r.label.trim().is_empty() {
            c.problem(
                f("reference.label"),
                "\"\"",
                "a non-empty label naming the source, e.g. \"paper Fig 5 (s)\"",
            );
        }
        if r.points.len() > MAX_REFERENCE_POINTS {
            c.problem(
                f("reference.points"),
                format!("{} points", r.points.len()),
                format!("at most {MAX_REFERENCE_POINTS} [Kp, value] pairs"),
            );
        }
        for (j, p) in r.points.iter().enumerate().take(MAX_REFERENCE_POINTS) {
            if !(p[0].is_finite() && p[1].is_finite() && p[0] >= 0.0) {
                c.problem(
                    f(&format!("reference.points[{j}]")),
                    format!("[{}, {}]", num(p[0]), num(p[1])),
                    "[Kp, value] with Kp ≥ 0 and both finite",
                );
            }
        }
    }
    if let Some(n) = e.stop_phases {
        if settling {
            c.count(f("stop_phases"), n as u64, 1, Some(MAX_STOP_PHASES), "the shipped plans average 8");
        } else {
            c.problem(
                f("stop_phases"),
                n.to_string(),
                "absent: only kind = \"settling\" stops the excitation",
            );
        }
    }
}

fn excitation(c: &mut Checker, i: usize, x: &Excitation, robot: Option<&Robot>) {
    let f = |k: &str| format!("experiment[{i}].excitation.{k}");
    let needs_robot = |c: &mut Checker, kind: &str| {
        if robot.is_none() {
            c.problem(
                f("kind"),
                quoted(kind),
                "used with a [robot] table: add one, or use a shaker excitation (sine, stepped_sine, chirp, csv)",
            );
        }
    };
    match x {
        Excitation::Sine { frequency_hz, amplitude_m } => {
            excitation_hz(c, f("frequency_hz"), *frequency_hz);
            amplitude(c, f("amplitude_m"), *amplitude_m);
        }
        Excitation::SteppedSine {
            start_hz,
            stop_hz,
            steps,
            dwell_s,
            settle_s,
            amplitude_m,
            constant_acceleration_m_s2,
        } => {
            sweep(c, &f, (*start_hz, *stop_hz, *steps), *dwell_s, *settle_s);
            amplitude(c, f("amplitude_m"), *amplitude_m);
            if let Some(a) = constant_acceleration_m_s2 {
                c.up_to(
                    f("constant_acceleration_m_s2"),
                    *a,
                    MAX_BASE_ACCELERATION_M_S2,
                    "m/s²",
                    "10 g, beyond what the link survives",
                );
            }
        }
        Excitation::Chirp { start_hz, stop_hz, duration_s, amplitude_m } => {
            band(c, &f, *start_hz, *stop_hz);
            c.up_to(
                f("duration_s"),
                *duration_s,
                MAX_PHASE_S,
                "s",
                "an hour is longer than any bench experiment here",
            );
            amplitude(c, f("amplitude_m"), *amplitude_m);
        }
        Excitation::Csv { path } => file(c, &f, path),
        Excitation::JointMove { joint, angle_deg, velocity_deg_s } => {
            needs_robot(c, "joint_move");
            joint_move(c, &f, (*joint, *angle_deg, *velocity_deg_s), robot);
        }
        Excitation::RobotCircle { frequency_hz, radius_m_at_ref, ref_frequency_hz } => {
            needs_robot(c, "robot_circle");
            c.positive(f("frequency_hz"), *frequency_hz, "Hz");
            circle_frequency(c, f("frequency_hz"), *frequency_hz);
            circle_size(c, &f, *radius_m_at_ref, *ref_frequency_hz);
        }
        Excitation::RobotCircleSweep {
            start_hz,
            stop_hz,
            steps,
            dwell_s,
            settle_s,
            radius_m_at_ref,
            ref_frequency_hz,
        } => {
            needs_robot(c, "robot_circle_sweep");
            circle_frequency(c, f("start_hz"), *start_hz);
            circle_frequency(c, f("stop_hz"), *stop_hz);
            sweep(c, &f, (*start_hz, *stop_hz, *steps), *dwell_s, *settle_s);
            circle_size(c, &f, *radius_m_at_ref, *ref_frequency_hz);
        }
        Excitation::JointCsv { path } => {
            needs_robot(c, "joint_csv");
            file(c, &f, path);
        }
    }
}

fn excitation_hz(c: &mut Checker, field: String, f_hz: f64) {
    let (lo, hi) = EXCITATION_HZ;
    c.between(field, f_hz, (lo, hi), "Hz", "a shaker's frequency range");
}

fn amplitude(c: &mut Checker, field: String, a: f64) {
    c.up_to(field, a, MAX_BASE_AMPLITUDE_M, "m", "an electrodynamic shaker's stroke (shipped: 7.04e-5 m)");
}

/// The circle's radius law: the radius at the reference frequency is the
/// paper's 1.5 mm; half a metre is the size of the robot's workspace.
fn circle_size(c: &mut Checker, f: &dyn Fn(&str) -> String, radius_m_at_ref: f64, ref_frequency_hz: f64) {
    c.up_to(
        f("radius_m_at_ref"),
        radius_m_at_ref,
        0.5,
        "m",
        "a circle inside the iiwa's reach (shipped: 0.0015 m)",
    );
    let (lo, hi) = EXCITATION_HZ;
    c.between(
        f("ref_frequency_hz"),
        ref_frequency_hz,
        (lo, hi),
        "Hz",
        "a reference frequency of the radius law",
    );
}

fn band(c: &mut Checker, f: &dyn Fn(&str) -> String, start_hz: f64, stop_hz: f64) {
    excitation_hz(c, f("start_hz"), start_hz);
    excitation_hz(c, f("stop_hz"), stop_hz);
    if start_hz > 0.0 && stop_hz.is_finite() && stop_hz <= start_hz {
        c.problem(f("stop_hz"), num(stop_hz), format!("> start_hz = {} Hz", num(start_hz)));
    }
}

/// A stepped range `(start_hz, stop_hz, steps)`, each step held `dwell_s` with
/// the first `settle_s` discarded.
fn sweep(c: &mut Checker, f: &dyn Fn(&str) -> String, range: (f64, f64, usize), dwell_s: f64, settle_s: f64) {
    let (start_hz, stop_hz, steps) = range;
    band(c, f, start_hz, stop_hz);
    c.count(f("steps"), steps as u64, 2, Some(MAX_SWEEP_STEPS), "the shipped sweep has 264");
    c.between(f("settle_s"), settle_s, (0.0, MAX_DWELL_S), "s", "");
    c.up_to(f("dwell_s"), dwell_s, MAX_DWELL_S, "s", "ten minutes at one frequency is past any settling");
    if settle_s >= 0.0 && dwell_s > 0.0 && dwell_s <= settle_s {
        c.problem(
            f("dwell_s"),
            num(dwell_s),
            format!("> settle_s = {} s (something must be left to measure)", num(settle_s)),
        );
    }
}

fn file(c: &mut Checker, f: &dyn Fn(&str) -> String, path: &str) {
    if path.trim().is_empty() {
        c.problem(f("path"), quoted(path), "a CSV file, relative to the profile's directory");
    } else if path.chars().count() > MAX_PATH_CHARS || path.chars().any(char::is_control) {
        c.problem(
            f("path"),
            quoted(path),
            format!("a file path of at most {MAX_PATH_CHARS} characters, without control characters"),
        );
    }
}

/// Slowest joint move a plan may ask for. Zero is meaningless, and a move
/// at a subnormal velocity once passed validation with an infinite duration.
const MIN_JOINT_VELOCITY_DEG_S: f64 = 0.01;

fn joint_move(c: &mut Checker, f: &dyn Fn(&str) -> String, mv: (usize, f64, f64), robot: Option<&Robot>) {
    let (joint, angle_deg, velocity_deg_s) = mv;
    if !(1..=7).contains(&joint) {
        c.count(f("joint"), joint as u64, 1, Some(7), "joints are numbered as in Table 1");
        return;
    }
    let j = joint - 1;
    let vmax = JOINT_MAX_VELOCITY_DEG_S[j];
    c.within(
        f("velocity_deg_s"),
        velocity_deg_s,
        Interval { lo: End::Closed(MIN_JOINT_VELOCITY_DEG_S), hi: End::Closed(vmax), unit: "deg/s" },
        &format!(
            "from {MIN_JOINT_VELOCITY_DEG_S} deg/s (slower moves excite nothing and last for ever) to the \
             maximum velocity of joint {joint} (Table 1)"
        ),
    );
    if !(angle_deg != 0.0 && angle_deg.is_finite()) {
        c.problem(f("angle_deg"), num(angle_deg), "≠ 0 deg and finite");
        return;
    }
    let rom = JOINT_ROM_DEG[j];
    if let Some(start) = robot.and_then(|r| r.mount_joints_deg.get(j)).copied() {
        let end = start + angle_deg;
        if start.abs() <= rom && end.abs() > rom {
            c.problem(
                f("angle_deg"),
                num(angle_deg),
                format!(
                    "in [{}, {}] deg: from robot.mount_joints_deg[{j}] = {} deg, joint {joint} must stay within \
                     ±{} deg (Table 1)",
                    num(-rom - start),
                    num(rom - start),
                    num(start),
                    num(rom)
                ),
            );
        }
    }
}

/// What a name that becomes part of a file name may contain.
pub(super) const FILE_STEM_RULE: &str =
    "letters, digits, '_', '-' and '.', not starting with '.' (results are written to files named after it)";

/// A name safe to use as (part of) a file name in the output directory.
pub(super) fn is_file_stem(name: &str) -> bool {
    !name.starts_with('.')
        && name.chars().all(|ch| ch.is_ascii_alphanumeric() || matches!(ch, '_' | '-' | '.'))
}

/// Most points a sweep may insert after its grid (`max_points − steps`).
const MAX_INSERTED_POINTS: u64 = 1000;

/// Each kind of experiment takes certain excitations, and ignores some
/// timings: a value that would be ignored is refused, not dropped.
fn kind_parts(c: &mut Checker, i: usize, e: &Experiment) {
    let f = |k: &str| format!("experiment[{i}].{k}");
    let sine = matches!(e.excitation, Excitation::Sine { .. });
    let stepped =
        matches!(e.excitation, Excitation::SteppedSine { .. } | Excitation::RobotCircleSweep { .. });
    match e.kind {
        ExperimentKind::Sweep => {
            if !stepped {
                c.problem(
                    f("excitation.kind"),
                    excitation_kind(&e.excitation),
                    "\"stepped_sine\" or \"robot_circle_sweep\": a sweep measures one FRF point per step",
                );
            }
            let steps = match e.excitation {
                Excitation::SteppedSine { steps, .. } | Excitation::RobotCircleSweep { steps, .. } => steps,
                _ => 0,
            };
            if let Some(n) = e.max_points {
                c.count(
                    f("max_points"),
                    n as u64,
                    steps as u64,
                    Some(steps as u64 + MAX_INSERTED_POINTS),
                    "the grid's steps plus what the sweep may insert around the peak",
                );
            }
            // An inserted step starts from rest and fades in over settle_s:
            // with settle_s = 0 the first one inserted stopped the run (exit 1).
            let inserts = e.max_points.is_none_or(|n| n > steps);
            if let Excitation::SteppedSine { settle_s, .. } = e.excitation {
                if inserts && settle_s == 0.0 {
                    c.problem(
                        f("excitation.settle_s"),
                        num(settle_s),
                        format!(
                            "> 0 while the sweep may insert steps (max_points {} > steps = {steps}): each starts \
                             from rest and fades in over settle_s; or set max_points = {steps}",
                            e.max_points.map_or_else(|| format!("default {}", steps + crate::headless::cases::DEFAULT_REFINE_POINTS), |n| n.to_string())
                        ),
                    );
                }
            }
            for (key, v) in [("excite_s", e.excite_s), ("record_s", e.record_s)] {
                if let Some(v) = v {
                    c.problem(
                        f(key),
                        num(v),
                        "absent: a sweep's timing is its excitation's steps × dwell_s (settle_s discarded)",
                    );
                }
            }
        }
        ExperimentKind::Settling if !sine => {
            if let Some(n) = e.stop_phases {
                c.problem(
                    f("stop_phases"),
                    n.to_string(),
                    "absent: only a sine excitation is stopped at a phase",
                );
            }
            if let Some(v) = e.excite_s {
                c.problem(f("excite_s"), num(v), "absent: a motion that ends by itself sets its own length");
            }
            if stepped || matches!(e.excitation, Excitation::RobotCircle { .. }) {
                c.problem(
                    f("excitation.kind"),
                    excitation_kind(&e.excitation),
                    "\"sine\" (stopped at a phase) or a motion that ends by itself \
                     (\"joint_move\", \"joint_csv\", \"csv\", \"chirp\")",
                );
            }
        }
        _ if e.max_points.is_some() => c.problem(
            f("max_points"),
            e.max_points.unwrap_or(0).to_string(),
            "absent: only kind = \"sweep\" inserts points",
        ),
        ExperimentKind::Sustained | ExperimentKind::Response if stepped => c.problem(
            f("excitation.kind"),
            excitation_kind(&e.excitation),
            "a single-frequency or recorded motion: a stepped one belongs in kind = \"sweep\"",
        ),
        _ => {}
    }
}

fn excitation_kind(x: &Excitation) -> String {
    format!("\"{}\"", x.kind_name())
}

/// The robot's circles are only defined over the paper's measured range.
fn circle_frequency(c: &mut Checker, field: String, f_hz: f64) {
    if f_hz.is_finite() && f_hz > 0.0 && crate::robot::check_circle_frequency(f_hz).is_err() {
        let (lo, hi) = crate::robot::CIRCLE_FREQUENCY_RANGE_HZ;
        c.problem(
            field,
            num(f_hz),
            format!("in [{lo}, {hi}] Hz: the robot's measured excitation range (section 3.1)"),
        );
    }
}
