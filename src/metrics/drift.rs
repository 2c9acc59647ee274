//! Drift as KITTI's odometry benchmark measures it (`devkit/cpp/evaluate_odometry.cpp`,
//! `calcSequenceErrors`): for every sub-trajectory that starts at a pose and ends at the first
//! pose whose ground-truth path length from it exceeds L, the relative pose error of its end
//! (as in [`super::rpe::relative_error`]) divided by L; averaged per length. KITTI starts a
//! sub-trajectory every 10th frame; here every frame starts one (every sub-trajectory).
//! Lengths suit a room-sized run: 1, 2, 5, 10 m, reported when the run is long enough.
//!
//! Incremental: each length keeps the sub-trajectories still open, oldest first (ground-truth
//! path length only grows, so they close in the order they opened).

use super::rpe::relative_error;
use super::stats::CompensatedSum;
use crate::frames::Pose2;
use serde::Serialize;
use std::collections::VecDeque;

/// The sub-trajectory lengths, metres.
pub const LENGTHS_M: [f64; 4] = [1.0, 2.0, 5.0, 10.0];

/// Drift over the sub-trajectories of one length.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Drift {
    pub length_m: f64,
    /// How many sub-trajectories of this length the run holds (0: the run is too short).
    pub segments: u64,
    /// Mean translation error per metre travelled, percent (None without a segment).
    pub trans_pct: Option<f64>,
    /// Mean heading error per metre travelled, degrees per metre.
    pub rot_deg_per_m: Option<f64>,
}

#[derive(Debug, Clone)]
struct Open {
    /// Ground-truth path length at the start.
    at: f64,
    odo: Pose2,
    gt: Pose2,
}

#[derive(Debug, Clone)]
struct PerLength {
    length: f64,
    open: VecDeque<Open>,
    segments: u64,
    trans: CompensatedSum,
    rot: CompensatedSum,
}

/// Folds poses into KITTI drift for [`LENGTHS_M`].
#[derive(Debug, Clone)]
pub struct DriftAccumulator {
    lengths: Vec<PerLength>,
    path: f64,
    previous_gt: Option<Pose2>,
}

impl Default for DriftAccumulator {
    fn default() -> Self {
        Self::new(&LENGTHS_M)
    }
}

impl DriftAccumulator {
    pub fn new(lengths: &[f64]) -> Self {
        Self {
            lengths: lengths
                .iter()
                .map(|&length| PerLength {
                    length,
                    open: VecDeque::new(),
                    segments: 0,
                    trans: CompensatedSum::default(),
                    rot: CompensatedSum::default(),
                })
                .collect(),
            path: 0.0,
            previous_gt: None,
        }
    }

    pub fn add(&mut self, odo: Pose2, gt: Pose2) {
        if let Some(prev) = self.previous_gt {
            self.path += (gt.position() - prev.position()).length();
        }
        self.previous_gt = Some(gt);
        for l in &mut self.lengths {
            // KITTI's lastFrameFromSegmentLength: the first pose with dist > dist_first + L.
            while let Some(first) = l.open.front() {
                if self.path <= first.at + l.length {
                    break;
                }
                let (t, r) = relative_error(first.odo, first.gt, odo, gt);
                l.trans.add(t / l.length);
                l.rot.add(r / l.length);
                l.segments += 1;
                l.open.pop_front();
            }
            l.open.push_back(Open {
                at: self.path,
                odo,
                gt,
            });
        }
    }

    /// A new segment (after a restart): no sub-trajectory spans the break.
    pub fn restart(&mut self) {
        self.previous_gt = None;
        for l in &mut self.lengths {
            l.open.clear();
        }
    }

    pub fn drift(&self) -> Vec<Drift> {
        self.lengths
            .iter()
            .map(|l| {
                let n = l.segments as f64;
                let mean = |s: &CompensatedSum| (l.segments > 0).then(|| s.value() / n);
                Drift {
                    length_m: l.length,
                    segments: l.segments,
                    trans_pct: mean(&l.trans).map(|v| 100.0 * v),
                    rot_deg_per_m: mean(&l.rot),
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scale_error_on_a_straight_line_is_its_drift() {
        // GT drives 0.125 m per frame along x; odometry believes 0.15625 m (25 % too far; both
        // exact in binary, so the path lengths are too): every sub-trajectory's error is 25 %
        // of the path it covers.
        let mut d = DriftAccumulator::new(&[1.0, 2.0]);
        for i in 0..31 {
            let i = i as f64;
            d.add(
                Pose2::new(0.15625 * i, 0.0, 0.0),
                Pose2::new(0.125 * i, 0.0, 0.0),
            );
        }
        let drift = d.drift();
        // 3.75 m of path; a sub-trajectory ends at the first pose *beyond* L: L + 0.125 m, 9
        // frames on for 1 m (starts 0..=21), 17 for 2 m (starts 0..=13).
        for (dr, expected_segments) in drift.iter().zip([22, 14]) {
            assert_eq!(dr.segments, expected_segments, "{dr:?}");
            let expected = 100.0 * 0.25 * (dr.length_m + 0.125) / dr.length_m;
            assert!((dr.trans_pct.unwrap() - expected).abs() < 1e-9, "{dr:?}");
            assert_eq!(dr.rot_deg_per_m, Some(0.0));
        }
    }

    #[test]
    fn too_short_a_run_has_no_segment_and_restarts_do_not_span() {
        let mut d = DriftAccumulator::new(&[1.0]);
        d.add(Pose2::ORIGIN, Pose2::ORIGIN);
        d.add(Pose2::new(0.8, 0.0, 0.0), Pose2::new(0.8, 0.0, 0.0));
        d.restart();
        d.add(Pose2::ORIGIN, Pose2::ORIGIN);
        d.add(Pose2::new(0.8, 0.0, 0.0), Pose2::new(0.8, 0.0, 0.0));
        let dr = d.drift()[0];
        assert_eq!(dr.segments, 0);
        assert_eq!(dr.trans_pct, None);
    }
}
