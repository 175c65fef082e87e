//! The observer law's closed loop where it is linear: its poles, the gain at
//! which it goes unstable and its steady frequency response, for the same
//! views as P's sampled loop ([`crate::model::sampled`]).
//!
//! The law is linear while the reading is outside the dead zone (a
//! measurement of `v`, the converter's step neglected), the observer has full
//! authority (its innovations agree with its model) and neither its bound
//! (what the reading allows) nor the actuators' clamps are reached. Then,
//! with the plant's state `x` (every mode of the profile: the twin's plant,
//! not the observer's one-mode model), the estimate `x̂`, and the commands
//! `c₁` (computed at the previous tick, held over the current period) and `c₂`
//! (the one before it, which the observer's prediction uses), one tick is
//!
//! ```text
//! x⁺  = Φ x + Γ c₁ + G_a(ω) Y e^{jωt_k}          (the plant, ZOH at T)
//! x̂⁺  = F Φₒ x̂ + F Γₒ c₂ + K c_s·x               (predict, update; F = I − K e₃ᵀ)
//! c₁⁺ = Kp (ℓ·x̂⁺ + ℓ_u c₁)                        (the command's lead, observer.rs)
//! c₂⁺ = c₁
//! ```
//!
//! a real transition of dimension `n + 5` whose eigenvalues are the loop's
//! poles. At `Kp = 0` they are the plant's, the observer's error dynamics
//! `(I − K e₃ᵀ) Φₒ` and two zeros (the command slots): the estimate never
//! drives the plant, whatever its model. The frequency response solves the
//! same recursion in steady state, `(zI − M) ξ = [G_a; 0]`, `z = e^{jωT}`,
//! with `G_a = (zI − Φ)(jωI − A)⁻¹ B_a (−ω²)` (the exact integral of the
//! base's sinusoid over a period, as in `model::sampled`).
//!
//! What it leaves out: the dead zone (where the reading says only `|v| < d`
//! and the update is a projection, not linear), the bound on the voltage used
//! and the clamps. Inside the dead zone the loop acts on the prediction alone,
//! so it is the open-loop prediction that matters there, not these poles.

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use super::observer::{Observer, ObserverMatrices};
use crate::model::frf::{response_from_state, Response};
use crate::model::sampled::{eigenvalues, stability_limit_of, SampledError};
use crate::model::state_space::{zoh, ContinuousPlant, INPUT_BASE_ACCEL, INPUT_U};
use crate::model::ModalModel;

const TAU: f64 = 2.0 * std::f64::consts::PI;

/// The observer law's loop on `model`'s plant, sampled at one period.
#[derive(Debug, Clone)]
pub struct ObserverLoop {
    model: ModalModel,
    plant: ContinuousPlant,
    phi: DMatrix<f64>,
    gamma_u: DVector<f64>,
    obs: ObserverMatrices,
    period_s: f64,
}

impl ObserverLoop {
    /// The loop of `observer` (built for the same period) closed around the
    /// plant of `model`.
    pub fn new(model: &ModalModel, observer: &Observer, period_s: f64) -> Result<Self, SampledError> {
        if !(period_s.is_finite() && period_s > 0.0) {
            return Err(SampledError::InvalidPeriod(period_s));
        }
        let plant = ContinuousPlant::from_model(model);
        let d = zoh(&plant, period_s);
        let gamma_u = d.gamma.column(INPUT_U).into_owned();
        Ok(Self { model: model.clone(), plant, phi: d.phi, gamma_u, obs: observer.matrices(), period_s })
    }

    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// The closed-loop transition of `[x; x̂; c₁; c₂]` at `kp` (module doc).
    pub fn transition(&self, kp: f64) -> DMatrix<f64> {
        let n = self.plant.state_dim();
        let (ix, ic1, ic2) = (n, n + 3, n + 4);
        let o = &self.obs;
        let mut f = nalgebra::Matrix3::identity();
        for r in 0..3 {
            f[(r, 2)] -= o.gain[r];
        }
        let f_phi = f * o.phi;
        let f_gamma = f * o.gamma_u;
        let mut m = DMatrix::zeros(n + 5, n + 5);
        m.view_mut((0, 0), (n, n)).copy_from(&self.phi);
        for i in 0..n {
            m[(i, ic1)] = self.gamma_u[i];
        }
        for r in 0..3 {
            for c in 0..3 {
                m[(ix + r, ix + c)] = f_phi[(r, c)];
            }
            m[(ix + r, ic2)] = f_gamma[r];
            for j in 0..n {
                m[(ix + r, j)] = o.gain[r] * self.plant.c_sensor[j];
            }
        }
        // c₁⁺ = Kp (ℓ·x̂⁺ + ℓ_u c₁): the row of x̂⁺ above, weighted by ℓ.
        for j in 0..n + 5 {
            let through_estimate: f64 = (0..3).map(|r| o.lead[r] * m[(ix + r, j)]).sum();
            m[(ic1, j)] = kp * through_estimate;
        }
        m[(ic1, ic1)] += kp * o.lead_u;
        m[(ic2, ic1)] = 1.0;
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

    /// The smallest unstable `Kp` up to `kp_max` (the scan of P's loop).
    pub fn stability_limit(&self, kp_max: f64) -> Result<Option<f64>, SampledError> {
        stability_limit_of(kp_max, |kp| self.spectral_radius(kp))
    }

    /// Steady-state response at the sample instants, per metre of base
    /// displacement.
    pub fn response(&self, kp: f64, frequency_hz: f64) -> Response {
        let n = self.plant.state_dim();
        let w = TAU * frequency_hz;
        let z = Complex64::from_polar(1.0, w * self.period_s);
        let mut resolvent =
            DMatrix::<Complex64>::from_fn(n, n, |i, j| Complex64::from(-self.plant.a[(i, j)]));
        for i in 0..n {
            resolvent[(i, i)] += Complex64::new(0.0, w);
        }
        let forced = DVector::<Complex64>::from_fn(n, |i, _| {
            Complex64::from(-w * w * self.plant.b[(i, INPUT_BASE_ACCEL)])
        });
        let Some(x_open) = resolvent.lu().solve(&forced) else {
            return Response::singular(self.model.modes.len(), kp, frequency_hz);
        };
        // G_a = (zI − Φ) x_open.
        let g_a = x_open.map(|v| v * z) - self.phi.map(Complex64::from) * &x_open;
        let m = self.transition(kp);
        let dim = m.nrows();
        let mut lhs = DMatrix::<Complex64>::from_fn(dim, dim, |i, j| Complex64::from(-m[(i, j)]));
        for i in 0..dim {
            lhs[(i, i)] += z;
        }
        let rhs =
            DVector::<Complex64>::from_fn(dim, |i, _| if i < n { g_a[i] } else { Complex64::new(0.0, 0.0) });
        match lhs.lu().solve(&rhs) {
            Some(xi) => {
                let x = xi.rows(0, n).into_owned();
                response_from_state(&self.model, &self.plant, kp, frequency_hz, &x)
            }
            None => Response::singular(self.model.modes.len(), kp, frequency_hz),
        }
    }

    /// Responses for every gain (outer) at every frequency (inner).
    pub fn sweep(&self, kps: &[f64], frequencies_hz: &[f64]) -> Vec<Vec<Response>> {
        kps.iter().map(|&kp| frequencies_hz.iter().map(|&f| self.response(kp, f)).collect()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::chain::SignalChain;
    use crate::bench::SensorReading;
    use crate::model::sampled::SampledLoop;
    use crate::profile::{self, ObserverModel};

    const RATE_HZ: f64 = 1500.0;
    const BASE_M: f64 = 1e-4;

    /// bench_shaker's model: one mode at 3.59 Hz, the sensor corner at 2.76 Hz.
    fn model() -> ModalModel {
        let p = profile::load_profile("bench_shaker").unwrap();
        crate::model::build::build_model(&p).unwrap()
    }

    fn ideal() -> SignalChain {
        SignalChain::new(&profile::Chain::Ideal(profile::IdealChain { noise: None })).unwrap()
    }

    fn observer(m: &ModalModel, scales: &ObserverModel) -> Observer {
        Observer::new(m, scales, &ideal(), 0.0, RATE_HZ).unwrap()
    }

    /// The loop simulated tick by tick with the law's own code
    /// (`Observer::command` on an ideal chain, the plant stepped with its
    /// exact ZOH transition and the base's acceleration integrated exactly
    /// over each period as the module doc says), driven at `f` Hz by a base
    /// displacement of 0.1 mm (the observer takes the base's acceleration as
    /// process noise of 0.1 m/s² rms: a metre would make it distrust its
    /// model and fall back to P): the steady sensor amplitude and phase per
    /// metre, from a least-squares sine fit over the last whole periods. The
    /// law must still be the observer's, with full authority.
    fn simulated_sensor_phasor(m: &ModalModel, o: &mut Observer, kp: f64, f: f64) -> Complex64 {
        let plant = ContinuousPlant::from_model(m);
        let t = 1.0 / RATE_HZ;
        let d = zoh(&plant, t);
        let n = plant.state_dim();
        // The forcing per tick for a base displacement e^{jωt}: G_a z^k, from the
        // continuous resolvent (the same identity, but stepped in time here).
        let w = TAU * f;
        let z = Complex64::from_polar(1.0, w * t);
        let mut res = DMatrix::<Complex64>::from_fn(n, n, |i, j| Complex64::from(-plant.a[(i, j)]));
        for i in 0..n {
            res[(i, i)] += Complex64::new(0.0, w);
        }
        let forced =
            DVector::<Complex64>::from_fn(n, |i, _| Complex64::from(-w * w * plant.b[(i, INPUT_BASE_ACCEL)]));
        let x_open = res.lu().solve(&forced).unwrap();
        let g_a = (x_open.map(|v| v * z) - d.phi.map(Complex64::from) * &x_open).map(|g| g * BASE_M);
        let gamma_u = d.gamma.column(INPUT_U).into_owned();
        let mut x = DVector::<f64>::zeros(n);
        let mut held = 0.0; // the command applied over the current period
        let ticks = (60.0 * RATE_HZ) as usize;
        let tail = ((10.0 * f).round() / f * RATE_HZ) as usize;
        let (mut sc, mut ss, mut cc, mut ssn, mut cs) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let mut phase = Complex64::new(1.0, 0.0);
        for k in 0..ticks {
            let v: f64 = x.dot(&plant.c_sensor);
            if k >= ticks - tail {
                let (c, s) = (phase.re, phase.im);
                sc += v * c;
                ss += v * s;
                cc += c * c;
                ssn += s * s;
                cs += c * s;
            }
            let cmd = o.command(&SensorReading { volts: [v, -v] }, kp, 1e9, true);
            let next = &d.phi * &x + &gamma_u * held + g_a.map(|g| (g * phase).re);
            held = cmd.volts[0] - cmd.volts[1];
            x = next;
            phase *= z;
        }
        match o.status() {
            crate::control::LawStatus::Observer { authority, .. } => assert_eq!(authority, 1.0),
            other => panic!("Kp {kp}, {f} Hz: {other:?}"),
        }
        // v ≈ a cos + b sin = Re(V e^{jωt}) with V = a − j b.
        let det = cc * ssn - cs * cs;
        let a = (sc * ssn - ss * cs) / det;
        let b = (ss * cc - sc * cs) / det;
        Complex64::new(a, -b) / BASE_M
    }

    /// At Kp = 0 the observer never acts, so its loop's response is P's at
    /// Kp = 0 (the open loop) to round-off, and its poles are the plant's,
    /// the observer's error poles and the two command slots at 0.
    #[test]
    fn at_zero_gain_it_is_the_open_loop() {
        let m = model();
        let l = ObserverLoop::new(&m, &observer(&m, &ObserverModel::default()), 1.0 / RATE_HZ).unwrap();
        let p = SampledLoop::new(&m, 1.0 / RATE_HZ).unwrap();
        for f in [1.0, 3.0, 3.59, 4.2, 10.0] {
            let (a, b) = (l.response(0.0, f), p.response(0.0, f));
            assert!((a.tip_over_base - b.tip_over_base).norm() < 1e-9 * b.tip_over_base.norm(), "{f} Hz");
        }
        let poles = l.closed_loop_poles(0.0).unwrap();
        assert_eq!(poles.len(), 3 + 5);
        assert_eq!(poles.iter().filter(|z| z.norm() < 1e-12).count(), 2, "{poles:?}");
        let plant = p.closed_loop_poles(0.0).unwrap();
        for z in plant.iter().filter(|z| z.norm() > 1e-12) {
            assert!(poles.iter().any(|q| (q - z).norm() < 1e-9), "plant pole {z} missing from {poles:?}");
        }
    }

    /// The steady response of the linear view against the law's own code run
    /// tick by tick (an independent path: `Observer::command`, not the
    /// matrices), at gains where the loop is stable, below, at and above the
    /// resonance: the sensor phasor agrees within 1e-4 relative.
    #[test]
    fn the_response_is_what_the_law_does_tick_by_tick() {
        let m = model();
        for (kp, f) in [(120.0, 3.59), (520.0, 2.5), (240.0, 5.0)] {
            let mut o = observer(&m, &ObserverModel::default());
            let l = ObserverLoop::new(&m, &o, 1.0 / RATE_HZ).unwrap();
            assert!(l.spectral_radius(kp).unwrap() < 1.0, "Kp {kp} unstable");
            let want = l.response(kp, f).sensor_volts_per_m;
            let got = simulated_sensor_phasor(&m, &mut o, kp, f);
            assert!(
                (got - want).norm() < 1e-4 * want.norm(),
                "Kp {kp}, {f} Hz: simulated {got}, linear view {want}"
            );
        }
    }

    /// The observer damps the first mode as P on the true voltage would, a
    /// little more (its command leads by the one-sample delay): at Kp 120 the
    /// first mode's closed-loop pole is better damped with the observer than
    /// with P, and both are well damped against the open loop's 0.0057. With
    /// the model exact the loop separates (the separation principle): its
    /// poles are those of the control on the state and the observer's error
    /// poles, the eigenvalues of `(I − K e₃ᵀ) Φₒ`, which are left out here.
    #[test]
    fn the_first_mode_is_damped_at_least_as_p_damps_it() {
        use crate::model::sampled::equivalent_continuous_pole;
        let m = model();
        let t = 1.0 / RATE_HZ;
        let o = observer(&m, &ObserverModel::default());
        let l = ObserverLoop::new(&m, &o, t).unwrap();
        let p = SampledLoop::new(&m, t).unwrap();
        let mx = o.matrices();
        let mut f = nalgebra::Matrix3::<f64>::identity();
        for r in 0..3 {
            f[(r, 2)] -= mx.gain[r];
        }
        let fp: nalgebra::Matrix3<f64> = f * mx.phi;
        let error_poles = eigenvalues(DMatrix::from_fn(3, 3, |r, c| fp[(r, c)]), 0.0).unwrap();
        let zeta_near_mode = |poles: Vec<Complex64>| -> f64 {
            poles
                .into_iter()
                .filter(|z| error_poles.iter().all(|e| (e - z).norm() > 1e-6))
                .filter_map(|z| equivalent_continuous_pole(z, t))
                .filter(|e| e.s.im > 0.0 && (2.0..10.0).contains(&e.natural_frequency_hz))
                .map(|e| e.damping_ratio)
                .fold(f64::INFINITY, f64::min)
        };
        let zo = zeta_near_mode(l.closed_loop_poles(120.0).unwrap());
        let zp = zeta_near_mode(p.closed_loop_poles(120.0).unwrap());
        assert!(zp > 0.05 && zp.is_finite(), "P's damping {zp}");
        assert!(zo >= zp && zo.is_finite(), "observer's damping {zo} below P's {zp}");
    }
}
