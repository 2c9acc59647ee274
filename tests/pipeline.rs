//! The stepping loop's two threads: a slow sink slows the simulation down (backpressure) but
//! never loses a step, and every run ends with the sink flushed.

use odolab::estimator::{EstimatorConfig, StepRecord};
use odolab::frames::Experiments;
use odolab::metrics::RunSummary;
use odolab::odometry::{InputMode, Integrator, WheelGeometry};
use odolab::pipeline::{self, Ending, LoopOptions, Pacing, Sink};
use odolab::sim::Simulator;
use odolab::source::{self, Source};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Records what it is given, slowly.
struct SlowSink {
    delay: Duration,
    steps: Arc<Mutex<Vec<u64>>>,
    finished: Arc<Mutex<Option<u64>>>,
}

impl Sink for SlowSink {
    fn record(&mut self, rec: &StepRecord) -> anyhow::Result<()> {
        std::thread::sleep(self.delay);
        self.steps.lock().unwrap().push(rec.step);
        Ok(())
    }
    fn finish(&mut self, summary: &RunSummary) -> anyhow::Result<()> {
        *self.finished.lock().unwrap() = Some(summary.steps);
        Ok(())
    }
}

/// The built-in simulator on `scene`, opened as `odolab run` opens it.
fn builtin(scene: &str) -> Box<dyn Simulator> {
    let source = Source::Builtin {
        scene: scene.to_owned(),
        seed: None,
        drive: None,
    };
    source::open(&source, Arc::new(AtomicBool::new(false))).unwrap()
}

fn config() -> EstimatorConfig {
    EstimatorConfig {
        // The built-in scenes' nominal P3DX.
        wheels: WheelGeometry::symmetric(0.0975, 0.1655),
        noise: odolab::uncertainty::WheelNoise::default(),
        integrator: Integrator::Euler,
        input: InputMode::Velocity,
        experiments: Experiments::new(90.0, 2.0, 3.0),
    }
}

#[test]
fn a_slow_sink_applies_backpressure_and_loses_nothing() {
    let mut sim = builtin("circle");
    let steps = Arc::new(Mutex::new(Vec::new()));
    let finished = Arc::new(Mutex::new(None));
    let sink = SlowSink {
        delay: Duration::from_micros(500),
        steps: steps.clone(),
        finished: finished.clone(),
    };
    // 60 s at 10 000x real time wants 1201 steps in 6 ms; the sink needs 0.6 s for them, and
    // the channel holds 512: acquisition must wait for it.
    let options = LoopOptions {
        duration: Some(60.0),
        pacing: Pacing::RealTime { speed: 10_000.0 },
        stop: Arc::new(AtomicBool::new(false)),
        controls: None,
    };
    let outcome = pipeline::run(sim.as_mut(), config(), &options, sink).unwrap();
    assert_eq!(outcome.ending, Ending::Duration);
    assert!(outcome.backpressure_waits > 0, "the channel never filled");
    let got = steps.lock().unwrap().clone();
    assert_eq!(
        got,
        (0..=1200).collect::<Vec<u64>>(),
        "every step, in order"
    );
    assert_eq!(*finished.lock().unwrap(), Some(1200));
}

#[test]
fn a_stop_request_ends_the_run_and_still_flushes() {
    let mut sim = builtin("arena");
    let steps = Arc::new(Mutex::new(Vec::new()));
    let finished = Arc::new(Mutex::new(None));
    let stop = Arc::new(AtomicBool::new(false));
    let sink = SlowSink {
        delay: Duration::ZERO,
        steps: steps.clone(),
        finished: finished.clone(),
    };
    let options = LoopOptions {
        duration: None,
        pacing: Pacing::RealTime { speed: 100.0 },
        stop: stop.clone(),
        controls: None,
    };
    // Stop once more than 100 steps reached the sink, however long that takes.
    let stopper = {
        let (stop, steps) = (stop.clone(), steps.clone());
        std::thread::spawn(move || {
            let deadline = std::time::Instant::now() + Duration::from_secs(60);
            while steps.lock().unwrap().len() <= 100 && std::time::Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(5));
            }
            stop.store(true, std::sync::atomic::Ordering::SeqCst);
        })
    };
    let outcome = pipeline::run(sim.as_mut(), config(), &options, sink).unwrap();
    stopper.join().unwrap();
    assert_eq!(outcome.ending, Ending::Interrupted);
    let n = steps.lock().unwrap().len() as u64;
    // Every step acquired reached the sink.
    assert!(n > 100, "{n}");
    assert_eq!(*finished.lock().unwrap(), Some(n - 1));
    assert_eq!(outcome.summary.steps, n - 1);
}

/// Fails at one step, like a recording whose disk filled up.
struct FailingSink {
    fail_at: u64,
    seen: Arc<Mutex<u64>>,
}

impl Sink for FailingSink {
    fn record(&mut self, rec: &StepRecord) -> anyhow::Result<()> {
        *self.seen.lock().unwrap() = rec.step;
        if rec.step == self.fail_at {
            anyhow::bail!("the disk is full");
        }
        Ok(())
    }
    fn finish(&mut self, _: &RunSummary) -> anyhow::Result<()> {
        Ok(())
    }
}

#[test]
fn a_failing_sink_stops_the_acquisition_and_is_the_fault() {
    let mut sim = builtin("arena");
    let seen = Arc::new(Mutex::new(0));
    let sink = FailingSink {
        fail_at: 100,
        seen: seen.clone(),
    };
    let options = LoopOptions {
        duration: Some(3600.0), // 72 000 steps if nothing stopped it
        pacing: Pacing::Fast,
        stop: Arc::new(AtomicBool::new(false)),
        controls: None,
    };
    let outcome = pipeline::run(sim.as_mut(), config(), &options, sink).unwrap();
    assert_eq!(outcome.ending, Ending::SinkFailed);
    assert_eq!(
        format!("{:#}", outcome.fault.expect("the sink's error")),
        "the disk is full"
    );
    assert_eq!(
        *seen.lock().unwrap(),
        100,
        "nothing is recorded after the failure"
    );
    // Acquisition stops within what the channel holds, not at the end of the hour.
    let acquired = outcome.summary.steps;
    assert!(
        (100..=100 + pipeline::CHANNEL_DEPTH as u64 + 1).contains(&acquired),
        "{acquired}"
    );
}
