//! The class's live stream: a gRPC(-web) server that speaks rerun's message-proxy protocol (what
//! the bundled web viewer, `rerun URL` and `rerun URL --save` read), in place of rerun's own
//! server, for what issue 22 measured:
//!
//! - **History for late joiners.** rerun's server keeps every message as the SDK batched it: one
//!   chunk per entity per flush tick, each carrying its own Arrow schema (~1 KB), which at a live
//!   tick is most of the bytes. Here the live chunks are merged, entity by entity, into one chunk
//!   each once they are [`COMPACT_AFTER`] old or span that much of the lesson (as a file is
//!   written), and those into each other up to the viewer's own chunk size: the same rows, a
//!   fraction of the bytes, and a few chunks per entity instead of a hundred thousand chunks for
//!   a late joiner's viewer to ingest. The history is bounded by `--web-history`; once the
//!   oldest steps are dropped the teacher is told, once.
//! - **A reader that stalls.** rerun's server makes every reader (and every new joiner) wait once
//!   one reader is 1024 messages behind. Here each reader has a queue of its own; a reader that
//!   falls [`READER_QUEUE`] messages behind is disconnected (a reload gets the lesson back from its
//!   start) and nobody else notices.
//! - **It only sends.** Nobody who reaches the port can write into the lesson.

use super::paths::TIMELINE_SIM_TIME;
use re_protos::log_msg::v1alpha1::LogMsg as LogMsgProto;
use re_protos::sdk_comms::v1alpha1::message_proxy_service_server::{
    MessageProxyService, MessageProxyServiceServer,
};
use re_protos::sdk_comms::v1alpha1::{
    ReadMessagesRequest, ReadMessagesResponse, ReadTablesRequest, ReadTablesResponse,
    WriteMessagesRequest, WriteMessagesResponse, WriteTableRequest, WriteTableResponse,
};
use rerun::SizeBytes as _;
use rerun::external::re_grpc_server;
use rerun::external::re_log_encoding::ToTransport as _;
use rerun::external::re_log_encoding::rrd::Compression;
use rerun::external::re_log_types::{LogMsg, StoreId, StoreKind};
use rerun::log::Chunk;
use rerun::sink::{LogSink, SinkFlushError};
use rerun::{EntityPath, MemoryLimit, TimelineName};
use std::collections::{HashMap, VecDeque};
use std::net::SocketAddr;
use std::pin::Pin;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};
use tokio_stream::StreamExt as _;

/// Live chunks are merged into the history's big chunks once the oldest is this old (wall
/// time), or once they span this much simulated time: long enough that a merged chunk holds a
/// few hundred rows per entity, short enough that the small chunks waiting to be merged stay a
/// few hundred KB — and, by lesson time, that a late joiner of a lesson run at `--speed 16` is
/// sent at most this much of it as small chunks (by wall time alone it was 320 s of lesson, which
/// a slow viewer took minutes to take in).
pub const COMPACT_AFTER: Duration = Duration::from_secs(20);

/// The chunk size the viewer's store keeps (rerun 0.36's `ChunkStoreConfig::DEFAULT`: it splits
/// bigger chunks as it takes them in and compacts smaller ones up to this): merged chunks grow to
/// this and no further.
const VIEWER_CHUNK_MAX_ROWS: usize = 4096;
const VIEWER_CHUNK_MAX_BYTES: u64 = 12 * 8 * 4096;

/// Messages a reader may be behind before it is disconnected: at ~80 live chunks per second
/// about four minutes of lesson, so a late joiner on a slow machine has that long to ingest the
/// history before it must keep up.
pub const READER_QUEUE: usize = 20_000;

/// How long the server goes on sending what readers have queued after the run let it go (it
/// stops sooner once every reader has its queue: their streams end and they hang up). 40
/// readers on a loaded 2-core machine were still ~100 s of lesson behind at the end.
const GOODBYE_GRACE: Duration = Duration::from_secs(60);

/// …but once no reader has taken a message for this long, nobody is taking what is left (a
/// reader that stopped reading): the server stops then, not after the whole grace.
const GOODBYE_IDLE: Duration = Duration::from_secs(3);

/// rerun's own server pings idle connections this often and drops those that do not answer
/// (a student's laptop that went to sleep).
const KEEPALIVE_INTERVAL: Duration = Duration::from_secs(10);
const KEEPALIVE_TIMEOUT: Duration = Duration::from_secs(20);

/// What the history holds and who is listening; shared by the sink (the run's side) and the
/// server (the readers' side).
struct State {
    /// Store infos, blueprints and their activation: never dropped, sent first.
    persistent: Vec<LogMsgProto>,
    /// Static data (styling, arena, text): kept, sent next.
    statics: Vec<LogMsgProto>,
    /// Merged temporal chunks, oldest first, with their sizes.
    merged: VecDeque<(LogMsgProto, u64)>,
    /// The number of `merged`'s front in the sequence of every merged chunk kept so far
    /// (the oldest are dropped for the limit).
    merged_front_seq: u64,
    /// Each entity's newest merged chunk, decoded, with its number, while it may still grow.
    growing: HashMap<(StoreId, EntityPath), (u64, Chunk)>,
    /// Live temporal chunks since the last merge, as sent and decoded.
    recent: Vec<Recent>,
    /// The simulated time `recent` spans (earliest, latest), when its chunks have some.
    recent_sim_time: Option<(i64, i64)>,
    /// Bytes of `merged` and `recent`.
    temporal_bytes: u64,
    statics_bytes: u64,
    limit: MemoryLimit,
    /// Whether the teacher was told that history is being dropped.
    told_dropping: bool,
    readers: Vec<tokio::sync::mpsc::Sender<LogMsgProto>>,
    /// Messages a reader may be behind ([`READER_QUEUE`]).
    queue: usize,
    stats: HistoryStats,
}

struct Recent {
    store: StoreId,
    chunk: Chunk,
    proto: LogMsgProto,
    bytes: u64,
    at: Instant,
}

/// What the history costs, for benchmarks and the end-of-run line.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct HistoryStats {
    /// Bytes the history holds now (everything a late joiner is sent).
    pub bytes: u64,
    /// Temporal chunks held now.
    pub chunks: u64,
    /// Live messages sent to readers so far.
    pub sent: u64,
    /// Readers disconnected for falling too far behind.
    pub readers_dropped: u64,
    /// Temporal bytes dropped for the limit.
    pub bytes_dropped: u64,
}

impl State {
    fn new(limit: MemoryLimit, queue: usize) -> Self {
        Self {
            persistent: Vec::new(),
            statics: Vec::new(),
            merged: VecDeque::new(),
            merged_front_seq: 0,
            growing: HashMap::new(),
            recent: Vec::new(),
            recent_sim_time: None,
            temporal_bytes: 0,
            statics_bytes: 0,
            limit,
            told_dropping: false,
            readers: Vec::new(),
            queue,
            stats: HistoryStats::default(),
        }
    }

    /// Keeps `msg` (sent at `now`) for late joiners and hands it to every reader.
    fn add(&mut self, msg: LogMsg, now: Instant) -> Result<(), String> {
        let proto: LogMsgProto = msg
            .to_transport(Compression::LZ4)
            .map_err(|e| e.to_string())?
            .into();
        self.broadcast(&proto);
        let proto = right_sized(proto);
        let bytes = proto.total_size_bytes();
        match msg {
            LogMsg::ArrowMsg(store, arrow) if store.kind() == StoreKind::Recording => {
                let chunk = Chunk::from_arrow_msg(&arrow).map_err(|e| e.to_string())?;
                if chunk.is_static() {
                    self.statics_bytes += bytes;
                    self.statics.push(proto);
                } else {
                    self.temporal_bytes += bytes;
                    self.widen_recent_sim_time(&chunk);
                    self.recent.push(Recent {
                        store,
                        chunk,
                        proto,
                        bytes,
                        at: now,
                    });
                }
            }
            // Store infos, blueprint chunks, activation commands.
            _ => self.persistent.push(proto),
        }
        let old_enough = self
            .recent
            .first()
            .is_some_and(|r| now.duration_since(r.at) >= COMPACT_AFTER);
        let long_enough = self.recent_sim_time.is_some_and(|(first, last)| {
            Duration::from_nanos(last.saturating_sub(first).max(0) as u64) >= COMPACT_AFTER
        });
        if old_enough || long_enough {
            self.merge_recent()?;
        }
        self.keep_within_limit();
        Ok(())
    }

    fn broadcast(&mut self, proto: &LogMsgProto) {
        let before = self.readers.len();
        let mut stalled = 0;
        self.readers
            .retain(|reader| match reader.try_send(proto.clone()) {
                Ok(()) => true,
                Err(tokio::sync::mpsc::error::TrySendError::Full(_)) => {
                    stalled += 1;
                    false
                }
                Err(tokio::sync::mpsc::error::TrySendError::Closed(_)) => false,
            });
        self.stats.sent += before as u64;
        if stalled > 0 {
            self.stats.readers_dropped += stalled;
            crate::terminal::say(&format!(
                "odolab: {stalled} viewer(s) fell {} messages behind the lesson and were \
                 disconnected (the others did not wait); reloading the page brings the lesson \
                 back from its start",
                self.queue
            ));
        }
    }

    fn widen_recent_sim_time(&mut self, chunk: &Chunk) {
        let Some(times) = chunk
            .timelines()
            .get(&TimelineName::from(TIMELINE_SIM_TIME))
        else {
            return;
        };
        let range = times.time_range();
        let (min, max) = (range.min().as_i64(), range.max().as_i64());
        self.recent_sim_time = Some(match self.recent_sim_time {
            Some((first, last)) => (first.min(min), last.max(max)),
            None => (min, max),
        });
    }

    /// Merges the recent live chunks into one chunk per entity (in the order the entities
    /// first appeared), as a file is written.
    fn merge_recent(&mut self) -> Result<(), String> {
        self.recent_sim_time = None;
        let recent = std::mem::take(&mut self.recent);
        self.temporal_bytes -= recent.iter().map(|r| r.bytes).sum::<u64>();
        for (store, chunk) in merged_by_entity(recent.into_iter().map(|r| (r.store, r.chunk))) {
            self.keep_merged(store, chunk)?;
        }
        Ok(())
    }

    /// The live chunks not merged yet, merged for one joiner (the history keeps them as they
    /// are until their merge): at 1× that is up to [`COMPACT_AFTER`] of lesson, over a thousand
    /// small chunks a slow viewer would take a minute or more to take in, against a few dozen.
    /// Should a merge fail, the chunks as they were sent.
    fn recent_for_joiner(&self) -> Vec<LogMsgProto> {
        let recent = self
            .recent
            .iter()
            .map(|r| (r.store.clone(), r.chunk.clone()));
        merged_by_entity(recent)
            .iter()
            .map(|(store, chunk)| encode(store, chunk).map(|(proto, _)| proto))
            .collect::<Result<_, _>>()
            .unwrap_or_else(|_| self.recent.iter().map(|r| r.proto.clone()).collect())
    }

    /// Adds a merged chunk to the history: into its entity's newest merged chunk while that one
    /// stays within the viewer's own chunk size (a 30-minute lesson is then a few chunks per
    /// entity, not one per [`COMPACT_AFTER`]: the viewer's cost of taking in a history is mostly
    /// per chunk), else as a chunk of its own.
    fn keep_merged(&mut self, store: StoreId, chunk: Chunk) -> Result<(), String> {
        let key = (store.clone(), chunk.entity_path().clone());
        if let Some((seq, newest)) = self.growing.remove(&key) {
            let grown = (newest.num_rows() + chunk.num_rows() <= VIEWER_CHUNK_MAX_ROWS
                && newest.concatenable(&chunk))
            .then(|| Chunk::concat_and_sort(&newest, &chunk).ok())
            .flatten()
            .filter(|grown| grown.heap_size_bytes() <= VIEWER_CHUNK_MAX_BYTES);
            if let Some(grown) = grown {
                let (proto, bytes) = encode(&store, &grown)?;
                let slot = &mut self.merged[(seq - self.merged_front_seq) as usize];
                self.temporal_bytes = self.temporal_bytes - slot.1 + bytes;
                *slot = (proto, bytes);
                self.growing.insert(key, (seq, grown));
                return Ok(());
            }
        }
        let (proto, bytes) = encode(&store, &chunk)?;
        self.temporal_bytes += bytes;
        let seq = self.merged_front_seq + self.merged.len() as u64;
        self.merged.push_back((proto, bytes));
        if chunk.num_rows() < VIEWER_CHUNK_MAX_ROWS {
            self.growing.insert(key, (seq, chunk));
        }
        Ok(())
    }

    /// Drops the oldest merged steps while the history is over its limit (the teacher is told
    /// the first time: students who join from then on miss the lesson's start).
    fn keep_within_limit(&mut self) {
        let limit = self.limit.as_bytes();
        while self.statics_bytes + self.temporal_bytes > limit {
            let bytes = match self.merged.pop_front() {
                Some((_, bytes)) => {
                    self.merged_front_seq += 1;
                    let front = self.merged_front_seq;
                    self.growing.retain(|_, (seq, _)| *seq >= front);
                    bytes
                }
                // A limit smaller than the chunks waiting to be merged: those go too.
                None if !self.recent.is_empty() => self.recent.remove(0).bytes,
                None => break,
            };
            self.temporal_bytes -= bytes;
            self.stats.bytes_dropped += bytes;
            if !self.told_dropping {
                self.told_dropping = true;
                crate::terminal::say(&format!(
                    "odolab: the lesson's history reached --web-history {}: students who join \
                     from now on see the lesson from some minutes ago, not from its start (a \
                     larger --web-history keeps more)",
                    format_bytes(limit)
                ));
            }
        }
    }

    /// Everything a new reader is sent first, and its queue for what follows.
    fn join(&mut self) -> (Vec<LogMsgProto>, tokio::sync::mpsc::Receiver<LogMsgProto>) {
        let history = self
            .persistent
            .iter()
            .chain(&self.statics)
            .chain(self.merged.iter().map(|(m, _)| m))
            .cloned()
            .chain(self.recent_for_joiner())
            .collect();
        let (tx, rx) = tokio::sync::mpsc::channel(self.queue);
        self.readers.push(tx);
        (history, rx)
    }

    fn stats(&self) -> HistoryStats {
        HistoryStats {
            bytes: self.statics_bytes
                + self.temporal_bytes
                + self
                    .persistent
                    .iter()
                    .map(|m| m.total_size_bytes())
                    .sum::<u64>(),
            chunks: (self.merged.len() + self.recent.len()) as u64,
            ..self.stats
        }
    }
}

/// The message with its payload in a buffer of its own size. rerun's LZ4 step returns the
/// compressed bytes in a buffer as large as the uncompressed chunk (`lz4_flex::block::compress`
/// allocates the worst case and truncates), so a kept message would hold several times the
/// memory it counts; this is where most of rerun's own server's memory goes.
fn right_sized(mut proto: LogMsgProto) -> LogMsgProto {
    use re_protos::log_msg::v1alpha1::log_msg::Msg;
    if let Some(Msg::ArrowMsg(arrow)) = &mut proto.msg {
        arrow.payload = bytes::Bytes::copy_from_slice(&arrow.payload);
    }
    proto
}

/// Chunks merged entity by entity (see [`concatenate`]), in the order the entities first appear.
fn merged_by_entity(chunks: impl IntoIterator<Item = (StoreId, Chunk)>) -> Vec<(StoreId, Chunk)> {
    let mut groups: Vec<(StoreId, EntityPath, Vec<Chunk>)> = Vec::new();
    for (store, chunk) in chunks {
        let entity = chunk.entity_path().clone();
        match groups
            .iter_mut()
            .find(|(s, path, _)| *s == store && *path == entity)
        {
            Some((_, _, group)) => group.push(chunk),
            None => groups.push((store, entity, vec![chunk])),
        }
    }
    groups
        .into_iter()
        .flat_map(|(store, _, chunks)| {
            concatenate(chunks)
                .into_iter()
                .map(move |chunk| (store.clone(), chunk))
        })
        .collect()
}

/// Chunks of one entity, merged where rerun can (same timelines and datatypes), in order:
/// neighbours pairwise, round after round, so each row is copied about log2(n) times rather
/// than n/2.
fn concatenate(chunks: Vec<Chunk>) -> Vec<Chunk> {
    let mut level = chunks;
    loop {
        let before = level.len();
        let mut next = Vec::with_capacity(before / 2 + 1);
        let mut pairs = level.into_iter();
        while let Some(a) = pairs.next() {
            match pairs.next() {
                Some(b) => match a
                    .concatenable(&b)
                    .then(|| Chunk::concat_and_sort(&a, &b).ok())
                    .flatten()
                {
                    Some(merged) => next.push(merged),
                    None => next.extend([a, b]),
                },
                None => next.push(a),
            }
        }
        if next.len() <= 1 || next.len() == before {
            return next;
        }
        level = next;
    }
}

/// A chunk as a message for the history, in a buffer of its own size.
fn encode(store: &StoreId, chunk: &Chunk) -> Result<(LogMsgProto, u64), String> {
    let arrow = chunk.to_arrow_msg().map_err(|e| e.to_string())?;
    let proto: LogMsgProto = LogMsg::ArrowMsg(store.clone(), arrow)
        .to_transport(Compression::LZ4)
        .map_err(|e| e.to_string())?
        .into();
    let proto = right_sized(proto);
    let bytes = proto.total_size_bytes();
    Ok((proto, bytes))
}

/// "512 MB" / "1.5 GB".
pub fn format_bytes(bytes: u64) -> String {
    if bytes == u64::MAX {
        "unlimited".into()
    } else if bytes >= 1_000_000_000 {
        format!("{:.1} GB", bytes as f64 / 1e9)
    } else {
        format!("{:.0} MB", bytes as f64 / 1e6)
    }
}

type Shared = Arc<Mutex<State>>;

fn lock(shared: &Shared) -> MutexGuard<'_, State> {
    // A panic while holding the lock leaves the history as it was: keep serving it.
    shared.lock().unwrap_or_else(|p| p.into_inner())
}

/// The sink the live recording stream writes into; serves the class while it lives.
pub struct LessonServer {
    shared: Shared,
    /// To the thread that encodes, keeps and hands out what the run logs: rerun's batcher
    /// thread, which calls `send`, must never wait for that (the run would slow down).
    work: Option<crossbeam_channel::Sender<Work>>,
    worker: Option<std::thread::JoinHandle<()>>,
    stop: tokio::sync::watch::Sender<bool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

enum Work {
    Message(LogMsg, Instant),
    /// Answered once everything sent before it is in the history and the readers' queues.
    Flush(crossbeam_channel::Sender<()>),
}

/// A handle on the history's figures that outlives the sink's move into the recording stream.
#[derive(Clone)]
pub struct HistoryProbe(Shared);

impl HistoryProbe {
    pub fn stats(&self) -> HistoryStats {
        lock(&self.0).stats()
    }
}

impl LessonServer {
    /// Listens on `addr` (bound now: a busy port is an error here, not a page without data);
    /// `origins`: the web pages allowed to read the stream besides rerun's defaults (CORS).
    pub fn start(
        addr: SocketAddr,
        limit: MemoryLimit,
        origins: Vec<String>,
    ) -> std::io::Result<Self> {
        let listener = std::net::TcpListener::bind(addr)?;
        listener.set_nonblocking(true)?;
        let shared: Shared = Arc::new(Mutex::new(State::new(limit, READER_QUEUE)));
        let (stop, stopped) = tokio::sync::watch::channel(false);
        let taken = Arc::new(AtomicU64::new(0));
        let service = Service {
            shared: shared.clone(),
            taken: taken.clone(),
        };
        let thread = std::thread::Builder::new()
            .name("odolab_lesson_server".into())
            .spawn(move || serve(listener, service, origins, stopped, taken))?;
        let (work, todo) = crossbeam_channel::unbounded();
        let state = shared.clone();
        let worker = std::thread::Builder::new()
            .name("odolab_lesson_history".into())
            .spawn(move || {
                for item in todo {
                    match item {
                        Work::Message(msg, at) => {
                            if let Err(e) = lock(&state).add(msg, at) {
                                crate::terminal::say(&format!(
                                    "odolab: a message could not be prepared for the live \
                                     viewers: {e}"
                                ));
                            }
                        }
                        Work::Flush(done) => {
                            let _ = done.send(());
                        }
                    }
                }
            })?;
        Ok(Self {
            shared,
            work: Some(work),
            worker: Some(worker),
            stop,
            thread: Some(thread),
        })
    }

    pub fn probe(&self) -> HistoryProbe {
        HistoryProbe(self.shared.clone())
    }
}

/// Runs the gRPC server until told to stop, then lets readers drain their queues for a while.
fn serve(
    listener: std::net::TcpListener,
    service: Service,
    origins: Vec<String>,
    stopped: tokio::sync::watch::Receiver<bool>,
    taken: Arc<AtomicU64>,
) {
    let runtime = match tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            crate::terminal::say(&format!("odolab: the lesson stream cannot start: {e}"));
            return;
        }
    };
    runtime.block_on(async move {
        let listener = match tokio::net::TcpListener::from_std(listener) {
            Ok(l) => l,
            Err(e) => {
                crate::terminal::say(&format!("odolab: the lesson stream cannot listen: {e}"));
                return;
            }
        };
        let incoming =
            tonic::transport::server::TcpIncoming::from(listener).with_nodelay(Some(true));
        let wait_stop = |mut rx: tokio::sync::watch::Receiver<bool>| async move {
            let _ = rx.wait_for(|stop| *stop).await;
        };
        let server = tonic::transport::Server::builder()
            // grpc-web (the browsers) comes over HTTP/1.1.
            .accept_http1(true)
            .http2_keepalive_interval(Some(KEEPALIVE_INTERVAL))
            .http2_keepalive_timeout(Some(KEEPALIVE_TIMEOUT))
            .layer(re_grpc_server::cors_layer(&origins))
            .layer(tonic_web::GrpcWebLayer::new())
            .add_service(
                MessageProxyServiceServer::new(service)
                    .max_encoding_message_size(re_grpc_server::MAX_ENCODING_MESSAGE_SIZE)
                    .max_decoding_message_size(re_grpc_server::MAX_DECODING_MESSAGE_SIZE),
            )
            .serve_with_incoming_shutdown(incoming, wait_stop(stopped.clone()));
        let mut server = tokio::spawn(server);
        wait_stop(stopped).await;
        // Served to the end, or readers still busy after the grace, or nobody taking anything
        // for GOODBYE_IDLE: stop anyway.
        let deadline = tokio::time::Instant::now() + GOODBYE_GRACE;
        let (mut seen, mut since) = (taken.load(Ordering::Relaxed), tokio::time::Instant::now());
        loop {
            match tokio::time::timeout(Duration::from_millis(250), &mut server).await {
                Ok(Ok(Err(e))) => {
                    crate::terminal::say(&format!("odolab: the lesson stream stopped: {e}"));
                    break;
                }
                Ok(_) => break,
                Err(_) => {}
            }
            let now = tokio::time::Instant::now();
            let count = taken.load(Ordering::Relaxed);
            if count != seen {
                (seen, since) = (count, now);
            }
            if now >= deadline || now.duration_since(since) >= GOODBYE_IDLE {
                server.abort();
                break;
            }
        }
    });
}

impl LogSink for LessonServer {
    fn send(&self, msg: LogMsg) {
        if let Some(work) = &self.work {
            let _ = work.send(Work::Message(msg, Instant::now()));
        }
    }

    /// Waits until everything sent so far is in the history and the readers' queues.
    fn flush_blocking(&self, timeout: Duration) -> Result<(), SinkFlushError> {
        let (done, flushed) = crossbeam_channel::bounded(1);
        let Some(work) = &self.work else {
            return Ok(());
        };
        work.send(Work::Flush(done))
            .map_err(|_| SinkFlushError::failed("the lesson stream's worker stopped"))?;
        match flushed.recv_timeout(timeout) {
            Ok(()) => Ok(()),
            Err(crossbeam_channel::RecvTimeoutError::Timeout) => Err(SinkFlushError::Timeout),
            Err(_) => Err(SinkFlushError::failed("the lesson stream's worker stopped")),
        }
    }
}

impl Drop for LessonServer {
    fn drop(&mut self) {
        // Everything sent is handed out first.
        drop(self.work.take());
        if let Some(worker) = self.worker.take() {
            let _ = worker.join();
        }
        // Readers get what is queued for them, then their stream ends (a `--save` reader closes
        // its file); the server waits for that at most GOODBYE_GRACE.
        lock(&self.shared).readers.clear();
        let _ = self.stop.send(true);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

#[derive(Clone)]
struct Service {
    shared: Shared,
    /// Messages the readers have taken so far (how the farewell knows anyone still reads).
    taken: Arc<AtomicU64>,
}

type Stream<T> = Pin<Box<dyn tokio_stream::Stream<Item = Result<T, tonic::Status>> + Send>>;

fn read_only() -> tonic::Status {
    tonic::Status::permission_denied("this is odolab's lesson stream: it can be read, not written")
}

#[tonic::async_trait]
impl MessageProxyService for Service {
    async fn write_messages(
        &self,
        _: tonic::Request<tonic::Streaming<WriteMessagesRequest>>,
    ) -> Result<tonic::Response<WriteMessagesResponse>, tonic::Status> {
        Err(read_only())
    }

    type ReadMessagesStream = Stream<ReadMessagesResponse>;

    async fn read_messages(
        &self,
        _: tonic::Request<ReadMessagesRequest>,
    ) -> Result<tonic::Response<Self::ReadMessagesStream>, tonic::Status> {
        let (history, queue) = lock(&self.shared).join();
        let taken = self.taken.clone();
        let response = move |m| {
            taken.fetch_add(1, Ordering::Relaxed);
            Ok(ReadMessagesResponse { log_msg: Some(m) })
        };
        let stream = tokio_stream::iter(history)
            .chain(tokio_stream::wrappers::ReceiverStream::new(queue))
            .map(response);
        Ok(tonic::Response::new(Box::pin(stream)))
    }

    async fn write_table(
        &self,
        _: tonic::Request<WriteTableRequest>,
    ) -> Result<tonic::Response<WriteTableResponse>, tonic::Status> {
        Err(read_only())
    }

    type ReadTablesStream = Stream<ReadTablesResponse>;

    /// The lesson has no tables: the stream ends at once.
    async fn read_tables(
        &self,
        _: tonic::Request<ReadTablesRequest>,
    ) -> Result<tonic::Response<Self::ReadTablesStream>, tonic::Status> {
        Ok(tonic::Response::new(Box::pin(tokio_stream::empty())))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rerun::external::re_log_types::{SetStoreInfo, StoreInfo, StoreSource};
    use rerun::log::RowId;
    use rerun::{Scalars, TimePoint, Timeline};

    fn store() -> StoreId {
        StoreId::random(StoreKind::Recording, "odolab-test")
    }

    /// Simulated time per step in these tests: four steps per 100 ms tick is a lesson at 1×.
    const STEP_NANOS: i64 = 25_000_000;

    /// One live chunk of `entity` with the rows of `steps`, as the batcher sends one.
    fn rows(store: &StoreId, entity: &str, steps: std::ops::Range<i64>) -> (LogMsg, Vec<RowId>) {
        let mut builder = Chunk::builder(entity);
        let mut ids = Vec::new();
        for k in steps {
            let id = RowId::new();
            ids.push(id);
            let when = TimePoint::from([
                (Timeline::new_sequence("step"), k),
                (Timeline::new_duration("sim_time"), k * STEP_NANOS),
            ]);
            builder = builder.with_archetype(id, when, &Scalars::single(k as f64 * 0.5));
        }
        let chunk = builder.build().unwrap();
        (
            LogMsg::ArrowMsg(store.clone(), chunk.to_arrow_msg().unwrap()),
            ids,
        )
    }

    /// Ticks of `per_tick` rows of `plots/a`, one every 100 ms from `t0`, as the batcher sends
    /// them; notes every row in `sent` and hands `after` the state after each tick.
    fn ticks(
        state: &mut State,
        store: &StoreId,
        ticks: std::ops::Range<i64>,
        per_tick: i64,
        t0: Instant,
        sent: &mut Vec<(String, RowId)>,
        mut after: impl FnMut(i64, &State),
    ) {
        for tick in ticks {
            let (msg, ids) = rows(store, "plots/a", tick * per_tick..(tick + 1) * per_tick);
            sent.extend(ids.into_iter().map(|id| ("/plots/a".to_owned(), id)));
            let at = t0 + Duration::from_millis(100 * tick as u64);
            state.add(msg, at).unwrap();
            after(tick, state);
        }
    }

    /// Ticks of 4 rows for each of `plots/a` and `world/b`, one every 100 ms from `t0`, as the
    /// batcher sends them; notes every row in `sent`; the bytes of the chunks as sent.
    fn two_entity_ticks(
        state: &mut State,
        store: &StoreId,
        ticks: std::ops::Range<i64>,
        t0: Instant,
        sent: &mut Vec<(String, RowId)>,
    ) -> u64 {
        let mut bytes = 0;
        for tick in ticks {
            for entity in ["plots/a", "world/b"] {
                let (msg, ids) = rows(store, entity, tick * 4..tick * 4 + 4);
                let proto: LogMsgProto = msg.to_transport(Compression::LZ4).unwrap().into();
                bytes += proto.total_size_bytes();
                sent.extend(ids.into_iter().map(|id| (format!("/{entity}"), id)));
                state
                    .add(msg, t0 + Duration::from_millis(100 * tick as u64))
                    .unwrap();
            }
        }
        bytes
    }

    /// An unlimited history whose store has announced itself at `t0`: (state, store, t0).
    fn started() -> (State, StoreId, Instant) {
        let mut state = State::new(MemoryLimit::UNLIMITED, 100_000);
        let store = store();
        let t0 = Instant::now();
        state.add(store_info(&store), t0).unwrap();
        (state, store, t0)
    }

    fn store_info(store: &StoreId) -> LogMsg {
        LogMsg::SetStoreInfo(SetStoreInfo {
            row_id: *RowId::new(),
            info: StoreInfo::new(store.clone(), StoreSource::Unknown),
        })
    }

    /// (entity, step, value, row id) of every temporal row in `msgs`, and how many chunks.
    fn decode(msgs: &[LogMsgProto]) -> (Vec<(String, RowId)>, usize) {
        use rerun::external::re_log_encoding::ToApplication as _;
        let mut app_ids = rerun::external::re_log_encoding::CachingApplicationIdInjector::default();
        let mut out = Vec::new();
        let mut chunks = 0;
        for m in msgs {
            if let LogMsg::ArrowMsg(_, arrow) = m.to_application((&mut app_ids, None)).unwrap() {
                let chunk = Chunk::from_arrow_msg(&arrow).unwrap();
                if !chunk.is_static() {
                    chunks += 1;
                    out.extend(
                        chunk
                            .row_ids()
                            .map(|id| (chunk.entity_path().to_string(), id)),
                    );
                }
            }
        }
        out.sort_by_key(|(_, id)| *id);
        (out, chunks)
    }

    #[test]
    fn late_joiners_get_every_row_once_in_a_few_merged_chunks_of_far_fewer_bytes() {
        let (mut state, store, t0) = started();
        let mut sent = Vec::new();
        // 200 ticks: 20 s of lesson.
        let small_bytes = two_entity_ticks(&mut state, &store, 0..200, t0, &mut sent);
        // The first tick is 19.9 s old: not merged yet; one tick later it is.
        assert_eq!(state.merged.len(), 0);
        let (msg, ids) = rows(&store, "plots/a", 800..804);
        sent.extend(ids.into_iter().map(|id| ("/plots/a".to_owned(), id)));
        state.add(msg, t0 + COMPACT_AFTER).unwrap();
        assert_eq!(state.merged.len(), 2, "one chunk per entity");
        assert!(state.recent.is_empty());
        let (history, _queue) = state.join();
        sent.sort_by_key(|(_, id)| *id);
        let (got, chunks) = decode(&history);
        assert_eq!(got, sent, "every row, once, on its own entity");
        assert_eq!(chunks, 2);
        let merged_bytes: u64 = state.merged.iter().map(|(_, b)| b).sum();
        assert!(
            merged_bytes * 5 < small_bytes,
            "merged {merged_bytes} B against {small_bytes} B as sent"
        );
        assert_eq!(state.stats().chunks, 2);
    }

    #[test]
    fn a_joiner_gets_the_live_chunks_not_merged_yet_as_one_chunk_per_entity() {
        let (mut state, store, t0) = started();
        let mut sent = Vec::new();
        // 100 ticks: 10 s of lesson, not merged yet.
        two_entity_ticks(&mut state, &store, 0..100, t0, &mut sent);
        assert_eq!((state.merged.len(), state.recent.len()), (0, 200));
        let (history, _queue) = state.join();
        sent.sort_by_key(|(_, id)| *id);
        let (got, chunks) = decode(&history);
        assert_eq!(got, sent, "every row, once, on its own entity");
        assert_eq!(chunks, 2, "one chunk per entity for the joiner");
        // The history itself is unchanged: the chunks are merged when their time comes.
        assert_eq!((state.merged.len(), state.recent.len()), (0, 200));
    }

    #[test]
    fn at_speed_16_live_chunks_are_merged_once_they_span_20_s_of_lesson_not_20_s_of_wall() {
        let (mut state, store, t0) = started();
        let mut sent = Vec::new();
        // 64 rows per 100 ms tick: 1.6 s of lesson per tick, 16× real time.
        let mut merged_at_tick = None;
        ticks(
            &mut state,
            &store,
            0..20,
            64,
            t0,
            &mut sent,
            |tick, state| {
                if merged_at_tick.is_none() && !state.merged.is_empty() {
                    merged_at_tick = Some(tick);
                }
            },
        );
        // Ticks 0..=12 end at step 831: sim time 0 to 20.775 s, the first span of 20 s or more
        // (12 ticks end at 19.175 s), reached 1.2 s of wall time in.
        assert_eq!(merged_at_tick, Some(12));
        assert_eq!(
            state.recent.len(),
            7,
            "ticks 13..20 wait for the next merge"
        );
        let (history, _queue) = state.join();
        sent.sort_by_key(|(_, id)| *id);
        let (got, chunks) = decode(&history);
        assert_eq!(got, sent, "every row, once");
        assert_eq!(
            chunks,
            1 + 1,
            "the merged chunk, and the 7 waiting ticks as one"
        );
    }

    #[test]
    fn merged_chunks_grow_into_each_other_up_to_the_viewers_chunk_size() {
        let mut state = State::new(MemoryLimit::UNLIMITED, 100_000);
        let store = store();
        let t0 = Instant::now();
        let mut sent = Vec::new();
        // A 1× lesson of 400 s: 4000 ticks of 4 rows, 100 ms apart.
        ticks(&mut state, &store, 0..4000, 4, t0, &mut sent, |_, _| {});
        // Each merge takes 201 ticks (804 rows: the tick that makes them span 20 s comes along),
        // at ticks 200, 401, … 3818: 19 merges. Five make 4020 rows; a sixth would be 4824,
        // more than the viewer's 4096.
        assert_eq!(state.recent.len(), 3999 - 3818);
        let sizes: Vec<usize> = state
            .merged
            .iter()
            .map(|(m, _)| decode(std::slice::from_ref(m)).0.len())
            .collect();
        assert_eq!(sizes, [4020, 4020, 4020, 3216], "rows per merged chunk");
        let (history, _queue) = state.join();
        sent.sort_by_key(|(_, id)| *id);
        let (got, chunks) = decode(&history);
        assert_eq!(got, sent, "every row, once");
        assert_eq!(
            chunks,
            4 + 1,
            "the merged chunks, and the 181 waiting ticks as one"
        );
        let bytes: u64 = state.merged.iter().map(|(_, b)| b).sum::<u64>()
            + state.recent.iter().map(|r| r.bytes).sum::<u64>();
        assert_eq!(
            state.temporal_bytes, bytes,
            "the count of bytes follows the growth"
        );
    }

    #[test]
    fn a_reader_that_stops_reading_is_let_go_and_the_others_get_everything() {
        let mut state = State::new(MemoryLimit::UNLIMITED, 50);
        let store = store();
        let now = Instant::now();
        let (_history, mut reading) = state.join();
        let (_history, stalled) = state.join();
        let mut received = 0;
        for k in 0..200 {
            state.add(rows(&store, "plots/a", k..k + 1).0, now).unwrap();
            while reading.try_recv().is_ok() {
                received += 1;
            }
        }
        assert_eq!(received, 200, "the reader that reads gets every message");
        assert_eq!(state.readers.len(), 1, "the stalled reader was let go");
        assert_eq!(state.stats.readers_dropped, 1);
        // What it had queued is still its to read; then its stream ends.
        let mut stalled = stalled;
        let mut queued = 0;
        while stalled.try_recv().is_ok() {
            queued += 1;
        }
        assert_eq!(queued, 50);
        assert!(matches!(
            stalled.try_recv(),
            Err(tokio::sync::mpsc::error::TryRecvError::Disconnected)
        ));
    }

    #[test]
    fn over_its_limit_the_history_drops_the_oldest_steps_and_keeps_store_info_and_statics() {
        let mut state = State::new(MemoryLimit::from_bytes(20_000), 100_000);
        let store = store();
        let t0 = Instant::now();
        state.add(store_info(&store), t0).unwrap();
        for k in 0..2000 {
            let at = t0 + Duration::from_millis(50 * k as u64);
            state.add(rows(&store, "plots/a", k..k + 1).0, at).unwrap();
        }
        assert!(state.told_dropping);
        assert!(state.stats().bytes_dropped > 0);
        assert!(state.statics_bytes + state.temporal_bytes <= 20_000);
        let (history, _) = state.join();
        let (got, _) = decode(&history);
        assert!(!got.is_empty() && got.len() < 2000);
        // The newest rows are kept, the oldest went.
        assert_eq!(state.persistent.len(), 1, "the store info stays");
    }
}
