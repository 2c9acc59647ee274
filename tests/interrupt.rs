//! Ctrl-C mid-run: odolab flushes, closes a valid file holding every acquired step, exits 130.

mod common;

use common::rrd;
use odolab::viz::paths;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn ctrl_c_keeps_every_acquired_step_and_exits_130() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("interrupted.rrd");
    // Paced at real time so the run is still going when the signal comes.
    let spawned = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_odolab"))
        .args([
            "run",
            "--speed",
            "1",
            "--duration",
            "600",
            "--save",
            path.to_str().unwrap(),
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout_lines = common::Lines::read(child.stdout.take().unwrap());
    // The run has begun acquiring; it is paced to real time, so let 2.5 s of it pass (a
    // duration of the experiment, not a guess at how fast this machine is).
    stdout_lines.wait_for("running");
    let running = Instant::now();
    std::thread::sleep(Duration::from_millis(2500));
    let sent = Instant::now();
    common::interrupt(&child);
    let out = child.wait_with_output().unwrap();
    let exited = Instant::now();
    let stdout = stdout_lines.all();
    assert!(
        sent.elapsed() < Duration::from_secs(5),
        "took {:?} to stop",
        sent.elapsed()
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    // The summary names the steps acquired; the file holds exactly those, for every entity.
    let steps = common::summary_steps(&stdout).expect("a summary") as usize;
    // Real-time pacing at 20 steps/s: never more than the wall time from the start to the exit
    // allows (the signal itself may take a while to arrive on a busy machine), and at least half
    // of the 2.5 s after the run was under way (a busy machine may lag).
    let wall = exited.duration_since(spawned).as_secs_f64();
    assert!(
        steps >= 25 && steps as f64 <= 20.0 * wall + 2.0,
        "{steps} steps, signalled {:.2} s after the run began, exited {wall:.2} s after the start",
        sent.duration_since(running).as_secs_f64()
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
