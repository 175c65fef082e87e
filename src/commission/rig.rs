//! [`Rig`]: the bench driven tick by tick by the commissioning, open loop or
//! through a low-gain [`Controller`], on the loop's own timing contract (read
//! at `t_k`, the command written after it applied from `t_{k+1}`), paced by
//! an injected [`Clock`]. Every command is clamped to the rig's low limit
//! before it reaches the bench (which clamps again: the commissioning opens
//! it from a profile whose `actuator_limit_v` is that limit), and the bench
//! is made safe on every error and when the rig is dropped.

use std::time::Duration;

use super::CommissionError;
use crate::bench::chain::RpiConversion;
use crate::bench::{ActuatorCommand, Bench, SensorReading, TickContext};
use crate::control::Clock;

/// NaN and negatives to 0, the rest into `0..=limit`.
fn clamp(v: f64, limit: f64) -> f64 {
    if v.is_nan() {
        0.0
    } else {
        v.clamp(0.0, limit)
    }
}

pub struct Rig<B: Bench, C: Clock> {
    bench: B,
    clock: C,
    period: Duration,
    period_s: f64,
    next: Option<Duration>,
    ticks: u64,
    limit_v: f64,
    conversion: RpiConversion,
    /// A drive is under way (a pulse train, a burst, a closed loop): the
    /// bench's detectors see every tick as armed, zero commands included.
    driving: bool,
}

impl<B: Bench, C: Clock> Rig<B, C> {
    /// A rig at `sample_rate_hz` whose commands never exceed `limit_v`.
    /// `conversion` is the profile's Pi chain (to turn readings back into codes).
    pub fn new(
        bench: B,
        clock: C,
        sample_rate_hz: f64,
        limit_v: f64,
        conversion: RpiConversion,
    ) -> Result<Self, CommissionError> {
        if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
            return Err(CommissionError::Setup(format!("sample rate {sample_rate_hz} Hz: must be > 0")));
        }
        if !(limit_v.is_finite() && limit_v >= 0.0) {
            return Err(CommissionError::Setup(format!("low limit {limit_v} V: must be ≥ 0")));
        }
        let period_s = 1.0 / sample_rate_hz;
        Ok(Self {
            bench,
            clock,
            period: Duration::from_secs_f64(period_s),
            period_s,
            next: None,
            ticks: 0,
            limit_v,
            conversion,
            driving: false,
        })
    }

    /// One tick: wait for the slot, read, then write `command` (clamped to
    /// the low limit; applied from the next sample on). The bench's
    /// detectors see the tick as armed whenever the command is non-zero or
    /// a drive is under way ([`Self::set_driving`]), so that they run on
    /// through the zero half of a pulse train instead of restarting.
    pub fn tick(&mut self, command: ActuatorCommand) -> Result<SensorReading, CommissionError> {
        let now = self.clock.now();
        let mut missed_slots = 0;
        let deadline = match self.next {
            Some(d) if now >= d + self.period => {
                let behind = ((now - d).as_nanos() / self.period.as_nanos().max(1)) as u64;
                missed_slots = behind;
                d + self.period * u32::try_from(behind).unwrap_or(u32::MAX)
            }
            Some(d) => d,
            None => now,
        };
        self.clock.wait_until(deadline);
        self.next = Some(deadline + self.period);
        let volts = command.volts.map(|v| clamp(v, self.limit_v));
        let armed = self.driving || volts.iter().any(|&v| v > 0.0);
        let result = (|| {
            self.bench.begin_tick(TickContext { armed, missed_slots })?;
            let reading = self.bench.read()?;
            self.bench.write(ActuatorCommand { volts })?;
            Ok::<_, crate::bench::BenchError>(reading)
        })();
        self.ticks += 1;
        match result {
            Ok(r) => Ok(r),
            Err(e) => {
                let _ = self.bench.make_safe();
                Err(CommissionError::Bench(e))
            }
        }
    }

    /// `n` ticks at `command`, the readings kept.
    pub fn hold(
        &mut self,
        command: ActuatorCommand,
        n: usize,
    ) -> Result<Vec<SensorReading>, CommissionError> {
        (0..n).map(|_| self.tick(command)).collect()
    }

    /// Both actuators to 0 V now; the drive, if any, is over.
    pub fn safe(&mut self) -> Result<(), CommissionError> {
        self.driving = false;
        self.bench.make_safe().map_err(CommissionError::Bench)
    }

    /// A drive starts (`true`) or ends.
    pub fn set_driving(&mut self, on: bool) {
        self.driving = on;
    }

    /// Before waiting for a person: the next tick starts a new schedule
    /// instead of counting the wait as missed deadlines.
    pub fn pause(&mut self) {
        self.next = None;
    }

    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// Ticks of `seconds`, at least one.
    pub fn ticks_of(&self, seconds: f64) -> usize {
        ((seconds / self.period_s).round() as usize).max(1)
    }

    pub fn limit_v(&self) -> f64 {
        self.limit_v
    }

    pub fn conversion(&self) -> &RpiConversion {
        &self.conversion
    }

    /// The MCP3008 code behind a reading of the Pi chain (the inverse of
    /// [`RpiConversion::reconstruct`]): 0 for 0 V.
    pub fn code_of(&self, reading_v: f64) -> u16 {
        code_of(&self.conversion, reading_v)
    }

    pub fn bench(&self) -> &B {
        &self.bench
    }

    pub fn bench_mut(&mut self) -> &mut B {
        &mut self.bench
    }
}

/// The code whose reconstruction is `reading_v` (nearest code; 0 for a reading ≤ 0).
pub fn code_of(conversion: &RpiConversion, reading_v: f64) -> u16 {
    if reading_v.is_nan() || reading_v <= 0.0 {
        return 0;
    }
    let step = conversion.reconstruct(2) - conversion.reconstruct(1);
    let drop = conversion.reconstruct(1) - step;
    ((reading_v - drop) / step).round().clamp(0.0, 1023.0) as u16
}

impl<B: Bench, C: Clock> Drop for Rig<B, C> {
    fn drop(&mut self) {
        let _ = self.bench.make_safe();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::profile::RpiChain;

    #[test]
    fn codes_come_back_from_readings() {
        let c = RpiConversion::new(&RpiChain::paper()).unwrap();
        for code in [0u16, 1, 2, 245, 1022, 1023] {
            assert_eq!(code_of(&c, c.reconstruct(code)), code);
        }
        // 0.609765625 V is code 1 by hand (0.6 + 5/1024/0.5).
        assert_eq!(code_of(&c, 0.609_765_625), 1);
        assert_eq!(code_of(&c, f64::NAN), 0);
        assert_eq!(code_of(&c, -2.0), 0);
    }
}
