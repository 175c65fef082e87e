//! The three pieces of Pi hardware the bench touches, behind small traits of
//! our own so that everything above them runs against mocks off a Pi
//! (rppal offers none): the SPI bus to the MCP3008 ([`AdcBus`]), one
//! hardware PWM channel per DRV2700 input ([`PwmOut`]) and the optional
//! GPIO on the drivers' EN pins ([`EnablePin`]). The rppal implementations
//! ([`RppalAdc`], [`RppalPwm`], [`RppalEnablePin`]) are the only code that
//! calls rppal; [`mock`] holds the test doubles.

use super::mcp3008::FRAME_LEN;
use crate::bench::BenchError;

/// Three MCP3008 frames in one bus transaction: sensor channel 0, sensor
/// channel 1 and the liveness input (`[chain.hardware.liveness]`).
pub type FrameSet = [[u8; FRAME_LEN]; 3];

/// The SPI bus of the MCP3008.
pub trait AdcBus: Send {
    /// Send the three frames and receive their answers in one system call,
    /// chip select raised between the conversions (each frame is one
    /// conversion: the MCP3008 samples anew after CS goes low again).
    fn transfer(&mut self, tx: &FrameSet, rx: &mut FrameSet) -> Result<(), BenchError>;
    /// The device, for messages: `/dev/spidev0.0`.
    fn device(&self) -> String;
}

/// One PWM channel. Times are whole nanoseconds, as the sysfs interface takes them.
pub trait PwmOut: Send {
    fn set_period_ns(&mut self, period_ns: u64) -> Result<(), BenchError>;
    fn set_pulse_width_ns(&mut self, width_ns: u64) -> Result<(), BenchError>;
    fn enable(&mut self) -> Result<(), BenchError>;
    fn disable(&mut self) -> Result<(), BenchError>;
    /// The device, for messages: `/sys/class/pwm/pwmchip0/pwm0`.
    fn device(&self) -> String;
}

/// The GPIO wired to the DRV2700 EN pins (high: drivers on).
pub trait EnablePin: Send {
    fn set_enabled(&mut self, on: bool) -> Result<(), BenchError>;
    fn device(&self) -> String;
}

fn device_error(device: &str, what: &str, err: impl std::fmt::Display, check: &str) -> BenchError {
    BenchError::Device { device: device.to_string(), message: format!("{what}: {err}; {check}") }
}

/// What to enable when `/dev/spidevB.S` cannot be opened.
pub const SPI_HELP: &str =
    "enable SPI on the Pi (`sudo raspi-config nonint do_spi 0`, or `dtparam=spi=on` in \
     /boot/firmware/config.txt, then reboot) and run as a user in the `spi` group (`sudo adduser $USER spi`, \
     then log in again)";
/// What to enable when the PWM chip or channel cannot be opened.
pub const PWM_HELP: &str =
    "add `dtoverlay=pwm-2chan` to /boot/firmware/config.txt (PWM0 on GPIO 18, PWM1 on \
     GPIO 19) and reboot, and run as a user in the `gpio` group (`sudo adduser $USER gpio`)";
/// What to check when the enable GPIO cannot be driven.
pub const GPIO_HELP: &str =
    "run as a user in the `gpio` group, and check that chain.hardware.enable_gpio names \
     a free BCM GPIO";

/// `/dev/spidev<bus>.<cs>`.
pub fn spidev_path(bus: u8, cs: u8) -> String {
    format!("/dev/spidev{bus}.{cs}")
}

/// `/sys/class/pwm/pwmchip<chip>`.
pub fn pwmchip_path(chip: u8) -> String {
    format!("/sys/class/pwm/pwmchip{chip}")
}

/// The MCP3008 through rppal's spidev wrapper, SPI mode 0.
pub struct RppalAdc {
    spi: rppal::spi::Spi,
    device: String,
}

impl RppalAdc {
    pub fn open(bus: u8, cs: u8, clock_hz: u32) -> Result<Self, BenchError> {
        use rppal::spi::{Bus, Mode, SlaveSelect, Spi};
        let device = spidev_path(bus, cs);
        let bus_id = match bus {
            0 => Bus::Spi0,
            1 => Bus::Spi1,
            2 => Bus::Spi2,
            3 => Bus::Spi3,
            4 => Bus::Spi4,
            5 => Bus::Spi5,
            6 => Bus::Spi6,
            _ => return Err(device_error(&device, "cannot open", "no such SPI bus", "use bus 0..=6")),
        };
        let ss = match cs {
            0 => SlaveSelect::Ss0,
            1 => SlaveSelect::Ss1,
            2 => SlaveSelect::Ss2,
            3 => SlaveSelect::Ss3,
            4 => SlaveSelect::Ss4,
            5 => SlaveSelect::Ss5,
            6 => SlaveSelect::Ss6,
            7 => SlaveSelect::Ss7,
            8 => SlaveSelect::Ss8,
            9 => SlaveSelect::Ss9,
            10 => SlaveSelect::Ss10,
            11 => SlaveSelect::Ss11,
            12 => SlaveSelect::Ss12,
            13 => SlaveSelect::Ss13,
            14 => SlaveSelect::Ss14,
            15 => SlaveSelect::Ss15,
            _ => return Err(device_error(&device, "cannot open", "no such chip select", "use 0..=15")),
        };
        let spi = Spi::new(bus_id, ss, clock_hz, Mode::Mode0)
            .map_err(|e| device_error(&device, "cannot open", e, SPI_HELP))?;
        Ok(Self { spi, device })
    }
}

impl AdcBus for RppalAdc {
    #[inline]
    fn transfer(&mut self, tx: &FrameSet, rx: &mut FrameSet) -> Result<(), BenchError> {
        use rppal::spi::Segment;
        let [rx0, rx1, rx2] = rx;
        // CS goes high after each frame but the last: each one is a conversion of its own.
        let mut first = Segment::new(rx0, &tx[0]);
        first.set_ss_change(true);
        let mut second = Segment::new(rx1, &tx[1]);
        second.set_ss_change(true);
        let third = Segment::new(rx2, &tx[2]);
        self.spi.transfer_segments(&[first, second, third]).map_err(|e| {
            device_error(
                &self.device,
                "SPI transfer failed",
                e,
                "check the MCP3008's wiring (SCLK GPIO 11, MOSI GPIO 10, MISO GPIO 9, CE0 GPIO 8) and its supply",
            )
        })
    }

    fn device(&self) -> String {
        self.device.clone()
    }
}

/// One hardware PWM channel through rppal's sysfs wrapper, opened by chip
/// and index (no board-model lookup).
pub struct RppalPwm {
    pwm: rppal::pwm::Pwm,
    device: String,
    /// The polarity is written once, after the first period (the kernel
    /// refuses settings while a fresh channel's period is 0).
    polarity_set: bool,
}

impl RppalPwm {
    pub fn open(chip: u8, channel: u8) -> Result<Self, BenchError> {
        let device = format!("{}/pwm{channel}", pwmchip_path(chip));
        let pwm = rppal::pwm::Pwm::with_pwmchip(chip, channel)
            .map_err(|e| device_error(&device, "cannot open", e, PWM_HELP))?;
        Ok(Self { pwm, device, polarity_set: false })
    }

    fn check(&self, what: &str, r: Result<(), rppal::pwm::Error>) -> Result<(), BenchError> {
        r.map_err(|e| device_error(&self.device, what, e, "check the PWM overlay and the `gpio` group"))
    }
}

impl PwmOut for RppalPwm {
    fn set_period_ns(&mut self, period_ns: u64) -> Result<(), BenchError> {
        let r = self.pwm.set_period(std::time::Duration::from_nanos(period_ns));
        self.check("cannot set the period", r)?;
        if !self.polarity_set {
            let r = self.pwm.set_polarity(rppal::pwm::Polarity::Normal);
            self.check("cannot set the polarity", r)?;
            self.polarity_set = true;
        }
        Ok(())
    }

    #[inline]
    fn set_pulse_width_ns(&mut self, width_ns: u64) -> Result<(), BenchError> {
        let r = self.pwm.set_pulse_width(std::time::Duration::from_nanos(width_ns));
        self.check("cannot set the pulse width", r)
    }

    fn enable(&mut self) -> Result<(), BenchError> {
        let r = self.pwm.enable();
        self.check("cannot enable", r)
    }

    fn disable(&mut self) -> Result<(), BenchError> {
        let r = self.pwm.disable();
        self.check("cannot disable", r)
    }

    fn device(&self) -> String {
        self.device.clone()
    }
}

/// The drivers' EN line on a GPIO output.
pub struct RppalEnablePin {
    pin: rppal::gpio::OutputPin,
    device: String,
}

impl RppalEnablePin {
    /// Opens the pin low (drivers off); the bench raises it once the PWM is at 0.
    pub fn open(bcm: u8) -> Result<Self, BenchError> {
        let device = format!("GPIO {bcm} (DRV2700 EN)");
        let gpio =
            rppal::gpio::Gpio::new().map_err(|e| device_error(&device, "cannot open", e, GPIO_HELP))?;
        let pin = gpio.get(bcm).map_err(|e| device_error(&device, "cannot open", e, GPIO_HELP))?;
        // On drop rppal puts the pin back to an input; the drivers' EN pull-down then turns them off.
        Ok(Self { pin: pin.into_output_low(), device })
    }
}

impl EnablePin for RppalEnablePin {
    fn set_enabled(&mut self, on: bool) -> Result<(), BenchError> {
        if on {
            self.pin.set_high();
        } else {
            self.pin.set_low();
        }
        Ok(())
    }

    fn device(&self) -> String {
        self.device.clone()
    }
}

/// Test doubles: each keeps its state behind a shared handle, so a test can
/// inspect and steer it after the bench has taken the device.
pub mod mock {
    use std::sync::{Arc, Mutex, MutexGuard};

    use super::{AdcBus, EnablePin, FrameSet, PwmOut};
    use crate::bench::rpi::mcp3008;
    use crate::bench::BenchError;

    /// What the mock converter answers: a code per MCP3008 input, or a responder.
    pub type Responder = Box<dyn FnMut(u64, u8) -> u16 + Send>;

    /// The liveness divider of the shipped profile: input 7 at mid-scale.
    pub const LIVENESS: (u8, u16) = (7, 512);

    pub struct MockAdcState {
        /// Code of each of the eight inputs (used when there is no responder).
        pub codes: [u16; 8],
        /// A divider on this input reading this code, answered before the
        /// responder and `codes` (default [`LIVENESS`]); `None`: the input
        /// is read like the others (a dead liveness channel).
        pub liveness: Option<(u8, u16)>,
        /// `(transfer index, input) → code`, for signals that change per sample.
        pub responder: Option<Responder>,
        /// Leave the floating bits before the null bit high (as an open line may).
        pub floating_high: bool,
        /// Answer with these raw bytes instead (a broken converter).
        pub raw: Option<FrameSet>,
        /// Fail every transfer with this message.
        pub fail: Option<String>,
        /// Transfers done.
        pub transfers: u64,
        /// The frames of the latest transfer.
        pub last_tx: Option<FrameSet>,
        /// Called on every transfer (e.g. to let a test clock run on).
        pub on_transfer: Option<Box<dyn FnMut() + Send>>,
    }

    impl Default for MockAdcState {
        fn default() -> Self {
            Self {
                codes: [0; 8],
                liveness: Some(LIVENESS),
                responder: None,
                floating_high: false,
                raw: None,
                fail: None,
                transfers: 0,
                last_tx: None,
                on_transfer: None,
            }
        }
    }

    /// A mock MCP3008 on a mock bus. Clone it to keep a handle.
    #[derive(Clone, Default)]
    pub struct MockAdc(Arc<Mutex<MockAdcState>>);

    fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
        m.lock().unwrap_or_else(|p| p.into_inner())
    }

    impl MockAdc {
        pub fn new() -> Self {
            Self::default()
        }

        pub fn state(&self) -> MutexGuard<'_, MockAdcState> {
            lock(&self.0)
        }

        pub fn set_code(&self, input: u8, code: u16) {
            self.state().codes[usize::from(input)] = code;
        }
    }

    impl AdcBus for MockAdc {
        #[inline]
        fn transfer(&mut self, tx: &FrameSet, rx: &mut FrameSet) -> Result<(), BenchError> {
            let mut s = lock(&self.0);
            if let Some(hook) = s.on_transfer.as_mut() {
                hook();
            }
            if let Some(message) = &s.fail {
                return Err(BenchError::Device { device: self.device(), message: message.clone() });
            }
            let index = s.transfers;
            s.transfers += 1;
            s.last_tx = Some(*tx);
            if let Some(raw) = s.raw {
                *rx = raw;
                return Ok(());
            }
            for (frame, out) in tx.iter().zip(rx.iter_mut()) {
                // A real MCP3008 reads its input from byte 1; so does the mock.
                let input = (frame[1] >> 4) & 0b111;
                let code = match (s.liveness, s.responder.as_mut()) {
                    (Some((l, code)), _) if l == input => code,
                    (_, Some(f)) => f(index, input),
                    (_, None) => s.codes[usize::from(input)],
                };
                *out = mcp3008::response_for(code, s.floating_high);
            }
            Ok(())
        }

        fn device(&self) -> String {
            "mock /dev/spidev0.0".into()
        }
    }

    #[derive(Debug, Default, Clone, PartialEq, Eq)]
    pub struct MockPwmState {
        pub period_ns: u64,
        pub pulse_width_ns: u64,
        pub enabled: bool,
        /// Pulse-width writes (each one a sysfs write on the Pi).
        pub pulse_writes: u64,
        /// Fail pulse-width writes with this message.
        pub fail: Option<String>,
    }

    /// A mock PWM channel. Clone it to keep a handle.
    #[derive(Clone, Default)]
    pub struct MockPwm(Arc<Mutex<MockPwmState>>, u8);

    impl MockPwm {
        pub fn new(channel: u8) -> Self {
            Self(Arc::default(), channel)
        }

        pub fn state(&self) -> MutexGuard<'_, MockPwmState> {
            lock(&self.0)
        }
    }

    impl PwmOut for MockPwm {
        fn set_period_ns(&mut self, period_ns: u64) -> Result<(), BenchError> {
            lock(&self.0).period_ns = period_ns;
            Ok(())
        }

        #[inline]
        fn set_pulse_width_ns(&mut self, width_ns: u64) -> Result<(), BenchError> {
            let mut s = lock(&self.0);
            if let Some(message) = &s.fail {
                return Err(BenchError::Device { device: self.device(), message: message.clone() });
            }
            if s.period_ns < 2 || width_ns > s.period_ns {
                // What the kernel answers (pwm-bcm2835 takes no period under two
                // clock cycles, and no pulse longer than the period): EINVAL.
                return Err(BenchError::Device {
                    device: self.device(),
                    message: format!(
                        "pulse width {width_ns} ns is longer than the period {} ns",
                        s.period_ns
                    ),
                });
            }
            s.pulse_width_ns = width_ns;
            s.pulse_writes += 1;
            Ok(())
        }

        fn enable(&mut self) -> Result<(), BenchError> {
            lock(&self.0).enabled = true;
            Ok(())
        }

        fn disable(&mut self) -> Result<(), BenchError> {
            lock(&self.0).enabled = false;
            Ok(())
        }

        fn device(&self) -> String {
            format!("mock /sys/class/pwm/pwmchip0/pwm{}", self.1)
        }
    }

    /// A mock EN line: `true` while the drivers are enabled.
    #[derive(Clone, Default)]
    pub struct MockEnablePin(Arc<Mutex<bool>>);

    impl MockEnablePin {
        pub fn new() -> Self {
            Self::default()
        }

        pub fn is_high(&self) -> bool {
            *lock(&self.0)
        }
    }

    impl EnablePin for MockEnablePin {
        fn set_enabled(&mut self, on: bool) -> Result<(), BenchError> {
            *lock(&self.0) = on;
            Ok(())
        }

        fn device(&self) -> String {
            "mock GPIO (DRV2700 EN)".into()
        }
    }
}
