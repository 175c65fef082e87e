//! The Raspberry Pi bench: the MCP3008 over SPI (`/dev/spidevB.S`), two
//! hardware PWM channels into the DRV2700 drivers, an optional GPIO on their
//! EN pins, a real-time control thread. See `docs/raspberry-pi.md` for the
//! wiring and the set-up of the Pi.
//!
//! - [`mcp3008`]: the conversion frame, pure and tested bit by bit;
//! - [`io`]: our small device traits, their rppal implementations (the only
//!   code here that calls rppal) and the mocks the tests and benchmarks use;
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
pub use io::{AdcBus, EnablePin, PwmOut, RppalAdc, RppalEnablePin, RppalPwm};
pub use rt::{RtOptions, RtReport};

use crate::bench::BenchError;
use crate::profile::{Chain, Profile};

/// The bench on real hardware.
pub type HardwareBench = RpiBench<RppalAdc, RppalPwm>;

/// Open the Raspberry Pi bench a profile describes (`[chain] kind = "rpi"`
/// and its `[chain.hardware]`). Every device that cannot be opened is named
/// with what to enable; nothing is touched on a machine without SPI (the PWM
/// is then only looked for, not exported).
pub fn open(profile: &Profile) -> Result<HardwareBench, BenchError> {
    let config = RpiConfig::from_profile(profile)?;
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
            match RppalPwm::open(h.pwm_chip, ch) {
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
    let enable: Option<Box<dyn EnablePin>> = match (h.enable_gpio, failures.is_empty()) {
        (Some(g), true) => match RppalEnablePin::open(g) {
            Ok(p) => Some(Box::new(p)),
            Err(e) => {
                failures.push(e.to_string());
                None
            }
        },
        _ => None,
    };
    let (Some(adc), Ok([p0, p1]), true) = (adc, <[RppalPwm; 2]>::try_from(pwm), failures.is_empty()) else {
        return Err(BenchError::Device {
            device: "Raspberry Pi bench".into(),
            message: format!("cannot open the hardware:\n  {}", failures.join("\n  ")),
        });
    };
    RpiBench::new(adc, [p0, p1], enable, config)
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
