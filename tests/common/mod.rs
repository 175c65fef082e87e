//! Shared by the end-to-end tests: the real binary in a pseudo-terminal
//! (portable-pty), its screen read back through a vt100 parser (the pattern
//! of `tests/tui_pty.rs`). Every wait is on screen content or on the
//! process, with a bounded deadline; no fixed sleeps.

// Each test crate that includes this uses only part of it.
#![allow(dead_code)]

use std::io::{Read, Write};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, RecvTimeoutError};
use portable_pty::{native_pty_system, Child, CommandBuilder, MasterPty, PtySize};

pub const ROWS: u16 = 40;
pub const COLS: u16 = 120;
/// Generous: the machine is shared and the binary is a debug build.
pub const DEADLINE: Duration = Duration::from_secs(60);

pub struct Tui {
    parser: vt100::Parser,
    pub raw: Vec<u8>,
    out: Receiver<Vec<u8>>,
    writer: Option<Box<dyn Write + Send>>,
    pub child: Box<dyn Child + Send + Sync>,
    master: Option<Box<dyn MasterPty + Send>>,
    /// Asks the reader thread to let go of its end of the master after its next read.
    let_go: Arc<AtomicBool>,
    /// Hands the reader thread a channel to wait on: it stops reading the pty until
    /// that channel says go (a consumer that stalls).
    stall: crossbeam_channel::Sender<Receiver<()>>,
    eof: bool,
}

impl Tui {
    /// `avc-tui --profile bench_shaker --actuator-log <log>` in a 120×40 pty.
    pub fn start(log: &Path) -> Self {
        Self::start_with("bench_shaker", log)
    }

    /// The same with another profile (a name or a path).
    pub fn start_with(profile: &str, log: &Path) -> Self {
        Self::start_args(&[
            "--profile".as_ref(),
            profile.as_ref(),
            "--actuator-log".as_ref(),
            log.as_os_str(),
        ])
    }

    /// `avc-tui ARGS` in a 120×40 pty, started in the crate's directory.
    pub fn start_args(args: &[&std::ffi::OsStr]) -> Self {
        let pty = native_pty_system()
            .openpty(PtySize { rows: ROWS, cols: COLS, pixel_width: 0, pixel_height: 0 })
            .expect("open a pty");
        let mut cmd = CommandBuilder::new(env!("CARGO_BIN_EXE_avc-tui"));
        cmd.args(args);
        cmd.cwd(env!("CARGO_MANIFEST_DIR"));
        cmd.env("TERM", "xterm-256color");
        cmd.env("NO_COLOR", "1");
        // The run log and recordings without --record-dir: not the user's home.
        cmd.env("XDG_STATE_HOME", Path::new(env!("CARGO_TARGET_TMPDIR")).join("xdg-state"));
        let child = pty.slave.spawn_command(cmd).expect("spawn avc-tui");
        drop(pty.slave);
        let mut reader = pty.master.try_clone_reader().expect("reader");
        let writer = pty.master.take_writer().expect("writer");
        let (tx, out) = crossbeam_channel::unbounded();
        let let_go = Arc::new(AtomicBool::new(false));
        let stop = Arc::clone(&let_go);
        let (stall, stalls) = crossbeam_channel::unbounded::<Receiver<()>>();
        std::thread::spawn(move || {
            let mut buf = [0u8; 8192];
            loop {
                match reader.read(&mut buf) {
                    Ok(0) | Err(_) => return,
                    Ok(n) => {
                        if stop.load(Ordering::SeqCst) || tx.send(buf[..n].to_vec()).is_err() {
                            // Dropping `reader` closes this thread's copy of the master.
                            return;
                        }
                        if let Ok(go) = stalls.try_recv() {
                            let _ = go.recv();
                        }
                    }
                }
            }
        });
        Self {
            parser: vt100::Parser::new(ROWS, COLS, 0),
            raw: Vec::new(),
            out,
            writer: Some(writer),
            child,
            master: Some(pty.master),
            let_go,
            stall,
            eof: false,
        }
    }

    pub fn screen(&self) -> String {
        self.parser.screen().contents()
    }

    fn take(&mut self, chunk: Vec<u8>) {
        self.parser.process(&chunk);
        self.raw.extend_from_slice(&chunk);
    }

    /// Feed output until `pred` holds on the screen; panics with the screen at the deadline.
    pub fn wait_for(&mut self, what: &str, pred: impl Fn(&str) -> bool) -> String {
        let end = Instant::now() + DEADLINE;
        loop {
            let s = self.screen();
            if pred(&s) {
                return s;
            }
            match self.out.recv_timeout(end.saturating_duration_since(Instant::now())) {
                Ok(chunk) => self.take(chunk),
                Err(RecvTimeoutError::Timeout) => panic!("timed out waiting for {what}; screen:\n{s}"),
                Err(RecvTimeoutError::Disconnected) => {
                    panic!("the program ended while waiting for {what}; screen:\n{s}")
                }
            }
        }
    }

    pub fn wait_text(&mut self, text: &str) -> String {
        self.wait_for(text, |s| s.contains(text))
    }

    pub fn send(&mut self, keys: &str) {
        let w = self.writer.as_mut().expect("the terminal is open");
        w.write_all(keys.as_bytes()).expect("write keys");
        w.flush().expect("flush");
    }

    /// Read the rest of the output until the pty closes.
    pub fn drain(&mut self) {
        let end = Instant::now() + DEADLINE;
        while !self.eof {
            match self.out.recv_timeout(end.saturating_duration_since(Instant::now())) {
                Ok(chunk) => self.take(chunk),
                Err(RecvTimeoutError::Disconnected) => self.eof = true,
                Err(RecvTimeoutError::Timeout) => panic!("the pty did not close"),
            }
        }
    }

    /// Stop reading the pty (after the reader's next chunk) until `go` is sent to or dropped.
    pub fn stall_reading(&self, go: Receiver<()>) {
        self.stall.send(go).expect("the reader thread runs");
    }

    /// Feed output for `d` of wall time (the process's own output is the pacing).
    pub fn pump_for(&mut self, d: Duration) {
        let end = Instant::now() + d;
        while let Some(left) = end.checked_duration_since(Instant::now()) {
            match self.out.recv_timeout(left) {
                Ok(chunk) => self.take(chunk),
                Err(RecvTimeoutError::Timeout) => return,
                Err(RecvTimeoutError::Disconnected) => {
                    panic!("the program ended; screen:\n{}", self.screen())
                }
            }
        }
    }

    /// Close the terminal under the process: every handle on the pty master
    /// goes (the reader's after its next read; the UI redraws all the time
    /// while the traces move). The kernel then hangs the line up.
    pub fn close_terminal(&mut self) {
        self.let_go.store(true, Ordering::SeqCst);
        drop(self.writer.take());
        drop(self.master.take());
        self.drain();
    }

    /// Wait for the process to end within `limit`; its exit status.
    pub fn wait_exit(&mut self, limit: Duration) -> portable_pty::ExitStatus {
        let end = Instant::now() + limit;
        loop {
            if let Some(status) = self.child.try_wait().expect("try_wait") {
                return status;
            }
            if Instant::now() >= end {
                let _ = self.child.kill();
                panic!("avc-tui did not exit within {limit:?}; screen:\n{}", self.screen());
            }
            if self.eof {
                return self.wait_child(end.saturating_duration_since(Instant::now()));
            }
            // Output keeps coming while the process runs; take it as the pacing.
            match self.out.recv_timeout(Duration::from_millis(10)) {
                Ok(chunk) => self.take(chunk),
                Err(RecvTimeoutError::Disconnected) => self.eof = true,
                Err(RecvTimeoutError::Timeout) => {}
            }
        }
    }

    /// Nothing more to read: wait on the process alone (on a thread, bounded).
    fn wait_child(&mut self, limit: Duration) -> portable_pty::ExitStatus {
        let pid = self.child.process_id().expect("pid");
        let mut killer = self.child.clone_killer();
        let (tx, rx) = crossbeam_channel::bounded(1);
        // The waiter needs the child itself: swap in a handle that is already done.
        let mut child = std::mem::replace(&mut self.child, Box::new(Exited));
        std::thread::spawn(move || {
            let _ = tx.send(child.wait());
        });
        match rx.recv_timeout(limit) {
            Ok(Ok(status)) => status,
            Ok(Err(e)) => panic!("wait for avc-tui ({pid}): {e}"),
            Err(_) => {
                let _ = killer.kill();
                panic!("avc-tui ({pid}) did not exit within {limit:?} of the end of its output");
            }
        }
    }

    /// The alternate screen was left and the cursor shown after it was entered.
    pub fn restored(&self) -> bool {
        let raw = String::from_utf8_lossy(&self.raw);
        let entered = raw.rfind("\x1b[?1049h").expect("the alternate screen was entered");
        let rest = &raw[entered..];
        rest.contains("\x1b[?1049l") && rest.contains("\x1b[?25h")
    }
}

/// The value in column `col` (0: now, 1: peak, 2: RMS) of a readout row.
pub fn readout(screen: &str, row: &str, col: usize) -> Option<f64> {
    let line = screen.lines().find(|l| l.starts_with(row))?;
    line[row.len()..].split_whitespace().nth(col)?.parse().ok()
}

pub fn log_lines(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path).expect("actuator log").lines().map(String::from).collect()
}

/// Kp 500 typed and applied, the sine started, armed, and an actuator driven.
pub fn arm_excite_and_drive(t: &mut Tui) {
    wait_first_statistics(t);
    excite_and_arm_at_500(t);
    t.wait_for("an actuator to be driven", |s| readout(s, "a1 V", 1).is_some_and(|p| p > 1.0));
}

/// The disarmed screen with the loop's first statistics on it.
pub fn wait_first_statistics(t: &mut Tui) {
    t.wait_for("the first loop statistics", |s| {
        s.contains("DISARMED") && s.contains(" rate ") && !s.contains("waiting for the first statistics")
    });
}

/// Kp 500 typed and applied, the sine started, armed.
pub fn excite_and_arm_at_500(t: &mut Tui) {
    t.send("k500");
    t.wait_text("type Kp: 500_");
    t.send("\r");
    t.wait_text("selected 500");
    t.send("\r");
    t.wait_text("applied 500");
    t.send("x");
    t.wait_text("ON  sine 3.590 Hz");
    t.send("a");
    t.wait_text("ARMED  Kp 500");
}

/// The actuator log shows the bench driven, then made safe, and 0 V last.
pub fn assert_log_ends_safe(row: &str, log: &Path) {
    let lines = log_lines(log);
    let driving = lines.iter().position(|l| l.starts_with("driving:")).expect("it was driving");
    let safe = lines.iter().rposition(|l| l.starts_with("make_safe: actuators at 0 V")).expect("made safe");
    assert!(safe > driving, "{row}: {lines:?}");
    assert_eq!(
        lines.last().map(String::as_str),
        Some("end: last actuator command [0, 0] V"),
        "{row}: {lines:?}"
    );
}

/// Stands in for a child already waited for.
#[derive(Debug)]
struct Exited;

impl portable_pty::ChildKiller for Exited {
    fn kill(&mut self) -> std::io::Result<()> {
        Ok(())
    }
    fn clone_killer(&self) -> Box<dyn portable_pty::ChildKiller + Send + Sync> {
        Box::new(Exited)
    }
}

impl Child for Exited {
    fn try_wait(&mut self) -> std::io::Result<Option<portable_pty::ExitStatus>> {
        Ok(Some(portable_pty::ExitStatus::with_exit_code(0)))
    }
    fn wait(&mut self) -> std::io::Result<portable_pty::ExitStatus> {
        Ok(portable_pty::ExitStatus::with_exit_code(0))
    }
    fn process_id(&self) -> Option<u32> {
        None
    }
}
