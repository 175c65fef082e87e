//! Fault detectors of the hardware bench, as a pure state machine fed the
//! codes of every sample (both sensors and the liveness input) and the
//! loop's [`TickContext`]. They watch only while the controller is armed
//! (disarmed, nothing is driven) and restart from zero whenever it is
//! disarmed or the bench is made safe. "Zero" below means a code at or below
//! the deadband (`chain.deadband_codes`, 0 by default): what reconstructs as
//! 0 V and drives nothing.
//!
//! The bounds left to their defaults come from the first mode's period
//! `T1` (3.59 Hz on the shaker bench: `T1` = 0.279 s). Behind the half-wave
//! rectifiers a sensor channel passes one lobe per period of its signal, of
//! at most half that period; the sensor circuit is a high-pass (corner near
//! 2.8 Hz), so a motion slower than the first mode reaches the converter
//! attenuated twice: by the link, whose bending follows the base as
//! `(f/f1)²` below resonance, and by the corner, as `f/fc`. At `f1/3`
//! (1.2 Hz) the bench's sensitivity (1507.6 V per metre of tip) gives
//! 75 V per metre of base amplitude, so a shaker would need 8 mm of base
//! motion before the channel even leaves zero; the lobes the converter sees
//! come from motion at `f1/3` or faster, and last less than `1.5·T1`.
//!
//! - **Frozen channel** (each channel on its own): a code above zero exactly
//!   unchanged, or a channel at full scale (1023), for `stuck_adc_s`
//!   (default `T1/4`, 70 ms). A live lobe holds one code only near its peak:
//!   at most `acos(0.6098/0.6195)/π = 5.7 %` of its period for a lobe peaking
//!   at code 1 (16 ms at `f1`, 48 ms at `f1/3`), less for larger lobes.
//! - **Never back to zero**: one channel above zero in every sample for
//!   `nonzero_max_s` (default `T1`, twice the longest lobe at `f1` and the
//!   whole lobe of a motion at `f1/2`). A frozen converter, a DOUT stuck high,
//!   an offset of the buffer op-amp above the deadband.
//! - **Rest noise**: one channel in its two lowest codes above zero in more
//!   than a quarter of the last `T1` of samples. A sine whose lobes peak
//!   there sits in them at most `acos(0.6098/0.6293)/π = 7.9 %` of the time
//!   at any frequency from `f1` up (24 % for a lobe at `f1/3`); converter
//!   noise at rest without a deadband toggles there at random and fires
//!   `Kp·0.61 V` pulses at every toggle.
//! - **Implausible reading**: behind the rectifiers face A passes only
//!   `v > drop` and face B only `v < −drop`: both non-zero in every sample
//!   for `implausible_s` is the divider read without its buffer op-amp (the
//!   MCP3008's 20 pF sampling capacitor, charged through megohms, keeps the
//!   other channel's charge) or a shorted rectifier diode.
//! - **All zero**: both channels zero for `adc_zero_s`, only when set (a link
//!   at rest reads that too; the liveness input is the real check).
//! - **Liveness**: the spare input tied to a divider must read within
//!   `tolerance_codes` of its `code` on every sample. An open MISO, an
//!   unpowered converter or a lost reference reads 0 there as on the
//!   sensors, which a link at rest never does.
//! - **Missed deadlines**: more than `missed_deadlines_max` period slots
//!   missed in a row (the longest stall, with the last command held), or more
//!   than `missed_ratio_max` of the slots of the last `missed_window_s`
//!   missed (a loop that stalls on every other tick).
//! - **Growth**: positive feedback (a swapped channel, patch or driver
//!   output) makes every sensor lobe larger than the one a period before, at
//!   a steady or rising rate. The envelope is the peak of each lobe of at
//!   least 16 codes above zero, both faces in turn; over six lobes (three
//!   periods at `f1`) the last pair must be `growth_factor` (1.5) times the
//!   first pair, each lobe larger than the last lobe of its face, and the
//!   growth of the last period at least that of the one before (`P2·P0 ≥
//!   0.98·P1²`), while an actuator was driven. A passive structure under a bounded excitation builds up along a
//!   concave envelope (`1 − e^{−σt}`, or linearly when undamped), whose
//!   growth rate falls from pair to pair: it never passes the last test. A
//!   controlled decay shrinks, a steady forced response stays level.

use std::collections::VecDeque;

use crate::bench::chain::{RpiConversion, MCP3008_CODES};
use crate::bench::{BenchError, TickContext};
use crate::profile::{Liveness, RpiFaults};

const FULL_SCALE: u16 = MCP3008_CODES - 1;
/// Codes above zero a lobe must reach to count in the growth envelope: below,
/// one code is more than 6 % of the lobe.
pub const GROWTH_FLOOR_CODES: u16 = 16;
/// Lobes in the growth test: three pairs, three first-mode periods.
const GROWTH_LOBES: usize = 6;
/// `P2·P0 ≥ slack·P1²`: room for one code of quantisation in the lobes'
/// peaks. A linear build-up that grows by 1.5 over two periods has
/// `P2·P0/P1² ≤ 24/25 = 0.96`: below it.
const GROWTH_RATE_SLACK: f64 = 0.98;
/// Share of the last `T1` a channel may spend in its two lowest codes.
pub const REST_NOISE_SHARE_MAX: f64 = 0.25;
/// The lowest codes above the deadband that the rest-noise test counts.
const REST_NOISE_CODES: u16 = 2;

/// A fault: what happened, and what to check.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Fault {
    #[error(
        "stuck ADC: sensor channel {channel} stayed at code {code} for {seconds:.3} s while armed; a live \
         sensor moves. Check the MCP3008's supply and reference, its DOUT line, and the sensor cable"
    )]
    Frozen { channel: usize, code: u16, seconds: f64 },
    #[error(
        "stuck ADC: sensor channel {channel} read full scale (1023) for {seconds:.3} s while armed. \
         Check DOUT (stuck high?), the divider, and that VREF is connected"
    )]
    FullScale { channel: usize, seconds: f64 },
    #[error(
        "stuck ADC: both channels read 0 for {seconds:.3} s while armed (chain.faults.adc_zero_s). \
         Check the sensor cable, the buffer op-amp's supply and VREF; if the link was simply at rest, \
         raise chain.faults.adc_zero_s or leave it out"
    )]
    AllZero { seconds: f64 },
    #[error(
        "implausible reading: both channels non-zero for {seconds:.3} s while armed (latest {codes:?}); \
         behind the rectifiers only one face can pass at a time. Check the buffer op-amp between the \
         divider and the MCP3008 (an unbuffered 10 MΩ divider cannot charge its sampling capacitor) \
         and the 1N4148 rectifier diodes"
    )]
    Implausible { codes: [u16; 2], seconds: f64 },
    #[error(
        "sensor channel {channel} stayed above the deadband for {seconds:.3} s while armed, longer than a \
         half-wave rectified sensor allows (chain.faults.nonzero_max_s = {limit_s:.3} s); it drives its \
         actuator all that time. Check the buffer op-amp's offset (measure the rest noise and set \
         chain.deadband_codes), the rectifier diode, DOUT and the sensor cable"
    )]
    NeverZero { channel: usize, seconds: f64, limit_s: f64 },
    #[error(
        "rest noise: sensor channel {channel} sat in its lowest codes above the deadband ({low}) in \
         {share_percent:.0} % of the last {window_s:.3} s while armed (a live lobe: at most 25 %); every \
         such sample fires Kp·{smallest_v:.3} V. Measure the rest noise and set chain.deadband_codes above it"
    )]
    RestNoise { channel: usize, low: String, share_percent: f64, window_s: f64, smallest_v: f64 },
    #[error(
        "missed deadlines: {run} period slots in a row while armed, more than chain.faults.missed_deadlines_max \
         = {limit}; the loop stalled with the last command on the actuators. Check the real-time setup \
         (SCHED_FIFO, pinned core), other load on the Pi, or lower controller.sample_rate_hz"
    )]
    MissedDeadlines { run: u64, limit: u64 },
    #[error(
        "missed deadlines: {missed} of the last {slots} period slots ({window_s:.3} s) missed while armed, \
         more than chain.faults.missed_ratio_max = {ratio}; the loop does not keep its rate. Check the \
         real-time setup (SCHED_FIFO, pinned core), other load on the Pi, or lower controller.sample_rate_hz"
    )]
    MissRatio { missed: u64, slots: u64, window_s: f64, ratio: f64 },
    #[error(
        "ADC liveness: input {input} read code {code}, expected {expected} ± {tolerance} \
         (chain.hardware.liveness); an open MISO, an unpowered MCP3008 or a lost VREF reads 0 on every \
         input. Check the MISO line (GPIO 9), the converter's supply and reference, and the divider on \
         input {input}"
    )]
    Liveness { input: u8, code: u16, expected: u16, tolerance: u16 },
    #[error(
        "growing oscillation: the sensor lobes grew from {from_v:.2} V to {to_v:.2} V in {seconds:.2} s, \
         faster every period, while armed (chain.faults.growth_factor = {factor}): the feedback is positive. \
         Check the sign of the wiring: sensor channel ↔ actuator channel (chain.hardware.adc_channels and \
         pwm_channels), the patches' faces, the DRV2700 OUT+/OUT− and the polarity of the patches"
    )]
    Growth { from_v: f64, to_v: f64, seconds: f64, factor: f64 },
}

impl Fault {
    pub fn into_bench_error(self, device: &str) -> BenchError {
        BenchError::Device { device: device.to_string(), message: self.to_string() }
    }

    /// A short name, for logs (`avc-tui replay`).
    pub fn kind(&self) -> &'static str {
        match self {
            Fault::Frozen { .. } => "frozen",
            Fault::FullScale { .. } => "full_scale",
            Fault::AllZero { .. } => "all_zero",
            Fault::Implausible { .. } => "implausible",
            Fault::NeverZero { .. } => "never_zero",
            Fault::RestNoise { .. } => "rest_noise",
            Fault::MissedDeadlines { .. } => "missed_deadlines",
            Fault::MissRatio { .. } => "miss_ratio",
            Fault::Liveness { .. } => "liveness",
            Fault::Growth { .. } => "growth",
        }
    }
}

/// What the detectors need besides the profile's `[chain.faults]`.
#[derive(Debug, Clone, PartialEq)]
pub struct DetectorSetup {
    pub faults: RpiFaults,
    pub sample_rate_hz: f64,
    /// The first mode, Hz (`calibration.first_mode_hz`, or the model's).
    pub first_mode_hz: f64,
    /// The chain's conversion: its deadband and its volts per code.
    pub conversion: RpiConversion,
    /// The liveness input; `None`: not checked (the detectors alone, in tests).
    pub liveness: Option<Liveness>,
}

/// Samples in `seconds`, at least one.
fn ticks(seconds: f64, period_s: f64) -> u64 {
    ((seconds / period_s) * (1.0 - 1e-12)).ceil().max(1.0) as u64
}

/// The peaks of the latest lobes of both channels.
#[derive(Debug, Clone, Copy, Default)]
struct Lobe {
    peak: u16,
    /// Sample at which it ended.
    end: u64,
}

/// The detectors' state.
#[derive(Debug, Clone)]
pub struct FaultDetector {
    period_s: f64,
    conv: RpiConversion,
    zero: u16,
    liveness: Option<Liveness>,
    stuck_ticks: u64,
    nonzero_ticks: u64,
    zero_ticks: Option<u64>,
    implausible_ticks: u64,
    missed_max: u64,
    window_slots: u64,
    window_missed_max: u64,
    missed_ratio_max: f64,
    growth_factor: f64,
    t1_ticks: u64,
    armed: bool,
    /// Samples observed since the last reset.
    n: u64,
    last: [Option<u16>; 2],
    unchanged: [u64; 2],
    full_scale: [u64; 2],
    nonzero_run: [u64; 2],
    zeros: u64,
    both_nonzero: u64,
    missed_run: u64,
    /// Slots missed before each tick of the window, oldest first.
    window: VecDeque<u64>,
    window_slots_now: u64,
    window_missed_now: u64,
    /// Per sample of the last `T1`: bit `i` set when channel `i` sat in its lowest codes.
    low: Vec<u8>,
    low_count: [u64; 2],
    lobe_peak: [u16; 2],
    lobes: VecDeque<Lobe>,
    /// Sample index (`n`) of the latest sample with an actuator driven.
    driven_at: Option<u64>,
}

impl FaultDetector {
    pub fn new(setup: &DetectorSetup) -> Self {
        let f = &setup.faults;
        let period_s = 1.0 / setup.sample_rate_hz;
        let t1 = 1.0 / setup.first_mode_hz;
        let t1_ticks = ticks(t1, period_s);
        let window_slots = ticks(f.missed_window_s, period_s);
        Self {
            period_s,
            conv: setup.conversion,
            zero: setup.conversion.deadband_codes(),
            liveness: setup.liveness.clone(),
            stuck_ticks: ticks(f.stuck_adc_s.unwrap_or(t1 / 4.0), period_s),
            nonzero_ticks: ticks(f.nonzero_max_s.unwrap_or(t1), period_s),
            zero_ticks: f.adc_zero_s.map(|s| ticks(s, period_s)),
            implausible_ticks: ticks(f.implausible_s, period_s),
            missed_max: f.missed_deadlines_max,
            window_slots,
            window_missed_max: (f.missed_ratio_max * window_slots as f64).floor() as u64,
            missed_ratio_max: f.missed_ratio_max,
            growth_factor: f.growth_factor,
            t1_ticks,
            armed: false,
            n: 0,
            last: [None; 2],
            unchanged: [0; 2],
            full_scale: [0; 2],
            nonzero_run: [0; 2],
            zeros: 0,
            both_nonzero: 0,
            missed_run: 0,
            window: VecDeque::with_capacity(usize::try_from(window_slots.min(1 << 20)).unwrap_or(0) + 1),
            window_slots_now: 0,
            window_missed_now: 0,
            // One byte per sample of T1, at most 1 MB (a first mode below 0.03 Hz at 28 kHz).
            low: vec![0; usize::try_from(t1_ticks.min(1 << 20)).unwrap_or(1 << 20)],
            low_count: [0; 2],
            lobe_peak: [0; 2],
            lobes: VecDeque::with_capacity(GROWTH_LOBES + 1),
            driven_at: None,
        }
    }

    /// Forget everything seen (disarmed, or the bench made safe).
    pub fn reset(&mut self) {
        self.n = 0;
        self.last = [None; 2];
        self.unchanged = [0; 2];
        self.full_scale = [0; 2];
        self.nonzero_run = [0; 2];
        self.zeros = 0;
        self.both_nonzero = 0;
        self.missed_run = 0;
        self.window.clear();
        self.window_slots_now = 0;
        self.window_missed_now = 0;
        self.low.fill(0);
        self.low_count = [0; 2];
        self.lobe_peak = [0; 2];
        self.lobes.clear();
        self.driven_at = None;
    }

    /// Whether an actuator was driven over the period that ends at the next
    /// sample (the growth trip needs feedback to act on: undriven, a beat
    /// near its minimum may rise faster every period and is not a fault).
    #[inline]
    pub fn note_drive(&mut self, driven: bool) {
        if driven && self.armed {
            self.driven_at = Some(self.n);
        }
    }

    pub fn is_armed(&self) -> bool {
        self.armed
    }

    /// The longest a channel may stay unchanged or at full scale, s.
    pub fn stuck_s(&self) -> f64 {
        self.stuck_ticks as f64 * self.period_s
    }

    /// The longest a channel may stay above zero, s.
    pub fn nonzero_max_s(&self) -> f64 {
        self.nonzero_ticks as f64 * self.period_s
    }

    /// The loop's news before the sample: arming, and slots just missed.
    #[inline]
    pub fn begin_tick(&mut self, ctx: TickContext) -> Result<(), Fault> {
        if ctx.armed != self.armed {
            self.armed = ctx.armed;
            self.reset();
        }
        if !self.armed {
            return Ok(());
        }
        let fault = self.check_missed(ctx.missed_slots);
        if fault.is_some() {
            self.reset();
        }
        fault.map_or(Ok(()), Err)
    }

    fn check_missed(&mut self, missed: u64) -> Option<Fault> {
        // The window: this tick's slot and the ones missed before it.
        self.window.push_back(missed);
        self.window_slots_now += missed + 1;
        self.window_missed_now += missed;
        while self.window_slots_now > self.window_slots && self.window.len() > 1 {
            let old = self.window.pop_front().unwrap_or(0);
            self.window_slots_now -= old + 1;
            self.window_missed_now -= old;
        }
        if missed == 0 {
            self.missed_run = 0;
        } else {
            self.missed_run += missed;
            if self.missed_run > self.missed_max {
                return Some(Fault::MissedDeadlines { run: self.missed_run, limit: self.missed_max });
            }
        }
        if self.window_missed_now > self.window_missed_max {
            return Some(Fault::MissRatio {
                missed: self.window_missed_now,
                slots: self.window_slots_now,
                window_s: self.window_slots as f64 * self.period_s,
                ratio: self.missed_ratio_max,
            });
        }
        None
    }

    /// The codes of one sample (sensor channel 0, sensor channel 1) and of
    /// the liveness input (ignored when none is set up).
    #[inline]
    pub fn observe(&mut self, codes: [u16; 2], liveness: u16) -> Result<(), Fault> {
        if !self.armed {
            return Ok(());
        }
        let fault = self.check(codes, liveness);
        if fault.is_some() {
            self.reset();
        }
        fault.map_or(Ok(()), Err)
    }

    fn check(&mut self, codes: [u16; 2], liveness: u16) -> Option<Fault> {
        let period_s = self.period_s;
        let seconds = move |n: u64| n as f64 * period_s;
        if let Some(l) = &self.liveness {
            if liveness.abs_diff(l.code) > l.tolerance_codes {
                return Some(Fault::Liveness {
                    input: l.adc_channel,
                    code: liveness,
                    expected: l.code,
                    tolerance: l.tolerance_codes,
                });
            }
        }
        let above = codes.map(|c| c > self.zero);
        let slot = usize::try_from(self.n % self.low.len() as u64).unwrap_or(0);
        self.n += 1;
        let old_low = self.low[slot];
        let mut new_low = 0u8;
        for ch in 0..2 {
            let code = codes[ch];
            // Frozen: `unchanged` counts repeats, n + 1 equal samples are n periods frozen.
            // (Full scale has a test of its own.)
            let frozen = above[ch] && code != FULL_SCALE && self.last[ch] == Some(code);
            self.unchanged[ch] = if frozen { self.unchanged[ch] + 1 } else { 0 };
            self.last[ch] = Some(code);
            if self.unchanged[ch] >= self.stuck_ticks {
                return Some(Fault::Frozen { channel: ch, code, seconds: seconds(self.unchanged[ch]) });
            }
            self.full_scale[ch] = if code == FULL_SCALE { self.full_scale[ch] + 1 } else { 0 };
            if self.full_scale[ch] > self.stuck_ticks {
                return Some(Fault::FullScale { channel: ch, seconds: seconds(self.full_scale[ch] - 1) });
            }
            self.nonzero_run[ch] = if above[ch] { self.nonzero_run[ch] + 1 } else { 0 };
            if self.nonzero_run[ch] > self.nonzero_ticks {
                return Some(Fault::NeverZero {
                    channel: ch,
                    seconds: seconds(self.nonzero_run[ch] - 1),
                    limit_s: seconds(self.nonzero_ticks),
                });
            }
            // Rest noise: the share of the last T1 in the lowest codes.
            let bit = 1u8 << ch;
            if old_low & bit != 0 {
                self.low_count[ch] -= 1;
            }
            if above[ch] && code - self.zero <= REST_NOISE_CODES {
                new_low |= bit;
                self.low_count[ch] += 1;
            }
            let window = self.low.len() as u64;
            if self.low_count[ch] as f64 > REST_NOISE_SHARE_MAX * window as f64 {
                return Some(Fault::RestNoise {
                    channel: ch,
                    low: format!("{}..={}", self.zero + 1, self.zero + REST_NOISE_CODES),
                    share_percent: 100.0 * self.low_count[ch] as f64 / window as f64,
                    window_s: seconds(window),
                    smallest_v: self.conv.smallest_reading_v(),
                });
            }
            // Growth: a lobe ends when its channel returns to zero.
            if above[ch] {
                self.lobe_peak[ch] = self.lobe_peak[ch].max(code);
            } else if self.lobe_peak[ch] > 0 {
                let peak = std::mem::take(&mut self.lobe_peak[ch]);
                if let Some(f) = self.lobe_ended(peak) {
                    return Some(f);
                }
            }
        }
        self.low[slot] = new_low;
        self.zeros = if above[0] || above[1] { 0 } else { self.zeros + 1 };
        if let Some(limit) = self.zero_ticks {
            if self.zeros > limit {
                return Some(Fault::AllZero { seconds: seconds(self.zeros - 1) });
            }
        }
        self.both_nonzero = if above[0] && above[1] { self.both_nonzero + 1 } else { 0 };
        if self.both_nonzero > self.implausible_ticks {
            return Some(Fault::Implausible { codes, seconds: seconds(self.both_nonzero - 1) });
        }
        None
    }

    /// A lobe peaking at `peak` just ended: the growth test on the latest lobes.
    fn lobe_ended(&mut self, peak: u16) -> Option<Fault> {
        if peak < self.zero.saturating_add(GROWTH_FLOOR_CODES) {
            return None;
        }
        let end = self.n;
        // A pause of more than a period between lobes starts the envelope afresh.
        if self.lobes.back().is_some_and(|l| end - l.end > self.t1_ticks) {
            self.lobes.clear();
        }
        if self.lobes.len() == GROWTH_LOBES {
            self.lobes.pop_front();
        }
        self.lobes.push_back(Lobe { peak, end });
        if self.lobes.len() < GROWTH_LOBES {
            return None;
        }
        let first = self.lobes.front().map_or(0, |l| l.end);
        if self.driven_at.is_none_or(|d| d < first) {
            return None;
        }
        let mut v = [0.0; GROWTH_LOBES];
        for (v, l) in v.iter_mut().zip(&self.lobes) {
            *v = self.conv.reconstruct(l.peak);
        }
        let each_face_grows = (2..GROWTH_LOBES).all(|j| v[j] > v[j - 2]);
        let (p0, p1, p2) = (v[0] + v[1], v[2] + v[3], v[4] + v[5]);
        // Exponential growth has P2·P0 = P1² exactly; 2 % for the quantisation.
        if each_face_grows && p2 >= self.growth_factor * p0 && p2 * p0 >= GROWTH_RATE_SLACK * p1 * p1 {
            return Some(Fault::Growth {
                from_v: v[0].max(v[1]),
                to_v: v[4].max(v[5]),
                seconds: (end - first) as f64 * self.period_s,
                factor: self.growth_factor,
            });
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::profile::RpiChain;

    const ARMED: TickContext = TickContext { armed: true, missed_slots: 0 };
    /// The shaker bench's first mode, Hz: T1 = 278.6 ms.
    const F1: f64 = 3.59;
    const RATE: f64 = 1500.0;

    fn setup(faults: RpiFaults, deadband: u16) -> DetectorSetup {
        let chain = RpiChain { deadband_codes: deadband, ..RpiChain::paper() };
        DetectorSetup {
            faults,
            sample_rate_hz: RATE,
            first_mode_hz: F1,
            conversion: RpiConversion::new(&chain).unwrap(),
            liveness: Some(Liveness { adc_channel: 7, code: 512, tolerance_codes: 16 }),
        }
    }

    fn detector(faults: RpiFaults) -> FaultDetector {
        let mut d = FaultDetector::new(&setup(faults, 0));
        d.begin_tick(ARMED).unwrap();
        d
    }

    /// Feed `codes` until the detector fires; the number of samples it took.
    /// The actuators count as driven throughout.
    fn samples_until_fault(
        d: &mut FaultDetector,
        mut codes: impl FnMut(u64) -> [u16; 2],
        max: u64,
    ) -> Option<(u64, Fault)> {
        for k in 1..=max {
            d.begin_tick(ARMED).unwrap();
            d.note_drive(true);
            if let Err(f) = d.observe(codes(k), 512) {
                return Some((k, f));
            }
        }
        None
    }

    /// The codes of a sensor voltage `v(t)` through the paper's chain
    /// (rectifier, divider, MCP3008), channel 1 reading `−v`.
    fn through_chain(v: impl Fn(f64) -> f64) -> impl Fn(u64) -> [u16; 2] {
        let c = RpiConversion::new(&RpiChain::paper()).unwrap();
        move |k| {
            let v = v(k as f64 / RATE);
            [c.code_for(v), c.code_for(-v)]
        }
    }

    /// A sine of `amplitude` sensor volts at `f` Hz.
    fn sine(amplitude: f64, f: f64) -> impl Fn(u64) -> [u16; 2] {
        through_chain(move |t| amplitude * (std::f64::consts::TAU * f * t).sin())
    }

    /// A sine at `F1` whose amplitude (sensor volts) follows `envelope(t)`.
    fn enveloped(envelope: impl Fn(f64) -> f64) -> impl Fn(u64) -> [u16; 2] {
        through_chain(move |t| envelope(t) * (std::f64::consts::TAU * F1 * t).sin())
    }

    #[test]
    fn derived_bounds_from_the_first_mode() {
        let d = detector(RpiFaults::default());
        // T1/4 = 69.6 ms → 105 samples at 1.5 kHz (104.5 rounded up); T1 = 278.6 ms → 418.
        assert_eq!(d.stuck_ticks, 105);
        assert_eq!(d.nonzero_ticks, 418);
        assert_eq!(d.t1_ticks, 418);
        // 0.1 s window = 150 slots, 10 % of them: 15.
        assert_eq!((d.window_slots, d.window_missed_max), (150, 15));
    }

    #[test]
    fn one_frozen_channel_is_caught_while_the_other_flickers() {
        // Channel 0 frozen at 300, channel 1 flickering 0/1 or blipping: the old
        // rule (both unchanged) never fired. 105 periods frozen = 106 equal samples.
        for other in [|k: u64| (k % 2) as u16, |k: u64| if k.is_multiple_of(50) { 9 } else { 0 }] {
            let mut d = detector(RpiFaults::default());
            let (n, f) = samples_until_fault(&mut d, |k| [300, other(k)], 10_000).unwrap();
            assert_eq!(n, 106, "{f}");
            assert!(
                matches!(f, Fault::Frozen { channel: 0, code: 300, seconds } if (seconds - 0.07).abs() < 1e-12)
            );
        }
    }

    #[test]
    fn a_channel_that_never_returns_to_zero_is_caught_within_t1() {
        // Channel 1 above zero but moving (codes 5..=7, never frozen): the 419th sample.
        let mut d = detector(RpiFaults::default());
        let (n, f) = samples_until_fault(&mut d, |k| [0, 5 + (k % 3) as u16], 10_000).unwrap();
        assert_eq!(n, 419, "{f}");
        assert!(matches!(f, Fault::NeverZero { channel: 1, .. }), "{f}");
        // A deadband of 8 makes those codes zero: nothing is driven, nothing fires.
        let mut d = FaultDetector::new(&setup(RpiFaults::default(), 8));
        d.begin_tick(ARMED).unwrap();
        assert_eq!(samples_until_fault(&mut d, |k| [0, 5 + (k % 3) as u16], 10_000), None);
    }

    #[test]
    fn live_signals_and_a_link_at_rest_pass() {
        // Sensor sines from just above the drop (0.62 V: lobes peaking at code 1)
        // to near full scale, at f1, 2·f1 and the second mode (37 Hz): nothing fires.
        for (amplitude, f) in [
            (0.62, F1),
            (0.63, F1),
            (0.7, F1),
            (1.0, F1),
            (3.0, F1),
            (8.0, F1),
            (10.5, F1),
            (0.62, 2.0 * F1),
            (2.0, 37.0),
        ] {
            let mut d = detector(RpiFaults::default());
            assert_eq!(
                samples_until_fault(&mut d, sine(amplitude, f), 20_000),
                None,
                "{amplitude} V at {f} Hz"
            );
        }
        // At f1/2 lobes last up to T1/2·2 = T1: still within the default bound.
        let mut d = detector(RpiFaults::default());
        assert_eq!(samples_until_fault(&mut d, sine(3.0, F1 / 2.0), 20_000), None);
        // Slower motion needs nonzero_max_s raised: at f1/3 a 3 V lobe lasts 0.40 s.
        let mut d = detector(RpiFaults::default());
        let (_, f) = samples_until_fault(&mut d, sine(3.0, F1 / 3.0), 20_000).unwrap();
        assert!(matches!(f, Fault::NeverZero { .. }), "{f}");
        let mut d = detector(RpiFaults { nonzero_max_s: Some(1.5 / F1), ..RpiFaults::default() });
        assert_eq!(samples_until_fault(&mut d, sine(3.0, F1 / 3.0), 20_000), None);
        let mut d = detector(RpiFaults::default());
        assert_eq!(samples_until_fault(&mut d, |_| [0, 0], 20_000), None);
    }

    #[test]
    fn one_lsb_of_rest_noise_is_caught_without_a_deadband_and_not_with_one() {
        // Codes 0/1 at random on both channels (p = 1/2), SplitMix64-seeded: a
        // quarter of the 418-sample window is 104.5 samples in code 1, about
        // 210 samples (0.14 s) in; well within T1 + the window.
        let noise = |seed: u64| {
            let mut rng = crate::bench::chain::SplitMix64::new(seed);
            move |_k: u64| {
                let r = rng.next_u64();
                [(r & 1) as u16, ((r >> 1) & 1) as u16]
            }
        };
        let mut d = detector(RpiFaults::default());
        let (n, f) = samples_until_fault(&mut d, noise(3), 10_000).unwrap();
        assert!(matches!(f, Fault::RestNoise { .. }), "{f}");
        assert!((150..=300).contains(&n), "{n} samples");
        // Half the time at code 1 on one channel only (an offset at the threshold): caught too.
        let mut d = detector(RpiFaults::default());
        let mut one = noise(4);
        let (_, f) = samples_until_fault(&mut d, |k| [one(k)[0], 0], 10_000).unwrap();
        assert!(matches!(f, Fault::RestNoise { channel: 0, .. }), "{f}");
        // Deadband 1: code 1 is zero, nothing drives, nothing fires.
        let mut d = FaultDetector::new(&setup(RpiFaults::default(), 1));
        d.begin_tick(ARMED).unwrap();
        assert_eq!(samples_until_fault(&mut d, noise(3), 20_000), None);
    }

    #[test]
    fn full_scale_on_one_channel_is_stuck() {
        let mut d = detector(RpiFaults { stuck_adc_s: Some(0.1), ..RpiFaults::default() });
        // Channel 1 pinned at 1023 while channel 0 moves: 0.1 s = 150 periods, the 151st sample.
        let (n, f) = samples_until_fault(&mut d, |k| [(k % 7) as u16 * 20, 1023], 10_000).unwrap();
        assert_eq!(n, 151);
        assert!(matches!(f, Fault::FullScale { channel: 1, .. }), "{f}");
    }

    #[test]
    fn all_zero_is_stuck_only_when_asked_for() {
        let mut d = detector(RpiFaults { adc_zero_s: Some(2.0), ..RpiFaults::default() });
        let (n, f) = samples_until_fault(&mut d, |_| [0, 0], 10_000).unwrap();
        assert_eq!(n, 3001);
        assert!(matches!(f, Fault::AllZero { .. }), "{f}");
    }

    #[test]
    fn the_liveness_input_tells_an_open_miso_from_a_link_at_rest() {
        // At rest (sensors 0) with the divider at 512 ± 16: fine for ever.
        let mut d = detector(RpiFaults::default());
        for k in 0..5000u16 {
            d.begin_tick(ARMED).unwrap();
            d.observe([0, 0], 512 - 16 + k % 33).unwrap();
        }
        // An open MISO: every input reads 0, the liveness one included: the first sample.
        d.begin_tick(ARMED).unwrap();
        let f = d.observe([0, 0], 0).unwrap_err();
        assert_eq!(f, Fault::Liveness { input: 7, code: 0, expected: 512, tolerance: 16 });
        assert_eq!(f.kind(), "liveness");
        d.begin_tick(ARMED).unwrap();
        assert!(d.observe([0, 0], 529).is_err());
    }

    #[test]
    fn both_channels_non_zero_is_implausible() {
        // implausible_s = 0.05 s = 75 periods: the 76th sample in a row with both faces passing.
        let mut d = detector(RpiFaults::default());
        let bleed = |k: u64| [200 + (k % 5) as u16, 150 + (k % 3) as u16];
        let (n, f) = samples_until_fault(&mut d, bleed, 10_000).unwrap();
        assert_eq!(n, 76);
        assert!(matches!(f, Fault::Implausible { .. }), "{f}");
        assert!(f.to_string().contains("buffer op-amp"), "{f}");
        // A single sample of both non-zero (a glitch) within a live signal is not.
        let mut d = detector(RpiFaults::default());
        let live = sine(3.0, F1);
        let glitchy = |k: u64| if k.is_multiple_of(40) { [5, 5] } else { live(k) };
        assert_eq!(samples_until_fault(&mut d, glitchy, 10_000), None);
    }

    #[test]
    fn nothing_is_watched_while_disarmed_and_arming_starts_afresh() {
        let mut d = FaultDetector::new(&setup(RpiFaults::default(), 0));
        let idle = TickContext { armed: false, missed_slots: 1000 };
        for _ in 0..2000 {
            d.begin_tick(idle).unwrap();
            d.observe([1023, 1023], 0).unwrap();
        }
        // Armed from here: the full T1/4 again (105 periods at 1023 = 106 samples).
        let (n, _) = samples_until_fault(&mut d, |_| [1023, 0], 10_000).unwrap();
        assert_eq!(n, 106);
    }

    #[test]
    fn missed_deadlines_in_a_row_and_in_a_window() {
        let late = |m| TickContext { armed: true, missed_slots: m };
        // A run: 4 + 6 = 10 is the limit, not over it; an on-time tick restarts the run.
        let mut d = detector(RpiFaults { missed_ratio_max: 0.5, ..RpiFaults::default() });
        d.begin_tick(late(4)).unwrap();
        d.begin_tick(late(6)).unwrap();
        d.begin_tick(ARMED).unwrap();
        d.begin_tick(late(10)).unwrap();
        let f = d.begin_tick(late(1)).unwrap_err();
        assert_eq!(f, Fault::MissedDeadlines { run: 11, limit: 10 });
        // 10 slots missed on every other tick: no run above 10, but 20 of 23 slots
        // missed by the third such tick (15 allowed in 150): the 23rd slot, 15 ms in.
        let mut d = detector(RpiFaults::default());
        let mut slots = 0;
        let mut fault = None;
        for k in 0..1000 {
            let m = if k % 2 == 0 { 10 } else { 0 };
            slots += m + 1;
            if let Err(f) = d.begin_tick(late(m)) {
                fault = Some((slots, f));
                break;
            }
        }
        let (slots, f) = fault.unwrap();
        assert_eq!(slots, 23);
        // The window also holds the arming tick's slot.
        assert!(
            matches!(f, Fault::MissRatio { missed: 20, slots: 24, window_s, ratio: 0.1 } if (window_s - 0.1).abs() < 1e-12),
            "{f}"
        );
        // One missed slot every 20 ticks (7 or 8 in 150): fine.
        let mut d = detector(RpiFaults::default());
        for k in 0..20_000 {
            d.begin_tick(late(u64::from(k % 20 == 0))).unwrap();
        }
    }

    #[test]
    fn a_growing_oscillation_trips_within_three_periods() {
        // Positive feedback: ×1.33 per period (ζ = −0.045), from 0.8 V (code 20).
        let g = 1.33f64;
        let mut d = detector(RpiFaults::default());
        let (n, f) = samples_until_fault(&mut d, enveloped(|t| 0.8 * g.powf(t * F1)), 20_000).unwrap();
        assert!(matches!(f, Fault::Growth { .. }), "{f}");
        // Six lobes of ≥ 16 codes: the first ends ≈ 0.5·T1 in, the sixth ≈ 3·T1 in.
        let t = n as f64 / RATE;
        assert!(t <= 3.5 / F1, "tripped at {t} s");
        // Undriven (Kp 0), the same envelope is not a fault.
        let mut d = detector(RpiFaults::default());
        let codes = enveloped(|t| 0.8 * g.powf(t * F1));
        for k in 1..3000 {
            d.begin_tick(ARMED).unwrap();
            d.observe(codes(k), 512).unwrap();
        }
    }

    #[test]
    fn build_ups_decays_and_steady_responses_do_not_trip() {
        use std::f64::consts::TAU;
        let s = 0.057 * TAU * F1;
        type Envelope = Box<dyn Fn(f64) -> f64>;
        let envelopes: [(&str, Envelope); 5] = [
            // A forced build-up from rest at Kp 120 (ζ ≈ 0.057) and without control (nearly linear).
            ("build-up, damped", Box::new(move |t| 6.0 * (1.0 - (-s * t).exp()))),
            ("build-up, linear", Box::new(|t| (t * F1).min(9.0))),
            ("decay", Box::new(|t| 8.0 * (-0.05 * TAU * F1 * t).exp())),
            ("steady", Box::new(|_| 5.0)),
            // From rest off resonance (0.3 Hz away): forced minus a decaying free part.
            (
                "off-resonance build-up",
                Box::new(move |t| {
                    let e = (-s * t).exp();
                    6.0 * (1.0 - 2.0 * e * (TAU * 0.3 * t).cos() + e * e).max(0.0).sqrt()
                }),
            ),
        ];
        for (name, e) in envelopes {
            let mut d = detector(RpiFaults::default());
            let r = samples_until_fault(&mut d, enveloped(e), 30_000);
            assert_eq!(r, None, "{name}");
        }
    }
}
