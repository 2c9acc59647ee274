//! The UMBmark experiment on the built-in simulator: drive the clockwise and counter-clockwise
//! squares N times each, measure every run's return-position error against ground truth, and
//! conclude with [`Umbmark`]. `command` wires it to the CLI, the terminal, the JSON, the geometry
//! file and the recording.
//!
//! The squares are the simulator's open-loop `square` program, planned with the nominal geometry;
//! odometry (the estimator, fed exactly as in `run`) believes a square that closes up to what it
//! measures, the true robot drives what its true wheels and track make of it. The return error is
//! ε = GT − ODO at the end of the lap, in the initial frame: what UMBmark measures.

pub mod command;

use crate::estimator::{Estimator, EstimatorConfig};
use crate::frames::{Experiments, Pose2};
use crate::odometry::{InputMode, Integrator, WheelGeometry};
use crate::sim::Sample;
use crate::sim::builtin::BuiltinSim;
use crate::sim::builtin::scene::Scene;
use crate::sim::builtin::world::World;
use crate::sim::drive::{Drive, Program, Turn};
use crate::umbmark::Umbmark;
use crate::uncertainty::{Consistency, ConsistencyAccumulator, DEFAULT_K, WheelNoise};
use glam::DVec2;
use serde::Serialize;

/// How the squares are driven.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SquareDrive {
    /// Side of the square, metres.
    pub side: f64,
    /// Wheel speed on the legs, rad/s.
    pub speed: f64,
    /// Wheel speed turning in place, rad/s.
    pub turn_speed: f64,
}

/// The scene `base` (a square scene) driving the square `drive` in `direction`; refused with a
/// message if the square does not fit the arena from the scene's start.
pub fn square_scene(base: &Scene, direction: Turn, drive: SquareDrive) -> Result<Scene, String> {
    let pause = match base.drive {
        Drive::Square { pause, .. } => pause,
        _ => 0.5,
    };
    let mut scene = base.clone();
    scene.drive = Drive::Square {
        side: drive.side,
        direction,
        speed: drive.speed,
        turn_speed: drive.turn_speed,
        pause,
    };
    let world = World::from_scene(&scene);
    let start = DVec2::new(scene.start.x, scene.start.y);
    let mut heading = scene.start.yaw_deg.to_radians();
    let mut corner = start;
    // The planned square, every 5 cm, must keep the robot's disc off the walls and obstacles.
    for _ in 0..4 {
        let dir = DVec2::from_angle(heading);
        let samples = (drive.side / 0.05).ceil() as usize;
        for k in 0..=samples {
            let p = corner + dir * (drive.side * k as f64 / samples as f64);
            if world.collides(p.x, p.y, scene.truth.collision_radius) {
                return Err(format!(
                    "a {} m square from the start of scene `{}` ({:.2}, {:.2}) leaves its arena \
                     (it reaches ({:.2}, {:.2})); accepted: a side that fits, e.g. {} m",
                    drive.side, scene.name, start.x, start.y, p.x, p.y, DEFAULT_SIDE
                ));
            }
        }
        corner += dir * drive.side;
        heading += direction.sign() * std::f64::consts::FRAC_PI_2;
    }
    Ok(scene)
}

/// The default square side, metres (the paper's 4 m).
pub const DEFAULT_SIDE: f64 = 4.0;

/// Steps in one lap of the square, ending in its last pause (the robot at rest).
pub fn lap_steps(scene: &Scene) -> u64 {
    let nominal = WheelGeometry::symmetric(scene.robot.wheel_radius, scene.robot.half_track);
    match Program::from_drive(&scene.drive, nominal) {
        Program::Scripted(schedule) => (schedule.period() / scene.robot.dt).floor() as u64,
        Program::Braitenberg(_) => 0,
    }
}

/// One run of one square.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SquareRun {
    pub direction: &'static str,
    pub seed: u64,
    /// ε = GT − ODO at the end, metres (initial frame).
    pub return_error_m: [f64; 2],
    /// The GT and ODO paths, one point per step (initial frame).
    #[serde(skip)]
    pub gt_path: Vec<[f64; 2]>,
    #[serde(skip)]
    pub odo_path: Vec<[f64; 2]>,
    /// GT against ODO's covariance over the lap.
    #[serde(skip)]
    pub consistency: ConsistencyAccumulator,
}

impl SquareRun {
    pub fn error(&self) -> DVec2 {
        DVec2::from_array(self.return_error_m)
    }
}

/// The estimator as `calibrate` runs it: exact arcs, so that what is measured is the robot's
/// error, not the integrator's.
fn estimator_config(wheels: WheelGeometry) -> EstimatorConfig {
    EstimatorConfig {
        wheels,
        noise: WheelNoise::default(),
        integrator: Integrator::Exact,
        input: InputMode::Velocity,
        experiments: Experiments::new(0.0, 0.0, 0.0),
    }
}

/// Drives one lap of `scene`'s square with noise seed `seed`, odometry using `wheels`.
pub fn run_square(scene: &Scene, seed: u64, wheels: WheelGeometry) -> SquareRun {
    let mut sim = BuiltinSim::new(scene.clone(), Some(seed));
    let first: Sample = sim.current();
    let (mut est, rec0) = Estimator::start(estimator_config(wheels), &first);
    let point = |p: Pose2| [p.x, p.y];
    let (mut gt_path, mut odo_path) = (vec![point(rec0.gt)], vec![point(rec0.odo)]);
    let mut last = rec0;
    let mut consistency = ConsistencyAccumulator::default();
    for _ in 0..lap_steps(scene) {
        last = est.update(&sim.advance());
        consistency.add(&last.error, &last.covariance);
        gt_path.push(point(last.gt));
        odo_path.push(point(last.odo));
    }
    let direction = match scene.drive {
        Drive::Square {
            direction: Turn::Cw,
            ..
        } => "cw",
        _ => "ccw",
    };
    SquareRun {
        direction,
        seed,
        return_error_m: (last.gt.position() - last.odo.position()).to_array(),
        gt_path,
        odo_path,
        consistency,
    }
}

/// N runs of each square with one geometry, and what UMBmark concludes from them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Phase {
    /// The geometry odometry used.
    pub wheels: WheelGeometry,
    pub cw: Vec<SquareRun>,
    pub ccw: Vec<SquareRun>,
    pub umbmark: Umbmark,
    /// GT against ODO's covariance (k = the default) over every lap.
    pub consistency: Consistency,
}

/// Runs `runs` laps of each square (seeds `first_seed`, `first_seed + 1`, …) with odometry's
/// geometry `wheels`.
pub fn measure(
    cw: &Scene,
    ccw: &Scene,
    side: f64,
    runs: u32,
    first_seed: u64,
    wheels: WheelGeometry,
) -> Phase {
    let laps = |scene: &Scene| -> Vec<SquareRun> {
        (0..u64::from(runs))
            .map(|i| run_square(scene, first_seed.wrapping_add(i), wheels))
            .collect()
    };
    let (cw, ccw) = (laps(cw), laps(ccw));
    let errors = |runs: &[SquareRun]| runs.iter().map(SquareRun::error).collect::<Vec<_>>();
    let umbmark = Umbmark::from_errors(side, &errors(&cw), &errors(&ccw), &wheels)
        .expect("at least one run of each square");
    let mut all = ConsistencyAccumulator::default();
    for run in cw.iter().chain(&ccw) {
        all.merge(&run.consistency);
    }
    Phase {
        wheels,
        cw,
        ccw,
        umbmark,
        consistency: all.figures(DEFAULT_K),
    }
}

/// The whole calibration: the runs before, the corrected geometry, the runs after.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    pub before: Phase,
    pub corrected: WheelGeometry,
    pub after: Phase,
    /// k_l = k_r that makes the corrected laps' mean NEES 2 (what is left after calibration is
    /// what the error model should describe).
    pub fitted_noise: WheelNoise,
}

/// Measures with `wheels`, corrects, and measures again with the corrected geometry (the same
/// seeds, so the same noise).
pub fn calibrate(
    cw: &Scene,
    ccw: &Scene,
    side: f64,
    runs: u32,
    first_seed: u64,
    wheels: WheelGeometry,
) -> Calibration {
    let before = measure(cw, ccw, side, runs, first_seed, wheels);
    let corrected = before.umbmark.corrected(&wheels);
    let after = measure(cw, ccw, side, runs, first_seed, corrected);
    let k = after.consistency.k_for_consistent_nees;
    Calibration {
        before,
        corrected,
        after,
        fitted_noise: WheelNoise { k_l: k, k_r: k },
    }
}
