//! Step 2: the driver table. Each actuator in turn (the other at 0 V) is
//! held at duty steps from 0 up to the low limit (by the profile's nominal
//! gain), long enough for the RC filter and the driver to settle, and the
//! operator reads its output with a meter; then, at the highest step, with
//! the drivers' EN held low. The volts with the Pi switched off are asked
//! for too (measured before the session: the program cannot be off and ask).
//!
//! Stopped at once (the bench made safe before anything else) when duty 0
//! reads above [`ZERO_TOLERANCE_V`] (an inverted control input, as on a
//! flyback driver commanded through its feedback node, or a biased one: the
//! software's safe state would not be 0 V) or when any step reads above the
//! low limit by more than the meter's and the gain's tolerance.
//!
//! Checked afterwards: each actuator's volts strictly increasing with the
//! duty (monotonic), 0 V reachable (at duty 0, at EN low, unpowered), the
//! measured slope within ±[`GAIN_TOLERANCE`] of the profile's
//! `pwm_full_scale_v · driver_gain_v_per_v`, and the two drivers alike
//! (the software assumes one transfer for both). The result proposes the
//! `[chain.hardware.driver]` table: the two drivers' mean at each duty.

use serde::{Deserialize, Serialize};

use super::{twin_volts, CommissionError, MeterRequest, MeterWhat, Operator, Options, Rig};
use crate::bench::{ActuatorCommand, Bench};
use crate::control::Clock;

/// A reading at or below this is 0 V (a handheld meter on a 350 V range, and
/// the DRV2700's output offset), V.
pub const ZERO_TOLERANCE_V: f64 = 1.0;
/// Largest relative difference between the measured and the profile's gain.
pub const GAIN_TOLERANCE: f64 = 0.2;
/// Largest difference between the two drivers at a step: this fraction of
/// the larger reading, or [`ZERO_TOLERANCE_V`] if that is more.
pub const MATCH_TOLERANCE: f64 = 0.1;

/// The `[chain.hardware.driver]` table of the profile format.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DriverTable {
    /// `"amplifier"` or `"flyback"`.
    pub configuration: String,
    pub inverted: bool,
    /// PWM duty 0..=1, strictly increasing.
    pub duty: Vec<f64>,
    /// Measured output volts at each duty.
    pub volts: Vec<f64>,
    pub en_low_volts: f64,
    pub unpowered_volts: f64,
}

impl DriverTable {
    /// The table as the profile's TOML.
    pub fn to_toml(&self) -> String {
        // `{:?}` keeps the decimal point (35.0, not 35): TOML floats, not integers.
        let list = |v: &[f64]| v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", ");
        format!(
            "[chain.hardware.driver]\nconfiguration = \"{}\"\ninverted = {}\nduty  = [{}]\nvolts = [{}]\n\
             en_low_volts = {:?}\nunpowered_volts = {:?}\n",
            self.configuration,
            self.inverted,
            list(&self.duty),
            list(&self.volts),
            self.en_low_volts,
            self.unpowered_volts
        )
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DriverResult {
    pub passed: bool,
    pub verdict: String,
    /// The low limit the steps went up to, V (by the nominal gain).
    pub table_limit_v: f64,
    /// Duty of each step (quantised to the PWM's resolution).
    pub duty: Vec<f64>,
    /// Measured volts per actuator at each step (fewer when stopped early).
    pub volts: [Vec<f64>; 2],
    pub en_low_volts: [Option<f64>; 2],
    pub unpowered_volts: [f64; 2],
    /// The profile's `pwm_full_scale_v · driver_gain_v_per_v`, V per unit duty.
    pub nominal_v_per_duty: f64,
    /// Least-squares slope of each actuator's readings, V per unit duty.
    pub measured_v_per_duty: [Option<f64>; 2],
    /// The proposed `[chain.hardware.driver]` (only when the step passed).
    pub proposed: Option<DriverTable>,
}

/// `b > a` (false for NaN).
fn rises(a: f64, b: f64) -> bool {
    b.partial_cmp(&a) == Some(std::cmp::Ordering::Greater)
}

/// `v > limit`, or NaN (a reading that is no number is never within a limit).
fn above(v: f64, limit: f64) -> bool {
    v.is_nan() || v > limit
}

/// Least-squares slope of `y` on `x`.
fn slope(x: &[f64], y: &[f64]) -> Option<f64> {
    let n = x.len().min(y.len());
    if n < 2 {
        return None;
    }
    let (mx, my) = (x[..n].iter().sum::<f64>() / n as f64, y[..n].iter().sum::<f64>() / n as f64);
    let sxx: f64 = x[..n].iter().map(|a| (a - mx).powi(2)).sum();
    let sxy: f64 = x[..n].iter().zip(&y[..n]).map(|(a, b)| (a - mx) * (b - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// What is wrong with a measured table (empty: nothing). Pure, for the tests.
pub fn problems(
    duty: &[f64],
    volts: &[Vec<f64>; 2],
    en_low: &[Option<f64>; 2],
    unpowered: &[f64; 2],
    nominal_v_per_duty: f64,
) -> Vec<String> {
    let mut out = Vec::new();
    if duty.windows(2).any(|w| !rises(w[0], w[1])) {
        out.push(format!("the duties {duty:?} are not strictly increasing"));
    }
    for (a, v) in volts.iter().enumerate() {
        if v.len() != duty.len() {
            out.push(format!("actuator {a}: {} readings for {} duty steps", v.len(), duty.len()));
            continue;
        }
        if let Some(j) = v.windows(2).position(|w| !rises(w[0], w[1])) {
            out.push(format!(
                "actuator {a}: NOT MONOTONIC: {} V at duty {} then {} V at duty {} (the output must rise with every \
                 duty step: check the RC filter, the driver's input and the meter)",
                v[j],
                duty[j],
                v[j + 1],
                duty[j + 1]
            ));
        }
        let lowest = v.iter().copied().fold(f64::INFINITY, f64::min);
        if above(lowest, ZERO_TOLERANCE_V) {
            out.push(format!(
                "actuator {a}: NO 0 V: no duty gives 0 V (lowest {lowest} V, tolerance {ZERO_TOLERANCE_V} V): the \
                 software's safe state would drive the patch"
            ));
        }
        match en_low[a] {
            Some(e) if e > ZERO_TOLERANCE_V => out.push(format!(
                "actuator {a}: {e} V with EN low: EN does not switch the output off, so neither the fault path nor \
                 a hardware watchdog can"
            )),
            _ => {}
        }
        if unpowered[a] > ZERO_TOLERANCE_V {
            out.push(format!(
                "actuator {a}: {} V with the Pi off: an unpowered Pi must leave the output at 0 V",
                unpowered[a]
            ));
        }
        if let Some(s) = slope(duty, v) {
            if (s / nominal_v_per_duty - 1.0).abs() > GAIN_TOLERANCE {
                out.push(format!(
                    "actuator {a}: the output rises {s:.1} V per unit duty, the profile's pwm_full_scale_v · \
                     driver_gain_v_per_v says {nominal_v_per_duty:.1} (more than {:.0} % apart): correct the \
                     profile or the driver's gain setting",
                    GAIN_TOLERANCE * 100.0
                ));
            }
        }
    }
    if volts[0].len() == volts[1].len() {
        for (j, (a, b)) in volts[0].iter().zip(&volts[1]).enumerate() {
            if (a - b).abs() > (MATCH_TOLERANCE * a.abs().max(b.abs())).max(ZERO_TOLERANCE_V) {
                out.push(format!(
                    "the drivers differ at duty {}: {a} V and {b} V (the software assumes one transfer for both)",
                    duty[j]
                ));
                break;
            }
        }
    }
    out
}

/// Run the step: unpowered readings, the duty steps of each actuator, EN low.
pub fn run<B: Bench, C: Clock>(
    rig: &mut Rig<B, C>,
    options: &Options,
    op: &mut dyn Operator,
) -> Result<DriverResult, CommissionError> {
    let conv = *rig.conversion();
    let limit = rig.limit_v();
    let steps = conv.pwm_steps();
    let top = conv.duty_count_for(limit);
    let nominal = conv.volts_for_duty(1.0);
    let counts: Vec<u32> = (0..=options.table_steps)
        .map(|j| (f64::from(top) * j as f64 / options.table_steps as f64).round() as u32)
        .collect();
    let duty: Vec<f64> = counts.iter().map(|&c| f64::from(c) / f64::from(steps)).collect();
    let settle = rig.ticks_of(options.settle_s).max(2);
    let twin_zero = rig.bench().truth().map(|_| 0.0);
    rig.safe()?;
    rig.pause();
    let mut result = DriverResult {
        passed: false,
        verdict: String::new(),
        table_limit_v: limit,
        duty: duty.clone(),
        volts: [Vec::new(), Vec::new()],
        en_low_volts: [None, None],
        unpowered_volts: [0.0; 2],
        nominal_v_per_duty: nominal,
        measured_v_per_duty: [None, None],
        proposed: None,
    };
    op.say("Give first each output's volts measured with the Pi switched off (before this session).");
    for a in 0..2 {
        let v = op.meter(&MeterRequest { what: MeterWhat::Unpowered { actuator: a }, twin_v: twin_zero })?;
        result.unpowered_volts[a] = v;
    }
    let stop_above = limit * (1.0 + GAIN_TOLERANCE) + 2.0 * ZERO_TOLERANCE_V;
    for a in 0..2 {
        for (j, &d) in duty.iter().enumerate() {
            let mut volts = [0.0; 2];
            volts[a] = conv.volts_for_duty(d);
            rig.hold(ActuatorCommand { volts }, settle)?;
            rig.pause();
            let what = MeterWhat::Duty { actuator: a, step: j, duty: d, nominal_v: volts[a] };
            let v = op.meter(&MeterRequest { what, twin_v: twin_volts(rig.bench(), a) })?;
            result.volts[a].push(v);
            let stop = if j == 0 && above(v.abs(), ZERO_TOLERANCE_V) {
                Some(format!(
                    "actuator {a} reads {v} V at duty 0, the software's safe state (tolerance {ZERO_TOLERANCE_V} V): \
                     STOPPED. An inverted or biased control input (a flyback driver commanded through its feedback \
                     node gives a HIGH output at a low input): fix the wiring before anything else"
                ))
            } else if above(v.abs(), stop_above) {
                Some(format!(
                    "actuator {a} reads {v} V at duty {d} (nominally {:.1} V), above the low limit {limit} V: \
                     STOPPED. The driver's gain or configuration is not the profile's",
                    volts[a]
                ))
            } else {
                None
            };
            if let Some(why) = stop {
                rig.safe()?;
                result.verdict = format!("driver table FAIL: {why}");
                return Ok(result);
            }
        }
        // Still at the highest step: the operator holds EN low (the e-stop) and reads again.
        let top_duty = duty[duty.len() - 1];
        let v = op.meter(&MeterRequest {
            what: MeterWhat::EnLow { actuator: a, duty: top_duty },
            twin_v: twin_zero,
        })?;
        result.en_low_volts[a] = Some(v);
        rig.safe()?;
        rig.pause();
    }
    result.measured_v_per_duty = [slope(&duty, &result.volts[0]), slope(&duty, &result.volts[1])];
    let found = problems(&duty, &result.volts, &result.en_low_volts, &result.unpowered_volts, nominal);
    if found.is_empty() {
        let volts: Vec<f64> = result.volts[0]
            .iter()
            .zip(&result.volts[1])
            .map(|(a, b)| ((a + b) / 2.0 * 1e3).round() / 1e3)
            .collect();
        let table = DriverTable {
            configuration: options.driver_configuration.clone(),
            inverted: false,
            duty: duty.clone(),
            volts,
            en_low_volts: result.en_low_volts.iter().flatten().copied().fold(0.0, f64::max),
            unpowered_volts: result.unpowered_volts.iter().copied().fold(0.0, f64::max),
        };
        result.passed = true;
        result.verdict = format!(
            "driver table PASS: {} steps to {limit} V, monotonic, 0 V at duty 0, at EN low and unpowered; \
             {:.1} and {:.1} V per unit duty (profile {nominal:.1}); proposed:\n{}",
            duty.len(),
            result.measured_v_per_duty[0].unwrap_or(f64::NAN),
            result.measured_v_per_duty[1].unwrap_or(f64::NAN),
            table.to_toml()
        );
        result.proposed = Some(table);
    } else {
        result.verdict = format!("driver table FAIL: {}", found.join("; "));
    }
    Ok(result)
}

#[cfg(test)]
mod tests {
    use super::*;

    const DUTY: [f64; 5] = [0.0, 0.025, 0.05, 0.075, 0.1];

    fn ok() -> [Vec<f64>; 2] {
        // 350 V per unit duty, the profile's nominal gain by hand: 0, 8.75, 17.5, 26.25, 35.
        let v = DUTY.iter().map(|d| d * 350.0).collect::<Vec<_>>();
        [v.clone(), v]
    }

    #[test]
    fn a_good_table_has_no_problems() {
        let p = problems(&DUTY, &ok(), &[Some(0.0), Some(0.2)], &[0.0, 0.0], 350.0);
        assert!(p.is_empty(), "{p:?}");
        assert!((slope(&DUTY, &ok()[0]).unwrap() - 350.0).abs() < 1e-9);
    }

    #[test]
    fn a_table_that_falls_is_not_monotonic() {
        let mut v = ok();
        v[1][3] = 15.0;
        let p = problems(&DUTY, &v, &[Some(0.0); 2], &[0.0; 2], 350.0);
        assert!(
            p.iter().any(|s| s.contains("actuator 1: NOT MONOTONIC: 17.5 V at duty 0.05 then 15 V")),
            "{p:?}"
        );
    }

    #[test]
    fn no_zero_volts_anywhere_is_refused() {
        let v = [DUTY.iter().map(|d| 5.0 + d * 350.0).collect::<Vec<_>>(), ok()[1].clone()];
        let p = problems(&DUTY, &v, &[Some(0.0); 2], &[0.0; 2], 350.0);
        assert!(p.iter().any(|s| s.contains("actuator 0: NO 0 V")), "{p:?}");
        let p = problems(&DUTY, &ok(), &[Some(40.0), Some(0.0)], &[0.0, 3.0], 350.0);
        assert!(p.iter().any(|s| s.contains("40 V with EN low")), "{p:?}");
        assert!(p.iter().any(|s| s.contains("3 V with the Pi off")), "{p:?}");
    }

    #[test]
    fn a_gain_off_the_profile_and_unlike_drivers_fail() {
        // Amplifier configuration, gain step 50 V/V at 3.3 V: 165 V per unit duty.
        let v = DUTY.iter().map(|d| d * 165.0).collect::<Vec<_>>();
        let p = problems(&DUTY, &[v.clone(), ok()[1].clone()], &[Some(0.0); 2], &[0.0; 2], 350.0);
        assert!(p.iter().any(|s| s.contains("actuator 0: the output rises 165.0 V")), "{p:?}");
        assert!(
            p.iter().any(|s| s.contains("the drivers differ at duty 0.025: 4.125 V and 8.75 V")),
            "{p:?}"
        );
    }

    #[test]
    fn the_proposed_table_is_the_profile_shape() {
        let t = DriverTable {
            configuration: "flyback".into(),
            inverted: false,
            duty: vec![0.0, 0.05, 0.1],
            volts: vec![0.0, 17.5, 35.0],
            en_low_volts: 0.0,
            unpowered_volts: 0.0,
        };
        let text = t.to_toml();
        let v: toml::Value = toml::from_str(&text).unwrap();
        let d = &v["chain"]["hardware"]["driver"];
        assert_eq!(d["configuration"].as_str(), Some("flyback"));
        assert_eq!(d["volts"].as_array().unwrap().len(), 3);
        assert_eq!(d["volts"][2].as_float(), Some(35.0));
    }
}
