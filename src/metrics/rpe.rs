//! Relative pose error as `evo_rpe` computes it (`evo.core.metrics.RPE`, not aligned, consecutive
//! pairs): for a pair (i, j) the error pose E = (Q_i⁻¹·Q_j)⁻¹·(P_i⁻¹·P_j), Q ground truth, P
//! odometry; the translation part is ‖t(E)‖ and the rotation part the angle of R(E) in degrees
//! (`-r trans_part`, `-r angle_deg`). Pairs are chosen as `evo.core.filters` chooses them:
//! every frame and the next (`--delta 1 --delta_unit f`), or, by path length travelled along
//! the *estimate* (evo's default, `pairs_from_reference` off), pose 0 and each pose at which
//! the path since the previous chosen pose reaches delta metres (`--delta 1 --delta_unit m`;
//! evo's `--delta_tol` only matters with `--all_pairs`).

use crate::frames::{Pose2, wrap_pi};
use glam::DVec2;

/// The translation (m) and rotation (deg) parts of the relative error of one pair.
pub fn relative_error(odo_i: Pose2, gt_i: Pose2, odo_j: Pose2, gt_j: Pose2) -> (f64, f64) {
    let (tp, a) = relative(odo_i, odo_j);
    let (tq, b) = relative(gt_i, gt_j);
    // t(E) = R(Q_rel)ᵀ·(t_P − t_Q): a rotation, so its norm is ‖t_P − t_Q‖.
    ((tp - tq).length(), wrap_pi(a - b).abs().to_degrees())
}

/// i⁻¹·j: the translation in i's frame and the rotation angle.
fn relative(i: Pose2, j: Pose2) -> (DVec2, f64) {
    let d = j.position() - i.position();
    let (s, c) = i.yaw.sin_cos();
    (
        DVec2::new(c * d.x + s * d.y, -s * d.x + c * d.y),
        j.yaw - i.yaw,
    )
}

/// Chooses pairs by path length along odometry, one pose at a time (evo's consecutive
/// `filter_pairs_by_path`): [`MetrePairs::add`] returns the pair's first pose when the pose
/// given closes one.
#[derive(Debug, Clone)]
pub struct MetrePairs {
    delta: f64,
    path: f64,
    previous: Option<Pose2>,
    /// The last chosen pose: (odo, gt).
    anchor: Option<(Pose2, Pose2)>,
}

impl MetrePairs {
    pub fn new(delta: f64) -> Self {
        Self {
            delta,
            path: 0.0,
            previous: None,
            anchor: None,
        }
    }

    /// The next pose; Some(first pose of the pair) when this pose closes a pair.
    pub fn add(&mut self, odo: Pose2, gt: Pose2) -> Option<(Pose2, Pose2)> {
        let Some(previous) = self.previous.replace(odo) else {
            // Pose 0 is always chosen.
            self.anchor = Some((odo, gt));
            return None;
        };
        self.path += (odo.position() - previous.position()).length();
        if self.path >= self.delta {
            self.path = 0.0;
            return self.anchor.replace((odo, gt));
        }
        None
    }

    /// A new segment (after a restart): no pair spans the break.
    pub fn restart(&mut self) {
        *self = Self::new(self.delta);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pure_offset_has_no_relative_error() {
        // Both drive 1 m along x; odometry is 0.5 m to the side all the way.
        let (t, r) = relative_error(
            Pose2::new(0.0, 0.5, 0.0),
            Pose2::ORIGIN,
            Pose2::new(1.0, 0.5, 0.0),
            Pose2::new(1.0, 0.0, 0.0),
        );
        assert_eq!((t, r), (0.0, 0.0));
    }

    #[test]
    fn the_error_is_measured_in_the_first_pose_frame() {
        // GT goes 1 m ahead while facing +y (so 1 m along world y); odometry believes it went
        // 1.1 m ahead and turned by 0.1 rad: in i's frame, 0.1 m too far and 0.1 rad off.
        let yaw = std::f64::consts::FRAC_PI_2;
        let (t, r) = relative_error(
            Pose2::new(5.0, 5.0, yaw),
            Pose2::new(0.0, 0.0, yaw),
            Pose2::new(5.0, 6.1, yaw + 0.1),
            Pose2::new(0.0, 1.0, yaw),
        );
        assert!((t - 0.1).abs() < 1e-12, "{t}");
        assert!((r - 0.1f64.to_degrees()).abs() < 1e-12, "{r}");
    }

    #[test]
    fn metre_pairs_follow_evos_filter() {
        // Odometry steps 0.4 m each: path 0.4, 0.8, 1.2 → pose 3 closes (0, 3); then 0.4, 0.8,
        // 1.2 again → pose 6 closes (3, 6).
        let mut pairs = MetrePairs::new(1.0);
        let pose = |i: usize| Pose2::new(0.4 * i as f64, 0.0, 0.0);
        let closed: Vec<(usize, f64)> = (0..8)
            .filter_map(|i| pairs.add(pose(i), pose(i)).map(|(a, _)| (i, a.x)))
            .collect();
        assert_eq!(closed.len(), 2);
        assert_eq!(closed[0].0, 3);
        assert_eq!(closed[0].1, 0.0);
        assert_eq!(closed[1].0, 6);
        assert!((closed[1].1 - 1.2).abs() < 1e-12);
    }
}
