//! The twin: CoppeliaSim's ZMQ Remote API (protocol v2) served on top of the built-in simulator.
//!
//! One REP socket, one request at a time — like the CoppeliaSim add-on, which serves every client
//! from one socket; several clients are told apart by their uuid, each with its own stepping
//! state. Between requests the loop runs the clock (free-running steps, idle clients).

pub mod clients;
pub mod command;
pub mod functions;
pub mod model;
pub mod simulation;
pub mod state;

use crate::sim::builtin::scene::Scene;
use anyhow::Context;
use state::TwinState;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Instant;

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

    /// Serves until `shutdown` is set (checked at least every 100 ms).
    pub fn serve(&mut self, shutdown: &AtomicBool) -> anyhow::Result<()> {
        while !shutdown.load(Ordering::SeqCst) {
            let now = Instant::now();
            self.state.tick(now);
            let wait = self.state.next_tick(now);
            let ms = wait.as_millis().clamp(0, 100) as i64;
            match self.socket.poll(zmq::POLLIN, ms) {
                Ok(0) => continue,
                Ok(_) => {}
                // A signal (Ctrl-C sets `shutdown`): look at the flag again.
                Err(zmq::Error::EINTR) => continue,
                Err(e) => return Err(e.into()),
            }
            let request = self.receive()?;
            let state = &mut self.state;
            let response =
                catch_unwind(AssertUnwindSafe(|| state.handle(&request, Instant::now())))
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
                        }
                    });
            if let Some(hold) = response.hold {
                std::thread::sleep(hold);
            }
            self.socket.send(response.bytes, 0)?;
        }
        Ok(())
    }

    /// One request; extra frames of a multipart message are read and make it malformed.
    fn receive(&self) -> anyhow::Result<Vec<u8>> {
        let first = self.socket.recv_bytes(0)?;
        let mut extra = false;
        while self.socket.get_rcvmore()? {
            self.socket.recv_bytes(0)?;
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
