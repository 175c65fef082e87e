//! Fitting a profile's unknowns to published figures (paper section 3; the
//! committed `profiles/data/paper_figures.toml`), where no recording exists.
//!
//! Each figure is a number the paper reports — a natural frequency, a
//! settling time or a percentage decrease at a given Kp, the sensor's
//! amplitude, γ_v, the identified sensor corner — with its unit, source and
//! a weight. [`evaluate`] reproduces every figure that applies to a profile by
//! running the same headless procedures a `--headless` run uses
//! ([`crate::headless::cases::run_all`]: settling over the experiment's stop
//! phases, sustained runs against their Kp = 0 reference) with the unknowns
//! set to given values; [`fit_figures`] minimises
//! `Σ wᵢ (simulatedᵢ/publishedᵢ − 1)²` over the free unknowns with argmin's
//! Nelder–Mead on log-parameters (positivity for free).
//!
//! Figures with weight 0 are evaluated and reported but not fitted: they are
//! what the calibration predicts. Identifiability is checked at the optimum
//! with [`super::fit::identifiability`] on a 2 % log-step (settling times move
//! in sample steps, so the 10⁻⁴ step of the recordings' fit would see noise).
//!
//! Pure: nothing here prints or writes files.

use std::collections::BTreeMap;
use std::f64::consts::TAU;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use serde::Deserialize;

use super::fit::identifiability;
use super::IdentifyError;
use crate::headless::cases::{run_all, Case, CaseKind, CaseOutcome};
use crate::model::build::build_model;
use crate::model::ModalModel;
use crate::profile::load::read_input_text;
use crate::profile::{
    Chain, Excitation, ExperimentKind, MeasureOn, Profile, SensorCircuit, SettlingCriterion,
};

/// What a figure measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// The model's first natural frequency, Hz.
    NaturalFrequency,
    /// Settling time at `kp`, s (mean over the stop phases).
    SettlingTime,
    /// Percentage decrease of the steady amplitude at `kp` against Kp 0, %.
    PercentDecrease,
    /// Steady sensor amplitude at `kp` (0) with the excitation on, V.
    SensorAmplitude,
    /// Relative tip per sensor volt at the first mode, Kp 0 (cm/V, mm/V or m/V).
    GammaV,
    /// Corner of the identified sensor circuit, Hz.
    SensorCorner,
}

impl Quantity {
    fn units(self) -> &'static [&'static str] {
        match self {
            Quantity::NaturalFrequency | Quantity::SensorCorner => &["Hz"],
            Quantity::SettlingTime => &["s"],
            Quantity::PercentDecrease => &["%"],
            Quantity::SensorAmplitude => &["V"],
            Quantity::GammaV => &["cm/V", "mm/V", "m/V"],
        }
    }
}

/// One published figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    pub id: String,
    pub quantity: Quantity,
    pub value: f64,
    pub unit: String,
    /// `shaker` or `robot`: which bench it was measured on.
    pub bench: String,
    /// Only for profiles with this chain kind (`rpi`, `dspace`, `ideal`).
    pub chain: Option<String>,
    pub kp: f64,
    /// Settling band on `|tip − base|`, m (else the experiment's criterion).
    pub band_m: Option<f64>,
    /// Weight in the objective (0: reported, not fitted).
    pub weight: f64,
    pub source: String,
    /// Line of its `[[figure]]` header in the file.
    pub line: usize,
}

/// A figures file.
#[derive(Debug, Clone, PartialEq)]
pub struct FigureSet {
    pub path: PathBuf,
    pub figures: Vec<Figure>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    figure: Vec<toml::Spanned<RawFigure>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFigure {
    id: toml::Spanned<String>,
    quantity: toml::Spanned<Quantity>,
    value: toml::Spanned<f64>,
    unit: toml::Spanned<String>,
    bench: toml::Spanned<String>,
    #[serde(default)]
    chain: Option<toml::Spanned<String>>,
    kp: toml::Spanned<f64>,
    #[serde(default)]
    band_m: Option<toml::Spanned<f64>>,
    #[serde(default)]
    weight: Option<toml::Spanned<f64>>,
    source: toml::Spanned<String>,
}

/// Lines of a text by byte offset, from the newlines found once (a figures
/// file of 10⁵ figures was counted from its start for each: quadratic).
struct Lines(Vec<usize>);

impl Lines {
    fn of(text: &str) -> Lines {
        Lines(text.bytes().enumerate().filter(|(_, b)| *b == b'\n').map(|(i, _)| i).collect())
    }

    /// 1-based line of byte `offset`.
    fn line(&self, offset: usize) -> usize {
        self.0.partition_point(|&nl| nl < offset) + 1
    }
}

/// What each quantity's value may be, with the reason: a figure outside is
/// a typo or a unit slip, not a measurement of this bench.
fn value_range(q: Quantity) -> ((f64, f64), &'static str) {
    match q {
        Quantity::NaturalFrequency | Quantity::SensorCorner => {
            ((0.1, 1000.0), "Hz, a first bending mode or a sensor corner of a bench link")
        }
        Quantity::SettlingTime => ((1e-3, 3600.0), "s, from one sample at 1 kHz to an hour"),
        Quantity::PercentDecrease => ((0.0, 100.0), "%, exclusive: a decrease of a positive amplitude"),
        Quantity::SensorAmplitude => ((0.0, 1000.0), "V, a PZT patch's voltage"),
        Quantity::GammaV => ((0.0, 1000.0), "in the figure's unit, a tip deflection per sensor volt"),
    }
}

/// Longest figure id, characters (ids are names such as `fig5_settling_kp760`).
pub const ID_MAX_CHARS: usize = 64;

/// Largest settling band, m: the link's tip moves millimetres; a band of a
/// metre would settle at once.
pub const BAND_MAX_M: f64 = 1.0;

impl FigureSet {
    /// Read and check a figures file: every problem is `file:line: figure
    /// "id".field: problem` (or the parser's message at its line).
    pub fn from_file(path: &Path) -> Result<FigureSet, IdentifyError> {
        let text = read_input_text(path)
            .map_err(|e| IdentifyError::Io { path: path.to_path_buf(), message: e.to_string() })?;
        Self::parse(&text, path)
    }

    pub fn parse(text: &str, path: &Path) -> Result<FigureSet, IdentifyError> {
        let lines = Lines::of(text);
        let bad = |offset: usize, problem: String| IdentifyError::Recording {
            path: path.to_path_buf(),
            line: lines.line(offset),
            problem,
        };
        let raw: RawFile = toml::from_str(text).map_err(|e| {
            let message = e.message().trim().lines().map(str::trim).collect::<Vec<_>>().join("; ");
            bad(e.span().map_or(0, |s| s.start), message)
        })?;
        if raw.figure.is_empty() {
            return Err(bad(0, "no [[figure]]: give at least one".into()));
        }
        let mut figures = Vec::new();
        let mut seen = BTreeMap::new();
        for f in raw.figure {
            let start = f.span().start;
            let r = f.into_inner();
            let id = r.id.get_ref().clone();
            let n = id.chars().count();
            if id.is_empty() || n > ID_MAX_CHARS || !id.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            {
                return Err(bad(
                    r.id.span().start,
                    format!(
                        "figure {}.id: must be 1 to {ID_MAX_CHARS} letters, digits and _",
                        crate::profile::validate::quoted(&id)
                    ),
                ));
            }
            let field = |name: &str| format!("figure \"{id}\".{name}");
            if seen.insert(id.clone(), ()).is_some() {
                return Err(bad(r.id.span().start, format!("{}: \"{id}\" is given twice", field("id"))));
            }
            let quantity = *r.quantity.get_ref();
            let value = *r.value.get_ref();
            let ((lo, hi), why) = value_range(quantity);
            let value_ok = match quantity {
                Quantity::PercentDecrease | Quantity::SensorAmplitude | Quantity::GammaV => {
                    value > lo && value < hi
                }
                _ => value >= lo && value <= hi,
            };
            if !value_ok {
                return Err(bad(
                    r.value.span().start,
                    format!(
                        "{}: {} is out of range ({lo} to {hi} {why})",
                        field("value"),
                        crate::profile::validate::display_number(value)
                    ),
                ));
            }
            let unit = r.unit.get_ref().clone();
            if !quantity.units().contains(&unit.as_str()) {
                return Err(bad(
                    r.unit.span().start,
                    format!(
                        "{}: `{unit}` is not a unit of {quantity:?} (allowed: {})",
                        field("unit"),
                        quantity.units().join(", ")
                    ),
                ));
            }
            let bench = r.bench.get_ref().clone();
            if bench != "shaker" && bench != "robot" {
                return Err(bad(
                    r.bench.span().start,
                    format!("{}: `{bench}` (allowed: shaker, robot)", field("bench")),
                ));
            }
            let chain = match r.chain {
                Some(c) if !["rpi", "dspace", "ideal"].contains(&c.get_ref().as_str()) => {
                    return Err(bad(
                        c.span().start,
                        format!("{}: `{}` (allowed: rpi, dspace, ideal)", field("chain"), c.get_ref()),
                    ))
                }
                other => other.map(|c| c.into_inner()),
            };
            let kp = *r.kp.get_ref();
            let kp_max = crate::profile::validate::KP_MAX;
            if !(kp.is_finite() && (0.0..=kp_max).contains(&kp)) {
                return Err(bad(
                    r.kp.span().start,
                    format!(
                        "{}: {} is out of range (0 to {kp_max:e} V/V, the largest gain a profile takes)",
                        field("kp"),
                        crate::profile::validate::display_number(kp)
                    ),
                ));
            }
            let needs_zero = matches!(quantity, Quantity::GammaV | Quantity::SensorAmplitude);
            if needs_zero && kp != 0.0 {
                return Err(bad(
                    r.kp.span().start,
                    format!("{}: {quantity:?} is a Kp = 0 figure (got {kp})", field("kp")),
                ));
            }
            if quantity == Quantity::PercentDecrease && kp == 0.0 {
                return Err(bad(r.kp.span().start, format!("{}: a decrease needs Kp > 0", field("kp"))));
            }
            let band_m = match r.band_m {
                Some(b) if !(*b.get_ref() > 0.0 && *b.get_ref() <= BAND_MAX_M) => {
                    return Err(bad(
                        b.span().start,
                        format!(
                            "{}: {} is out of range (> 0 and at most {BAND_MAX_M} m: a band on |tip − base|)",
                            field("band_m"),
                            crate::profile::validate::display_number(*b.get_ref())
                        ),
                    ))
                }
                Some(b) if quantity != Quantity::SettlingTime => {
                    return Err(bad(
                        b.span().start,
                        format!("{}: only a settling_time has a band", field("band_m")),
                    ))
                }
                other => other.map(|b| b.into_inner()),
            };
            let weight = match r.weight {
                Some(w) if !(w.get_ref().is_finite() && *w.get_ref() >= 0.0 && *w.get_ref() <= 1e6) => {
                    return Err(bad(
                        w.span().start,
                        format!("{}: {} is out of range (0 to 1e6)", field("weight"), w.get_ref()),
                    ))
                }
                Some(w) => w.into_inner(),
                None => 1.0,
            };
            let source = r.source.into_inner();
            if source.trim().is_empty() {
                return Err(bad(start, format!("{}: say where the figure comes from", field("source"))));
            }
            figures.push(Figure {
                id,
                quantity,
                value,
                unit,
                bench,
                chain,
                kp,
                band_m,
                weight,
                source,
                line: lines.line(start),
            });
        }
        Ok(FigureSet { path: path.to_path_buf(), figures })
    }
}

/// A constant the figures can fix.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Unknown {
    /// Calibrated first mode, Hz (`[calibration] first_mode_hz`).
    FirstMode,
    /// ζ₁ (`link.damping_ratios[0]`).
    Zeta1,
    /// The shaker's base amplitude, m (every sine and stepped-sine excitation).
    BaseAmplitude,
    /// `[sensor_circuit] volts_per_tip_metre`, V/m.
    Sensitivity,
    /// `[sensor_circuit] corner_hz`, Hz.
    Corner,
    /// `[robot] joint_acceleration_deg_s2`.
    JointAcceleration,
}

pub const ALL_UNKNOWNS: [Unknown; 6] = [
    Unknown::FirstMode,
    Unknown::Zeta1,
    Unknown::BaseAmplitude,
    Unknown::Sensitivity,
    Unknown::Corner,
    Unknown::JointAcceleration,
];

impl Unknown {
    pub fn name(self) -> &'static str {
        match self {
            Unknown::FirstMode => "first_mode_hz",
            Unknown::Zeta1 => "zeta1",
            Unknown::BaseAmplitude => "base_amplitude_m",
            Unknown::Sensitivity => "volts_per_tip_metre",
            Unknown::Corner => "corner_hz",
            Unknown::JointAcceleration => "joint_acceleration_deg_s2",
        }
    }

    pub fn from_name(name: &str) -> Option<Unknown> {
        ALL_UNKNOWNS.into_iter().find(|u| u.name() == name)
    }
}

/// Values of the unknowns a profile has.
pub type Values = BTreeMap<Unknown, f64>;

fn identified_circuit(profile: &Profile) -> Option<(f64, f64)> {
    match profile.sensor_circuit {
        SensorCircuit::Identified { corner_hz, volts_per_tip_metre } => {
            Some((corner_hz, volts_per_tip_metre))
        }
        SensorCircuit::Physical { .. } => None,
    }
}

fn base_amplitude(profile: &Profile) -> Option<f64> {
    profile.experiments.iter().find_map(|e| match e.excitation {
        Excitation::Sine { amplitude_m, .. } => Some(amplitude_m),
        Excitation::SteppedSine { amplitude_m, constant_acceleration_m_s2: None, .. } => Some(amplitude_m),
        _ => None,
    })
}

/// The unknowns this profile has, with its values (ζ₁ and f₁ as the built
/// model has them, after the profile's calibration).
pub fn current_values(profile: &Profile) -> Result<Values, IdentifyError> {
    let model = build_model(profile).map_err(|e| IdentifyError::Input(e.to_string()))?;
    let mut v = Values::new();
    v.insert(Unknown::FirstMode, model.modes[0].frequency_hz);
    v.insert(Unknown::Zeta1, model.modes[0].damping_ratio);
    if let Some(a) = base_amplitude(profile) {
        v.insert(Unknown::BaseAmplitude, a);
    }
    if let Some((c, s)) = identified_circuit(profile) {
        v.insert(Unknown::Corner, c);
        v.insert(Unknown::Sensitivity, s);
    }
    if let Some(r) = &profile.robot {
        v.insert(Unknown::JointAcceleration, r.joint_acceleration_deg_s2);
    }
    Ok(v)
}

/// `profile` with `values` put in (unknowns it does not have are ignored).
pub fn apply(profile: &Profile, values: &Values) -> Profile {
    let mut p = profile.clone();
    for (&u, &x) in values {
        match u {
            Unknown::FirstMode => {
                if let Some(c) = p.calibration.as_mut() {
                    c.first_mode_hz = Some(x);
                }
            }
            Unknown::Zeta1 => {
                p.link.damping_ratios[0] = x;
                if let Some(c) = p.calibration.as_mut() {
                    c.damping = None;
                }
            }
            Unknown::BaseAmplitude => {
                for e in &mut p.experiments {
                    match &mut e.excitation {
                        Excitation::Sine { amplitude_m, .. }
                        | Excitation::SteppedSine { amplitude_m, constant_acceleration_m_s2: None, .. } => {
                            *amplitude_m = x
                        }
                        _ => {}
                    }
                }
            }
            Unknown::Sensitivity => {
                if let SensorCircuit::Identified { volts_per_tip_metre, .. } = &mut p.sensor_circuit {
                    *volts_per_tip_metre = x;
                }
            }
            Unknown::Corner => {
                if let SensorCircuit::Identified { corner_hz, .. } = &mut p.sensor_circuit {
                    *corner_hz = x;
                }
            }
            Unknown::JointAcceleration => {
                if let Some(r) = p.robot.as_mut() {
                    r.joint_acceleration_deg_s2 = x;
                }
            }
        }
    }
    p
}

fn chain_kind(profile: &Profile) -> &'static str {
    match profile.chain {
        Chain::Rpi(_) => "rpi",
        Chain::Dspace(_) => "dspace",
        _ => "ideal",
    }
}

/// How a figure is reproduced on a profile.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Plan {
    Model,
    Settling { experiment: usize },
    Sustained { experiment: usize },
}

/// Why a figure does not apply to a profile, or how it is reproduced.
fn plan_of(profile: &Profile, f: &Figure) -> Result<Plan, String> {
    let bench = if profile.robot.is_some() { "robot" } else { "shaker" };
    if f.bench != bench {
        return Err(format!("a {} figure; this is a {bench} profile", f.bench));
    }
    if let Some(c) = &f.chain {
        if c != chain_kind(profile) {
            return Err(format!("measured with the {c} chain; this profile has the {}", chain_kind(profile)));
        }
    }
    let find = |kind: ExperimentKind| profile.experiments.iter().position(|e| e.kind == kind);
    let sustained = || {
        profile
            .experiments
            .iter()
            .position(|e| e.kind == ExperimentKind::Sustained)
            .map(|experiment| Plan::Sustained { experiment })
            .ok_or_else(|| "the profile has no sustained experiment".to_string())
    };
    match f.quantity {
        Quantity::NaturalFrequency | Quantity::GammaV => Ok(Plan::Model),
        Quantity::SensorCorner => match identified_circuit(profile) {
            Some(_) => Ok(Plan::Model),
            None => Err("the profile's sensor circuit is physical (R, C), not identified".into()),
        },
        Quantity::SettlingTime => {
            let experiment =
                find(ExperimentKind::Settling).ok_or("the profile has no settling experiment")?;
            if f.band_m.is_some()
                && !matches!(
                    profile.experiments[experiment].criterion,
                    Some(SettlingCriterion::RelativeTip { .. })
                )
            {
                return Err(
                    "the figure's band_m is on |tip − base|; the profile's settling is on the sensor".into(),
                );
            }
            Ok(Plan::Settling { experiment })
        }
        Quantity::PercentDecrease => sustained(),
        Quantity::SensorAmplitude => match sustained()? {
            Plan::Sustained { experiment }
                if matches!(profile.experiments[experiment].excitation, Excitation::Sine { .. }) =>
            {
                Ok(Plan::Sustained { experiment })
            }
            _ => Err("the sensor amplitude needs a sustained experiment with a sine excitation".into()),
        },
    }
}

/// The figures that apply to a profile, and those that do not (with why).
pub fn applicable<'a>(profile: &Profile, set: &'a FigureSet) -> (Vec<&'a Figure>, Vec<(&'a Figure, String)>) {
    let mut yes = Vec::new();
    let mut no = Vec::new();
    for f in &set.figures {
        match plan_of(profile, f) {
            Ok(_) => yes.push(f),
            Err(why) => no.push((f, why)),
        }
    }
    (yes, no)
}

/// The unknowns the weighted figures bear on, among those the profile has.
pub fn default_free(profile: &Profile, figures: &[&Figure], has: &Values) -> Vec<Unknown> {
    let mut free = std::collections::BTreeSet::new();
    for f in figures.iter().filter(|f| f.weight > 0.0) {
        match f.quantity {
            Quantity::NaturalFrequency => {
                free.insert(Unknown::FirstMode);
            }
            Quantity::SensorCorner => {
                free.insert(Unknown::Corner);
            }
            Quantity::GammaV | Quantity::SensorAmplitude => {
                free.insert(Unknown::Sensitivity);
                if f.quantity == Quantity::SensorAmplitude {
                    free.insert(Unknown::BaseAmplitude);
                }
            }
            Quantity::SettlingTime | Quantity::PercentDecrease => {
                free.insert(Unknown::Zeta1);
                let transient = profile.experiments.iter().any(|e| {
                    e.kind == ExperimentKind::Settling && matches!(e.excitation, Excitation::JointMove { .. })
                });
                if f.quantity == Quantity::SettlingTime && f.kp == 0.0 && transient {
                    free.insert(Unknown::JointAcceleration);
                }
            }
        }
    }
    free.into_iter().filter(|u| has.contains_key(u)).collect()
}

/// One figure against its simulation.
#[derive(Debug, Clone, PartialEq)]
pub struct FigureResult {
    pub id: String,
    pub quantity: Quantity,
    pub kp: f64,
    pub unit: String,
    pub published: f64,
    pub simulated: f64,
    /// `simulated/published − 1`.
    pub residual: f64,
    pub weight: f64,
    /// How it was obtained (stop phases settled, which signal, clipping).
    pub note: String,
}

/// A run the figures need.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Need {
    Settling { experiment: usize, kp: f64, phases: usize },
    Sustained { experiment: usize, kp: f64 },
}

#[derive(Debug, Clone, PartialEq)]
enum Got {
    Settling { times: Vec<Option<f64>>, record_s: f64 },
    Sustained(crate::experiment::sustained::SustainedResult),
}

/// How many worker threads to use for a figure evaluation's runs.
fn workers() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get()).min(8)
}

fn run_needs(
    profile: &Profile,
    model: &ModalModel,
    base_dir: &Path,
    needs: &[Need],
) -> Result<Vec<Got>, IdentifyError> {
    // Every (need, phase) is one case.
    let mut cases: Vec<(usize, Case)> = Vec::new();
    for (i, n) in needs.iter().enumerate() {
        match *n {
            Need::Settling { experiment, kp, phases } => {
                let sine = matches!(profile.experiments[experiment].excitation, Excitation::Sine { .. });
                for p in 0..phases {
                    let phase_rad = sine.then(|| TAU * p as f64 / phases as f64);
                    cases.push((
                        i,
                        Case {
                            experiment,
                            kp,
                            kind: CaseKind::Settling { phase_index: p, phase_rad },
                            reference_only: false,
                            csv_rate_hz: None,
                            // Only the settling time is used: the Kp 0 runs end
                            // once their energy keeps them inside the band.
                            end_when_settled: true,
                        },
                    ));
                }
            }
            Need::Sustained { experiment, kp } => cases.push((
                i,
                Case {
                    experiment,
                    kp,
                    kind: CaseKind::Sustained,
                    reference_only: false,
                    csv_rate_hz: None,
                    end_when_settled: false,
                },
            )),
        }
    }
    // As a headless run: the settling phases of an experiment share their excitation.
    let plan: Vec<Case> = cases.iter().map(|(_, c)| c.clone()).collect();
    let out: Vec<Option<Result<CaseOutcome, String>>> = run_all(profile, model, base_dir, &plan, workers())
        .into_iter()
        .map(|r| Some(r.map(|run| run.outcome)))
        .collect();
    let mut got: Vec<Option<Got>> = vec![None; needs.len()];
    for ((i, case), r) in cases.iter().zip(out) {
        let outcome = r.unwrap_or_else(|| Err("not run".into())).map_err(|m| {
            IdentifyError::Fit(format!(
                "experiment {:?} at Kp {}: {m}",
                profile.experiments[case.experiment].name, case.kp
            ))
        })?;
        match outcome {
            CaseOutcome::Settling(s) => {
                let record_s = profile.experiments[case.experiment]
                    .record_s
                    .unwrap_or(crate::headless::cases::DEFAULT_RECORD_S);
                match got[*i].get_or_insert_with(|| Got::Settling { times: Vec::new(), record_s }) {
                    Got::Settling { times, .. } => times.push(s.settling_time_s),
                    Got::Sustained(_) => {}
                }
            }
            CaseOutcome::Sustained(s) => got[*i] = Some(Got::Sustained(s)),
            CaseOutcome::Sweep(_) => {}
        }
    }
    got.into_iter().map(|g| g.ok_or_else(|| IdentifyError::Fit("a run gave no result".into()))).collect()
}

/// `|jω/(jω + ω_c)|` at `f`.
fn high_pass_gain(f_hz: f64, corner_hz: f64) -> f64 {
    f_hz / (f_hz * f_hz + corner_hz * corner_hz).sqrt()
}

/// Reproduce every figure in `figures` (all must apply) on `profile` with
/// `values` put in. `base_dir` is where the profile's data files are.
pub fn evaluate(
    profile: &Profile,
    base_dir: &Path,
    figures: &[&Figure],
    values: &Values,
) -> Result<Vec<FigureResult>, IdentifyError> {
    let mut p = apply(profile, values);
    // A figure's own band is a settling experiment of its own.
    let mut plans = Vec::new();
    for f in figures {
        let mut plan =
            plan_of(&p, f).map_err(|why| IdentifyError::Input(format!("figure \"{}\": {why}", f.id)))?;
        if let (Plan::Settling { experiment }, Some(band_m)) = (plan, f.band_m) {
            let same = matches!(p.experiments[experiment].criterion, Some(SettlingCriterion::RelativeTip { band_m: b }) if b == band_m);
            if !same {
                let mut e = p.experiments[experiment].clone();
                e.criterion = Some(SettlingCriterion::RelativeTip { band_m });
                e.name = format!("{}_band_{band_m}", e.name);
                p.experiments.push(e);
                plan = Plan::Settling { experiment: p.experiments.len() - 1 };
            }
        }
        plans.push(plan);
    }
    let model = build_model(&p).map_err(|e| IdentifyError::Input(e.to_string()))?;
    let first = &model.modes[0];
    let corner_hz = model.sensor_corner_rad_s / TAU;
    let volts_per_tip =
        if first.tip_shape != 0.0 { first.sensor_sensitivity / first.tip_shape } else { f64::NAN };
    let mut needs: Vec<Need> = Vec::new();
    let mut need = |n: Need| match needs.iter().position(|m| *m == n) {
        Some(i) => i,
        None => {
            needs.push(n);
            needs.len() - 1
        }
    };
    let mut idx: Vec<(Option<usize>, Option<usize>)> = Vec::new();
    for (f, plan) in figures.iter().zip(&plans) {
        idx.push(match *plan {
            Plan::Model => (None, None),
            Plan::Settling { experiment } => {
                let e = &p.experiments[experiment];
                let phases = match e.excitation {
                    Excitation::Sine { .. } => {
                        e.stop_phases.unwrap_or(crate::headless::cases::DEFAULT_STOP_PHASES)
                    }
                    _ => 1,
                };
                (Some(need(Need::Settling { experiment, kp: f.kp, phases })), None)
            }
            Plan::Sustained { experiment } => {
                let reference = need(Need::Sustained { experiment, kp: 0.0 });
                let at = (f.kp != 0.0).then(|| need(Need::Sustained { experiment, kp: f.kp }));
                (Some(reference), at)
            }
        });
    }
    let got = run_needs(&p, &model, base_dir, &needs)?;
    let mut results = Vec::new();
    for ((f, plan), (a, b)) in figures.iter().zip(&plans).zip(idx) {
        let (simulated, note) = match (f.quantity, plan) {
            (Quantity::NaturalFrequency, _) => (first.frequency_hz, "the model's first mode".to_string()),
            (Quantity::SensorCorner, _) => (corner_hz, "the identified circuit's corner".to_string()),
            (Quantity::GammaV, _) => {
                let per_m = 1.0 / (volts_per_tip * high_pass_gain(first.frequency_hz, corner_hz));
                let scale = match f.unit.as_str() {
                    "cm/V" => 100.0,
                    "mm/V" => 1000.0,
                    _ => 1.0,
                };
                (per_m * scale, format!("1/(S·|jω/(jω+ω_c)|) at {:.3} Hz", first.frequency_hz))
            }
            (Quantity::SettlingTime, _) => match a.map(|i| &got[i]) {
                Some(Got::Settling { times, record_s }) => {
                    let settled: Vec<f64> = times.iter().flatten().copied().collect();
                    if settled.is_empty() {
                        (
                            *record_s,
                            format!("never settled within the {record_s} s record (counted as {record_s} s)"),
                        )
                    } else {
                        let mean = settled.iter().sum::<f64>() / settled.len() as f64;
                        (mean, format!("mean over {} of {} stop phases", settled.len(), times.len()))
                    }
                }
                _ => return Err(IdentifyError::Fit(format!("figure \"{}\": no settling run", f.id))),
            },
            (Quantity::PercentDecrease, Plan::Sustained { experiment }) => {
                let (Some(Got::Sustained(r0)), Some(Got::Sustained(rk))) =
                    (a.map(|i| &got[i]), b.map(|i| &got[i]))
                else {
                    return Err(IdentifyError::Fit(format!("figure \"{}\": no sustained runs", f.id)));
                };
                let on_sensor = p.experiments[*experiment].measure == Some(MeasureOn::SensorVoltage);
                let clipped = r0.reading_clipped || rk.reading_clipped;
                let (u, c, on) = match (on_sensor, clipped, r0.relative_tip_peak_m, rk.relative_tip_peak_m) {
                    (true, true, Some(t0), Some(tk)) => {
                        (t0, tk, "the true |tip − base| (the sensor reading clips)")
                    }
                    (true, _, _, _) => (r0.amplitude, rk.amplitude, "the sensor reading"),
                    _ => (r0.amplitude, rk.amplitude, "|tip − base|"),
                };
                let d = if u > 0.0 { 100.0 * (1.0 - c / u) } else { f64::NAN };
                (d, format!("on {on}"))
            }
            (Quantity::SensorAmplitude, Plan::Sustained { experiment }) => {
                let Some(Got::Sustained(r0)) = a.map(|i| &got[i]) else {
                    return Err(IdentifyError::Fit(format!("figure \"{}\": no sustained run", f.id)));
                };
                let f_hz = match p.experiments[*experiment].excitation {
                    Excitation::Sine { frequency_hz, .. } => frequency_hz,
                    _ => first.frequency_hz,
                };
                let tip = r0.relative_tip_peak_m.unwrap_or(f64::NAN);
                (
                    tip * volts_per_tip * high_pass_gain(f_hz, corner_hz),
                    format!("steady |tip − base| {:.3} mm through the sensor at {f_hz} Hz", 1e3 * tip),
                )
            }
            _ => return Err(IdentifyError::Fit(format!("figure \"{}\": no way to reproduce it", f.id))),
        };
        results.push(FigureResult {
            id: f.id.clone(),
            quantity: f.quantity,
            kp: f.kp,
            unit: f.unit.clone(),
            published: f.value,
            simulated,
            residual: simulated / f.value - 1.0,
            weight: f.weight,
            note,
        });
    }
    Ok(results)
}

/// How to fit.
#[derive(Debug, Clone, PartialEq)]
pub struct FiguresOptions {
    /// The unknowns to fit; the others keep their starting values.
    pub free: Vec<Unknown>,
    /// Starting values (every unknown of the profile).
    pub start: Values,
    pub max_iters: u64,
}

/// The fit's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct FiguresFit {
    pub values: Values,
    pub free: Vec<Unknown>,
    pub results: Vec<FigureResult>,
    /// `Σ w r²` at the optimum.
    pub objective: f64,
    /// Standard errors of the free unknowns (relative; NaN when not enough
    /// weighted figures or a singular Jacobian).
    pub relative_sigmas: Vec<f64>,
    pub warnings: Vec<String>,
    pub iterations: u64,
    /// Whether Nelder–Mead stopped on its tolerance (the spread of the
    /// simplex's costs below 10⁻¹²) rather than at the iteration cap.
    pub converged: bool,
    pub evaluations: usize,
    /// The final simplex's size: the largest relative distance of a vertex
    /// from the best one, over the free unknowns (`|ln x − ln x_best|`).
    pub simplex_size: f64,
    /// The relative standard errors that an error of 1 % in every weighted
    /// figure would give (from the same Jacobian, not scaled by the
    /// residual): what fixes the unknowns when the figures are matched
    /// exactly and the residual says nothing.
    pub sigmas_per_percent: Vec<f64>,
    /// `√(Σ w r² / (m − n))`, the scatter of the weighted residuals the
    /// standard errors are scaled by (NaN with no more figures than unknowns).
    pub residual_scale: f64,
    /// The second search from another start (None when the first did not
    /// converge, or nothing was fitted).
    pub restart: Option<RestartCheck>,
}

/// A second Nelder–Mead search from a different start, to show the first
/// did not stop on a local minimum or a flat valley.
#[derive(Debug, Clone, PartialEq)]
pub struct RestartCheck {
    /// Where it started and where it stopped.
    pub start: Values,
    pub values: Values,
    pub iterations: u64,
    pub converged: bool,
    /// Per free unknown: `|ln x₂ − ln x₁|` and the tolerance it is held to,
    /// `max(2σ, 10⁻³)` with σ the relative standard error (or the error per
    /// 1 % in the figures when the residual gives none).
    pub shifts: Vec<(Unknown, f64, f64)>,
    /// Every shift within its tolerance.
    pub agrees: bool,
}

/// The distance in ln x a restart starts at from the optimum, every free
/// unknown up.
pub const RESTART_OFFSET: f64 = 0.1;

/// The restart's initial simplex step in ln x (incommensurate with the offset).
const RESTART_STEP: f64 = 0.061_803_398_875;

fn objective(results: &[FigureResult]) -> f64 {
    results.iter().map(|r| r.weight * r.residual * r.residual).sum()
}

/// Fit the free unknowns to the weighted figures (all must apply).
pub fn fit_figures(
    profile: &Profile,
    base_dir: &Path,
    figures: &[&Figure],
    options: &FiguresOptions,
) -> Result<FiguresFit, IdentifyError> {
    let free = options.free.clone();
    let weighted: Vec<&Figure> = figures.iter().copied().filter(|f| f.weight > 0.0).collect();
    if free.is_empty() {
        return Err(IdentifyError::Input("nothing to fit: no free unknown".into()));
    }
    if weighted.is_empty() {
        return Err(IdentifyError::Input("nothing to fit to: no figure with weight > 0 applies".into()));
    }
    let values_at = |x: &[f64]| {
        let mut v = options.start.clone();
        for (u, xi) in free.iter().zip(x) {
            v.insert(*u, xi.exp());
        }
        v
    };
    let evaluations = AtomicUsize::new(0);
    let first_error: Mutex<Option<IdentifyError>> = Mutex::new(None);
    let residuals = |x: &[f64]| -> Vec<f64> {
        evaluations.fetch_add(1, Ordering::Relaxed);
        match evaluate(profile, base_dir, &weighted, &values_at(x)) {
            Ok(r) => r.iter().map(|r| r.weight.sqrt() * r.residual).collect(),
            Err(e) => {
                if let Ok(mut slot) = first_error.lock() {
                    slot.get_or_insert(e);
                }
                vec![1e3; weighted.len()]
            }
        }
    };
    let x0: Vec<f64> = free
        .iter()
        .map(|u| {
            options
                .start
                .get(u)
                .map(|v| v.ln())
                .ok_or_else(|| IdentifyError::Input(format!("the profile has no {} to fit", u.name())))
        })
        .collect::<Result<_, _>>()?;
    let cost = |x: &[f64]| -> f64 { residuals(x).iter().map(|r| r * r).sum() };
    let first = super::fit::nm_minimise_simplex(cost, &x0, 0.1, options.max_iters)?;
    if let Some(e) = first_error.lock().ok().and_then(|mut s| s.take()) {
        return Err(e);
    }
    let best = first.best.clone();
    let iterations = first.iterations;
    let simplex_size = first
        .simplex
        .iter()
        .flat_map(|v| v.iter().zip(&best).map(|(a, b)| (a - b).abs()))
        .fold(0.0, f64::max);
    // Identifiability on a 2 % log step: the residuals of x0 + 200·(u − x0)
    // at u = x0 with the routine's 10⁻⁴ step.
    const STRETCH: f64 = 200.0;
    let names: Vec<&str> = free.iter().map(|u| u.name()).collect();
    let stretched = |u: &[f64]| {
        let x: Vec<f64> = u.iter().zip(&best).map(|(ui, bi)| bi + STRETCH * (ui - bi)).collect();
        residuals(&x)
    };
    let ident = identifiability(&names, stretched, &best);
    let relative_sigmas: Vec<f64> = ident.sigmas.iter().map(|s| STRETCH * s).collect();
    let sigmas_per_percent: Vec<f64> = ident.unit_sigmas.iter().map(|s| 0.01 * STRETCH * s).collect();
    let values = values_at(&best);
    let results = evaluate(profile, base_dir, figures, &values)?;
    let mut warnings = ident.warnings.clone();
    let converged = iterations < options.max_iters;
    if !converged {
        warnings.push(format!(
            "Nelder–Mead did not converge: it stopped at its cap of {} iterations (--max-iters) with the simplex \
             still spread (size {:.1e} in ln x); the values are where it stopped, and their standard errors are \
             local ones there",
            options.max_iters, simplex_size
        ));
    }
    for (name, s) in names.iter().zip(&relative_sigmas) {
        if s.is_finite() && *s > 1.0 {
            warnings.push(format!(
                "{name} is barely fixed by these figures (± {:.0} %): the objective is nearly flat along it",
                100.0 * s
            ));
        }
    }
    if weighted.len() < free.len() {
        warnings.push(format!(
            "{} weighted figure(s) for {} free unknown(s): the fit cannot fix them all",
            weighted.len(),
            free.len()
        ));
    }
    let dof = weighted.len().saturating_sub(free.len());
    let weighted_objective: f64 =
        results.iter().filter(|r| r.weight > 0.0).map(|r| r.weight * r.residual * r.residual).sum();
    let residual_scale = if dof > 0 { (weighted_objective / dof as f64).sqrt() } else { f64::NAN };
    // The restart: every free unknown 10 % (in ln x) up from the optimum,
    // searched again with the same cap.
    let restart = if converged {
        let x1: Vec<f64> = best.iter().map(|b| b + RESTART_OFFSET).collect();
        // Its first simplex is not the first search's 0.1 in ln x: with the
        // same step, one reflection lands back exactly on the optimum (the
        // start is 0.1 off it), and the check would prove nothing.
        let second = super::fit::nm_minimise_simplex(cost, &x1, RESTART_STEP, options.max_iters)?;
        if let Some(e) = first_error.lock().ok().and_then(|mut s| s.take()) {
            return Err(e);
        }
        let shifts: Vec<(Unknown, f64, f64)> = free
            .iter()
            .enumerate()
            .map(|(k, u)| {
                let sigma = if relative_sigmas[k].is_finite() && relative_sigmas[k] > 0.0 {
                    relative_sigmas[k]
                } else {
                    sigmas_per_percent[k]
                };
                let tolerance = if sigma.is_finite() { (2.0 * sigma).max(1e-3) } else { 1e-3 };
                (*u, (second.best[k] - best[k]).abs(), tolerance)
            })
            .collect();
        let agrees = second.iterations < options.max_iters && shifts.iter().all(|(_, d, t)| d <= t);
        if !agrees {
            let worst: Vec<String> = shifts
                .iter()
                .filter(|(_, d, t)| d > t)
                .map(|(u, d, t)| format!("{} by {:.2} % (tolerance {:.2} %)", u.name(), 100.0 * d, 100.0 * t))
                .collect();
            warnings.push(if second.iterations >= options.max_iters {
                format!(
                    "the restart check did not converge within {} iterations (--max-iters): the optimum is not \
                     confirmed from a second start",
                    options.max_iters
                )
            } else {
                format!(
                    "a second search from {:.0} % off the optimum stopped elsewhere: {}; the objective has more \
                     than one minimum or a flat valley here, and the values depend on the start",
                    100.0 * RESTART_OFFSET,
                    worst.join(", ")
                )
            });
        }
        Some(RestartCheck {
            start: values_at(&x1),
            values: values_at(&second.best),
            iterations: second.iterations,
            converged: second.iterations < options.max_iters,
            shifts,
            agrees,
        })
    } else {
        None
    };
    Ok(FiguresFit {
        objective: objective(&results),
        relative_sigmas,
        values,
        free,
        results,
        warnings,
        iterations,
        converged,
        evaluations: evaluations.load(Ordering::Relaxed),
        simplex_size,
        sigmas_per_percent,
        residual_scale,
        restart,
    })
}

/// `x` with `digits` significant digits, as short as it goes.
pub fn significant(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let e = x.abs().log10().floor() as i32;
    let s = format!("{:.*e}", digits.saturating_sub(1), x);
    let v: f64 = s.parse().unwrap_or(x);
    if (-4..6).contains(&e) {
        let decimals = (digits as i32 - 1 - e).max(0) as usize;
        let t = format!("{v:.decimals$}");
        let t = if t.contains('.') { t.trim_end_matches('0').trim_end_matches('.').to_string() } else { t };
        if t.contains('.') || t.contains('e') {
            t
        } else {
            format!("{t}.0")
        }
    } else {
        let (m, ex) = s.split_once('e').unwrap_or((&s, "0"));
        let m = if m.contains('.') { m.trim_end_matches('0').trim_end_matches('.') } else { m };
        let m = if m.contains('.') { m.to_string() } else { format!("{m}.0") };
        format!("{m}e{ex}")
    }
}

/// A figure's value as printed: `22.7 s`, `89.9 %`.
pub fn with_unit(x: f64, unit: &str) -> String {
    match unit {
        "%" => format!("{} %", significant(x, 4)),
        _ => format!("{} {unit}", significant(x, 4)),
    }
}

/// The markdown rows of a profile's figures against their simulation:
/// `| profile | figure | Kp | paper | simulated | residual | fitted |`.
pub fn markdown_rows(profile: &str, results: &[FigureResult]) -> String {
    let mut out = String::new();
    for r in results {
        out.push_str(&format!(
            "| `{profile}` | {} | {} | {} | {} | {:+.1} % | {} |\n",
            r.id,
            r.kp,
            with_unit(r.published, &r.unit),
            with_unit(r.simulated, &r.unit),
            100.0 * r.residual,
            if r.weight > 0.0 {
                format!("yes ({})", significant(r.weight, 3))
            } else {
                "no (prediction)".into()
            }
        ));
    }
    out
}

/// The header of [`markdown_rows`].
pub const MARKDOWN_HEADER: &str =
    "| profile | figure | Kp | paper | simulated | residual | fitted to |\n|---|---|---|---|---|---|---|\n";

#[cfg(test)]
mod tests {
    use super::significant;

    #[test]
    fn significant_digits_are_short_and_round_trip() {
        assert_eq!(significant(0.0057641234, 5), "0.0057641");
        assert_eq!(significant(7.04e-5, 5), "7.04e-5");
        assert_eq!(significant(1508.04, 5), "1508.0");
        assert_eq!(significant(2.763, 5), "2.763");
        assert_eq!(significant(1000.0, 5), "1000.0");
        assert_eq!(significant(22.654, 4), "22.65");
        for x in [0.0057641, 7.0412e-5, 1508.3, 123456.0, 3.59] {
            let s = significant(x, 5);
            let back: f64 = s.parse().unwrap();
            assert!((back / x - 1.0).abs() < 1e-4, "{x} → {s}");
        }
    }
}
