//! Reading a time series in the format this program writes
//! ([`crate::report::CsvWriter`], the headless `<experiment>_kp<K>.csv`):
//!
//! ```text
//! time_s,base_m,tip_m,relative_tip_m,sensor_true_V,sensor0_read_V,sensor1_read_V,actuator0_cmd_V,actuator1_cmd_V
//! ```
//!
//! One header line of `name_unit` fields, then one row of numbers per sample.
//! `time_s`, `base_m` and `tip_m` are required; the others are optional
//! (`relative_tip_m` defaults to `tip − base`), columns with names this
//! program does not know are ignored, and the order is free. So a recording
//! from another source (a laser vibrometer, a dSPACE export) is brought to
//! this format by renaming its columns and converting to SI units (seconds,
//! metres, volts) — see the README's "Identification" section.
//!
//! Refused, with the file, the line and the problem named: a missing required
//! column, a known column in another unit (`tip_mm`), a field that is not a
//! number, an empty field or NaN (a missing sample: the analyses below assume
//! evenly filled records), a row of the wrong length, time not strictly
//! increasing, and fewer than [`MIN_ROWS`] rows.

use std::path::{Path, PathBuf};

use super::IdentifyError;

/// The fewest data rows a recording may have.
pub const MIN_ROWS: usize = 16;

/// Columns this program writes, with their units.
pub const KNOWN_COLUMNS: [(&str, &str); 9] = [
    ("time", "s"),
    ("base", "m"),
    ("tip", "m"),
    ("relative_tip", "m"),
    ("sensor_true", "V"),
    ("sensor0_read", "V"),
    ("sensor1_read", "V"),
    ("actuator0_cmd", "V"),
    ("actuator1_cmd", "V"),
];

const REQUIRED: [&str; 3] = ["time", "base", "tip"];

/// Largest magnitude of each known column (in [`KNOWN_COLUMNS`] order), with
/// the reason: a value beyond is a unit slip or a corrupt file, not a
/// recording of this bench.
const VALUE_LIMITS: [(f64, &str); 9] = [
    (1e6, "eleven days: longer than any run"),
    (2.0, "the robot's reach is 0.8 m and a shaker's stroke centimetres"),
    (2.0, "the robot's reach is 0.8 m and a shaker's stroke centimetres"),
    (1.0, "the link is 0.27 m long"),
    (1e3, "a PZT patch's voltage"),
    (1e3, "a sensor reading"),
    (1e3, "a sensor reading"),
    (1e3, "the DRV2700 drives 0 to 350 V"),
    (1e3, "the DRV2700 drives 0 to 350 V"),
];

/// A recorded time series, SI units. Optional channels are empty vectors when
/// the file has no such column.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    pub path: PathBuf,
    pub time_s: Vec<f64>,
    pub base_m: Vec<f64>,
    pub tip_m: Vec<f64>,
    /// From the file, or `tip − base`.
    pub relative_tip_m: Vec<f64>,
    pub sensor_true_v: Vec<f64>,
    pub sensor0_read_v: Vec<f64>,
    pub sensor1_read_v: Vec<f64>,
    pub actuator0_cmd_v: Vec<f64>,
    pub actuator1_cmd_v: Vec<f64>,
}

/// Which recorded quantity is "the sensor voltage" (the model's channel-0
/// voltage `v`, paper Eq 13).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorSignal {
    /// `sensor_true_V`: the simulated bench's exact voltage (no chain, no noise).
    True,
    /// `sensor0_read_V − sensor1_read_V`: the Raspberry Pi chain, where each
    /// channel carries one half-wave (what the controller and the sweep use).
    ReadDifference,
    /// `(sensor0_read_V − sensor1_read_V)/2`: bipolar chains (ideal, dSPACE),
    /// where channel 1 reads `−v`; averaging halves independent noise.
    ReadHalfDifference,
}

impl SensorSignal {
    /// The natural reading for a chain kind ("rpi", "dspace", "ideal").
    pub fn for_chain(kind: &str) -> SensorSignal {
        if kind == "rpi" {
            SensorSignal::ReadDifference
        } else {
            SensorSignal::ReadHalfDifference
        }
    }
}

impl Recording {
    /// Reads and checks `path`.
    pub fn from_file(path: &Path) -> Result<Recording, IdentifyError> {
        let text = crate::profile::load::read_input_text(path)
            .map_err(|e| IdentifyError::Io { path: path.to_path_buf(), message: e.to_string() })?;
        Recording::parse(&text, path)
    }

    /// Parses the text of a recording; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Recording, IdentifyError> {
        // A UTF-8 byte-order mark (a spreadsheet's export) is not part of the header.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let bad = |line: usize, problem: String| IdentifyError::Recording {
            path: path.to_path_buf(),
            line,
            problem,
        };
        let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim_end_matches('\r')));
        let (_, header) =
            lines.next().ok_or_else(|| bad(1, "the file is empty: expected a header line".into()))?;
        let fields: Vec<&str> = header.split(',').map(str::trim).collect();
        // Column index per known name.
        let mut index: [Option<usize>; KNOWN_COLUMNS.len()] = [None; KNOWN_COLUMNS.len()];
        for (col, field) in fields.iter().enumerate() {
            for (k, (name, unit)) in KNOWN_COLUMNS.iter().enumerate() {
                let Some(rest) = field.strip_prefix(name).and_then(|r| r.strip_prefix('_')) else { continue };
                if rest == *unit {
                    if index[k].is_some() {
                        return Err(bad(1, format!("column `{field}` appears twice")));
                    }
                    index[k] = Some(col);
                } else if !KNOWN_COLUMNS.iter().any(|(n, u)| *field == format!("{n}_{u}")) {
                    return Err(bad(
                        1,
                        format!(
                            "column {} `{field}` is in unit `{rest}`, but {name} must be in {unit} \
                             (header `{name}_{unit}`): convert the recording to SI units",
                            col + 1
                        ),
                    ));
                }
            }
        }
        for name in REQUIRED {
            let k = KNOWN_COLUMNS.iter().position(|(n, _)| *n == name).expect("required columns are known");
            if index[k].is_none() {
                return Err(bad(
                    1,
                    format!(
                        "missing column `{name}_{}` (header has: {}); required are time_s, base_m, tip_m",
                        KNOWN_COLUMNS[k].1, header
                    ),
                ));
            }
        }
        let mut data: Vec<Vec<f64>> = vec![Vec::new(); KNOWN_COLUMNS.len()];
        let mut rows = 0usize;
        let mut last_time = f64::NEG_INFINITY;
        for (line_no, line) in lines {
            if line.trim().is_empty() {
                continue;
            }
            let values: Vec<&str> = line.split(',').collect();
            if values.len() != fields.len() {
                return Err(bad(
                    line_no,
                    format!("{} fields, but the header has {}", values.len(), fields.len()),
                ));
            }
            for (k, col) in index.iter().enumerate() {
                let Some(col) = *col else { continue };
                let raw = values[col].trim();
                let header_name = format!("{}_{}", KNOWN_COLUMNS[k].0, KNOWN_COLUMNS[k].1);
                let v: f64 = raw.parse().map_err(|_| {
                    if raw.is_empty() {
                        bad(line_no, format!("`{header_name}` is empty (a missing sample, NaN): the analyses need every sample"))
                    } else {
                        bad(line_no, format!("`{header_name}` = `{raw}` is not a number"))
                    }
                })?;
                if !v.is_finite() {
                    return Err(bad(
                        line_no,
                        format!("`{header_name}` = `{raw}` is not finite (NaN or infinite)"),
                    ));
                }
                let (limit, why) = VALUE_LIMITS[k];
                if v.abs() > limit {
                    return Err(bad(
                        line_no,
                        format!(
                            "`{header_name}` = {} is out of range (|value| ≤ {limit:e} {}: {why})",
                            crate::profile::validate::display_number(v),
                            KNOWN_COLUMNS[k].1
                        ),
                    ));
                }
                if k == 0 {
                    if v <= last_time {
                        return Err(bad(
                            line_no,
                            format!(
                                "time {v} s is not after the previous row's {last_time} s: time must increase strictly"
                            ),
                        ));
                    }
                    last_time = v;
                }
                data[k].push(v);
            }
            rows += 1;
        }
        if rows < MIN_ROWS {
            return Err(bad(
                rows + 1,
                format!("only {rows} data rows: a recording needs at least {MIN_ROWS}"),
            ));
        }
        let mut it = data.into_iter();
        let mut next = || it.next().unwrap_or_default();
        let (time_s, base_m, tip_m, relative) = (next(), next(), next(), next());
        let relative_tip_m = if relative.is_empty() {
            tip_m.iter().zip(&base_m).map(|(t, b)| t - b).collect()
        } else {
            relative
        };
        Ok(Recording {
            path: path.to_path_buf(),
            time_s,
            base_m,
            tip_m,
            relative_tip_m,
            sensor_true_v: next(),
            sensor0_read_v: next(),
            sensor1_read_v: next(),
            actuator0_cmd_v: next(),
            actuator1_cmd_v: next(),
        })
    }

    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// Duration from the first to the last sample, s.
    pub fn duration_s(&self) -> f64 {
        match (self.time_s.first(), self.time_s.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }

    /// The sensor voltage as `signal` says, or an error naming the missing column.
    pub fn sensor_v(&self, signal: SensorSignal) -> Result<Vec<f64>, IdentifyError> {
        let missing = |col: &str| IdentifyError::Recording {
            path: self.path.clone(),
            line: 1,
            problem: format!("missing column `{col}`: the sensor voltage is needed for this estimate"),
        };
        match signal {
            SensorSignal::True if self.sensor_true_v.is_empty() => Err(missing("sensor_true_V")),
            SensorSignal::True => Ok(self.sensor_true_v.clone()),
            _ if self.sensor0_read_v.is_empty() => Err(missing("sensor0_read_V")),
            _ if self.sensor1_read_v.is_empty() => Err(missing("sensor1_read_V")),
            SensorSignal::ReadDifference => {
                Ok(self.sensor0_read_v.iter().zip(&self.sensor1_read_v).map(|(a, b)| a - b).collect())
            }
            SensorSignal::ReadHalfDifference => {
                Ok(self.sensor0_read_v.iter().zip(&self.sensor1_read_v).map(|(a, b)| (a - b) / 2.0).collect())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "time_s,base_m,tip_m,relative_tip_m,sensor_true_V,sensor0_read_V,sensor1_read_V,actuator0_cmd_V,actuator1_cmd_V";

    fn rows(n: usize) -> String {
        let mut s = String::from(HEADER);
        for i in 0..n {
            let t = i as f64 * 0.01;
            s.push_str(&format!("\n{t},{},{},{},0.5,0.5,-0.5,0,0", 0.001 * t, 0.003 * t, 0.002 * t));
        }
        s
    }

    /// `rows(20)` with field `col` of line `line` (1-based, header = 1) replaced.
    fn edit_field(line: usize, col: usize, value: &str) -> String {
        let mut lines: Vec<String> = rows(20).lines().map(String::from).collect();
        let mut fields: Vec<String> = lines[line - 1].split(',').map(String::from).collect();
        fields[col] = value.to_string();
        lines[line - 1] = fields.join(",");
        lines.join("\n")
    }

    fn err(text: &str) -> String {
        Recording::parse(text, Path::new("rec.csv")).expect_err("must be refused").to_string()
    }

    #[test]
    fn reads_the_programs_own_header() {
        let r = Recording::parse(&rows(20), Path::new("rec.csv")).expect("valid");
        assert_eq!(r.len(), 20);
        assert!((r.tip_m[10] - 0.003 * 0.1).abs() < 1e-15);
        assert_eq!(r.sensor_v(SensorSignal::ReadDifference).expect("sensor"), vec![1.0; 20]);
        assert_eq!(r.sensor_v(SensorSignal::ReadHalfDifference).expect("sensor"), vec![0.5; 20]);
    }

    #[test]
    fn minimal_columns_in_any_order_and_relative_tip_derived() {
        let mut s = String::from("tip_m,extra_thing,time_s,base_m");
        for i in 0..16 {
            // Millimetres, in metres: within the columns' ranges.
            s.push_str(&format!("\n{},7,{},{}", 3e-3 * i as f64, i as f64, 1e-3 * i as f64));
        }
        let r = Recording::parse(&s, Path::new("x.csv")).expect("valid");
        assert!((r.relative_tip_m[5] - 0.010).abs() < 1e-15, "{}", r.relative_tip_m[5]);
        assert!(r.sensor_v(SensorSignal::True).is_err());
    }

    #[test]
    fn bad_recordings_name_file_line_and_problem() {
        let e = err(&rows(20).replacen("tip_m,", "tipx_m,", 1));
        assert!(e.starts_with("rec.csv:1:") && e.contains("missing column `tip_m`"), "{e}");
        let e = err(&rows(20).replacen("tip_m,", "tip_mm,", 1));
        assert!(e.starts_with("rec.csv:1:") && e.contains("unit `mm`"), "{e}");
        let e = err(&rows(10));
        assert!(e.contains("only 10 data rows"), "{e}");
        // Line 5 holds the 4th data row (t = 0.03).
        let e = err(&edit_field(5, 0, "0.03x"));
        assert!(e.starts_with("rec.csv:5:") && e.contains("not a number"), "{e}");
        let e = err(&edit_field(5, 2, "NaN"));
        assert!(e.starts_with("rec.csv:5:") && e.contains("not finite"), "{e}");
        let e = err(&edit_field(5, 0, "0.01"));
        assert!(e.starts_with("rec.csv:5:") && e.contains("increase strictly"), "{e}");
        let e = err(&edit_field(5, 1, ""));
        assert!(e.starts_with("rec.csv:5:") && e.contains("empty"), "{e}");
        let mut lines: Vec<String> = rows(20).lines().map(String::from).collect();
        lines[3].push_str(",9");
        let e = err(&lines.join("\n"));
        assert!(e.starts_with("rec.csv:4:") && e.contains("10 fields"), "{e}");
        assert!(err("").contains("empty"));
    }
}
