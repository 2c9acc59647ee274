//! `odolab run --web` end to end: the bundled viewer page is served, the page's origin may call
//! the stream (CORS), and a viewer that joins late receives the run from its first step.

mod common;

use common::{free_port, rrd};
use odolab::viz::paths;
use rerun::external::re_grpc_client;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A raw HTTP/1.1 request; returns the whole response (head and body).
fn http(addr: &str, request: &str) -> String {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    s.write_all(request.as_bytes()).unwrap();
    let mut out = Vec::new();
    let _ = s.read_to_end(&mut out);
    String::from_utf8_lossy(&out).into_owned()
}

#[test]
fn web_viewer_serves_the_page_allows_its_origin_and_late_joiners_get_the_whole_run() {
    let (web, grpc) = (free_port(), free_port());
    // 127.0.0.2 stands in for a LAN address: not the default bind, a different origin.
    let host = "127.0.0.2";
    let mut child = Command::new(env!("CARGO_BIN_EXE_odolab"))
        .args([
            "run",
            "--web",
            "--no-linger",
            "--bind",
            host,
            "--duration",
            "12",
            "--speed",
            "2",
        ])
        .args([
            "--web-port",
            &web.to_string(),
            "--grpc-port",
            &grpc.to_string(),
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let url = lines
        .by_ref()
        .map_while(Result::ok)
        .find_map(|l| l.strip_prefix("web viewer: open ").map(str::to_owned))
        .expect("odolab prints the URL to open");
    let grpc_url = format!("rerun+http://{host}:{grpc}/proxy");
    assert_eq!(
        url,
        format!("http://{host}:{web}/?url=rerun%2Bhttp://{host}:{grpc}/proxy")
    );
    // And once more as the line for a slide: the same URL, and how to zoom.
    let slide = lines
        .by_ref()
        .map_while(Result::ok)
        .find_map(|l| l.strip_prefix("for the class: ").map(str::to_owned))
        .expect("a line for the slide");
    assert!(
        slide.starts_with(&url) && slide.contains("Ctrl +"),
        "{slide}"
    );

    // The page: the bundled web viewer.
    let page = http(
        &format!("{host}:{web}"),
        &format!("GET / HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n"),
    );
    assert!(
        page.starts_with("HTTP/1.1 200"),
        "{}",
        &page[..page.len().min(300)]
    );
    assert!(
        page.contains(".wasm") || page.contains("re_viewer"),
        "not the viewer page"
    );

    // CORS: the page's own origin may call the gRPC(-web) stream; an unrelated origin may not.
    let preflight = |origin: &str| {
        http(
            &format!("{host}:{grpc}"),
            &format!(
                "OPTIONS /rerun.sdk_comms.v1alpha1.MessageProxyService/ReadMessages HTTP/1.1\r\n\
                 Host: {host}:{grpc}\r\nOrigin: {origin}\r\nAccess-Control-Request-Method: POST\r\n\
                 Access-Control-Request-Headers: content-type,x-grpc-web\r\nConnection: close\r\n\r\n"
            ),
        )
        .to_ascii_lowercase()
    };
    let page_origin = format!("http://{host}:{web}");
    assert!(
        preflight(&page_origin).contains(&format!("access-control-allow-origin: {page_origin}")),
        "{}",
        preflight(&page_origin)
    );
    assert!(!preflight("http://elsewhere.example:9090").contains("access-control-allow-origin"));

    // Join late: the run has been going for a couple of seconds (hundreds of steps at 2x).
    std::thread::sleep(Duration::from_secs(2).saturating_sub(started.elapsed()));
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let handle = re_async::AsyncRuntimeHandle::new_native(runtime.handle().clone());
    let rx = re_grpc_client::stream(&handle, grpc_url.parse().unwrap());
    let mut messages = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(20);
    while Instant::now() < deadline {
        match rx.recv_timeout(Duration::from_millis(500)) {
            Ok(msg) => match msg.into_data() {
                Some(re_log_channel::DataSourceMessage::LogMsg(m)) => messages.push(m),
                Some(_) => {}
                None => break, // the stream ended with the run
            },
            Err(re_log_channel::RecvTimeoutError::Timeout) => {}
            Err(_) => break,
        }
    }
    let status = child.wait().unwrap();
    assert!(status.success());
    let contents = rrd::from_messages(messages);
    assert_eq!(
        contents.activations.len(),
        1,
        "the blueprint arrives, activated"
    );
    let steps: Vec<i64> = rrd::by_step::<rerun::components::Scalar>(
        &contents.recording,
        paths::X_GT,
        rerun::Scalars::descriptor_scalars().component,
    )
    .into_iter()
    .map(|(s, _)| s)
    .collect();
    // From the very first step, with none missing.
    assert_eq!(
        steps.first(),
        Some(&0),
        "a late joiner must see the run from its start"
    );
    assert!(steps.windows(2).all(|w| w[1] == w[0] + 1), "steps missing");
    assert!(steps.len() > 100, "only {} steps received", steps.len());
}

/// A port that something else already listens on is a one-line error naming the flag, before
/// the run starts (rerun itself would only log the failure on its server thread and stream to
/// nobody).
#[test]
fn a_busy_web_or_stream_port_is_a_clear_error() {
    let busy = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = busy.local_addr().unwrap().port().to_string();
    let free = free_port().to_string();
    for (flag, other) in [("--grpc-port", "--web-port"), ("--web-port", "--grpc-port")] {
        let o = common::odolab(&[
            "run",
            "--web",
            "--no-linger",
            "--duration",
            "1",
            flag,
            &port,
            other,
            &free,
        ]);
        let err = common::stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{flag}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{flag}: {err}");
        assert!(
            err.contains(&format!("{flag} {port}")) && err.contains("already in use"),
            "{flag}: {err}"
        );
    }
}
