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

use super::estimate::{MeasuredFrf, MIN_SENSOR_GOODNESS};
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
}

/// How to fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// Feedback delay of the sampled loop, s (1.5 / sample rate).
    pub delay_s: f64,
    /// Starting values (from the profile); f₁ and ζ₁ are replaced by the
    /// half-power values of the Kp = 0 case when there is one.
    pub initial: Params,
}

pub(crate) fn nm_minimise<F: Fn(&[f64]) -> f64>(
    f: F,
    x0: &[f64],
    step: f64,
    iters: u64,
) -> Result<(Vec<f64>, f64, u64), IdentifyError> {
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
    Ok((best, state.get_best_cost(), state.get_iter()))
}

/// `jω/(jω + ω_c)`.
fn high_pass(f_hz: f64, corner_hz: f64) -> Complex64 {
    let jw = Complex64::new(0.0, f_hz);
    jw / (jw + corner_hz)
}

/// Stage 1: the sensor circuit from every case's `sensor_over_relative`.
pub fn fit_circuit(frfs: &[MeasuredFrf], initial_corner_hz: f64) -> Result<CircuitFit, IdentifyError> {
    // (f, H, weight = 1/(σ_rel |H|))
    let pts: Vec<(f64, Complex64, f64)> = frfs
        .iter()
        .flat_map(|c| c.points.iter())
        .filter_map(|p| {
            let h = p.sensor_over_relative?;
            if p.sensor_goodness? < MIN_SENSOR_GOODNESS {
                return None;
            }
            let s = p.sensor_rel_sigma.unwrap_or(0.01).max(1e-4);
            (h.norm() > 0.0 && h.norm().is_finite()).then(|| (p.frequency_hz, h, 1.0 / (s * h.norm())))
        })
        .collect();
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
    let ssr = |x: &[f64]| residuals(x[0].exp(), sign * x[1].exp()).iter().map(|r| r * r).sum::<f64>();
    let s0 = scale_for(initial_corner_hz).abs().max(1e-12);
    let (x, _, _) = nm_minimise(ssr, &[initial_corner_hz.ln(), s0.ln()], 0.2, 2000)?;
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
    let circuit = fit_circuit(frfs, options.initial.corner_hz)?;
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
        return Err(IdentifyError::Fit(
            "no recording has a half-power peak: Eq 25 has nothing to fit".into(),
        ));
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
    let params = with(&x);

    let ident = identifiability(
        &["first_mode_hz", "zeta1"],
        |p| eq25_residuals(base, &cases, &with(p), options.delay_s),
        &x,
    );
    warnings.extend(ident.warnings.iter().map(|w| format!("Eq 25 fit: {w}")));
    // Could Eq 25 alone (the paper's use) have found the circuit too?
    let all = |p: &[f64]| Params {
        first_mode_hz: p[0].exp(),
        zeta1: p[1].exp(),
        corner_hz: p[2].exp(),
        volts_per_tip_metre: p[3].exp(),
    };
    let x4 = [x[0], x[1], params.corner_hz.ln(), params.volts_per_tip_metre.ln()];
    let ident4 = identifiability(
        &["first_mode_hz", "zeta1", "corner_hz", "volts_per_tip_metre"],
        |p| eq25_residuals(base, &cases, &all(p), options.delay_s),
        &x4,
    );
    warnings.extend(ident4.warnings.iter().map(|w| {
        format!("Eq 25 with the circuit free (the paper's use; not how these values were fitted): {w}")
    }));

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
        first_mode_sigma_hz: params.first_mode_hz * ident.sigmas[0],
        zeta1_sigma: params.zeta1 * ident.sigmas[1],
        warnings,
        iterations: it1 + it2,
    })
}

/// Local identifiability of a least-squares problem at `x`.
#[derive(Debug, Clone, PartialEq)]
pub struct Identifiability {
    /// Standard errors of the (log-)parameters: `√(s² diag((JᵀJ)⁻¹))`,
    /// `s² = SSR/(m − n)` (NaN when `m ≤ n` or `JᵀJ` is singular).
    pub sigmas: Vec<f64>,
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
    let (sigmas, correlations) = match jtj.clone().try_inverse() {
        Some(c) if rcond >= 1e-14 => {
            let sig: Vec<f64> = (0..n).map(|k| (s2 * c[(k, k)]).sqrt()).collect();
            let corr: Vec<f64> = (0..n * n)
                .map(|ij| {
                    let (a, b) = (ij / n, ij % n);
                    c[(a, b)] / (c[(a, a)] * c[(b, b)]).sqrt()
                })
                .collect();
            (sig, corr)
        }
        _ => (vec![f64::NAN; n], vec![f64::NAN; n * n]),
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
    Identifiability { sigmas, correlations, rcond, warnings }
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
                        goodness: 0.99,
                        samples: 100,
                    }
                })
                .collect(),
            half_power: None,
            half_power_problem: None,
            natural_hz: None,
        };
        let c = fit_circuit(&[case(0.0), case(100.0), case(200.0)], 5.0).expect("fit");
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
