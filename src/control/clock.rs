//! The loop's clock, injected so that the same loop runs in simulated time
//! (headless runs: a 25 s settling test takes milliseconds and gives the same
//! answer every run) or in wall time (the real bench, or the simulated bench
//! paced for the UI).
//!
//! Deadlines are absolute (time since the clock's start), so a late tick does
//! not shift every later one: the loop keeps its long-term rate.

use std::time::{Duration, Instant};

pub trait Clock: Send {
    /// Whether waiting is exact: `wait_until(d)` leaves the time at exactly
    /// `max(now, d)`, and only waiting moves it. Every tick of a loop on such
    /// a clock starts on its slot (no jitter, no missed deadline), so the
    /// loop may count its ticks and bring the clock and its statistics up to
    /// date once at the end of a procedure (`ControlLoop::run_procedure`)
    /// instead of in `Duration`s every tick.
    const EXACT: bool = false;

    /// Time since the clock started.
    fn now(&self) -> Duration;
    /// Return at `deadline` (immediately if it has passed).
    fn wait_until(&mut self, deadline: Duration);
}

/// Simulated time: waiting jumps straight to the deadline.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SimClock {
    now: Duration,
}

impl SimClock {
    pub fn new() -> Self {
        Self::default()
    }

    /// Move time on by hand (e.g. to model work that takes time in a test).
    pub fn advance(&mut self, by: Duration) {
        self.now += by;
    }
}

impl Clock for SimClock {
    // `advance` needs the clock by value or `&mut`, which a loop owning it never hands out.
    const EXACT: bool = true;

    #[inline]
    fn now(&self) -> Duration {
        self.now
    }

    #[inline]
    fn wait_until(&mut self, deadline: Duration) {
        self.now = self.now.max(deadline);
    }
}

/// Wall time on the monotonic clock (`CLOCK_MONOTONIC`, what `Instant`
/// reads on Linux). Waiting sleeps to the absolute deadline with
/// `clock_nanosleep(TIMER_ABSTIME)`: no drift from computing a relative
/// sleep. The wake-up latency left is the kernel's (tens of µs on a Pi with
/// `SCHED_FIFO`; some hundreds of µs at p99 on a shared virtual machine; see
/// `benches/README.md`).
///
/// Spin margin ([`WallClock::with_spin`], off by default). On a host that
/// is not real-time the clock can sleep only to `deadline − margin` and
/// spin (`std::hint::spin_loop`, reading the clock) the rest of the way: a
/// late wake-up then costs nothing as long as it is later by less than the
/// margin, at the price of a core busy for `margin` of every period. Never
/// with `SCHED_FIFO` (the Raspberry Pi bench): the kernel's real-time
/// throttling stops a spinning `SCHED_FIFO` thread for about 50 ms of every
/// second, and the spin takes a core from everything else. The sleep never
/// aims past the deadline, and a deadline already passed returns at once.
#[derive(Debug, Clone, Copy)]
pub struct WallClock<T: TimeSource = Monotonic> {
    source: T,
    start: Duration,
    spin: Duration,
}

/// What a [`WallClock`] reads and how it sleeps: the system's monotonic
/// clock ([`Monotonic`]), or a simulated one in tests of the waiting logic.
/// Times are absolute, on the source's own origin.
pub trait TimeSource: Send {
    fn now(&self) -> Duration;
    /// Sleep until `t` (at once if it has passed); it may return late.
    fn sleep_until(&mut self, t: Duration);
}

/// The system's `CLOCK_MONOTONIC`, slept on with `clock_nanosleep`.
#[derive(Debug, Clone, Copy, Default)]
pub struct Monotonic;

/// The monotonic clock now, as a duration since its (arbitrary) origin.
fn monotonic() -> Duration {
    use nix::time::{clock_gettime, ClockId};
    match clock_gettime(ClockId::CLOCK_MONOTONIC) {
        Ok(ts) => Duration::from(ts),
        // CLOCK_MONOTONIC cannot fail on Linux; should it, `Instant` reads the same clock.
        Err(_) => {
            static ORIGIN: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
            ORIGIN.get_or_init(Instant::now).elapsed()
        }
    }
}

impl TimeSource for Monotonic {
    #[inline]
    fn now(&self) -> Duration {
        monotonic()
    }

    fn sleep_until(&mut self, t: Duration) {
        use nix::errno::Errno;
        use nix::sys::time::TimeSpec;
        use nix::time::{clock_nanosleep, ClockId, ClockNanosleepFlags};
        let target = TimeSpec::from_duration(t);
        loop {
            match clock_nanosleep(ClockId::CLOCK_MONOTONIC, ClockNanosleepFlags::TIMER_ABSTIME, &target) {
                Ok(_) => break,
                // A signal woke us early: sleep again to the same absolute time.
                Err(Errno::EINTR) => continue,
                // Not expected on Linux; a relative sleep to the deadline instead.
                Err(_) => {
                    let now = monotonic();
                    if t > now {
                        std::thread::sleep(t - now);
                    }
                    break;
                }
            }
        }
    }
}

/// A spin margin that is not shorter than the loop's period.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "a spin margin of {margin_us} µs is not shorter than the period ({period_us:.1} µs at {rate_hz} Hz): \
     give 0 (off) up to {max_us} µs"
)]
pub struct SpinMarginError {
    pub margin_us: u64,
    pub period_us: f64,
    pub rate_hz: f64,
    /// The longest accepted margin, whole µs below the period.
    pub max_us: u64,
}

/// Check a spin margin of `margin_us` against the loop's rate: it must be
/// shorter than one period (a margin of a whole period would spin all the
/// time and never sleep).
pub fn spin_margin(margin_us: u64, rate_hz: f64) -> Result<Duration, SpinMarginError> {
    let period_us = 1e6 / rate_hz;
    // Whole µs strictly below the period.
    let max_us = (period_us.ceil() as u64).saturating_sub(1);
    if rate_hz.is_finite() && rate_hz > 0.0 && margin_us <= max_us {
        Ok(Duration::from_micros(margin_us))
    } else {
        Err(SpinMarginError { margin_us, period_us, rate_hz, max_us })
    }
}

impl WallClock {
    /// Sleeping to each deadline, no spin.
    pub fn new() -> Self {
        Self::with_source(Monotonic, Duration::ZERO)
    }

    /// Sleep to `deadline − margin`, then spin to the deadline (see the type's
    /// documentation; check the margin against the period with [`spin_margin`]).
    pub fn with_spin(margin: Duration) -> Self {
        Self::with_source(Monotonic, margin)
    }
}

impl Default for WallClock {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: TimeSource> WallClock<T> {
    /// A wall clock on any time source, started now.
    pub fn with_source(source: T, spin: Duration) -> Self {
        let start = source.now();
        Self { source, start, spin }
    }

    /// The spin margin (zero: off).
    pub fn spin(&self) -> Duration {
        self.spin
    }
}

impl<T: TimeSource> Clock for WallClock<T> {
    fn now(&self) -> Duration {
        self.source.now().saturating_sub(self.start)
    }

    fn wait_until(&mut self, deadline: Duration) {
        let target = self.start + deadline;
        let now = self.source.now();
        if now >= target {
            return;
        }
        if self.spin.is_zero() {
            self.source.sleep_until(target);
            return;
        }
        // Never aims past the deadline; a margin longer than the time left
        // (clamped at now) is all spin.
        let wake = target.saturating_sub(self.spin);
        if wake > now {
            self.source.sleep_until(wake);
        }
        while self.source.now() < target {
            std::hint::spin_loop();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sim_clock_jumps_and_never_goes_back() {
        let mut c = SimClock::new();
        c.wait_until(Duration::from_millis(5));
        assert_eq!(c.now(), Duration::from_millis(5));
        c.wait_until(Duration::from_millis(2));
        assert_eq!(c.now(), Duration::from_millis(5));
        c.advance(Duration::from_micros(10));
        assert_eq!(c.now(), Duration::from_micros(5010));
    }

    /// Simulated time for the waiting logic: each reading advances it by
    /// `read_cost` (the spin's cost per turn), each sleep wakes `latency`
    /// after its target (the host's wake-up latency) and is recorded.
    struct FakeTime {
        now: std::cell::Cell<Duration>,
        read_cost: Duration,
        latency: Duration,
        sleeps: Vec<Duration>,
    }

    impl FakeTime {
        fn new(start: Duration, read_cost: Duration, latency: Duration) -> Self {
            Self { now: std::cell::Cell::new(start), read_cost, latency, sleeps: Vec::new() }
        }
    }

    impl TimeSource for FakeTime {
        fn now(&self) -> Duration {
            let t = self.now.get();
            self.now.set(t + self.read_cost);
            t
        }
        fn sleep_until(&mut self, t: Duration) {
            self.sleeps.push(t);
            self.now.set(self.now.get().max(t) + self.latency);
        }
    }

    const US: Duration = Duration::from_micros(1);

    fn fake(latency_us: u32, spin_us: u32) -> WallClock<FakeTime> {
        // An origin far from zero, so that absolute and relative times differ.
        WallClock::with_source(
            FakeTime::new(Duration::from_secs(100), Duration::ZERO, latency_us * US),
            spin_us * US,
        )
    }

    #[test]
    fn without_a_margin_the_clock_sleeps_to_the_deadline_and_is_late_by_the_latency() {
        let mut c = fake(150, 0);
        c.wait_until(667 * US);
        assert_eq!(c.source.sleeps, [Duration::from_secs(100) + 667 * US]);
        assert_eq!(c.now(), (667 + 150) * US);
    }

    #[test]
    fn with_a_margin_it_sleeps_to_deadline_minus_margin_then_spins_to_the_deadline() {
        let mut c = fake(150, 300);
        c.source.read_cost = US;
        c.wait_until(667 * US);
        // Slept to 367 µs, woke at 517 µs, spun to 667 µs: on time to a reading.
        assert_eq!(c.source.sleeps, [Duration::from_secs(100) + 367 * US]);
        let t = c.now();
        assert!(t >= 667 * US && t <= 669 * US, "{t:?}");
        // A later deadline: the same again, with absolute deadlines.
        c.wait_until(1334 * US);
        assert_eq!(c.source.sleeps[1], Duration::from_secs(100) + 1034 * US);
        assert!(c.now() >= 1334 * US && c.now() <= 1336 * US, "{:?}", c.now());
    }

    #[test]
    fn a_wake_up_later_than_the_margin_is_late_but_the_sleep_never_aims_past_the_deadline() {
        let mut c = fake(400, 300);
        c.wait_until(667 * US);
        assert_eq!(c.source.sleeps, [Duration::from_secs(100) + 367 * US]);
        // Woke at 767 µs: 100 µs late (the margin covers 300 of the 400 µs), no spin.
        assert_eq!(c.now(), 767 * US);
    }

    #[test]
    fn a_margin_longer_than_the_time_left_spins_without_sleeping() {
        let mut c = fake(150, 300);
        c.source.read_cost = US;
        c.source.now.set(Duration::from_secs(100) + 500 * US);
        c.wait_until(667 * US);
        assert!(c.source.sleeps.is_empty());
        assert!(c.now() >= 667 * US && c.now() <= 669 * US);
        // A deadline at the clock's origin minus nothing: no sleep target below
        // the origin either (saturating), and a passed deadline returns at once.
        let before = c.now();
        c.wait_until(Duration::ZERO);
        c.wait_until(10 * US);
        assert!(c.source.sleeps.is_empty());
        assert!(c.now() <= before + 4 * US);
    }

    #[test]
    fn sleep_targets_never_pass_the_deadline_for_any_margin() {
        for spin_us in [0, 1, 50, 299, 666] {
            let mut c = fake(37, spin_us);
            c.source.read_cost = 3 * US;
            for k in 1..200u32 {
                let deadline = k * 667 * US;
                c.wait_until(deadline);
                let last = c.source.sleeps.last().copied().unwrap_or_default();
                assert!(last <= Duration::from_secs(100) + deadline, "spin {spin_us}, tick {k}");
                assert!(c.now() >= deadline, "spin {spin_us}, tick {k}: returned early");
            }
        }
    }

    #[test]
    fn the_margin_must_be_shorter_than_one_period() {
        // 1500 Hz: 666.7 µs, so 666 µs is the longest margin.
        assert_eq!(spin_margin(0, 1500.0), Ok(Duration::ZERO));
        assert_eq!(spin_margin(666, 1500.0), Ok(666 * US));
        let e = spin_margin(667, 1500.0).unwrap_err();
        assert_eq!(e.max_us, 666);
        assert!(e.to_string().contains("666.7 µs at 1500 Hz"), "{e}");
        // 10 kHz: exactly 100 µs, so 99 µs.
        assert_eq!(spin_margin(99, 10_000.0), Ok(99 * US));
        assert!(spin_margin(100, 10_000.0).is_err());
        assert!(spin_margin(1, f64::NAN).is_err());
    }

    #[test]
    fn wall_clock_does_not_return_early() {
        let mut c = WallClock::new();
        let deadline = c.now() + Duration::from_millis(2);
        c.wait_until(deadline);
        // Only the lower bound: the machine is shared, so no upper bound here.
        assert!(c.now() >= deadline);
        // A deadline already past returns at once, and time never goes back.
        let before = c.now();
        c.wait_until(Duration::ZERO);
        assert!(c.now() >= before);
    }

    #[test]
    fn wall_clock_reads_the_same_clock_as_instant() {
        // Both are CLOCK_MONOTONIC: an interval measured by each agrees.
        let mut c = WallClock::new();
        let t0 = Instant::now();
        let c0 = c.now();
        c.wait_until(c0 + Duration::from_millis(3));
        let by_clock = c.now() - c0;
        let by_instant = t0.elapsed();
        assert!(by_clock >= Duration::from_millis(3));
        // The two readings bracket each other: the clock's interval lies inside Instant's.
        assert!(by_instant + Duration::from_micros(1) >= by_clock, "{by_instant:?} vs {by_clock:?}");
    }
}
