//! What a simulator gives odolab: the geometry read once, then one [`Sample`] per step — and the
//! vocabulary the rest of the program speaks about simulators: [`drive`] programs and the
//! [`arena`]. It knows no wire and no screen: the sources implement [`Simulator`] (the embedded
//! P3DX simulator [`BuiltinSim`], the CoppeliaSim backend `crate::coppelia`, a recording replayed
//! `crate::replay`), and `crate::source` — above them all — builds the one a command reads.
//!
//! The built-in simulator is reached through this module's door: [`BuiltinSim`] and its
//! [`Scene`] are re-exported here, and the module itself is private to the crate, so tests,
//! benches and examples can name only `sim::…`. Inside the crate, only `crate::source` (which
//! opens it, through the same door) and the twin server (`coppelia::server`, built on the
//! built-in simulator by design) use it.

pub mod arena;
pub(crate) mod builtin;
pub mod drive;

pub use builtin::BuiltinSim;
pub use builtin::scene::Scene;

use crate::frames::Pose2;
use crate::odometry::{WheelGeometry, WheelReading};
use arena::Arena;
use serde::Serialize;

/// The built-in simulator's scene when none is named.
pub const DEFAULT_SCENE: &str = "arena";

/// Geometry read from the simulator once, before the run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Geometry {
    /// Wheel radius R, metres.
    pub wheel_radius: f64,
    /// Half-track L_half, metres.
    pub half_track: f64,
    /// Nominal simulation step, seconds.
    pub dt: f64,
}

impl Geometry {
    /// Both wheels of the radius read, and the half-track read.
    pub fn wheels(&self) -> WheelGeometry {
        WheelGeometry::symmetric(self.wheel_radius, self.half_track)
    }
}

/// One simulation step as the simulator reports it.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Sample {
    /// Simulation time, seconds.
    pub t: f64,
    /// Measured wheel angular velocities, rad/s.
    pub omega_l: f64,
    pub omega_r: f64,
    /// Wheel joint angles, rad.
    pub angle_l: f64,
    pub angle_r: f64,
    /// Ground-truth pose of the robot base in the world frame.
    pub gt_world: Pose2,
}

impl Sample {
    pub fn wheel_reading(&self) -> WheelReading {
        WheelReading {
            t: self.t,
            omega_l: self.omega_l,
            omega_r: self.omega_r,
            angle_l: self.angle_l,
            angle_r: self.angle_r,
        }
    }
}

/// What asking a simulator for the next step can bring.
#[derive(Debug, Clone, PartialEq)]
pub enum SimEvent {
    /// One more step.
    Sample(Sample),
    /// The simulation was restarted (its time went back): a new segment starts at this sample.
    Restarted(Sample),
    /// The simulation ended (stopped by the user or the simulator).
    Stopped,
}

/// Anything that can be stepped and read like the P3DX in a simulator.
pub trait Simulator: Send {
    /// The geometry odometry will use (read from the simulator, never hard-coded).
    fn geometry(&self) -> Geometry;
    /// A short name for the recording ("arena", "CoppeliaSim").
    fn name(&self) -> String;
    /// A one-line description of the source for the experiment text ("built-in: arena", …).
    fn describe(&self) -> String;
    /// What a report records about the source (`--summary` JSON's `source`).
    fn provenance(&self) -> SourceProvenance;
    /// The arena in the robot's initial frame, when the simulator knows it.
    fn arena(&self) -> Option<Arena> {
        None
    }
    /// The robot as the simulator truly moves it — its wheels' radii and its half-track —
    /// when the simulator knows and tells (the built-in simulator's scene `[truth]`); None:
    /// unknown (CoppeliaSim reports only the nominal [`Geometry`]).
    fn true_wheels(&self) -> Option<WheelGeometry> {
        None
    }
    /// The drive program the simulator runs the robot with, when it is one of odolab's
    /// ([`drive::Drive`]: the built-in scene's `[drive]`); None: not known here.
    fn drive(&self) -> Option<drive::Drive> {
        None
    }
    /// The state at the start of the run, before the first step.
    fn initial(&mut self) -> anyhow::Result<Sample>;
    /// Advances one step and reads it.
    fn step(&mut self) -> anyhow::Result<SimEvent>;
    /// Holds the wheels at these target speeds (rad/s, left and right), taking them from the
    /// scene's drive program; None gives them back to it (teleoperation).
    fn command_wheels(&mut self, _targets: Option<(f64, f64)>) -> anyhow::Result<()> {
        anyhow::bail!("this simulator cannot be driven by hand yet")
    }
    /// Starts the simulation again from its initial state (the `r` key); returns the first
    /// sample of the new segment.
    fn restart(&mut self) -> anyhow::Result<Sample> {
        anyhow::bail!("this simulator restarts from its own controls")
    }
    /// Parameters the source says the next step was computed with (a replay of a run whose
    /// ROT_DEG, TX or TY changed live); asked before each step.
    fn scheduled_parameters(&mut self) -> Option<crate::frames::ExperimentParams> {
        None
    }
    /// Ends the run on the simulator side (stop the simulation); called once at the end.
    fn finish(&mut self) -> anyhow::Result<()> {
        Ok(())
    }
}

/// Where a run's samples came from, as reports record it.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SourceProvenance {
    /// The built-in simulator: the scene's name, its drive program and the noise seed used.
    Builtin {
        scene: String,
        drive: String,
        seed: u64,
    },
    /// CoppeliaSim (or `odolab serve-sim`) at this ZMQ Remote API URL; `drive`: odolab's
    /// program, or null when the scene's own script drove.
    Coppelia {
        url: String,
        stepping: bool,
        drive: Option<String>,
    },
    /// A replay of a recording; `recorded_source`: the source the recording names.
    Replay {
        recording: String,
        recorded_source: Option<String>,
    },
}
