//! Recorded joint angles (section 3.4): the KUKA Sunrise Workbench logs the
//! seven joint angles along a programmed path; the model turns them into the
//! flange path (Fig 14 compares that with the robot's own Cartesian log) and
//! into the base excitation of the link.
//!
//! Format: a header line, then one row per sample of `time_s` and the seven
//! joint angles in degrees, joint 1 first. The separator is `,` or `;` (Sunrise
//! exports with a `;` in locales that write decimal commas; the decimal point
//! must still be `.`), taken from the header. Blank lines and lines starting
//! with `#` are ignored. Every row is checked: eight numbers, time strictly
//! increasing, each joint inside its Table 1 range, and the rate between
//! consecutive rows within its Table 1 maximum. Errors name the file, the line
//! and the column (both 1-based).

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::dh::flange_pose;
use super::limits::{check_range, MAX_JOINT_VELOCITY_DEG_S, RATE_SLACK};
use super::orientation::rpy_from_rotation;
use super::spline::CubicSpline;
use super::trajectory::JointTrajectory;
use super::{joints_from_deg, joints_to_deg, Joints, RobotError, JOINTS};
use crate::report::csv::push_number;

/// Joint angles as recorded.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSamples {
    /// Where they came from (for messages).
    pub path: PathBuf,
    /// Sample times, s, strictly increasing (as in the file).
    pub times_s: Vec<f64>,
    pub joints: Vec<Joints>,
}

/// One point of the flange path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PathPoint {
    pub time_s: f64,
    pub position_m: [f64; 3],
    /// `[roll, pitch, yaw]`, deg ([`super::orientation`]).
    pub rpy_deg: [f64; 3],
}

/// A number from the file as messages show it: short, whatever its size.
fn short(v: f64) -> String {
    crate::profile::validate::display_number(v)
}

fn csv_error(path: &Path, line: usize, column: usize, message: impl Into<String>) -> RobotError {
    RobotError::Csv { path: path.to_path_buf(), line, column, message: message.into() }
}

/// Read and check a joints CSV file.
pub fn read_joints_csv(path: &Path) -> Result<JointSamples, RobotError> {
    let text = crate::profile::load::read_input_text(path)
        .map_err(|source| RobotError::Io { path: path.to_path_buf(), source })?;
    parse_joints_csv(&text, path)
}

/// [`read_joints_csv`] on text already in memory; `path` is for messages.
pub fn parse_joints_csv(text: &str, path: &Path) -> Result<JointSamples, RobotError> {
    // A UTF-8 byte-order mark (spreadsheet exports) is not part of the header.
    // Messages name lines, columns and what was expected, never the file's
    // text: a profile may point at any readable file.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let Some((header_line, header)) = lines.next() else {
        return Err(csv_error(
            path,
            1,
            1,
            "empty file: expected a header `time_s` and seven joint columns (deg)",
        ));
    };
    let sep = if header.contains(';') { ';' } else { ',' };
    let names: Vec<&str> = header.split(sep).map(str::trim).collect();
    if names.len() != JOINTS + 1 {
        return Err(csv_error(
            path,
            header_line,
            1,
            format!("header has {} columns, expected 8: time_s and joints 1..7 in degrees", names.len()),
        ));
    }
    if names[0].parse::<f64>().is_ok() {
        return Err(csv_error(
            path,
            header_line,
            1,
            "missing header line: expected `time_s` and seven joint names",
        ));
    }
    if !matches!(names[0].to_ascii_lowercase().as_str(), "time_s" | "time") {
        return Err(csv_error(path, header_line, 1, "first column must be `time_s`"));
    }
    let mut times_s = Vec::new();
    let mut joints = Vec::new();
    for (line, row) in lines {
        let fields: Vec<&str> = row.split(sep).map(str::trim).collect();
        if fields.len() != JOINTS + 1 {
            let column = fields.len().min(JOINTS + 1) + 1;
            return Err(csv_error(
                path,
                line,
                column.min(JOINTS + 1),
                format!("expected 8 values, found {}", fields.len()),
            ));
        }
        let mut values = [0.0; JOINTS + 1];
        for (c, f) in fields.iter().enumerate() {
            values[c] = f
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| csv_error(path, line, c + 1, "not a finite number"))?;
        }
        let t = values[0];
        if let Some(&prev) = times_s.last() {
            if t <= prev {
                return Err(csv_error(
                    path,
                    line,
                    1,
                    format!("time {} s does not increase (previous row {} s)", short(t), short(prev)),
                ));
            }
        }
        let mut deg = [0.0; JOINTS];
        deg.copy_from_slice(&values[1..]);
        let q = joints_from_deg(&deg);
        if let Err(e) = check_range(&q, Some(t)) {
            let column = match e {
                RobotError::JointOutOfRange { joint, .. } => joint + 1,
                _ => 1,
            };
            return Err(csv_error(path, line, column, e.to_string()));
        }
        if let (Some(&t0), Some(q0)) = (times_s.last(), joints.last()) {
            let dq: Joints = (q - q0) / (t - t0);
            for i in 0..JOINTS {
                let rate = dq[i].abs().to_degrees();
                let limit = MAX_JOINT_VELOCITY_DEG_S[i];
                if rate > limit * (1.0 + RATE_SLACK) {
                    return Err(csv_error(
                        path,
                        line,
                        i + 2,
                        format!(
                            "joint {} moves at {} deg/s between t = {} s and {} s, above its maximum {limit} deg/s (Table 1); check the units (degrees) and the time column",
                            i + 1,
                            if rate < 1e7 { format!("{rate:.3}") } else { short(rate) },
                            short(t0),
                            short(t)
                        ),
                    ));
                }
            }
        }
        times_s.push(t);
        joints.push(q);
    }
    if joints.len() < 2 {
        return Err(csv_error(
            path,
            header_line,
            1,
            format!("needs at least two rows of samples, found {}", joints.len()),
        ));
    }
    Ok(JointSamples { path: path.to_path_buf(), times_s, joints })
}

impl JointSamples {
    /// The flange path: FK of every row (section 3.4, Fig 14).
    pub fn end_effector_path(&self) -> Vec<PathPoint> {
        self.times_s
            .iter()
            .zip(&self.joints)
            .map(|(&time_s, q)| {
                let pose = flange_pose(q);
                let p = pose.translation.vector;
                PathPoint {
                    time_s,
                    position_m: [p.x, p.y, p.z],
                    rpy_deg: rpy_from_rotation(pose.rotation.matrix()).to_deg(),
                }
            })
            .collect()
    }

    /// Resample onto a fixed grid from the first row's time (t = 0 there) with a
    /// natural cubic spline per joint.
    pub fn resample(&self, sample_rate_hz: f64) -> JointTrajectory {
        let grid = self.resampler(sample_rate_hz);
        let joints = (0..grid.samples()).map(|k| grid.joints(k)).collect();
        JointTrajectory { sample_rate_hz, joints }
    }

    /// The splines of [`Self::resample`], evaluated one grid sample at a time
    /// (memory: the rows, not the grid).
    pub fn resampler(&self, sample_rate_hz: f64) -> Resampler {
        let t0 = self.times_s[0];
        let rel: Vec<f64> = self.times_s.iter().map(|t| t - t0).collect();
        let span = rel[rel.len() - 1];
        let splines: Vec<CubicSpline> = (0..JOINTS)
            .map(|i| CubicSpline::natural(&rel, &self.joints.iter().map(|q| q[i]).collect::<Vec<_>>()))
            .collect();
        // `as usize` saturates: a span beyond the grid's range must not overflow here.
        let n = ((span * sample_rate_hz).floor() as usize).saturating_add(1);
        Resampler { splines: splines.into(), sample_rate_hz, n }
    }
}

/// Recorded joints on a fixed grid ([`JointSamples::resampler`]).
#[derive(Debug, Clone)]
pub struct Resampler {
    splines: std::sync::Arc<[CubicSpline]>,
    sample_rate_hz: f64,
    n: usize,
}

impl Resampler {
    /// Grid samples from the first row to the last (floor of the span).
    pub fn samples(&self) -> usize {
        self.n
    }

    /// The joints at grid sample `k`, `t = k / sample_rate_hz` after the first row.
    pub fn joints(&self, k: usize) -> Joints {
        let t = k as f64 / self.sample_rate_hz;
        Joints::from_iterator(self.splines.iter().map(|s| s.eval(t)))
    }
}

/// Numbers as [`crate::report::csv`] writes them: the shortest text that
/// parses back to the same `f64`, in exponent form when tiny or huge.
fn csv_row(values: &[f64]) -> String {
    let mut line = String::new();
    for (i, &v) in values.iter().enumerate() {
        if i > 0 {
            line.push(',');
        }
        push_number(&mut line, v);
    }
    line
}

impl PathPoint {
    /// The row `time_s,x_m,y_m,z_m,roll_deg,pitch_deg,yaw_deg`.
    pub fn csv_row(&self) -> String {
        let [x, y, z] = self.position_m;
        let [r, p, w] = self.rpy_deg;
        csv_row(&[self.time_s, x, y, z, r, p, w])
    }
}

/// Header of [`PathPoint::csv_row`].
pub const PATH_CSV_HEADER: &str = "time_s,x_m,y_m,z_m,roll_deg,pitch_deg,yaw_deg";

/// Write joint angles (deg) in the format [`read_joints_csv`] reads.
pub fn write_joints_csv(path: &Path, times_s: &[f64], joints: &[Joints]) -> Result<(), RobotError> {
    let io = |source| RobotError::Io { path: path.to_path_buf(), source };
    std::fs::write(path, joints_csv_text(times_s, joints)).map_err(io)
}

/// The text [`write_joints_csv`] writes: header `time_s,a1_deg,…,a7_deg`,
/// then one row per sample.
pub fn joints_csv_text(times_s: &[f64], joints: &[Joints]) -> String {
    let mut out = String::from("time_s,a1_deg,a2_deg,a3_deg,a4_deg,a5_deg,a6_deg,a7_deg\n");
    for (&t, q) in times_s.iter().zip(joints) {
        let mut row = [t; JOINTS + 1];
        row[1..].copy_from_slice(&joints_to_deg(q));
        out.push_str(&csv_row(&row));
        out.push('\n');
    }
    out
}

/// Write a flange path as CSV: `time_s,x_m,y_m,z_m,roll_deg,pitch_deg,yaw_deg`.
pub fn write_path_csv(path: &Path, points: &[PathPoint]) -> Result<(), RobotError> {
    let io = |source| RobotError::Io { path: path.to_path_buf(), source };
    let mut out = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
    writeln!(out, "{PATH_CSV_HEADER}").map_err(io)?;
    for p in points {
        writeln!(out, "{}", p.csv_row()).map_err(io)?;
    }
    out.flush().map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<JointSamples, RobotError> {
        parse_joints_csv(text, Path::new("rec.csv"))
    }

    #[test]
    fn reads_comma_and_semicolon_files() {
        let a = parse("time_s,a1,a2,a3,a4,a5,a6,a7\n0,0,0,0,0,0,0,0\n# note\n\n0.1,1,2,3,4,5,6,7\n")
            .expect("valid");
        assert_eq!(a.joints.len(), 2);
        assert!((a.joints[1][6].to_degrees() - 7.0).abs() < 1e-12);
        let b = parse("Time;A1;A2;A3;A4;A5;A6;A7\n0;0;0;0;0;0;0;0\n0.1;1;2;3;4;5;6;7\n").expect("valid");
        assert_eq!(a.joints, b.joints);
        // Zero joints: the flange path starts at (0, 0, 1.266).
        let p = a.end_effector_path();
        assert!((p[0].position_m[2] - 1.266).abs() < 1e-12);
        // Tiny numbers are written in exponent form and read back exactly.
        let tiny = -4.5729504297015263e-23;
        let point = PathPoint { time_s: 0.02, position_m: [tiny, 0.34, 1.0], rpy_deg: [-90.0, 0.0, 1e-5] };
        assert_eq!(point.csv_row(), "0.02,-4.5729504297015263e-23,0.34,1,-90,0,1e-5");
        assert_eq!("-4.5729504297015263e-23".parse::<f64>().ok(), Some(tiny));
    }

    #[test]
    fn bad_rows_name_line_and_column() {
        let cases = [
            (
                "time_s,a1,a2,a3,a4,a5,a6,a7\n0,0,0,0,x,0,0,0\n0.1,0,0,0,0,0,0,0\n",
                2,
                5,
                "not a finite number",
            ),
            ("time_s,a1,a2,a3,a4,a5,a6,a7\n0,0,0,0,0,0,0,0\n0.1,0,0,0\n", 3, 5, "expected 8 values"),
            ("time_s,a1,a2,a3,a4,a5,a6,a7\n0,0,0,0,0,0,0,0\n0,0,0,0,0,0,0,0\n", 3, 1, "does not increase"),
            ("time_s,a1,a2,a3,a4,a5,a6,a7\n0,0,0,0,0,0,0,0\n1,0,0,0,121,0,0,0\n", 3, 5, "joint 4"),
            // Joint 2 by 10° in 0.1 s: 100 deg/s > 98.
            (
                "time_s,a1,a2,a3,a4,a5,a6,a7\n0,0,0,0,0,0,0,0\n0.1,0,10,0,0,0,0,0\n",
                3,
                3,
                "joint 2 moves at 100.000",
            ),
            ("0,0,0,0,0,0,0,0\n0.1,0,0,0,0,0,0,0\n", 1, 1, "missing header"),
            ("t_ms,a1,a2,a3,a4,a5,a6,a7\n0,0,0,0,0,0,0,0\n", 1, 1, "first column must be `time_s`"),
        ];
        for (text, line, column, needle) in cases {
            match parse(text) {
                Err(RobotError::Csv { line: l, column: c, message, .. }) => {
                    assert_eq!((l, c), (line, column), "{message}");
                    assert!(message.contains(needle), "{message}");
                }
                other => panic!("expected a CSV error for {text:?}, got {other:?}"),
            }
        }
        let msg = parse("time_s,a1,a2,a3,a4,a5,a6,a7\n0,0,0,0,x,0,0,0\n").expect_err("bad").to_string();
        assert!(msg.starts_with("rec.csv:2:5:"), "{msg}");
    }

    #[test]
    fn a_byte_order_mark_is_accepted_and_file_text_is_never_echoed() {
        let s = parse("\u{feff}time_s,a1,a2,a3,a4,a5,a6,a7\n0,0,0,0,0,0,0,0\n0.1,0,0,0,0,0,0,0\n")
            .expect("a BOM is not part of the header");
        assert_eq!(s.joints.len(), 2);
        for text in [
            "secret_token_42,a1,a2,a3,a4,a5,a6,a7\n0,0,0,0,0,0,0,0\n",
            "time_s,a1,a2,a3,a4,a5,a6,a7\n0,0,0,secret_token_42,0,0,0,0\n",
        ] {
            let msg = parse(text).expect_err("refused").to_string();
            assert!(!msg.contains("secret_token_42"), "{msg}");
        }
    }
}
