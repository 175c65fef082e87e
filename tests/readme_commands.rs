//! Every command the README and the docs show runs as written on a fresh clone.
//!
//! The ```` ```sh ```` blocks of `README.md` and of every `docs/*.md` (but
//! [`NOT_RUN`], whose commands need the hardware) are read; each line that starts with
//! `avc-tui ` or `cargo run --release -- ` (a trailing `# comment` removed)
//! is run against the built binary, from a temporary directory holding a
//! fresh copy of the crate's `profiles/` (so `./profiles` and relative paths
//! such as `profiles/data/helix_joints.csv` resolve as in a clone), with
//! `$AVC_PROFILES` unset. Each must exit 0 and print something. Every
//! `--out` must be a relative path, so that it lands inside the temporary
//! directory. Other lines of an `sh` block (`cargo test`, `cargo install`)
//! are not run here; commands that need a terminal or hardware belong in
//! ```` ```text ```` blocks.

// Test helpers too: a failed unwrap here is a failed test.
#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::process::Command;

const PREFIXES: [&str; 2] = ["avc-tui ", "cargo run --release -- "];

/// Files of `docs/` whose `sh` blocks are not run, with the reason.
const NOT_RUN: [(&str, &str); 1] =
    [("raspberry-pi.md", "its commands run on the Pi: --backend rpi, rustup, apt-get, systemctl")];

/// `README.md` and the `docs/*.md` files whose commands are run, sorted.
fn documents(root: &Path) -> Vec<std::path::PathBuf> {
    let mut docs: Vec<_> = std::fs::read_dir(root.join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .filter(|p| !NOT_RUN.iter().any(|(n, _)| p.file_name().is_some_and(|f| f == *n)))
        .collect();
    docs.sort();
    docs.insert(0, root.join("README.md"));
    docs
}

/// The arguments of every command line in the README's `sh` blocks, with the
/// README line number.
fn readme_commands(readme: &str) -> Vec<(usize, Vec<String>)> {
    let mut commands = Vec::new();
    let mut in_sh = false;
    for (i, line) in readme.lines().enumerate() {
        let t = line.trim();
        if let Some(lang) = t.strip_prefix("```") {
            in_sh = !in_sh && lang.trim() == "sh";
            continue;
        }
        if !in_sh {
            continue;
        }
        let t = match t.find(" #") {
            Some(k) => t[..k].trim_end(),
            None => t,
        };
        if let Some(rest) = PREFIXES.iter().find_map(|p| t.strip_prefix(p)) {
            assert!(
                !rest.contains(['"', '\'', '[', ']', '<', '>', '|', '$', '`']),
                "README line {}: `{t}` is not a command that runs as written (quotes, brackets, \
                 placeholders or pipes)",
                i + 1
            );
            commands.push((i + 1, rest.split_whitespace().map(String::from).collect()));
        }
    }
    commands
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).unwrap();
        }
    }
}

#[test]
fn the_parser_finds_commands_in_sh_blocks_only() {
    let readme = "# t\n\n```sh\navc-tui model --profile x   # a comment\ncargo test\n\
                  cargo run --release -- --headless --profile y\n```\n\n```text\navc-tui not run\n```\n\
                  avc-tui not in a block\n```sh\navc-tui kinematics fk --deg 0,0,0,0,0,0,0\n```\n";
    let got = readme_commands(readme);
    let args: Vec<Vec<&str>> = got.iter().map(|(_, a)| a.iter().map(String::as_str).collect()).collect();
    assert_eq!(
        args,
        [
            vec!["model", "--profile", "x"],
            vec!["--headless", "--profile", "y"],
            vec!["kinematics", "fk", "--deg", "0,0,0,0,0,0,0"]
        ]
    );
    assert_eq!(got.iter().map(|(l, _)| *l).collect::<Vec<_>>(), [4, 6, 14]);
}

#[test]
#[should_panic(expected = "not a command that runs as written")]
fn a_placeholder_in_an_sh_block_is_refused() {
    readme_commands("```sh\navc-tui --headless --profile bench_shaker [--out DIR]\n```\n");
}

#[test]
fn the_files_not_run_exist_and_the_moved_docs_are_read() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for (name, _why) in NOT_RUN {
        assert!(root.join("docs").join(name).is_file(), "docs/{name} is gone: drop it from NOT_RUN");
    }
    let docs = documents(root);
    for name in ["README.md", "tui.md", "reference.md", "results.md", "identification.md", "safety.md"] {
        assert!(docs.iter().any(|p| p.file_name().is_some_and(|f| f == name)), "{name} is not read");
    }
}

#[test]
fn every_documented_command_runs_as_written() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    // The README starts with the newcomer's two commands.
    let first = readme.lines().find(|l| l.starts_with("cargo ")).unwrap();
    assert!(first.starts_with("cargo run --release -- --headless --profile kuka_circle"), "{first}");
    // ... and shows the TUI command in its first screen.
    assert!(
        readme.lines().take(40).any(|l| l.starts_with("cargo run --release -- --profile bench_shaker")),
        "the README's first 40 lines do not show the TUI command"
    );
    let mut commands = Vec::new();
    for doc in documents(root) {
        let text = std::fs::read_to_string(&doc).unwrap();
        let name = doc.strip_prefix(root).unwrap().display().to_string();
        commands
            .extend(readme_commands(&text).into_iter().map(|(line, args)| (format!("{name}:{line}"), args)));
    }
    assert!(commands.len() >= 10, "only {} commands found in README.md and docs/", commands.len());
    let work = tempfile::tempdir().unwrap();
    copy_dir(&root.join("profiles"), &work.path().join("profiles"));
    for (line, args) in &commands {
        let shown = args.join(" ");
        if let Some(k) = args.iter().position(|a| a == "--out") {
            let out = Path::new(&args[k + 1]);
            assert!(
                out.is_relative() && !out.components().any(|c| c == std::path::Component::ParentDir),
                "{line}: `{shown}`: --out must stay inside the working directory"
            );
        }
        let o = Command::new(env!("CARGO_BIN_EXE_avc-tui"))
            .args(args)
            .current_dir(work.path())
            .env_remove("AVC_PROFILES")
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{line}: `avc-tui {shown}` exited with {:?}:\n{}",
            o.status.code(),
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(!o.stdout.is_empty(), "{line}: `avc-tui {shown}` printed nothing");
    }
}
