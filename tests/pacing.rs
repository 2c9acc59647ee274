//! Pacing and stopping: a paced run acts on Ctrl-C within a fraction of a step however slow its
//! pace, a second Ctrl-C still closes the file, and speeds no sleep can honour are refused.

mod common;

use common::{assert_bad_input, rrd};
use odolab::viz::paths;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Starts `odolab run ARGS --save PATH` and waits (generously) until it has started stepping;
/// keep the returned lines until the child exits (they read its stdout).
fn start_run(args: &[&str], path: &std::path::Path) -> (Child, common::Lines) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_odolab"))
        .arg("run")
        .args(args)
        .args(["--save", path.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = common::Lines::read(child.stdout.take().unwrap());
    stdout.wait_for("running ");
    (child, stdout)
}

/// The file is whole: readable, with the summary the run writes when it closes the file.
fn assert_closed_with_summary(path: &std::path::Path) {
    let contents = rrd::read(path);
    let rows = rrd::rows_per_entity(&contents.recording);
    assert!(
        rows.get(&format!("/{}", paths::X_ODO))
            .is_some_and(|&n| n >= 1),
        "{rows:?}"
    );
    let summary = rrd::static_value::<rerun::components::Text>(
        &contents.recording,
        paths::EXPERIMENT_SUMMARY,
        rerun::TextDocument::descriptor_text().component,
    )
    .expect("the summary, written when the file is closed");
    assert!(
        summary[0].as_str().contains("APE rmse (evo)"),
        "{}",
        summary[0].as_str()
    );
}

#[test]
fn ctrl_c_during_a_long_pacing_sleep_stops_at_once() {
    // At 0.001× real time the first 50 ms step falls due 50 s after the start: the run is
    // asleep when the signal comes, and must not finish the sleep first.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("slow.rrd");
    let (child, _stdout) = start_run(&["--duration", "1", "--speed", "0.001"], &path);
    let sent = Instant::now();
    common::interrupt(&child);
    let out = child.wait_with_output().unwrap();
    let took = sent.elapsed();
    assert_eq!(out.status.code(), Some(130), "{}", common::stderr(&out));
    // Far less than the 50 s the sleep had left (and generous for a loaded machine).
    assert!(took < Duration::from_secs(20), "took {took:?} to stop");
    assert_closed_with_summary(&path);
}

#[test]
fn a_second_ctrl_c_still_closes_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("twice.rrd");
    let (child, _stdout) = start_run(&["--duration", "600", "--speed", "1"], &path);
    common::interrupt(&child);
    common::interrupt(&child);
    let out = child.wait_with_output().unwrap();
    let err = common::stderr(&out);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted"), "{err}");
    assert_closed_with_summary(&path);
}

#[test]
fn speeds_no_sleep_can_honour_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("slow.toml");
    std::fs::write(&cfg, "speed = 1e-300\n").unwrap();
    // These panicked (exit 101) converting the pacing delay into a Duration.
    assert_bad_input(&[
        &["run", "--duration", "2", "--speed", "5e-324"],
        &["run", "--duration", "2", "--speed", "1e-300"],
        &["run", "--duration", "2", "--config", cfg.to_str().unwrap()],
    ]);
}
