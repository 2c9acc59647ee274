//! Where a run goes: a saved `.rrd`, a spawned native viewer, a running viewer, the bundled web
//! viewer — any combination. Builds the recording streams; logging is `sink.rs`'s job.
//!
//! The file and the live viewers get separate streams of the same recording: the file is written
//! in big column chunks (lean on disk, flat memory), the live stream row by row with a short
//! flush tick (smooth in the viewer), and a live viewer that stalls or goes away never touches
//! the file.

use crate::error::bad_input;
use rerun::sink::LogSink;
use rerun::{RecordingStream, RecordingStreamBuilder};
use std::net::{IpAddr, Ipv4Addr, SocketAddr, TcpStream};
use std::path::PathBuf;
use std::time::Duration;

/// The viewer version odolab streams for: an `.rrd` opens reliably only in the same (or the next)
/// viewer version.
pub const RERUN_VERSION: &str = "0.36.3";
/// How to get the matching viewer.
pub const VIEWER_INSTALL: &str = "pip install rerun-sdk==0.36.3";

/// Live rows are grouped into chunks this often: a step reaches the viewers within this (plus
/// the network), and the viewers get a chunk per entity this often. Why 400 ms and not less: a
/// web viewer takes in messages for at most 10 ms a frame, so a browser without a GPU (a frame a
/// second) takes in more of the lesson the fewer chunks each entity sends; at 200 ms odolab's
/// stream came in at 0.37–0.53 of a minimal stream's rate, at 400 ms at 0.69–0.88, and a step
/// still arrives within the 0.5 s delivery budget (docs/src/reference/benchmarks.md). The history
/// kept for late joiners does not depend on it (`lesson_server` merges the chunks).
pub const LIVE_FLUSH_TICK: Duration = Duration::from_millis(400);

/// The history `--web` keeps for students who join late, by default: a three-hour lesson at the
/// rate `bench/live-memory.sh` measures, with room to spare.
pub const WEB_HISTORY_DEFAULT_BYTES: u64 = 512_000_000;

/// Keeps the web viewer's HTTP server alive (rerun does not export its type by name).
pub type WebServerGuard = Box<dyn std::any::Any + Send>;

/// What the user asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputOptions {
    pub save: Option<PathBuf>,
    pub spawn: bool,
    pub connect: Option<String>,
    pub web: bool,
    pub bind: IpAddr,
    pub web_port: u16,
    pub grpc_port: u16,
    pub viewer_port: u16,
    /// Steps per `.rrd` chunk (see `sink::FILE_CHUNK_STEPS`).
    pub file_chunk_steps: usize,
    /// The tab the layout opens on (0-based), in the viewers and in the saved file.
    pub tab: usize,
    /// How much history `--web` keeps for late joiners (`--web-history`).
    pub web_history: rerun::MemoryLimit,
}

impl Default for OutputOptions {
    fn default() -> Self {
        Self {
            save: None,
            spawn: false,
            connect: None,
            web: false,
            bind: IpAddr::V4(Ipv4Addr::LOCALHOST),
            web_port: 9090,
            grpc_port: 9877,
            viewer_port: 9876,
            file_chunk_steps: super::sink::FILE_CHUNK_STEPS,
            tab: 0,
            web_history: rerun::MemoryLimit::from_bytes(WEB_HISTORY_DEFAULT_BYTES),
        }
    }
}

impl OutputOptions {
    pub fn has_live_sink(&self) -> bool {
        self.spawn || self.connect.is_some() || self.web
    }
}

/// The streams of one run.
pub struct Outputs {
    pub live: Option<RecordingStream>,
    pub file_chunk_steps: usize,
    /// The tab the layout opens on (0-based).
    pub tab: usize,
    pub file: Option<(RecordingStream, PathBuf)>,
    /// The web viewer's HTTP server; serves while this lives.
    pub web_server: Option<WebServerGuard>,
    /// The figures of the history `--web` keeps for late joiners.
    pub web_history: Option<super::lesson_server::HistoryProbe>,
    /// Lines to tell the user (URLs, where the file goes).
    pub notices: Vec<String>,
}

/// Opens every output the options ask for, for application `app_id`
/// ([`super::paths::APP_ID`] for runs, [`super::paths::CALIBRATION_APP_ID`] for `calibrate`);
/// `recording_name` is shown in the viewer.
pub fn open(
    options: &OutputOptions,
    app_id: &'static str,
    recording_name: &str,
) -> anyhow::Result<Outputs> {
    let recording_id = uuid::Uuid::new_v4().to_string();
    let builder = || {
        RecordingStreamBuilder::new(app_id)
            .recording_id(recording_id.clone())
            .recording_name(recording_name)
            // A chosen recording id turns the properties (name, start time) off: keep them.
            .send_properties(true)
    };
    let mut notices = Vec::new();

    let file = match &options.save {
        Some(path) => {
            let rec = builder()
                .save(path)
                .map_err(|e| bad_input(format!("--save {}: {e}", path.display())))?;
            quiet_timelines(&rec);
            Some((rec, path.clone()))
        }
        None => None,
    };

    let mut sinks: Vec<Box<dyn LogSink>> = Vec::new();
    let mut web_server = None;
    let mut web_history = None;
    if options.spawn {
        sinks.push(Box::new(spawn_viewer(options.viewer_port)?));
        notices.push(format!(
            "streaming to a native Rerun viewer on port {}",
            options.viewer_port
        ));
    }
    if let Some(url) = &options.connect {
        sinks.push(Box::new(connect_viewer(url)?));
        notices.push(format!("streaming to the Rerun viewer at {url}"));
    }
    if options.web {
        let (sink, server, url) = serve_web(options)?;
        web_history = Some(sink.probe());
        sinks.push(Box::new(sink));
        web_server = Some(server);
        notices.push(format!("web viewer: open {url}"));
        // The line to put on a slide for the class (the viewer needs the whole URL: the bare
        // page opens without the stream).
        notices.push(format!("for the class: {url}   (zoom: Ctrl + / Ctrl −)"));
        notices.push(history_notice(options.web_history));
    }
    let live = if sinks.is_empty() {
        None
    } else {
        let rec = builder()
            .batcher_config(rerun::log::ChunkBatcherConfig {
                flush_tick: LIVE_FLUSH_TICK,
                ..rerun::log::ChunkBatcherConfig::LOW_LATENCY
            })
            .set_sinks(sinks)?;
        quiet_timelines(&rec);
        Some(rec)
    };
    Ok(Outputs {
        live,
        file_chunk_steps: options.file_chunk_steps,
        tab: options.tab,
        file,
        web_server,
        web_history,
        notices,
    })
}

/// What `--web` keeps for late joiners, in hours of lesson.
fn history_notice(limit: rerun::MemoryLimit) -> String {
    use super::lesson_server::format_bytes;
    let bytes = limit.as_bytes();
    if bytes == u64::MAX {
        return "history for late joiners: unlimited (--web-history)".into();
    }
    let hours = bytes as f64 / LIVE_HISTORY_BYTES_PER_HOUR as f64;
    format!(
        "history for late joiners: {} (--web-history), about {hours:.0} h of lesson at 1x; after \
         that they see the latest part only",
        format_bytes(bytes)
    )
}

/// What the history grows by per hour of a 1x lesson (20 Hz), as `bench/live-memory.sh` measured.
pub const LIVE_HISTORY_BYTES_PER_HOUR: u64 = 100_000_000;

/// Only odolab's own timelines (`sim_time`, `step`): no wall-clock log_time/log_tick columns.
fn quiet_timelines(rec: &RecordingStream) {
    rec.set_log_time_enabled(false);
    rec.set_log_tick_enabled(false);
}

/// Starts the native viewer (`rerun` on PATH, bound to 127.0.0.1) and connects to it.
fn spawn_viewer(port: u16) -> anyhow::Result<rerun::sink::GrpcSink> {
    if which("rerun").is_none() {
        return Err(bad_input(format!(
            "--spawn needs the Rerun viewer `rerun` on PATH, and it is not there; install the \
             matching version with `{VIEWER_INSTALL}` (or use --web for the browser viewer)"
        )));
    }
    let opts = rerun::SpawnOptions {
        port,
        // We wait ourselves, to fail with a clear message instead of rerun's debug assertion.
        wait_for_bind: false,
        // The viewer would otherwise listen on every interface.
        extra_args: vec!["--bind".into(), "127.0.0.1".into()],
        ..Default::default()
    };
    let info = rerun::spawn(&opts)
        .map_err(|e| bad_input(format!("--spawn: could not start the Rerun viewer: {e}")))?;
    let url = format!("rerun+http://127.0.0.1:{}/proxy", info.port);
    if !listening("127.0.0.1", info.port, SPAWN_TIMEOUT) {
        return Err(bad_input(format!(
            "--spawn: the Rerun viewer did not come up on port {} within {} s; it needs a \
             display (on a headless machine use --web for the browser viewer, or --save)",
            info.port,
            SPAWN_TIMEOUT.as_secs()
        )));
    }
    connect_viewer(&url)
}

/// How long a spawned viewer may take to start listening.
const SPAWN_TIMEOUT: Duration = Duration::from_secs(10);

/// Whether something accepts TCP connections at host:port, trying until `patience` is spent.
fn listening(host: &str, port: u16, patience: Duration) -> bool {
    let deadline = std::time::Instant::now() + patience;
    loop {
        let addrs =
            std::net::ToSocketAddrs::to_socket_addrs(&(host.trim_matches(['[', ']']), port))
                .map(|a| a.collect::<Vec<_>>())
                .unwrap_or_default();
        if addrs
            .iter()
            .any(|addr| TcpStream::connect_timeout(addr, Duration::from_secs(1)).is_ok())
        {
            return true;
        }
        if std::time::Instant::now() >= deadline {
            return false;
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// Connects to a running viewer after checking that something listens there, so a typo does not
/// leave the run waiting for a viewer that never comes.
fn connect_viewer(url: &str) -> anyhow::Result<rerun::sink::GrpcSink> {
    let uri: rerun::external::re_uri::ProxyUri = url.parse().map_err(|e| {
        bad_input(format!(
            "--connect {url}: not a Rerun proxy URL ({e}); accepted: rerun+http://HOST:PORT/proxy"
        ))
    })?;
    let host = uri.origin.format_host();
    let port = uri.origin.port;
    let reachable =
        std::net::ToSocketAddrs::to_socket_addrs(&(host.trim_matches(['[', ']']), port))
            .ok()
            .into_iter()
            .flatten()
            .any(|addr| TcpStream::connect_timeout(&addr, Duration::from_secs(2)).is_ok());
    if !reachable {
        return Err(bad_input(format!(
            "--connect: no Rerun viewer is listening at {url}; start one with `rerun` (install: \
             `{VIEWER_INSTALL}`), or use --spawn to start it, or --web for the browser viewer"
        )));
    }
    Ok(rerun::sink::GrpcSink::new(uri))
}

/// Serves the stream over gRPC and the bundled web viewer over HTTP; returns the URL to open.
fn serve_web(
    options: &OutputOptions,
) -> anyhow::Result<(super::lesson_server::LessonServer, WebServerGuard, String)> {
    let bind = options.bind;
    // The address a browser should use: the bound one, or this host's loopback for 0.0.0.0.
    let shown: IpAddr = if bind.is_unspecified() {
        IpAddr::V4(Ipv4Addr::LOCALHOST)
    } else {
        bind
    };
    let host = SocketAddr::new(shown, 0).to_string();
    let host = host.trim_end_matches(":0");
    let page_origin = if bind.is_unspecified() {
        format!("http://*:{}", options.web_port)
    } else {
        format!("http://{host}:{}", options.web_port)
    };
    let grpc_url = format!("rerun+http://{host}:{}/proxy", options.grpc_port);
    let sink = super::lesson_server::LessonServer::start(
        SocketAddr::new(bind, options.grpc_port),
        options.web_history,
        // Students' browsers load the page from http://IP:PORT: allow that origin.
        vec![page_origin],
    )
    .map_err(|e| port_error(bind, options.grpc_port, "--grpc-port", &e))?;
    ensure_port_free(bind, options.web_port, "--web-port")?;
    let server = rerun::serve_web_viewer(rerun::web_viewer::WebViewerConfig {
        bind_ip: bind.to_string(),
        web_port: options.web_port.into(),
        connect_to: vec![grpc_url.clone()],
        open_browser: false,
        ..Default::default()
    })
    .map_err(|e| {
        anyhow::anyhow!(
            "could not serve the web viewer on {bind}:{}: {e}",
            options.web_port
        )
    })?;
    let url = format!(
        "http://{host}:{}/?url={}",
        options.web_port,
        grpc_url.replacen("rerun+http", "rerun%2Bhttp", 1)
    );
    Ok((sink, Box::new(server), url))
}

/// Fails with a message naming `flag` when `bind:port` cannot be bound (in use, or not an
/// address of this machine).
fn ensure_port_free(bind: IpAddr, port: u16, flag: &str) -> anyhow::Result<()> {
    match std::net::TcpListener::bind((bind, port)) {
        Ok(_probe) => Ok(()),
        Err(e) => Err(port_error(bind, port, flag, &e)),
    }
}

/// The error for a port that cannot be listened on.
fn port_error(bind: IpAddr, port: u16, flag: &str, e: &std::io::Error) -> anyhow::Error {
    if e.kind() == std::io::ErrorKind::AddrInUse {
        bad_input(format!(
            "{flag} {port}: {bind}:{port} is already in use; choose another {flag}"
        ))
    } else {
        bad_input(format!(
            "--bind {bind}: cannot listen on {bind}:{port} ({e}); accepted: an address of this \
             machine, e.g. 127.0.0.1 or 0.0.0.0"
        ))
    }
}

/// The first `name` on PATH, if any.
fn which(name: &str) -> Option<PathBuf> {
    std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|dir| dir.join(name))
            .find(|p| p.is_file())
    })
}
