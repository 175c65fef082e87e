//! Range checks of `[chain.hardware.driver]`, the drivers' measured transfer.
//!
//! - The table: at least 2 and at most [`DRIVER_POINTS_MAX`] points, duty in
//!   0..=1 strictly increasing, volts in 0..=350 strictly monotonic, rising
//!   with the duty unless `inverted = true`, and one end at 0 V (within
//!   [`REST_MAX_V`], what a meter reads at rest): that duty is the software's
//!   safe command. A table without it has no command that switches the
//!   actuator off, and is refused.
//! - `en_low_volts`, `unpowered_volts`: the output with EN low and with the
//!   Pi unpowered must be 0 V too (within [`REST_MAX_V`]): these are the
//!   states the bench falls back to when the software cannot act.
//! - The amplifier configuration (DRV2700 datasheet, SLOS861, section 7.3.5:
//!   "the maximum allowed boost voltage is 105 V") cannot give more than its
//!   boost, so a table above 105 V is refused; its gain steps (section 7.3.4,
//!   GAIN1/GAIN0) are 28.8, 34.8, 38.4 and 40.7 dB, i.e. 27.5, 55.0, 83.2 and
//!   108.4 V/V, and with that configuration `chain.driver_gain_v_per_v` must
//!   be one of them (within 1 %). The flyback configuration's transfer is set
//!   by its feedback network, not by a gain step: the table says what it is.

use super::{num, Checker};
use crate::profile::schema::{DriverConfiguration, RpiDriver};

/// Most points in a driver table.
pub const DRIVER_POINTS_MAX: usize = 32;
/// Highest output, V, that counts as 0 V at rest (a meter's reading on the
/// 350 V range of a switched-off high-voltage stage).
pub const REST_MAX_V: f64 = 1.0;
/// The DRV2700's highest boost voltage, V (datasheet section 7.3.5).
pub const AMPLIFIER_BOOST_MAX_V: f64 = 105.0;
/// The DRV2700 amplifier's gain steps, dB (datasheet section 7.3.4).
pub const AMPLIFIER_GAIN_STEPS_DB: [f64; 4] = [28.8, 34.8, 38.4, 40.7];
/// How far `driver_gain_v_per_v` may be from a gain step (the part's own tolerance).
const GAIN_STEP_TOLERANCE: f64 = 0.01;
/// The bench's output limit, V.
const TABLE_MAX_V: f64 = 350.0;

/// A gain step in V/V: `10^(dB/20)`.
pub fn gain_step_v_per_v(db: f64) -> f64 {
    10f64.powf(db / 20.0)
}

pub(super) fn driver(c: &mut Checker, d: &RpiDriver, driver_gain_v_per_v: f64) {
    let f = |k: &str| format!("chain.hardware.driver.{k}");
    let n = d.duty.len();
    if d.volts.len() != n {
        c.problem(
            f("volts"),
            format!("{} values", d.volts.len()),
            format!("one value per entry of chain.hardware.driver.duty ({n})"),
        );
        return;
    }
    if !(2..=DRIVER_POINTS_MAX).contains(&n) {
        c.problem(f("duty"), format!("{n} points"), format!("from 2 to {DRIVER_POINTS_MAX} measured points"));
        return;
    }
    let mut ok = true;
    for (i, &x) in d.duty.iter().enumerate() {
        if !(0.0..=1.0).contains(&x) {
            c.problem(format!("chain.hardware.driver.duty[{i}]"), num(x), "in [0, 1]: a PWM duty");
            ok = false;
        } else if i > 0 && x <= d.duty[i - 1] {
            c.problem(
                format!("chain.hardware.driver.duty[{i}]"),
                num(x),
                format!("> duty[{}] = {}: the duties strictly increasing", i - 1, num(d.duty[i - 1])),
            );
            ok = false;
        }
    }
    for (i, &v) in d.volts.iter().enumerate() {
        if !(0.0..=TABLE_MAX_V).contains(&v) {
            c.problem(
                format!("chain.hardware.driver.volts[{i}]"),
                num(v),
                "in [0, 350] V: the output the bench allows (measure with EN high and no patch)",
            );
            ok = false;
        }
    }
    for (key, v, state) in [
        ("en_low_volts", d.en_low_volts, "EN low"),
        ("unpowered_volts", d.unpowered_volts, "the Pi unpowered"),
    ] {
        if !(0.0..=REST_MAX_V).contains(&v) {
            c.problem(
                f(key),
                num(v),
                format!(
                    "in [0, {}] V: the output with {state} is where the bench falls back when the software \
                     cannot act, and must be 0 V (pull EN down at the driver and check the wiring: \
                     docs/raspberry-pi.md)",
                    num(REST_MAX_V)
                ),
            );
        }
    }
    if !ok {
        return;
    }
    // Strictly monotonic, in the direction `inverted` says.
    let rising = d.volts.windows(2).all(|w| w[1] > w[0]);
    let falling = d.volts.windows(2).all(|w| w[1] < w[0]);
    if !(rising || falling) {
        c.problem(
            f("volts"),
            format!("{:?}", d.volts),
            "strictly monotonic along the duty (rising, or falling with inverted = true): a table the \
             software can invert; measure again or leave out the points of a flat or folding part",
        );
        return;
    }
    if rising && d.inverted {
        c.problem(
            f("inverted"),
            "true",
            "false: the volts rise with the duty in chain.hardware.driver.volts",
        );
    } else if falling && !d.inverted {
        c.problem(
            f("inverted"),
            "false",
            "true: the volts fall as the duty rises in chain.hardware.driver.volts (a control input at \
             the feedback node); or wire the driver so that a higher duty gives a higher output",
        );
    }
    let (zero_i, zero_v) = if rising { (0, d.volts[0]) } else { (n - 1, d.volts[n - 1]) };
    if zero_v > REST_MAX_V {
        c.problem(
            format!("chain.hardware.driver.volts[{zero_i}]"),
            num(zero_v),
            format!(
                "≤ {} V: the table needs a duty that gives 0 V (the software's safe command); with none, \
                 nothing the Pi writes switches the actuator off",
                num(REST_MAX_V)
            ),
        );
    }
    if d.configuration == DriverConfiguration::Amplifier {
        let top = d.volts.iter().copied().fold(0.0, f64::max);
        if top > AMPLIFIER_BOOST_MAX_V {
            c.problem(
                f("volts"),
                format!("up to {} V", num(top)),
                format!(
                    "≤ {} V with configuration = \"amplifier\": the DRV2700's boost is at most 105 V \
                     (datasheet section 7.3.5); 0–350 V needs configuration = \"flyback\"",
                    num(AMPLIFIER_BOOST_MAX_V)
                ),
            );
        }
        let steps = AMPLIFIER_GAIN_STEPS_DB.map(gain_step_v_per_v);
        let near = steps.iter().any(|g| (driver_gain_v_per_v / g - 1.0).abs() <= GAIN_STEP_TOLERANCE);
        if !near {
            c.problem(
                "chain.driver_gain_v_per_v",
                num(driver_gain_v_per_v),
                format!(
                    "a DRV2700 gain step with configuration = \"amplifier\" (GAIN1/GAIN0: 28.8, 34.8, 38.4, \
                     40.7 dB = {:.1}, {:.1}, {:.1}, {:.1} V/V, datasheet section 7.3.4)",
                    steps[0], steps[1], steps[2], steps[3]
                ),
            );
        }
    }
}

/// The table's highest output, V (for the reach check); `None` for a table
/// already refused.
pub(super) fn table_max_v(d: &RpiDriver) -> Option<f64> {
    let monotonic = d.volts.windows(2).all(|w| w[1] > w[0]) || d.volts.windows(2).all(|w| w[1] < w[0]);
    let ok = d.volts.len() == d.duty.len()
        && d.volts.len() >= 2
        && monotonic
        && d.volts.iter().all(|v| v.is_finite());
    ok.then(|| d.volts.iter().copied().fold(0.0, f64::max))
}
