//! The `sim.*` functions the twin emulates, their argument checks, and `zmqRemoteApi.info`.
//!
//! Errors are worded as CoppeliaSim words them (`in sim.getObject: object does not exist…`,
//! `No such function: …`); a function that is not listed here does not exist for the twin.

use super::args::Args;
use super::clients::WaitUntil;
use super::objects;
use super::observe::Quantity;
use super::params;
use super::properties;
use super::sensors;
use super::signals::SIGNAL_PREFIX;
use super::state::{Outcome, TwinState};
use crate::coppelia::codec::{Value, as_i64, get, int, text};
use crate::coppelia::{consts, sim_names};
use std::time::Instant;

/// The emulated `sim` functions of the scene, stepping and logging (README lists the same);
/// [`properties::FUNCTIONS`] are the signal functions. [`served`] lists them all.
pub const SIM_FUNCTIONS: &[&str] = &[
    "getObject",
    "getObjectHandle",
    "getObjectAlias",
    "getObjectParent",
    "getJointPosition",
    "getJointVelocity",
    "setJointTargetVelocity",
    "getShapeGeomInfo",
    "getSimulationTime",
    "getSimulationTimeStep",
    "getSimulationState",
    "setStepping",
    "step",
    "wait",
    "waitForSignal",
    "setJointTargetPosition",
    "getJointTargetPosition",
    "setJointPosition",
    "startSimulation",
    "pauseSimulation",
    "stopSimulation",
    "setThreadSwitchTiming",
    "addLog",
];

/// Every `sim` function the twin serves.
pub fn served() -> impl Iterator<Item = &'static str> {
    SIM_FUNCTIONS
        .iter()
        .chain(properties::FUNCTIONS)
        .chain(objects::FUNCTIONS)
        .chain(sensors::FUNCTIONS)
        .chain(params::FUNCTIONS)
        .copied()
}

/// The largest wheel speed the twin accepts, rad/s (the physics is not made for more).
pub const MAX_TARGET_VELOCITY: f64 = 1.0e4;

/// `zmqRemoteApi.info("sim")`: `{name: {func: {}} | {const: value}}` — every function and
/// constant of CoppeliaSim's `sim` ([`sim_names`]), served or not, so attribute lookups succeed
/// as against CoppeliaSim; calling one the twin does not simulate answers an error saying so.
pub fn sim_info() -> Value {
    let mut functions: Vec<&str> = sim_names::FUNCTIONS
        .iter()
        .copied()
        .chain(served())
        .collect();
    functions.sort_unstable();
    functions.dedup();
    let mut map: Vec<(Value, Value)> = functions
        .into_iter()
        .map(|f| {
            (
                text(f),
                Value::Map(vec![(text("func"), Value::Map(vec![]))]),
            )
        })
        .collect();
    map.extend(
        constants().map(|(name, v)| (text(name), Value::Map(vec![(text("const"), int(v))]))),
    );
    Value::Map(map)
}

/// Every constant of `sim`: CoppeliaSim's, then the older names the twin also knows
/// ([`consts::ALL`] entries CoppeliaSim no longer lists, e.g. `pure_primitive_cylinder`).
pub fn constants() -> impl Iterator<Item = (&'static str, i64)> {
    let listed = |n: &str| sim_names::CONSTANTS.iter().any(|(m, _)| *m == n);
    sim_names::CONSTANTS
        .iter()
        .copied()
        .chain(consts::ALL.iter().copied().filter(move |(n, _)| !listed(n)))
}

/// A `sim` constant's value by name.
pub fn constant(name: &str) -> Option<i64> {
    constants().find(|(n, _)| *n == name).map(|(_, v)| v)
}

/// The level of an `addLog` verbosity (its low 12 bits; `sim.verbosity_undecorated` 0xf000 and
/// `sim.verbosity_onlyterminal` 0x10000 may be or-ed in).
fn verbosity_name(verbosity: i64) -> Option<&'static str> {
    if verbosity < 0 || verbosity & !0x1ffff != 0 {
        return None;
    }
    Some(match verbosity & 0xfff {
        // Only flags (CoppeliaSim's C++ client logs with a bare sim.verbosity_undecorated).
        0 if verbosity != 0 => "default",
        100 => "none",
        200 => "errors",
        300 => "warnings",
        400 => "loadinfos",
        410 => "questions",
        420 => "scripterrors",
        430 => "scriptwarnings",
        450 => "scriptinfos",
        500 => "infos",
        600 => "debug",
        700 => "trace",
        800 => "tracelua",
        900 => "traceall",
        _ => return None,
    })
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

fn floats(xs: &[f64]) -> Value {
    Value::Array(xs.iter().map(|&x| Value::Float(x)).collect())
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
                    .and_then(constant)
                    .map_or(Value::Null, int),
            }])
        }),
        "sim.wait" => {
            // sim-1: `float timeLeft = sim.wait(float dt, bool simulationTime=true)`.
            let checked = args.count(1, 2).and_then(|()| {
                let dt = args.number(0)?;
                let sim_time = match args.present(1) {
                    None => true,
                    Some(_) => args.boolean(1)?,
                };
                Ok((dt, sim_time))
            });
            return match checked {
                Ok((dt, sim_time)) => state.begin_wait(uuid, dt, sim_time),
                Err(e) => Outcome::Err(e),
            };
        }
        "sim.waitForSignal" => {
            // sim-1: `waitForSignal(target, sigName)` loops `sim.getProperty(target, 'signal.'
            // .. sigName, {noError = true})` and `sim.step()` until the signal exists, then
            // returns its value; a first argument that is not a number is the name of a legacy
            // signal (`getInt32Signal(name) or getFloatSignal(name) or getStringSignal(name)`,
            // a second argument then unused).
            let checked = args.count(1, 2).and_then(|()| match args.present(0) {
                Some(Value::Text(_)) => Ok(WaitUntil::LegacySignal(args.string(0)?)),
                _ => {
                    let target = properties::target_at(&args, 0, state)?;
                    let name = args.string(1)?;
                    Ok(WaitUntil::Signal(target, format!("{SIGNAL_PREFIX}{name}")))
                }
            });
            return match checked {
                Ok(until) => state.begin_signal_wait(uuid, until),
                Err(e) => Outcome::Err(e),
            };
        }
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
            Some(name) if properties::FUNCTIONS.contains(&name) => {
                properties::call(state, &args, name)
                    .unwrap_or_else(|| Err(format!("No such function: {func}")))
            }
            Some(name) if objects::FUNCTIONS.contains(&name) => objects::call(state, &args, name)
                .unwrap_or_else(|| Err(format!("No such function: {func}"))),
            Some(name) if sensors::FUNCTIONS.contains(&name) => sensors::call(state, &args, name)
                .unwrap_or_else(|| Err(format!("No such function: {func}"))),
            Some(name) if params::FUNCTIONS.contains(&name) => {
                params::call(state, &args, name, now)
                    .unwrap_or_else(|| Err(format!("No such function: {func}")))
            }
            Some("getJointForce") => Err(args.error(
                "the odolab twin does not simulate sim.getJointForce: it has no dynamics engine \
                 (its wheels follow their target speed with a first-order lag, without masses, \
                 inertia or friction), so there is no motor torque to report; CoppeliaSim's is \
                 the torque its dynamics engine applies to hold the target velocity.",
            )),
            // CoppeliaSim has it; the twin does not simulate it: a failing call, as the add-on
            // reports one, never a made-up value.
            Some(name) if sim_names::FUNCTIONS.contains(&name) => Err(args.error(format!(
                "the odolab twin does not simulate sim.{name} (it serves the calls of P3DX \
                 programs: see the twin's API coverage in the guide, docs/src/coppeliasim.md)."
            ))),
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
        // `int handle = sim.getObject(string path, map options={})`; sim-1 keeps the older
        // `sim.getObjectHandle`, which also finds deprecated object names (no leading `/`,
        // `.` or `:`). sim-1's Lua turns the options {index, proxy, noError} into
        // `sim._getObject(path, index = -1, proxy = -1, noError and 1 or 0)`.
        "getObject" | "getObjectHandle" => {
            args.count(1, 2)?;
            let path = args.string(0)?;
            let (no_error, index, proxy) = match args.present(1) {
                Some(Value::Map(m)) => {
                    let int_option = |key: &str| -> Result<i64, String> {
                        match get(m, key) {
                            None | Some(Value::Null) | Some(Value::Bool(false)) => Ok(-1),
                            Some(v) => as_i64(v).ok_or_else(|| {
                                args.error(format!(
                                    "one of the function's argument type is not correct \
                                     (option `{key}`: an integer expected)."
                                ))
                            }),
                        }
                    };
                    (
                        !matches!(
                            get(m, "noError"),
                            None | Some(Value::Null) | Some(Value::Bool(false))
                        ),
                        int_option("index")?,
                        int_option("proxy")?,
                    )
                }
                Some(_) => return Err(args.wrong_type(1, "a map of options")),
                None => (false, -1, -1),
            };
            let from = if proxy == -1 {
                // A remote client is unassociated code: no object of its own.
                None
            } else {
                match state.model.by_handle(proxy) {
                    Some(o) => Some(o.part),
                    None => return Err(args.error("proxy object does not exist.")),
                }
            };
            let is_path = path.starts_with(['/', '.', ':']);
            let found = if is_path {
                state.model.find(&path, index, from)
            } else if name == "getObjectHandle" {
                state.model.find_name(&path, index)
            } else {
                None
            };
            match found {
                Some(o) => Ok(vec![int(o.handle)]),
                None if no_error => Ok(vec![int(-1)]),
                None => {
                    let what = if name == "getObjectHandle" && !is_path {
                        "object does not exist, or alias/path is ill formatted.".to_owned()
                    } else {
                        format!("object does not exist, or alias/path ('{path}') is ill formatted.")
                    };
                    Err(args.error(format!(
                        "{what}\nobjects in this scene: {}",
                        state.model.paths().join(", ")
                    )))
                }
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
        "getJointPosition" | "getJointVelocity" => {
            args.count(1, 1)?;
            let s = state.simulation.current();
            let side = args.motor(0, state)?;
            let (quantity, value) = match (name, side) {
                ("getJointPosition", _) => (
                    Quantity::Position,
                    state.model.joint_position(side, state.simulation.sim()),
                ),
                (_, 0) => (Quantity::Velocity, s.omega_l),
                _ => (Quantity::Velocity, s.omega_r),
            };
            state.served_read(uuid, side, quantity, value);
            Ok(vec![Value::Float(value)])
        }
        "setJointTargetVelocity" => {
            // A third argument (motion parameters) is accepted and ignored.
            args.count(2, 3)?;
            let side = args.motor(0, state)?;
            let v = args.number(1)?;
            if v.abs() > MAX_TARGET_VELOCITY {
                return Err(args.error(format!(
                    "target velocity {v} is out of range (the odolab twin accepts |v| <= \
                     {MAX_TARGET_VELOCITY} rad/s)."
                )));
            }
            state.set_wheel_target(side, v);
            Ok(vec![])
        }
        "setJointTargetPosition" => {
            // coppeliaSimLib's simSetJointTargetPosition: a joint in dynamic mode stores the
            // target; only its position controller would use it, and the P3DX's motors run in
            // velocity control, so the wheels go on as before. (A third argument, motion
            // parameters, only concerns kinematic joints.)
            args.count(2, 3)?;
            let side = args.motor(0, state)?;
            let p = args.number(1)?;
            state.set_target_position(side, p);
            Ok(vec![])
        }
        "getJointTargetPosition" => {
            args.count(1, 1)?;
            let side = args.motor(0, state)?;
            Ok(vec![Value::Float(state.target_positions()[side])])
        }
        "setJointPosition" => {
            // coppeliaSimLib's simSetJointPosition sets the joint's position (the motors are
            // not in a kinematic motion). During a run the dynamics engine owns a dynamic
            // joint: at the next step it reports its own angle again, so the value shows until
            // then; set while stopped it is the scene's, and every run starts from it.
            args.count(2, 2)?;
            let side = args.motor(0, state)?;
            let p = args.number(1)?;
            state.set_joint_position(side, p);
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
            verbosity_name(verbosity).ok_or_else(|| {
                args.error(format!(
                    "invalid verbosity level {verbosity} (sim.verbosity_errors, _warnings, \
                     _scriptinfos, …, optionally | sim.verbosity_undecorated)."
                ))
            })?;
            // CoppeliaSim's console shows messages up to its verbosity (infos by default);
            // debug and trace messages are not shown.
            if verbosity & 0xfff <= consts::VERBOSITY_INFOS {
                state.note(&format!("[addLog {verbosity}] {message}"));
            }
            Ok(vec![])
        }
        other => Err(format!("No such function: sim.{other}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_twins_own_constants_agree_with_coppeliasims_table() {
        for (name, value) in consts::ALL {
            if let Some((_, v)) = sim_names::CONSTANTS.iter().find(|(n, _)| n == name) {
                assert_eq!(v, value, "sim.{name}");
            }
        }
        assert_eq!(constant("handleflag_wxyzquat"), Some(0x0100_0000));
        assert_eq!(constant("handle_scene"), Some(-12));
        assert_eq!(constant("objfloatparam_objbbox_max_x"), Some(18));
        assert_eq!(constant("pure_primitive_cylinder"), Some(5));
    }

    #[test]
    fn every_served_function_is_one_of_coppeliasims() {
        for f in served() {
            assert!(sim_names::FUNCTIONS.contains(&f), "sim.{f}");
        }
    }
}
