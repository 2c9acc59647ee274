//! `odolab run --sim coppelia`: a P3DX in CoppeliaSim as a [`Simulator`].
//!
//! Set-up follows the reference program: find the base, both motor joints and the right wheel;
//! L_half = ½|y_R − y_L| from the joint positions in the base frame, R = half the right wheel's
//! primitive-cylinder diameter, dt from the scene. Then, in stepping mode, each step is
//! `sim.step` (with its wait rounds: the add-on serves requests for its window, 2 ms × clients,
//! before each step) and one pipelined batch of reads, which fits in that window.
//!
//! However a run ends, [`Simulator::finish`] leaves CoppeliaSim stopped: a step interrupted
//! mid-wait is finished first (the add-on would swallow any other request of this client as the
//! step's acknowledgement), or the stop comes from a fresh client id.

use super::api::{self, SimApi};
use super::client::{CallError, Client, ClientOptions};
use super::consts::{HANDLE_WORLD, SIMULATION_PAUSED, SIMULATION_STOPPED, VERBOSITY_SCRIPTINFOS};
use super::plausible;
use crate::error::{Failure, bad_input};
use crate::frames::{Pose2, wrap_pi};
use crate::sim::drive::{Drive, DriveProgram, Program, Schedule};
use crate::sim::{Geometry, Sample, SimEvent, Simulator};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The robot base paths tried in order when none is given: the stock alias since CoppeliaSim
/// 4.3, a common variant, and the old V-REP object name.
pub const DEFAULT_BASE_PATHS: [&str; 3] = ["/PioneerP3DX", "/Pioneer3DX", "Pioneer_p3dx"];

/// Seconds to wait for each answer by default.
pub const DEFAULT_TIMEOUT_S: f64 = 5.0;

/// Object paths; `None` means the default.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ObjectPaths {
    pub base: Option<String>,
    pub left_motor: Option<String>,
    pub right_motor: Option<String>,
    pub right_wheel: Option<String>,
}

/// How to reach and drive CoppeliaSim.
#[derive(Debug, Clone, PartialEq)]
pub struct BackendOptions {
    pub url: String,
    /// Longest wait for any one answer.
    pub timeout: Duration,
    /// Step the simulation (true) or let it run and poll its time.
    pub stepping: bool,
    /// Command the wheels from odolab instead of leaving the scene's script in charge.
    pub drive: Option<DriveProgram>,
    /// A scripted program with its own parameters, over `drive` (`calibrate`'s squares).
    pub program: Option<Drive>,
    pub paths: ObjectPaths,
    /// `--sim-queue-window`: the add-on's request window before each step, seconds, for the
    /// run (`sim.setThreadSwitchTiming`); `None` leaves CoppeliaSim's setting alone.
    pub queue_window: Option<f64>,
}

impl Default for BackendOptions {
    fn default() -> Self {
        Self {
            url: super::DEFAULT_URL.to_owned(),
            timeout: Duration::from_secs_f64(DEFAULT_TIMEOUT_S),
            stepping: true,
            drive: None,
            program: None,
            paths: ObjectPaths::default(),
            queue_window: None,
        }
    }
}

/// The handles and paths of the objects the experiment reads.
#[derive(Debug, Clone)]
pub(crate) struct Robot {
    pub base: (i64, String),
    pub left_motor: (i64, String),
    pub right_motor: (i64, String),
    pub right_wheel: (i64, String),
}

/// The CoppeliaSim backend.
pub struct CoppeliaSim {
    api: SimApi,
    robot: Robot,
    geometry: Geometry,
    options: BackendOptions,
    stop: Arc<AtomicBool>,
    /// The open-loop schedule commanded with `--drive`.
    schedule: Option<Schedule>,
    /// Wheel targets held by hand (the arrow keys), over the schedule or the scene's script.
    teleop: Option<(f64, f64)>,
    /// Simulation time of the last sample.
    last_t: f64,
    /// The simulation was found stopped (by the user or CoppeliaSim): nothing left to stop.
    found_stopped: bool,
    /// `--sim-queue-window` was applied and is still to be restored.
    window_set: bool,
    /// [`Simulator::finish`] ran.
    finished: bool,
}

/// What the add-on sets `msgQueueTimeout_running` to when it starts, seconds. It offers no way
/// to read the setting, so this is what `--sim-queue-window` restores.
pub const ADDON_QUEUE_WINDOW_S: f64 = 0.002;

/// Turns a call failure into odolab's simulator failure (exit 3), one line; an interrupted
/// call is an interruption (exit 130).
pub(crate) fn sim_failure(e: CallError) -> anyhow::Error {
    match e {
        CallError::Interrupted { .. } => Failure::Interrupted(e.into()).into(),
        e => crate::error::simulator_failure(e),
    }
}

/// The largest simulation time odolab believes (about 32 years of simulation): beyond it, a
/// time is a broken or hostile server's, and would only fill the summary with absurd numbers.
pub const MAX_SIM_TIME_S: f64 = 1e9;

/// Going back this far at most (or to within 20 steps of 0, if that is more) is a restart,
/// which starts again at 0; going back elsewhere is no simulation's time.
pub const RESTART_WITHIN_S: f64 = 2.0;

/// A time for a message: `1e308`, not 309 digits.
fn shown_time(t: f64) -> String {
    plausible::shown(t)
}

impl CoppeliaSim {
    /// Connects, finds the robot and reads its geometry. `stop` (Ctrl-C) ends a paused wait,
    /// and any wait during set-up (then the error is an interruption, exit 130).
    pub fn connect(options: &BackendOptions, stop: Arc<AtomicBool>) -> anyhow::Result<Self> {
        let result = Self::set_up(options, stop.clone());
        match result {
            Err(_) if stop.load(Ordering::SeqCst) => Err(Failure::Interrupted(
                format!(
                    "interrupted while connecting to CoppeliaSim at {} (finding the robot and \
                 reading its geometry); nothing was acquired",
                    options.url
                )
                .into(),
            )
            .into()),
            other => other,
        }
    }

    fn set_up(options: &BackendOptions, stop: Arc<AtomicBool>) -> anyhow::Result<Self> {
        let client = Client::connect(
            &options.url,
            ClientOptions {
                timeout: options.timeout,
                ..ClientOptions::default()
            },
        )
        .map_err(sim_failure)?;
        let mut client = client;
        client.set_interrupt(stop.clone());
        let mut api = SimApi::new(client);
        // The connection check: the first call, with the same timeout as every other.
        api.require("sim").map_err(sim_failure)?;
        let robot = find_robot(&mut api, &options.paths)?;
        let geometry = read_geometry(&mut api, &robot)?;
        let drive = options.program.or(options.drive.map(DriveProgram::drive));
        let schedule = match drive.map(|d| Program::from_drive(&d, geometry.wheels())) {
            Some(Program::Scripted(s)) => Some(s),
            Some(Program::Braitenberg(_)) => {
                anyhow::bail!("odolab drives CoppeliaSim with scripted programs only")
            }
            None => None,
        };
        let mut sim = CoppeliaSim {
            api,
            robot,
            geometry,
            options: options.clone(),
            stop,
            schedule,
            teleop: None,
            last_t: 0.0,
            found_stopped: false,
            window_set: false,
            finished: false,
        };
        let note = format!("odolab: {}", sim.describe());
        sim.api
            .add_log(VERBOSITY_SCRIPTINFOS, &note)
            .map_err(sim_failure)?;
        Ok(sim)
    }

    /// The client's traffic so far (exchanges and sequential round trips).
    pub fn traffic(&self) -> super::client::Traffic {
        self.api.client().traffic()
    }

    /// Time, both joints (velocity and angle) and the base pose, in one pipelined batch.
    fn read_sample(&mut self) -> anyhow::Result<Sample> {
        let (l, r, base) = (
            self.robot.left_motor.0,
            self.robot.right_motor.0,
            self.robot.base.0,
        );
        let calls = [
            SimApi::time_call(),
            SimApi::joint_velocity_call(l),
            SimApi::joint_velocity_call(r),
            SimApi::joint_position_call(l),
            SimApi::joint_position_call(r),
            SimApi::pose_call(base, HANDLE_WORLD),
        ];
        let results = self.api.pipelined(&calls).map_err(sim_failure)?;
        let mut rets = Vec::with_capacity(results.len());
        for r in results {
            rets.push(r.map_err(sim_failure)?);
        }
        let endpoint = self.options.url.as_str();
        let n = |i: usize| api::number(&calls[i].func, &rets[i], endpoint).map_err(sim_failure);
        let pose = api::pose(&rets[5], endpoint).map_err(sim_failure)?;
        let t = n(0)?;
        if !(0.0..=MAX_SIM_TIME_S).contains(&t) {
            return Err(self.bad_time(&format!("{} s is not a simulation time", shown_time(t))));
        }
        // Every other number is checked where it arrives, in the batch's order: the call and
        // the object are named with the value.
        let joint = |i: usize, check: fn(f64) -> Result<f64, String>, path: &str| {
            check(n(i)?).map_err(|why| self.implausible(&calls[i].func, path, why))
        };
        let (left, right) = (&self.robot.left_motor.1, &self.robot.right_motor.1);
        let omega_l = joint(1, plausible::wheel_speed, left)?;
        let omega_r = joint(2, plausible::wheel_speed, right)?;
        let angle_l = joint(3, plausible::joint_angle, left)?;
        let angle_r = joint(4, plausible::joint_angle, right)?;
        plausible::pose(&pose)
            .map_err(|why| self.implausible(&calls[5].func, &self.robot.base.1, why))?;
        Ok(Sample {
            t,
            omega_l,
            omega_r,
            angle_l,
            angle_r,
            gt_world: Pose2::new(pose.position[0], pose.position[1], wrap_pi(pose.yaw())),
        })
    }

    /// A value no simulation sends, from `func` about the object at `path`: a protocol
    /// failure (exit 3).
    fn implausible(&self, func: &str, path: &str, why: String) -> anyhow::Error {
        sim_failure(CallError::Protocol {
            func: func.to_owned(),
            endpoint: self.options.url.clone(),
            detail: format!("`{path}`: {why}"),
        })
    }

    /// The wheel speeds for the coming step — held by hand, or `--drive`'s program — both set in
    /// one pipelined batch; nothing when the scene's own script drives.
    fn command_step_wheels(&mut self) -> anyhow::Result<()> {
        let (left, right) = match (self.teleop, &self.schedule) {
            (Some(targets), _) => targets,
            (None, Some(schedule)) => schedule.command(self.last_t, self.geometry.dt),
            (None, None) => return Ok(()),
        };
        let calls = [
            SimApi::target_velocity_call(self.robot.left_motor.0, left),
            SimApi::target_velocity_call(self.robot.right_motor.0, right),
        ];
        for r in self.api.pipelined(&calls).map_err(sim_failure)? {
            r.map_err(sim_failure)?;
        }
        Ok(())
    }

    /// A simulation time odolab cannot use: a protocol failure (exit 3).
    fn bad_time(&self, what: &str) -> anyhow::Error {
        sim_failure(CallError::Protocol {
            func: SimApi::time_call().func,
            endpoint: self.options.url.clone(),
            detail: format!(
                "{what}; accepted: a finite time from 0 to {MAX_SIM_TIME_S:e} s that only goes \
                 forward, or back to near 0 when the simulation restarts"
            ),
        })
    }

    fn state(&mut self) -> anyhow::Result<i64> {
        self.api.get_simulation_state().map_err(sim_failure)
    }

    /// Paused: poll the state every 100 ms (no busy loop) until it runs again or stops.
    /// Returns whether it stopped.
    fn wait_while_paused(&mut self) -> anyhow::Result<bool> {
        crate::terminal::say(
            "odolab: the simulation is paused in CoppeliaSim; waiting for it to resume \
             (Ctrl-C ends the run)",
        );
        loop {
            for _ in 0..5 {
                if self.stop.load(Ordering::SeqCst) {
                    anyhow::bail!("interrupted while the simulation was paused");
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            let state = self.state()?;
            if state == SIMULATION_STOPPED {
                return Ok(true);
            }
            if state & SIMULATION_PAUSED == 0 {
                crate::terminal::say("odolab: the simulation resumed");
                return Ok(false);
            }
        }
    }

    /// A stop and start in CoppeliaSim resets every client's stepping: ask for it again, and
    /// undo the extra level if it had not been reset.
    fn restore_stepping(&mut self) -> anyhow::Result<()> {
        if self.options.stepping {
            let previous = self.api.set_stepping(true).map_err(sim_failure)?;
            if previous > 0 {
                self.api.set_stepping(false).map_err(sim_failure)?;
            }
        }
        Ok(())
    }
}

impl Simulator for CoppeliaSim {
    fn geometry(&self) -> Geometry {
        self.geometry
    }

    fn name(&self) -> String {
        "CoppeliaSim".to_owned()
    }

    fn provenance(&self) -> crate::sim::SourceProvenance {
        crate::sim::SourceProvenance::Coppelia {
            url: self.options.url.clone(),
            stepping: self.options.stepping,
            drive: self.options.drive.map(|p| p.drive().name().to_owned()),
        }
    }

    fn describe(&self) -> String {
        let g = self.geometry;
        let program = self
            .options
            .program
            .or(self.options.drive.map(DriveProgram::drive));
        let drive = match program {
            Some(p) => format!("wheels driven by odolab's `{}` program", p.name()),
            None => "wheels driven by the scene's own script".to_owned(),
        };
        format!(
            "CoppeliaSim at {} ({}; {drive}): base `{}`, motors `{}` and `{}`; \
             R = {} m (half the diameter of the primitive cylinder `{}`), \
             L_half = {} m (half the distance between the motor joints in the base frame), \
             dt = {} s (the scene's time step)",
            self.options.url,
            if self.options.stepping {
                "stepped by odolab"
            } else {
                "running freely, polled"
            },
            self.robot.base.1,
            self.robot.left_motor.1,
            self.robot.right_motor.1,
            g.wheel_radius,
            self.robot.right_wheel.1,
            g.half_track,
            g.dt
        )
    }

    fn initial(&mut self) -> anyhow::Result<Sample> {
        if self.options.stepping {
            self.api.set_stepping(true).map_err(sim_failure)?;
        }
        self.api.start_simulation().map_err(sim_failure)?;
        if let Some(window) = self.options.queue_window {
            // After the start: while stopped, the add-on would set its idle window instead.
            crate::terminal::say(&format!(
                "odolab: --sim-queue-window {window}: CoppeliaSim's request window is global, so \
                 any other client connected now steps with it too, until odolab sets it back to \
                 the add-on's {ADDON_QUEUE_WINDOW_S} s at the end of the run"
            ));
            if let Err(e) = self.set_queue_window(window) {
                let _ = self.api.stop_simulation();
                return Err(sim_failure(e));
            }
            self.window_set = true;
        }
        let first = self.read_sample()?;
        self.last_t = first.t;
        Ok(first)
    }

    /// The `r` key: Stop and Play in CoppeliaSim, between two steps (no step is pending), and
    /// the first sample of the new run.
    fn restart(&mut self) -> anyhow::Result<Sample> {
        self.api.stop_simulation().map_err(sim_failure)?;
        let deadline = Instant::now() + self.options.timeout;
        while self.state()? != SIMULATION_STOPPED {
            if Instant::now() >= deadline {
                anyhow::bail!("CoppeliaSim did not stop within --sim-timeout");
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        // A client's sim.stopSimulation resets every client's stepping level (the add-on).
        if self.options.stepping {
            self.api.set_stepping(true).map_err(sim_failure)?;
        }
        self.api.start_simulation().map_err(sim_failure)?;
        let first = self.read_sample()?;
        self.last_t = first.t;
        Ok(first)
    }

    /// Held by hand from the next step on (`sim.setJointTargetVelocity` every step, as
    /// `--drive` does). Handing back works with `--drive` (its program drives again); a scene
    /// script cannot be given the wheels back through the API.
    fn command_wheels(&mut self, targets: Option<(f64, f64)>) -> anyhow::Result<()> {
        if targets.is_none() && self.schedule.is_none() && self.teleop.is_some() {
            anyhow::bail!(
                "CoppeliaSim keeps the last target velocities odolab set; the scene's script \
                 drives again only if it sets them itself each step (or run with --drive)"
            );
        }
        self.teleop = targets;
        Ok(())
    }

    fn step(&mut self) -> anyhow::Result<SimEvent> {
        // Without stepping, how long the time may stand still before the state is asked.
        let mut still_since = Instant::now();
        let poll = Duration::from_secs_f64((self.geometry.dt / 4.0).clamp(0.001, 0.05));
        loop {
            if self.stop.load(Ordering::SeqCst) {
                anyhow::bail!("interrupted");
            }
            self.command_step_wheels()?;
            if self.options.stepping {
                self.api.step().map_err(sim_failure)?;
            } else {
                std::thread::sleep(poll);
            }
            let s = self.read_sample()?;
            // Sim times are multiples of dt: a tenth of a step tells "advanced" from "same".
            let eps = self.geometry.dt * 0.1;
            if s.t > self.last_t + eps {
                self.last_t = s.t;
                return Ok(SimEvent::Sample(s));
            }
            let went_back = s.t < self.last_t - eps;
            if !self.options.stepping
                && !went_back
                && still_since.elapsed().as_secs_f64() < 2.0 * self.geometry.dt
            {
                continue;
            }
            // No progress (or time went back): only now is the state worth a round trip.
            let state = self.state()?;
            if state == SIMULATION_STOPPED {
                self.found_stopped = true;
                return Ok(SimEvent::Stopped);
            }
            if state & SIMULATION_PAUSED != 0 {
                if self.wait_while_paused()? {
                    self.found_stopped = true;
                    return Ok(SimEvent::Stopped);
                }
                still_since = Instant::now();
                continue;
            }
            if went_back {
                if s.t > RESTART_WITHIN_S.max(20.0 * self.geometry.dt) {
                    return Err(self.bad_time(&format!(
                        "the time went back from {} s to {} s, which is not a restart (that \
                         starts again at 0)",
                        shown_time(self.last_t),
                        shown_time(s.t)
                    )));
                }
                self.restore_stepping()?;
                self.last_t = s.t;
                return Ok(SimEvent::Restarted(s));
            }
            still_since = Instant::now();
        }
    }

    /// Every end of a run comes here (Ctrl-C, --duration, a fault, CoppeliaSim's own stop),
    /// and CoppeliaSim is left stopped, with its request window as it found it, within
    /// --sim-timeout. A step interrupted mid-wait is held by the add-on, which would take the
    /// next request of this client as the step's acknowledgement and never run it: the step is
    /// finished first, or, if it cannot finish (paused mid-step), the simulation is stopped from
    /// a fresh client.
    fn finish(&mut self) -> anyhow::Result<()> {
        if std::mem::replace(&mut self.finished, true) {
            return Ok(());
        }
        let deadline = Instant::now() + self.options.timeout;
        // A run that ended by itself (--duration, a lap's end) is being finished when Ctrl-C
        // comes: it must not interrupt the stop half-way (every call is bounded by the deadline).
        self.api.client_mut().clear_interrupt();
        if self.found_stopped {
            if self.window_set {
                anyhow::bail!(
                    "the simulation was stopped in CoppeliaSim before odolab could set its \
                     request window back to {ADDON_QUEUE_WINDOW_S} s (the add-on only takes it \
                     while the simulation runs); it stays at {} s until a client sets it during \
                     a run or the add-on restarts",
                    self.options.queue_window.unwrap_or_default()
                );
            }
            return Ok(());
        }
        let client = self.api.client_mut();
        if client.unreachable() {
            // The run's error already says CoppeliaSim did not answer.
            if self.window_set {
                anyhow::bail!(
                    "CoppeliaSim did not answer, so odolab could not set its request window back \
                     to {ADDON_QUEUE_WINDOW_S} s (sim.setThreadSwitchTiming)"
                );
            }
            return Ok(());
        }
        if client.held().is_some() {
            // A running simulation ends the held step within one step; a paused one never.
            let budget = (remaining(deadline) / 2).min(Duration::from_millis(500));
            let _ = client.settle(budget);
        }
        if client.may_be_held() {
            let mut fresh = client.sibling().map_err(sim_failure)?;
            fresh.set_timeout(remaining(deadline));
            let mut fresh = SimApi::new(fresh);
            let result = wind_down(&mut fresh, self.window_set, deadline);
            fresh.client_mut().end();
            result
        } else {
            wind_down(&mut self.api, self.window_set, deadline)
        }
    }
}

impl CoppeliaSim {
    fn set_queue_window(&mut self, seconds: f64) -> Result<(), CallError> {
        self.api
            .call(
                "sim.setThreadSwitchTiming",
                vec![super::codec::Value::Float(seconds)],
            )
            .map(drop)
    }
}

fn remaining(deadline: Instant) -> Duration {
    deadline
        .saturating_duration_since(Instant::now())
        .max(Duration::from_millis(1))
}

/// Restores the request window (while the simulation still runs: stopped, the add-on would take
/// it as its idle window), stops the simulation and waits until CoppeliaSim says it stopped.
fn wind_down(api: &mut SimApi, restore_window: bool, deadline: Instant) -> anyhow::Result<()> {
    let call_timeout = |api: &mut SimApi| api.client_mut().set_timeout(remaining(deadline));
    call_timeout(api);
    let mut state = api.get_simulation_state().map_err(sim_failure)?;
    if restore_window {
        if state == SIMULATION_STOPPED {
            crate::terminal::say(&format!(
                "odolab: warning: the simulation stopped before odolab could set CoppeliaSim's \
                 request window back to {ADDON_QUEUE_WINDOW_S} s"
            ));
        } else {
            call_timeout(api);
            api.call(
                "sim.setThreadSwitchTiming",
                vec![super::codec::Value::Float(ADDON_QUEUE_WINDOW_S)],
            )
            .map_err(sim_failure)?;
        }
    }
    if state == SIMULATION_STOPPED {
        return Ok(());
    }
    call_timeout(api);
    api.stop_simulation().map_err(sim_failure)?;
    // CoppeliaSim stops after a last pass or two; stepping was reset by the stop, so nothing
    // holds it.
    loop {
        call_timeout(api);
        state = api.get_simulation_state().map_err(sim_failure)?;
        if state == SIMULATION_STOPPED {
            return Ok(());
        }
        if Instant::now() >= deadline {
            anyhow::bail!(
                "CoppeliaSim still reports simulation state {state} after odolab's \
                 sim.stopSimulation; stop it in CoppeliaSim"
            );
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The default path of a child object: below the base for object paths, or the V-REP naming
/// scheme (`Pioneer_p3dx_leftMotor`) for an old object name.
fn child_path(parent: &str, base: &str, alias: &str) -> String {
    if parent.starts_with('/') {
        format!("{parent}/{alias}")
    } else {
        format!("{base}_{alias}")
    }
}

pub(crate) fn find_robot(api: &mut SimApi, paths: &ObjectPaths) -> anyhow::Result<Robot> {
    let candidates: Vec<String> = match &paths.base {
        Some(p) => vec![p.clone()],
        None => DEFAULT_BASE_PATHS.iter().map(|s| s.to_string()).collect(),
    };
    let mut base = None;
    for path in &candidates {
        match api.get_object(path) {
            Ok(h) => {
                base = Some((h, path.clone()));
                break;
            }
            Err(CallError::Remote { .. }) => continue,
            Err(e) => return Err(sim_failure(e)),
        }
    }
    let Some(base) = base else {
        return Err(bad_input(format!(
            "the CoppeliaSim scene has no P3DX base: tried {}; open a scene with the stock \
             Pioneer P3DX (scenes/coppeliasim/README.md) or give its path with --base-path",
            candidates.join(", ")
        )));
    };
    let mut find = |path: String, role: &str, flag: &str| -> anyhow::Result<(i64, String)> {
        match api.get_object(&path) {
            Ok(h) => Ok((h, path)),
            Err(CallError::Remote { message, .. }) => Err(bad_input(format!(
                "the CoppeliaSim scene has no {role} at `{path}` ({}); give its path with {flag}",
                crate::untrusted::for_terminal(message.lines().next().unwrap_or(""))
            ))),
            Err(e) => Err(sim_failure(e)),
        }
    };
    let left_motor = find(
        paths
            .left_motor
            .clone()
            .unwrap_or_else(|| child_path(&base.1, &base.1, "leftMotor")),
        "left motor joint",
        "--left-motor-path",
    )?;
    let right_motor = find(
        paths
            .right_motor
            .clone()
            .unwrap_or_else(|| child_path(&base.1, &base.1, "rightMotor")),
        "right motor joint",
        "--right-motor-path",
    )?;
    let right_wheel = find(
        paths
            .right_wheel
            .clone()
            .unwrap_or_else(|| child_path(&right_motor.1, &base.1, "rightWheel")),
        "right wheel shape",
        "--right-wheel-path",
    )?;
    Ok(Robot {
        base,
        left_motor,
        right_motor,
        right_wheel,
    })
}

pub(crate) fn read_geometry(api: &mut SimApi, robot: &Robot) -> anyhow::Result<Geometry> {
    let base = robot.base.0;
    let dt = api.get_simulation_time_step().map_err(sim_failure)?;
    let left = api
        .get_object_position(robot.left_motor.0, base)
        .map_err(sim_failure)?;
    let right = api
        .get_object_position(robot.right_motor.0, base)
        .map_err(sim_failure)?;
    let half_track = 0.5 * (right[1] - left[1]).abs();
    let wheel = &robot.right_wheel.1;
    let info = match api.get_shape_geom_info(robot.right_wheel.0) {
        Ok(info) => info,
        Err(CallError::Remote { message, .. }) => {
            return Err(bad_input(format!(
                "`{wheel}` is not a shape CoppeliaSim can describe ({}); give the right wheel's \
                 primitive cylinder with --right-wheel-path",
                crate::untrusted::for_terminal(message.lines().next().unwrap_or(""))
            )));
        }
        Err(e) => return Err(sim_failure(e)),
    };
    if !info.is_primitive_cylinder() {
        return Err(bad_input(format!(
            "`{wheel}` is not a primitive cylinder (getShapeGeomInfo: result {}, primitive type {}), \
             so its diameter is not the wheel's; give the right wheel's primitive cylinder with \
             --right-wheel-path",
            info.result, info.pure_type
        )));
    }
    let wheel_radius = info.dims[0] / 2.0;
    for (name, value, source) in [
        ("R", wheel_radius, format!("diameter of `{wheel}` / 2")),
        (
            "L_half",
            half_track,
            format!(
                "half the y distance of `{}` and `{}` in the base frame",
                robot.left_motor.1, robot.right_motor.1
            ),
        ),
        ("dt", dt, "sim.getSimulationTimeStep".to_owned()),
    ] {
        if !(value.is_finite() && value > 0.0 && value < 100.0) {
            return Err(bad_input(format!(
                "the CoppeliaSim scene gives {name} = {value} ({source}); accepted: a finite \
                 value > 0"
            )));
        }
    }
    Ok(Geometry {
        wheel_radius,
        half_track,
        dt,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn child_paths_follow_paths_or_old_names() {
        assert_eq!(
            child_path("/PioneerP3DX", "/PioneerP3DX", "leftMotor"),
            "/PioneerP3DX/leftMotor"
        );
        assert_eq!(
            child_path("/PioneerP3DX/rightMotor", "/PioneerP3DX", "rightWheel"),
            "/PioneerP3DX/rightMotor/rightWheel"
        );
        assert_eq!(
            child_path("Pioneer_p3dx", "Pioneer_p3dx", "leftMotor"),
            "Pioneer_p3dx_leftMotor"
        );
        assert_eq!(
            child_path("Pioneer_p3dx_rightMotor", "Pioneer_p3dx", "rightWheel"),
            "Pioneer_p3dx_rightWheel"
        );
    }
}
