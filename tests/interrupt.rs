//! Ctrl-C mid-run: odolab flushes, closes a valid file holding every acquired step, exits 130.

mod common;

use common::rrd;
use common::terminal::StatusLine;
use odolab::viz::paths;
use std::time::{Duration, Instant};

#[test]
fn ctrl_c_keeps_every_acquired_step_and_exits_130() {
    // Paced at real time so the run is still going when the signal comes; its stderr is a
    // terminal, so the status line shows how far it got.
    let spawned = Instant::now();
    let run = StatusLine::run("--speed 1 --duration 600");
    // Signalled once the run has acquired 25 steps, however long that takes on this machine.
    let shown = run.wait_for_step(25);
    let sent = Instant::now();
    run.interrupt();
    let (code, stdout, stderr, path, _dir) = run.finish();
    let exited = Instant::now();
    // It stopped on the signal, not at the end of its 600 s.
    assert!(
        sent.elapsed() < Duration::from_secs(5),
        "took {:?} to stop",
        sent.elapsed()
    );
    assert_eq!(code, Some(130), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    // The summary names the steps acquired; the file holds exactly those, for every entity.
    let steps = common::summary_steps(&stdout).expect("a summary") as usize;
    // Every step the status line had shown was kept, and real-time pacing at 20 steps/s never
    // allows more than the wall time from the start to the exit.
    let wall = exited.duration_since(spawned).as_secs_f64();
    assert!(
        steps as u64 >= shown && steps as f64 <= 20.0 * wall + 2.0,
        "{steps} steps, step {shown} shown before the signal, exited {wall:.2} s after the start"
    );
    rrd::assert_every_step_kept(&path, steps as u64);
    let contents = rrd::read(&path);
    // The summary table made it into the file too.
    let summary = rrd::static_value::<rerun::components::Text>(
        &contents.recording,
        paths::EXPERIMENT_SUMMARY,
        rerun::TextDocument::descriptor_text().component,
    )
    .expect("a summary document");
    assert!(
        summary[0].as_str().contains("APE rmse (evo)"),
        "{}",
        summary[0].as_str()
    );
}
