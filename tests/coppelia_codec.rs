//! The wire format: odolab's client sends the official Python client's exact bytes (compared
//! with requests recorded from coppeliasim-zmqremoteapi-client 2.0.4), and the reply decoder
//! survives anything (property tests on arbitrary bytes, arbitrary CBOR and mutated replies).

mod common;

use common::{hex, unhex};
use odolab::coppelia::api::SimApi;
use odolab::coppelia::client::{CallError, Client, ClientOptions};
use odolab::coppelia::codec::{self, Floats, Reply, Value, int, text};
use proptest::prelude::*;
use std::sync::mpsc;
use std::time::Duration;

const FIXTURE_UUID: &str = "aafef914-4f96-4e06-856b-d84cdcdd9c93";

fn fixture(name: &str) -> Vec<Vec<u8>> {
    let path = format!("{}/tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{path}: {e}"))
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| unhex(l.split('\t').next().unwrap()))
        .collect()
}

/// A REP socket that answers up to `n` requests with `answer(request)`; returns what it received.
fn fake_server(
    n: usize,
    mut answer: impl FnMut(&[u8]) -> Vec<u8> + Send + 'static,
) -> (String, mpsc::Receiver<Vec<Vec<u8>>>) {
    let context = zmq::Context::new();
    let rep = context.socket(zmq::REP).unwrap();
    rep.bind("tcp://127.0.0.1:*").unwrap();
    let endpoint = rep.get_last_endpoint().unwrap().unwrap();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _context = context;
        let mut seen = Vec::new();
        for _ in 0..n {
            if rep.poll(zmq::POLLIN, 10_000).unwrap() == 0 {
                break;
            }
            let req = rep.recv_bytes(0).unwrap();
            rep.send(answer(&req), 0).unwrap();
            seen.push(req);
        }
        let _ = tx.send(seen);
    });
    (endpoint, rx)
}

/// Records `n` requests; `sim.step` gets a `_*wait*_` (so the client's acknowledgement is
/// recorded too), everything else `{ret: {}}`.
fn recorder(n: usize) -> (String, mpsc::Receiver<Vec<Vec<u8>>>) {
    fake_server(n, |req| {
        let is_step = matches!(codec::decode(req), Ok(Value::Map(m))
            if codec::get(&m, "func").and_then(codec::as_text).as_deref() == Some("sim.step"));
        if is_step {
            codec::encode_wait()
        } else {
            codec::encode_ret(&[])
        }
    })
}

fn official_like_client(endpoint: &str) -> SimApi {
    SimApi::new(
        Client::connect(
            endpoint,
            ClientOptions {
                timeout: Duration::from_secs(5),
                lang: "python".into(),
                idle_timeout_s: 600,
                uuid: Some(FIXTURE_UUID.into()),
            },
        )
        .unwrap(),
    )
}

fn assert_same_bytes(ours: &[Vec<u8>], theirs: &[Vec<u8>]) {
    assert_eq!(ours.len(), theirs.len(), "number of requests");
    for (i, (a, b)) in ours.iter().zip(theirs).enumerate() {
        assert_eq!(
            hex(a),
            hex(b),
            "request {i}: ours {:?} vs official {:?}",
            codec::decode(a),
            codec::decode(b)
        );
    }
}

#[test]
fn the_reference_calls_are_byte_identical_to_the_official_client() {
    let official = fixture("official-client-requests.tsv");
    let (endpoint, recorded) = recorder(official.len());
    let mut sim = official_like_client(&endpoint);
    // The reference program's calls, through odolab's typed API (the recorder's empty replies
    // make the typed ones fail to decode: only the bytes sent matter here).
    sim.require("sim").unwrap();
    sim.call("zmqRemoteApi.info", vec![text("sim")]).unwrap();
    let _ = sim.set_stepping(true);
    sim.start_simulation().unwrap();
    let _ = sim.get_object("/PioneerP3DX");
    let _ = sim.get_simulation_time_step();
    let _ = sim.get_object_position(50, 15);
    let _ = sim.get_shape_geom_info(53);
    let _ = sim.get_object_orientation(15, -1);
    sim.step().unwrap(); // wait → _*executed*_ → ret
    drop(sim);
    assert_same_bytes(&recorded.recv().unwrap(), &official);
}

#[test]
fn float_int_text_and_map_arguments_are_byte_identical_to_the_official_client() {
    let official = fixture("official-client-requests-args.tsv");
    let (endpoint, recorded) = recorder(official.len());
    let mut sim = official_like_client(&endpoint);
    sim.require("sim").unwrap();
    sim.set_joint_target_velocity(50, 1.5).unwrap();
    sim.set_joint_target_velocity(51, -0.25).unwrap();
    sim.set_joint_target_velocity(51, 0.0).unwrap();
    sim.set_joint_target_velocity(50, 2.0512820512820515)
        .unwrap();
    sim.add_log(450, "odolab: R = 0.0975 m, L_half = 0.1655 m, dt = 0.05 s")
        .unwrap();
    let _ = sim.set_stepping(false);
    sim.call(
        "sim.getObject",
        vec![
            text("/PioneerP3DX"),
            Value::Map(vec![(text("noError"), Value::Bool(true))]),
        ],
    )
    .unwrap();
    let _ = sim.get_object_pose(15, -1);
    let _ = sim.get_object_position(300, 70000);
    let _ = sim.get_object_position(15, -11);
    sim.stop_simulation().unwrap();
    drop(sim);
    assert_same_bytes(&recorded.recv().unwrap(), &official);
}

#[test]
fn only_the_first_message_says_hello_and_odolab_names_its_language() {
    let (endpoint, recorded) = recorder(3);
    let mut c = Client::connect(&endpoint, ClientOptions::default()).unwrap();
    c.call("sim.getSimulationTime", vec![]).unwrap();
    c.call("sim.getSimulationTime", vec![]).unwrap();
    let uuid = c.uuid().to_owned();
    drop(c); // sends _*end*_
    let seen = recorded.recv().unwrap();
    let maps: Vec<Vec<(Value, Value)>> = seen
        .iter()
        .map(|b| match codec::decode(b).unwrap() {
            Value::Map(m) => m,
            other => panic!("{other:?}"),
        })
        .collect();
    assert_eq!(codec::get(&maps[0], "lang"), Some(&text("rust")));
    assert_eq!(codec::get(&maps[0], "ver"), Some(&int(2)));
    assert_eq!(codec::get(&maps[0], "timeout"), Some(&int(600)));
    assert_eq!(maps[1].len(), 4, "later messages are 4-key maps");
    assert_eq!(codec::get(&maps[2], "func"), Some(&text("_*end*_")));
    // A uuid4, lowercase, the same on every message.
    assert_eq!(uuid.len(), 36);
    assert_eq!(uuid.chars().nth(14), Some('4'));
    assert!(
        maps.iter()
            .all(|m| codec::get(m, "uuid") == Some(&text(&uuid)))
    );
    assert_eq!(uuid, uuid.to_lowercase());
}

// ---------------------------------------------------------------------------------------------
// The reply decoder never panics.

fn cbor_value() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        any::<i64>().prop_map(|n| Value::Integer(n.into())),
        any::<u64>().prop_map(|n| Value::Integer(n.into())),
        any::<f64>().prop_map(Value::Float),
        prop_oneof![
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(-0.0),
            Just(1e300),
            Just(0.05)
        ]
        .prop_map(Value::Float),
        ".{0,12}".prop_map(Value::Text),
        prop::collection::vec(any::<u8>(), 0..12).prop_map(Value::Bytes),
        any::<bool>().prop_map(Value::Bool),
        Just(Value::Null),
        prop_oneof![
            Just("ret"),
            Just("err"),
            Just("func"),
            Just("args"),
            Just("_*wait*_"),
            Just("_*repeat*_"),
            Just("error"),
        ]
        .prop_map(|s| Value::Text(s.into())),
    ];
    leaf.prop_recursive(4, 48, 6, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..6).prop_map(Value::Array),
            prop::collection::vec((inner.clone(), inner.clone()), 0..6).prop_map(Value::Map),
            (any::<u64>(), inner).prop_map(|(t, v)| Value::Tag(t, Box::new(v))),
        ]
    })
}

/// Replies of every kind CoppeliaSim sends.
fn valid_reply() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        prop::collection::vec(cbor_value(), 0..5).prop_map(|v| codec::encode_ret(&v)),
        ".{0,40}".prop_map(|s| codec::encode_err(&s)),
        Just(codec::encode_wait()),
        Just(codec::encode_empty()),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn arbitrary_bytes_never_panic_the_decoder(bytes in prop::collection::vec(any::<u8>(), 0..300)) {
        let _ = codec::decode_reply(&bytes);
    }

    #[test]
    fn arbitrary_cbor_never_panics_the_decoder(v in cbor_value(), double in any::<bool>()) {
        let floats = if double { Floats::Double } else { Floats::SmallestLossless };
        let bytes = codec::encode(&v, floats);
        let decoded = codec::decode_reply(&bytes);
        // Only a map can be a reply.
        if !matches!(v, Value::Map(_)) {
            prop_assert!(decoded.is_err());
        }
        // A map under `ret` wrapped in a map is always a reply or an error, never a panic.
        let wrapped = codec::encode(&Value::Map(vec![(text("ret"), v)]), floats);
        let _ = codec::decode_reply(&wrapped);
    }

    #[test]
    fn mutated_replies_never_panic_the_decoder(
        reply in valid_reply(),
        edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>(), 0u8..3), 1..6),
    ) {
        let mut bytes = reply;
        for (at, byte, op) in edits {
            if bytes.is_empty() { bytes.push(byte); continue; }
            let i = at.index(bytes.len());
            match op {
                0 => bytes[i] = byte,
                1 => bytes.insert(i, byte),
                _ => bytes.truncate(i),
            }
        }
        let _ = codec::decode_reply(&bytes);
    }

    #[test]
    fn return_values_round_trip_exactly_whatever_the_width(xs in prop::collection::vec(any::<f64>(), 1..8)) {
        let values: Vec<Value> = xs.iter().map(|&x| Value::Float(x)).collect();
        let Ok(Reply::Ret(back)) = codec::decode_reply(&codec::encode_ret(&values)) else {
            return Err(TestCaseError::fail("not a ret"));
        };
        for (x, v) in xs.iter().zip(&back) {
            let y = codec::as_f64(v).unwrap();
            prop_assert!(x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()), "{} → {}", x, y);
        }
    }
}

#[test]
fn deep_nesting_and_huge_lengths_are_errors_not_crashes() {
    // 10 000 nested arrays: beyond the decoder's recursion limit.
    let mut deep = vec![0xa1, 0x63, b'r', b'e', b't'];
    deep.extend(std::iter::repeat_n(0x81, 10_000));
    deep.push(0x00);
    assert!(codec::decode_reply(&deep).is_err());
    // A text claiming 2^62 bytes, an array claiming 2^32 items.
    for bytes in [
        vec![
            0xa1, 0x63, b'e', b'r', b'r', 0x7b, 0x40, 0, 0, 0, 0, 0, 0, 0,
        ],
        vec![0xa1, 0x63, b'r', b'e', b't', 0x9a, 0xff, 0xff, 0xff, 0xff],
    ] {
        assert!(codec::decode_reply(&bytes).is_err());
    }
}

/// Answers each request with the next scripted reply; returns what it received.
fn scripted(replies: Vec<Vec<u8>>) -> (String, mpsc::Receiver<Vec<Vec<u8>>>) {
    let n = replies.len();
    let mut replies = replies.into_iter();
    fake_server(n, move |_| replies.next().expect("one reply per request"))
}

fn func_of(request: &[u8]) -> String {
    match codec::decode(request).unwrap() {
        Value::Map(m) => codec::get(&m, "func").and_then(codec::as_text).unwrap(),
        other => panic!("{other:?}"),
    }
}

#[test]
fn waits_repeats_and_callbacks_are_answered_as_the_protocol_says() {
    let callback = codec::encode(
        &Value::Map(vec![
            (text("func"), text("myCallback_7f00")),
            (text("args"), Value::Array(vec![int(1)])),
        ]),
        Floats::SmallestLossless,
    );
    let (endpoint, seen) = scripted(vec![
        codec::encode_wait(),
        codec::encode_wait(),
        codec::encode(
            &Value::Map(vec![
                (text("func"), text("_*repeat*_")),
                (text("args"), Value::Map(vec![])),
            ]),
            Floats::SmallestLossless,
        ),
        callback,
        codec::encode_ret(&[Value::Float(0.5)]),
    ]);
    let mut c = Client::connect(&endpoint, ClientOptions::default()).unwrap();
    assert_eq!(c.call("sim.step", vec![]).unwrap(), vec![Value::Float(0.5)]);
    let seen = seen.recv().unwrap();
    let funcs: Vec<String> = seen.iter().map(|r| func_of(r)).collect();
    // step, ack, ack, the ack resent on _*repeat*_, the (unknown) callback answered with no
    // results.
    assert_eq!(
        funcs,
        [
            "sim.step",
            "_*executed*_",
            "_*executed*_",
            "_*executed*_",
            "_*executed*_"
        ]
    );
    assert_eq!(seen[3], seen[2], "_*repeat*_ resends the very same request");
    let Value::Map(last) = codec::decode(&seen[4]).unwrap() else {
        panic!()
    };
    assert_eq!(codec::get(&last, "args"), Some(&Value::Array(vec![])));
    assert_eq!(c.traffic().exchanges, 5);
}

#[test]
fn a_reply_with_neither_ret_nor_err_is_a_protocol_error_naming_the_call() {
    let (endpoint, _seen) = scripted(vec![codec::encode_empty(), codec::encode_ret(&[int(3)])]);
    let mut c = Client::connect(&endpoint, ClientOptions::default()).unwrap();
    match c.call("sim.getSimulationState", vec![]) {
        Err(e @ CallError::Protocol { .. }) => {
            let msg = e.to_string();
            assert!(
                msg.contains("`sim.getSimulationState`") && msg.contains("neither `ret` nor `err`"),
                "{msg}"
            );
        }
        other => panic!("expected a protocol error, got {other:?}"),
    }
    // The socket stays usable: the reply was read.
    assert_eq!(
        c.call("sim.getSimulationState", vec![]).unwrap(),
        vec![int(3)]
    );
}
