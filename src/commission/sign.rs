//! Step 3: the sign test. With the link at rest, a train of pulses at the
//! low limit on one actuator (one pulse of half a period per first-mode
//! period of the model, the other actuator at 0 V), then the free response;
//! the same for the other actuator. A single half-period pulse would do in
//! principle, but at 35 V it gives the paper's bench about 0.63 V at the
//! sensor, at the rectifier's 0.6 V drop; each further resonant pulse adds
//! about as much again.
//!
//! The prediction is the model's for exactly the commands sent: the modal
//! plant of `model` (actuator coupling χ, sensor sensitivity and corner)
//! discretised at the loop's period, with the bench's one-sample delay,
//! and passed through the same chain (rectifier, divider, ADC codes) as the
//! readings. Compared on the signed reading `v̂₀ − v̂₁` (channel 1 reads the
//! opposite face):
//!
//! - the correlation coefficient ρ of measured and predicted: the sign. At
//!   or above [`CORRELATION_PASS`] the wiring is the model's (the
//!   stabilising one, `χ s > 0`); at or below [`CORRELATION_WRONG`] the
//!   response is reversed: a swapped sensor or actuator channel, a patch
//!   reversed, OUT+/OUT− swapped. Closing the loop would be positive
//!   feedback: refused. In between the test is inconclusive (also a fail).
//! - the least-squares size ratio (measured = ratio · predicted): within
//!   [`SIZE_MIN`]..=[`SIZE_MAX`], the tolerance of an uncalibrated model
//!   (the sensor sensitivity, ζ, the driver gain); outside it the profile
//!   is not this bench (calibrate it first: `avc-tui fit`).
//! - each sensor channel must leave code 0 when the model says it does:
//!   a dead channel or an open MISO reads 0 for ever (checked before the
//!   correlation, which all zeros leave at 0).

use serde::{Deserialize, Serialize};

use super::{CommissionError, Options, Rig};
use crate::bench::chain::RpiConversion;
use crate::bench::{ActuatorCommand, Bench, SensorReading};
use crate::control::Clock;
use crate::model::state_space::{zoh, ContinuousPlant, INPUT_U};
use crate::model::ModalModel;

pub const CORRELATION_PASS: f64 = 0.7;
pub const CORRELATION_WRONG: f64 = -0.3;
pub const SIZE_MIN: f64 = 0.5;
pub const SIZE_MAX: f64 = 2.0;
/// Longest wait for the link to come to rest before a pulse train, s.
pub const QUIET_WAIT_MAX_S: f64 = 60.0;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PulseResult {
    pub actuator: usize,
    pub pulse_v: f64,
    pub pulses: usize,
    pub pulse_s: f64,
    pub correlation: f64,
    pub size_ratio: f64,
    /// Largest |v̂₀ − v̂₁| measured and predicted, V.
    pub measured_peak_v: f64,
    pub predicted_peak_v: f64,
    /// Samples with a non-zero code per sensor channel, measured and predicted.
    pub measured_nonzero: [usize; 2],
    pub predicted_nonzero: [usize; 2],
    pub passed: bool,
    /// The response is reversed: positive feedback if the loop were closed.
    pub wrong_sign: bool,
    pub verdict: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SignResult {
    pub passed: bool,
    pub wrong_sign: bool,
    pub verdict: String,
    pub pulses: Vec<PulseResult>,
}

/// The model's sensor voltage (channel 0, linear, before the chain) at each
/// reading of a window whose tick `i` wrote `commands[i]`, starting at rest:
/// the command written after reading `i` is applied over `[t_{i+1}, t_{i+2})`
/// and first seen by reading `i + 2` (the bench's one-sample delay).
pub fn predict(
    model: &ModalModel,
    period_s: f64,
    conversion: &RpiConversion,
    commands: &[ActuatorCommand],
) -> Vec<f64> {
    let d = zoh(&ContinuousPlant::from_model(model), period_s);
    let n = d.phi.nrows();
    let gamma: Vec<f64> = d.gamma.column(INPUT_U).iter().copied().collect();
    let mut x = vec![0.0; n];
    let mut next = vec![0.0; n];
    let mut out = Vec::with_capacity(commands.len());
    for i in 0..commands.len() {
        let u = match i.checked_sub(2).map(|j| commands[j]) {
            Some(c) => conversion.apply(c.volts[0]) - conversion.apply(c.volts[1]),
            None => 0.0,
        };
        for (r, slot) in next.iter_mut().enumerate() {
            *slot = (0..n).map(|c| d.phi[(r, c)] * x[c]).sum::<f64>() + gamma[r] * u;
        }
        std::mem::swap(&mut x, &mut next);
        out.push(x[n - 1]);
    }
    out
}

/// What the chain reads for a true sensor voltage `v` (channel 1 sees `−v`).
pub fn through_chain(conversion: &RpiConversion, v: f64) -> SensorReading {
    SensorReading {
        volts: [
            conversion.reconstruct(conversion.code_for(v)),
            conversion.reconstruct(conversion.code_for(-v)),
        ],
    }
}

/// Correlation coefficient and least-squares size ratio of `measured` on `predicted`.
pub fn compare(measured: &[f64], predicted: &[f64]) -> (f64, f64) {
    let smp: f64 = measured.iter().zip(predicted).map(|(m, p)| m * p).sum();
    let smm: f64 = measured.iter().map(|m| m * m).sum();
    let spp: f64 = predicted.iter().map(|p| p * p).sum();
    let corr = if smm > 0.0 && spp > 0.0 { smp / (smm * spp).sqrt() } else { 0.0 };
    let ratio = if spp > 0.0 { smp / spp } else { 0.0 };
    (corr, ratio)
}

/// One actuator's response judged.
#[derive(Debug, Clone, PartialEq)]
pub struct Judged {
    pub passed: bool,
    pub wrong_sign: bool,
    pub verdict: String,
    pub correlation: f64,
    pub size_ratio: f64,
    pub measured_peak_v: f64,
    pub predicted_peak_v: f64,
    pub measured_nonzero: [usize; 2],
    pub predicted_nonzero: [usize; 2],
}

/// Judge one actuator's response (pure, for the tests).
pub fn judge(
    actuator: usize,
    measured: &[SensorReading],
    predicted: &[SensorReading],
    smallest_reading_v: f64,
) -> Judged {
    let signed = |r: &SensorReading| r.volts[0] - r.volts[1];
    let m: Vec<f64> = measured.iter().map(signed).collect();
    let p: Vec<f64> = predicted.iter().map(signed).collect();
    let (corr, ratio) = compare(&m, &p);
    let peak = |x: &[f64]| x.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    let (mp, pp) = (peak(&m), peak(&p));
    let nonzero = |rs: &[SensorReading], ch: usize| rs.iter().filter(|r| r.volts[ch] != 0.0).count();
    let mn = [nonzero(measured, 0), nonzero(measured, 1)];
    let pn = [nonzero(predicted, 0), nonzero(predicted, 1)];
    let stats = |passed: bool, wrong_sign: bool, verdict: String| Judged {
        passed,
        wrong_sign,
        verdict,
        correlation: corr,
        size_ratio: ratio,
        measured_peak_v: mp,
        predicted_peak_v: pp,
        measured_nonzero: mn,
        predicted_nonzero: pn,
    };
    let head = format!("actuator {actuator}: correlation {corr:.3}, size {ratio:.2} of the model's (peak {mp:.2} V, model {pp:.2} V)");
    if pp < 2.0 * smallest_reading_v {
        let why = format!(
            "{head}: INCONCLUSIVE: the model predicts a peak of only {pp:.2} V, too close to the rectifier's dead zone \
             ({smallest_reading_v:.2} V); give more pulses"
        );
        return stats(false, false, why);
    }
    if corr <= CORRELATION_WRONG {
        let why = format!(
            "{head}: WRONG SIGN: the sensors answer this actuator reversed (a swapped sensor or actuator channel, a \
             reversed patch, OUT+/OUT- swapped): closing the loop would be POSITIVE FEEDBACK. Refused: fix the \
             wiring, then commission again"
        );
        return stats(false, true, why);
    }
    for ch in 0..2 {
        if pn[ch] > 0 && mn[ch] == 0 {
            let why = format!(
                "{head}: sensor channel {ch} never left code 0 where the model reads {} non-zero samples: a dead \
                 channel, an open MISO or a broken rectifier",
                pn[ch]
            );
            return stats(false, false, why);
        }
    }
    if corr < CORRELATION_PASS {
        let why = format!(
            "{head}: INCONCLUSIVE: the response does not follow the model (correlation below {CORRELATION_PASS}): \
             the link was not at rest, or the model's first mode is not this bench's (calibrate: avc-tui fit)"
        );
        return stats(false, false, why);
    }
    if !(SIZE_MIN..=SIZE_MAX).contains(&ratio) {
        let why = format!(
            "{head}: the size is outside {SIZE_MIN}..={SIZE_MAX} of the model's: the profile is not this bench (its \
             sensor circuit, calibration or driver gain); calibrate it (avc-tui fit) and commission again"
        );
        return stats(false, false, why);
    }
    stats(true, false, format!("{head}: sign and size as the model's"))
}

/// Tick at 0 V until both channels have read at most `quiet_code` for 1.5
/// first-mode periods in a row.
pub fn wait_quiet<B: Bench, C: Clock>(
    rig: &mut Rig<B, C>,
    first_mode_hz: f64,
    quiet_code: u16,
) -> Result<(), CommissionError> {
    let need = rig.ticks_of(1.5 / first_mode_hz);
    let most = rig.ticks_of(QUIET_WAIT_MAX_S);
    let mut quiet = 0;
    for _ in 0..most {
        let r = rig.tick(ActuatorCommand::SAFE)?;
        if rig.code_of(r.volts[0]) <= quiet_code && rig.code_of(r.volts[1]) <= quiet_code {
            quiet += 1;
            if quiet >= need {
                return Ok(());
            }
        } else {
            quiet = 0;
        }
    }
    Err(CommissionError::Setup(format!(
        "the link did not come to rest within {QUIET_WAIT_MAX_S} s (codes above {quiet_code}): stop the shaker and \
         anything touching the link, then commission again"
    )))
}

/// The commands of a pulse train on `actuator`: `pulses` first-mode periods
/// of `half` ticks at `volts` then the rest of the period at 0, then `tail` ticks at 0.
pub fn pulse_train(
    actuator: usize,
    volts: f64,
    pulses: usize,
    period: usize,
    half: usize,
    tail: usize,
) -> Vec<ActuatorCommand> {
    let mut out = Vec::with_capacity(pulses * period + tail);
    for _ in 0..pulses {
        for k in 0..period {
            let mut c = ActuatorCommand::SAFE;
            if k < half {
                c.volts[actuator] = volts;
            }
            out.push(c);
        }
    }
    out.extend(std::iter::repeat_n(ActuatorCommand::SAFE, tail));
    out
}

/// Run the sign test on both actuators. `quiet_code`: the rest step's deadband.
pub fn run<B: Bench, C: Clock>(
    rig: &mut Rig<B, C>,
    model: &ModalModel,
    options: &Options,
    quiet_code: u16,
) -> Result<SignResult, CommissionError> {
    let f1 = model.first().frequency_hz;
    let period = rig.ticks_of(1.0 / f1).max(2);
    let half = (period / 2).max(1);
    let tail = 3 * period;
    let conv = *rig.conversion();
    let pulse_v = rig.limit_v();
    let mut pulses = Vec::new();
    for actuator in 0..2 {
        rig.safe()?;
        rig.pause();
        wait_quiet(rig, f1, quiet_code)?;
        let commands = pulse_train(actuator, pulse_v, options.sign_pulses, period, half, tail);
        let mut measured = Vec::with_capacity(commands.len());
        rig.set_driving(true);
        for &c in &commands {
            measured.push(rig.tick(c)?);
        }
        rig.safe()?;
        let predicted: Vec<SensorReading> = predict(model, rig.period_s(), &conv, &commands)
            .into_iter()
            .map(|v| through_chain(&conv, v))
            .collect();
        let j = judge(actuator, &measured, &predicted, conv.smallest_reading_v());
        let passed = j.passed;
        pulses.push(PulseResult {
            actuator,
            pulse_v: conv.apply(pulse_v),
            pulses: options.sign_pulses,
            pulse_s: half as f64 * rig.period_s(),
            correlation: j.correlation,
            size_ratio: j.size_ratio,
            measured_peak_v: j.measured_peak_v,
            predicted_peak_v: j.predicted_peak_v,
            measured_nonzero: j.measured_nonzero,
            predicted_nonzero: j.predicted_nonzero,
            passed: j.passed,
            wrong_sign: j.wrong_sign,
            verdict: j.verdict,
        });
        if !passed {
            break;
        }
    }
    let passed = pulses.len() == 2 && pulses.iter().all(|p| p.passed);
    let wrong_sign = pulses.iter().any(|p| p.wrong_sign);
    let words = pulses.iter().map(|p| p.verdict.clone()).collect::<Vec<_>>().join("; ");
    let verdict = format!("sign test {}: {words}", if passed { "PASS" } else { "FAIL" });
    Ok(SignResult { passed, wrong_sign, verdict, pulses })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{CalibrationReport, Mode};
    use crate::profile::RpiChain;

    /// One undamped mode, no sensor corner: `v = −s·P` exactly.
    fn oscillator(chi: f64, s: f64) -> ModalModel {
        ModalModel {
            modes: vec![Mode {
                frequency_hz: 3.0,
                damping_ratio: 0.0,
                tip_shape: 1.0,
                participation: 0.1,
                actuator_coupling: chi,
                sensor_coupling: 1e-6,
                sensor_sensitivity: s,
            }],
            sensor_corner_rad_s: 0.0,
            length_m: 0.3,
            calibration: CalibrationReport { uncalibrated_first_mode_hz: 3.0, stiffness_scale: 1.0 },
        }
    }

    #[test]
    fn the_prediction_is_the_closed_form_pulse_response() {
        // A rectangular pulse U over [τ0, τ0 + τ] on P̈ = −ω²P + χu:
        // P(t) = χU/ω² [cos ω(t − τ0 − τ) − cos ω(t − τ0)] after it, and v = −s P.
        let (chi, s, rate) = (2e-3, 120.0, 1000.0);
        let model = oscillator(chi, s);
        let conv = RpiConversion::new(&RpiChain::paper()).unwrap();
        // 100 ticks of command 0.349998·100 = 34.9998 V (exactly 100 PWM counts) on actuator 0.
        let u = conv.apply(35.0);
        assert!((u - 34.9998).abs() < 1e-9);
        let commands = pulse_train(0, 35.0, 1, 333, 100, 400);
        let v = predict(&model, 1.0 / rate, &conv, &commands);
        let w = model.first().omega();
        // Written at ticks 0..100, applied over [t_1, t_101).
        let (t0, tau) = (1.0 / rate, 100.0 / rate);
        for k in [150usize, 300, 500, 700] {
            let t = k as f64 / rate;
            let p = chi * u / (w * w) * ((w * (t - t0 - tau)).cos() - (w * (t - t0)).cos());
            assert!(
                (v[k] - (-s * p)).abs() < 1e-9 * (s * chi * u / (w * w)),
                "tick {k}: {} vs {}",
                v[k],
                -s * p
            );
        }
        // The other actuator gives exactly the opposite.
        let other = predict(&model, 1.0 / rate, &conv, &pulse_train(1, 35.0, 1, 333, 100, 400));
        assert!(v.iter().zip(&other).all(|(a, b)| (a + b).abs() < 1e-15));
    }

    #[test]
    fn correlation_and_size_by_hand() {
        // m = 2p: correlation 1, ratio 2; m = −p: −1, −1.
        let p = [1.0, -2.0, 0.5];
        let (c, r) = compare(&[2.0, -4.0, 1.0], &p);
        assert!((c - 1.0).abs() < 1e-15 && (r - 2.0).abs() < 1e-15);
        let (c, r) = compare(&[-1.0, 2.0, -0.5], &p);
        assert!((c + 1.0).abs() < 1e-15 && (r + 1.0).abs() < 1e-15);
        assert_eq!(compare(&[0.0; 3], &p), (0.0, 0.0));
    }

    #[test]
    fn verdicts() {
        let conv = RpiConversion::new(&RpiChain::paper()).unwrap();
        let reading = |v: f64| through_chain(&conv, v);
        let wave: Vec<f64> = (0..400).map(|k| 3.0 * (k as f64 * 0.05).sin()).collect();
        let pred: Vec<_> = wave.iter().map(|&v| reading(v)).collect();
        let same: Vec<_> = wave.iter().map(|&v| reading(1.1 * v)).collect();
        let reversed: Vec<_> = wave.iter().map(|&v| reading(-v)).collect();
        let small = conv.smallest_reading_v();
        let j = judge(0, &same, &pred, small);
        assert!(j.passed && !j.wrong_sign, "{}", j.verdict);
        assert!((j.correlation - 1.0).abs() < 0.01 && (j.size_ratio - 1.1).abs() < 0.02, "{j:?}");
        let j = judge(1, &reversed, &pred, small);
        let why = &j.verdict;
        assert!(
            !j.passed && j.wrong_sign && why.contains("WRONG SIGN") && why.contains("POSITIVE FEEDBACK"),
            "{why}"
        );
        // A channel that never leaves zero (the other one still answers).
        let dead: Vec<_> = same.iter().map(|r| SensorReading { volts: [0.0, r.volts[1]] }).collect();
        let j = judge(0, &dead, &pred, small);
        assert!(!j.passed && !j.wrong_sign, "{}", j.verdict);
        // Too big for the model: 3× the prediction.
        let big: Vec<_> = wave.iter().map(|&v| reading(3.0 * v)).collect();
        let j = judge(0, &big, &pred, small);
        assert!(!j.passed && !j.wrong_sign && j.verdict.contains("outside 0.5..=2"), "{}", j.verdict);
        // All zeros (an open MISO): no correlation, inconclusive, not passed.
        let zeros = vec![SensorReading::default(); 400];
        let j = judge(0, &zeros, &pred, small);
        assert!(
            !j.passed && !j.wrong_sign && j.verdict.contains("channel 0 never left code 0"),
            "{}",
            j.verdict
        );
    }
}
