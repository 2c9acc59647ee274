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

use crate::coppelia::backend::{BackendOptions, CoppeliaSim};
use crate::estimator::{Estimator, EstimatorConfig};
use crate::frames::{Experiments, Pose2};
use crate::odometry::{InputMode, Integrator, WheelGeometry};
use crate::sim::builtin::BuiltinSim;
use crate::sim::builtin::scene::Scene;
use crate::sim::builtin::world::World;
use crate::sim::drive::{Drive, Program, Turn};
use crate::sim::{Sample, SimEvent, Simulator};
use crate::umbmark::Umbmark;
use crate::uncertainty::{Consistency, ConsistencyAccumulator, DEFAULT_K, WheelNoise};
use glam::DVec2;
use serde::Serialize;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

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
        _ => DEFAULT_PAUSE,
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

/// Steps in one lap of `drive` (planned with `nominal`) at steps of `dt`, ending in its last
/// pause (the robot at rest).
pub fn lap_steps(drive: &Drive, nominal: WheelGeometry, dt: f64) -> u64 {
    match Program::from_drive(drive, nominal) {
        Program::Scripted(schedule) => (schedule.period() / dt).floor() as u64,
        Program::Braitenberg(_) => 0,
    }
}

/// One run of one square.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SquareRun {
    pub direction: &'static str,
    /// The noise seed (built-in simulator) or the lap's index (CoppeliaSim).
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

fn name(direction: Turn) -> &'static str {
    match direction {
        Turn::Cw => "cw",
        Turn::Ccw => "ccw",
    }
}

/// Drives `steps` steps of a started simulator through the estimator (odometry using
/// `wheels`): the lap's paths and its return error.
pub fn drive_lap(
    sim: &mut dyn Simulator,
    steps: u64,
    wheels: WheelGeometry,
    direction: Turn,
    seed: u64,
) -> anyhow::Result<SquareRun> {
    let first: Sample = sim.initial()?;
    let (mut est, rec0) = Estimator::start(estimator_config(wheels), &first);
    let point = |p: Pose2| [p.x, p.y];
    let (mut gt_path, mut odo_path) = (vec![point(rec0.gt)], vec![point(rec0.odo)]);
    let mut last = rec0;
    let mut consistency = ConsistencyAccumulator::default();
    for _ in 0..steps {
        let sample = match sim.step()? {
            SimEvent::Sample(s) => s,
            SimEvent::Restarted(_) | SimEvent::Stopped => anyhow::bail!(
                "the simulation was stopped or restarted during a calibration lap; run \
                 `odolab calibrate` again"
            ),
        };
        last = est.update(&sample);
        consistency.add(&last.error, &last.covariance);
        gt_path.push(point(last.gt));
        odo_path.push(point(last.odo));
    }
    sim.finish()?;
    Ok(SquareRun {
        direction: name(direction),
        seed,
        return_error_m: (last.gt.position() - last.odo.position()).to_array(),
        gt_path,
        odo_path,
        consistency,
    })
}

/// Drives one lap of `scene`'s square on the built-in simulator with noise seed `seed`,
/// odometry using `wheels`.
pub fn run_square(scene: &Scene, seed: u64, wheels: WheelGeometry) -> SquareRun {
    let mut sim = BuiltinSim::new(scene.clone(), Some(seed));
    let nominal = sim.geometry();
    let direction = match scene.drive {
        Drive::Square { direction, .. } => direction,
        _ => Turn::Ccw,
    };
    let steps = lap_steps(&scene.drive, nominal.wheels(), nominal.dt);
    drive_lap(&mut sim, steps, wheels, direction, seed)
        .expect("the built-in simulator neither fails nor stops")
}

/// Where the laps are driven.
pub trait Laps {
    /// Lap `index` (0-based) of the square in `direction`, odometry using `wheels`.
    fn lap(
        &mut self,
        direction: Turn,
        index: u64,
        wheels: WheelGeometry,
    ) -> anyhow::Result<SquareRun>;
}

/// The built-in simulator: the scenes' squares, lap i with noise seed `first_seed + i`.
pub struct BuiltinLaps<'a> {
    pub cw: &'a Scene,
    pub ccw: &'a Scene,
    pub first_seed: u64,
}

impl Laps for BuiltinLaps<'_> {
    fn lap(
        &mut self,
        direction: Turn,
        index: u64,
        wheels: WheelGeometry,
    ) -> anyhow::Result<SquareRun> {
        let scene = match direction {
            Turn::Cw => self.cw,
            Turn::Ccw => self.ccw,
        };
        Ok(run_square(
            scene,
            self.first_seed.wrapping_add(index),
            wheels,
        ))
    }
}

/// CoppeliaSim (or `odolab serve-sim`): each lap starts the simulation, drives the square with
/// odolab's `square` program (planned with the geometry CoppeliaSim reports) and stops it, so
/// the robot starts every lap where the scene puts it.
pub struct CoppeliaLaps {
    pub options: BackendOptions,
    pub drive: SquareDrive,
    pub stop: Arc<AtomicBool>,
}

impl Laps for CoppeliaLaps {
    fn lap(
        &mut self,
        direction: Turn,
        index: u64,
        wheels: WheelGeometry,
    ) -> anyhow::Result<SquareRun> {
        let program = Drive::Square {
            side: self.drive.side,
            direction,
            speed: self.drive.speed,
            turn_speed: self.drive.turn_speed,
            pause: DEFAULT_PAUSE,
        };
        let options = BackendOptions {
            program: Some(program),
            ..self.options.clone()
        };
        let mut sim = CoppeliaSim::connect(&options, self.stop.clone())?;
        let read = sim.geometry();
        let steps = lap_steps(&program, read.wheels(), read.dt);
        let lap = drive_lap(&mut sim, steps, wheels, direction, index);
        if lap.is_err() {
            let _ = sim.finish();
        }
        lap
    }
}

/// The pause between the moves of a square, seconds (the motors come to rest).
pub const DEFAULT_PAUSE: f64 = 0.5;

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

/// Drives `runs` laps of each square with odometry's geometry `wheels`.
pub fn measure(
    laps: &mut dyn Laps,
    side: f64,
    runs: u32,
    wheels: WheelGeometry,
) -> anyhow::Result<Phase> {
    let mut drive = |direction: Turn| -> anyhow::Result<Vec<SquareRun>> {
        (0..u64::from(runs))
            .map(|i| laps.lap(direction, i, wheels))
            .collect()
    };
    let cw = drive(Turn::Cw)?;
    let ccw = drive(Turn::Ccw)?;
    let errors = |runs: &[SquareRun]| runs.iter().map(SquareRun::error).collect::<Vec<_>>();
    let umbmark = Umbmark::from_errors(side, &errors(&cw), &errors(&ccw), &wheels)
        .ok_or_else(|| anyhow::anyhow!("no laps were driven"))?;
    let mut all = ConsistencyAccumulator::default();
    for run in cw.iter().chain(&ccw) {
        all.merge(&run.consistency);
    }
    Ok(Phase {
        wheels,
        cw,
        ccw,
        umbmark,
        consistency: all.figures(DEFAULT_K),
    })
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
/// laps: on the built-in simulator the same seeds, so the same noise).
pub fn calibrate(
    laps: &mut dyn Laps,
    side: f64,
    runs: u32,
    wheels: WheelGeometry,
) -> anyhow::Result<Calibration> {
    let before = measure(laps, side, runs, wheels)?;
    let corrected = before.umbmark.corrected(&wheels);
    let after = measure(laps, side, runs, corrected)?;
    let k = after.consistency.k_for_consistent_nees;
    Ok(Calibration {
        before,
        corrected,
        after,
        fitted_noise: WheelNoise { k_l: k, k_r: k },
    })
}
