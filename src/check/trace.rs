//! What a check observed: every simulation step the student's program drove, with ground truth,
//! odolab's reference odometry from the same wheel readings the program received, and what the
//! program published. Pure data: `check`'s observer fills it, [`super::diagnosis`] and
//! [`super::verdict`] read it.

use crate::frames::ExperimentParams;
use crate::frames::Pose2;
use crate::odometry::{Integrator, WheelGeometry};

/// What the student's program published for one step (the latest value seen at that step).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Published {
    /// t as published (signal.odolab.pose[0]) or the sim time (older float signals).
    pub t: f64,
    pub pose: Pose2,
}

/// One simulation step as odolab observed it while the program drove the twin.
#[derive(Debug, Clone, PartialEq)]
pub struct ObservedStep {
    pub step: u64,
    /// Simulation time after the step, s.
    pub sim_time: f64,
    /// Ground truth in the robot's initial frame.
    pub gt: Pose2,
    /// odolab's reference odometry integrated from the same wheel readings the program received.
    pub reference: Pose2,
    /// The wheel angular velocities (rad/s) the program read this step (getJointVelocity), if it read them.
    pub omega_read: Option<(f64, f64)>,
    /// The joint angles (rad) the program read this step (getJointPosition), if it read them.
    pub angle_read: Option<(f64, f64)>,
    /// The last commanded target velocities (rad/s) (setJointTargetVelocity), left/right.
    pub commanded: Option<(f64, f64)>,
    /// The student's estimate at this step, if any was published so far. (The diagnosis
    /// compares it with the reference at the step whose sim_time its `t` names; failing that,
    /// at the step it was first seen at, or up to three before.)
    pub student: Option<Published>,
    /// The student's published E1, E2, E3 points [x, y] at this step, if published.
    pub student_experiments: Option<[[f64; 2]; 3]>,
}

/// A whole check run.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckTrace {
    pub steps: Vec<ObservedStep>,
    /// The geometry the twin's scene has (what a correct program reads).
    pub wheels: WheelGeometry,
    /// The simulation time step, s.
    pub dt: f64,
    /// The integrator the reference used.
    pub integrator: Integrator,
    /// ROT_DEG, TX, TY the correct E1–E3 are computed with.
    pub experiment: ExperimentParams,
}
