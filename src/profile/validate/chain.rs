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
use crate::profile::schema::{
    Chain, Controller, DspaceChain, Noise, ObserverModel, RpiChain, RpiFaults, RpiHardware,
};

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
/// Slowest control loop accepted, Hz.
pub const MIN_SAMPLE_RATE_HZ: f64 = 10.0;
/// Relative shortfall of the chain's reach below the actuator limit that is accepted.
const REACH_TOLERANCE: f64 = 1e-3;

/// The fastest control loop the MCP3008 chain can sample at `spi_clock_hz`:
/// two 24-clock reads per sample, and never above 200 ksps over two channels.
pub fn mcp3008_max_sample_rate_hz(spi_clock_hz: f64) -> f64 {
    (spi_clock_hz / MCP3008_CLOCKS_PER_SAMPLE).min(MCP3008_SAMPLE_CAP_HZ)
}

pub(super) fn controller_and_chain(c: &mut Checker, ctl: &Controller, chain: &Chain) {
    gain(c, "controller.kp", ctl.kp);
    c.within(
        "controller.actuator_limit_v",
        ctl.actuator_limit_v,
        Interval { lo: End::Open(0.0), hi: End::Closed(ACTUATOR_LIMIT_MAX_V), unit: "V" },
        "the DRV2700 stage of this bench is limited to 350 V (the PZT actuators take at most 360 V)",
    );
    // Below 10 Hz a loop cannot follow even a 1 Hz first mode; the upper
    // limit is each chain's own (MCP3008 clock and throughput, dSPACE 100 kHz).
    let fs = ctl.sample_rate_hz;
    if !(fs >= MIN_SAMPLE_RATE_HZ && fs.is_finite()) {
        c.problem(
            "controller.sample_rate_hz",
            num(fs),
            format!(
                "≥ {} Hz and finite: a control loop that samples a link's first mode",
                num(MIN_SAMPLE_RATE_HZ)
            ),
        );
    }
    observer(c, &ctl.observer);
    match chain {
        Chain::Rpi(r) => rpi(c, ctl, r),
        Chain::Dspace(d) => dspace(c, ctl, d),
        Chain::Ideal(i) => {
            noise(c, i.noise.as_ref());
            if fs.is_finite() && fs > DSPACE_SAMPLE_MAX_HZ {
                c.problem(
                    "controller.sample_rate_hz",
                    num(fs),
                    "≤ 100000 Hz: the fastest loop of any bench here (the dSPACE MicroLabBox)",
                );
            }
        }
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
    // A logic-level PWM pin: 3.3 V on the Pi, at most the MCP3008's 5.5 V rail.
    c.up_to("chain.pwm_full_scale_v", r.pwm_full_scale_v, 5.5, "V", "a logic-level PWM output (Pi: 3.3 V)");
    // The Pi's PWM divides a 19.2 MHz (up to 500 MHz) clock: 2¹⁶ steps is
    // already below 10 kHz of carrier, too slow to filter for the driver.
    c.count("chain.pwm_steps", u64::from(r.pwm_steps), 2, Some(65_536), "a PWM duty resolution");
    driver_gain(c, r.driver_gain_v_per_v);
    match &r.hardware.driver {
        // The measured table replaces the nominal linear stage.
        Some(d) => driver_reach(c, d, ctl.actuator_limit_v),
        None => reach(
            c,
            "chain.pwm_full_scale_v",
            r.pwm_full_scale_v,
            r.driver_gain_v_per_v,
            ctl.actuator_limit_v,
        ),
    }
    noise(c, r.noise.as_ref());
    rpi_hardware(c, r, &r.hardware);
    rpi_faults(c, &r.faults);
    rpi_deadband_and_liveness(c, r);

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
    // The MicroLabBox's analogue I/O is ±10 V; 100 V leaves room for any front end.
    c.up_to(
        "chain.input_range_v",
        d.input_range_v,
        100.0,
        "V",
        "an analogue input range (MicroLabBox: 10 V)",
    );
    c.count("chain.adc_bits", u64::from(d.adc_bits), 8, Some(24), "");
    c.up_to("chain.output_max_v", d.output_max_v, 100.0, "V", "an analogue output (MicroLabBox: 10 V)");
    driver_gain(c, d.driver_gain_v_per_v);
    reach(c, "chain.output_max_v", d.output_max_v, d.driver_gain_v_per_v, ctl.actuator_limit_v);
    noise(c, d.noise.as_ref());
    if ctl.sample_rate_hz.is_finite() && ctl.sample_rate_hz > DSPACE_SAMPLE_MAX_HZ {
        c.within(
            "controller.sample_rate_hz",
            ctl.sample_rate_hz,
            Interval { lo: End::Open(0.0), hi: End::Closed(DSPACE_SAMPLE_MAX_HZ), unit: "Hz" },
            "the dSPACE MicroLabBox loop is allowed up to 100 kHz",
        );
    }
}

/// The measured driver table must reach the actuator limit (within the
/// same 0.1 % as the linear stage).
fn driver_reach(c: &mut Checker, d: &crate::profile::schema::RpiDriver, limit: f64) {
    let limit_ok = limit > 0.0 && limit <= ACTUATOR_LIMIT_MAX_V;
    if let Some(top) = super::driver::table_max_v(d) {
        if limit_ok && top < limit * (1.0 - REACH_TOLERANCE) {
            c.problem(
                "controller.actuator_limit_v",
                num(limit),
                format!(
                    "≤ {} V: the highest output in chain.hardware.driver.volts; the drivers cannot reach more",
                    num(top)
                ),
            );
        }
    }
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
        // Sensor noise of 10 V rms would be larger than any signal the chain reads.
        c.between("chain.noise.rms_v", n.rms_v, (0.0, 10.0), "V", "noise at the sensor terminals");
    }
}

/// High-voltage amplifiers driving piezos have gains of tens to a few hundred
/// V/V (the DRV2700 stage: 106 V/V); 1000 V/V from a logic-level input would
/// need kilovolt rails.
fn driver_gain(c: &mut Checker, g: f64) {
    c.up_to("chain.driver_gain_v_per_v", g, 1000.0, "V/V", "a piezo driver's gain (DRV2700 stage: 106 V/V)");
}

/// Largest gain accepted, V/V. The paper's gains go to 3040 V/V (Fig 5), and
/// above a few thousand every chain here saturates at the first sample; 10⁵
/// leaves a margin of thirty.
pub const KP_MAX: f64 = 1e5;
/// Smallest non-zero gain, V/V: below 10⁻³ the feedback is under a
/// millivolt at the actuator, nothing a bench measures, and the gain's
/// digits (it names result files) stay short.
pub const KP_MIN_NONZERO: f64 = 1e-3;

/// A proportional gain: 0, or in [[`KP_MIN_NONZERO`], [`KP_MAX`]].
pub(crate) fn gain(c: &mut Checker, field: impl Into<String>, kp: f64) {
    if !(kp == 0.0 || (KP_MIN_NONZERO..=KP_MAX).contains(&kp)) {
        c.problem(
            field,
            num(kp),
            format!(
                "0 or in [{}, {}] V/V: the paper's gains go to 3040 V/V, and a gain names result files",
                num(KP_MIN_NONZERO),
                num(KP_MAX)
            ),
        );
    }
}

/// MCP3008 SPI clock limit at VDD = 2.7 V, Hz.
pub const MCP3008_SPI_MAX_HZ_LOW_VDD: f64 = 1.35e6;
/// Lowest VDD credited with the 5 V clock limit: 5 V − 5 %.
const MCP3008_FULL_SPEED_VDD_V: f64 = 4.75;
/// The fastest BCM283x PWM clock, Hz: a duty step is at least one of its cycles (10 ns).
const PWM_CLOCK_MAX_HZ: f64 = 100e6;
/// Lowest PWM carrier accepted, Hz.
const PWM_CARRIER_MIN_HZ: f64 = 1e3;

/// The MCP3008's SPI clock limit at supply `vdd_v`: the datasheet gives
/// 3.6 MHz at 5 V and 1.35 MHz at 2.7 V and nothing between, so anything
/// below 5 V − 5 % gets the 2.7 V figure.
pub fn mcp3008_spi_max_hz(vdd_v: f64) -> f64 {
    if vdd_v >= MCP3008_FULL_SPEED_VDD_V {
        MCP3008_SPI_MAX_HZ
    } else {
        MCP3008_SPI_MAX_HZ_LOW_VDD
    }
}

fn rpi_hardware(c: &mut Checker, r: &RpiChain, h: &RpiHardware) {
    let f = |k: &str| format!("chain.hardware.{k}");
    c.count(f("spi_bus"), u64::from(h.spi_bus), 0, Some(6), "/dev/spidev<bus>.<cs> (a Pi 3 B+ has bus 0)");
    c.count(f("spi_cs"), u64::from(h.spi_cs), 0, Some(15), "the chip select of the bus (CE0 = 0, CE1 = 1)");
    for (i, &ch) in h.adc_channels.iter().enumerate() {
        c.count(format!("chain.hardware.adc_channels[{i}]"), u64::from(ch), 0, Some(7), "an MCP3008 input");
    }
    if h.adc_channels[0] == h.adc_channels[1] {
        c.problem(
            f("adc_channels"),
            format!("{:?}", h.adc_channels),
            "two different MCP3008 inputs, one per face",
        );
    }
    let vdd = h.adc_vdd_v.unwrap_or(r.adc_vref_v);
    if let Some(v) = h.adc_vdd_v {
        c.within(
            f("adc_vdd_v"),
            v,
            Interval { lo: End::Closed(2.7), hi: End::Closed(5.5), unit: "V" },
            "the MCP3008's supply range",
        );
        if v.is_finite() && r.adc_vref_v > v {
            c.problem(
                "chain.adc_vref_v",
                num(r.adc_vref_v),
                format!("≤ chain.hardware.adc_vdd_v = {} V", num(v)),
            );
        }
    }
    if vdd.is_finite() && vdd > 0.0 {
        let max = mcp3008_spi_max_hz(vdd);
        if r.spi_clock_hz.is_finite() && r.spi_clock_hz > max && r.spi_clock_hz <= MCP3008_SPI_MAX_HZ {
            c.problem(
                "chain.spi_clock_hz",
                num(r.spi_clock_hz),
                format!(
                    "≤ {} Hz at VDD = {} V: the MCP3008 datasheet allows 3.6 MHz at 5 V and 1.35 MHz at 2.7 V \
                     (set chain.hardware.adc_vdd_v if the converter runs on 5 V)",
                    num(max),
                    num(vdd)
                ),
            );
        }
    }
    for (i, &ch) in h.pwm_channels.iter().enumerate() {
        c.count(
            format!("chain.hardware.pwm_channels[{i}]"),
            u64::from(ch),
            0,
            Some(3),
            "a channel of the pwmchip",
        );
    }
    if h.pwm_channels[0] == h.pwm_channels[1] {
        c.problem(
            f("pwm_channels"),
            format!("{:?}", h.pwm_channels),
            "two different PWM channels, one per actuator",
        );
    }
    let steps = f64::from(r.pwm_steps.max(1));
    let max_hz = PWM_CLOCK_MAX_HZ / steps;
    c.within(
        f("pwm_frequency_hz"),
        h.pwm_frequency_hz,
        Interval { lo: End::Closed(PWM_CARRIER_MIN_HZ), hi: End::Closed(max_hz), unit: "Hz" },
        "at least 1 kHz for the RC filter to tell the carrier from the command (best well above \
         controller.sample_rate_hz), and each of chain.pwm_steps at least 10 ns of pulse width (the PWM \
         clock is at most 100 MHz)",
    );
    if let Some(g) = h.enable_gpio {
        c.count(f("enable_gpio"), u64::from(g), 0, Some(27), "a BCM GPIO number on the 40-pin header");
    }
    if let Some(g) = h.heartbeat_gpio {
        c.count(f("heartbeat_gpio"), u64::from(g), 0, Some(27), "a BCM GPIO number on the 40-pin header");
        if h.enable_gpio == Some(g) {
            c.problem(f("heartbeat_gpio"), g.to_string(), "a GPIO other than chain.hardware.enable_gpio");
        }
    }
    if let Some(w) = &h.watchdog_device {
        if !w.starts_with("/dev/") || w.contains("..") {
            c.problem(
                f("watchdog_device"),
                super::quoted(w),
                "a watchdog device under /dev (\"/dev/watchdog\"), or left out",
            );
        }
    }
    if let Some(d) = &h.driver {
        super::driver::driver(c, d, r.driver_gain_v_per_v);
    }
    c.count(
        f("rt_priority"),
        u64::from(h.rt_priority),
        0,
        Some(99),
        "a SCHED_FIFO priority (0: normal scheduling)",
    );
    if let Some(cpu) = h.rt_cpu {
        c.count(f("rt_cpu"), u64::from(cpu), 0, Some(63), "a CPU number (a Pi 3 B+ has 0..=3)");
    }
}

fn rpi_faults(c: &mut Checker, fl: &RpiFaults) {
    if let Some(s) = fl.stuck_adc_s {
        c.positive("chain.faults.stuck_adc_s", s, "s");
    }
    if let Some(z) = fl.adc_zero_s {
        c.positive("chain.faults.adc_zero_s", z, "s");
    }
    c.positive("chain.faults.implausible_s", fl.implausible_s, "s");
    if let Some(s) = fl.nonzero_max_s {
        c.positive("chain.faults.nonzero_max_s", s, "s");
    }
    c.within(
        "chain.faults.missed_window_s",
        fl.missed_window_s,
        Interval { lo: End::Open(0.0), hi: End::Closed(10.0), unit: "s" },
        "the window of the miss ratio (a few first-mode periods at most)",
    );
    c.within(
        "chain.faults.missed_ratio_max",
        fl.missed_ratio_max,
        Interval { lo: End::Open(0.0), hi: End::Open(1.0), unit: "" },
        "the share of a window's period slots that may be missed",
    );
    c.within(
        "chain.faults.growth_factor",
        fl.growth_factor,
        Interval { lo: End::Open(1.0), hi: End::Closed(100.0), unit: "" },
        "how much the sensor envelope may grow over two first-mode periods while armed",
    );
}

/// Largest deadband accepted, codes: 64 codes are 0.625 V at the sensor with
/// the bench's divider, more than any rest noise of a buffered MCP3008.
pub const DEADBAND_MAX_CODES: u16 = 64;

fn rpi_deadband_and_liveness(c: &mut Checker, r: &RpiChain) {
    c.count(
        "chain.deadband_codes",
        u64::from(r.deadband_codes),
        0,
        Some(u64::from(DEADBAND_MAX_CODES)),
        "codes read as 0 V: the measured rest noise (a deadband wider than 64 codes hides the signal)",
    );
    let Some(l) = &r.hardware.liveness else { return };
    let f = |k: &str| format!("chain.hardware.liveness.{k}");
    c.count(f("adc_channel"), u64::from(l.adc_channel), 0, Some(7), "an MCP3008 input");
    if r.hardware.adc_channels.contains(&l.adc_channel) {
        c.problem(
            f("adc_channel"),
            l.adc_channel.to_string(),
            format!(
                "a spare MCP3008 input, not one of the sensors' chain.hardware.adc_channels = {:?}",
                r.hardware.adc_channels
            ),
        );
    }
    c.count(f("tolerance_codes"), u64::from(l.tolerance_codes), 1, Some(255), "codes either side of code");
    // An open MISO reads 0 and a DOUT stuck high 1023: both must fall outside the band.
    let lo = u64::from(l.tolerance_codes) + 1;
    let hi = 1022u64.saturating_sub(u64::from(l.tolerance_codes));
    c.count(
        f("code"),
        u64::from(l.code),
        lo,
        Some(hi.max(lo)),
        "the divider's code, with code ± tolerance_codes clear of 0 (an open MISO) and of 1023 (DOUT stuck \
         high); two equal resistors from VREF give 512",
    );
}

/// The observer's model factors (`[controller.observer]`): wide enough for
/// any mismatch worth simulating, narrow enough that the observer is still
/// an observer of this link (docs/control-laws.md).
pub const OBSERVER_SCALES: [(&str, f64, f64, &str); 4] = [
    ("f1_scale", 0.8, 1.25, "a factor on the first natural frequency"),
    ("zeta1_scale", 0.1, 10.0, "a factor on the first mode's damping ratio"),
    ("sensor_gain_scale", 0.5, 2.0, "a factor on the sensor's sensitivity"),
    ("corner_scale", 0.25, 4.0, "a factor on the sensor circuit's corner"),
];

fn observer(c: &mut Checker, o: &ObserverModel) {
    let values = [o.f1_scale, o.zeta1_scale, o.sensor_gain_scale, o.corner_scale];
    for ((field, lo, hi, what), v) in OBSERVER_SCALES.iter().zip(values) {
        c.between(format!("controller.observer.{field}"), v, (*lo, *hi), "", what);
    }
}
