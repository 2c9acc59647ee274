//! The estimator: one [`Sample`] in, one [`StepRecord`] out. It integrates odometry, projects
//! ground truth into the robot's initial frame, computes the errors and applies E1/E2/E3.
//!
//! Pure and deterministic, no I/O: this is where students read the physics.

use crate::frames::{ExperimentPoints, Experiments, Pose2, PoseError, to_initial_frame};
use crate::odometry::{InputMode, Integrator, Odometry, WheelGeometry};
use crate::sim::Sample;
use serde::Serialize;

/// Everything known about one step, ready for the sinks.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StepRecord {
    /// Step index: 0 is the initial state, each simulator step adds one.
    pub step: u64,
    /// Simulation time, seconds.
    pub t: f64,
    /// Simulated seconds since the run started, over every segment (a restart sets the
    /// simulator's time back, not this): what `--duration`, the pacing and the summary count.
    pub elapsed: f64,
    /// This step's own Δt (0 for the initial record).
    pub dt: f64,
    /// Odometry pose in the initial frame.
    pub odo: Pose2,
    /// Ground truth in the initial frame.
    pub gt: Pose2,
    /// odo − gt.
    pub error: PoseError,
    /// The measurement this record was computed from (wheel speeds and angles, the world GT
    /// pose): recordings keep it, so that a replay can compute the record again.
    pub sample: Sample,
    /// E1, E2, E3 applied to the odometry position.
    pub experiments: ExperimentPoints,
}

/// The estimator's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorConfig {
    /// The geometry odometry uses (by default what the simulator reports; `calibrate` corrects
    /// it).
    pub wheels: WheelGeometry,
    pub integrator: Integrator,
    pub input: InputMode,
    pub experiments: Experiments,
}

/// Turns a stream of samples into step records.
#[derive(Debug, Clone)]
pub struct Estimator {
    config: EstimatorConfig,
    initial_gt: Pose2,
    odometry: Odometry,
    /// Sim time of the last record.
    last_t: f64,
    step: u64,
    /// Sim time at the start of the current segment, and the time covered by earlier segments.
    segment_start: f64,
    elapsed_before: f64,
}

impl Estimator {
    /// Starts from `first`: odometry at (0, 0, 0), ground truth measured relative to
    /// `first.gt_world`. Returns the estimator and the initial record (step 0).
    pub fn start(config: EstimatorConfig, first: &Sample) -> (Self, StepRecord) {
        let odometry = Odometry::new(
            config.wheels,
            config.integrator,
            config.input,
            first.wheel_reading(),
        );
        let est = Self {
            config,
            initial_gt: first.gt_world,
            odometry,
            last_t: first.t,
            step: 0,
            segment_start: first.t,
            elapsed_before: 0.0,
        };
        let rec = est.record(first, 0.0);
        (est, rec)
    }

    /// Starts a new segment (after a simulator restart) at `first`, continuing the step count:
    /// odometry and the initial frame are reset, exactly as at the start of a run.
    pub fn restart(&mut self, first: &Sample) -> StepRecord {
        let step = self.step + 1;
        let elapsed_before = self.elapsed_before + (self.last_t - self.segment_start);
        let (fresh, _) = Self::start(self.config, first);
        *self = Self {
            step,
            elapsed_before,
            ..fresh
        };
        self.record(first, 0.0)
    }

    /// The transforms in force.
    pub fn experiments(&self) -> &Experiments {
        &self.config.experiments
    }

    /// New experiment parameters from the next step on (a live change of ROT_DEG, TX, TY).
    pub fn set_experiments(&mut self, experiments: Experiments) {
        self.config.experiments = experiments;
    }

    /// Integrates one step ending at `sample`.
    pub fn update(&mut self, sample: &Sample) -> StepRecord {
        self.step += 1;
        let (_, dt) = self.odometry.update(sample.wheel_reading());
        self.last_t = sample.t;
        self.record(sample, dt)
    }

    fn record(&self, sample: &Sample, dt: f64) -> StepRecord {
        let odo = self.odometry.pose();
        let gt = to_initial_frame(self.initial_gt, sample.gt_world);
        StepRecord {
            step: self.step,
            t: sample.t,
            elapsed: self.elapsed_before + (sample.t - self.segment_start),
            dt,
            odo,
            gt,
            error: PoseError::between(odo, gt),
            sample: *sample,
            experiments: self.config.experiments.apply(odo.position()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config() -> EstimatorConfig {
        EstimatorConfig {
            wheels: WheelGeometry::symmetric(0.0975, 0.1655),
            integrator: Integrator::Euler,
            input: InputMode::Velocity,
            experiments: Experiments::new(90.0, 2.0, 3.0),
        }
    }

    #[test]
    fn initial_record_is_at_the_origin_in_both_frames() {
        let first = Sample {
            t: 3.0,
            gt_world: Pose2::new(-1.2, 0.7, 2.9),
            ..Default::default()
        };
        let (_, rec) = Estimator::start(config(), &first);
        assert_eq!(rec.step, 0);
        assert_eq!(rec.odo, Pose2::ORIGIN);
        assert!(rec.gt.x.abs() < 1e-15 && rec.gt.y.abs() < 1e-15 && rec.gt.yaw == 0.0);
    }

    #[test]
    fn straight_drive_from_a_rotated_start_matches_gt() {
        // The robot starts at (1, 1) facing 135° and drives straight at 2 rad/s for one step.
        let yaw0 = 135f64.to_radians();
        let first = Sample {
            gt_world: Pose2::new(1.0, 1.0, yaw0),
            ..Default::default()
        };
        let (mut est, _) = Estimator::start(config(), &first);
        let d = 0.0975 * 2.0 * 0.05;
        let rec = est.update(&Sample {
            t: 0.05,
            omega_l: 2.0,
            omega_r: 2.0,
            angle_l: 0.1,
            angle_r: 0.1,
            gt_world: Pose2::new(1.0 + d * yaw0.cos(), 1.0 + d * yaw0.sin(), yaw0),
        });
        assert_eq!(rec.step, 1);
        assert!((rec.dt - 0.05).abs() < 1e-15);
        assert!((rec.odo.x - d).abs() < 1e-15 && rec.odo.y == 0.0);
        assert!(rec.error.position_norm() < 1e-15 && rec.error.yaw.abs() < 1e-15);
    }

    #[test]
    fn restart_resets_the_frame_and_continues_the_step_count() {
        let (mut est, _) = Estimator::start(config(), &Sample::default());
        est.update(&Sample {
            t: 0.05,
            omega_l: 1.0,
            omega_r: 2.0,
            ..Default::default()
        });
        let rec = est.restart(&Sample {
            t: 0.0,
            gt_world: Pose2::new(5.0, 5.0, 1.0),
            ..Default::default()
        });
        assert_eq!(rec.step, 2);
        assert_eq!(rec.odo, Pose2::ORIGIN);
        assert!(rec.gt.position().length() < 1e-15);
        // The time covered so far carries over the restart: 0.05 s before it.
        assert_eq!(rec.elapsed, 0.05);
        let next = est.update(&Sample {
            t: 0.05,
            ..Default::default()
        });
        assert_eq!(next.step, 3);
        assert_eq!(next.elapsed, 0.1);
    }
}
