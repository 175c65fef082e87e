//! Fitting the model's identified constants to measured FRFs (paper section
//! 3.2), in two stages:
//!
//! 1. **Sensor circuit** (Eq 13 in identified form). For one mode the sensor
//!    voltage over the relative tip displacement does not depend on Kp or on
//!    the mode: `v / w_rel = S · jω/(jω + ω_c)`, with `S` the
//!    `volts_per_tip_metre` above the corner. The corner and `S` are fitted
//!    to every measured point of every case by weighted least squares on the
//!    complex ratio (weights: the points' standard errors), with the
//!    uncertainty from the Jacobian at the optimum.
//! 2. **First mode and ζ₁** by the paper's objective (Eq 25), summed over the
//!    Kp cases: `O = Σ Λ₁ (ω_ana/ω_exp − 1)² + Λ₂ (ζ_ana/ζ_exp − 1)²`,
//!    `Λ₁ = 0.9, Λ₂ = 0.1`, where `ω, ζ` are the half-power peak and damping
//!    of |tip/base| (Fig 8), the analytical ones taken on the same frequency
//!    grid as the measured ones (like with like: the same resolution and the
//!    same O(ζ) bias of the method). The analytical FRF is the continuous
//!    loop with the sampled loop's delay of 1.5 samples (see
//!    [`crate::model::frf::ContinuousLoop::response_delayed`]) and the circuit
//!    of stage 1.
//!
//! Both use argmin's Nelder–Mead on log-parameters (positivity for free). The
//! stiffness calibration is the fitted first mode: a uniform EI scale, so every
//! mode's frequency scales by `f₁/f₁⁰` and the shapes stay as they are.
//!
//! Identifiability: at the optimum the Jacobian `J` of the residual vector
//! (in log-parameters) is taken by central differences. A near-singular
//! `JᵀJ` (reciprocal condition number below 10⁻⁸), a parameter that does not
//! move the residuals, or a correlation above 0.99 in `(JᵀJ)⁻¹` is reported
//! as a warning naming the parameters. It is run for the fit as made and for
//! Eq 25 with the circuit free too, which tells whether Eq 25 alone (as the
//! paper used it) could have found the circuit.

use std::f64::consts::TAU;

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use nalgebra::{DMatrix, SymmetricEigen};
use num_complex::Complex64;
use serde::Serialize;

use super::estimate::{MeasuredFrf, MeasuredPoint, MIN_SENSOR_GOODNESS};
use super::frf_fit::{case_chi2, fit_frf, least_squares, left_out_rows, loop_gain_scale, FrfFitReport};
use super::IdentifyError;
use crate::measure::half_power;
use crate::model::frf::ContinuousLoop;
use crate::model::ModalModel;

/// Eq 25 weights (paper section 3.2).
pub const LAMBDA_1: f64 = 0.9;
pub const LAMBDA_2: f64 = 0.1;

/// The identified constants.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Params {
    pub first_mode_hz: f64,
    pub zeta1: f64,
    pub corner_hz: f64,
    pub volts_per_tip_metre: f64,
}

impl Params {
    /// The constants of a built model (identified-circuit form).
    pub fn of_model(model: &ModalModel) -> Params {
        let m = &model.modes[0];
        Params {
            first_mode_hz: m.frequency_hz,
            zeta1: m.damping_ratio,
            corner_hz: model.sensor_corner_rad_s / TAU,
            volts_per_tip_metre: if m.tip_shape != 0.0 {
                m.sensor_sensitivity / m.tip_shape
            } else {
                f64::NAN
            },
        }
    }

    /// `base` with these constants: all frequencies scaled by `f₁/f₁⁰`
    /// (uniform EI), ζ₁ replaced, the corner set and every sensitivity
    /// scaled so that mode 1's is `volts_per_tip_metre·φ₁(L)`.
    pub fn apply(&self, base: &ModalModel) -> ModalModel {
        let mut m = base.clone();
        let f_scale = self.first_mode_hz / base.modes[0].frequency_hz;
        let s1 = self.volts_per_tip_metre * base.modes[0].tip_shape;
        let s_scale =
            if base.modes[0].sensor_sensitivity != 0.0 { s1 / base.modes[0].sensor_sensitivity } else { 0.0 };
        for (i, mode) in m.modes.iter_mut().enumerate() {
            mode.frequency_hz *= f_scale;
            mode.sensor_sensitivity = if s_scale != 0.0 {
                mode.sensor_sensitivity * s_scale
            } else if i == 0 {
                s1
            } else {
                0.0
            };
        }
        m.modes[0].damping_ratio = self.zeta1;
        m.sensor_corner_rad_s = TAU * self.corner_hz;
        m.calibration.stiffness_scale *= f_scale * f_scale;
        m
    }
}

/// The sensor circuit's fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CircuitFit {
    pub corner_hz: f64,
    pub corner_sigma_hz: f64,
    pub volts_per_tip_metre: f64,
    pub volts_per_tip_metre_sigma: f64,
    /// +1 or −1: the sign of v/w_rel (the wiring).
    pub sign: f64,
    /// Correlation of the corner and S estimates.
    pub correlation: f64,
    /// RMS of |H_meas − H_fit|/|H_meas| over the points.
    pub rms_relative_residual: f64,
    pub points: usize,
    /// Points read within [`DEAD_ZONE_MARGIN`] dead zones: left out of the
    /// fit when enough others remain, else fitted (and flagged).
    pub near_dead_zone: usize,
    /// Whether those points are in the fit.
    pub near_dead_zone_used: bool,
}

/// One case's residual of Eq 25.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CaseResidual {
    pub kp: f64,
    pub source: String,
    pub measured_peak_hz: f64,
    pub measured_zeta: f64,
    pub fitted_peak_hz: f64,
    pub fitted_zeta: f64,
    /// `ω_ana/ω_exp − 1` and `ζ_ana/ζ_exp − 1`.
    pub frequency_residual: f64,
    pub zeta_residual: f64,
}

/// The whole fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitReport {
    pub params: Params,
    pub circuit: CircuitFit,
    /// Eq 25 at the optimum.
    pub objective: f64,
    pub cases: Vec<CaseResidual>,
    /// Standard errors of f₁ and ζ₁ from the Jacobian of Eq 25's residuals,
    /// scaled by their RMS (NaN with fewer residuals than parameters + 1).
    pub first_mode_sigma_hz: f64,
    pub zeta1_sigma: f64,
    pub warnings: Vec<String>,
    pub iterations: u64,
    /// The FRF fit that gives f₁ and ζ₁ (and their standard errors above).
    pub frf: FrfFitReport,
    /// f₁ and ζ₁ at Eq 25's own optimum (half-power, the paper's method),
    /// kept as a cross-check.
    pub eq25_first_mode_hz: f64,
    pub eq25_zeta1: f64,
    /// Warnings that concern one figure of the report, to print on its line
    /// (each is in `warnings` too).
    pub flags: Vec<Flag>,
}

/// The figure of the report a [`Flag`] concerns.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Figure {
    FirstMode,
    Zeta1,
    Sensitivity,
    /// One case of the FRF fit.
    Case {
        kp: f64,
        source: String,
    },
}

/// A warning on one figure.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Flag {
    pub figure: Figure,
    pub text: String,
}

/// A fitted window shorter than this many decay times `1/(ζ₁ω₁)` after a
/// step starts is flagged: `e^{−5}` = 0.7 % of the transient is left.
pub const MIN_SETTLE_DECAY_TIMES: f64 = 5.0;

/// A sensor reading whose amplitude is below this many diode drops loses
/// more than 0.7 % of its fundamental to the dead zone (a reading is `v` above
/// the drop, 0 below: fundamental `1 − (2/π)(asin x − x√(1 − x²))`, `x` =
/// drop/amplitude; 0.7 % at `x` = 1/4, 23 % at `x` = 0.86).
pub const DEAD_ZONE_MARGIN: f64 = 4.0;

/// A case whose reduced χ² exceeds this (alone), or this many times that of
/// the other cases under the model fitted to them, is named.
pub const CHI2_FLAG: f64 = 4.0;

/// How to fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// Feedback delay of the sampled loop, s (1.5 / sample rate).
    pub delay_s: f64,
    /// Starting values (from the profile); f₁ and ζ₁ are replaced by the
    /// half-power values of the Kp = 0 case when there is one.
    pub initial: Params,
    /// The rectifier's dead zone of the chain's reading, V (the Pi chain's
    /// diode drop; None for bipolar chains): sensor points whose amplitude
    /// is within [`DEAD_ZONE_MARGIN`] of it are left out of the circuit fit.
    pub dead_zone_v: Option<f64>,
}

pub(crate) fn nm_minimise<F: Fn(&[f64]) -> f64>(
    f: F,
    x0: &[f64],
    step: f64,
    iters: u64,
) -> Result<(Vec<f64>, f64, u64), IdentifyError> {
    nm_minimise_simplex(f, x0, step, iters).map(|r| (r.best, r.cost, r.iterations))
}

/// Where argmin's Nelder–Mead stopped.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct NmOutcome {
    pub best: Vec<f64>,
    pub cost: f64,
    pub iterations: u64,
    /// The final simplex's vertices (the best first), as the solver holds them.
    pub simplex: Vec<Vec<f64>>,
}

/// [`nm_minimise`] with the final simplex, read from the solver's state
/// (argmin serialises its solvers for checkpoints: `params` is the list of
/// `(vertex, cost)`).
pub(crate) fn nm_minimise_simplex<F: Fn(&[f64]) -> f64>(
    f: F,
    x0: &[f64],
    step: f64,
    iters: u64,
) -> Result<NmOutcome, IdentifyError> {
    struct Cost<F>(F);
    impl<F: Fn(&[f64]) -> f64> CostFunction for Cost<F> {
        type Param = Vec<f64>;
        type Output = f64;
        fn cost(&self, p: &Vec<f64>) -> Result<f64, argmin::core::Error> {
            Ok((self.0)(p))
        }
    }
    let mut simplex = vec![x0.to_vec()];
    for i in 0..x0.len() {
        let mut v = x0.to_vec();
        v[i] += step;
        simplex.push(v);
    }
    let fit_err = |e: argmin::core::Error| IdentifyError::Fit(format!("Nelder–Mead: {e}"));
    let solver = NelderMead::new(simplex).with_sd_tolerance(1e-12).map_err(fit_err)?;
    let res = Executor::new(Cost(f), solver).configure(|s| s.max_iters(iters)).run().map_err(fit_err)?;
    let state = res.state();
    let best = state
        .get_best_param()
        .cloned()
        .ok_or_else(|| IdentifyError::Fit("Nelder–Mead found no point".into()))?;
    let vertices: Vec<(Vec<f64>, f64)> = serde_json::to_value(&res.solver)
        .ok()
        .and_then(|v| v.get("params").cloned())
        .and_then(|p| serde_json::from_value(p).ok())
        .ok_or_else(|| IdentifyError::Fit("Nelder–Mead: its final simplex cannot be read".into()))?;
    Ok(NmOutcome {
        best,
        cost: state.get_best_cost(),
        iterations: state.get_iter(),
        simplex: vertices.into_iter().map(|(x, _)| x).collect(),
    })
}

/// `jω/(jω + ω_c)`.
fn high_pass(f_hz: f64, corner_hz: f64) -> Complex64 {
    let jw = Complex64::new(0.0, f_hz);
    jw / (jw + corner_hz)
}

/// Stage 1: the sensor circuit from every case's `sensor_over_relative`.
pub fn fit_circuit(
    frfs: &[MeasuredFrf],
    initial_corner_hz: f64,
    dead_zone_v: Option<f64>,
) -> Result<CircuitFit, IdentifyError> {
    // (f, H, weight = 1/(σ_rel |H|), near the dead zone)
    let all: Vec<(f64, Complex64, f64, bool)> = frfs
        .iter()
        .flat_map(|c| c.points.iter())
        .filter_map(|p| {
            let h = p.sensor_over_relative?;
            if p.sensor_goodness? < MIN_SENSOR_GOODNESS {
                return None;
            }
            let s = p.sensor_rel_sigma.unwrap_or(0.01).max(1e-4);
            let near = match (dead_zone_v, p.sensor_amplitude_v) {
                (Some(d), Some(a)) => d > 0.0 && a < DEAD_ZONE_MARGIN * d,
                _ => false,
            };
            (h.norm() > 0.0 && h.norm().is_finite()).then(|| (p.frequency_hz, h, 1.0 / (s * h.norm()), near))
        })
        .collect();
    let near_dead_zone = all.iter().filter(|p| p.3).count();
    let near_dead_zone_used = all.len() - near_dead_zone < 3;
    let pts: Vec<(f64, Complex64, f64)> =
        all.iter().filter(|p| near_dead_zone_used || !p.3).map(|p| (p.0, p.1, p.2)).collect();
    if pts.len() < 3 {
        return Err(IdentifyError::Fit(format!(
            "the sensor circuit needs at least 3 FRF points with a sensor voltage fitted with goodness ≥ \
             {MIN_SENSOR_GOODNESS}; the recordings give {}",
            pts.len()
        )));
    }
    // The best real scale (S with its sign) for a corner, in closed form.
    let scale_for = |fc: f64| {
        let (mut num, mut den) = (0.0, 0.0);
        for &(f, h, w) in &pts {
            let g = high_pass(f, fc);
            num += w * w * (g.conj() * h).re;
            den += w * w * g.norm_sqr();
        }
        num / den
    };
    let residuals = |fc: f64, s: f64| -> Vec<f64> {
        pts.iter()
            .flat_map(|&(f, h, w)| {
                let r = (h - s * high_pass(f, fc)) * w;
                [r.re, r.im]
            })
            .collect()
    };
    let sign = if scale_for(initial_corner_hz) < 0.0 { -1.0 } else { 1.0 };
    let s0 = scale_for(initial_corner_hz).abs().max(1e-12);
    let ls = least_squares(
        |x: &[f64]| Some(residuals(x[0].exp(), sign * x[1].exp())),
        &[initial_corner_hz.ln(), s0.ln()],
    )?;
    let x = ls.x;
    let (fc, s) = (x[0].exp(), x[1].exp());
    let sigma = identifiability(
        &["corner_hz", "volts_per_tip_metre"],
        |p| residuals(p[0].exp(), sign * p[1].exp()),
        &x,
    );
    let rms = (pts
        .iter()
        .map(|&(f, h, _)| ((h - sign * s * high_pass(f, fc)).norm() / h.norm()).powi(2))
        .sum::<f64>()
        / pts.len() as f64)
        .sqrt();
    Ok(CircuitFit {
        corner_hz: fc,
        corner_sigma_hz: fc * sigma.sigmas[0],
        volts_per_tip_metre: s,
        volts_per_tip_metre_sigma: s * sigma.sigmas[1],
        sign,
        correlation: sigma.correlation(0, 1),
        rms_relative_residual: rms,
        points: pts.len(),
        near_dead_zone,
        near_dead_zone_used,
    })
}

/// Half-power peak and damping of the model's |tip/base| at `freqs`.
fn model_half_power(model: &ModalModel, kp: f64, freqs: &[f64], delay_s: f64) -> Option<(f64, f64)> {
    let lp = ContinuousLoop::new(model);
    let mags: Vec<(f64, f64)> =
        freqs.iter().map(|&f| (f, lp.response_delayed(kp, f, delay_s).tip_over_base.norm())).collect();
    half_power(&mags).ok().map(|h| (h.peak_hz, h.damping_ratio))
}

/// The model's absolute tip over base FRF with `params` (for plots).
pub fn model_tip_over_base(
    base: &ModalModel,
    params: &Params,
    kp: f64,
    freqs: &[f64],
    delay_s: f64,
) -> Vec<Complex64> {
    let lp = ContinuousLoop::new(&params.apply(base));
    freqs.iter().map(|&f| lp.response_delayed(kp, f, delay_s).tip_over_base).collect()
}

/// Eq 25's weighted residuals `[√Λ₁ (ω/ω_exp − 1), √Λ₂ (ζ/ζ_exp − 1)]` per
/// case; a model whose FRF has no half-power peak on the grid gets 1e3.
fn eq25_residuals(
    base: &ModalModel,
    cases: &[(&MeasuredFrf, f64, f64)],
    p: &Params,
    delay_s: f64,
) -> Vec<f64> {
    let model = p.apply(base);
    let mut r = Vec::with_capacity(2 * cases.len());
    for &(frf, w_exp, z_exp) in cases {
        let freqs: Vec<f64> = frf.points.iter().map(|q| q.frequency_hz).collect();
        match model_half_power(&model, frf.kp, &freqs, delay_s) {
            Some((w, z)) => {
                r.push(LAMBDA_1.sqrt() * (w / w_exp - 1.0));
                r.push(LAMBDA_2.sqrt() * (z / z_exp - 1.0));
            }
            None => r.extend([1e3, 1e3]),
        }
    }
    r
}

/// Both stages. Cases whose measured FRF has no half-power result are left
/// out of Eq 25 with a warning.
pub fn fit(
    base: &ModalModel,
    frfs: &[MeasuredFrf],
    options: &FitOptions,
) -> Result<FitReport, IdentifyError> {
    let mut warnings = Vec::new();
    // Without any sensor voltage (recordings of time, base and tip only) the
    // circuit is the profile's: Kp = 0 cases do not depend on it.
    let has_sensor = frfs.iter().flat_map(|f| &f.points).any(|p| p.sensor_over_relative.is_some());
    // Sensor points the circuit fit could use, and those read near the
    // rectifier's dead zone: with fewer than 3 usable (a reading mostly in
    // the dead zone fits with a low goodness), the circuit stays the
    // profile's and the sensitivity line says why.
    let sensor_points: Vec<&MeasuredPoint> =
        frfs.iter().flat_map(|f| &f.points).filter(|p| p.sensor_over_relative.is_some()).collect();
    let usable =
        sensor_points.iter().filter(|p| p.sensor_goodness.is_some_and(|g| g >= MIN_SENSOR_GOODNESS)).count();
    let near_drop = match options.dead_zone_v {
        Some(d) if d > 0.0 => sensor_points
            .iter()
            .filter(|p| p.sensor_amplitude_v.is_some_and(|a| a < DEAD_ZONE_MARGIN * d))
            .count(),
        _ => 0,
    };
    let unfitted_circuit = has_sensor && usable < 3 && near_drop > 0;
    let circuit = if has_sensor && !unfitted_circuit {
        fit_circuit(frfs, options.initial.corner_hz, options.dead_zone_v)?
    } else {
        CircuitFit {
            corner_hz: options.initial.corner_hz,
            corner_sigma_hz: f64::NAN,
            volts_per_tip_metre: options.initial.volts_per_tip_metre,
            volts_per_tip_metre_sigma: f64::NAN,
            sign: 1.0,
            correlation: f64::NAN,
            rms_relative_residual: f64::NAN,
            points: 0,
            near_dead_zone: 0,
            near_dead_zone_used: false,
        }
    };
    let mut cases = Vec::new();
    for frf in frfs {
        match &frf.half_power {
            Some(h) => cases.push((frf, h.peak_hz, h.damping_ratio)),
            None => warnings.push(format!(
                "{} (Kp {}): left out of Eq 25: {}",
                frf.source.display(),
                frf.kp,
                frf.half_power_problem.as_deref().unwrap_or("no half-power result")
            )),
        }
    }
    if cases.is_empty() {
        let reasons: Vec<String> = frfs
            .iter()
            .map(|f| {
                format!(
                    "{} (Kp {}): {}",
                    f.source.display(),
                    f.kp,
                    f.half_power_problem.as_deref().unwrap_or("no half-power result")
                )
            })
            .collect();
        return Err(IdentifyError::Fit(format!(
            "no recording has a half-power peak, which gives the fit its starting values: {}",
            reasons.join("; ")
        )));
    }
    let mut start = Params {
        corner_hz: circuit.corner_hz,
        volts_per_tip_metre: circuit.volts_per_tip_metre,
        ..options.initial
    };
    if let Some(c0) = frfs.iter().find(|c| c.kp == 0.0) {
        if let (Some(h), Some(f)) = (c0.half_power, c0.natural_hz) {
            start.first_mode_hz = f;
            start.zeta1 = h.damping_ratio;
        }
    }
    // A case the linear model has no resonance peak for at the starting
    // values (a Pi chain's relay makes the bench's effective gain far lower
    // than Kp) cannot be fitted by Eq 25: it is left out, with a warning.
    let start_model = start.apply(base);
    cases.retain(|&(frf, _, _)| {
        let freqs: Vec<f64> = frf.points.iter().map(|q| q.frequency_hz).collect();
        let ok = model_half_power(&start_model, frf.kp, &freqs, options.delay_s).is_some();
        if !ok {
            warnings.push(format!(
                "{} (Kp {}): left out of Eq 25: the linear model has no half-power peak at this gain \
                 (the bench's response is not that of the linear loop: a relay or dead zone in the chain?)",
                frf.source.display(),
                frf.kp
            ));
        }
        ok
    });
    if cases.is_empty() {
        return Err(IdentifyError::Fit("no case left for Eq 25 (see the warnings)".into()));
    }
    let with = |x: &[f64]| Params { first_mode_hz: x[0].exp(), zeta1: x[1].exp(), ..start };
    let objective = |x: &[f64]| {
        eq25_residuals(base, &cases, &with(x), options.delay_s).iter().map(|r| r * r).sum::<f64>()
    };
    let x0 = [start.first_mode_hz.ln(), start.zeta1.ln()];
    // Two passes: the second restarts the simplex at the first's optimum.
    let (x1, _, it1) = nm_minimise(objective, &x0, 0.05, 400)?;
    let (x, o, it2) = nm_minimise(objective, &x1, 0.01, 400)?;
    let eq25 = with(&x);
    let ident = identifiability(
        &["first_mode_hz", "zeta1"],
        |p| eq25_residuals(base, &cases, &with(p), options.delay_s),
        &x,
    );
    // Eq 25's own flatness with one case (two residuals, two parameters) is
    // not a property of the estimate: only its warnings with more cases.
    if cases.len() > 1 {
        warnings.extend(ident.warnings.iter().map(|w| format!("Eq 25 cross-check: {w}")));
    }

    // The estimate: the complex tip/base FRF by weighted least squares.
    let all_frfs: Vec<&MeasuredFrf> = cases.iter().map(|c| c.0).collect();
    // Kp > 0 cases against the Kp = 0 ones, which depend on neither the
    // actuator coupling χ nor the chain's gain: one that disagrees is named
    // and left out of f₁ and ζ₁.
    let (loop_flags, left_out) = loop_cases_against_rest(base, &all_frfs, &eq25, options.delay_s)?;
    let case_frfs: Vec<&MeasuredFrf> =
        all_frfs.iter().copied().filter(|f| !left_out.iter().any(|l| std::ptr::eq(*l, *f))).collect();
    let mut frf = fit_frf(base, &case_frfs, &eq25, options.delay_s)?;
    let params = Params { first_mode_hz: frf.first_mode_hz, zeta1: frf.zeta1, ..eq25 };
    warnings.extend(frf.warnings.iter().map(|w| format!("FRF fit: {w}")));
    let mut flags = Vec::new();
    if !frf.converged {
        flags.push(Flag {
            figure: Figure::FirstMode,
            text: format!(
                "the FRF fit did not converge ({} after {} evaluations): f1 and ζ1 are where it stopped",
                frf.termination, frf.evaluations
            ),
        });
    }
    flags.extend(checks(base, &case_frfs, &frf, &circuit, &params, options));
    flags.extend(loop_flags);
    frf.cases.extend(left_out_rows(base, &left_out, &params, frf.participation, options.delay_s));
    if unfitted_circuit {
        flags.push(Flag {
            figure: Figure::Sensitivity,
            text: format!(
                "the sensor circuit is the profile's, not fitted: {near_drop} of {} sensor point(s) read below \
                 {DEAD_ZONE_MARGIN}× the rectifier's dead zone ({} V), where the reading is mostly 0, and only {usable} \
                 fit with goodness ≥ {MIN_SENSOR_GOODNESS} (3 needed): a larger excitation, or a chain without the \
                 dead zone, gives S",
                sensor_points.len(),
                options.dead_zone_v.unwrap_or(f64::NAN)
            ),
        });
    }
    if !has_sensor {
        flags.push(Flag {
            figure: Figure::Sensitivity,
            text: "no sensor voltage in the recordings: the sensor circuit is the profile's, not fitted"
                .into(),
        });
        if case_frfs.iter().any(|f| f.kp != 0.0) {
            flags.push(Flag {
                figure: Figure::FirstMode,
                text:
                    "the Kp > 0 cases depend on the sensor circuit, which is the profile's here (no sensor \
                       voltage recorded)"
                        .into(),
            });
        }
    }
    warnings.extend(flags.iter().map(|f| f.text.clone()));

    let model = params.apply(base);
    let case_rows = cases
        .iter()
        .map(|&(frf, w_exp, z_exp)| {
            let freqs: Vec<f64> = frf.points.iter().map(|q| q.frequency_hz).collect();
            let (w, z) =
                model_half_power(&model, frf.kp, &freqs, options.delay_s).unwrap_or((f64::NAN, f64::NAN));
            CaseResidual {
                kp: frf.kp,
                source: frf.source.display().to_string(),
                measured_peak_hz: w_exp,
                measured_zeta: z_exp,
                fitted_peak_hz: w,
                fitted_zeta: z,
                frequency_residual: w / w_exp - 1.0,
                zeta_residual: z / z_exp - 1.0,
            }
        })
        .collect();
    Ok(FitReport {
        params,
        circuit,
        objective: o,
        cases: case_rows,
        first_mode_sigma_hz: frf.first_mode_sigma_hz,
        zeta1_sigma: frf.zeta1_sigma,
        warnings,
        iterations: it1 + it2,
        eq25_first_mode_hz: eq25.first_mode_hz,
        eq25_zeta1: eq25.zeta1,
        frf,
        flags,
    })
}

/// The Kp > 0 cases of `frfs` checked against the FRF fit of its Kp = 0
/// cases (when it has both): a case whose reduced χ² under that fit exceeds
/// [`CHI2_FLAG`] times theirs (at least 1) disagrees. It is named with the
/// loop-gain scale that fits it ([`loop_gain_scale`]: χ, or the chain's gain,
/// off by that factor) and with f₁, ζ₁ of the fit that keeps it, and left
/// out (the second value) of the fit that gives f₁ and ζ₁.
fn loop_cases_against_rest<'a>(
    base: &ModalModel,
    frfs: &[&'a MeasuredFrf],
    start: &Params,
    delay_s: f64,
) -> Result<(Vec<Flag>, Vec<&'a MeasuredFrf>), IdentifyError> {
    let rest: Vec<&MeasuredFrf> = frfs.iter().copied().filter(|f| f.kp == 0.0).collect();
    let mut flags = Vec::new();
    let mut left_out = Vec::new();
    if rest.is_empty() || rest.len() == frfs.len() {
        return Ok((flags, left_out));
    }
    let reference = fit_frf(base, &rest, start, delay_s)?;
    let p0 = Params { first_mode_hz: reference.first_mode_hz, zeta1: reference.zeta1, ..*start };
    let limit = CHI2_FLAG * reference.chi2_reduced.max(1.0);
    for &f in frfs.iter().filter(|f| f.kp > 0.0) {
        let chi = case_chi2(base, f, &p0, reference.participation, delay_s);
        if chi.is_finite() && chi <= limit {
            continue;
        }
        left_out.push(f);
        let gain = match loop_gain_scale(base, f, &p0, reference.participation, delay_s) {
            Some((g, sigma, chi_g)) => format!(
                "a loop gain {g:.3} ± {sigma:.3} × the model's fits it ({:.1}× its errors): the actuator \
                 coupling χ (the patch's constants) or the chain's gain is likely {:+.0} % off the profile's",
                chi_g.sqrt(),
                100.0 * (g - 1.0)
            ),
            None => {
                "no loop-gain scale fits it either: the chain is not the linear loop at this gain, or the \
                 actuator coupling χ is far off"
                    .into()
            }
        };
        flags.push(Flag {
            figure: Figure::Case { kp: f.kp, source: f.source.display().to_string() },
            text: format!(
                "{} (Kp {}) disagrees with the Kp 0 case(s): the model fitted to them leaves it residuals {:.1}× its \
                 points' standard errors (theirs {:.1}×); at Kp > 0 the model's loop gain is in play, and {gain}. \
                 Left out of f1 and ζ1, which are the fit without it",
                f.source.display(),
                f.kp,
                chi.sqrt(),
                reference.chi2_reduced.sqrt()
            ),
        });
    }
    if !left_out.is_empty() {
        // What the left-out cases would have made of f₁ and ζ₁.
        if let Ok(with) = fit_frf(base, frfs, start, delay_s) {
            let names: Vec<String> = left_out.iter().map(|f| format!("Kp {}", f.kp)).collect();
            flags.push(Flag {
                figure: Figure::FirstMode,
                text: format!(
                    "{} left out (disagreeing with the Kp 0 case(s), below): with them the fit would give f1 \
                 {:.4} Hz and ζ1 {:.5}",
                    names.join(", "),
                    with.first_mode_hz,
                    with.zeta1
                ),
            });
        }
    }
    Ok((flags, left_out))
}

/// The checks of a fit, each a warning on the figure it concerns: the
/// settling time against the fitted decay time, each case's residual
/// against its errors (a Kp > 0 case that disagrees is refitted without),
/// a sign-flipped tip, sensor readings near the dead zone.
fn checks(
    base: &ModalModel,
    frfs: &[&MeasuredFrf],
    frf: &FrfFitReport,
    circuit: &CircuitFit,
    params: &Params,
    options: &FitOptions,
) -> Vec<Flag> {
    let mut flags = Vec::new();
    let tau = 1.0 / (params.zeta1 * TAU * params.first_mode_hz);
    let settle = frfs.iter().filter_map(|f| f.settle_s).fold(f64::INFINITY, f64::min);
    if settle.is_finite() && settle < MIN_SETTLE_DECAY_TIMES * tau {
        let n = settle / tau;
        flags.push(Flag {
            figure: Figure::Zeta1,
            text: format!(
                "transient left: the settle time {settle} s is {n:.1} decay times 1/(ζ1·ω1) = {tau:.2} s, so \
                 e^(−{n:.1}) = {:.1} % of each step's transient is still in the fitted window (ζ1 biased); \
                 settle at least {MIN_SETTLE_DECAY_TIMES}·1/(ζ1·ω1) = {:.1} s",
                100.0 * (-n).exp(),
                MIN_SETTLE_DECAY_TIMES * tau
            ),
        });
    }
    for c in &frf.cases {
        if c.sign_flipped {
            flags.push(Flag {
                figure: Figure::Case { kp: c.kp, source: c.source.clone() },
                text: format!(
                    "{} (Kp {}): the tip looks sign-flipped: −tip/base matches the model far better than tip/base \
                     (tip/base must tend to +1 below the resonance); check the tip channel's sign",
                    c.source, c.kp
                ),
            });
        }
    }
    if let [c] = frf.cases.as_slice() {
        if c.chi2_reduced > CHI2_FLAG {
            flags.push(Flag {
                figure: Figure::Case { kp: c.kp, source: c.source.clone() },
                text: format!(
                    "{} (Kp {}): residuals {:.1}× the points' standard errors ({} of {} points beyond 4σ): the \
                     model does not fit within the errors (a transient, a nonlinear chain, another mode); the \
                     standard errors of f1 and ζ1 are scaled by it",
                    c.source,
                    c.kp,
                    c.chi2_reduced.sqrt(),
                    c.outliers,
                    c.points
                ),
            });
        }
    }
    // Several cases: each against the fit of the others (leave one out).
    // (Kp > 0 cases were checked against the Kp = 0 ones already when there
    // are any.)
    let has_rest = frfs.iter().any(|f| f.kp == 0.0);
    for (i, c) in
        frf.cases.iter().enumerate().filter(|(_, c)| frf.cases.len() > 1 && !(has_rest && c.kp > 0.0))
    {
        let others: Vec<&MeasuredFrf> =
            frfs.iter().enumerate().filter(|(k, _)| *k != i).map(|(_, f)| *f).collect();
        let Ok(without) = fit_frf(base, &others, params, options.delay_s) else { continue };
        let p_without = Params { first_mode_hz: without.first_mode_hz, zeta1: without.zeta1, ..*params };
        let chi = case_chi2(base, frfs[i], &p_without, without.participation, options.delay_s);
        let reference = without.chi2_reduced.max(1.0);
        if chi.is_nan() || chi <= CHI2_FLAG * reference {
            continue;
        }
        let mut text = format!(
            "{} (Kp {}) disagrees with the other case(s): the model fitted to them leaves it residuals {:.1}× its \
             points' standard errors (theirs {:.1}×; in the joint fit {:.1}×, {} of {} points beyond 4σ); without \
             it f1 {:.4} Hz, ζ1 {:.5} (with it {:.4} Hz, {:.5})",
            c.source,
            c.kp,
            chi.sqrt(),
            without.chi2_reduced.sqrt(),
            c.chi2_reduced.sqrt(),
            c.outliers,
            c.points,
            without.first_mode_hz,
            without.zeta1,
            params.first_mode_hz,
            params.zeta1
        );
        if c.kp > 0.0 {
            text.push_str(
                "; at Kp > 0 the model's loop gain is in play: the actuator coupling χ (the patch's \
                 constants) or the chain's gain is likely off",
            );
        }
        flags.push(Flag { figure: Figure::Case { kp: c.kp, source: c.source.clone() }, text });
    }
    if circuit.near_dead_zone > 0 {
        let d = options.dead_zone_v.unwrap_or(f64::NAN);
        flags.push(Flag {
            figure: Figure::Sensitivity,
            text: if circuit.near_dead_zone_used {
                format!(
                    "{} sensor point(s) read below {DEAD_ZONE_MARGIN}× the rectifier's dead zone ({d} V) and too few \
                     others remain: they are in the circuit fit, and the dead zone removes part of the fundamental \
                     there, so S is biased low (up to 23 % at a peak near the drop)",
                    circuit.near_dead_zone
                )
            } else {
                format!(
                    "{} sensor point(s) read below {DEAD_ZONE_MARGIN}× the rectifier's dead zone ({d} V): left out \
                     of the circuit fit (the dead zone would bias S low there)",
                    circuit.near_dead_zone
                )
            },
        });
    }
    flags
}

/// Eq 25 with the sensor circuit free as well: f₁, ζ₁, the corner and `S`
/// all by the paper's objective over the cases, as the paper found its C and
/// R (section 3.2). With λ weights in the model the sensor voltage no longer
/// follows the plain high-pass of stage 1 (its ratio to `w_rel` changes with
/// Kp), so the circuit that the weights are relative to comes from the tip's
/// response alone, which is what this fits.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Eq25CircuitFit {
    pub params: Params,
    /// Standard errors of f₁, ζ₁, corner and `S` (NaN with fewer than five
    /// residuals, i.e. fewer than three cases).
    pub sigmas: [f64; 4],
    pub objective: f64,
    pub cases: usize,
    /// Identifiability warnings: when there are any, the circuit is not fixed
    /// by the tip's response and this fit should not be used.
    pub warnings: Vec<String>,
}

/// [`Eq25CircuitFit`] from `start` (normally [`fit`]'s result).
pub fn fit_eq25_with_circuit(
    base: &ModalModel,
    frfs: &[MeasuredFrf],
    start: &Params,
    delay_s: f64,
) -> Result<Eq25CircuitFit, IdentifyError> {
    let start_model = start.apply(base);
    let cases: Vec<(&MeasuredFrf, f64, f64)> = frfs
        .iter()
        .filter_map(|frf| frf.half_power.map(|h| (frf, h.peak_hz, h.damping_ratio)))
        .filter(|(frf, _, _)| {
            let freqs: Vec<f64> = frf.points.iter().map(|q| q.frequency_hz).collect();
            model_half_power(&start_model, frf.kp, &freqs, delay_s).is_some()
        })
        .collect();
    if cases.is_empty() {
        return Err(IdentifyError::Fit("no case for Eq 25 with the circuit free".into()));
    }
    let all = |p: &[f64]| Params {
        first_mode_hz: p[0].exp(),
        zeta1: p[1].exp(),
        corner_hz: p[2].exp(),
        volts_per_tip_metre: p[3].exp(),
    };
    let objective =
        |x: &[f64]| eq25_residuals(base, &cases, &all(x), delay_s).iter().map(|r| r * r).sum::<f64>();
    let x0 =
        [start.first_mode_hz.ln(), start.zeta1.ln(), start.corner_hz.ln(), start.volts_per_tip_metre.ln()];
    let (x1, _, _) = nm_minimise(objective, &x0, 0.1, 1500)?;
    let (x2, _, _) = nm_minimise(objective, &x1, 0.02, 1500)?;
    let (x, o, _) = nm_minimise(objective, &x2, 0.005, 1500)?;
    let id = identifiability(
        &["first_mode_hz", "zeta1", "corner_hz", "volts_per_tip_metre"],
        |p| eq25_residuals(base, &cases, &all(p), delay_s),
        &x,
    );
    let params = all(&x);
    let v = [params.first_mode_hz, params.zeta1, params.corner_hz, params.volts_per_tip_metre];
    Ok(Eq25CircuitFit {
        params,
        sigmas: [0, 1, 2, 3].map(|k| v[k] * id.sigmas[k]),
        objective: o,
        cases: cases.len(),
        warnings: id.warnings.iter().map(|w| format!("Eq 25 with the circuit free: {w}")).collect(),
    })
}

impl FitReport {
    /// This report with the constants of `paper` in place of the stage-1
    /// circuit and the two-parameter Eq 25: the parameters, their standard
    /// errors, the objective and the case residuals are recomputed, the
    /// circuit's RMS residual is that of the new circuit on the measured
    /// `v/w_rel`, and a note says where the values came from.
    pub fn with_eq25_circuit(
        mut self,
        paper: &Eq25CircuitFit,
        base: &ModalModel,
        frfs: &[MeasuredFrf],
        delay_s: f64,
    ) -> FitReport {
        let p = paper.params;
        let model = p.apply(base);
        for c in &mut self.cases {
            let Some(frf) = frfs.iter().find(|f| f.kp == c.kp && f.source.display().to_string() == c.source)
            else {
                continue;
            };
            let freqs: Vec<f64> = frf.points.iter().map(|q| q.frequency_hz).collect();
            let (w, z) = model_half_power(&model, frf.kp, &freqs, delay_s).unwrap_or((f64::NAN, f64::NAN));
            c.fitted_peak_hz = w;
            c.fitted_zeta = z;
            c.frequency_residual = w / c.measured_peak_hz - 1.0;
            c.zeta_residual = z / c.measured_zeta - 1.0;
        }
        let sign = self.circuit.sign;
        let (mut sum, mut n) = (0.0, 0usize);
        for q in frfs.iter().flat_map(|f| f.points.iter()) {
            if let (Some(h), Some(g)) = (q.sensor_over_relative, q.sensor_goodness) {
                if g >= MIN_SENSOR_GOODNESS && h.norm() > 0.0 {
                    let fit = sign * p.volts_per_tip_metre * high_pass(q.frequency_hz, p.corner_hz);
                    sum += ((h - fit).norm() / h.norm()).powi(2);
                    n += 1;
                }
            }
        }
        self.circuit.corner_hz = p.corner_hz;
        self.circuit.corner_sigma_hz = paper.sigmas[2];
        self.circuit.volts_per_tip_metre = p.volts_per_tip_metre;
        self.circuit.volts_per_tip_metre_sigma = paper.sigmas[3];
        self.circuit.rms_relative_residual = if n > 0 { (sum / n as f64).sqrt() } else { f64::NAN };
        self.params = p;
        self.first_mode_sigma_hz = paper.sigmas[0];
        self.zeta1_sigma = paper.sigmas[1];
        self.objective = paper.objective;
        self.warnings.push(
            "the circuit, f1 and ζ1 are from Eq 25 with the circuit free (the paper's procedure, for the λ weights \
             of Eq 24), not from the high-pass fit of v/w_rel"
                .into(),
        );
        self
    }
}

/// Local identifiability of a least-squares problem at `x`.
#[derive(Debug, Clone, PartialEq)]
pub struct Identifiability {
    /// Standard errors of the (log-)parameters: `√(s² diag((JᵀJ)⁻¹))`,
    /// `s² = SSR/(m − n)` (NaN when `m ≤ n` or `JᵀJ` is singular).
    pub sigmas: Vec<f64>,
    /// `√diag((JᵀJ)⁻¹)`: the standard errors a residual of 1 (in the
    /// residuals' own units) at every point would give (NaN when singular).
    pub unit_sigmas: Vec<f64>,
    /// Correlation matrix, row-major, `n × n`.
    pub correlations: Vec<f64>,
    /// Reciprocal condition number of `JᵀJ`.
    pub rcond: f64,
    pub warnings: Vec<String>,
}

impl Identifiability {
    pub fn correlation(&self, i: usize, j: usize) -> f64 {
        let n = self.sigmas.len();
        self.correlations[i * n + j]
    }
}

/// Finite-difference Jacobian of `residuals` at `x` (log-parameters, step
/// 10⁻⁴), then the checks of the module docs.
pub fn identifiability<R: Fn(&[f64]) -> Vec<f64>>(
    names: &[&str],
    residuals: R,
    x: &[f64],
) -> Identifiability {
    let n = x.len();
    let r0 = residuals(x);
    let m = r0.len();
    let h = 1e-4;
    let mut j = DMatrix::<f64>::zeros(m, n);
    for k in 0..n {
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[k] += h;
        xm[k] -= h;
        let (rp, rm) = (residuals(&xp), residuals(&xm));
        for i in 0..m {
            j[(i, k)] = (rp[i] - rm[i]) / (2.0 * h);
        }
    }
    let jtj = j.transpose() * &j;
    let eig = SymmetricEigen::new(jtj.clone());
    let max = eig.eigenvalues.iter().cloned().fold(0.0, f64::max);
    let (imin, min) =
        eig.eigenvalues.iter().cloned().enumerate().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap_or((0, 0.0));
    let rcond = if max > 0.0 { min / max } else { 0.0 };
    let mut warnings = Vec::new();
    let col_norm: Vec<f64> = (0..n).map(|k| j.column(k).norm()).collect();
    let max_col = col_norm.iter().cloned().fold(0.0, f64::max);
    for k in 0..n {
        if col_norm[k] <= 1e-8 * max_col.max(f64::MIN_POSITIVE) {
            warnings.push(format!("{} is not identifiable: the objective does not change with it", names[k]));
        }
    }
    if rcond < 1e-8 && warnings.is_empty() {
        let v = eig.eigenvectors.column(imin);
        let combo: Vec<String> =
            (0..n).filter(|&k| v[k].abs() > 0.2).map(|k| format!("{:+.2}·ln {}", v[k], names[k])).collect();
        warnings.push(format!(
            "the objective is flat along {} (finite-difference Hessian near-singular, rcond {rcond:.1e}): \
             those parameters are not identifiable together from these data",
            combo.join(" ")
        ));
    }
    let ssr: f64 = r0.iter().map(|r| r * r).sum();
    let s2 = if m > n { ssr / (m - n) as f64 } else { f64::NAN };
    let (sigmas, unit_sigmas, correlations) = match jtj.clone().try_inverse() {
        Some(c) if rcond >= 1e-14 => {
            let sig: Vec<f64> = (0..n).map(|k| (s2 * c[(k, k)]).sqrt()).collect();
            let unit: Vec<f64> = (0..n).map(|k| c[(k, k)].sqrt()).collect();
            let corr: Vec<f64> = (0..n * n)
                .map(|ij| {
                    let (a, b) = (ij / n, ij % n);
                    c[(a, b)] / (c[(a, a)] * c[(b, b)]).sqrt()
                })
                .collect();
            (sig, unit, corr)
        }
        _ => (vec![f64::NAN; n], vec![f64::NAN; n], vec![f64::NAN; n * n]),
    };
    for a in 0..n {
        for b in a + 1..n {
            let c = correlations[a * n + b];
            if c.abs() > 0.99 {
                warnings.push(format!(
                    "{} and {} are correlated ({c:+.3}): the data fix only a combination of them",
                    names[a], names[b]
                ));
            }
        }
    }
    Identifiability { sigmas, unit_sigmas, correlations, rcond, warnings }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identifiability_flags_a_parameter_that_does_nothing_and_a_correlated_pair() {
        // r = [a + b − 1, a + b − 1 + 1e-9 a, c]: only a + b is fixed; d unused.
        let res =
            |p: &[f64]| vec![p[0] + p[1] - 1.0, p[0] + p[1] - 1.0 + 1e-9 * p[0], p[2] - 2.0, p[2] - 2.1];
        let id = identifiability(&["a", "b", "c"], res, &[0.5, 0.5, 2.05]);
        assert!(id.rcond < 1e-8, "{id:?}");
        assert!(
            id.warnings.iter().any(|w| w.contains("flat") && w.contains("ln a") && w.contains("ln b")),
            "{:?}",
            id.warnings
        );
        let res2 = |p: &[f64]| vec![p[0] - 1.0, p[0] + 2.0 * p[0] - 3.0, 0.0 * p[1]];
        let id2 = identifiability(&["a", "d"], res2, &[1.0, 0.3]);
        assert!(id2.warnings.iter().any(|w| w.starts_with("d is not identifiable")), "{:?}", id2.warnings);
        // A well-posed line fit: y = a + b x at x = 0, 1, 2 with residuals
        // (0.1, −0.2, 0.1): σ_b² = s²/Σ(x − x̄)² = (0.06/1)/2.
        let res3 = |p: &[f64]| vec![p[0] - 0.1, p[0] + p[1] - 1.0 + 0.2, p[0] + 2.0 * p[1] - 2.0 - 0.1];
        let id3 = identifiability(&["a", "b"], res3, &[0.0, 1.0]);
        assert!(id3.warnings.is_empty(), "{:?}", id3.warnings);
        assert!((id3.sigmas[1] - (0.06f64 / 2.0).sqrt()).abs() < 1e-6, "{:?}", id3.sigmas);
    }

    #[test]
    fn circuit_fit_recovers_an_exact_high_pass() {
        // v/w_rel = −1234·jω/(jω + ω_c) with f_c = 2.2 Hz, on 3 cases of 20 points.
        use super::super::estimate::MeasuredPoint;
        let case = |kp: f64| MeasuredFrf {
            source: "x.csv".into(),
            kp,
            points: (0..20)
                .map(|i| {
                    let f = 1.0 + 0.3 * i as f64;
                    let jf = Complex64::new(0.0, f);
                    MeasuredPoint {
                        frequency_hz: f,
                        tip_over_base: Complex64::new(1.0, 0.0),
                        tip_rel_sigma: 0.01,
                        sensor_over_relative: Some(-1234.0 * jf / (jf + 2.2)),
                        sensor_rel_sigma: Some(0.01 * (1.0 + i as f64 / 10.0)),
                        sensor_goodness: Some(0.99),
                        sensor_amplitude_v: Some(5.0),
                        goodness: 0.99,
                        samples: 100,
                    }
                })
                .collect(),
            half_power: None,
            half_power_problem: None,
            natural_hz: None,
            settle_s: None,
            bins: Vec::new(),
        };
        let c = fit_circuit(&[case(0.0), case(100.0), case(200.0)], 5.0, None).expect("fit");
        assert!((c.corner_hz - 2.2).abs() < 1e-6, "{c:?}");
        assert!((c.volts_per_tip_metre - 1234.0).abs() < 1e-3, "{c:?}");
        assert_eq!(c.sign, -1.0);
        assert!(c.rms_relative_residual < 1e-8 && c.points == 60, "{c:?}");
    }

    #[test]
    fn nelder_mead_finds_a_quadratic_minimum() {
        let (x, f, _) =
            nm_minimise(|p| (p[0] - 1.5).powi(2) + 10.0 * (p[1] + 0.5).powi(2), &[0.0, 0.0], 0.5, 1000)
                .expect("nm");
        assert!((x[0] - 1.5).abs() < 1e-5 && (x[1] + 0.5).abs() < 1e-5 && f < 1e-9, "{x:?} {f}");
    }
}
