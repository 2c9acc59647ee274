//! The stepping loop: simulator → estimator → sinks, in one direction.
//!
//! Acquisition (stepping the simulator and estimating) runs on the calling thread; presenting
//! (logging to Rerun, …) runs on a second thread fed through a bounded crossbeam channel, so a
//! slow viewer never stalls the simulator for longer than the channel's depth. When the channel
//! is full the acquisition waits (nothing is dropped) and says so once.

use crate::controls::Control;
use crate::estimator::{Estimator, EstimatorConfig, StepRecord};
use crate::frames::ExperimentParams;
use crate::metrics::{RunSummary, SummaryAccumulator};
use crate::sim::{SimEvent, Simulator};
use crate::steering::{Next, Position, Steering};
use crossbeam_channel::{Receiver, Sender, TrySendError, bounded};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Records buffered between acquisition and logging: 512 steps, 25.6 s at 20 Hz.
pub const CHANNEL_DEPTH: usize = 512;

/// Something that presents step records. Runs on the logging thread.
pub trait Sink: Send {
    /// One step (step 0 is the initial state).
    fn record(&mut self, rec: &StepRecord) -> anyhow::Result<()>;
    /// The simulation restarted: the next record starts a new path segment.
    fn segment_break(&mut self) -> anyhow::Result<()> {
        Ok(())
    }
    /// The experiment's parameters changed after the record at `at` (a live key): E1–E3 of the
    /// whole run so far are to be shown with them from then on.
    fn experiment_changed(
        &mut self,
        _params: ExperimentParams,
        _at: Position,
    ) -> anyhow::Result<()> {
        Ok(())
    }
    /// The run is over (normally, interrupted or after a fault): flush everything.
    fn finish(&mut self, summary: &RunSummary) -> anyhow::Result<()>;
}

/// How fast the loop steps the simulator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pacing {
    /// As fast as the simulator allows.
    Fast,
    /// Sim time advances `speed` times as fast as wall-clock time.
    RealTime { speed: f64 },
}

/// What ended a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ending {
    /// `--duration` was reached.
    Duration,
    /// The simulator stopped (a user pressed Stop, `--stop-after`, …).
    SimulatorStopped,
    /// Ctrl-C.
    Interrupted,
    /// The simulator failed mid-run; what was acquired is kept.
    Fault,
    /// The sink failed (a recording that cannot be written): acquisition stops with it.
    SinkFailed,
}

/// The result of a run: always a summary of what was acquired, and the fault if any.
pub struct Outcome<S> {
    pub summary: RunSummary,
    pub ending: Ending,
    pub fault: Option<anyhow::Error>,
    /// How often acquisition had to wait for a full channel (warned about when paced).
    pub backpressure_waits: u64,
    /// The sink, finished; the caller decides when it goes (a web viewer serves while it lives).
    pub sink: S,
}

/// Loop settings.
#[derive(Debug, Clone)]
pub struct LoopOptions {
    pub duration: Option<f64>,
    pub pacing: Pacing,
    pub stop: Arc<AtomicBool>,
    /// The live controls (keys), read between steps.
    pub controls: Option<Receiver<Control>>,
}

enum Msg {
    // Boxed: a record (sample, covariance, …) is several times the other messages' size.
    Record(Box<StepRecord>),
    SegmentBreak,
    Experiment(ExperimentParams, Position),
}

/// Runs the loop until the duration, a simulator stop, Ctrl-C or a fault; the sink is flushed in
/// every case. Errors before the first step (the initial read) are returned as errors.
pub fn run<S: Sink + 'static>(
    sim: &mut dyn Simulator,
    config: EstimatorConfig,
    options: &LoopOptions,
    sink: S,
) -> anyhow::Result<Outcome<S>> {
    let first = sim.initial()?;
    let (est, rec0) = Estimator::start(config, &first);
    let mut acc = SummaryAccumulator::new(config.experiments.params);
    acc.set_noise_k((config.noise.k_l + config.noise.k_r) / 2.0);

    let (tx, rx) = bounded::<Msg>(CHANNEL_DEPTH);
    // Set by the logger when the sink fails: acquiring more would only be thrown away.
    let sink_failed = Arc::new(AtomicBool::new(false));
    let failed = sink_failed.clone();
    let logger = std::thread::Builder::new()
        .name("odolab-logger".into())
        .spawn(move || -> (S, Option<anyhow::Error>) {
            let mut sink = sink;
            let mut error = None;
            for msg in rx {
                // After a sink error keep draining so acquisition is never blocked by it.
                if error.is_some() {
                    continue;
                }
                let r = match msg {
                    Msg::Record(rec) => sink.record(&rec),
                    Msg::SegmentBreak => sink.segment_break(),
                    Msg::Experiment(params, at) => sink.experiment_changed(params, at),
                };
                error = r.err();
                if error.is_some() {
                    failed.store(true, Ordering::SeqCst);
                }
            }
            (sink, error)
        })?;

    let mut feed = Feed {
        tx,
        waits: 0,
        // Unpaced, the logger setting the pace is the normal state of things, not news.
        warned: options.pacing == Pacing::Fast,
    };
    acc.add(&rec0);
    let start = Position {
        elapsed: rec0.elapsed,
        step: rec0.step,
        t: rec0.t,
    };
    feed.send(Msg::Record(Box::new(rec0)));
    let (ending, fault) = acquire(sim, est, start, options, &sink_failed, &mut acc, &mut feed);
    let waits = feed.waits;
    drop(feed);

    let summary = acc.summary();
    let (mut sink, sink_error) = logger
        .join()
        .map_err(|_| anyhow::anyhow!("the logging thread panicked"))?;
    let finish_error = sink.finish(&summary).err();
    let fault = fault.or(sink_error).or(finish_error);
    // Every ending, faults and the simulator's own stop included: the simulator decides what
    // is left to undo (CoppeliaSim: a held step, the request window, the stop). Best effort:
    // the run's data is already safe.
    if let Err(e) = sim.finish() {
        eprintln!("odolab: warning: could not stop the simulator cleanly: {e:#}");
    }
    Ok(Outcome {
        summary,
        ending,
        fault,
        backpressure_waits: waits,
        sink,
    })
}

/// The acquisition side of the channel.
struct Feed {
    tx: Sender<Msg>,
    waits: u64,
    warned: bool,
}

impl Feed {
    fn send(&mut self, msg: Msg) {
        match self.tx.try_send(msg) {
            Ok(()) => {}
            Err(TrySendError::Full(msg)) => {
                self.waits += 1;
                if !self.warned {
                    self.warned = true;
                    crate::terminal::say(&format!(
                        "odolab: warning: the viewer/recorder is {CHANNEL_DEPTH} steps behind; \
                         the simulation now waits for it to keep up (no step is dropped)"
                    ));
                }
                // The logger only ends when we drop the sender, so this cannot fail.
                let _ = self.tx.send(msg);
            }
            Err(TrySendError::Disconnected(_)) => {}
        }
    }
}

fn acquire(
    sim: &mut dyn Simulator,
    mut est: Estimator,
    start: Position,
    options: &LoopOptions,
    sink_failed: &AtomicBool,
    acc: &mut SummaryAccumulator,
    feed: &mut Feed,
) -> (Ending, Option<anyhow::Error>) {
    let speed = match options.pacing {
        Pacing::Fast => None,
        Pacing::RealTime { speed } => Some(speed),
    };
    let mut steering = Steering::new(speed, options.controls.clone(), est.experiments().params);
    let mut at = start;
    loop {
        if sink_failed.load(Ordering::SeqCst) {
            // The sink's error becomes the outcome's fault.
            return (Ending::SinkFailed, None);
        }
        let next = steering.next(at, &options.stop);
        let event = match next {
            Next::Quit => return (Ending::Interrupted, None),
            Next::Experiment(params) => {
                est.set_experiments(params.transforms());
                acc.parameters_changed(at.elapsed, params);
                feed.send(Msg::Experiment(params, at));
                continue;
            }
            Next::Drive(targets) => {
                if let Err(e) = sim.command_wheels(targets) {
                    crate::terminal::say(&format!("odolab: cannot drive by hand: {e:#}"));
                }
                continue;
            }
            Next::Restart => sim.restart().map(SimEvent::Restarted),
            Next::Step => {
                // A replay's recorded parameter change comes before the step it applied to.
                if let Some(params) = sim.scheduled_parameters() {
                    est.set_experiments(params.transforms());
                    acc.parameters_changed(at.elapsed, params);
                    feed.send(Msg::Experiment(params, at));
                }
                sim.step()
            }
        };
        let event = match event {
            Ok(ev) => ev,
            Err(e) if next == Next::Restart => {
                crate::terminal::say(&format!("odolab: cannot restart: {e:#}"));
                continue;
            }
            Err(e) => {
                // Ctrl-C may interrupt a blocking call: report it as an interruption.
                if options.stop.load(Ordering::SeqCst) {
                    return (Ending::Interrupted, None);
                }
                return (Ending::Fault, Some(e));
            }
        };
        let rec = match event {
            SimEvent::Sample(s) => est.update(&s),
            SimEvent::Restarted(s) => {
                feed.send(Msg::SegmentBreak);
                acc.break_path();
                let rec = est.restart(&s);
                if next == Next::Restart {
                    crate::terminal::say(&format!(
                        "odolab: restarted: a new segment from step {} ({:.2} s into the run)",
                        rec.step, rec.elapsed
                    ));
                }
                rec
            }
            SimEvent::Stopped => return (Ending::SimulatorStopped, None),
        };
        acc.add(&rec);
        feed.send(Msg::Record(Box::new(rec)));
        at = Position {
            elapsed: rec.elapsed,
            step: rec.step,
            t: rec.t,
        };
        steering.stepped_while_paused(at);
        if let Some(d) = options.duration
            && rec.elapsed >= d - 1e-9
        {
            return (Ending::Duration, None);
        }
    }
}

/// A sink that does nothing (benchmarks of the loop alone).
pub struct NullSink;

impl Sink for NullSink {
    fn record(&mut self, _: &StepRecord) -> anyhow::Result<()> {
        Ok(())
    }
    fn finish(&mut self, _: &RunSummary) -> anyhow::Result<()> {
        Ok(())
    }
}
