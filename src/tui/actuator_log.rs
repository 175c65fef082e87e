//! A bench wrapper that records, in a small text file, every time the
//! actuators are made safe and, when the bench is let go of, the last
//! actuator command it received: the way a test (or an operator after an
//! SSH drop) checks that the bench was left at 0 V. Per tick it only keeps
//! the last command in memory; the file is written on `make_safe`, on base
//! motion changes, on the first non-zero command after each `make_safe` and
//! on drop, one line each, unbuffered.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::Path;

use crate::bench::{ActuatorCommand, BaseMotion, Bench, BenchError, PlantTruth, SensorReading};

pub struct LoggedBench<B: Bench> {
    inner: B,
    log: File,
    last: ActuatorCommand,
    /// A non-zero command was written since the last `make_safe`.
    driving: bool,
}

impl<B: Bench> LoggedBench<B> {
    /// Log to a new file at `path`; an existing file is never overwritten.
    pub fn create(inner: B, path: &Path) -> std::io::Result<Self> {
        let log = OpenOptions::new().write(true).create_new(true).open(path)?;
        Ok(Self::to_file(inner, log))
    }

    /// Log to `log`, a file just created new (the binary checks and creates
    /// it with [`crate::report::NewFile`]).
    pub fn to_file(inner: B, log: File) -> Self {
        let mut b = Self { inner, log, last: ActuatorCommand::SAFE, driving: false };
        b.line(&format!("start: {}", b.inner.describe()));
        b
    }

    fn line(&mut self, text: &str) {
        // Nothing to report to from inside the loop: a failed log line is lost.
        let _ = self.log.write_all(format!("{text}\n").as_bytes());
    }

    fn volts(c: ActuatorCommand) -> String {
        format!("[{}, {}] V", c.volts[0], c.volts[1])
    }
}

impl<B: Bench> Bench for LoggedBench<B> {
    #[inline]
    fn read(&mut self) -> Result<SensorReading, BenchError> {
        self.inner.read()
    }

    #[inline]
    fn write(&mut self, command: ActuatorCommand) -> Result<(), BenchError> {
        self.last = command;
        if !self.driving && command.volts.iter().any(|v| *v != 0.0) {
            // Once per arming: the first non-zero command.
            self.driving = true;
            self.line(&format!("driving: first non-zero command {}", Self::volts(command)));
        }
        self.inner.write(command)
    }

    fn make_safe(&mut self) -> Result<(), BenchError> {
        let before = self.last;
        let r = self.inner.make_safe();
        if r.is_ok() {
            self.last = ActuatorCommand::SAFE;
            self.driving = false;
        }
        let outcome = match &r {
            Ok(()) => "actuators at 0 V".to_string(),
            Err(e) => format!("FAILED: {e}"),
        };
        self.line(&format!("make_safe: {outcome} (last command before: {})", Self::volts(before)));
        r
    }

    fn set_base_motion(&mut self, motion: Option<Box<dyn BaseMotion>>) -> Result<(), BenchError> {
        let what = if motion.is_some() { "base motion started" } else { "base stopped" };
        let r = self.inner.set_base_motion(motion);
        self.line(what);
        r
    }

    fn truth(&self) -> Option<PlantTruth> {
        self.inner.truth()
    }

    fn relative_tip_bound_at_rest_m(&self) -> Option<f64> {
        self.inner.relative_tip_bound_at_rest_m()
    }

    fn describe(&self) -> String {
        self.inner.describe()
    }
}

impl<B: Bench> Drop for LoggedBench<B> {
    fn drop(&mut self) {
        let last = Self::volts(self.last);
        self.line(&format!("end: last actuator command {last}"));
    }
}
