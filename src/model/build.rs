//! From a profile to the [`ModalModel`]: the FE modes of the link ([`super::fe`]),
//! the calibration, the damping and the piezo couplings of Eqs 11–13.
//!
//! Per mode `n` (docs/model.md §2–3, all SI, mass-normalised modes):
//!
//! - **Calibration.** Table 2 alone does not give the measured first mode.
//!   When `calibration.first_mode_hz` is set, EI(y) is scaled uniformly by
//!   `(f_target/f_uncal)²`; the shapes do not change and every ωₙ scales by
//!   `f_target/f_uncal`. The factor is reported, never hidden.
//! - **Damping.** ζₙ from `link.damping_ratios` (modes beyond the list reuse its
//!   last entry). With `calibration.damping`, ζ₁ comes from the logged free
//!   decay: the envelope `A0·e^{−ζ₁ω₁t}` reaches the band at `t_s`, so
//!   `ζ₁ = ln(A0/band)/(ω₁ t_s)` (logarithmic decrement), with the calibrated ω₁.
//! - **Participation** `Γₙ = ∫ρAφₙ dy + Mt φₙ(L)` (Eq 8's forcing, with ρA kept
//!   inside the integral).
//! - **Actuator coupling** `χₙ = ϑ_face (φₙ'(y4) − φₙ'(y3))` over the actuator's
//!   ACTIVE span. Eq 12 misprints `y1, y2` there. Eq 4's pair value
//!   `ē31 W/h_p [(h_p + h/2)² − h²/4] = ē31 W (h_p + h)` is for both faces
//!   driven together; the bench drives one face at a time, so
//!   `ϑ_face = |ē31| W_active (h_p + h)/2`.
//! - **Sensor coupling** `κₙ = |ē31| W_s,active (h_s + h)/2 (φₙ'(y2) − φₙ'(y1))`:
//!   the charge on one sensor face per unit modal coordinate, by reciprocity
//!   with the actuator's ϑ (Table 2's 0.34 is the material k31, not this κ).
//!   With |ē31| in both, `χ₁κ₁ > 0` is the stabilising wiring; higher modes keep
//!   their physical sign relative to mode 1.
//! - **Sensor circuit** (Eq 13). Physical `R, C`: `ω_c = 1/(2RC)`, `sₙ = κₙ/C`.
//!   Identified: `ω_c = 2π·corner_hz`, `s₁ = volts_per_tip_metre·φ₁(L)` and
//!   `sₙ = s₁ κₙ/κ₁`.

use std::sync::Mutex;

use crate::profile::{Calibration, Patch, PatchRole, Profile, SensorCircuit};

use super::fe::{active_span, BeamLayout, FeError, FeModes};
use super::{CalibrationReport, ModalModel, Mode};

/// The most modes a model keeps (the profile's `model.modes`).
pub const MAX_MODES: usize = 6;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    #[error("model.modes = {0}: the model keeps 1 to {MAX_MODES} modes; set [model] modes in that range")]
    ModeCount(usize),
    #[error(
        "the profile has {count} {role} patch(es); it needs exactly one [[patch]] with role = \"{role}\""
    )]
    PatchCount { role: &'static str, count: usize },
    #[error(
        "{role} patch: active length {active_m} m must be positive and no longer than its span \
         [{start_m}, {end_m}] m (check active_length_m, start_m, end_m)"
    )]
    ActiveSpan { role: &'static str, active_m: f64, start_m: f64, end_m: f64 },
    #[error("{role} patch: {field} = {value} must be positive and finite")]
    PatchValue { role: &'static str, field: &'static str, value: f64 },
    #[error("link.damping_ratios must list at least one ratio in (0, 1); got {0:?}")]
    DampingRatios(Vec<f64>),
    #[error("sensor_circuit.{field} = {value} must be positive and finite")]
    SensorCircuit { field: &'static str, value: f64 },
    #[error("calibration.first_mode_hz = {0} must be positive and finite")]
    CalibrationFrequency(f64),
    #[error(
        "calibration.damping: need settling_time_s > 0 and initial_amplitude_m > band_m > 0 \
         (got t = {settling_time_s} s, A0 = {initial_amplitude_m} m, band = {band_m} m)"
    )]
    DampingCalibration { settling_time_s: f64, initial_amplitude_m: f64, band_m: f64 },
    #[error("the sensor patch does not feel mode 1 (κ₁ = {0}); move it off a node of the curvature")]
    SensorBlind(f64),
    #[error(transparent)]
    Fe(#[from] FeError),
}

/// The modal model of the link in `profile`, calibrated as the profile says.
pub fn build_model(profile: &Profile) -> Result<ModalModel, ModelError> {
    Ok(build_model_with_shapes(profile)?.0)
}

/// [`build_model`] and the calibrated FE modes behind it (for plotting mode
/// shapes or evaluating φ and φ' elsewhere on the link).
pub fn build_model_with_shapes(profile: &Profile) -> Result<(ModalModel, FeModes), ModelError> {
    let n_modes = profile.model.modes;
    if !(1..=MAX_MODES).contains(&n_modes) {
        return Err(ModelError::ModeCount(n_modes));
    }
    let sensor = single_patch(&profile.patches, PatchRole::Sensor)?;
    let actuator = single_patch(&profile.patches, PatchRole::Actuator)?;
    let link = &profile.link;
    if link.damping_ratios.is_empty() || link.damping_ratios.iter().any(|z| !(0.0..1.0).contains(z)) {
        return Err(ModelError::DampingRatios(link.damping_ratios.clone()));
    }

    let layout = BeamLayout::from_link(link, &profile.patches);
    let uncalibrated = solve_fe(&layout, profile.model.elements, n_modes)?;
    let uncalibrated_hz = uncalibrated.frequency_hz(0)?;
    let stiffness_scale = match profile.calibration.as_ref().and_then(|c| c.first_mode_hz) {
        Some(f) if f.is_finite() && f > 0.0 => (f / uncalibrated_hz).powi(2),
        Some(f) => return Err(ModelError::CalibrationFrequency(f)),
        None => 1.0,
    };
    let fe = uncalibrated.with_stiffness_scale(stiffness_scale)?;

    let h = link.thickness_m;
    let (y1, y2) = active_span(sensor);
    let (y3, y4) = active_span(actuator);
    // One face's moment per volt (half of Eq 4's pair value) and, by
    // reciprocity, one sensor face's charge per unit curvature jump.
    let theta_face = actuator.e31_c_m2.abs() * actuator.active_width_m * (actuator.thickness_m + h) / 2.0;
    let sensor_face = sensor.e31_c_m2.abs() * sensor.active_width_m * (sensor.thickness_m + h) / 2.0;

    let mut modes = Vec::with_capacity(n_modes);
    for n in 0..n_modes {
        let actuator_coupling = theta_face * (fe.slope(n, y4)? - fe.slope(n, y3)?);
        let sensor_coupling = sensor_face * (fe.slope(n, y2)? - fe.slope(n, y1)?);
        let last = link.damping_ratios.len() - 1;
        modes.push(Mode {
            frequency_hz: fe.frequency_hz(n)?,
            damping_ratio: link.damping_ratios[n.min(last)],
            tip_shape: fe.tip_shape(n)?,
            participation: fe.participation(n)?,
            actuator_coupling,
            sensor_coupling,
            sensor_sensitivity: 0.0,
        });
    }
    if let Some(zeta) = calibrated_damping(profile.calibration.as_ref(), modes[0].omega())? {
        modes[0].damping_ratio = zeta;
    }
    let sensor_corner_rad_s = apply_sensor_circuit(&profile.sensor_circuit, &mut modes)?;

    let model = ModalModel {
        modes,
        sensor_corner_rad_s,
        length_m: link.length_m,
        calibration: CalibrationReport { uncalibrated_first_mode_hz: uncalibrated_hz, stiffness_scale },
    };
    Ok((model, fe))
}

/// [`FeModes::solve`], remembering the last solve: the figures fit builds
/// the model once per trial, hundreds of times, with only the damping, the
/// sensor circuit or the excitation changed, and the FE eigenproblem is most
/// of a build (about 6 % of a bench_shaker fit). The key is the layout's
/// `Debug` text (every number in its shortest exact form, so two layouts
/// share it only when they are the same bit for bit, −0 and 0 apart), the
/// mesh and the mode count; a hit is the clone of what the same solve gave.
fn solve_fe(layout: &BeamLayout, elements: usize, modes: usize) -> Result<FeModes, FeError> {
    static LAST: Mutex<Option<(String, FeModes)>> = Mutex::new(None);
    let key = format!("{layout:?} {elements} {modes}");
    if let Some((_, fe)) = LAST.lock().ok().as_deref().and_then(|l| l.as_ref()).filter(|(k, _)| *k == key) {
        return Ok(fe.clone());
    }
    let fe = FeModes::solve(layout, elements, modes)?;
    if let Ok(mut last) = LAST.lock() {
        *last = Some((key, fe.clone()));
    }
    Ok(fe)
}

fn role_name(role: PatchRole) -> &'static str {
    match role {
        PatchRole::Sensor => "sensor",
        PatchRole::Actuator => "actuator",
    }
}

/// The one patch pair of `role`, with the values the couplings use checked.
fn single_patch(patches: &[Patch], role: PatchRole) -> Result<&Patch, ModelError> {
    let name = role_name(role);
    let mut found = patches.iter().filter(|p| p.role == role);
    let (Some(patch), None) = (found.next(), found.next()) else {
        return Err(ModelError::PatchCount {
            role: name,
            count: patches.iter().filter(|p| p.role == role).count(),
        });
    };
    for (field, value) in [
        ("thickness_m", patch.thickness_m),
        ("width_m", patch.width_m),
        ("active_width_m", patch.active_width_m),
        ("density_kg_m3", patch.density_kg_m3),
        ("youngs_modulus_pa", patch.youngs_modulus_pa),
    ] {
        if !(value.is_finite() && value > 0.0) {
            return Err(ModelError::PatchValue { role: name, field, value });
        }
    }
    if !patch.e31_c_m2.is_finite() || patch.e31_c_m2 == 0.0 {
        return Err(ModelError::PatchValue {
            role: name,
            field: "e31_c_m2 (magnitude)",
            value: patch.e31_c_m2,
        });
    }
    let a = patch.active_length_m;
    if !(a.is_finite() && a > 0.0 && a <= patch.end_m - patch.start_m) {
        return Err(ModelError::ActiveSpan {
            role: name,
            active_m: a,
            start_m: patch.start_m,
            end_m: patch.end_m,
        });
    }
    Ok(patch)
}

/// ζ₁ from the logged free decay, if the profile gives one.
fn calibrated_damping(calibration: Option<&Calibration>, omega1: f64) -> Result<Option<f64>, ModelError> {
    let Some(d) = calibration.and_then(|c| c.damping.as_ref()) else {
        return Ok(None);
    };
    let ok = d.settling_time_s.is_finite()
        && d.settling_time_s > 0.0
        && d.band_m.is_finite()
        && d.band_m > 0.0
        && d.initial_amplitude_m.is_finite()
        && d.initial_amplitude_m > d.band_m;
    if !ok {
        return Err(ModelError::DampingCalibration {
            settling_time_s: d.settling_time_s,
            initial_amplitude_m: d.initial_amplitude_m,
            band_m: d.band_m,
        });
    }
    Ok(Some((d.initial_amplitude_m / d.band_m).ln() / (omega1 * d.settling_time_s)))
}

/// Fills `sensor_sensitivity` of every mode and returns ω_c (Eq 13).
fn apply_sensor_circuit(circuit: &SensorCircuit, modes: &mut [Mode]) -> Result<f64, ModelError> {
    let positive = |field: &'static str, value: f64| {
        if value.is_finite() && value > 0.0 {
            Ok(value)
        } else {
            Err(ModelError::SensorCircuit { field, value })
        }
    };
    match *circuit {
        SensorCircuit::Physical { resistance_ohm, capacitance_f } => {
            let r = positive("resistance_ohm", resistance_ohm)?;
            let c = positive("capacitance_f", capacitance_f)?;
            modes.iter_mut().for_each(|m| m.sensor_sensitivity = m.sensor_coupling / c);
            Ok(1.0 / (2.0 * r * c))
        }
        SensorCircuit::Identified { corner_hz, volts_per_tip_metre } => {
            let corner = positive("corner_hz", corner_hz)?;
            let volts = positive("volts_per_tip_metre", volts_per_tip_metre)?;
            let kappa1 = modes[0].sensor_coupling;
            if !(kappa1.is_finite() && kappa1 > 0.0) {
                return Err(ModelError::SensorBlind(kappa1));
            }
            let s1 = volts * modes[0].tip_shape;
            modes.iter_mut().for_each(|m| m.sensor_sensitivity = s1 * m.sensor_coupling / kappa1);
            Ok(2.0 * std::f64::consts::PI * corner)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::fe::patch_pair_section;
    use crate::profile::{load_profile, DampingCalibration};

    /// The shipped bench, with the patch layout and the physical sensor circuit
    /// the hand numbers below were worked out for (sensor 5–21 mm, actuator
    /// 25–91 mm, R = 15 MΩ, C = 7.89 nF), so the shipped profile can move on.
    fn shaker() -> Profile {
        let mut p = load_profile("bench_shaker").expect("shipped profile");
        let s = &mut p.patches[0];
        assert_eq!(s.role, crate::profile::PatchRole::Sensor);
        (s.start_m, s.end_m) = (0.005, 0.021);
        let a = &mut p.patches[1];
        assert_eq!(a.role, crate::profile::PatchRole::Actuator);
        (a.start_m, a.end_m) = (0.025, 0.091);
        p.sensor_circuit =
            crate::profile::SensorCircuit::Physical { resistance_ohm: 15.0e6, capacitance_f: 7.89e-9 };
        p.link.damping_ratios = vec![0.006, 0.01, 0.01];
        if let Some(c) = p.calibration.as_mut() {
            c.damping = None;
        }
        p
    }

    #[test]
    fn the_remembered_fe_solve_is_the_solve_of_the_same_layout_only() {
        // Alternate two layouts (the tip mass doubled in the second) with
        // another damping in between: each build is what a fresh solve of
        // its own layout gives, whatever came before.
        let a = shaker();
        let mut b = shaker();
        b.link.tip_mass_kg *= 2.0;
        let mut a_damped = shaker();
        a_damped.link.damping_ratios = vec![0.02, 0.01, 0.01];
        let fresh = |p: &Profile| {
            let layout = BeamLayout::from_link(&p.link, &p.patches);
            FeModes::solve(&layout, p.model.elements, p.model.modes).expect("solves")
        };
        let (fe_a, fe_b) = (fresh(&a), fresh(&b));
        assert!(fe_a != fe_b);
        for p in [&a, &b, &a, &a_damped, &b, &b] {
            let (model, fe) = build_model_with_shapes(p).expect("builds");
            let want = if p.link.tip_mass_kg == a.link.tip_mass_kg { &fe_a } else { &fe_b };
            let stiffness = model.calibration.stiffness_scale;
            assert_eq!(fe, want.clone().with_stiffness_scale(stiffness).expect("scales"));
            assert_eq!(model.calibration.uncalibrated_first_mode_hz, want.frequency_hz(0).expect("mode 1"));
            assert_eq!(model.modes[0].damping_ratio, p.link.damping_ratios[0]);
        }
    }

    #[test]
    fn mode_count_outside_one_to_six_is_an_error() {
        let mut p = shaker();
        for bad in [0, 7] {
            p.model.modes = bad;
            let err = build_model(&p).unwrap_err();
            assert_eq!(err, ModelError::ModeCount(bad));
            assert!(err.to_string().contains("1 to 6"), "{err}");
        }
        for good in [1, 6] {
            p.model.modes = good;
            assert_eq!(build_model(&p).unwrap().modes.len(), good);
        }
    }

    #[test]
    fn calibration_scales_every_frequency_by_the_same_factor() {
        let mut p = shaker();
        p.model.modes = 4;
        let calibrated = build_model(&p).unwrap();
        p.calibration = None;
        let raw = build_model(&p).unwrap();
        assert_eq!(raw.calibration.stiffness_scale, 1.0);
        let scale = calibrated.calibration.stiffness_scale;
        assert!((calibrated.first().frequency_hz - 3.59).abs() < 1e-9);
        assert_eq!(calibrated.calibration.uncalibrated_first_mode_hz, raw.first().frequency_hz);
        for (c, r) in calibrated.modes.iter().zip(&raw.modes) {
            assert!((c.frequency_hz / r.frequency_hz - scale.sqrt()).abs() < 1e-12);
            // Mass and shapes are untouched by a stiffness scale.
            assert_eq!((c.tip_shape, c.participation), (r.tip_shape, r.participation));
            assert_eq!((c.actuator_coupling, c.sensor_coupling), (r.actuator_coupling, r.sensor_coupling));
        }
    }

    #[test]
    fn damping_list_is_extended_and_the_free_decay_replaces_mode_one() {
        let mut p = shaker();
        p.model.modes = 4;
        p.link.damping_ratios = vec![0.006, 0.02];
        let m = build_model(&p).unwrap();
        let zeta: Vec<f64> = m.modes.iter().map(|m| m.damping_ratio).collect();
        assert_eq!(zeta, vec![0.006, 0.02, 0.02, 0.02]);
        // Free decay 10 mm → 0.35 mm in 22.7 s at 3.59 Hz:
        // ln(0.01/0.00035) = ln 28.5714 = 3.35241; ω₁ = 2π·3.59 = 22.5566 rad/s;
        // ζ₁ = 3.35241/(22.5566·22.7) = 0.0065473.
        let decay = DampingCalibration {
            settling_time_s: 22.7,
            initial_amplitude_m: 0.01,
            band_m: 0.00035,
            source: String::new(),
        };
        p.calibration.as_mut().expect("bench_shaker is calibrated").damping = Some(decay.clone());
        let m = build_model(&p).unwrap();
        assert!((m.first().damping_ratio - 0.0065473).abs() < 1e-7, "{}", m.first().damping_ratio);
        assert_eq!(m.modes[1].damping_ratio, 0.02);
        let bad = DampingCalibration { band_m: 0.02, ..decay };
        p.calibration.as_mut().expect("calibrated").damping = Some(bad);
        assert!(matches!(build_model(&p), Err(ModelError::DampingCalibration { .. })));
    }

    #[test]
    fn couplings_follow_the_active_span_slopes() {
        let p = shaker();
        let m = build_model(&p).unwrap();
        let fe = FeModes::solve(&BeamLayout::from_link(&p.link, &p.patches), p.model.elements, 3).unwrap();
        // One actuator face: |ē31|·W_active·(h_p + h)/2 = 11.6·0.028·0.00035 = 1.1368e-4 N·m/V,
        // half of Eq 4's pair value 11.6·0.028·0.0007 = 2.2736e-4.
        // Active span: centre (0.025 + 0.091)/2 = 0.058 ± 0.028 → [0.030, 0.086].
        let theta = 1.1368e-4;
        // One sensor face: 11.6·0.014·0.00035 = 5.684e-5 C/m over its active span
        // (0.005 + 0.021)/2 = 0.013 ± 0.0035 → [0.0095, 0.0165].
        let sensor = 5.684e-5;
        for (n, mode) in m.modes.iter().enumerate() {
            let chi = theta * (fe.slope(n, 0.086).unwrap() - fe.slope(n, 0.030).unwrap());
            let kappa = sensor * (fe.slope(n, 0.0165).unwrap() - fe.slope(n, 0.0095).unwrap());
            assert!((mode.actuator_coupling / chi - 1.0).abs() < 1e-9, "χ{n}");
            assert!((mode.sensor_coupling / kappa - 1.0).abs() < 1e-9, "κ{n}");
            assert!((mode.participation - fe.participation(n).unwrap()).abs() < 1e-12);
        }
        // The stabilising wiring: χ₁κ₁ > 0 (and so χ₁s₁ > 0).
        assert!(m.first().actuator_coupling > 0.0 && m.first().sensor_coupling > 0.0);
        assert!(m.first().actuator_coupling * m.first().sensor_sensitivity > 0.0);
        // The sections the couplings sit on are the sandwich ones.
        let s = patch_pair_section(p.link.thickness_m, &p.patches[1]);
        assert!((s.bending_stiffness_n_m2 - 0.14624064).abs() < 1e-12);
    }

    #[test]
    fn physical_circuit_corner_and_sensitivity() {
        let m = build_model(&shaker()).unwrap();
        // ω_c = 1/(2·15e6·7.89e-9) = 1/0.2367 = 4.224757 rad/s.
        assert!((m.sensor_corner_rad_s - 4.224757).abs() < 1e-6);
        for mode in &m.modes {
            assert!(
                (mode.sensor_sensitivity - mode.sensor_coupling / 7.89e-9).abs()
                    < 1e-9 * mode.sensor_sensitivity.abs()
            );
        }
    }

    #[test]
    fn identified_circuit_reproduces_its_two_numbers() {
        let mut p = shaker();
        p.sensor_circuit = SensorCircuit::Identified { corner_hz: 0.5, volts_per_tip_metre: 1100.0 };
        let m = build_model(&p).unwrap();
        assert!((m.sensor_corner_rad_s - std::f64::consts::PI).abs() < 1e-12);
        let first = m.first();
        assert!((first.sensor_sensitivity / first.tip_shape - 1100.0).abs() < 1e-9);
        for mode in &m.modes[1..] {
            let ratio = mode.sensor_sensitivity / first.sensor_sensitivity;
            assert!((ratio - mode.sensor_coupling / first.sensor_coupling).abs() < 1e-12);
        }
        p.sensor_circuit = SensorCircuit::Identified { corner_hz: -1.0, volts_per_tip_metre: 1100.0 };
        assert!(matches!(build_model(&p), Err(ModelError::SensorCircuit { field: "corner_hz", .. })));
    }

    #[test]
    fn profile_mistakes_are_named() {
        let mut p = shaker();
        p.patches.truncate(1);
        let err = build_model(&p).unwrap_err();
        assert_eq!(err, ModelError::PatchCount { role: "actuator", count: 0 });
        let mut p = shaker();
        p.patches[0].active_length_m = 0.02;
        assert!(matches!(build_model(&p), Err(ModelError::ActiveSpan { role: "sensor", .. })));
        let mut p = shaker();
        p.patches[1].end_m = 0.3;
        assert!(matches!(build_model(&p), Err(ModelError::Fe(FeError::Span { .. }))));
        let mut p = shaker();
        p.link.damping_ratios.clear();
        assert!(matches!(build_model(&p), Err(ModelError::DampingRatios(_))));
        let mut p = shaker();
        p.calibration.as_mut().expect("calibrated").first_mode_hz = Some(0.0);
        assert!(matches!(build_model(&p), Err(ModelError::CalibrationFrequency(_))));
    }
}
