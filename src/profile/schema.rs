//! The profile format. One TOML file per bench set-up; see `profiles/` for
//! commented examples and the README for a walk-through. All values are SI
//! (metres, kilograms, pascals, volts, farads, ohms, hertz, seconds) and each
//! key carries its unit in its name.

use serde::{Deserialize, Serialize};

/// A whole profile.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    /// Short name, normally the file stem.
    pub name: String,
    /// One line for people.
    #[serde(default)]
    pub description: String,
    pub link: Link,
    /// The PZT patches (`[[patch]]` tables): one sensor and one actuator, each a
    /// pair bonded on both faces over the same span.
    #[serde(rename = "patch")]
    pub patches: Vec<Patch>,
    #[serde(default)]
    pub model: ModelOptions,
    pub sensor_circuit: SensorCircuit,
    #[serde(default)]
    pub calibration: Option<Calibration>,
    pub controller: Controller,
    pub chain: Chain,
    /// Optional: the robot carrying the link (robot profiles only).
    #[serde(default)]
    pub robot: Option<Robot>,
    /// The experiment plan (`[[experiment]]` tables), run by `--headless`.
    #[serde(default, rename = "experiment")]
    pub experiments: Vec<Experiment>,
}

/// The aluminium link, clamped at y = 0, free at y = L with the tip mass.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Link {
    pub length_m: f64,
    pub width_m: f64,
    pub thickness_m: f64,
    pub density_kg_m3: f64,
    pub youngs_modulus_pa: f64,
    /// The camera at the tip, kg (Eq 1: `+Mt δ(y − L)`).
    pub tip_mass_kg: f64,
    /// Rotary inertia of the tip mass about its centre, on the tip's
    /// rotation (a camera has one), kg·m²; 0 (the default) is a point mass.
    #[serde(default)]
    pub tip_inertia_kg_m2: f64,
    /// Viscous modal damping ratio per mode, lowest first. Modes beyond the
    /// list reuse its last entry. May be replaced by `[calibration.damping]`.
    pub damping_ratios: Vec<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PatchRole {
    Sensor,
    Actuator,
}

/// A pair of identical PZT patches, one on each face, over `[start_m, end_m]`
/// (y1..y2 for the sensor, y3..y4 for the actuator). The overall span stiffens
/// and loads the section; the electroded (active) span, centred in it, couples.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Patch {
    pub role: PatchRole,
    pub start_m: f64,
    pub end_m: f64,
    pub width_m: f64,
    pub thickness_m: f64,
    pub active_length_m: f64,
    pub active_width_m: f64,
    pub density_kg_m3: f64,
    pub youngs_modulus_pa: f64,
    /// Effective transverse coefficient ē31, C/m² (sign as in Table 2).
    pub e31_c_m2: f64,
    /// Capacitance of one patch, F (Table 2).
    pub capacitance_f: f64,
}

/// Options of the finite-element model.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ModelOptions {
    /// Number of modes kept (1..=6).
    #[serde(default = "default_modes")]
    pub modes: usize,
    /// Number of Hermite beam elements (the mesh also splits at every patch edge).
    #[serde(default = "default_elements")]
    pub elements: usize,
    /// Eq 24 weights on RE(ω) and IMG(ω) for the sensor-voltage response.
    #[serde(default)]
    pub lambda_re: Option<f64>,
    #[serde(default)]
    pub lambda_img: Option<f64>,
}

fn default_modes() -> usize {
    1
}
fn default_elements() -> usize {
    60
}

impl Default for ModelOptions {
    fn default() -> Self {
        Self { modes: default_modes(), elements: default_elements(), lambda_re: None, lambda_img: None }
    }
}

/// The sensor circuit of Eq 13, given either physically or as identified.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SensorCircuit {
    /// Physical load resistance and capacitance: ω_c = 1/(2RC), s = κ/C with κ
    /// from the sensor patch geometry.
    Physical { resistance_ohm: f64, capacitance_f: f64 },
    /// The two identifiable numbers (docs/model.md §2): the corner and the
    /// sensitivity in sensor volts per metre of first-mode tip displacement
    /// above the corner. Higher modes scale with their own κ.
    Identified { corner_hz: f64, volts_per_tip_metre: f64 },
}

/// How the profile reconciles the model with the bench, visibly.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// Measured first natural frequency, Hz. The model scales EI(y) uniformly
    /// so that its first mode lands here (mode shapes are unchanged by that).
    #[serde(default)]
    pub first_mode_hz: Option<f64>,
    /// Where the value came from (shown by `avc-tui model`).
    #[serde(default)]
    pub source: String,
    /// Damping identified from a measured free decay (replaces `link.damping_ratios[0]`).
    #[serde(default)]
    pub damping: Option<DampingCalibration>,
}

/// ζ from a logged free decay: the relative tip amplitude fell from
/// `initial_amplitude_m` to `band_m` in `settling_time_s` (logarithmic
/// decrement: ζ ω₁ t = ln(A0/band)).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DampingCalibration {
    pub settling_time_s: f64,
    pub initial_amplitude_m: f64,
    pub band_m: f64,
    #[serde(default)]
    pub source: String,
}

/// The proportional controller and its loop.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Controller {
    /// Gain from sensor volts to actuator volts (Eq 17), ≥ 0.
    pub kp: f64,
    /// Upper limit of each actuator, V (the drivers give 0..350 V).
    pub actuator_limit_v: f64,
    /// Control loop rate, Hz.
    pub sample_rate_hz: f64,
    /// The control law (`"p"`, the default and the paper's, or `"observer"`;
    /// docs/control-laws.md).
    #[serde(default, skip_serializing_if = "ControlLaw::is_p")]
    pub law: ControlLaw,
    /// The observer's model relative to the profile's (`[controller.observer]`):
    /// read by the observer law only.
    #[serde(default, skip_serializing_if = "ObserverModel::is_nominal")]
    pub observer: ObserverModel,
}

/// How the controller turns readings into commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ControlLaw {
    /// `u = Kp·v̂` on the reading (Eq 17).
    #[default]
    P,
    /// `u = Kp·v̂` on a Kalman estimate of the sensor voltage from the modal
    /// model, which goes on inside the rectifier's dead zone
    /// (`control::observer`), falling back to P when the readings disagree.
    Observer,
}

impl ControlLaw {
    pub fn is_p(&self) -> bool {
        *self == ControlLaw::P
    }

    /// `"p"` or `"observer"`, as written in a profile.
    pub fn name(&self) -> &'static str {
        match self {
            ControlLaw::P => "p",
            ControlLaw::Observer => "observer",
        }
    }
}

/// The observer's model as factors on the profile's own (the twin's plant):
/// 1 is the profile's value. Different from 1 they simulate an observer built
/// on a calibration that is off the bench.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObserverModel {
    /// On the first natural frequency.
    pub f1_scale: f64,
    /// On the first mode's damping ratio.
    pub zeta1_scale: f64,
    /// On the sensor's volts per unit of modal motion (the sensitivity).
    pub sensor_gain_scale: f64,
    /// On the sensor circuit's corner ω_c.
    pub corner_scale: f64,
}

impl Default for ObserverModel {
    fn default() -> Self {
        Self { f1_scale: 1.0, zeta1_scale: 1.0, sensor_gain_scale: 1.0, corner_scale: 1.0 }
    }
}

impl ObserverModel {
    pub fn is_nominal(&self) -> bool {
        *self == Self::default()
    }
}

/// The signal chain between the PZT patches and the controller.
// The Pi variant carries its hardware description (the driver table, the
// liveness input): a profile's chain is built once per run, never on the
// loop's path, so its size costs nothing and boxing it would only add noise.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Chain {
    /// The Raspberry Pi bench (section 3.1, Fig 4): per face a half-wave
    /// rectifier, a divider, an MCP3008 channel; PWM into a DRV2700.
    Rpi(RpiChain),
    /// The dSPACE MicroLabBox: bipolar ±10 V input, 0..10 V output into the drivers.
    Dspace(DspaceChain),
    /// Ideal linear: no diode, no quantisation; the one-sample delay stays.
    Ideal(IdealChain),
}

impl Chain {
    /// `"rpi"`, `"dspace"` or `"ideal"`, as written in the profile.
    pub fn kind_name(&self) -> &'static str {
        match self {
            Chain::Rpi(_) => "rpi",
            Chain::Dspace(_) => "dspace",
            Chain::Ideal(_) => "ideal",
        }
    }
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RpiChain {
    /// 1N4148 forward drop, V: nothing passes below it.
    pub diode_drop_v: f64,
    /// The half-wave rectifier in front of each ADC input: `"diode"` (the
    /// paper's 1N4148, `diode_drop_v` lost) or `"precision"` (an op-amp
    /// precision rectifier: no drop, `diode_drop_v` ignored).
    #[serde(default, skip_serializing_if = "Rectifier::is_diode")]
    pub rectifier: Rectifier,
    /// Divider output/input, 0.5 for two equal resistors.
    pub divider_ratio: f64,
    /// MCP3008 reference, V (full scale of the 10-bit code).
    pub adc_vref_v: f64,
    /// SPI clock, Hz (MCP3008: ≤ 1.35 MHz at 2.7 V, ≤ 3.6 MHz at 5 V).
    pub spi_clock_hz: f64,
    /// PWM high level, V (Pi GPIO: 3.3 V).
    pub pwm_full_scale_v: f64,
    /// PWM duty resolution in steps over full scale.
    pub pwm_steps: u32,
    /// DRV2700 gain from its (filtered PWM) input to its output, V/V.
    pub driver_gain_v_per_v: f64,
    #[serde(default)]
    pub noise: Option<Noise>,
    /// Codes at or below this reconstruct as 0 V (no diode drop added back):
    /// the measured rest noise of the converter and its buffer, so that one
    /// LSB at rest does not command `Kp·0.61 V`. 0 (the default): every
    /// non-zero code counts, as in the paper.
    #[serde(default)]
    pub deadband_codes: u16,
    /// Where the chain sits on the Raspberry Pi (`[chain.hardware]`): read
    /// by the hardware backend, ignored by the simulated twin, so one
    /// profile serves both.
    #[serde(default)]
    pub hardware: RpiHardware,
    /// When the hardware backend gives up and makes the bench safe (`[chain.faults]`).
    #[serde(default)]
    pub faults: RpiFaults,
}

impl RpiChain {
    /// The chain of the paper's Raspberry Pi bench, for tests and
    /// benchmarks: 1N4148 drop 0.6 V, divider 0.5, MCP3008 at 5 V and
    /// 1.35 MHz, 3.3 V PWM in 1000 steps, DRV2700 gain 350/3.3 = 106.06 V/V
    /// (the shipped `bench_shaker` rounds it up to 106.07 so that full PWM
    /// reaches 350 V); no noise, default wiring and fault thresholds.
    pub fn paper() -> Self {
        Self {
            diode_drop_v: 0.6,
            rectifier: Rectifier::Diode,
            divider_ratio: 0.5,
            adc_vref_v: 5.0,
            spi_clock_hz: 1.35e6,
            pwm_full_scale_v: 3.3,
            pwm_steps: 1000,
            driver_gain_v_per_v: 106.06,
            noise: None,
            deadband_codes: 0,
            hardware: RpiHardware::default(),
            faults: RpiFaults::default(),
        }
    }
}

/// The rectifier of the Raspberry Pi chain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Rectifier {
    /// A diode: nothing passes below its forward drop (the paper's circuit).
    #[default]
    Diode,
    /// An op-amp precision rectifier (a "superdiode"): no drop.
    Precision,
}

impl Rectifier {
    pub fn is_diode(&self) -> bool {
        *self == Rectifier::Diode
    }
}

/// The Pi's wiring of the chain. Index 0 of each pair belongs to face A
/// (sensor channel 0 and the actuator it drives, on the opposite face),
/// index 1 to face B.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RpiHardware {
    /// SPI bus of the MCP3008: `/dev/spidev<bus>.<cs>`.
    pub spi_bus: u8,
    /// SPI chip select (CE0 = 0, CE1 = 1).
    pub spi_cs: u8,
    /// MCP3008 single-ended input (0..=7) of sensor channel 0 and of sensor channel 1.
    pub adc_channels: [u8; 2],
    /// MCP3008 supply VDD, V (sets its SPI clock limit); absent: equal to `adc_vref_v`.
    pub adc_vdd_v: Option<f64>,
    /// `/sys/class/pwm/pwmchip<N>`.
    pub pwm_chip: u8,
    /// PWM channel of the actuator driven by sensor channel 0 and by sensor channel 1
    /// (with `dtoverlay=pwm-2chan`: 0 on GPIO 18, 1 on GPIO 19).
    pub pwm_channels: [u8; 2],
    /// PWM carrier frequency, Hz (the RC filter in front of the DRV2700 removes it).
    pub pwm_frequency_hz: f64,
    /// BCM GPIO driving both DRV2700 EN pins (high: enabled), through the
    /// heartbeat gate and the e-stop. Required by `--backend rpi`; the twin ignores it.
    pub enable_gpio: Option<u8>,
    /// BCM GPIO the control loop toggles every tick, retriggering the
    /// external monostable that lets EN through (docs/raspberry-pi.md).
    /// Required by `--backend rpi`; the twin ignores it.
    pub heartbeat_gpio: Option<u8>,
    /// A watchdog device the loop feeds (`/dev/watchdog`); absent: none.
    pub watchdog_device: Option<String>,
    /// The drivers' measured transfer (`[chain.hardware.driver]`); absent:
    /// the linear stage `duty · pwm_full_scale_v · driver_gain_v_per_v`.
    /// Required by `--backend rpi`.
    pub driver: Option<RpiDriver>,
    /// `SCHED_FIFO` priority of the control thread, 1..=99 (0: normal scheduling).
    pub rt_priority: u8,
    /// Lock the program's memory (`mlockall`) so the loop never waits for a page.
    pub rt_lock_memory: bool,
    /// Pin the control thread to this CPU (e.g. 3, kept free with `isolcpus=3`); absent: not pinned.
    pub rt_cpu: Option<u8>,
    /// The ADC liveness input (`[chain.hardware.liveness]`): required by the
    /// hardware backend, ignored by the twin.
    pub liveness: Option<Liveness>,
}

/// A spare MCP3008 input tied to a known voltage (a divider from VREF, so
/// that the code does not move with the supply), converted every tick in the
/// same SPI transaction as the sensors. An open MISO reads 0 on every input,
/// this one included; a link at rest reads 0 only on the sensors.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Liveness {
    /// MCP3008 single-ended input (0..=7), not one of `adc_channels`.
    pub adc_channel: u8,
    /// The code the divider gives (two equal resistors from VREF: 512).
    pub code: u16,
    /// Largest distance from `code` accepted on any sample while armed.
    #[serde(default = "default_liveness_tolerance")]
    pub tolerance_codes: u16,
}

fn default_liveness_tolerance() -> u16 {
    16
}

impl Default for RpiHardware {
    fn default() -> Self {
        Self {
            spi_bus: 0,
            spi_cs: 0,
            adc_channels: [0, 1],
            adc_vdd_v: None,
            pwm_chip: 0,
            pwm_channels: [0, 1],
            pwm_frequency_hz: 20e3,
            enable_gpio: None,
            heartbeat_gpio: None,
            watchdog_device: None,
            driver: None,
            rt_priority: 80,
            rt_lock_memory: true,
            rt_cpu: None,
            liveness: None,
        }
    }
}

/// How the DRV2700 is built (datasheet section 7.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DriverConfiguration {
    /// Boost + differential amplifier: the boost is at most 105 V, so the
    /// output too (gain steps 28.8, 34.8, 38.4 and 40.7 dB).
    Amplifier,
    /// The boost converter as a flyback through a transformer (TI's
    /// DRV2700EVM-HV500): the 0–350 V of this bench. Commanded through
    /// the feedback node, where a higher control input may give a lower output.
    Flyback,
}

/// The drivers' measured transfer, PWM duty → output volts, as measured with
/// a meter before any patch is connected (docs/raspberry-pi.md). Both
/// drivers are taken to be alike. The software's safe command is the duty
/// at which the table gives 0 V.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RpiDriver {
    pub configuration: DriverConfiguration,
    /// `true`: a higher control (PWM) input gives a LOWER output (the volts fall along the table).
    pub inverted: bool,
    /// PWM duty of each measured point, 0..=1, strictly increasing, at least 2 points.
    pub duty: Vec<f64>,
    /// Output volts measured at each duty, 0..=350, strictly monotonic.
    pub volts: Vec<f64>,
    /// Output volts measured with EN low.
    pub en_low_volts: f64,
    /// Output volts measured with the Pi unpowered.
    pub unpowered_volts: f64,
}

/// Fault thresholds of the hardware backend. Each fault disarms, drives
/// both actuators to 0 V and stops the run with a message naming what to
/// check. Every detector watches only while armed; the bounds left out are
/// derived from the first mode's period `T1` (docs/raspberry-pi.md, "Faults").
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RpiFaults {
    /// One channel's code unchanged and non-zero, or at 1023, for this long
    /// is a stuck ADC, s; absent: `T1/4`.
    pub stuck_adc_s: Option<f64>,
    /// Both channels at code 0 for this long is a stuck ADC too, s; absent:
    /// not checked (a link at rest reads 0 on both channels; the liveness
    /// input tells an open MISO from a link at rest).
    pub adc_zero_s: Option<f64>,
    /// Both channels non-zero in every sample for this long is an
    /// implausible reading (an unbuffered divider), s.
    pub implausible_s: f64,
    /// One channel above the deadband without a break for this long is
    /// more than a half-wave rectified signal allows, s; absent: `T1`.
    pub nonzero_max_s: Option<f64>,
    /// More period slots missed in a row than this is a fault (the longest stall).
    pub missed_deadlines_max: u64,
    /// Length of the window of the miss ratio, s.
    pub missed_window_s: f64,
    /// More than this share of the window's slots missed is a fault.
    pub missed_ratio_max: f64,
    /// Growth trip: the last pair of sensor lobes this many times the pair
    /// two periods before, growing at a steady or rising rate.
    pub growth_factor: f64,
}

impl Default for RpiFaults {
    fn default() -> Self {
        Self {
            stuck_adc_s: None,
            adc_zero_s: None,
            implausible_s: 0.05,
            nonzero_max_s: None,
            missed_deadlines_max: 10,
            missed_window_s: 0.1,
            missed_ratio_max: 0.1,
            growth_factor: 1.5,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DspaceChain {
    /// Bipolar input range ±V.
    pub input_range_v: f64,
    pub adc_bits: u32,
    /// Analogue output full scale, V (0..this into the drivers).
    pub output_max_v: f64,
    pub driver_gain_v_per_v: f64,
    #[serde(default)]
    pub noise: Option<Noise>,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct IdealChain {
    #[serde(default)]
    pub noise: Option<Noise>,
}

/// Gaussian sensor noise at the sensor terminals, seeded for repeatability.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Noise {
    pub rms_v: f64,
    pub seed: u64,
}

/// The robot carrying the link (robot profiles).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Robot {
    /// KUKA iiwa 7 R800 is the only model built in.
    pub model: String,
    /// Mounting pose, joint angles in degrees (7).
    pub mount_joints_deg: Vec<f64>,
    /// Unit vector of the link's bending direction in the flange frame.
    pub bending_axis_flange: [f64; 3],
    /// Acceleration of trapezoidal joint moves, deg/s².
    pub joint_acceleration_deg_s2: f64,
}

/// One experiment of the plan, run once per Kp value.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Experiment {
    pub name: String,
    /// What is measured.
    pub kind: ExperimentKind,
    /// The gains to run it at.
    pub kp: Vec<f64>,
    /// The base motion.
    pub excitation: Excitation,
    /// Settling criterion (settling experiments).
    #[serde(default)]
    pub criterion: Option<SettlingCriterion>,
    /// Excite this long before stopping / measuring, s.
    #[serde(default)]
    pub excite_s: Option<f64>,
    /// Record this long after the stop (settling) or for the measurement window, s.
    #[serde(default)]
    pub record_s: Option<f64>,
    /// Number of stop phases averaged (settling), evenly spread over one period.
    #[serde(default)]
    pub stop_phases: Option<usize>,
    /// Write the time series of this experiment as CSV (decimated to this rate, Hz).
    #[serde(default)]
    pub csv_rate_hz: Option<f64>,
    /// What a sustained experiment's percentage decrease is taken on
    /// (default: the relative tip displacement).
    #[serde(default)]
    pub measure: Option<MeasureOn>,
    /// Published values to set beside the results (plots and README tables).
    #[serde(default)]
    pub reference: Option<Reference>,
    /// Sweeps: most FRF points in all, the grid's `steps` included; the
    /// sweep inserts steps around the peak until its half-power points are
    /// resolved or this many are measured (default `steps + 40`; equal to
    /// `steps`: the grid only).
    #[serde(default)]
    pub max_points: Option<usize>,
}

/// The signal a sustained experiment measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MeasureOn {
    /// `|tip − base|` (the laser displacement sensors).
    RelativeTip,
    /// The sensor voltage as the controller reads it.
    SensorVoltage,
}

/// Published results of the same experiment, as `[Kp, value]` pairs in the
/// experiment's own unit (s for settling, % for sustained).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Reference {
    pub label: String,
    pub points: Vec<[f64; 2]>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ExperimentKind {
    /// Excite, stop, arm: time to settle (Figs 5, 12).
    Settling,
    /// Excitation kept on: percentage decrease of the steady amplitude (Figs 7, 13).
    Sustained,
    /// Stepped/swept sine: the measured FRF (Figs 8, 9, 16).
    Sweep,
    /// Base motion from a file or a robot trajectory: the response time series.
    Response,
}

/// The settling band.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(tag = "on", rename_all = "snake_case", deny_unknown_fields)]
pub enum SettlingCriterion {
    /// |tip − base| stays below `band_m` (0.35 mm on the shaker bench).
    RelativeTip { band_m: f64 },
    /// |sensor voltage| stays below `band_v` (the robot experiments).
    SensorVoltage { band_v: f64 },
}

/// Base motions.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Excitation {
    /// Base displacement `amplitude_m · sin(2π f t)`.
    Sine { frequency_hz: f64, amplitude_m: f64 },
    /// Stepped sine: `steps` frequencies from `start_hz` to `stop_hz`, each held
    /// `dwell_s` (the first `settle_s` of each dwell discarded). Displacement
    /// amplitude constant, or acceleration constant if `constant_acceleration_m_s2` is set.
    SteppedSine {
        start_hz: f64,
        stop_hz: f64,
        steps: usize,
        dwell_s: f64,
        settle_s: f64,
        amplitude_m: f64,
        #[serde(default)]
        constant_acceleration_m_s2: Option<f64>,
    },
    /// Linear chirp of displacement amplitude `amplitude_m` over `duration_s`.
    Chirp { start_hz: f64, stop_hz: f64, duration_s: f64, amplitude_m: f64 },
    /// Base displacement from a CSV of `time_s,displacement_m` (path relative to the profile).
    Csv { path: String },
    /// Joint 1 of the robot turns `angle_deg` at `velocity_deg_s` (trapezoidal).
    JointMove { joint: usize, angle_deg: f64, velocity_deg_s: f64 },
    /// End effector on a circle in the world x–z plane at `frequency_hz`, with
    /// the radius set so the centripetal acceleration is `radius_m_at_ref`·(2π f_ref)².
    RobotCircle { frequency_hz: f64, radius_m_at_ref: f64, ref_frequency_hz: f64 },
    /// The robot circle stepped over a frequency range (the FRF of Fig 16).
    RobotCircleSweep {
        start_hz: f64,
        stop_hz: f64,
        steps: usize,
        dwell_s: f64,
        settle_s: f64,
        radius_m_at_ref: f64,
        ref_frequency_hz: f64,
    },
    /// Recorded joint angles: CSV of `time_s` and seven joint angles in degrees.
    JointCsv { path: String },
}

impl Excitation {
    /// The `kind` this excitation has in a profile.
    pub fn kind_name(&self) -> &'static str {
        match self {
            Excitation::Sine { .. } => "sine",
            Excitation::SteppedSine { .. } => "stepped_sine",
            Excitation::Chirp { .. } => "chirp",
            Excitation::Csv { .. } => "csv",
            Excitation::JointMove { .. } => "joint_move",
            Excitation::RobotCircle { .. } => "robot_circle",
            Excitation::RobotCircleSweep { .. } => "robot_circle_sweep",
            Excitation::JointCsv { .. } => "joint_csv",
        }
    }
}
