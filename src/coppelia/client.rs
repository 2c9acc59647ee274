//! A ZMQ Remote API v2 client: REQ sockets, a timeout on every exchange, and the protocol's
//! `_*wait*_` / `_*repeat*_` / callback replies handled.
//!
//! The official client blocks forever when CoppeliaSim dies; this one never waits longer than
//! its timeout for any reply. A REQ socket that timed out is stuck waiting for a reply that may
//! never come, so it is closed and a fresh one takes its place. Reads can be pipelined over
//! several REQ sockets that share the client's uuid (as the official asyncio client does), so a
//! batch of independent reads costs one round-trip latency instead of one per read.
//!
//! A call interrupted between a `_*wait*_` and its acknowledgement is *held*: CoppeliaSim's
//! add-on (`addOns/ZMQ remote API server.lua` at 7dceb41, `sim.step`: "if we arrived here, we
//! have received the '_*executed*_' reply from the same client") resumes the waiting call on the
//! client's next request whatever it is, so the next request must be that acknowledgement. The
//! client settles a held call before any other ([`Client::settle`]), or a caller leaves it be and
//! talks to the server from a [`Client::sibling`] with a fresh uuid.

use super::codec::{self, EXECUTED, Hello, Reply, Value};
use super::retry_interrupted;
use crate::untrusted;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How the client behaves.
#[derive(Debug, Clone)]
pub struct ClientOptions {
    /// Longest wait for any one reply (connect included).
    pub timeout: Duration,
    /// Sent as `lang` on the first message ("python" for the official client).
    pub lang: String,
    /// Sent as `timeout` on the first message: seconds after which an idle client is forgotten.
    pub idle_timeout_s: u64,
    /// The uuid (a fresh uuid4 when None).
    pub uuid: Option<String>,
}

/// Seconds the official client asks the server to remember it (10 minutes).
pub const DEFAULT_IDLE_TIMEOUT_S: u64 = 600;

impl Default for ClientOptions {
    fn default() -> Self {
        Self {
            timeout: Duration::from_secs(5),
            lang: "rust".to_owned(),
            idle_timeout_s: DEFAULT_IDLE_TIMEOUT_S,
            uuid: None,
        }
    }
}

/// What can go wrong with a call. Every variant names the call.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CallError {
    /// No reply within the timeout: the server is not running, not reachable, or hung.
    #[error(
        "no reply from CoppeliaSim at {endpoint} to `{func}` within {after_s} s; is it running? \
         Start CoppeliaSim (its ZMQ remote API server add-on starts with it, menu Modules > \
         Connectivity) or `odolab serve-sim`, or allow more time with --sim-timeout"
    )]
    Timeout {
        func: String,
        endpoint: String,
        after_s: f64,
    },
    /// CoppeliaSim answered with an error (its text as sent: print it through [`Display`],
    /// which shows it as one safe line).
    ///
    /// [`Display`]: std::fmt::Display
    #[error("CoppeliaSim refused `{func}`: {}", untrusted::for_terminal(.message))]
    Remote { func: String, message: String },
    /// The reply could not be understood.
    #[error(
        "CoppeliaSim at {endpoint} sent a reply to `{func}` odolab cannot use: {}",
        untrusted::for_terminal_within(.detail, 400)
    )]
    Protocol {
        func: String,
        endpoint: String,
        detail: String,
    },
    /// The reply is larger than odolab reads ([`codec::REPLY_LIMITS`]): it was received, not
    /// decoded.
    #[error(
        "CoppeliaSim's reply to `{func}` is larger than {} MiB ({bytes} bytes), the most odolab \
         accepts in one reply; ask for less at a time",
        .limit >> 20
    )]
    TooLarge {
        func: String,
        bytes: usize,
        limit: usize,
    },
    /// The interrupt flag (Ctrl-C) was set while the call was waiting for the simulation.
    #[error("interrupted while `{func}` waited for the simulation")]
    Interrupted { func: String },
    /// ZeroMQ itself failed (a bad endpoint, a closed context, …).
    #[error("ZeroMQ error talking to {endpoint} (`{func}`): {detail}")]
    Transport {
        func: String,
        endpoint: String,
        detail: String,
    },
}

/// One call: a function and its arguments.
#[derive(Debug, Clone, PartialEq)]
pub struct Call {
    pub func: String,
    pub args: Vec<Value>,
}

impl Call {
    pub fn new(func: &str, args: Vec<Value>) -> Self {
        Self {
            func: func.to_owned(),
            args,
        }
    }
}

/// Exchange counters, for benchmarks and tests.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Traffic {
    /// Request/reply exchanges (wait acknowledgements included).
    pub exchanges: u64,
    /// Sequential round-trip latencies paid: a pipelined batch's exchanges overlap.
    pub latencies: u64,
}

/// A connected client.
pub struct Client {
    endpoint: String,
    options: ClientOptions,
    uuid: String,
    context: zmq::Context,
    /// Socket 0 carries ordinary calls; all are used for pipelined batches. `None`: to be
    /// (re)created on next use.
    sockets: Vec<Option<zmq::Socket>>,
    hello_sent: bool,
    traffic: Traffic,
    ended: bool,
    /// Checked between wait rounds: a step that waits (the simulation paused mid-step, other
    /// stepping clients slow) can be given up.
    interrupt: Option<Arc<AtomicBool>>,
    /// A call given up (interrupted) between a `_*wait*_` and its acknowledgement: socket 0 must
    /// send the acknowledgement next. CoppeliaSim's add-on takes the client's next request as
    /// that acknowledgement whatever it says, so no other call may go first: [`Self::settle`].
    held: Option<String>,
    /// A blocking call failed without its final reply (timeout, garbage, transport): the server
    /// may still hold it for this uuid, and would then swallow this client's next request as
    /// its acknowledgement.
    unsure: bool,
    /// The last exchange failed for want of an answer (timeout or transport error).
    unreachable: bool,
    /// The current exchange got a `_*wait*_`.
    saw_wait: bool,
}

/// A call answered with wait rounds for this long is not a normal step any more (a step waits
/// for the add-on's request window, 2 ms × clients): paused mid-step, or another stepping
/// client is slow. Only then is each acknowledgement delayed by [`WAIT_BACKOFF`], so a normal
/// step is noticed the moment it is done.
const SPIN_LIMIT: Duration = Duration::from_millis(50);
const WAIT_BACKOFF: Duration = Duration::from_millis(1);

/// A call kept waiting this long (wait rounds, not silence) is worth telling the user about.
const LONG_WAIT: Duration = Duration::from_secs(2);

/// How long the goodbye (`_*end*_`) may take: the run's data is already safe by then.
const END_TIMEOUT: Duration = Duration::from_millis(300);

/// ZeroMQ drops a connection whose message is larger than this without reading it into memory:
/// the reply never arrives and the call times out (libzmq tells no reason the socket could ask
/// for; docs/src/coppeliasim.md says what the user sees). Replies between
/// [`codec::REPLY_LIMITS`]' size and this one are read and refused as [`CallError::TooLarge`].
const MAX_WIRE_REPLY_BYTES: i64 = 64 << 20;

/// How often a call waiting for its reply looks at the interrupt flag (Ctrl-C).
const INTERRUPT_CHECK: Duration = Duration::from_millis(50);

impl Client {
    /// Creates the client. ZeroMQ connects in the background, so nothing is known about the
    /// server until the first call (which has the same timeout as every other).
    pub fn connect(endpoint: &str, options: ClientOptions) -> Result<Client, CallError> {
        let uuid = options
            .uuid
            .clone()
            .unwrap_or_else(|| uuid::Uuid::new_v4().to_string());
        let mut client = Client {
            endpoint: endpoint.to_owned(),
            options,
            uuid,
            context: zmq::Context::new(),
            sockets: vec![None],
            hello_sent: false,
            traffic: Traffic::default(),
            ended: false,
            interrupt: None,
            held: None,
            unsure: false,
            unreachable: false,
            saw_wait: false,
        };
        client.socket(0, "connect")?;
        Ok(client)
    }

    pub fn endpoint(&self) -> &str {
        &self.endpoint
    }

    pub fn uuid(&self) -> &str {
        &self.uuid
    }

    pub fn timeout(&self) -> Duration {
        self.options.timeout
    }

    pub fn traffic(&self) -> Traffic {
        self.traffic
    }

    /// Changes the longest wait for any one reply.
    pub fn set_timeout(&mut self, timeout: Duration) {
        self.options.timeout = timeout;
    }

    /// A new client of the same server with the same options but its own fresh uuid: the
    /// server knows nothing of this client's pending calls or stepping.
    pub fn sibling(&self) -> Result<Client, CallError> {
        Client::connect(
            &self.endpoint,
            ClientOptions {
                uuid: None,
                ..self.options.clone()
            },
        )
    }

    /// The call given up between a wait and its acknowledgement, if any.
    pub fn held(&self) -> Option<&str> {
        self.held.as_deref()
    }

    /// Whether the server may be holding a call of this uuid that this client cannot answer
    /// any more (held, or a blocking call that timed out): a request from this uuid could then
    /// be taken as its acknowledgement.
    pub fn may_be_held(&self) -> bool {
        self.held.is_some() || self.unsure
    }

    /// Whether the last exchange got no answer (timeout or transport error).
    pub fn unreachable(&self) -> bool {
        self.unreachable
    }

    /// Finishes a held call: acknowledges its waits until it returns (a step returns within
    /// one simulation step while the simulation runs), for at most `budget`. Interrupts are
    /// not looked at here: this is how an interrupted call is ended cleanly.
    pub fn settle(&mut self, budget: Duration) -> Result<(), CallError> {
        let Some(func) = self.held.take() else {
            return Ok(());
        };
        let deadline = Instant::now() + budget;
        let result = self.settle_on_socket_0(&func, deadline);
        if let Err(ref e) = result {
            // Socket 0 is mid-exchange after a timeout: replace it. The server may hold on.
            if !matches!(e, CallError::Remote { .. }) {
                self.sockets[0] = None;
                self.unsure = true;
            }
        }
        result
    }

    fn settle_on_socket_0(&mut self, func: &str, deadline: Instant) -> Result<(), CallError> {
        let budget = deadline.saturating_duration_since(Instant::now());
        let mut next = self.encode(EXECUTED, &[]);
        loop {
            self.send(0, func, &next)?;
            loop {
                let now = Instant::now();
                if now >= deadline {
                    self.unreachable = true;
                    return Err(CallError::Timeout {
                        func: func.to_owned(),
                        endpoint: self.endpoint.clone(),
                        after_s: budget.as_secs_f64(),
                    });
                }
                let ms = (deadline - now).as_millis().clamp(1, i64::MAX as u128) as i64;
                // Empty after a signal: look at the deadline again.
                if self.readable(&[0], ms, func)?.contains(&0) {
                    break;
                }
            }
            let socket = self.sockets[0].as_ref().expect("readable socket");
            let bytes =
                retry_interrupted(|| socket.recv_bytes(0)).map_err(|e| self.transport(func, e))?;
            self.unreachable = false;
            if let Some(e) = too_large(func, &bytes) {
                return Err(e);
            }
            next = match codec::decode_reply(&bytes) {
                Ok(Reply::Ret(_)) => return Ok(()),
                Ok(Reply::Err(message)) => {
                    return Err(CallError::Remote {
                        func: func.to_owned(),
                        message,
                    });
                }
                Ok(Reply::Wait) | Ok(Reply::Callback { .. }) => self.encode(EXECUTED, &[]),
                // `_*repeat*_` of an acknowledgement: send it again.
                Ok(Reply::Repeat) => next,
                Err(e) => {
                    return Err(CallError::Protocol {
                        func: func.to_owned(),
                        endpoint: self.endpoint.clone(),
                        detail: e.0,
                    });
                }
            };
        }
    }

    /// A flag (Ctrl-C) that ends a call stuck in wait rounds.
    pub fn set_interrupt(&mut self, flag: Arc<AtomicBool>) {
        self.interrupt = Some(flag);
    }

    /// No flag any more: what follows (stopping the simulation at the end of a run) must not
    /// be cut short by a Ctrl-C that arrives meanwhile; it is bounded by the timeout.
    pub fn clear_interrupt(&mut self) {
        self.interrupt = None;
    }

    fn interrupted(&self) -> bool {
        self.interrupt
            .as_ref()
            .is_some_and(|f| f.load(Ordering::SeqCst))
    }

    /// Calls `func` and returns its return values (empty when it returns nothing).
    pub fn call(&mut self, func: &str, args: Vec<Value>) -> Result<Vec<Value>, CallError> {
        let mut results = self.exchange(&[Call::new(func, args)])?;
        results.pop().expect("one call, one result")
    }

    /// Sends every call at once, each on its own REQ socket, and collects the replies in order.
    /// Only for calls that do not depend on each other. The outer error is a transport failure
    /// or timeout (which spoils the whole batch); each call can still fail on its own.
    #[allow(clippy::type_complexity)]
    pub fn pipelined(
        &mut self,
        calls: &[Call],
    ) -> Result<Vec<Result<Vec<Value>, CallError>>, CallError> {
        self.exchange(calls)
    }

    fn socket(&mut self, index: usize, func: &str) -> Result<&zmq::Socket, CallError> {
        if self.sockets.len() <= index {
            self.sockets.resize_with(index + 1, || None);
        }
        if self.sockets[index].is_none() {
            let transport = |e: zmq::Error| CallError::Transport {
                func: func.to_owned(),
                endpoint: self.endpoint.clone(),
                detail: e.to_string(),
            };
            let socket = self.context.socket(zmq::REQ).map_err(transport)?;
            // Closing must never wait for unsent messages to a dead server.
            socket.set_linger(0).map_err(transport)?;
            socket
                .set_maxmsgsize(MAX_WIRE_REPLY_BYTES)
                .map_err(transport)?;
            retry_interrupted(|| socket.connect(&self.endpoint)).map_err(transport)?;
            self.sockets[index] = Some(socket);
        }
        Ok(self.sockets[index].as_ref().expect("just created"))
    }

    fn encode(&mut self, func: &str, args: &[Value]) -> Vec<u8> {
        let hello = (!self.hello_sent).then(|| Hello {
            lang: self.options.lang.clone(),
            timeout: self.options.idle_timeout_s,
        });
        self.hello_sent = true;
        codec::encode_request(func, args, &self.uuid, hello.as_ref())
    }

    fn send(&mut self, index: usize, func: &str, bytes: &[u8]) -> Result<(), CallError> {
        let endpoint = self.endpoint.clone();
        let socket = self.socket(index, func)?;
        retry_interrupted(|| socket.send(bytes, 0)).map_err(|e| CallError::Transport {
            func: func.to_owned(),
            endpoint,
            detail: e.to_string(),
        })?;
        self.traffic.exchanges += 1;
        Ok(())
    }

    /// Runs calls concurrently, call i on socket i, until each has its final reply. After a
    /// failure the batch's sockets may be mid-exchange (a REQ socket then refuses to send), so
    /// they are replaced; an interruption leaves them usable and says so itself.
    #[allow(clippy::type_complexity)]
    fn exchange(
        &mut self,
        calls: &[Call],
    ) -> Result<Vec<Result<Vec<Value>, CallError>>, CallError> {
        // A held call first: anything sent before its acknowledgement would be swallowed as it.
        if self.held.is_some() {
            let timeout = self.options.timeout;
            self.settle(timeout)?;
        }
        self.saw_wait = false;
        let result = self.exchange_on_sockets(calls);
        match &result {
            Ok(_) => self.unreachable = false,
            Err(CallError::Interrupted { func }) => {
                // Interrupted after a wait, socket 0 is kept: it has its wait and owes the
                // acknowledgement. Interrupted while waiting for any reply, it was replaced
                // (stuck mid-exchange), and whether the server holds the call is unknown.
                if calls.len() == 1 && self.sockets[0].is_some() {
                    self.held = Some(func.clone());
                } else {
                    for socket in self.sockets.iter_mut().take(calls.len()) {
                        *socket = None;
                    }
                    self.unsure = true;
                }
            }
            Err(e) => {
                if matches!(e, CallError::Timeout { .. } | CallError::Transport { .. }) {
                    self.unreachable = true;
                }
                // A blocking call that failed mid-wait (or a step that got no answer at all)
                // may still be held by the server for this uuid.
                let blocking = self.saw_wait || calls.iter().any(|c| c.func == "sim.step");
                if blocking && !matches!(e, CallError::Remote { .. }) {
                    self.unsure = true;
                }
                for socket in self.sockets.iter_mut().take(calls.len()) {
                    *socket = None;
                }
            }
        }
        result
    }

    #[allow(clippy::type_complexity)]
    fn exchange_on_sockets(
        &mut self,
        calls: &[Call],
    ) -> Result<Vec<Result<Vec<Value>, CallError>>, CallError> {
        struct Pending {
            /// The bytes last sent on this socket (resent on `_*repeat*_`).
            last: Vec<u8>,
            deadline: Instant,
            /// Exchanges on this socket so far: the batch costs the longest chain.
            exchanges: u64,
            result: Option<Result<Vec<Value>, CallError>>,
        }
        let timeout = self.options.timeout;
        let started = Instant::now();
        // Ctrl-C ends a call it catches waiting for its reply (a dead server during set-up);
        // a call made after it (stopping the simulation on the way out) gets its own timeout.
        let interruptible = !self.interrupted();
        let mut told_long_wait = false;
        let mut pending = Vec::with_capacity(calls.len());
        for (i, call) in calls.iter().enumerate() {
            let bytes = self.encode(&call.func, &call.args);
            self.send(i, &call.func, &bytes)?;
            pending.push(Pending {
                last: bytes,
                deadline: Instant::now() + timeout,
                exchanges: 1,
                result: None,
            });
        }
        loop {
            let open: Vec<usize> = (0..calls.len())
                .filter(|&i| pending[i].result.is_none())
                .collect();
            if open.is_empty() {
                break;
            }
            let now = Instant::now();
            let deadline = open
                .iter()
                .map(|&i| pending[i].deadline)
                .min()
                .expect("open");
            if now >= deadline {
                // The sockets still waiting are stuck in the REQ state machine; `exchange`
                // replaces them.
                return Err(CallError::Timeout {
                    func: calls[open[0]].func.clone(),
                    endpoint: self.endpoint.clone(),
                    after_s: timeout.as_secs_f64(),
                });
            }
            if interruptible && self.interrupted() {
                // The sockets still waiting are stuck in the REQ state machine.
                for &i in &open {
                    self.sockets[i] = None;
                }
                return Err(CallError::Interrupted {
                    func: calls[open[0]].func.clone(),
                });
            }
            let wait_ms = (deadline - now)
                .min(INTERRUPT_CHECK)
                .as_millis()
                .clamp(1, i64::MAX as u128) as i64;
            for i in self.readable(&open, wait_ms, &calls[open[0]].func)? {
                let func = calls[i].func.as_str();
                let socket = self.sockets[i].as_ref().expect("readable socket");
                let bytes = retry_interrupted(|| socket.recv_bytes(0))
                    .map_err(|e| self.transport(func, e))?;
                if let Some(e) = too_large(func, &bytes) {
                    pending[i].result = Some(Err(e));
                    continue;
                }
                let follow_up = match codec::decode_reply(&bytes) {
                    Ok(Reply::Ret(values)) => {
                        pending[i].result = Some(Ok(values));
                        None
                    }
                    Ok(Reply::Err(message)) => {
                        pending[i].result = Some(Err(CallError::Remote {
                            func: func.to_owned(),
                            message,
                        }));
                        None
                    }
                    Ok(Reply::Wait) => {
                        self.saw_wait = true;
                        if !told_long_wait && started.elapsed() >= LONG_WAIT {
                            told_long_wait = true;
                            crate::terminal::say(&format!(
                                "odolab: `{func}` has waited {} s for the simulation to advance \
                                 (paused in CoppeliaSim, or another stepping client is not \
                                 stepping); still waiting — Ctrl-C ends the run",
                                LONG_WAIT.as_secs()
                            ));
                        }
                        Some(self.encode(EXECUTED, &[]))
                    }
                    Ok(Reply::Repeat) => Some(pending[i].last.clone()),
                    // odolab registers no callbacks: answer with no results, as the official
                    // client does for a callback it does not know.
                    Ok(Reply::Callback { .. }) => Some(self.encode(EXECUTED, &[])),
                    Err(e) => {
                        pending[i].result = Some(Err(CallError::Protocol {
                            func: func.to_owned(),
                            endpoint: self.endpoint.clone(),
                            detail: e.0,
                        }));
                        None
                    }
                };
                if let Some(next) = follow_up {
                    if self.interrupted() {
                        // This socket has its reply and can be reused; others still waiting
                        // are stuck and replaced.
                        for (j, p) in pending.iter().enumerate() {
                            if j != i && p.result.is_none() {
                                self.sockets[j] = None;
                            }
                        }
                        return Err(CallError::Interrupted {
                            func: func.to_owned(),
                        });
                    }
                    if started.elapsed() >= SPIN_LIMIT {
                        // A long wait (paused mid-step, other clients slow): do not spin.
                        std::thread::sleep(WAIT_BACKOFF);
                    }
                    self.send(i, func, &next)?;
                    let p = &mut pending[i];
                    p.last = next;
                    p.deadline = Instant::now() + timeout;
                    p.exchanges += 1;
                }
            }
        }
        self.traffic.latencies += pending.iter().map(|p| p.exchanges).max().unwrap_or(0);
        Ok(pending
            .into_iter()
            .map(|p| p.result.expect("all answered"))
            .collect())
    }

    /// Which of the `open` sockets have a reply, waiting up to `wait_ms`.
    fn readable(&self, open: &[usize], wait_ms: i64, func: &str) -> Result<Vec<usize>, CallError> {
        let mut items: Vec<zmq::PollItem> = open
            .iter()
            .map(|&i| {
                self.sockets[i]
                    .as_ref()
                    .expect("a socket per open call")
                    .as_poll_item(zmq::POLLIN)
            })
            .collect();
        match zmq::poll(&mut items, wait_ms) {
            Ok(_) => {}
            // A signal (Ctrl-C): nothing is readable yet; the caller's loop checks deadlines.
            Err(zmq::Error::EINTR) => return Ok(Vec::new()),
            Err(e) => return Err(self.transport(func, e)),
        }
        Ok(open
            .iter()
            .zip(&items)
            .filter(|(_, item)| item.is_readable())
            .map(|(&i, _)| i)
            .collect())
    }

    fn transport(&self, func: &str, e: zmq::Error) -> CallError {
        CallError::Transport {
            func: func.to_owned(),
            endpoint: self.endpoint.clone(),
            detail: e.to_string(),
        }
    }

    /// Tells the server this client leaves (`_*end*_`), waiting briefly for its `{}`.
    pub fn end(&mut self) {
        if self.ended {
            return;
        }
        self.ended = true;
        let bytes = self.encode(codec::END, &[]);
        // Socket 0 is ready to send after any exchange (failed ones replace it; a held call
        // leaves it owing a request, and `_*end*_` may be it: the add-on handles `_*end*_`
        // before it would resume the held call).
        self.held = None;
        if self.send(0, codec::END, &bytes).is_err() {
            return;
        }
        if let Some(socket) = &self.sockets[0] {
            let _ = socket.poll(zmq::POLLIN, END_TIMEOUT.as_millis() as i64);
        }
    }
}

/// A reply larger than odolab reads, as an error naming the call.
fn too_large(func: &str, bytes: &[u8]) -> Option<CallError> {
    let limit = codec::REPLY_LIMITS.max_bytes;
    (bytes.len() > limit).then(|| CallError::TooLarge {
        func: func.to_owned(),
        bytes: bytes.len(),
        limit,
    })
}

impl Drop for Client {
    fn drop(&mut self) {
        self.end();
    }
}
