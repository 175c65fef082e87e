//! The analytical model of the link: Euler–Bernoulli finite elements for the
//! stepped cantilever with its patches and tip mass ([`fe`]), the modal
//! summary built from a profile ([`build`]), the continuous closed-loop
//! frequency responses of Eqs 18, 19 and 24 ([`frf`]) and the loop sampled at
//! the control rate with its one-sample delay ([`sampled`]).
//!
//! Units are SI throughout. Modes are mass-normalised
//! (`∫ρAφ² dy + Mt φ(L)² + Jt φ'(L)² = 1`), so `φ` is in 1/√kg and the modal coordinate
//! `P` in m·√kg. Per mode (docs/model.md §3):
//!
//! ```text
//! P̈ₙ = −ωₙ² Pₙ − 2 ζₙ ωₙ Ṗₙ − Γₙ a_b + χₙ u
//! v̇  = −ω_c v − Σₙ sₙ Ṗₙ              sₙ = κₙ / C
//! w_rel(L) = Σₙ φₙ(L) Pₙ
//! ```
//!
//! where `u` is the differential actuator voltage (volts on the actuator driven
//! by sensor channel 0 minus volts on the one driven by channel 1) and `v` the
//! voltage of sensor channel 0 (channel 1 reads `−v`). With this convention
//! `u = Kp v` is the paper's Eq 17 and `χₙ sₙ > 0` is the stabilising wiring.

pub mod build;
pub mod fe;
pub mod frf;
pub mod report;
pub mod sampled;
pub mod state_space;

use serde::Serialize;

/// One bending mode of the link, mass-normalised.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Mode {
    /// Natural frequency, Hz (after calibration).
    pub frequency_hz: f64,
    /// Viscous modal damping ratio ζ (dimensionless).
    pub damping_ratio: f64,
    /// φ(L): the mode shape at the tip, 1/√kg.
    pub tip_shape: f64,
    /// Γ = ∫ρAφ dy + Mt φ(L), √kg. Modal force per unit base acceleration is −Γ a_b.
    pub participation: f64,
    /// χ: modal force per volt of differential actuator voltage (one face's
    /// ϑ times φ'(y4) − φ'(y3)), N/(V·√kg).
    pub actuator_coupling: f64,
    /// κ: charge on one sensor face per unit modal coordinate (e31·W·z̄ times
    /// φ'(y2) − φ'(y1)), C/(m·√kg).
    pub sensor_coupling: f64,
    /// s = κ/C: sensor volts per unit modal coordinate above the corner, V/(m·√kg).
    pub sensor_sensitivity: f64,
}

impl Mode {
    /// Natural angular frequency ωₙ, rad/s.
    pub fn omega(&self) -> f64 {
        2.0 * std::f64::consts::PI * self.frequency_hz
    }
}

/// How the profile's natural-frequency calibration was applied.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CalibrationReport {
    /// First natural frequency from the profile's dimensions alone, Hz.
    pub uncalibrated_first_mode_hz: f64,
    /// Uniform factor applied to EI(y) (1.0 when the profile has no calibration).
    pub stiffness_scale: f64,
}

/// The modal model of the link with its sensor circuit: everything the
/// frequency responses and the simulated bench need.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModalModel {
    /// The retained modes, lowest first.
    pub modes: Vec<Mode>,
    /// Sensor circuit corner ω_c = 1/(2RC), rad/s (Eq 13).
    pub sensor_corner_rad_s: f64,
    /// Link length L, m.
    pub length_m: f64,
    pub calibration: CalibrationReport,
}

impl ModalModel {
    /// The first mode. A model always has at least one.
    pub fn first(&self) -> &Mode {
        &self.modes[0]
    }
}
