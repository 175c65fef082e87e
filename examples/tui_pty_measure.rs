//! Measures the TUI through a pseudo-terminal: bytes written to the
//! terminal per second on the live scope, and the control loop's period
//! jitter with the UI attached and rendering (from the summary line the
//! binary prints at exit).
//!
//! ```sh
//! cargo build --release
//! cargo run --release --example tui_pty_measure -- [--bin target/release/avc-tui]
//!     [--profile bench_shaker] [--mode roll|sweep] [--seconds 10] [--cols 120 --rows 40]
//!     [--spin-us N] [--loop-cpu N|off]
//! ```
//!
//! `--spin-us N` and `--loop-cpu N|off` are passed on to the binary (absent: the binary's default).
//! `--fifo-loop P` (root only, a measuring aid) runs the binary's control
//! thread, and only it, at `SCHED_FIFO` priority P: the binary starts under
//! `chrt -f P` and every other thread is put back to `SCHED_OTHER` once the
//! screen is up. It stands in for a machine with a core free for the loop,
//! the UI competing as usual; never a way to run the product.
//! The line printed also gives the binary's CPU time over the counting
//! window, in % of one core (from `/proc/PID/stat`).
//!
//! It types what an operator would: Kp 500 applied, the sine started,
//! armed; then counts the bytes for `--seconds`, quits and prints one line.

use std::io::{Read, Write};
use std::time::{Duration, Instant};

use clap::Parser;
use portable_pty::{native_pty_system, CommandBuilder, PtySize};

/// The TUI through a pseudo-terminal: bytes to the terminal, loop jitter.
#[derive(Parser)]
struct Args {
    /// The binary to run.
    #[arg(long, default_value = "target/release/avc-tui")]
    bin: String,
    /// Profile name (or path).
    #[arg(long, default_value = "bench_shaker")]
    profile: String,
    /// The scope's mode while counting: roll or sweep.
    #[arg(long, default_value = "roll")]
    mode: String,
    /// Length of the counting window, s.
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
    /// Terminal columns.
    #[arg(long, default_value_t = 120)]
    cols: u16,
    /// Terminal rows.
    #[arg(long, default_value_t = 40)]
    rows: u16,
    /// Passed on to the binary (absent: its default).
    #[arg(long, value_name = "N")]
    spin_us: Option<String>,
    /// Passed on to the binary (absent: its default).
    #[arg(long, value_name = "N|off")]
    loop_cpu: Option<String>,
    /// Root only, a measuring aid: the control thread alone at SCHED_FIFO priority P.
    #[arg(long, value_name = "P")]
    fifo_loop: Option<String>,
}

fn main() {
    let Args { bin, profile, mode, seconds, cols, rows, spin_us, loop_cpu, fifo_loop } = Args::parse();
    // The pty's spawn looks a relative name up in PATH only.
    let bin = std::fs::canonicalize(&bin).unwrap_or_else(|e| panic!("--bin {bin}: {e}"));
    let bin = bin.to_str().expect("a UTF-8 path").to_string();
    let pty =
        native_pty_system().openpty(PtySize { rows, cols, pixel_width: 0, pixel_height: 0 }).expect("pty");
    let fifo = fifo_loop.as_deref();
    let mut cmd = match fifo {
        Some(prio) => {
            let mut c = CommandBuilder::new("chrt");
            c.args(["-f", prio, &bin]);
            c
        }
        None => CommandBuilder::new(&bin),
    };
    cmd.args(["--profile", &profile]);
    if let Some(n) = &spin_us {
        cmd.args(["--spin-us", n]);
    }
    if let Some(c) = &loop_cpu {
        cmd.args(["--loop-cpu", c]);
    }
    cmd.cwd(std::env::current_dir().expect("cwd"));
    cmd.env("TERM", "xterm-256color");
    let mut child = pty.slave.spawn_command(cmd).expect("spawn");
    drop(pty.slave);
    let mut reader = pty.master.try_clone_reader().expect("reader");
    let mut writer = pty.master.take_writer().expect("writer");
    let (tx, rx) = crossbeam_channel::unbounded::<Vec<u8>>();
    std::thread::spawn(move || {
        let mut buf = [0u8; 65536];
        while let Ok(n) = reader.read(&mut buf) {
            if n == 0 || tx.send(buf[..n].to_vec()).is_err() {
                return;
            }
        }
    });
    let mut parser = vt100::Parser::new(rows, cols, 0);
    let mut all = Vec::new();
    let wait_for = |text: &str, parser: &mut vt100::Parser, all: &mut Vec<u8>| {
        let end = Instant::now() + Duration::from_secs(30);
        while !parser.screen().contents().contains(text) {
            let chunk = rx.recv_timeout(end.saturating_duration_since(Instant::now())).expect(text);
            parser.process(&chunk);
            all.extend_from_slice(&chunk);
        }
    };
    let mut send = |s: &str| {
        writer.write_all(s.as_bytes()).expect("write");
        writer.flush().expect("flush");
    };
    wait_for("rate ", &mut parser, &mut all);
    if fifo.is_some() {
        others_to_sched_other(child.process_id().expect("pid"));
    }
    send("k500\r");
    wait_for("selected 500", &mut parser, &mut all);
    send("\r");
    wait_for("applied 500", &mut parser, &mut all);
    send("xa");
    wait_for("ARMED", &mut parser, &mut all);
    if mode == "sweep" {
        send("m");
        wait_for("sweep", &mut parser, &mut all);
    }
    // Count for the measuring window.
    let pid = child.process_id().expect("pid");
    let cpu0 = cpu_ticks(pid);
    let start = Instant::now();
    let end = start + Duration::from_secs_f64(seconds);
    let mut bytes = 0usize;
    while Instant::now() < end {
        if let Ok(chunk) = rx.recv_timeout(end.saturating_duration_since(Instant::now())) {
            bytes += chunk.len();
            parser.process(&chunk);
            all.extend_from_slice(&chunk);
        }
    }
    let elapsed = start.elapsed().as_secs_f64();
    // USER_HZ is 100 on Linux.
    let cpu_pct = (cpu_ticks(pid) - cpu0) as f64 / elapsed;
    send("qy");
    let status = child.wait().expect("wait");
    while let Ok(chunk) = rx.recv_timeout(Duration::from_secs(2)) {
        all.extend_from_slice(&chunk);
    }
    let text = String::from_utf8_lossy(&all);
    let summary = text.rfind("avc-tui: stopped").map_or("(no summary line)", |i| text[i..].trim_end());
    println!(
        "{profile} {cols}x{rows} {mode}: {:.1} KB/s to the terminal over {elapsed:.1} s, cpu {cpu_pct:.0}% of a core; exit {status:?}; {summary}",
        bytes as f64 / elapsed / 1e3
    );
}

/// utime + stime of process `pid`, in clock ticks (fields 14 and 15 of
/// `/proc/PID/stat`, counted after the parenthesised command name).
fn cpu_ticks(pid: u32) -> u64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).expect("/proc/PID/stat");
    let after = &stat[stat.rfind(')').expect("stat") + 2..];
    let f: Vec<&str> = after.split_whitespace().collect();
    f[11].parse::<u64>().expect("utime") + f[12].parse::<u64>().expect("stime")
}

/// `chrt -o -p 0` on every thread of `pid` but the one named `avc-control`.
fn others_to_sched_other(pid: u32) {
    let tasks = std::fs::read_dir(format!("/proc/{pid}/task")).expect("/proc/PID/task");
    let mut control = 0;
    for t in tasks.filter_map(Result::ok) {
        let comm = std::fs::read_to_string(t.path().join("comm")).unwrap_or_default();
        if comm.trim() == "avc-control" {
            control += 1;
            continue;
        }
        let tid = t.file_name().to_string_lossy().into_owned();
        let ok = std::process::Command::new("chrt").args(["-o", "-p", "0", &tid]).status().expect("chrt");
        assert!(ok.success(), "chrt -o -p 0 {tid}");
    }
    assert_eq!(control, 1, "one control thread");
}
