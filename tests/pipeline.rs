//! The stepping loop's two threads: a slow sink slows the simulation down (backpressure) but
//! never loses a step, and every run ends with the sink flushed.

mod common;

use common::RecordingSink;
use odolab::estimator::EstimatorConfig;
use odolab::frames::Experiments;
use odolab::odometry::{InputMode, Integrator, WheelGeometry};
use odolab::pipeline::{self, Ending, LoopOptions, Pacing};
use odolab::sim::Simulator;
use odolab::source::{self, Source};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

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
    let sink = RecordingSink {
        delay: Duration::from_micros(500),
        ..RecordingSink::default()
    };
    let (steps, finished) = (sink.steps.clone(), sink.finished.clone());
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
    let stop = Arc::new(AtomicBool::new(false));
    let sink = RecordingSink::default();
    let (steps, finished) = (sink.steps.clone(), sink.finished.clone());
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

#[test]
fn a_failing_sink_stops_the_acquisition_and_is_the_fault() {
    let mut sim = builtin("arena");
    let sink = RecordingSink {
        fail_at: Some(100),
        ..RecordingSink::default()
    };
    let steps = sink.steps.clone();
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
        steps.lock().unwrap().last(),
        Some(&100),
        "nothing is recorded after the failure"
    );
    // Acquisition stops within what the channel holds, not at the end of the hour.
    let acquired = outcome.summary.steps;
    assert!(
        (100..=100 + pipeline::CHANNEL_DEPTH as u64 + 1).contains(&acquired),
        "{acquired}"
    );
}
