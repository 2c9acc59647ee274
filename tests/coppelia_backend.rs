//! The CoppeliaSim backend end to end against the twin over TCP: the geometry read is the
//! scene's, a stepped run gives the built-in simulator's very samples, and pause, stop, restart,
//! Ctrl-C and timeouts behave as the backend issue asks.

mod common;

use common::{client, dead_endpoint, twin, twin_with};
use odolab::coppelia::api::SimApi;
use odolab::coppelia::backend::{BackendOptions, CoppeliaSim, ObjectPaths};
use odolab::coppelia::client::{CallError, Client, ClientOptions};
use odolab::coppelia::codec::{self, Value};
use odolab::coppelia::consts;
use odolab::error::exit_code_of;
use odolab::sim::BuiltinSim;
use odolab::sim::Scene;
use odolab::sim::drive::DriveProgram;
use odolab::sim::{Geometry, Sample, SimEvent, Simulator};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

fn options(endpoint: &str) -> BackendOptions {
    BackendOptions {
        url: endpoint.to_owned(),
        timeout: Duration::from_secs(3),
        ..BackendOptions::default()
    }
}

fn connect(endpoint: &str) -> CoppeliaSim {
    CoppeliaSim::connect(&options(endpoint), Arc::new(AtomicBool::new(false))).unwrap()
}

fn sample(event: SimEvent) -> Sample {
    match event {
        SimEvent::Sample(s) => s,
        other => panic!("expected a sample, got {other:?}"),
    }
}

/// The same samples, to the last bit except the yaw (recomputed from a quaternion).
fn assert_same_samples(ours: &[Sample], builtin: &[Sample]) {
    assert_eq!(ours.len(), builtin.len());
    for (i, (a, b)) in ours.iter().zip(builtin).enumerate() {
        assert_eq!(
            (a.t, a.omega_l, a.omega_r, a.angle_l, a.angle_r),
            (b.t, b.omega_l, b.omega_r, b.angle_l, b.angle_r),
            "step {i}"
        );
        assert_eq!(
            (a.gt_world.x, a.gt_world.y),
            (b.gt_world.x, b.gt_world.y),
            "step {i}"
        );
        assert!(
            (a.gt_world.yaw - b.gt_world.yaw).abs() < 1e-12,
            "step {i}: yaw {} vs {}",
            a.gt_world.yaw,
            b.gt_world.yaw
        );
    }
}

#[test]
fn the_geometry_read_is_the_scenes() {
    // Not the stock numbers, so nothing hard-coded can pass.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("odd.toml");
    std::fs::write(
        &path,
        "[robot]\nwheel_radius = 0.11\nhalf_track = 0.2125\ndt = 0.025\nsubstep = 0.005\n\
         [drive]\nprogram = \"straight\"\n",
    )
    .unwrap();
    let scene = path.to_str().unwrap().to_owned();
    let twin = twin(&scene);
    let sim = connect(twin.endpoint());
    assert_eq!(
        sim.geometry(),
        Geometry {
            wheel_radius: 0.11,
            half_track: 0.2125,
            dt: 0.025
        }
    );
    assert!(
        sim.describe()
            .contains("/PioneerP3DX/rightMotor/rightWheel")
    );
}

fn builtin_samples(scene: &Scene, seed: u64, steps: usize) -> Vec<Sample> {
    let mut b = BuiltinSim::new(scene.clone(), Some(seed));
    let mut out = vec![b.initial().unwrap()];
    out.extend((0..steps).map(|_| b.advance()));
    out
}

fn backend_samples(sim: &mut CoppeliaSim, steps: usize) -> Vec<Sample> {
    let mut out = vec![sim.initial().unwrap()];
    out.extend((0..steps).map(|_| sample(sim.step().unwrap())));
    out
}

#[test]
fn a_stepped_run_gives_the_builtin_simulators_samples() {
    // A scripted drive and the sonar-driven Braitenberg arena, each with its own seed.
    for (name, seed) in [("circle", 7), ("arena", 3)] {
        let scene = Scene::load(name).unwrap();
        let twin = twin_with(name, |o| o.seed = Some(seed));
        let mut sim = connect(twin.endpoint());
        assert_eq!(
            sim.geometry(),
            BuiltinSim::new(scene.clone(), None).geometry()
        );
        let ours = backend_samples(&mut sim, 300);
        assert_same_samples(&ours, &builtin_samples(&scene, seed, 300));
        // With the add-on's request window, the step's wait rounds fill the window: at least the
        // step, one acknowledgement and one pipelined batch of six reads.
        let before = sim.traffic();
        sim.step().unwrap();
        let after = sim.traffic();
        assert!(after.latencies - before.latencies >= 3);
        assert!(after.exchanges - before.exchanges >= 8);
    }
    // Without the window (`--no-queue-window`), exactly that: the step, its acknowledgement,
    // the batch.
    let twin = twin_with("circle", |o| o.queue_window = false);
    let mut sim = connect(twin.endpoint());
    backend_samples(&mut sim, 3);
    let before = sim.traffic();
    sim.step().unwrap();
    let after = sim.traffic();
    assert_eq!(
        after.latencies - before.latencies,
        3,
        "round-trip latencies per step"
    );
    assert_eq!(after.exchanges - before.exchanges, 8, "exchanges per step");
}

#[test]
fn drive_commands_the_wheels_with_the_builtin_program() {
    // The twin's own scene drives straight; odolab's `--drive circle` must make it the circle
    // scene's run (same truth, start and noise; the circle scene's drive is the default one).
    let circle =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/circle.toml"))
            .unwrap();
    let straight = circle.replace(
        "program = \"circle\"\nradius = 1.0\nspeed = 2.0\ndirection = \"ccw\"",
        "program = \"straight\"",
    );
    assert_ne!(straight, circle);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("straight.toml");
    std::fs::write(&path, straight).unwrap();
    let twin = twin_with(path.to_str().unwrap(), |o| o.seed = Some(1));
    let mut opts = options(twin.endpoint());
    opts.drive = Some(DriveProgram::Circle);
    let mut sim = CoppeliaSim::connect(&opts, Arc::new(AtomicBool::new(false))).unwrap();
    let ours = backend_samples(&mut sim, 200);
    let scene = Scene::load("circle").unwrap();
    assert_same_samples(&ours, &builtin_samples(&scene, 1, 200));
}

#[test]
fn without_stepping_it_polls_and_integrates_whatever_time_passed() {
    let twin = twin("circle");
    let mut opts = options(twin.endpoint());
    opts.stepping = false;
    let mut sim = CoppeliaSim::connect(&opts, Arc::new(AtomicBool::new(false))).unwrap();
    let first = sim.initial().unwrap();
    let t0 = Instant::now();
    let mut last = first.t;
    for _ in 0..10 {
        let s = sample(sim.step().unwrap());
        let steps = (s.t - last) / 0.05;
        assert!(
            steps > 0.5 && (steps - steps.round()).abs() < 1e-6,
            "Δt {}",
            s.t - last
        );
        last = s.t;
    }
    // It ran in real time, not faster.
    assert!(t0.elapsed().as_secs_f64() > (last - first.t) - 0.1);
}

#[test]
fn a_pause_waits_without_integrating_or_spinning_then_continues() {
    // Without the request window, so the exchanges counted are the pause's, not the wait
    // rounds of the step after it.
    let twin = twin_with("circle", |o| o.queue_window = false);
    let mut sim = connect(twin.endpoint());
    let mut last = sim.initial().unwrap();
    for _ in 0..5 {
        last = sample(sim.step().unwrap());
    }
    let mut control = SimApi::new(client(twin.endpoint()));
    control.pause_simulation().unwrap();
    let endpoint = twin.endpoint().to_owned();
    // Taken before the resumer starts its 600 ms: the step cannot return earlier than that,
    // however late either thread is scheduled.
    let t0 = Instant::now();
    let resumer = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(600));
        let mut c = SimApi::new(common::client(&endpoint));
        c.start_simulation().unwrap();
    });
    let before = sim.traffic();
    let s = sample(sim.step().unwrap());
    let waited = t0.elapsed();
    resumer.join().unwrap();
    assert!(
        waited >= Duration::from_millis(600),
        "returned after {waited:?}"
    );
    // Exactly one step later in sim time: nothing was integrated over the pause.
    assert!((s.t - last.t - 0.05).abs() < 1e-12, "{} → {}", last.t, s.t);
    // Polled every 100 ms or so, not in a busy loop.
    // (A rate: on a busy machine the pause lasts longer than 0.6 s.)
    let exchanges = sim.traffic().exchanges - before.exchanges;
    let per_s = exchanges as f64 / waited.as_secs_f64();
    assert!(
        per_s < 65.0,
        "{exchanges} exchanges during a {waited:?} pause"
    );
}

#[test]
fn ctrl_c_ends_a_paused_wait() {
    let twin = twin("circle");
    let stop = Arc::new(AtomicBool::new(false));
    let mut sim = CoppeliaSim::connect(&options(twin.endpoint()), stop.clone()).unwrap();
    sim.initial().unwrap();
    sample(sim.step().unwrap());
    SimApi::new(client(twin.endpoint()))
        .pause_simulation()
        .unwrap();
    let flag = stop.clone();
    let setter = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(300));
        flag.store(true, Ordering::SeqCst);
        Instant::now()
    });
    let e = sim.step().unwrap_err();
    let returned = Instant::now();
    let set_at = setter.join().unwrap();
    // Measured from the moment the flag was set (the paused wait checks it every 20 ms), with
    // a generous margin for a busy machine.
    let after = returned.saturating_duration_since(set_at);
    assert!(after < Duration::from_secs(2), "{after:?} after Ctrl-C");
    assert!(format!("{e:#}").contains("interrupted"), "{e:#}");
}

#[test]
fn a_user_stop_ends_the_run() {
    let twin = twin("circle");
    let mut sim = connect(twin.endpoint());
    sim.initial().unwrap();
    sample(sim.step().unwrap());
    SimApi::new(client(twin.endpoint()))
        .stop_simulation()
        .unwrap();
    assert_eq!(sim.step().unwrap(), SimEvent::Stopped);
}

#[test]
fn a_restart_starts_a_new_segment_and_stepping_again() {
    let twin = twin("circle");
    let mut sim = connect(twin.endpoint());
    sim.initial().unwrap();
    for _ in 0..40 {
        sample(sim.step().unwrap());
    }
    let mut control = SimApi::new(client(twin.endpoint()));
    control.stop_simulation().unwrap();
    control.start_simulation().unwrap();
    let restarted = match sim.step().unwrap() {
        SimEvent::Restarted(s) => s,
        other => panic!("expected a restart, got {other:?}"),
    };
    assert!(restarted.t < 1.0, "time went back to {}", restarted.t);
    // Stepping is back on: however slowly odolab steps, each step is exactly dt.
    let mut last = restarted.t;
    for _ in 0..3 {
        std::thread::sleep(Duration::from_millis(150));
        let s = sample(sim.step().unwrap());
        assert!((s.t - last - 0.05).abs() < 1e-12, "{last} → {}", s.t);
        last = s.t;
    }
}

#[test]
fn finishing_stops_the_simulation_and_dropping_ends_the_client() {
    let twin = twin("circle");
    let mut sim = connect(twin.endpoint());
    sim.initial().unwrap();
    sample(sim.step().unwrap());
    sim.finish().unwrap();
    let mut control = SimApi::new(client(twin.endpoint()));
    assert_eq!(
        control.get_simulation_state().unwrap(),
        consts::SIMULATION_STOPPED
    );
    drop(sim);
}

#[test]
fn default_paths_try_the_stock_alias_then_the_variant_then_the_old_name() {
    for (alias, found) in [
        ("Pioneer3DX", "/Pioneer3DX"),
        ("Pioneer_p3dx", "Pioneer_p3dx"),
    ] {
        let twin = twin_with("circle", |o| o.robot_alias = alias.into());
        let sim = connect(twin.endpoint());
        assert!(
            sim.describe().contains(&format!("base `{found}`")),
            "{}",
            sim.describe()
        );
        assert_eq!(sim.geometry().half_track, 0.1655);
    }
    let twin = twin_with("circle", |o| o.robot_alias = "Robot".into());
    let e = CoppeliaSim::connect(&options(twin.endpoint()), Arc::new(AtomicBool::new(false)))
        .err()
        .unwrap();
    let msg = format!("{e:#}");
    assert!(
        msg.contains("tried /PioneerP3DX, /Pioneer3DX, Pioneer_p3dx")
            && msg.contains("--base-path"),
        "{msg}"
    );
    assert_eq!(exit_code_of(&e), 2);
    // A given path is used as it is.
    let mut opts = options(twin.endpoint());
    opts.paths = ObjectPaths {
        base: Some("/Robot".into()),
        ..ObjectPaths::default()
    };
    let sim = CoppeliaSim::connect(&opts, Arc::new(AtomicBool::new(false))).unwrap();
    assert!(sim.describe().contains("motors `/Robot/leftMotor`"));
}

#[test]
fn a_wheel_that_is_not_a_primitive_cylinder_is_refused() {
    let twin = twin("circle");
    for (wheel, needle) in [
        ("/PioneerP3DX", "is not a primitive cylinder"),
        ("/PioneerP3DX/leftMotor", "is not a shape"),
        ("/nowhere", "has no right wheel shape at `/nowhere`"),
    ] {
        let mut opts = options(twin.endpoint());
        opts.paths.right_wheel = Some(wheel.into());
        let e = CoppeliaSim::connect(&opts, Arc::new(AtomicBool::new(false)))
            .err()
            .unwrap();
        let msg = format!("{e:#}");
        assert!(
            msg.contains(needle) && msg.contains("--right-wheel-path"),
            "{msg}"
        );
        assert!(!msg.contains('\n'), "{msg}");
        assert_eq!(exit_code_of(&e), 2);
    }
}

#[test]
fn an_unreachable_simulator_is_reported_within_the_timeout() {
    let endpoint = dead_endpoint();
    let mut opts = options(&endpoint);
    opts.timeout = Duration::from_millis(700);
    let t0 = Instant::now();
    let e = CoppeliaSim::connect(&opts, Arc::new(AtomicBool::new(false)))
        .err()
        .unwrap();
    let took = t0.elapsed();
    // At least the timeout, and not much more (a generous margin for a busy machine).
    assert!(
        took >= Duration::from_millis(700) && took < Duration::from_millis(3000),
        "{took:?}"
    );
    let msg = format!("{e:#}");
    assert!(
        msg.contains(&endpoint)
            && msg.contains("odolab serve-sim")
            && msg.contains("ZMQ remote API"),
        "{msg}"
    );
    assert_eq!(exit_code_of(&e), 3);
}

#[test]
fn a_timed_out_socket_is_replaced_not_reused() {
    // A server that ignores the first request and answers the next: with a ROUTER socket it
    // sees which socket each request came from.
    let context = zmq::Context::new();
    let router = context.socket(zmq::ROUTER).unwrap();
    router.bind("tcp://127.0.0.1:*").unwrap();
    let endpoint = router.get_last_endpoint().unwrap().unwrap();
    let server = std::thread::spawn(move || {
        let mut senders = Vec::new();
        for i in 0..2 {
            let frames = router.recv_multipart(0).unwrap();
            senders.push(frames[0].clone());
            if i == 1 {
                router
                    .send_multipart([frames[0].clone(), vec![], codec::encode_ret(&[])], 0)
                    .unwrap();
            }
        }
        senders
    });
    let mut c = Client::connect(
        &endpoint,
        ClientOptions {
            timeout: Duration::from_millis(300),
            ..ClientOptions::default()
        },
    )
    .unwrap();
    let t0 = Instant::now();
    match c.call("sim.getSimulationTime", vec![]) {
        Err(CallError::Timeout { func, .. }) => assert_eq!(func, "sim.getSimulationTime"),
        other => panic!("expected a timeout, got {other:?}"),
    }
    assert!(
        t0.elapsed() < Duration::from_millis(3000),
        "{:?}",
        t0.elapsed()
    );
    // The next call works: it went out on a new socket (a stuck REQ socket could not even send).
    assert_eq!(
        c.call("sim.startSimulation", vec![]).unwrap(),
        Vec::<Value>::new()
    );
    let senders = server.join().unwrap();
    assert_ne!(
        senders[0], senders[1],
        "the second request came from a new socket"
    );
}

#[test]
fn wheels_held_by_hand_are_commanded_every_step_and_followed() {
    // The twin answers sim.setJointTargetVelocity as CoppeliaSim does: the wheel is taken from
    // the scene's program. odolab commands the held targets before every step.
    let twin = twin("arena");
    let mut sim =
        CoppeliaSim::connect(&options(twin.endpoint()), Arc::new(AtomicBool::new(false))).unwrap();
    sim.command_wheels(Some((1.5, 2.5))).unwrap();
    let samples = backend_samples(&mut sim, 80);
    for s in samples.iter().rev().take(20) {
        assert!(
            (s.omega_l - 1.5).abs() < 0.2 && (s.omega_r - 2.5).abs() < 0.2,
            "{} {}",
            s.omega_l,
            s.omega_r
        );
    }
    // The scene's script cannot be given the wheels back through the API: said, not pretended.
    let err = sim.command_wheels(None).unwrap_err();
    assert!(
        format!("{err:#}").contains("keeps the last target velocities"),
        "{err:#}"
    );
}

#[test]
fn restart_stops_and_starts_coppeliasim_and_steps_on_from_its_start() {
    let twin = twin("circle");
    let mut sim = connect(twin.endpoint());
    let before = backend_samples(&mut sim, 20);
    assert!(before.last().unwrap().t > 0.9);
    let first = sim.restart().unwrap();
    // The new run starts at the scene's start, at time 0, as the first run did.
    assert_eq!(first.t, 0.0);
    assert_eq!(first.gt_world, before[0].gt_world);
    // Still lock-stepped: one step, one sample, 50 ms on.
    let next = sample(sim.step().unwrap());
    assert!((next.t - 0.05).abs() < 1e-9, "{}", next.t);
    assert_eq!(next, before[1], "the same run again (same seed)");
}
