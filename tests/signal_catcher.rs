//! The one signal catcher (`avc_tui::signals::Catcher`) on signals raised in
//! this test process: the terminal UI's kind sends `Quit` to the control
//! thread's channel and then tells the UI, once; the headless kind sets its
//! stop flag and hands later signals to its callback. One test, so that no
//! other catcher in this process sees the signals. Waits are on channels.
//! Each mode's handler path on its own, without signals, is tested in
//! `src/signals.rs`.

use std::sync::atomic::Ordering;
use std::time::Duration;

use avc_tui::control::Command;
use avc_tui::signals::{Catcher, Signal};
use signal_hook::consts::{SIGHUP, SIGTERM};
use signal_hook::low_level::raise;

const LIMIT: Duration = Duration::from_secs(10);

#[test]
fn the_catcher_quits_the_loop_once_or_sets_the_flag() {
    // The terminal UI's catcher: Quit to the control thread, then the UI.
    let (commands, control) = crossbeam_channel::unbounded();
    let catcher = Catcher::quit_loop(commands).unwrap();
    assert_eq!(catcher.received(), None);
    raise(SIGHUP).unwrap();
    let ui = catcher.caught();
    assert_eq!(ui.wake().recv_timeout(LIMIT), Ok(SIGHUP));
    assert_eq!(ui.first(), Some(Signal::SIGHUP));
    // The control thread's Quit was sent before the UI heard of it.
    assert!(matches!(control.try_recv(), Ok(Command::Quit)));
    assert_eq!(catcher.received(), Some(Signal::SIGHUP));
    assert_eq!(catcher.received().unwrap().exit_status(), 129);
    // A second signal is ignored: no second Quit, nothing more for the UI,
    // the first one kept. Dropping the catcher joins its thread, so the
    // second signal has been handled when the drop returns.
    raise(SIGTERM).unwrap();
    drop(catcher);
    assert!(control.try_recv().is_err(), "a second Quit");
    assert!(ui.wake().try_recv().is_err());

    // The headless runner's catcher: the flag, then the callback. Two
    // different signals raised: whichever the catcher's thread takes first
    // sets the flag, the other one is the callback's.
    let (again_tx, again) = crossbeam_channel::unbounded();
    let catcher = Catcher::stop_flag(move |s| {
        let _ = again_tx.send(s);
    })
    .unwrap();
    assert!(!catcher.flag().load(Ordering::SeqCst));
    assert_eq!(catcher.received(), None);
    raise(SIGTERM).unwrap();
    raise(SIGHUP).unwrap();
    let later = again.recv_timeout(LIMIT).expect("the later signal reaches the callback");
    assert!(catcher.flag().load(Ordering::SeqCst));
    let first = catcher.received().expect("the first signal is kept");
    let mut both = [first.raw(), later.raw()];
    both.sort_unstable();
    assert_eq!(both, [SIGHUP, SIGTERM], "one first, the other later");
    drop(catcher);
    assert!(again.try_recv().is_err(), "one callback");
}
