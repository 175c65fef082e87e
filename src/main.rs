//! The `avc-tui` binary: parses the command line and hands over to a client of
//! the core (model report, kinematics, headless runner, the terminal UI).
//! Exit status: 0 on success, 2 for a bad profile or bad arguments (an
//! unusable `--out` included), 130/143/129 when SIGINT/SIGTERM/SIGHUP stopped
//! a headless run or the terminal UI, 1 otherwise (README "Exit status").

use std::io::Write;
use std::process::ExitCode;

use avc_tui::profile::ProfileError;

mod cli;

fn main() -> ExitCode {
    let closed = cli::closed_streams();
    if !closed.is_empty() {
        // Nothing has run and nothing is written (README "Exit status": 1).
        cli::print_err(&format!(
            "error: {} closed: the output would be lost (redirect it to /dev/null to discard it)\n",
            closed.join(" and ")
        ));
        return ExitCode::FAILURE;
    }
    match cli::run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            // A full or closed stderr must not turn the status into a panic's
            // 101: the message is lost, the status stays documented.
            if let Some(cli::CommandLine(e)) = err.downcast_ref::<cli::CommandLine>() {
                let text = e.render().to_string();
                if e.use_stderr() {
                    cli::print_err(&cli::printable(&text));
                } else if cli::print_out(&text).is_err() {
                    return ExitCode::FAILURE;
                }
                return ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(2));
            }
            if let Some(i) = err.downcast_ref::<cli::signals::Interrupted>() {
                let _ = writeln!(std::io::stderr().lock(), "avc-tui: {i}");
                return ExitCode::from(i.signal.exit_status());
            }
            let _ = writeln!(std::io::stderr().lock(), "error: {}", cli::printable(&format!("{err:#}")));
            if err.downcast_ref::<ProfileError>().is_some() || err.downcast_ref::<cli::UsageError>().is_some()
            {
                ExitCode::from(2)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn control_characters_are_escaped_and_text_kept() {
        assert_eq!(
            super::cli::printable("kind \u{1b}[31mred\r\n\tok é"),
            "kind \\u{1b}[31mred\\u{d}\n\tok é"
        );
        // Bidirectional overrides would reorder what the reader sees.
        assert_eq!(super::cli::printable("a\u{202e}b"), "a\\u{202e}b");
    }
}
