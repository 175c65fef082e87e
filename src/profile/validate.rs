//! Range checks on a parsed profile. Serde has already rejected unknown keys,
//! wrong types and missing keys; here every value is checked against what the
//! bench and the model can take, and every problem is reported at once, each
//! naming the field path (`patch[1].start_m`, `experiment[2].kp[3]`, indices
//! from 0 in file order), the bad value and the allowed range in words. A bad
//! value is reported, never replaced by a default.
//!
//! Where the limits come from:
//! - link and patches: the geometry of paper Fig 1 / Table 2 (patch spans
//!   `[y1, y2]`, `[y3, y4]` inside `[0, L]`; the sensor and actuator pairs are
//!   bonded on the same two faces, so their spans cannot overlap);
//! - the controller and the chain: section 3.1 (DRV2700 stage limited to
//!   350 V) and the MCP3008 datasheet (`validate/chain.rs`);
//! - the robot: Table 1 (range of motion, maximum joint velocity), see
//!   `validate/plan.rs`.

use std::fmt;

use super::schema::{Calibration, Link, ModelOptions, Patch, PatchRole, Profile, SensorCircuit};

mod chain;
mod derived;
mod driver;
mod plan;

pub use chain::{
    mcp3008_max_sample_rate_hz, mcp3008_spi_max_hz, ACTUATOR_LIMIT_MAX_V, DSPACE_SAMPLE_MAX_HZ, KP_MAX,
    MCP3008_SPI_MAX_HZ,
};
pub use derived::derived_problems;
pub use driver::{
    gain_step_v_per_v, AMPLIFIER_BOOST_MAX_V, AMPLIFIER_GAIN_STEPS_DB, DRIVER_POINTS_MAX, REST_MAX_V,
};
pub use plan::{JOINT_MAX_VELOCITY_DEG_S, JOINT_ROM_DEG, MAX_EXPERIMENTS, MAX_GAINS, MAX_NAME_CHARS};

/// One value outside its allowed range.
#[derive(Debug, Clone, PartialEq)]
pub struct RangeProblem {
    /// Field path in the profile, e.g. `controller.kp`, `patch[1].start_m`.
    pub field: String,
    /// The offending value as found (numbers in SI, as in the file).
    pub value: String,
    /// What is allowed, in words; reads after "must be".
    pub allowed: String,
    /// 1-based line and column of the value in the file, when known (filled
    /// in by the loader; `validate` alone works on a `Profile` without text).
    pub position: Option<(usize, usize)>,
}

impl fmt::Display for RangeProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} = {}: must be {}", self.field, self.value, self.allowed)
    }
}

/// Every range problem of `profile`, in file order of the tables; empty when
/// the profile is good.
pub fn validate(profile: &Profile) -> Vec<RangeProblem> {
    let mut c = Checker::default();
    if profile.name.trim().is_empty() {
        c.problem("name", quoted(&profile.name), "a non-empty name (normally the file stem)");
    } else if !plan::is_file_stem(&profile.name) {
        c.problem("name", quoted(&profile.name), plan::FILE_STEM_RULE);
    } else {
        plan::name_length(&mut c, "name", &profile.name);
    }
    link(&mut c, &profile.link);
    patches(&mut c, &profile.patches, &profile.link);
    model(&mut c, &profile.model);
    sensor_circuit(&mut c, &profile.sensor_circuit);
    if let Some(cal) = &profile.calibration {
        calibration(&mut c, cal);
    }
    chain::controller_and_chain(&mut c, &profile.controller, &profile.chain);
    if let Some(robot) = &profile.robot {
        plan::robot(&mut c, robot);
    }
    plan::experiments(&mut c, profile);
    nyquist(&mut c, profile);
    c.problems
}

/// Every excitation frequency below half the loop rate: above it the loop's
/// samples alias the motion to another frequency, and the controller, the
/// sweep's fit and a recording see something that is not there.
fn nyquist(c: &mut Checker, profile: &Profile) {
    use super::schema::Excitation as X;
    let fs = profile.controller.sample_rate_hz;
    if !(fs.is_finite() && fs > 0.0) {
        return; // reported by the controller's own range
    }
    let limit = fs / 2.0;
    for (i, e) in profile.experiments.iter().enumerate() {
        let freqs: Vec<(&str, f64)> = match e.excitation {
            X::Sine { frequency_hz, .. } | X::RobotCircle { frequency_hz, .. } => {
                vec![("frequency_hz", frequency_hz)]
            }
            X::SteppedSine { start_hz, stop_hz, .. }
            | X::Chirp { start_hz, stop_hz, .. }
            | X::RobotCircleSweep { start_hz, stop_hz, .. } => {
                vec![("start_hz", start_hz), ("stop_hz", stop_hz)]
            }
            _ => Vec::new(),
        };
        for (key, f) in freqs {
            if f.is_finite() && f >= limit {
                c.problem(
                    format!("experiment[{i}].excitation.{key}"),
                    num(f),
                    format!(
                        "< {} Hz, half of controller.sample_rate_hz = {} Hz (the Nyquist frequency: the loop's \
                         samples would alias the motion)",
                        num(limit),
                        num(fs)
                    ),
                );
            }
        }
    }
}

/// One end of an interval.
#[derive(Debug, Clone, Copy)]
pub(crate) enum End {
    Open(f64),
    Closed(f64),
}

/// A real interval with its unit, printed as `(0, 350] V`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Interval {
    pub lo: End,
    pub hi: End,
    pub unit: &'static str,
}

impl Interval {
    fn contains(&self, v: f64) -> bool {
        let above = match self.lo {
            End::Open(a) => v > a,
            End::Closed(a) => v >= a,
        };
        let below = match self.hi {
            End::Open(b) => v < b,
            End::Closed(b) => v <= b,
        };
        above && below
    }

    fn words(&self) -> String {
        let (lo, l) = match self.lo {
            End::Open(a) => (a, '('),
            End::Closed(a) => (a, '['),
        };
        let (hi, h) = match self.hi {
            End::Open(b) => (b, ')'),
            End::Closed(b) => (b, ']'),
        };
        format!("in {l}{}, {}{h}{}", num(lo), num(hi), unit_suffix(self.unit))
    }
}

/// Collects problems; each helper checks one value.
#[derive(Debug, Default)]
pub(crate) struct Checker {
    pub problems: Vec<RangeProblem>,
}

impl Checker {
    pub fn problem(
        &mut self,
        field: impl Into<String>,
        value: impl Into<String>,
        allowed: impl Into<String>,
    ) {
        self.problems.push(RangeProblem {
            field: field.into(),
            value: value.into(),
            allowed: allowed.into(),
            position: None,
        });
    }

    /// `v > 0` and finite.
    pub fn positive(&mut self, field: impl Into<String>, v: f64, unit: &str) {
        if !(v > 0.0 && v.is_finite()) {
            self.problem(field, num(v), format!("> 0{} and finite", unit_suffix(unit)));
        }
    }

    /// `v` in `range`; `why` (may be empty) follows the range after a colon.
    pub fn within(&mut self, field: impl Into<String>, v: f64, range: Interval, why: &str) {
        if !range.contains(v) {
            let mut allowed = range.words();
            if !why.is_empty() {
                allowed.push_str(": ");
                allowed.push_str(why);
            }
            self.problem(field, num(v), allowed);
        }
    }

    /// `v` in `(0, max]`: positive, finite and no larger than a bench could use.
    pub fn up_to(&mut self, field: impl Into<String>, v: f64, max: f64, unit: &'static str, why: &str) {
        self.within(field, v, Interval { lo: End::Open(0.0), hi: End::Closed(max), unit }, why);
    }

    /// `v` in `[lo, hi]`.
    pub fn between(
        &mut self,
        field: impl Into<String>,
        v: f64,
        (lo, hi): (f64, f64),
        unit: &'static str,
        why: &str,
    ) {
        self.within(field, v, Interval { lo: End::Closed(lo), hi: End::Closed(hi), unit }, why);
    }

    /// An integer count in `lo..=hi`.
    pub fn count(&mut self, field: impl Into<String>, v: u64, lo: u64, hi: Option<u64>, why: &str) {
        let ok = v >= lo && hi.is_none_or(|h| v <= h);
        if !ok {
            let mut allowed = match hi {
                Some(h) => format!("an integer from {lo} to {h}"),
                None => format!("an integer ≥ {lo}"),
            };
            if !why.is_empty() {
                allowed.push_str(": ");
                allowed.push_str(why);
            }
            self.problem(field, v.to_string(), allowed);
        }
    }
}

fn unit_suffix(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}

/// A number as a person would write it: plain in [1e-4, 1e7), else with an
/// exponent (`7.89e-9`), so that capacitances stay readable.
pub(crate) fn num(v: f64) -> String {
    let a = v.abs();
    if v.is_nan() {
        "nan".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.into()
    } else if a == 0.0 || (1e-4..1e7).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// [`num`] for other modules' messages: plain in [1e-4, 1e7), else with an exponent.
pub fn display_number(v: f64) -> String {
    num(v)
}

/// A derived number rounded to 6 significant digits (`106.061`, not
/// `106.06060606060606`).
pub(crate) fn approx(v: f64) -> String {
    format!("{v:.5e}").parse::<f64>().map_or_else(|_| num(v), num)
}

/// Longest text echoed back from a profile, in characters.
pub const ECHO_MAX_CHARS: usize = 64;

/// A string from the profile as it is echoed in a message: quoted, control
/// characters escaped, and cut to [`ECHO_MAX_CHARS`] with its length told.
pub fn quoted(s: &str) -> String {
    let n = s.chars().count();
    if n <= ECHO_MAX_CHARS {
        format!("{s:?}")
    } else {
        let head: String = s.chars().take(ECHO_MAX_CHARS).collect();
        format!("{head:?}… ({n} characters)")
    }
}

/// Densities of solid engineering materials, kg/m³: from rigid foams to
/// tungsten and osmium (about 22 600 kg/m³).
const DENSITY_KG_M3: (f64, f64) = (100.0, 25_000.0);
const DENSITY_WHY: &str = "a solid material, from rigid foams to tungsten";
/// Young's moduli, Pa: from rubbers (about 1 MPa) to diamond (1.2 TPa).
/// Anything outside is a unit slip (GPa written as Pa), not a material.
const MODULUS_PA: (f64, f64) = (1e6, 1.2e12);
const MODULUS_WHY: &str = "a solid material, from rubbers (1 MPa) to diamond (1.2 TPa)";

fn link(c: &mut Checker, l: &Link) {
    // One Euler–Bernoulli beam a bench clamps: the paper's is 272 × 40 × 3 mm
    // (Table 2); a link of metres, a plate of half a metre or a beam 5 cm
    // thick is not what this model or this bench is for.
    c.up_to("link.length_m", l.length_m, 5.0, "m", "a link a bench clamps (Table 2: 0.272 m)");
    c.up_to("link.width_m", l.width_m, 0.5, "m", "a beam, not a plate (Table 2: 0.04 m)");
    c.up_to("link.thickness_m", l.thickness_m, 0.05, "m", "a flexible link (Table 2: 3 mm)");
    // The model is a beam bending about its thin axis: a strip much longer
    // than wide, and thinner than wide (Table 2: 272 × 40 × 3 mm).
    let (len, w, t) = (l.length_m, l.width_m, l.thickness_m);
    if len > 0.0 && w > 0.0 && w > len / 2.0 {
        c.problem(
            "link.width_m",
            num(w),
            format!(
                "at most half of link.length_m = {} m (a beam, longer than wide: Table 2 is 272 × 40 mm)",
                num(len)
            ),
        );
    }
    if w > 0.0 && t > 0.0 && t > w {
        c.problem(
            "link.thickness_m",
            num(t),
            format!("at most link.width_m = {} m (the link bends about its thin axis)", num(w)),
        );
    }
    if len > 0.0 && t > 0.0 && t > len / 10.0 {
        c.problem(
            "link.thickness_m",
            num(t),
            format!(
                "at most a tenth of link.length_m = {} m (a slender beam, as the model assumes)",
                num(len)
            ),
        );
    }
    c.between("link.density_kg_m3", l.density_kg_m3, DENSITY_KG_M3, "kg/m³", DENSITY_WHY);
    c.between("link.youngs_modulus_pa", l.youngs_modulus_pa, MODULUS_PA, "Pa", MODULUS_WHY);
    // The camera at the tip weighs 12 g; 10 kg on a 0.3 m flexible link is a
    // load the clamp and the model's small deflections could not take.
    c.between(
        "link.tip_mass_kg",
        l.tip_mass_kg,
        (0.0, 10.0),
        "kg",
        "a load a flexible link carries at its tip (the camera: 0.012 kg)",
    );
    // The camera's is about 2e-6 kg·m² (12 g, 3 cm across); 0.1 kg·m² is
    // the largest tip load above (10 kg) with a radius of gyration of 10 cm.
    c.between(
        "link.tip_inertia_kg_m2",
        l.tip_inertia_kg_m2,
        (0.0, 0.1),
        "kg·m²",
        "the rotary inertia of a tip load, 0 for a point mass (a 12 g camera: about 2e-6 kg·m²)",
    );
    if l.damping_ratios.is_empty() {
        c.problem(
            "link.damping_ratios",
            "[]",
            "a non-empty list of ratios in (0, 1), lowest mode first (later modes reuse the last)",
        );
    }
    // ζ = 0 would leave the uncontrolled loop on the unit circle and every
    // stability figure meaningless: a real link always dissipates.
    let unit_interval = Interval { lo: End::Open(0.0), hi: End::Open(1.0), unit: "" };
    for (i, &z) in l.damping_ratios.iter().enumerate() {
        c.within(
            format!("link.damping_ratios[{i}]"),
            z,
            unit_interval,
            "a viscous damping ratio, under-damped",
        );
    }
}

fn patches(c: &mut Checker, patches: &[Patch], link: &Link) {
    let sensors: Vec<usize> = role_indices(patches, PatchRole::Sensor);
    let actuators: Vec<usize> = role_indices(patches, PatchRole::Actuator);
    if sensors.len() != 1 || actuators.len() != 1 {
        c.problem(
            "patch",
            format!("{} sensor and {} actuator pairs", sensors.len(), actuators.len()),
            "exactly one sensor pair and one actuator pair: one [[patch]] with role = \"sensor\" \
             and one with role = \"actuator\"",
        );
    }
    // Against a bad link length only the sign can be checked; the length itself is reported once.
    let length_ok = link.length_m > 0.0 && link.length_m.is_finite();
    let hi = if length_ok { End::Closed(link.length_m) } else { End::Closed(f64::INFINITY) };
    let on_link = Interval { lo: End::Closed(0.0), hi, unit: "m" };
    let where_ = "on the link, 0 at the clamp to link.length_m at the tip";
    for (i, p) in patches.iter().enumerate() {
        let f = |k: &str| format!("patch[{i}].{k}");
        c.within(f("start_m"), p.start_m, on_link, where_);
        c.within(f("end_m"), p.end_m, on_link, where_);
        if p.start_m.is_finite() && p.end_m.is_finite() && p.start_m >= p.end_m {
            c.problem(f("end_m"), num(p.end_m), format!("> patch[{i}].start_m = {} m", num(p.start_m)));
        }
        c.up_to(f("width_m"), p.width_m, 0.5, "m", "");
        // PZT patches are 0.1 to 1 mm thick (Table 2: 0.3 mm); 1 cm is already a stack.
        c.up_to(f("thickness_m"), p.thickness_m, 0.01, "m", "a bonded patch (Table 2: 0.0003 m)");
        c.up_to(f("active_length_m"), p.active_length_m, 5.0, "m", "");
        c.up_to(f("active_width_m"), p.active_width_m, 0.5, "m", "");
        c.between(f("density_kg_m3"), p.density_kg_m3, DENSITY_KG_M3, "kg/m³", DENSITY_WHY);
        c.between(f("youngs_modulus_pa"), p.youngs_modulus_pa, MODULUS_PA, "Pa", MODULUS_WHY);
        // From thin films (pF) to large multilayer patches (µF); Table 2: 7.89 nF.
        c.between(
            f("capacitance_f"),
            p.capacitance_f,
            (1e-12, 1e-3),
            "F",
            "a piezo patch, from films (pF) to multilayers (µF)",
        );
        // |ē31| of piezoelectrics: PVDF films about 0.01 to 0.1, PZT ceramics 5 to
        // 25 C/m² (Table 2: −11.6); 5e-324 would make the patch a dead weight.
        let e31 = p.e31_c_m2.abs();
        if !(p.e31_c_m2.is_finite() && (1e-3..=50.0).contains(&e31)) {
            c.problem(
                f("e31_c_m2"),
                num(p.e31_c_m2),
                "in [-50, -0.001] or [0.001, 50] C/m²: a piezoelectric, from PVDF films to PZT \
                 ceramics (Table 2: -11.6 C/m²)",
            );
        }
        let span = p.end_m - p.start_m;
        if span > 0.0 && p.active_length_m > span {
            c.problem(
                f("active_length_m"),
                num(p.active_length_m),
                format!(
                    "≤ the overall length end_m − start_m = {} m (the electrodes lie inside the patch)",
                    approx(span)
                ),
            );
        }
        if p.width_m > 0.0 && p.active_width_m > p.width_m {
            c.problem(
                f("active_width_m"),
                num(p.active_width_m),
                format!("≤ patch[{i}].width_m = {} m (the electrodes lie inside the patch)", num(p.width_m)),
            );
        }
        if link.width_m > 0.0 && p.width_m > link.width_m {
            c.problem(f("width_m"), num(p.width_m), format!("≤ link.width_m = {} m", num(link.width_m)));
        }
    }
    for &s in &sensors {
        for &a in &actuators {
            let (ps, pa) = (&patches[s], &patches[a]);
            if ps.start_m < pa.end_m && pa.start_m < ps.end_m {
                // Name the later table: that is the one a reader reaches with both spans in mind.
                let (other, this) = if s < a { (s, a) } else { (a, s) };
                let (po, pt) = (&patches[other], &patches[this]);
                c.problem(
                    format!("patch[{this}]"),
                    format!("[{}, {}] m", num(pt.start_m), num(pt.end_m)),
                    format!(
                        "clear of patch[{other}] = [{}, {}] m: the sensor and actuator pairs are bonded \
                         on the same two faces, so their spans must not overlap",
                        num(po.start_m),
                        num(po.end_m)
                    ),
                );
            }
        }
    }
}

fn role_indices(patches: &[Patch], role: PatchRole) -> Vec<usize> {
    patches.iter().enumerate().filter(|(_, p)| p.role == role).map(|(i, _)| i).collect()
}

fn model(c: &mut Checker, m: &ModelOptions) {
    c.count("model.modes", m.modes as u64, 1, Some(6), "");
    c.count("model.elements", m.elements as u64, 4, Some(crate::model::fe::MAX_ELEMENTS as u64), "");
    // Eq 24's weights correct the model's real and imaginary parts by tens of
    // percent (the paper fitted 1.1 and 0.8); a factor of 10 replaces the model.
    for (key, l) in [("model.lambda_re", m.lambda_re), ("model.lambda_img", m.lambda_img)] {
        if let Some(l) = l {
            c.between(key, l, (0.1, 10.0), "", "a correction of the model (the paper fitted 1.1 and 0.8)");
        }
    }
}

fn sensor_circuit(c: &mut Checker, s: &SensorCircuit) {
    match s {
        SensorCircuit::Physical { resistance_ohm, capacitance_f } => {
            // From a short to an electrometer input (10¹² Ω).
            c.between("sensor_circuit.resistance_ohm", *resistance_ohm, (1.0, 1e12), "Ω", "a load resistor");
            c.between(
                "sensor_circuit.capacitance_f",
                *capacitance_f,
                (1e-12, 1e-3),
                "F",
                "a load capacitance (Table 2: 113 nF)",
            );
        }
        SensorCircuit::Identified { corner_hz, volts_per_tip_metre } => {
            c.between(
                "sensor_circuit.corner_hz",
                *corner_hz,
                (1e-3, 1e4),
                "Hz",
                "the corner of an RC load a bench identifies (shipped: 2.8 to 10 Hz)",
            );
            // 1 mm of tip motion giving 1 kV is beyond any patch's open-circuit
            // output; the shipped bench reads 1508 V/m.
            c.between(
                "sensor_circuit.volts_per_tip_metre",
                *volts_per_tip_metre,
                (1e-3, 1e6),
                "V/m",
                "a sensor patch's output (shipped: 1508 V/m)",
            );
        }
    }
}

/// A calibration corrects the model; one that moves the first mode by more
/// than a factor of 4 (the stiffness by 16) says the link's numbers are
/// wrong, not that the bench differs from them.
pub const STIFFNESS_SCALE_RANGE: (f64, f64) = (1.0 / 16.0, 16.0);

fn calibration(c: &mut Checker, cal: &Calibration) {
    if let Some(f) = cal.first_mode_hz {
        // A flexible link's first bending mode: a period under 10 s, and well
        // inside what a control loop samples (the paper's: 3.59 Hz).
        c.between("calibration.first_mode_hz", f, (0.1, 1000.0), "Hz", "a measured first bending mode");
    }
    if let Some(d) = &cal.damping {
        // A free decay logged over a millisecond to an hour.
        c.between(
            "calibration.damping.settling_time_s",
            d.settling_time_s,
            (1e-3, 3600.0),
            "s",
            "a logged free decay",
        );
        // A laser displacement sensor resolves about 0.1 µm; no tip of this
        // bench moves 10 cm.
        for (key, v) in [("initial_amplitude_m", d.initial_amplitude_m), ("band_m", d.band_m)] {
            c.between(
                format!("calibration.damping.{key}"),
                v,
                (1e-7, 0.1),
                "m",
                "a tip displacement a laser sensor measures",
            );
        }
        if d.band_m > 0.0 && d.initial_amplitude_m > 0.0 && d.initial_amplitude_m <= d.band_m {
            c.problem(
                "calibration.damping.initial_amplitude_m",
                num(d.initial_amplitude_m),
                format!(
                    "> calibration.damping.band_m = {} m (ζ ω₁ t = ln(A0/band) needs a decay from above the band)",
                    num(d.band_m)
                ),
            );
        }
    }
}

#[cfg(test)]
mod tests;
