//! The 16 ultrasonic sensors as CoppeliaSim's proximity sensors: `sim.readProximitySensor`,
//! `sim.checkProximitySensor`, `sim.handleProximitySensor`, answered from the built-in
//! simulator's sonar model (a fan of rays standing in for the cone, 1 m range) against the
//! scene's walls and obstacles.
//!
//! As CoppeliaSim returns them (`luaScriptFunctions.cpp`): `result, distance, detectedPoint,
//! detectedObjectHandle, detectedSurfaceNormal`, the point and the normal in the sensor's own
//! frame (it detects along its +z); nothing detected is `0, 0.0, {0, 0, 0}, -1, {0, 0, 0}`.
//! The main script handles every sensor once per simulation step, so a reading is the state of
//! the last step; while the simulation is stopped no sensor has been handled and
//! `readProximitySensor` reads nothing.

use super::args::Args;
use super::model::Part;
use super::simulation::RunState;
use super::state::TwinState;
use crate::coppelia::codec::{Value, int};
use crate::coppelia::consts;
use crate::sim::builtin::sonar;
use glam::DVec2;

pub const FUNCTIONS: &[&str] = &[
    "readProximitySensor",
    "checkProximitySensor",
    "handleProximitySensor",
    "resetProximitySensor",
];

fn floats(xs: &[f64]) -> Value {
    Value::Array(xs.iter().map(|&x| Value::Float(x)).collect())
}

fn nothing() -> Vec<Value> {
    vec![
        int(0),
        Value::Float(0.0),
        floats(&[0.0; 3]),
        int(-1),
        floats(&[0.0; 3]),
    ]
}

fn sensor(args: &Args, i: usize, state: &TwinState) -> Result<usize, String> {
    match args.object(i, state)? {
        Part::Sonar(k) => Ok(k),
        _ => Err(args.error("invalid proximity sensor handle.")),
    }
}

/// What sensor `k` detects now; only `only` (a world shape) if given.
fn detect(state: &TwinState, k: usize, only: Option<usize>) -> Vec<Value> {
    let sim = state.simulation.sim();
    let pose = sim.current().gt_world;
    let Some(echo) = sonar::echo(sim.world(), pose, k) else {
        return nothing();
    };
    if only.is_some_and(|s| s != echo.hit.shape) {
        return nothing();
    }
    let (s, c) = echo.off_axis.sin_cos();
    let d = echo.distance;
    // The sensor frame: z along its heading, x to its left (heading + 90°), y up.
    let heading = pose.yaw + sonar::LAYOUT[k].2.to_radians();
    let z = DVec2::from_angle(heading);
    let x = DVec2::from_angle(heading + std::f64::consts::FRAC_PI_2);
    let n = echo.hit.normal;
    vec![
        int(1),
        Value::Float(d),
        floats(&[d * s, 0.0, d * c]),
        int(state.model.solid_handle(echo.hit.shape)),
        floats(&[n.dot(x), 0.0, n.dot(z)]),
    ]
}

/// Runs proximity sensor function `name`; `None` if it is not one.
pub fn call(state: &mut TwinState, args: &Args, name: &str) -> Option<Result<Vec<Value>, String>> {
    if !FUNCTIONS.contains(&name) {
        return None;
    }
    let running = state.simulation.state() != RunState::Stopped;
    Some((|| match name {
        "readProximitySensor" => {
            args.count(1, 1)?;
            let k = sensor(args, 0, state)?;
            Ok(if running {
                detect(state, k, None)
            } else {
                nothing()
            })
        }
        "handleProximitySensor" => {
            args.count(1, 1)?;
            if args.int(0)? == consts::HANDLE_ALL {
                // Every sensor handled: they are, each step, already.
                return Ok(nothing());
            }
            let k = sensor(args, 0, state)?;
            Ok(detect(state, k, None))
        }
        "resetProximitySensor" => {
            args.count(1, 1)?;
            if args.int(0)? != consts::HANDLE_ALL {
                sensor(args, 0, state)?;
            }
            Ok(vec![])
        }
        _ => {
            // checkProximitySensor(sensor, entity): an entity is one object or sim.handle_all.
            args.count(2, 2)?;
            let k = sensor(args, 0, state)?;
            let entity = args.int(1)?;
            if entity == consts::HANDLE_ALL {
                return Ok(detect(state, k, None));
            }
            let part = args.object(1, state)?;
            Ok(match part {
                Part::Solid(shape) => detect(state, k, Some(shape)),
                // The floor is below the sonar ring; the robot's own parts are not detectable
                // by its sensors.
                _ => nothing(),
            })
        }
    })())
}
