//! [`RpiBench`]: the Raspberry Pi bench behind [`Bench`], generic over the
//! SPI bus and the PWM channels so that the same code runs on rppal and on
//! the mocks.
//!
//! Per tick (the loop calls `begin_tick`, `read`, then `write`):
//!
//! 1. `read` at `t_k`: one `transfer_segments` system call carries the
//!    three MCP3008 frames, both sensors and the liveness input (chip select
//!    raised between the conversions); the codes are checked ([`super::mcp3008::decode`], the fault detectors) and turned
//!    into sensor volts by [`RpiConversion::reconstruct`] — the very function
//!    the simulated twin runs.
//! 2. The command written after the previous sample is applied now, at
//!    `t_k`: the one-sample delay of the `Bench` contract, the same as the
//!    twin's, so the sampled-loop model and its stability limit hold on the
//!    hardware too (docs/model.md §3).
//! 3. `write`: actuator volts → duty counts by [`RpiConversion::duty_count_for`]
//!    (nearest PWM level, never above the output limit, NaN → 0), latched
//!    for the next sample.
//!
//! The PWM period is set once; afterwards only the pulse width is written,
//! and only when a channel's duty count changes (each write is a sysfs file
//! write on the Pi).
//!
//! Safety: every fault (an SPI or PWM error, a bad frame, a detector) zeroes
//! both outputs at once, before the error reaches the loop (which then
//! disarms and calls `make_safe`). `make_safe` writes a 0 pulse width to both
//! channels whatever the cache says and disables them. `Drop` does the same
//! and then pulls the drivers' EN line low.

use std::sync::{Arc, OnceLock};

use super::faults::{DetectorSetup, Fault, FaultDetector};
use super::io::{AdcBus, EnablePin, FrameSet, PwmOut};
use super::mcp3008;
use super::rt::{self, RtOptions, RtReport};
use crate::bench::chain::{Conversion, RpiConversion, SignalChain};
use crate::bench::{ActuatorCommand, BaseMotion, Bench, BenchError, SensorReading, TickContext};
use crate::profile::{self, RpiFaults};

/// Everything the bench needs from a profile.
#[derive(Debug, Clone, PartialEq)]
pub struct RpiConfig {
    /// The chain's conversions, output held to the controller's limit.
    pub conversion: RpiConversion,
    /// MCP3008 input of sensor channel 0 and of sensor channel 1.
    pub adc_channels: [u8; 2],
    pub pwm_period_ns: u64,
    pub sample_rate_hz: f64,
    pub faults: RpiFaults,
    /// The first mode, Hz: the detectors' bounds follow its period.
    pub first_mode_hz: f64,
    /// The liveness input, converted every tick after the sensors.
    pub liveness: profile::Liveness,
    /// Real-time setup of the thread that runs the loop (`None`: none).
    pub rt: Option<RtOptions>,
    /// For `describe`.
    pub label: String,
}

fn config_error(message: String) -> BenchError {
    BenchError::Device { device: "Raspberry Pi bench".into(), message }
}

impl RpiConfig {
    /// The configuration of a profile whose chain is `kind = "rpi"`.
    pub fn from_profile(p: &profile::Profile) -> Result<Self, BenchError> {
        let profile::Chain::Rpi(r) = &p.chain else {
            return Err(config_error(format!(
                "the hardware backend drives the Raspberry Pi chain; profile {} has [chain] kind = \"{}\": \
                 use a profile with kind = \"rpi\" (e.g. bench_shaker) or --backend sim",
                p.name,
                p.chain.kind_name()
            )));
        };
        let chain = SignalChain::for_profile(&p.chain, &p.controller)?;
        chain.check_rate(p.controller.sample_rate_hz)?;
        let Conversion::Rpi(conversion) = *chain.conversion() else {
            return Err(config_error("the Raspberry Pi chain did not build its conversions".into()));
        };
        let h = &r.hardware;
        let Some(liveness) = h.liveness.clone() else {
            return Err(config_error(
                "chain.hardware.liveness: missing; the hardware backend converts a spare MCP3008 input tied to a \
                 known voltage on every tick, to tell an open MISO (every input 0) from a link at rest (only \
                 the sensors 0). Wire a divider from VREF to a spare input and add \
                 `[chain.hardware.liveness]` with `adc_channel = 7`, `code = 512` (two equal resistors) and \
                 `tolerance_codes = 16` (docs/raspberry-pi.md, \"Faults\")"
                    .into(),
            ));
        };
        let first_mode_hz = first_mode_hz(p)?;
        let f = h.pwm_frequency_hz;
        if !(f.is_finite() && f > 0.0) {
            return Err(config_error(format!("chain.hardware.pwm_frequency_hz = {f}: must be > 0")));
        }
        let pwm_period_ns = (1e9 / f).round() as u64;
        if pwm_period_ns < u64::from(r.pwm_steps) {
            return Err(config_error(format!(
                "chain.hardware.pwm_frequency_hz = {f}: a period of {pwm_period_ns} ns cannot hold {} steps",
                r.pwm_steps
            )));
        }
        let label = format!(
            "Raspberry Pi bench (MCP3008 on /dev/spidev{}.{} inputs {:?} at {:.3} MHz, PWM pwmchip{} channels {:?} \
             at {} Hz, {} Hz loop)",
            h.spi_bus,
            h.spi_cs,
            h.adc_channels,
            r.spi_clock_hz / 1e6,
            h.pwm_chip,
            h.pwm_channels,
            f,
            p.controller.sample_rate_hz
        );
        Ok(Self {
            conversion,
            adc_channels: h.adc_channels,
            pwm_period_ns,
            sample_rate_hz: p.controller.sample_rate_hz,
            faults: r.faults.clone(),
            first_mode_hz,
            liveness,
            rt: Some(RtOptions::from_hardware(h)),
            label,
        })
    }
}

/// The profile's first mode, Hz: `calibration.first_mode_hz`, or the model's.
pub fn first_mode_hz(p: &profile::Profile) -> Result<f64, BenchError> {
    if let Some(f) = p.calibration.as_ref().and_then(|c| c.first_mode_hz) {
        return Ok(f);
    }
    let model = crate::model::build::build_model(p).map_err(|e| config_error(format!("the model: {e}")))?;
    model.modes.first().map(|m| m.frequency_hz).ok_or_else(|| config_error("the model has no mode".into()))
}

/// Where the real-time report appears once the loop's thread has run its setup.
pub type RtHandle = Arc<OnceLock<RtReport>>;

pub struct RpiBench<A: AdcBus, P: PwmOut> {
    adc: A,
    pwm: [P; 2],
    enable: Option<Box<dyn EnablePin>>,
    conv: RpiConversion,
    steps: u64,
    period_ns: u64,
    tx: FrameSet,
    rx: FrameSet,
    /// Duty counts written since the last read, applied at the next.
    pending: [u32; 2],
    /// Counts on the channels now (`None`: unknown, write it).
    written: [Option<u32>; 2],
    pwm_on: [bool; 2],
    detector: FaultDetector,
    last_codes: [u16; 2],
    last_liveness: u16,
    last_fault: Option<Fault>,
    rt: Option<RtOptions>,
    rt_report: RtHandle,
    label: String,
}

impl<A: AdcBus, P: PwmOut> RpiBench<A, P> {
    /// Take the devices, set both PWM channels to 0 at the carrier period,
    /// then raise the drivers' EN line (if there is one).
    pub fn new(
        adc: A,
        pwm: [P; 2],
        enable: Option<Box<dyn EnablePin>>,
        config: RpiConfig,
    ) -> Result<Self, BenchError> {
        let frame = |ch: u8| {
            mcp3008::encode_single_ended(ch)
                .map_err(|e| config_error(format!("chain.hardware.adc_channels: {e}")))
        };
        let tx = [
            frame(config.adc_channels[0])?,
            frame(config.adc_channels[1])?,
            mcp3008::encode_single_ended(config.liveness.adc_channel)
                .map_err(|e| config_error(format!("chain.hardware.liveness.adc_channel: {e}")))?,
        ];
        let sample_rate_hz = config.sample_rate_hz;
        if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
            return Err(config_error(format!("sample rate {sample_rate_hz} Hz: must be a positive number")));
        }
        let f1 = config.first_mode_hz;
        if !(f1.is_finite() && f1 > 0.0) {
            return Err(config_error(format!("first mode {f1} Hz: must be a positive number")));
        }
        let detector = FaultDetector::new(&DetectorSetup {
            faults: config.faults.clone(),
            sample_rate_hz,
            first_mode_hz: f1,
            conversion: config.conversion,
            liveness: Some(config.liveness.clone()),
        });
        let mut bench = Self {
            adc,
            pwm,
            enable,
            conv: config.conversion,
            steps: u64::from(config.conversion.pwm_steps()),
            period_ns: config.pwm_period_ns,
            tx,
            rx: [[0; mcp3008::FRAME_LEN]; 3],
            pending: [0; 2],
            written: [None; 2],
            pwm_on: [false; 2],
            detector,
            last_codes: [0; 2],
            last_liveness: 0,
            last_fault: None,
            rt: config.rt,
            rt_report: Arc::default(),
            label: config.label,
        };
        for p in &mut bench.pwm {
            // Pulse 0 first, in case a pulse left from before is longer than the new
            // period. On a fresh channel (period 0) the kernel refuses any pulse
            // width; that is fine, the write after the period must succeed.
            let _ = p.set_pulse_width_ns(0);
            p.set_period_ns(bench.period_ns)?;
            p.set_pulse_width_ns(0)?;
            p.disable()?;
        }
        bench.written = [Some(0); 2];
        if let Some(en) = bench.enable.as_mut() {
            en.set_enabled(true)?;
        }
        Ok(bench)
    }

    /// Pulse width of a duty count, ns (`count ≤ steps`, so never above the period).
    #[inline]
    fn pulse_ns(&self, count: u32) -> u64 {
        (u64::from(count) * self.period_ns + self.steps / 2) / self.steps
    }

    #[inline]
    fn apply(&mut self, counts: [u32; 2]) -> Result<(), BenchError> {
        for (i, &count) in counts.iter().enumerate() {
            if self.written[i] != Some(count) {
                // Unknown until the write succeeds.
                self.written[i] = None;
                let width = self.pulse_ns(count);
                self.pwm[i].set_pulse_width_ns(width)?;
                self.written[i] = Some(count);
            }
            if count > 0 && !self.pwm_on[i] {
                self.pwm[i].enable()?;
                self.pwm_on[i] = true;
            }
        }
        Ok(())
    }

    /// Both channels to a 0 pulse width (written whatever the cache says)
    /// and disabled; every step is tried. The first error is returned.
    fn zero_outputs(&mut self) -> Result<(), BenchError> {
        self.pending = [0; 2];
        let mut first = None;
        for i in 0..2 {
            self.written[i] = None;
            match self.pwm[i].set_pulse_width_ns(0) {
                Ok(()) => self.written[i] = Some(0),
                Err(e) => {
                    first.get_or_insert(e);
                }
            }
            match self.pwm[i].disable() {
                Ok(()) => self.pwm_on[i] = false,
                Err(e) => {
                    first.get_or_insert(e);
                }
            }
        }
        first.map_or(Ok(()), Err)
    }

    /// A fault: outputs to 0 at once, detectors restarted, the error passed on
    /// (with a word if even zeroing failed).
    #[cold]
    fn fault(&mut self, error: BenchError) -> BenchError {
        self.detector.reset();
        match self.zero_outputs() {
            Ok(()) => error,
            Err(z) => BenchError::Device {
                device: "Raspberry Pi bench".into(),
                message: format!(
                    "{error}; zeroing the outputs then failed too ({z}): switch the drivers off by hand \
                     (emergency stop on the DRV2700 EN line)"
                ),
            },
        }
    }

    /// The codes of the latest sample (sensor channel 0, sensor channel 1).
    pub fn last_codes(&self) -> [u16; 2] {
        self.last_codes
    }

    /// The code of the liveness input at the latest sample.
    pub fn last_liveness_code(&self) -> u16 {
        self.last_liveness
    }

    /// The latest fault a detector raised (kept until the next one).
    pub fn last_fault(&self) -> Option<&Fault> {
        self.last_fault.as_ref()
    }

    /// The detectors (their bounds, for reports).
    pub fn detector(&self) -> &FaultDetector {
        &self.detector
    }

    pub fn conversion(&self) -> &RpiConversion {
        &self.conv
    }

    pub fn pwm_period_ns(&self) -> u64 {
        self.period_ns
    }

    /// The real-time report, filled in by the loop's thread at its first tick.
    pub fn rt_handle(&self) -> RtHandle {
        Arc::clone(&self.rt_report)
    }
}

impl<A: AdcBus, P: PwmOut> Bench for RpiBench<A, P> {
    #[inline]
    fn begin_tick(&mut self, ctx: TickContext) -> Result<(), BenchError> {
        if let Some(opts) = self.rt.take() {
            // The first tick runs on the loop's own thread: set it up there.
            let _ = self.rt_report.set(rt::setup_current_thread(&opts));
        }
        match self.detector.begin_tick(ctx) {
            Ok(()) => Ok(()),
            Err(f) => {
                self.last_fault = Some(f.clone());
                let e = f.into_bench_error("control loop");
                Err(self.fault(e))
            }
        }
    }

    #[inline]
    fn read(&mut self) -> Result<SensorReading, BenchError> {
        if let Err(e) = self.adc.transfer(&self.tx, &mut self.rx) {
            return Err(self.fault(e));
        }
        let decoded =
            [mcp3008::decode(&self.rx[0]), mcp3008::decode(&self.rx[1]), mcp3008::decode(&self.rx[2])];
        let (codes, liveness) = match decoded {
            [Ok(a), Ok(b), Ok(l)] => ([a, b], l),
            [Err(e), _, _] | [_, Err(e), _] | [_, _, Err(e)] => {
                let e = BenchError::Device { device: self.adc.device(), message: e.to_string() };
                return Err(self.fault(e));
            }
        };
        self.last_codes = codes;
        self.last_liveness = liveness;
        // The command held over the period that ends at this sample.
        self.detector.note_drive(self.written.iter().any(|w| w.map_or(true, |c| c > 0)));
        if let Err(f) = self.detector.observe(codes, liveness) {
            self.last_fault = Some(f.clone());
            let e = f.into_bench_error(&self.adc.device());
            return Err(self.fault(e));
        }
        // The command written after the previous sample takes effect at this one.
        if let Err(e) = self.apply(self.pending) {
            return Err(self.fault(e));
        }
        Ok(SensorReading { volts: [self.conv.reconstruct(codes[0]), self.conv.reconstruct(codes[1])] })
    }

    #[inline]
    fn write(&mut self, command: ActuatorCommand) -> Result<(), BenchError> {
        self.pending =
            [self.conv.duty_count_for(command.volts[0]), self.conv.duty_count_for(command.volts[1])];
        Ok(())
    }

    fn make_safe(&mut self) -> Result<(), BenchError> {
        self.detector.reset();
        self.zero_outputs()
    }

    fn set_base_motion(&mut self, motion: Option<Box<dyn BaseMotion>>) -> Result<(), BenchError> {
        match motion {
            // Stopping is always fine: this program never moves the base.
            None => Ok(()),
            Some(_) => Err(BenchError::Unsupported(
                "move the base: on the hardware bench the shaker (or the robot) has its own controller; \
                 start the excitation there",
            )),
        }
    }

    fn describe(&self) -> String {
        self.label.clone()
    }
}

impl<A: AdcBus, P: PwmOut> Drop for RpiBench<A, P> {
    fn drop(&mut self) {
        // Nobody to report to: each step is tried.
        let _ = self.zero_outputs();
        if let Some(en) = self.enable.as_mut() {
            let _ = en.set_enabled(false);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::io::mock::{MockAdc, MockEnablePin, MockPwm};
    use super::*;

    fn config() -> RpiConfig {
        let chain = profile::RpiChain::paper();
        RpiConfig {
            conversion: RpiConversion::new(&chain).unwrap(),
            adc_channels: [2, 5],
            pwm_period_ns: 50_000,
            sample_rate_hz: 1000.0,
            faults: RpiFaults::default(),
            first_mode_hz: 3.59,
            liveness: profile::Liveness { adc_channel: 7, code: 512, tolerance_codes: 16 },
            rt: None,
            label: "test".into(),
        }
    }

    #[test]
    fn pulse_widths_for_known_voltages() {
        let (adc, p0, p1) = (MockAdc::new(), MockPwm::new(0), MockPwm::new(1));
        let mut b = RpiBench::new(adc, [p0.clone(), p1.clone()], None, config()).unwrap();
        assert_eq!(p0.state().period_ns, 50_000);
        // 100 V → 286 counts of 1000 (RpiConversion's hand numbers) → 0.286 · 50 µs = 14 300 ns.
        // 10 V → 10/0.349998 = 28.57 → 29 counts → 1450 ns.
        b.write(ActuatorCommand { volts: [100.0, 10.0] }).unwrap();
        // Latched: nothing on the outputs until the next sample.
        assert_eq!(p0.state().pulse_width_ns, 0);
        b.read().unwrap();
        assert_eq!(p0.state().pulse_width_ns, 14_300);
        assert_eq!(p1.state().pulse_width_ns, 1_450);
        assert!(p0.state().enabled && p1.state().enabled);
    }

    #[test]
    fn enable_line_up_while_open_down_after_drop() {
        let en = MockEnablePin::new();
        let b = RpiBench::new(
            MockAdc::new(),
            [MockPwm::new(0), MockPwm::new(1)],
            Some(Box::new(en.clone())),
            config(),
        )
        .unwrap();
        assert!(en.is_high());
        drop(b);
        assert!(!en.is_high());
    }
}
