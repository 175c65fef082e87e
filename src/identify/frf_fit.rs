//! The FRF estimator of the modal-analysis tools: the model's complex
//! tip/base FRF fitted by weighted nonlinear least squares to the measured
//! points of every case, with f₁, ζ₁ and the first mode's participation
//! free, and the covariance of the estimate from the Jacobian and the
//! residual.
//!
//! Each measured point `H_k = T_k/B_k` is the ratio of the tip's and the
//! base's complex amplitudes, each fitted by linear least squares to the
//! settled part of its step ([`crate::measure::SineFit`]), with the standard
//! error of each of its parts from that fit's residual
//! ([`crate::measure::SineEstimate::phasor_sigma`]); propagated through the
//! ratio, `σ_k = |H_k| √((σ_T/|T|)² + (σ_B/|B|)²)` per real and imaginary
//! part ([`super::estimate::MeasuredPoint::tip_rel_sigma`]). The residuals
//! are `(Re, Im)(H_k − H_model(f_k))/σ_k`; the model is the continuous loop
//! at the case's Kp with the sampled loop's delay, mode 1's participation
//! Γ₁ scaled by `p` (the base-to-mode gain, which a tip mass or clamp off
//! the drawing changes) and f₁, ζ₁ as [`super::fit::Params::apply`] sets
//! them. Parameters are fitted as logarithms (positive by construction) by
//! the `levenberg-marquardt` crate, with a central-difference Jacobian.
//!
//! Standard errors: `s² (JᵀJ)⁻¹` at the optimum, `s² = SSR/(m − n)`. With
//! honest point errors `s²` is about 1; it is reported, and a case whose
//! reduced χ² is far from the others' (or from 1 when alone) is named.

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::storage::Owned;
use nalgebra::{DMatrix, DVector, Dyn};
use num_complex::Complex64;
use serde::Serialize;

use super::estimate::MeasuredFrf;
use super::fit::{identifiability, Params};
use super::IdentifyError;
use crate::model::frf::ContinuousLoop;
use crate::model::ModalModel;

/// The result of [`least_squares`].
#[derive(Debug, Clone, PartialEq)]
pub struct LeastSquares {
    pub x: Vec<f64>,
    /// Σ r² at `x`.
    pub ssr: f64,
    pub evaluations: usize,
    /// Why the solver stopped (its own words).
    pub termination: String,
    pub converged: bool,
}

struct Problem<'a, R: Fn(&[f64]) -> Option<Vec<f64>>> {
    residuals: &'a R,
    x: DVector<f64>,
}

impl<R: Fn(&[f64]) -> Option<Vec<f64>>> LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_, R> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.x.copy_from(x);
    }

    fn params(&self) -> DVector<f64> {
        self.x.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        let r = (self.residuals)(self.x.as_slice())?;
        r.iter().all(|v| v.is_finite()).then(|| DVector::from_vec(r))
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let n = self.x.len();
        let h = 1e-6;
        let mut columns = Vec::with_capacity(n);
        for k in 0..n {
            let (mut xp, mut xm) = (self.x.as_slice().to_vec(), self.x.as_slice().to_vec());
            xp[k] += h;
            xm[k] -= h;
            let (rp, rm) = ((self.residuals)(&xp)?, (self.residuals)(&xm)?);
            columns.push(rp.iter().zip(&rm).map(|(a, b)| (a - b) / (2.0 * h)).collect::<Vec<f64>>());
        }
        let m = columns.first().map_or(0, Vec::len);
        let j = DMatrix::from_fn(m, n, |i, k| columns[k][i]);
        j.iter().all(|v| v.is_finite()).then_some(j)
    }
}

/// Minimises `Σ rᵢ(x)²` from `x0` by Levenberg–Marquardt (the
/// `levenberg-marquardt` crate, its default tolerances), with the Jacobian
/// by central differences (step 10⁻⁶ in `x`). `residuals` returns None where
/// the model cannot be evaluated.
pub fn least_squares<R: Fn(&[f64]) -> Option<Vec<f64>>>(
    residuals: R,
    x0: &[f64],
) -> Result<LeastSquares, IdentifyError> {
    let first = residuals(x0).ok_or_else(|| {
        IdentifyError::Fit("least squares: the model cannot be evaluated at the starting values".into())
    })?;
    if first.len() <= x0.len() {
        return Err(IdentifyError::Fit(format!(
            "least squares: {} residuals for {} parameters (more residuals than parameters are needed)",
            first.len(),
            x0.len()
        )));
    }
    let problem = Problem { residuals: &residuals, x: DVector::from_column_slice(x0) };
    let (done, report) = LevenbergMarquardt::new().with_patience(200).minimize(problem);
    let x = done.x.as_slice().to_vec();
    let ssr = residuals(&x).map_or(f64::NAN, |r| r.iter().map(|v| v * v).sum());
    Ok(LeastSquares {
        x,
        ssr,
        evaluations: report.number_of_evaluations,
        termination: format!("{:?}", report.termination),
        converged: report.termination.was_successful(),
    })
}

/// One case's residual in the FRF fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrfCaseResidual {
    pub kp: f64,
    pub source: String,
    pub points: usize,
    /// `Σ r²/(2 n)`: about 1 when the model fits within the points' errors.
    pub chi2_reduced: f64,
    /// RMS of `|H_meas − H_fit|/|H_meas|`.
    pub rms_relative_residual: f64,
    /// Points whose residual exceeds 4 standard errors in either part.
    pub outliers: usize,
    /// The case fits `−H` (the tip's sign flipped) much better than `H` at
    /// the starting values.
    pub sign_flipped: bool,
    /// Whether the case is in the fit (a Kp > 0 case that disagrees with the
    /// Kp = 0 ones is left out, and its row is under the fit of the others).
    pub in_fit: bool,
}

/// The FRF fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrfFitReport {
    pub first_mode_hz: f64,
    pub zeta1: f64,
    /// Mode 1's participation Γ₁ over the model's.
    pub participation: f64,
    pub first_mode_sigma_hz: f64,
    pub zeta1_sigma: f64,
    pub participation_sigma: f64,
    /// Correlation of the f₁ and ζ₁ estimates.
    pub correlation_f1_zeta1: f64,
    /// `s² = SSR/(m − n)`.
    pub chi2_reduced: f64,
    pub residuals: usize,
    pub cases: Vec<FrfCaseResidual>,
    pub evaluations: usize,
    pub termination: String,
    pub converged: bool,
    /// Identifiability warnings of [`identifiability`].
    pub warnings: Vec<String>,
}

/// `base` with f₁, ζ₁ (and `start`'s circuit) and mode 1's participation
/// scaled by `participation`.
pub fn model_with(base: &ModalModel, params: &Params, participation: f64) -> ModalModel {
    let mut m = params.apply(base);
    m.modes[0].participation *= participation;
    m
}

/// A point of the fit.
#[derive(Debug, Clone)]
struct Point {
    f: f64,
    h: Complex64,
    /// σ per part.
    s: f64,
    /// The frequencies and weights the estimate averages (a chirp's DFT
    /// bins, [`MeasuredFrf::bins`]); empty: the point is at `f`.
    bins: Vec<(f64, f64)>,
}

impl Point {
    /// The model's tip/base as this point measures it: at its frequency, or
    /// averaged over its bins with the estimate's weights.
    fn model(&self, lp: &ContinuousLoop, kp: f64, delay_s: f64) -> Complex64 {
        if self.bins.is_empty() {
            lp.response_delayed(kp, self.f, delay_s).tip_over_base
        } else {
            self.bins.iter().map(|&(f, w)| w * lp.response_delayed(kp, f, delay_s).tip_over_base).sum()
        }
    }
}

/// A case of the fit: its Kp and points.
type Case = (f64, Vec<Point>);

/// Points of a case usable in the fit.
fn usable_points(frf: &MeasuredFrf) -> Vec<Point> {
    frf.points
        .iter()
        .enumerate()
        .filter_map(|(i, p)| {
            let h = p.tip_over_base;
            let s = (p.tip_rel_sigma * h.norm()).max(1e-9 * h.norm());
            (h.norm().is_finite() && h.norm() > 0.0 && s.is_finite() && s > 0.0).then(|| Point {
                f: p.frequency_hz,
                h,
                s,
                bins: frf.bins.get(i).cloned().unwrap_or_default(),
            })
        })
        .collect()
}

/// Weighted residuals of every case's points for `model`, case by case.
fn case_residuals(model: &ModalModel, cases: &[Case], delay_s: f64, sign: &[f64]) -> Option<Vec<Vec<f64>>> {
    let lp = ContinuousLoop::new(model);
    cases
        .iter()
        .zip(sign)
        .map(|((kp, pts), &sgn)| {
            let mut r = Vec::with_capacity(2 * pts.len());
            for p in pts {
                let m = p.model(&lp, *kp, delay_s);
                if !(m.re.is_finite() && m.im.is_finite()) {
                    return None;
                }
                let d = (sgn * p.h - m) / p.s;
                r.push(d.re);
                r.push(d.im);
            }
            Some(r)
        })
        .collect()
}

/// The reduced χ² (`Σ r²/(2n)`) of one case's points for the model with
/// `params` and `participation` (NaN where it cannot be evaluated).
pub fn case_chi2(
    base: &ModalModel,
    frf: &MeasuredFrf,
    params: &Params,
    participation: f64,
    delay_s: f64,
) -> f64 {
    let case = [(frf.kp, usable_points(frf))];
    let n = case[0].1.len().max(1) as f64;
    case_residuals(&model_with(base, params, participation), &case, delay_s, &[1.0])
        .map_or(f64::NAN, |r| r[0].iter().map(|v| v * v).sum::<f64>() / (2.0 * n))
}

/// Fits f₁, ζ₁ and mode 1's participation to the complex tip/base of
/// `frfs` (module docs), from `start` (its circuit is kept).
pub fn fit_frf(
    base: &ModalModel,
    frfs: &[&MeasuredFrf],
    start: &Params,
    delay_s: f64,
) -> Result<FrfFitReport, IdentifyError> {
    let cases: Vec<Case> = frfs.iter().map(|f| (f.kp, usable_points(f))).collect();
    let with = |x: &[f64]| (Params { first_mode_hz: x[0].exp(), zeta1: x[1].exp(), ..*start }, x[2].exp());
    let x0 = [start.first_mode_hz.ln(), start.zeta1.ln(), 0.0];
    // A tip recorded with its sign flipped: −H fits the starting model far
    // better than H (checked before the fit, which cannot flip a sign).
    let ones = vec![1.0; cases.len()];
    let start_model = model_with(base, start, 1.0);
    let sum2 = |r: &Vec<f64>| r.iter().map(|v| v * v).sum::<f64>();
    let plain = case_residuals(&start_model, &cases, delay_s, &ones);
    let flipped = case_residuals(&start_model, &cases, delay_s, &vec![-1.0; cases.len()]);
    let sign_flipped: Vec<bool> = match (&plain, &flipped) {
        (Some(a), Some(b)) => a.iter().zip(b).map(|(a, b)| sum2(b) < 0.25 * sum2(a)).collect(),
        _ => vec![false; cases.len()],
    };
    let residuals = |x: &[f64]| {
        let (p, part) = with(x);
        case_residuals(&model_with(base, &p, part), &cases, delay_s, &ones)
            .map(|rs| rs.into_iter().flatten().collect::<Vec<f64>>())
    };
    let ls = least_squares(residuals, &x0)?;
    let id = identifiability(
        &["first_mode_hz", "zeta1", "participation"],
        |x| residuals(x).unwrap_or_default(),
        &ls.x,
    );
    let (params, participation) = with(&ls.x);
    let model = model_with(base, &params, participation);
    let per_case = case_residuals(&model, &cases, delay_s, &ones).unwrap_or_default();
    let case_rows = rows(frfs, &cases, &per_case, &model, &sign_flipped, delay_s, true);
    let m = per_case.iter().map(Vec::len).sum::<usize>();
    Ok(FrfFitReport {
        first_mode_hz: params.first_mode_hz,
        zeta1: params.zeta1,
        participation,
        first_mode_sigma_hz: params.first_mode_hz * id.sigmas[0],
        zeta1_sigma: params.zeta1 * id.sigmas[1],
        participation_sigma: participation * id.sigmas[2],
        correlation_f1_zeta1: id.correlation(0, 1),
        chi2_reduced: ls.ssr / (m.saturating_sub(3).max(1)) as f64,
        residuals: m,
        cases: case_rows,
        evaluations: ls.evaluations,
        termination: ls.termination,
        converged: ls.converged,
        warnings: id.warnings,
    })
}

/// One row per case: its residuals `r` under `model` and whether its sign
/// looked flipped.
fn rows(
    frfs: &[&MeasuredFrf],
    cases: &[Case],
    per_case: &[Vec<f64>],
    model: &ModalModel,
    sign_flipped: &[bool],
    delay_s: f64,
    in_fit: bool,
) -> Vec<FrfCaseResidual> {
    let lp = ContinuousLoop::new(model);
    let sum2 = |r: &Vec<f64>| r.iter().map(|v| v * v).sum::<f64>();
    frfs.iter()
        .zip(cases)
        .zip(per_case)
        .zip(sign_flipped)
        .map(|(((frf, (kp, pts)), r), &flip)| {
            let n = pts.len().max(1) as f64;
            let rel = (pts
                .iter()
                .map(|p| ((p.h - p.model(&lp, *kp, delay_s)).norm() / p.h.norm()).powi(2))
                .sum::<f64>()
                / n)
                .sqrt();
            FrfCaseResidual {
                kp: *kp,
                source: frf.source.display().to_string(),
                points: pts.len(),
                chi2_reduced: sum2(r) / (2.0 * n),
                rms_relative_residual: rel,
                outliers: r.chunks(2).filter(|c| c.iter().any(|v| v.abs() > 4.0)).count(),
                sign_flipped: flip,
                in_fit,
            }
        })
        .collect()
}

/// Rows of cases left out of a fit, under the fitted `params` and
/// `participation` (`in_fit` false, sign not checked).
pub fn left_out_rows(
    base: &ModalModel,
    frfs: &[&MeasuredFrf],
    params: &Params,
    participation: f64,
    delay_s: f64,
) -> Vec<FrfCaseResidual> {
    let cases: Vec<Case> = frfs.iter().map(|f| (f.kp, usable_points(f))).collect();
    let model = model_with(base, params, participation);
    let ones = vec![1.0; cases.len()];
    let per_case =
        case_residuals(&model, &cases, delay_s, &ones).unwrap_or_else(|| vec![vec![f64::NAN]; cases.len()]);
    rows(frfs, &cases, &per_case, &model, &vec![false; cases.len()], delay_s, false)
}

/// The scale of a case's loop gain that fits it best with f₁, ζ₁ and the
/// participation held at `params`, `participation`: at Kp > 0 the model's
/// loop gain is `Kp·χ·s` (the actuator coupling χ, the sensor's s), and with
/// s from the sensor circuit's fit, a χ off by a factor `g` is the loop gain
/// off by `g` (exactly: the actuator's path scales by `g`). Returns
/// `(g, σ_g, reduced χ² at g)`, None where it cannot be fitted.
pub fn loop_gain_scale(
    base: &ModalModel,
    frf: &MeasuredFrf,
    params: &Params,
    participation: f64,
    delay_s: f64,
) -> Option<(f64, f64, f64)> {
    if frf.kp <= 0.0 {
        return None;
    }
    let pts = usable_points(frf);
    let model = model_with(base, params, participation);
    let residuals = |x: &[f64]| {
        case_residuals(&model, &[(frf.kp * x[0].exp(), pts.clone())], delay_s, &[1.0])
            .map(|mut r| r.remove(0))
    };
    let ls = least_squares(residuals, &[0.0]).ok()?;
    let id = identifiability(&["loop_gain"], |x| residuals(x).unwrap_or_default(), &ls.x);
    let g = ls.x[0].exp();
    let n = pts.len().max(1) as f64;
    (ls.converged && g.is_finite()).then_some((g, g * id.sigmas[0], ls.ssr / (2.0 * n)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn least_squares_fits_an_exponential_with_the_crate() {
        // y = 2 e^{−0.7 t} at t = 0..9, exactly: a = ln 2, b = ln 0.7.
        let r = |x: &[f64]| {
            Some(
                (0..10)
                    .map(|i| x[0].exp() * (-(x[1].exp()) * i as f64).exp() - 2.0 * (-0.7 * i as f64).exp())
                    .collect(),
            )
        };
        let ls = least_squares(r, &[0.0, 0.0]).expect("fit");
        assert!(ls.converged, "{ls:?}");
        assert!((ls.x[0].exp() - 2.0).abs() < 1e-8 && (ls.x[1].exp() - 0.7).abs() < 1e-8, "{ls:?}");
        assert!(least_squares(|_: &[f64]| Some(vec![1.0]), &[0.0, 1.0]).is_err());
    }
}
