//! `odolab serve-sim`'s twin over real TCP sockets: replies as CoppeliaSim encodes them,
//! CoppeliaSim-worded errors, stepping and states as CoppeliaSim does them, several clients,
//! `_*end*_`, idle timeouts — and it answers every malformed request without falling over.

mod common;

use common::{RawReq, client, client_with, hex, twin, twin_with};
use odolab::coppelia::api::SimApi;
use odolab::coppelia::client::CallError;
use odolab::coppelia::codec::{self, Floats, Reply, Value, int, text};
use odolab::coppelia::consts;
use odolab::coppelia::server::TwinOptions;
use odolab::coppelia::server::state::TwinState;
use odolab::sim::builtin::scene::Scene;
use proptest::prelude::*;
use std::sync::mpsc;
use std::time::{Duration, Instant};

const UUID: &str = "11111111-2222-4333-8444-555555555555";

fn time_of(sim: &mut SimApi) -> f64 {
    sim.get_simulation_time().unwrap()
}

#[test]
fn require_and_info_let_the_official_client_build_its_sim_object() {
    let twin = twin("arena");
    let raw = RawReq::connect(twin.endpoint());
    // require('sim') returns nothing: {ret: {}} exactly as CoppeliaSim's Lua encoder sends it.
    assert_eq!(
        hex(&raw.call(UUID, "zmqRemoteApi.require", &[text("sim")])),
        "a163726574a0"
    );
    let Reply::Ret(ret) =
        codec::decode_reply(&raw.call(UUID, "zmqRemoteApi.info", &[text("sim")])).unwrap()
    else {
        panic!("info failed")
    };
    let Some(Value::Map(info)) = ret.first() else {
        panic!("{ret:?}")
    };
    for f in [
        "getObject",
        "getObjectPosition",
        "getObjectOrientation",
        "getObjectPose",
        "getJointVelocity",
        "getJointPosition",
        "getShapeGeomInfo",
        "getSimulationTimeStep",
        "getSimulationTime",
        "getSimulationState",
        "setStepping",
        "step",
        "startSimulation",
        "stopSimulation",
        "addLog",
        "setJointTargetVelocity",
    ] {
        assert_eq!(
            codec::get(info, f),
            Some(&Value::Map(vec![(text("func"), Value::Map(vec![]))])),
            "{f}"
        );
    }
    for (name, value) in [
        ("simulation_stopped", 0),
        ("simulation_paused", 8),
        ("simulation_advancing_running", 17),
        ("handle_world", -1),
        ("handle_parent", -11),
        ("primitiveshape_cylinder", 5),
        ("verbosity_scriptinfos", 450),
    ] {
        assert_eq!(
            codec::get(info, name),
            Some(&Value::Map(vec![(text("const"), int(value))])),
            "{name}"
        );
    }
}

#[test]
fn floats_come_in_the_smallest_lossless_width_and_void_calls_as_an_empty_map() {
    let twin = twin("arena");
    let raw = RawReq::connect(twin.endpoint());
    // 0.05 needs a double; 0.0 fits a half.
    assert_eq!(
        hex(&raw.call(UUID, "sim.getSimulationTimeStep", &[])),
        "a16372657481fb3fa999999999999a"
    );
    assert_eq!(
        hex(&raw.call(UUID, "sim.getSimulationTime", &[])),
        "a16372657481f90000"
    );
    // The motor in the base frame: [0 (half), 0.1655 (double), 0 (half)].
    let pos = raw.call(UUID, "sim.getObjectPosition", &[int(50), int(15)]);
    assert_eq!(
        hex(&pos),
        "a163726574818 3f90000fb3fc52f1a9fbe76c9f90000".replace(' ', "")
    );
    // The wheel cylinder: result and type as integers, dims with 0.195 as a double.
    let Reply::Ret(geom) =
        codec::decode_reply(&raw.call(UUID, "sim.getShapeGeomInfo", &[int(53)])).unwrap()
    else {
        panic!()
    };
    assert_eq!(geom[0], int(6));
    assert_eq!(geom[1], int(consts::PRIMITIVESHAPE_CYLINDER));
    for void in [
        "sim.startSimulation",
        "sim.pauseSimulation",
        "sim.stopSimulation",
    ] {
        assert_eq!(hex(&raw.call(UUID, void, &[])), "a163726574a0", "{void}");
    }
    assert_eq!(
        hex(&raw.call(UUID, "sim.addLog", &[int(450), text("hello")])),
        "a163726574a0"
    );
}

#[test]
fn errors_are_worded_like_coppeliasim_and_name_the_call() {
    let twin = twin("arena");
    let mut sim = SimApi::new(client(twin.endpoint()));
    let remote = |r: Result<Vec<Value>, CallError>| match r {
        Err(CallError::Remote { func, message }) => (func, message),
        other => panic!("expected a CoppeliaSim error, got {other:?}"),
    };
    let (func, message) = remote(sim.call("sim.noSuchThing", vec![]));
    assert_eq!(
        (func.as_str(), message.as_str()),
        ("sim.noSuchThing", "No such function: sim.noSuchThing")
    );
    assert_eq!(
        remote(sim.call("simIK.solve", vec![])).1,
        "No such function: simIK.solve"
    );
    // An unknown path: CoppeliaSim's words, on two lines (sent with _=NL=_, restored here).
    let (_, m) = remote(sim.call("sim.getObject", vec![text("/Nope")]));
    assert!(
        m.starts_with(
            "in sim.getObject: object does not exist, or alias/path ('/Nope') is ill formatted."
        ) && m.contains('\n')
            && !m.contains("_=NL=_"),
        "{m}"
    );
    for (func, args, needle) in [
        (
            "sim.getObjectPosition",
            vec![text("15")],
            "argument type is not correct",
        ),
        ("sim.getObjectPosition", vec![], "not enough arguments"),
        ("sim.getSimulationTime", vec![int(1)], "too many arguments"),
        (
            "sim.getObjectPosition",
            vec![int(9999)],
            "object does not exist",
        ),
        (
            "sim.getObjectPosition",
            vec![Value::Integer(u64::MAX.into())],
            "argument type is not correct",
        ),
        (
            "sim.getObjectPosition",
            vec![Value::Float(1e300)],
            "argument type is not correct",
        ),
        (
            "sim.getJointVelocity",
            vec![int(15)],
            "object is not a joint",
        ),
        (
            "sim.getShapeGeomInfo",
            vec![int(50)],
            "object is not a shape",
        ),
        (
            "sim.setJointTargetVelocity",
            vec![int(50), Value::Float(f64::NAN)],
            "not a finite number",
        ),
        (
            "sim.setJointTargetVelocity",
            vec![int(50), Value::Float(f64::INFINITY)],
            "not a finite number",
        ),
        (
            "sim.setJointTargetVelocity",
            vec![int(50), Value::Float(1e12)],
            "out of range",
        ),
        (
            "zmqRemoteApi.require",
            vec![text("simIK")],
            "module 'simIK' not found",
        ),
        ("_*executed*_", vec![], "No such function: _*executed*_"),
    ] {
        let (f, m) = remote(sim.call(func, args.clone()));
        assert_eq!(f, func);
        assert!(m.contains(needle), "{func}({args:?}): {m}");
        if func.starts_with("sim.") && !m.starts_with("No such") {
            assert!(m.starts_with(&format!("in {func}: ")), "{m}");
        }
    }
    // The twin is still fine.
    assert_eq!(time_of(&mut sim), 0.0);
}

#[test]
fn a_step_waits_then_advances_exactly_one_step_after_the_acknowledgement() {
    // `--no-queue-window`: the step comes on the first acknowledgement (with the add-on's
    // window it comes when the window closes: tests/coppelia_fidelity.rs).
    let twin = twin_with("arena", |o| o.queue_window = false);
    let raw = RawReq::connect(twin.endpoint());
    let mut other = SimApi::new(client(twin.endpoint()));
    let ret = |b: Vec<u8>| match codec::decode_reply(&b).unwrap() {
        Reply::Ret(v) => v,
        r => panic!("{r:?}"),
    };
    // setStepping returns the previous level, per client.
    assert_eq!(
        ret(raw.call(UUID, "sim.setStepping", &[Value::Bool(true)])),
        vec![int(0)]
    );
    assert_eq!(
        ret(raw.call(UUID, "sim.setStepping", &[Value::Bool(true)])),
        vec![int(1)]
    );
    assert_eq!(
        ret(raw.call(UUID, "sim.setStepping", &[Value::Bool(false)])),
        vec![int(2)]
    );
    assert_eq!(
        other.set_stepping(false).unwrap(),
        0,
        "another client's level is its own"
    );
    raw.call(UUID, "sim.startSimulation", &[]);
    for k in 1..=5 {
        // The wait, byte for byte: {func: "_*wait*_", args: {}}.
        let wait = raw.call(UUID, "sim.step", &[]);
        assert_eq!(hex(&wait), hex(&codec::encode_wait()));
        assert_eq!(hex(&wait), "a26466756e63685f2a776169742a5f6461726773a0");
        // Nothing moves before the acknowledgement, even if another client looks.
        assert!((time_of(&mut other) - 0.05 * (k - 1) as f64).abs() < 1e-12);
        assert_eq!(hex(&raw.call(UUID, "_*executed*_", &[])), "a163726574a0");
        assert!((time_of(&mut other) - 0.05 * k as f64).abs() < 1e-12);
    }
    // While a client steps, the simulation does not run by itself.
    std::thread::sleep(Duration::from_millis(250));
    assert!((time_of(&mut other) - 0.25).abs() < 1e-12);
}

#[test]
fn a_stopped_or_paused_simulation_costs_one_wait_round_and_does_not_advance() {
    let twin = twin("arena");
    let mut sim = SimApi::new(client(twin.endpoint()));
    sim.set_stepping(true).unwrap();
    sim.step().unwrap();
    assert_eq!(
        sim.get_simulation_state().unwrap(),
        consts::SIMULATION_STOPPED
    );
    assert_eq!(time_of(&mut sim), 0.0);
    sim.start_simulation().unwrap();
    sim.step().unwrap();
    sim.pause_simulation().unwrap();
    assert_eq!(
        sim.get_simulation_state().unwrap(),
        consts::SIMULATION_PAUSED
    );
    let before = sim.client().traffic();
    sim.step().unwrap();
    assert_eq!(
        sim.client().traffic().exchanges - before.exchanges,
        2,
        "step + one wait"
    );
    assert!((time_of(&mut sim) - 0.05).abs() < 1e-12);
    // startSimulation resumes a paused run.
    sim.start_simulation().unwrap();
    assert_eq!(
        sim.get_simulation_state().unwrap(),
        consts::SIMULATION_ADVANCING_RUNNING
    );
    sim.step().unwrap();
    assert!((time_of(&mut sim) - 0.1).abs() < 1e-12);
}

#[test]
fn without_stepping_the_simulation_runs_in_real_time() {
    let twin = twin("arena");
    let mut sim = SimApi::new(client(twin.endpoint()));
    // It runs by itself: wait for 0.6 s of simulation. It started somewhere between the first
    // two instants and its time was read somewhere between the last two, so it was never ahead
    // of the wall clock (by more than the step just taken), however late a reply came.
    let before_start = Instant::now();
    sim.start_simulation().unwrap();
    let mut t = 0.0;
    let mut after_read = Instant::now();
    common::wait_until("0.6 s of simulation", || {
        t = time_of(&mut sim);
        after_read = Instant::now();
        t >= 0.6
    });
    let most = after_read.duration_since(before_start).as_secs_f64();
    assert!(t < most + 0.05 + 1e-9, "sim {t} s after at most {most} s");
    // A non-stepping client's step returns after the next real-time step.
    sim.step().unwrap();
    assert!(time_of(&mut sim) > t);
}

#[test]
fn several_stepping_clients_advance_in_lock_step_without_mixing_their_state() {
    let twin = twin("arena");
    let endpoint = twin.endpoint().to_owned();
    let mut control = SimApi::new(client(&endpoint));
    let (ready_tx, ready_rx) = mpsc::channel();
    let (go_tx, go_rx) = mpsc::channel::<()>();
    let go = std::sync::Arc::new(std::sync::Mutex::new(go_rx));
    let steppers: Vec<_> = (0..2)
        .map(|_| {
            let endpoint = endpoint.clone();
            let ready = ready_tx.clone();
            let go = go.clone();
            std::thread::spawn(move || {
                let mut sim = SimApi::new(client(&endpoint));
                // Each client's first setStepping sees its own level 0.
                let level = sim.set_stepping(true).unwrap();
                ready.send(level).unwrap();
                go.lock().unwrap().recv().unwrap();
                (0..20)
                    .map(|_| {
                        sim.step().unwrap();
                        sim.get_simulation_time().unwrap()
                    })
                    .collect::<Vec<f64>>()
            })
        })
        .collect();
    assert_eq!([ready_rx.recv().unwrap(), ready_rx.recv().unwrap()], [0, 0]);
    control.start_simulation().unwrap();
    go_tx.send(()).unwrap();
    go_tx.send(()).unwrap();
    for s in steppers {
        let times = s.join().unwrap();
        // Each sees every step once, in order: one step per pair of sim.step calls.
        for (k, t) in times.iter().enumerate() {
            assert!((t - 0.05 * (k + 1) as f64).abs() < 1e-9, "{times:?}");
        }
    }
    // The non-stepping control client was never blocked and sees the end state.
    assert!((time_of(&mut control) - 1.0).abs() < 1e-9);
}

/// `b` steps while `a` (stepping, silent) holds the simulation; returns how long b's step took.
/// When a silent stepping client's last request was made, and when another client's step,
/// held by it, completed after `release`.
struct Blocked {
    a_last_sent: Instant,
    a_last_answered: Instant,
    released: Instant,
    completed: Instant,
}

fn step_blocked_by_a_silent_stepper(
    idle_timeout_s: u64,
    release: impl FnOnce(&str, &str),
) -> Blocked {
    let twin = twin("arena");
    let endpoint = twin.endpoint().to_owned();
    let mut a = SimApi::new(client_with(&endpoint, |o| {
        o.idle_timeout_s = idle_timeout_s
    }));
    a.set_stepping(true).unwrap();
    let a_last_sent = Instant::now();
    a.start_simulation().unwrap();
    let a_last_answered = Instant::now();
    let uuid_a = a.client().uuid().to_owned();
    let (tx, rx) = mpsc::channel();
    let e = endpoint.clone();
    std::thread::spawn(move || {
        let mut b = SimApi::new(client(&e));
        b.set_stepping(true).unwrap();
        b.step().unwrap();
        let completed = Instant::now();
        tx.send((completed, b.get_simulation_time().unwrap()))
            .unwrap();
    });
    // `a` never steps: b's step cannot complete.
    assert!(
        rx.recv_timeout(Duration::from_millis(300)).is_err(),
        "b stepped past a"
    );
    std::mem::forget(a); // no _*end*_ from a on drop: it just goes silent
    let released = Instant::now();
    release(&endpoint, &uuid_a);
    let (completed, t) = rx
        .recv_timeout(common::PATIENCE)
        .expect("b's step completes");
    assert!((t - 0.05).abs() < 1e-12);
    Blocked {
        a_last_sent,
        a_last_answered,
        released,
        completed,
    }
}

#[test]
fn end_replies_an_empty_map_and_forgets_the_client() {
    let b = step_blocked_by_a_silent_stepper(600, |endpoint, uuid_a| {
        let raw = RawReq::connect(endpoint);
        assert_eq!(hex(&raw.call(uuid_a, "_*end*_", &[])), "a0");
    });
    // At once (not after a's 600 s timeout; a generous margin for a busy machine).
    let took = b.completed.duration_since(b.released);
    assert!(took < Duration::from_secs(5), "{took:?}");
}

#[test]
fn idle_clients_are_forgotten_after_their_timeout() {
    // a asked to be forgotten after 1 s of silence; b's step goes through then: not before 1 s
    // after a's last request, and not long after (the twin checks every 100 ms; a generous
    // margin for a busy machine).
    let b = step_blocked_by_a_silent_stepper(1, |_, _| {});
    let earliest = b.completed.duration_since(b.a_last_sent);
    let latest = b.completed.duration_since(b.a_last_answered);
    assert!(
        earliest >= Duration::from_secs(1) && latest < Duration::from_secs(5),
        "{earliest:?} / {latest:?}"
    );
}

#[test]
fn stop_after_presses_stop_like_a_user_keeping_stepping_and_a_client_stop_resets_it() {
    let twin = twin_with("circle", |o| o.stop_after = Some(1.0));
    let mut sim = SimApi::new(client(twin.endpoint()));
    let p0 = sim.get_object_pose(15, -1).unwrap();
    sim.set_stepping(true).unwrap();
    sim.start_simulation().unwrap();
    for k in 1..=20 {
        sim.step().unwrap();
        assert!((time_of(&mut sim) - 0.05 * k as f64).abs() < 1e-9);
        assert_eq!(
            sim.get_simulation_state().unwrap(),
            consts::SIMULATION_ADVANCING_RUNNING
        );
    }
    // The step after 1 s finds the twin's Stop.
    sim.step().unwrap();
    assert_eq!(
        sim.get_simulation_state().unwrap(),
        consts::SIMULATION_STOPPED
    );
    assert_eq!(time_of(&mut sim), 0.0);
    assert_eq!(
        sim.get_object_pose(15, -1).unwrap(),
        p0,
        "the scene is back at its start"
    );
    // The GUI's Stop keeps every client's stepping level (the add-on's sysCall_afterSimulation
    // only resets currentStep).
    assert_eq!(
        sim.set_stepping(true).unwrap(),
        1,
        "the GUI's Stop keeps stepping"
    );
    assert_eq!(sim.set_stepping(false).unwrap(), 2);
    // A new start is a fresh run, lock-stepped again from the client's first step on (before
    // it, the kept desiredStep lets the add-on run ahead, as CoppeliaSim does).
    sim.start_simulation().unwrap();
    sim.step().unwrap();
    let t1 = time_of(&mut sim);
    assert!(t1 > 0.0 && t1 <= 1.05 + 1e-9, "{t1}");
    for k in 1..=5 {
        sim.step().unwrap();
        assert!((time_of(&mut sim) - t1 - 0.05 * k as f64).abs() < 1e-9);
    }
    // A client's stopSimulation resets every client's stepping.
    sim.stop_simulation().unwrap();
    assert_eq!(sim.set_stepping(true).unwrap(), 0);
}

#[test]
fn paths_resolve_stock_aliases_and_old_names() {
    let twin = twin_with("arena", |o| o.robot_alias = "Pioneer_p3dx".into());
    let mut sim = SimApi::new(client(twin.endpoint()));
    let base = sim.get_object("/Pioneer_p3dx").unwrap();
    // An old name: sim.getObjectHandle finds it (odolab's get_object sends names there), while
    // sim.getObject, as CoppeliaSim's, takes paths only.
    assert_eq!(sim.get_object("Pioneer_p3dx").unwrap(), base);
    assert!(
        sim.call("sim.getObject", vec![text("Pioneer_p3dx")])
            .is_err()
    );
    assert_eq!(
        sim.get_object("Pioneer_p3dx_rightWheel").unwrap(),
        sim.get_object("/rightMotor/rightWheel").unwrap()
    );
    // getObject's noError option.
    let r = sim
        .call(
            "sim.getObject",
            vec![
                text("/Nope"),
                Value::Map(vec![(text("noError"), Value::Bool(true))]),
            ],
        )
        .unwrap();
    assert_eq!(r, vec![int(-1)]);
}

// ---------------------------------------------------------------------------------------------
// Malformed input: always an answer, never a crash.

fn valid_requests() -> Vec<Vec<u8>> {
    let calls: Vec<(&str, Vec<Value>)> = vec![
        ("zmqRemoteApi.require", vec![text("sim")]),
        ("sim.setStepping", vec![Value::Bool(true)]),
        ("sim.startSimulation", vec![]),
        ("sim.step", vec![]),
        ("_*executed*_", vec![]),
        ("sim.getObjectPose", vec![int(15), int(-1)]),
        (
            "sim.setJointTargetVelocity",
            vec![int(50), Value::Float(1.5)],
        ),
        ("sim.getObject", vec![text("/PioneerP3DX/leftMotor")]),
        ("sim.stopSimulation", vec![]),
        ("_*end*_", vec![]),
    ];
    calls
        .iter()
        .map(|(f, a)| codec::encode_request(f, a, UUID, None))
        .collect()
}

/// Every reply is one CBOR map saying something a client understands.
fn is_an_answer(reply: &[u8]) -> bool {
    match codec::decode(reply) {
        Ok(Value::Map(m)) => {
            m.is_empty()
                || ["ret", "err", "func"]
                    .iter()
                    .any(|k| codec::get(&m, k).is_some())
                || codec::get(&m, "success") == Some(&Value::Bool(false))
        }
        _ => false,
    }
}

fn mutate(mut bytes: Vec<u8>, seed: u64) -> Vec<u8> {
    // A small deterministic generator: flip, insert, delete or truncate.
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        s
    };
    for _ in 0..(1 + next() % 4) {
        let i = (next() as usize) % bytes.len().max(1);
        match next() % 4 {
            0 if !bytes.is_empty() => bytes[i] = next() as u8,
            1 => bytes.insert(i.min(bytes.len()), next() as u8),
            2 if !bytes.is_empty() => {
                bytes.remove(i);
            }
            _ => bytes.truncate(i),
        }
    }
    bytes
}

#[test]
fn the_server_answers_every_malformed_request_over_the_socket_and_keeps_serving() {
    let twin = twin("arena");
    let raw = RawReq::connect(twin.endpoint());
    let map = |pairs: Vec<(&str, Value)>| {
        codec::encode(
            &Value::Map(pairs.into_iter().map(|(k, v)| (text(k), v)).collect()),
            Floats::Double,
        )
    };
    let position = || text("sim.getObjectPosition");
    let mut cases: Vec<Vec<u8>> = vec![
        vec![],
        vec![0xff],
        b"not cbor at all".to_vec(),
        codec::encode(&int(5), Floats::Double),
        codec::encode(&Value::Array(vec![text("func")]), Floats::Double),
        map(vec![("uuid", text(UUID))]),
        map(vec![("func", text("sim.step"))]),
        map(vec![("func", int(3)), ("uuid", text(UUID))]),
        map(vec![
            ("func", position()),
            ("args", text("15")),
            ("uuid", text(UUID)),
        ]),
        map(vec![
            ("func", position()),
            ("args", Value::Array(vec![int(15)])),
            ("argsL", int(1_000_000)),
            ("uuid", text(UUID)),
        ]),
        map(vec![
            ("func", position()),
            ("args", Value::Array(vec![int(15)])),
            ("uuid", Value::Integer(7.into())),
        ]),
    ];
    let valid = valid_requests();
    for seed in 0..400u64 {
        cases.push(mutate(valid[seed as usize % valid.len()].clone(), seed));
    }
    for (i, request) in cases.iter().enumerate() {
        let reply = raw.roundtrip(request);
        assert!(
            is_an_answer(&reply),
            "case {i} {}: reply {}",
            hex(request),
            hex(&reply)
        );
    }
    // A multipart message is malformed too, and answered.
    raw.socket
        .send_multipart([&b"a"[..], &b"b"[..]], 0)
        .unwrap();
    assert!(raw.socket.poll(zmq::POLLIN, 3000).unwrap() > 0);
    assert!(is_an_answer(&raw.socket.recv_bytes(0).unwrap()));
    // Still serving properly.
    let mut sim = SimApi::new(client(twin.endpoint()));
    assert_eq!(sim.get_simulation_time_step().unwrap(), 0.05);
}

fn state() -> TwinState {
    static ARENA: std::sync::OnceLock<Scene> = std::sync::OnceLock::new();
    let scene = ARENA.get_or_init(|| Scene::load("arena").unwrap());
    TwinState::new(&TwinOptions::local(scene.clone()))
}

fn request_value() -> impl Strategy<Value = Value> {
    let names = prop_oneof![
        Just(String::from("sim.step")),
        Just(String::from("_*executed*_")),
        Just(String::from("_*end*_")),
        Just(String::from("sim.setStepping")),
        Just(String::from("sim.startSimulation")),
        Just(String::from("sim.pauseSimulation")),
        Just(String::from("sim.stopSimulation")),
        Just(String::from("sim.getObject")),
        Just(String::from("sim.getObjectPose")),
        Just(String::from("sim.getObjectOrientation")),
        Just(String::from("sim.getShapeGeomInfo")),
        Just(String::from("sim.setJointTargetVelocity")),
        Just(String::from("sim.getJointVelocity")),
        Just(String::from("zmqRemoteApi.info")),
        Just(String::from("zmqRemoteApi.require")),
        ".{0,20}".prop_map(String::from),
    ];
    let arg = prop_oneof![
        any::<i64>().prop_map(int),
        prop_oneof![
            Just(15i64),
            Just(50),
            Just(51),
            Just(53),
            Just(-1),
            Just(-11)
        ]
        .prop_map(int),
        any::<f64>().prop_map(Value::Float),
        any::<u64>().prop_map(|n| Value::Integer(n.into())),
        ".{0,10}".prop_map(Value::Text),
        Just(text("/PioneerP3DX")),
        Just(text("_*NIL*_")),
        any::<bool>().prop_map(Value::Bool),
        Just(Value::Null),
        Just(Value::Map(vec![])),
        prop::collection::vec(any::<u8>(), 0..6).prop_map(Value::Bytes),
    ];
    (
        names,
        prop::collection::vec(arg, 0..5),
        prop::option::of(any::<i64>()),
        prop::option::of(prop_oneof![Just(UUID.to_owned()), ".{0,8}"]),
        prop::option::of(any::<f64>()),
    )
        .prop_map(|(func, args, args_l, uuid, timeout)| {
            let mut m = vec![
                (text("func"), text(&func)),
                (text("args"), Value::Array(args)),
            ];
            if let Some(n) = args_l {
                m.push((text("argsL"), int(n)));
            }
            if let Some(u) = uuid {
                m.push((text("uuid"), text(&u)));
            }
            if let Some(t) = timeout {
                m.push((text("timeout"), Value::Float(t)));
            }
            Value::Map(m)
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(600))]

    #[test]
    fn random_request_sequences_always_get_an_answer(requests in prop::collection::vec(request_value(), 1..30)) {
        let mut twin = state();
        let now = Instant::now();
        for r in requests {
            let reply = twin.handle(&codec::encode(&r, Floats::Double), now);
            prop_assert!(is_an_answer(&reply.bytes), "{:?} → {}", r, hex(&reply.bytes));
            prop_assert!(reply.hold.unwrap_or_default() <= Duration::from_millis(5));
            twin.tick(now);
        }
    }

    #[test]
    fn random_and_mutated_bytes_always_get_an_answer(
        bytes in prop::collection::vec(any::<u8>(), 0..200),
        which in 0usize..10,
        seed in any::<u64>(),
    ) {
        let mut twin = state();
        let now = Instant::now();
        prop_assert!(is_an_answer(&twin.handle(&bytes, now).bytes));
        let mutated = mutate(valid_requests()[which].clone(), seed);
        prop_assert!(is_an_answer(&twin.handle(&mutated, now).bytes));
    }
}
