//! What a plan will cost, worked out from the profile (and the recordings it
//! names) before anything runs: control ticks, peak memory and bytes of
//! output, against caps sized for a Raspberry Pi 3 B+ (1 GB of RAM, an SD
//! card). A plan above a cap is refused as bad input (exit 2) with the
//! figures; `--allow-ticks`, `--allow-memory-mb` and `--allow-output-mb` raise
//! the cap they name.
//!
//! Every figure is an upper estimate from the structure of the run
//! ([`super::plan_cases`], the procedures' own timing, what each part keeps
//! in memory), not a measurement; `tests/bad_profiles.rs` checks the ticks
//! and the output bytes against a real run. On the shipped profiles (release
//! build, 2 workers) the tick estimate equals the run's count to three
//! figures, and the memory and output estimates are above what
//! `/usr/bin/time` and `du` measure (kuka_circle: 121 MB estimated, 105 MB
//! resident; bench_shaker: 35.7 MB of output estimated, 18.7 MB written).
//!
//! Ticks of a case: `⌈T · fs⌉ + 1` for a case of `T` simulated seconds at the
//! loop rate `fs`, where `T` is
//! - settling on a sine: the stop instant (first time at or after `excite_s`
//!   with the stop phase, [`crate::experiment::settling::stop_time`]) plus `record_s`;
//! - settling on a motion that ends by itself: its length plus `record_s`;
//! - sustained and response: `excite_s + record_s`;
//! - sweep: `max_points · dwell_s` (the grid and every step the refinement
//!   may insert around the peak).
//!
//! Memory (bytes) is the sum of
//! - [`BASE_BYTES`]: the program, the model, the allocator's slack;
//! - [`WORKER_BYTES`] per worker thread (stack, bench, CSV buffer);
//! - [`CASE_BYTES`] per case (its plot trace: two min/max decimators of
//!   [`super::cases::TRACE_COLUMNS`] columns, allocated at once and kept to
//!   the end),
//!   plus [`FRF_POINT_BYTES`] per sweep step (result and summary);
//! - robot motions, generated in order (`robot::base`): each experiment's
//!   motion keeps at most [`crate::robot::base::CACHED_SAMPLES`] accelerations
//!   of [`ROBOT_CACHED_BYTES_PER_SAMPLE`] at
//!   [`crate::robot::base::BASE_SAMPLE_RATE_HZ`], shared by its cases, and
//!   each running case a window of [`ROBOT_PLAYER_BYTES`];
//! - recordings: a shaker CSV is parsed by each running case ([`CSV_ROW_BYTES`]
//!   per row, times the workers) and read once more whole as text; a joints
//!   CSV is read as text, parsed ([`JOINT_ROW_BYTES`] per row) and resampled
//!   into a robot motion as above.
//!
//! Robot motion samples: every robot experiment's motion is generated once
//! over its whole length at [`crate::robot::base::BASE_SAMPLE_RATE_HZ`]
//! (a joints recording: its own span, however short its cases), capped by
//! [`MAX_MOTION_SAMPLES`] so that a recording whose rows are far apart is
//! refused before its motion is generated.
//!
//! Output (bytes): the time-series CSVs (rows at the CSV rate, at most
//! [`CSV_ROW_MAX_BYTES`] each: nine numbers of up to 24 characters and their
//! separators), `summary.json` and `profile.toml`, and the plots (each at most
//! [`PLOT_BYTES`] plus [`PLOT_POINT_BYTES`] per point).

use std::path::Path;

use serde::Serialize;

use super::cases::{
    plan_cases, CaseKind, DEFAULT_RECORD_S, DEFAULT_SETTLING_EXCITE_S, DEFAULT_SUSTAINED_EXCITE_S,
};
use super::cases::{DEFAULT_REFINE_POINTS, DEFAULT_STOP_PHASES, TRACE_COLUMNS};
use crate::profile::{Excitation, ExperimentKind, Profile};
use crate::robot::base::BASE_SAMPLE_RATE_HZ;

const MB: u64 = 1 << 20;

/// The program, the model and the allocator's slack, bytes (`bench_shaker`
/// runs in 6.7 MB of resident memory in all).
pub const BASE_BYTES: u64 = 16 * MB;
/// Per worker: a thread's stack (2 MB reserved), its bench and loop, a CSV
/// writer's buffer.
pub const WORKER_BYTES: u64 = 2 * MB;
/// Per case: the plot trace (tip and sensor decimators, one column summary
/// per column, with room for the cell's tag), the outcome and its JSON
/// value, the result row.
pub const CASE_BYTES: u64 =
    (2 * TRACE_COLUMNS * (std::mem::size_of::<crate::report::decimate::Column>() + 8)) as u64 + 4096;
/// Points a trace gives its time plot: up to four per column (first, min,
/// max, last) for each of its two series.
const TRACE_PLOT_POINTS: u64 = (2 * 4 * TRACE_COLUMNS) as u64;
/// Per sweep step of a case: the point in the result, in the summary row and
/// as pretty-printed JSON.
pub const FRF_POINT_BYTES: u64 = 512;
/// Per cached 1 kHz sample of a robot motion: its acceleration.
pub const ROBOT_CACHED_BYTES_PER_SAMPLE: u64 = 8;
/// Per running case of a robot motion: the window it integrates (1024
/// samples of joint angles, flange position and axis, displacement, velocity
/// and acceleration, 128 B each) and the generator's saved state.
pub const ROBOT_PLAYER_BYTES: u64 = 1024 * 128 + 4096;
/// Per row of a shaker CSV: time, displacement, spline second derivative,
/// and the two scratch rows of the spline solve.
pub const CSV_ROW_BYTES: u64 = 40;
/// Per row of a joints CSV, at the peak of reading and resampling it: the
/// parsed rows (the time and seven angles, 64 B, in vectors that may be
/// twice their length while they grow: 128 B), the times from the first row
/// (8 B) and the seven natural splines through them (knot times, values and
/// second derivatives: 7 × 24 B), with one joint's column and the spline
/// solve's two scratch rows (24 B) while each is built: 128 + 8 + 168 + 24.
/// The text itself is counted apart (its size in bytes).
pub const JOINT_ROW_BYTES: u64 = 128 + 8 + 7 * 24 + 24;
/// Robot motion samples a plan may generate ([`crate::robot::base::BASE_SAMPLE_RATE_HZ`]
/// samples per second of motion, each through the inverse kinematics and
/// checked against Table 1, on one thread and not stopped by a signal): ten
/// hours of motion, a minute or two of generation on a Raspberry Pi 3 B+.
/// `--allow-ticks N` raises it in proportion (`N / MAX_TICKS`). A recording's
/// own span sets it, so a joints CSV whose rows are 10⁵ s apart is refused
/// here, before its motion is generated.
pub const MAX_MOTION_SAMPLES: u64 = 36_000_000;

/// The motion-sample cap under `caps` ([`MAX_MOTION_SAMPLES`], raised with the ticks cap).
fn motion_cap(caps: &CostCaps) -> u64 {
    let scale = (caps.control_ticks as f64 / MAX_TICKS as f64).max(1.0);
    count(MAX_MOTION_SAMPLES as f64 * scale)
}
/// At most per CSV row written: nine numbers of up to 24 characters
/// (`-1.2345678901234567e-300`), eight commas and a newline.
pub const CSV_ROW_MAX_BYTES: u64 = 9 * 24 + 9;
/// A plot without its data: axes, ticks, legend, title.
pub const PLOT_BYTES: u64 = 64 * 1024;
/// Per point drawn in a plot (an SVG path segment with two coordinates).
pub const PLOT_POINT_BYTES: u64 = 48;
/// `summary.json` and `profile.toml` without their rows.
pub const FIXED_OUTPUT_BYTES: u64 = 64 * 1024;
/// Per result row of `summary.json` (pretty-printed), and per FRF point.
pub const SUMMARY_ROW_BYTES: u64 = 2048;
pub const SUMMARY_POINT_BYTES: u64 = 400;

/// Control ticks a plan may take. A Raspberry Pi 3 B+ core (Cortex-A53,
/// 1.4 GHz) runs the loop about ten times slower than the 15 M ticks/s
/// measured on this project's machine (benches/README.md), so the four cores
/// do about 6 M ticks/s: 2·10¹⁰ ticks is about an hour on all four, under
/// four hours on one. The longest shipped plan takes 5·10⁷.
pub const MAX_TICKS: u64 = 20_000_000_000;
/// Peak memory a plan may take: a quarter of the Pi 3 B+'s 1 GB, which leaves
/// the system and a desktop their share and never pushes the Pi into swap on
/// its SD card (the largest shipped plan: about 110 MB).
pub const MAX_MEMORY_BYTES: u64 = 256 * MB;
/// Output a plan may write: SD cards of 8 to 32 GB write at about 10 MB/s, so
/// 1 GB is under two minutes of writing and leaves the card usable (the
/// largest shipped plan writes about 20 MB).
pub const MAX_OUTPUT_BYTES: u64 = 1024 * MB;

/// A recording named by an experiment, as read before the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Recording {
    /// Data rows.
    pub rows: usize,
    /// Last row's time minus the first's, s.
    pub span_s: f64,
    /// Size of the file, bytes.
    pub file_bytes: u64,
}

/// The estimate of a plan.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanCost {
    pub cases: usize,
    /// Worker threads the estimate assumes.
    pub jobs: usize,
    pub simulated_s: f64,
    pub control_ticks: u64,
    /// Robot motion samples generated before and while the cases run (each
    /// experiment's motion once, at 1 kHz over its whole length).
    pub motion_samples: u64,
    pub peak_memory_bytes: u64,
    pub output_bytes: u64,
}

/// The caps a plan is held to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CostCaps {
    pub control_ticks: u64,
    pub memory_bytes: u64,
    pub output_bytes: u64,
}

impl Default for CostCaps {
    /// The Raspberry Pi 3 B+ caps ([`MAX_TICKS`], [`MAX_MEMORY_BYTES`], [`MAX_OUTPUT_BYTES`]).
    fn default() -> Self {
        Self { control_ticks: MAX_TICKS, memory_bytes: MAX_MEMORY_BYTES, output_bytes: MAX_OUTPUT_BYTES }
    }
}

/// A plan above its caps: every estimate over, with the flag that allows it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}", over_message(.cost, .over))]
pub struct OverCost {
    pub cost: PlanCost,
    /// (what, estimate, cap, flag) per exceeded cap.
    pub over: Vec<(&'static str, String, String, &'static str)>,
}

fn over_message(cost: &PlanCost, over: &[(&'static str, String, String, &'static str)]) -> String {
    let mut s = format!(
        "the plan is too large for a Raspberry Pi 3 B+ ({} cases, {} s simulated):",
        cost.cases,
        round(cost.simulated_s)
    );
    for (what, est, cap, flag) in over {
        s.push_str(&format!("\n  {what}: estimated {est}, cap {cap} (raise it with {flag})"));
    }
    s.push_str(
        "\n  shorten the plan (fewer gains, stop phases or steps; shorter excite_s, record_s, dwell_s)",
    );
    s
}

fn round(v: f64) -> String {
    if v >= 100.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.3}")
    }
}

/// Bytes as `12.3 MB` (MiB, as the caps are given).
pub fn mb(bytes: u64) -> String {
    format!("{:.1} MB", bytes as f64 / MB as f64)
}

/// A tick count as `1.50e7`.
pub fn ticks(n: u64) -> String {
    format!("{:.2e}", n as f64)
}

impl PlanCost {
    /// Every cap this estimate exceeds, or `Ok`.
    pub fn check(&self, caps: &CostCaps) -> Result<(), OverCost> {
        let mut over = Vec::new();
        if self.control_ticks > caps.control_ticks {
            over.push((
                "control ticks",
                ticks(self.control_ticks),
                ticks(caps.control_ticks),
                "--allow-ticks N",
            ));
        }
        // The motion samples share the ticks cap and its flag.
        if self.motion_samples > motion_cap(caps) {
            over.push((
                "robot motion samples",
                ticks(self.motion_samples),
                ticks(motion_cap(caps)),
                "--allow-ticks N",
            ));
        }
        if self.peak_memory_bytes > caps.memory_bytes {
            over.push((
                "peak memory",
                mb(self.peak_memory_bytes),
                mb(caps.memory_bytes),
                "--allow-memory-mb N",
            ));
        }
        if self.output_bytes > caps.output_bytes {
            over.push(("output", mb(self.output_bytes), mb(caps.output_bytes), "--allow-output-mb N"));
        }
        if over.is_empty() {
            Ok(())
        } else {
            Err(OverCost { cost: self.clone(), over })
        }
    }
}

/// How long one case of experiment `e` runs, s (module docs); `recording`
/// is the file its excitation names, if any.
pub(crate) fn case_seconds(
    profile: &Profile,
    index: usize,
    kind: &CaseKind,
    recording: Option<&Recording>,
) -> f64 {
    let e = &profile.experiments[index];
    let record_s = e.record_s.unwrap_or(DEFAULT_RECORD_S);
    match kind {
        CaseKind::Settling { phase_rad, .. } => match (&e.excitation, phase_rad) {
            (Excitation::Sine { frequency_hz, .. }, Some(phase)) => {
                let excite_s = e.excite_s.unwrap_or(DEFAULT_SETTLING_EXCITE_S);
                crate::experiment::settling::stop_time(*frequency_hz, excite_s, *phase) + record_s
            }
            _ => motion_seconds(profile, &e.excitation, recording) + record_s,
        },
        CaseKind::Sustained => e.excite_s.unwrap_or(DEFAULT_SUSTAINED_EXCITE_S) + record_s,
        CaseKind::Sweep => match e.excitation {
            Excitation::SteppedSine { steps, dwell_s, .. }
            | Excitation::RobotCircleSweep { steps, dwell_s, .. } => sweep_points(e, steps) as f64 * dwell_s,
            _ => 0.0,
        },
    }
}

/// Most FRF points a sweep measures: its grid and every step it may insert.
fn sweep_points(e: &crate::profile::Experiment, steps: usize) -> usize {
    e.max_points.unwrap_or(steps.saturating_add(DEFAULT_REFINE_POINTS)).max(steps)
}

/// Length of a motion that ends by itself, s (0 for one that does not).
fn motion_seconds(profile: &Profile, x: &Excitation, recording: Option<&Recording>) -> f64 {
    match x {
        Excitation::Chirp { duration_s, .. } => *duration_s,
        Excitation::Csv { .. } | Excitation::JointCsv { .. } => recording.map_or(0.0, |r| r.span_s),
        Excitation::JointMove { angle_deg, velocity_deg_s, .. } => {
            // A trapezoid lasts d/v + v/a; a triangular one 2√(d/a), which is less.
            let a = profile.robot.as_ref().map_or(f64::INFINITY, |r| r.joint_acceleration_deg_s2);
            angle_deg.abs() / velocity_deg_s + velocity_deg_s / a + 0.01
        }
        _ => 0.0,
    }
}

/// Seconds of robot motion experiment `index` precomputes, or 0 for a shaker.
fn robot_motion_seconds(profile: &Profile, index: usize, recording: Option<&Recording>) -> f64 {
    let e = &profile.experiments[index];
    let record_s = e.record_s.unwrap_or(DEFAULT_RECORD_S);
    match &e.excitation {
        // The runner asks for the whole case plus a second; the circle fades
        // out over two periods after it.
        Excitation::RobotCircle { frequency_hz, .. } => {
            let excite_s = e.excite_s.unwrap_or(DEFAULT_SUSTAINED_EXCITE_S);
            excite_s + record_s + 1.0 + 2.0 / frequency_hz
        }
        Excitation::RobotCircleSweep { steps, dwell_s, stop_hz, start_hz, .. } => {
            *steps as f64 * dwell_s + 2.0 / start_hz.min(*stop_hz)
        }
        x @ (Excitation::JointMove { .. } | Excitation::JointCsv { .. }) => {
            motion_seconds(profile, x, recording)
        }
        _ => 0.0,
    }
}

/// Upper bound of `⌈x⌉` as a count, saturating: the estimate of an absurd
/// plan stays a number, and a non-finite one counts as the largest.
fn count(x: f64) -> u64 {
    if x <= 0.0 {
        0
    } else if x.is_finite() {
        x.ceil().min(u64::MAX as f64) as u64
    } else {
        u64::MAX
    }
}

/// The cost of running `profile`'s plan on `jobs` workers; `recordings[i]`
/// describes the file experiment `i` names (if it names one).
pub fn estimate(profile: &Profile, recordings: &[Option<Recording>], jobs: usize) -> PlanCost {
    let recording = |i: usize| recordings.get(i).copied().flatten();
    let fs = profile.controller.sample_rate_hz;
    let cases = plan_cases(profile);
    let jobs = jobs.clamp(1, cases.len().max(1));
    let mut simulated_s = 0.0;
    let mut control_ticks: u64 = 0;
    let mut output: u64 = FIXED_OUTPUT_BYTES;
    let mut memory: u64 = BASE_BYTES.saturating_add(WORKER_BYTES.saturating_mul(jobs as u64));
    let mut motion_samples: u64 = 0;
    for case in &cases {
        let rec = recording(case.experiment);
        let t = case_seconds(profile, case.experiment, &case.kind, rec.as_ref());
        simulated_s += t;
        control_ticks = control_ticks.saturating_add(count(t * fs).saturating_add(1));
        memory = memory.saturating_add(CASE_BYTES);
        if let Some(rate) = case.csv_rate_hz {
            let every = (fs / rate).round().max(1.0);
            let rows = count(t * fs / every).saturating_add(2);
            output = output.saturating_add(rows.saturating_mul(CSV_ROW_MAX_BYTES)).saturating_add(512);
        }
    }
    for (i, e) in profile.experiments.iter().enumerate() {
        let rec = recording(i);
        let gains = e.kp.len() as u64 + u64::from(!e.kp.contains(&0.0));
        let steps = match e.excitation {
            Excitation::SteppedSine { steps, .. } | Excitation::RobotCircleSweep { steps, .. }
                if e.kind == ExperimentKind::Sweep =>
            {
                sweep_points(e, steps) as u64
            }
            _ => 0,
        };
        let points = gains.saturating_mul(steps);
        memory = memory.saturating_add(points.saturating_mul(FRF_POINT_BYTES));
        output = output
            .saturating_add(gains.saturating_mul(SUMMARY_ROW_BYTES))
            .saturating_add(points.saturating_mul(SUMMARY_POINT_BYTES));
        // The result plot (two for a sweep: tip and sensor, with the
        // analytical curves) and the time plot from one bounded trace.
        let plots = if e.kind == ExperimentKind::Sweep { 2 } else { 1 };
        let per_plot = PLOT_BYTES + PLOT_POINT_BYTES * (points.max(gains) * 2 + 2000);
        output = output
            .saturating_add(per_plot.saturating_mul(plots))
            .saturating_add(PLOT_BYTES + PLOT_POINT_BYTES * TRACE_PLOT_POINTS);
        let robot_s = robot_motion_seconds(profile, i, rec.as_ref());
        if robot_s > 0.0 {
            motion_samples = motion_samples.saturating_add(count(robot_s * BASE_SAMPLE_RATE_HZ));
            let cached = count(robot_s * BASE_SAMPLE_RATE_HZ)
                .saturating_add(16)
                .min(crate::robot::base::CACHED_SAMPLES as u64);
            memory = memory
                .saturating_add(cached.saturating_mul(ROBOT_CACHED_BYTES_PER_SAMPLE))
                .saturating_add((jobs as u64).saturating_mul(ROBOT_PLAYER_BYTES));
        }
        if let Some(r) = rec {
            let rows = r.rows as u64;
            memory = memory.saturating_add(r.file_bytes);
            memory = match e.excitation {
                Excitation::Csv { .. } => {
                    let running = (jobs as u64).min(gains.saturating_mul(stop_phases(e)));
                    memory.saturating_add(rows.saturating_mul(CSV_ROW_BYTES).saturating_mul(running))
                }
                _ => memory.saturating_add(rows.saturating_mul(JOINT_ROW_BYTES)),
            };
        }
    }
    PlanCost {
        cases: cases.len(),
        jobs,
        simulated_s,
        control_ticks,
        motion_samples,
        peak_memory_bytes: memory,
        output_bytes: output,
    }
}

fn stop_phases(e: &crate::profile::Experiment) -> u64 {
    match (e.kind, &e.excitation) {
        (ExperimentKind::Settling, Excitation::Sine { .. }) => {
            e.stop_phases.unwrap_or(DEFAULT_STOP_PHASES) as u64
        }
        _ => 1,
    }
}

/// [`read_recordings`] then [`estimate`]: the cost of running `profile`
/// (found at `base_dir`) on `jobs` workers.
pub fn plan_cost(profile: &Profile, base_dir: &Path, jobs: usize) -> Result<PlanCost, super::HeadlessError> {
    let recordings = read_recordings(profile, base_dir)
        .map_err(|(experiment, message)| super::HeadlessError::Input { experiment, message })?;
    Ok(estimate(profile, &recordings, jobs))
}

/// The recordings `profile`'s experiments name (relative to `base_dir`),
/// read and checked, with what the estimate needs of each. A recording is
/// also refused when two of its rows are closer than the control period: the
/// loop could not follow it, and its spline would ring between the rows.
pub fn read_recordings(
    profile: &Profile,
    base_dir: &Path,
) -> Result<Vec<Option<Recording>>, (String, String)> {
    let period = 1.0 / profile.controller.sample_rate_hz;
    let mut out = Vec::with_capacity(profile.experiments.len());
    for e in &profile.experiments {
        let fail = |m: String| (e.name.clone(), m);
        let rec = match &e.excitation {
            Excitation::Csv { path } => {
                let full = base_dir.join(path);
                let m = crate::excitation::CsvMotion::from_file(&full).map_err(|x| fail(x.to_string()))?;
                let (at, gap) = m.closest_rows();
                spacing(&full, at, gap, period).map_err(fail)?;
                Some(Recording { rows: m.len(), span_s: m.span_s(), file_bytes: file_bytes(&full) })
            }
            Excitation::JointCsv { path } => {
                let full = base_dir.join(path);
                let s = crate::robot::joints_csv::read_joints_csv(&full).map_err(|x| fail(x.to_string()))?;
                let t = &s.times_s;
                let (at, gap) = (1..t.len())
                    .map(|k| (k, t[k] - t[k - 1]))
                    .fold((0, f64::INFINITY), |best, x| if x.1 < best.1 { x } else { best });
                spacing(&full, at, gap, period).map_err(fail)?;
                let span_s = t[t.len() - 1] - t[0];
                Some(Recording { rows: t.len(), span_s, file_bytes: file_bytes(&full) })
            }
            _ => None,
        };
        out.push(rec);
    }
    Ok(out)
}

fn file_bytes(path: &Path) -> u64 {
    if let Some(text) = crate::profile::builtin::file(path) {
        return text.len() as u64;
    }
    std::fs::metadata(path).map_or(0, |m| m.len())
}

/// Rows `at − 1` and `at` (0-based data rows) are `gap` seconds apart.
fn spacing(path: &Path, at: usize, gap: f64, period: f64) -> Result<(), String> {
    // A relative slack of 10⁻⁹ lets a recording at exactly the loop rate
    // through despite the decimal times' rounding.
    if gap < period * (1.0 - 1e-9) {
        return Err(format!(
            "{}: data rows {} and {} are {} s apart, closer than the control period {} s \
             (controller.sample_rate_hz): resample the recording to at most the loop rate",
            path.display(),
            at,
            at + 1,
            crate::profile::validate::display_number(gap),
            crate::profile::validate::display_number(period)
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn profile() -> Profile {
        toml::from_str(include_str!("../../tests/fixtures/reference_bench.toml")).expect("parses")
    }

    fn sustained(excite_s: f64, record_s: f64, kp: Vec<f64>) -> crate::profile::Experiment {
        toml::from_str(&format!(
            "name = \"d\"\nkind = \"sustained\"\nkp = {kp:?}\nexcite_s = {excite_s}\nrecord_s = {record_s}\n\
             excitation = {{ kind = \"sine\", frequency_hz = 3.59, amplitude_m = 0.002 }}\n"
        ))
        .expect("experiment parses")
    }

    #[test]
    fn sustained_ticks_by_hand() {
        // Kp 0 (the reference) and 120: two cases of 10 + 5 s at the
        // fixture's 1000 Hz: 2 × (15 000 + 1) ticks.
        let mut p = profile();
        p.experiments = vec![sustained(10.0, 5.0, vec![0.0, 120.0])];
        let c = estimate(&p, &[None], 2);
        assert_eq!(c.cases, 2);
        assert_eq!(c.control_ticks, 2 * 15_001);
        assert!((c.simulated_s - 30.0).abs() < 1e-12);
        // Kp 120 alone still runs the Kp 0 reference.
        p.experiments = vec![sustained(10.0, 5.0, vec![120.0])];
        assert_eq!(estimate(&p, &[None], 2).cases, 2);
    }

    #[test]
    fn settling_on_a_sine_stops_at_the_phase_after_excite_s() {
        // 3.59 Hz, excite 10 s, 4 phases: the stop is the first instant ≥ 10 s
        // at phase k/4 of a period: n = ⌈35.9 − k/4⌉ = 36, so t = (36 + k/4)/3.59.
        let mut p = profile();
        let mut e = sustained(10.0, 30.0, vec![0.0]);
        e.kind = ExperimentKind::Settling;
        e.stop_phases = Some(4);
        p.experiments = vec![e];
        let c = estimate(&p, &[None], 1);
        let by_hand: f64 = (0..4).map(|k| (36.0 + k as f64 / 4.0) / 3.59 + 30.0).sum();
        assert!((c.simulated_s - by_hand).abs() < 1e-9, "{} vs {by_hand}", c.simulated_s);
        let ticks: u64 =
            (0..4).map(|k| ((((36.0 + k as f64 / 4.0) / 3.59) + 30.0) * 1000.0).ceil() as u64 + 1).sum();
        assert_eq!(c.control_ticks, ticks);
    }

    #[test]
    fn the_caps_refuse_what_the_issue_found() {
        // stop_phases = 10⁶ on a 70 s settling case: 7·10⁷ s simulated,
        // 7·10¹⁰ ticks at 1000 Hz, and 10⁶ traces of 98 kB: 98 GB.
        let mut p = profile();
        let mut e = sustained(40.0, 30.0, vec![0.0]);
        e.kind = ExperimentKind::Settling;
        e.stop_phases = Some(1_000_000);
        p.experiments = vec![e];
        let c = estimate(&p, &[None], 4);
        assert!(c.control_ticks > 7e10 as u64, "{c:?}");
        assert!(c.peak_memory_bytes > 90_000_000_000, "{c:?}");
        let err = c.check(&CostCaps::default()).expect_err("over the caps");
        let text = err.to_string();
        for needle in ["control ticks: estimated", "--allow-ticks N", "peak memory", "--allow-memory-mb N"] {
            assert!(text.contains(needle), "{text}");
        }
        // A joints recording of two rows 10⁹ s apart: 10¹² samples of robot motion.
        let rec = Recording { rows: 2, span_s: 1e9, file_bytes: 100 };
        let mut p = profile();
        p.robot = Some(crate::profile::Robot {
            model: "kuka_iiwa7_r800".into(),
            mount_joints_deg: vec![0.0, 30.0, 0.0, -60.0, 0.0, 90.0, 0.0],
            bending_axis_flange: [1.0, 0.0, 0.0],
            joint_acceleration_deg_s2: 500.0,
        });
        let mut e = sustained(1.0, 1.0, vec![0.0]);
        e.excitation = Excitation::JointCsv { path: "x.csv".into() };
        e.excite_s = None;
        e.kind = ExperimentKind::Settling;
        e.criterion = Some(crate::profile::SettlingCriterion::SensorVoltage { band_v: 0.01 });
        p.experiments = vec![e];
        let c = estimate(&p, &[Some(rec)], 1);
        // The motion streams, so memory stays small; the ticks refuse it.
        assert!(c.control_ticks >= 1_000_000_000_000, "{c:?}");
        assert!(c.check(&CostCaps::default()).is_err());
    }

    #[test]
    fn a_recording_far_longer_than_its_cases_is_refused_by_its_motion_samples() {
        // A response case lasts excite_s + record_s (2 s here), but the motion
        // of its joints recording is generated over the recording's own span
        // (rows 10⁹ s apart: 10¹² samples at 1 kHz): that generation spun in
        // the headless preflight before any cap saw it (issue 21).
        let mut p = profile();
        p.robot = Some(crate::profile::Robot {
            model: "kuka_iiwa7_r800".into(),
            mount_joints_deg: vec![0.0, 30.0, 0.0, -60.0, 0.0, 90.0, 0.0],
            bending_axis_flange: [1.0, 0.0, 0.0],
            joint_acceleration_deg_s2: 500.0,
        });
        let mut e = sustained(1.0, 1.0, vec![0.0]);
        e.excitation = Excitation::JointCsv { path: "x.csv".into() };
        e.kind = ExperimentKind::Response;
        p.experiments = vec![e];
        for span_s in [1e5, 1e9, 1e308] {
            let rec = Recording { rows: 2, span_s, file_bytes: 100 };
            let c = estimate(&p, &[Some(rec)], 1);
            assert!(c.control_ticks < 10_000, "the cases are short: {c:?}");
            assert!(c.motion_samples as f64 >= (span_s * 1e3).min(u64::MAX as f64) * 0.999, "{c:?}");
            let err = c.check(&CostCaps::default()).expect_err("refused before generation");
            assert_eq!(err.over[0].0, "robot motion samples", "{err}");
        }
        // A span of an hour: 3.6·10⁶ samples, well inside the cap.
        let c = estimate(&p, &[Some(Recording { rows: 2, span_s: 3600.0, file_bytes: 100 })], 1);
        assert_eq!(c.motion_samples, 3_600_000);
        assert!(c.check(&CostCaps::default()).is_ok(), "{c:?}");
    }

    #[test]
    fn caps_name_only_what_is_over() {
        let c = PlanCost {
            cases: 1,
            jobs: 1,
            simulated_s: 1.0,
            control_ticks: 10,
            motion_samples: 0,
            peak_memory_bytes: 300 * MB,
            output_bytes: 10,
        };
        let err = c.check(&CostCaps::default()).expect_err("memory over");
        assert_eq!(err.over.len(), 1);
        assert_eq!(err.over[0].0, "peak memory");
        assert_eq!(err.over[0].1, "300.0 MB");
        let raised = CostCaps { memory_bytes: 300 * MB, ..CostCaps::default() };
        assert!(c.check(&raised).is_ok());
    }

    #[test]
    fn absurd_numbers_saturate_instead_of_overflowing() {
        assert_eq!(count(f64::INFINITY), u64::MAX);
        assert_eq!(count(1e300), u64::MAX);
        assert_eq!(count(f64::NAN), u64::MAX);
        assert_eq!(count(-1.0), 0);
        assert_eq!(count(2.5), 3);
    }
}
