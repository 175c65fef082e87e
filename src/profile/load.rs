//! Finding, reading, parsing and checking a profile.
//!
//! [`load_profile`] = [`resolve_profile_path`] + read + [`parse_profile`]:
//! TOML syntax, unknown keys (every table is `deny_unknown_fields`), wrong
//! types and missing keys come back as [`ProfileError::Parse`], printed
//! `FILE:LINE:COLUMN: field.path: toml's message`; then the range checks of
//! [`super::validate`] come back, all at once, as [`ProfileError::Invalid`],
//! one `FILE:LINE:COLUMN: field = value: must be ...` per line.
//!
//! Positions come from toml's spans ([`locate`]). Tables with a `kind` or `on`
//! tag (`[chain]`, `[sensor_circuit]`, `excitation`, `criterion`) are read by
//! serde through a buffer that loses the spans inside them, so toml reports a
//! problem there at the table. For an unknown key, an unknown `kind` or a
//! value of the wrong type (matched by serde's description of it, when only
//! one entry of the table fits) the loader finds the entry itself and points
//! at it; a missing key stays at the table's header, where it belongs.
//!
//! Not found: the error lists the directories searched and the names there.
//! A name found nowhere on disk is looked up last among the profiles built
//! into the binary ([`super::builtin`]).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use toml::de::DeTable;

use super::builtin;
use super::schema::{Excitation, Profile};
use super::validate::{validate, RangeProblem};

mod locate;

/// Environment variable naming extra profile directories (a path list, searched first).
pub const PROFILES_ENV: &str = "AVC_PROFILES";

#[derive(Debug, thiserror::Error)]
pub enum ProfileError {
    /// No such profile name in the search directories, or no file at the path given.
    #[error("{}", not_found_message(.name, .searched, *.built_in, .available))]
    NotFound {
        name: String,
        /// The files or directories looked in, in search order.
        searched: Vec<PathBuf>,
        /// Whether the built-in profiles were looked in too, after `searched`.
        built_in: bool,
        /// Profile names (file stems) found in the search directories, and built in.
        available: Vec<String>,
    },
    /// The file exists but could not be read.
    #[error("{}: cannot read the profile: {error}", shown_path(.path))]
    Io { path: PathBuf, error: std::io::Error },
    /// Not valid TOML, or not the profile schema (unknown key, wrong type, missing key).
    #[error("{}:{line}:{column}: {message}", shown_path(.path))]
    Parse { path: PathBuf, line: usize, column: usize, message: String },
    /// Parsed, but values are out of range; every problem found is listed.
    #[error("{}", invalid_message(.path, .problems))]
    Invalid { path: PathBuf, problems: Vec<RangeProblem> },
}

/// The directories searched for a profile name, in order: each entry of
/// `$AVC_PROFILES`, then `profiles` (relative: in the current directory).
/// Duplicates are listed once. After them a name is looked up among the
/// profiles built into the binary, which are the crate's `profiles/` as it
/// was built ([`resolve_profile_path`]); the crate's directory itself is not
/// searched, so no path of the machine that built the binary is used or
/// printed, and a copied binary behaves as it did where it was built.
pub fn profile_search_dirs() -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = Vec::new();
    if let Some(list) = std::env::var_os(PROFILES_ENV) {
        dirs.extend(std::env::split_paths(&list).filter(|p| !p.as_os_str().is_empty()));
    }
    dirs.push(PathBuf::from("profiles"));
    let mut unique: Vec<PathBuf> = Vec::new();
    for d in dirs {
        let same =
            |u: &PathBuf| u == &d || matches!((u.canonicalize(), d.canonicalize()), (Ok(a), Ok(b)) if a == b);
        if !unique.iter().any(same) {
            unique.push(d);
        }
    }
    unique
}

/// Profile names (stems of `*.toml`) in `dirs`, sorted, each once.
pub fn available_profiles(dirs: &[PathBuf]) -> Vec<String> {
    let mut names: Vec<String> = dirs
        .iter()
        .filter_map(|d| std::fs::read_dir(d).ok())
        .flatten()
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.is_file() && p.extension().is_some_and(|x| x == "toml"))
        .filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .collect();
    names.sort();
    names.dedup();
    names
}

/// A name containing `/` or ending in `.toml` is a path, used as given;
/// otherwise `NAME.toml` is looked for in [`profile_search_dirs`], then among
/// the built-in profiles ([`builtin::path_of`]: `<built-in>/NAME.toml`).
pub fn resolve_profile_path(name: &str) -> Result<PathBuf, ProfileError> {
    let dirs = profile_search_dirs();
    match resolve_in(name, &dirs) {
        Err(ProfileError::NotFound { searched, mut available, .. }) if !is_path_name(name) => {
            if let Some(path) = builtin::path_of(name) {
                return Ok(path);
            }
            available.extend(builtin::names().map(String::from));
            available.sort();
            available.dedup();
            Err(ProfileError::NotFound { name: name.to_string(), searched, built_in: true, available })
        }
        other => other,
    }
}

fn resolve_in(name: &str, dirs: &[PathBuf]) -> Result<PathBuf, ProfileError> {
    let not_found = |searched: Vec<PathBuf>| ProfileError::NotFound {
        name: name.to_string(),
        searched,
        built_in: false,
        available: available_profiles(dirs),
    };
    if is_path_name(name) {
        let path = PathBuf::from(name);
        return match std::fs::metadata(&path) {
            Ok(m) if m.is_file() => Ok(path),
            // A FIFO or a device would be read forever: refused by its kind.
            Ok(m) => Err(ProfileError::Io {
                path,
                error: std::io::Error::new(std::io::ErrorKind::InvalidInput, not_regular(&m)),
            }),
            Err(_) => Err(not_found(vec![path])),
        };
    }
    if name.is_empty() {
        return Err(not_found(dirs.to_vec()));
    }
    dirs.iter()
        .map(|d| d.join(format!("{name}.toml")))
        .find(|p| p.is_file())
        .ok_or_else(|| not_found(dirs.to_vec()))
}

fn is_path_name(name: &str) -> bool {
    name.contains('/') || name.contains(std::path::MAIN_SEPARATOR) || name.ends_with(".toml")
}

/// Resolve, read, parse and range-check a profile.
pub fn load_profile(name: &str) -> Result<Profile, ProfileError> {
    let path = resolve_profile_path(name)?;
    let text = read_input_text(&path).map_err(|error| ProfileError::Io { path: path.clone(), error })?;
    parse_profile(&text, &path)
}

/// Largest file read as a profile or a recording, bytes: an hour of joint
/// angles at 1 kHz is about 300 MB, so 64 MB is ten minutes of that, and
/// 60 times the largest shipped file. Reading stops there whatever the file
/// claims, so a growing file cannot run the memory out.
pub const MAX_INPUT_BYTES: u64 = 64 << 20;

/// What kind of thing a non-regular file is, as a reason.
fn not_regular(meta: &std::fs::Metadata) -> String {
    let ft = meta.file_type();
    #[cfg(unix)]
    let kind = {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_fifo() {
            "a FIFO (named pipe)"
        } else if ft.is_char_device() || ft.is_block_device() {
            "a device"
        } else if ft.is_socket() {
            "a socket"
        } else if ft.is_dir() {
            "a directory"
        } else {
            "not a regular file"
        }
    };
    #[cfg(not(unix))]
    let kind = if ft.is_dir() { "a directory" } else { "not a regular file" };
    format!("is {kind}; a profile or recording must be a regular file")
}

fn too_big(n: u64) -> std::io::Error {
    std::io::Error::new(
        std::io::ErrorKind::InvalidData,
        format!("is {n} bytes, more than the {} MB a profile or recording may be", MAX_INPUT_BYTES >> 20),
    )
}

/// What [`read_input_text`] checks before it opens `path`: a regular file
/// (a FIFO or a device would block or be read forever) of at most
/// [`MAX_INPUT_BYTES`]. Returns its size. Callers that read several files
/// check them all with this first, so that a bad last file is refused
/// before the first is parsed.
pub fn check_input_file(path: &Path) -> std::io::Result<u64> {
    if builtin::is_builtin(path) {
        return builtin::file(path).map(|t| t.len() as u64).ok_or_else(|| {
            std::io::Error::new(std::io::ErrorKind::NotFound, "is not one of the files built into avc-tui")
        });
    }
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(std::io::Error::new(std::io::ErrorKind::InvalidInput, not_regular(&meta)));
    }
    if meta.len() > MAX_INPUT_BYTES {
        return Err(too_big(meta.len()));
    }
    Ok(meta.len())
}

/// The text of a profile or recording: a regular file (checked before it is
/// opened, so a FIFO or a device is not read forever), at most
/// [`MAX_INPUT_BYTES`], UTF-8 (an error gives the line and column of the
/// first invalid byte); a UTF-8 byte-order mark at its start is dropped.
///
/// A path under [`builtin::ROOT`] is a file built into the binary (a shipped
/// profile or its data), never read from the disk.
pub fn read_input_text(path: &Path) -> std::io::Result<String> {
    use std::io::{Error, ErrorKind, Read};
    if builtin::is_builtin(path) {
        return builtin::file(path)
            .map(str::to_string)
            .ok_or_else(|| Error::new(ErrorKind::NotFound, "is not one of the files built into avc-tui"));
    }
    let len = check_input_file(path)?;
    let mut bytes = Vec::with_capacity(len as usize);
    std::fs::File::open(path)?.take(MAX_INPUT_BYTES + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(too_big(bytes.len() as u64));
    }
    // The BOM is dropped in place and the bytes become the string without a
    // copy: a recording near the cap is held once, not twice.
    if bytes.starts_with(b"\xEF\xBB\xBF") {
        bytes.drain(..3);
    }
    String::from_utf8(bytes).map_err(|e| {
        let body = e.as_bytes();
        let valid_up_to = e.utf8_error().valid_up_to();
        let valid = std::str::from_utf8(&body[..valid_up_to]).unwrap_or_default();
        let (line, column) = locate::line_col(valid, valid.len());
        Error::new(
            ErrorKind::InvalidData,
            format!("invalid UTF-8 at line {line}, column {column}: the file must be UTF-8 text"),
        )
    })
}

/// Longest message from the TOML parser kept, in characters.
const PARSE_MESSAGE_MAX_CHARS: usize = 480;

/// The parser quotes the profile's text between backticks (an unknown
/// `kind`): each quote longer than [`super::validate::ECHO_MAX_CHARS`] is
/// cut, so the rest of the message (what is expected) survives.
fn cut_quoted(message: &str) -> String {
    let max = super::validate::ECHO_MAX_CHARS;
    let mut out = String::with_capacity(message.len().min(1024));
    for (i, part) in message.split('`').enumerate() {
        if i > 0 {
            out.push('`');
        }
        let n = part.chars().count();
        if i % 2 == 1 && n > max {
            out.extend(part.chars().take(max));
            out.push_str(&format!("…({n} characters)"));
        } else {
            out.push_str(part);
        }
    }
    out
}

/// Parse and range-check the text of a profile; `path` is used in messages
/// and to find CSV files named by experiments (relative to its directory).
pub fn parse_profile(text: &str, path: &Path) -> Result<Profile, ProfileError> {
    let doc = DeTable::parse(text).map_err(|e| parse_error(path, text, None, &e))?;
    let doc = doc.get_ref();
    let profile: Profile = toml::from_str(text).map_err(|e| parse_error(path, text, Some(doc), &e))?;
    let mut problems = validate(&profile);
    problems.extend(missing_files(&profile, path));
    if problems.is_empty() {
        problems = super::validate::derived_problems(&profile);
    }
    if problems.is_empty() {
        return Ok(profile);
    }
    for p in &mut problems {
        p.position = locate::value_span(doc, &p.field).map(|s| locate::line_col(text, s.start));
    }
    Err(ProfileError::Invalid { path: path.to_path_buf(), problems })
}

fn parse_error(path: &Path, text: &str, doc: Option<&DeTable<'_>>, e: &toml::de::Error) -> ProfileError {
    // toml's message may run over lines ("expected ..."); keep one line.
    let message = e.message().trim().lines().map(str::trim).collect::<Vec<_>>().join("; ");
    let message = cut_quoted(&message);
    let message = if message.chars().count() > PARSE_MESSAGE_MAX_CHARS {
        message.chars().take(PARSE_MESSAGE_MAX_CHARS).chain("…".chars()).collect()
    } else {
        message
    };
    // An empty span (toml gives 0..0) or none means the document as a whole:
    // a missing top-level key, which no entry's path describes.
    let mut span = e.span().unwrap_or(0..0);
    let mut field = None;
    if let (Some(doc), false) = (doc, span.is_empty()) {
        field = locate::path_at(doc, span.clone());
        if let Some(table) = &field {
            if let Some(found) = refine(doc, table, &message) {
                span = found;
                field = locate::path_at(doc, span.clone());
            }
        }
    }
    let (line, column) = locate::line_col(text, span.start);
    let message = match field {
        Some(f) => format!("{f}: {message}"),
        None => message,
    };
    ProfileError::Parse { path: path.to_path_buf(), line, column, message }
}

/// Inside a tagged table toml can only point at the table. The message names
/// the unknown key, the unknown tag value or the ill-typed value: find it.
fn refine(doc: &DeTable<'_>, table: &str, message: &str) -> Option<std::ops::Range<usize>> {
    let named = |prefix: &str| message.strip_prefix(prefix).and_then(|rest| rest.split('`').next());
    if let Some(key) = named("unknown field `") {
        return locate::key_span(doc, table, key);
    }
    for prefix in ["invalid type: ", "invalid value: "] {
        if let Some((unexpected, _expected)) =
            message.strip_prefix(prefix).and_then(|m| m.rsplit_once(", expected"))
        {
            return locate::entry_described_as(doc, table, unexpected);
        }
    }
    if let Some(variant) = named("unknown variant `") {
        // The entry holding that value (the tag itself, or another enum of
        // the table: `chain.rectifier`), when only one does.
        if let Some(span) = locate::entry_described_as(doc, table, &format!("string {variant:?}")) {
            return Some(span);
        }
        for tag in ["kind", "on"] {
            if let Some(span) = locate::value_span(doc, &format!("{table}.{tag}")) {
                if locate::key_span(doc, table, tag).is_some() {
                    return Some(span);
                }
            }
        }
    }
    None
}

/// CSV excitations must name a file that exists, relative to the profile.
fn missing_files(profile: &Profile, path: &Path) -> Vec<RangeProblem> {
    let base = path.parent().unwrap_or_else(|| Path::new(""));
    let mut out = Vec::new();
    for (i, e) in profile.experiments.iter().enumerate() {
        let (Excitation::Csv { path: file } | Excitation::JointCsv { path: file }) = &e.excitation else {
            continue;
        };
        let full = base.join(file);
        if file.trim().is_empty() || file.chars().count() > 1024 || file.chars().any(char::is_control) {
            continue; // reported by the range checks
        }
        let problem = match std::fs::metadata(&full) {
            _ if builtin::is_builtin(&full) => builtin::file(&full)
                .is_none()
                .then(|| format!("one of the data files built into avc-tui (looked for {})", full.display())),
            Ok(m) if m.is_file() => None,
            Ok(m) => Some(format!("a regular file: {} {}", full.display(), not_regular(&m))),
            Err(_) => Some(format!(
                "an existing file, relative to the profile's directory (looked for {})",
                full.display()
            )),
        };
        if let Some(allowed) = problem {
            out.push(RangeProblem {
                field: format!("experiment[{i}].excitation.path"),
                value: super::validate::quoted(file),
                allowed,
                position: None,
            });
        }
    }
    out
}

/// A path as messages show it: one longer than 240 characters is cut in the
/// middle, with its length (a 5000-character argument is not echoed whole).
pub fn shown_path(path: &Path) -> String {
    let text = path.display().to_string();
    let n = text.chars().count();
    if n <= 240 {
        return text;
    }
    let head: String = text.chars().take(160).collect();
    let tail: String = text.chars().skip(n - 60).collect();
    format!("{head}…{tail} ({n} characters)")
}

fn not_found_message(name: &str, searched: &[PathBuf], built_in: bool, available: &[String]) -> String {
    let list = |v: &[PathBuf]| v.iter().map(|p| shown_path(p)).collect::<Vec<_>>().join(", ");
    let is_path = is_path_name(name);
    let name = shown_path(Path::new(name));
    let mut s = if is_path {
        format!("profile file {name} does not exist")
    } else {
        format!("profile {name:?} not found: looked for {name}.toml in {}", list(searched))
    };
    if built_in && !is_path {
        s.push_str(" and among the profiles built into avc-tui");
    }
    if available.is_empty() {
        s.push_str("; no profiles are available there");
    } else {
        let _ = write!(
            s,
            "; available profiles: {} (give one of these names, or a path to a .toml file)",
            available.join(", ")
        );
    }
    s
}

fn invalid_message(path: &Path, problems: &[RangeProblem]) -> String {
    let file = shown_path(path);
    let n = problems.len();
    let mut s = format!("{file}: {n} value{} out of range:", if n == 1 { "" } else { "s" });
    for p in problems {
        match p.position {
            Some((line, column)) => {
                let _ = write!(s, "\n  {file}:{line}:{column}: {p}");
            }
            None => {
                let _ = write!(s, "\n  {file}: {p}");
            }
        }
    }
    s
}

#[cfg(test)]
mod tests;
