//! A recording that cannot be written any more mid-run (here: a FIFO whose reader goes away
//! after 1 MB, so writes fail with EPIPE as they would with ENOSPC on a full disk) stops the
//! run early with a message naming the file and the cause; the summary of what was acquired
//! is still printed.

mod common;

use std::io::Read;
use std::process::Command;

#[test]
fn a_recording_that_fails_mid_run_stops_the_run_with_the_cause() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("recording.rrd");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || {
            let mut first = vec![0u8; 1 << 20];
            std::fs::File::open(&fifo)
                .unwrap()
                .read_exact(&mut first)
                .unwrap();
            first // dropped here: the writer's next write fails
        })
    };
    let o = common::odolab(&[
        "run",
        "--save",
        fifo.to_str().unwrap(),
        "--duration",
        "3600",
    ]);
    let got = reader.join().unwrap();
    let err = common::stderr(&o);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let last = err.lines().last().unwrap();
    assert!(
        last.starts_with(&format!("odolab: error: cannot write {}", fifo.display()))
            && last.contains("Broken pipe"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    // It stopped long before the hour's 72 000 steps, and said what it had acquired.
    let steps = common::summary_steps(&out).expect("the summary is printed");
    assert!(
        steps < 72_000 / 2,
        "{steps} steps acquired after the file failed"
    );
    assert!(got.starts_with(b"RRF2"), "an .rrd stream was written");
}
