//! Continuous closed-loop frequency responses of the link under proportional
//! control on the sensor voltage (paper Eqs 14–19 and 24, docs/model.md §3).
//!
//! Per mode, with harmonic base displacement `Y e^{jωt}` (so `a_b = −ω² Y` and
//! the modal forcing is `−Γ a_b = Γ ω² Y`):
//!
//! ```text
//! (ωₙ² − ω² + 2jζₙωₙω) Pₙ = Γₙ ω² Y + χₙ u          (Eq 8, mass-normalised)
//! v = −Σₙ (RE(ω) + j IMG(ω))ₙ Pₙ                      (Eqs 13–14)
//! u = Kp v                                            (Eq 17)
//! ```
//!
//! Eqs 15–16 are written with the physical `C` and `R`; only `s = κ/C` and
//! `ω_c = 1/(2RC)` are identifiable (docs/model.md §2), so dividing numerator
//! and denominator by `C²` gives the form used here:
//! `RE = s ω²/(ω² + ω_c²)`, `IMG = s ω ω_c/(ω² + ω_c²)`.
//!
//! The paper's `F0` is both the base displacement (Eq 7) and the modal force
//! (Eq 8). Here the single-mode Eqs 18, 19 and 24 are per unit **modal force**
//! `F = Γ ω² Y`, while [`Response`] is per metre of **base displacement**.
//! The paper also drops the sensor's own moment `χ_ps v_ps` of Eq 8; so do we.
//!
//! Eq 24 prints its numerator as `+(λ_RE RE + j λ_IMG IMG)`, the opposite sign
//! to Eq 19 (`−RE − j IMG`), which follows from Eq 14. [`eq24_sensor_per_force`]
//! keeps the sign of Eq 14/19, so that with `λ = (1, 1)` it reduces to Eq 19;
//! the printed sign only turns the phase by 180° and leaves the magnitude.
//!
//! The multi-mode response is solved as a linear system at each frequency,
//! two independent ways: [`ContinuousLoop::response`] from the state space of
//! [`super::state_space::ContinuousPlant`] (open loop and actuator path, then
//! the rank-one feedback closed by a scalar division, so a sweep over gains
//! costs one solve per frequency), and [`continuous_response_weighted`] from
//! the modal equations above with the Eq 24 weights on every mode.

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use serde::Serialize;
use thiserror::Error;

use super::state_space::{ContinuousPlant, INPUT_BASE_ACCEL, INPUT_U};
use super::{ModalModel, Mode};

const TAU: f64 = 2.0 * std::f64::consts::PI;

/// Steady-state closed-loop response at one frequency, per metre of base
/// displacement amplitude. All values are phasors relative to the base
/// displacement `Y e^{jωt}`.
#[derive(Debug, Clone, PartialEq)]
pub struct Response {
    pub frequency_hz: f64,
    pub kp: f64,
    /// Modal coordinates `Pₙ / Y`, √kg (m·√kg per m).
    pub modal_per_m: Vec<Complex64>,
    /// Absolute tip over base displacement, `1 + Σ φₙ(L) Pₙ / Y` (Fig 8).
    pub tip_over_base: Complex64,
    /// Sensor channel-0 voltage per metre of base displacement, V/m (Fig 9).
    pub sensor_volts_per_m: Complex64,
}

impl Response {
    /// Relative tip displacement over base displacement, `Σ φₙ(L) Pₙ / Y`.
    pub fn relative_tip_over_base(&self) -> Complex64 {
        self.tip_over_base - 1.0
    }

    fn from_modal(
        model: &ModalModel,
        kp: f64,
        frequency_hz: f64,
        modal: Vec<Complex64>,
        v: Complex64,
    ) -> Self {
        let rel: Complex64 = model.modes.iter().zip(&modal).map(|(m, p)| m.tip_shape * p).sum();
        Self { frequency_hz, kp, modal_per_m: modal, tip_over_base: 1.0 + rel, sensor_volts_per_m: v }
    }

    /// A response whose linear system was singular (an undamped resonance hit
    /// exactly): every value is NaN rather than a made-up number.
    pub(crate) fn singular(n_modes: usize, kp: f64, frequency_hz: f64) -> Self {
        let nan = Complex64::new(f64::NAN, f64::NAN);
        Self {
            frequency_hz,
            kp,
            modal_per_m: vec![nan; n_modes],
            tip_over_base: nan,
            sensor_volts_per_m: nan,
        }
    }
}

/// The weights of Eq 24 on the sensor's stiffness-like (`RE`) and
/// damping-like (`IMG`) terms. The paper's fit is `re = 1.1, img = 0.8`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Lambda {
    pub re: f64,
    pub img: f64,
}

impl Lambda {
    /// The paper's fitted weights (section 3.2, Eq 24).
    pub const PAPER_FIT: Lambda = Lambda { re: 1.1, img: 0.8 };
}

impl Default for Lambda {
    fn default() -> Self {
        Self { re: 1.0, img: 1.0 }
    }
}

/// Eq 15 in identified form: `s ω² / (ω² + ω_c²)`, V/(m·√kg).
pub fn re(sensitivity: f64, corner_rad_s: f64, omega: f64) -> f64 {
    sensitivity * omega * omega / (omega * omega + corner_rad_s * corner_rad_s)
}

/// Eq 16 in identified form: `s ω ω_c / (ω² + ω_c²)`, V/(m·√kg).
pub fn img(sensitivity: f64, corner_rad_s: f64, omega: f64) -> f64 {
    sensitivity * omega * corner_rad_s / (omega * omega + corner_rad_s * corner_rad_s)
}

/// Denominator shared by Eqs 18, 19 and 24 (with `λ = (1, 1)` for 18 and 19).
fn single_mode_denominator(mode: &Mode, corner_rad_s: f64, kp: f64, omega: f64, lambda: Lambda) -> Complex64 {
    let wn = mode.omega();
    let s = mode.sensor_sensitivity;
    let g = mode.actuator_coupling * kp;
    Complex64::new(
        -omega * omega + wn * wn + g * lambda.re * re(s, corner_rad_s, omega),
        2.0 * mode.damping_ratio * wn * omega + g * lambda.img * img(s, corner_rad_s, omega),
    )
}

/// Eq 18: `P / F` for one mode, `F` the modal force (N/√kg); angular
/// frequency `omega` in rad/s.
pub fn eq18_modal_per_force(mode: &Mode, corner_rad_s: f64, kp: f64, omega: f64) -> Complex64 {
    1.0 / single_mode_denominator(mode, corner_rad_s, kp, omega, Lambda::default())
}

/// Eq 19: `v / F` for one mode, `F` the modal force, V per N/√kg.
pub fn eq19_sensor_per_force(mode: &Mode, corner_rad_s: f64, kp: f64, omega: f64) -> Complex64 {
    let s = mode.sensor_sensitivity;
    let num = Complex64::new(-re(s, corner_rad_s, omega), -img(s, corner_rad_s, omega));
    num / single_mode_denominator(mode, corner_rad_s, kp, omega, Lambda::default())
}

/// Eq 24: Eq 19 with the weights `λ` on `RE` and `IMG` in numerator and
/// denominator. The numerator keeps the sign of Eq 14 (see module doc): the
/// paper prints it positive.
pub fn eq24_sensor_per_force(
    mode: &Mode,
    corner_rad_s: f64,
    kp: f64,
    omega: f64,
    lambda: Lambda,
) -> Complex64 {
    let s = mode.sensor_sensitivity;
    let num =
        Complex64::new(-lambda.re * re(s, corner_rad_s, omega), -lambda.img * img(s, corner_rad_s, omega));
    num / single_mode_denominator(mode, corner_rad_s, kp, omega, lambda)
}

/// Every gain (outer) at every frequency (inner), from the gain-independent
/// points solved once per frequency; `close(point, kp)` closes the loop at one
/// gain, a frequency without a point (a singular solve) gives NaN values.
pub(super) fn sweep_gains<P>(
    n_modes: usize,
    kps: &[f64],
    points: &[(f64, Option<P>)],
    close: impl Fn(&P, f64) -> Response,
) -> Vec<Vec<Response>> {
    kps.iter()
        .map(|&kp| {
            points
                .iter()
                .map(|(f, pt)| match pt {
                    Some(pt) => close(pt, kp),
                    None => Response::singular(n_modes, kp, *f),
                })
                .collect()
        })
        .collect()
}

/// The continuous loop, with the plant's state space built once so that many
/// frequencies and gains can be evaluated cheaply.
#[derive(Debug, Clone)]
pub struct ContinuousLoop {
    model: ModalModel,
    plant: ContinuousPlant,
}

impl ContinuousLoop {
    pub fn new(model: &ModalModel) -> Self {
        Self { model: model.clone(), plant: ContinuousPlant::from_model(model) }
    }

    pub fn plant(&self) -> &ContinuousPlant {
        &self.plant
    }

    /// Closed loop `u = Kp v`, per metre of base displacement.
    pub fn response(&self, kp: f64, frequency_hz: f64) -> Response {
        self.response_delayed(kp, frequency_hz, 0.0)
    }

    /// Closed loop with a pure delay in the feedback, `u = Kp e^{−jωτ} v`.
    /// With `τ = 1.5 T` this approximates the loop sampled at period `T`
    /// (zero-order hold: half a sample; the controller: one more sample).
    pub fn response_delayed(&self, kp: f64, frequency_hz: f64, delay_s: f64) -> Response {
        match self.point(frequency_hz) {
            Some(pt) => {
                let k = kp * Complex64::from_polar(1.0, -TAU * frequency_hz * delay_s);
                pt.close(&self.model, &self.plant, kp, k)
            }
            None => Response::singular(self.model.modes.len(), kp, frequency_hz),
        }
    }

    /// Responses for every gain (outer) at every frequency (inner); the
    /// gain-independent solve is done once per frequency.
    pub fn sweep(&self, kps: &[f64], frequencies_hz: &[f64]) -> Vec<Vec<Response>> {
        let points: Vec<_> = frequencies_hz.iter().map(|&f| (f, self.point(f))).collect();
        sweep_gains(self.model.modes.len(), kps, &points, |pt, kp| {
            pt.close(&self.model, &self.plant, kp, Complex64::from(kp))
        })
    }

    /// `(jωI − A) [X_open, X_act] = [B_a (−ω²), B_u]` (per metre of base
    /// displacement, `a_b = −ω² Y`).
    fn point(&self, frequency_hz: f64) -> Option<LoopPoint> {
        let w = TAU * frequency_hz;
        let p = &self.plant;
        let n = p.state_dim();
        let mut m = DMatrix::<Complex64>::from_fn(n, n, |i, j| Complex64::from(-p.a[(i, j)]));
        for i in 0..n {
            m[(i, i)] += Complex64::new(0.0, w);
        }
        let rhs = DMatrix::<Complex64>::from_fn(n, 2, |i, j| match j {
            0 => Complex64::from(-w * w * p.b[(i, INPUT_BASE_ACCEL)]),
            _ => Complex64::from(p.b[(i, INPUT_U)]),
        });
        let x = m.lu().solve(&rhs)?;
        Some(LoopPoint::new(p, x.column(0).into_owned(), x.column(1).into_owned(), frequency_hz))
    }
}

/// One frequency of a loop with a single sensor voltage fed back to a single
/// actuator voltage. Because that feedback is rank one, the closed loop for
/// any complex loop gain `k` (`u = k v`) follows from the open-loop state
/// `X_open` and the actuator's path `X_act` by one scalar division:
/// `v = v_open / (1 − k c_s·X_act)`, `X = X_open + k v X_act`.
/// (From `X = X_open + X_act u`, `u = k c_s·X`.)
#[derive(Debug, Clone)]
pub(crate) struct LoopPoint {
    frequency_hz: f64,
    x_open: DVector<Complex64>,
    x_act: DVector<Complex64>,
    v_open: Complex64,
    loop_tf: Complex64,
}

impl LoopPoint {
    pub(crate) fn new(
        plant: &ContinuousPlant,
        x_open: DVector<Complex64>,
        x_act: DVector<Complex64>,
        frequency_hz: f64,
    ) -> Self {
        let dot = |x: &DVector<Complex64>| -> Complex64 {
            x.iter().zip(plant.c_sensor.iter()).map(|(a, c)| a * c).sum()
        };
        let (v_open, loop_tf) = (dot(&x_open), dot(&x_act));
        Self { frequency_hz, x_open, x_act, v_open, loop_tf }
    }

    /// The closed loop with `u = k v`; `kp` is only recorded in the result.
    pub(crate) fn close(
        &self,
        model: &ModalModel,
        plant: &ContinuousPlant,
        kp: f64,
        k: Complex64,
    ) -> Response {
        let den = 1.0 - k * self.loop_tf;
        if den.norm() == 0.0 {
            return Response::singular(model.modes.len(), kp, self.frequency_hz);
        }
        let u = k * (self.v_open / den);
        let x = &self.x_open + &self.x_act * u;
        response_from_state(model, plant, kp, self.frequency_hz, &x)
    }
}

/// Read the modal coordinates and outputs out of a state phasor laid out as
/// in [`ContinuousPlant`].
pub(crate) fn response_from_state(
    model: &ModalModel,
    plant: &ContinuousPlant,
    kp: f64,
    frequency_hz: f64,
    x: &DVector<Complex64>,
) -> Response {
    let modal = (0..model.modes.len()).map(|n| x[2 * n]).collect();
    let v = x.iter().zip(plant.c_sensor.iter()).map(|(a, c)| a * c).sum();
    Response::from_modal(model, kp, frequency_hz, modal, v)
}

/// Continuous closed-loop response per metre of base displacement (Eq 18
/// generalised to all modes of `model`). Builds the state space on every
/// call: use [`ContinuousLoop`] for sweeps.
pub fn continuous_response(model: &ModalModel, kp: f64, frequency_hz: f64) -> Response {
    ContinuousLoop::new(model).response(kp, frequency_hz)
}

/// Eq 24 generalised to all modes: the sensor voltage is
/// `v = −Σₙ (λ_RE REₙ + j λ_IMG IMGₙ) Pₙ` and the loop closes through it, so
/// the weights act on the response and on the feedback alike. Solved from
/// the modal equations (unknowns `P₁…P_N, v`), independent of the state
/// space; with `λ = (1, 1)` it equals [`continuous_response`].
pub fn continuous_response_weighted(
    model: &ModalModel,
    kp: f64,
    frequency_hz: f64,
    lambda: Lambda,
) -> Response {
    continuous_response_weighted_delayed(model, kp, frequency_hz, lambda, 0.0)
}

/// [`continuous_response_weighted`] with a pure delay `τ` in the feedback,
/// `u = Kp e^{−jωτ} v` (the sampled loop's 1.5 samples, as
/// [`ContinuousLoop::response_delayed`]); `delay_s = 0` is
/// [`continuous_response_weighted`].
pub fn continuous_response_weighted_delayed(
    model: &ModalModel,
    kp: f64,
    frequency_hz: f64,
    lambda: Lambda,
    delay_s: f64,
) -> Response {
    let w = TAU * frequency_hz;
    let n = model.modes.len();
    let wc = model.sensor_corner_rad_s;
    let k = kp * Complex64::from_polar(1.0, -w * delay_s);
    let mut m = DMatrix::<Complex64>::zeros(n + 1, n + 1);
    let mut rhs = DVector::<Complex64>::zeros(n + 1);
    for (i, mode) in model.modes.iter().enumerate() {
        let wn = mode.omega();
        m[(i, i)] = Complex64::new(wn * wn - w * w, 2.0 * mode.damping_ratio * wn * w);
        m[(i, n)] = -mode.actuator_coupling * k;
        rhs[i] = Complex64::from(mode.participation * w * w);
        let s = mode.sensor_sensitivity;
        m[(n, i)] = Complex64::new(lambda.re * re(s, wc, w), lambda.img * img(s, wc, w));
    }
    m[(n, n)] = Complex64::from(1.0);
    match m.lu().solve(&rhs) {
        Some(x) => {
            let modal = x.iter().take(n).copied().collect();
            Response::from_modal(model, kp, frequency_hz, modal, x[n])
        }
        None => Response::singular(n, kp, frequency_hz),
    }
}

/// A frequency grid that cannot be built.
#[derive(Debug, Error, PartialEq)]
pub enum GridError {
    #[error("frequency grid needs at least 2 points, got {0}: ask for more points")]
    TooFewPoints(usize),
    #[error("frequency grid from {start} Hz to {stop} Hz is not increasing and finite: give start < stop")]
    BadRange { start: f64, stop: f64 },
    #[error("a logarithmic frequency grid must start above 0 Hz, got {0} Hz: give a positive start")]
    NonPositiveLogStart(f64),
}

fn check_range(start_hz: f64, stop_hz: f64, points: usize) -> Result<(), GridError> {
    if points < 2 {
        return Err(GridError::TooFewPoints(points));
    }
    if !(start_hz.is_finite() && stop_hz.is_finite() && start_hz < stop_hz) {
        return Err(GridError::BadRange { start: start_hz, stop: stop_hz });
    }
    Ok(())
}

/// `points` frequencies evenly spaced from `start_hz` to `stop_hz` inclusive.
pub fn linear_grid(start_hz: f64, stop_hz: f64, points: usize) -> Result<Vec<f64>, GridError> {
    check_range(start_hz, stop_hz, points)?;
    let step = (stop_hz - start_hz) / (points - 1) as f64;
    Ok((0..points).map(|i| if i + 1 == points { stop_hz } else { start_hz + step * i as f64 }).collect())
}

/// `points` frequencies with equal ratios from `start_hz` to `stop_hz` inclusive.
pub fn log_grid(start_hz: f64, stop_hz: f64, points: usize) -> Result<Vec<f64>, GridError> {
    check_range(start_hz, stop_hz, points)?;
    if start_hz <= 0.0 {
        return Err(GridError::NonPositiveLogStart(start_hz));
    }
    let ratio = (stop_hz / start_hz).ln() / (points - 1) as f64;
    Ok((0..points)
        .map(|i| if i + 1 == points { stop_hz } else { start_hz * (ratio * i as f64).exp() })
        .collect())
}

/// Phase of `c` in degrees, in (−180°, 180°].
pub fn phase_deg(c: Complex64) -> f64 {
    c.arg().to_degrees()
}

/// Phases along a sweep with the ±360° jumps removed, so a plotted phase
/// curve is continuous.
pub fn unwrapped_phase_deg(values: &[Complex64]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::with_capacity(values.len());
    for c in values {
        let mut p = phase_deg(*c);
        if let Some(&prev) = out.last() {
            p += 360.0 * ((prev - p) / 360.0).round();
        }
        out.push(p);
    }
    out
}
