//! Helpers shared by the integration tests: `odolab` as a child process, twins on free loopback
//! ports (tests run in parallel), clients, raw sockets, and reading recordings back (`rrd`).
#![allow(dead_code)]

pub mod rrd;
pub mod terminal;

use odolab::coppelia::client::{Client, ClientOptions};
use odolab::coppelia::codec::{self, Value};
use odolab::coppelia::server::{self, TwinHandle, TwinOptions};
use odolab::sim::Scene;
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Output, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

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

/// Where a started `odolab serve-sim` (stdout piped) serves: its first line says. The rest of its
/// stdout is read on, so it never writes into a closed pipe.
pub fn serving_endpoint(serve_sim: &mut Child) -> String {
    let mut first = String::new();
    let mut out = BufReader::new(serve_sim.stdout.take().expect("serve-sim's stdout piped"));
    out.read_line(&mut first).unwrap();
    std::thread::spawn(move || std::io::copy(&mut out, &mut std::io::sink()));
    first
        .trim()
        .strip_prefix("odolab serve-sim: serving on ")
        .unwrap_or_else(|| panic!("unexpected first line: {first:?}"))
        .to_owned()
}

/// `odolab serve-sim` as a child process on a free port; killed when dropped.
pub struct ServeSim {
    pub child: Child,
    pub endpoint: String,
    /// Its event lines (stderr) so far, when started with [`ServeSim::start_logged`].
    events: Option<std::sync::Arc<std::sync::Mutex<Vec<String>>>>,
}

impl ServeSim {
    /// Quiet (`--quiet`, stderr not read).
    pub fn start(args: &[&str]) -> ServeSim {
        Self::spawn(args, false)
    }

    /// With its event lines (clients, start, stop, addLog: stderr) collected, see
    /// [`ServeSim::events`].
    pub fn start_logged(args: &[&str]) -> ServeSim {
        Self::spawn(args, true)
    }

    fn spawn(args: &[&str], logged: bool) -> ServeSim {
        let mut command = Command::new(env!("CARGO_BIN_EXE_odolab"));
        command
            .arg("serve-sim")
            .args(["--bind", "tcp://127.0.0.1:*"])
            .args(if logged { &[][..] } else { &["--quiet"][..] })
            .args(args)
            .stdout(Stdio::piped())
            .stderr(if logged {
                Stdio::piped()
            } else {
                Stdio::null()
            });
        let mut child = command.spawn().expect("spawn odolab serve-sim");
        let endpoint = serving_endpoint(&mut child);
        let events = child.stderr.take().map(|err| {
            let lines = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
            let sink = lines.clone();
            std::thread::spawn(move || {
                for line in BufReader::new(err).lines().map_while(Result::ok) {
                    sink.lock().unwrap().push(line);
                }
            });
            lines
        });
        ServeSim {
            child,
            endpoint,
            events,
        }
    }

    /// The event lines printed so far (none unless started with [`ServeSim::start_logged`]).
    pub fn events(&self) -> Vec<String> {
        self.events
            .as_ref()
            .map_or_else(Vec::new, |lines| lines.lock().unwrap().clone())
    }

    /// Waits until `serve-sim --delay-held-step-reply` has said its hold of a held step's reply
    /// has begun (the event line it prints first).
    pub fn wait_for_held_back_reply(&self) {
        wait_until("the held step's reply to be held back", || {
            self.events()
                .iter()
                .any(|l| l.contains("holding back the reply to the held sim.step of "))
        });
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

/// How long a test waits for a condition before it gives up: generous, because a busy 2-core
/// machine may be many times slower than a developer's, and a condition that holds returns at
/// once anyway.
pub const PATIENCE: Duration = Duration::from_secs(60);

/// Waits until `cond` holds (checked every 20 ms); panics naming `what` after [`PATIENCE`].
pub fn wait_until(what: &str, mut cond: impl FnMut() -> bool) {
    let deadline = Instant::now() + PATIENCE;
    while !cond() {
        assert!(
            Instant::now() < deadline,
            "gave up after {PATIENCE:?} waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The simulation time of the twin at `endpoint`, as a non-stepping client sees it.
pub fn sim_time_of(endpoint: &str) -> f64 {
    odolab::coppelia::api::SimApi::new(client(endpoint))
        .get_simulation_time()
        .expect("the twin answers")
}

/// Waits until the twin at `endpoint` has simulated at least `t` seconds (a run against it
/// has acquired that much).
pub fn wait_for_sim_time(endpoint: &str, t: f64) {
    let mut api = odolab::coppelia::api::SimApi::new(client(endpoint));
    wait_until(&format!("{t} s of simulation at {endpoint}"), || {
        api.get_simulation_time().expect("the twin answers") >= t
    });
}

/// A child's output pipe read line by line as it comes, so a test can wait for a line.
pub struct Lines {
    rx: mpsc::Receiver<String>,
    seen: Vec<String>,
}

impl Lines {
    pub fn read(pipe: impl std::io::Read + Send + 'static) -> Lines {
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(pipe).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Lines {
            rx,
            seen: Vec::new(),
        }
    }

    /// Waits (up to [`PATIENCE`]) for a line containing `needle` and returns it.
    pub fn wait_for(&mut self, needle: &str) -> String {
        if let Some(l) = self.seen.iter().find(|l| l.contains(needle)) {
            return l.clone();
        }
        let deadline = Instant::now() + PATIENCE;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.rx.recv_timeout(left) {
                Ok(line) => {
                    self.seen.push(line.clone());
                    if line.contains(needle) {
                        return line;
                    }
                }
                Err(_) => panic!(
                    "no line containing {needle:?} within {PATIENCE:?}; got:\n{}",
                    self.seen.join("\n")
                ),
            }
        }
    }

    /// Everything the pipe carried, once it is closed (the child exited).
    pub fn all(mut self) -> String {
        while let Ok(line) = self.rx.recv() {
            self.seen.push(line);
        }
        let mut s = self.seen.join("\n");
        s.push('\n');
        s
    }
}

/// A hostile CoppeliaSim: a REP socket in front of a real twin that passes every request on
/// and lets `rewrite(func, reply)` change the reply (a time of NaN, a garbage `err`, …) — so
/// the rest of the conversation is the real thing. Stops when dropped.
pub struct Proxy {
    pub endpoint: String,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Proxy {
    pub fn start(
        upstream: &str,
        mut rewrite: impl FnMut(&str, Vec<u8>) -> Vec<u8> + Send + 'static,
    ) -> Proxy {
        use std::sync::atomic::{AtomicBool, Ordering};
        let context = zmq::Context::new();
        let front = context.socket(zmq::REP).unwrap();
        front.set_linger(0).unwrap();
        front.bind("tcp://127.0.0.1:*").unwrap();
        let endpoint = front.get_last_endpoint().unwrap().unwrap();
        let back = context.socket(zmq::REQ).unwrap();
        back.set_linger(0).unwrap();
        back.connect(upstream).unwrap();
        let stop = std::sync::Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::spawn(move || {
            let _context = context;
            while !flag.load(Ordering::SeqCst) {
                if front.poll(zmq::POLLIN, 50).unwrap_or(0) == 0 {
                    continue;
                }
                let request = front.recv_bytes(0).unwrap();
                let func = match codec::decode(&request) {
                    Ok(Value::Map(m)) => codec::get(&m, "func")
                        .and_then(codec::as_text)
                        .unwrap_or_default(),
                    _ => String::new(),
                };
                back.send(&request, 0).unwrap();
                while back.poll(zmq::POLLIN, 50).unwrap_or(0) == 0 {
                    if flag.load(Ordering::SeqCst) {
                        return;
                    }
                }
                let reply = back.recv_bytes(0).unwrap();
                let _ = front.send(rewrite(&func, reply), 0);
            }
        });
        Proxy {
            endpoint,
            stop,
            thread: Some(thread),
        }
    }
}

impl Drop for Proxy {
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A twin serving `scene` behind a [`Proxy`] that rewrites the replies to `func`:
/// `answer(n, reply)` is sent instead of the twin's `reply` to its n-th call (0 = the first).
pub fn twin_rewriting(
    scene: &str,
    func: &'static str,
    mut answer: impl FnMut(usize, Vec<u8>) -> Vec<u8> + Send + 'static,
) -> (TwinHandle, Proxy) {
    let twin = twin(scene);
    let mut n = 0;
    let proxy = Proxy::start(twin.endpoint(), move |f, reply| {
        if f != func {
            return reply;
        }
        n += 1;
        answer(n - 1, reply)
    });
    (twin, proxy)
}

/// A scripted CoppeliaSim: `answer(func, request)` gives the reply bytes, or `None` to never
/// answer (the server hangs from then on). Every function name received is sent on the
/// returned channel as it arrives. Stops when dropped.
pub struct Scripted {
    pub endpoint: String,
    pub received: mpsc::Receiver<String>,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Scripted {
    pub fn start(mut answer: impl FnMut(&str, &[u8]) -> Option<Vec<u8>> + Send + 'static) -> Self {
        use std::sync::atomic::{AtomicBool, Ordering};
        let context = zmq::Context::new();
        let rep = context.socket(zmq::REP).unwrap();
        rep.set_linger(0).unwrap();
        rep.bind("tcp://127.0.0.1:*").unwrap();
        let endpoint = rep.get_last_endpoint().unwrap().unwrap();
        let (tx, received) = mpsc::channel();
        let stop = std::sync::Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::spawn(move || {
            let _context = context;
            let mut hung = false;
            while !flag.load(Ordering::SeqCst) {
                if hung || rep.poll(zmq::POLLIN, 50).unwrap_or(0) == 0 {
                    std::thread::sleep(Duration::from_millis(20));
                    continue;
                }
                let request = rep.recv_bytes(0).unwrap();
                let func = match codec::decode(&request) {
                    Ok(Value::Map(m)) => codec::get(&m, "func")
                        .and_then(codec::as_text)
                        .unwrap_or_default(),
                    _ => String::new(),
                };
                let _ = tx.send(func.clone());
                match answer(&func, &request) {
                    Some(reply) => {
                        let _ = rep.send(reply, 0);
                    }
                    None => hung = true,
                }
            }
        });
        Scripted {
            endpoint,
            received,
            stop,
            thread: Some(thread),
        }
    }

    /// Waits (up to [`PATIENCE`]) until `func` has been received.
    pub fn wait_for(&self, func: &str) {
        let deadline = Instant::now() + PATIENCE;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.received.recv_timeout(left) {
                Ok(f) if f == func => return,
                Ok(_) => {}
                Err(_) => panic!("`{func}` never arrived within {PATIENCE:?}"),
            }
        }
    }
}

impl Drop for Scripted {
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// `{ret: [value]}` as CoppeliaSim encodes it.
pub fn ret1(value: Value) -> Vec<u8> {
    codec::encode_ret(&[value])
}

/// `odolab run --scene SCENE --duration SECONDS --save DIR/r.rrd --summary DIR/s.json EXTRA…`,
/// which must succeed: its printed report, the summary JSON and the recording's path.
pub fn run_with_summary(
    dir: &std::path::Path,
    scene: &str,
    seconds: &str,
    extra: &[&str],
) -> (String, serde_json::Value, std::path::PathBuf) {
    let (json, rrd) = (dir.join("s.json"), dir.join("r.rrd"));
    let mut args = vec![
        "run",
        "--scene",
        scene,
        "--duration",
        seconds,
        "--save",
        rrd.to_str().unwrap(),
        "--summary",
        json.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = odolab(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    (String::from_utf8_lossy(&o.stdout).into_owned(), v, rrd)
}

/// The step count in a printed run summary ("steps (after the initial state)  N").
pub fn summary_steps(stdout: &str) -> Option<u64> {
    stdout.lines().find_map(|l| {
        l.trim()
            .strip_prefix("steps (after the initial state)")
            .map(|v| v.trim().parse().expect("a step count"))
    })
}

/// Sends SIGINT (what Ctrl-C sends) to a child.
pub fn interrupt(child: &Child) {
    interrupt_pid(child.id());
}

/// Sends SIGINT (what Ctrl-C sends) to the process `pid`.
pub fn interrupt_pid(pid: u32) {
    let status = Command::new("kill")
        .args(["-INT", &pid.to_string()])
        .status()
        .unwrap();
    assert!(status.success());
}

/// `odolab run --sim coppelia` against `endpoint` for `duration` s, saving to `rrd`, as a
/// child process with stdout and stderr piped; `extra` flags are added.
pub fn spawn_coppelia(
    endpoint: &str,
    duration: &str,
    rrd: &std::path::Path,
    extra: &[&str],
) -> Child {
    Command::new(env!("CARGO_BIN_EXE_odolab"))
        .args(["run", "--sim", "coppelia", "--sim-url", endpoint])
        .args(["--duration", duration, "--save"])
        .arg(rrd)
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// A sink for the stepping loop's tests: it keeps every step number it is given (each after
/// `delay`: a slow sink), fails at step `fail_at` (like a recording whose disk filled up), and
/// keeps the step count `finish` was told.
#[derive(Default)]
pub struct RecordingSink {
    pub delay: Duration,
    pub fail_at: Option<u64>,
    pub steps: std::sync::Arc<std::sync::Mutex<Vec<u64>>>,
    pub finished: std::sync::Arc<std::sync::Mutex<Option<u64>>>,
}

impl odolab::pipeline::Sink for RecordingSink {
    fn record(&mut self, rec: &odolab::estimator::StepRecord) -> anyhow::Result<()> {
        std::thread::sleep(self.delay);
        self.steps.lock().unwrap().push(rec.step);
        if Some(rec.step) == self.fail_at {
            anyhow::bail!("the disk is full");
        }
        Ok(())
    }

    fn finish(&mut self, summary: &odolab::metrics::RunSummary) -> anyhow::Result<()> {
        *self.finished.lock().unwrap() = Some(summary.steps);
        Ok(())
    }
}
