//! `cargo bench --bench coppelia`: the ZMQ Remote API path, from odolab's own client.
//!
//! Against the twin (`odolab serve-sim`, default scene): requests per second served (one REQ
//! socket, and pipelined over six), the round-trip latency of a stepped `sim.step`, and steps per
//! second of the CoppeliaSim backend driving the full pipeline, as `odolab run --sim coppelia`
//! does, with its exchanges and sequential round trips per step. Set `ODOLAB_TWIN_URL` to measure
//! against an already running server (bench/coppelia.sh does, to put the official Python client
//! side by side on the same server); otherwise a twin is started in this process.

use odolab::coppelia::api::SimApi;
use odolab::coppelia::backend::{BackendOptions, CoppeliaSim};
use odolab::coppelia::client::{Call, Client, ClientOptions};
use odolab::coppelia::server::{self, TwinOptions};
use odolab::estimator::EstimatorConfig;
use odolab::frames::Experiments;
use odolab::odometry::{InputMode, Integrator};
use odolab::pipeline::{self, LoopOptions, NullSink, Pacing};
use odolab::sim::Scene;
use odolab::sim::Simulator;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

fn api(url: &str) -> SimApi {
    SimApi::new(
        Client::connect(
            url,
            ClientOptions {
                timeout: Duration::from_secs(10),
                ..ClientOptions::default()
            },
        )
        .expect("client"),
    )
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() as f64 - 1.0) * p).round() as usize]
}

fn main() {
    let _twin;
    let url = match std::env::var("ODOLAB_TWIN_URL") {
        Ok(url) => url,
        Err(_) => {
            let t = server::spawn(TwinOptions::local(Scene::load("arena").unwrap())).expect("twin");
            let url = t.endpoint().to_owned();
            _twin = t;
            url
        }
    };
    println!("odolab ZMQ Remote API benchmark against {url} (odolab's Rust client)");

    // Requests per second, one at a time on one REQ socket.
    let mut sim = api(&url);
    sim.require("sim").unwrap();
    let n = 20_000;
    let t0 = Instant::now();
    for _ in 0..n {
        sim.get_simulation_time().unwrap();
    }
    let sequential = n as f64 / t0.elapsed().as_secs_f64();
    println!(
        "  requests/s, sequential (sim.getSimulationTime)    {sequential:>9.0}  ({:.1} µs per round trip)",
        1e6 / sequential
    );

    // Requests per second, pipelined: six independent reads at once over six REQ sockets.
    let batch: Vec<Call> = (0..6).map(|_| SimApi::time_call()).collect();
    let batches = 4_000;
    let t0 = Instant::now();
    for _ in 0..batches {
        for r in sim.pipelined(&batch).unwrap() {
            r.unwrap();
        }
    }
    let pipelined = (batches * batch.len()) as f64 / t0.elapsed().as_secs_f64();
    println!("  requests/s, pipelined over 6 REQ sockets          {pipelined:>9.0}");

    // Step latency: sim.step, its _*wait*_ rounds (one without the add-on's request window,
    // as many as fit in it with), the final reply.
    sim.set_stepping(true).unwrap();
    sim.start_simulation().unwrap();
    let steps = 2_000;
    let before = sim.client().traffic();
    let mut lat: Vec<f64> = (0..steps)
        .map(|_| {
            let t = Instant::now();
            sim.step().unwrap();
            t.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    lat.sort_by(f64::total_cmp);
    let exchanges = (sim.client().traffic().exchanges - before.exchanges) as f64 / steps as f64;
    println!(
        "  stepped sim.step latency, µs ({exchanges:.1} exchanges) mean {:.1}, p50 {:.1}, p99 {:.1}",
        lat.iter().sum::<f64>() / lat.len() as f64,
        percentile(&lat, 0.5),
        percentile(&lat, 0.99)
    );
    sim.stop_simulation().unwrap();
    sim.set_stepping(false).unwrap();
    drop(sim);

    // The backend through the whole pipeline (estimator, logger thread), as `odolab run
    // --sim coppelia --duration 100` runs it: 2000 steps.
    let mut backend = CoppeliaSim::connect(
        &BackendOptions {
            url: url.clone(),
            ..BackendOptions::default()
        },
        Arc::new(AtomicBool::new(false)),
    )
    .expect("backend");
    let before = backend.traffic();
    let t0 = Instant::now();
    let wheels = backend.geometry().wheels();
    let outcome = pipeline::run(
        &mut backend,
        EstimatorConfig {
            wheels,
            noise: odolab::uncertainty::WheelNoise::default(),
            integrator: Integrator::Euler,
            input: InputMode::Velocity,
            experiments: Experiments::new(90.0, 2.0, 3.0),
        },
        &LoopOptions {
            duration: Some(100.0),
            pacing: Pacing::Fast,
            stop: Arc::new(AtomicBool::new(false)),
            controls: None,
        },
        NullSink,
    )
    .expect("run");
    let wall = t0.elapsed().as_secs_f64();
    let traffic = backend.traffic();
    let steps = outcome.summary.steps as f64;
    println!(
        "  backend + pipeline steps/s (stepped, 6 reads)       {:>9.0}  ({} steps in {wall:.2} s)",
        steps / wall,
        outcome.summary.steps
    );
    println!(
        "  per step: {:.2} exchanges, {:.2} sequential round trips",
        (traffic.exchanges - before.exchanges) as f64 / steps,
        (traffic.latencies - before.latencies) as f64 / steps
    );
}
