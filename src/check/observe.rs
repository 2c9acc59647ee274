//! The observer: what the twin saw at each step while the student's program drove it, turned
//! into a [`Simulator`] the run's loop can read — so the reference odometry, the recording and
//! every view of `run` come from the same loop, estimator and sinks as a run — and, step by
//! step, what the program published (its pose, E1–E3), sent beside each sample to the check's
//! own sink.
//!
//! The twin reports each *window* (`coppelia::server::observe`) when it ends: the state a step
//! showed, what the program read and commanded while it showed, and the signals as they stood
//! when the next step came — the program's estimate of that step. So every record comes with
//! the publication that belongs to it, one step after the program made it.

use super::program::{Clock, Exit, Program};
use crate::coppelia::server::observe::{Motor, Observation, Quantity, WindowEnd};
use crate::coppelia::server::signals::{SignalValue, Signals};
use crate::frames::Pose2;
use crate::sim::{Geometry, Sample, SimEvent, Simulator, SourceProvenance};
use crossbeam_channel::{Receiver, RecvTimeoutError, Sender};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// What the program had published at a moment: the newest value of each signal odolab reads.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Publication {
    /// `signal.odolab.pose` = [t, x, y, yaw] (a float array property of `sim.handle_scene`).
    pub pose: Option<[f64; 4]>,
    /// The older float signals `odolab.x`, `odolab.y`, `odolab.yaw` (`sim.setFloatSignal`).
    pub legacy: [Option<f64>; 3],
    /// `signal.odolab.e1`, `.e2`, `.e3` = [x, y].
    pub experiments: [Option<[f64; 2]>; 3],
}

/// The signal names odolab reads (without `signal.`): the pose, E1, E2, E3.
pub const POSE_SIGNAL: &str = "odolab.pose";
pub const EXPERIMENT_SIGNALS: [&str; 3] = ["odolab.e1", "odolab.e2", "odolab.e3"];
/// The older float signals (`sim.setFloatSignal`).
pub const LEGACY_SIGNALS: [&str; 3] = ["odolab.x", "odolab.y", "odolab.yaw"];

/// A float array of exactly `N` finite numbers.
fn floats<const N: usize>(v: Option<&SignalValue>) -> Option<[f64; N]> {
    let xs = v?.as_f64_slice()?;
    let a: [f64; N] = xs.try_into().ok()?;
    a.iter().all(|x| x.is_finite()).then_some(a)
}

impl Publication {
    /// What the signals say (a value of the wrong type or length counts as not published).
    pub fn from_signals(signals: &Signals) -> Self {
        Publication {
            pose: floats::<4>(signals.scene(POSE_SIGNAL)),
            legacy: LEGACY_SIGNALS.map(|n| signals.legacy_float(n).filter(|x| x.is_finite())),
            experiments: EXPERIMENT_SIGNALS.map(|n| floats::<2>(signals.scene(n))),
        }
    }

    /// The pose, from the property if set, else from the three older signals (all three set),
    /// with the sim time `t` for the older ones (they carry none).
    pub fn estimate(&self, sim_time: f64) -> Option<(f64, Pose2)> {
        if let Some([t, x, y, yaw]) = self.pose {
            return Some((t, Pose2::new(x, y, yaw)));
        }
        match self.legacy {
            [Some(x), Some(y), Some(yaw)] => Some((sim_time, Pose2::new(x, y, yaw))),
            _ => None,
        }
    }

    /// E1, E2, E3 when all three are published.
    pub fn experiment_points(&self) -> Option<[[f64; 2]; 3]> {
        match self.experiments {
            [Some(a), Some(b), Some(c)] => Some([a, b, c]),
            _ => None,
        }
    }

    /// Which of the names odolab reads were set, for the summary ("signal.odolab.pose", …).
    pub fn names(&self) -> Vec<&'static str> {
        let mut names = Vec::new();
        if self.pose.is_some() {
            names.push("signal.odolab.pose");
        }
        for (v, n) in self
            .legacy
            .iter()
            .zip(["odolab.x", "odolab.y", "odolab.yaw"])
        {
            if v.is_some() {
                names.push(n);
            }
        }
        for (v, n) in self.experiments.iter().zip([
            "signal.odolab.e1",
            "signal.odolab.e2",
            "signal.odolab.e3",
        ]) {
            if v.is_some() {
                names.push(n);
            }
        }
        names
    }
}

/// What the program read and commanded during one step (between two advances).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reads {
    /// The joint velocities it read (getJointVelocity), left/right, the last of each.
    pub omega: [Option<f64>; 2],
    /// The joint angles it read (getJointPosition).
    pub angle: [Option<f64>; 2],
    /// The last target velocities set (setJointTargetVelocity), left/right.
    pub commanded: [Option<f64>; 2],
}

impl Reads {
    /// The last reading of each kind and motor in the window, by any client but odolab's own.
    pub fn of(obs: &Observation) -> Self {
        let mut r = Reads {
            commanded: obs.targets,
            ..Reads::default()
        };
        for read in &obs.reads {
            let side = match read.motor {
                Motor::Left => 0,
                Motor::Right => 1,
            };
            match read.quantity {
                Quantity::Velocity => r.omega[side] = Some(read.value),
                Quantity::Position => r.angle[side] = Some(read.value),
            }
        }
        r
    }
}

fn pair(p: [Option<f64>; 2]) -> Option<(f64, f64)> {
    match p {
        [Some(l), Some(r)] => Some((l, r)),
        _ => None,
    }
}

impl Reads {
    pub fn omega_read(&self) -> Option<(f64, f64)> {
        pair(self.omega)
    }
    pub fn angle_read(&self) -> Option<(f64, f64)> {
        pair(self.angle)
    }
    pub fn commanded(&self) -> Option<(f64, f64)> {
        pair(self.commanded)
    }
}

/// One step as the check's sink gets it, beside the loop's record of the same step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StudentStep {
    pub step: u64,
    pub sim_time: f64,
    /// The latest publication when the step ended.
    pub published: Publication,
    /// What the program read and commanded during the step.
    pub reads: Reads,
}

/// Why the observed run ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EndCause {
    /// The simulation was stopped (by the program, `--stop-after`).
    SimulationStopped,
    /// The program exited (while the simulation ran, or before starting it).
    ProgramExited(Exit),
    /// `--timeout`: the program was stopped.
    TimedOut(Exit),
}

/// Presses Stop in the twin (odolab's own client calls `sim.stopSimulation`).
pub type PressStop = Arc<dyn Fn() + Send + Sync>;

/// The source `check` hands the run's loop.
pub struct Observed {
    events: Receiver<Observation>,
    program: Arc<Mutex<Program>>,
    students: Sender<StudentStep>,
    clock: Arc<Clock>,
    geometry: Geometry,
    provenance: SourceProvenance,
    description: String,
    stop: Arc<AtomicBool>,
    timeout: Option<Duration>,
    press_stop: PressStop,
    /// The run (the twin counts starts) the check observes: the first one seen.
    run: Option<u64>,
    /// The run is over; the next step() says Stopped.
    ended: Option<EndCause>,
    /// Steps the twin reported that were not one after the other (should stay 0).
    gaps: u64,
    last_step: Option<u64>,
    /// odolab pressed Stop because of this (the program ended): the windows still to come end
    /// the run.
    stopping: Option<EndCause>,
}

/// How often a wait looks at Ctrl-C, the program and the timeout.
const SLICE: Duration = Duration::from_millis(50);

/// How long the twin may take to report its stop after odolab pressed it.
pub const STOP_PATIENCE: Duration = Duration::from_secs(5);

/// What a wait for the twin's next window brought.
enum Next {
    Window(Box<Observation>),
    Ended(EndCause),
    Interrupted,
}

/// What the source needs besides the channels.
pub struct ObservedSetup {
    pub geometry: Geometry,
    pub provenance: SourceProvenance,
    pub description: String,
    pub stop: Arc<AtomicBool>,
    pub timeout: Option<Duration>,
    pub press_stop: PressStop,
}

impl Observed {
    pub fn new(
        events: Receiver<Observation>,
        program: Arc<Mutex<Program>>,
        students: Sender<StudentStep>,
        clock: Arc<Clock>,
        setup: ObservedSetup,
    ) -> Self {
        Self {
            events,
            program,
            students,
            clock,
            geometry: setup.geometry,
            provenance: setup.provenance,
            description: setup.description,
            stop: setup.stop,
            timeout: setup.timeout,
            press_stop: setup.press_stop,
            run: None,
            ended: None,
            gaps: 0,
            last_step: None,
            stopping: None,
        }
    }

    /// Why the run ended, once it has (None: the loop ended it — duration, Ctrl-C).
    pub fn ended(&self) -> Option<EndCause> {
        self.ended
    }

    /// Steps the twin reported out of order or skipped (0 unless something is wrong).
    pub fn gaps(&self) -> u64 {
        self.gaps
    }

    fn poll_program(&self) -> anyhow::Result<Option<Exit>> {
        let mut p = self
            .program
            .lock()
            .map_err(|_| anyhow::anyhow!("program lock"))?;
        if let Some(exit) = p.poll()? {
            return Ok(Some(exit));
        }
        if let Some(limit) = self.timeout
            && p.running_for() >= limit
        {
            return Ok(Some(p.kill(Exit::TimedOut { wall: limit })?));
        }
        Ok(None)
    }

    /// The next window of the observed run; or the program's end (once the twin has nothing
    /// more to tell), or Ctrl-C.
    ///
    /// The program (its exit, `--timeout`) is looked at before every wait, not only when the
    /// twin has been quiet: a program that steps as fast as it can always has a window waiting,
    /// and would otherwise run past its timeout for ever.
    fn next(&mut self) -> anyhow::Result<Next> {
        loop {
            if self.stop.load(Ordering::SeqCst) {
                return Ok(Next::Interrupted);
            }
            if let Some(exit) = self.poll_program()? {
                // What the twin saw before the exit still counts.
                if let Ok(obs) = self.events.try_recv() {
                    return Ok(Next::Window(Box::new(obs)));
                }
                let cause = match exit {
                    Exit::TimedOut { .. } => EndCause::TimedOut(exit),
                    _ => EndCause::ProgramExited(exit),
                };
                return Ok(Next::Ended(cause));
            }
            match self.events.recv_timeout(SLICE) {
                Ok(obs) => return Ok(Next::Window(Box::new(obs))),
                Err(RecvTimeoutError::Disconnected) => {
                    anyhow::bail!("the twin stopped reporting its steps (its thread ended)")
                }
                Err(RecvTimeoutError::Timeout) => {}
            }
        }
    }

    /// Hands the window's step to the check's sink; returns its sample for the loop.
    fn take(&mut self, obs: &Observation) -> Sample {
        if let Some(last) = self.last_step
            && obs.step != last + 1
        {
            self.gaps += 1;
        }
        self.last_step = Some(obs.step);
        if obs.end == WindowEnd::Stopped && self.ended.is_none() {
            self.ended = Some(self.stopping.unwrap_or(EndCause::SimulationStopped));
        }
        self.clock.set(obs.sample.t, obs.step);
        let _ = self.students.send(StudentStep {
            step: obs.step,
            sim_time: obs.sample.t,
            published: Publication::from_signals(&obs.signals),
            reads: Reads::of(obs),
        });
        obs.sample
    }

    /// The program ended with the simulation running: odolab presses Stop (once), and the
    /// twin's report of the last window carries the program's last publication. Each call
    /// gives the next window of the run until the stopped one.
    fn closing_window(&mut self, cause: EndCause) -> Option<Sample> {
        if self.stopping.is_none() {
            self.stopping = Some(cause);
            (self.press_stop)();
        }
        let deadline = Instant::now() + STOP_PATIENCE;
        while let Some(left) = deadline.checked_duration_since(Instant::now()) {
            match self.events.recv_timeout(left) {
                Ok(obs) if self.run.is_none_or(|r| r == obs.run) => {
                    self.run = Some(obs.run);
                    return Some(self.take(&obs));
                }
                Ok(_) => {}
                Err(_) => break,
            }
        }
        self.ended = Some(cause);
        None
    }
}

impl Simulator for Observed {
    fn geometry(&self) -> Geometry {
        self.geometry
    }

    fn name(&self) -> String {
        "check".to_owned()
    }

    fn describe(&self) -> String {
        self.description.clone()
    }

    fn provenance(&self) -> SourceProvenance {
        self.provenance.clone()
    }

    /// Waits for the program to start the simulation and for the first window to end: the
    /// initial state, with what was published before the first step.
    fn initial(&mut self) -> anyhow::Result<Sample> {
        match self.next()? {
            Next::Interrupted => Err(crate::error::Failure::Interrupted(
                "interrupted before the simulation made its first step; nothing was acquired"
                    .into(),
            )
            .into()),
            Next::Ended(cause) => {
                // Started but not stepped yet: the twin may still have the window open.
                match self.closing_window(cause) {
                    Some(s) => Ok(s),
                    None => Err(NotStarted(cause).into()),
                }
            }
            Next::Window(obs) => {
                self.run = Some(obs.run);
                Ok(self.take(&obs))
            }
        }
    }

    fn step(&mut self) -> anyhow::Result<SimEvent> {
        if self.ended.is_some() {
            return Ok(SimEvent::Stopped);
        }
        if let Some(cause) = self.stopping {
            return Ok(self
                .closing_window(cause)
                .map_or(SimEvent::Stopped, SimEvent::Sample));
        }
        match self.next()? {
            Next::Interrupted => anyhow::bail!("interrupted"),
            Next::Ended(cause) => Ok(match self.closing_window(cause) {
                Some(s) => SimEvent::Sample(s),
                None => SimEvent::Stopped,
            }),
            Next::Window(obs) if Some(obs.run) != self.run => {
                // A new run after a stop: the check ends with the first run.
                self.ended = Some(EndCause::SimulationStopped);
                Ok(SimEvent::Stopped)
            }
            Next::Window(obs) => Ok(SimEvent::Sample(self.take(&obs))),
        }
    }
}

/// The program ended (or was stopped) before the simulation made a step.
#[derive(Debug, thiserror::Error)]
#[error("{}", not_started(.0))]
pub struct NotStarted(pub EndCause);

fn not_started(cause: &EndCause) -> String {
    let how = match cause {
        EndCause::ProgramExited(e) | EndCause::TimedOut(e) => e.describe(),
        EndCause::SimulationStopped => "the simulation was stopped".to_owned(),
    };
    format!(
        "{how} before the simulation started: nothing to check (does the program call \
         sim.startSimulation()? does it connect to the address odolab serves?)"
    )
}
