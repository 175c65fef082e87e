//! Loop statistics with bounded memory: tick count, achieved rate, period
//! jitter percentiles, missed deadlines and dropped telemetry frames.
//!
//! Jitter is `|interval between consecutive tick starts − nominal period|`,
//! kept in a fixed log-linear histogram (32 sub-buckets per power of two of
//! nanoseconds, 1920 buckets, about 15 kB): a percentile is exact to within
//! 1/32 (3 %) of its value, whatever the run length. The maximum is exact.
//! A missed deadline is a period slot in which no sample was taken because
//! the loop had fallen a whole period or more behind (the runner skips it).

use std::time::Duration;

use serde::Serialize;

const SUB_BITS: u32 = 5;
const SUB: usize = 1 << SUB_BITS;
const BUCKETS: usize = (64 - SUB_BITS as usize + 1) * SUB;

/// Fixed-size histogram of nanosecond values.
#[derive(Debug, Clone)]
pub struct Histogram {
    counts: Box<[u64; BUCKETS]>,
    total: u64,
    max: u64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self { counts: Box::new([0; BUCKETS]), total: 0, max: 0 }
    }
}

fn bucket_of(v: u64) -> usize {
    if v < SUB as u64 {
        v as usize
    } else {
        let e = 63 - v.leading_zeros();
        let sub = (v >> (e - SUB_BITS)) as usize - SUB;
        (e - SUB_BITS + 1) as usize * SUB + sub
    }
}

/// Lowest value and width of a bucket.
fn bucket_range(b: usize) -> (u64, u64) {
    if b < SUB {
        (b as u64, 1)
    } else {
        let e = (b / SUB) as u32 + SUB_BITS - 1;
        let shift = e - SUB_BITS;
        (((SUB + b % SUB) as u64) << shift, 1 << shift)
    }
}

impl Histogram {
    #[inline]
    pub fn record(&mut self, v: u64) {
        self.counts[bucket_of(v)] += 1;
        self.total += 1;
        self.max = self.max.max(v);
    }

    /// `n` values of `v` at once.
    #[inline]
    pub fn record_n(&mut self, v: u64, n: u64) {
        if n > 0 {
            self.counts[bucket_of(v)] += n;
            self.total += n;
            self.max = self.max.max(v);
        }
    }

    pub fn count(&self) -> u64 {
        self.total
    }

    pub fn max(&self) -> u64 {
        self.max
    }

    /// The `q` quantile (0..=1): middle of the bucket holding it, never above the maximum.
    pub fn quantile(&self, q: f64) -> u64 {
        if self.total == 0 {
            return 0;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.total as f64).ceil() as u64).max(1);
        let mut seen = 0;
        for (b, &c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                let (lo, width) = bucket_range(b);
                return (lo + (width - 1) / 2).min(self.max);
            }
        }
        self.max
    }

    pub fn clear(&mut self) {
        self.counts.fill(0);
        self.total = 0;
        self.max = 0;
    }
}

/// Running statistics of one loop.
#[derive(Debug, Clone)]
pub struct LoopStats {
    period_ns: u64,
    jitter: Histogram,
    ticks: u64,
    missed_deadlines: u64,
    dropped_frames: u64,
    first_start: Option<Duration>,
    last_start: Option<Duration>,
}

/// What the UI shows and the headless report records.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct LoopStatsSnapshot {
    pub ticks: u64,
    pub nominal_rate_hz: f64,
    /// Ticks per second of clock time between the first and the last tick.
    pub achieved_rate_hz: f64,
    pub jitter_p50_us: f64,
    pub jitter_p95_us: f64,
    pub jitter_p99_us: f64,
    pub jitter_max_us: f64,
    pub missed_deadlines: u64,
    pub dropped_frames: u64,
}

impl LoopStats {
    pub fn new(period: Duration) -> Self {
        Self {
            period_ns: period.as_nanos() as u64,
            jitter: Histogram::default(),
            ticks: 0,
            missed_deadlines: 0,
            dropped_frames: 0,
            first_start: None,
            last_start: None,
        }
    }

    /// A tick started at `start` (clock time).
    #[inline]
    pub fn record_tick(&mut self, start: Duration) {
        if let Some(last) = self.last_start {
            let interval = start.saturating_sub(last).as_nanos() as u64;
            self.jitter.record(interval.abs_diff(self.period_ns));
        } else {
            self.first_start = Some(start);
        }
        self.last_start = Some(start);
        self.ticks += 1;
    }

    /// A tick started at `start`, one period after the one before (if
    /// any): [`Self::record_tick`] without measuring the interval; the
    /// one-slot case of [`Self::record_on_slots`].
    #[inline]
    pub fn record_on_slot(&mut self, start: Duration) {
        self.record_on_slots(start, 1);
    }

    /// `n` ticks started on consecutive slots, the first at `first` and
    /// each one period after the one before (the one before `first` too, if
    /// any tick has been recorded): what `n` calls of [`Self::record_tick`]
    /// would record, at once.
    #[inline]
    pub fn record_on_slots(&mut self, first: Duration, n: u64) {
        if n == 0 {
            return;
        }
        let mut zeros = n;
        if self.last_start.is_none() {
            self.first_start = Some(first);
            zeros -= 1;
        }
        if let Some(last) = self.last_start {
            debug_assert_eq!(
                first.saturating_sub(last).as_nanos() as u64,
                self.period_ns,
                "not the next slot"
            );
        }
        self.jitter.record_n(0, zeros);
        let last = first + Duration::from_nanos(self.period_ns.saturating_mul(n - 1));
        self.last_start = Some(last);
        self.ticks += n;
    }

    pub fn record_missed(&mut self, slots: u64) {
        self.missed_deadlines += slots;
    }

    pub fn record_dropped_frame(&mut self) {
        self.dropped_frames += 1;
    }

    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    pub fn dropped_frames(&self) -> u64 {
        self.dropped_frames
    }

    pub fn missed_deadlines(&self) -> u64 {
        self.missed_deadlines
    }

    pub fn snapshot(&self) -> LoopStatsSnapshot {
        let us = |ns: u64| ns as f64 / 1e3;
        let achieved_rate_hz = match (self.first_start, self.last_start) {
            (Some(a), Some(b)) if b > a => (self.ticks - 1) as f64 / (b - a).as_secs_f64(),
            _ => 0.0,
        };
        LoopStatsSnapshot {
            ticks: self.ticks,
            nominal_rate_hz: 1e9 / self.period_ns as f64,
            achieved_rate_hz,
            jitter_p50_us: us(self.jitter.quantile(0.50)),
            jitter_p95_us: us(self.jitter.quantile(0.95)),
            jitter_p99_us: us(self.jitter.quantile(0.99)),
            jitter_max_us: us(self.jitter.max()),
            missed_deadlines: self.missed_deadlines,
            dropped_frames: self.dropped_frames,
        }
    }

    pub fn reset(&mut self) {
        *self = Self::new(Duration::from_nanos(self.period_ns));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buckets_cover_every_value_in_order() {
        for v in [0u64, 1, 31, 32, 33, 63, 64, 65, 1000, 123_456_789, u64::MAX] {
            let (lo, w) = bucket_range(bucket_of(v));
            assert!(lo <= v && v - lo < w, "{v} in [{lo}, {lo}+{w})");
        }
        assert_eq!(bucket_of(u64::MAX), BUCKETS - 1);
        let mut prev = 0;
        for v in (0..100_000u64).step_by(7) {
            let b = bucket_of(v);
            assert!(b >= prev);
            prev = b;
        }
    }

    #[test]
    fn quantiles_of_a_uniform_ramp() {
        let mut h = Histogram::default();
        // 1..=10000 µs in ns: p50 = 5000 µs, p95 = 9500 µs, p99 = 9900 µs, within 1/32.
        for us in 1..=10_000u64 {
            h.record(us * 1000);
        }
        for (q, expect) in [(0.5, 5.0e6), (0.95, 9.5e6), (0.99, 9.9e6)] {
            let got = h.quantile(q) as f64;
            assert!((got / expect - 1.0).abs() < 1.0 / 32.0, "q{q}: {got} vs {expect}");
        }
        assert_eq!(h.max(), 10_000_000);
        assert_eq!(h.quantile(1.0), 10_000_000);
    }

    #[test]
    fn jitter_and_rate_from_tick_starts() {
        let mut s = LoopStats::new(Duration::from_millis(1));
        // Starts at 0, 1.0, 2.1, 3.0 ms: intervals 1.0, 1.1, 0.9 → jitter 0, 100, 100 µs.
        for us in [0u64, 1000, 2100, 3000] {
            s.record_tick(Duration::from_micros(us));
        }
        let snap = s.snapshot();
        assert_eq!(snap.ticks, 4);
        assert!((snap.achieved_rate_hz - 1000.0).abs() < 1e-9);
        assert!((snap.jitter_max_us - 100.0).abs() < 1e-9);
        // p50 of {0, 100, 100} µs is 100 µs, to bucket precision.
        assert!((snap.jitter_p50_us / 100.0 - 1.0).abs() < 1.0 / 32.0);
    }

    #[test]
    fn ticks_on_slots_at_once_are_the_same_as_one_by_one() {
        let period = Duration::from_nanos(666_667);
        let at = |k: u64| Duration::from_micros(250) + Duration::from_nanos(666_667 * k);
        // One by one: a first tick, 9 on their slots, a late one (+40 µs), 5 more on slots after it.
        let mut one = LoopStats::new(period);
        let mut batch = LoopStats::new(period);
        for k in 0..10 {
            one.record_tick(at(k));
        }
        batch.record_on_slots(at(0), 10);
        let late = at(10) + Duration::from_micros(40);
        one.record_tick(late);
        batch.record_tick(late);
        for k in 1..=5 {
            one.record_tick(late + Duration::from_nanos(666_667 * k));
        }
        batch.record_on_slots(late + period, 4);
        batch.record_on_slot(late + 5 * period);
        batch.record_on_slots(late, 0);
        let (a, b) = (one.snapshot(), batch.snapshot());
        assert_eq!(a, b);
        assert_eq!(b.ticks, 16);
        // 14 intervals of exactly one period and one of 40 µs more: p50 0, max 40 µs.
        assert_eq!(b.jitter_p50_us, 0.0);
        assert_eq!(b.jitter_max_us, 40.0);
        assert_eq!(one.jitter.count(), 15);
        assert_eq!(batch.jitter.count(), 15);
        assert_eq!(one.first_start, batch.first_start);
        assert_eq!(one.last_start, batch.last_start);
    }

    #[test]
    fn a_first_tick_on_its_slot_is_a_first_tick() {
        // Three ticks 1 ms apart, the first one too recorded on its slot:
        // two intervals of exactly a period, rate 1000 Hz, jitter 0.
        let ms = Duration::from_millis;
        let mut by_time = LoopStats::new(ms(1));
        let mut on_slots = LoopStats::new(ms(1));
        for k in 5..8 {
            by_time.record_tick(ms(k));
            on_slots.record_on_slot(ms(k));
        }
        assert_eq!(by_time.snapshot(), on_slots.snapshot());
        assert_eq!(on_slots.jitter.count(), 2);
        assert_eq!(on_slots.first_start, Some(ms(5)));
        assert_eq!(on_slots.last_start, Some(ms(7)));
        assert!((on_slots.snapshot().achieved_rate_hz - 1000.0).abs() < 1e-9);
    }
}
