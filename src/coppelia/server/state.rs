//! Everything the twin knows, and how one request changes it: request checks, `_*end*_`,
//! `_*executed*_`, and stepping as CoppeliaSim's add-on does it — with stepping on, `sim.step`
//! answers `_*wait*_` and, once the client acknowledges, returns after exactly one step; the
//! simulation only advances when every stepping client has asked for the next step.
//!
//! No socket here: [`TwinState::handle`] maps request bytes to reply bytes, so it can be tested
//! and fuzzed directly. It never panics on any input.

use super::TwinOptions;
use super::clients::{self, Clients, StepWait};
use super::functions;
use super::model::Model;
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
}

impl Response {
    fn now(bytes: Vec<u8>) -> Self {
        Self { bytes, hold: None }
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

pub struct TwinState {
    pub(super) simulation: Simulation,
    pub(super) clients: Clients,
    pub(super) model: Model,
    pub(super) info: Value,
    realtime: bool,
    log: bool,
}

impl TwinState {
    pub fn new(options: &TwinOptions) -> Self {
        Self {
            model: Model::new(&options.robot_alias, &options.scene.robot),
            simulation: Simulation::new(options.scene.clone(), options.seed, options.stop_after),
            clients: Clients::default(),
            info: functions::sim_info(),
            realtime: options.realtime,
            log: options.log,
        }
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

    /// Answers one request.
    pub fn handle(&mut self, request: &[u8], now: Instant) -> Response {
        let err = |message: String| Response::now(codec::encode_err(&message));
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
        if func == END {
            if self.clients.end(&uuid) {
                self.note(&format!("client {} left", short(&uuid)));
            }
            return Response::now(codec::encode_empty());
        }
        let args = match arguments(&map) {
            Ok(a) => a,
            Err(message) => return err(format!("in {func}: {message}")),
        };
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
            self.continue_step(&uuid, now)
        } else {
            functions::call(self, &uuid, &func, &args, now)
        };
        match outcome {
            Outcome::Ret(values) => Response::now(codec::encode_ret(&values)),
            Outcome::Err(message) => err(message),
            Outcome::Wait { hold } => Response {
                bytes: codec::encode_wait(),
                hold,
            },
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
        if self.simulation.advance(now) == Advance::StoppedByTwin {
            self.clients.reset_stepping();
            self.note("--stop-after reached: the twin pressed Stop");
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

    pub(super) fn stop_simulation(&mut self, why: &str) {
        if self.simulation.stop() {
            self.note(&format!("simulation stopped {why}"));
        }
        self.clients.reset_stepping();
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

    /// `_*executed*_` after a wait: return once the simulation has moved on — advancing it now
    /// if every stepping client is ready — or wait another round.
    fn continue_step(&mut self, uuid: &str, now: Instant) -> Outcome {
        let Some(wait) = self.clients.get_mut(uuid).and_then(|c| c.step_wait) else {
            // As CoppeliaSim: `_*executed*_` only means something while a call waits.
            return Outcome::Err(format!("No such function: {EXECUTED}"));
        };
        let sim = &self.simulation;
        let moved_on = !wait.was_running
            || !matches!(sim.state(), RunState::Running | RunState::Paused)
            || sim.run_id() != wait.run_id
            || sim.steps() != wait.from_step;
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
        if let Some(c) = self.clients.get_mut(uuid) {
            c.step_wait = None;
        }
        Outcome::Ret(vec![])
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
