//! Files the TUI writes: recordings of the live data (CSV in the headless
//! format: the same columns and units, [`crate::headless::cases::CSV_COLUMNS`],
//! through the same writer) and the run log (JSON lines, one per measurement
//! result). Every file is created new: an existing file is never opened for
//! writing, the name gets a `-2`, `-3`… instead.

use std::fs::{File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use serde::Serialize;

use crate::control::Frame;
use crate::headless::cases::CSV_COLUMNS;
use crate::report::CsvWriter;

/// A recording is flushed at least this often.
pub const FLUSH_EVERY: Duration = Duration::from_secs(1);

/// `stem.ext` in `dir`, or `stem-2.ext`, `stem-3.ext`… : the first name not
/// taken, created with `create_new` (so no existing file is ever opened).
pub fn create_new(dir: &Path, stem: &str, ext: &str) -> io::Result<(File, PathBuf)> {
    for n in 1..1000 {
        let name = if n == 1 { format!("{stem}.{ext}") } else { format!("{stem}-{n}.{ext}") };
        let path = dir.join(name);
        match OpenOptions::new().write(true).create_new(true).open(&path) {
            Ok(f) => return Ok((f, path)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(io::Error::new(e.kind(), format!("{}: {e}", path.display()))),
        }
    }
    Err(io::Error::new(io::ErrorKind::AlreadyExists, format!("{stem}.{ext}: 999 files of that name exist")))
}

/// Seconds since the Unix epoch as `YYYYMMDDTHHMMSSZ` (UTC).
pub fn utc_stamp(t: SystemTime) -> String {
    let s = t.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let (days, rem) = (s / 86_400, s % 86_400);
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}{m:02}{d:02}T{:02}{:02}{:02}Z", rem / 3600, rem / 60 % 60, rem % 60)
}

/// The live data into a CSV, one row per frame the UI gets.
pub struct Recorder {
    csv: CsvWriter<BufWriter<File>>,
    path: PathBuf,
    last_flush: Instant,
    rows: u64,
}

impl Recorder {
    pub fn create(dir: &Path, profile: &str, now: SystemTime) -> io::Result<Self> {
        let (file, path) = create_new(dir, &format!("avc-{profile}-{}", utc_stamp(now)), "csv")?;
        let csv = CsvWriter::from_writer(BufWriter::new(file), &CSV_COLUMNS, &path)?;
        Ok(Self { csv, path, last_flush: Instant::now(), rows: 0 })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// One frame as a headless row: truth columns empty (NaN) on a real bench.
    pub fn push(&mut self, f: &Frame) -> io::Result<()> {
        let nan = f64::NAN;
        let (base, tip, s) = f.truth.map_or((nan, nan, nan), |t| (t.base_m, t.tip_m, t.sensor_v));
        let row = [
            f.time_s,
            base,
            tip,
            tip - base,
            s,
            f.sensor_v[0],
            f.sensor_v[1],
            f.actuator_v[0],
            f.actuator_v[1],
        ];
        self.rows += 1;
        self.csv.write_row(&row)
    }

    /// Flush when the last flush is `FLUSH_EVERY` old; the file's size.
    pub fn flush_if_due(&mut self, now: Instant) -> io::Result<Option<u64>> {
        if now.duration_since(self.last_flush) < FLUSH_EVERY {
            return Ok(None);
        }
        self.flush().map(Some)
    }

    pub fn flush(&mut self) -> io::Result<u64> {
        self.csv.flush()?;
        self.last_flush = Instant::now();
        Ok(std::fs::metadata(&self.path)?.len())
    }

    pub fn finish(self) -> io::Result<u64> {
        let path = self.path.clone();
        self.csv.finish()?;
        Ok(std::fs::metadata(path)?.len())
    }
}

/// One line of the run log.
#[derive(Debug, Serialize)]
pub struct LogLine<'a> {
    /// Wall time, UTC.
    pub utc: String,
    pub profile: &'a str,
    pub backend: &'a str,
    pub simulated: bool,
    /// Where the control thread ran: its CPU, `any`, or `not pinned: …`.
    pub loop_cpu: String,
    #[serde(flatten)]
    pub entry: &'a super::measure::HistoryEntry,
}

/// JSON lines, flushed after each.
pub struct RunLog {
    out: File,
    path: PathBuf,
}

impl RunLog {
    pub fn create(dir: &Path, profile: &str, now: SystemTime) -> io::Result<Self> {
        let (out, path) = create_new(dir, &format!("avc-{profile}-{}-runlog", utc_stamp(now)), "jsonl")?;
        Ok(Self { out, path })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn append(&mut self, line: &LogLine<'_>) -> io::Result<()> {
        let mut s = serde_json::to_string(line).map_err(io::Error::other)?;
        s.push('\n');
        self.out.write_all(s.as_bytes())?;
        self.out.flush()
    }
}

/// The files of a TUI session: the recording (if one runs) and the run log.
/// The run loop (and the test harness) hand it the effects, frames and ticks.
pub struct Files {
    dir: PathBuf,
    recorder: Option<Recorder>,
    run_log: Option<RunLog>,
    /// History entries already in the run log.
    logged: usize,
}

impl Files {
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Self { dir: dir.into(), recorder: None, run_log: None, logged: 0 }
    }

    /// `StartRecording` / `StopRecording`; other effects are not for files.
    pub fn on_effect(&mut self, e: super::Effect, app: &mut super::App) {
        match e {
            super::Effect::StartRecording if self.recorder.is_none() => {
                match Recorder::create(&self.dir, &app.config.profile, SystemTime::now()) {
                    Ok(r) => {
                        let path = r.path().display().to_string();
                        app.info(format!("recording to {path} (R stops)"));
                        app.recording = Some(super::app::RecordingStatus { path, bytes: 0, rows: 0 });
                        self.recorder = Some(r);
                    }
                    Err(e) => app.error(format!("cannot start the recording: {e}")),
                }
            }
            super::Effect::StopRecording => self.stop_recording(app),
            _ => {}
        }
    }

    pub fn stop_recording(&mut self, app: &mut super::App) {
        if let Some(r) = self.recorder.take() {
            let path = r.path().display().to_string();
            let rows = r.rows();
            match r.finish() {
                Ok(bytes) => app.info(format!("recording stopped: {path}, {rows} rows, {bytes} bytes")),
                Err(e) => app.error(format!("recording {path}: {e}")),
            }
        }
        app.recording = None;
    }

    pub fn on_frame(&mut self, f: &Frame, app: &mut super::App) {
        let Some(r) = self.recorder.as_mut() else { return };
        if let Err(e) = r.push(f) {
            app.error(format!("recording stopped on a write error: {e}"));
            self.recorder = None;
            app.recording = None;
            return;
        }
        if let Some(s) = app.recording.as_mut() {
            s.rows = r.rows();
        }
    }

    /// Flush a recording that is due (at least once a second) and log new results.
    pub fn tick(&mut self, app: &mut super::App, now: Instant) {
        if let Some(r) = self.recorder.as_mut() {
            match r.flush_if_due(now) {
                Ok(Some(bytes)) => {
                    if let Some(s) = app.recording.as_mut() {
                        s.bytes = bytes;
                    }
                }
                Ok(None) => {}
                Err(e) => {
                    app.error(format!("recording stopped on a write error: {e}"));
                    self.recorder = None;
                    app.recording = None;
                }
            }
        }
        self.log_results(app);
    }

    /// Append the history entries not yet in the run log (created on the first).
    pub fn log_results(&mut self, app: &mut super::App) {
        while self.logged < app.history.len() {
            if self.run_log.is_none() {
                match RunLog::create(&self.dir, &app.config.profile, SystemTime::now()) {
                    Ok(l) => {
                        app.run_log = Some(l.path().display().to_string());
                        self.run_log = Some(l);
                    }
                    Err(e) => {
                        app.error(format!("cannot create the run log: {e}"));
                        self.logged = app.history.len();
                        return;
                    }
                }
            }
            let entry = &app.history[self.logged];
            let line = LogLine {
                utc: utc_stamp(SystemTime::now()),
                profile: &app.config.profile,
                backend: &app.config.backend,
                simulated: app.config.simulated,
                loop_cpu: app.config.loop_cpu.to_string(),
                entry,
            };
            let written = self.run_log.as_mut().map(|l| l.append(&line));
            self.logged += 1;
            if let Some(Err(e)) = written {
                app.error(format!("run log: {e}"));
            }
        }
    }

    /// At the end: the recording finished, every result logged.
    pub fn finish(&mut self, app: &mut super::App) {
        self.stop_recording(app);
        self.log_results(app);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_stamps() {
        // 2026-12-15 00:29:24 UTC = 1797294564 s (date -u -d @1797294564).
        assert_eq!(utc_stamp(UNIX_EPOCH + Duration::from_secs(1_797_294_564)), "20261215T002924Z");
        assert_eq!(utc_stamp(UNIX_EPOCH), "19700101T000000Z");
        // 2000-02-29 12:00:00 = 951825600.
        assert_eq!(utc_stamp(UNIX_EPOCH + Duration::from_secs(951_825_600)), "20000229T120000Z");
    }
}
