//! `cargo bench --bench metrics` (or `--profile dev`): what the standard metrics (APE, RPE,
//! KITTI drift, and the live APE/RPE series) cost a headless one-hour run — 72 000 steps of the
//! `arena` scene on the built-in simulator, recorded to an .rrd as `odolab run --save` does.
//!
//! In one bench run: the headless run as odolab runs it (metrics included), and the metrics
//! alone over the same run's 72 001 records (every pose added, then the summary's statistics,
//! medians included, computed once as at the end of a run). The run without the metrics is the
//! difference; the overhead is metrics / (run − metrics). Median of five rounds each.

use odolab::estimator::{Estimator, EstimatorConfig, StepRecord};
use odolab::frames::Experiments;
use odolab::metrics::standard::{LiveMetrics, StandardAccumulator};
use odolab::odometry::{InputMode, Integrator};
use odolab::pipeline::{self, LoopOptions, Pacing};
use odolab::sim::BuiltinSim;
use odolab::sim::Scene;
use odolab::sim::Simulator;
use odolab::viz::experiment_doc::RunDescription;
use odolab::viz::outputs::{self, OutputOptions};
use odolab::viz::sink::RerunSink;
use std::hint::black_box;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

const SECONDS: f64 = 3600.0;
const ROUNDS: usize = 5;

/// The arena's P3DX as the simulator reports it, which odometry uses.
fn config() -> EstimatorConfig {
    let g = BuiltinSim::new(Scene::load("arena").unwrap(), None).geometry();
    EstimatorConfig {
        wheels: g.wheels(),
        noise: odolab::uncertainty::WheelNoise::default(),
        integrator: Integrator::Euler,
        input: InputMode::Velocity,
        experiments: Experiments::new(90.0, 2.0, 3.0),
    }
}

/// One headless run to `path`, timed from opening the recording to its footer.
fn headless_run(path: &std::path::Path) -> Duration {
    let t = Instant::now();
    let mut sim = BuiltinSim::new(Scene::load("arena").unwrap(), None);
    let description = RunDescription {
        source: sim.describe(),
        geometry: sim.geometry(),
        odometry_geometry: "as read".to_owned(),
        estimator: config(),
        compare: false,
        check: false,
    };
    let options = OutputOptions {
        save: Some(path.to_owned()),
        ..OutputOptions::default()
    };
    let outputs = outputs::open(&options, odolab::viz::paths::APP_ID, "bench").unwrap();
    let sink = RerunSink::new(outputs, &description, None).unwrap();
    let loop_options = LoopOptions {
        duration: Some(SECONDS),
        pacing: Pacing::Fast,
        stop: Arc::new(AtomicBool::new(false)),
        controls: None,
    };
    let config = config();
    let outcome = pipeline::run(&mut sim, config, &loop_options, sink).unwrap();
    assert_eq!(outcome.summary.steps, 72_000);
    drop(outcome.sink);
    t.elapsed()
}

/// The records of the same run, computed once (not timed).
fn records() -> Vec<StepRecord> {
    let mut sim = BuiltinSim::new(Scene::load("arena").unwrap(), None);
    let first = sim.initial().unwrap();
    let (mut est, rec0) = Estimator::start(config(), &first);
    std::iter::once(rec0)
        .chain((0..72_000).map(|_| est.update(&sim.advance())))
        .collect()
}

/// Every metric over the records: the summary's accumulator and its final statistics, and the
/// viewer's live series.
fn metrics_alone(records: &[StepRecord]) -> Duration {
    let t = Instant::now();
    let mut acc = StandardAccumulator::default();
    let mut live = LiveMetrics::default();
    for r in records {
        acc.add(black_box(r));
        black_box(live.add(r));
    }
    black_box(acc.metrics());
    t.elapsed()
}

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

fn main() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("hour.rrd");
    let records = records();
    let run = median((0..ROUNDS).map(|_| headless_run(&path)).collect());
    let metrics = median((0..ROUNDS).map(|_| metrics_alone(&records)).collect());
    let without = run.saturating_sub(metrics);
    println!(
        "odolab metrics benchmark: one simulated hour (72 000 steps, arena), median of {ROUNDS}"
    );
    println!(
        "  headless run, metrics included (odolab run --save):   {:>7.3} s",
        run.as_secs_f64()
    );
    println!(
        "  the metrics alone (APE, RPE, drift, live series):     {:>7.3} s",
        metrics.as_secs_f64()
    );
    println!(
        "  the run without them (the difference):                {:>7.3} s",
        without.as_secs_f64()
    );
    println!(
        "  overhead: {:.1} % (target: at most 10 %)",
        100.0 * metrics.as_secs_f64() / without.as_secs_f64()
    );
}
