//! `--spin-us N` refusals, before the terminal or the hardware is touched:
//! exit 2 with a message naming the flag and what is allowed.

use std::process::Command;

fn run(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_avc-tui"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run avc-tui");
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn a_margin_of_a_period_or_more_is_refused_naming_the_longest() {
    // bench_shaker runs at 1500 Hz: 666.7 µs, so 666 µs at most.
    let (code, err) = run(&["--profile", "bench_shaker", "--spin-us", "667"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--spin-us 667") && err.contains("666.7 µs at 1500 Hz"), "{err}");
    assert!(err.contains("up to 666 µs"), "{err}");
}

#[test]
fn spinning_is_refused_on_the_raspberry_pi_bench() {
    let (code, err) = run(&["--profile", "bench_shaker", "--backend", "rpi", "--spin-us", "100"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--spin-us 100: not with --backend rpi") && err.contains("SCHED_FIFO"), "{err}");
    // 0 is off, accepted: the run goes on to open the hardware (which here,
    // off a Pi or without its devices, fails naming them), or, on a Pi, to
    // the terminal check.
    let (code, err) = run(&["--profile", "bench_shaker", "--backend", "rpi", "--spin-us", "0"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(!err.contains("--spin-us"), "{err}");
}

#[test]
fn an_accepted_margin_goes_on_to_the_terminal_check() {
    let (code, err) = run(&["--profile", "bench_shaker", "--spin-us", "666"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("not a terminal"), "{err}");
}
