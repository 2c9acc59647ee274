//! The 16 ultrasonic sensors as CoppeliaSim's proximity sensors: `sim.readProximitySensor`,
//! `sim.checkProximitySensor`, `sim.handleProximitySensor`, answered from the built-in
//! simulator's sonar model (a fan of rays standing in for the cone, 1 m range) against the
//! scene's walls and obstacles.
//!
//! As CoppeliaSim returns them (`luaScriptFunctions.cpp`): `result, distance, detectedPoint,
//! detectedObjectHandle, detectedSurfaceNormal`, the point and the normal in the sensor's own
//! frame (it detects along its +z); nothing detected is `0, 0.0, {0, 0, 0}, -1, {0, 0, 0}`.
//!
//! When readings change (coppeliaSimLib's `simReadProximitySensor` returns the sensor's stored
//! result, `simHandleProximitySensor` and `simCheckProximitySensor` compute one): the main
//! script handles every sensor once per step, after the motion, so `readProximitySensor` reads
//! where the last step left the robot — a teleport shows after the next step; before a run's
//! first step (and while stopped) no sensor has been handled and it reads nothing.
//! `handleProximitySensor(sim.handle_all)` handles all sixteen now (each then reads its new
//! result) and returns the closest detection; one sensor alone is refused, as CoppeliaSim
//! refuses a sensor not tagged for explicit handling (the stock model's are not).
//! `checkProximitySensor` computes now, against one object or all, and stores nothing.

use super::args::Args;
use super::model::Part;
use super::state::TwinState;
use crate::coppelia::codec::{Value, int};
use crate::coppelia::consts;
use crate::frames::Pose2;
use crate::sim::builtin::sonar;
use glam::DVec2;

pub const FUNCTIONS: &[&str] = &[
    "readProximitySensor",
    "checkProximitySensor",
    "handleProximitySensor",
    "resetProximitySensor",
];

/// `sim.handle_all_except_explicit`.
const HANDLE_ALL_EXCEPT_EXPLICIT: i64 = -3;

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

/// What sensor `k` detects with the base at `pose`; only `only` (a world shape) if given, and
/// only closer than `threshold`.
fn detect(
    state: &TwinState,
    k: usize,
    pose: Pose2,
    only: Option<usize>,
    threshold: f64,
) -> Vec<Value> {
    let sim = state.simulation.sim();
    let Some(echo) = sonar::echo(sim.world(), pose, k) else {
        return nothing();
    };
    if only.is_some_and(|s| s != echo.hit.shape) || echo.distance >= threshold {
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
    let now = state.simulation.sim().current().gt_world;
    Some((|| match name {
        "readProximitySensor" => {
            args.count(1, 1)?;
            let k = sensor(args, 0, state)?;
            Ok(match state.sensed[k] {
                Some(pose) => detect(state, k, pose, None, f64::INFINITY),
                None => nothing(),
            })
        }
        "handleProximitySensor" => {
            args.count(1, 1)?;
            // coppeliaSimLib's simHandleProximitySensor: a handle >= 0 is one sensor
            // (explicit handling: refused, the stock sensors are not tagged for it; not a
            // sensor: -1, without an error); any negative handle (sim.handle_all,
            // sim.handle_all_except_explicit) handles every sensor.
            if args.int(0)? >= 0 {
                return match args.object(0, state) {
                    Ok(Part::Sonar(_)) => {
                        Err(args.error("object not tagged for explicit handling."))
                    }
                    _ => {
                        let mut r = nothing();
                        r[0] = int(-1);
                        Ok(r)
                    }
                };
            }
            // Every sensor handled now; the closest detection of all is returned.
            state.sensed = [Some(now); 16];
            let closest = (0..16)
                .map(|k| detect(state, k, now, None, f64::INFINITY))
                .filter(|r| r[0] == int(1))
                .min_by(|a, b| {
                    let d = |r: &Vec<Value>| match r[1] {
                        Value::Float(x) => x,
                        _ => f64::INFINITY,
                    };
                    d(a).total_cmp(&d(b))
                });
            Ok(closest.unwrap_or_else(nothing))
        }
        "resetProximitySensor" => {
            // simResetProximitySensor: sim.handle_all or sim.handle_all_except_explicit
            // resets every sensor; one sensor is explicit handling, refused as in
            // handleProximitySensor.
            args.count(1, 1)?;
            let h = args.int(0)?;
            if h == consts::HANDLE_ALL || h == HANDLE_ALL_EXCEPT_EXPLICIT {
                state.sensed = [None; 16];
                return Ok(vec![]);
            }
            sensor(args, 0, state)?;
            Err(args.error("object not tagged for explicit handling."))
        }
        _ => {
            // checkProximitySensor(sensor, entity, options, threshold, maxNormal): an entity
            // is one object or sim.handle_all; a threshold above 0 limits the distance.
            args.count(2, 5)?;
            let k = sensor(args, 0, state)?;
            let entity = args.int(1)?;
            args.int_or(2, -1)?;
            let threshold = match args.present(3) {
                Some(_) if args.number(3)? > 0.0 => args.number(3)?,
                _ => f64::INFINITY,
            };
            if args.present(4).is_some() {
                args.number(4)?;
            }
            if entity == consts::HANDLE_ALL {
                return Ok(detect(state, k, now, None, threshold));
            }
            let part = args.object(1, state)?;
            Ok(match part {
                Part::Solid(shape) => detect(state, k, now, Some(shape), threshold),
                // The floor is below the sonar ring; the robot's own parts are not detectable
                // by its sensors.
                _ => nothing(),
            })
        }
    })())
}
