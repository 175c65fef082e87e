//! Command line (clap derive). `--help` is the reference; the README has examples.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

/// `println!` for command output: a closed pipe (`| head`) ends it quietly
/// instead of panicking. For functions returning `anyhow::Result`.
macro_rules! outln {
    () => { $crate::cli::print_out("\n")? };
    ($($t:tt)*) => { $crate::cli::print_out(&format!("{}\n", format_args!($($t)*)))? };
}

/// `print!` counterpart of [`outln!`].
macro_rules! out {
    ($($t:tt)*) => { $crate::cli::print_out(&format!($($t)*))? };
}

/// `eprintln!` that never panics: a full or closed stderr (`2>/dev/full`)
/// loses the line, and the exit status stays the documented one.
macro_rules! errln {
    ($($t:tt)*) => { $crate::cli::print_err(&format!("{}\n", format_args!($($t)*))) };
}

mod commission_cmd;
mod fit_cmd;
mod fit_figures;
mod fit_figures_svg;
mod headless_cmd;
mod kinematics_cmd;
mod model_cmd;
mod replay_cmd;
mod rpi_cmd;
pub mod signals;
mod tui_cmd;

/// `--profile`'s help: where a name is looked for, in order (the order of
/// `avc_tui::profile::profile_search_dirs`).
pub(crate) const PROFILE_HELP: &str = concat!(
    "Profile: a NAME, looked up as NAME.toml in each directory of $AVC_PROFILES (a path list), then in ",
    "./profiles, then among the profiles built into avc-tui (bench_dspace, bench_shaker, bench_sweep, ",
    "kuka_circle, kuka_helix, kuka_impulse); or a path to a .toml file (anything containing / or ending in .toml)"
);

/// "1 mode", "2 modes": `n` and `noun`, plural unless `n` is 1.
pub(crate) fn plural(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// A bad combination of arguments that clap cannot catch (exit status 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// `--help`'s paragraph on how to start (clap's long about).
const HOW_TO_START: &str = "\
Active vibration control bench: the model, a simulated twin of the bench, headless experiments, \
and a terminal UI that runs the twin or the Raspberry Pi bench.

How to start: with no subcommand and no --headless, avc-tui opens the terminal UI. \
`avc-tui --profile bench_shaker` runs the simulated shaker bench live, disarmed: `a` arms, `x` \
starts the sine, `+`/`-` and Enter set the gain, `S` measures the settling time, `?` lists every \
key, `q` quits (every way out leaves the actuators at 0 V). `avc-tui --headless --profile \
bench_shaker` runs the profile's experiment plan without a UI and writes out/bench_shaker; \
`avc-tui model --profile bench_shaker` prints the model. The shipped profiles are built in. \
docs/reference.md in the sources lists every flag.";

/// `--help`'s examples (clap's after-help).
const EXAMPLES: &str = "\
Examples:
  avc-tui --profile bench_shaker                    the terminal UI on the simulated shaker bench
  avc-tui --profile bench_shaker --ascii            the same in ASCII only (NO_COLOR=1: no colours)
  avc-tui --profile bench_shaker --backend rpi      the terminal UI on the Raspberry Pi bench
  avc-tui --headless --profile kuka_circle          the robot's circle plan, results in out/kuka_circle
  avc-tui --headless --profile bench_shaker --json  the Figs 5 and 7 plan, the summary as JSON
  avc-tui model --profile bench_shaker              modes, FRF table, stability limit
  avc-tui kinematics fk --deg 0,90,0,0,0,90,0       the flange pose of seven joint angles
  avc-tui fit --help                                identification from recordings or figures";

const HEADLESS: &str = "Headless (--headless)";
const TUI: &str = "Terminal UI (no subcommand, no --headless)";
const HARDWARE: &str = "Bench (both modes)";

#[derive(Debug, Parser)]
#[command(
    name = "avc-tui",
    version,
    about = "Active vibration control bench: model, simulated bench, headless experiments, terminal UI \
             (no subcommand: the terminal UI; --help: how to start)",
    long_about = HOW_TO_START,
    after_help = "Examples: avc-tui --profile bench_shaker (the UI), avc-tui --headless --profile kuka_circle",
    after_long_help = EXAMPLES
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Run the profile's experiment plan without a terminal UI.
    #[arg(long, help_heading = HEADLESS)]
    pub headless: bool,
    #[command(flatten)]
    pub run: RunArgs,
}

#[derive(Debug, Args)]
pub struct RunArgs {
    #[arg(long, short, help = PROFILE_HELP)]
    pub profile: Option<String>,
    /// Output directory for results (default: out/<profile>).
    ///
    /// The results appear there only once the whole run has succeeded. DIR
    /// must be absent, empty or an earlier result of avc-tui (recognised by
    /// its `.avc-tui-result` marker and holding only the files that marker
    /// lists, unchanged); anything else — a user's files, the profiles
    /// directory, the current directory, a file, a symbolic link — is refused
    /// with exit status 2 before any case runs, and left as it was. An
    /// earlier result is not deleted but kept beside as DIR.previous, so a
    /// re-run never loses the last result and at most two are kept (the one
    /// already in DIR.previous, checked the same way, is deleted). Ctrl-C
    /// (SIGINT), SIGTERM or SIGHUP stop the run and remove what it wrote:
    /// exit status 130, 143 or 129, DIR as it was. Leftovers
    /// `DIR.tmp-<pid>-<n>` of runs killed with SIGKILL are removed by the
    /// next run into the same place.
    #[arg(long, value_name = "DIR", help_heading = HEADLESS)]
    pub out: Option<PathBuf>,
    /// Print the summary as JSON on stdout instead of a table.
    #[arg(long, help_heading = HEADLESS)]
    pub json: bool,
    /// Worker threads for independent cases (default: available cores).
    #[arg(long, help_heading = HEADLESS)]
    pub jobs: Option<usize>,
    /// Run a plan estimated at more control ticks than the cap (2e10, about
    /// an hour on a Raspberry Pi 3 B+), up to N.
    #[arg(long, value_name = "N", help_heading = HEADLESS)]
    pub allow_ticks: Option<u64>,
    /// Run a plan estimated to need more memory than the cap (256 MB), up to N MB.
    #[arg(long, value_name = "N", help_heading = HEADLESS)]
    pub allow_memory_mb: Option<u64>,
    /// Run a plan estimated to write more than the cap (1024 MB), up to N MB.
    #[arg(long, value_name = "N", help_heading = HEADLESS)]
    pub allow_output_mb: Option<u64>,
    /// Which bench to run: the simulated twin, or the Raspberry Pi hardware
    /// (MCP3008 on SPI, PWM into the DRV2700s; see docs/raspberry-pi.md).
    #[arg(long, value_enum, default_value_t = Backend::Sim, help_heading = HARDWARE)]
    pub backend: Backend,
    /// With --backend rpi: arm even when the control thread could not get
    /// SCHED_FIFO or locked memory (arming is refused without them: the
    /// loop's deadlines are then not kept).
    #[arg(long, help_heading = HARDWARE)]
    pub allow_no_rt: bool,
    /// Terminal UI: most redraws per second (1..=60).
    #[arg(long, default_value_t = 15.0, help_heading = TUI)]
    pub fps: f64,
    /// Terminal UI: disarm when the UI has sent no heartbeat for this long
    /// while armed, s (0.1..=60).
    #[arg(long, default_value_t = 1.0, help_heading = TUI)]
    pub dead_man_s: f64,
    /// Terminal UI: ASCII characters only (no braille dots, no box drawing);
    /// also chosen when TERM is linux, vt100 or dumb. NO_COLOR turns colours off.
    #[arg(long, help_heading = TUI)]
    pub ascii: bool,
    /// Terminal UI: log each make-safe, the first drive after it and the
    /// last actuator command at exit to this file, which must not exist yet.
    #[arg(long, value_name = "FILE", help_heading = TUI)]
    pub actuator_log: Option<PathBuf>,
    /// Terminal UI: the wall clock sleeps to N µs before each deadline and
    /// spins the rest, for a loop on time on a host that wakes sleeping
    /// threads late (a desktop, a virtual machine). Shorter than one period;
    /// 0 turns it off. Default on the simulated bench: 300 µs, at most half
    /// a period; with --backend rpi always off (the Pi's loop runs SCHED_FIFO,
    /// which the kernel throttles when it spins), and a non-zero N is refused.
    #[arg(long, value_name = "N", help_heading = TUI)]
    pub spin_us: Option<u64>,
    /// Terminal UI: run the control thread alone on CPU N and the UI's
    /// threads on the others, or `off`. Default on the simulated bench with
    /// two CPUs or more: the last CPU the process may use; with --backend rpi
    /// the profile's `[chain.hardware] rt_cpu` pins the loop instead. A CPU
    /// given here or as rt_cpu that the kernel refuses stops the start
    /// (exit 2); a refused default warns and the loop runs unpinned.
    #[arg(long, value_name = "N|off", help_heading = TUI)]
    pub loop_cpu: Option<String>,
    /// Terminal UI: where recordings (R) and the run log go (default: the
    /// per-user state directory, $XDG_STATE_HOME/avc-tui or
    /// ~/.local/state/avc-tui). Created if missing; files are only ever
    /// created new, never overwritten. The UI's exit line names the directory.
    #[arg(long, value_name = "DIR", help_heading = TUI)]
    pub record_dir: Option<PathBuf>,
    /// Terminal UI, simulated bench: the headless result whose settling
    /// times the settling-vs-Kp plot shows as the prediction (default:
    /// out/<profile>, when it holds a complete result of the same profile).
    #[arg(long, value_name = "DIR", help_heading = TUI)]
    pub prediction: Option<PathBuf>,
    /// Terminal UI, --backend rpi: the commissioning record to check
    /// (default: beside the profile, <profile stem>.commissioning.json).
    /// Without a passed hardware record that matches the profile, the UI
    /// refuses to start with an actuator limit above 35 V.
    #[arg(long, value_name = "FILE", help_heading = HARDWARE)]
    pub commissioning: Option<PathBuf>,
}

/// The bench behind the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Backend {
    /// The simulated twin (modal plant and signal chain), paced in real time
    /// by the terminal UI, on simulated time headless.
    Sim,
    /// The Raspberry Pi bench (MCP3008 on SPI, PWM into the DRV2700s).
    Rpi,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print the modal summary and a short FRF table of a profile's link.
    Model(model_cmd::ModelArgs),
    /// Robot kinematics (KUKA iiwa 7 R800).
    Kinematics(kinematics_cmd::KinematicsArgs),
    /// Identify f1, ζ1 and the sensor circuit from stepped-sine recordings; write a fitted profile.
    Fit(Box<fit_cmd::FitArgs>),
    /// Commission the Raspberry Pi bench at a low voltage limit (rest noise,
    /// driver table, sign test, damping check) and write its record: the
    /// hardware bench arms above 35 V only with a record that matches the
    /// profile (docs/raspberry-pi.md, "Commissioning").
    Commission(Box<commission_cmd::CommissionArgs>),
    /// Run recorded MCP3008 codes through the Raspberry Pi bench's logic; log every tick's duties, EN and fault.
    Replay(replay_cmd::ReplayArgs),
}

/// Write to stdout; a reader that stopped (`| head`, a broken pipe) ends the
/// output quietly, any other failure (`>/dev/full`, an I/O error) is an
/// error: exit 1, the message on stderr.
pub fn print_out(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(StdoutFailed(e).into()),
        Ok(()) => Ok(()),
    }
}

/// Writing the command's output to stdout failed (not a reader that stopped).
#[derive(Debug, thiserror::Error)]
#[error("cannot write to stdout: {0}")]
pub struct StdoutFailed(pub std::io::Error);

/// Write to stderr, ignoring failure: stderr is where failures are told, so
/// there is nowhere left to report its own.
pub fn print_err(text: &str) {
    use std::io::Write;
    let mut err = std::io::stderr().lock();
    let _ = err.write_all(text.as_bytes()).and_then(|()| err.flush());
}

/// `text` safe to print on a terminal: control characters (an ANSI escape in
/// a profile's `kind`, a carriage return) are written as `\u{1b}`, newlines
/// and tabs kept.
pub fn printable(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        if c.is_control() && c != '\n' && c != '\t'
            || matches!(c, '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}')
        {
            out.push_str(&format!("\\u{{{:x}}}", c as u32));
        } else {
            out.push(c);
        }
    }
    out
}

/// A path as command output shows it: [`printable`], and a path longer than
/// 240 characters cut in the middle with its length (a 5000-character path
/// is not echoed whole).
pub fn shown(path: &std::path::Path) -> String {
    printable(&avc_tui::profile::load::shown_path(path)).replace(['\n', '\t'], " ")
}

/// Which of stdout and stderr were closed when the program started (`>&-`,
/// `2>&-`). Rust's runtime opens /dev/null on a closed standard descriptor
/// before `main` (so no file the program opens can take its number), and
/// writes to it then succeed and are lost. What tells it from a shell's
/// `>/dev/null` is the mode: the runtime opens it read-write, a redirection
/// (or `Stdio::null()`) write-only. Linux only (`/proc/self/fdinfo`);
/// elsewhere nothing is detected.
pub fn closed_streams() -> Vec<&'static str> {
    [(1, "stdout"), (2, "stderr")]
        .into_iter()
        .filter(|(fd, _)| reopened_on_dev_null(*fd))
        .map(|(_, name)| name)
        .collect()
}

fn reopened_on_dev_null(fd: u32) -> bool {
    let Ok(target) = std::fs::read_link(format!("/proc/self/fd/{fd}")) else { return false };
    if target != std::path::Path::new("/dev/null") {
        return false;
    }
    let Ok(info) = std::fs::read_to_string(format!("/proc/self/fdinfo/{fd}")) else { return false };
    let flags = info.lines().find_map(|l| l.strip_prefix("flags:")).map(str::trim);
    // O_ACCMODE = 3, O_RDWR = 2 (flags are printed in octal).
    flags.and_then(|f| u32::from_str_radix(f, 8).ok()).is_some_and(|f| f & 3 == 2)
}

/// What clap says about the command line (an error, or `--help`), printed
/// by `main` with its status: clap echoes the values it refuses, so an
/// escape sequence in one is escaped before it reaches the terminal.
#[derive(Debug, thiserror::Error)]
#[error("{}", .0.render())]
pub struct CommandLine(pub clap::Error);

pub fn run() -> anyhow::Result<()> {
    use clap::{CommandFactory, FromArgMatches};
    // The help names the state directory as it is for this user.
    let here = tui_cmd::default_record_dir(std::env::var_os("XDG_STATE_HOME"), std::env::var_os("HOME"))
        .map_or_else(
            || "neither XDG_STATE_HOME nor HOME is set: give --record-dir".to_string(),
            |d| format!("here: {}", d.display()),
        );
    let command = Cli::command().mut_arg("record_dir", |a| {
        let long = a.get_long_help().map(|h| format!("{h} ({here})")).unwrap_or_default();
        a.long_help(long)
    });
    let matches = command.try_get_matches().map_err(CommandLine)?;
    let cli = Cli::from_arg_matches(&matches).map_err(CommandLine)?;
    match cli.command {
        Some(Command::Model(args)) => model_cmd::run(&args),
        Some(Command::Kinematics(args)) => kinematics_cmd::run(&args),
        Some(Command::Fit(args)) => fit_cmd::run(&args),
        Some(Command::Commission(args)) => commission_cmd::run(&args),
        Some(Command::Replay(args)) => replay_cmd::run(&args),
        None if cli.headless => headless_cmd::run(&cli.run),
        None => tui_cmd::run(&cli.run),
    }
}

#[cfg(test)]
mod tests {
    /// `--help` says how to start and that no subcommand opens the UI, and
    /// groups the flags under headless, TUI and bench headings.
    #[test]
    fn the_help_says_how_to_start_and_groups_the_flags() {
        use clap::CommandFactory;
        let help = super::Cli::command().render_long_help().to_string();
        assert!(help
            .contains("How to start: with no subcommand and no --headless, avc-tui opens the terminal UI"));
        let at = |s: &str| help.find(s).unwrap_or_else(|| panic!("--help lacks {s:?}:\n{help}"));
        let (headless, tui, bench) =
            (at("Headless (--headless):"), at("Terminal UI (no subcommand"), at("Bench (both modes):"));
        for (flag, heading) in [
            ("--out <DIR>", headless),
            ("--jobs", headless),
            ("--fps", tui),
            ("--record-dir", tui),
            ("--backend", bench),
        ] {
            let f = at(flag);
            let next =
                [headless, tui, bench].into_iter().filter(|&h| h > heading).min().unwrap_or(help.len());
            assert!(f > heading && f < next, "{flag} is not under its heading:\n{help}");
        }
        assert!(at("Examples:") > bench);
    }

    /// `--profile`'s help names every built-in profile.
    #[test]
    fn the_profile_help_names_the_built_in_profiles() {
        let listed =
            super::PROFILE_HELP.split("built into avc-tui (").nth(1).and_then(|r| r.split(')').next());
        let names: Vec<&str> = avc_tui::profile::builtin::names().collect();
        assert_eq!(listed, Some(names.join(", ").as_str()));
    }
}
