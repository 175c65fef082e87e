//! The loop's clock, injected so that the same loop runs in simulated time
//! (headless runs: a 25 s settling test takes milliseconds and gives the same
//! answer every run) or in wall time (the real bench, or the simulated bench
//! paced for the UI).
//!
//! Deadlines are absolute (time since the clock's start), so a late tick does
//! not shift every later one: the loop keeps its long-term rate.

use std::time::{Duration, Instant};

pub trait Clock: Send {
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
    #[inline]
    fn now(&self) -> Duration {
        self.now
    }

    #[inline]
    fn wait_until(&mut self, deadline: Duration) {
        self.now = self.now.max(deadline);
    }
}

/// Wall time from a monotonic `Instant`: sleep until shortly before the
/// deadline, then spin for the rest, because `thread::sleep` overshoots by
/// tens of microseconds to milliseconds depending on the kernel.
#[derive(Debug, Clone, Copy)]
pub struct WallClock {
    start: Instant,
    spin: Duration,
}

/// The default spin: the last 100 µs before a deadline.
pub const DEFAULT_SPIN: Duration = Duration::from_micros(100);

impl WallClock {
    pub fn new() -> Self {
        Self::with_spin(DEFAULT_SPIN)
    }

    /// A clock that spins for the last `spin` before each deadline (0: sleep only).
    pub fn with_spin(spin: Duration) -> Self {
        Self { start: Instant::now(), spin }
    }
}

impl Default for WallClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for WallClock {
    fn now(&self) -> Duration {
        self.start.elapsed()
    }

    fn wait_until(&mut self, deadline: Duration) {
        let now = self.now();
        if deadline <= now {
            return;
        }
        let remaining = deadline - now;
        if remaining > self.spin {
            std::thread::sleep(remaining - self.spin);
        }
        while self.now() < deadline {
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

    #[test]
    fn wall_clock_does_not_return_early() {
        let mut c = WallClock::new();
        let deadline = c.now() + Duration::from_millis(2);
        c.wait_until(deadline);
        // Only the lower bound: the machine is shared, so no upper bound here.
        assert!(c.now() >= deadline);
    }
}
