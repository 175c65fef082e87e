//! The shipped profiles, and the data files they name, built into the binary.
//!
//! A copy of the binary alone (on the Pi, without the clone) runs every
//! shipped profile: a name not found in `$AVC_PROFILES` or `./profiles` is
//! looked up here last ([`super::load::profile_search_dirs`]).
//!
//! A built-in profile gets the path `<built-in>/NAME.toml` ([`path_of`]), so
//! that everything which finds a profile's data files relative to the
//! profile's directory works unchanged: its `data/helix_joints.csv` is
//! `<built-in>/data/helix_joints.csv`, which [`file`] serves from the binary
//! and never from the disk. A profile found on disk reads its data files from
//! the disk, relative to its own directory, and never from here: a copy of
//! `kuka_helix.toml` without its `data/` is refused as before. Records name a
//! built-in profile `built-in:NAME` ([`label`]), never a path of the machine
//! the binary was built on.

use std::path::{Component, Path, PathBuf};

/// The directory a built-in profile appears to be in (not a real directory).
pub const ROOT: &str = "<built-in>";

/// `(name, text)` of every shipped profile, sorted by name.
const PROFILES: [(&str, &str); 6] = [
    ("bench_dspace", include_str!("../../profiles/bench_dspace.toml")),
    ("bench_shaker", include_str!("../../profiles/bench_shaker.toml")),
    ("bench_sweep", include_str!("../../profiles/bench_sweep.toml")),
    ("kuka_circle", include_str!("../../profiles/kuka_circle.toml")),
    ("kuka_helix", include_str!("../../profiles/kuka_helix.toml")),
    ("kuka_impulse", include_str!("../../profiles/kuka_impulse.toml")),
];

/// `(path relative to profiles/, text)` of every data file in `profiles/data/`.
const DATA: [(&str, &str); 3] = [
    ("data/helix_joints.csv", include_str!("../../profiles/data/helix_joints.csv")),
    ("data/paper_figures.toml", include_str!("../../profiles/data/paper_figures.toml")),
    ("data/shaker_decay_codes.csv", include_str!("../../profiles/data/shaker_decay_codes.csv")),
];

/// Names of the built-in profiles, sorted.
pub fn names() -> impl Iterator<Item = &'static str> {
    PROFILES.iter().map(|(n, _)| *n)
}

/// The text of built-in profile `name`.
pub fn profile_text(name: &str) -> Option<&'static str> {
    PROFILES.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// `<built-in>/NAME.toml`, when `name` is a built-in profile.
pub fn path_of(name: &str) -> Option<PathBuf> {
    profile_text(name).map(|_| Path::new(ROOT).join(format!("{name}.toml")))
}

/// The part of `path` under [`ROOT`], when it starts there: `data/x.csv` for
/// `<built-in>/data/x.csv` (`.` steps dropped, a `..` step is not under it).
fn under_root(path: &Path) -> Option<String> {
    let mut parts = path.components();
    if parts.next() != Some(Component::Normal(ROOT.as_ref())) {
        return None;
    }
    let mut rest = Vec::new();
    for c in parts {
        match c {
            Component::Normal(s) => rest.push(s.to_str()?),
            Component::CurDir => {}
            _ => return None,
        }
    }
    Some(rest.join("/"))
}

/// Whether `path` is under [`ROOT`]: served by [`file`] only, never the disk.
pub fn is_builtin(path: &Path) -> bool {
    under_root(path).is_some()
}

/// The text of the built-in file at `path` (a profile or a data file).
pub fn file(path: &Path) -> Option<&'static str> {
    let rel = under_root(path)?;
    if let Some(name) = rel.strip_suffix(".toml").filter(|n| !n.contains('/')) {
        if let Some(text) = profile_text(name) {
            return Some(text);
        }
    }
    DATA.iter().find(|(p, _)| *p == rel).map(|(_, t)| *t)
}

/// How a profile's origin is recorded (`summary.json`'s `profile_file`, the
/// header of `profile.toml`, messages): `built-in:NAME` for a built-in
/// profile, otherwise the path as it was found.
pub fn label(path: &Path) -> String {
    match under_root(path) {
        Some(rel) => format!("built-in:{}", rel.strip_suffix(".toml").unwrap_or(&rel)),
        None => path.display().to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every file of the crate's `profiles/` is built in, as it is on disk:
    /// a profile added there without a line here fails this test.
    #[test]
    fn every_shipped_file_is_built_in_as_it_is_on_disk() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles");
        let mut on_disk = Vec::new();
        for sub in ["", "data"] {
            for e in std::fs::read_dir(root.join(sub)).expect("profiles/") {
                let p = e.expect("entry").path();
                if p.is_file() {
                    let rel = p.strip_prefix(&root).expect("under profiles/").to_string_lossy().into_owned();
                    on_disk.push((rel, std::fs::read_to_string(&p).expect("text")));
                }
            }
        }
        on_disk.sort();
        let mut built_in: Vec<(String, String)> = PROFILES
            .iter()
            .map(|(n, t)| (format!("{n}.toml"), t.to_string()))
            .chain(DATA.iter().map(|(p, t)| (p.to_string(), t.to_string())))
            .collect();
        built_in.sort();
        let names = |v: &[(String, String)]| v.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
        assert_eq!(names(&built_in), names(&on_disk));
        assert_eq!(built_in, on_disk);
    }

    #[test]
    fn paths_under_the_root_are_served_and_labelled() {
        let p = path_of("kuka_helix").expect("shipped");
        assert_eq!(p, Path::new("<built-in>/kuka_helix.toml"));
        assert_eq!(label(&p), "built-in:kuka_helix");
        assert!(file(&p).expect("text").contains("joint_csv"));
        let data = p.parent().expect("root").join("data/helix_joints.csv");
        assert_eq!(file(&data), Some(include_str!("../../profiles/data/helix_joints.csv")));
        assert!(file(Path::new("<built-in>/./data/helix_joints.csv")).is_some());
        // Nothing outside the root, nothing that steps out of it, no unknown file.
        assert_eq!(file(Path::new("profiles/kuka_helix.toml")), None);
        assert_eq!(file(Path::new("<built-in>/../profiles/kuka_helix.toml")), None);
        assert_eq!(file(Path::new("<built-in>/nothing.toml")), None);
        assert_eq!(file(Path::new("<built-in>/data/bench_shaker.toml")), None);
        assert!(is_builtin(Path::new("<built-in>/nothing.toml")));
        assert!(!is_builtin(Path::new("x/<built-in>/bench_shaker.toml")));
        assert_eq!(path_of("nothing"), None);
        assert_eq!(label(Path::new("profiles/bench_shaker.toml")), "profiles/bench_shaker.toml");
    }
}

#[cfg(test)]
mod data_tests {
    use super::*;

    /// A built-in profile's data file is found beside it, in the binary.
    #[test]
    fn a_built_in_profile_reads_its_data_from_the_binary() {
        let path = path_of("kuka_helix").expect("shipped");
        let profile = crate::profile::load::parse_profile(profile_text("kuka_helix").expect("text"), &path)
            .expect("the built-in kuka_helix loads with its data file");
        let crate::profile::Excitation::JointCsv { path: file } = &profile
            .experiments
            .iter()
            .find(|e| matches!(e.excitation, crate::profile::Excitation::JointCsv { .. }))
            .expect("a joint_csv experiment")
            .excitation
        else {
            unreachable!()
        };
        let full = path.parent().expect("root").join(file);
        let joints = crate::robot::joints_csv::read_joints_csv(&full).expect("read from the binary");
        let rows = include_str!("../../profiles/data/helix_joints.csv").lines().count() - 1;
        assert!(rows > 16 && joints.times_s.len() == rows, "{} rows of {rows}", joints.times_s.len());
        // A built-in path is never looked for on the disk.
        let missing = Path::new(ROOT).join("data/none.csv");
        let err = crate::profile::load::read_input_text(&missing).expect_err("not built in");
        assert_eq!(err.kind(), std::io::ErrorKind::NotFound);
    }
}
