//! The pieces of Pi hardware the bench touches, behind small traits of our
//! own so that everything above them runs against mocks off a Pi (rppal
//! offers none): the SPI bus to the MCP3008 ([`AdcBus`]), one hardware PWM
//! channel per DRV2700 input ([`PwmOut`]), the GPIO on the drivers' EN pins
//! ([`EnablePin`]), the heartbeat GPIO ([`HeartbeatPin`]) and the watchdog
//! device ([`Watchdog`]). [`RppalAdc`], [`RppalEnablePin`] and
//! [`RppalHeartbeatPin`] are the only code that calls rppal; the PWM is our
//! own [`SysfsPwm`] (its files kept open), the watchdog [`DevWatchdog`];
//! [`mock`] holds the test doubles, each with injectable failures.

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

/// The heartbeat GPIO the loop toggles every tick; its edges retrigger the
/// external monostable that lets EN through (docs/raspberry-pi.md).
pub trait HeartbeatPin: Send {
    fn set_level(&mut self, high: bool) -> Result<(), BenchError>;
    fn device(&self) -> String;
}

/// A watchdog device (`/dev/watchdog`): fed while the loop runs, closed
/// with the magic 'V' only when the bench has been left safe.
pub trait Watchdog: Send {
    /// Keep it from firing.
    fn feed(&mut self) -> Result<(), BenchError>;
    /// Stop it on purpose: write 'V' and close (the bench is safe).
    fn close_clean(&mut self) -> Result<(), BenchError>;
    /// Open it again after a clean close (re-arming).
    fn reopen(&mut self) -> Result<(), BenchError>;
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

/// One hardware PWM channel through the kernel's sysfs interface
/// (`/sys/class/pwm/pwmchip<N>/pwm<M>`), its files opened once and kept
/// open: a pulse-width write is one `pwrite` of the number, not the
/// open/write/close rppal's `Pwm` does on every call. Plain `std::fs`.
///
/// Dropping it leaves the channel as the bench last set it (the bench's
/// own `Drop` has written the safe duty): disabling it here would drive
/// the pin low, full output on an inverted driver.
pub struct SysfsPwm {
    duty_cycle: std::fs::File,
    period: std::fs::File,
    enable: std::fs::File,
    polarity: std::fs::File,
    device: String,
    /// The polarity is written once, after the first period (the kernel
    /// refuses settings while a fresh channel's period is 0).
    polarity_set: bool,
}

/// Write `value` as the whole content of a sysfs attribute: one `pwrite`
/// at offset 0 (sysfs takes each write as the whole value; the newline is
/// what `echo` sends, and ends the value in a regular file used in tests).
fn write_attr(file: &std::fs::File, value: &[u8]) -> std::io::Result<()> {
    use std::os::unix::fs::FileExt;
    let n = file.write_at(value, 0)?;
    if n == value.len() {
        Ok(())
    } else {
        Err(std::io::Error::new(
            std::io::ErrorKind::WriteZero,
            format!("short write: {n} of {} bytes", value.len()),
        ))
    }
}

/// `n` in decimal and a newline, without allocating.
fn decimal(n: u64, buf: &mut [u8; 21]) -> &[u8] {
    let mut i = buf.len() - 1;
    buf[i] = b'\n';
    let mut n = n;
    loop {
        i -= 1;
        buf[i] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 {
            break;
        }
    }
    &buf[i..]
}

impl SysfsPwm {
    /// Channel `channel` of `/sys/class/pwm/pwmchip<chip>`, exported if it is not yet.
    pub fn open(chip: u8, channel: u8) -> Result<Self, BenchError> {
        Self::open_at(std::path::Path::new(&pwmchip_path(chip)), channel)
    }

    /// The same under another chip directory (tests point it at a directory of plain files).
    pub fn open_at(chip_dir: &std::path::Path, channel: u8) -> Result<Self, BenchError> {
        let dir = chip_dir.join(format!("pwm{channel}"));
        let device = dir.display().to_string();
        let fail = |what: &str, e: std::io::Error| device_error(&device, what, e, PWM_HELP);
        if !dir.exists() {
            let export = std::fs::OpenOptions::new()
                .write(true)
                .open(chip_dir.join("export"))
                .map_err(|e| fail("cannot export", e))?;
            write_attr(&export, format!("{channel}\n").as_bytes()).map_err(|e| fail("cannot export", e))?;
        }
        // After an export udev gives the files to the `gpio` group within a
        // few tens of milliseconds: try for up to a second (only here, at open).
        let open = |name: &str| {
            let path = dir.join(name);
            let mut tries = 0;
            loop {
                match std::fs::OpenOptions::new().write(true).open(&path) {
                    Ok(f) => return Ok(f),
                    Err(e)
                        if tries < 25
                            && matches!(
                                e.kind(),
                                std::io::ErrorKind::PermissionDenied | std::io::ErrorKind::NotFound
                            ) =>
                    {
                        tries += 1;
                        std::thread::sleep(std::time::Duration::from_millis(40));
                    }
                    Err(e) => return Err(fail(&format!("cannot open {name}"), e)),
                }
            }
        };
        Ok(Self {
            duty_cycle: open("duty_cycle")?,
            period: open("period")?,
            enable: open("enable")?,
            polarity: open("polarity")?,
            device,
            polarity_set: false,
        })
    }

    fn check(&self, what: &str, r: std::io::Result<()>) -> Result<(), BenchError> {
        r.map_err(|e| device_error(&self.device, what, e, "check the PWM overlay and the `gpio` group"))
    }
}

impl PwmOut for SysfsPwm {
    fn set_period_ns(&mut self, period_ns: u64) -> Result<(), BenchError> {
        let mut buf = [0; 21];
        let r = write_attr(&self.period, decimal(period_ns, &mut buf));
        self.check("cannot set the period", r)?;
        if !self.polarity_set {
            let r = write_attr(&self.polarity, b"normal\n");
            self.check("cannot set the polarity", r)?;
            self.polarity_set = true;
        }
        Ok(())
    }

    #[inline]
    fn set_pulse_width_ns(&mut self, width_ns: u64) -> Result<(), BenchError> {
        let mut buf = [0; 21];
        let r = write_attr(&self.duty_cycle, decimal(width_ns, &mut buf));
        self.check("cannot set the pulse width", r)
    }

    fn enable(&mut self) -> Result<(), BenchError> {
        let r = write_attr(&self.enable, b"1\n");
        self.check("cannot enable", r)
    }

    fn disable(&mut self) -> Result<(), BenchError> {
        let r = write_attr(&self.enable, b"0\n");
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

/// The heartbeat line on a GPIO output (a register write through `/dev/gpiomem`).
pub struct RppalHeartbeatPin {
    pin: rppal::gpio::OutputPin,
    device: String,
}

impl RppalHeartbeatPin {
    pub fn open(bcm: u8) -> Result<Self, BenchError> {
        let device = format!("GPIO {bcm} (heartbeat)");
        let gpio =
            rppal::gpio::Gpio::new().map_err(|e| device_error(&device, "cannot open", e, GPIO_HELP))?;
        let pin = gpio.get(bcm).map_err(|e| device_error(&device, "cannot open", e, GPIO_HELP))?;
        Ok(Self { pin: pin.into_output_low(), device })
    }
}

impl HeartbeatPin for RppalHeartbeatPin {
    #[inline]
    fn set_level(&mut self, high: bool) -> Result<(), BenchError> {
        if high {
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

/// `/dev/watchdog` (or another watchdog device), kept open while the bench is.
pub struct DevWatchdog {
    path: String,
    file: Option<std::fs::File>,
}

/// What to check when the watchdog device cannot be used.
pub const WATCHDOG_HELP: &str =
    "add `dtparam=watchdog=on` to /boot/firmware/config.txt, make sure no other program (systemd's \
     RuntimeWatchdogSec, the `watchdog` daemon) holds the device, and run with access to it (root, or a \
     udev rule giving it to your group)";

impl DevWatchdog {
    /// Opening starts the watchdog: from now on it must be fed.
    pub fn open(path: &str) -> Result<Self, BenchError> {
        let mut w = Self { path: path.to_string(), file: None };
        w.reopen()?;
        Ok(w)
    }
}

impl Watchdog for DevWatchdog {
    fn feed(&mut self) -> Result<(), BenchError> {
        use std::io::Write;
        match self.file.as_mut() {
            // Any byte but 'V' is a keep-alive.
            Some(f) => {
                f.write_all(b"\n").map_err(|e| device_error(&self.path, "cannot feed", e, WATCHDOG_HELP))
            }
            None => Ok(()),
        }
    }

    fn close_clean(&mut self) -> Result<(), BenchError> {
        use std::io::Write;
        match self.file.take() {
            Some(mut f) => f
                .write_all(b"V")
                .map_err(|e| device_error(&self.path, "cannot close with the magic 'V'", e, WATCHDOG_HELP)),
            None => Ok(()),
        }
    }

    fn reopen(&mut self) -> Result<(), BenchError> {
        if self.file.is_none() {
            let f = std::fs::OpenOptions::new()
                .write(true)
                .open(&self.path)
                .map_err(|e| device_error(&self.path, "cannot open", e, WATCHDOG_HELP))?;
            self.file = Some(f);
        }
        Ok(())
    }

    fn device(&self) -> String {
        self.path.clone()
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

    use super::{AdcBus, EnablePin, FrameSet, HeartbeatPin, PwmOut, Watchdog};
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

    /// One thing a mock device did, in the order the devices did it (a log
    /// several mocks share, so that a test sees e.g. EN fall before the
    /// PWM is zeroed).
    #[derive(Debug, Clone, PartialEq, Eq)]
    pub enum MockEvent {
        /// A pulse width written to PWM channel `channel`, ns.
        Pulse { channel: u8, ns: u64 },
        /// PWM channel `channel` enabled (`true`) or disabled.
        PwmEnabled { channel: u8, on: bool },
        /// A GPIO line (`"EN"` or `"heartbeat"`) set high (`true`) or low.
        Pin { line: &'static str, high: bool },
        /// The watchdog fed.
        WatchdogFed,
        /// The watchdog closed with the magic 'V'.
        WatchdogClosed,
        /// The watchdog opened again.
        WatchdogOpened,
    }

    /// A shared log of [`MockEvent`]s.
    #[derive(Clone, Default)]
    pub struct MockEvents(Arc<Mutex<Vec<MockEvent>>>);

    impl MockEvents {
        pub fn new() -> Self {
            Self::default()
        }

        fn push(&self, e: MockEvent) {
            lock(&self.0).push(e);
        }

        /// Everything so far.
        pub fn all(&self) -> Vec<MockEvent> {
            lock(&self.0).clone()
        }
    }

    fn log(events: &Option<MockEvents>, e: MockEvent) {
        if let Some(l) = events {
            l.push(e);
        }
    }

    #[derive(Debug, Default, Clone, PartialEq, Eq)]
    pub struct MockPwmState {
        pub period_ns: u64,
        pub pulse_width_ns: u64,
        pub enabled: bool,
        /// Pulse-width writes (each one a sysfs write on the Pi).
        pub pulse_writes: u64,
        /// Fail pulse-width writes with this message (`EIO`, …).
        pub fail: Option<String>,
        /// Fail `enable` with this message.
        pub fail_enable: Option<String>,
        /// Fail `disable` with this message.
        pub fail_disable: Option<String>,
    }

    /// A mock PWM channel. Clone it to keep a handle.
    #[derive(Clone, Default)]
    pub struct MockPwm(Arc<Mutex<MockPwmState>>, u8, Option<MockEvents>);

    impl MockPwm {
        pub fn new(channel: u8) -> Self {
            Self(Arc::default(), channel, None)
        }

        /// The same, logging what it does to `events`.
        pub fn with_events(channel: u8, events: &MockEvents) -> Self {
            Self(Arc::default(), channel, Some(events.clone()))
        }

        pub fn state(&self) -> MutexGuard<'_, MockPwmState> {
            lock(&self.0)
        }

        fn error(&self, message: &str) -> BenchError {
            BenchError::Device { device: self.device(), message: message.to_string() }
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
                return Err(self.error(message));
            }
            if s.period_ns < 2 || width_ns > s.period_ns {
                // What the kernel answers (pwm-bcm2835 takes no period under two
                // clock cycles, and no pulse longer than the period): EINVAL.
                return Err(self.error(&format!(
                    "pulse width {width_ns} ns is longer than the period {} ns",
                    s.period_ns
                )));
            }
            s.pulse_width_ns = width_ns;
            s.pulse_writes += 1;
            log(&self.2, MockEvent::Pulse { channel: self.1, ns: width_ns });
            Ok(())
        }

        fn enable(&mut self) -> Result<(), BenchError> {
            let mut s = lock(&self.0);
            if let Some(message) = &s.fail_enable {
                return Err(self.error(message));
            }
            s.enabled = true;
            log(&self.2, MockEvent::PwmEnabled { channel: self.1, on: true });
            Ok(())
        }

        fn disable(&mut self) -> Result<(), BenchError> {
            let mut s = lock(&self.0);
            if let Some(message) = &s.fail_disable {
                return Err(self.error(message));
            }
            s.enabled = false;
            log(&self.2, MockEvent::PwmEnabled { channel: self.1, on: false });
            Ok(())
        }

        fn device(&self) -> String {
            format!("mock /sys/class/pwm/pwmchip0/pwm{}", self.1)
        }
    }

    #[derive(Debug, Default, Clone, PartialEq, Eq)]
    pub struct MockPinState {
        pub high: bool,
        /// Level writes that changed the level (a heartbeat's toggles).
        pub toggles: u64,
        /// Fail every write with this message.
        pub fail: Option<String>,
    }

    /// A mock GPIO output, for the EN line or the heartbeat. Clone it to keep a handle.
    #[derive(Clone)]
    pub struct MockPin(Arc<Mutex<MockPinState>>, &'static str, Option<MockEvents>);

    /// The EN line's mock (`true`: drivers enabled).
    pub type MockEnablePin = MockPin;

    impl Default for MockPin {
        fn default() -> Self {
            Self::new()
        }
    }

    impl MockPin {
        /// An EN line.
        pub fn new() -> Self {
            Self(Arc::default(), "EN", None)
        }

        /// A heartbeat line.
        pub fn heartbeat() -> Self {
            Self(Arc::default(), "heartbeat", None)
        }

        /// The same line, logging what it does to `events`.
        pub fn logging_to(mut self, events: &MockEvents) -> Self {
            self.2 = Some(events.clone());
            self
        }

        pub fn is_high(&self) -> bool {
            lock(&self.0).high
        }

        pub fn state(&self) -> MutexGuard<'_, MockPinState> {
            lock(&self.0)
        }

        /// Times the level changed.
        pub fn toggles(&self) -> u64 {
            lock(&self.0).toggles
        }

        fn set(&self, high: bool) -> Result<(), BenchError> {
            let mut s = lock(&self.0);
            if let Some(message) = &s.fail {
                return Err(BenchError::Device { device: self.name(), message: message.clone() });
            }
            if s.high != high {
                s.toggles += 1;
            }
            s.high = high;
            log(&self.2, MockEvent::Pin { line: self.1, high });
            Ok(())
        }

        fn name(&self) -> String {
            format!("mock GPIO ({})", self.1)
        }
    }

    impl EnablePin for MockPin {
        fn set_enabled(&mut self, on: bool) -> Result<(), BenchError> {
            self.set(on)
        }

        fn device(&self) -> String {
            self.name()
        }
    }

    impl HeartbeatPin for MockPin {
        fn set_level(&mut self, high: bool) -> Result<(), BenchError> {
            self.set(high)
        }

        fn device(&self) -> String {
            self.name()
        }
    }

    #[derive(Debug, Default, Clone, PartialEq, Eq)]
    pub struct MockWatchdogState {
        pub open: bool,
        pub feeds: u64,
        /// Closed with the magic 'V' (the last close was clean).
        pub closed_clean: bool,
        /// Fail feeds with this message.
        pub fail: Option<String>,
    }

    /// A mock `/dev/watchdog`, open from the start. Clone it to keep a handle.
    #[derive(Clone)]
    pub struct MockWatchdog(Arc<Mutex<MockWatchdogState>>, Option<MockEvents>);

    impl Default for MockWatchdog {
        fn default() -> Self {
            Self::new()
        }
    }

    impl MockWatchdog {
        pub fn new() -> Self {
            Self(Arc::new(Mutex::new(MockWatchdogState { open: true, ..MockWatchdogState::default() })), None)
        }

        pub fn logging_to(mut self, events: &MockEvents) -> Self {
            self.1 = Some(events.clone());
            self
        }

        pub fn state(&self) -> MutexGuard<'_, MockWatchdogState> {
            lock(&self.0)
        }
    }

    impl Watchdog for MockWatchdog {
        fn feed(&mut self) -> Result<(), BenchError> {
            let mut s = lock(&self.0);
            if let Some(message) = &s.fail {
                return Err(BenchError::Device { device: self.device(), message: message.clone() });
            }
            if s.open {
                s.feeds += 1;
                log(&self.1, MockEvent::WatchdogFed);
            }
            Ok(())
        }

        fn close_clean(&mut self) -> Result<(), BenchError> {
            let mut s = lock(&self.0);
            if s.open {
                s.open = false;
                s.closed_clean = true;
                log(&self.1, MockEvent::WatchdogClosed);
            }
            Ok(())
        }

        fn reopen(&mut self) -> Result<(), BenchError> {
            let mut s = lock(&self.0);
            if !s.open {
                s.open = true;
                s.closed_clean = false;
                log(&self.1, MockEvent::WatchdogOpened);
            }
            Ok(())
        }

        fn device(&self) -> String {
            "mock /dev/watchdog".into()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimal_numbers_for_sysfs() {
        let mut buf = [0; 21];
        assert_eq!(decimal(0, &mut buf), b"0\n");
        assert_eq!(decimal(14_300, &mut buf), b"14300\n");
        assert_eq!(decimal(u64::MAX, &mut buf), b"18446744073709551615\n");
    }

    /// A pwmchip directory of plain files: the channel is exported, each
    /// file opened once, and every write lands in the file opened at the
    /// start (moved away after the open, the writes still reach it).
    #[test]
    fn the_sysfs_pwm_keeps_its_files_open() {
        let dir = std::env::temp_dir().join(format!("avc-sysfs-pwm-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("export"), "").unwrap();
        // Not exported yet: `open_at` writes the channel to `export`; the
        // kernel would then create pwm1 (here the test does, first).
        let ch = dir.join("pwm1");
        std::fs::create_dir_all(&ch).unwrap();
        for f in ["duty_cycle", "period", "enable", "polarity"] {
            std::fs::write(ch.join(f), "").unwrap();
        }
        let mut p = SysfsPwm::open_at(&dir, 1).unwrap();
        p.set_period_ns(50_000).unwrap();
        p.set_pulse_width_ns(14_300).unwrap();
        p.enable().unwrap();
        std::fs::rename(ch.join("duty_cycle"), ch.join("moved")).unwrap();
        p.set_pulse_width_ns(0).unwrap();
        let first_line =
            |f: &str| std::fs::read_to_string(ch.join(f)).unwrap().lines().next().unwrap_or("").to_string();
        assert_eq!(first_line("moved"), "0", "the later write reached the file opened at the start");
        assert!(!ch.join("duty_cycle").exists(), "nothing opened the path again");
        assert_eq!(first_line("period"), "50000");
        assert_eq!(first_line("polarity"), "normal");
        assert_eq!(first_line("enable"), "1");
        p.disable().unwrap();
        assert_eq!(first_line("enable"), "0");
        // A channel that cannot be opened names the file and what to enable.
        std::fs::rename(ch.join("moved"), ch.join("duty_cycle")).unwrap();
        std::fs::remove_file(ch.join("enable")).unwrap();
        let e = SysfsPwm::open_at(&dir, 1).err().unwrap().to_string();
        assert!(e.contains("cannot open enable") && e.contains("pwm-2chan"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
