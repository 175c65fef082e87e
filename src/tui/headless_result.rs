//! The headless prediction the settling plot shows beside the TUI's own
//! results: the `settling` rows of a headless result directory's
//! `summary.json` (`avc-tui --headless --profile NAME`, by default written to
//! `out/NAME`).
//!
//! A directory is taken only if it is a complete result of this program (its
//! `.avc-tui-result` marker says `state = "complete"`) for the same profile
//! (`summary.json`'s `profile`), and only the rows of the profile's settling
//! experiment by name. Nothing is written there.

use std::path::{Path, PathBuf};

use crate::report::MARKER_FILE;

/// One gain of the headless run: the mean over the stop phases that settled
/// and their range, s.
#[derive(Debug, Clone, PartialEq)]
pub struct PredictedPoint {
    pub kp: f64,
    pub mean_s: Option<f64>,
    pub min_s: Option<f64>,
    pub max_s: Option<f64>,
    pub unsettled: usize,
}

#[derive(Debug, Clone, PartialEq)]
pub struct HeadlessSettling {
    pub dir: PathBuf,
    pub experiment: String,
    pub points: Vec<PredictedPoint>,
}

/// The settling rows of `experiment` in the headless result `dir` for `profile`.
pub fn load(dir: &Path, profile: &str, experiment: &str) -> Result<HeadlessSettling, String> {
    let marker = dir.join(MARKER_FILE);
    let text = crate::profile::load::read_input_text(&marker)
        .map_err(|e| format!("{}: {e} (not a headless result directory)", marker.display()))?;
    let m: toml::Table =
        toml::from_str(&text).map_err(|e| format!("{}: not a result marker: {e}", marker.display()))?;
    match m.get("state").and_then(|v| v.as_str()) {
        Some("complete") => {}
        other => {
            return Err(format!(
                "{}: field state is {other:?}, not \"complete\" (a run still writing, or stopped)",
                marker.display()
            ))
        }
    }
    let path = dir.join("summary.json");
    let text =
        crate::profile::load::read_input_text(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: not JSON: {e}", path.display()))?;
    let got = v.get("profile").and_then(|p| p.as_str()).unwrap_or("");
    if got != profile {
        return Err(format!(
            "{}: field profile is {got:?}: the TUI runs {profile:?} (run `avc-tui --headless --profile {profile}`)",
            path.display()
        ));
    }
    let rows = v
        .get("results")
        .and_then(|r| r.as_array())
        .ok_or_else(|| format!("{}: field results is missing or not a list", path.display()))?;
    let num = |r: &serde_json::Value, k: &str| r.get(k).and_then(|x| x.as_f64());
    let mut points = Vec::new();
    for r in rows {
        let kind = r.get("kind").and_then(|k| k.as_str());
        let name = r.get("experiment").and_then(|k| k.as_str());
        if kind != Some("settling") || name != Some(experiment) {
            continue;
        }
        let Some(kp) = num(r, "kp").filter(|k| k.is_finite() && *k >= 0.0) else {
            return Err(format!("{}: a settling row has no valid kp (a gain >= 0)", path.display()));
        };
        let spread = r.get("settling_spread_s");
        points.push(PredictedPoint {
            kp,
            mean_s: num(r, "settling_time_s"),
            min_s: spread.and_then(|s| num(s, "min")),
            max_s: spread.and_then(|s| num(s, "max")),
            unsettled: r.get("unsettled_phases").and_then(|u| u.as_u64()).unwrap_or(0) as usize,
        });
    }
    if points.is_empty() {
        return Err(format!("{}: no settling rows of experiment {experiment:?}", path.display()));
    }
    points.sort_by(|a, b| a.kp.total_cmp(&b.kp));
    Ok(HeadlessSettling { dir: dir.to_path_buf(), experiment: experiment.to_string(), points })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, marker: &str, summary: &str) {
        std::fs::write(dir.join(MARKER_FILE), marker).expect("marker");
        std::fs::write(dir.join("summary.json"), summary).expect("summary");
    }

    const SUMMARY: &str = r#"{"profile": "bench_shaker", "results": [
        {"experiment": "settling", "kind": "settling", "kp": 120.0, "settling_time_s": 2.5,
         "settling_spread_s": {"n": 8, "mean": 2.5, "std": 0.1, "min": 2.3, "max": 2.7, "median": 2.5},
         "unsettled_phases": 0},
        {"experiment": "settling", "kind": "settling", "kp": 0.0, "settling_time_s": 22.0},
        {"experiment": "decrease", "kind": "sustained", "kp": 120.0, "percent_decrease": 80.0}
    ]}"#;

    #[test]
    fn reads_the_settling_rows_of_a_complete_result_for_the_profile() {
        let tmp = tempfile::tempdir().expect("tmp");
        write(tmp.path(), "# written by avc-tui\nprogram = \"avc-tui\"\nstate = \"complete\"\n", SUMMARY);
        let h = load(tmp.path(), "bench_shaker", "settling").expect("loads");
        assert_eq!(h.points.len(), 2, "{h:?}");
        assert_eq!(h.points[0].kp, 0.0, "sorted by gain");
        assert_eq!(h.points[1].mean_s, Some(2.5));
        assert_eq!((h.points[1].min_s, h.points[1].max_s), (Some(2.3), Some(2.7)));
    }

    #[test]
    fn refuses_another_profile_an_incomplete_run_or_no_marker_naming_the_file_and_field() {
        let tmp = tempfile::tempdir().expect("tmp");
        write(tmp.path(), "program = \"avc-tui\"\nstate = \"complete\"\n", SUMMARY);
        let e = load(tmp.path(), "bench_sweep", "settling").expect_err("other profile");
        assert!(e.contains("summary.json") && e.contains("field profile"), "{e}");
        write(tmp.path(), "program = \"avc-tui\"\nstate = \"writing\"\n", SUMMARY);
        let e = load(tmp.path(), "bench_shaker", "settling").expect_err("incomplete");
        assert!(e.contains(MARKER_FILE) && e.contains("field state"), "{e}");
        let empty = tempfile::tempdir().expect("tmp");
        let e = load(empty.path(), "bench_shaker", "settling").expect_err("no marker");
        assert!(e.contains("not a headless result"), "{e}");
    }
}
