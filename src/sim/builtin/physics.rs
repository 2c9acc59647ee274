//! The robot as it really moves, in sub-steps of a few milliseconds: motors that lag behind their
//! targets, wheels whose true radii and track differ from the nominal ones, slip that grows with
//! acceleration and turn rate, and contact with walls and obstacles.

use super::scene::Truth;
use super::world::World;
use crate::frames::Pose2;
use crate::odometry::{Integrator, integrate};
use glam::DVec2;

/// The true robot's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotState {
    /// World pose of the base.
    pub pose: Pose2,
    /// Actual motor (wheel) angular velocities, rad/s.
    pub omega_l: f64,
    pub omega_r: f64,
    /// Unwrapped joint angles, rad.
    pub angle_l: f64,
    pub angle_r: f64,
}

/// The true robot's physics.
#[derive(Debug, Clone)]
pub struct Physics {
    truth: Truth,
    world: World,
    /// Sub-step length, seconds.
    h: f64,
    /// Fraction of the gap to the target a motor closes per sub-step: 1 − exp(−h/τ).
    lag_gain: f64,
}

impl Physics {
    pub fn new(truth: Truth, world: World, substep: f64) -> Self {
        let lag_gain = if truth.motor_time_constant > 0.0 {
            1.0 - (-substep / truth.motor_time_constant).exp()
        } else {
            1.0
        };
        Self {
            truth,
            world,
            h: substep,
            lag_gain,
        }
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    /// Slip ratio of one wheel: grows with its surface acceleration and the body's turn rate.
    fn slip(&self, surface_accel: f64, turn_rate: f64) -> f64 {
        (self.truth.slip_accel * surface_accel.abs() + self.truth.slip_turn * turn_rate.abs())
            .clamp(0.0, self.truth.max_slip)
    }

    /// Advances one sub-step with the motors driven towards (target_l, target_r) rad/s.
    pub fn substep(&self, s: &mut RobotState, target_l: f64, target_r: f64) {
        let h = self.h;
        let (old_l, old_r) = (s.omega_l, s.omega_r);
        s.omega_l += (target_l - s.omega_l) * self.lag_gain;
        s.omega_r += (target_r - s.omega_r) * self.lag_gain;
        s.angle_l += s.omega_l * h;
        s.angle_r += s.omega_r * h;

        let (rl, rr, lt) = (
            self.truth.wheel_radius_left,
            self.truth.wheel_radius_right,
            self.truth.half_track,
        );
        // Surface speeds of the tyres, and how fast they changed.
        let (ul, ur) = (rl * s.omega_l, rr * s.omega_r);
        let (al, ar) = (rl * (s.omega_l - old_l) / h, rr * (s.omega_r - old_r) / h);
        let turn_rate = (ur - ul) / (2.0 * lt);
        // Ground speeds: what the floor actually sees after slip.
        let gl = ul * (1.0 - self.slip(al, turn_rate));
        let gr = ur * (1.0 - self.slip(ar, turn_rate));
        let v = (gr + gl) / 2.0;
        let w = (gr - gl) / (2.0 * lt);

        let next = integrate(s.pose, v * h, w * h, Integrator::Exact);
        let free = self.world.resolve_motion(
            s.pose.position(),
            DVec2::new(next.x, next.y),
            self.truth.collision_radius,
        );
        s.pose = Pose2::new(free.x, free.y, next.yaw);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::builtin::scene::Scene;

    fn open_floor() -> World {
        let s = Scene::parse(
            "[arena]\nwalls = false\n[drive]\nprogram = \"straight\"\n",
            "t",
            "t",
        )
        .unwrap();
        World::from_scene(&s)
    }

    fn state() -> RobotState {
        RobotState {
            pose: Pose2::ORIGIN,
            omega_l: 0.0,
            omega_r: 0.0,
            angle_l: 0.0,
            angle_r: 0.0,
        }
    }

    #[test]
    fn motor_lag_is_first_order() {
        let truth = Truth {
            motor_time_constant: 0.1,
            ..Truth::default()
        };
        let p = Physics::new(truth, open_floor(), 0.005);
        let mut s = state();
        // After one time constant (20 sub-steps of 5 ms) the wheel reaches 1 − 1/e of the target.
        for _ in 0..20 {
            p.substep(&mut s, 2.0, 2.0);
        }
        assert!(
            (s.omega_l - 2.0 * (1.0 - (-1f64).exp())).abs() < 1e-12,
            "{}",
            s.omega_l
        );
    }

    #[test]
    fn a_larger_right_wheel_curves_left_and_slip_shortens_the_path() {
        let truth = Truth {
            wheel_radius_right: 0.0985,
            ..Truth::default()
        };
        let p = Physics::new(truth, open_floor(), 0.005);
        let mut s = state();
        for _ in 0..1000 {
            p.substep(&mut s, 2.0, 2.0);
        }
        assert!(s.pose.y > 0.0 && s.pose.yaw > 0.0, "{:?}", s.pose);

        // Slip: same wheel rotation, shorter ground path.
        let slippy = Truth {
            slip_accel: 0.0,
            slip_turn: 0.5,
            ..Truth::default()
        };
        let (p0, p1) = (
            Physics::new(Truth::default(), open_floor(), 0.005),
            Physics::new(slippy, open_floor(), 0.005),
        );
        let (mut a, mut b) = (state(), state());
        for _ in 0..400 {
            p0.substep(&mut a, 1.0, 3.0);
            p1.substep(&mut b, 1.0, 3.0);
        }
        assert_eq!(a.angle_r, b.angle_r);
        assert!(b.pose.yaw.abs() < a.pose.yaw.abs());
    }
}
