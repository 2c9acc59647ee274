//! The UMBmark experiment: drive the clockwise and counter-clockwise squares N times each (on
//! the built-in simulator or CoppeliaSim, each lap a source opened by `crate::source`), measure
//! every run's return-position error against ground truth, and conclude with [`Umbmark`].
//! `command` wires it to the CLI, the terminal, the JSON and the geometry file; `lesson` is its
//! recording.
//!
//! The squares are the simulator's open-loop `square` program, planned with the nominal geometry;
//! odometry (the estimator, fed exactly as in `run`) believes a square that closes up to what it
//! measures, the true robot drives what its true wheels and track make of it. The return error is
//! ε = GT − ODO at the end of the lap, in the initial frame: what UMBmark measures.

pub mod command;
pub mod lesson;

use crate::error::bad_input;
use crate::estimator::{Estimator, EstimatorConfig};
use crate::frames::{Experiments, Pose2};
use crate::odometry::{InputMode, Integrator, WheelGeometry};
use crate::sim::arena::Arena;
use crate::sim::drive::{Drive, Program, Turn};
use crate::sim::{Sample, SimEvent, Simulator, SourceProvenance};
use crate::source::{self, Source};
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

impl SquareDrive {
    /// The `square` program driving this square in `direction`, resting `pause` seconds
    /// between its moves.
    pub fn program(&self, direction: Turn, pause: f64) -> Drive {
        Drive::Square {
            side: self.side,
            direction,
            speed: self.speed,
            turn_speed: self.turn_speed,
            pause,
        }
    }

    /// The pause of a scene's own drive program when it is a square (else [`DEFAULT_PAUSE`]):
    /// the square driven keeps the rests its scene gives the motors.
    pub fn pause_of(drive: Option<Drive>) -> f64 {
        match drive {
            Some(Drive::Square { pause, .. }) => pause,
            _ => DEFAULT_PAUSE,
        }
    }
}

/// Refused with a message if the `side` m square in `direction`, driven from the start of
/// `scene` (its start pose `start` in the world, its `arena` in the initial frame), does not keep
/// the robot inside the arena: the planned square, every 5 cm.
pub fn square_fits(
    arena: &Arena,
    start: Pose2,
    scene: &str,
    direction: Turn,
    side: f64,
) -> Result<(), String> {
    // The plan in the initial frame: from the origin, heading 0.
    let mut heading = 0.0_f64;
    let mut corner = DVec2::ZERO;
    for _ in 0..4 {
        let dir = DVec2::from_angle(heading);
        let samples = (side / 0.05).ceil() as usize;
        for k in 0..=samples {
            let p = corner + dir * (side * k as f64 / samples as f64);
            if arena.blocks(p) {
                // Said in the scene's own (world) coordinates, where its author placed it.
                let at = DVec2::new(start.x, start.y) + DVec2::from_angle(start.yaw).rotate(p);
                return Err(format!(
                    "a {side} m square from the start of scene `{scene}` ({:.2}, {:.2}) leaves \
                     its arena (it reaches ({:.2}, {:.2})); accepted: a side that fits, e.g. {} m",
                    start.x, start.y, at.x, at.y, DEFAULT_SIDE
                ));
            }
        }
        corner += dir * side;
        heading += direction.sign() * std::f64::consts::FRAC_PI_2;
    }
    Ok(())
}

/// A square scene as [`SourceLaps`] drives it, with what the simulator tells of it.
#[derive(Debug, Clone)]
pub struct SquareScene {
    /// The built-in simulator on the scene, its drive program the square.
    pub source: Source,
    /// The scene's noise seed.
    pub seed: u64,
    /// The scene's true robot.
    pub truth: Option<WheelGeometry>,
}

/// The built-in simulator's scene `scene` (a file or a built-in name) driving the square
/// `drive` in `direction`, keeping the rests of the scene's own square program; refused (bad
/// input, naming `flag`) if the square leaves the scene's arena.
pub fn square_scene(
    flag: &str,
    scene: &str,
    direction: Turn,
    drive: SquareDrive,
) -> anyhow::Result<SquareScene> {
    let base = Source::Builtin {
        scene: scene.to_owned(),
        seed: None,
        drive: None,
    };
    // Nothing to interrupt: the built-in simulator opens at once.
    let mut sim = source::open(&base, Arc::new(AtomicBool::new(false)))?;
    let start = sim.initial()?.gt_world;
    if let Some(arena) = sim.arena() {
        square_fits(&arena, start, &sim.name(), direction, drive.side)
            .map_err(|e| bad_input(format!("--side {} ({flag}): {e}", drive.side)))?;
    }
    // The noise seed it runs with when none is given: the scene's own.
    let SourceProvenance::Builtin { seed, .. } = sim.provenance() else {
        anyhow::bail!("scene `{scene}` did not open on the built-in simulator");
    };
    Ok(SquareScene {
        source: Source::Builtin {
            scene: scene.to_owned(),
            seed: None,
            drive: Some(drive.program(direction, SquareDrive::pause_of(sim.drive()))),
        },
        seed,
        truth: sim.true_wheels(),
    })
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

/// Laps driven on sources opened from settings, one source per lap so that every lap starts
/// where the scene puts the robot: the built-in simulator on the square's scene, lap i with noise
/// seed `first_seed + i`; CoppeliaSim (or `odolab serve-sim`), where each lap starts the
/// simulation, drives the square with odolab's program (planned with the geometry CoppeliaSim
/// reports) and stops it.
pub struct SourceLaps {
    /// The clockwise and counter-clockwise squares' sources, their drive programs set to the
    /// squares (for CoppeliaSim, `BackendOptions::program`).
    pub cw: Source,
    pub ccw: Source,
    /// The built-in simulator's noise seed of lap 0 (unused for CoppeliaSim).
    pub first_seed: u64,
    /// Ctrl-C: ends a CoppeliaSim lap between two steps.
    pub stop: Arc<AtomicBool>,
}

impl Laps for SourceLaps {
    fn lap(
        &mut self,
        direction: Turn,
        index: u64,
        wheels: WheelGeometry,
    ) -> anyhow::Result<SquareRun> {
        let mut lap = match direction {
            Turn::Cw => self.cw.clone(),
            Turn::Ccw => self.ccw.clone(),
        };
        // What the lap is known by: its noise seed on the built-in simulator, else its index.
        let (label, program) = match &mut lap {
            Source::Builtin { seed, drive, .. } => {
                let s = self.first_seed.wrapping_add(index);
                *seed = Some(s);
                (s, *drive)
            }
            Source::Coppelia(options) => (index, options.program),
        };
        let program =
            program.ok_or_else(|| anyhow::anyhow!("a calibration lap's source has no square"))?;
        let mut sim = source::open(&lap, self.stop.clone())?;
        let read = sim.geometry();
        let steps = lap_steps(&program, read.wheels(), read.dt);
        let run = drive_lap(sim.as_mut(), steps, wheels, direction, label);
        if run.is_err() {
            let _ = sim.finish();
        }
        run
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
