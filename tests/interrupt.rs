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
    let child = Command::new(env!("CARGO_BIN_EXE_odolab"))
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
    std::thread::sleep(Duration::from_millis(2500));
    let sent = Instant::now();
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let out = child.wait_with_output().unwrap();
    assert!(
        sent.elapsed() < Duration::from_secs(5),
        "took {:?} to stop",
        sent.elapsed()
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    // The summary names the steps acquired; the file holds exactly those, for every entity.
    let steps = common::summary_steps(&stdout).expect("a summary") as usize;
    assert!(
        (20..=80).contains(&steps),
        "{steps} steps in ~2.5 s at real time"
    );
    let contents = rrd::read(&path);
    let rows = rrd::rows_per_entity(&contents.recording);
    for entity in paths::per_step_entities() {
        assert_eq!(
            rows.get(&format!("/{entity}")),
            Some(&(steps + 1)),
            "{entity}: {rows:?}"
        );
    }
    // The summary table made it into the file too.
    let summary = rrd::static_value::<rerun::components::Text>(
        &contents.recording,
        paths::EXPERIMENT_SUMMARY,
        rerun::TextDocument::descriptor_text().component,
    )
    .expect("a summary document");
    assert!(summary[0].as_str().contains("RMS position error"));
}
