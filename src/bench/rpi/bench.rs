//! [`RpiBench`]: the Raspberry Pi bench behind [`Bench`], generic over the
//! SPI bus and the PWM channels so that the same code runs on the hardware
//! and on the mocks.
//!
//! Per tick (the loop calls `begin_tick`, `read`, then `write`):
//!
//! 0. `begin_tick`: the heartbeat GPIO toggles (every tick, while no fault
//!    is latched: its edges keep the external monostable that gates EN
//!    triggered; when the loop stalls or the process dies they stop and the
//!    hardware drops EN within a few milliseconds), the watchdog is fed
//!    (about every 50 ms), and the detectors hear of arming and missed slots.
//! 1. `read` at `t_k`: one `transfer_segments` system call carries the
//!    three MCP3008 frames, both sensors and the liveness input (chip select
//!    raised between the conversions); the codes
//!    are checked ([`super::mcp3008::decode`], the fault detectors) and turned
//!    into sensor volts by [`RpiConversion::reconstruct`] — the very function
//!    the simulated twin runs.
//! 2. The command written after the previous sample is applied now, at
//!    `t_k`: the one-sample delay of the `Bench` contract, the same as the
//!    twin's, so the sampled-loop model and its stability limit hold on the
//!    hardware too (docs/model.md §3).
//! 3. `write`: actuator volts → duty counts by [`RpiConversion::duty_count_for`]
//!    (the driver table inverted, never outside it or above the output
//!    limit, NaN → the safe count), latched for the next sample.
//!
//! The PWM period is set once; afterwards only the pulse width is written,
//! and only when a channel's duty count changes.
//!
//! Safety. "Safe" is the driver table's 0 V duty ([`RpiConversion::safe_count`]:
//! 0 for a driver whose output rises with the duty, the table's top duty for
//! an inverted one), never a literal 0. Every fault (an SPI, PWM, GPIO or
//! watchdog error, a bad frame, a detector, a refused arm) first pulls EN
//! low, then writes the safe duty to both channels, and latches: EN stays
//! low and the heartbeat stopped until the operator arms again. `make_safe`
//! (the loop's disarm) writes the safe duty whatever the cache says; if that
//! fails, EN goes low and the fault latches. `Drop` pulls EN low, writes the
//! safe duty, stops the heartbeat and closes the watchdog with the magic 'V'
//! only if all of that succeeded. Arming is refused while the loop's thread
//! runs without `SCHED_FIFO` and locked memory, unless the bench was opened
//! with `--allow-no-rt`.

use std::sync::{Arc, OnceLock};

use super::faults::{DetectorSetup, Fault, FaultDetector};
use super::io::{AdcBus, EnablePin, FrameSet, HeartbeatPin, PwmOut, Watchdog};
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
    /// Refuse to arm unless `SCHED_FIFO` and `mlockall` took effect on the
    /// loop's thread: what [`super::open`] sets for the hardware (unless
    /// `--allow-no-rt`); `false` from [`RpiConfig::from_profile`] (mocks, replays).
    pub require_rt: bool,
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
            require_rt: false,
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

/// Feed the watchdog about this often, s (its timeout is seconds).
const WATCHDOG_FEED_S: f64 = 0.05;

pub struct RpiBench<A: AdcBus, P: PwmOut> {
    adc: A,
    pwm: [P; 2],
    enable: Option<Box<dyn EnablePin>>,
    heartbeat: Option<Box<dyn HeartbeatPin>>,
    /// The heartbeat's level now.
    beat: bool,
    watchdog: Option<Box<dyn Watchdog>>,
    /// Ticks between watchdog feeds, and since the last one.
    feed_every: u64,
    since_feed: u64,
    /// A fault is latched: EN low, heartbeat stopped, until the next arm.
    latched: bool,
    /// The loop was armed at the last tick.
    armed: bool,
    require_rt: bool,
    /// The duty count of the driver table's 0 V.
    safe_count: u32,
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
    /// Take the devices, set both PWM channels to the safe duty at the
    /// carrier period, then raise the drivers' EN line (if there is one).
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
        let safe_count = config.conversion.safe_count();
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
            heartbeat: None,
            beat: false,
            watchdog: None,
            feed_every: ((WATCHDOG_FEED_S * sample_rate_hz).round() as u64).max(1),
            since_feed: 0,
            latched: false,
            armed: false,
            require_rt: config.require_rt,
            safe_count,
            conv: config.conversion,
            steps: u64::from(config.conversion.pwm_steps()),
            period_ns: config.pwm_period_ns,
            tx,
            rx: [[0; mcp3008::FRAME_LEN]; 3],
            pending: [safe_count; 2],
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
        if let Some(en) = bench.enable.as_mut() {
            // Whatever an earlier run left: drivers off while the PWM is set up.
            en.set_enabled(false)?;
        }
        let safe_ns = bench.pulse_ns(safe_count);
        for p in &mut bench.pwm {
            // Pulse 0 first, in case a pulse left from before is longer than the new
            // period. On a fresh channel (period 0) the kernel refuses any pulse
            // width; that is fine, the write after the period must succeed.
            let _ = p.set_pulse_width_ns(0);
            p.set_period_ns(bench.period_ns)?;
            p.set_pulse_width_ns(safe_ns)?;
            if safe_count == 0 {
                p.disable()?;
            } else {
                // An inverted driver's 0 V needs the duty on the pin.
                p.enable()?;
            }
        }
        bench.pwm_on = [safe_count > 0; 2];
        bench.written = [Some(safe_count); 2];
        if let Some(en) = bench.enable.as_mut() {
            en.set_enabled(true)?;
        }
        Ok(bench)
    }

    /// Toggle `heartbeat` every tick while no fault is latched (the bench
    /// takes it low now).
    pub fn with_heartbeat(mut self, mut heartbeat: Box<dyn HeartbeatPin>) -> Result<Self, BenchError> {
        heartbeat.set_level(false)?;
        self.heartbeat = Some(heartbeat);
        Ok(self)
    }

    /// Feed `watchdog` (already open, so already running) from the loop.
    pub fn with_watchdog(mut self, watchdog: Box<dyn Watchdog>) -> Self {
        self.watchdog = Some(watchdog);
        self
    }

    /// Refuse to arm without `SCHED_FIFO` and locked memory (`true`), or arm anyway.
    pub fn set_require_rt(&mut self, require: bool) {
        self.require_rt = require;
    }

    /// A fault is latched (EN low, heartbeat stopped) until the next arm.
    pub fn fault_latched(&self) -> bool {
        self.latched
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

    /// Both channels to the safe duty (written whatever the cache says):
    /// at count 0 also disabled, above it enabled (an inverted driver's 0 V
    /// needs the duty on the pin). Every step is tried; the first error is
    /// returned.
    fn safe_outputs(&mut self) -> Result<(), BenchError> {
        let safe = self.safe_count;
        self.pending = [safe; 2];
        let width = self.pulse_ns(safe);
        let mut first = None;
        for i in 0..2 {
            self.written[i] = None;
            match self.pwm[i].set_pulse_width_ns(width) {
                Ok(()) => self.written[i] = Some(safe),
                Err(e) => {
                    first.get_or_insert(e);
                }
            }
            let on = safe > 0;
            let r = if on { self.pwm[i].enable() } else { self.pwm[i].disable() };
            match r {
                Ok(()) => self.pwm_on[i] = on,
                Err(e) => {
                    first.get_or_insert(e);
                }
            }
        }
        first.map_or(Ok(()), Err)
    }

    /// EN low (drivers off); `Ok(false)` when there is no EN line.
    fn enable_low(&mut self) -> Result<bool, BenchError> {
        match self.enable.as_mut() {
            Some(en) => en.set_enabled(false).map(|()| true),
            None => Ok(false),
        }
    }

    fn en_device(&self) -> String {
        self.enable.as_ref().map_or_else(|| "EN".to_string(), |e| e.device())
    }

    /// A fault: EN low FIRST, then the safe duty on both outputs, the fault
    /// latched (EN low, heartbeat stopped until the next arm), detectors
    /// restarted, the error passed on with what the safe path achieved.
    #[cold]
    fn fault(&mut self, error: BenchError) -> BenchError {
        self.latched = true;
        self.detector.reset();
        let en = self.enable_low();
        let outputs = self.safe_outputs();
        let en_dev = self.en_device();
        let message = match (en, outputs) {
            (Ok(_), Ok(())) => {
                // The hardware is safe: the watchdog need not reset the Pi
                // while the operator reads the message (re-arming reopens it).
                if let Some(w) = self.watchdog.as_mut() {
                    let _ = w.close_clean();
                }
                return error;
            }
            (Ok(true), Err(z)) => format!(
                "{error}; {en_dev} was pulled low first (the drivers are off), then writing the safe duty to \
                 the outputs failed ({z}): the PWM may still hold its last duty, so EN stays low; do not \
                 re-arm before the PWM is fixed"
            ),
            (Ok(false), Err(z)) => format!(
                "{error}; writing the safe duty to the outputs then failed too ({z}) and there is no EN line: \
                 switch the drivers off by hand (emergency stop)"
            ),
            (Err(e), Ok(())) => format!(
                "{error}; the outputs are at the safe duty, but pulling {en_dev} low failed ({e}): the \
                 heartbeat has stopped, so the monostable drops EN within milliseconds; check the e-stop"
            ),
            (Err(e), Err(z)) => format!(
                "{error}; pulling {en_dev} low failed ({e}) and writing the safe duty failed ({z}): switch the \
                 drivers off by hand (emergency stop); the heartbeat has stopped"
            ),
        };
        BenchError::Device { device: "Raspberry Pi bench".into(), message }
    }

    /// Whether the loop's thread runs with `SCHED_FIFO` and locked memory;
    /// `Err` names what is missing.
    fn rt_in_effect(&self) -> Result<(), String> {
        let report = self.rt_report.get();
        let took = |prefix: &str| {
            report.is_some_and(|r| r.steps.iter().any(|s| s.step.starts_with(prefix) && s.took_effect))
        };
        let detail = |prefix: &str| {
            report
                .and_then(|r| r.steps.iter().find(|s| s.step.starts_with(prefix)))
                .map_or_else(|| "not asked for".to_string(), |s| s.detail.clone())
        };
        let mut missing = Vec::new();
        if !took("SCHED_FIFO") {
            missing.push(format!(
                "SCHED_FIFO ({}; chain.hardware.rt_priority must be 1..=99)",
                detail("SCHED_FIFO")
            ));
        }
        if !took("mlockall") {
            missing.push(format!(
                "locked memory ({}; chain.hardware.rt_lock_memory = true)",
                detail("mlockall")
            ));
        }
        if missing.is_empty() {
            Ok(())
        } else {
            Err(missing.join(" and "))
        }
    }

    /// The operator arms: refused without real-time (unless allowed); a
    /// latched fault is cleared (watchdog reopened, EN high again).
    fn on_arm(&mut self) -> Result<(), BenchError> {
        if self.require_rt {
            if let Err(missing) = self.rt_in_effect() {
                return Err(BenchError::Device {
                    device: "Raspberry Pi bench".into(),
                    message: format!(
                        "arming refused: the control loop runs without {missing}, so its deadlines are not \
                         kept; set up the real-time steps (docs/raspberry-pi.md, Real-time setup) or pass \
                         --allow-no-rt to arm without them"
                    ),
                });
            }
        }
        if self.latched {
            if let Some(w) = self.watchdog.as_mut() {
                w.reopen()?;
            }
            // The outputs must be at the safe duty before EN comes back.
            self.safe_outputs()?;
            if let Some(en) = self.enable.as_mut() {
                en.set_enabled(true)?;
            }
            self.latched = false;
        }
        Ok(())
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
        if ctx.armed && !self.armed {
            if let Err(e) = self.on_arm() {
                // Refused: stay disarmed as far as the bench is concerned.
                return Err(self.fault(e));
            }
        }
        self.armed = ctx.armed;
        if !self.latched {
            if let Some(h) = self.heartbeat.as_mut() {
                self.beat = !self.beat;
                if let Err(e) = h.set_level(self.beat) {
                    return Err(self.fault(e));
                }
            }
            if let Some(w) = self.watchdog.as_mut() {
                self.since_feed += 1;
                if self.since_feed >= self.feed_every {
                    self.since_feed = 0;
                    if let Err(e) = w.feed() {
                        return Err(self.fault(e));
                    }
                }
            }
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
        // Driven: any count but the safe one (an inverted driver's 0 V is its top duty).
        let safe = self.safe_count;
        self.detector.note_drive(self.written.iter().any(|w| w.is_none_or(|c| c != safe)));
        if let Err(f) = self.detector.observe(codes, liveness) {
            self.last_fault = Some(f.clone());
            let e = f.into_bench_error(&self.adc.device());
            return Err(self.fault(e));
        }
        // The command written after the previous sample takes effect at this
        // one; while a fault is latched, only the safe duty.
        let counts = if self.latched { [self.safe_count; 2] } else { self.pending };
        if let Err(e) = self.apply(counts) {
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
        match self.safe_outputs() {
            Ok(()) => Ok(()),
            Err(e) => Err(self.fault(e)),
        }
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
        // Nobody to report to: each step is tried, EN first.
        let en = self.enable_low();
        let outputs = self.safe_outputs();
        if let Some(h) = self.heartbeat.as_mut() {
            let _ = h.set_level(false);
        }
        if let Some(w) = self.watchdog.as_mut() {
            // The magic close only when the bench is safe; otherwise the
            // watchdog stays armed and resets the Pi after its timeout.
            if en.is_ok() && outputs.is_ok() {
                let _ = w.close_clean();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::io::mock::{MockAdc, MockEnablePin, MockPwm};
    use super::*;
    use crate::bench::TickContext;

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
            require_rt: false,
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

    /// An inverted driver (a flyback commanded at its feedback node): its
    /// 0 V is at duty 0.9, so opening, make_safe, a fault and the drop all
    /// leave 0.9 · 50 µs = 45 µs on the pin, enabled — never a literal 0,
    /// which would be full output.
    #[test]
    fn an_inverted_driver_is_safe_at_its_top_duty_on_every_path() {
        let mut chain = profile::RpiChain::paper();
        chain.hardware.driver = Some(profile::RpiDriver {
            configuration: profile::DriverConfiguration::Flyback,
            inverted: true,
            duty: vec![0.1, 0.9],
            volts: vec![350.0, 0.0],
            en_low_volts: 0.0,
            unpowered_volts: 0.0,
        });
        let config = RpiConfig { conversion: RpiConversion::new(&chain).unwrap(), ..config() };
        let (p0, p1, en) = (MockPwm::new(0), MockPwm::new(1), MockEnablePin::new());
        let safe = |p: &MockPwm| {
            let s = p.state();
            s.pulse_width_ns == 45_000 && s.enabled
        };
        let mut b =
            RpiBench::new(MockAdc::new(), [p0.clone(), p1.clone()], Some(Box::new(en.clone())), config)
                .unwrap();
        assert!(safe(&p0) && safe(&p1) && en.is_high(), "opened safe");
        // 175 V: halfway, duty 0.5 → 25 µs.
        b.write(ActuatorCommand { volts: [175.0, 0.0] }).unwrap();
        b.read().unwrap();
        assert_eq!((p0.state().pulse_width_ns, p1.state().pulse_width_ns), (25_000, 45_000));
        b.make_safe().unwrap();
        assert!(safe(&p0) && safe(&p1));
        b.write(ActuatorCommand { volts: [175.0, 175.0] }).unwrap();
        b.read().unwrap();
        // A fault (the converter stops answering): EN low, both back at 45 µs.
        b.adc.state().fail = Some("EIO".into());
        b.read().unwrap_err();
        assert!(safe(&p0) && safe(&p1) && !en.is_high() && b.fault_latched());
        // Latched: a command that still arrives is not applied until the next arm.
        b.adc.state().fail = None;
        b.write(ActuatorCommand { volts: [175.0, 175.0] }).unwrap();
        b.read().unwrap();
        assert!(safe(&p0) && safe(&p1) && !en.is_high());
        b.begin_tick(TickContext { armed: true, missed_slots: 0 }).unwrap();
        assert!(en.is_high() && !b.fault_latched(), "re-armed");
        b.write(ActuatorCommand { volts: [175.0, 175.0] }).unwrap();
        b.read().unwrap();
        assert_eq!(p0.state().pulse_width_ns, 25_000);
        drop(b);
        assert!(safe(&p0) && safe(&p1) && !en.is_high(), "dropped safe");
    }

    /// The GPIO lines fail: a heartbeat write that fails is a fault (EN low
    /// first, the safe duty); an EN line that cannot be pulled low is said
    /// so, and the heartbeat has stopped (the gate drops EN in hardware).
    #[test]
    fn failing_gpio_lines_are_faults_that_say_what_held() {
        use super::super::io::mock::MockPin;
        let (p0, p1, en, hb) = (MockPwm::new(0), MockPwm::new(1), MockEnablePin::new(), MockPin::heartbeat());
        let mut b =
            RpiBench::new(MockAdc::new(), [p0.clone(), p1.clone()], Some(Box::new(en.clone())), config())
                .unwrap()
                .with_heartbeat(Box::new(hb.clone()))
                .unwrap();
        let armed = TickContext { armed: true, missed_slots: 0 };
        for _ in 0..10 {
            b.begin_tick(armed).unwrap();
            b.write(ActuatorCommand { volts: [100.0, 0.0] }).unwrap();
            b.read().unwrap();
        }
        assert_eq!(hb.toggles(), 10);
        assert_eq!(p0.state().pulse_width_ns, 14_300);
        hb.state().fail = Some("GPIO write failed".into());
        let e = b.begin_tick(armed).unwrap_err().to_string();
        assert!(e.contains("GPIO write failed"), "{e}");
        assert!(!en.is_high() && p0.state().pulse_width_ns == 0 && b.fault_latched());
        // Re-armed (the line works again), then EN itself fails at the next fault.
        hb.state().fail = None;
        b.begin_tick(TickContext { armed: false, missed_slots: 0 }).unwrap();
        b.begin_tick(armed).unwrap();
        assert!(en.is_high());
        en.state().fail = Some("EN stuck".into());
        b.adc.state().fail = Some("EIO".into());
        let e = b.read().unwrap_err().to_string();
        assert!(
            e.contains("pulling mock GPIO (EN) low failed (") && e.contains("heartbeat has stopped"),
            "{e}"
        );
        let toggles = hb.toggles();
        b.adc.state().fail = None;
        b.begin_tick(TickContext { armed: false, missed_slots: 0 }).unwrap();
        assert_eq!(hb.toggles(), toggles, "no heartbeat while the fault is latched");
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
