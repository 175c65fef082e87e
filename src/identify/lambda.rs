//! The λ_RE, λ_IMG weights of the paper's Eq 24, fitted to the measured
//! sensor-voltage FRFs of several Kp cases, as the paper's section 3.2 did
//! (it found 1.1 and 0.8).
//!
//! The paper's model keeps the tip response of Eq 18 (unweighted) and weights
//! `RE` and `IMG` in the sensor voltage's Eq 24, numerator and feedback alike;
//! that is how it reproduces a γ_v that changes with Kp (Fig 10). Here the
//! measured `v/base` of each point is `(v/w_rel)·(tip/base − 1)`, and the
//! model's is [`continuous_response_weighted_delayed`] (Eq 24 over every mode,
//! with the sampled loop's delay) at the already identified constants. The
//! residual of a point is `(ln|v/base|_model − ln|v/base|_meas)/σ` with `σ`
//! the point's relative standard error (magnitudes only, as the paper's
//! Fig 9, so the wiring's sign does not matter). argmin's Nelder–Mead on
//! `ln λ`, from `(1, 1)`, inside [`LAMBDA_RANGE`] (the profile's bounds); a
//! weight left at a bound is reported and the fit marked not
//! [`LambdaFit::usable`].
//!
//! Because `v/w_rel` of this model changes with Kp, the circuit should come
//! from Eq 25 with it free ([`super::fit::fit_eq25_with_circuit`]), as the
//! paper's did; `avc-tui fit --lambda` does so when three gains fix it.
//!
//! Identifiability: the weights multiply the sensor sensitivity `S` in every
//! term of Eq 24, so `λ` is fixed only relative to the `S` and corner found
//! before it (from the tip's response, Eq 25, as the paper found its C and R).
//! The identifiability check of [`super::fit::identifiability`] is run on the
//! two weights; near the resonance `RE` and `IMG` barely change with
//! frequency, so with one gain only, or cases that do not move the loop, the
//! weights come out correlated and the warning says so.

use serde::Serialize;

use super::estimate::{MeasuredFrf, MIN_SENSOR_GOODNESS};
use super::fit::{identifiability, nm_minimise, Params};
use super::IdentifyError;
use crate::model::frf::{continuous_response_weighted_delayed, Lambda};
use crate::model::ModalModel;

/// One case's fit of Eq 24.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LambdaCase {
    pub kp: f64,
    pub source: String,
    pub points: usize,
    /// RMS of `ln|v/base|_model − ln|v/base|_meas` with the fitted weights
    /// and with `λ = (1, 1)` (Eq 19).
    pub rms_log_residual: f64,
    pub rms_log_residual_unweighted: f64,
}

/// The weights with their standard errors, residuals per case and warnings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LambdaFit {
    pub lambda_re: f64,
    pub lambda_re_sigma: f64,
    pub lambda_img: f64,
    pub lambda_img_sigma: f64,
    pub correlation: f64,
    pub cases: Vec<LambdaCase>,
    pub warnings: Vec<String>,
    /// Inside the bounds, with finite standard errors and no
    /// identifiability warning: fit to be written into a profile.
    pub usable: bool,
}

/// The weights are searched in this range (the profile's bounds on
/// `model.lambda_re`, `model.lambda_img`).
pub const LAMBDA_RANGE: (f64, f64) = (0.1, 10.0);

/// A usable point: frequency, measured |v/base| (V/m) and relative σ.
type Point = (f64, f64, f64);

/// A case with its usable points.
type Case<'a> = (&'a MeasuredFrf, Vec<Point>);

fn measured_points(frf: &MeasuredFrf) -> Vec<Point> {
    frf.points
        .iter()
        .filter_map(|p| {
            let s = p.sensor_over_relative?;
            if p.sensor_goodness? < MIN_SENSOR_GOODNESS {
                return None;
            }
            let rel = p.tip_over_base - 1.0;
            let v = (s * rel).norm();
            if !(v.is_finite() && v > 0.0) {
                return None;
            }
            // σ of |tip − 1| from σ of |tip|: |tip|σ_tip/|tip − 1|.
            let tip_sigma = p.tip_rel_sigma * p.tip_over_base.norm() / rel.norm();
            let sigma = p.sensor_rel_sigma.unwrap_or(0.01).hypot(tip_sigma).max(1e-3);
            Some((p.frequency_hz, v, sigma))
        })
        .collect()
}

/// Eq 24's residuals over every case at `lambda`.
fn residuals(model: &ModalModel, cases: &[Case<'_>], lambda: Lambda, delay_s: f64) -> Vec<f64> {
    cases
        .iter()
        .flat_map(|(frf, pts)| {
            pts.iter().map(move |&(f, v, sigma)| {
                let h = continuous_response_weighted_delayed(model, frf.kp, f, lambda, delay_s)
                    .sensor_volts_per_m;
                let r = (h.norm().ln() - v.ln()) / sigma;
                if r.is_finite() {
                    r
                } else {
                    1e3
                }
            })
        })
        .collect()
}

/// Fits `λ_RE, λ_IMG` to the measured sensor voltages of `frfs`, with the
/// model `params.apply(base)` (the constants identified before).
pub fn fit_lambda(
    base: &ModalModel,
    params: &Params,
    frfs: &[MeasuredFrf],
    delay_s: f64,
) -> Result<LambdaFit, IdentifyError> {
    let model = params.apply(base);
    let cases: Vec<Case<'_>> =
        frfs.iter().map(|f| (f, measured_points(f))).filter(|(_, p)| !p.is_empty()).collect();
    let n_points: usize = cases.iter().map(|c| c.1.len()).sum();
    if n_points < 3 {
        return Err(IdentifyError::Fit(format!(
            "the λ weights of Eq 24 need at least 3 FRF points with a sensor voltage fitted with goodness ≥ \
             {MIN_SENSOR_GOODNESS}; the recordings give {n_points}"
        )));
    }
    // ln λ clamped to the range: outside it the objective is flat, so the
    // simplex comes back, and a weight left at a bound is reported.
    let (lo, hi) = (LAMBDA_RANGE.0.ln(), LAMBDA_RANGE.1.ln());
    let lam = |x: &[f64]| Lambda { re: x[0].clamp(lo, hi).exp(), img: x[1].clamp(lo, hi).exp() };
    let ssr = |x: &[f64]| residuals(&model, &cases, lam(x), delay_s).iter().map(|r| r * r).sum::<f64>();
    let (x1, _, _) = nm_minimise(ssr, &[0.0, 0.0], 0.2, 600)?;
    let (x, _, _) = nm_minimise(ssr, &x1, 0.02, 600)?;
    let x: Vec<f64> = x.iter().map(|v| v.clamp(lo, hi)).collect();
    let lambda = lam(&x);
    let id =
        identifiability(&["lambda_re", "lambda_img"], |p| residuals(&model, &cases, lam(p), delay_s), &x);
    let mut warnings: Vec<String> = id.warnings.iter().map(|w| format!("Eq 24 weights: {w}")).collect();
    let identifiable = warnings.is_empty();
    let mut at_bound = false;
    for (name, v, xv) in [("lambda_re", lambda.re, x[0]), ("lambda_img", lambda.img, x[1])] {
        if xv <= lo + 1e-6 || xv >= hi - 1e-6 {
            at_bound = true;
            warnings.push(format!(
                "Eq 24 weights: {name} = {v:.4} is at the bound of [{}, {}]: the sensor voltages are not those of \
                 Eq 24 (a chain that is not linear, like the Pi's relay and dead zone?)",
                LAMBDA_RANGE.0, LAMBDA_RANGE.1
            ));
        }
    }
    if cases.len() < 2 {
        warnings.push(
            "Eq 24 weights from one gain only: the paper fitted them over several Kp (give recordings at two or more)"
                .into(),
        );
    }
    let rms = |l: Lambda, pts: &[Point], kp: f64| {
        let sum: f64 = pts
            .iter()
            .map(|&(f, v, _)| {
                let h = continuous_response_weighted_delayed(&model, kp, f, l, delay_s).sensor_volts_per_m;
                (h.norm().ln() - v.ln()).powi(2)
            })
            .sum();
        (sum / pts.len() as f64).sqrt()
    };
    let rows = cases
        .iter()
        .map(|(frf, pts)| LambdaCase {
            kp: frf.kp,
            source: frf.source.display().to_string(),
            points: pts.len(),
            rms_log_residual: rms(lambda, pts, frf.kp),
            rms_log_residual_unweighted: rms(Lambda::default(), pts, frf.kp),
        })
        .collect();
    Ok(LambdaFit {
        lambda_re: lambda.re,
        lambda_re_sigma: lambda.re * id.sigmas[0],
        lambda_img: lambda.img,
        lambda_img_sigma: lambda.img * id.sigmas[1],
        correlation: id.correlation(0, 1),
        cases: rows,
        warnings,
        usable: identifiable && !at_bound && id.sigmas.iter().all(|s| s.is_finite()),
    })
}
