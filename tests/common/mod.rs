//! Helpers shared by the integration tests: `odolab` as a child process, twins on free loopback
//! ports (tests run in parallel), clients, raw sockets, and reading recordings back (`rrd`).
#![allow(dead_code)]

pub mod rrd;

use odolab::coppelia::client::{Client, ClientOptions};
use odolab::coppelia::codec::{self, Value};
use odolab::coppelia::server::{self, TwinHandle, TwinOptions};
use odolab::sim::builtin::scene::Scene;
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Output, Stdio};
use std::time::Duration;

/// A twin serving a built-in scene on a free port, on its own thread.
pub fn twin(scene: &str) -> TwinHandle {
    twin_with(scene, |_| {})
}

pub fn twin_with(scene: &str, adjust: impl FnOnce(&mut TwinOptions)) -> TwinHandle {
    let mut options = TwinOptions::local(Scene::load(scene).expect("scene"));
    adjust(&mut options);
    server::spawn(options).expect("bind a twin on a free port")
}

/// Our client, with a short timeout so a broken test fails fast.
pub fn client(endpoint: &str) -> Client {
    client_with(endpoint, |_| {})
}

pub fn client_with(endpoint: &str, adjust: impl FnOnce(&mut ClientOptions)) -> Client {
    let mut options = ClientOptions {
        timeout: Duration::from_secs(3),
        ..ClientOptions::default()
    };
    adjust(&mut options);
    Client::connect(endpoint, options).expect("client")
}

/// A bare REQ socket, for looking at the bytes themselves.
pub struct RawReq {
    _context: zmq::Context,
    pub socket: zmq::Socket,
}

impl RawReq {
    pub fn connect(endpoint: &str) -> RawReq {
        let context = zmq::Context::new();
        let socket = context.socket(zmq::REQ).unwrap();
        socket.set_linger(0).unwrap();
        socket.connect(endpoint).unwrap();
        RawReq {
            _context: context,
            socket,
        }
    }

    /// Sends bytes and returns the reply bytes (panics after 3 s without one).
    pub fn roundtrip(&self, request: &[u8]) -> Vec<u8> {
        self.socket.send(request, 0).unwrap();
        assert!(
            self.socket.poll(zmq::POLLIN, 3000).unwrap() > 0,
            "no reply to {request:02x?}"
        );
        self.socket.recv_bytes(0).unwrap()
    }

    /// A request as the official client encodes it, for client `uuid`.
    pub fn call(&self, uuid: &str, func: &str, args: &[Value]) -> Vec<u8> {
        self.roundtrip(&codec::encode_request(func, args, uuid, None))
    }
}

pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

pub fn unhex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).expect("hex"))
        .collect()
}

/// A loopback port nobody listens on (one the OS just handed out and took back).
pub fn free_port() -> u16 {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    listener.local_addr().unwrap().port()
}

/// An endpoint nobody listens on.
pub fn dead_endpoint() -> String {
    format!("tcp://127.0.0.1:{}", free_port())
}

pub fn odolab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_odolab"))
        .args(args)
        .output()
        .expect("run odolab")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Each of these command lines is bad input: exit 2, one line starting `odolab: error: `, no
/// panic.
pub fn assert_bad_input(cases: &[&[&str]]) {
    for args in cases {
        let o = odolab(args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("odolab: error: "), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

/// `odolab serve-sim` as a child process on a free port; killed when dropped.
pub struct ServeSim {
    pub child: Child,
    pub endpoint: String,
}

impl ServeSim {
    pub fn start(args: &[&str]) -> ServeSim {
        let mut child = Command::new(env!("CARGO_BIN_EXE_odolab"))
            .arg("serve-sim")
            .args(["--bind", "tcp://127.0.0.1:*", "--quiet"])
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("spawn odolab serve-sim");
        let mut first = String::new();
        let mut out = BufReader::new(child.stdout.take().unwrap());
        out.read_line(&mut first).unwrap();
        // Keep reading whatever else it prints, so it never writes into a closed pipe.
        std::thread::spawn(move || std::io::copy(&mut out, &mut std::io::sink()));
        let endpoint = first
            .trim()
            .strip_prefix("odolab serve-sim: serving on ")
            .unwrap_or_else(|| panic!("unexpected first line: {first:?}"))
            .to_owned();
        ServeSim { child, endpoint }
    }

    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for ServeSim {
    fn drop(&mut self) {
        self.kill();
    }
}

/// The step count in a printed run summary ("steps (after the initial state)  N").
pub fn summary_steps(stdout: &str) -> Option<u64> {
    stdout.lines().find_map(|l| {
        l.trim()
            .strip_prefix("steps (after the initial state)")
            .map(|v| v.trim().parse().expect("a step count"))
    })
}
