//! The control loop's period jitter on the wall clock with no UI attached:
//! the baseline for the TUI figures of `tui_pty_measure` (same profile,
//! same telemetry settings as the binary, telemetry drained and dropped).
//!
//! ```sh
//! cargo run --release --example loop_jitter -- [--profile bench_shaker] [--seconds 10] [--rate 1500]
//!     [--spin-us N]
//! ```
//!
//! `--spin-us N` gives the wall clock a spin margin of N µs (default 0: off;
//! the TUI's default is `avc-tui --help`'s). The line printed ends with the
//! process's CPU time over the run, in % of one core: the spin's cost.

use std::time::{Duration, Instant};

use clap::Parser;

use avc_tui::bench::sim::SimBench;
use avc_tui::control::{spin_margin, Command, ControlLoop, Controller, SpawnOptions, WallClock};
use avc_tui::model::build::build_model;
use avc_tui::profile::load_profile;

/// The control loop's period jitter on the wall clock, no UI attached.
#[derive(Parser)]
struct Args {
    /// Profile name (or path).
    #[arg(long, default_value = "bench_shaker")]
    profile: String,
    /// Length of the run, s.
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
    /// Loop rate, Hz (the profile's is replaced).
    #[arg(long, default_value_t = 1500.0)]
    rate: f64,
    /// The wall clock's spin margin, µs (0: off).
    #[arg(long, default_value_t = 0)]
    spin_us: u64,
}

fn main() {
    let Args { profile, seconds, rate, spin_us } = Args::parse();
    let mut profile = load_profile(&profile).expect("profile");
    let spin = spin_margin(spin_us, rate).unwrap_or_else(|e| panic!("--spin-us: {e}"));
    profile.controller.sample_rate_hz = rate;
    let model = build_model(&profile).expect("model");
    let bench = SimBench::from_profile(&model, &profile).expect("bench");
    let controller = Controller::from_profile(&profile.controller).expect("controller");
    let lp = ControlLoop::new(bench, WallClock::with_spin(spin), controller, rate).expect("loop");
    let options = SpawnOptions {
        telemetry_capacity: 4096,
        frame_every: (rate / 500.0).round().max(1.0) as u64,
        stats_every_s: 0.25,
        ..SpawnOptions::default()
    };
    let h = lp.spawn(options).expect("spawn");
    let (wall0, cpu0) = (Instant::now(), cpu_time());
    let end = Instant::now() + Duration::from_secs_f64(seconds);
    while Instant::now() < end {
        let _ = h.telemetry().recv_timeout(end.saturating_duration_since(Instant::now()));
        for _ in h.telemetry().try_iter() {}
    }
    h.send(Command::Quit).expect("quit");
    let exit = h.join().expect("join");
    let cpu_pct = 100.0 * (cpu_time() - cpu0).as_secs_f64() / wall0.elapsed().as_secs_f64();
    let s = exit.stats;
    println!(
        "no UI, {rate} Hz, spin {spin_us} us, {seconds} s: {} ticks, rate {:.1} Hz, jitter p50 {:.1} p99 {:.1} max {:.0} us, {} missed deadlines, cpu {cpu_pct:.0}% of a core",
        s.ticks, s.achieved_rate_hz, s.jitter_p50_us, s.jitter_p99_us, s.jitter_max_us, s.missed_deadlines
    );
}

/// CPU time of the whole process (all threads) so far.
fn cpu_time() -> Duration {
    use nix::time::{clock_gettime, ClockId};
    clock_gettime(ClockId::CLOCK_PROCESS_CPUTIME_ID).map(Duration::from).expect("process CPU clock")
}
