//! `odolab watch --sim coppelia`: the check's observer against a CoppeliaSim that someone else
//! steps — the student's program, or the scene's own script. odolab never starts, steps or
//! stops the simulation: it polls, and each time the simulation time has moved on it reads GT,
//! the wheels and the published estimate in one pipelined batch. A step that passes between two
//! polls is missed; the summary says how many steps were seen of how many there were.
//!
//! The reference odometry integrates the steps seen: with every step seen it is the program's
//! own readings; with steps missed, `--input encoder` keeps it exact across the gaps (joint
//! angles accumulate), while velocity × Δt does not.

use super::observe::{
    EXPERIMENT_SIGNALS, LEGACY_SIGNALS, POSE_SIGNAL, Publication, Reads, StudentStep,
};
use super::summary::{CheckReport, Conclusion};
use super::trace::{CheckTrace, ObservedStep};
use crate::cli::WatchArgs;
use crate::config::SimKind;
use crate::coppelia::api::{self, SimApi};
use crate::coppelia::backend::{ObjectPaths, find_robot, read_geometry, sim_failure};
use crate::coppelia::client::{Call, Client, ClientOptions};
use crate::coppelia::codec::{Value, text};
use crate::coppelia::consts::{HANDLE_SCENE, HANDLE_WORLD, SIMULATION_STOPPED};
use crate::error::{EXIT_INTERRUPTED, bad_input};
use crate::estimator::EstimatorConfig;
use crate::frames::{Pose2, wrap_pi};
use crate::pipeline::{self, Ending, LoopOptions, Pacing};
use crate::sim::{Geometry, Sample, SimEvent, Simulator, SourceProvenance};
use crate::viz::check::CheckView;
use crate::viz::experiment_doc::RunDescription;
use crate::viz::sink::RerunSink;
use crossbeam_channel::Sender;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Where `watch` saves when no output is chosen.
pub const DEFAULT_WATCH_SAVE: &str = "watch.rrd";

/// How often the simulation is polled when its time has not moved (a batch takes longer than
/// this against CoppeliaSim's request window, so in practice: back to back).
const POLL: Duration = Duration::from_millis(1);

/// The steps seen and the steps there were.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Coverage {
    /// Distinct simulation times read (the first, the state when watching began, included).
    pub seen: u64,
    /// Steps the simulation made from the first time seen to the last, plus that first one.
    pub total: u64,
}

impl Coverage {
    pub fn missed(&self) -> u64 {
        self.total.saturating_sub(self.seen)
    }
}

/// The watched simulation as a source for the run's loop.
pub struct Watcher {
    api: SimApi,
    url: String,
    robot: crate::coppelia::backend::Robot,
    geometry: Geometry,
    stop: Arc<AtomicBool>,
    students: Sender<StudentStep>,
    index: u64,
    first_t: Option<f64>,
    last_t: f64,
    coverage: Arc<Mutex<Coverage>>,
    /// The simulation time watching began at, when the run was already under way.
    joined_at: Option<f64>,
    /// The published pose then (the estimate is compared relative to it).
    origin: Option<Pose2>,
    /// The step read last, held until the next reading brings its publication.
    pending: Option<Sample>,
    /// The run ended (the last step went out).
    ended: bool,
}

/// One poll's reading.
struct Reading {
    sample: Sample,
    published: Publication,
    state: i64,
}

fn no_error() -> Value {
    Value::Map(vec![(text("noError"), Value::Bool(true))])
}

impl Watcher {
    /// The batch: time, both joints, the base pose, the published signals, the state, and the
    /// time again (a step between the first and the last call spoils the reading: read again).
    fn calls(&self) -> Vec<Call> {
        let (l, r, base) = (
            self.robot.left_motor.0,
            self.robot.right_motor.0,
            self.robot.base.0,
        );
        let property = |name: &str| {
            Call::new(
                "sim.getFloatArrayProperty",
                vec![
                    Value::Integer(HANDLE_SCENE.into()),
                    text(&format!("signal.{name}")),
                    no_error(),
                ],
            )
        };
        let mut calls = vec![
            SimApi::time_call(),
            SimApi::joint_velocity_call(l),
            SimApi::joint_velocity_call(r),
            SimApi::joint_position_call(l),
            SimApi::joint_position_call(r),
            SimApi::pose_call(base, HANDLE_WORLD),
            property(POSE_SIGNAL),
        ];
        calls.extend(EXPERIMENT_SIGNALS.iter().map(|n| property(n)));
        calls.extend(
            LEGACY_SIGNALS
                .iter()
                .map(|n| Call::new("sim.getFloatSignal", vec![text(n)])),
        );
        calls.push(Call::new("sim.getSimulationState", vec![]));
        calls.push(SimApi::time_call());
        calls
    }

    fn read(&mut self) -> anyhow::Result<Option<Reading>> {
        let calls = self.calls();
        let results = self.api.pipelined(&calls).map_err(sim_failure)?;
        let mut rets = Vec::with_capacity(results.len());
        for r in results {
            rets.push(r.map_err(sim_failure)?);
        }
        let url = self.url.as_str();
        let n = |i: usize| api::number(&calls[i].func, &rets[i], url).map_err(sim_failure);
        let (t, t_after) = (n(0)?, n(calls.len() - 1)?);
        if t != t_after {
            return Ok(None);
        }
        let pose = api::pose(&rets[5], url).map_err(sim_failure)?;
        let float_array = |i: usize| -> Option<Vec<f64>> {
            match rets[i].first() {
                Some(Value::Array(xs)) => xs.iter().map(crate::coppelia::codec::as_f64).collect(),
                _ => None,
            }
        };
        let fixed = |i: usize, n: usize| {
            float_array(i).filter(|v| v.len() == n && v.iter().all(|x| x.is_finite()))
        };
        let legacy = |i: usize| match rets[i].first() {
            Some(v) => crate::coppelia::codec::as_f64(v).filter(|x| x.is_finite()),
            None => None,
        };
        let published = Publication {
            pose: fixed(6, 4).map(|v| [v[0], v[1], v[2], v[3]]),
            experiments: [7, 8, 9].map(|i| fixed(i, 2).map(|v| [v[0], v[1]])),
            legacy: [10, 11, 12].map(legacy),
        };
        let state = api::integer(&calls[13].func, &rets[13], url).map_err(sim_failure)?;
        Ok(Some(Reading {
            sample: Sample {
                t,
                omega_l: n(1)?,
                omega_r: n(2)?,
                angle_l: n(3)?,
                angle_r: n(4)?,
                gt_world: Pose2::new(pose.position[0], pose.position[1], wrap_pi(pose.yaw())),
            },
            published,
            state,
        }))
    }

    /// A program publishes its estimate of a step after it has read that step, so the
    /// signals read at step k + 1 are its estimate of step k (as the twin's windows define it
    /// in `check`): each step seen is held until the next one (or the stop) is read, and handed
    /// on with that reading's signals. Returns the step handed on.
    fn release(&mut self, mut published: Publication) -> Option<Sample> {
        let sample = self.pending.take()?;
        if self.joined_at.is_some() {
            let now = published.pose;
            if self.origin.is_none() {
                self.origin = now.map(|[_, x, y, yaw]| Pose2::new(x, y, yaw));
            }
            if let (Some(o), Some([t, x, y, yaw])) = (self.origin, now) {
                let p = crate::frames::to_initial_frame(o, Pose2::new(x, y, yaw));
                published.pose = Some([t, p.x, p.y, p.yaw]);
            }
            published.legacy = [None; 3];
            published.experiments = [None; 3];
        }
        let t0 = *self.first_t.get_or_insert(sample.t);
        if let Ok(mut c) = self.coverage.lock() {
            c.seen += 1;
            c.total = ((sample.t - t0) / self.geometry.dt).round() as u64 + 1;
        }
        let _ = self.students.send(StudentStep {
            step: self.index,
            sim_time: sample.t,
            published,
            reads: Reads::default(),
        });
        self.index += 1;
        Some(sample)
    }

    /// A step read for the first time: held (see [`Self::release`]).
    fn hold(&mut self, r: &Reading) {
        if self.first_t.is_none() && self.pending.is_none() && r.sample.t > 1.5 * self.geometry.dt {
            // Joined a run under way: odolab's frame {0} is the robot's pose now, so the
            // published estimate is shown relative to what it was now too.
            self.joined_at = Some(r.sample.t);
            crate::terminal::say(&format!(
                "odolab watch: joined a simulation already at t = {:.2} s: the reference starts \
                 here, and your estimate is compared relative to its value here (start watch \
                 before the simulation to compare from the start)",
                r.sample.t
            ));
        }
        self.last_t = r.sample.t;
        self.pending = Some(r.sample);
    }

    /// Polls the time alone (one short request) until it has moved on, then reads the step in
    /// one batch at once: early in the add-on's next request window, so the batch is served
    /// before the step after it (a whole batch as the poll would straddle steps more often).
    fn poll_next(&mut self) -> anyhow::Result<Polled> {
        let eps = self.geometry.dt * 0.1;
        let mut idle_since = Instant::now();
        loop {
            if self.stop.load(Ordering::SeqCst) {
                anyhow::bail!("interrupted");
            }
            let t = self.api.get_simulation_time().map_err(sim_failure)?;
            let moved = t > self.last_t + eps || t < self.last_t - eps;
            // The state is asked only when the time stands still for a while (stopped, paused).
            if !moved && idle_since.elapsed() < Duration::from_secs_f64(2.0 * self.geometry.dt) {
                std::thread::sleep(POLL);
                continue;
            }
            let Some(r) = self.read()? else { continue };
            if r.state == SIMULATION_STOPPED || r.sample.t < self.last_t - eps {
                // Stopped, or a new run (watching ends with the first one).
                return Ok(Polled::End(r.published));
            }
            if r.sample.t > self.last_t + eps {
                return Ok(Polled::Step(Box::new(r)));
            }
            idle_since = Instant::now();
        }
    }
}

/// What a poll found.
enum Polled {
    /// A step not seen before.
    Step(Box<Reading>),
    /// The run ended; the signals as they were then.
    End(Publication),
}

impl Simulator for Watcher {
    fn geometry(&self) -> Geometry {
        self.geometry
    }
    fn name(&self) -> String {
        "CoppeliaSim (watched)".to_owned()
    }
    fn describe(&self) -> String {
        format!(
            "CoppeliaSim at {}, watched (stepped by another client, never by odolab): base `{}`; \
             R = {} m, L_half = {} m, dt = {} s",
            self.url,
            self.robot.base.1,
            self.geometry.wheel_radius,
            self.geometry.half_track,
            self.geometry.dt
        )
    }
    fn provenance(&self) -> SourceProvenance {
        SourceProvenance::Coppelia {
            url: self.url.clone(),
            stepping: false,
            drive: None,
        }
    }

    fn initial(&mut self) -> anyhow::Result<Sample> {
        let first = loop {
            if self.stop.load(Ordering::SeqCst) {
                return Err(crate::error::Failure::Interrupted(
                    "interrupted before anything was watched".into(),
                )
                .into());
            }
            if let Some(r) = self.read()? {
                break r;
            }
        };
        self.hold(&first);
        match self.poll_next()? {
            Polled::Step(r) => {
                let s = self.release(r.published).expect("held");
                self.hold(&r);
                Ok(s)
            }
            Polled::End(published) => {
                self.ended = true;
                Ok(self.release(published).expect("held"))
            }
        }
    }

    fn step(&mut self) -> anyhow::Result<SimEvent> {
        if self.ended {
            return Ok(SimEvent::Stopped);
        }
        Ok(match self.poll_next()? {
            Polled::Step(r) => {
                let s = self.release(r.published).expect("held");
                self.hold(&r);
                SimEvent::Sample(s)
            }
            Polled::End(published) => {
                self.ended = true;
                self.release(published)
                    .map_or(SimEvent::Stopped, SimEvent::Sample)
            }
        })
    }
}

/// Waits until the simulation runs (someone else starts it).
fn wait_for_start(api: &mut SimApi, patience: Duration, stop: &AtomicBool) -> anyhow::Result<()> {
    let deadline = Instant::now() + patience;
    let mut said = false;
    loop {
        if api.get_simulation_state().map_err(sim_failure)? != SIMULATION_STOPPED {
            return Ok(());
        }
        if !said {
            crate::outln!("waiting for the simulation to start (odolab does not start it)…");
            said = true;
        }
        if stop.load(Ordering::SeqCst) {
            return Err(crate::error::Failure::Interrupted(
                "interrupted while waiting for the simulation to start".into(),
            )
            .into());
        }
        if Instant::now() >= deadline {
            return Err(crate::error::simulator_failure(format!(
                "the simulation did not start within {} s (--start-timeout); start it in \
                 CoppeliaSim or from your program",
                patience.as_secs_f64()
            )));
        }
        std::thread::sleep(POLL);
    }
}

/// `odolab watch`; returns the exit code (0 pass, 1 fail, 130 interrupted).
pub fn watch(args: &WatchArgs) -> anyhow::Result<u8> {
    if args.sim != SimKind::Coppelia {
        return Err(bad_input(
            "--sim builtin: odolab runs the built-in simulator itself, there is nothing to \
             watch; accepted: --sim coppelia (use `odolab check` to check a program on the twin)",
        ));
    }
    let url = args
        .sim_url
        .clone()
        .map_or_else(|| crate::coppelia::DEFAULT_URL.to_owned(), |u| u.0);
    let timeout = Duration::from_secs_f64(
        args.sim_timeout
            .map_or(crate::coppelia::backend::DEFAULT_TIMEOUT_S, |t| t.0),
    );
    let (integrator, input, params) = super::reference_settings(&args.reference);
    let thresholds = super::thresholds(&args.thresholds);
    let stop = crate::run::install_ctrl_c()?;
    let mut client = Client::connect(
        &url,
        ClientOptions {
            timeout,
            ..ClientOptions::default()
        },
    )
    .map_err(sim_failure)?;
    client.set_interrupt(stop.clone());
    let mut api = SimApi::new(client);
    api.require("sim").map_err(sim_failure)?;
    let robot = find_robot(
        &mut api,
        &ObjectPaths {
            base: args.base_path.clone(),
            ..ObjectPaths::default()
        },
    )?;
    let geometry = read_geometry(&mut api, &robot)?;
    let estimator = EstimatorConfig {
        wheels: geometry.wheels(),
        noise: crate::uncertainty::WheelNoise::default(),
        integrator,
        input,
        experiments: params.transforms(),
    };
    let coverage: Arc<Mutex<Coverage>> = Arc::default();
    let (students_tx, students) = crossbeam_channel::unbounded();
    let mut watcher = Watcher {
        api,
        url: url.clone(),
        robot,
        geometry,
        stop: stop.clone(),
        students: students_tx,
        index: 0,
        first_t: None,
        last_t: 0.0,
        coverage: coverage.clone(),
        joined_at: None,
        origin: None,
        pending: None,
        ended: false,
    };
    let description = RunDescription {
        source: watcher.describe(),
        geometry,
        odometry_geometry: format!(
            "as read from CoppeliaSim: R = {} m, L_half = {} m",
            geometry.wheel_radius, geometry.half_track
        ),
        estimator,
        compare: false,
        check: true,
    };
    let outputs = crate::viz::outputs::open(
        &super::output_options(&args.output, DEFAULT_WATCH_SAVE),
        crate::viz::paths::APP_ID,
        "odolab · watch",
    )?;
    crate::outln!(
        "odolab {} watch — {}",
        env!("CARGO_PKG_VERSION"),
        description.source
    );
    for notice in &outputs.notices {
        crate::outln!("{notice}");
    }
    let mut run_sink = RerunSink::new(outputs, &description, None)?;
    let (live, file) = run_sink.stream_handles();
    let view = if live.is_some() || file.is_some() {
        Some(CheckView::new(live, file, run_sink.gt_label())?)
    } else {
        None
    };
    let conclusion: Arc<Mutex<Option<Conclusion>>> = Arc::default();
    let conclude: super::sink::Conclude = {
        let conclusion = conclusion.clone();
        let coverage = coverage.clone();
        Box::new(move |steps: &[ObservedStep]| {
            let trace = CheckTrace {
                steps: steps.to_vec(),
                wheels: estimator.wheels,
                dt: geometry.dt,
                integrator,
                experiment: params,
            };
            let mut c = Conclusion::judge(&trace, &thresholds, super::summary::ProgramEnd::NotRun);
            let cov = coverage.lock().map(|c| *c).unwrap_or_default();
            c.note_coverage(cov.seen, cov.total);
            let md = c.to_markdown();
            if let Ok(mut slot) = conclusion.lock() {
                *slot = Some(c);
            }
            md
        })
    };
    let (_no_lines_tx, no_lines) = crossbeam_channel::unbounded();
    let check_sink =
        super::sink::CheckSink::new(students, no_lines, view, estimator.experiments, conclude);
    // Everything is ready: from now on each step is read as it comes.
    wait_for_start(
        &mut watcher.api,
        Duration::from_secs_f64(args.start_timeout.map_or(60.0, |t| t.0)),
        &stop,
    )?;
    let options = LoopOptions {
        duration: args.duration.map(|d| d.0),
        pacing: Pacing::Fast,
        stop: stop.clone(),
        controls: None,
    };
    let outcome = pipeline::run(
        &mut watcher,
        estimator,
        &options,
        super::sink::CheckSinks {
            recording: run_sink,
            check: check_sink,
        },
    )?;
    let cov = coverage.lock().map(|c| *c).unwrap_or_default();
    let (run_sink, check_sink) = (&outcome.sink.recording, &outcome.sink.check);
    let conclusion = conclusion
        .lock()
        .ok()
        .and_then(|mut c| c.take())
        .ok_or_else(|| anyhow::anyhow!("watching ended without a verdict"))?;
    let provenance = crate::report::Provenance::new(
        watcher.provenance(),
        geometry,
        &estimator,
        args.duration.map_or(outcome.summary.sim_time_s, |d| d.0),
    );
    let report = CheckReport {
        summary: &outcome.summary,
        provenance: &provenance,
        student: check_sink.metrics(),
        student_poses: check_sink.poses(),
        conclusion: &conclusion,
        thresholds: &thresholds,
        command: &[],
        ended: match outcome.ending {
            Ending::Duration => "--duration reached".to_owned(),
            Ending::Interrupted => "interrupted (Ctrl-C)".to_owned(),
            _ => "the simulation stopped".to_owned(),
        },
        program_lines: 0,
    };
    crate::outln!(
        "\nwatched {} steps of {} ({} missed between polls)",
        cov.seen,
        cov.total,
        cov.missed()
    );
    crate::outln!(
        "\nsummary (odolab's reference odometry over the steps seen):\n{}",
        outcome.summary
    );
    crate::outln!("{}", report.to_text());
    if let Some(path) = &args.summary {
        let json = report.to_json_with(serde_json::json!({
            "steps_seen": cov.seen,
            "steps_total": cov.total,
        }))?;
        std::fs::write(path, json)
            .map_err(|e| anyhow::anyhow!("cannot write the summary to {}: {e}", path.display()))?;
        crate::outln!("summary written to {}", path.display());
    }
    if let Some(file) = run_sink.saved_file() {
        crate::outln!(
            "saved to {}; open it with `rerun {}`",
            file.path.display(),
            file.path.display()
        );
    }
    if let Some(fault) = outcome.fault {
        return Err(fault);
    }
    if outcome.ending == Ending::Interrupted {
        return Ok(EXIT_INTERRUPTED);
    }
    if let Some(line) = conclusion.failure_line() {
        eprintln!("odolab watch: {line}");
    }
    let code = conclusion.exit_code();
    if args.output.lingers() {
        crate::outln!("watching is over; still serving the web viewer — Ctrl-C to stop");
        while !stop.load(Ordering::SeqCst) {
            std::thread::sleep(Duration::from_millis(200));
        }
    }
    drop(outcome.sink);
    Ok(code)
}
