//! Atomic output that never destroys what it did not write.
//!
//! A rename within one directory is atomic on POSIX file systems, so a run's
//! results are written under a temporary sibling `DIR.tmp-<pid>-<n>` and
//! renamed into place at the end. Files are fsynced before the rename and the
//! parent directory after it: on a Raspberry Pi's SD card a power cut is a real
//! way to end a run, and without the syncs the rename can reach the card
//! before the data does.
//!
//! Every directory [`OutputDir`] writes carries a marker file,
//! [`MARKER_FILE`], naming the program, its version, the run and (once the
//! run is complete) every file written with its size and modification time.
//! That marker is the only licence to replace or delete anything:
//!
//! - `DIR` absent or empty: the result is renamed into its place.
//! - `DIR` an earlier result (a complete marker, and nothing in it but the
//!   files that marker lists, unchanged): on commit the earlier result is
//!   kept beside as `DIR.previous` (a result already there, itself verified
//!   the same way, is deleted file by file). A re-run never loses the last
//!   result, and at most two are kept.
//! - Anything else (a user's files, a symbolic link, a file, the current
//!   directory, a `DIR.previous` that is not an earlier result) is refused
//!   by [`OutputDir::create`], before anything is written.
//!
//! A process killed with SIGKILL leaves its temporary sibling behind (Drop
//! cannot run). The next [`OutputDir::create`] into the same place removes
//! such leftovers: a directory named `DIR.tmp-<pid>-<n>` holding this
//! program's marker, whose process is no longer running. Nothing without the
//! marker is ever removed.

use std::fs::{self, File};
use std::io::{Read, Write};
use std::path::{Component, Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};

use super::ReportError;

/// The marker file inside every directory [`OutputDir`] writes.
pub const MARKER_FILE: &str = ".avc-tui-result";

/// Suffix of the earlier result kept beside a replaced one.
pub const PREVIOUS_SUFFIX: &str = ".previous";

/// The first line of the marker, and of every single file [`write_own_file`]
/// writes: what a later run looks for before replacing anything.
pub const SIGNATURE: &str = concat!("# written by ", env!("CARGO_PKG_NAME"));

const PROGRAM: &str = env!("CARGO_PKG_NAME");

/// Distinguishes temporaries made by several threads of one process.
static COUNTER: AtomicU64 = AtomicU64::new(0);

/// The marker's contents (TOML after two comment lines).
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Marker {
    program: String,
    version: String,
    /// "writing" while the run goes on, "complete" once committed.
    state: String,
    /// What the caller says the directory holds (e.g. the profile).
    note: String,
    started_unix_s: u64,
    pid: u32,
    /// Which process `pid` was (Linux: boot id and start time), so that a
    /// reused pid is not taken for the writer still running.
    process: Option<String>,
    #[serde(default)]
    files: Vec<FileEntry>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct FileEntry {
    name: String,
    bytes: u64,
    /// Modification time as `seconds.nanoseconds` since the Unix epoch.
    modified: String,
}

/// What is at the output path when a run starts.
#[derive(Debug)]
enum Existing {
    Nothing,
    Empty,
    /// An earlier result, with the files its marker lists.
    Result(Vec<FileEntry>),
}

/// A directory that appears at its final path only on [`OutputDir::commit`].
///
/// Write files into [`OutputDir::path`] (the temporary directory). Dropping
/// without committing deletes the temporary directory and leaves any existing
/// directory at the final path untouched.
#[derive(Debug)]
pub struct OutputDir {
    final_path: PathBuf,
    previous: PathBuf,
    tmp: PathBuf,
    marker: Marker,
    committed: bool,
    removed_leftovers: Vec<PathBuf>,
    /// Parent directories `create` made, deepest first: removed again (if
    /// still empty) when the run is abandoned.
    made_parents: Vec<PathBuf>,
}

impl OutputDir {
    /// [`OutputDir::create_with`] with an empty note.
    pub fn create(dir: impl AsRef<Path>) -> Result<OutputDir, ReportError> {
        Self::create_with(dir, "")
    }

    /// Checks that `dir` may receive a result (see the module doc: absent,
    /// empty or an earlier result, with `DIR.previous` absent or an earlier
    /// result), removes leftovers of killed runs beside it and creates the
    /// temporary sibling `DIR.tmp-<pid>-<n>` with the marker inside, making
    /// the parent directories if needed. `dir` itself is not touched yet.
    /// `note` goes into the marker (say which profile the result is of).
    ///
    /// Every refusal happens here, before anything is written.
    pub fn create_with(dir: impl AsRef<Path>, note: &str) -> Result<OutputDir, ReportError> {
        let final_path = resolve(dir.as_ref())?;
        let parent = parent_of(&final_path)?;
        refuse_working_directory(&final_path)?;
        let previous = suffixed(&final_path, PREVIOUS_SUFFIX)?;
        // The longest sibling this run may make: the temporary directory.
        let longest_tmp = suffixed(&final_path, &format!(".tmp-{}-{}", u32::MAX, u64::MAX))?;
        for p in [dir.as_ref(), &final_path, &previous, &longest_tmp] {
            check_name_lengths(p)
                .map_err(|why| ReportError::Unusable { path: dir.as_ref().to_path_buf(), why })?;
        }
        if let Existing::Result(_) = existing(&final_path)? {
            existing(&previous).map_err(|e| in_the_way(&previous, &final_path, e))?;
        }
        let made_parents: Vec<PathBuf> =
            parent.ancestors().take_while(|p| p.symlink_metadata().is_err()).map(Path::to_path_buf).collect();
        fs::create_dir_all(&parent)
            .map_err(|e| ReportError::io("create the parent directory", &parent, e))?;
        let removed_leftovers = remove_leftovers(&final_path);
        let marker = Marker {
            program: PROGRAM.into(),
            version: env!("CARGO_PKG_VERSION").into(),
            state: "writing".into(),
            note: note.into(),
            started_unix_s: SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs()),
            pid: std::process::id(),
            process: process_token("self"),
            files: Vec::new(),
        };
        loop {
            let tmp = sibling(&final_path, "tmp")?;
            match fs::create_dir(&tmp) {
                Ok(()) => {
                    let out = OutputDir {
                        final_path,
                        previous,
                        tmp,
                        marker,
                        committed: false,
                        removed_leftovers,
                        made_parents,
                    };
                    // The marker goes in first, so that even a SIGKILLed run's
                    // leftover is recognisably ours.
                    out.write_marker()?;
                    return Ok(out);
                }
                // A leftover from an earlier process with our pid: take the next number.
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(e) => {
                    remove_empty(&made_parents);
                    return Err(ReportError::io("create the temporary output directory", &tmp, e));
                }
            }
        }
    }

    /// The temporary directory to write into until `commit()`.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// Where the directory will be after `commit()` (absolute, its parent
    /// resolved: `X/../X` and `X` are the same place).
    pub fn final_path(&self) -> &Path {
        &self.final_path
    }

    /// Where an earlier result at the final path is kept on `commit()`.
    pub fn previous_path(&self) -> &Path {
        &self.previous
    }

    /// Leftovers of killed runs that `create` removed beside the final path.
    pub fn removed_leftovers(&self) -> &[PathBuf] {
        &self.removed_leftovers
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

    fn write_marker(&self) -> Result<(), ReportError> {
        let path = self.tmp.join(MARKER_FILE);
        let body = toml::to_string(&self.marker).map_err(|e| {
            ReportError::io("write the result marker", &path, std::io::Error::other(e.to_string()))
        })?;
        let text = format!(
            "{SIGNATURE}: a result directory. {PROGRAM} replaces or removes it (and only it)\n\
             # on a later run into the same place, as long as it holds only the files listed here.\n{body}"
        );
        fs::write(&path, text).map_err(|e| ReportError::io("write the result marker", &path, e))
    }

    /// Completes the marker with the list of files, syncs them all and
    /// renames the temporary directory to the final path. An earlier result
    /// there is kept as `DIR.previous` (see the module doc). Returns the
    /// final path.
    pub fn commit(mut self) -> Result<PathBuf, ReportError> {
        self.marker.files = list_files(&self.tmp)?;
        self.marker.state = "complete".into();
        self.write_marker()?;
        // The files, the complete marker and the directory in one parallel
        // sync, all before the rename: a marker that says complete only ever
        // names the final path once everything it lists is on the device (a
        // crash before the rename leaves a leftover, removed by a later run).
        sync_tree(&self.tmp)?;
        // Check again: the run may have taken hours.
        match existing(&self.final_path)? {
            Existing::Nothing | Existing::Empty => {
                // Renaming a directory over an empty one is atomic.
                fs::rename(&self.tmp, &self.final_path).map_err(|e| {
                    ReportError::io("rename the new output directory into place", &self.final_path, e)
                })?;
            }
            Existing::Result(_) => {
                match existing(&self.previous).map_err(|e| in_the_way(&self.previous, &self.final_path, e))? {
                    Existing::Nothing => {}
                    Existing::Empty => remove_dir(&self.previous)?,
                    Existing::Result(files) => remove_result(&self.previous, &files)?,
                }
                fs::rename(&self.final_path, &self.previous)
                    .map_err(|e| ReportError::io("keep the earlier result aside", &self.final_path, e))?;
                if let Err(e) = fs::rename(&self.tmp, &self.final_path) {
                    // Put the earlier result back rather than leave nothing.
                    let _ = fs::rename(&self.previous, &self.final_path);
                    return Err(ReportError::io(
                        "rename the new output directory into place",
                        &self.final_path,
                        e,
                    ));
                }
            }
        }
        self.committed = true;
        sync_parent(&self.final_path);
        Ok(self.final_path.clone())
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        if !self.committed {
            // We made this directory and everything in it; nothing useful to
            // do with an error while unwinding or abandoning.
            let _ = fs::remove_dir_all(&self.tmp);
            remove_empty(&self.made_parents);
        }
    }
}

/// Removes the directories `made` (deepest first) as long as they are empty.
fn remove_empty(made: &[PathBuf]) {
    for dir in made {
        if fs::remove_dir(dir).is_err() {
            break;
        }
    }
}

/// Writes `bytes` to `path` atomically: a temporary sibling is written,
/// fsynced and renamed over `path`. Readers see the old file or the new one.
/// It replaces whatever file is at `path`: for files a user names, use
/// [`write_own_file`].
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

/// [`write_atomic`] for a file the user names: `bytes` must start with
/// [`SIGNATURE`], and an existing file at `path` is replaced only if it
/// starts with it too (an earlier output of this program); anything else is
/// refused with [`ReportError::NotOurs`] and left as it was.
pub fn write_own_file(path: impl AsRef<Path>, bytes: impl AsRef<[u8]>) -> Result<(), ReportError> {
    write_own_file_signed(path, bytes, SIGNATURE)
}

/// [`write_own_file`] for a format that cannot start with a `#` comment
/// (JSON): `signature` is the text every file of that kind starts with
/// (e.g. its first field), and an existing file is replaced only if it
/// starts with it too.
pub fn write_own_file_signed(
    path: impl AsRef<Path>,
    bytes: impl AsRef<[u8]>,
    signature: &str,
) -> Result<(), ReportError> {
    let path = path.as_ref();
    assert!(bytes.as_ref().starts_with(signature.as_bytes()), "the bytes must start with their signature");
    match path.symlink_metadata() {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(ReportError::io("inspect", path, e)),
        Ok(m) if m.file_type().is_symlink() => {
            return Err(not_ours(path, "it is a symbolic link", "give the path of a new file"))
        }
        Ok(m) if !m.is_file() => {
            return Err(not_ours(path, "it is not a regular file", "give the path of a new file"))
        }
        Ok(_) => {
            let mut head = Vec::new();
            File::open(path)
                .and_then(|f| f.take(signature.len() as u64).read_to_end(&mut head))
                .map_err(|e| ReportError::io("read", path, e))?;
            if head != signature.as_bytes() {
                let first = signature.lines().last().unwrap_or(signature).trim();
                return Err(not_ours(
                    path,
                    &format!(
                        "it exists and was not written by {PROGRAM} (it does not start with `{first} …`)"
                    ),
                    "give the path of a new file, or move that file away",
                ));
            }
        }
    }
    write_atomic(path, bytes)
}

/// How a single output file shows it was written by this program.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OwnMark {
    /// Its first line starts with [`SIGNATURE`] (profiles, CSVs).
    Signature,
    /// This text is in its first 200 bytes (an SVG, whose first line must
    /// be the XML declaration).
    Contains(&'static str),
}

impl OwnMark {
    fn found_in(self, head: &[u8]) -> bool {
        match self {
            OwnMark::Signature => head.starts_with(SIGNATURE.as_bytes()),
            OwnMark::Contains(mark) => String::from_utf8_lossy(&head[..head.len().min(200)]).contains(mark),
        }
    }

    fn what(self) -> String {
        match self {
            OwnMark::Signature => format!("its first line is not `{SIGNATURE} …`"),
            OwnMark::Contains(mark) => format!("it has no `{mark}` line"),
        }
    }
}

/// Longest file name a Linux file system takes, bytes (`NAME_MAX`).
pub const NAME_MAX_BYTES: usize = 255;
/// Longest path the kernel takes, bytes (`PATH_MAX` less its NUL).
pub const PATH_MAX_BYTES: usize = 4095;

/// A single output file a user names (a fitted profile, an SVG, a CSV),
/// checked before any work by [`OutputFile::check`] and written by
/// [`OutputFile::write`]: the same rules as a result directory
/// ([`OutputDir`]), for one file.
///
/// - The path: a name of at most [`NAME_MAX_BYTES`] per component and
///   [`PATH_MAX_BYTES`] in all; its nearest existing ancestor a directory
///   the program can create files in (missing parents are made when it is
///   written, as for `--out DIR`).
/// - What is there: nothing, or a regular file this program wrote
///   ([`OwnMark`]); and at `FILE.previous` nothing or such a file too.
/// - On writing, the new file is written atomically; with `keep_previous`
///   (a fitted profile, which may replace the very profile it was fitted
///   from) an earlier file of ours is first kept as `FILE.previous` (one
///   already there replaced), as a result directory keeps `DIR.previous`.
///   Plots and CSVs, made again from their inputs, are replaced.
///
/// [`check_distinct`] refuses two outputs that are one file, and an output
/// that is one of the inputs.
#[derive(Debug, Clone)]
pub struct OutputFile {
    flag: &'static str,
    given: PathBuf,
    resolved: PathBuf,
    previous: PathBuf,
    mark: OwnMark,
    keep_previous: bool,
}

impl OutputFile {
    /// Every check that can be made before the work (see the type's doc).
    /// `flag` names the option in messages (`--out`). Every error is a
    /// refusal ([`ReportError::is_unusable_output`]).
    pub fn check(
        flag: &'static str,
        path: impl AsRef<Path>,
        mark: OwnMark,
        keep_previous: bool,
    ) -> Result<OutputFile, ReportError> {
        let given = path.as_ref().to_path_buf();
        let unusable =
            |why: String| ReportError::Unusable { path: given.clone(), why: format!("{flag}: {why}") };
        check_name_lengths(&given).map_err(unusable)?;
        let resolved = resolve(&given)?;
        check_name_lengths(&resolved).map_err(unusable)?;
        let previous = suffixed(&resolved, PREVIOUS_SUFFIX)?;
        check_name_lengths(&previous).map_err(unusable)?;
        own_or_absent(&resolved, mark).map_err(|e| with_flag(flag, e))?;
        if keep_previous {
            own_or_absent(&previous, mark)
                .map_err(|e| in_the_way(&previous, &resolved, e))
                .map_err(|e| with_flag(flag, e))?;
        }
        let parent = parent_of(&resolved)?;
        writable_ancestor(&parent).map_err(unusable)?;
        Ok(OutputFile { flag, given, resolved, previous, mark, keep_previous })
    }

    /// The path as the user gave it.
    pub fn path(&self) -> &Path {
        &self.given
    }

    /// Where an earlier file of ours is kept when this one is written
    /// (with `keep_previous`).
    pub fn previous_path(&self) -> &Path {
        &self.previous
    }

    /// Makes the missing parents, keeps an earlier file of ours as
    /// `FILE.previous` and writes `bytes` atomically. What is there is
    /// checked again (the work may have taken minutes); a failure leaves the
    /// earlier file at its place.
    pub fn write(&self, bytes: impl AsRef<[u8]>) -> Result<(), ReportError> {
        let bytes = bytes.as_ref();
        debug_assert!(self.mark.found_in(bytes), "an output must carry its own mark");
        let parent = parent_of(&self.resolved)?;
        let made: Vec<PathBuf> =
            parent.ancestors().take_while(|p| p.symlink_metadata().is_err()).map(Path::to_path_buf).collect();
        fs::create_dir_all(&parent)
            .map_err(|e| ReportError::io("create the parent directory", &parent, e))?;
        let result = (|| {
            let here = own_or_absent(&self.resolved, self.mark).map_err(|e| with_flag(self.flag, e))?;
            if here && self.keep_previous {
                if own_or_absent(&self.previous, self.mark)
                    .map_err(|e| in_the_way(&self.previous, &self.resolved, e))?
                {
                    fs::remove_file(&self.previous)
                        .map_err(|e| ReportError::io("remove the file before last", &self.previous, e))?;
                }
                // A second name for the earlier file (a copy where links are
                // not supported): the rename below then replaces only its
                // first name, atomically.
                if fs::hard_link(&self.resolved, &self.previous).is_err() {
                    fs::copy(&self.resolved, &self.previous)
                        .map_err(|e| ReportError::io("keep the earlier file aside", &self.previous, e))?;
                }
            }
            write_atomic(&self.resolved, bytes)
        })();
        if result.is_err() {
            remove_empty(&made);
        }
        result
    }
}

/// A file written as the work goes rather than once at its end (a log that
/// must be on disk while the program runs, should it be cut off: the TUI's
/// `--actuator-log`). It cannot be written atomically, so it is only ever
/// created new, never over anything: checked before any work
/// ([`NewFile::check`]: the path's lengths and its nearest existing ancestor
/// as for an [`OutputFile`], and nothing at all at the path), and created
/// ([`NewFile::create`]) only when the work is about to start, with a
/// [`Made`] that removes it again if the work never starts.
#[derive(Debug, Clone)]
pub struct NewFile {
    flag: &'static str,
    given: PathBuf,
    resolved: PathBuf,
}

impl NewFile {
    /// Every check that can be made before the work; every error is a
    /// refusal ([`ReportError::is_unusable_output`]).
    pub fn check(flag: &'static str, path: impl AsRef<Path>) -> Result<NewFile, ReportError> {
        let given = path.as_ref().to_path_buf();
        let unusable =
            |why: String| ReportError::Unusable { path: given.clone(), why: format!("{flag}: {why}") };
        check_name_lengths(&given).map_err(unusable)?;
        let resolved = resolve(&given)?;
        check_name_lengths(&resolved).map_err(unusable)?;
        if let Ok(meta) = resolved.symlink_metadata() {
            let what = if meta.file_type().is_symlink() {
                "a symbolic link"
            } else if meta.is_dir() {
                "a directory"
            } else {
                "a file"
            };
            return Err(not_ours(
                &given,
                &format!("{flag}: it exists ({what}), and this file is only ever created new"),
                "give the path of a new file, or move that one away",
            ));
        }
        writable_ancestor(&parent_of(&resolved)?).map_err(unusable)?;
        Ok(NewFile { flag, given, resolved })
    }

    /// The path as the user gave it.
    pub fn path(&self) -> &Path {
        &self.given
    }

    /// Makes the missing parents and creates the file new (refused if
    /// something appeared there since the check). The [`Made`] removes the
    /// file and those parents when dropped, unless kept.
    pub fn create(&self) -> Result<(File, Made), ReportError> {
        let parent = parent_of(&self.resolved)?;
        let mut made = Made::dirs(missing_ancestors(&parent));
        fs::create_dir_all(&parent)
            .map_err(|e| ReportError::io("create the parent directory", &parent, e))?;
        let file = fs::OpenOptions::new().write(true).create_new(true).open(&self.resolved).map_err(|e| {
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                not_ours(
                    &self.given,
                    &format!(
                        "{}: it appeared since the start, and this file is only ever created new",
                        self.flag
                    ),
                    "give the path of a new file",
                )
            } else {
                ReportError::io("create", &self.given, e)
            }
        })?;
        made.file = Some(self.resolved.clone());
        Ok((file, made))
    }
}

/// A directory that files are created in, each new, as the work goes (the
/// TUI's recordings and run log): checked before any work
/// ([`FilesDir::check`]: the path's lengths; an existing directory, or a
/// path whose nearest existing ancestor is a directory, that the program
/// can create files in), and made ([`FilesDir::create`]) only when the work
/// is about to start. Nothing in it is ever replaced: whoever writes there
/// creates new names.
#[derive(Debug, Clone)]
pub struct FilesDir {
    flag: &'static str,
    given: PathBuf,
    resolved: PathBuf,
}

impl FilesDir {
    /// Every check that can be made before the work; every error is a
    /// refusal ([`ReportError::is_unusable_output`]).
    pub fn check(flag: &'static str, dir: impl AsRef<Path>) -> Result<FilesDir, ReportError> {
        let given = dir.as_ref().to_path_buf();
        let unusable =
            |why: String| ReportError::Unusable { path: given.clone(), why: format!("{flag}: {why}") };
        check_name_lengths(&given).map_err(unusable)?;
        let resolved = resolve(&given)?;
        check_name_lengths(&resolved).map_err(unusable)?;
        // A link to a directory is a directory here: files are created in it.
        match fs::metadata(&resolved) {
            Ok(m) if m.is_dir() => writable_ancestor(&resolved).map_err(unusable)?,
            Ok(_) => return Err(unusable("it exists and is not a directory (give a directory)".into())),
            Err(_) => {
                writable_ancestor(&resolved).map_err(|why| unusable(format!("cannot create it: {why}")))?
            }
        }
        Ok(FilesDir { flag, given, resolved })
    }

    /// The path as the user gave it.
    pub fn path(&self) -> &Path {
        &self.given
    }

    /// Whether `file` is this directory itself (then it cannot be both).
    pub fn check_apart(&self, file: &NewFile) -> Result<(), ReportError> {
        if same_file(&self.resolved, &file.resolved) {
            return Err(ReportError::Unusable {
                path: file.given.clone(),
                why: format!("{} and {} name the same path: give each its own", self.flag, file.flag),
            });
        }
        Ok(())
    }

    /// Makes the directory and its missing parents (the last with `mode`
    /// when given, as the XDG rule asks of a state directory). The [`Made`]
    /// removes what was made, as long as it is empty, when dropped unless kept.
    pub fn create(&self, mode: Option<u32>) -> Result<Made, ReportError> {
        let made = Made::dirs(missing_ancestors(&self.resolved));
        let mut builder = fs::DirBuilder::new();
        builder.recursive(true);
        #[cfg(unix)]
        if let Some(mode) = mode {
            std::os::unix::fs::DirBuilderExt::mode(&mut builder, mode);
        }
        #[cfg(not(unix))]
        let _ = mode;
        builder
            .create(&self.resolved)
            .map_err(|e| ReportError::io("create the directory", &self.given, e))?;
        if !self.resolved.is_dir() {
            return Err(ReportError::NotADirectory { path: self.given.clone() });
        }
        Ok(made)
    }
}

/// `dir` and those of its ancestors that do not exist, deepest first.
fn missing_ancestors(dir: &Path) -> Vec<PathBuf> {
    dir.ancestors().take_while(|p| p.symlink_metadata().is_err()).map(Path::to_path_buf).collect()
}

/// What was made for outputs before the work started ([`NewFile::create`],
/// [`FilesDir::create`]): when dropped, the file is removed and then the
/// directories made (deepest first, as long as they are empty), unless
/// [`Made::keep`] was called once the work had begun. A start that fails
/// then leaves nothing behind.
#[derive(Debug, Default)]
#[must_use = "dropping it removes what was made"]
pub struct Made {
    file: Option<PathBuf>,
    dirs: Vec<PathBuf>,
    keep: bool,
}

impl Made {
    fn dirs(dirs: Vec<PathBuf>) -> Self {
        Self { file: None, dirs, keep: false }
    }

    /// The work has begun: keep everything.
    pub fn keep(&mut self) {
        self.keep = true;
    }

    /// One value for both (the file's removed first, then all the directories).
    pub fn and(mut self, mut other: Made) -> Made {
        let mut out = Made { file: self.file.take().or(other.file.take()), dirs: Vec::new(), keep: false };
        out.dirs.append(&mut self.dirs);
        out.dirs.append(&mut other.dirs);
        // Deepest first, whichever made them.
        out.dirs.sort_by_key(|d| std::cmp::Reverse(d.components().count()));
        out
    }
}

impl Drop for Made {
    fn drop(&mut self) {
        if self.keep {
            return;
        }
        if let Some(f) = &self.file {
            let _ = fs::remove_file(f);
        }
        for d in &self.dirs {
            let _ = fs::remove_dir(d);
        }
    }
}

/// `e` with the flag in front of its reason, for a refusal of `check`.
fn with_flag(flag: &str, e: ReportError) -> ReportError {
    match e {
        ReportError::NotOurs { path, why, fix } => {
            ReportError::NotOurs { path, why: format!("{flag}: {why}"), fix }
        }
        other => other,
    }
}

/// Whether a file of ours is at `path` (`false`: nothing is), or why not.
fn own_or_absent(path: &Path, mark: OwnMark) -> Result<bool, ReportError> {
    let meta = match path.symlink_metadata() {
        Ok(m) => m,
        // ENOTDIR: a parent is a file, which the ancestor check names.
        Err(e) if e.kind() == std::io::ErrorKind::NotFound || e.raw_os_error() == Some(20) => {
            return Ok(false)
        }
        Err(e) => {
            return Err(ReportError::Unusable {
                path: path.to_path_buf(),
                why: format!("cannot be inspected: {e}"),
            })
        }
    };
    if meta.file_type().is_symlink() {
        return Err(not_ours(path, "it is a symbolic link", "give the path of a new file"));
    }
    if !meta.is_file() {
        return Err(not_ours(path, "it is not a regular file", "give the path of a new file"));
    }
    let mut head = Vec::new();
    File::open(path).and_then(|f| f.take(200).read_to_end(&mut head)).map_err(|e| ReportError::Unusable {
        path: path.to_path_buf(),
        why: format!("cannot be read: {e}"),
    })?;
    if !mark.found_in(&head) {
        return Err(not_ours(
            path,
            &format!("it exists and was not written by {PROGRAM} ({})", mark.what()),
            "give the path of a new file, or move that file away",
        ));
    }
    Ok(true)
}

/// A path's components within `NAME_MAX`, the whole within `PATH_MAX`.
fn check_name_lengths(path: &Path) -> Result<(), String> {
    let total = path.as_os_str().len();
    if total > PATH_MAX_BYTES {
        return Err(format!(
            "the path is {total} bytes long, more than the {PATH_MAX_BYTES} the system takes"
        ));
    }
    for c in path.components() {
        let n = c.as_os_str().len();
        if n > NAME_MAX_BYTES {
            return Err(format!(
                "a name in the path is {n} bytes long, more than the {NAME_MAX_BYTES} a file system takes"
            ));
        }
    }
    Ok(())
}

/// The nearest existing ancestor of `dir` (itself included) must be a
/// directory the program can create a file in: tried by creating and
/// removing an empty probe file, which answers for permissions, ACLs, a
/// read-only file system and root alike.
fn writable_ancestor(dir: &Path) -> Result<(), String> {
    let Some(existing) = dir.ancestors().find(|p| p.symlink_metadata().is_ok()) else {
        return Err(format!("no part of `{}` exists", dir.display()));
    };
    let meta =
        fs::metadata(existing).map_err(|e| format!("`{}` cannot be inspected: {e}", existing.display()))?;
    if !meta.is_dir() {
        return Err(format!("`{}` is not a directory", existing.display()));
    }
    loop {
        let probe = existing.join(format!(
            ".{PROGRAM}-probe-{}-{}",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        match fs::OpenOptions::new().write(true).create_new(true).open(&probe) {
            Ok(_) => {
                let _ = fs::remove_file(&probe);
                return Ok(());
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => {
                return Err(format!(
                    "no file can be created in `{}` ({e}): choose a directory you can write to",
                    existing.display()
                ))
            }
        }
    }
}

/// Whether `a` and `b` are one file: the same path, or (both existing) the
/// same file under two names.
fn same_file(a: &Path, b: &Path) -> bool {
    if a == b {
        return true;
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(x), Ok(y)) = (fs::metadata(a), fs::metadata(b)) {
            return x.dev() == y.dev() && x.ino() == y.ino();
        }
    }
    false
}

/// Refuses an output `path` (named by `flag`) that is one of `inputs` (with
/// the flag that names each): writing there would overwrite what is read.
/// Called before [`OutputFile::check`], whose refusal of a file it did not
/// write would hide the reason. The profile a fit rewrites is not among the
/// inputs: an earlier fit of ours is replaced and kept as `FILE.previous`.
pub fn check_not_input(flag: &str, path: &Path, inputs: &[(&str, &Path)]) -> Result<(), ReportError> {
    let output = resolve(path).unwrap_or_else(|_| path.to_path_buf());
    for (input_flag, input) in inputs {
        let input = fs::canonicalize(input).unwrap_or_else(|_| input.to_path_buf());
        if same_file(&output, &input) {
            return Err(ReportError::Unusable {
                path: path.to_path_buf(),
                why: format!("{flag} is the {input_flag} file itself: writing it would overwrite the input"),
            });
        }
    }
    Ok(())
}

/// Refuses two outputs that are one file (after resolving the path, or the
/// same file under two names, or one the other's kept `FILE.previous`).
pub fn check_distinct(outputs: &[&OutputFile]) -> Result<(), ReportError> {
    for (i, a) in outputs.iter().enumerate() {
        for b in &outputs[i + 1..] {
            let kept = |o: &OutputFile, p: &Path| o.keep_previous && same_file(&o.previous, p);
            if same_file(&a.resolved, &b.resolved) || kept(b, &a.resolved) || kept(a, &b.resolved) {
                return Err(ReportError::Unusable {
                    path: b.given.clone(),
                    why: format!("{} and {} name the same file: give each its own", a.flag, b.flag),
                });
            }
        }
    }
    Ok(())
}

fn not_ours(path: &Path, why: &str, fix: &str) -> ReportError {
    ReportError::NotOurs { path: path.to_path_buf(), why: why.to_string(), fix: fix.to_string() }
}

fn in_the_way(previous: &Path, dir: &Path, e: ReportError) -> ReportError {
    match e {
        ReportError::NotOurs { why, .. } => not_ours(
            previous,
            &format!("{why}; the earlier result in `{}` would be kept there", dir.display()),
            "move it away, or choose a new output directory",
        ),
        other => other,
    }
}

/// `dir` as an absolute path whose parent has no `.`/`..` left in it and no
/// symbolic links, and whose last component is a plain name. Parts that do
/// not exist yet are taken lexically (`new/../x` is `x`), so nothing is made
/// only to be stepped out of, and the final path is the one every later step
/// uses (`X/../X` cannot strand the results).
fn resolve(dir: &Path) -> Result<PathBuf, ReportError> {
    let bad = || ReportError::BadPath { path: dir.to_path_buf() };
    if dir.as_os_str().is_empty() {
        return Err(bad());
    }
    let cwd = std::env::current_dir().map_err(|e| ReportError::io("find the current directory", ".", e))?;
    let mut resolved = PathBuf::new();
    let mut components = dir.components().peekable();
    if dir.is_relative() {
        resolved = fs::canonicalize(&cwd).unwrap_or(cwd);
    }
    while let Some(c) = components.next() {
        let last = components.peek().is_none();
        match c {
            Component::Prefix(_) | Component::RootDir => resolved.push(c.as_os_str()),
            Component::CurDir => {}
            Component::ParentDir => {
                resolved = canonical_if_exists(resolved);
                resolved.pop();
            }
            Component::Normal(name) => {
                // Symbolic links in the parent are resolved; the last component
                // is kept as given (a link there is refused later).
                resolved = canonical_if_exists(resolved);
                resolved.push(name);
                if last {
                    return Ok(resolved);
                }
            }
        }
    }
    // The path ended in `.`, `..` or `/`: it names an existing directory by
    // its parent's view; name it properly.
    let resolved = canonical_if_exists(resolved);
    if resolved.file_name().is_none() {
        return Err(bad());
    }
    Ok(resolved)
}

fn canonical_if_exists(p: PathBuf) -> PathBuf {
    fs::canonicalize(&p).unwrap_or(p)
}

/// The current directory, or one containing it, cannot be renamed aside.
fn refuse_working_directory(dir: &Path) -> Result<(), ReportError> {
    let (Ok(cwd), Ok(target)) = (std::env::current_dir().and_then(fs::canonicalize), fs::canonicalize(dir))
    else {
        return Ok(());
    };
    if cwd.starts_with(&target) {
        return Err(not_ours(
            dir,
            "it is the current directory or contains it",
            "give a new directory for the results, such as `out/run1`",
        ));
    }
    Ok(())
}

/// What is at `dir`, or why a result may not go there.
fn existing(dir: &Path) -> Result<Existing, ReportError> {
    let meta = match dir.symlink_metadata() {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Existing::Nothing),
        Err(e) => return Err(ReportError::io("inspect", dir, e)),
    };
    if meta.file_type().is_symlink() {
        return Err(not_ours(
            dir,
            "it is a symbolic link",
            "give the directory it points to, or a new directory",
        ));
    }
    if !meta.is_dir() {
        return Err(ReportError::NotADirectory { path: dir.to_path_buf() });
    }
    let mut entries = fs::read_dir(dir).map_err(|e| ReportError::io("list", dir, e))?.peekable();
    if entries.peek().is_none() {
        return Ok(Existing::Empty);
    }
    let fix = "choose a new or empty output directory, or move these files away";
    let marker = match read_marker(dir) {
        Ok(m) => m,
        Err(why) => {
            return Err(not_ours(
                dir,
                &format!("it is not empty and is not an earlier result of {PROGRAM} ({why}); {PROGRAM} never deletes files it did not write"),
                fix,
            ))
        }
    };
    if marker.state != "complete" {
        return Err(not_ours(dir, "it holds an unfinished run of another process (its marker says so)", fix));
    }
    for entry in entries {
        let entry = entry.map_err(|e| ReportError::io("list", dir, e))?;
        let name = entry.file_name();
        if name == MARKER_FILE {
            continue;
        }
        let shown = name.to_string_lossy();
        let listed = name.to_str().and_then(|n| marker.files.iter().find(|f| f.name == n));
        let Some(listed) = listed else {
            return Err(not_ours(
                dir,
                &format!("it is an earlier result of {PROGRAM}, but `{shown}` in it is not one of the files {PROGRAM} wrote"),
                "move that out, or choose another output directory",
            ));
        };
        let meta =
            entry.path().symlink_metadata().map_err(|e| ReportError::io("inspect", entry.path(), e))?;
        if !meta.is_file() || file_entry(listed.name.clone(), &meta) != *listed {
            return Err(not_ours(
                dir,
                &format!("it is an earlier result of {PROGRAM}, but `{shown}` has been changed since {PROGRAM} wrote it"),
                "move that out, or choose another output directory",
            ));
        }
    }
    Ok(Existing::Result(marker.files))
}

/// The marker of `dir`, or why there is none.
fn read_marker(dir: &Path) -> Result<Marker, String> {
    let path = dir.join(MARKER_FILE);
    match path.symlink_metadata() {
        Ok(m) if m.is_file() && m.len() <= 1 << 20 => {}
        Ok(_) => return Err(format!("its {MARKER_FILE} is not a marker file")),
        Err(_) => return Err(format!("it has no {MARKER_FILE} marker")),
    }
    let text = fs::read_to_string(&path).map_err(|_| format!("its {MARKER_FILE} cannot be read"))?;
    if !text.starts_with(SIGNATURE) {
        return Err(format!("its {MARKER_FILE} was not written by {PROGRAM}"));
    }
    let marker: Marker = toml::from_str(&text).map_err(|_| format!("its {MARKER_FILE} is damaged"))?;
    if marker.program != PROGRAM {
        return Err(format!("its {MARKER_FILE} names another program"));
    }
    Ok(marker)
}

fn file_entry(name: String, meta: &fs::Metadata) -> FileEntry {
    let modified = meta
        .modified()
        .ok()
        .and_then(|t| t.duration_since(UNIX_EPOCH).ok())
        .map_or_else(String::new, |d| format!("{}.{:09}", d.as_secs(), d.subsec_nanos()));
    FileEntry { name, bytes: meta.len(), modified }
}

/// Every file written into `dir` (flat: results have no subdirectories).
fn list_files(dir: &Path) -> Result<Vec<FileEntry>, ReportError> {
    let mut files = Vec::new();
    for entry in fs::read_dir(dir).map_err(|e| ReportError::io("list the output directory", dir, e))? {
        let entry = entry.map_err(|e| ReportError::io("list the output directory", dir, e))?;
        let Some(name) = entry.file_name().to_str().map(String::from) else {
            return Err(ReportError::BadPath { path: entry.path() });
        };
        if name == MARKER_FILE {
            continue;
        }
        let meta =
            entry.path().symlink_metadata().map_err(|e| ReportError::io("inspect", entry.path(), e))?;
        files.push(file_entry(name, &meta));
    }
    files.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(files)
}

/// Deletes a verified earlier result file by file, the marker last, so that
/// an interruption leaves a directory that is still recognisably ours.
fn remove_result(dir: &Path, files: &[FileEntry]) -> Result<(), ReportError> {
    for f in files {
        let path = dir.join(&f.name);
        match fs::remove_file(&path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(ReportError::io("remove the result before last", &path, e))
            }
            _ => {}
        }
    }
    let marker = dir.join(MARKER_FILE);
    fs::remove_file(&marker).map_err(|e| ReportError::io("remove the result before last", &marker, e))?;
    remove_dir(dir)
}

fn remove_dir(dir: &Path) -> Result<(), ReportError> {
    fs::remove_dir(dir).map_err(|e| ReportError::io("remove the result before last", dir, e))
}

/// Removes `DIR.tmp-<pid>-<n>` siblings of `dir` that hold this program's
/// marker and whose process has gone (best effort: a leftover that cannot be
/// removed is left as it is). Returns what was removed.
fn remove_leftovers(dir: &Path) -> Vec<PathBuf> {
    let (Some(name), Ok(parent)) = (dir.file_name().and_then(|n| n.to_str()), parent_of(dir)) else {
        return Vec::new();
    };
    let prefix = format!("{name}.tmp-");
    let Ok(entries) = fs::read_dir(&parent) else { return Vec::new() };
    let mut removed = Vec::new();
    for entry in entries.flatten() {
        let file_name = entry.file_name();
        let Some(rest) = file_name.to_str().and_then(|n| n.strip_prefix(&prefix)) else { continue };
        let Some((pid, n)) = rest.split_once('-') else { continue };
        let (Ok(pid), true) = (pid.parse::<u32>(), !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
        else {
            continue;
        };
        let path = entry.path();
        let is_dir = path.symlink_metadata().is_ok_and(|m| m.is_dir());
        let Ok(marker) = read_marker(&path) else { continue };
        if !is_dir || marker.pid != pid || process_alive(pid, marker.process.as_deref()) {
            continue;
        }
        if fs::remove_dir_all(&path).is_ok() {
            removed.push(path);
        }
    }
    removed
}

/// Whether process `pid` (identified by `token`, see [`process_token`]) may
/// still be writing. Whenever that cannot be told (no /proc, no token, a
/// writer in another pid namespace, such as another container sharing the
/// directory), it is taken as alive and its directory kept.
fn process_alive(pid: u32, token: Option<&str>) -> bool {
    let (Some(token), Some(mine)) = (token, process_token("self")) else { return true };
    let mut theirs = token.splitn(3, '/');
    let mut ours = mine.splitn(3, '/');
    let (Some(boot), Some(ns), Some(start)) = (theirs.next(), theirs.next(), theirs.next()) else {
        return true;
    };
    let (Some(our_boot), Some(our_ns)) = (ours.next(), ours.next()) else { return true };
    if boot != our_boot {
        // Written before the last reboot: no process survives that.
        return false;
    }
    if ns != our_ns {
        return true;
    }
    match fs::read_to_string(format!("/proc/{pid}/stat")) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => false,
        Err(_) => true,
        // The pid reused by another process: the writer is gone.
        Ok(stat) => start_time(&stat).is_none_or(|s| s == start),
    }
}

/// `boot id/pid namespace/start time` of a process (`"self"` or a pid) on
/// Linux: a pid is reused, this triple is not.
fn process_token(pid: &str) -> Option<String> {
    let stat = fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let start = start_time(&stat)?;
    let boot = fs::read_to_string("/proc/sys/kernel/random/boot_id").ok()?;
    let ns = fs::read_link(format!("/proc/{pid}/ns/pid")).ok()?;
    Some(format!("{}/{}/{start}", boot.trim(), ns.to_string_lossy().replace('/', "")))
}

/// Field 22 of `/proc/<pid>/stat`, the start time: fields are counted after
/// the command name in parentheses (state is field 3).
fn start_time(stat: &str) -> Option<&str> {
    stat.rsplit_once(')')?.1.split_whitespace().nth(19)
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

/// `NAME<suffix>` beside `path`.
fn suffixed(path: &Path, suffix: &str) -> Result<PathBuf, ReportError> {
    let name = path.file_name().ok_or_else(|| ReportError::BadPath { path: path.to_path_buf() })?;
    let mut sibling_name = name.to_os_string();
    sibling_name.push(suffix);
    Ok(path.with_file_name(sibling_name))
}

/// `NAME.<tag>-<pid>-<n>` beside `path`.
fn sibling(path: &Path, tag: &str) -> Result<PathBuf, ReportError> {
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    suffixed(path, &format!(".{tag}-{}-{n}", std::process::id()))
}

/// Start `file`'s fsync on a thread of its own, so that the device writes it
/// while the caller goes on (a finished CSV while the next cases run). Only
/// a head start: whoever needs the file durable syncs it again and hears of
/// any error then ([`OutputDir::commit`] syncs every file before its
/// rename; a second fsync of a synced file costs next to nothing).
pub fn sync_soon(file: File) {
    // A thread that cannot start only loses the head start.
    let _ = std::thread::Builder::new().name("sync-soon".into()).spawn(move || file.sync_data());
}

/// Threads that fsync a result's files at once (see [`sync_tree`]).
const SYNC_THREADS: usize = 8;

/// fsyncs every file under `dir` and the directories themselves, from
/// several threads at once: each `fsync` still returns only once its file
/// (or a directory's entries) is on the device, but the file system commits
/// concurrent syncs together (ext4's journal takes them in one transaction),
/// so a result of 40 files costs about one device flush instead of 40 in a
/// row. A directory needs no order against the files it names: its sync
/// makes the names durable, theirs the data, and all of it comes before the
/// caller's rename.
fn sync_tree(dir: &Path) -> Result<(), ReportError> {
    let mut files = Vec::new();
    let mut dirs = Vec::new();
    list_tree(dir, &mut files, &mut dirs)?;
    let next = std::sync::atomic::AtomicUsize::new(0);
    let first_error: std::sync::Mutex<Option<ReportError>> = std::sync::Mutex::new(None);
    let total = files.len() + dirs.len();
    let sync_some = || loop {
        let i = next.fetch_add(1, Ordering::Relaxed);
        let Some(path) = files.get(i) else {
            // Directories: best effort, as `sync_dir` everywhere.
            match dirs.get(i - files.len()) {
                Some(d) => sync_dir(d),
                None => break,
            }
            continue;
        };
        if let Err(e) = File::open(path).and_then(|f| f.sync_all()) {
            if let Ok(mut slot) = first_error.lock() {
                slot.get_or_insert(ReportError::io("sync", path, e));
            }
            next.store(total, Ordering::Relaxed);
        }
    };
    let helpers = SYNC_THREADS.min(total).saturating_sub(1);
    std::thread::scope(|s| {
        for _ in 0..helpers {
            s.spawn(sync_some);
        }
        sync_some();
    });
    match first_error.into_inner().unwrap_or_else(|poisoned| poisoned.into_inner()) {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// Every regular file under `dir`, and `dir` with its subdirectories (parents first).
fn list_tree(dir: &Path, files: &mut Vec<PathBuf>, dirs: &mut Vec<PathBuf>) -> Result<(), ReportError> {
    dirs.push(dir.to_path_buf());
    let entries = fs::read_dir(dir).map_err(|e| ReportError::io("list the output directory", dir, e))?;
    for entry in entries {
        let entry = entry.map_err(|e| ReportError::io("list the output directory", dir, e))?;
        let path = entry.path();
        let kind = entry.file_type().map_err(|e| ReportError::io("inspect", &path, e))?;
        if kind.is_dir() {
            list_tree(&path, files, dirs)?;
        } else if kind.is_file() {
            files.push(path);
        }
    }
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

#[cfg(test)]
mod tests {
    use super::{process_alive, process_token, resolve, FilesDir, NewFile};
    use std::path::Path;

    #[test]
    fn what_a_start_made_is_removed_unless_kept_and_nothing_else() {
        let tmp = tempfile::tempdir().expect("tempdir");
        let d = tmp.path();
        let theirs = d.join("theirs");
        std::fs::create_dir(&theirs).expect("mkdir");
        std::fs::write(theirs.join("keep.txt"), "a user's file").expect("write");
        for keep in [false, true] {
            let log = NewFile::check("--log", d.join("x/y/log")).expect("a new path");
            let dir = FilesDir::check("--dir", theirs.join("a/b")).expect("a new directory");
            let (file, made_log) = log.create().expect("created");
            drop(file);
            let mut made = dir.create(Some(0o700)).expect("made").and(made_log);
            assert!(d.join("x/y/log").is_file() && theirs.join("a/b").is_dir());
            if keep {
                made.keep();
            }
            drop(made);
            assert_eq!(d.join("x/y/log").exists(), keep);
            assert_eq!(d.join("x").exists(), keep, "the parents made for the log");
            assert_eq!(theirs.join("a").exists(), keep, "the directories made");
            // What was there before is never touched.
            assert_eq!(std::fs::read_to_string(theirs.join("keep.txt")).expect("kept"), "a user's file");
        }
        // Once there, the log is never created over: checked and at creation.
        assert!(NewFile::check("--log", d.join("x/y/log")).is_err());
        let later = NewFile::check("--log", d.join("later")).expect("new");
        std::fs::write(d.join("later"), "appeared").expect("write");
        assert!(later.create().is_err());
        assert_eq!(std::fs::read_to_string(d.join("later")).expect("left"), "appeared");
    }

    #[test]
    fn a_writer_is_alive_only_while_its_process_runs() {
        let Some(mine) = process_token("self") else {
            // No /proc: every leftover is kept, which the next assertion shows.
            assert!(process_alive(1, Some("x/y/z")));
            return;
        };
        let pid = std::process::id();
        assert!(process_alive(pid, Some(&mine)), "this process");
        let (boot_ns, _start) = mine.rsplit_once('/').expect("three parts");
        // The same pid, another start time: the pid was reused, the writer gone.
        assert!(!process_alive(pid, Some(&format!("{boot_ns}/1"))));
        // A process that has ended (its pid gone, or reused: gone either way).
        let mut child = std::process::Command::new("true").spawn().expect("spawn true");
        let child_pid = child.id();
        child.wait().expect("wait");
        assert!(!process_alive(child_pid, Some(&format!("{boot_ns}/1"))));
        // Before the last reboot: gone. Another pid namespace: cannot tell, kept.
        let (boot, rest) = mine.split_once('/').expect("three parts");
        assert_ne!(boot, "another-boot");
        assert!(!process_alive(pid, Some(&format!("another-boot/{rest}"))));
        let start = mine.rsplit('/').next().expect("start");
        assert!(process_alive(child_pid, Some(&format!("{boot}/pid:[1]/{start}"))));
        assert!(process_alive(child_pid, None), "no token: kept");
    }

    #[test]
    fn paths_resolve_without_making_or_stranding_anything() {
        let root = tempfile::tempdir().expect("temp dir");
        let root = std::fs::canonicalize(root.path()).expect("canonical");
        let r = |p: &Path| resolve(&root.join(p)).expect("resolves");
        assert_eq!(r(Path::new("X/../X")), root.join("X"));
        assert_eq!(r(Path::new("a/b/../c/")), root.join("a/c"));
        assert_eq!(r(Path::new("./X/.")), root.join("X"));
        std::fs::create_dir(root.join("real")).expect("dir");
        std::os::unix::fs::symlink(root.join("real"), root.join("link")).expect("symlink");
        assert_eq!(r(Path::new("link/out")), root.join("real/out"), "links in the parent resolved");
        assert_eq!(r(Path::new("link")), root.join("link"), "the last component kept");
        assert!(!root.join("X").exists() && !root.join("a").exists(), "nothing made");
        assert!(resolve(Path::new("/")).is_err());
        assert!(resolve(Path::new("")).is_err());
    }
}
