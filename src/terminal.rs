//! What odolab prints for the user: on stderr while a run goes, plain lines and at most one live
//! status line that those lines are printed above (instead of through); on stdout, the report
//! ([`outln!`]).
//!
//! A leaf module: it knows nothing of the program, so anything that prints can use it.

use indicatif::ProgressBar;
use std::sync::Mutex;

/// Prints a line of the report (what ran, the summary, where the files went) on stdout, like
/// `println!`, but a reader that has gone away (`odolab run | head`) or a stdout that cannot be
/// written is not a fault of the run: the line is dropped and the run, its recording and its
/// files go on to the end (`println!` would panic and leave the recording unfinished).
#[macro_export]
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::terminal::print_out(format_args!($($arg)*))
    };
}

/// What [`outln!`] does.
pub fn print_out(line: std::fmt::Arguments<'_>) {
    use std::io::Write;
    let _ = writeln!(std::io::stdout().lock(), "{line}");
}

/// The status line currently drawn, if any (at most one per process).
static ACTIVE: Mutex<Option<ProgressBar>> = Mutex::new(None);

/// Prints a line for the user on stderr, above the status line when one is drawn.
pub fn say(line: &str) {
    match ACTIVE.lock().ok().as_ref().and_then(|a| a.as_ref()) {
        Some(bar) => bar.println(line),
        None => eprintln!("{line}"),
    }
}

/// Makes `bar` the status line that [`say`] prints above, until [`clear_status_line`].
pub fn set_status_line(bar: &ProgressBar) {
    if let Ok(mut active) = ACTIVE.lock() {
        *active = Some(bar.clone());
    }
}

/// Shows the run's state (running at a speed, paused) on the status line, when one is drawn.
pub fn set_run_state(state: &str) {
    if let Some(bar) = ACTIVE.lock().ok().as_ref().and_then(|a| a.as_ref()) {
        bar.set_prefix(state.to_owned());
    }
}

/// The status line is gone: lines print plainly again.
pub fn clear_status_line() {
    if let Ok(mut active) = ACTIVE.lock() {
        *active = None;
    }
}
