//! `--out` never destroys what avc-tui did not write (README "Headless
//! output"): through the built binary, in temporary directories.
//!
//! Every refusal exits 2 before any case runs and leaves the directory and
//! its parent exactly as they were; an earlier result is kept beside as
//! `DIR.previous`; leftovers of a SIGKILLed run are removed by the next run,
//! and nothing without avc-tui's marker is.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

#[path = "support/quick_profile.rs"]
mod quick_profile;
use quick_profile::{quick_profile, shipped};

const BIN: &str = env!("CARGO_BIN_EXE_avc-tui");
const MARKER: &str = ".avc-tui-result";

fn run_in(cwd: &Path, profile: &Path, out: impl AsRef<Path>) -> Output {
    Command::new(BIN)
        .current_dir(cwd)
        .args(["--headless", "--jobs", "2", "--profile"])
        .arg(profile)
        .arg("--out")
        .arg(out.as_ref())
        .output()
        .expect("run avc-tui")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Every file under `dir` (hidden ones included) with its bytes; directories
/// as entries with no bytes. Symbolic links are not followed.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Option<Vec<u8>>> {
    fn walk(root: &Path, dir: &Path, into: &mut BTreeMap<PathBuf, Option<Vec<u8>>>) {
        for e in fs::read_dir(dir).expect("read dir") {
            let path = e.expect("entry").path();
            let rel = path.strip_prefix(root).expect("under root").to_path_buf();
            let meta = path.symlink_metadata().expect("metadata");
            if meta.is_dir() {
                into.insert(rel, None);
                walk(root, &path, into);
            } else {
                into.insert(rel, Some(fs::read(&path).unwrap_or_default()));
            }
        }
    }
    let mut m = BTreeMap::new();
    walk(dir, dir, &mut m);
    m
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .expect("read dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into())
        .collect();
    v.sort();
    v
}

/// A refusal: exit 2, a message containing `says`, and `root` exactly as before.
fn assert_refused(o: &Output, root: &Path, before: &BTreeMap<PathBuf, Option<Vec<u8>>>, says: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(says), "expected {says:?} in: {err}");
    assert!(o.stdout.is_empty(), "no summary for a refused run");
    assert!(snapshot(root) == *before, "something changed under {}: {err}", root.display());
}

#[test]
fn a_users_files_are_refused_and_left_as_they_were() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let profile = quick_profile(tmp.path());
    let out = tmp.path().join("mine");
    fs::create_dir_all(out.join("photos")).expect("subfolder");
    fs::write(out.join("notes.txt"), "my notes").expect("user file");
    fs::write(out.join("photos/a.jpg"), [0xff, 0xd8]).expect("user file");
    let before = snapshot(tmp.path());
    let o = run_in(tmp.path(), &profile, &out);
    assert_refused(&o, tmp.path(), &before, "never deletes files it did not write");
    assert!(stderr(&o).contains("mine"), "names the directory: {}", stderr(&o));

    // An empty directory is fine: the result takes its place.
    let empty = tmp.path().join("empty");
    fs::create_dir(&empty).expect("empty dir");
    let o = run_in(tmp.path(), &profile, &empty);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(empty.join("summary.json").is_file() && empty.join(MARKER).is_file());
}

#[test]
fn the_profiles_directory_is_refused() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let profiles = tmp.path().join("profiles");
    fs::create_dir_all(profiles.join("data")).expect("dirs");
    for e in fs::read_dir(shipped("")).expect("shipped profiles") {
        let path = e.expect("entry").path();
        if path.extension().is_some_and(|x| x == "toml") {
            fs::copy(&path, profiles.join(path.file_name().expect("name"))).expect("copy profile");
        }
    }
    fs::copy(shipped("data/helix_joints.csv"), profiles.join("data/helix_joints.csv")).expect("copy data");
    assert!(names(&profiles).len() >= 6, "{:?}", names(&profiles));
    let before = snapshot(tmp.path());
    let o = run_in(tmp.path(), &profiles.join("bench_shaker.toml"), &profiles);
    assert_refused(&o, tmp.path(), &before, "is not an earlier result of avc-tui");
    // The same by a relative path from inside the clone-like tree.
    let o = run_in(tmp.path(), Path::new("profiles/bench_shaker.toml"), "profiles");
    assert_refused(&o, tmp.path(), &before, MARKER);
}

#[test]
fn an_unwritable_parent_is_refused_before_anything_runs() {
    use std::os::unix::fs::PermissionsExt;
    let tmp = tempfile::tempdir().expect("temp dir");
    let profile = quick_profile(tmp.path());
    let locked = tmp.path().join("locked");
    fs::create_dir(&locked).expect("dir");
    fs::set_permissions(&locked, fs::Permissions::from_mode(0o555)).expect("chmod");
    // Root (or CAP_DAC_OVERRIDE) writes anyway: then there is nothing to test.
    if fs::write(locked.join("probe"), "").is_ok() {
        eprintln!("skipped: this user can write into a read-only directory (root?)");
        fs::set_permissions(&locked, fs::Permissions::from_mode(0o755)).expect("chmod back");
        return;
    }
    let before = snapshot(tmp.path());
    let o = run_in(tmp.path(), &profile, locked.join("run"));
    fs::set_permissions(&locked, fs::Permissions::from_mode(0o755)).expect("chmod back");
    assert_refused(&o, tmp.path(), &before, "permission");
}

#[test]
fn a_file_in_the_directorys_place_is_refused() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let profile = quick_profile(tmp.path());
    let file = tmp.path().join("results");
    fs::write(&file, "a file, not a directory").expect("file");
    let before = snapshot(tmp.path());
    let o = run_in(tmp.path(), &profile, &file);
    assert_refused(&o, tmp.path(), &before, "is not a directory");
    // A symbolic link to a directory is not followed or replaced either.
    let target = tmp.path().join("elsewhere");
    fs::create_dir(&target).expect("dir");
    std::os::unix::fs::symlink(&target, tmp.path().join("link")).expect("symlink");
    let before = snapshot(tmp.path());
    let o = run_in(tmp.path(), &profile, tmp.path().join("link"));
    assert_refused(&o, tmp.path(), &before, "symbolic link");
}

#[test]
fn an_earlier_result_is_kept_as_previous_and_nothing_else_is_lost() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let profile = quick_profile(tmp.path());
    let runs = tmp.path().join("runs");
    fs::create_dir(&runs).expect("dir");
    fs::write(runs.join("README.txt"), "the user's own file beside the results").expect("user file");
    let out = runs.join("r");
    let previous = runs.join("r.previous");

    let o = run_in(tmp.path(), &profile, &out);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let first = snapshot(&out);
    assert!(first.contains_key(Path::new(MARKER)) && first.contains_key(Path::new("summary.json")));
    let marker = String::from_utf8(first[Path::new(MARKER)].clone().expect("file")).expect("utf-8");
    assert!(marker.starts_with("# written by avc-tui"), "{marker}");
    assert!(
        marker.contains("state = \"complete\"") && marker.contains("name = \"summary.json\""),
        "{marker}"
    );

    let o = run_in(tmp.path(), &profile, &out);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(snapshot(&previous) == first, "the earlier result is kept byte for byte");
    let second = snapshot(&out);
    assert_ne!(second[Path::new(MARKER)], first[Path::new(MARKER)], "a new result in place");

    let o = run_in(tmp.path(), &profile, &out);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(snapshot(&previous) == second, "the last result kept, the one before deleted");
    assert_eq!(names(&runs), ["README.txt", "r", "r.previous"]);
    assert_eq!(
        fs::read_to_string(runs.join("README.txt")).expect("kept"),
        "the user's own file beside the results"
    );

    // A file the user added into an earlier result, or a result edited by
    // hand, makes it no longer only ours: refused, nothing touched.
    fs::write(out.join("my_analysis.txt"), "mine").expect("user file");
    let before = snapshot(tmp.path());
    let o = run_in(tmp.path(), &profile, &out);
    assert_refused(&o, tmp.path(), &before, "my_analysis.txt");
    fs::remove_file(out.join("my_analysis.txt")).expect("remove");
    fs::write(out.join("summary.json"), "{}").expect("edit");
    let before = snapshot(tmp.path());
    let o = run_in(tmp.path(), &profile, &out);
    assert_refused(&o, tmp.path(), &before, "changed since");
    // The same for what is in DIR.previous, which a run would delete.
    let o = run_in(tmp.path(), &profile, tmp.path().join("runs/fresh"));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = run_in(tmp.path(), &profile, tmp.path().join("runs/fresh"));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    fs::write(runs.join("fresh.previous/notes.txt"), "mine").expect("user file");
    let before = snapshot(tmp.path());
    let o = run_in(tmp.path(), &profile, tmp.path().join("runs/fresh"));
    assert_refused(&o, tmp.path(), &before, "fresh.previous");
}

#[test]
fn out_dot_is_refused() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let profile = quick_profile(tmp.path());
    let before = snapshot(tmp.path());
    let o = run_in(tmp.path(), &profile, ".");
    assert_refused(&o, tmp.path(), &before, "current directory");
    // Even an empty current directory, and its parent by `..`.
    let empty = tmp.path().join("empty");
    fs::create_dir(&empty).expect("dir");
    let before = snapshot(tmp.path());
    let o = run_in(&empty, &profile, ".");
    assert_refused(&o, tmp.path(), &before, "current directory");
    let o = run_in(&empty, &profile, "..");
    assert_refused(&o, tmp.path(), &before, "current directory");
}

#[test]
fn out_x_dotdot_x_does_not_strand_the_results() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let profile = quick_profile(tmp.path());
    let o = run_in(tmp.path(), &profile, "X/../X");
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(names(tmp.path()), ["X", "quick.toml"]);
    assert!(tmp.path().join("X/summary.json").is_file());
    let first = snapshot(&tmp.path().join("X"));
    // Again, now that X exists: replaced in place, the first kept beside.
    let o = run_in(tmp.path(), &profile, "X/../X");
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(names(tmp.path()), ["X", "X.previous", "quick.toml"]);
    assert!(snapshot(&tmp.path().join("X.previous")) == first);
    // A parent that does not exist yet is not made only to be stepped out of.
    let o = run_in(tmp.path(), &profile, "new/../Y");
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(names(tmp.path()), ["X", "X.previous", "Y", "quick.toml"]);
}

/// Waits (bounded) until `dir` holds an entry starting with `prefix`; a
/// file-system event, polled.
fn wait_for_entry(dir: &Path, prefix: &str, child: &mut std::process::Child) -> PathBuf {
    let deadline = Instant::now() + Duration::from_secs(300);
    loop {
        if let Some(e) = fs::read_dir(dir)
            .expect("read dir")
            .map(|e| e.expect("entry").path())
            .find(|p| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with(prefix)))
        {
            if e.join(MARKER).is_file() {
                return e;
            }
        }
        if let Some(status) = child.try_wait().expect("try_wait") {
            panic!("avc-tui ended ({status}) before {prefix}… appeared");
        }
        assert!(Instant::now() < deadline, "{prefix}… did not appear in {}", dir.display());
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn a_sigkilled_runs_leftover_is_removed_by_the_next_run_and_nothing_else() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let profile = quick_profile(tmp.path());
    let runs = tmp.path().join("runs");
    fs::create_dir(&runs).expect("dir");
    // Look-alikes that are not avc-tui's leftovers: no marker, or a marker
    // that is not avc-tui's. Never removed.
    let foreign = runs.join("r.tmp-999999-0");
    fs::create_dir(&foreign).expect("dir");
    fs::write(foreign.join("data.csv"), "someone else's").expect("file");
    let fake = runs.join("r.tmp-999998-3");
    fs::create_dir(&fake).expect("dir");
    fs::write(fake.join(MARKER), "program = \"something-else\"\n").expect("file");
    let file_lookalike = runs.join("r.tmp-999997-0");
    fs::write(&file_lookalike, "a file").expect("file");

    // A real leftover: the full shipped plan, killed with SIGKILL once its
    // temporary directory is there.
    let mut child = Command::new(BIN)
        .args(["--headless", "--jobs", "1", "--profile"])
        .arg(shipped("bench_shaker.toml"))
        .arg("--out")
        .arg(runs.join("r"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn avc-tui");
    let pid = child.id();
    let leftover = wait_for_entry(&runs, &format!("r.tmp-{pid}-"), &mut child);
    child.kill().expect("SIGKILL");
    let status = child.wait().expect("wait");
    assert!(!status.success());
    assert!(leftover.join(MARKER).is_file(), "the killed run left its directory");
    let before_foreign = [snapshot(&foreign), snapshot(&fake)];

    let o = run_in(tmp.path(), &profile, runs.join("r"));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(!leftover.exists(), "the leftover of the killed run is removed");
    assert_eq!(names(&runs), ["r", "r.tmp-999997-0", "r.tmp-999998-3", "r.tmp-999999-0"]);
    assert!([snapshot(&foreign), snapshot(&fake)] == before_foreign, "look-alikes untouched");
    assert_eq!(fs::read_to_string(&file_lookalike).expect("kept"), "a file");
}

#[test]
fn kinematics_out_replaces_only_a_file_avc_tui_wrote() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let kin = |args: &[&str]| {
        Command::new(BIN).current_dir(tmp.path()).arg("kinematics").args(args).output().expect("run avc-tui")
    };
    let o = kin(&["helix", "--out", "helix.csv", "--duration", "2"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let first = fs::read_to_string(tmp.path().join("helix.csv")).expect("written");
    assert!(first.starts_with("# written by avc-tui"), "{first}");
    // Its own file is replaced (atomically: no temporary left beside).
    let o = kin(&["helix", "--out", "helix.csv", "--duration", "3"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_ne!(fs::read_to_string(tmp.path().join("helix.csv")).expect("written"), first);
    let o = kin(&["path", "--joints", "helix.csv", "--out", "path.csv"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(names(tmp.path()), ["helix.csv", "path.csv"]);
    // A user's file, a directory, the input itself, a file as a directory:
    // refused, exit 2 (a missing directory is made, as for `--out DIR`).
    fs::write(tmp.path().join("mine.csv"), "time_s,x\n0,1\n").expect("user file");
    fs::create_dir(tmp.path().join("dir")).expect("dir");
    let before = snapshot(tmp.path());
    for (args, says) in [
        (&["helix", "--out", "mine.csv"][..], "was not written by avc-tui"),
        (&["path", "--joints", "helix.csv", "--out", "mine.csv"][..], "was not written by avc-tui"),
        (&["helix", "--out", "dir"][..], "not a regular file"),
        (&["path", "--joints", "helix.csv", "--out", "helix.csv"][..], "is the --joints file"),
        (&["helix", "--out", "mine.csv/helix.csv"][..], "is not a directory"),
    ] {
        let o = kin(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
        assert!(snapshot(tmp.path()) == before, "{args:?} changed something");
    }
}
