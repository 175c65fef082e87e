//! What a headless run's `summary.json` says about a sweep: the frequencies it
//! measured, grid and refined (an adaptive sweep's inserted steps), so that a
//! fit reads the schedule the sweep actually ran
//! ([`super::StepSchedule::with_inserted_steps`]).

use std::path::{Path, PathBuf};

use super::IdentifyError;

/// One sweep case of a summary.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepRun {
    pub path: PathBuf,
    pub experiment: String,
    pub kp: f64,
    /// The grid's frequencies, ascending.
    pub grid_hz: Vec<f64>,
    /// The refined (inserted) frequencies, ascending (the summary does not
    /// keep the order they were measured in).
    pub refined_hz: Vec<f64>,
}

/// The sweep of `experiment` at `kp` in the summary at `path`; `Ok(None)`
/// when the summary has no such case.
pub fn sweep_run(path: &Path, experiment: &str, kp: f64) -> Result<Option<SweepRun>, IdentifyError> {
    let text = crate::profile::load::read_input_text(path)
        .map_err(|e| IdentifyError::Io { path: path.to_path_buf(), message: e.to_string() })?;
    let bad = |problem: String| IdentifyError::Analysis { path: path.to_path_buf(), problem };
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| bad(format!("not a summary.json this program wrote: {e}")))?;
    let results = v
        .get("results")
        .and_then(|r| r.as_array())
        .ok_or_else(|| bad("no `results` list: not a summary.json this program wrote".into()))?;
    for row in results {
        let name = row.get("experiment").and_then(|e| e.as_str()).unwrap_or_default();
        let row_kp = row.get("kp").and_then(|k| k.as_f64()).unwrap_or(f64::NAN);
        let is_sweep = row.get("kind").and_then(|k| k.as_str()) == Some("sweep");
        if !(is_sweep && name == experiment && row_kp == kp) {
            continue;
        }
        let points = row
            .get("frf")
            .and_then(|f| f.as_array())
            .ok_or_else(|| bad(format!("sweep \"{experiment}\" at Kp {kp} has no `frf` points")))?;
        let (mut grid_hz, mut refined_hz) = (Vec::new(), Vec::new());
        for (i, p) in points.iter().enumerate() {
            let f = p.get("frequency_hz").and_then(|f| f.as_f64()).filter(|f| f.is_finite() && *f > 0.0);
            let f = f.ok_or_else(|| {
                bad(format!("sweep \"{experiment}\" at Kp {kp}: point {i} has no positive `frequency_hz`"))
            })?;
            if p.get("refined").and_then(|r| r.as_bool()).unwrap_or(false) {
                refined_hz.push(f);
            } else {
                grid_hz.push(f);
            }
        }
        grid_hz.sort_by(f64::total_cmp);
        refined_hz.sort_by(f64::total_cmp);
        return Ok(Some(SweepRun {
            path: path.to_path_buf(),
            experiment: experiment.into(),
            kp,
            grid_hz,
            refined_hz,
        }));
    }
    Ok(None)
}

/// Where the inserted steps' frequencies came from.
#[derive(Debug, Clone, PartialEq)]
pub enum InsertedSource {
    /// The recording holds the grid only.
    None,
    /// The refined points of this summary.
    Summary(PathBuf),
    /// Measured from the base motion of each step (no summary of the run).
    Measured,
}

/// The schedule the sweep that wrote `rec` ran: `grid`, plus the steps an
/// adaptive sweep inserted after it. Their frequencies come from
/// `summary` (default: `summary.json` beside the recording, when it exists
/// and has this experiment at this Kp), whose grid must be `grid`'s;
/// otherwise they are measured from the recording's base motion.
pub fn schedule_run(
    grid: &super::StepSchedule,
    rec: &super::Recording,
    experiment: &str,
    kp: f64,
    control_period_s: f64,
    summary: Option<&Path>,
) -> Result<(super::StepSchedule, InsertedSource), IdentifyError> {
    let beside = rec.path.parent().map(|d| d.join("summary.json")).filter(|p| p.is_file());
    let path = summary.map(Path::to_path_buf).or(beside);
    let run = match &path {
        Some(p) => sweep_run(p, experiment, kp)?,
        None => None,
    };
    if let (Some(p), None, Some(_)) = (&path, &run, summary) {
        return Err(IdentifyError::Analysis {
            path: p.clone(),
            problem: format!("no sweep \"{experiment}\" at Kp {kp} in this summary"),
        });
    }
    if let Some(run) = &run {
        let same = run.grid_hz.len() == grid.frequencies_hz.len()
            && run.grid_hz.iter().zip(&grid.frequencies_hz).all(|(a, b)| (a / b - 1.0).abs() < 1e-9);
        if !same {
            return Err(IdentifyError::Analysis {
                path: run.path.clone(),
                problem: format!(
                    "sweep \"{experiment}\" at Kp {kp} ran a grid of {} frequencies ({:?} … {:?} Hz), but the \
                     profile's schedule has {} ({} … {} Hz): fit with the profile that made the run",
                    run.grid_hz.len(),
                    run.grid_hz.first(),
                    run.grid_hz.last(),
                    grid.frequencies_hz.len(),
                    grid.frequencies_hz.first().copied().unwrap_or(f64::NAN),
                    grid.frequencies_hz.last().copied().unwrap_or(f64::NAN),
                ),
            });
        }
    }
    let candidates = run.as_ref().map(|r| r.refined_hz.as_slice());
    let schedule = grid.clone().with_inserted_steps(rec, candidates, control_period_s)?;
    let source = match (&run, schedule.inserted.is_empty()) {
        (_, true) => InsertedSource::None,
        (Some(r), false) => InsertedSource::Summary(r.path.clone()),
        (None, false) => InsertedSource::Measured,
    };
    Ok((schedule, source))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_grid_and_the_refined_points_of_one_case() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("summary.json");
        let text = r#"{"results": [
            {"experiment": "frf", "kind": "sweep", "kp": 0.0, "frf": [
                {"frequency_hz": 3.0, "refined": false}, {"frequency_hz": 3.55, "refined": true},
                {"frequency_hz": 3.5, "refined": false}, {"frequency_hz": 3.525, "refined": true},
                {"frequency_hz": 4.0, "refined": false}]},
            {"experiment": "frf", "kind": "sweep", "kp": 120.0, "frf": []},
            {"experiment": "decay", "kind": "settling", "kp": 0.0}]}"#;
        std::fs::write(&path, text).expect("write");
        let run = sweep_run(&path, "frf", 0.0).expect("read").expect("found");
        assert_eq!(run.grid_hz, vec![3.0, 3.5, 4.0]);
        assert_eq!(run.refined_hz, vec![3.525, 3.55]);
        assert_eq!(sweep_run(&path, "frf", 50.0).expect("read"), None);
        assert_eq!(sweep_run(&path, "decay", 0.0).expect("read"), None);
        std::fs::write(&path, "{").expect("write");
        let e = sweep_run(&path, "frf", 0.0).expect_err("bad json").to_string();
        assert!(e.contains("summary.json") && e.contains("not a summary.json"), "{e}");
    }
}
