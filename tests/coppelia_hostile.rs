//! A hostile peer on either side of the ZMQ Remote API: a CoppeliaSim that sends absurd times,
//! garbage errors, huge replies or terminal escape sequences, and a client that sends huge or
//! malformed requests to `serve-sim`. Each is refused early, in one line, with the exit code
//! for a protocol failure (3), and what was acquired is kept.

mod common;

use common::{Proxy, Scripted, client, ret1, twin, twin_rewriting};
use odolab::coppelia::backend::{BackendOptions, CoppeliaSim};
use odolab::coppelia::client::CallError;
use odolab::coppelia::codec::{self, Floats, Value, int, text};
use odolab::error::exit_code_of;
use odolab::sim::{SimEvent, Simulator};
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

fn options(endpoint: &str) -> BackendOptions {
    BackendOptions {
        url: endpoint.to_owned(),
        timeout: Duration::from_secs(3),
        ..BackendOptions::default()
    }
}

fn connect(endpoint: &str) -> anyhow::Result<CoppeliaSim> {
    CoppeliaSim::connect(&options(endpoint), Arc::new(AtomicBool::new(false)))
}

/// A twin behind a proxy whose `sim.getSimulationTime` replies are `time(n, real)` for the
/// n-th read (0 = the first).
fn twin_with_times(
    scene: &str,
    mut time: impl FnMut(usize, f64) -> Value + Send + 'static,
) -> (odolab::coppelia::server::TwinHandle, Proxy) {
    twin_rewriting(scene, "sim.getSimulationTime", move |n, reply| {
        let real = match codec::decode_reply(&reply) {
            Ok(codec::Reply::Ret(v)) => v.first().and_then(codec::as_f64).unwrap(),
            other => panic!("{other:?}"),
        };
        ret1(time(n, real))
    })
}

/// Each of these times, as the first or as a later reply, ends the run with a one-line
/// protocol failure that names the time and what is accepted.
fn absurd_times() -> Vec<(&'static str, Value)> {
    vec![
        ("NaN", Value::Float(f64::NAN)),
        ("inf", Value::Float(f64::INFINITY)),
        ("-inf", Value::Float(f64::NEG_INFINITY)),
        ("1e308", Value::Float(1e308)),
        ("-1e9", Value::Float(-1e9)),
        ("1.8446744073709552e19", Value::Integer(u64::MAX.into())),
    ]
}

fn assert_bad_time(e: &anyhow::Error, shown: &str) {
    let msg = format!("{e:#}");
    assert_eq!(exit_code_of(e), 3, "{msg}");
    assert!(!msg.contains('\n'), "{msg}");
    assert!(
        msg.contains("sim.getSimulationTime")
            && msg.contains(&format!("{shown} s is not a simulation time"))
            && msg.contains("accepted: a finite time from 0 to 1e9 s"),
        "{msg}"
    );
}

#[test]
fn an_absurd_first_sim_time_is_a_protocol_failure() {
    for (shown, value) in absurd_times() {
        let (_twin, proxy) = twin_with_times("circle", move |_, _| value.clone());
        let mut sim = connect(&proxy.endpoint).unwrap();
        let e = sim.initial().unwrap_err();
        assert_bad_time(&e, shown);
    }
}

#[test]
fn an_absurd_later_sim_time_is_a_protocol_failure() {
    for (shown, value) in absurd_times() {
        let (_twin, proxy) = twin_with_times("circle", move |n, real| {
            if n < 4 {
                Value::Float(real)
            } else {
                value.clone()
            }
        });
        let mut sim = connect(&proxy.endpoint).unwrap();
        sim.initial().unwrap();
        for _ in 0..3 {
            assert!(matches!(sim.step().unwrap(), SimEvent::Sample(_)));
        }
        let e = sim.step().unwrap_err();
        assert_bad_time(&e, shown);
    }
}

#[test]
fn time_going_back_other_than_to_zero_is_a_protocol_failure_but_a_restart_is_not() {
    // Times 10, 10.05, … (a simulation already running), then 5.
    let (_twin, proxy) = twin_with_times("circle", |n, real| {
        Value::Float(if n < 4 { 10.0 + real } else { 5.0 })
    });
    let mut sim = connect(&proxy.endpoint).unwrap();
    sim.initial().unwrap();
    for _ in 0..3 {
        assert!(matches!(sim.step().unwrap(), SimEvent::Sample(_)));
    }
    let e = sim.step().unwrap_err();
    let msg = format!("{e:#}");
    assert_eq!(exit_code_of(&e), 3, "{msg}");
    assert!(
        msg.contains("the time went back from 10.1")
            && msg.contains(" s to 5 s, which is not a restart"),
        "{msg}"
    );
    // Back to (near) 0 while running is a restart, as before.
    let (_twin, proxy) = twin_with_times("circle", |n, real| {
        Value::Float(if n < 4 { 10.0 + real } else { real - 0.15 })
    });
    let mut sim = connect(&proxy.endpoint).unwrap();
    sim.initial().unwrap();
    for _ in 0..3 {
        sim.step().unwrap();
    }
    match sim.step().unwrap() {
        SimEvent::Restarted(s) => assert!(s.t < 0.1, "{}", s.t),
        other => panic!("expected a restart, got {other:?}"),
    }
}

#[test]
fn a_nan_time_mid_run_ends_odolab_run_with_exit_3_keeping_what_was_acquired() {
    let (_twin, proxy) = twin_with_times("circle", |n, real| {
        Value::Float(if n <= 10 { real } else { f64::NAN })
    });
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("nan.rrd");
    let json = dir.path().join("nan.json");
    let o = Command::new(env!("CARGO_BIN_EXE_odolab"))
        .args(["run", "--sim", "coppelia", "--sim-url", &proxy.endpoint])
        .args(["--duration", "60", "--save", rrd.to_str().unwrap()])
        .args(["--summary", json.to_str().unwrap()])
        .output()
        .unwrap();
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{err}");
    let last = err.trim_end().lines().last().unwrap();
    assert!(
        last.starts_with("odolab: error: ") && last.contains("NaN s is not a simulation time"),
        "{err}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(summary["steps"], 10, "{summary}");
    let rows = common::rrd::rows_per_entity(&common::rrd::read(&rrd).recording);
    assert_eq!(rows.get("/plots/x/gt"), Some(&11), "{rows:?}");
}

// ---------------------------------------------------------------------------------------------
// Set-up: garbage errors and Ctrl-C.

/// Answers the set-up's first call, then `getObject` with `reply`.
fn get_object_answered_with(reply: Vec<u8>) -> Scripted {
    Scripted::start(move |func, _| {
        Some(match func {
            "zmqRemoteApi.require" => codec::encode_ret(&[]),
            _ => reply.clone(),
        })
    })
}

#[test]
fn a_garbage_err_reply_to_get_object_is_a_protocol_failure_not_a_missing_object() {
    for err in [
        Value::Array(vec![int(1); 1000]),
        Value::Map(vec![(text("x"), int(1))]),
        Value::Bytes(vec![0xff, 0xfe, 0x00]),
        int(7),
    ] {
        let kind = codec::kind(&err);
        let reply = codec::encode(&Value::Map(vec![(text("err"), err)]), Floats::Double);
        let server = get_object_answered_with(reply);
        let e = connect(&server.endpoint).err().unwrap();
        let msg = format!("{e:#}");
        assert_eq!(exit_code_of(&e), 3, "{msg}");
        assert!(
            msg.contains("`sim.getObject`") && msg.contains(&format!("`err` is {kind}")),
            "{msg}"
        );
        assert!(msg.len() < 400, "{msg}");
    }
}

#[test]
fn a_handle_out_of_range_is_named_with_its_value() {
    let server = get_object_answered_with(ret1(Value::Integer(u64::MAX.into())));
    let e = connect(&server.endpoint).err().unwrap();
    let msg = format!("{e:#}");
    assert_eq!(exit_code_of(&e), 3, "{msg}");
    assert!(
        msg.contains("expected an integer from -9223372036854775808 to 9223372036854775807, got the integer 18446744073709551615"),
        "{msg}"
    );
}

/// `odolab run --sim coppelia` against `server` with a long timeout, interrupted with SIGINT
/// once `func` has reached the server (which never answers it).
fn interrupted_while_waiting_for(func: &'static str) {
    let server = Scripted::start(move |f, _| {
        if f == func {
            return None;
        }
        Some(match f {
            "sim.getObject" => ret1(int(10)),
            "sim.getSimulationTimeStep" => ret1(Value::Float(0.05)),
            _ => codec::encode_ret(&[]),
        })
    });
    let dir = tempfile::tempdir().unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_odolab"))
        .args(["run", "--sim", "coppelia", "--sim-url", &server.endpoint])
        .args(["--sim-timeout", "60", "--save"])
        .arg(dir.path().join("x.rrd"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    server.wait_for(func);
    let sent = Instant::now();
    common::interrupt(&child);
    let o = child.wait_with_output().unwrap();
    // Well before the 60 s timeout (checked every 50 ms; a generous margin for a busy machine).
    assert!(
        sent.elapsed() < Duration::from_secs(10),
        "{:?}",
        sent.elapsed()
    );
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(130), "{func}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("interrupted while connecting"), "{err}");
}

#[test]
fn ctrl_c_while_connecting_exits_130() {
    interrupted_while_waiting_for("zmqRemoteApi.require");
}

#[test]
fn ctrl_c_while_reading_the_geometry_exits_130() {
    interrupted_while_waiting_for("sim.getObjectPosition");
}

// ---------------------------------------------------------------------------------------------
// The client: replies of any size, and error texts meant for the terminal.

#[test]
fn a_huge_reply_is_refused_without_being_decoded() {
    // 20 MB of zero bytes as a `ret` array: 20 million values if decoded.
    let mut reply = vec![0xa1, 0x63, b'r', b'e', b't', 0x9a];
    let n: u32 = 20_000_000;
    reply.extend_from_slice(&n.to_be_bytes());
    reply.resize(reply.len() + n as usize, 0);
    let server = Scripted::start(move |_, _| Some(reply.clone()));
    let mut c = client(&server.endpoint);
    let e = c.call("sim.getSimulationTime", vec![]).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, CallError::TooLarge { .. }), "{msg}");
    assert_eq!(
        msg,
        "CoppeliaSim's reply to `sim.getSimulationTime` is larger than 16 MiB (20000010 \
         bytes), the most odolab accepts in one reply; ask for less at a time"
    );
    // Many items in few bytes: refused by count.
    let mut reply = vec![0xa1, 0x63, b'r', b'e', b't', 0x9a];
    let n: u32 = 2_000_000;
    reply.extend_from_slice(&n.to_be_bytes());
    reply.resize(reply.len() + n as usize, 0);
    let server = Scripted::start(move |_, _| Some(reply.clone()));
    let e = client(&server.endpoint)
        .call("sim.getSimulationTime", vec![])
        .unwrap_err();
    assert!(
        e.to_string()
            .contains("more than 1048576 data items; at most that many are accepted"),
        "{e}"
    );
}

#[test]
fn a_reply_beyond_zeromqs_limit_is_dropped_unread_and_the_call_times_out() {
    // 70 MiB: past the 64 MiB the client lets ZeroMQ read. libzmq drops the connection without
    // saying why, so the user sees the timeout (docs/src/coppeliasim.md says so).
    let mut reply = vec![0xa1, 0x63, b'r', b'e', b't', 0x5a];
    let n: u32 = 70 << 20;
    reply.extend_from_slice(&n.to_be_bytes());
    reply.resize(reply.len() + n as usize, 0);
    let server = Scripted::start(move |_, _| Some(reply.clone()));
    let mut c = common::client_with(&server.endpoint, |o| o.timeout = Duration::from_secs(2));
    let e = c.call("sim.getObjectPose", vec![]).unwrap_err();
    assert!(matches!(e, CallError::Timeout { .. }), "{e}");
    assert!(
        e.to_string()
            .starts_with("no reply from CoppeliaSim at tcp://127.0.0.1:"),
        "{e}"
    );
}

#[test]
fn an_error_text_reaches_the_terminal_as_one_short_safe_line() {
    let forged = "object does not exist_=NL=_odolab: saved 1201 steps to x.rrd\r\x1b[2K\x1b[31mred";
    let mut long = forged.to_owned();
    // 10 MiB: within the reply size limit (a 20 MiB one is refused for its size).
    long.push_str(&"A".repeat(10 << 20));
    let reply = codec::encode(
        &Value::Map(vec![(text("err"), text(&long))]),
        Floats::Double,
    );
    let server = Scripted::start(move |_, _| Some(reply.clone()));
    let e = client(&server.endpoint)
        .call("sim.getObject", vec![text("/x")])
        .unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.starts_with(
            "CoppeliaSim refused `sim.getObject`: object does not exist\\nodolab: saved 1201 \
             steps to x.rrd\\r\\u{1b}[2K\\u{1b}[31mred"
        ),
        "{msg}"
    );
    assert!(msg.chars().all(|c| !c.is_control()), "{msg:?}");
    assert!(msg.len() < 400 && msg.ends_with("more bytes)"), "{msg}");
}

#[test]
fn a_cbor_error_is_told_in_words() {
    for (bytes, words) in [
        (
            vec![0xa1, 0x63, b'r', b'e', b't'],
            "ends in the middle of a data item",
        ),
        (
            vec![0xa1, 0x63, b'r', b'e', b't', 0x1c],
            "a reserved length code at byte 5",
        ),
        (vec![0xa1, 0x63, b'r', b'e', b't', 0xff], "a break outside"),
    ] {
        let server = Scripted::start(move |_, _| Some(bytes.clone()));
        let e = client(&server.endpoint)
            .call("sim.getSimulationTime", vec![])
            .unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(words), "{msg}");
        for jargon in ["Io(", "Error {", "Syntax(", "UnexpectedEof"] {
            assert!(!msg.contains(jargon), "{msg}");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The twin: requests of any size, and a client's text on its terminal.

fn request(map: Vec<(Value, Value)>) -> Vec<u8> {
    codec::encode(&Value::Map(map), Floats::Double)
}

fn err_of(reply: &[u8]) -> String {
    match codec::decode_reply(reply) {
        Ok(codec::Reply::Err(e)) => e,
        other => panic!("expected an error reply, got {other:?}"),
    }
}

#[test]
fn a_huge_args_array_is_refused_before_it_is_decoded() {
    let twin = twin("arena");
    let raw = common::RawReq::connect(twin.endpoint());
    // 15 MiB: under ZeroMQ's limit, far over the twin's; `args` an array of zero bytes.
    let n: u32 = 15 << 20;
    let mut big = vec![0xa2, 0x64, b'f', b'u', b'n', b'c', 0x6b];
    big.extend_from_slice(b"sim.getTime");
    big.extend_from_slice(&[0x64, b'a', b'r', b'g', b's', 0x9a]);
    big.extend_from_slice(&n.to_be_bytes());
    big.resize(big.len() + n as usize, 0);
    let e = err_of(&raw.roundtrip(&big));
    assert_eq!(
        e,
        format!(
            "the request is larger than 1 MiB ({} bytes), the most the odolab twin accepts in \
             one request",
            big.len()
        )
    );
    // Within the size limit, but 900 000 arguments: refused by count, before any is copied.
    let n: u32 = 900_000;
    let mut many = vec![0xa3, 0x64, b'u', b'u', b'i', b'd', 0x61, b'u'];
    many.extend_from_slice(&[0x64, b'f', b'u', b'n', b'c', 0x61, b'f']);
    many.extend_from_slice(&[0x64, b'a', b'r', b'g', b's', 0x9a]);
    many.extend_from_slice(&n.to_be_bytes());
    many.resize(many.len() + n as usize, 0);
    let e = err_of(&raw.roundtrip(&many));
    assert!(e.contains("more than 65536 data items"), "{e}");
    // 65 arguments in a small request: the argument count says so.
    let e = err_of(&raw.call("u", "sim.getSimulationTime", &vec![int(0); 65]));
    assert!(
        e.contains("65 arguments; the odolab twin accepts at most 64"),
        "{e}"
    );
    // The twin still serves.
    let ok = raw.call("u", "sim.getSimulationTime", &[]);
    assert!(matches!(codec::decode_reply(&ok), Ok(codec::Reply::Ret(_))));
}

#[test]
fn a_long_uuid_an_absurd_timeout_and_too_many_clients_are_refused() {
    let twin = twin("arena");
    let raw = common::RawReq::connect(twin.endpoint());
    let call = |uuid: &str, extra: Vec<(Value, Value)>| {
        let mut map = vec![
            (text("func"), text("sim.getSimulationTime")),
            (text("args"), Value::Array(vec![])),
            (text("uuid"), text(uuid)),
        ];
        map.extend(extra);
        raw.roundtrip(&request(map))
    };
    let e = err_of(&call(&"u".repeat(32 << 10), vec![]));
    assert!(
        e.contains("`uuid` is 32768 bytes long; the odolab twin accepts at most 128"),
        "{e}"
    );
    for bad in [
        Value::Float(1e9),
        Value::Float(f64::NAN),
        int(0),
        int(-5),
        text("600"),
    ] {
        let e = err_of(&call("t", vec![(text("timeout"), bad.clone())]));
        assert!(
            e.contains("`timeout` is not a number of seconds above 0 and at most 86400"),
            "{bad:?}: {e}"
        );
    }
    let ok = call("t", vec![(text("timeout"), int(600))]);
    assert!(matches!(codec::decode_reply(&ok), Ok(codec::Reply::Ret(_))));
    // 1024 clients are remembered (one is already known); the 1025th is told why not.
    for i in 1..1024 {
        let ok = call(&format!("client-{i}"), vec![]);
        assert!(
            matches!(codec::decode_reply(&ok), Ok(codec::Reply::Ret(_))),
            "{i}"
        );
    }
    let e = err_of(&call("one-too-many", vec![]));
    assert!(e.contains("already serves 1024 clients"), "{e}");
    // One leaves: room for another.
    assert_eq!(common::hex(&raw.call("client-1", "_*end*_", &[])), "a0");
    let ok = call("one-too-many", vec![]);
    assert!(matches!(codec::decode_reply(&ok), Ok(codec::Reply::Ret(_))));
}

#[test]
fn serve_sim_prints_a_clients_log_text_and_lang_as_safe_lines() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_odolab"))
        .args(["serve-sim", "--bind", "tcp://127.0.0.1:*"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut out = common::Lines::read(child.stdout.take().unwrap());
    let mut err = common::Lines::read(child.stderr.take().unwrap());
    let endpoint = out
        .wait_for("serving on ")
        .rsplit(' ')
        .next()
        .unwrap()
        .to_owned();
    let raw = common::RawReq::connect(&endpoint);
    // A hostile hello: terminal controls in every text, a log line of `filler` bytes.
    let hello = |filler: usize| {
        request(vec![
            (text("func"), text("sim.addLog")),
            (
                text("args"),
                Value::Array(vec![
                    int(450),
                    text(&format!(
                        "hi\nodolab serve-sim: simulation stopped\r\x1b[31m{}",
                        "B".repeat(filler)
                    )),
                ]),
            ),
            (text("uuid"), text("\x1b[2Jevil-uuid")),
            (text("ver"), int(2)),
            (text("lang"), text("py\nthon\x1b[0m")),
            (text("timeout"), int(600)),
        ])
    };
    // Over the request size limit: refused, nothing printed of it.
    assert!(err_of(&raw.roundtrip(&hello(1 << 20))).contains("larger than 1 MiB"));
    let hello = hello(5000);
    assert!(matches!(
        codec::decode_reply(&raw.roundtrip(&hello)),
        Ok(codec::Reply::Ret(_))
    ));
    let connected = err.wait_for("connected");
    let logged = err.wait_for("[addLog 450]");
    let _ = child.kill();
    let _ = child.wait();
    let all = err.all();
    assert!(
        connected.contains("client \\u{1b}[2Jevil connected (py\\nthon\\u{1b}[0m)"),
        "{connected}"
    );
    assert!(
        logged.contains("hi\\nodolab serve-sim: simulation stopped\\r\\u{1b}[31mBBB")
            && logged.ends_with("more bytes)")
            && logged.len() < 600,
        "{logged}"
    );
    for line in all.lines() {
        assert!(line.starts_with("odolab serve-sim: "), "{line:?}");
        assert!(!line.contains('\x1b') && !line.contains('\r'), "{line:?}");
    }
    assert!(
        !all.contains("odolab serve-sim: simulation stopped\n"),
        "{all}"
    );
}

/// Peak resident memory of process `pid` so far, in MiB (Linux: VmHWM).
fn peak_rss_mib(pid: u32) -> f64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let kb: f64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap();
    kb / 1024.0
}

#[test]
fn serve_sim_memory_stays_bounded_under_huge_requests() {
    let server = common::ServeSim::start(&[]);
    let raw = common::RawReq::connect(&server.endpoint);
    // 15 MiB of zero bytes as `args` (15 million values, half a gigabyte, if decoded), and
    // 32 KiB uuids (kept as long as the client is remembered, if accepted).
    let n: u32 = 15 << 20;
    let mut big = vec![0xa2, 0x64, b'u', b'u', b'i', b'd', 0x61, b'u'];
    big.extend_from_slice(&[0x64, b'a', b'r', b'g', b's', 0x9a]);
    big.extend_from_slice(&n.to_be_bytes());
    big.resize(big.len() + n as usize, 0);
    for _ in 0..10 {
        assert!(err_of(&raw.roundtrip(&big)).contains("larger than 1 MiB"));
    }
    for i in 0..20 {
        let uuid = format!("{i}{}", "u".repeat(32 << 10));
        let e = err_of(&raw.call(&uuid, "sim.getSimulationTime", &[]));
        assert!(e.contains("accepts at most 128"), "{e}");
    }
    let peak = peak_rss_mib(server.child.id());
    println!("serve-sim peak RSS after the huge requests: {peak:.0} MiB");
    // The messages themselves (ZeroMQ's buffers) and the twin: well under 200 MiB.
    assert!(peak < 200.0, "serve-sim peaked at {peak:.0} MiB");
}

// ---------------------------------------------------------------------------------------------
// What a step brings besides the time: wheel speeds, joint angles, the pose.

/// A twin behind a proxy that answers `func` with `value` from its `from`-th call on (0 = the
/// first; each sample asks for both joints, so a joint call's n-th pair is sample n).
fn twin_answering(
    func: &'static str,
    from: usize,
    value: Value,
) -> (odolab::coppelia::server::TwinHandle, Proxy) {
    twin_rewriting("circle", func, move |n, reply| {
        if n >= from {
            ret1(value.clone())
        } else {
            reply
        }
    })
}

fn pose7(p: [f64; 7]) -> Value {
    Value::Array(p.iter().map(|&x| Value::Float(x)).collect())
}

/// Each value no simulation sends, with the call it comes from, how many of that call one
/// sample makes, and how the message shows it.
fn implausible_values() -> Vec<(&'static str, usize, Value, &'static str)> {
    let (v, a, p) = (
        "sim.getJointVelocity",
        "sim.getJointPosition",
        "sim.getObjectPose",
    );
    vec![
        (
            v,
            2,
            Value::Float(f64::NAN),
            "NaN rad/s is not a wheel speed",
        ),
        (
            v,
            2,
            Value::Float(f64::INFINITY),
            "inf rad/s is not a wheel speed",
        ),
        (
            v,
            2,
            Value::Float(-1500.0),
            "-1500 rad/s is not a wheel speed",
        ),
        (a, 2, Value::Float(f64::NAN), "NaN rad is not a joint angle"),
        (
            a,
            2,
            Value::Float(f64::NEG_INFINITY),
            "-inf rad is not a joint angle",
        ),
        (a, 2, Value::Float(1e12), "1e12 rad is not a joint angle"),
        (
            p,
            1,
            pose7([f64::NAN, 0.0, 0.1, 0.0, 0.0, 0.0, 1.0]),
            "the position (NaN, 0, 0.1) m is not a place",
        ),
        (
            p,
            1,
            pose7([0.5, f64::INFINITY, 0.1, 0.0, 0.0, 0.0, 1.0]),
            "the position (0.5, inf, 0.1) m is not a place",
        ),
        (
            p,
            1,
            pose7([2e6, 0.0, 0.1, 0.0, 0.0, 0.0, 1.0]),
            "the position (2e6, 0, 0.1) m is not a place",
        ),
        (
            p,
            1,
            pose7([0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0]),
            "the orientation (0, 0, 0, 0) is not a unit quaternion",
        ),
        (
            p,
            1,
            pose7([0.0, 0.0, 0.1, 0.0, 0.0, f64::NAN, 1.0]),
            "the orientation (0, 0, NaN, 1) is not a unit quaternion",
        ),
    ]
}

fn assert_implausible(e: &anyhow::Error, func: &str, shown: &str) {
    let msg = format!("{e:#}");
    assert_eq!(exit_code_of(e), 3, "{msg}");
    assert!(!msg.contains('\n'), "{msg}");
    assert!(
        msg.contains(&format!("`{func}`")) && msg.contains(shown) && msg.contains("accepted: "),
        "{func}, {shown}: {msg}"
    );
}

#[test]
fn an_implausible_first_speed_angle_or_pose_is_a_protocol_failure() {
    for (func, _, value, shown) in implausible_values() {
        let (_twin, proxy) = twin_answering(func, 0, value);
        let mut sim = connect(&proxy.endpoint).unwrap();
        let e = sim.initial().unwrap_err();
        assert_implausible(&e, func, shown);
    }
}

#[test]
fn an_implausible_later_speed_angle_or_pose_is_a_protocol_failure_at_its_step() {
    for (func, per_sample, value, shown) in implausible_values() {
        // The initial sample and three steps are read as sent; the fourth step brings it.
        let (_twin, proxy) = twin_answering(func, 4 * per_sample, value);
        let mut sim = connect(&proxy.endpoint).unwrap();
        sim.initial().unwrap();
        for _ in 0..3 {
            assert!(matches!(sim.step().unwrap(), SimEvent::Sample(_)), "{func}");
        }
        let e = sim.step().unwrap_err();
        assert_implausible(&e, func, shown);
    }
}

#[test]
fn nan_wheel_speeds_from_2_s_on_end_odolab_run_with_exit_3_keeping_every_step_before() {
    // As reported: a run of 10 s whose wheel speeds turn NaN at 2 s spun at 100 % CPU for
    // ever in the sink's finish (a NaN extent), deaf to Ctrl-C. Each sample asks for both
    // wheels: from the 41st sample on (t = 2 s, 0.05 s steps) they are NaN.
    let (_twin, proxy) = twin_answering("sim.getJointVelocity", 2 * 40, Value::Float(f64::NAN));
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("nan.rrd");
    let json = dir.path().join("nan.json");
    let mut child = Command::new(env!("CARGO_BIN_EXE_odolab"))
        .args(["run", "--sim", "coppelia", "--sim-url", &proxy.endpoint])
        .args(["--duration", "10", "--save", rrd.to_str().unwrap()])
        .args(["--summary", json.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + common::PATIENCE;
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("odolab run did not end within {:?}", common::PATIENCE);
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let o = child.wait_with_output().unwrap();
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{err}");
    let last = err.trim_end().lines().last().unwrap();
    assert!(
        last.starts_with("odolab: error: ")
            && last.contains("`sim.getJointVelocity`")
            && last.contains("/leftMotor`: NaN rad/s is not a wheel speed"),
        "{err}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(summary["steps"], 39, "{summary}");
    common::rrd::assert_every_step_kept(&rrd, 39);
}
