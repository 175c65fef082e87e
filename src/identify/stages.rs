//! The stages of a fit from recordings, between reading the files and
//! writing the profile: the schedule a profile's sweep ran, each recording
//! aligned on it, the steps an adaptive sweep inserted, the chirp FRFs and
//! the `--lambda` stage.
//!
//! Each stage returns what it found and the notes a reader of the output
//! needs (where the sweep was found to start, what was cut); the command
//! line prints them. Nothing here prints.

use std::path::Path;

use crate::model::ModalModel;
use crate::profile::{Excitation, ExperimentKind, Profile};

use super::{
    chirp_frf, fit_eq25_with_circuit, fit_lambda, schedule_run, sweep_alignment, ChirpOptions, FitReport,
    IdentifyError, InsertedSource, LambdaFit, MeasuredFrf, Recording, SensorSignal, StepSchedule,
};

/// Why a stage could not run: bad input (the profile or the command line
/// asks for something the recordings or the profile do not have).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StageError {
    #[error(
        "profile \"{profile}\" has no sweep experiment{} with a stepped_sine excitation: the recordings' \
         schedule (start_hz, stop_hz, steps, dwell_s, settle_s) is read from it",
        named.as_ref().map(|n| format!(" named \"{n}\"")).unwrap_or_default()
    )]
    NoSweep { profile: String, named: Option<String> },
    #[error(
        "--chirp-band {from},{to}: must be 0 < FROM < TO < {nyquist} Hz (half the profile's \
         controller.sample_rate_hz: a recording holds nothing above it)"
    )]
    ChirpBand { from: f64, to: f64, nyquist: f64 },
    #[error("--chirp-band: give two frequencies, FROM,TO in Hz (got {count} value{})", if *count == 1 { "" } else { "s" })]
    ChirpBandCount { count: usize },
    #[error(
        "--chirp: profile \"{0}\" has no experiment with a chirp excitation to take the band from: \
         give --chirp-band FROM,TO"
    )]
    NoChirpBand(String),
    #[error(transparent)]
    Identify(#[from] IdentifyError),
}

/// The profile's stepped-sine sweep experiment (`name`, or the first).
fn sweep_experiment<'a>(profile: &'a Profile, name: Option<&str>) -> Option<&'a crate::profile::Experiment> {
    profile.experiments.iter().find(|e| {
        e.kind == ExperimentKind::Sweep
            && matches!(e.excitation, Excitation::SteppedSine { .. })
            && name.is_none_or(|n| e.name == n)
    })
}

/// The grid of the profile's stepped-sine sweep experiment `name` (default:
/// the first), which its recordings follow.
pub fn schedule(profile: &Profile, name: Option<&str>) -> Result<StepSchedule, StageError> {
    match sweep_experiment(profile, name).map(|e| &e.excitation) {
        Some(Excitation::SteppedSine { start_hz, stop_hz, steps, dwell_s, settle_s, .. }) => {
            Ok(StepSchedule::linear(*start_hz, *stop_hz, *steps, *dwell_s, *settle_s)?)
        }
        _ => Err(StageError::NoSweep { profile: profile.name.clone(), named: name.map(str::to_string) }),
    }
}

/// `rec` with its rest after the sweep cut, and the grid started where the
/// base signal says the sweep starts ([`sweep_alignment`]), with a note for
/// each (none when the recording starts with its sweep at 0 and ends with it).
pub fn aligned(rec: Recording, grid: &StepSchedule) -> (Recording, StepSchedule, Vec<String>) {
    let lowest = grid.frequencies_hz.iter().copied().fold(f64::INFINITY, f64::min);
    let a = sweep_alignment(&rec, lowest);
    let mut grid = grid.clone();
    grid.t0_s = a.start_s;
    let mut notes = Vec::new();
    if a.pre_roll_s > 0.0 {
        notes.push(format!(
            "{}: the sweep starts at {:.3} s (from the base signal: {:.3} s of rest before it); the steps are read from there",
            rec.path.display(),
            a.start_s,
            a.pre_roll_s
        ));
    } else if a.start_s != 0.0 {
        notes.push(format!(
            "{}: its time axis starts at {} s, with the sweep (no rest before it in the base signal): the steps are read from there",
            rec.path.display(),
            a.start_s
        ));
    }
    let rec = match a.trim_at_s {
        Some(t) => {
            notes.push(format!(
                "{}: {:.3} s of rest after the sweep (from the base signal) cut at {t:.3} s",
                rec.path.display(),
                a.trailing_rest_s
            ));
            rec.trimmed(t)
        }
        None => rec,
    };
    (rec, grid, notes)
}

/// The schedule the sweep that wrote `rec` ran: the profile's grid and the
/// steps an adaptive sweep inserted after it ([`schedule_run`]), with a note
/// saying where the inserted steps' frequencies came from (none without).
pub fn ran_schedule(
    profile: &Profile,
    experiment: Option<&str>,
    summary: Option<&Path>,
    grid: &StepSchedule,
    rec: &Recording,
    kp: f64,
) -> Result<(StepSchedule, Option<String>), StageError> {
    let name = sweep_experiment(profile, experiment).map(|e| e.name.clone()).unwrap_or_default();
    let period = 1.0 / profile.controller.sample_rate_hz;
    let (ran, source) = schedule_run(grid, rec, &name, kp, period, summary)?;
    let note = match source {
        InsertedSource::None => None,
        InsertedSource::Summary(p) => Some(format!(
            "{}: {} grid steps and {} inserted by the adaptive sweep (frequencies from {})",
            rec.path.display(),
            ran.frequencies_hz.len(),
            ran.inserted.len(),
            p.display()
        )),
        InsertedSource::Measured => Some(format!(
            "{}: {} grid steps and {} inserted by the adaptive sweep (frequencies measured from the base)",
            rec.path.display(),
            ran.frequencies_hz.len(),
            ran.inserted.len()
        )),
    };
    Ok((ran, note))
}

/// A chirp band `[FROM, TO]`: two finite frequencies, rising, below the
/// Nyquist frequency of the loop that recorded the chirp.
pub fn chirp_band(band: &[f64], sample_rate_hz: f64) -> Result<(f64, f64), StageError> {
    let nyquist = sample_rate_hz / 2.0;
    match *band {
        [from, to] if from.is_finite() && to.is_finite() && from > 0.0 && from < to && to < nyquist => {
            Ok((from, to))
        }
        [from, to] => Err(StageError::ChirpBand { from, to, nyquist }),
        _ => Err(StageError::ChirpBandCount { count: band.len() }),
    }
}

/// The band of the chirp FRFs: `band` when given (checked by
/// [`chirp_band`]), else the profile's chirp experiment's sweep with 10 % of
/// its span cut from each end.
pub fn chirp_band_of(profile: &Profile, band: Option<&[f64]>) -> Result<(f64, f64), StageError> {
    if let Some(b) = band {
        return chirp_band(b, profile.controller.sample_rate_hz);
    }
    let found = profile.experiments.iter().find_map(|e| match e.excitation {
        Excitation::Chirp { start_hz, stop_hz, .. } => Some((start_hz.min(stop_hz), start_hz.max(stop_hz))),
        _ => None,
    });
    let (a, b) = found.ok_or_else(|| StageError::NoChirpBand(profile.name.clone()))?;
    Ok((a + 0.1 * (b - a), b - 0.1 * (b - a)))
}

/// The FRF of one chirp recording over `options`' band, with the note that
/// lists its points of low coherence.
pub fn chirp_stage(
    rec: &Recording,
    kp: f64,
    sensor: SensorSignal,
    options: &ChirpOptions,
) -> Result<(MeasuredFrf, String), StageError> {
    let frf = chirp_frf(rec, kp, Some(sensor), options)?;
    let low: Vec<String> =
        frf.points.iter().filter(|p| p.goodness < 0.9).map(|p| format!("{:.3}", p.frequency_hz)).collect();
    let note = format!(
        "{}: chirp FRF, {} points of {} bins over {:.3}–{:.3} Hz; coherence below 0.9 at {}",
        rec.path.display(),
        frf.points.len(),
        options.bins_per_point,
        options.from_hz,
        options.to_hz,
        if low.is_empty() { "none".to_string() } else { format!("{} Hz", low.join(", ")) }
    );
    Ok((frf, note))
}

/// `--lambda`: the circuit by Eq 25 with it free (the paper's procedure)
/// when the cases fix it, then the Eq 24 weights relative to it.
pub fn lambda_stage(
    base: &ModalModel,
    report: FitReport,
    frfs: &[MeasuredFrf],
    delay_s: f64,
) -> Result<(FitReport, LambdaFit), IdentifyError> {
    let paper = fit_eq25_with_circuit(base, frfs, &report.params, delay_s)?;
    let mut report = if paper.warnings.is_empty() && paper.cases >= 3 {
        report.with_eq25_circuit(&paper, base, frfs, delay_s)
    } else {
        let mut r = report;
        r.warnings.extend(paper.warnings.iter().cloned());
        r.warnings.push(format!(
            "Eq 25 over {} case(s) does not fix the circuit (three gains or more, each with a resonance on the sweep, \
             are needed): the λ weights are relative to the high-pass fit of v/w_rel",
            paper.cases
        ));
        r
    };
    let lambda = fit_lambda(base, &report.params, frfs, delay_s)?;
    report.warnings.extend(lambda.warnings.iter().cloned());
    Ok((report, lambda))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_chirp_band_is_two_rising_frequencies_below_nyquist() {
        assert_eq!(chirp_band(&[2.0, 6.0], 250.0), Ok((2.0, 6.0)));
        assert_eq!(
            chirp_band(&[6.0, 2.0], 250.0),
            Err(StageError::ChirpBand { from: 6.0, to: 2.0, nyquist: 125.0 })
        );
        assert!(chirp_band(&[2.0, 130.0], 250.0).is_err(), "above Nyquist (125 Hz)");
        assert!(chirp_band(&[0.0, 6.0], 250.0).is_err());
        assert!(chirp_band(&[f64::NAN, 6.0], 250.0).is_err());
        let one = chirp_band(&[2.0], 250.0).expect_err("one value");
        assert_eq!(one.to_string(), "--chirp-band: give two frequencies, FROM,TO in Hz (got 1 value)");
    }
}
