//! The twin: CoppeliaSim's ZMQ Remote API (protocol v2) served on top of the built-in simulator.
//!
//! One REP socket, one request at a time — like the CoppeliaSim add-on, which serves every client
//! from one socket; several clients are told apart by their uuid, each with its own stepping
//! state. Between requests the loop runs the clock (free-running steps, idle clients). While
//! clients step a running simulation, the loop is the add-on's `sysCall_actuation`: it serves
//! requests in windows of `msgQueueTimeout_running` × clients (see `state.rs`) and steps when no
//! stepping client holds the step any more.

pub mod args;
pub mod clients;
pub mod functions;
pub mod model;
pub mod objects;
pub mod observe;
pub mod params;
pub mod properties;
pub mod sensors;
pub mod signals;
pub mod simulation;
pub mod state;

use crate::coppelia::retry_interrupted;
use crate::sim::builtin::scene::Scene;
use anyhow::Context;
use state::TwinState;
use std::collections::HashSet;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The longest the loop sleeps before it looks at the shutdown flag and the clock again.
const POLL_SLICE: Duration = Duration::from_millis(100);

/// The alias of the robot base in the stock CoppeliaSim scene.
pub const DEFAULT_ROBOT_ALIAS: &str = "PioneerP3DX";

/// Requests larger than this are refused by ZeroMQ without being read (the connection is
/// dropped); smaller ones beyond [`crate::coppelia::codec::REQUEST_LIMITS`] get an error reply.
const MAX_MESSAGE_BYTES: i64 = 16 << 20;

/// What the twin serves and how.
#[derive(Debug, Clone)]
pub struct TwinOptions {
    pub scene: Scene,
    pub seed: Option<u64>,
    /// A ZeroMQ endpoint; `tcp://127.0.0.1:*` binds a free port.
    pub bind: String,
    /// Sim seconds after which the twin presses Stop itself.
    pub stop_after: Option<f64>,
    /// Stepped runs never go faster than real time.
    pub realtime: bool,
    pub robot_alias: String,
    /// One line on stderr per event (clients, start/stop, addLog).
    pub log: bool,
    /// Serve requests for the add-on's window (2 ms × clients) before each step, as CoppeliaSim
    /// does; false (`--no-queue-window`) steps at once on the acknowledgement.
    pub queue_window: bool,
    /// Receives one [`observe::Observation`] per simulation step (see [`observe`]).
    pub observer: Option<observe::Observer>,
}

impl TwinOptions {
    /// Serves `scene` on a free loopback port, quietly (for tests and benchmarks).
    pub fn local(scene: Scene) -> Self {
        Self {
            scene,
            seed: None,
            bind: "tcp://127.0.0.1:*".to_owned(),
            stop_after: None,
            realtime: false,
            robot_alias: DEFAULT_ROBOT_ALIAS.to_owned(),
            log: false,
            queue_window: true,
            observer: None,
        }
    }
}

/// A bound twin, ready to serve.
pub struct Twin {
    socket: zmq::Socket,
    _context: zmq::Context,
    endpoint: String,
    state: TwinState,
}

impl Twin {
    /// Binds the REP socket.
    pub fn bind(options: TwinOptions) -> anyhow::Result<Twin> {
        let context = zmq::Context::new();
        let socket = context.socket(zmq::REP)?;
        socket.set_linger(0)?;
        socket.set_maxmsgsize(MAX_MESSAGE_BYTES)?;
        socket
            .bind(&options.bind)
            .with_context(|| format!("cannot bind {}", options.bind))?;
        let endpoint = match socket.get_last_endpoint()? {
            Ok(e) => e,
            Err(_) => options.bind.clone(),
        };
        Ok(Twin {
            socket,
            _context: context,
            endpoint,
            state: TwinState::new(&options),
        })
    }

    /// The endpoint actually bound (the port filled in for `*`).
    pub fn endpoint(&self) -> &str {
        &self.endpoint
    }

    /// See [`TwinState::delay_held_step_reply`] (`serve-sim --delay-held-step-reply`).
    pub fn delay_held_step_reply(&mut self, delay: std::time::Duration) {
        self.state.delay_held_step_reply(delay);
    }

    /// Serves until `shutdown` is set (checked at least every 100 ms).
    pub fn serve(&mut self, shutdown: &AtomicBool) -> anyhow::Result<()> {
        while !shutdown.load(Ordering::SeqCst) {
            let now = Instant::now();
            self.state.tick(now);
            if self.state.in_stepped_pass() {
                self.actuation_pass(now)?;
                continue;
            }
            let wait = self.state.next_tick(now);
            if self.poll(wait.min(POLL_SLICE))? {
                self.serve_request()?;
            }
        }
        Ok(())
    }

    /// One round of the add-on's `sysCall_actuation` loop: end the pass if no stepping client
    /// holds the step, else one `handleQueue` call.
    fn actuation_pass(&mut self, now: Instant) -> anyhow::Result<()> {
        let held = self.state.step_held();
        if !held && self.state.step_due(now) {
            self.state.end_pass(now);
            return Ok(());
        }
        let first_wait = if held {
            POLL_SLICE
        } else {
            self.state.until_step_due(now).min(POLL_SLICE)
        };
        // `handleQueue` returns at once when its first poll finds nothing, and is called again
        // straight away: the same as waiting for the first request here.
        if !self.poll(first_wait)? {
            return Ok(());
        }
        self.handle_queue()
    }

    /// The add-on's `handleQueue` from its first request on: serve until
    /// `sim.getSystemTime() - startTime > maxWaitTime`, with `maxWaitTime` the window for the
    /// clients heard from so far.
    fn handle_queue(&mut self) -> anyhow::Result<()> {
        let start = Instant::now();
        let mut clients: HashSet<String> = HashSet::new();
        loop {
            if let Some(uuid) = self.serve_request()? {
                clients.insert(uuid);
            }
            let window = self.state.queue_window(clients.len());
            let elapsed = start.elapsed();
            if elapsed > window {
                return Ok(());
            }
            if !self.poll_precise(window - elapsed)? {
                return Ok(());
            }
        }
    }

    /// Whether a request is waiting, after up to `wait` (millisecond resolution).
    fn poll(&self, wait: Duration) -> anyhow::Result<bool> {
        let ms = wait.as_millis().min(i64::MAX as u128) as i64;
        match self.socket.poll(zmq::POLLIN, ms) {
            Ok(n) => Ok(n > 0),
            // A signal (Ctrl-C sets `shutdown`): the caller looks at the flag again.
            Err(zmq::Error::EINTR) => Ok(false),
            Err(e) => Err(e.into()),
        }
    }

    /// Like [`Self::poll`], but the window's sub-millisecond rest is polled without sleeping
    /// (the add-on polls with timeout 0 in a loop all along), so windows end on time.
    fn poll_precise(&self, wait: Duration) -> anyhow::Result<bool> {
        let end = Instant::now() + wait;
        let whole = wait.saturating_sub(Duration::from_millis(1));
        if !whole.is_zero() && self.poll(whole)? {
            return Ok(true);
        }
        while Instant::now() < end {
            if self.poll(Duration::ZERO)? {
                return Ok(true);
            }
            std::thread::yield_now();
        }
        Ok(false)
    }

    /// Receives one request, answers it; returns the client it counts for.
    fn serve_request(&mut self) -> anyhow::Result<Option<String>> {
        let request = self.receive()?;
        let state = &mut self.state;
        let response = catch_unwind(AssertUnwindSafe(|| state.handle(&request, Instant::now())))
            .unwrap_or_else(|panic| {
                // Defence in depth: handle() does not panic on any input (fuzzed), but a bug
                // must cost one request, not the server.
                let what = panic
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| panic.downcast_ref::<String>().cloned())
                    .unwrap_or_default();
                state::Response {
                    bytes: crate::coppelia::codec::encode_err(&format!(
                        "internal error in the odolab twin: {what}"
                    )),
                    hold: None,
                    client: None,
                }
            });
        if let Some(hold) = response.hold {
            std::thread::sleep(hold);
        }
        // A signal (Ctrl-C, or one meant for another thread) must not lose the reply.
        retry_interrupted(|| self.socket.send(&response.bytes, 0))?;
        Ok(response.client)
    }

    /// One request; extra frames of a multipart message are read and make it malformed.
    fn receive(&self) -> anyhow::Result<Vec<u8>> {
        let first = retry_interrupted(|| self.socket.recv_bytes(0))?;
        let mut extra = false;
        while self.socket.get_rcvmore()? {
            retry_interrupted(|| self.socket.recv_bytes(0))?;
            extra = true;
        }
        // Not CBOR (0xff is a lone "break"): the handler answers it with an error.
        Ok(if extra { vec![0xff] } else { first })
    }
}

/// A twin serving on its own thread; dropping it stops the server.
pub struct TwinHandle {
    endpoint: String,
    shutdown: Arc<AtomicBool>,
    thread: Option<JoinHandle<anyhow::Result<()>>>,
}

impl TwinHandle {
    pub fn endpoint(&self) -> &str {
        &self.endpoint
    }

    /// Stops serving and waits for the thread.
    pub fn stop(mut self) -> anyhow::Result<()> {
        self.shutdown_now()
    }

    fn shutdown_now(&mut self) -> anyhow::Result<()> {
        self.shutdown.store(true, Ordering::SeqCst);
        match self.thread.take() {
            Some(t) => t
                .join()
                .map_err(|_| anyhow::anyhow!("the twin's thread panicked"))?,
            None => Ok(()),
        }
    }
}

impl Drop for TwinHandle {
    fn drop(&mut self) {
        let _ = self.shutdown_now();
    }
}

/// Binds (errors come back here) and serves on a new thread.
pub fn spawn(options: TwinOptions) -> anyhow::Result<TwinHandle> {
    let mut twin = Twin::bind(options)?;
    let endpoint = twin.endpoint().to_owned();
    let shutdown = Arc::new(AtomicBool::new(false));
    let flag = shutdown.clone();
    let thread = std::thread::Builder::new()
        .name("odolab-twin".into())
        .spawn(move || twin.serve(&flag))?;
    Ok(TwinHandle {
        endpoint,
        shutdown,
        thread: Some(thread),
    })
}
