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
    sync_soon, write_atomic, write_own_file, OutputDir, MARKER_FILE, PREVIOUS_SUFFIX, SIGNATURE,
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
    #[error("could not {action} `{path}`: {source}{hint}", hint = io_hint(source))]
    Io {
        /// What was being done, e.g. "create the temporary output directory".
        action: &'static str,
        path: PathBuf,
        #[source]
        source: io::Error,
    },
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
        ReportError::Io { action, path: path.into(), source }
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
