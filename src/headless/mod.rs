//! Headless mode: run a profile's experiment plan on the simulated bench and
//! write results a person can read and a script can parse.
//!
//! The plan is cut into independent cases (experiment × Kp × stop phase), run
//! in parallel on the available cores, each on its own simulated bench with an
//! unpaced [`crate::control::SimClock`] — the same control loop and procedures
//! the TUI drives in real time.
//!
//! Shared excitation. The settling cases of an experiment on a sine (every
//! gain, every stop phase) compute exactly the same thing until just before
//! the earliest of their stops: the same sine with the controller disarmed.
//! That part runs once ([`crate::experiment::settling::SharedExcitation`],
//! its length proven by [`crate::experiment::settling::shared_excitation_ticks`]),
//! and every case is forked from it (the bench's sine stopped at the case's
//! own phase, the case's gain set) and runs on like any other, with the
//! prefix's CSV rows and plot trace copied in: the files and `summary.json`
//! are bit for bit those of every case run from t = 0; only
//! `run.simulated_ticks` (the ticks actually stepped, against
//! `run.control_ticks`, each case counted from its start) and the wall time
//! show it. `bench_shaker`'s plan steps 7.9 M ticks instead of 15.0 M.
//!
//! Results go into the output directory through
//! [`crate::report::OutputDir`], so a failed or interrupted run leaves nothing
//! half-written, and a directory holding anything but an earlier result of
//! this program is refused before any case runs (an earlier result is kept as
//! `DIR.previous`; see [`crate::report::atomic`]):
//!
//! ```text
//! DIR/summary.json           natural frequency, modes, results: [{experiment, kp, ...}]
//! DIR/<experiment>_kp<K>.csv time series (units in the header), first stop phase
//! DIR/<experiment>.svg       settling vs Kp, decrease vs Kp, FRF with the analytical curves
//! DIR/<experiment>_time.svg  representative time series
//! DIR/profile.toml           the resolved profile, with the program version
//! DIR/.avc-tui-result        the marker: program, version, profile, files written
//! ```
//!
//! [`run_plan_until`] takes a stop flag (set by the binary's signal handler):
//! the cases poll it every [`CANCEL_CHECK_TICKS`] control ticks, and a run
//! stopped that way removes everything it wrote and returns
//! [`HeadlessError::Cancelled`].

pub mod cases;
pub mod cost;
mod finite;
mod output;
mod plots;
mod summary;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

pub use cases::{plan_cases, Case, CaseKind, CaseOutcome, Sharing, CANCEL_CHECK_TICKS};
pub use summary::{ResultRow, RunInfo, Summary};

use crate::model::build::{build_model, ModelError};
use crate::model::sampled::SampledError;
use crate::profile::Profile;
use crate::report::{OutputDir, ReportError};

#[derive(Debug, thiserror::Error)]
pub enum HeadlessError {
    #[error("the profile has no [[experiment]] to run: add one (see profiles/bench_shaker.toml)")]
    EmptyPlan,
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error(transparent)]
    Sampled(#[from] SampledError),
    #[error("experiment {experiment:?} at Kp {kp}: {message}")]
    Case { experiment: String, kp: f64, message: String },
    /// A file the profile points at is unreadable or malformed (bad input: exit 2).
    #[error("experiment {experiment:?}: {message}")]
    Input { experiment: String, message: String },
    /// The output directory cannot be used (not an earlier result, a file,
    /// the current directory, an unwritable parent…): found before any case
    /// ran, nothing written (bad input: exit 2).
    #[error("output directory: {0}")]
    Output(ReportError),
    /// The stop flag was set: the run stopped and removed what it wrote.
    #[error("stopped before the results were complete; nothing of this run was kept")]
    Cancelled,
    #[error(transparent)]
    Report(#[from] ReportError),
    #[error("writing {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("encoding the summary: {0}")]
    Json(#[from] serde_json::Error),
}

/// How to run a plan.
#[derive(Debug, Clone)]
pub struct HeadlessOptions {
    pub out_dir: PathBuf,
    /// Worker threads (≥ 1).
    pub jobs: usize,
    /// Draw a progress bar on stderr.
    pub progress: bool,
}

/// Run the whole plan and write the output directory. Returns the summary
/// (also written as `summary.json`).
pub fn run_plan(
    profile: &Profile,
    profile_path: &Path,
    options: &HeadlessOptions,
) -> Result<Summary, HeadlessError> {
    run_plan_until(profile, profile_path, options, &AtomicBool::new(false))
}

/// [`run_plan`] that stops as soon as it can once `stop` is set: it then
/// removes the temporary directory (an earlier result at `options.out_dir`
/// stays as it was) and returns [`HeadlessError::Cancelled`]. A flag set once
/// the finished result is being renamed into place no longer stops it.
pub fn run_plan_until(
    profile: &Profile,
    profile_path: &Path,
    options: &HeadlessOptions,
    stop: &AtomicBool,
) -> Result<Summary, HeadlessError> {
    run_plan_sharing(profile, profile_path, options, stop, Sharing::On)
}

/// [`run_plan`] with every case run whole from its t = 0, none forked from a
/// shared excitation: the same results, bit for bit, more slowly (for the
/// tests that check it; only `summary.run`'s ticks and wall time differ).
#[doc(hidden)]
pub fn run_plan_unshared(
    profile: &Profile,
    profile_path: &Path,
    options: &HeadlessOptions,
) -> Result<Summary, HeadlessError> {
    run_plan_sharing(profile, profile_path, options, &AtomicBool::new(false), Sharing::Off)
}

fn run_plan_sharing(
    profile: &Profile,
    profile_path: &Path,
    options: &HeadlessOptions,
    stop: &AtomicBool,
    sharing: Sharing,
) -> Result<Summary, HeadlessError> {
    let stopped = || stop.load(Ordering::Relaxed);
    if profile.experiments.is_empty() {
        return Err(HeadlessError::EmptyPlan);
    }
    let started = Instant::now();
    let model = build_model(profile)?;
    let base_dir = profile_path.parent().unwrap_or(Path::new("."));
    check_inputs(profile, base_dir)?;
    let cost = cost::plan_cost(profile, base_dir, options.jobs)?;
    let cases = plan_cases(profile);
    // Everything goes into a temporary sibling of the output directory, which
    // replaces it only once the whole run has succeeded.
    // An unusable output directory is refused here, before any case runs.
    let out = OutputDir::create_with(&options.out_dir, &format!("profile {}", profile.name))
        .map_err(HeadlessError::Output)?;
    if stopped() {
        return Err(HeadlessError::Cancelled);
    }
    let ran = cases::run_cases(profile, &model, base_dir, &cases, options, out.path(), stop, sharing)?;
    let outcomes = ran.runs;
    let workers = options.jobs.clamp(1, cases.len().max(1));
    let mut summary = Summary::assemble(profile, profile_path, &model, &cases, &outcomes, workers, started)?;
    summary.run.simulated_ticks += ran.shared_ticks;
    summary.cost = Some(cost);
    finite::check(&summary)?;
    output::write_all(profile, &model, &summary, &cases, &outcomes, &out)?;
    if stopped() {
        return Err(HeadlessError::Cancelled);
    }
    out.commit()?;
    Ok(summary)
}

/// Read every file the plan's excitations name before anything is written, so
/// a malformed recording is refused as bad input, not found mid-run.
fn check_inputs(profile: &Profile, base_dir: &Path) -> Result<(), HeadlessError> {
    use crate::profile::Excitation;
    for e in &profile.experiments {
        let problem = match &e.excitation {
            Excitation::Csv { path } => {
                crate::excitation::CsvMotion::from_file(&base_dir.join(path)).err().map(|err| err.to_string())
            }
            Excitation::JointCsv { path } => crate::robot::joints_csv::read_joints_csv(&base_dir.join(path))
                .err()
                .map(|err| err.to_string()),
            _ => None,
        };
        if let Some(message) = problem {
            return Err(HeadlessError::Input { experiment: e.name.clone(), message });
        }
    }
    Ok(())
}
