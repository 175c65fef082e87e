//! Atomic output: results are either all there or not there at all.
//!
//! A rename within one directory is atomic on POSIX file systems, so
//! everything is written under a temporary sibling name and renamed into
//! place at the end. Files are fsynced before the rename and the parent
//! directory after it: on a Raspberry Pi's SD card a power cut is a real way
//! to end a run, and without the syncs the rename can reach the card before
//! the data does.
//!
//! [`OutputDir`] replaces an existing directory only on `commit()`: the old
//! one is renamed aside, the new one renamed in, then the old one deleted.
//! Between those two renames the path briefly does not exist; it never holds a
//! mixture of old and new files. A process killed with SIGKILL leaves its
//! `NAME.tmp-<pid>-<n>` sibling behind (Drop cannot run); such leftovers are
//! safe to delete.

use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use super::ReportError;

/// Distinguishes temporaries made by several threads of one process.
static COUNTER: AtomicU64 = AtomicU64::new(0);

/// A directory that appears at its final path only on [`OutputDir::commit`].
///
/// Write files into [`OutputDir::path`] (the temporary directory). Dropping
/// without committing deletes the temporary directory and leaves any existing
/// directory at the final path untouched.
#[derive(Debug)]
pub struct OutputDir {
    final_path: PathBuf,
    tmp: PathBuf,
    committed: bool,
}

impl OutputDir {
    /// Creates the temporary sibling `DIR.tmp-<pid>-<n>` of `dir`, making the
    /// parent directories if needed. `dir` itself is not touched yet.
    pub fn create(dir: impl AsRef<Path>) -> Result<OutputDir, ReportError> {
        let final_path = dir.as_ref().to_path_buf();
        if final_path.exists() && !final_path.is_dir() {
            return Err(ReportError::NotADirectory { path: final_path });
        }
        let parent = parent_of(&final_path)?;
        fs::create_dir_all(&parent)
            .map_err(|e| ReportError::io("create the parent directory", &parent, e))?;
        loop {
            let tmp = sibling(&final_path, "tmp")?;
            match fs::create_dir(&tmp) {
                Ok(()) => return Ok(OutputDir { final_path, tmp, committed: false }),
                // A leftover from an earlier process with our pid: take the next number.
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(ReportError::io("create the temporary output directory", &tmp, e)),
            }
        }
    }

    /// The temporary directory to write into until `commit()`.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// Where the directory will be after `commit()`.
    pub fn final_path(&self) -> &Path {
        &self.final_path
    }

    /// `name` inside the temporary directory.
    pub fn join(&self, name: impl AsRef<Path>) -> PathBuf {
        self.tmp.join(name)
    }

    /// Writes a whole file into the temporary directory.
    pub fn write(&self, name: impl AsRef<Path>, bytes: impl AsRef<[u8]>) -> Result<(), ReportError> {
        let path = self.join(name);
        fs::write(&path, bytes).map_err(|e| ReportError::io("write", &path, e))
    }

    /// Syncs the files and renames the temporary directory to the final path,
    /// replacing an existing directory there. Returns the final path.
    pub fn commit(mut self) -> Result<PathBuf, ReportError> {
        sync_tree(&self.tmp)?;
        if self.final_path.exists() {
            if !self.final_path.is_dir() {
                return Err(ReportError::NotADirectory { path: self.final_path.clone() });
            }
            let old = sibling(&self.final_path, "old")?;
            fs::rename(&self.final_path, &old).map_err(|e| {
                ReportError::io("move the previous output directory aside", &self.final_path, e)
            })?;
            if let Err(e) = fs::rename(&self.tmp, &self.final_path) {
                // Put the previous results back rather than leave nothing.
                let _ = fs::rename(&old, &self.final_path);
                return Err(ReportError::io(
                    "rename the new output directory into place",
                    &self.final_path,
                    e,
                ));
            }
            self.committed = true;
            fs::remove_dir_all(&old)
                .map_err(|e| ReportError::io("remove the previous output directory", &old, e))?;
        } else {
            fs::rename(&self.tmp, &self.final_path).map_err(|e| {
                ReportError::io("rename the new output directory into place", &self.final_path, e)
            })?;
            self.committed = true;
        }
        sync_parent(&self.final_path);
        Ok(self.final_path.clone())
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        if !self.committed {
            // Nothing useful to do with an error while unwinding or abandoning.
            let _ = fs::remove_dir_all(&self.tmp);
        }
    }
}

/// Writes `bytes` to `path` atomically: a temporary sibling is written,
/// fsynced and renamed over `path`. Readers see the old file or the new one.
pub fn write_atomic(path: impl AsRef<Path>, bytes: impl AsRef<[u8]>) -> Result<(), ReportError> {
    let path = path.as_ref();
    if path.is_dir() {
        return Err(ReportError::io(
            "replace",
            path,
            std::io::Error::new(std::io::ErrorKind::InvalidInput, "it is a directory, not a file"),
        ));
    }
    let tmp = sibling(path, "tmp")?;
    let result = (|| {
        let mut file =
            File::create(&tmp).map_err(|e| ReportError::io("create the temporary file", &tmp, e))?;
        file.write_all(bytes.as_ref()).map_err(|e| ReportError::io("write the temporary file", &tmp, e))?;
        file.sync_all().map_err(|e| ReportError::io("sync the temporary file", &tmp, e))?;
        fs::rename(&tmp, path).map_err(|e| ReportError::io("rename the file into place", path, e))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    } else {
        sync_parent(path);
    }
    result
}

/// `path`'s parent, with "" (a bare relative name) meaning ".".
fn parent_of(path: &Path) -> Result<PathBuf, ReportError> {
    if path.file_name().is_none() {
        return Err(ReportError::BadPath { path: path.to_path_buf() });
    }
    Ok(match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    })
}

/// `NAME.<tag>-<pid>-<n>` beside `path`.
fn sibling(path: &Path, tag: &str) -> Result<PathBuf, ReportError> {
    let name = path.file_name().ok_or_else(|| ReportError::BadPath { path: path.to_path_buf() })?;
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let mut sibling_name = name.to_os_string();
    sibling_name.push(format!(".{tag}-{}-{n}", std::process::id()));
    Ok(path.with_file_name(sibling_name))
}

/// fsyncs every file under `dir` and the directories themselves.
fn sync_tree(dir: &Path) -> Result<(), ReportError> {
    let entries = fs::read_dir(dir).map_err(|e| ReportError::io("list the output directory", dir, e))?;
    for entry in entries {
        let entry = entry.map_err(|e| ReportError::io("list the output directory", dir, e))?;
        let path = entry.path();
        let kind = entry.file_type().map_err(|e| ReportError::io("inspect", &path, e))?;
        if kind.is_dir() {
            sync_tree(&path)?;
        } else if kind.is_file() {
            File::open(&path).and_then(|f| f.sync_all()).map_err(|e| ReportError::io("sync", &path, e))?;
        }
    }
    sync_dir(dir);
    Ok(())
}

fn sync_parent(path: &Path) {
    if let Ok(parent) = parent_of(path) {
        sync_dir(&parent);
    }
}

/// Best effort: directories cannot be opened for syncing on every platform.
fn sync_dir(dir: &Path) {
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}
