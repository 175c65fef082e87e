//! The observer law (`[controller] law = "observer"`, docs/control-laws.md):
//! proportional control on a steady-state Kalman estimate of the sensor
//! voltage instead of on the reading, so that the loop keeps acting inside the
//! rectifier's dead zone, where every reading is 0.
//!
//! The observer's model is the first mode with the sensor circuit,
//! `x = [P₁, Ṗ₁, v]` (docs/model.md §3), from the profile's modal model with
//! the factors of `[controller.observer]` applied, discretised with the exact
//! zero-order hold at the control period. Each tick, at the sample `t_k`:
//!
//! 1. **predict** `x̂⁻ = Φ x̂ + Γ u`, with `u` the differential command that
//!    the bench applies over `[t_{k−1}, t_k)`: the one computed two ticks ago
//!    (the one-sample delay), after the controller's clamps;
//! 2. **update**: a reading outside the dead zone is a measurement of `v`
//!    (plus half an ADC step: the converter truncates), `x̂ = x̂⁻ + K (z − v̂⁻)`
//!    with the steady-state gain `K`; a reading of 0 on both channels says
//!    `|v| < d` (`d`, the smallest non-zero reading: the diode drop and one
//!    step), and an estimate outside that interval is moved onto its edge
//!    along the prior covariance (`x̂ = x̂⁻ + P⁻Cᵀ (CP⁻Cᵀ)⁻¹ (clamp(v̂⁻) − v̂⁻)`);
//! 3. **command** `clamp(±Kp·v̂ₗ, 0, limit)` on the two channels, exactly the
//!    cross-coupled outputs of P, where `v̂ₗ` is the voltage predicted for
//!    the middle of the period the command will be held over, `t_{k+3/2}`
//!    (the one-sample delay and the hold's half sample): from `x̂` with the
//!    command in flight, `v̂ₗ = ℓ·x̂ + ℓ_u u_{k−1}`. P acts on a reading 1.5
//!    samples old by the time its command is half-way through; the lead
//!    takes that lag away (1.3° at bench_shaker's 3.59 Hz and 1500 Hz, which
//!    is worth 3 % in settling time at Kp 120, where the actuators saturate
//!    and the phase of the relay decides the damping).
//!
//! Robustness. The normalised innovation squared, `(z − v̂⁻)²/S` (and the
//! distance of `v̂⁻` from the dead zone's interval, in the same units),
//! averaged over one period of the first mode, measures how well the
//! readings agree with the model while armed. Its average sets the
//! observer's authority: at or below [`NIS_CONFIDENT`] the estimate drives
//! the outputs; between that and [`NIS_TRIP`] the voltage used is blended
//! linearly towards the reading; above [`NIS_TRIP`] the law falls back to P on
//! the reading for the rest of the armed run (latched, reported in every
//! frame's [`LawStatus`]). Whatever the state, the estimate used is never
//! larger in magnitude than `max(|z|, d)` plus one ADC step (the observer
//! never commands more than P would at the edge of what the reading allows),
//! and the lead added to it never more than [`LEAD_BOUND_FACTOR`] times what
//! a sine of the recent readings' amplitude moves by over 1.5 samples (2 %
//! of that amplitude at bench_shaker's rate). The outputs go through the same
//! clamp as P's, so they are inside `[0, limit]` whatever the estimate
//! (NaN → 0). Where it is linear (outside the dead zone, full authority,
//! neither bound reached) the law's loop has poles and a frequency response:
//! [`super::observer_loop`].

use nalgebra::{Matrix3, Vector3};

use crate::bench::chain::{Conversion, SignalChain};
use crate::bench::{ActuatorCommand, SensorReading};
use crate::model::state_space::{self, ContinuousPlant, INPUT_BASE_ACCEL, INPUT_U};
use crate::model::ModalModel;
use crate::profile::ObserverModel;

/// At or below this average normalised innovation the observer has full authority.
/// (On bench_shaker's settling plan the average stays below 0.7 with the
/// model exact and below 2.7 with every mismatch of docs/control-laws.md's
/// tables; it reaches tens to hundreds where the model is so far off that
/// the observer no longer settles the link.)
pub const NIS_CONFIDENT: f64 = 5.0;
/// Above this average the law falls back to P (latched until the next arming).
pub const NIS_TRIP: f64 = 20.0;
/// The command's lead (the estimate's change over the 1.5 periods to the
/// middle of the next hold) is bounded by this many times what a sine of the
/// recent readings' amplitude can change by in that time: never reached by a
/// sine (the peak of the readings decays by at most e^{-1/2} between two of
/// its peaks), so the law stays linear, while an estimate that runs away
/// cannot lead the command far from the reading.
pub const LEAD_BOUND_FACTOR: f64 = 4.0;
/// Periods of the first mode the estimate is given to converge from rest
/// (at the start, or after it lost itself) before it drives the outputs or
/// its innovations count: armed earlier, the law is P on the reading.
pub const WARM_UP_PERIODS: f64 = 2.0;
/// Base acceleration, m/s² rms per sample, that the observer's process noise
/// stands for: the unmodelled base motion and the model's own errors.
const PROCESS_ACCEL_M_S2: f64 = 0.1;
/// Smallest measurement noise, V rms (an ideal chain has none).
const MIN_MEASUREMENT_NOISE_V: f64 = 1e-4;

/// What the law is doing, reported with every frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
#[serde(tag = "law", rename_all = "snake_case")]
pub enum LawStatus {
    /// P on the reading, as configured.
    #[default]
    P,
    /// The observer, with its authority (0..=1) and the average normalised innovation.
    Observer { authority: f64, nis: f64 },
    /// The observer's readings disagreed with its model: P on the reading
    /// since `since_s` of armed time (latched until the next arming).
    FellBack { since_s: f64, nis: f64 },
}

impl LawStatus {
    pub fn fell_back(&self) -> bool {
        matches!(self, LawStatus::FellBack { .. })
    }
}

/// The observer's linear parts (`x = [P₁, Ṗ₁, v]`): transition, actuator
/// input, steady-state gain on the voltage, and the command's lead.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ObserverMatrices {
    pub phi: Matrix3<f64>,
    pub gamma_u: Vector3<f64>,
    pub gain: Vector3<f64>,
    pub lead: Vector3<f64>,
    pub lead_u: f64,
}

/// How the readings relate to the sensor voltage.
#[derive(Debug, Clone, Copy, PartialEq)]
enum SensorView {
    /// A half-wave rectified, truncating converter per face (the Raspberry
    /// Pi chain): a reading `r > 0` means `v ∈ [r, r + step)` on its face, 0
    /// on both faces means `|v| < dead_zone_v`.
    Rectified { dead_zone_v: f64, step_v: f64 },
    /// A bipolar converter (or none): channel 0 reads `v`, channel 1 `−v`.
    Linear { step_v: f64 },
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("the observer law: {0}")]
pub struct ObserverError(pub String);

#[derive(Debug, Clone, PartialEq)]
pub struct Observer {
    phi: Matrix3<f64>,
    gamma_u: Vector3<f64>,
    /// Steady-state Kalman gain of the measurement update.
    gain: Vector3<f64>,
    /// `P⁻Cᵀ/(CP⁻Cᵀ)`: the direction of the dead zone's projection.
    projection: Vector3<f64>,
    /// Innovation variance `CP⁻Cᵀ + R`, V².
    innovation_var: f64,
    /// The sensor voltage half-way through the interval the command is
    /// held over, `[t_{k+1}, t_{k+2})`, predicted from the estimate at `t_k`
    /// and the command in flight: `v̂(t_{k+3/2}) = lead·x̂ + lead_u·u_{k−1}`.
    lead: Vector3<f64>,
    lead_u: f64,
    /// How far a sine of amplitude 1 can move over the lead: `1.5·ω₁·T`.
    lead_rate: f64,
    /// The largest recent reading, |V|, forgotten over about one period
    /// of the first mode (the amplitude the readings support).
    reading_peak_v: f64,
    view: SensorView,
    /// The estimate at the latest sample.
    x: Vector3<f64>,
    /// Differential commands computed one and two ticks ago, V.
    u_prev: f64,
    u_prev2: f64,
    /// Smoothing factor of the innovation average (one first-mode period).
    alpha: f64,
    nis_avg: f64,
    period_s: f64,
    armed_ticks: u64,
    /// Ticks since the estimate started from rest, and how many it needs
    /// before its innovations count ([`WARM_UP_PERIODS`]).
    tracking_ticks: u64,
    warm_up_ticks: u64,
    fell_back_at: Option<f64>,
}

impl Observer {
    /// The observer of `model`'s first mode with `scales` applied, read
    /// through `chain`, at `sample_rate_hz`.
    pub fn new(
        model: &ModalModel,
        scales: &ObserverModel,
        chain: &SignalChain,
        noise_rms_v: f64,
        sample_rate_hz: f64,
    ) -> Result<Self, ObserverError> {
        let Some(first) = model.modes.first() else {
            return Err(ObserverError("the modal model has no mode to observe".into()));
        };
        if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
            return Err(ObserverError(format!("sample rate {sample_rate_hz} Hz must be > 0")));
        }
        let mut mode = *first;
        mode.frequency_hz *= scales.f1_scale;
        mode.damping_ratio *= scales.zeta1_scale;
        mode.sensor_sensitivity *= scales.sensor_gain_scale;
        let own = ModalModel {
            modes: vec![mode],
            sensor_corner_rad_s: model.sensor_corner_rad_s * scales.corner_scale,
            length_m: model.length_m,
            calibration: model.calibration,
        };
        let period_s = 1.0 / sample_rate_hz;
        let d = state_space::zoh(&ContinuousPlant::from_model(&own), period_s);
        let phi = Matrix3::from_fn(|r, c| d.phi[(r, c)]);
        let gamma_u = Vector3::from_fn(|r, _| d.gamma[(r, INPUT_U)]);
        let gamma_a = Vector3::from_fn(|r, _| d.gamma[(r, INPUT_BASE_ACCEL)]);
        // Half a period further on, for the command's lead (see `lead`).
        let h = state_space::zoh(&ContinuousPlant::from_model(&own), 0.5 * period_s);
        let phi_h = Matrix3::from_fn(|r, c| h.phi[(r, c)]);
        let gamma_h = Vector3::from_fn(|r, _| h.gamma[(r, INPUT_U)]);
        let lead = (phi_h * phi).row(2).transpose();
        let lead_u = (phi_h * gamma_u + gamma_h)[2];
        let view = match chain.conversion() {
            Conversion::Rpi(c) => {
                SensorView::Rectified { dead_zone_v: c.smallest_reading_v(), step_v: c.volts_per_code() }
            }
            Conversion::Dspace(c) => SensorView::Linear { step_v: c.lsb_v() },
            Conversion::Ideal { .. } => SensorView::Linear { step_v: 0.0 },
        };
        let step = match view {
            SensorView::Rectified { step_v, .. } | SensorView::Linear { step_v } => step_v,
        };
        let r = (step * step / 12.0 + noise_rms_v * noise_rms_v).max(MIN_MEASUREMENT_NOISE_V.powi(2));
        let q = gamma_a * gamma_a.transpose() * PROCESS_ACCEL_M_S2.powi(2);
        let p_prior = steady_prior(&phi, &q, r)
            .ok_or_else(|| ObserverError("its Kalman filter does not converge on this model".into()))?;
        let pc = p_prior.column(2).into_owned();
        let cpc = p_prior[(2, 2)];
        let s = cpc + r;
        let observer = Self {
            phi,
            gamma_u,
            gain: pc / s,
            projection: pc / cpc,
            innovation_var: s,
            lead,
            lead_u,
            lead_rate: 1.5 * std::f64::consts::TAU * mode.frequency_hz * period_s,
            reading_peak_v: 0.0,
            view,
            x: Vector3::zeros(),
            u_prev: 0.0,
            u_prev2: 0.0,
            alpha: (period_s * mode.frequency_hz).min(1.0),
            nis_avg: 0.0,
            period_s,
            armed_ticks: 0,
            tracking_ticks: 0,
            warm_up_ticks: (WARM_UP_PERIODS / (period_s * mode.frequency_hz)).ceil() as u64,
            fell_back_at: None,
        };
        let finite = observer.phi.iter().all(|v| v.is_finite())
            && observer.gain.iter().chain(observer.projection.iter()).all(|v| v.is_finite())
            && observer.lead.iter().all(|v| v.is_finite())
            && observer.lead_u.is_finite()
            && observer.innovation_var.is_finite()
            && observer.innovation_var > 0.0;
        if !finite {
            return Err(ObserverError("its discretised model is not finite".into()));
        }
        Ok(observer)
    }

    /// The steady-state Kalman gain on the sensor voltage (how much of an
    /// innovation the estimate of `v` takes), 0..1.
    pub fn voltage_gain(&self) -> f64 {
        self.gain[2]
    }

    /// The filter's linear parts, for the loop's poles and frequency
    /// response where the law is linear ([`super::observer_loop`]).
    pub(crate) fn matrices(&self) -> ObserverMatrices {
        ObserverMatrices {
            phi: self.phi,
            gamma_u: self.gamma_u,
            gain: self.gain,
            lead: self.lead,
            lead_u: self.lead_u,
        }
    }

    /// The estimate of the sensor voltage at the latest sample, V.
    pub fn estimate_v(&self) -> f64 {
        self.x[2]
    }

    /// The current status (authority, innovation average, fall-back).
    pub fn status(&self) -> LawStatus {
        match self.fell_back_at {
            Some(since_s) => LawStatus::FellBack { since_s, nis: self.nis_avg },
            None => LawStatus::Observer { authority: self.authority(), nis: self.nis_avg },
        }
    }

    /// Armed again: a fresh innovation average, a fresh chance for the model.
    pub fn on_arm(&mut self) {
        self.nis_avg = 0.0;
        self.armed_ticks = 0;
        self.fell_back_at = None;
    }

    /// Disarmed: the bench has zeroed its actuators, so no command of the
    /// controller's is in flight any more.
    pub fn on_disarm(&mut self) {
        self.u_prev = 0.0;
        self.u_prev2 = 0.0;
    }

    fn authority(&self) -> f64 {
        if self.warming_up() {
            return 0.0;
        }
        ((NIS_TRIP - self.nis_avg) / (NIS_TRIP - NIS_CONFIDENT)).clamp(0.0, 1.0)
    }

    /// The estimate has not yet had [`WARM_UP_PERIODS`] of the first mode
    /// to converge from rest: the law is P on the reading meanwhile, and its
    /// innovations are not held against the model (they are the estimate's
    /// start, not the model's error).
    pub fn warming_up(&self) -> bool {
        self.tracking_ticks < self.warm_up_ticks
    }

    /// One tick: predict, update with `reading`, and the command at `kp`
    /// within `limit_v` (0 V while disarmed; the estimate goes on).
    #[inline]
    pub fn command(
        &mut self,
        reading: &SensorReading,
        kp: f64,
        limit_v: f64,
        armed: bool,
    ) -> ActuatorCommand {
        let (z, step, dead_zone) = self.measurement(reading);
        let seen = z.map_or(0.0, f64::abs);
        self.reading_peak_v = seen.max(self.reading_peak_v * (1.0 - self.alpha));
        let prior = self.phi * self.x + self.gamma_u * self.u_prev2;
        let v_prior = prior[2];
        let innovation = match z {
            Some(z) => {
                let e = z - v_prior;
                self.x = prior + self.gain * e;
                e
            }
            None => {
                let edge = clamp_nan(v_prior, dead_zone);
                self.x = prior + self.projection * (edge - v_prior);
                edge - v_prior
            }
        };
        self.tracking_ticks = self.tracking_ticks.saturating_add(1);
        if !self.x.iter().all(|v| v.is_finite()) {
            // Nothing finite to go on: start again from rest, and distrust it.
            self.x = Vector3::zeros();
            self.nis_avg = f64::INFINITY;
            self.tracking_ticks = 0;
        }
        if !armed {
            self.u_prev2 = self.u_prev;
            self.u_prev = 0.0;
            return ActuatorCommand::SAFE;
        }
        self.armed_ticks += 1;
        let nis = innovation * innovation / self.innovation_var;
        if !self.warming_up() || !nis.is_finite() {
            self.nis_avg += self.alpha * (if nis.is_finite() { nis } else { f64::INFINITY } - self.nis_avg);
        }
        if self.fell_back_at.is_none() && (self.nis_avg > NIS_TRIP || self.nis_avg.is_nan()) {
            self.fell_back_at = Some(self.armed_ticks as f64 * self.period_s);
        }
        let command = if self.fell_back_at.is_some() {
            ActuatorCommand { volts: reading.volts.map(|v| super::controller::clamp_output(kp * v, limit_v)) }
        } else {
            let measured = z.unwrap_or(0.0);
            let bound = measured.abs().max(dead_zone) + step;
            let a = self.authority();
            // The estimate now, within what the reading allows, and the
            // lead to the middle of the period the command will be held
            // over, within what a sine of the recent readings' amplitude
            // can change by in that time.
            let now = clamp_nan(self.x[2], bound);
            let lead_bound = LEAD_BOUND_FACTOR * self.lead_rate * (self.reading_peak_v.max(dead_zone) + step);
            let lead = clamp_nan(self.lead.dot(&self.x) + self.lead_u * self.u_prev - self.x[2], lead_bound);
            let v = clamp_nan(a * (now + lead) + (1.0 - a) * measured, bound + lead_bound);
            let out = kp * v;
            ActuatorCommand {
                volts: [
                    super::controller::clamp_output(out, limit_v),
                    super::controller::clamp_output(-out, limit_v),
                ],
            }
        };
        self.u_prev2 = self.u_prev;
        self.u_prev = command.volts[0] - command.volts[1];
        command
    }

    /// The measured sensor voltage (`None`: inside the dead zone), one ADC
    /// step, and the dead zone's half-width, V.
    #[inline]
    fn measurement(&self, reading: &SensorReading) -> (Option<f64>, f64, f64) {
        let [a, b] = reading.volts.map(|v| if v.is_finite() { v } else { 0.0 });
        match self.view {
            SensorView::Rectified { dead_zone_v, step_v } => {
                let z = if a <= 0.0 && b <= 0.0 {
                    None
                } else if a >= b {
                    Some(a + 0.5 * step_v)
                } else {
                    Some(-(b + 0.5 * step_v))
                };
                (z, step_v, dead_zone_v)
            }
            SensorView::Linear { step_v } => (Some(0.5 * (a - b)), step_v, 0.0),
        }
    }
}

/// `v` into `[−bound, bound]`; NaN → 0.
#[inline]
fn clamp_nan(v: f64, bound: f64) -> f64 {
    if v.is_nan() {
        0.0
    } else {
        v.clamp(-bound, bound)
    }
}

/// The steady prior covariance of the Kalman filter of `x⁺ = Φx + w`
/// (`cov w = q`), measured `v = x₂` with variance `r`: the Riccati recursion
/// run to its fixed point (`None` if it does not settle).
fn steady_prior(phi: &Matrix3<f64>, q: &Matrix3<f64>, r: f64) -> Option<Matrix3<f64>> {
    let mut p = *q;
    for _ in 0..2_000_000 {
        let s = p[(2, 2)] + r;
        let pc = p.column(2).into_owned();
        let post = p - pc * pc.transpose() / s;
        let next = phi * post * phi.transpose() + q;
        let next = 0.5 * (next + next.transpose());
        let change = (next - p).abs().max();
        p = next;
        if !p.iter().all(|v| v.is_finite()) {
            return None;
        }
        if change <= 1e-13 * p.abs().max() {
            return Some(p);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{CalibrationReport, Mode};
    use crate::profile;

    fn model() -> ModalModel {
        ModalModel {
            modes: vec![Mode {
                frequency_hz: 3.59,
                damping_ratio: 0.0057,
                tip_shape: 8.0,
                participation: 0.12,
                actuator_coupling: 1e-3,
                sensor_coupling: 1e-6,
                sensor_sensitivity: 150.0,
            }],
            sensor_corner_rad_s: 17.4,
            length_m: 0.272,
            calibration: CalibrationReport { uncalibrated_first_mode_hz: 3.1, stiffness_scale: 1.0 },
        }
    }

    fn rpi() -> SignalChain {
        SignalChain::new(&profile::Chain::Rpi(profile::RpiChain::paper())).unwrap()
    }

    /// The Riccati recursion's fixed point is one: a further step changes
    /// it by nothing measurable. The filter built on it measures `v` with
    /// the variance of the converter's step (`S·(1 − K₂) = R = step²/12`),
    /// takes a fraction of each innovation, and its projection moves `v` by
    /// exactly the distance asked.
    #[test]
    fn the_gain_is_the_riccati_fixed_point() {
        let phi = Matrix3::new(0.99, 0.01, 0.0, -0.2, 0.99, 0.0, 0.0, -0.5, 0.98);
        let q = Matrix3::from_diagonal(&Vector3::new(0.0, 1e-6, 0.0));
        let p = steady_prior(&phi, &q, 1e-4).unwrap();
        let pc = p.column(2).into_owned();
        let again = phi * (p - pc * pc.transpose() / (p[(2, 2)] + 1e-4)) * phi.transpose() + q;
        assert!((again - p).abs().max() <= 1e-12 * p.abs().max(), "{p} vs {again}");
        let o = Observer::new(&model(), &ObserverModel::default(), &rpi(), 0.0, 1500.0).unwrap();
        let r = o.innovation_var * (1.0 - o.gain[2]);
        // S = CP⁻Cᵀ + R and K₂ = CP⁻Cᵀ/S: R = S·(1 − K₂), the same R the filter was built with.
        let step = match rpi().conversion() {
            Conversion::Rpi(c) => c.volts_per_code(),
            _ => unreachable!(),
        };
        assert!((r - step * step / 12.0).abs() < 1e-9 * r, "{r}");
        assert!(o.voltage_gain() > 0.0 && o.voltage_gain() < 1.0, "{}", o.voltage_gain());
        // The projection puts v exactly on the edge.
        assert!((o.projection[2] - 1.0).abs() < 1e-12);
    }

    /// With the model exact and no dead zone (an ideal chain), on a free
    /// oscillation computed here with the model's own transition: the
    /// estimation error, started at the whole state (the observer starts at
    /// rest), has fallen to a hundredth of the sensor amplitude after 10 s
    /// and shrinks from one second to the next.
    #[test]
    fn it_tracks_a_free_oscillation_on_a_linear_chain() {
        let m = model();
        let ideal = SignalChain::new(&profile::Chain::Ideal(profile::IdealChain { noise: None })).unwrap();
        let mut o = Observer::new(&m, &ObserverModel::default(), &ideal, 0.0, 1500.0).unwrap();
        let d = state_space::zoh(&ContinuousPlant::from_model(&m), 1.0 / 1500.0);
        let phi = Matrix3::from_fn(|r, c| d.phi[(r, c)]);
        let mut x = Vector3::new(0.01, 0.0, 0.0);
        let mut worst_per_second = Vec::new();
        let (mut worst, mut peak) = (0.0f64, 0.0f64);
        for k in 1..=15_000 {
            x = phi * x;
            o.command(&SensorReading { volts: [x[2], -x[2]] }, 0.0, 350.0, false);
            worst = worst.max((o.estimate_v() - x[2]).abs());
            peak = peak.max(x[2].abs());
            if k % 1500 == 0 {
                worst_per_second.push(worst);
                worst = 0.0;
            }
        }
        let last = *worst_per_second.last().unwrap();
        assert!(last < 0.01 * peak, "error {last} V against a peak of {peak} V");
        assert!(worst_per_second.windows(2).all(|w| w[1] <= w[0]), "{worst_per_second:?}");
    }

    /// Armed from rest on a large oscillation (the estimate starts at rest,
    /// so every innovation is large): for the warm-up's two periods of the
    /// first mode the law is P on the reading to the bit, with no authority
    /// and no innovation counted, so nothing falls back; after it the
    /// innovations count.
    #[test]
    fn the_warm_up_is_p_on_the_reading_and_counts_no_innovation() {
        let m = model();
        let ideal = SignalChain::new(&profile::Chain::Ideal(profile::IdealChain { noise: None })).unwrap();
        let mut o = Observer::new(&m, &ObserverModel::default(), &ideal, 0.0, 1500.0).unwrap();
        // 2 periods of 3.59 Hz at 1500 Hz: 835.65 ticks, rounded up; the
        // 836th update is the first out of it, so 835 commands (0.557 s) are P.
        assert_eq!(o.warm_up_ticks, 836);
        let d = state_space::zoh(&ContinuousPlant::from_model(&m), 1.0 / 1500.0);
        let phi = Matrix3::from_fn(|r, c| d.phi[(r, c)]);
        let mut x = Vector3::new(0.01, 0.0, 0.0);
        let clamp = super::super::controller::clamp_output;
        for k in 1..836 {
            x = phi * x;
            let c = o.command(&SensorReading { volts: [x[2], -x[2]] }, 120.0, 350.0, true);
            assert!(o.warming_up(), "tick {k}");
            assert_eq!(c.volts, [clamp(120.0 * x[2], 350.0), clamp(-120.0 * x[2], 350.0)], "tick {k}");
            assert_eq!(o.nis_avg, 0.0, "tick {k}: an innovation was counted");
            assert_eq!(o.authority(), 0.0);
            assert!(o.fell_back_at.is_none());
        }
        x = phi * x;
        o.command(&SensorReading { volts: [x[2], -x[2]] }, 120.0, 350.0, true);
        assert!(!o.warming_up());
        assert!(o.nis_avg > 0.0, "after the warm-up the innovations count");
    }

    /// Inside the dead zone the estimate is held inside `±d`.
    #[test]
    fn the_dead_zone_bounds_the_estimate() {
        let mut o = Observer::new(&model(), &ObserverModel::default(), &rpi(), 0.0, 1500.0).unwrap();
        o.x = Vector3::new(0.0, 0.0, 5.0);
        o.command(&SensorReading { volts: [0.0, 0.0] }, 0.0, 350.0, false);
        let d = rpi_dead_zone();
        assert!(o.estimate_v().abs() <= d + 1e-12, "{}", o.estimate_v());
    }

    fn rpi_dead_zone() -> f64 {
        match rpi().conversion() {
            Conversion::Rpi(c) => c.smallest_reading_v(),
            _ => unreachable!(),
        }
    }
}
