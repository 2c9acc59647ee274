//! What odolab believes of the numbers CoppeliaSim sends at every step: a wheel speed, a joint
//! angle, a pose. A NaN, an infinity or an absurd value (a broken or hostile server, a scene
//! gone wrong) would otherwise flow into the estimator and every sink — NaN extents once made
//! the viewer sink's finish loop for ever — so it is a protocol failure at the step it arrives,
//! as a simulation time that is no time is ([`super::backend`]).
//!
//! Each check returns the reason in words (the value and what is accepted); the backend names
//! the call and the object with it.

use super::api::Pose3;

/// The fastest wheel odolab believes, either way: the P3DX's motors reach about 13 rad/s; a
/// thousand is no wheel.
pub const MAX_WHEEL_SPEED_RAD_S: f64 = 1000.0;

/// The largest joint angle odolab believes, either way. A cyclic joint stays within ±π; a
/// non-cyclic one counts its turns (1e9 rad is 160 million turns, where f64 still resolves
/// a tenth of a microradian).
pub const MAX_JOINT_ANGLE_RAD: f64 = 1e9;

/// The farthest position odolab believes, along any axis: a thousand kilometres.
pub const MAX_POSITION_M: f64 = 1e6;

/// How far from 1 the norm of an orientation quaternion may be: CoppeliaSim sends unit
/// quaternions, exact to float precision.
pub const QUATERNION_NORM_TOLERANCE: f64 = 0.01;

/// A number for a message: `1e308`, not 309 digits; `NaN`, `inf`.
pub fn shown(x: f64) -> String {
    if x.is_finite() && x != 0.0 && !(1e-3..1e6).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// A wheel speed (`sim.getJointVelocity`), rad/s.
pub fn wheel_speed(rad_s: f64) -> Result<f64, String> {
    if rad_s.is_finite() && rad_s.abs() <= MAX_WHEEL_SPEED_RAD_S {
        Ok(rad_s)
    } else {
        Err(format!(
            "{} rad/s is not a wheel speed; accepted: a finite speed of at most \
             {MAX_WHEEL_SPEED_RAD_S} rad/s either way",
            shown(rad_s)
        ))
    }
}

/// A joint angle (`sim.getJointPosition`), rad.
pub fn joint_angle(rad: f64) -> Result<f64, String> {
    if rad.is_finite() && rad.abs() <= MAX_JOINT_ANGLE_RAD {
        Ok(rad)
    } else {
        Err(format!(
            "{} rad is not a joint angle; accepted: a finite angle of at most \
             {MAX_JOINT_ANGLE_RAD:e} rad either way",
            shown(rad)
        ))
    }
}

/// A pose (`sim.getObjectPose`): a position in reach and a unit quaternion.
pub fn pose(p: &Pose3) -> Result<(), String> {
    let list = |xs: &[f64]| xs.iter().map(|&x| shown(x)).collect::<Vec<_>>().join(", ");
    if !p
        .position
        .iter()
        .all(|x| x.is_finite() && x.abs() <= MAX_POSITION_M)
    {
        return Err(format!(
            "the position ({}) m is not a place in a scene; accepted: finite coordinates of at \
             most {MAX_POSITION_M:e} m either way",
            list(&p.position)
        ));
    }
    let norm = p.quaternion.iter().map(|q| q * q).sum::<f64>().sqrt();
    if !(p.quaternion.iter().all(|q| q.is_finite())
        && (norm - 1.0).abs() <= QUATERNION_NORM_TOLERANCE)
    {
        return Err(format!(
            "the orientation ({}) is not a unit quaternion; accepted: four finite numbers \
             (x, y, z, w) of norm 1",
            list(&p.quaternion)
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wheel_speeds_and_angles_are_finite_and_within_reach() {
        assert_eq!(wheel_speed(-12.5), Ok(-12.5));
        assert_eq!(wheel_speed(1000.0), Ok(1000.0));
        for bad in [f64::NAN, f64::INFINITY, -1000.5, 1e300] {
            let e = wheel_speed(bad).unwrap_err();
            assert!(e.contains("is not a wheel speed"), "{e}");
        }
        assert_eq!(
            wheel_speed(f64::NAN).unwrap_err(),
            "NaN rad/s is not a wheel speed; accepted: a finite speed of at most 1000 rad/s \
             either way"
        );
        assert!(wheel_speed(1e300).unwrap_err().starts_with("1e300 rad/s"));
        assert_eq!(joint_angle(-3.1), Ok(-3.1));
        assert_eq!(joint_angle(5e8), Ok(5e8));
        assert!(
            joint_angle(f64::NEG_INFINITY)
                .unwrap_err()
                .starts_with("-inf rad is not")
        );
        assert!(joint_angle(2e9).unwrap_err().contains("at most 1e9 rad"));
    }

    #[test]
    fn a_pose_is_a_place_in_reach_and_a_unit_quaternion() {
        let pose_of = |position, quaternion| Pose3 {
            position,
            quaternion,
        };
        let turned = std::f64::consts::FRAC_1_SQRT_2;
        assert!(pose(&pose_of([1.0, -2.0, 0.1], [0.0, 0.0, turned, turned])).is_ok());
        let e = pose(&pose_of([2e6, 0.0, 0.1], [0.0, 0.0, 0.0, 1.0])).unwrap_err();
        assert_eq!(
            e,
            "the position (2e6, 0, 0.1) m is not a place in a scene; accepted: finite \
             coordinates of at most 1e6 m either way"
        );
        assert!(pose(&pose_of([0.0, f64::NAN, 0.0], [0.0, 0.0, 0.0, 1.0])).is_err());
        let e = pose(&pose_of([0.0; 3], [0.0; 4])).unwrap_err();
        assert!(
            e.starts_with("the orientation (0, 0, 0, 0) is not a unit"),
            "{e}"
        );
        assert!(pose(&pose_of([0.0; 3], [0.0, 0.0, f64::INFINITY, 1.0])).is_err());
        assert!(pose(&pose_of([0.0; 3], [0.0, 0.0, 0.0, 1.005])).is_ok());
    }
}
