//! Estimates from one recording: the FRF of a stepped sine, its half-power
//! natural frequency and damping, the logarithmic decrement of a free decay,
//! and γ_v (tip displacement per sensor volt, paper section 3.2 and Fig 10).
//!
//! Everything is computed by [`crate::measure`]; this module only cuts the
//! recording into the pieces those analyzers take.
//!
//! Uncertainties. A sine fit of goodness `g` over `n` samples with white
//! residuals has a relative amplitude standard error `√((1 − g)/(g n))`
//! (residual variance `A²(1 − g)/(2g)`, amplitude variance `2σ²/n`); a ratio's
//! relative error is the root sum of squares of its two channels'. Residuals
//! that are not white (harmonics of a relay, a slow drift) make this an
//! underestimate. The log-decrement's comes from the scatter of `ln(peak)`
//! about the fitted line (standard error of the slope). The half-power method
//! gives no uncertainty of its own; it is exact on a single mode to O(ζ²) and
//! resolution-limited (see [`crate::measure::damping`]).

use std::path::PathBuf;

use num_complex::Complex64;
use serde::Serialize;

use super::recording::{Recording, SensorSignal};
use super::IdentifyError;
use crate::measure::{
    half_power, log_decrement, DecayFit, FrfFit, HalfPower, PeakTracker, ResponseKind, SineEstimate, SineFit,
};

/// The stepped-sine schedule of a recording: step `k` holds
/// `frequencies_hz[k]` over `[t0 + k·dwell, t0 + (k+1)·dwell)` and its first
/// `settle_s` are discarded (the schedule of [`crate::excitation::SteppedSine`]
/// and of a headless `sweep` experiment's CSV, where `t0 = 0`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepSchedule {
    pub frequencies_hz: Vec<f64>,
    pub dwell_s: f64,
    pub settle_s: f64,
    pub t0_s: f64,
    /// Steps an adaptive sweep inserted after the grid, in the order it ran
    /// them (see [`StepSchedule::with_inserted_steps`]).
    pub inserted: Vec<InsertedStep>,
}

/// One step an adaptive sweep inserted after its grid: its frequency and the
/// window of the recording that is fitted (after its settling time).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct InsertedStep {
    pub frequency_hz: f64,
    pub from_s: f64,
    pub to_s: f64,
}

/// An inserted step's base must fit a sine at its frequency at least this well.
pub const MIN_INSERTED_GOODNESS: f64 = 0.9;

impl StepSchedule {
    /// `steps` frequencies evenly from `start_hz` to `stop_hz` (as the profile's
    /// `stepped_sine` excitation).
    pub fn linear(
        start_hz: f64,
        stop_hz: f64,
        steps: usize,
        dwell_s: f64,
        settle_s: f64,
    ) -> Result<Self, IdentifyError> {
        let ok = start_hz > 0.0
            && stop_hz > 0.0
            && steps >= 1
            && dwell_s > 0.0
            && (0.0..dwell_s).contains(&settle_s);
        if !ok {
            return Err(IdentifyError::Input(format!(
                "stepped sine schedule: need start_hz, stop_hz > 0, steps ≥ 1 and 0 ≤ settle_s < dwell_s \
                 (got {start_hz}, {stop_hz}, {steps}, dwell {dwell_s}, settle {settle_s})"
            )));
        }
        let frequencies_hz = if steps == 1 {
            vec![start_hz]
        } else {
            let df = (stop_hz - start_hz) / (steps - 1) as f64;
            (0..steps).map(|i| start_hz + df * i as f64).collect()
        };
        Ok(StepSchedule { frequencies_hz, dwell_s, settle_s, t0_s: 0.0, inserted: Vec::new() })
    }

    /// End of the grid, s.
    pub fn grid_end_s(&self) -> f64 {
        self.t0_s + self.dwell_s * self.frequencies_hz.len() as f64
    }

    /// The schedule an adaptive sweep actually ran (headless `sweep` with
    /// `max_points` above `steps`, the default): the grid, then one step of
    /// `dwell_s` after another ([`crate::experiment::sweep`]), each a new
    /// motion from rest started at the first control tick after the previous
    /// step ended — so step `k` starts up to `k + 1` control periods after
    /// `grid_end + k·dwell`, and its fitted window is taken from
    /// `grid_end + k·dwell + settle + (k + 1)·period` to `grid_end + (k + 1)·dwell`
    /// (inside the step whatever the lag).
    ///
    /// The number of inserted steps is what the recording holds after the
    /// grid. Their frequencies come from `candidates` (the refined points of
    /// the run's `summary.json`, in any order) when given: each step takes the
    /// unused candidate its base fits best. Without candidates, each step's
    /// frequency is measured from its base motion (the frequency whose sine fit
    /// explains the base best, from a zero-crossing start). Either way a step
    /// whose base is not a sine at its frequency (goodness below
    /// [`MIN_INSERTED_GOODNESS`]) is an error naming the time.
    pub fn with_inserted_steps(
        mut self,
        rec: &Recording,
        candidates: Option<&[f64]>,
        control_period_s: f64,
    ) -> Result<StepSchedule, IdentifyError> {
        let analysis = |problem: String| IdentifyError::Analysis { path: rec.path.clone(), problem };
        if !(control_period_s.is_finite() && control_period_s > 0.0) {
            return Err(IdentifyError::Input(format!("control period {control_period_s} s must be > 0")));
        }
        let grid_end = self.grid_end_s();
        let dt = rec.duration_s() / (rec.len().max(2) - 1) as f64;
        let last = rec.time_s.last().copied().unwrap_or(f64::NEG_INFINITY);
        let after = last + 1.5 * dt - grid_end;
        let count = if after > 0.0 { (after / self.dwell_s).floor() as usize } else { 0 };
        if let Some(c) = candidates {
            if c.len() != count {
                return Err(analysis(format!(
                    "the recording holds {count} inserted step(s) of {} s after the grid (which ends at {grid_end} s; \
                     the recording ends at {last} s), but the summary lists {} refined point(s): the recording \
                     and the summary are not of the same run",
                    self.dwell_s,
                    c.len()
                )));
            }
        }
        let mut unused: Vec<f64> = candidates.map(<[f64]>::to_vec).unwrap_or_default();
        self.inserted.clear();
        for k in 0..count {
            let start = grid_end + k as f64 * self.dwell_s;
            let from = start + self.settle_s + (k + 1) as f64 * control_period_s;
            let to = start + self.dwell_s;
            let window: Vec<(f64, f64)> = rec
                .time_s
                .iter()
                .zip(&rec.base_m)
                .filter(|(t, _)| (from..to).contains(*t))
                .map(|(&t, &b)| (t, b))
                .collect();
            if window.len() < 8 {
                let why = if window.is_empty() {
                    format!(
                        "the recording has no samples there (it runs from {} s to {last} s): is its time axis the \
                         sweep's, starting at {} s?",
                        rec.time_s.first().copied().unwrap_or(f64::NAN),
                        self.t0_s
                    )
                } else {
                    format!("one every {dt:.4} s: record faster or dwell longer")
                };
                return Err(analysis(format!(
                    "inserted step {k} ({from:.3}–{to:.3} s) has {} samples after settling: {why}",
                    window.len()
                )));
            }
            let (f, g) = if candidates.is_some() {
                let (i, g) = unused
                    .iter()
                    .enumerate()
                    .map(|(i, &f)| (i, sine_goodness(&window, f)))
                    .max_by(|a, b| a.1.total_cmp(&b.1))
                    .expect("as many candidates as steps");
                (unused.swap_remove(i), g)
            } else {
                measured_frequency(&window).ok_or_else(|| {
                    analysis(format!("inserted step {k} ({from:.3}–{to:.3} s): the base does not oscillate"))
                })?
            };
            if g.is_nan() || g < MIN_INSERTED_GOODNESS {
                return Err(analysis(format!(
                    "inserted step {k} ({from:.3}–{to:.3} s): the base fits a sine at {f} Hz with goodness {g:.3} only \
                     (below {MIN_INSERTED_GOODNESS}): this is not a step an adaptive sweep inserted (trim the recording \
                     to the sweep, or give the run's summary.json)"
                )));
            }
            self.inserted.push(InsertedStep { frequency_hz: f, from_s: from, to_s: to });
        }
        Ok(self)
    }
}

/// Where a stepped sine lies in a recording, found from its base signal
/// ([`sweep_alignment`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SweepAlignment {
    /// The sweep's start: the schedule's `t0`, s.
    pub start_s: f64,
    /// Rest before it (a pre-roll), s: 0 when the recording starts with it.
    pub pre_roll_s: f64,
    /// Where the recording is cut after the sweep (None: nothing to cut).
    pub trim_at_s: Option<f64>,
    /// Rest after the sweep that is cut, s.
    pub trailing_rest_s: f64,
}

/// Finds the sweep in `rec` from its base signal: the variance of the base
/// over a sliding window of one period of `lowest_hz` rises from the rest's
/// to the sweep's where the sweep starts and falls where it ends; each is
/// placed where the window is half in (variance halfway between the two
/// levels; the start a quarter period earlier). A recording without rest (the
/// window variance never falls below a quarter of the median) starts with its sweep, whatever its first time
/// (a time axis from 1000 s is aligned to its first sample). Rest at the end is
/// cut half a period after the sweep ends, so that it is not read as a step.
/// A pre-roll shorter than two windows is taken as none.
pub fn sweep_alignment(rec: &Recording, lowest_hz: f64) -> SweepAlignment {
    let first = rec.time_s.first().copied().unwrap_or(0.0);
    let last = rec.time_s.last().copied().unwrap_or(0.0);
    let n = rec.len();
    let dt = rec.duration_s() / (n.max(2) - 1) as f64;
    // A first sample within two sample periods of 0 (headless writes its
    // first row one control period in) is a sweep from 0.
    let start = if first.abs() <= 2.0 * dt { 0.0 } else { first };
    let none = SweepAlignment { start_s: start, pre_roll_s: 0.0, trim_at_s: None, trailing_rest_s: 0.0 };
    if n < 16 || lowest_hz.is_nan() || lowest_hz <= 0.0 {
        return none;
    }
    let w = ((1.0 / (lowest_hz * dt)).round() as usize).clamp(4, n / 4);
    // Trailing-window variance ending at each sample i ≥ w − 1 (about the
    // window's own mean: the base may rest anywhere after the sweep). The
    // values are taken about the first sample to keep the sums well scaled.
    let b0 = rec.base_m[0];
    let mut e = Vec::with_capacity(n - w + 1);
    let (mut s1, mut s2) = (0.0, 0.0);
    for (i, b) in rec.base_m.iter().enumerate() {
        let x = b - b0;
        s1 += x;
        s2 += x * x;
        if i >= w {
            let y = rec.base_m[i - w] - b0;
            s1 -= y;
            s2 -= y * y;
        }
        if i + 1 >= w {
            let m = s1 / w as f64;
            e.push((s2 / w as f64 - m * m).max(0.0));
        }
    }
    let mut es = e.clone();
    es.sort_by(f64::total_cmp);
    let (lo, hi) = (es[0], es[es.len() / 2]);
    if hi.is_nan() || hi <= 0.0 || lo > 0.25 * hi {
        return none;
    }
    let threshold = 0.5 * (lo + hi);
    let half = 0.5 * w as f64 * dt;
    let (Some(a), Some(b)) =
        (e.iter().position(|&x| x >= threshold), e.iter().rposition(|&x| x >= threshold))
    else {
        return none;
    };
    // Window k ends at sample k + w − 1. The start is taken a quarter
    // period early: a step's fitted window then ends a little before the
    // step does, never in the next one.
    let onset = rec.time_s[a + w - 1] - 1.5 * half;
    let end = rec.time_s[b + w - 1] - half;
    let mut out = none;
    if onset - first > 2.0 * w as f64 * dt {
        out.start_s = onset;
        out.pre_roll_s = onset - first;
    }
    let cut = end + half;
    if last - cut > 2.0 * dt {
        out.trim_at_s = Some(cut);
        out.trailing_rest_s = last - end;
    }
    out
}

impl Recording {
    /// This recording without its samples after `t_s`.
    pub fn trimmed(mut self, t_s: f64) -> Recording {
        let keep = self.time_s.partition_point(|&t| t <= t_s);
        for v in [
            &mut self.time_s,
            &mut self.base_m,
            &mut self.tip_m,
            &mut self.relative_tip_m,
            &mut self.sensor_true_v,
            &mut self.sensor0_read_v,
            &mut self.sensor1_read_v,
            &mut self.actuator0_cmd_v,
            &mut self.actuator1_cmd_v,
        ] {
            v.truncate(keep);
        }
        self
    }
}

/// Goodness of a least-squares sine at `f_hz` through `(t, x)` samples.
fn sine_goodness(samples: &[(f64, f64)], f_hz: f64) -> f64 {
    let Ok(mut fit) = SineFit::new(f_hz) else { return 0.0 };
    for &(t, x) in samples {
        fit.push(t, x);
    }
    fit.estimate().map(|e| e.goodness).unwrap_or(0.0)
}

/// The frequency of a sampled sine, with the goodness of the fit there: the
/// mean spacing of its upward mean crossings (interpolated), then the best
/// sine fit by golden-section search within ±2 % of that. None with fewer
/// than two crossings.
fn measured_frequency(samples: &[(f64, f64)]) -> Option<(f64, f64)> {
    let mean = samples.iter().map(|s| s.1).sum::<f64>() / samples.len() as f64;
    let crossings: Vec<f64> = samples
        .windows(2)
        .filter(|w| w[0].1 - mean < 0.0 && w[1].1 - mean >= 0.0)
        .map(|w| {
            let (a, b) = (w[0].1 - mean, w[1].1 - mean);
            w[0].0 + (w[1].0 - w[0].0) * (-a) / (b - a)
        })
        .collect();
    if crossings.len() < 2 {
        return None;
    }
    let f0 = (crossings.len() - 1) as f64 / (crossings[crossings.len() - 1] - crossings[0]);
    let (mut a, mut b) = (0.98 * f0, 1.02 * f0);
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    let (mut c, mut d) = (b - phi * (b - a), a + phi * (b - a));
    let (mut gc, mut gd) = (sine_goodness(samples, c), sine_goodness(samples, d));
    for _ in 0..80 {
        if gc > gd {
            b = d;
            (d, gd) = (c, gc);
            c = b - phi * (b - a);
            gc = sine_goodness(samples, c);
        } else {
            a = c;
            (c, gc) = (d, gd);
            d = a + phi * (b - a);
            gd = sine_goodness(samples, d);
        }
        if b - a < 1e-10 * f0 {
            break;
        }
    }
    let f = 0.5 * (a + b);
    Some((f, sine_goodness(samples, f)))
}

/// One measured FRF point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MeasuredPoint {
    pub frequency_hz: f64,
    /// Absolute tip over base displacement (paper Fig 8).
    #[serde(serialize_with = "ser_c")]
    pub tip_over_base: Complex64,
    /// Relative standard error of |tip/base|.
    pub tip_rel_sigma: f64,
    /// Sensor volts over relative tip displacement, V/m (None without a sensor column).
    #[serde(serialize_with = "ser_oc")]
    pub sensor_over_relative: Option<Complex64>,
    pub sensor_rel_sigma: Option<f64>,
    /// Goodness of the sensor-voltage fit alone (a reading stuck in a dead
    /// zone, as the Pi chain's below its diode drop, gives 0).
    pub sensor_goodness: Option<f64>,
    /// Amplitude of the sensor voltage's fitted sine, V (None without a
    /// sensor column): a reading near the rectifier's dead zone is flagged.
    pub sensor_amplitude_v: Option<f64>,
    /// The lowest goodness of the channels fitted.
    pub goodness: f64,
    pub samples: usize,
}

fn ser_c<S: serde::Serializer>(z: &Complex64, s: S) -> Result<S::Ok, S::Error> {
    [z.re, z.im].serialize(s)
}

fn ser_oc<S: serde::Serializer>(z: &Option<Complex64>, s: S) -> Result<S::Ok, S::Error> {
    z.map(|z| [z.re, z.im]).serialize(s)
}

/// The FRF of one recording at one Kp, with its half-power analysis.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeasuredFrf {
    pub source: PathBuf,
    pub kp: f64,
    pub points: Vec<MeasuredPoint>,
    /// Half-power of |tip/base| (`None` with `half_power_problem` if it failed).
    pub half_power: Option<HalfPower>,
    pub half_power_problem: Option<String>,
    /// f_n from the half-power peak of the absolute transmissibility, Hz.
    pub natural_hz: Option<f64>,
    /// The settling time discarded at the start of each step, s (None for
    /// a chirp): checked against the fitted decay time.
    pub settle_s: Option<f64>,
    /// For a chirp, the DFT bins each point's tip/base averages, point by
    /// point: `(frequency Hz, weight)`, the weights `|B_k|²/Σ|B|²` of the H1
    /// average (they sum to 1), so that the model is averaged over the same
    /// bins as the estimate. Empty for a stepped sine (each point is at its
    /// frequency).
    pub bins: Vec<Vec<(f64, f64)>>,
}

/// Relative standard error of a fitted sine's phasor (each part): from the
/// fit's residual ([`SineEstimate::phasor_sigma`]), or from its goodness
/// (module docs) where that is not defined.
pub(crate) fn rel_sigma(e: &SineEstimate) -> f64 {
    if e.phasor_sigma.is_finite() && e.amplitude > 0.0 {
        return e.phasor_sigma / e.amplitude;
    }
    let g = e.goodness.clamp(1e-12, 1.0);
    ((1.0 - g) / (g * e.samples.max(1) as f64)).sqrt()
}

/// The stepped-sine FRF of `rec`. Steps with fewer than 8 samples after the
/// settling time, or that the recording does not reach, are an error (a
/// recording that does not match the schedule).
pub fn stepped_frf(
    rec: &Recording,
    schedule: &StepSchedule,
    kp: f64,
    sensor: Option<SensorSignal>,
) -> Result<MeasuredFrf, IdentifyError> {
    let sensor_v = sensor.map(|s| rec.sensor_v(s)).transpose()?;
    let analysis = |problem: String| IdentifyError::Analysis { path: rec.path.clone(), problem };
    let needed = schedule.inserted.last().map_or(schedule.grid_end_s(), |s| s.to_s);
    let last = rec.time_s.last().copied().unwrap_or(f64::NEG_INFINITY);
    // The last sample is one sample period before the end of the last dwell.
    let dt = rec.duration_s() / (rec.len().max(2) - 1) as f64;
    if last + 1.5 * dt < needed {
        return Err(analysis(format!(
            "too short for the stepped sine: it ends at {last} s but the schedule ({} steps of {} s from {} s) needs {needed} s",
            schedule.frequencies_hz.len(),
            schedule.dwell_s,
            schedule.t0_s
        )));
    }
    // The grid's windows, then the inserted steps' (in time order).
    let windows: Vec<(f64, f64, f64)> = schedule
        .frequencies_hz
        .iter()
        .enumerate()
        .map(|(k, &f)| {
            let start = schedule.t0_s + k as f64 * schedule.dwell_s;
            (f, start + schedule.settle_s, start + schedule.dwell_s)
        })
        .chain(schedule.inserted.iter().map(|s| (s.frequency_hz, s.from_s, s.to_s)))
        .collect();
    let mut points = Vec::with_capacity(windows.len());
    let mut i = 0usize;
    for (k, &(f, from, to)) in windows.iter().enumerate() {
        let mut tip = FrfFit::new(f).map_err(|e| analysis(e.to_string()))?;
        let mut sen = FrfFit::new(f).map_err(|e| analysis(e.to_string()))?;
        while i < rec.len() && rec.time_s[i] < from {
            i += 1;
        }
        while i < rec.len() && rec.time_s[i] < to {
            let t = rec.time_s[i];
            tip.push(t, rec.base_m[i], rec.tip_m[i]);
            if let Some(v) = &sensor_v {
                sen.push(t, rec.relative_tip_m[i], v[i]);
            }
            i += 1;
        }
        if tip.samples() < 8 {
            return Err(analysis(format!(
                "step {k} at {f} Hz has {} samples after settling: record faster or dwell longer",
                tip.samples()
            )));
        }
        let step_err = |e: crate::measure::MeasureError| analysis(format!("step {k} at {f} Hz: {e}"));
        let p = tip.point().map_err(step_err)?;
        let (bi, to_) = (tip.input().map_err(step_err)?, tip.output().map_err(step_err)?);
        let tip_rel_sigma = rel_sigma(&bi).hypot(rel_sigma(&to_));
        let mut goodness = p.goodness;
        let (sensor_over_relative, sensor_rel_sigma, sensor_goodness, sensor_amplitude_v) =
            if sensor_v.is_some() {
                let sp = sen.point().map_err(step_err)?;
                let (si, so) = (sen.input().map_err(step_err)?, sen.output().map_err(step_err)?);
                goodness = goodness.min(sp.goodness);
                (
                    Some(sp.ratio),
                    Some(rel_sigma(&si).hypot(rel_sigma(&so))),
                    Some(so.goodness),
                    Some(so.amplitude),
                )
            } else {
                (None, None, None, None)
            };
        points.push(MeasuredPoint {
            frequency_hz: f,
            tip_over_base: p.ratio,
            tip_rel_sigma,
            sensor_over_relative,
            sensor_rel_sigma,
            sensor_goodness,
            sensor_amplitude_v,
            goodness,
            samples: tip.samples(),
        });
    }
    points.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
    if let Some(w) = points.windows(2).find(|w| w[1].frequency_hz <= w[0].frequency_hz * (1.0 + 1e-9)) {
        return Err(analysis(format!(
            "two steps at {} Hz: a frequency must be measured once (is the schedule the one the sweep ran?)",
            w[0].frequency_hz
        )));
    }
    let mags: Vec<(f64, f64)> = points.iter().map(|p| (p.frequency_hz, p.tip_over_base.norm())).collect();
    let (half_power, half_power_problem) = match half_power(&mags) {
        Ok(h) => (Some(h), None),
        Err(e) => (None, Some(e.to_string())),
    };
    let natural_hz = half_power.map(|h| h.natural_hz(ResponseKind::AbsoluteTransmissibility));
    Ok(MeasuredFrf {
        source: rec.path.clone(),
        kp,
        points,
        half_power,
        half_power_problem,
        natural_hz,
        settle_s: Some(schedule.settle_s),
        bins: Vec::new(),
    })
}

/// Damping from a free decay of the relative tip displacement.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DecayEstimate {
    /// When the base stopped moving (the decay's start), s.
    pub start_s: f64,
    /// ζ from the logarithmic decrement, first to last peak used.
    pub log_decrement_zeta: f64,
    pub decrement: f64,
    pub cycles: usize,
    /// ζ from the least-squares envelope, with ω_d from the peak spacing.
    pub envelope_zeta: f64,
    /// Standard error of `envelope_zeta` from the scatter of ln(peak).
    pub envelope_zeta_sigma: f64,
    /// Damped frequency from the peak spacing, Hz.
    pub damped_hz: f64,
}

/// Logarithmic-decrement damping of the free decay at the end of `rec`: the
/// decay starts when the base last moved (more than 0.1 % of its largest
/// excursion from its final position); the positive peaks of the relative tip
/// are used from the first one down to `floor` × the first (0 < floor < 1:
/// stop before the noise or a quantisation step dominates).
pub fn free_decay(rec: &Recording, floor: f64) -> Result<DecayEstimate, IdentifyError> {
    let analysis = |problem: String| IdentifyError::Analysis { path: rec.path.clone(), problem };
    if !(floor > 0.0 && floor < 1.0) {
        return Err(IdentifyError::Input(format!("decay floor {floor} must be in (0, 1)")));
    }
    let final_base = rec.base_m.last().copied().unwrap_or(0.0);
    let max_dev = rec.base_m.iter().map(|b| (b - final_base).abs()).fold(0.0, f64::max);
    let start =
        rec.base_m.iter().rposition(|b| (b - final_base).abs() > 1e-3 * max_dev).map(|i| i + 1).unwrap_or(0);
    let x = &rec.relative_tip_m[start..];
    let amp = x.iter().map(|v| v.abs()).fold(0.0, f64::max);
    if amp <= 0.0 {
        return Err(analysis("no free decay: the relative tip does not move after the base stops".into()));
    }
    let level = 0.5 * floor * amp;
    let samples = rec.time_s[start..].iter().copied().zip(x.iter().copied());
    let peaks = PeakTracker::peaks_in(level, -level, samples).map_err(|e| analysis(e.to_string()))?;
    let first = peaks.first().map(|p| p.value).unwrap_or(0.0);
    let used: Vec<_> = peaks.iter().copied().take_while(|p| p.value >= floor * first).collect();
    if used.len() < 3 {
        return Err(analysis(format!(
            "only {} decay peaks above {floor} of the first after the base stopped at {} s: record a longer decay",
            used.len(),
            rec.time_s[start.min(rec.len() - 1)]
        )));
    }
    let heights: Vec<f64> = used.iter().map(|p| p.value).collect();
    let ld = log_decrement(&heights).map_err(|e| analysis(e.to_string()))?;
    let rate = DecayFit::over(&used).map_err(|e| analysis(e.to_string()))?;
    // Standard error of the slope of ln(peak) against t: |b| √((1/R² − 1)/(n − 2)).
    let n = used.len() as f64;
    let slope_sigma = if n > 2.0 && rate.r_squared > 0.0 {
        rate.rate_per_s.abs() * ((1.0 / rate.r_squared - 1.0).max(0.0) / (n - 2.0)).sqrt()
    } else {
        f64::NAN
    };
    let zeta = rate.damping_ratio_from_spacing();
    Ok(DecayEstimate {
        start_s: rec.time_s[start.min(rec.len() - 1)],
        log_decrement_zeta: ld.damping_ratio,
        decrement: ld.decrement,
        cycles: ld.cycles,
        envelope_zeta: zeta,
        envelope_zeta_sigma: zeta * slope_sigma / rate.rate_per_s.abs(),
        damped_hz: rate.damped_frequency_hz,
    })
}

/// Sensor fits below this goodness are not used (γ_v, the circuit fit).
pub const MIN_SENSOR_GOODNESS: f64 = 0.5;

/// γ_v at one Kp: |relative tip| / |sensor volts| at the FRF's peak (paper
/// section 3.2: `W_rel(L) = γ_v v_ps`; 0.0837 at Kp = 0), m/V, with its
/// relative standard error. None without a usable sensor fit at the peak.
pub fn gamma_v(frf: &MeasuredFrf) -> Option<(f64, f64)> {
    let p = frf.points.iter().max_by(|a, b| a.tip_over_base.norm().total_cmp(&b.tip_over_base.norm()))?;
    let s = p.sensor_over_relative?;
    if p.sensor_goodness? < MIN_SENSOR_GOODNESS || s.norm() <= 0.0 {
        return None;
    }
    Some((1.0 / s.norm(), p.sensor_rel_sigma.unwrap_or(f64::NAN)))
}

/// Straight line `y = a + b x` by least squares, with the standard errors of
/// `a` and `b` (NaN for two points).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LineFit {
    pub intercept: f64,
    pub slope: f64,
    pub intercept_sigma: f64,
    pub slope_sigma: f64,
}

/// γ_v against Kp (paper Fig 10: linear).
pub fn line_fit(points: &[(f64, f64)]) -> Option<LineFit> {
    let n = points.len() as f64;
    if points.len() < 2 {
        return None;
    }
    let mx = points.iter().map(|p| p.0).sum::<f64>() / n;
    let my = points.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let slope = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>() / sxx;
    let intercept = my - slope * mx;
    let (slope_sigma, intercept_sigma) = if points.len() > 2 {
        let ssr: f64 = points.iter().map(|p| (p.1 - intercept - slope * p.0).powi(2)).sum();
        let s2 = ssr / (n - 2.0);
        ((s2 / sxx).sqrt(), (s2 * (1.0 / n + mx * mx / sxx)).sqrt())
    } else {
        (f64::NAN, f64::NAN)
    };
    Some(LineFit { intercept, slope, intercept_sigma, slope_sigma })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;
    use std::path::Path;

    /// A recording of a single-mode relative transmissibility driven in steps:
    /// each step's steady state written directly (no transient), so the
    /// half-power result must match the closed form.
    fn synthetic_steps(fn_hz: f64, zeta: f64, schedule: &StepSchedule) -> Recording {
        let rate = 200.0;
        let n = (schedule.dwell_s * schedule.frequencies_hz.len() as f64 * rate) as usize;
        let mut r = Recording {
            path: "synthetic.csv".into(),
            time_s: vec![],
            base_m: vec![],
            tip_m: vec![],
            relative_tip_m: vec![],
            sensor_true_v: vec![],
            sensor0_read_v: vec![],
            sensor1_read_v: vec![],
            actuator0_cmd_v: vec![],
            actuator1_cmd_v: vec![],
        };
        for i in 0..n {
            let t = i as f64 / rate;
            let k = ((t / schedule.dwell_s) as usize).min(schedule.frequencies_hz.len() - 1);
            let f = schedule.frequencies_hz[k];
            let rr = f / fn_hz;
            // Absolute transmissibility (1 + 2jζr)/(1 − r² + 2jζr).
            let h = Complex64::new(1.0, 2.0 * zeta * rr) / Complex64::new(1.0 - rr * rr, 2.0 * zeta * rr);
            let w = TAU * f;
            let y = 1e-4;
            r.time_s.push(t);
            r.base_m.push(y * (w * t).sin());
            let tip = y * h.norm() * (w * t + h.arg()).sin();
            r.tip_m.push(tip);
            r.relative_tip_m.push(tip - y * (w * t).sin());
        }
        r
    }

    #[test]
    fn stepped_frf_recovers_a_single_mode() {
        let s = StepSchedule::linear(3.0, 4.2, 121, 2.0, 0.5).expect("schedule");
        let rec = synthetic_steps(3.59, 0.02, &s);
        let frf = stepped_frf(&rec, &s, 0.0, None).expect("frf");
        assert_eq!(frf.points.len(), 121);
        let fn_hz = frf.natural_hz.expect("natural frequency");
        let z = frf.half_power.expect("half power").damping_ratio;
        assert!((fn_hz / 3.59 - 1.0).abs() < 2e-3, "{fn_hz}");
        // Absolute transmissibility: the half-power ζ of (1+2jζr)/(1−r²+2jζr)
        // is within a few % of ζ at ζ = 0.02 (O(ζ) bias from the numerator).
        assert!((z / 0.02 - 1.0).abs() < 0.05, "{z}");
        assert!(frf.points.iter().all(|p| p.goodness > 0.999999));
    }

    #[test]
    fn stepped_frf_refuses_a_short_recording() {
        let s = StepSchedule::linear(3.0, 4.2, 10, 2.0, 0.5).expect("schedule");
        let rec = synthetic_steps(3.59, 0.02, &s);
        let longer = StepSchedule::linear(3.0, 4.2, 12, 2.0, 0.5).expect("schedule");
        let e = stepped_frf(&rec, &longer, 0.0, None).expect_err("too short").to_string();
        assert!(e.starts_with("synthetic.csv:") && e.contains("too short"), "{e}");
    }

    #[test]
    fn free_decay_of_a_known_damped_sine() {
        // Excitation for 2 s, then x = A e^{−ζωt} cos(ω_d t): ζ = 0.01, 3.5 Hz.
        let (zeta, f): (f64, f64) = (0.01, 3.5);
        let w = TAU * f;
        let wd = w * (1.0 - zeta * zeta).sqrt();
        let mut text = String::from("time_s,base_m,tip_m");
        for i in 0..(40 * 500) {
            let t = i as f64 / 500.0;
            let (b, x) = if t < 2.0 {
                (1e-4 * (w * t).sin(), 0.0)
            } else {
                let tau = t - 2.0;
                (0.0, 1e-3 * (-zeta * w * tau).exp() * (wd * tau).cos())
            };
            text.push_str(&format!("\n{t},{b},{}", b + x));
        }
        let rec = Recording::parse(&text, Path::new("decay.csv")).expect("valid");
        let d = free_decay(&rec, 0.1).expect("decay");
        assert!((d.log_decrement_zeta / zeta - 1.0).abs() < 0.01, "{d:?}");
        assert!((d.envelope_zeta / zeta - 1.0).abs() < 0.01, "{d:?}");
        assert!((d.damped_hz / (wd / TAU) - 1.0).abs() < 1e-3, "{d:?}");
        assert!((d.start_s - 2.0).abs() < 0.01, "{d:?}");
    }

    #[test]
    fn line_fit_of_exact_points() {
        let l = line_fit(&[(0.0, 1.0), (1.0, 3.0), (2.0, 5.0)]).expect("fit");
        assert!((l.slope - 2.0).abs() < 1e-12 && (l.intercept - 1.0).abs() < 1e-12);
        assert!(l.slope_sigma.abs() < 1e-9);
    }
}
