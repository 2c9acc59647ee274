//! Fuzzing both sides of the ZMQ Remote API: generated and mutated requests through the twin's
//! request handling ([`TwinState::handle`], the very function `serve-sim` runs on each message)
//! and generated and mutated replies through the client's reply handling
//! ([`codec::decode_reply`], the typed result readers and the error messages the user sees).
//!
//! The messages are mostly well-formed CBOR of the right outline with wrong shapes and values
//! (a `func` that is a map, `args` of 70 items, a handle of 2^64 − 1, a NaN time, `ret` as a map
//! with holes, escape sequences in an `err`), then such messages with bytes flipped, inserted,
//! cut or repeated, and some random bytes. Every case must be answered without a panic, with a
//! well-formed reply (twin) or a one-line message of bounded length (client); the process's
//! peak memory stays bounded.
//!
//! `cargo test` runs 20 000 cases of each; the full run (README, "Fuzzing"):
//! `ODOLAB_FUZZ_CASES=1000000 cargo test --test fuzz -- --nocapture`.

use odolab::coppelia::api;
use odolab::coppelia::client::CallError;
use odolab::coppelia::codec::{self, Floats, Reply, Value, int, text};
use odolab::coppelia::server::TwinOptions;
use odolab::coppelia::server::functions::served;
use odolab::coppelia::server::state::TwinState;
use odolab::sim::builtin::scene::Scene;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::{Duration, Instant};

/// Cases per side: `ODOLAB_FUZZ_CASES`, or 20 000 (the CI run).
fn cases() -> u64 {
    std::env::var("ODOLAB_FUZZ_CASES")
        .ok()
        .map(|s| s.parse().expect("ODOLAB_FUZZ_CASES: a number of cases"))
        .unwrap_or(20_000)
}

/// The seed: `ODOLAB_FUZZ_SEED`, or a fixed one (a failure in CI is then reproducible).
fn seed() -> u64 {
    std::env::var("ODOLAB_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x0d01ab)
}

/// This process's peak resident memory so far, in MiB (Linux: VmHWM).
fn peak_rss_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmHWM:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        })
        .map_or(0.0, |kb| kb / 1024.0)
}

// ---------------------------------------------------------------------------------------------
// Values.

const NASTY_TEXT: &[&str] = &[
    "",
    "_*NIL*_",
    "_*wait*_",
    "_*executed*_",
    "_*end*_",
    "_*repeat*_",
    "/PioneerP3DX",
    "/PioneerP3DX/leftMotor",
    "/PioneerP3DX/rightMotor/rightWheel",
    "Pioneer_p3dx",
    "/nothing/here",
    "a_=NL=_b_=TB=_c",
    "\x1b[2J\x1b[31mred\r\nodolab: saved",
    "\u{202e}reversed\u{200b}",
    "é°✓",
    "sim",
    "python",
];

fn any_text(rng: &mut ChaCha8Rng) -> String {
    match rng.random_range(0..4) {
        0 | 1 => NASTY_TEXT[rng.random_range(0..NASTY_TEXT.len())].to_owned(),
        2 => (0..rng.random_range(0..40))
            .map(|_| char::from_u32(rng.random_range(0..0x3000)).unwrap_or('?'))
            .collect(),
        _ => "x".repeat(rng.random_range(100..5000)),
    }
}

fn any_float(rng: &mut ChaCha8Rng) -> f64 {
    const SPECIAL: &[f64] = &[
        0.0,
        -0.0,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        1e308,
        -1e308,
        5e-324,
        1e-300,
        -1e9,
        18446744073709551616.0,
        0.05,
        1.0,
        0.5,
    ];
    if rng.random_bool(0.5) {
        SPECIAL[rng.random_range(0..SPECIAL.len())]
    } else {
        rng.random_range(-1e3..1e3)
    }
}

fn any_integer(rng: &mut ChaCha8Rng) -> Value {
    const SPECIAL: &[i128] = &[
        0,
        1,
        -1,
        -2,
        -4,
        -11,
        2012,
        i64::MAX as i128,
        i64::MIN as i128,
        u64::MAX as i128,
        -(u64::MAX as i128) - 1,
        65,
        255,
        256,
        257,
    ];
    let n = if rng.random_bool(0.6) {
        SPECIAL[rng.random_range(0..SPECIAL.len())]
    } else {
        // Handles of the twin's model are small integers.
        rng.random_range(-20..200)
    };
    Value::Integer(n.try_into().expect("within CBOR's range"))
}

/// Any value, nested up to `depth` containers.
fn any_value(rng: &mut ChaCha8Rng, depth: u32) -> Value {
    let leaf = depth == 0 || rng.random_bool(0.6);
    if leaf {
        return match rng.random_range(0..8) {
            0 | 1 => any_integer(rng),
            2 | 3 => Value::Float(any_float(rng)),
            4 => text(&any_text(rng)),
            5 => Value::Bytes((0..rng.random_range(0..20)).map(|_| rng.random()).collect()),
            6 => Value::Bool(rng.random()),
            _ => Value::Null,
        };
    }
    match rng.random_range(0..4) {
        0 | 1 => {
            let n = if rng.random_bool(0.1) {
                rng.random_range(60..80)
            } else {
                rng.random_range(0..8)
            };
            Value::Array((0..n).map(|_| any_value(rng, depth - 1)).collect())
        }
        2 => Value::Map(
            (0..rng.random_range(0..6))
                .map(|_| (any_value(rng, depth - 1), any_value(rng, depth - 1)))
                .collect(),
        ),
        _ => Value::Tag(
            rng.random_range(0..300),
            Box::new(any_value(rng, depth - 1)),
        ),
    }
}

/// Arguments a real call might carry, or not.
fn plausible_args(rng: &mut ChaCha8Rng) -> Vec<Value> {
    let n = if rng.random_bool(0.05) {
        rng.random_range(60..70)
    } else {
        rng.random_range(0..4)
    };
    (0..n)
        .map(|_| match rng.random_range(0..5) {
            0 => any_integer(rng),
            1 => Value::Float(any_float(rng)),
            2 => text(&any_text(rng)),
            3 => Value::Bool(rng.random()),
            _ => any_value(rng, 2),
        })
        .collect()
}

// ---------------------------------------------------------------------------------------------
// Mutations of well-formed messages.

fn mutate(rng: &mut ChaCha8Rng, mut bytes: Vec<u8>) -> Vec<u8> {
    for _ in 0..rng.random_range(1..4) {
        if bytes.is_empty() {
            bytes.push(rng.random());
            continue;
        }
        let at = rng.random_range(0..bytes.len());
        match rng.random_range(0..8) {
            0 => bytes[at] ^= 1 << rng.random_range(0..8),
            1 => bytes[at] = rng.random(),
            2 => bytes.insert(at, rng.random()),
            3 => {
                bytes.remove(at);
            }
            4 => bytes.truncate(at),
            5 => {
                // Repeat a slice (lengths no longer match what follows).
                let end = (at + rng.random_range(1..16)).min(bytes.len());
                let slice = bytes[at..end].to_vec();
                bytes.splice(at..at, slice);
            }
            6 => {
                // A head claiming a huge array, map or string.
                let head = [0x9a, 0xba, 0x5a, 0x7a, 0x9b, 0xbb][rng.random_range(0..6)];
                bytes[at] = head;
            }
            _ => bytes.extend((0..rng.random_range(1..8)).map(|_| rng.random::<u8>())),
        }
    }
    bytes
}

fn random_bytes(rng: &mut ChaCha8Rng) -> Vec<u8> {
    (0..rng.random_range(0..64)).map(|_| rng.random()).collect()
}

// ---------------------------------------------------------------------------------------------
// The twin.

const UUIDS: &[&str] = &["a", "b", "c"];

/// Every function the twin serves, plus some it lists but does not simulate.
fn functions() -> &'static [&'static str] {
    static ALL: std::sync::OnceLock<Vec<&'static str>> = std::sync::OnceLock::new();
    ALL.get_or_init(|| {
        served()
            .chain(["getVisionSensorImg", "addDrawingObject", "getJointForce"])
            .collect()
    })
}

fn any_func(rng: &mut ChaCha8Rng) -> Value {
    let functions = functions();
    match rng.random_range(0..10) {
        0..=5 => text(&format!(
            "sim.{}",
            functions[rng.random_range(0..functions.len())]
        )),
        6 => text(
            [
                "_*executed*_",
                "_*end*_",
                "zmqRemoteApi.require",
                "zmqRemoteApi.info",
            ][rng.random_range(0..4)],
        ),
        7 => text(&any_text(rng)),
        _ => any_value(rng, 2),
    }
}

/// A call the twin serves, with arguments of the right types (values still anything), or of
/// the wrong types one time in five.
fn well_typed_call(rng: &mut ChaCha8Rng) -> (String, Vec<Value>) {
    let functions = functions();
    let name = functions[rng.random_range(0..functions.len())];
    // The twin's objects: 10 (floor), 15 (base), 50–53 (motors, wheels), 54–57 (the caster's
    // joints and shapes), 60–75 (sonars), 100–107 (walls, obstacles); some misses too, and
    // handles with flags.
    let handle = |rng: &mut ChaCha8Rng| {
        let h = [
            15, 50, 51, 52, 53, 60, 63, 75, 10, 100, 104, 107, -1, -2, -11, -12, -13, -14, 16,
            9999, 54, 55, 56, 57, -3,
        ][rng.random_range(0..25)];
        let flag = [0, 0, 0, 0x0100_0000, 0x0040_0000, 0x0fc0_0000][rng.random_range(0..6)];
        int(if h >= 0 { h | flag } else { h })
    };
    let floats = |rng: &mut ChaCha8Rng, n: usize| {
        Value::Array((0..n).map(|_| Value::Float(any_float(rng))).collect())
    };
    let signal = |rng: &mut ChaCha8Rng| {
        text(
            [
                "signal.odolab.pose",
                "signal.x",
                "signal.",
                "customData.k",
                "simulationTime",
                "signal.FLEGACY.x",
            ][rng.random_range(0..6)],
        )
    };
    let options = |rng: &mut ChaCha8Rng| match rng.random_range(0..6) {
        0 => Value::Map(vec![(text("noError"), Value::Bool(true))]),
        1 => Value::Map(vec![(text("index"), any_integer(rng))]),
        2 => any_value(rng, 1),
        3 => Value::Map(vec![(
            text("proxy"),
            int([15, 50, 57, -1, 9999][rng.random_range(0..5)]),
        )]),
        4 => Value::Map(vec![
            (text("index"), int(rng.random_range(-2..20))),
            (text("noError"), Value::Bool(rng.random())),
        ]),
        _ => Value::Null,
    };
    let param = |rng: &mut ChaCha8Rng| {
        int([
            1, 3, 5, 7, 11, 14, 15, 18, 20, 21, 26, 2000, 2012, 2039, 25, 34, 36, 39, -5,
        ][rng.random_range(0..19)])
    };
    let mut args = match name {
        "getObject" | "getObjectHandle" => {
            let path = match rng.random_range(0..20) {
                // Many wildcards: resolved in bounded time.
                0 => format!("/{}", "*?".repeat(rng.random_range(1..600))),
                1 => "/a/".repeat(rng.random_range(1..400)),
                _ => [
                    "/PioneerP3DX",
                    "/PioneerP3DX/ultrasonicSensor[3]",
                    "/ultrasonicSensor{15}",
                    "/PioneerP3DX/ultrasonicSensor[99]",
                    "/wall[2]",
                    "/Cylinder",
                    "/x[",
                    "/a{b}",
                    "./leftMotor",
                    ":/caster_wheel",
                    "../..",
                    "::/x",
                    ".",
                    "/PioneerP3DX/*",
                    "/Pioneer*{2}/ultra*[1]",
                    "{}{{}}[[]]",
                    "PioneerP3DX_caster_link",
                    "/PioneerP3DX/caster_freeJoint1/caster_link/caster_freeJoint2/caster_wheel",
                ][rng.random_range(0..18)]
                .to_owned(),
            };
            vec![text(&path), options(rng)]
        }
        "waitForSignal" => match rng.random_range(0..3) {
            0 => vec![text(["x", "odolab.x", ""][rng.random_range(0..3)])],
            1 => vec![
                handle(rng),
                text(["x", "odolab.pose"][rng.random_range(0..2)]),
            ],
            _ => vec![any_value(rng, 1), any_value(rng, 1)],
        },
        "setJointPosition" | "setJointTargetPosition" => {
            vec![handle(rng), Value::Float(any_float(rng))]
        }
        "getObjectPosition"
        | "getObjectOrientation"
        | "getObjectQuaternion"
        | "getObjectPose"
        | "getObjectMatrix" => vec![handle(rng), handle(rng)],
        "setObjectPosition" | "setObjectOrientation" => {
            vec![handle(rng), floats(rng, 3), handle(rng)]
        }
        "setObjectQuaternion" => vec![handle(rng), floats(rng, 4), handle(rng)],
        "setObjectPose" => vec![handle(rng), floats(rng, 7), handle(rng)],
        "setObjectMatrix" => vec![handle(rng), floats(rng, 12), handle(rng)],
        "getObjectFloatParam" | "getObjectInt32Param" => vec![handle(rng), param(rng)],
        "getInt32Param" | "getBoolParam" | "getFloatParam" => vec![param(rng)],
        "checkProximitySensor" => {
            let mut a = vec![handle(rng), handle(rng)];
            if rng.random_bool(0.3) {
                a.extend([
                    any_integer(rng),
                    Value::Float(any_float(rng)),
                    Value::Float(any_float(rng)),
                ]);
            }
            a
        }
        n if n.starts_with("set") && n.ends_with("Property") => {
            let value = match n {
                "setFloatArrayProperty" => {
                    let n = rng.random_range(0..6);
                    floats(rng, n)
                }
                "setIntArrayProperty" => Value::Array(vec![any_integer(rng), int(3)]),
                "setFloatProperty" => Value::Float(any_float(rng)),
                "setIntProperty" | "setLongProperty" => any_integer(rng),
                "setBoolProperty" => Value::Bool(rng.random()),
                _ => text(&any_text(rng)),
            };
            vec![handle(rng), signal(rng), value, options(rng)]
        }
        n if n.ends_with("Property") => vec![handle(rng), signal(rng), options(rng)],
        n if n.ends_with("Signal") => {
            vec![text(&any_text(rng)), Value::Float(any_float(rng))]
        }
        "wait" => vec![
            Value::Float(rng.random_range(-0.1..0.3)),
            Value::Bool(rng.random()),
        ],
        "getObjectAlias"
        | "getObjectParent"
        | "getJointPosition"
        | "getJointVelocity"
        | "getShapeGeomInfo"
        | "getObjectVelocity"
        | "readProximitySensor"
        | "handleProximitySensor"
        | "getObjectType"
        | "getJointTargetVelocity"
        | "getJointTargetPosition"
        | "resetProximitySensor"
        | "getJointType" => {
            vec![handle(rng)]
        }
        "setJointTargetVelocity" => vec![handle(rng), Value::Float(any_float(rng))],
        "setStepping" => vec![Value::Bool(rng.random())],
        "setThreadSwitchTiming" => vec![Value::Float(any_float(rng))],
        // Older clients send `step(wait)`.
        "step" if rng.random_bool(0.3) => vec![Value::Bool(rng.random())],
        "getObjectChild" => vec![handle(rng), int(rng.random_range(-1..25))],
        "addLog" => vec![
            int([450, 200, 300, 0xf000 | 300, 12345][rng.random_range(0..5)]),
            text(&any_text(rng)),
        ],
        _ => vec![],
    };
    // Ill-typed: one argument swapped for anything, or one dropped or added.
    if rng.random_bool(0.2) {
        match rng.random_range(0..3) {
            0 if !args.is_empty() => {
                let at = rng.random_range(0..args.len());
                args[at] = any_value(rng, 2);
            }
            1 => {
                args.pop();
            }
            _ => args.push(any_value(rng, 1)),
        }
    }
    (format!("sim.{name}"), args)
}

fn generated_request(rng: &mut ChaCha8Rng) -> Vec<u8> {
    if rng.random_bool(0.5) {
        // As the official client sends it: right keys, right types.
        let (func, args) = if rng.random_bool(0.1) {
            ("_*executed*_".to_owned(), vec![])
        } else {
            well_typed_call(rng)
        };
        let uuid = UUIDS[rng.random_range(0..UUIDS.len())];
        return codec::encode_request(&func, &args, uuid, None);
    }
    let mut map = Vec::new();
    if rng.random_bool(0.95) {
        map.push((text("func"), any_func(rng)));
    }
    if rng.random_bool(0.9) {
        let args = if rng.random_bool(0.85) {
            Value::Array(plausible_args(rng))
        } else {
            any_value(rng, 3)
        };
        map.push((text("args"), args));
    }
    if rng.random_bool(0.7) {
        let n = if rng.random_bool(0.8) {
            match &map.last() {
                Some((_, Value::Array(a))) => int(a.len() as i64),
                _ => int(0),
            }
        } else {
            any_integer(rng)
        };
        map.push((text("argsL"), n));
    }
    if rng.random_bool(0.97) {
        let uuid = match rng.random_range(0..10) {
            0..=7 => text(UUIDS[rng.random_range(0..UUIDS.len())]),
            8 => text(&any_text(rng)),
            _ => any_value(rng, 1),
        };
        map.push((text("uuid"), uuid));
    }
    if rng.random_bool(0.1) {
        map.push((text("ver"), any_integer(rng)));
        map.push((text("lang"), text(&any_text(rng))));
        let timeout = if rng.random_bool(0.5) {
            int(rng.random_range(1..1000))
        } else {
            Value::Float(any_float(rng))
        };
        map.push((text("timeout"), timeout));
    }
    if rng.random_bool(0.05) {
        map.push((any_value(rng, 1), any_value(rng, 2)));
    }
    // Key order does not matter to the server.
    if rng.random_bool(0.2) {
        map.reverse();
    }
    let floats = if rng.random() {
        Floats::Double
    } else {
        Floats::SmallestLossless
    };
    codec::encode(&Value::Map(map), floats)
}

fn any_request(rng: &mut ChaCha8Rng) -> Vec<u8> {
    match rng.random_range(0..10) {
        0..=5 => generated_request(rng),
        6..=8 => {
            let valid = generated_request(rng);
            mutate(rng, valid)
        }
        _ => random_bytes(rng),
    }
}

#[test]
fn the_twin_answers_every_generated_or_mutated_request_with_a_well_formed_reply() {
    let n = cases();
    let mut rng = ChaCha8Rng::seed_from_u64(seed());
    let mut state = TwinState::new(&TwinOptions::local(Scene::load("arena").unwrap()));
    let started = Instant::now();
    let mut now = Instant::now();
    let (mut panics, mut errors, mut rets, mut largest_reply) = (0u64, 0u64, 0u64, 0usize);
    for case in 0..n {
        let request = any_request(&mut rng);
        now += Duration::from_micros(rng.random_range(0..100_000));
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            state.tick(now);
            state.handle(&request, now)
        }));
        let Ok(response) = outcome else {
            panics += 1;
            eprintln!("case {case} panicked on request {}", hex(&request));
            continue;
        };
        largest_reply = largest_reply.max(response.bytes.len());
        assert!(
            response.hold.unwrap_or_default() <= Duration::from_millis(5),
            "case {case}: held {:?}",
            response.hold
        );
        // Every reply is one well-formed map: ret, err, a wait, {} for `_*end*_`, or the
        // protocol-v1 answer to a request without a uuid.
        match codec::decode(&response.bytes) {
            Ok(Value::Map(m)) => {
                if codec::get(&m, "ret").is_some() {
                    rets += 1;
                }
                if let Some(e) = codec::get(&m, "err") {
                    errors += 1;
                    if std::env::var("ODOLAB_FUZZ_DEBUG").is_ok() {
                        let e = codec::as_text(e).unwrap_or_default();
                        eprintln!("ERR {}", e.chars().take(50).collect::<String>());
                    }
                }
            }
            other => panic!(
                "case {case}: request {} got a reply that is not a map: {other:?}",
                hex(&request)
            ),
        }
    }
    let took = started.elapsed();
    let peak = peak_rss_mib();
    println!(
        "twin: {n} requests in {:.1} s ({:.0}/s), {panics} panics; {rets} ret, {errors} err \
         replies; largest reply {largest_reply} bytes, peak RSS {peak:.0} MiB",
        took.as_secs_f64(),
        n as f64 / took.as_secs_f64()
    );
    assert_eq!(panics, 0);
    assert!(largest_reply < 64 << 10, "{largest_reply} bytes");
    assert!(peak < 512.0, "peak RSS {peak} MiB");
}

// ---------------------------------------------------------------------------------------------
// The client.

fn generated_reply(rng: &mut ChaCha8Rng) -> Vec<u8> {
    let floats = if rng.random() {
        Floats::Double
    } else {
        Floats::SmallestLossless
    };
    let map = match rng.random_range(0..10) {
        // Plausible return values: numbers, a pose, geometry info, a handle.
        0..=3 => {
            let values: Vec<Value> = match rng.random_range(0..4) {
                0 => vec![Value::Float(any_float(rng))],
                1 => vec![any_integer(rng)],
                2 => vec![Value::Array(
                    (0..rng.random_range(0..9))
                        .map(|_| Value::Float(any_float(rng)))
                        .collect(),
                )],
                _ => plausible_args(rng),
            };
            let ret = if rng.random_bool(0.15) {
                // Lua's table with holes: positions as keys.
                Value::Map(
                    values
                        .into_iter()
                        .map(|v| {
                            let k = if rng.random_bool(0.9) {
                                int(rng.random_range(1..6))
                            } else {
                                any_integer(rng)
                            };
                            (k, v)
                        })
                        .collect(),
                )
            } else {
                Value::Array(values)
            };
            vec![(text("ret"), ret)]
        }
        4 => vec![(text("ret"), any_value(rng, 3))],
        5 => vec![(
            text("err"),
            if rng.random_bool(0.7) {
                text(&any_text(rng))
            } else {
                any_value(rng, 2)
            },
        )],
        6 => vec![
            (text("func"), any_func(rng)),
            (text("args"), any_value(rng, 2)),
        ],
        7 => vec![
            (text("success"), Value::Bool(false)),
            (text("error"), any_value(rng, 1)),
        ],
        _ => (0..rng.random_range(0..4))
            .map(|_| (any_value(rng, 1), any_value(rng, 2)))
            .collect(),
    };
    codec::encode(&Value::Map(map), floats)
}

fn any_reply(rng: &mut ChaCha8Rng) -> Vec<u8> {
    match rng.random_range(0..10) {
        0..=5 => generated_reply(rng),
        6..=8 => {
            let valid = generated_reply(rng);
            mutate(rng, valid)
        }
        _ => random_bytes(rng),
    }
}

/// What the user would read: one line, no control characters, bounded.
fn assert_printable(case: u64, reply: &[u8], e: &CallError) {
    let shown = e.to_string();
    assert!(
        shown.len() < 2000 && !shown.chars().any(char::is_control),
        "case {case}: reply {} shown as {shown:?}",
        hex(reply)
    );
}

#[test]
fn the_client_reads_every_generated_or_mutated_reply_without_panicking() {
    let n = cases();
    let mut rng = ChaCha8Rng::seed_from_u64(seed() ^ 0xc11e47);
    let started = Instant::now();
    let endpoint = "tcp://127.0.0.1:23000";
    let (mut panics, mut rets, mut errs, mut refused) = (0u64, 0u64, 0u64, 0u64);
    for case in 0..n {
        let reply = any_reply(&mut rng);
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            match codec::decode_reply(&reply) {
                Ok(Reply::Ret(values)) => {
                    // Every typed reader the experiment uses, on whatever came back.
                    let results = [
                        api::number("sim.getSimulationTime", &values, endpoint).map(drop),
                        api::integer("sim.getObject", &values, endpoint).map(drop),
                        api::floats::<3>("sim.getObjectPosition", &values, endpoint).map(drop),
                        api::pose(&values, endpoint).map(drop),
                    ];
                    for r in results {
                        if let Err(e) = r {
                            assert_printable(case, &reply, &e);
                        }
                    }
                    (1, 0, 0)
                }
                Ok(Reply::Err(message)) => {
                    let e = CallError::Remote {
                        func: "sim.getObject".into(),
                        message,
                    };
                    assert_printable(case, &reply, &e);
                    (0, 1, 0)
                }
                Ok(Reply::Wait | Reply::Repeat | Reply::Callback { .. }) => (0, 0, 0),
                Err(e) => {
                    let e = CallError::Protocol {
                        func: "sim.getObject".into(),
                        endpoint: endpoint.into(),
                        detail: e.0,
                    };
                    assert_printable(case, &reply, &e);
                    (0, 0, 1)
                }
            }
        }));
        match outcome {
            Ok((r, e, p)) => {
                rets += r;
                errs += e;
                refused += p;
            }
            Err(_) => {
                panics += 1;
                eprintln!("case {case} panicked on reply {}", hex(&reply));
            }
        }
    }
    let took = started.elapsed();
    let peak = peak_rss_mib();
    println!(
        "client: {n} replies in {:.1} s ({:.0}/s), {panics} panics; {rets} ret, {errs} err, \
         {refused} refused as protocol errors; peak RSS {peak:.0} MiB",
        took.as_secs_f64(),
        n as f64 / took.as_secs_f64()
    );
    assert_eq!(panics, 0);
    assert!(peak < 512.0, "peak RSS {peak} MiB");
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}
