//! `odolab run --web` as a class uses it: readers that join late, one that reloads, one that
//! stops reading, all through rerun's own client against the real server; and nobody can write
//! into the lesson.

mod common;

use common::{free_port, rrd};
use odolab::viz::paths;
use re_protos::sdk_comms::v1alpha1::message_proxy_service_client::MessageProxyServiceClient;
use re_protos::sdk_comms::v1alpha1::{ReadMessagesRequest, WriteMessagesRequest};
use rerun::external::re_grpc_client;
use rerun::external::re_log_types::LogMsg;
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A `--web --no-linger` lesson at `speed`; returns it and its stream's URL once it runs.
fn lesson(duration: &str, speed: &str) -> (Child, String, std::thread::JoinHandle<Vec<String>>) {
    let grpc = free_port();
    let mut child = Command::new(env!("CARGO_BIN_EXE_odolab"))
        .args([
            "run",
            "--web",
            "--no-linger",
            "--duration",
            duration,
            "--speed",
            speed,
        ])
        .args(["--web-port", &free_port().to_string()])
        .args(["--grpc-port", &grpc.to_string()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    lines
        .by_ref()
        .map_while(Result::ok)
        .find(|l| l.starts_with("running "))
        .expect("the lesson starts");
    let rest = std::thread::spawn(move || lines.map_while(Result::ok).collect());
    (child, format!("rerun+http://127.0.0.1:{grpc}/proxy"), rest)
}

/// rerun's own client reading the stream on a runtime of its own.
struct Reader {
    _runtime: tokio::runtime::Runtime,
    rx: re_log_channel::LogReceiver,
}

impl Reader {
    fn join(url: &str) -> Self {
        let runtime = tokio::runtime::Runtime::new().unwrap();
        let handle = re_async::AsyncRuntimeHandle::new_native(runtime.handle().clone());
        let rx = re_grpc_client::stream(&handle, url.parse().unwrap());
        Reader {
            _runtime: runtime,
            rx,
        }
    }

    /// Messages until the stream ends, or for `patience`.
    fn read(&self, patience: Duration) -> Vec<LogMsg> {
        let mut messages = Vec::new();
        let deadline = Instant::now() + patience;
        while Instant::now() < deadline {
            match self.rx.recv_timeout(Duration::from_millis(200)) {
                Ok(msg) => match msg.into_data() {
                    Some(re_log_channel::DataSourceMessage::LogMsg(m)) => messages.push(m),
                    Some(_) => {}
                    None => break,
                },
                Err(re_log_channel::RecvTimeoutError::Timeout) => {}
                Err(_) => break,
            }
        }
        messages
    }
}

/// The steps of `plots/x/gt` the messages hold, in order.
fn steps(messages: Vec<LogMsg>) -> Vec<i64> {
    let contents = rrd::from_messages(messages);
    rrd::by_step::<rerun::components::Scalar>(
        &contents.recording,
        paths::X_GT,
        rerun::Scalars::descriptor_scalars().component,
    )
    .into_iter()
    .map(|(s, _)| s)
    .collect()
}

/// A bare gRPC client of the stream's service.
async fn client(url: &str) -> MessageProxyServiceClient<tonic::transport::Channel> {
    let http = url.replace("rerun+http", "http").replace("/proxy", "");
    let channel = tonic::transport::Endpoint::new(http)
        .unwrap()
        .connect()
        .await
        .unwrap();
    MessageProxyServiceClient::new(channel)
}

#[test]
fn a_student_who_reloads_gets_the_lesson_from_its_start_while_a_stalled_one_holds_nobody() {
    // 60 s of lesson at 4x: 15 s of wall time, 1200 steps.
    let (mut child, url, _out) = lesson("60", "4");
    let started = Instant::now();
    let whole = Reader::join(&url);
    // A reader that asks for the stream and then reads nothing at all.
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let stalled = runtime.block_on(async {
        let mut client = client(&url).await;
        client
            .read_messages(ReadMessagesRequest {})
            .await
            .unwrap()
            .into_inner()
    });
    // A student reads a few seconds, loses the connection, and reloads.
    let first_visit = Reader::join(&url);
    let before = steps(first_visit.read(Duration::from_secs(3)));
    drop(first_visit);
    let reloaded = Reader::join(&url);
    let whole = whole.read(Duration::from_secs(120));
    let wall = started.elapsed();
    let reloaded = steps(reloaded.read(Duration::from_secs(30)));
    let whole = steps(whole);
    // The readers that read have everything; the one that reads nothing must not keep
    // `--no-linger` waiting for it (the server stops once nobody takes anything for 3 s; it
    // used to wait the whole 60 s farewell for that reader).
    let ending = Instant::now();
    assert!(child.wait().unwrap().success());
    let exit = ending.elapsed();
    drop(stalled);
    assert!(
        exit < Duration::from_secs(40),
        "--no-linger exited {exit:?} after the readers had the lesson"
    );
    let all: Vec<i64> = (0..=1200).collect();
    assert_eq!(whole, all, "the reader that stayed got every step once");
    assert_eq!(reloaded, all, "after the reload: from step 0, none missing");
    assert!(
        !before.is_empty() && before[0] == 0,
        "the first visit started at step 0 too"
    );
    // The stalled reader held nobody: the lesson kept its pace (15 s at 4x; generous bound for
    // a busy machine, far below what waiting for the stalled reader would take: forever).
    assert!(wall < Duration::from_secs(90), "{wall:?}");
}

#[test]
fn nobody_can_write_into_the_lesson() {
    let (mut child, url, _out) = lesson("4", "2");
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let status = runtime.block_on(async {
        let mut client = client(&url).await;
        client
            .write_messages(tokio_stream::iter([WriteMessagesRequest { log_msg: None }]))
            .await
            .unwrap_err()
    });
    assert_eq!(status.code(), tonic::Code::PermissionDenied, "{status:?}");
    assert!(child.wait().unwrap().success());
}
