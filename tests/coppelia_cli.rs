//! `odolab run --sim coppelia` and `odolab serve-sim` as a user runs them: real processes, exit
//! codes, one-line errors, help, and a server killed in the middle of a run.

mod common;

use common::{ServeSim, assert_bad_input, dead_endpoint, odolab, spawn_coppelia, stderr};
use std::time::{Duration, Instant};

/// `odolab run --sim coppelia` against `endpoint` for `duration` s, writing the summary JSON
/// (and the recording next to it).
fn run_coppelia(endpoint: &str, duration: &str, summary: &std::path::Path) -> std::process::Output {
    spawn_coppelia(
        endpoint,
        duration,
        &summary.with_extension("rrd"),
        &["--summary", summary.to_str().unwrap()],
    )
    .wait_with_output()
    .unwrap()
}

fn summary_json(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("summary written")).unwrap()
}

#[test]
fn a_run_against_serve_sim_matches_the_builtin_run() {
    let server = ServeSim::start(&["--scene", "circle", "--seed", "4"]);
    let dir = tempfile::tempdir().unwrap();
    let (ours, theirs) = (dir.path().join("c.json"), dir.path().join("b.json"));
    let o = run_coppelia(&server.endpoint, "5", &ours);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("R = 0.0975 m, L_half = 0.1655 m, dt = 0.05 s"),
        "{out}"
    );
    let o = odolab(&[
        "run",
        "--scene",
        "circle",
        "--seed",
        "4",
        "--duration",
        "5",
        "--summary",
        theirs.to_str().unwrap(),
        "--save",
        theirs.with_extension("rrd").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (c, b) = (summary_json(&ours), summary_json(&theirs));
    assert_eq!(c["steps"], 100);
    // Time and positions travel losslessly; the yaw travels as a quaternion, so the errors
    // (which depend on it) agree to rounding.
    for key in ["steps", "sim_time_s", "distance_m"] {
        assert_eq!(c[key], b[key], "{key}");
    }
    for key in [
        "final_error_x_m",
        "final_error_y_m",
        "final_error_yaw_deg",
        "rms_position_error_m",
        "max_position_error_m",
    ] {
        let (x, y) = (c[key].as_f64().unwrap(), b[key].as_f64().unwrap());
        assert!((x - y).abs() < 1e-12, "{key}: {x} vs {y}");
    }
}

#[test]
fn the_twin_pressing_stop_ends_the_run_like_a_user_stop() {
    let server = ServeSim::start(&["--scene", "arena", "--stop-after", "2"]);
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("s.json");
    let o = run_coppelia(&server.endpoint, "60", &json);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("summary:"));
    assert_eq!(summary_json(&json)["steps"], 40);
}

#[test]
fn an_unreachable_simulator_exits_3_with_one_line_saying_how_to_start_one() {
    let t0 = Instant::now();
    let endpoint = dead_endpoint();
    let o = odolab(&[
        "run",
        "--sim",
        "coppelia",
        "--sim-url",
        &endpoint,
        "--sim-timeout",
        "0.5",
    ]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.starts_with("odolab: error: ")
            && err.contains(&endpoint)
            && err.contains("odolab serve-sim")
            && err.contains("ZMQ remote API server"),
        "{err}"
    );
    // The 0.5 s timeout plus a generous margin for starting a process on a busy machine.
    assert!(t0.elapsed() < Duration::from_secs(10), "{:?}", t0.elapsed());
}

#[test]
fn a_server_killed_mid_run_ends_the_run_within_the_timeout_keeping_what_was_acquired() {
    // Paced to real time so the run is still going when the server dies.
    let mut server = ServeSim::start(&["--scene", "circle", "--realtime"]);
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("k.json");
    let rrd = dir.path().join("k.rrd");
    let run = spawn_coppelia(
        &server.endpoint,
        "60",
        &rrd,
        &["--sim-timeout", "1", "--summary", json.to_str().unwrap()],
    );
    // Paced to real time: once the twin has simulated 1 s, the run has acquired ~20 steps.
    common::wait_for_sim_time(&server.endpoint, 1.0);
    server.kill();
    let killed = Instant::now();
    let o = run.wait_with_output().unwrap();
    let took = killed.elapsed();
    // Within the 1 s timeout plus a generous margin for a busy machine (not the 5 s default).
    assert!(
        took < Duration::from_millis(4500),
        "exited {took:?} after the kill"
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{err}");
    let last = err.trim_end().lines().last().unwrap_or("");
    assert!(
        last.starts_with("odolab: error: ")
            && last.contains("no reply")
            && last.contains("within 1 s"),
        "{err}"
    );
    // Everything acquired before the fault was kept: the twin only steps when odolab asks, so
    // at least the 20 steps of that second (less the one in flight), in the summary and in the
    // recording, which is complete and readable (one row per step for every entity).
    let steps = summary_json(&json)["steps"].as_u64().unwrap();
    assert!(steps >= 19, "{steps} steps");
    common::rrd::assert_every_step_kept(&rrd, steps);
}

#[test]
fn ctrl_c_interrupts_a_paused_run_and_exits_130() {
    let server = ServeSim::start(&["--scene", "circle", "--realtime"]);
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("paused.rrd");
    let mut run = spawn_coppelia(&server.endpoint, "60", &rrd, &[]);
    let mut err_lines = common::Lines::read(run.stderr.take().unwrap());
    // Half a second of simulation (10 steps acquired), then pause and wait until odolab says
    // it is waiting for the simulation ("the simulation is paused in CoppeliaSim; waiting…",
    // or, held in a step, "`sim.step` has waited 2 s … (paused in CoppeliaSim, or …)").
    common::wait_for_sim_time(&server.endpoint, 0.5);
    let mut control = odolab::coppelia::api::SimApi::new(common::client(&server.endpoint));
    control.pause_simulation().unwrap();
    err_lines.wait_for("paused in CoppeliaSim");
    common::interrupt(&run);
    let t0 = Instant::now();
    let o = run.wait_with_output().unwrap();
    // The wait polls every 100 ms; a generous margin for a busy machine.
    assert!(t0.elapsed() < Duration::from_secs(5), "{:?}", t0.elapsed());
    let err = err_lines.all();
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted"), "{err}");
    // Ctrl-C stopped the simulation in the simulator too, and the recording was closed.
    assert_eq!(control.get_simulation_state().unwrap(), 0);
    let rows = common::rrd::rows_per_entity(&common::rrd::read(&rrd).recording);
    assert!(rows.get("/plots/x/gt").is_some_and(|&n| n > 5), "{rows:?}");
}

#[test]
fn bad_values_exit_2_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("c.toml");
    std::fs::write(&cfg, "sim = \"coppelia\"\nsim-url = \"localhost:23000\"\n").unwrap();
    let busy = ServeSim::start(&[]);
    assert_bad_input(&[
        &["run", "--sim", "vrep"],
        &["run", "--sim", "coppelia", "--sim-url", "localhost:23000"],
        &[
            "run",
            "--sim",
            "coppelia",
            "--sim-url",
            "tcp://127.0.0.1:99999",
        ],
        &["run", "--sim", "coppelia", "--sim-timeout", "0"],
        &["run", "--sim", "coppelia", "--sim-timeout", "nan"],
        &["run", "--sim", "coppelia", "--sim-timeout", "1e300"],
        &["run", "--sim", "coppelia", "--drive", "zigzag"],
        &["run", "--drive", "circle"],
        &["run", "--config", cfg.to_str().unwrap()],
        &["serve-sim", "--bind", "127.0.0.1:23000"],
        &["serve-sim", "--bind", "tcp://127.0.0.1:0"],
        &["serve-sim", "--stop-after", "-1"],
        &["serve-sim", "--stop-after", "inf"],
        &["serve-sim", "--scene", "no-such-scene"],
        &["serve-sim", "--robot-alias", "a/b"],
        &["serve-sim", "--bind", &busy.endpoint],
    ]);
    let err = stderr(&odolab(&["run", "--sim-url", "localhost:1"]));
    assert!(err.contains("accepted: tcp://HOST:PORT"), "{err}");
    let err = stderr(&odolab(&["run", "--drive", "zigzag"]));
    assert!(err.contains("figure8") && err.contains("straight"), "{err}");
    let err = stderr(&odolab(&["serve-sim", "--bind", &busy.endpoint]));
    assert!(err.contains("--bind"), "{err}");
}

#[test]
fn help_names_each_new_flag_with_its_unit_and_default() {
    let help = String::from_utf8_lossy(&odolab(&["run", "--help"]).stdout).into_owned();
    for needle in [
        "--sim <SIM>",
        "[default: builtin]",
        "--sim-url <URL>",
        "[default: tcp://127.0.0.1:23000]",
        "--sim-timeout <SECONDS>",
        "[default: 5]",
        "--no-stepping",
        "[default: off",
        "--drive <PROGRAM>",
        "[default: the scene's own script drives]",
        "--base-path <PATH>",
        "[default: /PioneerP3DX, then /Pioneer3DX, then Pioneer_p3dx]",
        "--left-motor-path <PATH>",
        "--right-motor-path <PATH>",
        "--right-wheel-path <PATH>",
    ] {
        assert!(help.contains(needle), "{needle} missing from:\n{help}");
    }
    let help = String::from_utf8_lossy(&odolab(&["serve-sim", "--help"]).stdout).into_owned();
    for needle in [
        "--scene <SCENE>",
        "[default: arena]",
        "--bind <ENDPOINT>",
        "[default: tcp://127.0.0.1:23000]",
        "--seed <N>",
        "--stop-after <SECONDS>",
        "[default: never]",
        "--realtime",
        "--robot-alias <NAME>",
    ] {
        assert!(help.contains(needle), "{needle} missing from:\n{help}");
    }
}

#[test]
fn the_config_file_takes_the_new_keys() {
    let server = ServeSim::start(&["--scene", "circle", "--stop-after", "1"]);
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("c.toml");
    let json = dir.path().join("s.json");
    std::fs::write(
        &cfg,
        format!(
            "sim = \"coppelia\"\nsim_url = \"{}\"\nsim-timeout = 2\nbase-path = \"/PioneerP3DX\"\n",
            server.endpoint
        ),
    )
    .unwrap();
    let o = odolab(&[
        "run",
        "--config",
        cfg.to_str().unwrap(),
        "--summary",
        json.to_str().unwrap(),
        "--save",
        json.with_extension("rrd").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(summary_json(&json)["steps"], 20);
}

#[test]
fn a_step_held_by_another_stepping_client_is_reported_and_continues_when_it_steps() {
    // CoppeliaSim (and the twin) advance only when every stepping client has called `step`:
    // a second client that enabled stepping and does not step holds odolab's step.
    let server = ServeSim::start(&["--scene", "circle"]);
    let mut other = odolab::coppelia::api::SimApi::new(common::client(&server.endpoint));
    other.set_stepping(true).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut run = spawn_coppelia(&server.endpoint, "1", &dir.path().join("held.rrd"), &[]);
    let mut err_lines = common::Lines::read(run.stderr.take().unwrap());
    err_lines.wait_for("has waited 2 s");
    // Now the other client lets go: odolab's run goes on to its end.
    other.set_stepping(false).unwrap();
    let o = run.wait_with_output().unwrap();
    let err = err_lines.all();
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("`sim.step` has waited 2 s for the simulation to advance"),
        "{err}"
    );
    assert_eq!(err.matches("has waited").count(), 1, "told once: {err}");
    assert_eq!(
        common::summary_steps(&String::from_utf8_lossy(&o.stdout)),
        Some(20)
    );
}
