//! Simulation and application parameters (`sim.getInt32Param`, `sim.getBoolParam`,
//! `sim.getFloatParam`) and `sim.getSystemTime`, as far as they mean something for the twin;
//! any other parameter is an error saying the twin does not simulate it.

use super::args::Args;
use super::state::TwinState;
use crate::coppelia::codec::{Value, int};
use std::time::Instant;

pub const FUNCTIONS: &[&str] = &[
    "getInt32Param",
    "getBoolParam",
    "getFloatParam",
    "getSystemTime",
];

// simConst.h.
const FLOATPARAM_SIMULATION_TIME_STEP: i64 = 1;
const FLOATPARAM_DYNAMIC_STEP_SIZE: i64 = 3;
const FLOATPARAM_PHYSICSTIMESTEP: i64 = 5;
const INTPARAM_PROGRAM_VERSION: i64 = 1;
const INTPARAM_DYNAMIC_STEP_DIVIDER: i64 = 7;
const INTPARAM_PLATFORM: i64 = 19;
const INTPARAM_PROGRAM_REVISION: i64 = 30;
const INTPARAM_SPEEDMODIFIER: i64 = 36;
const INTPARAM_PROGRAM_FULL_VERSION: i64 = 39;
const BOOLPARAM_DYNAMICS_HANDLING_ENABLED: i64 = 6;
const BOOLPARAM_DISPLAY_ENABLED: i64 = 16;
const BOOLPARAM_REALTIME_SIMULATION: i64 = 25;
const BOOLPARAM_HEADLESS: i64 = 34;

/// The CoppeliaSim release the twin answers as (the one its names and constants come from).
const VERSION: (i64, i64, i64, i64) = (4, 10, 0, 5);

fn unsimulated(args: &Args, param: i64) -> String {
    args.error(format!(
        "the odolab twin does not simulate parameter {param} (see the twin's API coverage in \
         the guide, docs/src/coppeliasim.md)."
    ))
}

/// Runs parameter function `name`; `None` if it is not one.
pub fn call(
    state: &TwinState,
    args: &Args,
    name: &str,
    now: Instant,
) -> Option<Result<Vec<Value>, String>> {
    if !FUNCTIONS.contains(&name) {
        return None;
    }
    let (major, minor, patch, revision) = VERSION;
    let dt = state.simulation.dt();
    let substep = state.simulation.scene().robot.substep;
    Some((|| match name {
        "getSystemTime" => {
            args.count(0, 0)?;
            // CoppeliaSim: milliseconds since it started, in seconds.
            let ms = now.saturating_duration_since(state.started()).as_millis();
            Ok(vec![Value::Float(ms as f64 / 1000.0)])
        }
        "getFloatParam" => {
            args.count(1, 1)?;
            let p = args.int(0)?;
            Ok(vec![Value::Float(match p {
                FLOATPARAM_SIMULATION_TIME_STEP => dt,
                FLOATPARAM_DYNAMIC_STEP_SIZE | FLOATPARAM_PHYSICSTIMESTEP => substep,
                _ => return Err(unsimulated(args, p)),
            })])
        }
        "getInt32Param" => {
            args.count(1, 1)?;
            let p = args.int(0)?;
            Ok(vec![int(match p {
                INTPARAM_PROGRAM_VERSION => major * 10_000 + minor * 100 + patch,
                INTPARAM_PROGRAM_REVISION => revision,
                INTPARAM_PROGRAM_FULL_VERSION => {
                    (major * 10_000 + minor * 100 + patch) * 100 + revision
                }
                INTPARAM_DYNAMIC_STEP_DIVIDER => (dt / substep).round() as i64,
                // sim.getInt32Param(sim.intparam_platform): 0 Windows, 1 macOS, 2 Linux.
                INTPARAM_PLATFORM => 2,
                INTPARAM_SPEEDMODIFIER => 1,
                _ => return Err(unsimulated(args, p)),
            })])
        }
        _ => {
            args.count(1, 1)?;
            let p = args.int(0)?;
            Ok(vec![Value::Bool(match p {
                BOOLPARAM_REALTIME_SIMULATION => state.realtime(),
                BOOLPARAM_DYNAMICS_HANDLING_ENABLED | BOOLPARAM_HEADLESS => true,
                BOOLPARAM_DISPLAY_ENABLED => false,
                _ => return Err(unsimulated(args, p)),
            })])
        }
    })())
}
