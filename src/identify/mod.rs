//! Identification: from recordings to the model's identified constants
//! (paper section 3.2).
//!
//! - [`recording`]: read and check a time series in the format this program
//!   writes (documented header, SI units).
//! - [`estimate`]: per recording — the stepped-sine FRF (amplitude, phase,
//!   goodness and standard error per point), where the sweep lies in the
//!   recording (from its base signal), the half-power natural frequency
//!   and damping, the logarithmic decrement of a free decay, γ_v.
//! - [`fit`]: the sensor circuit (corner, sensitivity), the paper's Eq 25
//!   (half-power, as the starting values and a cross-check), then the first
//!   mode and ζ₁ from [`frf_fit`], with residuals per case, standard errors
//!   and the checks that warn on the figure they concern.
//! - [`frf_fit`]: the model's complex tip/base FRF fitted by weighted
//!   nonlinear least squares (Levenberg–Marquardt) with f₁, ζ₁ and the
//!   participation free; the covariance from the Jacobian and the residual.
//! - [`lambda`]: the λ_RE, λ_IMG weights of Eq 24 from the measured sensor
//!   voltages over several Kp cases.
//! - [`chirp`]: the FRF and its coherence per bin from a chirp recording.
//! - [`summary`]: the schedule an adaptive stepped sine ran, from the run's
//!   `summary.json`.
//! - [`stages`]: the stages of a fit from recordings between reading the
//!   files and the fit: the schedule, each recording aligned on it, the
//!   inserted steps, the chirp FRFs, the `--lambda` stage, each with its notes.
//! - [`profile_edit`]: the fitted profile, the original's text with the
//!   fitted values put in by a format-preserving TOML editor and a
//!   provenance block stating the values as written.
//! - [`figures`]: where no recording exists, the unknowns fitted to published
//!   figures by simulating the experiments they come from.
//!
//! Pure: nothing here prints or writes files.

pub mod chirp;
pub mod estimate;
pub mod figures;
pub mod fit;
pub mod frf_fit;
pub mod lambda;
pub mod profile_edit;
pub mod recording;
pub mod stages;
pub mod summary;

use std::path::PathBuf;

pub use chirp::{chirp_frf, ChirpOptions};
pub use estimate::{
    free_decay, gamma_v, line_fit, stepped_frf, sweep_alignment, DecayEstimate, InsertedStep, LineFit,
    MeasuredFrf, MeasuredPoint, StepSchedule, SweepAlignment,
};
pub use fit::{
    fit, fit_circuit, fit_eq25_with_circuit, identifiability, model_tip_over_base, CaseResidual, CircuitFit,
    Eq25CircuitFit, Figure, FitOptions, FitReport, Flag, Params,
};
pub use frf_fit::{fit_frf, least_squares, FrfCaseResidual, FrfFitReport, LeastSquares};
pub use lambda::{fit_lambda, LambdaCase, LambdaFit};
pub use recording::{Recording, SensorSignal, KNOWN_COLUMNS, MIN_ROWS};
pub use summary::{schedule_run, InsertedSource, SweepRun};

/// Why an identification could not be made. Recording problems name the
/// file and line (`file:line: problem`), analysis problems the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdentifyError {
    #[error("{}: cannot read: {message}", path.display())]
    Io { path: PathBuf, message: String },
    #[error("{}:{line}: {problem}", path.display())]
    Recording { path: PathBuf, line: usize, problem: String },
    #[error("{}: {problem}", path.display())]
    Analysis { path: PathBuf, problem: String },
    #[error("{0}")]
    Input(String),
    #[error("fit: {0}")]
    Fit(String),
}
