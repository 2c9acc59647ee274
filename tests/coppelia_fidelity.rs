//! The twin and the backend against what CoppeliaSim's add-on (`addOns/ZMQ remote API
//! server.lua`, CoppeliaRobotics/zmqRemoteApi at 7dceb41) does: a request during a pending step
//! is its acknowledgement, the request window before each step, `sim.setThreadSwitchTiming`,
//! versioned modules; and odolab leaving the simulation stopped however its run ends.

mod common;

use common::{
    RawReq, ServeSim, assert_bad_input, client, hex, odolab, spawn_coppelia, stderr, twin_with,
};
use odolab::coppelia::api::SimApi;
use odolab::coppelia::codec::{self, Reply, Value, int, text};
use odolab::coppelia::consts;
use std::process::Child;
use std::sync::Arc;
use std::time::{Duration, Instant};

const UUID: &str = "5a0c1d5e-8b7f-4a39-9c2e-0d4f6b1a2c3e";

fn time_of(sim: &mut SimApi) -> f64 {
    sim.get_simulation_time().unwrap()
}

fn is_wait(reply: &[u8]) -> bool {
    codec::decode_reply(reply).unwrap() == Reply::Wait
}

/// Waits for `condition` (checked every 20 ms), failing after `deadline`.
fn wait_for(what: &str, deadline: Duration, mut condition: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !condition() {
        assert!(t0.elapsed() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Waits until the simulation time has stood still for 200 ms (a held step).
fn wait_until_held(sim: &mut SimApi) {
    let mut last = (time_of(sim), Instant::now());
    wait_for(
        "the simulation to stand still",
        Duration::from_secs(10),
        || {
            let t = time_of(sim);
            if t != last.0 {
                last = (t, Instant::now());
            }
            last.1.elapsed() >= Duration::from_millis(200)
        },
    );
}

#[test]
fn a_request_during_a_pending_step_is_its_acknowledgement_and_is_never_run() {
    for queue_window in [true, false] {
        let twin = twin_with("arena", |o| o.queue_window = queue_window);
        let raw = RawReq::connect(twin.endpoint());
        let mut other = SimApi::new(client(twin.endpoint()));
        raw.call(UUID, "sim.setStepping", &[Value::Bool(true)]);
        raw.call(UUID, "sim.startSimulation", &[]);
        assert!(is_wait(&raw.call(UUID, "sim.step", &[])));
        // The add-on resumes the step on any request of the same client: this stop is the
        // step's acknowledgement and is not run; nor are the reads sent after it.
        let mut reply = raw.call(UUID, "sim.stopSimulation", &[]);
        let mut rounds = 1;
        while is_wait(&reply) {
            reply = raw.call(UUID, "sim.getSimulationState", &[]);
            rounds += 1;
            assert!(rounds < 100_000, "the step never returned");
        }
        assert_eq!(
            hex(&reply),
            "a163726574a0",
            "the step's own return ({{ret: {{}}}}), window {queue_window}"
        );
        assert_eq!(
            other.get_simulation_state().unwrap(),
            consts::SIMULATION_ADVANCING_RUNNING,
            "the stop sent during the step was not run (window {queue_window})"
        );
        assert!((time_of(&mut other) - 0.05).abs() < 1e-12);
        // Once the step has returned, requests are run again.
        let state = raw.call(UUID, "sim.getSimulationState", &[]);
        assert_eq!(
            codec::decode_reply(&state).unwrap(),
            Reply::Ret(vec![int(consts::SIMULATION_ADVANCING_RUNNING)])
        );
        // `_*end*_` is the exception: the add-on handles it before resuming anything.
        assert!(is_wait(&raw.call(UUID, "sim.step", &[])));
        assert_eq!(hex(&raw.call(UUID, "_*end*_", &[])), "a0");
    }
}

#[test]
fn a_stepped_run_takes_at_least_the_request_window_per_step() {
    let twin = twin_with("arena", |_| {});
    let mut sim = SimApi::new(client(twin.endpoint()));
    sim.set_stepping(true).unwrap();
    sim.start_simulation().unwrap();
    // The add-on's default window, 2 ms for one client, before each step.
    let n = 100;
    let before = sim.client().traffic();
    let t0 = Instant::now();
    for _ in 0..n {
        sim.step().unwrap();
    }
    let took = t0.elapsed();
    assert!(
        took >= Duration::from_millis(2) * n,
        "{n} steps in {took:?}: faster than the add-on's 2 ms window allows"
    );
    assert!((time_of(&mut sim) - 0.05 * n as f64).abs() < 1e-9);
    assert!(sim.client().traffic().exchanges - before.exchanges >= 2 * n as u64);
    // sim.setThreadSwitchTiming while running sets that window.
    sim.call("sim.setThreadSwitchTiming", vec![Value::Float(0.02)])
        .unwrap();
    let t0 = Instant::now();
    for _ in 0..10 {
        sim.step().unwrap();
    }
    let took = t0.elapsed();
    // The first step's window may have started before the call.
    assert!(took >= Duration::from_millis(180), "10 steps in {took:?}");
    // While stopped it sets the idle window instead: the running one stays at 20 ms, not 2 s.
    sim.stop_simulation().unwrap();
    sim.call("sim.setThreadSwitchTiming", vec![Value::Float(2.0)])
        .unwrap();
    sim.set_stepping(true).unwrap();
    sim.start_simulation().unwrap();
    let t0 = Instant::now();
    sim.step().unwrap();
    sim.step().unwrap();
    let took = t0.elapsed();
    assert!(took < Duration::from_millis(1900), "2 steps in {took:?}");
}

#[test]
fn two_clients_heard_from_in_a_window_double_it() {
    // msgQueueTimeout_running * clientCnt: a second client asking for the time during the
    // stepping client's windows makes each 4 ms.
    let twin = twin_with("arena", |_| {});
    let endpoint = twin.endpoint().to_owned();
    let mut sim = SimApi::new(client(&endpoint));
    sim.set_stepping(true).unwrap();
    sim.start_simulation().unwrap();
    let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let flag = stop.clone();
    let reader = std::thread::spawn(move || {
        let mut other = SimApi::new(client(&endpoint));
        while !flag.load(std::sync::atomic::Ordering::SeqCst) {
            other.get_simulation_time().unwrap();
        }
    });
    let n = 50;
    let t0 = Instant::now();
    for _ in 0..n {
        sim.step().unwrap();
    }
    let took = t0.elapsed();
    stop.store(true, std::sync::atomic::Ordering::SeqCst);
    reader.join().unwrap();
    // Every window lasts at least 2 ms; those the reader shows up in, 4 ms.
    assert!(took >= Duration::from_millis(2) * n, "{took:?}");
}

#[test]
fn versioned_modules_and_unknown_names_are_answered_as_the_addon_does() {
    let twin = twin_with("arena", |_| {});
    let mut sim = SimApi::new(client(twin.endpoint()));
    // `require('sim-2')` serves `sim` (the add-on strips a `-N` suffix).
    sim.require("sim-2").unwrap();
    sim.require("sim").unwrap();
    for bad in ["sim-", "sim-x", "simIK", "sim2"] {
        assert!(sim.require(bad).is_err(), "{bad}");
    }
    // info: a table for `sim`, the value for a constant, null for an unknown name.
    let info =
        |sim: &mut SimApi, name: &str| sim.call("zmqRemoteApi.info", vec![text(name)]).unwrap();
    assert!(matches!(info(&mut sim, "sim").as_slice(), [Value::Map(m)] if !m.is_empty()));
    assert_eq!(info(&mut sim, "sim.handle_world"), vec![int(-1)]);
    assert_eq!(info(&mut sim, "nope"), vec![Value::Null]);
    assert_eq!(info(&mut sim, "sim.nope"), vec![Value::Null]);
    // On the wire: {ret: [null]}.
    let raw = RawReq::connect(twin.endpoint());
    assert_eq!(
        hex(&raw.call(UUID, "zmqRemoteApi.info", &[text("nope")])),
        "a16372657481f6"
    );
}

/// The windows set with sim.setThreadSwitchTiming so far, in order, as a logged `serve-sim`
/// printed them.
fn windows_set(server: &ServeSim) -> Vec<String> {
    server
        .events()
        .iter()
        .filter_map(|l| {
            l.split_once("sim.setThreadSwitchTiming(")
                .map(|(_, r)| r.to_owned())
        })
        .collect()
}

/// Ctrl-C to `run`: it must exit 130 and leave CoppeliaSim stopped (asked through `control`),
/// without a "could not stop". Returns its stderr and how long it took to exit. `context`
/// prefixes the failure messages.
fn interrupt_expecting_stopped(
    run: Child,
    control: &mut SimApi,
    context: &str,
) -> (String, Duration) {
    common::interrupt(&run);
    let t0 = Instant::now();
    let o = run.wait_with_output().unwrap();
    let took = t0.elapsed();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(130), "{context}{err}");
    assert!(!err.contains("could not stop"), "{context}{err}");
    assert_eq!(
        control.get_simulation_state().unwrap(),
        consts::SIMULATION_STOPPED,
        "{context}{err}"
    );
    (err, took)
}

fn summary_steps(path: &std::path::Path) -> u64 {
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).expect("summary written")).unwrap();
    json["steps"].as_u64().unwrap()
}

#[test]
fn ctrl_c_during_a_held_step_stops_the_simulation_and_exits_130_keeping_every_step() {
    // A second stepping client that does not step holds odolab's step: the add-on would take
    // odolab's stopSimulation on its own uuid as that step's acknowledgement and never run it.
    let server = ServeSim::start(&["--scene", "circle"]);
    let mut other = SimApi::new(client(&server.endpoint));
    let dir = tempfile::tempdir().unwrap();
    let (rrd, json) = (dir.path().join("held.rrd"), dir.path().join("held.json"));
    let run = spawn_coppelia(
        &server.endpoint,
        "600",
        &rrd,
        &["--summary", json.to_str().unwrap()],
    );
    wait_for("odolab to step", Duration::from_secs(20), || {
        time_of(&mut other) > 0.5
    });
    other.set_stepping(true).unwrap();
    wait_until_held(&mut other);
    let (_, took) = interrupt_expecting_stopped(run, &mut other, "");
    assert!(took < Duration::from_secs(8), "{took:?}");
    // The stop was a client's: it reset the other client's stepping too.
    assert_eq!(other.set_stepping(false).unwrap(), 0);
    let steps = summary_steps(&json);
    assert!(steps >= 10, "{steps}");
    common::rrd::assert_every_step_kept(&rrd, steps);
}

#[test]
fn ctrl_c_while_the_held_steps_reply_is_held_back_stops_the_simulation_every_time() {
    // The test above made deterministic: its Ctrl-C lands anywhere in the held step's rapid
    // wait rounds. Here the twin holds back the held step's first wait reply for 2.5 s
    // (announced on its event log before the hold), and the Ctrl-C comes during that hold:
    // odolab is interrupted while it waits for a held step — every time — and the twin
    // answers only afterwards, so odolab's stop has to wait for it too.
    let server = ServeSim::start_logged(&["--scene", "circle", "--delay-held-step-reply", "2.5"]);
    let mut other = SimApi::new(client(&server.endpoint));
    let dir = tempfile::tempdir().unwrap();
    let (rrd, json) = (dir.path().join("held.rrd"), dir.path().join("held.json"));
    let run = spawn_coppelia(
        &server.endpoint,
        "600",
        &rrd,
        &["--summary", json.to_str().unwrap()],
    );
    wait_for("odolab to step", common::PATIENCE, || {
        time_of(&mut other) > 0.5
    });
    other.set_stepping(true).unwrap();
    server.wait_for_held_back_reply();
    interrupt_expecting_stopped(run, &mut other, "");
    // The stop was a client's: it reset the other client's stepping too.
    assert_eq!(other.set_stepping(false).unwrap(), 0);
    let steps = summary_steps(&json);
    assert!(steps >= 10, "{steps}");
    common::rrd::assert_every_step_kept(&rrd, steps);
}

#[test]
fn ctrl_c_at_any_moment_of_a_stepped_run_leaves_the_simulation_stopped() {
    // Most of a stepped run is spent in a step's wait rounds (the add-on's window): Ctrl-C
    // mostly lands there.
    let server = ServeSim::start(&["--scene", "circle"]);
    let mut control = SimApi::new(client(&server.endpoint));
    let dir = tempfile::tempdir().unwrap();
    for attempt in 0..4 {
        let rrd = dir.path().join(format!("c{attempt}.rrd"));
        let json = dir.path().join(format!("c{attempt}.json"));
        let run = spawn_coppelia(
            &server.endpoint,
            "600",
            &rrd,
            &["--summary", json.to_str().unwrap()],
        );
        let min_t = 0.3 + 0.2 * attempt as f64;
        wait_for("odolab to step", Duration::from_secs(20), || {
            time_of(&mut control) > min_t
        });
        interrupt_expecting_stopped(run, &mut control, &format!("attempt {attempt}: "));
        common::rrd::assert_every_step_kept(&rrd, summary_steps(&json));
    }
}

#[test]
fn the_queue_window_is_set_for_the_run_and_restored_on_every_end() {
    let server = ServeSim::start_logged(&["--scene", "circle"]);
    let mut control = SimApi::new(client(&server.endpoint));
    let dir = tempfile::tempdir().unwrap();
    let restored = "0.002): request window 0.002 s while running";
    // A normal end: 20 steps, each after a 20 ms window.
    let t0 = Instant::now();
    let o = spawn_coppelia(
        &server.endpoint,
        "1",
        &dir.path().join("a.rrd"),
        &["--sim-queue-window", "0.02"],
    )
    .wait_with_output()
    .unwrap();
    let took = t0.elapsed();
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("global"), "the user is warned: {err}");
    assert!(took >= Duration::from_millis(19 * 20), "{took:?}");
    wait_for("the restore", Duration::from_secs(5), || {
        windows_set(&server).len() >= 2
    });
    assert_eq!(
        windows_set(&server),
        vec![
            "0.02): request window 0.02 s while running".to_owned(),
            restored.to_owned()
        ]
    );
    assert_eq!(control.get_simulation_state().unwrap(), 0);
    // Ctrl-C.
    let run = spawn_coppelia(
        &server.endpoint,
        "600",
        &dir.path().join("b.rrd"),
        &["--sim-queue-window", "0.001"],
    );
    wait_for("odolab to step", Duration::from_secs(20), || {
        time_of(&mut control) > 0.5
    });
    common::interrupt(&run);
    let o = run.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    wait_for("the restore", Duration::from_secs(5), || {
        windows_set(&server).len() >= 4
    });
    assert_eq!(windows_set(&server)[3], restored);
    assert_eq!(control.get_simulation_state().unwrap(), 0);
    // Ctrl-C while another client holds the step: restored from a fresh client.
    let run = spawn_coppelia(
        &server.endpoint,
        "600",
        &dir.path().join("c.rrd"),
        &["--sim-queue-window", "0.001"],
    );
    wait_for("odolab to step", Duration::from_secs(20), || {
        time_of(&mut control) > 0.5
    });
    control.set_stepping(true).unwrap();
    wait_until_held(&mut control);
    common::interrupt(&run);
    let o = run.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    wait_for("the restore", Duration::from_secs(5), || {
        windows_set(&server).len() >= 6
    });
    assert_eq!(windows_set(&server)[5], restored);
    assert_eq!(control.get_simulation_state().unwrap(), 0);
}

#[test]
fn a_stop_pressed_in_coppeliasim_leaves_the_window_unrestorable_and_says_so() {
    let server = ServeSim::start_logged(&["--scene", "circle", "--stop-after", "1"]);
    let dir = tempfile::tempdir().unwrap();
    let o = spawn_coppelia(
        &server.endpoint,
        "60",
        &dir.path().join("s.rrd"),
        &["--sim-queue-window", "0.001"],
    )
    .wait_with_output()
    .unwrap();
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("could not stop the simulator cleanly") && err.contains("stays at 0.001 s"),
        "{err}"
    );
    assert_eq!(windows_set(&server).len(), 1, "{:?}", windows_set(&server));
}

#[test]
fn queue_window_flags_are_checked_and_explained() {
    assert_bad_input(&[
        &["run", "--sim", "coppelia", "--sim-queue-window", "0"],
        &["run", "--sim", "coppelia", "--sim-queue-window", "-0.001"],
        &["run", "--sim", "coppelia", "--sim-queue-window", "2"],
        &["run", "--sim", "coppelia", "--sim-queue-window", "nan"],
        &["run", "--sim", "coppelia", "--sim-queue-window", "x"],
        // A CoppeliaSim setting: refused with the built-in simulator.
        &["run", "--sim-queue-window", "0.001"],
        // The window before each step odolab asks for: running freely, it asks for none.
        &[
            "run",
            "--sim",
            "coppelia",
            "--no-stepping",
            "--sim-queue-window",
            "0.01",
        ],
    ]);
    let o = odolab(&[
        "run",
        "--sim",
        "coppelia",
        "--no-stepping",
        "--sim-queue-window",
        "0.01",
    ]);
    assert!(
        stderr(&o).contains("with --no-stepping the simulation runs freely"),
        "{}",
        stderr(&o)
    );
    // The same rule for the config file's key.
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("w.toml");
    std::fs::write(&cfg, "sim = \"coppelia\"\nsim-queue-window = 0\n").unwrap();
    let o = odolab(&["run", "--config", cfg.to_str().unwrap()]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("sim-queue-window") && err.contains("at most 1"),
        "{err}"
    );
    let help = String::from_utf8_lossy(&odolab(&["run", "--help"]).stdout).into_owned();
    assert!(help.contains("--sim-queue-window <SECONDS>"), "{help}");
    assert!(help.contains("sim.setThreadSwitchTiming"), "{help}");
    let help = String::from_utf8_lossy(&odolab(&["serve-sim", "--help"]).stdout).into_owned();
    assert!(help.contains("--no-queue-window"), "{help}");
    assert!(help.contains("NOT how CoppeliaSim behaves"), "{help}");
}

#[test]
fn without_the_window_the_twin_steps_at_once_for_fast_tests() {
    let server = ServeSim::start(&["--scene", "circle", "--no-queue-window"]);
    let mut sim = SimApi::new(client(&server.endpoint));
    sim.set_stepping(true).unwrap();
    sim.start_simulation().unwrap();
    let before = sim.client().traffic();
    for _ in 0..20 {
        sim.step().unwrap();
    }
    // One wait round per step: the step, its acknowledgement.
    assert_eq!(sim.client().traffic().exchanges - before.exchanges, 40);
    assert!((time_of(&mut sim) - 1.0).abs() < 1e-9);
}

#[test]
fn ctrl_c_while_paused_mid_step_stops_the_simulation() {
    // A step pending when the simulation pauses does not return until it resumes: the stop
    // must come from a fresh client.
    let server = ServeSim::start(&["--scene", "circle"]);
    let mut other = SimApi::new(client(&server.endpoint));
    let dir = tempfile::tempdir().unwrap();
    let run = spawn_coppelia(&server.endpoint, "600", &dir.path().join("p.rrd"), &[]);
    wait_for("odolab to step", Duration::from_secs(20), || {
        time_of(&mut other) > 0.5
    });
    // Hold odolab's step, pause, let go: the step now waits for the pause alone.
    other.set_stepping(true).unwrap();
    wait_until_held(&mut other);
    other.pause_simulation().unwrap();
    other.set_stepping(false).unwrap();
    assert_eq!(
        other.get_simulation_state().unwrap(),
        consts::SIMULATION_PAUSED
    );
    interrupt_expecting_stopped(run, &mut other, "");
}

#[test]
fn ctrl_c_while_a_run_that_ended_stops_the_simulation_does_not_cut_the_stop_short() {
    // A run that reached its --duration is stopping CoppeliaSim when Ctrl-C comes: the stop
    // was interrupted half-way ("could not stop the simulator cleanly"). The proxy holds the
    // reply to the stop back, so the Ctrl-C lands while odolab waits for it.
    let twin = common::twin("circle");
    let (tx, stopping) = std::sync::mpsc::channel();
    let proxy = common::Proxy::start(twin.endpoint(), move |func, reply| {
        if func == "sim.stopSimulation" {
            let _ = tx.send(());
            std::thread::sleep(Duration::from_millis(1500));
        }
        reply
    });
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("s.json");
    let run = spawn_coppelia(
        &proxy.endpoint,
        "1",
        &dir.path().join("s.rrd"),
        &["--summary", json.to_str().unwrap()],
    );
    stopping
        .recv_timeout(common::PATIENCE)
        .expect("the run to stop the simulation");
    common::interrupt(&run);
    let o = run.wait_with_output().unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(!err.contains("could not stop"), "{err}");
    assert_eq!(summary_steps(&json), 20);
    let mut control = SimApi::new(client(twin.endpoint()));
    assert_eq!(
        control.get_simulation_state().unwrap(),
        consts::SIMULATION_STOPPED
    );
}

#[test]
fn a_third_ctrl_c_ends_a_run_whose_finish_cannot_end() {
    // CoppeliaSim stops answering while odolab stops it, with a long --sim-timeout: the finish
    // waits. The recording is already finished then; the third Ctrl-C exits at once.
    let twin = common::twin("circle");
    let (tx, stopping) = std::sync::mpsc::channel();
    let (release, released) = std::sync::mpsc::channel::<()>();
    let proxy = common::Proxy::start(twin.endpoint(), move |func, reply| {
        if func == "sim.stopSimulation" {
            let _ = tx.send(());
            let _ = released.recv_timeout(common::PATIENCE);
        }
        reply
    });
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("t.rrd");
    let mut run = spawn_coppelia(&proxy.endpoint, "600", &rrd, &["--sim-timeout", "600"]);
    let mut err = common::Lines::read(run.stderr.take().unwrap());
    // 20 steps at the twin: odolab has recorded at least 19 of them.
    common::wait_for_sim_time(twin.endpoint(), 1.0);
    common::interrupt(&run);
    stopping
        .recv_timeout(common::PATIENCE)
        .expect("the run to stop the simulation");
    common::interrupt(&run);
    err.wait_for("Ctrl-C once more exits at once");
    common::interrupt(&run);
    let deadline = Instant::now() + common::PATIENCE;
    while run.try_wait().unwrap().is_none() {
        assert!(Instant::now() < deadline, "the third Ctrl-C did not end it");
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = release.send(());
    assert_eq!(run.wait().unwrap().code(), Some(130));
    let all = err.all();
    assert!(all.contains("odolab: exiting at once"), "{all}");
    // Written before the simulator was stopped: complete, every step in it.
    let rows = common::rrd::rows_per_entity(&common::rrd::read(&rrd).recording);
    let steps = rows.get("/plots/x/gt").copied().unwrap_or(0);
    assert!(steps >= 20, "{rows:?}");
    common::rrd::assert_every_step_kept(&rrd, steps as u64 - 1);
}
