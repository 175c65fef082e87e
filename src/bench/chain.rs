//! The signal chains between the PZT patches and the controller, as pure
//! conversions (docs/model.md §4, paper section 3.1 and Fig 4). The simulated
//! bench runs them on the model's true sensor voltage; the Raspberry Pi
//! backend (`bench::rpi`) calls the very same [`RpiConversion`] functions on real ADC
//! codes and PWM registers, so simulation and hardware cannot drift apart.
//!
//! Raspberry Pi chain, per face:
//!
//! ```text
//! sensor v ─► 1N4148 half-wave rectifier: max(v − drop, 0)
//!          ─► divider (two 10 MΩ): × ratio
//!          ─► MCP3008: code = floor(V·1024/Vref), 0..=1023
//!          ─► software: v̂ = code·Vref/1024/ratio + drop   (v̂ = 0 for code 0)
//! command V ─► PWM duty through the driver's transfer (below), rounded to
//!              1/pwm_steps, never beyond the output limit
//!          ─► RC filter ─► DRV2700 ─► actuator, 0..=350 V
//! ```
//!
//! The driver's transfer, duty → output volts, is the measured table of
//! `[chain.hardware.driver]` (piecewise linear between its points, rising
//! or, `inverted`, falling with the duty), or without one the nominal linear
//! stage `duty·pwm_full_scale_v·driver_gain_v_per_v`. A command is turned
//! into a duty by inverse interpolation; the duty is never outside the
//! table, and the command 0 V (NaN, negatives) gives the table's 0 V duty,
//! the safe command ([`RpiConversion::safe_count`]), which every safe path
//! of the hardware bench writes.
//!
//! Nothing below the diode drop passes, so a reading is either 0 or at least
//! `drop + Vref/1024/ratio` (0.6098 V with the bench's parts): the dead zone
//! and the quantisation step that make the loop a relay at high gain.
//!
//! dSPACE MicroLabBox: a bipolar ±range ADC of `adc_bits` (mid-tread: 0 V reads
//! 0), no diode, no divider; the analogue output `0..=output_max_v` (not
//! quantised: the profile gives no DAC resolution) times the driver gain.
//!
//! Ideal: identity in and out (the bench still clamps to `0..=limit`, which a
//! command from the controller never exceeds, and the one-sample delay stays).
//!
//! Noise: optional Gaussian noise at the sensor terminals, independent per
//! channel, from a seeded SplitMix64 generator with the Box–Muller transform.
//! Channel 0 sees `+v`, channel 1 `−v` (the sensors on opposite faces).

use crate::bench::{ActuatorCommand, BenchError, SensorReading};
use crate::profile;

/// Highest voltage the DRV2700 drivers deliver to an actuator (paper section 3.1).
pub const DRIVER_MAX_V: f64 = 350.0;

/// MCP3008 resolution: 10 bits.
pub const MCP3008_CODES: u16 = 1024;

/// SPI clock cycles of one MCP3008 single-ended conversion (the 3-byte frame).
pub const MCP3008_CLOCKS_PER_READ: f64 = 24.0;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ChainError {
    #[error("{field} = {value}: {reason}")]
    InvalidParameter { field: &'static str, value: f64, reason: &'static str },
    #[error(
        "one control tick of the Raspberry Pi bench takes about {budget_us:.0} µs at chain.spi_clock_hz = \
         {spi_clock_hz} (54 SPI clocks at the {worst_spi_hz:.0} Hz the bus runs at when the Pi 3 B+ core \
         clock drops to its 250 MHz floor, the 10 µs chip-select gap, the SPI ioctl, two PWM writes and the \
         heartbeat), longer than the control period {period_us:.1} µs at controller.sample_rate_hz: lower \
         the rate, or pin the core clock (core_freq=400 and core_freq_min=400, or force_turbo=1, in \
         /boot/firmware/config.txt) and raise chain.spi_clock_hz"
    )]
    TooSlowForRate { budget_us: f64, period_us: f64, spi_clock_hz: f64, worst_spi_hz: f64 },
}

impl From<ChainError> for BenchError {
    fn from(e: ChainError) -> Self {
        BenchError::Device { device: "signal chain".into(), message: e.to_string() }
    }
}

fn check(field: &'static str, value: f64, ok: bool, reason: &'static str) -> Result<(), ChainError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(ChainError::InvalidParameter { field, value, reason })
    }
}

/// NaN goes to 0, everything else into `[0, hi]`.
fn clamp_unipolar(v: f64, hi: f64) -> f64 {
    if v.is_nan() {
        0.0
    } else {
        v.clamp(0.0, hi)
    }
}

/// Most points of a driver table (the profile check's limit too).
pub const DRIVER_POINTS_MAX: usize = crate::profile::validate::DRIVER_POINTS_MAX;

/// The driver's transfer in PWM counts: piecewise linear through the
/// measured points, or the one straight line of the nominal stage.
///
/// Each segment is `volts = V_i + (count − c_i)·s_i`; for the nominal stage
/// (`c_0 = 0`, `V_0 = 0`, `s_0 = full_scale·gain/steps`) that is bit for bit
/// `count·s_0`, the mapping before tables existed.
#[derive(Debug, Clone, Copy, PartialEq)]
struct DriverCurve {
    n: usize,
    /// Each point's duty in counts, `duty·pwm_steps`.
    counts: [f64; DRIVER_POINTS_MAX],
    volts: [f64; DRIVER_POINTS_MAX],
    /// Volts per count from point `i` to `i + 1` (negative when inverted).
    slope: [f64; DRIVER_POINTS_MAX],
    inverted: bool,
}

impl DriverCurve {
    fn linear(steps: f64, volts_per_count: f64) -> Self {
        let mut c = Self {
            n: 2,
            counts: [0.0; DRIVER_POINTS_MAX],
            volts: [0.0; DRIVER_POINTS_MAX],
            slope: [0.0; DRIVER_POINTS_MAX],
            inverted: false,
        };
        c.counts[1] = steps;
        c.volts[1] = steps * volts_per_count;
        c.slope[0] = volts_per_count;
        c
    }

    /// The measured table, checked (the profile check says the same in more words).
    fn table(d: &profile::RpiDriver, steps: f64) -> Result<Self, ChainError> {
        let field = "chain.hardware.driver";
        let n = d.duty.len();
        let bad = |value: f64, reason| Err(ChainError::InvalidParameter { field, value, reason });
        if n != d.volts.len() || !(2..=DRIVER_POINTS_MAX).contains(&n) {
            return bad(n as f64, "duty and volts: 2 to 32 points each, as many of one as of the other");
        }
        if d.duty.iter().any(|x| !(0.0..=1.0).contains(x)) || d.duty.windows(2).any(|w| w[1] <= w[0]) {
            return bad(n as f64, "duty: each in [0, 1], strictly increasing");
        }
        if d.volts.iter().any(|v| !(0.0..=DRIVER_MAX_V).contains(v)) {
            return bad(n as f64, "volts: each in [0, 350] V");
        }
        let ordered = if d.inverted {
            d.volts.windows(2).all(|w| w[1] < w[0])
        } else {
            d.volts.windows(2).all(|w| w[1] > w[0])
        };
        if !ordered {
            return bad(n as f64, "volts: strictly rising with the duty (falling with inverted = true)");
        }
        let rest = if d.inverted { d.volts[n - 1] } else { d.volts[0] };
        if rest > crate::profile::validate::REST_MAX_V {
            return bad(rest, "volts: no duty gives 0 V, so no command switches the actuator off");
        }
        let mut c = Self {
            n,
            counts: [0.0; DRIVER_POINTS_MAX],
            volts: [0.0; DRIVER_POINTS_MAX],
            slope: [0.0; DRIVER_POINTS_MAX],
            inverted: d.inverted,
        };
        for i in 0..n {
            c.counts[i] = d.duty[i] * steps;
            c.volts[i] = d.volts[i];
        }
        for i in 0..n - 1 {
            c.slope[i] = (c.volts[i + 1] - c.volts[i]) / (c.counts[i + 1] - c.counts[i]);
        }
        Ok(c)
    }

    /// The (unrounded) count that gives `v`: inverse interpolation, the end
    /// segments extended beyond the table (the caller clamps). NaN → NaN.
    #[inline]
    fn count_for(&self, v: f64) -> f64 {
        let last = self.n - 2;
        let mut i = 0;
        while i < last && (if self.inverted { v < self.volts[i + 1] } else { v > self.volts[i + 1] }) {
            i += 1;
        }
        self.counts[i] + (v - self.volts[i]) / self.slope[i]
    }

    /// Output volts at a count within the table.
    #[inline]
    fn volts_at(&self, count: f64) -> f64 {
        let last = self.n - 2;
        let mut i = 0;
        while i < last && count > self.counts[i + 1] {
            i += 1;
        }
        self.volts[i] + (count - self.counts[i]) * self.slope[i]
    }

    fn first_count(&self) -> f64 {
        self.counts[0]
    }

    fn last_count(&self) -> f64 {
        self.counts[self.n - 1]
    }
}

/// `x.ceil()` forgiving a rounding error of 1e-9 relative (a duty of 0.1
/// times 1000 steps is 100.00000000000001, still count 100).
fn ceil_tolerant(x: f64) -> f64 {
    (x - 1e-9 * x.abs().max(1.0)).ceil()
}

fn floor_tolerant(x: f64) -> f64 {
    (x + 1e-9 * x.abs().max(1.0)).floor()
}

/// The Raspberry Pi conversions of one face (both faces are identical).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RpiConversion {
    diode_drop_v: f64,
    divider_ratio: f64,
    adc_vref_v: f64,
    spi_clock_hz: f64,
    pwm_steps: u32,
    /// The driver's transfer.
    curve: DriverCurve,
    /// The counts inside the table, `[table_lo, table_hi]`.
    table_lo: u32,
    table_hi: u32,
    /// The counts allowed: inside the table and within the output limit.
    lo_count: u32,
    hi_count: u32,
    /// The count at which the table gives 0 V (its low-voltage end).
    safe_count: u32,
    /// What the actuator gets at the safe count, V (0 for the nominal stage).
    safe_v: f64,
    /// Codes at or below this read as 0 V (`chain.deadband_codes`).
    deadband: u16,
    /// ADC codes per rectified-and-divided volt, `1024/Vref`.
    codes_per_volt: f64,
    /// Sensor volts per code after undoing the divider, `Vref/1024/ratio`.
    volts_per_code: f64,
}

impl RpiConversion {
    pub fn new(c: &profile::RpiChain) -> Result<Self, ChainError> {
        check(
            "chain.diode_drop_v",
            c.diode_drop_v,
            c.diode_drop_v >= 0.0,
            "must be ≥ 0 (1N4148: about 0.6)",
        )?;
        check(
            "chain.divider_ratio",
            c.divider_ratio,
            c.divider_ratio > 0.0 && c.divider_ratio <= 1.0,
            "must be in (0, 1]",
        )?;
        check("chain.adc_vref_v", c.adc_vref_v, c.adc_vref_v > 0.0, "must be > 0 (MCP3008 on 5 V: 5.0)")?;
        check("chain.spi_clock_hz", c.spi_clock_hz, c.spi_clock_hz > 0.0, "must be > 0 (≤ 1.35e6 at 2.7 V)")?;
        check(
            "chain.pwm_full_scale_v",
            c.pwm_full_scale_v,
            c.pwm_full_scale_v > 0.0,
            "must be > 0 (Pi GPIO: 3.3)",
        )?;
        check("chain.pwm_steps", f64::from(c.pwm_steps), c.pwm_steps >= 1, "must be ≥ 1")?;
        check(
            "chain.driver_gain_v_per_v",
            c.driver_gain_v_per_v,
            c.driver_gain_v_per_v > 0.0,
            "must be > 0",
        )?;
        let steps = f64::from(c.pwm_steps);
        let curve = match &c.hardware.driver {
            Some(d) => DriverCurve::table(d, steps)?,
            None => DriverCurve::linear(steps, c.pwm_full_scale_v * c.driver_gain_v_per_v / steps),
        };
        let table_lo = ceil_tolerant(curve.first_count()).clamp(0.0, steps) as u32;
        let table_hi = floor_tolerant(curve.last_count()).clamp(0.0, steps) as u32;
        if table_lo > table_hi {
            return Err(ChainError::InvalidParameter {
                field: "chain.hardware.driver.duty",
                value: curve.last_count() - curve.first_count(),
                reason: "spans no whole PWM step: measure over a wider range of duties",
            });
        }
        let safe_count = if curve.inverted { table_hi } else { table_lo };
        let codes = f64::from(MCP3008_CODES);
        let mut conv = Self {
            diode_drop_v: match c.rectifier {
                profile::Rectifier::Diode => c.diode_drop_v,
                profile::Rectifier::Precision => 0.0,
            },
            divider_ratio: c.divider_ratio,
            adc_vref_v: c.adc_vref_v,
            spi_clock_hz: c.spi_clock_hz,
            pwm_steps: c.pwm_steps,
            curve,
            table_lo,
            table_hi,
            lo_count: table_lo,
            hi_count: table_hi,
            safe_count,
            safe_v: clamp_unipolar(curve.volts_at(f64::from(safe_count)), DRIVER_MAX_V),
            deadband: c.deadband_codes.min(MCP3008_CODES - 1),
            codes_per_volt: codes / c.adc_vref_v,
            volts_per_code: c.adc_vref_v / codes / c.divider_ratio,
        };
        conv.set_output_limit(DRIVER_MAX_V);
        Ok(conv)
    }

    /// Narrow the counts so that no duty count's output exceeds `limit_v` (≤ 350 V).
    fn set_output_limit(&mut self, limit_v: f64) {
        let limit = clamp_unipolar(limit_v, DRIVER_MAX_V);
        let at_limit = self.curve.count_for(limit);
        // The small tolerance keeps a limit that is exactly a PWM level reachable
        // despite rounding in the slope.
        if self.curve.inverted {
            let counts = (at_limit * (1.0 - 1e-12)).ceil();
            self.lo_count = (counts.max(0.0) as u32).clamp(self.table_lo, self.table_hi);
            self.hi_count = self.table_hi;
        } else {
            let counts = (at_limit * (1.0 + 1e-12)).floor();
            self.lo_count = self.table_lo;
            self.hi_count = (counts.max(0.0) as u32).clamp(self.table_lo, self.table_hi);
        }
    }

    /// Half-wave rectifier: nothing passes below the diode drop. NaN → 0.
    pub fn rectify(&self, sensor_v: f64) -> f64 {
        (sensor_v - self.diode_drop_v).max(0.0)
    }

    /// The MCP3008 code for a true sensor voltage: rectifier, divider, 10-bit ADC.
    #[inline]
    pub fn code_for(&self, sensor_v: f64) -> u16 {
        if sensor_v > self.diode_drop_v {
            let adc_in = self.rectify(sensor_v) * self.divider_ratio;
            // `as` saturates, then the ADC's own ceiling applies.
            (floor_inline(adc_in * self.codes_per_volt) as u16).min(MCP3008_CODES - 1)
        } else {
            // At or below the drop (or NaN) nothing passes: the code 0 the
            // conversion gives, without it (half of every period, one face
            // or the other).
            0
        }
    }

    /// The software's estimate of the sensor voltage from a code: divider undone,
    /// diode drop added back when the code is above the deadband (0 by
    /// default: every non-zero code); at or below it, 0 V.
    #[inline]
    pub fn reconstruct(&self, code: u16) -> f64 {
        if code <= self.deadband {
            0.0
        } else {
            f64::from(code.min(MCP3008_CODES - 1)) * self.volts_per_code + self.diode_drop_v
        }
    }

    /// The smallest non-zero reading, V: `drop + (deadband + 1)·Vref/1024/ratio`
    /// (`drop + Vref/1024/ratio` without a deadband).
    pub fn smallest_reading_v(&self) -> f64 {
        self.reconstruct(self.deadband + 1)
    }

    /// Sensor volts per ADC code, `Vref/1024/ratio`.
    pub fn volts_per_code(&self) -> f64 {
        self.volts_per_code
    }

    /// Codes at or below this read as 0 V.
    pub fn deadband_codes(&self) -> u16 {
        self.deadband
    }

    /// PWM duty count (0..=pwm_steps) for requested actuator volts: the
    /// nearest level by inverse interpolation of the driver's transfer,
    /// inside its table and never beyond the output limit. NaN and
    /// negatives → the safe count (the table's 0 V).
    #[inline]
    pub fn duty_count_for(&self, actuator_v: f64) -> u32 {
        let counts = round_inline(self.curve.count_for(actuator_v));
        if counts.is_nan() {
            self.safe_count
        } else {
            // `as` saturates; the clamp keeps the count inside the table and the limit.
            (counts.max(0.0) as u32).clamp(self.lo_count, self.hi_count)
        }
    }

    /// PWM duty (0..=1) for requested actuator volts, quantised to `1/pwm_steps`.
    pub fn duty_for(&self, actuator_v: f64) -> f64 {
        f64::from(self.duty_count_for(actuator_v)) / f64::from(self.pwm_steps)
    }

    /// The duty count the table says gives 0 V: what every safe path writes
    /// (0 for a driver whose output rises with the duty, the table's top
    /// duty for an inverted one).
    pub fn safe_count(&self) -> u32 {
        self.safe_count
    }

    /// [`Self::safe_count`] as a duty, 0..=1.
    pub fn safe_duty(&self) -> f64 {
        f64::from(self.safe_count) / f64::from(self.pwm_steps)
    }

    /// A higher duty gives a lower output.
    pub fn is_inverted(&self) -> bool {
        self.curve.inverted
    }

    /// The duty counts the conversion may write, lowest and highest (inside
    /// the table, within the output limit).
    pub fn count_range(&self) -> (u32, u32) {
        (self.lo_count, self.hi_count)
    }

    /// Actuator volts produced by a duty through the driver's transfer
    /// (the duty held inside the table), within `0..=350`.
    pub fn volts_for_duty(&self, duty: f64) -> f64 {
        let steps = f64::from(self.pwm_steps);
        let count =
            clamp_unipolar(duty * steps, steps).clamp(f64::from(self.table_lo), f64::from(self.table_hi));
        clamp_unipolar(self.curve.volts_at(count), DRIVER_MAX_V)
    }

    /// Requested actuator volts to the volts the actuator actually gets.
    #[inline]
    pub fn apply(&self, actuator_v: f64) -> f64 {
        if actuator_v > 0.0 {
            self.curve.volts_at(f64::from(self.duty_count_for(actuator_v))).min(DRIVER_MAX_V)
        } else {
            // 0 V, negative or NaN: the safe count and what the driver gives
            // there, without the conversion (the command is 0 while the
            // opposite sensor reads 0, half the time).
            self.safe_v
        }
    }

    /// Time for one read of both channels, s (24 SPI clocks each).
    pub fn read_time_s(&self) -> f64 {
        2.0 * MCP3008_CLOCKS_PER_READ / self.spi_clock_hz
    }

    pub fn pwm_steps(&self) -> u32 {
        self.pwm_steps
    }

    /// Highest actuator voltage this chain can produce, V.
    pub fn output_max_v(&self) -> f64 {
        let top = if self.curve.inverted { self.lo_count } else { self.hi_count };
        self.curve.volts_at(f64::from(top))
    }

    /// A realistic time for one control tick on the Raspberry Pi 3 B+, s,
    /// with the SPI bus at `spi_hz` ([`TickBudget`]).
    pub fn tick_time_s(&self, spi_hz: f64) -> f64 {
        TickBudget::PI3B_PLUS.tick_s(spi_hz)
    }
}

/// What one control tick of the Raspberry Pi bench costs, on a Pi 3 B+
/// (Cortex-A53 at 1.4 GHz, Raspberry Pi OS, the loop on `SCHED_FIFO`):
///
/// - **SPI**: two 3-byte MCP3008 frames, 6 bytes; the BCM2835 SPI master
///   leaves one idle clock after every byte, so 6 × 9 = 54 clocks (40 µs at
///   1.35 MHz), not 48;
/// - **chip-select gap**: the frames are two transfers with `cs_change`,
///   and the kernel's SPI core waits its default 10 µs with CS high
///   between them (`drivers/spi/spi.c`, `_spi_transfer_cs_change_delay`);
/// - **the ioctl**: `SPI_IOC_MESSAGE` through spidev (copying the frames,
///   queueing the message, the bcm2835 driver's set-up and completion),
///   about 25 µs — an estimate, measure it on your Pi (`benches/README.md`);
/// - **PWM**: 0 to 2 pulse-width writes, each a `pwrite` on a `duty_cycle`
///   file kept open (sysfs parses the number and programs the PWM), about
///   10 µs each: 2 counted;
/// - **heartbeat**: one GPIO register write through `/dev/gpiomem`, under
///   1 µs: 1 µs counted; the controller and the loop's bookkeeping, 4 µs.
///
/// About 100 µs at 1.35 MHz, in the 75–120 µs that such a tick takes on
/// the Pi. The SPI divider is set once from the 400 MHz core clock; when
/// the firmware lowers the core clock to its 250 MHz floor (a Pi 3 B+ does
/// that when idle or hot, unless `core_freq` is pinned or `force_turbo=1`)
/// the bus runs at 250/400 of `chain.spi_clock_hz`, 0.84 MHz instead of
/// 1.35 MHz: [`SignalChain::check_rate`] takes that worst case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickBudget {
    /// SPI clocks per tick (6 bytes × 9).
    pub spi_clocks: f64,
    /// Chip-select gap between the two frames, s.
    pub cs_gap_s: f64,
    /// One `SPI_IOC_MESSAGE` ioctl, s.
    pub ioctl_s: f64,
    /// PWM pulse-width writes counted per tick.
    pub pwm_writes: f64,
    /// One PWM write, s.
    pub pwm_write_s: f64,
    /// The heartbeat GPIO write, s.
    pub heartbeat_s: f64,
    /// The controller and the loop's own work, s.
    pub compute_s: f64,
}

impl TickBudget {
    /// A Raspberry Pi 3 B+ (the numbers above).
    pub const PI3B_PLUS: Self = Self {
        spi_clocks: 54.0,
        cs_gap_s: 10e-6,
        ioctl_s: 25e-6,
        pwm_writes: 2.0,
        pwm_write_s: 10e-6,
        heartbeat_s: 1e-6,
        compute_s: 4e-6,
    };
    /// The Pi 3 B+ core clock's floor over the clock the SPI divider is set
    /// from: 250 MHz / 400 MHz.
    pub const CORE_CLOCK_FLOOR_RATIO: f64 = 250.0 / 400.0;

    /// One tick with the bus at `spi_hz`, s.
    pub fn tick_s(&self, spi_hz: f64) -> f64 {
        self.spi_clocks / spi_hz
            + self.cs_gap_s
            + self.ioctl_s
            + self.pwm_writes * self.pwm_write_s
            + self.heartbeat_s
            + self.compute_s
    }
}

/// The dSPACE conversions of one channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DspaceConversion {
    input_range_v: f64,
    lsb_v: f64,
    min_code: f64,
    max_code: f64,
    output_max_v: f64,
    driver_gain: f64,
    limit_v: f64,
}

impl DspaceConversion {
    pub fn new(c: &profile::DspaceChain) -> Result<Self, ChainError> {
        check(
            "chain.input_range_v",
            c.input_range_v,
            c.input_range_v > 0.0,
            "must be > 0 (MicroLabBox: 10)",
        )?;
        check("chain.adc_bits", f64::from(c.adc_bits), (1..=24).contains(&c.adc_bits), "must be in 1..=24")?;
        check("chain.output_max_v", c.output_max_v, c.output_max_v > 0.0, "must be > 0 (MicroLabBox: 10)")?;
        check(
            "chain.driver_gain_v_per_v",
            c.driver_gain_v_per_v,
            c.driver_gain_v_per_v > 0.0,
            "must be > 0",
        )?;
        let half = f64::from(1u32 << (c.adc_bits - 1));
        Ok(Self {
            input_range_v: c.input_range_v,
            lsb_v: c.input_range_v / half,
            min_code: -half,
            max_code: half - 1.0,
            output_max_v: c.output_max_v,
            driver_gain: c.driver_gain_v_per_v,
            limit_v: (c.output_max_v * c.driver_gain_v_per_v).min(DRIVER_MAX_V),
        })
    }

    fn set_output_limit(&mut self, limit_v: f64) {
        self.limit_v = clamp_unipolar(limit_v, self.limit_v);
    }

    /// Signed ADC code of a voltage (mid-tread, saturating at ±range). NaN → 0.
    #[inline]
    pub fn code_for(&self, v: f64) -> i32 {
        let code = round_inline(v / self.lsb_v);
        if code.is_nan() {
            0
        } else {
            code.clamp(self.min_code, self.max_code) as i32
        }
    }

    #[inline]
    pub fn reconstruct(&self, code: i32) -> f64 {
        f64::from(code) * self.lsb_v
    }

    /// DAC volts for requested actuator volts, `0..=output_max_v`. NaN → 0.
    pub fn dac_for(&self, actuator_v: f64) -> f64 {
        // The NaN-safe clamp first: `f64::min(NaN, limit)` is `limit`, full output.
        clamp_unipolar(clamp_unipolar(actuator_v, self.limit_v) / self.driver_gain, self.output_max_v)
    }

    #[inline]
    pub fn apply(&self, actuator_v: f64) -> f64 {
        clamp_unipolar(self.dac_for(actuator_v) * self.driver_gain, self.limit_v)
    }

    pub fn input_range_v(&self) -> f64 {
        self.input_range_v
    }

    pub fn lsb_v(&self) -> f64 {
        self.lsb_v
    }
}

/// SplitMix64 (Steele, Lea, Flood 2014): tiny, seedable, good enough for noise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)` with 53 random bits.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A pair of independent standard normal numbers (Box–Muller).
    pub fn next_normal_pair(&mut self) -> (f64, f64) {
        // 1 − u is in (0, 1], so the logarithm is finite.
        let r = (-2.0 * (1.0 - self.next_f64()).ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * self.next_f64()).sin_cos();
        (r * c, r * s)
    }
}

/// Gaussian noise at the sensor terminals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorNoise {
    rms_v: f64,
    seed: u64,
    rng: SplitMix64,
}

impl SensorNoise {
    pub fn new(n: &profile::Noise) -> Result<Self, ChainError> {
        check("chain.noise.rms_v", n.rms_v, n.rms_v >= 0.0, "must be ≥ 0")?;
        Ok(Self { rms_v: n.rms_v, seed: n.seed, rng: SplitMix64::new(n.seed) })
    }

    /// One noise sample per channel, V.
    pub fn sample(&mut self) -> [f64; 2] {
        let (a, b) = self.rng.next_normal_pair();
        [a * self.rms_v, b * self.rms_v]
    }

    pub fn reseed(&mut self) {
        self.rng = SplitMix64::new(self.seed);
    }
}

/// Which conversions a chain applies.
// The Pi's driver table is held inline (no pointer to chase per tick), which
// makes that variant the big one; a chain holds one conversion.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Conversion {
    Rpi(RpiConversion),
    Dspace(DspaceConversion),
    /// Identity, clamped to `0..=limit_v` on the way out.
    Ideal {
        limit_v: f64,
    },
}

/// A complete two-channel chain: noise, input conversion, output conversion.
#[derive(Debug, Clone, PartialEq)]
pub struct SignalChain {
    conversion: Conversion,
    noise: Option<SensorNoise>,
    kind: &'static str,
}

impl SignalChain {
    /// The chain of a profile, limited only by the drivers (350 V).
    pub fn new(chain: &profile::Chain) -> Result<Self, ChainError> {
        let (conversion, noise) = match chain {
            profile::Chain::Rpi(c) => (Conversion::Rpi(RpiConversion::new(c)?), &c.noise),
            profile::Chain::Dspace(c) => (Conversion::Dspace(DspaceConversion::new(c)?), &c.noise),
            profile::Chain::Ideal(c) => (Conversion::Ideal { limit_v: DRIVER_MAX_V }, &c.noise),
        };
        let noise = noise.as_ref().map(SensorNoise::new).transpose()?;
        Ok(Self { conversion, noise, kind: chain.kind_name() })
    }

    /// The chain of a profile with its output also held to the controller's
    /// `actuator_limit_v` (a second clamp behind the controller's own).
    pub fn for_profile(chain: &profile::Chain, controller: &profile::Controller) -> Result<Self, ChainError> {
        Self::new(chain)?.with_output_limit(controller.actuator_limit_v)
    }

    /// Lower the highest actuator voltage the chain lets through. It can never
    /// be raised above what the chain and the drivers can give.
    pub fn with_output_limit(mut self, limit_v: f64) -> Result<Self, ChainError> {
        check("controller.actuator_limit_v", limit_v, limit_v >= 0.0, "must be ≥ 0 and finite")?;
        match &mut self.conversion {
            Conversion::Rpi(c) => c.set_output_limit(limit_v),
            Conversion::Dspace(c) => c.set_output_limit(limit_v),
            Conversion::Ideal { limit_v: l } => *l = clamp_unipolar(limit_v, *l),
        }
        Ok(self)
    }

    /// Check that one tick of the Raspberry Pi bench fits in a period at
    /// `sample_rate_hz`, on the realistic budget of [`TickBudget`] with the
    /// bus at its slowest (the core clock at its 250 MHz floor).
    pub fn check_rate(&self, sample_rate_hz: f64) -> Result<(), ChainError> {
        if let Conversion::Rpi(c) = &self.conversion {
            let period = 1.0 / sample_rate_hz;
            let worst_spi_hz = c.spi_clock_hz * TickBudget::CORE_CLOCK_FLOOR_RATIO;
            let budget = c.tick_time_s(worst_spi_hz);
            if budget >= period {
                return Err(ChainError::TooSlowForRate {
                    budget_us: budget * 1e6,
                    period_us: period * 1e6,
                    spi_clock_hz: c.spi_clock_hz,
                    worst_spi_hz,
                });
            }
        }
        Ok(())
    }

    /// What the controller reads when sensor channel 0 is at `v` (channel 1 at `−v`).
    #[inline]
    pub fn sense(&mut self, v: f64) -> SensorReading {
        let mut terminals = [v, -v];
        if let Some(noise) = &mut self.noise {
            let n = noise.sample();
            terminals[0] += n[0];
            terminals[1] += n[1];
        }
        let volts = match &self.conversion {
            Conversion::Rpi(c) => terminals.map(|t| c.reconstruct(c.code_for(t))),
            Conversion::Dspace(c) => terminals.map(|t| c.reconstruct(c.code_for(t))),
            Conversion::Ideal { .. } => terminals,
        };
        SensorReading { volts }
    }

    /// The volts each actuator actually gets for a command; always within
    /// `0..=output_limit_v()` whatever the input (NaN → 0).
    #[inline]
    pub fn actuate(&self, command: ActuatorCommand) -> [f64; 2] {
        // Element by element rather than by `array::map`, whose closure the
        // compiler may or may not inline (a call a channel each tick when not).
        let [a, b] = command.volts;
        match &self.conversion {
            Conversion::Rpi(c) => [c.apply(a), c.apply(b)],
            Conversion::Dspace(c) => [c.apply(a), c.apply(b)],
            Conversion::Ideal { limit_v } => [clamp_unipolar(a, *limit_v), clamp_unipolar(b, *limit_v)],
        }
    }

    /// Highest voltage an actuator can receive through this chain, V.
    pub fn output_limit_v(&self) -> f64 {
        match &self.conversion {
            Conversion::Rpi(c) => c.output_max_v(),
            Conversion::Dspace(c) => c.limit_v,
            Conversion::Ideal { limit_v } => *limit_v,
        }
    }

    pub fn conversion(&self) -> &Conversion {
        &self.conversion
    }

    /// "rpi", "dspace" or "ideal".
    pub fn kind_name(&self) -> &'static str {
        self.kind
    }

    /// Restart the noise sequence from its seed (for repeatable runs).
    pub fn reset(&mut self) {
        if let Some(n) = &mut self.noise {
            n.reseed();
        }
    }
}

/// Below 2⁵² an f64 may have a fraction; from there on it is whole.
const FRACTION_LIMIT: f64 = 4_503_599_627_370_496.0;

/// `x.round()` (half away from zero), bit for bit, inline: without SSE4.1
/// (the x86-64 baseline) `f64::round` is a libm call, a tenth of a control
/// tick's time where the chain quantises.
#[inline]
fn round_inline(x: f64) -> f64 {
    if x.abs() < FRACTION_LIMIT {
        let t = x as i64 as f64; // truncation toward zero, exact here
        let f = x - t; // exact
        let r = if f >= 0.5 {
            t + 1.0
        } else if f <= -0.5 {
            t - 1.0
        } else {
            t
        };
        r.copysign(x)
    } else {
        x // whole, infinite or NaN
    }
}

/// `x.floor()`, bit for bit, inline (see [`round_inline`]).
#[inline]
fn floor_inline(x: f64) -> f64 {
    if x.abs() < FRACTION_LIMIT {
        let t = x as i64 as f64;
        let r = if x < t { t - 1.0 } else { t };
        r.copysign(x)
    } else {
        x
    }
}

#[cfg(test)]
mod rounding_tests {
    use super::{floor_inline, round_inline};
    use proptest::prelude::*;

    #[test]
    fn inline_rounding_by_hand() {
        for (x, r, f) in [
            (0.5, 1.0, 0.0),
            (-0.5, -1.0, -1.0),
            (2.5, 3.0, 2.0),
            (0.499_999_999_999_999_94, 0.0, 0.0),
            (-0.3, -0.0, -1.0),
            (-0.0, -0.0, -0.0),
            (1023.7, 1024.0, 1023.0),
            (4_503_599_627_370_495.5, 4_503_599_627_370_496.0, 4_503_599_627_370_495.0),
        ] {
            assert_eq!(round_inline(x).to_bits(), f64::to_bits(r), "round {x}");
            assert_eq!(floor_inline(x).to_bits(), f64::to_bits(f), "floor {x}");
        }
        assert!(round_inline(f64::NAN).is_nan() && floor_inline(f64::NAN).is_nan());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]
        #[test]
        fn inline_rounding_is_std_rounding(bits in any::<u64>(), small in -3000.0f64..3000.0) {
            for x in [f64::from_bits(bits), small] {
                if !x.is_nan() {
                    prop_assert_eq!(round_inline(x).to_bits(), x.round().to_bits(), "round {}", x);
                    prop_assert_eq!(floor_inline(x).to_bits(), x.floor().to_bits(), "floor {}", x);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn bench_rpi() -> profile::RpiChain {
        profile::RpiChain::paper()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]
        /// The shortcuts for a reading at or below the drop and a command at
        /// or below 0 V give the bits the whole conversion gives.
        #[test]
        fn rpi_shortcuts_are_the_whole_conversion(bits in any::<u64>(), v in -12.0f64..12.0, a in -400.0f64..400.0) {
            let c = RpiConversion::new(&bench_rpi()).unwrap();
            let code = |x: f64| (floor_inline(c.rectify(x) * c.divider_ratio * c.codes_per_volt) as u16).min(MCP3008_CODES - 1);
            let apply = |x: f64| c.curve.volts_at(f64::from(c.duty_count_for(x))).min(DRIVER_MAX_V);
            for x in [f64::from_bits(bits), v, a, 0.0, -0.0, 0.6, f64::NAN, f64::NEG_INFINITY] {
                prop_assert_eq!(c.code_for(x), code(x), "code of {}", x);
                prop_assert_eq!(c.apply(x).to_bits(), apply(x).to_bits(), "apply {}", x);
            }
        }
    }

    /// `rectifier = "precision"`: no drop, whatever `diode_drop_v` says.
    #[test]
    fn a_precision_rectifier_has_no_drop() {
        let c = RpiConversion::new(&profile::RpiChain {
            rectifier: profile::Rectifier::Precision,
            ..bench_rpi()
        })
        .unwrap();
        // 3.0 V → divided 1.5 → floor(1.5·1024/5) = floor(307.2) = 307.
        assert_eq!(c.code_for(3.0), 307);
        // 307·5/1024/0.5 = 2.998046875 V, nothing added back.
        assert!((c.reconstruct(307) - 2.998046875).abs() < 1e-12);
        // 0.05 V → 0.025 at the ADC → floor(5.12) = 5 (the diode would give 0).
        assert_eq!(c.code_for(0.05), 5);
        assert_eq!(RpiConversion::new(&bench_rpi()).unwrap().code_for(0.05), 0);
        // The smallest reading is one step, 5/1024/0.5 = 9.765625 mV.
        assert!((c.smallest_reading_v() - 0.009765625).abs() < 1e-15);
        // The negative half still reads 0 (it is still a half-wave rectifier).
        assert_eq!(c.code_for(-3.0), 0);
    }

    #[test]
    fn rpi_input_hand_numbers() {
        let c = RpiConversion::new(&bench_rpi()).unwrap();
        // 3.0 V → rectified 2.4 → divided 1.2 → floor(1.2·1024/5) = floor(245.76) = 245.
        assert_eq!(c.code_for(3.0), 245);
        // 245·5/1024 = 1.1962890625; ÷0.5 = 2.392578125; +0.6 = 2.992578125 V.
        assert!((c.reconstruct(245) - 2.992578125).abs() < 1e-12);
        // Anything at or below the drop reads 0, and so does the sensor's negative half.
        for v in [0.0, 0.3, 0.6, -3.0, f64::NAN, f64::NEG_INFINITY] {
            assert_eq!(c.code_for(v), 0, "v = {v}");
        }
        assert_eq!(c.reconstruct(0), 0.0);
        // Code 1 needs 5/1024 = 4.8828125 mV at the ADC: 9.765625 mV above the drop.
        assert_eq!(c.code_for(0.6 + 0.009765625 - 1e-9), 0);
        assert_eq!(c.code_for(0.6 + 0.009765625 + 1e-9), 1);
        // Smallest reading: 5/1024/0.5 + 0.6 = 0.609765625 V.
        assert!((c.smallest_reading_v() - 0.609765625).abs() < 1e-12);
        // Saturation: 5 V at the ADC needs 10.6 V at the sensor; above it the code stays 1023.
        assert_eq!(c.code_for(20.0), 1023);
        assert_eq!(c.code_for(f64::INFINITY), 1023);
        // 1023·5/1024/0.5 + 0.6 = 10.5902343750 V.
        assert!((c.reconstruct(1023) - 10.590234375).abs() < 1e-12);
    }

    #[test]
    fn a_deadband_stops_one_lsb_at_rest_from_firing_73_v() {
        // No deadband: code 1 reads 1·5/1024/0.5 + 0.6 = 0.609765625 V, and Kp 120
        // makes that 73.171875 V: 209 duty counts of 0.349998 V (73.149582 V).
        let plain = RpiConversion::new(&bench_rpi()).unwrap();
        let kp = 120.0;
        assert!((plain.reconstruct(1) - 0.609765625).abs() < 1e-12);
        assert!((kp * plain.reconstruct(1) - 73.171875).abs() < 1e-9);
        assert_eq!(plain.duty_count_for(kp * plain.reconstruct(1)), 209);
        // Kp 574: 574·0.609765625 = 350.0 V, the drivers' full output.
        assert!(574.0 * plain.reconstruct(1) >= 350.0 - 0.1);
        for deadband in [1u16, 2] {
            let c =
                RpiConversion::new(&profile::RpiChain { deadband_codes: deadband, ..bench_rpi() }).unwrap();
            // One LSB of noise at rest (codes 0 and 1) and, with 2, two LSB: 0 V, duty 0.
            for code in 0..=deadband {
                assert_eq!(c.reconstruct(code), 0.0, "deadband {deadband}, code {code}");
                assert_eq!(c.duty_count_for(kp * c.reconstruct(code)), 0);
            }
            // Above it the reading is the plain one: code 3 = 3·9.765625 mV + 0.6 = 0.629296875 V.
            assert!((c.reconstruct(3) - 0.629296875).abs() < 1e-12);
            assert_eq!(c.reconstruct(3), plain.reconstruct(3));
            assert_eq!(c.deadband_codes(), deadband);
            assert_eq!(c.smallest_reading_v(), plain.reconstruct(deadband + 1));
        }
        // The twin's chain runs the same conversion: a sensor at 0.615 V (code 1) reads 0 V.
        let mut twin =
            SignalChain::new(&profile::Chain::Rpi(profile::RpiChain { deadband_codes: 1, ..bench_rpi() }))
                .unwrap();
        assert_eq!(plain.code_for(0.615), 1);
        assert_eq!(twin.sense(0.615).volts, [0.0, 0.0]);
        assert!(
            (SignalChain::new(&profile::Chain::Rpi(bench_rpi())).unwrap().sense(0.615).volts[0]
                - 0.609765625)
                .abs()
                < 1e-12
        );
    }

    #[test]
    fn rpi_output_hand_numbers() {
        let c = RpiConversion::new(&bench_rpi()).unwrap();
        // Full scale 3.3·106.06 = 349.998 V over 1000 steps: 0.349998 V per count.
        // 100 V → 285.716 counts → 286 → duty 0.286 → 0.286·349.998 = 100.099428 V.
        assert_eq!(c.duty_count_for(100.0), 286);
        assert!((c.duty_for(100.0) - 0.286).abs() < 1e-15);
        assert!((c.apply(100.0) - 100.099428).abs() < 1e-9);
        assert!((c.volts_for_duty(0.286) - 100.099428).abs() < 1e-9);
        // Beyond full scale the duty saturates at 1: 349.998 V.
        assert_eq!(c.duty_count_for(1e6), 1000);
        assert!((c.apply(400.0) - 349.998).abs() < 1e-9);
        for v in [-5.0, f64::NAN, f64::NEG_INFINITY] {
            assert_eq!(c.apply(v), 0.0);
        }
        assert_eq!(c.apply(f64::INFINITY), c.output_max_v());
        // MCP3008 at 1.35 MHz: 2·24/1.35e6 = 35.56 µs per pair of reads.
        assert!((c.read_time_s() - 35.555_555_6e-6).abs() < 1e-12);
        // The nominal stage rises from 0 V at duty 0: the safe count is 0.
        assert_eq!((c.safe_count(), c.safe_duty(), c.is_inverted()), (0, 0.0, false));
    }

    fn with_table(inverted: bool, duty: &[f64], volts: &[f64]) -> profile::RpiChain {
        let mut c = bench_rpi();
        c.hardware.driver = Some(profile::RpiDriver {
            configuration: profile::DriverConfiguration::Flyback,
            inverted,
            duty: duty.to_vec(),
            volts: volts.to_vec(),
            en_low_volts: 0.0,
            unpowered_volts: 0.0,
        });
        c
    }

    #[test]
    fn a_measured_table_is_inverted_by_interpolation() {
        // Three points, a knee at duty 0.5: 0.2 V per count below it, 0.5 above.
        let c = RpiConversion::new(&with_table(false, &[0.0, 0.5, 1.0], &[0.0, 100.0, 350.0])).unwrap();
        // 50 V: 50/0.2 = 250 counts. 225 V: 500 + 125/0.5 = 750 counts.
        assert_eq!(c.duty_count_for(50.0), 250);
        assert_eq!(c.duty_count_for(225.0), 750);
        assert!((c.apply(225.0) - 225.0).abs() < 1e-9);
        // 100.3 V: 500 + 0.3/0.5 = 500.6 → 501 → 100.5 V.
        assert_eq!(c.duty_count_for(100.3), 501);
        assert!((c.apply(100.3) - 100.5).abs() < 1e-9);
        assert!((c.volts_for_duty(0.25) - 50.0).abs() < 1e-9);
        assert_eq!((c.safe_count(), c.output_max_v()), (0, 350.0));
        for v in [0.0, -3.0, f64::NAN, f64::NEG_INFINITY] {
            assert_eq!(c.duty_count_for(v), 0, "{v}");
        }
        assert_eq!(c.duty_count_for(f64::INFINITY), 1000);
    }

    #[test]
    fn an_inverted_table_is_safe_at_its_top_duty() {
        // A flyback commanded at its feedback node: duty 0.1 → 350 V, duty 0.9 → 0 V.
        let chain = with_table(true, &[0.1, 0.5, 0.9], &[350.0, 150.0, 0.0]);
        let c = RpiConversion::new(&chain).unwrap();
        assert!(c.is_inverted());
        // 0 V is at duty 0.9: count 900, whatever the command that asks for nothing.
        assert_eq!(c.safe_count(), 900);
        assert!((c.safe_duty() - 0.9).abs() < 1e-15);
        for v in [0.0, -1.0, f64::NAN, f64::NEG_INFINITY] {
            assert_eq!(c.duty_count_for(v), 900, "{v}");
            assert_eq!(c.apply(v), 0.0, "{v}");
        }
        // 75 V on the lower segment (150 V over 400 counts, −0.375 V/count):
        // 500 + (75 − 150)/−0.375 = 700 counts.
        assert_eq!(c.duty_count_for(75.0), 700);
        assert!((c.apply(75.0) - 75.0).abs() < 1e-9);
        // Beyond the top: the table's 350 V end, count 100; never a duty outside the table.
        assert_eq!(c.duty_count_for(1e9), 100);
        assert_eq!(c.count_range(), (100, 900));
        // Limited to 100 V: (100 − 150)/−0.375 = 633.3 → the first count at or under 100 V is 634.
        let limited =
            SignalChain::new(&profile::Chain::Rpi(chain)).unwrap().with_output_limit(100.0).unwrap();
        let Conversion::Rpi(l) = *limited.conversion() else { unreachable!() };
        assert_eq!(l.count_range(), (634, 900));
        assert!(l.apply(1e9) <= 100.0 && l.apply(1e9) > 99.6, "{}", l.apply(1e9));
        assert!(limited.output_limit_v() <= 100.0);
    }

    #[test]
    fn tables_without_a_zero_or_out_of_order_are_refused() {
        let refused =
            |inv, d: &[f64], v: &[f64]| RpiConversion::new(&with_table(inv, d, v)).unwrap_err().to_string();
        assert!(refused(false, &[0.0, 1.0], &[20.0, 350.0]).contains("no duty gives 0 V"));
        assert!(refused(false, &[0.0, 0.5, 1.0], &[0.0, 200.0, 150.0]).contains("strictly rising"));
        assert!(refused(true, &[0.0, 1.0], &[0.0, 350.0]).contains("falling with inverted"));
        assert!(refused(false, &[0.0, 1.0], &[0.0, 400.0]).contains("[0, 350]"));
        assert!(refused(false, &[0.5, 0.2], &[0.0, 350.0]).contains("strictly increasing"));
        assert!(refused(false, &[0.0], &[0.0]).contains("2 to 32"));
    }

    /// The shipped bench_shaker table is today's linear stage (3.3 V ×
    /// 106.07 V/V over 1000 steps, which tops out at count 999, 349.68 V,
    /// the volts written to the last bit of 999 × 3.3 × 106.07 / 1000): every
    /// count and every command gives, bit for bit, what the nominal stage gives.
    #[test]
    fn the_linear_table_is_the_nominal_stage() {
        let nominal = RpiConversion::new(&bench_rpi_107()).unwrap();
        let mut t = bench_rpi_107();
        t.hardware.driver = Some(profile::RpiDriver {
            configuration: profile::DriverConfiguration::Flyback,
            inverted: false,
            duty: vec![0.0, 0.999],
            volts: vec![0.0, 349.680_968_999_999_95],
            en_low_volts: 0.0,
            unpowered_volts: 0.0,
        });
        let table = RpiConversion::new(&t).unwrap();
        assert_eq!(nominal.count_range(), (0, 999));
        assert_eq!(table.count_range(), (0, 999));
        for k in 0..=400_000 {
            let v = f64::from(k) * 0.000_9;
            assert_eq!(table.duty_count_for(v), nominal.duty_count_for(v), "{v}");
            assert_eq!(table.apply(v).to_bits(), nominal.apply(v).to_bits(), "{v}");
        }
    }

    fn bench_rpi_107() -> profile::RpiChain {
        profile::RpiChain { driver_gain_v_per_v: 106.07, ..bench_rpi() }
    }

    #[test]
    fn the_tick_budget_by_hand() {
        // 54/1.35e6 = 40 µs + 10 + 25 + 2·10 + 1 + 4 = 100 µs.
        assert!((TickBudget::PI3B_PLUS.tick_s(1.35e6) - 100e-6).abs() < 1e-12);
        // The bus at the 250 MHz floor: 1.35 MHz · 0.625 = 0.84375 MHz, 54 clocks = 64 µs: 124 µs.
        assert!((TickBudget::PI3B_PLUS.tick_s(1.35e6 * 0.625) - 124e-6).abs() < 1e-12);
        let chain = SignalChain::new(&profile::Chain::Rpi(bench_rpi())).unwrap();
        // 1.5 kHz (667 µs) fits; 8 kHz (125 µs) just; 28 kHz (35.7 µs), which
        // the 48 clocks of the frames alone would allow, does not.
        chain.check_rate(1500.0).unwrap();
        chain.check_rate(8000.0).unwrap();
        let e = chain.check_rate(28e3).unwrap_err().to_string();
        assert!(e.contains("about 124 µs") && e.contains("core_freq") && e.contains("250 MHz"), "{e}");
    }

    #[test]
    fn rpi_output_limit_never_exceeded() {
        let rpi = profile::Chain::Rpi(bench_rpi());
        let chain = SignalChain::new(&rpi).unwrap().with_output_limit(100.0).unwrap();
        // 100/0.349998 = 285.71 counts: the highest level under 100 V is 285 → 99.74943 V.
        assert!((chain.output_limit_v() - 285.0 * 0.349998).abs() < 1e-9);
        let out = chain.actuate(ActuatorCommand { volts: [100.0, 1e9] });
        assert!(out.iter().all(|&v| v <= 100.0));
        assert!((out[0] - 99.74943).abs() < 1e-9);
    }

    #[test]
    fn dspace_hand_numbers() {
        let d = profile::DspaceChain {
            input_range_v: 10.0,
            adc_bits: 16,
            output_max_v: 10.0,
            driver_gain_v_per_v: 35.0,
            noise: None,
        };
        let c = DspaceConversion::new(&d).unwrap();
        // LSB = 10/32768 = 0.00030517578125 V; 1.0 V → round(3276.8) = 3277 → 1.000061035 V.
        assert_eq!(c.code_for(1.0), 3277);
        assert!((c.reconstruct(3277) - 1.000_061_035_156_25).abs() < 1e-15);
        assert_eq!(c.code_for(-1.0), -3277);
        assert_eq!(c.code_for(0.0), 0);
        assert_eq!(c.code_for(50.0), 32767);
        assert_eq!(c.code_for(-50.0), -32768);
        assert_eq!(c.code_for(f64::NAN), 0);
        // Output: 10 V DAC × 35 = 350 V; 100 V needs 100/35 = 2.857 V at the DAC.
        assert!((c.dac_for(100.0) - 100.0 / 35.0).abs() < 1e-15);
        assert!((c.apply(100.0) - 100.0).abs() < 1e-12);
        assert_eq!(c.apply(1e4), 350.0);
        assert_eq!(c.apply(-1.0), 0.0);
        // NaN → 0 V, not the full 350 V (`f64::min` would pass the limit through).
        assert_eq!(c.dac_for(f64::NAN), 0.0);
        assert_eq!(c.apply(f64::NAN), 0.0);
    }

    #[test]
    fn channels_see_opposite_polarity() {
        let mut rpi = SignalChain::new(&profile::Chain::Rpi(bench_rpi())).unwrap();
        let r = rpi.sense(3.0);
        assert!((r.volts[0] - 2.992578125).abs() < 1e-12);
        assert_eq!(r.volts[1], 0.0);
        let r = rpi.sense(-3.0);
        assert_eq!(r.volts[0], 0.0);
        assert!((r.volts[1] - 2.992578125).abs() < 1e-12);
        let mut ideal =
            SignalChain::new(&profile::Chain::Ideal(profile::IdealChain { noise: None })).unwrap();
        assert_eq!(ideal.sense(-1.25).volts, [-1.25, 1.25]);
        assert_eq!(ideal.actuate(ActuatorCommand { volts: [12.5, 0.0] }), [12.5, 0.0]);
    }

    #[test]
    fn noise_is_gaussian_and_repeatable() {
        let noise = Some(profile::Noise { rms_v: 0.02, seed: 7 });
        let mut chain = SignalChain::new(&profile::Chain::Ideal(profile::IdealChain { noise })).unwrap();
        let n = 200_000;
        let (mut sum, mut sum2, mut cross, mut beyond_2sigma) = (0.0, 0.0, 0.0, 0usize);
        let first = chain.sense(0.0);
        for _ in 0..n {
            let r = chain.sense(0.0);
            sum += r.volts[0];
            sum2 += r.volts[0] * r.volts[0];
            cross += r.volts[0] * r.volts[1];
            beyond_2sigma += usize::from(r.volts[0].abs() > 0.04);
        }
        let mean = sum / n as f64;
        let rms = (sum2 / n as f64).sqrt();
        // Standard error of the mean: 0.02/√2e5 = 4.5e-5; of the rms about 0.16 %.
        assert!(mean.abs() < 2.5e-4, "mean {mean}");
        assert!((rms / 0.02 - 1.0).abs() < 0.01, "rms {rms}");
        // Independent channels: correlation coefficient near 0.
        assert!((cross / n as f64 / (0.02 * 0.02)).abs() < 0.01);
        // Normal: P(|z| > 2) = 4.550 %.
        let frac = beyond_2sigma as f64 / n as f64;
        assert!((frac - 0.0455).abs() < 0.002, "tail fraction {frac}");
        chain.reset();
        assert_eq!(chain.sense(0.0), first);
    }

    #[test]
    fn splitmix_reference_values() {
        // First outputs for seed 0 of the reference implementation (Vigna's splitmix64.c).
        let mut r = SplitMix64::new(0);
        assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn bad_parameters_are_named() {
        let mut c = bench_rpi();
        c.divider_ratio = 0.0;
        let err = RpiConversion::new(&c).unwrap_err();
        assert!(err.to_string().contains("divider_ratio"), "{err}");
        let mut c = bench_rpi();
        c.spi_clock_hz = 1e4;
        let chain = SignalChain::new(&profile::Chain::Rpi(c)).unwrap();
        let err = chain.check_rate(1000.0).unwrap_err();
        assert!(err.to_string().contains("spi_clock_hz"), "{err}");
        assert!(chain.clone().with_output_limit(f64::NAN).is_err());
    }
}
