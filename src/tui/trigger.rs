//! The end of an external motion (the operator's shaker, the robot), found
//! from the sensor envelope while a settling measurement waits armed as a
//! trigger on a real bench.
//!
//! The envelope is the largest |reading| over consecutive blocks of
//! `block_s` (two periods of the first mode: every block holds a whole
//! period of a response at or above half its frequency). The motion has
//! ended when the envelope, after having been driven to at least
//! `min_level` (twice the settling band: below that there is nothing to
//! settle), either
//!
//! - **decays as a free decay does**: [`FALLING_BLOCKS`] blocks in a row
//!   each lower than the one before by at least [`MIN_DROP`], and the last
//!   under [`BELOW_MAX`] of the largest block since arming. A steady forced
//!   response keeps its block peaks within noise of each other, and a lightly
//!   damped mode left free loses `1 − e^{−2ζ·2π}` per two periods (7 % at
//!   ζ = 0.0058, bench_shaker's free decay): well above the 2 % floor; or
//! - **collapses**: one block under [`COLLAPSED`] of the largest (a motion
//!   that ends with the vibration damped, or an abrupt stop).
//!
//! The detection time is the end of the block that satisfied the rule, so it
//! comes [`FALLING_BLOCKS`] to five blocks (1.7 to 2.8 s at 3.59 Hz) after
//! the motion ends; the manual "stopped now" key is immediate.

/// Consecutive falling blocks of a free decay.
pub const FALLING_BLOCKS: usize = 3;
/// Smallest relative drop from one block to the next that counts as falling.
pub const MIN_DROP: f64 = 0.02;
/// A free decay is only taken once the envelope is under this fraction of its largest block.
pub const BELOW_MAX: f64 = 0.9;
/// One block under this fraction of the largest means the motion has ended.
pub const COLLAPSED: f64 = 0.5;

/// Watches block peaks of a non-negative envelope signal.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionEnd {
    block_s: f64,
    min_level: f64,
    block_start: Option<f64>,
    block_peak: f64,
    previous: Option<f64>,
    max_block: f64,
    falling: usize,
    fired: Option<f64>,
}

/// Why the detector fired.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detected {
    /// End of the block that satisfied the rule, s.
    pub time_s: f64,
    /// The largest block peak since arming, and the last one.
    pub driven: f64,
    pub now: f64,
}

impl MotionEnd {
    /// Blocks of `block_s` (> 0); the motion must first drive the envelope to `min_level` (> 0).
    pub fn new(block_s: f64, min_level: f64) -> Option<Self> {
        (block_s.is_finite() && block_s > 0.0 && min_level.is_finite() && min_level > 0.0).then_some(Self {
            block_s,
            min_level,
            block_start: None,
            block_peak: 0.0,
            previous: None,
            max_block: 0.0,
            falling: 0,
            fired: None,
        })
    }

    /// Blocks of two periods of `frequency_hz`, driven level twice `band`.
    pub fn for_mode(frequency_hz: f64, band: f64) -> Option<Self> {
        Self::new(2.0 / frequency_hz, 2.0 * band)
    }

    pub fn block_s(&self) -> f64 {
        self.block_s
    }

    /// The largest block peak since arming.
    pub fn driven_level(&self) -> f64 {
        self.max_block
    }

    /// One sample `|v|` at time `t`; `Some` once, at the end of the block
    /// that shows the motion has ended. A non-finite sample is skipped.
    pub fn push(&mut self, t: f64, v: f64) -> Option<Detected> {
        if self.fired.is_some() || !(t.is_finite() && v.is_finite()) {
            return None;
        }
        let start = *self.block_start.get_or_insert(t);
        if t < start + self.block_s {
            self.block_peak = self.block_peak.max(v.abs());
            return None;
        }
        // The block [start, start + block_s) is complete.
        let peak = self.block_peak;
        self.block_start = Some(start + self.block_s * ((t - start) / self.block_s).floor());
        self.block_peak = v.abs();
        self.max_block = self.max_block.max(peak);
        self.falling = match self.previous {
            Some(p) if peak < p * (1.0 - MIN_DROP) => self.falling + 1,
            _ => 0,
        };
        self.previous = Some(peak);
        if self.max_block < self.min_level {
            return None;
        }
        let decayed = self.falling >= FALLING_BLOCKS && peak < BELOW_MAX * self.max_block;
        let collapsed = peak < COLLAPSED * self.max_block;
        if decayed || collapsed {
            let time_s = self.block_start.unwrap_or(t);
            self.fired = Some(time_s);
            return Some(Detected { time_s, driven: self.max_block, now: peak });
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    const F: f64 = 3.59;
    const RATE: f64 = 500.0;

    /// A deterministic standard normal (LCG + Box–Muller).
    struct Noise(u64);
    impl Noise {
        fn uniform(&mut self) -> f64 {
            self.0 = self.0.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }
        fn normal(&mut self) -> f64 {
            let (a, b) = (self.uniform(), self.uniform());
            (-2.0 * a.ln()).sqrt() * (TAU * b).cos()
        }
    }

    /// Run `signal(t)` through a detector for `seconds` at 500 Hz.
    fn run(d: &mut MotionEnd, seconds: f64, mut signal: impl FnMut(f64) -> f64) -> Option<Detected> {
        let n = (seconds * RATE) as usize;
        (0..n).find_map(|k| {
            let t = k as f64 / RATE;
            d.push(t, signal(t).abs())
        })
    }

    /// Driven at amplitude 1 V until `stop`, then a free decay of the mode at ζ.
    fn driven_then_free(t: f64, stop: f64, zeta: f64) -> f64 {
        let w = TAU * F;
        if t < stop {
            (w * t).sin()
        } else {
            (-zeta * w * (t - stop)).exp() * (w * t).sin()
        }
    }

    #[test]
    fn a_free_decay_after_a_steady_drive_is_found_within_five_blocks() {
        // Block 2/3.59 = 0.557 s. At ζ = 0.0058 a block loses
        // 1 − exp(−0.0058·2π·3.59·0.557) = 7.0 %: three falling blocks after
        // the stop at 20 s, the third at 0.930³ = 0.80 of the driven level
        // (< 0.9). The block holding the stop still peaks near 1 and the
        // next one may have lost under 2 %: detection at the 3rd to 5th block
        // boundary after the stop (20 + 5·0.557 = 22.79 s at the latest).
        let mut d = MotionEnd::for_mode(F, 0.1).expect("detector");
        let block = d.block_s();
        let hit = run(&mut d, 60.0, |t| driven_then_free(t, 20.0, 0.0058)).expect("detected");
        assert!(hit.time_s > 20.0 + 2.0 * block && hit.time_s <= 20.0 + 5.0 * block + 1e-9, "{hit:?}");
        assert!((hit.driven - 1.0).abs() < 1e-3, "{hit:?}");
        assert!(hit.now < 0.9 && hit.now > 0.7, "{hit:?}");
    }

    #[test]
    fn the_same_with_noise_on_the_reading() {
        // 1 % noise (σ = 0.01 V): block peaks of the steady drive vary by a
        // few σ, far under the 2 % step, and the decay's 7 % per block stays.
        let mut n = Noise(7);
        let mut d = MotionEnd::for_mode(F, 0.1).expect("detector");
        let block = d.block_s();
        let hit =
            run(&mut d, 60.0, |t| driven_then_free(t, 20.0, 0.0058) + 0.01 * n.normal()).expect("found");
        assert!(hit.time_s > 20.0 && hit.time_s <= 20.0 + 5.0 * block, "{hit:?}");
    }

    #[test]
    fn a_steady_drive_with_noise_never_fires() {
        let mut n = Noise(11);
        let mut d = MotionEnd::for_mode(F, 0.1).expect("detector");
        assert_eq!(run(&mut d, 120.0, |t| (TAU * F * t).sin() + 0.01 * n.normal()), None);
        // A drive that slowly grows (a shaker ramping up) does not either.
        let mut d = MotionEnd::for_mode(F, 0.1).expect("detector");
        assert_eq!(run(&mut d, 60.0, |t| (0.2 + t / 60.0) * (TAU * F * t).sin()), None);
    }

    #[test]
    fn noise_alone_never_fires() {
        // σ = 0.02 V under a 0.1 V band: peaks near 3σ = 0.06 V, below the
        // 0.2 V driven level, whatever their ups and downs.
        let mut n = Noise(3);
        let mut d = MotionEnd::for_mode(F, 0.1).expect("detector");
        assert_eq!(run(&mut d, 120.0, |_| 0.02 * n.normal()), None);
    }

    #[test]
    fn an_abrupt_collapse_fires_at_the_first_block_after_it() {
        // Amplitude 1 V, then 0.2 V from 30 s (a motion ending with the beam
        // damped): the first whole block after 30 s is at 0.2 < 0.5.
        let mut d = MotionEnd::for_mode(F, 0.1).expect("detector");
        let block = d.block_s();
        let hit =
            run(&mut d, 60.0, |t| if t < 30.0 { 1.0 } else { 0.2 } * (TAU * F * t).sin()).expect("found");
        assert!(hit.time_s > 30.0 && hit.time_s <= 30.0 + 2.0 * block + 1e-9, "{hit:?}");
        assert!((hit.now - 0.2).abs() < 1e-3, "{hit:?}");
    }

    #[test]
    fn it_fires_once_and_refuses_bad_parameters() {
        let mut d = MotionEnd::for_mode(F, 0.1).expect("detector");
        assert!(run(&mut d, 40.0, |t| if t < 10.0 { 1.0 } else { 0.0 } * (TAU * F * t).sin()).is_some());
        assert_eq!(run(&mut d, 40.0, |t| (TAU * F * t).sin()), None, "once only");
        assert!(MotionEnd::new(0.0, 1.0).is_none());
        assert!(MotionEnd::new(1.0, f64::NAN).is_none());
    }
}
