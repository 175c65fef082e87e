//! Output writers for headless runs: SVG plots, streaming CSV, atomic files
//! and directories, plain-text tables.
//!
//! Everything here is written by hand on `std` alone, so the binary stays
//! small enough for a Raspberry Pi:
//!
//! - [`atomic`]: a run's results appear all at once or not at all
//!   ([`OutputDir`], [`write_atomic`]); a crash or Ctrl-C never leaves a
//!   half-written `summary.json` beside an old CSV, and nothing this program
//!   did not write is replaced or deleted ([`OutputDir`]'s marker,
//!   [`write_own_file`]).
//! - [`csv`]: [`CsvWriter`] streams rows through a buffer (memory does not grow
//!   with run length); the header carries units (`time_s,tip_m`).
//! - [`svg`] and [`ticks`]: [`LinePlot`] renders time series, FRFs (log axes)
//!   and markers with error bars (settling time vs Kp) as 800×500 SVG;
//!   [`Figure`] stacks plots as panels with aligned x axes.
//! - [`dots`]: [`DotChart`], one row per item (a published figure) with a
//!   marker at its value against a reference line at 0.
//! - [`decimate`]: min/max decimation per column ([`Decimator`], streaming in
//!   fixed memory, and [`decimate_sorted`] for slices), shared by the plots,
//!   the headless traces and the TUI's scope.
//! - [`table`]: [`Table`] for the summary printed to stdout.
//! - [`json`]: pretty JSON without negative zeros, for every JSON the program writes.

pub mod atomic;
pub mod csv;
pub mod decimate;
pub mod dots;
mod draw;
mod geom;
pub mod json;
mod legend;
pub mod svg;
pub mod table;
pub mod ticks;
mod xml;

use std::io;
use std::path::PathBuf;

pub use atomic::{
    check_distinct, check_not_input, sync_soon, write_atomic, write_own_file, FilesDir, Made, NewFile,
    OutputDir, OutputFile, OwnMark, MARKER_FILE, PREVIOUS_SUFFIX, SIGNATURE,
};
pub use csv::{Column, CsvWriter};
pub use decimate::{decimate_sorted, Decimator};
pub use dots::{DotChart, DotGroup, DotRow};
pub use svg::{
    Colour, Figure, LegendPlace, LinePlot, MarkerShape, Series, Span, Style, VerticalMarker, OKABE_ITO,
};
pub use table::{Align, Table};

/// Errors of the output writers.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A file-system operation failed.
    /// (The OS error is part of the message and not a `source`: a chain
    /// printed whole would say it twice.)
    #[error("could not {action} `{path}`: {error}{hint}", hint = io_hint(error))]
    Io {
        /// What was being done, e.g. "create the temporary output directory".
        action: &'static str,
        path: PathBuf,
        error: io::Error,
    },
    /// An output path that cannot be used, found before any work: a name
    /// too long, a parent that is not a writable directory, two outputs that
    /// are one file, an input that would be overwritten.
    #[error("`{path}` cannot be used: {why}")]
    Unusable { path: PathBuf, why: String },
    /// The output path exists but is a file, so a directory cannot replace it.
    #[error("`{path}` exists and is not a directory; choose another output directory or remove that file")]
    NotADirectory { path: PathBuf },
    /// The output path holds something this program did not write (or that
    /// changed since), which it will neither replace nor delete.
    #[error("`{path}` is left as it is: {why}; {fix}")]
    NotOurs { path: PathBuf, why: String, fix: String },
    /// The output path has no last component to name a sibling after.
    #[error("output path `{path}` has no final name; give a directory or file name such as `results/run1`")]
    BadPath { path: PathBuf },
    /// A plot's description is inconsistent.
    #[error("plot \"{plot}\": {problem}")]
    Plot { plot: String, problem: String },
}

impl ReportError {
    pub(crate) fn io(action: &'static str, path: impl Into<PathBuf>, source: io::Error) -> Self {
        ReportError::Io { action, path: path.into(), error: source }
    }

    /// Whether this is an output that cannot be used at all — refused, or
    /// failing for a reason the user must fix in the path (permissions, a
    /// read-only file system, a name too long, a missing or non-directory
    /// parent) — rather than a failure while writing (a full disk, an I/O
    /// error). The first is bad input (exit 2), the second exit 1.
    pub fn is_unusable_output(&self) -> bool {
        match self {
            ReportError::NotADirectory { .. }
            | ReportError::NotOurs { .. }
            | ReportError::BadPath { .. }
            | ReportError::Unusable { .. } => true,
            ReportError::Io { error, .. } => {
                // EPERM, ENOENT, EACCES, ENOTDIR, EISDIR, EROFS, ENAMETOOLONG, ELOOP.
                matches!(error.raw_os_error(), Some(1 | 2 | 13 | 20 | 21 | 30 | 36 | 40))
                    || error.kind() == io::ErrorKind::PermissionDenied
            }
            ReportError::Plot { .. } => false,
        }
    }
}

/// The likely fix for common I/O failures, appended to the message.
fn io_hint(e: &io::Error) -> &'static str {
    // ENOSPC and EROFS by number: their ErrorKinds need Rust 1.83, above our MSRV.
    #[cfg(unix)]
    match e.raw_os_error() {
        Some(28) => return " (the disk is full: free some space)",
        Some(30) => return " (the file system is read-only: choose an output directory elsewhere)",
        _ => {}
    }
    match e.kind() {
        io::ErrorKind::PermissionDenied => " (check the permissions of the output directory)",
        io::ErrorKind::NotFound => " (check that the parent directory exists)",
        _ => "",
    }
}
