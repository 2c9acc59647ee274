//! `cargo bench --bench live_latency [-- SECONDS]`: how long after a step is acquired it reaches
//! a connected viewer, at 1×, read by rerun's own client (`re_grpc_client`, what `rerun URL` and
//! the web viewer run) from `odolab run --web`.
//!
//! A row's id is stamped with the wall clock when odolab logs it, right after the simulator step
//! that acquired it; the delay is the reader's clock when the row arrives minus that stamp (one
//! machine, one clock). Rows from the history the reader is sent on joining are not counted (it
//! joins at the start, and counts from 2 s on). Prints the delays' percentiles, the share within
//! the 0.5 s budget, the load average and odolab's CPU share: the machine is shared, say so.

use rerun::external::re_grpc_client;
use rerun::external::re_log_types::LogMsg;
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

fn free_port() -> u16 {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    listener.local_addr().unwrap().port()
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "?".into())
}

/// CPU seconds (user + system) of a process so far.
fn cpu_seconds(pid: u32) -> Option<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let fields: Vec<&str> = stat.rsplit_once(')')?.1.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64
}

fn main() {
    let seconds: u64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(120);
    let (web, grpc) = (free_port(), free_port());
    let mut child = Command::new(env!("CARGO_BIN_EXE_odolab"))
        .args(["run", "--web", "--no-linger", "--speed", "1"])
        .args(["--duration", &seconds.to_string()])
        .args([
            "--web-port",
            &web.to_string(),
            "--grpc-port",
            &grpc.to_string(),
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("odolab starts");
    let pid = child.id();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    lines
        .by_ref()
        .map_while(Result::ok)
        .find(|l| l.starts_with("web viewer: open "))
        .expect("odolab prints the URL");
    std::thread::spawn(move || lines.for_each(drop));
    let started = Instant::now();
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let handle = re_async::AsyncRuntimeHandle::new_native(runtime.handle().clone());
    let url = format!("rerun+http://127.0.0.1:{grpc}/proxy");
    let rx = re_grpc_client::stream(&handle, url.parse().unwrap());
    let count_from = now_ns() + 2_000_000_000;
    let mut delays_ms: Vec<f64> = Vec::new();
    let mut chunks = 0u64;
    while let Ok(msg) = rx.recv_timeout(Duration::from_secs(30)) {
        match msg.into_data() {
            Some(re_log_channel::DataSourceMessage::LogMsg(LogMsg::ArrowMsg(_, arrow))) => {
                let arrived = now_ns();
                let Ok(chunk) = rerun::log::Chunk::from_arrow_msg(&arrow) else {
                    continue;
                };
                if chunk.is_static() {
                    continue;
                }
                chunks += 1;
                for row in chunk.row_ids() {
                    let made = row.nanos_since_epoch();
                    if made >= count_from {
                        delays_ms.push(arrived.saturating_sub(made) as f64 / 1e6);
                    }
                }
            }
            Some(_) => {}
            // The stream ended with the run.
            None => break,
        }
    }
    let wall = started.elapsed().as_secs_f64();
    let cpu = cpu_seconds(pid);
    let _ = child.wait();
    delays_ms.sort_by(f64::total_cmp);
    let pick = |q: f64| delays_ms[((delays_ms.len() - 1) as f64 * q) as usize];
    let within = delays_ms.iter().filter(|d| **d <= 500.0).count() as f64;
    if delays_ms.is_empty() {
        eprintln!("no rows received");
        std::process::exit(1);
    }
    println!(
        "live delay at 1x over {seconds} s ({} rows, {} chunks): p50 {:.0} ms, p95 {:.0} ms, \
         p99 {:.0} ms, max {:.0} ms; {:.2} % within 0.5 s",
        delays_ms.len(),
        chunks,
        pick(0.5),
        pick(0.95),
        pick(0.99),
        pick(1.0),
        100.0 * within / delays_ms.len() as f64
    );
    println!(
        "  load average at the end: {}; odolab CPU {} (2-core machine shared with other work)",
        load_average(),
        cpu.map_or("?".into(), |c| format!("{:.1} %", 100.0 * c / wall))
    );
}
