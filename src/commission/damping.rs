//! Step 4: the damping check, a low-gain, low-limit closed loop. The link
//! is rung up by a resonant burst at the low limit (the two actuators in
//! turn, half a first-mode period each, so the differential command is a
//! square wave at the model's first mode), then left to decay: first with
//! the loop open (Kp 0), then, after the same burst, with the loop closed
//! at a small gain, every command clamped at the low limit. The decay rate
//! σ (the least-squares slope of the logarithm of the peaks, both half
//! waves; the logarithmic decrement per period is `δ = σ T₁`) must go up:
//!
//! - closed ≥ [`RATE_GAIN_PASS`] × open: PASS;
//! - closed ≤ [`RATE_DOWN`] × open, or the oscillation growing past
//!   [`GROWTH_STOP`] × the burst's peak while closed (stopped at once):
//!   the damping went DOWN, positive feedback: refused;
//! - in between: inconclusive, a fail.
//!
//! The small gain is by default the smallest one at which the sampled model
//! (the loop's delay included) predicts three times the open-loop decay
//! rate ([`check_gain`]); on the paper's bench about 4.4 V/V, where the
//! sensor's few volts after the burst ask for well under the low limit.

use serde::{Deserialize, Serialize};

use super::sign::wait_quiet;
use super::{CommissionError, Options, Rig};
use crate::bench::{ActuatorCommand, Bench, SensorReading};
use crate::control::{Clock, Controller};
use crate::measure::decay::{DecayFit, Peak, PeakTracker};
use crate::model::sampled::{equivalent_continuous_pole, SampledLoop};
use crate::model::ModalModel;

pub const RATE_GAIN_PASS: f64 = 1.5;
pub const RATE_DOWN: f64 = 0.8;
pub const GROWTH_STOP: f64 = 1.5;
/// Fewest peaks for a decay rate.
pub const MIN_PEAKS: usize = 3;

/// One free decay.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Decay {
    pub kp: f64,
    /// Peaks above the tracker's level, both half waves.
    pub peaks: usize,
    /// σ, 1/s (`None`: fewer than [`MIN_PEAKS`] peaks).
    pub rate_per_s: Option<f64>,
    /// `σ T₁`, per period of the model's first mode.
    pub log_decrement: Option<f64>,
    /// `σ / ω₁`.
    pub damping_ratio: Option<f64>,
    pub r_squared: Option<f64>,
    /// Largest |v̂₀ − v̂₁| of the decay, V.
    pub peak_v: f64,
    /// When the last peak came, s after the decay's start.
    pub last_peak_s: f64,
    /// Stopped because the oscillation grew.
    pub grew: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DampingResult {
    pub passed: bool,
    /// The damping went down (or the oscillation grew): positive feedback.
    pub damping_down: bool,
    pub verdict: String,
    pub kp: f64,
    pub limit_v: f64,
    pub open: Decay,
    pub closed: Decay,
    /// The sampled model's first-mode decay rate open and at `kp`, 1/s.
    pub model_rate_open_per_s: Option<f64>,
    pub model_rate_closed_per_s: Option<f64>,
}

/// The sampled model's first-mode decay rate at `kp`, 1/s.
pub fn model_rate(model: &ModalModel, period_s: f64, kp: f64) -> Option<f64> {
    let f1 = model.first().frequency_hz;
    let poles = SampledLoop::new(model, period_s).ok()?.closed_loop_poles(kp).ok()?;
    poles
        .into_iter()
        .filter_map(|z| equivalent_continuous_pole(z, period_s))
        .filter(|p| p.s.im > 0.0)
        .min_by(|a, b| (a.natural_frequency_hz - f1).abs().total_cmp(&(b.natural_frequency_hz - f1).abs()))
        .map(|p| -p.s.re)
}

/// The smallest gain on a grid (0.5 V/V up by factors of 1.25, at most
/// `kp_max`) at which the model predicts three times the open-loop decay
/// rate; `kp_max` itself if none does.
pub fn check_gain(model: &ModalModel, period_s: f64, kp_max: f64) -> f64 {
    let kp_max = kp_max.max(0.5);
    let Some(open) = model_rate(model, period_s, 0.0) else { return kp_max.min(0.5) };
    let mut kp = 0.5;
    while kp < kp_max {
        if model_rate(model, period_s, kp).is_some_and(|r| r >= 3.0 * open) {
            return (kp * 100.0).round() / 100.0;
        }
        kp *= 1.25;
    }
    kp_max
}

/// The decay of a record of readings (time from its first sample).
pub fn decay_of(
    readings: &[SensorReading],
    period_s: f64,
    level_v: f64,
    first_mode_hz: f64,
    kp: f64,
) -> Decay {
    let signed: Vec<f64> = readings.iter().map(|r| r.volts[0] - r.volts[1]).collect();
    let mut peaks: Vec<Peak> = Vec::new();
    for sign in [1.0, -1.0] {
        if let Ok(p) = PeakTracker::peaks_in(
            level_v,
            0.5 * level_v,
            signed.iter().enumerate().map(|(i, &v)| (i as f64 * period_s, sign * v)),
        ) {
            peaks.extend(p);
        }
    }
    peaks.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    let fit = (peaks.len() >= MIN_PEAKS).then(|| DecayFit::over(&peaks).ok()).flatten();
    let rate = fit.map(|f| f.rate_per_s);
    Decay {
        kp,
        peaks: peaks.len(),
        rate_per_s: rate,
        log_decrement: rate.map(|r| r / first_mode_hz),
        damping_ratio: rate.map(|r| r / (2.0 * std::f64::consts::PI * first_mode_hz)),
        r_squared: fit.map(|f| f.r_squared),
        peak_v: signed.iter().fold(0.0, |a: f64, b| a.max(b.abs())),
        last_peak_s: peaks.last().map_or(0.0, |p| p.time_s),
        grew: false,
    }
}

/// Judge the two decays (pure, for the tests): (passed, damping down, verdict).
pub fn judge(open: &Decay, closed: &Decay) -> (bool, bool, String) {
    let kp = closed.kp;
    let show = |d: &Decay| match (d.rate_per_s, d.damping_ratio) {
        (Some(r), Some(z)) => format!("σ {r:.3}/s (ζ {z:.4}, {} peaks)", d.peaks),
        _ => format!("{} peaks", d.peaks),
    };
    let head = format!("open {}, closed at Kp {kp} {}", show(open), show(closed));
    if closed.grew {
        return (
            false,
            true,
            format!(
                "damping check FAIL: {head}: the oscillation GREW with the loop closed (stopped at once): POSITIVE \
                 FEEDBACK. Refused: check the wiring and the sign test"
            ),
        );
    }
    let Some(ro) = open.rate_per_s else {
        return (
            false,
            false,
            format!("damping check FAIL: {head}: INCONCLUSIVE: the burst gave too few peaks open-loop; more burst cycles"),
        );
    };
    match closed.rate_per_s {
        Some(rc) if rc >= RATE_GAIN_PASS * ro => (
            true,
            false,
            format!("damping check PASS: {head}: the decay rate rose {:.1}×", rc / ro),
        ),
        Some(rc) if rc <= RATE_DOWN * ro => (
            false,
            true,
            format!(
                "damping check FAIL: {head}: the damping went DOWN with the loop closed ({:.2}× the open loop's): \
                 POSITIVE FEEDBACK. Refused: check the wiring and the sign test",
                rc / ro
            ),
        ),
        Some(rc) => (
            false,
            false,
            format!(
                "damping check FAIL: {head}: INCONCLUSIVE: the decay rate changed {:.2}× (at least {RATE_GAIN_PASS}× \
                 needed); the model or the gain is off",
                rc / ro
            ),
        ),
        // Too fast to leave three peaks: good damping if it also ended much sooner.
        None if closed.peaks < open.peaks && closed.last_peak_s < 0.5 * open.last_peak_s => (
            true,
            false,
            format!(
                "damping check PASS: {head}: the closed loop stopped the oscillation within {:.2} s (open: {:.2} s)",
                closed.last_peak_s, open.last_peak_s
            ),
        ),
        None => (false, false, format!("damping check FAIL: {head}: INCONCLUSIVE: too few peaks with the loop closed")),
    }
}

/// The resonant burst: `cycles` first-mode periods, actuator 0 for the
/// first half of each, actuator 1 for the second, at `volts`.
pub fn burst(volts: f64, cycles: usize, period: usize) -> Vec<ActuatorCommand> {
    let half = period / 2;
    (0..cycles * period)
        .map(|k| {
            let mut c = ActuatorCommand::SAFE;
            c.volts[usize::from(k % period >= half)] = volts;
            c
        })
        .collect()
}

/// Run one burst and the decay after it, open (`kp` 0) or closed at `kp`.
fn ring_and_decay<B: Bench, C: Clock>(
    rig: &mut Rig<B, C>,
    model: &ModalModel,
    options: &Options,
    kp: f64,
    quiet_code: u16,
) -> Result<Decay, CommissionError> {
    let f1 = model.first().frequency_hz;
    let period = rig.ticks_of(1.0 / f1).max(2);
    rig.safe()?;
    rig.pause();
    wait_quiet(rig, f1, quiet_code)?;
    let mut burst_peak: f64 = 0.0;
    let mut last = SensorReading::default();
    rig.set_driving(true);
    for c in burst(rig.limit_v(), options.burst_cycles, period) {
        last = rig.tick(c)?;
        burst_peak = burst_peak.max((last.volts[0] - last.volts[1]).abs());
    }
    let mut controller =
        Controller::new(kp, rig.limit_v()).map_err(|e| CommissionError::Setup(e.to_string()))?;
    if kp > 0.0 {
        controller.arm();
    }
    let quiet_ticks = rig.ticks_of(1.5 / f1);
    let mut readings = Vec::new();
    let (mut quiet, mut grew) = (0, false);
    // The open decay drives nothing: the detectors see it disarmed.
    rig.set_driving(kp > 0.0);
    for _ in 0..rig.ticks_of(options.decay_s) {
        let r = rig.tick(controller.command(&last))?;
        let s = (r.volts[0] - r.volts[1]).abs();
        readings.push(r);
        last = r;
        if s > GROWTH_STOP * burst_peak && burst_peak > 0.0 {
            grew = true;
            break;
        }
        quiet = if rig.code_of(r.volts[0]) <= quiet_code && rig.code_of(r.volts[1]) <= quiet_code {
            quiet + 1
        } else {
            0
        };
        if quiet >= quiet_ticks {
            break;
        }
    }
    controller.disarm();
    rig.safe()?;
    let level = 2.0 * rig.conversion().smallest_reading_v();
    let mut d = decay_of(&readings, rig.period_s(), level, f1, kp);
    d.grew = grew;
    Ok(d)
}

/// Run the check. `kp_max`: the profile's gain (the default small gain stays below it).
pub fn run<B: Bench, C: Clock>(
    rig: &mut Rig<B, C>,
    model: &ModalModel,
    options: &Options,
    kp_max: f64,
    quiet_code: u16,
) -> Result<DampingResult, CommissionError> {
    let kp = options.check_kp.unwrap_or_else(|| check_gain(model, rig.period_s(), kp_max));
    let open = ring_and_decay(rig, model, options, 0.0, quiet_code)?;
    let closed = ring_and_decay(rig, model, options, kp, quiet_code)?;
    let (passed, damping_down, verdict) = judge(&open, &closed);
    Ok(DampingResult {
        passed,
        damping_down,
        verdict,
        kp,
        limit_v: rig.limit_v(),
        open,
        closed,
        model_rate_open_per_s: model_rate(model, rig.period_s(), 0.0),
        model_rate_closed_per_s: model_rate(model, rig.period_s(), kp),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A decaying sine `A e^{−σt} sin(ωt)` as channel readings (the signed
    /// value split over the two channels as the rectifiers do, no dead zone).
    fn decay_readings(sigma: f64, f: f64, rate: f64, seconds: f64) -> Vec<SensorReading> {
        (0..(seconds * rate) as usize)
            .map(|k| {
                let t = k as f64 / rate;
                let v = 5.0 * (-sigma * t).exp() * (std::f64::consts::TAU * f * t).sin();
                SensorReading { volts: [v.max(0.0), (-v).max(0.0)] }
            })
            .collect()
    }

    #[test]
    fn the_decay_rate_of_a_known_envelope() {
        // σ = 0.4/s at 3.59 Hz: every peak (both half waves) sits on 5 e^{−0.4 t}
        // up to the sampling; the fit returns σ within 1 %.
        let d = decay_of(&decay_readings(0.4, 3.59, 1500.0, 3.0), 1.0 / 1500.0, 1.2, 3.59, 5.0);
        let r = d.rate_per_s.unwrap();
        assert!((r - 0.4).abs() < 0.004, "σ {r}");
        // δ = σ T₁ = 0.4/3.59 = 0.1114 per period.
        assert!((d.log_decrement.unwrap() - 0.4 / 3.59).abs() < 0.002);
        assert!(d.peaks >= 2 * 3 * 3, "{} peaks", d.peaks);
    }

    fn decay(kp: f64, rate: Option<f64>, peaks: usize, last: f64) -> Decay {
        Decay {
            kp,
            peaks,
            rate_per_s: rate,
            log_decrement: None,
            damping_ratio: rate.map(|r| r / 22.56),
            r_squared: None,
            peak_v: 4.0,
            last_peak_s: last,
            grew: false,
        }
    }

    #[test]
    fn verdicts() {
        let open = decay(0.0, Some(0.13), 60, 9.0);
        let (ok, down, why) = judge(&open, &decay(4.4, Some(0.40), 20, 3.0));
        assert!(ok && !down, "{why}");
        let (ok, down, why) = judge(&open, &decay(4.4, Some(0.05), 80, 14.0));
        assert!(!ok && down && why.contains("went DOWN") && why.contains("POSITIVE FEEDBACK"), "{why}");
        let (ok, down, why) = judge(&open, &decay(4.4, Some(0.15), 50, 8.0));
        assert!(!ok && !down && why.contains("INCONCLUSIVE"), "{why}");
        let mut grew = decay(4.4, None, 5, 1.0);
        grew.grew = true;
        let (ok, down, why) = judge(&open, &grew);
        assert!(!ok && down && why.contains("GREW"), "{why}");
        let (ok, _, why) = judge(&open, &decay(4.4, None, 2, 0.3));
        assert!(ok, "{why}");
    }

    #[test]
    fn the_burst_alternates_the_actuators_each_half_period() {
        let b = burst(35.0, 2, 4);
        let v: Vec<[f64; 2]> = b.iter().map(|c| c.volts).collect();
        assert_eq!(v[..4], [[35.0, 0.0], [35.0, 0.0], [0.0, 35.0], [0.0, 35.0]]);
        assert_eq!(b.len(), 8);
    }
}
