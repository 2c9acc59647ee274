//! The status line: drawn on a real terminal (a pseudo-terminal made by util-linux `script`),
//! absent when stderr is a pipe.

mod common;

use common::terminal::Terminal;

#[test]
fn a_terminal_shows_the_status_line_while_the_run_goes() {
    let (screen, _rrd, _dir) = Terminal::run(80, "--duration 4 --speed 4").finish();
    assert!(screen.contains("EXIT=0"), "{screen}");
    // Redrawn as the run goes: several different sim times, each with the step and the error.
    let mut times: Vec<&str> = screen
        .match_indices("/4.0 s · step ")
        .map(|(i, _)| {
            screen[..i]
                .rsplit(|c: char| !(c.is_ascii_digit() || c == '.'))
                .next()
                .unwrap()
        })
        .collect();
    times.dedup();
    assert!(times.len() >= 3, "{times:?} in {screen}");
    assert!(screen.contains("|ODO − GT|"), "{screen}");
    // Cleared before the summary, which is printed as without a terminal.
    assert!(screen.contains("summary:"), "{screen}");
    assert!(
        screen.contains("saved the initial state and 80 steps to"),
        "{screen}"
    );
}

#[test]
fn a_pipe_gets_no_status_line() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("run.rrd");
    let o = common::odolab(&[
        "run",
        "--duration",
        "2",
        "--speed",
        "4",
        "--save",
        rrd.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    assert_eq!(common::stderr(&o), "", "nothing but errors on stderr");
    assert!(!String::from_utf8_lossy(&o.stdout).contains(" s · step "));
}
