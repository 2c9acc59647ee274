//! The live controls, through a real pseudo-terminal (util-linux `script`): keys typed into the
//! terminal pause, single-step, restart and quit a paced run; the terminal mode is restored.

mod common;

use common::rrd;
use common::terminal::Terminal;
use odolab::viz::paths;
use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};

/// The number before the first non-digit.
fn leading_number(s: &str) -> u64 {
    s.trim_start()
        .split(|c: char| !c.is_ascii_digit())
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

fn records(rrd_path: &Path) -> usize {
    let contents = rrd::read(rrd_path);
    rrd::rows_per_entity(&contents.recording)[&format!("/{}", paths::X_ODO)]
}

#[test]
fn pause_holds_a_single_step_advances_one_and_quit_keeps_everything() {
    let mut term = Terminal::run(200, "--duration 600 --speed 1");
    term.wait_for("keys: space pause");
    term.wait_for(" s · step ");
    term.press(" ");
    let paused_at = leading_number(&term.wait_for("paused at step "));
    // Paused: nothing moves however long the test takes to look; one key, one step.
    term.press("s");
    let stepped_to = leading_number(&term.wait_for("stepped to step "));
    assert_eq!(stepped_to, paused_at + 1);
    term.press("?");
    term.wait_for("keys: space (or p) pause");
    term.press("q");
    let (screen, rrd_path, _dir) = term.finish();
    assert!(screen.contains("EXIT=130"), "{screen}");
    // Every acquired step is in the file: steps 0 ..= stepped_to, and no more.
    assert_eq!(records(&rrd_path), stepped_to as usize + 1, "{screen}");
    // The terminal is back in line mode with echo.
    let stty = &screen[screen.find("EXIT=").unwrap()..];
    assert!(
        stty.contains(" icanon") && !stty.contains("-icanon"),
        "{stty}"
    );
    assert!(
        stty.contains(" echo ") && !stty.contains("-echo "),
        "{stty}"
    );
}

#[test]
fn restart_starts_a_new_segment_from_the_origin() {
    let mut term = Terminal::run(200, "--duration 600 --speed 4");
    term.wait_for(" s · step ");
    term.press("r");
    let from = leading_number(&term.wait_for("a new segment from step "));
    term.wait_for_step_after("a new segment from step ", from + 40);
    term.press("q");
    let (screen, rrd_path, _dir) = term.finish();
    assert!(screen.contains("EXIT=130"), "{screen}");
    let contents = rrd::read(&rrd_path);
    let x: Vec<(i64, Vec<rerun::components::Scalar>)> = rrd::by_step(
        &contents.recording,
        paths::X_ODO,
        rerun::Scalars::descriptor_scalars().component,
    );
    let at = |step: u64| x.iter().find(|(s, _)| *s == step as i64).unwrap().1[0].0.0;
    // Odometry starts again at the origin and moves on from there.
    assert_eq!(at(from), 0.0, "{screen}");
    assert!(at(from - 1) > 0.0 && at(from + 40) > 0.0, "{screen}");
    assert_eq!(
        x.len(),
        x.last().unwrap().0 as usize + 1,
        "one row per step"
    );
}

#[test]
fn without_a_terminal_keys_are_not_read() {
    // Piped stdin: the run is not steered, whatever arrives on stdin.
    let dir = tempfile::tempdir().unwrap();
    let rrd_path = dir.path().join("piped.rrd");
    let mut child = Command::new(env!("CARGO_BIN_EXE_odolab"))
        .args(["run", "--duration", "1", "--speed", "10", "--save"])
        .arg(&rrd_path)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(b" q").unwrap();
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", common::stderr(&out));
    assert!(!String::from_utf8_lossy(&out.stdout).contains("keys:"));
    assert_eq!(records(&rrd_path), 21);
}

#[test]
fn the_arrow_keys_drive_the_built_in_robot() {
    let mut term = Terminal::run(200, "--duration 600 --speed 4");
    term.wait_for(" s · step ");
    // Stop, then four presses forward and two to the left: 2 ± 0.5 rad/s.
    term.press("x\x1b[A\x1b[A\x1b[A\x1b[A\x1b[D\x1b[D");
    let driving = "left +1.50 rad/s, right +2.50 rad/s";
    let now = leading_number(&term.wait_for_after(driving, " · step "));
    // Long enough for the motors (time constant well under a second) to settle.
    term.wait_for_step_after(driving, now + 60);
    term.press("q");
    let (screen, rrd_path, _dir) = term.finish();
    assert!(screen.contains("EXIT=130"), "{screen}");
    let contents = rrd::read(&rrd_path);
    let wheel = |entity| -> Vec<f64> {
        rrd::by_step::<rerun::components::Scalar>(
            &contents.recording,
            entity,
            rerun::Scalars::descriptor_scalars().component,
        )
        .into_iter()
        .map(|(_, v)| v[0].0.0)
        .collect()
    };
    let (left, right) = (wheel(paths::WHEEL_LEFT), wheel(paths::WHEEL_RIGHT));
    // The last 20 steps: the measured wheels follow the commanded 1.5 and 2.5 rad/s (within the
    // measurement noise and what slip leaves).
    for (l, r) in left.iter().zip(&right).rev().take(20) {
        assert!(
            (l - 1.5).abs() < 0.2 && (r - 2.5).abs() < 0.2,
            "{l} {r}\n{screen}"
        );
    }
}

#[test]
fn a_replay_of_a_steered_run_reproduces_its_restart_and_parameter_change() {
    let mut term = Terminal::run(200, "--duration 600 --speed 4");
    term.wait_for(" · step 2");
    term.press("]");
    let changed_at = leading_number(&term.wait_for("ROT_DEG 105, TX 2, TY 3 from step "));
    term.wait_for_step_after("ROT_DEG 105", changed_at + 10);
    term.press("r");
    let from = leading_number(&term.wait_for("a new segment from step "));
    term.wait_for_step_after("a new segment from step ", from + 10);
    term.press("q");
    let (screen, rrd_path, dir) = term.finish();
    assert!(screen.contains("EXIT=130"), "{screen}");
    let again = dir.path().join("again.rrd");
    let o = common::odolab(&[
        "replay",
        rrd_path.to_str().unwrap(),
        "--save",
        again.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let (a, b) = (rrd::scalar_bits(&rrd_path), rrd::scalar_bits(&again));
    for ((entity, rows_a), (_, rows_b)) in a.iter().zip(&b) {
        if entity == odolab::viz::paths::RAW_RUN {
            // The run's state is logged when it changes: at the start, at the first step
            // computed with the new parameters (the change came after step `changed_at`) and
            // at the restart's first step.
            let steps: Vec<u64> = rows_a.iter().map(|r| r.0 as u64).collect();
            assert_eq!(steps, [0, changed_at + 1, from], "{entity}");
        } else {
            assert!(rows_a.len() as u64 > from + 10, "{entity}");
        }
        assert!(rows_a == rows_b, "{entity} differs");
    }
}

#[test]
fn a_live_rot_deg_change_redraws_e1_e2_e3_from_then_on_and_is_reported() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("summary.json");
    let mut term = Terminal::run(
        200,
        &format!("--duration 600 --speed 4 --summary '{}'", json.display()),
    );
    term.wait_for(" · step 2");
    term.press("]");
    let changed_at = leading_number(&term.wait_for("ROT_DEG 105, TX 2, TY 3 from step "));
    term.wait_for_step_after("ROT_DEG 105", changed_at + 20);
    term.press("q");
    let (screen, rrd_path, _keep) = term.finish();
    assert!(screen.contains("EXIT=130"), "{screen}");
    let contents = rrd::read(&rrd_path);
    // Each experiment track got its new transform at the change: the whole path, history
    // included, is drawn with it from then on (and with the old one before).
    let rotations = |deg: f64| {
        let (s, c) = deg.to_radians().sin_cos();
        [c as f32, s as f32, -s as f32, c as f32]
    };
    for (track, t_old, t_new) in [
        (odolab::viz::paths::Track::E1, [0.0, 0.0], [0.0, 0.0]),
        (odolab::viz::paths::Track::E2, [2.0, 3.0], [2.0, 3.0]),
    ] {
        let m = rrd::by_step::<rerun::components::TransformMat3x3>(
            &contents.recording,
            track.root(),
            rerun::Transform3D::descriptor_mat3x3().component,
        );
        let tr = rrd::by_step::<rerun::components::Translation3D>(
            &contents.recording,
            track.root(),
            rerun::Transform3D::descriptor_translation().component,
        );
        assert_eq!(
            m.len(),
            2,
            "{track:?}: the first transform and the change's"
        );
        assert_eq!((m[0].0, m[1].0), (0, changed_at as i64), "{track:?}");
        for ((_, mat), want) in m.iter().zip([rotations(90.0), rotations(105.0)]) {
            let got = mat[0].0.0;
            let got = [got[0], got[1], got[3], got[4]];
            assert!(
                got.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-6),
                "{got:?}"
            );
        }
        for ((_, t), want) in tr.iter().zip([t_old, t_new]) {
            assert!((t[0].0.0[0] - want[0]).abs() < 1e-6 && (t[0].0.0[1] - want[1]).abs() < 1e-6);
        }
    }
    // The measured E3 − E2 is the old (R − I)·t up to the change and the new one after it.
    let offset = rrd::by_step::<rerun::components::Scalar>(
        &contents.recording,
        paths::OFFSET,
        rerun::Scalars::descriptor_scalars().component,
    );
    let predicted = |deg: f64| {
        let (s, c) = deg.to_radians().sin_cos();
        [(c - 1.0) * 2.0 - s * 3.0, s * 2.0 + (c - 1.0) * 3.0]
    };
    for (step, v) in &offset {
        let want = predicted(if *step as u64 <= changed_at {
            90.0
        } else {
            105.0
        });
        assert!(
            (v[0].0.0 - want[0]).abs() < 1e-9 && (v[1].0.0 - want[1]).abs() < 1e-9,
            "step {step}: {v:?} vs {want:?}"
        );
    }
    // So is the E2 → E3 arrow's vector.
    let vectors = rrd::by_step::<rerun::components::Vector2D>(
        &contents.recording,
        paths::OFFSET_ARROW,
        rerun::Arrows2D::descriptor_vectors().component,
    );
    assert_eq!(vectors.len(), offset.len());
    for (step, v) in &vectors {
        let want = predicted(if *step as u64 <= changed_at {
            90.0
        } else {
            105.0
        });
        let got = [f64::from(v[0].x()), f64::from(v[0].y())];
        assert!(
            (got[0] - want[0]).abs() < 1e-5 && (got[1] - want[1]).abs() < 1e-5,
            "step {step}: {got:?} vs {want:?}"
        );
    }
    // The summary reports the parameters in force at the end and the change with its time.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(summary["rot_deg"], 105.0);
    let changes = summary["parameter_changes"].as_array().unwrap();
    assert_eq!(changes.len(), 1, "{summary}");
    assert_eq!(changes[0]["rot_deg"], 105.0);
    assert!((changes[0]["t_s"].as_f64().unwrap() - changed_at as f64 * 0.05).abs() < 1e-9);
}
