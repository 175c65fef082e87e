//! The closed loop sampled at the control period `T`, with its one-sample
//! controller delay (docs/model.md §3): steady-state frequency response,
//! closed-loop poles and the gain at which the loop goes unstable.
//!
//! The actuator voltage is held over each period (exact zero-order hold from
//! [`zoh`]). The sample taken at `t_k` drives the output over
//! `[t_{k+1}, t_{k+2})`, so over `[t_k, t_{k+1})` the held voltage is
//! `u_k = Kp v_{k−1}`. With `d_k = v_{k−1}` as an extra state:
//!
//! ```text
//! x_{k+1} = Φ x_k + Γ_u Kp d_k + G_a(ω) Y e^{jωt_k}
//! d_{k+1} = c_s · x_k
//! ```
//!
//! The base acceleration is not held: it is the true sinusoid
//! `a_b(t) = −ω² Y e^{jωt}`, integrated exactly over the period:
//!
//! ```text
//! ∫₀ᵀ e^{A(T−τ)} B_a a_b(t_k + τ) dτ
//!   = −ω² Y e^{jωt_k} e^{jωT} ∫₀ᵀ e^{(A − jωI)σ} dσ B_a        (σ = T − τ)
//!   = −ω² Y e^{jωt_k} e^{jωT} (A − jωI)⁻¹ (e^{(A − jωI)T} − I) B_a
//!   = −ω² Y e^{jωt_k} (jωI − A)⁻¹ (e^{jωT} I − Φ) B_a        (Φ = e^{AT})
//! ```
//!
//! (all factors are functions of `A`, so they commute). Hence
//! `G_a = (jωI − A)⁻¹ (e^{jωT} I − Φ) B_a (−ω²)`. At `Kp = 0` the sampled
//! steady state `(e^{jωT} I − Φ)⁻¹ G_a` is then exactly the continuous
//! `(jωI − A)⁻¹ B_a (−ω²)`: sampling changes nothing without feedback.
//!
//! Steady state at the sample instants: `x_k = X z^k`, `d_k = D z^k` with
//! `z = e^{jωT}`. The delay row gives `D = c_s·X / z`, so
//! `(zI − Φ − (Kp / z) Γ_u c_sᵀ) X = G_a`. The feedback is rank one, so this
//! is solved as the open loop `(zI − Φ)⁻¹ G_a = (jωI − A)⁻¹ B_a (−ω²)` plus
//! the actuator path `(zI − Φ)⁻¹ Γ_u` closed through the scalar loop gain
//! `Kp / z` (see `frf::LoopPoint`): two gain-independent solves per
//! frequency, then O(N) per gain. `G_a` itself is never formed; the tests
//! check the result against a direct solve of the augmented recursion with
//! `G_a` from an exponential of the plant driven by a sinusoid generator.
//! This is what the bench's sampled
//! measurements see; components aliased from `ω ± 2π/T` by the staircase
//! actuator voltage are included, and they are negligible while the plant
//! rolls off well below the sample rate.
//!
//! Eigenvalues come from nalgebra's real Schur decomposition after a diagonal
//! (Parlett–Reinsch) balancing, which the plant needs: its entries span
//! `ωₙ²` against `1`.

use nalgebra::{DMatrix, DVector, Schur};
use num_complex::Complex64;
use thiserror::Error;

use super::frf::{sweep_gains, LoopPoint, Response};
use super::state_space::{zoh, ContinuousPlant, INPUT_BASE_ACCEL, INPUT_U};
use super::ModalModel;

const TAU: f64 = 2.0 * std::f64::consts::PI;
/// Gains scanned by [`SampledLoop::stability_limit`] before bisecting:
/// 0, then geometric from `kp_max·10⁻⁶` to `kp_max` (ratio ≈ 1.06 per step).
const SCAN_POINTS: usize = 241;
const SCAN_DECADES: f64 = 6.0;
/// Relative width at which the bisection of the stability limit stops.
const BISECTION_REL_TOL: f64 = 1e-10;
const SCHUR_MAX_ITERATIONS: usize = 10_000;

#[derive(Debug, Error, PartialEq)]
pub enum SampledError {
    #[error("control period {0} s is not a positive finite number: give the loop period in seconds (1e-3 for 1 kHz)")]
    InvalidPeriod(f64),
    #[error("gain limit Kp = {0} for the stability scan is not a finite number ≥ 0: give the largest gain of interest")]
    InvalidKpMax(f64),
    #[error("eigenvalues of the {dim}×{dim} closed-loop matrix at Kp = {kp} did not converge: check the model for non-finite values")]
    EigenvaluesDidNotConverge { dim: usize, kp: f64 },
}

/// A pole in the s-plane with its natural frequency and damping ratio.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EquivalentPole {
    /// The pole, rad/s.
    pub s: Complex64,
    /// `|s| / 2π`, Hz.
    pub natural_frequency_hz: f64,
    /// `−Re s / |s|` (1 for a stable real pole, negative when unstable).
    pub damping_ratio: f64,
}

impl EquivalentPole {
    pub fn from_s(s: Complex64) -> Self {
        let wn = s.norm();
        let damping_ratio = if wn > 0.0 { -s.re / wn } else { 1.0 };
        Self { s, natural_frequency_hz: wn / TAU, damping_ratio }
    }
}

/// The continuous pole `s = ln z / T` equivalent to a z-plane pole, or `None`
/// for `z = 0` (the pure delay at `Kp = 0`, which has no continuous
/// equivalent). The branch of `ln` puts `Im s` in `(−π/T, π/T]`.
pub fn equivalent_continuous_pole(z: Complex64, period_s: f64) -> Option<EquivalentPole> {
    if z.norm() == 0.0 || !z.is_finite() {
        return None;
    }
    Some(EquivalentPole::from_s(z.ln() / period_s))
}

/// The loop sampled at one period, discretised once for many frequencies
/// and gains.
#[derive(Debug, Clone)]
pub struct SampledLoop {
    model: ModalModel,
    plant: ContinuousPlant,
    phi: DMatrix<f64>,
    gamma_u: DVector<f64>,
    period_s: f64,
}

impl SampledLoop {
    pub fn new(model: &ModalModel, period_s: f64) -> Result<Self, SampledError> {
        if !(period_s.is_finite() && period_s > 0.0) {
            return Err(SampledError::InvalidPeriod(period_s));
        }
        let plant = ContinuousPlant::from_model(model);
        let d = zoh(&plant, period_s);
        let gamma_u = d.gamma.column(INPUT_U).into_owned();
        Ok(Self { model: model.clone(), plant, phi: d.phi, gamma_u, period_s })
    }

    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// Steady-state response at the sample instants, per metre of base
    /// displacement (see the module doc for the equations).
    pub fn response(&self, kp: f64, frequency_hz: f64) -> Response {
        match self.point(frequency_hz) {
            Some((pt, z)) => pt.close(&self.model, &self.plant, kp, kp / z),
            None => Response::singular(self.model.modes.len(), kp, frequency_hz),
        }
    }

    /// Responses for every gain (outer) at every frequency (inner); the
    /// gain-independent solves are done once per frequency.
    pub fn sweep(&self, kps: &[f64], frequencies_hz: &[f64]) -> Vec<Vec<Response>> {
        let points: Vec<_> = frequencies_hz.iter().map(|&f| (f, self.point(f))).collect();
        sweep_gains(self.model.modes.len(), kps, &points, |(pt, z), kp| {
            pt.close(&self.model, &self.plant, kp, kp / z)
        })
    }

    /// The gain-independent part at one frequency, and `z = e^{jωT}`.
    /// Open loop: `(zI − Φ)⁻¹ G_a = (jωI − A)⁻¹ B_a (−ω²)` (module doc), so
    /// it is solved with the continuous resolvent directly. Actuator path:
    /// `(zI − Φ)⁻¹ Γ_u`; the loop gain is `Kp / z` (the delay row,
    /// `D = c_s·X / z`).
    fn point(&self, frequency_hz: f64) -> Option<(LoopPoint, Complex64)> {
        let w = TAU * frequency_hz;
        let n = self.plant.state_dim();
        let z = Complex64::from_polar(1.0, w * self.period_s);
        let mut resolvent =
            DMatrix::<Complex64>::from_fn(n, n, |i, j| Complex64::from(-self.plant.a[(i, j)]));
        let mut discrete = DMatrix::<Complex64>::from_fn(n, n, |i, j| Complex64::from(-self.phi[(i, j)]));
        for i in 0..n {
            resolvent[(i, i)] += Complex64::new(0.0, w);
            discrete[(i, i)] += z;
        }
        let forced = DVector::<Complex64>::from_fn(n, |i, _| {
            Complex64::from(-w * w * self.plant.b[(i, INPUT_BASE_ACCEL)])
        });
        let x_open = resolvent.lu().solve(&forced)?;
        let x_act = discrete.lu().solve(&self.gamma_u.map(Complex64::from))?;
        Some((LoopPoint::new(&self.plant, x_open, x_act, frequency_hz), z))
    }

    /// The closed-loop transition of `[x; d]` (dimension `2N + 2`, the last
    /// state the delayed sensor sample): `[[Φ, Kp Γ_u], [c_sᵀ, 0]]`.
    pub fn transition(&self, kp: f64) -> DMatrix<f64> {
        let n = self.plant.state_dim();
        let mut m = DMatrix::zeros(n + 1, n + 1);
        m.view_mut((0, 0), (n, n)).copy_from(&self.phi);
        for i in 0..n {
            m[(i, n)] = kp * self.gamma_u[i];
            m[(n, i)] = self.plant.c_sensor[i];
        }
        m
    }

    /// z-plane eigenvalues of [`Self::transition`], largest magnitude first.
    pub fn closed_loop_poles(&self, kp: f64) -> Result<Vec<Complex64>, SampledError> {
        eigenvalues(self.transition(kp), kp)
    }

    /// Largest `|z|` of the closed-loop poles: the loop is stable below 1.
    pub fn spectral_radius(&self, kp: f64) -> Result<f64, SampledError> {
        Ok(self.closed_loop_poles(kp)?.first().map_or(0.0, |z| z.norm()))
    }

    /// The smallest `Kp ≥ 0` with spectral radius `≥ 1`, or `None` if the loop
    /// is stable for every gain up to `kp_max`. Scans 0 and a geometric grid
    /// over the six decades below `kp_max`, then bisects the first unstable
    /// interval to a relative width of 1e-10. An unstable window narrower
    /// than one grid step (≈ 6 %) could be missed.
    pub fn stability_limit(&self, kp_max: f64) -> Result<Option<f64>, SampledError> {
        stability_limit_of(kp_max, |kp| self.spectral_radius(kp))
    }
}

/// The smallest `Kp ≥ 0` in `[0, kp_max]` at which `spectral_radius(Kp) ≥ 1`
/// (see [`SampledLoop::stability_limit`] for the scan and its one caveat);
/// shared by every sampled loop of the crate (P's here, the observer law's in
/// `control::observer_loop`).
pub(crate) fn stability_limit_of(
    kp_max: f64,
    spectral_radius: impl Fn(f64) -> Result<f64, SampledError>,
) -> Result<Option<f64>, SampledError> {
    if !(kp_max.is_finite() && kp_max >= 0.0) {
        return Err(SampledError::InvalidKpMax(kp_max));
    }
    let unstable = |kp: f64| -> Result<bool, SampledError> { Ok(spectral_radius(kp)? >= 1.0) };
    if unstable(0.0)? {
        return Ok(Some(0.0));
    }
    if kp_max == 0.0 {
        return Ok(None);
    }
    let mut lo = 0.0;
    for i in 0..SCAN_POINTS {
        let hi = if i + 1 == SCAN_POINTS {
            kp_max
        } else {
            kp_max * 10f64.powf(SCAN_DECADES * (i as f64 / (SCAN_POINTS - 1) as f64 - 1.0))
        };
        if unstable(hi)? {
            let mut hi = hi;
            while hi - lo > BISECTION_REL_TOL * hi {
                let mid = 0.5 * (lo + hi);
                if unstable(mid)? {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            return Ok(Some(hi));
        }
        lo = hi;
    }
    Ok(None)
}

/// Sampled-loop response at one frequency. Discretises on every call: use
/// [`SampledLoop`] for sweeps.
pub fn sampled_response(
    model: &ModalModel,
    kp: f64,
    frequency_hz: f64,
    period_s: f64,
) -> Result<Response, SampledError> {
    Ok(SampledLoop::new(model, period_s)?.response(kp, frequency_hz))
}

/// z-plane closed-loop poles of the sampled loop with its delay state,
/// largest magnitude first. Convert with [`equivalent_continuous_pole`].
pub fn closed_loop_poles(model: &ModalModel, kp: f64, period_s: f64) -> Result<Vec<Complex64>, SampledError> {
    SampledLoop::new(model, period_s)?.closed_loop_poles(kp)
}

/// Largest `|z|` of the sampled closed loop.
pub fn spectral_radius(model: &ModalModel, kp: f64, period_s: f64) -> Result<f64, SampledError> {
    SampledLoop::new(model, period_s)?.spectral_radius(kp)
}

/// See [`SampledLoop::stability_limit`].
pub fn stability_limit(model: &ModalModel, period_s: f64, kp_max: f64) -> Result<Option<f64>, SampledError> {
    SampledLoop::new(model, period_s)?.stability_limit(kp_max)
}

/// Poles of the continuous loop `u = Kp v`: eigenvalues of
/// `A + Kp B_u c_sᵀ`, rad/s, largest real part first.
pub fn continuous_closed_loop_poles(model: &ModalModel, kp: f64) -> Result<Vec<Complex64>, SampledError> {
    let p = ContinuousPlant::from_model(model);
    let a_cl = &p.a + (p.b.column(INPUT_U) * p.c_sensor.transpose()) * kp;
    let mut poles = eigenvalues(a_cl, kp)?;
    poles.sort_by(|a, b| b.re.total_cmp(&a.re));
    Ok(poles)
}

/// Eigenvalues of a real matrix, largest magnitude first.
pub(crate) fn eigenvalues(mut m: DMatrix<f64>, kp: f64) -> Result<Vec<Complex64>, SampledError> {
    let dim = m.nrows();
    balance(&mut m);
    let schur = Schur::try_new(m, f64::EPSILON, SCHUR_MAX_ITERATIONS)
        .ok_or(SampledError::EigenvaluesDidNotConverge { dim, kp })?;
    let mut eig: Vec<Complex64> = schur.complex_eigenvalues().iter().copied().collect();
    if eig.iter().any(|z| !z.is_finite()) {
        return Err(SampledError::EigenvaluesDidNotConverge { dim, kp });
    }
    eig.sort_by(|a, b| b.norm().total_cmp(&a.norm()));
    Ok(eig)
}

/// Diagonal similarity `D⁻¹ M D` with powers of two that equalises row and
/// column norms (Parlett & Reinsch; Numerical Recipes `balanc`). It leaves
/// the eigenvalues unchanged and makes them far less sensitive to rounding.
fn balance(m: &mut DMatrix<f64>) {
    const RADIX: f64 = 2.0;
    const MAX_SWEEPS: usize = 100;
    let n = m.nrows();
    for _ in 0..MAX_SWEEPS {
        let mut done = true;
        for i in 0..n {
            let (mut c, mut r) = (0.0, 0.0);
            for j in (0..n).filter(|&j| j != i) {
                c += m[(j, i)].abs();
                r += m[(i, j)].abs();
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            while c < r / RADIX {
                f *= RADIX;
                c *= RADIX * RADIX;
            }
            while c > r * RADIX {
                f /= RADIX;
                c /= RADIX * RADIX;
            }
            if (c + r) / f < 0.95 * s {
                done = false;
                m.row_mut(i).scale_mut(1.0 / f);
                m.column_mut(i).scale_mut(f);
            }
        }
        if done {
            break;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An oscillator at 100 Hz written as `[[0, 1], [−ω², −2ζω]]` has row and
    /// column norms 1 against ω² ≈ 3.9e5; balancing must bring them within a
    /// factor of 4 of each other and keep trace and determinant (the
    /// eigenvalues) unchanged.
    #[test]
    fn balancing_equalises_norms_and_keeps_eigenvalues() {
        let w = 2.0 * std::f64::consts::PI * 100.0;
        let mut m = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -w * w, -0.02 * w]);
        let (trace, det) = (m.trace(), m.determinant());
        balance(&mut m);
        assert!((m.trace() - trace).abs() < 1e-12 * trace.abs());
        assert!((m.determinant() - det).abs() < 1e-12 * det.abs());
        let ratio = m[(0, 1)].abs() / m[(1, 0)].abs();
        assert!((0.25..=4.0).contains(&ratio), "off-diagonal ratio {ratio}");
    }
}
