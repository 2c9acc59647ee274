//! `odolab check` end to end: the real binary hosts the twin on a free port, runs a student's
//! program (examples/student_odometry.rs, a real ZMQ Remote API client built on odolab's own
//! client library) that steps it over real sockets and publishes through signals, and judges.
//! The Python programs with the official client run in `.ci/checks/student-check.sh`.

mod common;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The example student program cargo builds next to the tests.
fn student() -> PathBuf {
    let odolab = PathBuf::from(env!("CARGO_BIN_EXE_odolab"));
    let dir = odolab.parent().expect("the binary's directory");
    let exe = dir
        .join("examples")
        .join(format!("student_odometry{}", std::env::consts::EXE_SUFFIX));
    assert!(
        exe.exists(),
        "{} (cargo test builds the examples)",
        exe.display()
    );
    exe
}

struct Checked {
    out: Output,
    json: Option<Value>,
    rrd: PathBuf,
    _dir: tempfile::TempDir,
}

impl Checked {
    fn code(&self) -> Option<i32> {
        self.out.status.code()
    }
    fn stdout(&self) -> String {
        String::from_utf8_lossy(&self.out.stdout).into_owned()
    }
    fn stderr(&self) -> String {
        String::from_utf8_lossy(&self.out.stderr).into_owned()
    }
    fn json(&self) -> &Value {
        self.json
            .as_ref()
            .unwrap_or_else(|| panic!("no summary JSON: {}\n{}", self.stdout(), self.stderr()))
    }
}

/// `odolab check --bind tcp://127.0.0.1:* [flags] -- student_odometry [program flags]`.
fn check(flags: &[&str], program: &[&str]) -> Checked {
    let (dir, summary, rrd) = outputs();
    let out = check_command(flags, program, &summary, &rrd)
        .output()
        .expect("run odolab check");
    checked(out, dir, summary, rrd)
}

/// Like [`check`], but a check that has not ended `deadline` after it started is killed and
/// the test fails (a check that never ends must fail the test, not hang the suite).
fn check_within(flags: &[&str], program: &[&str], deadline: Duration) -> Checked {
    let (dir, summary, rrd) = outputs();
    let mut child = check_command(flags, program, &summary, &rrd)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start odolab check");
    let started = Instant::now();
    while child.try_wait().expect("wait for odolab check").is_none() {
        if started.elapsed() > deadline {
            let _ = child.kill();
            let out = child.wait_with_output().expect("collect odolab check");
            panic!(
                "odolab check had not ended {} s after it started\n{}\n{}",
                deadline.as_secs(),
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let out = child.wait_with_output().expect("collect odolab check");
    checked(out, dir, summary, rrd)
}

fn outputs() -> (tempfile::TempDir, PathBuf, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let summary = dir.path().join("summary.json");
    let rrd = dir.path().join("check.rrd");
    (dir, summary, rrd)
}

fn check_command(flags: &[&str], program: &[&str], summary: &Path, rrd: &Path) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_odolab"));
    cmd.arg("check")
        .args(["--bind", "tcp://127.0.0.1:*", "--scene", "circle"])
        .arg("--summary")
        .arg(summary)
        .arg("--save")
        .arg(rrd)
        .args(flags)
        .arg("--")
        .arg(student())
        .args(program);
    cmd
}

fn checked(out: Output, dir: tempfile::TempDir, summary: PathBuf, rrd: PathBuf) -> Checked {
    let json = std::fs::read_to_string(&summary)
        .ok()
        .map(|s| serde_json::from_str(&s).expect("the summary is JSON"));
    Checked {
        out,
        json,
        rrd,
        _dir: dir,
    }
}

fn f(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} is not a number: {}", v[key]))
}

fn size(p: &Path) -> u64 {
    std::fs::metadata(p).map(|m| m.len()).unwrap_or(0)
}

#[test]
fn a_correct_euler_program_matches_the_reference_to_rounding_and_passes() {
    let c = check(&["--stop-after", "5"], &[]);
    assert_eq!(c.code(), Some(0), "{}\n{}", c.stdout(), c.stderr());
    let j = c.json();
    assert_eq!(j["verdict"], "pass", "{j:#}");
    // 5 s at dt = 0.05: 100 steps, and the initial state: 101 poses.
    assert_eq!(j["steps"], 100, "{j:#}");
    assert_eq!(j["student_poses"], 101);
    let dev = f(j, "student_max_deviation_from_reference_m");
    assert!(dev <= 1e-9, "deviation {dev}");
    // The same path as the reference, so the same APE against GT, to rounding.
    let (yours, reference) = (f(j, "student_ape_trans_rmse_m"), f(j, "ape_trans_rmse_m"));
    assert!(
        reference > 1e-4,
        "the circle scene's odometry drifts: {reference}"
    );
    assert!((yours - reference).abs() <= 1e-9, "{yours} vs {reference}");
    assert_eq!(j["reference_integrator"], "euler");
    assert_eq!(j["program"]["exited_normally"], true);
    assert_eq!(j["thresholds"]["max_deviation_from_reference_m"], 1e-6);
    // The program's output went through, prefixed, and the twin said where it served.
    let out = c.stdout();
    assert!(
        out.contains("program │ R = 0.0975 m, L_half = 0.1655 m"),
        "{out}"
    );
    assert!(
        out.starts_with("odolab check: the twin serves on tcp://127.0.0.1:"),
        "{out}"
    );
    assert!(size(&c.rrd) > 10_000, "the recording was written");
}

#[test]
fn swapped_wheels_fail_with_exit_1_naming_the_first_failed_criterion() {
    let c = check(&["--stop-after", "5"], &["--mistake", "swap"]);
    assert_eq!(c.code(), Some(1), "{}\n{}", c.stdout(), c.stderr());
    let j = c.json();
    assert_eq!(j["verdict"], "fail");
    assert!(
        f(j, "student_max_deviation_from_reference_m") > 1e-3,
        "{j:#}"
    );
    let err = c.stderr();
    let last = err.trim_end().lines().last().unwrap_or_default();
    assert_eq!(
        last,
        "odolab check: FAIL — matches_reference: max deviation from the reference 8.431e-1 m \
         (allowed 1.0e-6 m)",
        "{err}"
    );
}

#[test]
fn a_program_that_publishes_nothing_is_still_run_shown_and_fails() {
    let c = check(&["--stop-after", "2"], &["--mistake", "silent"]);
    assert_eq!(c.code(), Some(1), "{}\n{}", c.stdout(), c.stderr());
    let j = c.json();
    assert_eq!(j["verdict"], "fail");
    assert_eq!(j["student_poses"], 0);
    assert!(j["student_max_deviation_from_reference_m"].is_null());
    assert_eq!(j["mistakes"], serde_json::json!(["nothing_published"]));
    let diagnosis = j["diagnosis"][0].as_str().unwrap_or_default();
    assert!(
        diagnosis.contains("sim.setFloatArrayProperty(sim.handle_scene, 'signal.odolab.pose'"),
        "says what to add: {diagnosis}"
    );
    assert!(
        c.stderr()
            .contains("FAIL — estimate_published: nothing published"),
        "{}",
        c.stderr()
    );
    // The reference still ran over the whole check.
    assert_eq!(j["steps"], 40);
    assert!(size(&c.rrd) > 10_000);
}

#[test]
fn the_older_float_signals_are_read_too() {
    let c = check(&["--stop-after", "2"], &["--mistake", "legacy"]);
    let j = c.json();
    assert_eq!(j["student_poses"], 41, "{}", c.stderr());
    assert!(f(j, "student_max_deviation_from_reference_m") <= 1e-9);
}

#[test]
fn a_crash_half_way_is_reported_and_what_was_acquired_is_kept() {
    let c = check(&[], &["--mistake", "crash"]);
    assert_eq!(c.code(), Some(1), "{}\n{}", c.stdout(), c.stderr());
    let j = c.json();
    assert_eq!(j["program"]["exit_code"], 1, "{j:#}");
    assert_eq!(j["program"]["exited_normally"], false);
    // It crashed after its 20th step: those 20 and the initial state were observed.
    assert_eq!(j["steps"], 20, "{j:#}");
    assert!(c.stderr().contains("program ! Traceback"), "{}", c.stderr());
    assert!(size(&c.rrd) > 10_000);
}

#[test]
fn a_program_that_never_ends_is_stopped_after_the_timeout() {
    let c = check(&["--timeout", "3"], &["--mistake", "hang", "--steps", "10"]);
    assert_eq!(c.code(), Some(1), "{}\n{}", c.stdout(), c.stderr());
    let j = c.json();
    assert_eq!(j["program"]["timed_out"], true, "{j:#}");
    assert_eq!(j["steps"], 10);
}

/// A program that steps as fast as it can and never stops: the twin always has a step to
/// report, and `--timeout` must still end it (it once was only looked at when the twin had
/// been quiet for 50 ms, so such a program ran on forever).
#[test]
fn a_program_stepping_without_end_is_stopped_after_the_timeout() {
    let c = check_within(&["--timeout", "3"], &[], Duration::from_secs(120));
    assert_eq!(c.code(), Some(1), "{}\n{}", c.stdout(), c.stderr());
    let j = c.json();
    assert_eq!(j["program"]["timed_out"], true, "{j:#}");
    assert!(f(j, "steps") >= 1.0, "{j:#}");
    assert!(f(j, "student_poses") >= 1.0, "{j:#}");
}

#[test]
fn an_unstepped_program_runs_while_the_twin_keeps_its_own_clock() {
    let c = check(&["--stop-after", "1"], &["--free"]);
    let j = c.json();
    // The twin ran 1 s in real time on its own and pressed Stop; the program saw it and ended.
    assert_eq!(j["steps"], 20, "{j:#}");
    assert_eq!(j["program"]["exited_normally"], true);
    assert!(f(j, "student_poses") >= 1.0);
}

#[test]
fn a_port_in_use_is_bad_input_on_one_line() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let endpoint = format!("tcp://127.0.0.1:{}", taken.local_addr().unwrap().port());
    common::assert_bad_input(&[
        &["check", "--bind", &endpoint, "--", "true"],
        &["check", "--bind", "tcp://127.0.0.1:*"],
        &[
            "check",
            "--stop-after",
            "1",
            "--duration",
            "1",
            "--",
            "true",
        ],
    ]);
}
