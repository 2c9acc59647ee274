//! The `sim.*` functions the twin emulates, their argument checks, and `zmqRemoteApi.info`.
//!
//! Errors are worded as CoppeliaSim words them (`in sim.getObject: object does not exist…`,
//! `No such function: …`); a function that is not listed here does not exist for the twin.

use super::model::{Part, PathError};
use super::state::{Outcome, TwinState};
use crate::coppelia::codec::{Value, as_f64, as_i64, as_text, get, int, kind, text};
use crate::coppelia::consts;
use glam::{DAffine3, DQuat, EulerRot};
use std::time::Instant;

/// Every emulated `sim` function (README lists the same).
pub const SIM_FUNCTIONS: &[&str] = &[
    "getObject",
    "getObjectAlias",
    "getObjectParent",
    "getObjectPosition",
    "getObjectOrientation",
    "getObjectQuaternion",
    "getObjectPose",
    "getJointPosition",
    "getJointVelocity",
    "setJointTargetVelocity",
    "getShapeGeomInfo",
    "getSimulationTime",
    "getSimulationTimeStep",
    "getSimulationState",
    "setStepping",
    "step",
    "startSimulation",
    "pauseSimulation",
    "stopSimulation",
    "setThreadSwitchTiming",
    "addLog",
];

/// The largest wheel speed the twin accepts, rad/s (the physics is not made for more).
pub const MAX_TARGET_VELOCITY: f64 = 1.0e4;

/// `zmqRemoteApi.info("sim")`: `{name: {func: {}} | {const: value}}`.
pub fn sim_info() -> Value {
    let mut map: Vec<(Value, Value)> = SIM_FUNCTIONS
        .iter()
        .map(|f| {
            (
                text(f),
                Value::Map(vec![(text("func"), Value::Map(vec![]))]),
            )
        })
        .collect();
    map.extend(
        consts::ALL
            .iter()
            .map(|(name, v)| (text(name), Value::Map(vec![(text("const"), int(*v))]))),
    );
    Value::Map(map)
}

/// `sim`, or a versioned `sim-N`.
fn is_sim_module(module: &str) -> bool {
    match module.split_once('-') {
        None => module == "sim",
        Some((name, version)) => {
            name == "sim" && !version.is_empty() && version.chars().all(|c| c.is_ascii_digit())
        }
    }
}

/// A call's arguments, with CoppeliaSim-worded checks.
struct Args<'a> {
    func: &'a str,
    values: &'a [Value],
}

impl Args<'_> {
    fn error(&self, message: impl std::fmt::Display) -> String {
        format!("in {}: {message}", self.func)
    }

    fn count(&self, min: usize, max: usize) -> Result<(), String> {
        let n = self.values.len();
        if n < min {
            Err(self.error(format!("not enough arguments ({n} given, {min} expected).")))
        } else if n > max {
            Err(self.error(format!(
                "too many arguments ({n} given, at most {max} expected)."
            )))
        } else {
            Ok(())
        }
    }

    fn wrong_type(&self, i: usize, expected: &str) -> String {
        let got = self.values.get(i).map_or("nothing", kind);
        self.error(format!(
            "one of the function's argument type is not correct (argument {}: {expected} \
             expected, got {got}).",
            i + 1
        ))
    }

    fn present(&self, i: usize) -> Option<&Value> {
        self.values.get(i).filter(|v| !matches!(v, Value::Null))
    }

    fn int(&self, i: usize) -> Result<i64, String> {
        self.present(i)
            .and_then(as_i64)
            .ok_or_else(|| self.wrong_type(i, "an integer"))
    }

    fn int_or(&self, i: usize, default: i64) -> Result<i64, String> {
        match self.present(i) {
            None => Ok(default),
            Some(_) => self.int(i),
        }
    }

    fn number(&self, i: usize) -> Result<f64, String> {
        let x = self
            .present(i)
            .and_then(as_f64)
            .ok_or_else(|| self.wrong_type(i, "a number"))?;
        if x.is_finite() {
            Ok(x)
        } else {
            Err(self.error(format!("argument {} is not a finite number.", i + 1)))
        }
    }

    fn string(&self, i: usize) -> Result<String, String> {
        self.present(i)
            .and_then(as_text)
            .ok_or_else(|| self.wrong_type(i, "a string"))
    }

    /// Lua truthiness: everything but false and nil is true.
    fn truthy(&self, i: usize) -> bool {
        !matches!(
            self.values.get(i),
            None | Some(Value::Null) | Some(Value::Bool(false))
        )
    }

    /// An object handle that exists.
    fn object(&self, i: usize, state: &TwinState) -> Result<Part, String> {
        let h = self.int(i)?;
        state
            .model
            .by_handle(h)
            .map(|o| o.part)
            .ok_or_else(|| self.error(format!("object does not exist (handle {h}).")))
    }

    fn joint(&self, i: usize, state: &TwinState) -> Result<Part, String> {
        let part = self.object(i, state)?;
        if part.is_joint() {
            Ok(part)
        } else {
            Err(self.error("object is not a joint."))
        }
    }

    /// A `relativeTo` handle: the world (-1, the default), the parent (-11) or an object.
    fn frame(&self, i: usize, of: Part, state: &TwinState) -> Result<Option<Part>, String> {
        match self.int_or(i, consts::HANDLE_WORLD)? {
            consts::HANDLE_WORLD => Ok(None),
            consts::HANDLE_PARENT => {
                let parent = state.model.parent_handle(of);
                Ok(state.model.by_handle(parent).map(|o| o.part))
            }
            _ => self.object(i, state).map(Some),
        }
    }
}

fn floats(xs: &[f64]) -> Value {
    Value::Array(xs.iter().map(|&x| Value::Float(x)).collect())
}

fn pose_of(args: &Args, state: &TwinState) -> Result<DAffine3, String> {
    args.count(1, 2)?;
    let part = args.object(0, state)?;
    let frame = args.frame(1, part, state)?;
    Ok(state.model.pose_in(part, frame, state.simulation.sim()))
}

/// Runs `sim.<name>` (or a `zmqRemoteApi.` function) for client `uuid`.
pub fn call(
    state: &mut TwinState,
    uuid: &str,
    func: &str,
    values: &[Value],
    now: Instant,
) -> Outcome {
    let args = Args { func, values };
    let result = match func {
        // The add-on: `local pos = vname:find("-") if pos then vname = vname:sub(1, pos - 1)
        // end; _G[vname] = require(name)`: `sim-2` (a versioned module) is served as `sim`.
        "zmqRemoteApi.require" => args.count(1, 1).and_then(|()| {
            let module = args.string(0)?;
            if is_sim_module(&module) {
                Ok(vec![])
            } else {
                Err(format!(
                    "module '{module}' not found: the odolab twin emulates only the `sim` module \
                     (also as sim-N)"
                ))
            }
        }),
        // The add-on: `if type(obj) == 'string' then obj = zmqRemoteApi.getField(obj) end;
        // if type(obj) ~= 'table' then return obj end`: an unknown name is nil (`[null]` on the
        // wire), a constant its value.
        "zmqRemoteApi.info" => args.count(1, 1).and_then(|()| {
            let name = args.string(0)?;
            Ok(vec![match name.as_str() {
                "sim" => state.info.clone(),
                _ => name
                    .strip_prefix("sim.")
                    .and_then(|c| consts::ALL.iter().find(|(n, _)| *n == c))
                    .map_or(Value::Null, |(_, v)| int(*v)),
            }])
        }),
        "sim.step" => {
            // `client.step(wait)` of older clients sends the wait flag.
            return match args.count(0, 1) {
                Ok(()) => state.begin_step(uuid),
                Err(e) => Outcome::Err(e),
            };
        }
        _ => match func.strip_prefix("sim.") {
            Some(name) if SIM_FUNCTIONS.contains(&name) => {
                sim_function(state, uuid, &args, name, now)
            }
            _ => Err(format!("No such function: {func}")),
        },
    };
    match result {
        Ok(values) => Outcome::Ret(values),
        Err(message) => Outcome::Err(message),
    }
}

fn sim_function(
    state: &mut TwinState,
    uuid: &str,
    args: &Args,
    name: &str,
    now: Instant,
) -> Result<Vec<Value>, String> {
    match name {
        "getObject" => {
            // An optional options map ({index, proxy, noError}); only noError changes anything.
            args.count(1, 2)?;
            let path = args.string(0)?;
            let no_error = match args.present(1) {
                Some(Value::Map(m)) => matches!(get(m, "noError"), Some(Value::Bool(true))),
                Some(_) => return Err(args.wrong_type(1, "a map of options")),
                None => false,
            };
            match state.model.find(&path) {
                Ok(o) => Ok(vec![int(o.handle)]),
                Err(_) if no_error => Ok(vec![int(-1)]),
                Err(PathError::NotFound) => Err(args.error(format!(
                    "object does not exist, or alias/path is ill formatted: '{path}'.\n\
                     objects in this scene: {}",
                    state.model.paths().join(", ")
                ))),
                Err(PathError::Unsupported) => Err(args.error(format!(
                    "object does not exist, or alias/path is ill formatted: '{path}' (the odolab \
                     twin resolves absolute paths and unique aliases; no relative paths, \
                     wildcards or indices)."
                ))),
            }
        }
        "getObjectAlias" => {
            args.count(1, 2)?;
            let part = args.object(0, state)?;
            args.int_or(1, -1)?;
            Ok(vec![text(&state.model.object(part).alias)])
        }
        "getObjectParent" => {
            args.count(1, 1)?;
            let part = args.object(0, state)?;
            Ok(vec![int(state.model.parent_handle(part))])
        }
        "getObjectPosition" => {
            let pose = pose_of(args, state)?;
            Ok(vec![floats(&pose.translation.to_array())])
        }
        "getObjectOrientation" => {
            let pose = pose_of(args, state)?;
            let (a, b, g) = DQuat::from_affine3(&pose).to_euler(EulerRot::XYZ);
            Ok(vec![floats(&[a, b, g])])
        }
        "getObjectQuaternion" => {
            let q = DQuat::from_affine3(&pose_of(args, state)?);
            Ok(vec![floats(&[q.x, q.y, q.z, q.w])])
        }
        "getObjectPose" => {
            let pose = pose_of(args, state)?;
            let (p, q) = (pose.translation, DQuat::from_affine3(&pose));
            Ok(vec![floats(&[p.x, p.y, p.z, q.x, q.y, q.z, q.w])])
        }
        "getJointPosition" => {
            args.count(1, 1)?;
            let s = state.simulation.current();
            Ok(vec![Value::Float(match args.joint(0, state)? {
                Part::LeftMotor => s.angle_l,
                _ => s.angle_r,
            })])
        }
        "getJointVelocity" => {
            args.count(1, 1)?;
            let s = state.simulation.current();
            Ok(vec![Value::Float(match args.joint(0, state)? {
                Part::LeftMotor => s.omega_l,
                _ => s.omega_r,
            })])
        }
        "setJointTargetVelocity" => {
            // A third argument (motion parameters) is accepted and ignored.
            args.count(2, 3)?;
            let joint = args.joint(0, state)?;
            let v = args.number(1)?;
            if v.abs() > MAX_TARGET_VELOCITY {
                return Err(args.error(format!(
                    "target velocity {v} is out of range (the odolab twin accepts |v| <= \
                     {MAX_TARGET_VELOCITY} rad/s)."
                )));
            }
            let side = joint.side().expect("a joint has a side");
            state.simulation.sim_mut().set_wheel_target(side, v);
            Ok(vec![])
        }
        "getShapeGeomInfo" => {
            args.count(1, 1)?;
            let part = args.object(0, state)?;
            if !part.is_shape() {
                return Err(args.error("object is not a shape."));
            }
            let (result, pure, dims) = state.model.shape_geom_info(part);
            Ok(vec![int(result), int(pure), floats(&dims)])
        }
        "getSimulationTime" => {
            args.count(0, 0)?;
            Ok(vec![Value::Float(state.simulation.time())])
        }
        "getSimulationTimeStep" => {
            args.count(0, 0)?;
            Ok(vec![Value::Float(state.simulation.dt())])
        }
        "getSimulationState" => {
            args.count(0, 0)?;
            Ok(vec![int(state.simulation.state_code())])
        }
        "setStepping" => {
            args.count(1, 1)?;
            Ok(vec![int(state.set_stepping(uuid, args.truthy(0)))])
        }
        "startSimulation" => {
            args.count(0, 0)?;
            state.start_simulation(now);
            Ok(vec![])
        }
        "pauseSimulation" => {
            args.count(0, 0)?;
            state.pause_simulation();
            Ok(vec![])
        }
        "stopSimulation" => {
            // An optional wait flag (CoppeliaSim 4.6+); stopping is immediate here.
            args.count(0, 1)?;
            state.stop_simulation("by a client");
            Ok(vec![])
        }
        "setThreadSwitchTiming" => {
            // The add-on's own version: seconds of request window (0 = never leave the loop).
            args.count(1, 1)?;
            let x = args.number(0)?;
            let which = state.set_thread_switch_timing(x);
            state.note(&format!(
                "sim.setThreadSwitchTiming({x}): request window {x} s {which}"
            ));
            Ok(vec![])
        }
        "addLog" => {
            args.count(2, 2)?;
            let verbosity = args.int(0)?;
            let message = args.string(1)?;
            state.note(&format!("[addLog {verbosity}] {message}"));
            Ok(vec![])
        }
        other => Err(format!("No such function: sim.{other}")),
    }
}
