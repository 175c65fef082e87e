//! The Raspberry Pi bench: the MCP3008 over SPI (`/dev/spidevB.S`), two
//! hardware PWM channels into the DRV2700 drivers, a GPIO on their EN pins,
//! a heartbeat GPIO for the external monostable that gates EN, optionally
//! `/dev/watchdog`, a real-time control thread. See `docs/raspberry-pi.md`
//! for the wiring and the set-up of the Pi.
//!
//! - [`mcp3008`]: the conversion frame, pure and tested bit by bit;
//! - [`io`]: our small device traits, their implementations (rppal for SPI
//!   and GPIO, our own sysfs PWM, the watchdog device) and the mocks the
//!   tests and benchmarks use;
//! - [`bench`]: [`RpiBench`], the [`crate::bench::Bench`] on top, reusing
//!   [`crate::bench::chain::RpiConversion`] for codes, volts and duties;
//! - [`faults`]: frozen and never-zero channels, rest noise, implausible
//!   readings, the liveness input, missed deadlines, a growing oscillation;
//! - [`replay`]: recorded codes through the bench's own logic (`avc-tui replay`);
//! - [`rt`]: `SCHED_FIFO`, `mlockall`, core pinning, each reported.

pub mod bench;
pub mod faults;
pub mod io;
pub mod mcp3008;
pub mod replay;
pub mod rt;

use std::path::Path;

pub use bench::{RpiBench, RpiConfig, RtHandle};
pub use faults::{DetectorSetup, Fault, FaultDetector};
pub use io::{
    AdcBus, DevWatchdog, EnablePin, HeartbeatPin, PwmOut, RppalAdc, RppalEnablePin, RppalHeartbeatPin,
    SysfsPwm, Watchdog,
};
pub use rt::{RtOptions, RtReport};

use crate::bench::BenchError;
use crate::profile::{Chain, Profile};

/// The bench on real hardware.
pub type HardwareBench = RpiBench<RppalAdc, SysfsPwm>;

/// How to open the hardware bench.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct OpenOptions {
    /// Arm even when the loop's thread has no `SCHED_FIFO` or locked memory
    /// (`--allow-no-rt`): deadlines are then not kept.
    pub allow_no_rt: bool,
}

/// What `--backend rpi` needs in `[chain.hardware]` before any device is
/// touched: the EN line, the heartbeat and the measured driver table.
pub fn check_required(profile: &Profile) -> Result<(), BenchError> {
    let Chain::Rpi(r) = &profile.chain else { return Ok(()) };
    let h = &r.hardware;
    let mut missing = Vec::new();
    if h.enable_gpio.is_none() {
        missing.push(
            "chain.hardware.enable_gpio (the BCM GPIO on both DRV2700 EN pins, through the heartbeat gate and \
             the e-stop: e.g. 17): the software pulls EN low first on every fault",
        );
    }
    if h.heartbeat_gpio.is_none() {
        missing.push(
            "chain.hardware.heartbeat_gpio (the BCM GPIO the loop toggles every tick for the monostable that \
             gates EN: e.g. 27): without it nothing switches the drivers off when the process dies",
        );
    }
    if h.driver.is_none() {
        missing.push(
            "[chain.hardware.driver] (the drivers' configuration and their measured duty → volts table): the \
             software's safe command is the duty the table says gives 0 V",
        );
    }
    if missing.is_empty() {
        Ok(())
    } else {
        Err(BenchError::Device {
            device: "Raspberry Pi bench".into(),
            message: format!(
                "profile {} cannot drive the hardware; [chain.hardware] needs:\n  {}\n(docs/raspberry-pi.md: \
                 wiring, the heartbeat gate and measuring the driver; the shipped bench_shaker has them)",
                profile.name,
                missing.join("\n  ")
            ),
        })
    }
}

/// Open the Raspberry Pi bench a profile describes (`[chain] kind = "rpi"`
/// and its `[chain.hardware]`), with the defaults of [`OpenOptions`].
pub fn open(profile: &Profile) -> Result<HardwareBench, BenchError> {
    open_with(profile, OpenOptions::default())
}

/// Open the Raspberry Pi bench. The profile must name EN, the heartbeat and
/// the driver table ([`check_required`]); every device that cannot be
/// opened is named with what to enable; nothing is touched on a machine
/// without SPI (the PWM is then only looked for, not exported).
pub fn open_with(profile: &Profile, options: OpenOptions) -> Result<HardwareBench, BenchError> {
    let mut config = RpiConfig::from_profile(profile)?;
    check_required(profile)?;
    config.require_rt = !options.allow_no_rt;
    let Chain::Rpi(r) = &profile.chain else {
        unreachable!("RpiConfig::from_profile accepts only the rpi chain")
    };
    let h = &r.hardware;
    let clock_hz = r.spi_clock_hz.round() as u32;
    let mut failures: Vec<String> = Vec::new();
    let adc = match RppalAdc::open(h.spi_bus, h.spi_cs, clock_hz) {
        Ok(a) => Some(a),
        Err(e) => {
            failures.push(e.to_string());
            None
        }
    };
    let mut pwm = Vec::new();
    if adc.is_some() {
        for &ch in &h.pwm_channels {
            match SysfsPwm::open(h.pwm_chip, ch) {
                Ok(p) => pwm.push(p),
                Err(e) => failures.push(e.to_string()),
            }
        }
    } else {
        let chip = io::pwmchip_path(h.pwm_chip);
        if !Path::new(&chip).exists() {
            failures.push(format!("{chip}: not present; {}", io::PWM_HELP));
        }
    }
    let mut enable: Option<Box<dyn EnablePin>> = None;
    let mut heartbeat: Option<Box<dyn HeartbeatPin>> = None;
    let mut watchdog: Option<Box<dyn Watchdog>> = None;
    if failures.is_empty() {
        if let Some(g) = h.enable_gpio {
            match RppalEnablePin::open(g) {
                Ok(p) => enable = Some(Box::new(p)),
                Err(e) => failures.push(e.to_string()),
            }
        }
        if let Some(g) = h.heartbeat_gpio {
            match RppalHeartbeatPin::open(g) {
                Ok(p) => heartbeat = Some(Box::new(p)),
                Err(e) => failures.push(e.to_string()),
            }
        }
    }
    if failures.is_empty() {
        // Last: once open, the watchdog runs and must be fed.
        if let Some(path) = &h.watchdog_device {
            match DevWatchdog::open(path) {
                Ok(w) => watchdog = Some(Box::new(w)),
                Err(e) => failures.push(e.to_string()),
            }
        }
    }
    let (Some(adc), Ok([p0, p1]), true) = (adc, <[SysfsPwm; 2]>::try_from(pwm), failures.is_empty()) else {
        if let Some(mut w) = watchdog {
            let _ = w.close_clean();
        }
        return Err(BenchError::Device {
            device: "Raspberry Pi bench".into(),
            message: format!("cannot open the hardware:\n  {}", failures.join("\n  ")),
        });
    };
    let mut bench = match RpiBench::new(adc, [p0, p1], enable, config) {
        Ok(b) => b,
        Err(e) => {
            if let Some(mut w) = watchdog {
                let _ = w.close_clean();
            }
            return Err(e);
        }
    };
    if let Some(hb) = heartbeat {
        bench = bench.with_heartbeat(hb)?;
    }
    if let Some(w) = watchdog {
        bench = bench.with_watchdog(w);
    }
    Ok(bench)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn send_and_static<T: Send + 'static>() {}

    #[test]
    fn the_hardware_bench_can_go_onto_the_control_thread() {
        // `ControlLoop::spawn` needs `Bench + Send + 'static`: checked at compile time.
        send_and_static::<HardwareBench>();
        send_and_static::<RpiBench<io::mock::MockAdc, io::mock::MockPwm>>();
    }
}
