//! Range checks of the controller and the signal chain.
//!
//! - Actuator limit: the DRV2700 drivers could give 500 V, but the PZT
//!   actuators take −60..360 V, so the bench limits each face to 0..350 V
//!   (paper section 3.1). Nothing above 350 V is accepted.
//! - MCP3008 (Microchip DS21295): SPI clock ≤ 3.6 MHz at VDD = 5 V, ≤ 1.35 MHz
//!   at 2.7 V; VREF ≤ VDD ≤ 5.5 V. A single-ended read is a 3-byte frame,
//!   24 clocks, and the loop reads two channels (one per face) per sample, so
//!   the loop can run at most at `spi_clock_hz / 48`. The converter's own
//!   200 ksps (at 5 V) over two channels caps it at 100 kHz whatever the clock.
//! - dSPACE MicroLabBox: the loop is allowed up to 100 kHz.
//! - Either chain must be able to drive the actuator to its limit: full-scale
//!   output × driver gain ≥ `actuator_limit_v`, within 0.1 % (the DRV2700 gain
//!   is set by 1 % resistors: 3.3 V × 106.06 = 349.998 V is the 350 V stage,
//!   not a shortfall; the shipped profiles round the gain up to 106.07).

use super::{approx, num, Checker, End, Interval};
use crate::profile::schema::{Chain, Controller, DspaceChain, Noise, RpiChain};

/// The DRV2700 stage of this bench, V.
pub const ACTUATOR_LIMIT_MAX_V: f64 = 350.0;
/// MCP3008 SPI clock limit at VDD = 5 V, Hz.
pub const MCP3008_SPI_MAX_HZ: f64 = 3.6e6;
/// SPI clocks per control sample: two 24-clock single-ended reads.
pub const MCP3008_CLOCKS_PER_SAMPLE: f64 = 48.0;
/// 200 ksps over two channels.
pub const MCP3008_SAMPLE_CAP_HZ: f64 = 100e3;
/// The dSPACE loop rate allowed.
pub const DSPACE_SAMPLE_MAX_HZ: f64 = 100e3;
/// Relative shortfall of the chain's reach below the actuator limit that is accepted.
const REACH_TOLERANCE: f64 = 1e-3;

/// The fastest control loop the MCP3008 chain can sample at `spi_clock_hz`:
/// two 24-clock reads per sample, and never above 200 ksps over two channels.
pub fn mcp3008_max_sample_rate_hz(spi_clock_hz: f64) -> f64 {
    (spi_clock_hz / MCP3008_CLOCKS_PER_SAMPLE).min(MCP3008_SAMPLE_CAP_HZ)
}

pub(super) fn controller_and_chain(c: &mut Checker, ctl: &Controller, chain: &Chain) {
    c.non_negative("controller.kp", ctl.kp, "V/V");
    c.within(
        "controller.actuator_limit_v",
        ctl.actuator_limit_v,
        Interval { lo: End::Open(0.0), hi: End::Closed(ACTUATOR_LIMIT_MAX_V), unit: "V" },
        "the DRV2700 stage of this bench is limited to 350 V (the PZT actuators take at most 360 V)",
    );
    c.positive("controller.sample_rate_hz", ctl.sample_rate_hz, "Hz");
    match chain {
        Chain::Rpi(r) => rpi(c, ctl, r),
        Chain::Dspace(d) => dspace(c, ctl, d),
        Chain::Ideal(i) => noise(c, i.noise.as_ref()),
    }
}

fn rpi(c: &mut Checker, ctl: &Controller, r: &RpiChain) {
    c.within(
        "chain.diode_drop_v",
        r.diode_drop_v,
        Interval { lo: End::Closed(0.0), hi: End::Open(1.0), unit: "V" },
        "a small-signal diode's forward drop (1N4148: about 0.6 V)",
    );
    c.within(
        "chain.divider_ratio",
        r.divider_ratio,
        Interval { lo: End::Open(0.0), hi: End::Closed(1.0), unit: "" },
        "output over input of a resistive divider",
    );
    c.within(
        "chain.adc_vref_v",
        r.adc_vref_v,
        Interval { lo: End::Open(0.0), hi: End::Closed(5.5), unit: "V" },
        "the MCP3008's VREF may not exceed VDD, at most 5.5 V",
    );
    c.within(
        "chain.spi_clock_hz",
        r.spi_clock_hz,
        Interval { lo: End::Open(0.0), hi: End::Closed(MCP3008_SPI_MAX_HZ), unit: "Hz" },
        "the MCP3008 datasheet limit, 3.6 MHz at VDD = 5 V (1.35 MHz at 2.7 V)",
    );
    c.positive("chain.pwm_full_scale_v", r.pwm_full_scale_v, "V");
    c.count("chain.pwm_steps", u64::from(r.pwm_steps), 2, None, "");
    c.positive("chain.driver_gain_v_per_v", r.driver_gain_v_per_v, "V/V");
    reach(c, "chain.pwm_full_scale_v", r.pwm_full_scale_v, r.driver_gain_v_per_v, ctl.actuator_limit_v);
    noise(c, r.noise.as_ref());

    let fs = ctl.sample_rate_hz;
    if fs > 0.0 && fs.is_finite() {
        let clock_ok = r.spi_clock_hz > 0.0 && r.spi_clock_hz.is_finite();
        let by_clock = if clock_ok { r.spi_clock_hz / MCP3008_CLOCKS_PER_SAMPLE } else { f64::INFINITY };
        let max = if clock_ok { mcp3008_max_sample_rate_hz(r.spi_clock_hz) } else { MCP3008_SAMPLE_CAP_HZ };
        if fs > max {
            let why = if by_clock <= MCP3008_SAMPLE_CAP_HZ {
                format!(
                    "the MCP3008 at chain.spi_clock_hz = {} Hz reads one channel in a 24-clock SPI frame and \
                     the loop reads two channels per sample, so at most {} / 48 = {} Hz",
                    num(r.spi_clock_hz),
                    num(r.spi_clock_hz),
                    approx(by_clock)
                )
            } else {
                "the MCP3008 converts at most 200 ksps and the loop reads two channels per sample".to_string()
            };
            c.problem("controller.sample_rate_hz", num(fs), format!("in (0, {}] Hz: {why}", approx(max)));
        }
    }
}

fn dspace(c: &mut Checker, ctl: &Controller, d: &DspaceChain) {
    c.positive("chain.input_range_v", d.input_range_v, "V");
    c.count("chain.adc_bits", u64::from(d.adc_bits), 8, Some(24), "");
    c.positive("chain.output_max_v", d.output_max_v, "V");
    c.positive("chain.driver_gain_v_per_v", d.driver_gain_v_per_v, "V/V");
    reach(c, "chain.output_max_v", d.output_max_v, d.driver_gain_v_per_v, ctl.actuator_limit_v);
    noise(c, d.noise.as_ref());
    c.within(
        "controller.sample_rate_hz",
        ctl.sample_rate_hz,
        Interval { lo: End::Open(0.0), hi: End::Closed(DSPACE_SAMPLE_MAX_HZ), unit: "Hz" },
        "the dSPACE MicroLabBox loop is allowed up to 100 kHz",
    );
}

/// Full-scale output `out_field` × driver gain must reach the actuator limit;
/// the gain is named as the field to fix. Skipped when an input is already bad.
fn reach(c: &mut Checker, out_field: &str, out_v: f64, gain: f64, limit: f64) {
    let inputs_ok = out_v > 0.0 && out_v.is_finite() && gain > 0.0 && gain.is_finite();
    let limit_ok = limit > 0.0 && limit <= ACTUATOR_LIMIT_MAX_V;
    if inputs_ok && limit_ok && out_v * gain < limit * (1.0 - REACH_TOLERANCE) {
        c.problem(
            "chain.driver_gain_v_per_v",
            num(gain),
            format!(
                "≥ {} V/V: {out_field} × chain.driver_gain_v_per_v = {} V must reach controller.actuator_limit_v \
                 = {} V",
                approx(limit / out_v),
                approx(out_v * gain),
                num(limit)
            ),
        );
    }
}

fn noise(c: &mut Checker, noise: Option<&Noise>) {
    if let Some(n) = noise {
        c.non_negative("chain.noise.rms_v", n.rms_v, "V");
    }
}
