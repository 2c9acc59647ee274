//! Absolute pose error as `evo_ape` computes it without alignment: odometry and ground truth
//! both start at the origin of the robot's initial frame, so pose i of one is compared with
//! pose i of the other, the initial pose included (evo's `APE.process_data`).

use crate::frames::{Pose2, wrap_pi};

/// `evo_ape` (translation part): ‖p_est − p_ref‖, metres.
pub fn translation_error(odo: Pose2, gt: Pose2) -> f64 {
    (odo.position() - gt.position()).length()
}

/// `evo_ape -r angle_deg`: the angle of the rotation est⁻¹·ref, in [0°, 180°]. About z only,
/// that is |wrap(yaw_odo − yaw_gt)|.
pub fn yaw_error_deg(odo: Pose2, gt: Pose2) -> f64 {
    wrap_pi(odo.yaw - gt.yaw).abs().to_degrees()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_of_one_pose_pair() {
        let gt = Pose2::new(1.0, 2.0, 3.0);
        let odo = Pose2::new(4.0, 6.0, -3.0);
        assert_eq!(translation_error(odo, gt), 5.0);
        // −3 − 3 = −6 rad wraps to 2π − 6 ≈ 0.283 rad.
        let expected = (std::f64::consts::TAU - 6.0).to_degrees();
        assert!((yaw_error_deg(odo, gt) - expected).abs() < 1e-12);
    }
}
