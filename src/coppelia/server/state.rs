//! Everything the twin knows, and how one request changes it: request checks, `_*end*_`,
//! `_*executed*_`, and stepping as CoppeliaSim's add-on does it — with stepping on, `sim.step`
//! answers `_*wait*_` and returns once the simulation has moved one step on; the simulation only
//! advances when every stepping client has asked for the next step.
//!
//! Followed from the add-on (`addOns/ZMQ remote API server.lua`, CoppeliaRobotics/zmqRemoteApi
//! at 7dceb41, unchanged up to 66684dd):
//! - `sim.step` loops `while cs == currentStep do … zmqRemoteApi.send({func = '_*wait*_', …});
//!   nakedYield() -- if we arrived here, we have received the '_*executed*_' reply from the same
//!   client`: the coroutine is resumed by *any* request with the client's uuid, whose content is
//!   never looked at. So here too: while a client's step is pending, its next request (whatever
//!   it says, `_*end*_` excepted, which `handleQueue` handles before resuming) is the
//!   acknowledgement.
//! - `sysCall_actuation` calls `handleQueue()` until no stepping client has
//!   `desiredStep <= currentStep`, then `currentStep = currentStep + 1`; `handleQueue` keeps
//!   serving until `msgQueueTimeout_running * clientCnt` seconds have passed since its first
//!   request (`clientCnt`: the clients heard from in that call). The serving loop in `mod.rs`
//!   does the same unless the twin runs with `--no-queue-window` ([`TwinState::instant`]).
//! - `sim.setThreadSwitchTiming(x)`: `if switchTiming == 0 then switchTiming = 999999999 end`,
//!   then `msgQueueTimeout_idle` while stopped, else `msgQueueTimeout_running` (0.05 and 0.002 s
//!   at `sysCall_init`).
//! - `sim.stopSimulation` (a client's) sets every client's `steppingLevel = 0`;
//!   `sysCall_afterSimulation` (any stop, the GUI's included) only resets `currentStep = 0`:
//!   "keep a similar behaviour as Lua scripts, that keep their stepping behaviour past a
//!   simulation run".
//!
//! No socket here: [`TwinState::handle`] maps request bytes to reply bytes, so it can be tested
//! and fuzzed directly. It never panics on any input.

use super::TwinOptions;
use super::clients::{self, Clients, StepWait, WaitUntil};
use super::functions;
use super::model::Model;
use super::observe::{Motor, Observation, Observer, Quantity, Window, WindowEnd};
use super::signals::Signals;
use super::simulation::{Advance, RunState, Simulation};
use crate::coppelia::codec::{
    self, END, EXECUTED, Floats, Value, as_f64, as_i64, as_text, get, text,
};
use std::time::{Duration, Instant};

/// What a call comes to.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    Ret(Vec<Value>),
    Err(String),
    /// `_*wait*_`; `hold` is how long the reply may be held back first (the simulation cannot
    /// move before then), so a waiting client does not spin.
    Wait {
        hold: Option<Duration>,
    },
}

/// Reply bytes, and how long to hold them back before sending.
#[derive(Debug, Clone, PartialEq)]
pub struct Response {
    pub bytes: Vec<u8>,
    pub hold: Option<Duration>,
    /// The client the request came from, when the add-on would count it in `clientCnt` (not
    /// for `_*end*_`, malformed or protocol-v1 requests).
    pub client: Option<String>,
}

impl Response {
    fn now(bytes: Vec<u8>) -> Self {
        Self {
            bytes,
            hold: None,
            client: None,
        }
    }
}

/// Longest hold of a wait reply: other clients are not served meanwhile.
const MAX_HOLD: Duration = Duration::from_millis(5);

/// The most arguments a request may carry (`argsL` may not claim more).
const MAX_ARGS: usize = 64;

/// The longest client uuid kept (the official clients send a 36-character uuid4).
pub const MAX_UUID_BYTES: usize = 128;

/// The longest idle timeout a client may ask for (a day; the official client asks for 600 s).
pub const MAX_IDLE_TIMEOUT_S: f64 = 86_400.0;

/// The add-on's `msgQueueTimeout_running` at start-up, seconds.
pub const QUEUE_TIMEOUT_RUNNING_S: f64 = 0.002;
/// The add-on's `msgQueueTimeout_idle` at start-up, seconds.
pub const QUEUE_TIMEOUT_IDLE_S: f64 = 0.05;
/// What `sim.setThreadSwitchTiming(0)` stores: "never leave the loop".
const SWITCH_TIMING_NEVER_S: f64 = 999_999_999.0;

pub struct TwinState {
    pub(super) simulation: Simulation,
    pub(super) clients: Clients,
    pub(super) model: Model,
    pub(super) info: Value,
    /// Every client's signals (and custom data): kept across runs, as the add-on's are.
    pub(super) signals: Signals,
    /// The last `sim.setJointTargetVelocity` per motor (left, right) in this run.
    targets: [Option<f64>; 2],
    /// `sim.setJointTargetPosition` per motor: stored, unused in velocity control.
    target_positions: [f64; 2],
    /// The scene's target positions (set while stopped): each run starts from them and a stop
    /// restores them (coppeliaSimLib's `CJoint::simulationEnded`).
    scene_target_positions: [f64; 2],
    /// Where the base was when each ultrasonic sensor was last handled (the main script
    /// handles every sensor after each step; `sim.handleProximitySensor(sim.handle_all)` too):
    /// what `sim.readProximitySensor` reads. None: not handled in this run.
    pub(super) sensed: [Option<crate::frames::Pose2>; 16],
    observer: Option<Observer>,
    /// When the twin started (`sim.getSystemTime` counts from it).
    started: Instant,
    /// What clients read in the current window (only with an observer).
    window: Window,
    realtime: bool,
    log: bool,
    /// `--no-queue-window`: a step happens on the acknowledgement that finds every stepping
    /// client ready, with no request window before it (not how CoppeliaSim behaves).
    instant: bool,
    /// The add-on's `msgQueueTimeout_running` / `_idle`, seconds (`sim.setThreadSwitchTiming`).
    queue_timeout_running: f64,
    queue_timeout_idle: f64,
}

impl TwinState {
    pub fn new(options: &TwinOptions) -> Self {
        let simulation = Simulation::new(options.scene.clone(), options.seed, options.stop_after);
        Self {
            model: Model::new(
                &options.robot_alias,
                &options.scene.robot,
                simulation.sim().world(),
            ),
            simulation,
            clients: Clients::default(),
            info: functions::sim_info(),
            signals: Signals::default(),
            targets: [None, None],
            target_positions: [0.0; 2],
            scene_target_positions: [0.0; 2],
            sensed: [None; 16],
            observer: options.observer.clone(),
            started: Instant::now(),
            window: Window::default(),
            realtime: options.realtime,
            log: options.log,
            instant: !options.queue_window,
            queue_timeout_running: QUEUE_TIMEOUT_RUNNING_S,
            queue_timeout_idle: QUEUE_TIMEOUT_IDLE_S,
        }
    }

    /// Whether steps happen at once on the acknowledgement (`--no-queue-window`).
    pub fn instant(&self) -> bool {
        self.instant
    }

    /// How long `handleQueue` keeps serving after its first request, with `clients` heard from:
    /// `msgQueueTimeout_running * clientCnt` while the simulation advances, else
    /// `msgQueueTimeout_idle`.
    pub fn queue_window(&self, clients: usize) -> Duration {
        let s = if self.simulation.is_running() {
            self.queue_timeout_running * clients as f64
        } else {
            self.queue_timeout_idle
        };
        // 999999999 s ("never") and more: a day is never enough here.
        Duration::from_secs_f64(s.clamp(0.0, 86_400.0))
    }

    /// The add-on's `msgQueueTimeout_running`, seconds.
    pub fn queue_timeout_running(&self) -> f64 {
        self.queue_timeout_running
    }

    /// `sim.setThreadSwitchTiming(x)`, as the add-on shadows it.
    /// Returns which window it set ("while running" or "while stopped").
    pub(super) fn set_thread_switch_timing(&mut self, x: f64) -> &'static str {
        let x = if x == 0.0 { SWITCH_TIMING_NEVER_S } else { x };
        if self.simulation.state() == RunState::Stopped {
            self.queue_timeout_idle = x;
            "while stopped"
        } else {
            self.queue_timeout_running = x;
            "while running"
        }
    }

    /// A simulation pass is waiting on its stepping clients: the add-on is in
    /// `sysCall_actuation`'s loop (the serving loop emulates it unless [`Self::instant`]).
    pub fn in_stepped_pass(&self) -> bool {
        !self.instant && self.simulation.is_running() && self.clients.any_stepping()
    }

    /// Some stepping client has not asked for the next step yet (`desiredStep <= currentStep`).
    pub fn step_held(&self) -> bool {
        !self.clients.steppers_ready(self.simulation.steps())
    }

    /// Whether a pass no stepping client holds may end now: at once when a client waits for
    /// it (`--realtime`: not before it is due); in real time when nobody waits for it — a
    /// stepping client whose `desiredStep` is still ahead, as after the GUI's Stop and a new
    /// start, lets the add-on run on, and the twin runs such passes as it runs freely.
    pub fn step_due(&self, now: Instant) -> bool {
        if self.clients.any_step_waiting() && !self.realtime {
            true
        } else {
            self.simulation.due(now)
        }
    }

    pub fn until_step_due(&self, now: Instant) -> Duration {
        if self.step_due(now) {
            Duration::ZERO
        } else {
            self.simulation.until_due(now)
        }
    }

    /// The end of `sysCall_actuation`: `currentStep = currentStep + 1`, the step runs.
    pub fn end_pass(&mut self, now: Instant) {
        self.advance(now);
    }

    /// One line on stderr about what happened (clients, start/stop, addLog), if logging.
    /// `message` may carry a client's text (its `lang`, uuid, `sim.addLog` text): it is shown
    /// as one safe line.
    pub(super) fn note(&self, message: &str) {
        if self.log {
            eprintln!(
                "odolab serve-sim: {}",
                crate::untrusted::for_terminal_within(message, 400)
            );
        }
    }

    pub fn simulation(&self) -> &Simulation {
        &self.simulation
    }

    /// When the twin started.
    pub fn started(&self) -> Instant {
        self.started
    }

    /// Whether stepped runs are paced to real time (`--realtime`).
    pub fn realtime(&self) -> bool {
        self.realtime
    }

    /// Every signal the clients have set (shared by all clients; survives stops).
    pub fn signals(&self) -> &Signals {
        &self.signals
    }

    /// The last `sim.setJointTargetVelocity` per motor (left, right) in this run.
    pub fn wheel_targets(&self) -> [Option<f64>; 2] {
        self.targets
    }

    /// `sim.setJointTargetVelocity` on motor `side` (0 left, 1 right).
    pub(super) fn set_wheel_target(&mut self, side: usize, v: f64) {
        self.simulation.sim_mut().set_wheel_target(side, v);
        self.targets[side] = Some(v);
    }

    /// `sim.setJointTargetPosition` per motor (left, right) in this run (0 at the start).
    pub fn target_positions(&self) -> [f64; 2] {
        self.target_positions
    }

    /// The motors are cyclic revolute joints: `CJoint::setTargetPosition` and
    /// `CJoint::setPosition` normalize the angle, as `tt::getNormalizedAngle` does.
    pub(super) fn set_target_position(&mut self, side: usize, p: f64) {
        let p = normalized_angle(p);
        self.target_positions[side] = p;
        if self.simulation.state() == RunState::Stopped {
            self.scene_target_positions[side] = p;
        }
    }

    /// `sim.setJointPosition` on motor `side`: see [`super::model::Overrides`].
    pub(super) fn set_joint_position(&mut self, side: usize, p: f64) {
        let p = normalized_angle(p);
        let o = &mut self.model.overrides;
        if self.simulation.state() == RunState::Stopped {
            let s = self.simulation.current();
            let raw = if side == 0 { s.angle_l } else { s.angle_r };
            o.joint_offset[side] = p - raw;
            o.joint[side] = None;
        } else {
            o.joint[side] = Some(p);
        }
    }

    /// What a run changed and a stop undoes (the scene's initial state comes back).
    fn forget_run(&mut self) {
        self.targets = [None, None];
        self.target_positions = self.scene_target_positions;
        self.sensed = [None; 16];
        self.model.overrides.joint = [None, None];
        self.model.overrides.base = self.model.overrides.scene_base;
    }

    /// A wheel reading served to client `uuid`, for the observer.
    pub(super) fn served_read(&mut self, uuid: &str, side: usize, quantity: Quantity, value: f64) {
        if self.observer.is_some() && self.simulation.state() != RunState::Stopped {
            let motor = if side == 0 { Motor::Left } else { Motor::Right };
            self.window.read(uuid, motor, quantity, value);
        }
    }

    /// Ends the current window: tells the observer what it showed and what happened in it.
    fn end_window(&mut self, sample: crate::sim::Sample, step: u64, end: WindowEnd) {
        let Some(observer) = &self.observer else {
            return;
        };
        let window = std::mem::take(&mut self.window);
        // A host that went away is no reason to stop serving.
        let _ = observer.send(Observation {
            run: self.simulation.run_id(),
            step,
            sample,
            reads: window.reads,
            reads_dropped: window.dropped,
            targets: self.targets,
            signals: self.signals.clone(),
            end,
        });
    }

    /// Answers one request.
    pub fn handle(&mut self, request: &[u8], now: Instant) -> Response {
        let err = |message: String| Response::now(codec::encode_err(&message));
        let limit = codec::REQUEST_LIMITS.max_bytes;
        if request.len() > limit {
            // Read, so it can be answered (ZeroMQ drops larger ones than `MAX_MESSAGE_BYTES`
            // unread, and the client never hears why: docs/src/coppeliasim.md).
            return err(format!(
                "the request is larger than {} MiB ({} bytes), the most the odolab twin accepts \
                 in one request",
                limit >> 20,
                request.len()
            ));
        }
        // Bounded before anything is copied or decoded (a huge `args` array costs only its
        // bytes to refuse).
        let value = match codec::decode_within(request, &codec::REQUEST_LIMITS) {
            Ok(v) => v,
            Err(e) => return err(format!("cannot decode the request: {e}")),
        };
        let Value::Map(map) = value else {
            return err(format!(
                "the request is {}, not a map {{func, args, argsL, uuid}}",
                codec::kind(&value)
            ));
        };
        let Some(uuid_value) = get(&map, "uuid") else {
            // What CoppeliaSim answers a protocol-v1 client.
            return Response::now(codec::encode(
                &Value::Map(vec![
                    (text("success"), Value::Bool(false)),
                    (
                        text("error"),
                        text(
                            "The client ZeroMQ remote API version does not match CoppeliaSim's \
                             version",
                        ),
                    ),
                ]),
                Floats::SmallestLossless,
            ));
        };
        let Some(uuid) = as_text(uuid_value) else {
            return err(format!(
                "the request's `uuid` is {}, not text",
                codec::kind(uuid_value)
            ));
        };
        if uuid.len() > MAX_UUID_BYTES {
            // Kept for as long as the client is remembered: bounded.
            return err(format!(
                "the request's `uuid` is {} bytes long; the odolab twin accepts at most \
                 {MAX_UUID_BYTES} (a uuid4 has 36)",
                uuid.len()
            ));
        }
        let func_text = get(&map, "func").and_then(as_text);
        if func_text.as_deref() == Some(END) {
            if self.clients.end(&uuid) {
                self.note(&format!("client {} left", short(&uuid)));
            }
            return Response::now(codec::encode_empty());
        }
        let timeout = match get(&map, "timeout") {
            None => None,
            Some(t) => match as_f64(t) {
                Some(t) if t > 0.0 && t <= MAX_IDLE_TIMEOUT_S => Some(t),
                _ => {
                    return err(format!(
                        "the request's `timeout` is not a number of seconds above 0 and at \
                         most {MAX_IDLE_TIMEOUT_S} (how long an idle client is remembered)"
                    ));
                }
            },
        };
        if self
            .clients
            .get_mut(&uuid)
            .is_some_and(|c| c.step_wait.is_some())
        {
            // The add-on resumes the client's `sim.step` on any request of the same uuid: this
            // one is its acknowledgement, and what it asks for is never run. (A known client:
            // touching it always succeeds.)
            let steps = self.simulation.steps();
            let _ = self.clients.touch(&uuid, now, timeout, steps);
            let outcome = self.continue_step(&uuid, now);
            return self.respond(&uuid, outcome);
        }
        let func = match get(&map, "func").map(|f| (as_text(f), f)) {
            Some((Some(f), _)) if !f.is_empty() => f,
            Some((_, f)) => {
                return err(format!(
                    "the request's `func` is {}, not a function name",
                    codec::kind(f)
                ));
            }
            None => return err("the request has no `func`".to_owned()),
        };
        let args = match arguments(&map) {
            Ok(a) => a,
            Err(message) => return err(format!("in {func}: {message}")),
        };
        let steps = self.simulation.steps();
        let Some((_, new)) = self.clients.touch(&uuid, now, timeout, steps) else {
            return err(format!(
                "the odolab twin already serves {} clients, the most it keeps; a client that \
                 leaves (`_*end*_`) or stays idle past its timeout makes room",
                clients::MAX_CLIENTS
            ));
        };
        if new {
            let lang = get(&map, "lang").and_then(as_text).unwrap_or_default();
            self.note(&format!(
                "client {} connected{}",
                short(&uuid),
                if lang.is_empty() {
                    String::new()
                } else {
                    format!(" ({lang})")
                }
            ));
        }
        let outcome = if func == EXECUTED {
            // Nothing pending (that was handled above): `_*executed*_` is just a name then.
            Outcome::Err(format!("No such function: {EXECUTED}"))
        } else {
            functions::call(self, &uuid, &func, &args, now)
        };
        self.respond(&uuid, outcome)
    }

    fn respond(&self, uuid: &str, outcome: Outcome) -> Response {
        let (bytes, hold) = match outcome {
            Outcome::Ret(values) => (codec::encode_ret(&values), None),
            Outcome::Err(message) => (codec::encode_err(&message), None),
            Outcome::Wait { hold } => (codec::encode_wait(), hold),
        };
        Response {
            bytes,
            hold,
            client: Some(uuid.to_owned()),
        }
    }

    /// The clock: forgets idle clients, and advances a running simulation that no client steps
    /// in real time.
    pub fn tick(&mut self, now: Instant) {
        for uuid in self.clients.forget_idle(now) {
            self.note(&format!(
                "client {} forgotten (idle for longer than its timeout)",
                short(&uuid)
            ));
        }
        if self.simulation.is_running() && !self.clients.any_stepping() && self.simulation.due(now)
        {
            self.advance(now);
        }
    }

    /// How long the serving loop may sleep before [`Self::tick`] has something to do.
    pub fn next_tick(&self, now: Instant) -> Duration {
        let idle_check = Duration::from_millis(100);
        if self.simulation.is_running() && !self.clients.any_stepping() {
            self.simulation.until_due(now).min(idle_check)
        } else {
            idle_check
        }
    }

    fn advance(&mut self, now: Instant) {
        let (seen, step) = (self.simulation.current(), self.simulation.steps());
        let advanced = self.simulation.advance(now);
        let end = match advanced {
            Advance::Stepped => WindowEnd::Stepped,
            Advance::StoppedByTwin => WindowEnd::Stopped,
        };
        self.end_window(seen, step, end);
        // The dynamics engine's step: a lifted or tilted base is back on the floor, a motor
        // position set during the pass is the engine's again.
        self.model.overrides.base = None;
        self.model.overrides.joint = [None, None];
        if advanced == Advance::Stepped {
            // The main script's sensing: every sensor handled where the step left the robot.
            self.sensed = [Some(self.simulation.current().gt_world); 16];
        }
        if advanced == Advance::StoppedByTwin {
            self.forget_run();
            // A Stop pressed in the GUI: every client keeps its stepping level.
            self.note("--stop-after reached: the twin pressed Stop (as the GUI's Stop button)");
        }
    }

    /// `sim.setStepping(enabled)`: returns the previous level.
    pub(super) fn set_stepping(&mut self, uuid: &str, enabled: bool) -> i64 {
        let steps = self.simulation.steps();
        let Some(c) = self.clients.get_mut(uuid) else {
            return 0;
        };
        let previous = c.stepping_level;
        if enabled {
            if c.stepping_level == 0 {
                c.desired_step = steps;
            }
            c.stepping_level += 1;
        } else if c.stepping_level > 0 {
            c.stepping_level -= 1;
        }
        previous
    }

    pub(super) fn start_simulation(&mut self, now: Instant) {
        let was = self.simulation.state();
        if was == RunState::Stopped {
            // Reads while stopped belong to no window.
            self.window = Window::default();
        }
        if self.simulation.start(now) {
            self.note(if was == RunState::Paused {
                "simulation resumed"
            } else {
                "simulation started"
            });
        }
    }

    pub(super) fn pause_simulation(&mut self) {
        if self.simulation.pause() {
            self.note("simulation paused");
        }
    }

    /// A client's `sim.stopSimulation`: unlike the GUI's Stop, it resets every client's
    /// stepping (the add-on wraps it to do so).
    pub(super) fn stop_simulation(&mut self, why: &str) {
        if self.simulation.state() != RunState::Stopped {
            let (seen, step) = (self.simulation.current(), self.simulation.steps());
            self.end_window(seen, step, WindowEnd::Stopped);
            // The scene's initial state again: no motor has a target.
            self.forget_run();
        }
        if self.simulation.stop() {
            self.note(&format!("simulation stopped {why}"));
        }
        self.clients.reset_stepping(self.simulation.steps());
    }

    /// `sim.step`: ask for the next step and tell the client to wait.
    pub(super) fn begin_step(&mut self, uuid: &str) -> Outcome {
        let running = self.simulation.is_running();
        let (steps, run_id) = (self.simulation.steps(), self.simulation.run_id());
        if let Some(c) = self.clients.get_mut(uuid) {
            if running && c.stepping_level > 0 {
                c.desired_step = steps + 1;
            }
            c.step_wait = Some(StepWait {
                run_id,
                from_step: steps,
                was_running: running,
            });
        }
        Outcome::Wait { hold: None }
    }

    /// The acknowledgement of a wait: return once the simulation has moved on, or wait another
    /// round. With [`Self::instant`], the step itself happens here if every stepping client is
    /// ready; otherwise only the serving loop's end of a pass advances the simulation.
    fn continue_step(&mut self, uuid: &str, now: Instant) -> Outcome {
        let Some(wait) = self.clients.get_mut(uuid).and_then(|c| c.step_wait) else {
            return Outcome::Err(format!("No such function: {EXECUTED}"));
        };
        let sim = &self.simulation;
        let moved_on = !wait.was_running
            || !matches!(sim.state(), RunState::Running | RunState::Paused)
            || sim.run_id() != wait.run_id
            || sim.steps() != wait.from_step;
        if !moved_on && sim.is_running() && self.clients.any_stepping() && !self.instant {
            // The add-on answers at once, as often as the client acknowledges, until the pass
            // ends: many wait rounds per step.
            return Outcome::Wait { hold: None };
        }
        if !moved_on && sim.is_running() && self.clients.any_stepping() {
            let ready = self.clients.steppers_ready(sim.steps());
            if ready && (!self.realtime || sim.due(now)) {
                self.advance(now);
                return self.finish_step(uuid);
            }
            if ready {
                // --realtime: the step is due later.
                return Outcome::Wait {
                    hold: Some(self.simulation.until_due(now).min(MAX_HOLD)),
                };
            }
            // Another stepping client has not asked yet: CoppeliaSim keeps waiting too.
            return Outcome::Wait { hold: None };
        }
        if moved_on {
            return self.finish_step(uuid);
        }
        // Paused mid-step, or free running (the clock advances it): wait for the time to pass.
        let hold = if sim.is_running() {
            sim.until_due(now).min(MAX_HOLD)
        } else {
            MAX_HOLD
        };
        Outcome::Wait { hold: Some(hold) }
    }

    fn finish_step(&mut self, uuid: &str) -> Outcome {
        let Some(c) = self.clients.get_mut(uuid) else {
            return Outcome::Ret(vec![]);
        };
        c.step_wait = None;
        let Some(until) = c.wait_until.clone() else {
            return Outcome::Ret(vec![]);
        };
        if matches!(until, WaitUntil::Signal(..) | WaitUntil::LegacySignal(_)) {
            // `sim.waitForSignal`: another step, until the signal exists.
            if let Some(value) = super::properties::awaited_signal(self, &until) {
                if let Some(c) = self.clients.get_mut(uuid) {
                    c.wait_until = None;
                }
                return Outcome::Ret(vec![value]);
            }
            return self.signal_wait_round(uuid);
        }
        let Some(c) = self.clients.get_mut(uuid) else {
            return Outcome::Ret(vec![]);
        };
        // `sim.wait`: another step, until the time has passed.
        let t = self.simulation.time();
        let (done, left) = match until {
            WaitUntil::SimTime { start, dt } => (t - start >= dt, t - start - dt),
            WaitUntil::SystemTime { start, dt } => (
                Instant::now().duration_since(start).as_secs_f64() >= dt,
                0.0,
            ),
            WaitUntil::Signal(..) | WaitUntil::LegacySignal(_) => (false, 0.0),
        };
        if done {
            c.wait_until = None;
            return Outcome::Ret(vec![Value::Float(left)]);
        }
        if matches!(until, WaitUntil::SimTime { .. })
            && self.simulation.state() == RunState::Stopped
        {
            c.wait_until = None;
            return Outcome::Err(
                "in sim.wait: the simulation stopped during the wait, so its time will not pass \
                 (CoppeliaSim would wait forever)."
                    .to_owned(),
            );
        }
        self.begin_step(uuid)
    }

    /// `sim.waitForSignal`: the signal's value at once if it exists, else one `sim.step` after
    /// another (each with its wait rounds; while stopped each is one round, so other clients
    /// are served meanwhile) until it does.
    pub(super) fn begin_signal_wait(&mut self, uuid: &str, until: WaitUntil) -> Outcome {
        if let Some(value) = super::properties::awaited_signal(self, &until) {
            return Outcome::Ret(vec![value]);
        }
        if let Some(c) = self.clients.get_mut(uuid) {
            c.wait_until = Some(until);
        }
        self.signal_wait_round(uuid)
    }

    /// The next `sim.step` of a `sim.waitForSignal`; while the simulation does not run, each is
    /// one wait round, held back a little so a waiting client does not spin.
    fn signal_wait_round(&mut self, uuid: &str) -> Outcome {
        match self.begin_step(uuid) {
            Outcome::Wait { hold: None } if !self.simulation.is_running() => Outcome::Wait {
                hold: Some(MAX_HOLD),
            },
            other => other,
        }
    }

    /// `sim.wait(dt, simulationTime)`: steps until `dt` seconds of simulation (or system) time
    /// have passed, and returns by how much it overshot (sim-1's `sim.wait`).
    pub(super) fn begin_wait(&mut self, uuid: &str, dt: f64, sim_time: bool) -> Outcome {
        if sim_time && self.simulation.state() == RunState::Stopped {
            return Outcome::Err(
                "in sim.wait: the simulation is stopped, so its time does not pass (CoppeliaSim \
                 would wait forever); start it first, or wait for system time."
                    .to_owned(),
            );
        }
        let until = if sim_time {
            WaitUntil::SimTime {
                start: self.simulation.time(),
                dt,
            }
        } else {
            WaitUntil::SystemTime {
                start: Instant::now(),
                dt,
            }
        };
        if dt <= 0.0 {
            return Outcome::Ret(vec![Value::Float(if sim_time { -dt } else { 0.0 })]);
        }
        if let Some(c) = self.clients.get_mut(uuid) {
            c.wait_until = Some(until);
        }
        self.begin_step(uuid)
    }
}

/// `args` (an array; Lua's empty table may come as an empty map), cut or padded with nil to
/// `argsL` as Lua's `unpack(args, 1, argsL)` does, and `_*NIL*_` turned into nil.
fn arguments(map: &[(Value, Value)]) -> Result<Vec<Value>, String> {
    let given: &[Value] = match get(map, "args") {
        None => &[],
        Some(Value::Array(a)) => a,
        Some(Value::Map(m)) if m.is_empty() => &[],
        Some(other) => {
            return Err(format!(
                "`args` is {}, not an array of arguments",
                codec::kind(other)
            ));
        }
    };
    // Counted before anything is copied.
    if given.len() > MAX_ARGS {
        return Err(format!(
            "{} arguments; the odolab twin accepts at most {MAX_ARGS}",
            given.len()
        ));
    }
    let mut args = given.to_vec();
    if let Some(n) = get(map, "argsL") {
        let n = as_i64(n)
            .filter(|n| (0..=MAX_ARGS as i64).contains(n))
            .ok_or_else(|| format!("`argsL` is not an argument count from 0 to {MAX_ARGS}"))?;
        args.resize(n as usize, Value::Null);
    }
    for a in &mut args {
        if matches!(a, Value::Text(s) if s == "_*NIL*_") {
            *a = Value::Null;
        }
    }
    Ok(args)
}

fn short(uuid: &str) -> &str {
    uuid.get(..8).unwrap_or(uuid)
}

/// coppeliaSimLib's `tt::getNormalizedAngle`: `atan2(sin a, cos a)`, in [-π, π].
fn normalized_angle(a: f64) -> f64 {
    a.sin().atan2(a.cos())
}
