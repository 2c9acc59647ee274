//! Differential-drive wheel odometry: measured wheel rotation → body displacement → pose.
//!
//! Pure math: no I/O. The odometry pose starts at (0, 0, 0) in the robot's initial frame and is
//! advanced once per simulation step with that step's own Δt (the difference of consecutive sim
//! times), never the nominal step.

use crate::frames::{Pose2, wrap_pi};
use serde::{Deserialize, Serialize};

/// Below this |Δθ| the exact arc formula divides by almost zero; Euler is exact to machine
/// precision there anyway.
pub const EXACT_ARC_MIN_DTHETA: f64 = 1e-6;

/// The wheel geometry odometry believes in: one radius per wheel (a calibrated robot's wheels
/// differ, see `calibrate`) and the half-track.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WheelGeometry {
    /// Left wheel radius R_l in metres.
    pub wheel_radius_left: f64,
    /// Right wheel radius R_r in metres.
    pub wheel_radius_right: f64,
    /// Half the distance between the wheels' contact points, L_half, in metres.
    pub half_track: f64,
}

impl WheelGeometry {
    /// Both wheels of radius `wheel_radius` (what a simulator reports).
    pub const fn symmetric(wheel_radius: f64, half_track: f64) -> Self {
        Self {
            wheel_radius_left: wheel_radius,
            wheel_radius_right: wheel_radius,
            half_track,
        }
    }

    /// The mean of the two radii.
    pub fn mean_radius(&self) -> f64 {
        (self.wheel_radius_left + self.wheel_radius_right) / 2.0
    }

    /// Body twist (v, ω) from wheel angular velocities:
    /// v = (R_r·ω_r + R_l·ω_l)/2, ω = (R_r·ω_r − R_l·ω_l)/(2·L_half).
    pub fn body_twist(&self, omega_l: f64, omega_r: f64) -> (f64, f64) {
        let v_r = self.wheel_radius_right * omega_r;
        let v_l = self.wheel_radius_left * omega_l;
        ((v_r + v_l) / 2.0, (v_r - v_l) / (2.0 * self.half_track))
    }

    /// The inverse: wheel angular velocities (ω_l, ω_r) for a body twist (v m/s, ω rad/s):
    /// ω_l = (v − ω·L_half)/R_l, ω_r = (v + ω·L_half)/R_r.
    pub fn wheel_speeds(&self, v: f64, omega: f64) -> (f64, f64) {
        let l = self.half_track;
        (
            (v - omega * l) / self.wheel_radius_left,
            (v + omega * l) / self.wheel_radius_right,
        )
    }
}

/// How one step's body displacement is turned into a pose change.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Integrator {
    /// Heading at the start of the step (the reference experiment's formula).
    #[default]
    Euler,
    /// Heading at the middle of the step (second-order Runge–Kutta).
    Rk2,
    /// Exact circular-arc integration for constant (v, ω) over the step.
    Exact,
}

impl Integrator {
    pub fn name(&self) -> &'static str {
        match self {
            Integrator::Euler => "euler",
            Integrator::Rk2 => "rk2",
            Integrator::Exact => "exact",
        }
    }
}

/// What measurement odometry integrates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum InputMode {
    /// Measured wheel angular velocity × Δt (the reference experiment).
    #[default]
    Velocity,
    /// Wheel-angle (joint position) increments, like reading encoders.
    Encoder,
}

impl InputMode {
    pub fn name(&self) -> &'static str {
        match self {
            InputMode::Velocity => "velocity",
            InputMode::Encoder => "encoder",
        }
    }
}

/// Advances `pose` by a body displacement: `ds` metres along the path and `dtheta` radians of
/// heading change over one step. The result's yaw is wrapped into [-π, π).
pub fn integrate(pose: Pose2, ds: f64, dtheta: f64, integrator: Integrator) -> Pose2 {
    let th = pose.yaw;
    let (dx, dy) = match integrator {
        Integrator::Euler => (ds * th.cos(), ds * th.sin()),
        Integrator::Rk2 => {
            let mid = th + dtheta / 2.0;
            (ds * mid.cos(), ds * mid.sin())
        }
        Integrator::Exact if dtheta.abs() < EXACT_ARC_MIN_DTHETA => (ds * th.cos(), ds * th.sin()),
        Integrator::Exact => {
            // Constant curvature: the robot moves on an arc of radius ds/dθ.
            let radius = ds / dtheta;
            (
                radius * ((th + dtheta).sin() - th.sin()),
                -radius * ((th + dtheta).cos() - th.cos()),
            )
        }
    };
    Pose2::new(pose.x + dx, pose.y + dy, wrap_pi(th + dtheta))
}

/// What odometry reads from the robot at the end of one step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WheelReading {
    /// Sim time in seconds.
    pub t: f64,
    /// Measured left / right wheel angular velocity, rad/s.
    pub omega_l: f64,
    pub omega_r: f64,
    /// Left / right joint angle, rad (may be wrapped into (-π, π] like CoppeliaSim's).
    pub angle_l: f64,
    pub angle_r: f64,
}

/// One integrated step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// The step's own Δt.
    pub dt: f64,
    /// The pose the step started from.
    pub from: Pose2,
    /// How far each wheel's contact point travelled, metres (signed).
    pub travel_l: f64,
    pub travel_r: f64,
}

/// The odometry estimator state: pose in the initial frame plus the previous reading.
#[derive(Debug, Clone)]
pub struct Odometry {
    geometry: WheelGeometry,
    integrator: Integrator,
    input: InputMode,
    pose: Pose2,
    previous: WheelReading,
}

impl Odometry {
    /// Starts at (0, 0, 0) with `first` as the reading the first step is measured from.
    pub fn new(
        geometry: WheelGeometry,
        integrator: Integrator,
        input: InputMode,
        first: WheelReading,
    ) -> Self {
        Self {
            geometry,
            integrator,
            input,
            pose: Pose2::ORIGIN,
            previous: first,
        }
    }

    pub fn pose(&self) -> Pose2 {
        self.pose
    }

    /// Integrates one step ending at `reading`; returns the new pose and the step's Δt.
    pub fn update(&mut self, reading: WheelReading) -> (Pose2, f64) {
        let motion = self.advance(reading);
        (self.pose, motion.dt)
    }

    /// Integrates one step ending at `reading`; returns what moved (the covariance needs the
    /// wheels' travel and the pose the step started from).
    pub fn advance(&mut self, reading: WheelReading) -> Motion {
        let dt = reading.t - self.previous.t;
        // Wheel rotation over the step, radians.
        let (rot_l, rot_r) = match self.input {
            InputMode::Velocity => (reading.omega_l * dt, reading.omega_r * dt),
            // Joint angles may wrap at ±π between readings: the increment is the short way
            // round, valid while a wheel turns less than half a revolution per step.
            InputMode::Encoder => (
                wrap_pi(reading.angle_l - self.previous.angle_l),
                wrap_pi(reading.angle_r - self.previous.angle_r),
            ),
        };
        // The twist formula is linear, so wheel rotations give (Δs, Δθ) directly.
        let (ds, dtheta) = self.geometry.body_twist(rot_l, rot_r);
        let from = self.pose;
        self.pose = integrate(self.pose, ds, dtheta, self.integrator);
        self.previous = reading;
        Motion {
            dt,
            from,
            travel_l: self.geometry.wheel_radius_left * rot_l,
            travel_r: self.geometry.wheel_radius_right * rot_r,
        }
    }
}

/// Every integrator with every input, in table order (`--compare`'s variants).
pub const VARIANTS: [(Integrator, InputMode); 6] = [
    (Integrator::Euler, InputMode::Velocity),
    (Integrator::Rk2, InputMode::Velocity),
    (Integrator::Exact, InputMode::Velocity),
    (Integrator::Euler, InputMode::Encoder),
    (Integrator::Rk2, InputMode::Encoder),
    (Integrator::Exact, InputMode::Encoder),
];

/// A variant's name in entity paths and tables: `euler_velocity`.
pub fn variant_name(integrator: Integrator, input: InputMode) -> String {
    format!("{}_{}", integrator.name(), input.name())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    const P3DX: WheelGeometry = WheelGeometry::symmetric(0.0975, 0.1655);

    /// Drives constant wheel speeds for `duration` seconds in steps of `dt`.
    fn drive(integrator: Integrator, omega_l: f64, omega_r: f64, duration: f64, dt: f64) -> Pose2 {
        let steps = (duration / dt).round() as usize;
        let mut odo = Odometry::new(
            P3DX,
            integrator,
            InputMode::Velocity,
            WheelReading::default(),
        );
        for k in 1..=steps {
            odo.update(WheelReading {
                t: k as f64 * dt,
                omega_l,
                omega_r,
                ..Default::default()
            });
        }
        odo.pose()
    }

    /// The closed-form pose after `t` seconds at constant wheel speeds from the origin.
    fn circle_pose(omega_l: f64, omega_r: f64, t: f64) -> Pose2 {
        let (v, w) = P3DX.body_twist(omega_l, omega_r);
        let r = v / w;
        Pose2::new(r * (w * t).sin(), r * (1.0 - (w * t).cos()), wrap_pi(w * t))
    }

    #[test]
    fn body_twist_by_hand() {
        // ω_l = 1, ω_r = 3 rad/s: v_l = 0.0975, v_r = 0.2925 → v = 0.195, ω = 0.195/0.331.
        let (v, w) = P3DX.body_twist(1.0, 3.0);
        assert!((v - 0.195).abs() < 1e-15);
        assert!((w - 0.195 / 0.331).abs() < 1e-15);
    }

    #[test]
    fn unequal_wheels_by_hand() {
        // R_l = 0.1, R_r = 0.2, L_half = 0.25; ω_l = ω_r = 2: v_l = 0.2, v_r = 0.4 →
        // v = 0.3, ω = 0.2/0.5 = 0.4; and back.
        let g = WheelGeometry {
            wheel_radius_left: 0.1,
            wheel_radius_right: 0.2,
            half_track: 0.25,
        };
        let (v, w) = g.body_twist(2.0, 2.0);
        assert!((v - 0.3).abs() < 1e-15 && (w - 0.4).abs() < 1e-15);
        let (l, r) = g.wheel_speeds(v, w);
        assert!((l - 2.0).abs() < 1e-12 && (r - 2.0).abs() < 1e-12);
    }

    #[test]
    fn exact_integrator_lands_on_the_closed_form_circle() {
        for (wl, wr, t) in [(1.0, 3.0, 7.3), (2.0, 1.5, 60.0), (-1.0, 2.0, 12.35)] {
            let got = drive(Integrator::Exact, wl, wr, t, 0.05);
            let want = circle_pose(wl, wr, t);
            assert!((got.x - want.x).abs() < 1e-9, "x {} vs {}", got.x, want.x);
            assert!((got.y - want.y).abs() < 1e-9, "y {} vs {}", got.y, want.y);
            assert!(
                wrap_pi(got.yaw - want.yaw).abs() < 1e-9,
                "yaw {} vs {}",
                got.yaw,
                want.yaw
            );
        }
    }

    #[test]
    fn euler_endpoint_error_shrinks_linearly_with_dt() {
        let (wl, wr, t) = (1.0, 3.0, 8.0);
        let want = circle_pose(wl, wr, t);
        let err = |dt: f64| {
            let p = drive(Integrator::Euler, wl, wr, t, dt);
            (p.x - want.x).hypot(p.y - want.y)
        };
        let (e1, e2, e4) = (err(0.1), err(0.05), err(0.025));
        // First order: halving Δt halves the error (ratio 2, within a few percent).
        assert!(e1 > 1e-3, "Euler error should be visible at dt=0.1: {e1}");
        for ratio in [e1 / e2, e2 / e4] {
            assert!(
                (1.8..2.2).contains(&ratio),
                "ratio {ratio} ({e1}, {e2}, {e4})"
            );
        }
        // RK2 is second order: much closer than Euler at the same Δt.
        let p = drive(Integrator::Rk2, wl, wr, t, 0.05);
        assert!((p.x - want.x).hypot(p.y - want.y) < e2 / 50.0);
    }

    #[test]
    fn straight_motion_is_identical_in_all_integrators() {
        let poses: Vec<Pose2> = [Integrator::Euler, Integrator::Rk2, Integrator::Exact]
            .iter()
            .map(|&i| drive(i, 2.0, 2.0, 10.0, 0.05))
            .collect();
        // 2 rad/s × 0.0975 m × 10 s = 1.95 m straight ahead.
        for p in &poses {
            assert!(
                (p.x - 1.95).abs() < 1e-12 && p.y == 0.0 && p.yaw == 0.0,
                "{p:?}"
            );
            assert_eq!(p, &poses[0]);
        }
    }

    #[test]
    fn each_step_uses_its_own_dt() {
        // Irregular times: 0 → 0.05 → 0.15 (a skipped step) → 0.2. Straight at v = 0.195 m/s:
        // the distance is v × 0.2 whatever the spacing.
        let mut odo = Odometry::new(
            P3DX,
            Integrator::Euler,
            InputMode::Velocity,
            WheelReading::default(),
        );
        let mut dts = vec![];
        for t in [0.05, 0.15, 0.2] {
            dts.push(
                odo.update(WheelReading {
                    t,
                    omega_l: 2.0,
                    omega_r: 2.0,
                    ..Default::default()
                })
                .1,
            );
        }
        assert!((odo.pose().x - 0.195 * 0.2).abs() < 1e-12);
        assert!((dts[1] - 0.1).abs() < 1e-12);
    }

    #[test]
    fn encoder_mode_matches_velocity_mode_and_unwraps() {
        // Wheel angles wrapped into (-π, π]: a right wheel turning 0.3 rad per step crosses +π
        // several times; the increments must still be 0.3.
        let (wl, wr, dt) = (2.0, 6.0, 0.05);
        let first = WheelReading::default();
        let mut enc = Odometry::new(P3DX, Integrator::Exact, InputMode::Encoder, first);
        let mut vel = Odometry::new(P3DX, Integrator::Exact, InputMode::Velocity, first);
        for k in 1..=200 {
            let t = k as f64 * dt;
            let r = WheelReading {
                t,
                omega_l: wl,
                omega_r: wr,
                angle_l: wrap_pi(wl * t),
                angle_r: wrap_pi(wr * t),
            };
            enc.update(r);
            vel.update(r);
        }
        let (a, b) = (enc.pose(), vel.pose());
        assert!(
            (a.x - b.x).abs() < 1e-9 && (a.y - b.y).abs() < 1e-9,
            "{a:?} vs {b:?}"
        );
        let want = circle_pose(wl, wr, 10.0);
        assert!((a.x - want.x).abs() < 1e-9 && (a.y - want.y).abs() < 1e-9);
    }

    #[test]
    fn turning_in_place_changes_only_the_heading() {
        // ω_r = −ω_l: v = 0; a quarter turn takes (π/2)·L_half/(R·ω) seconds.
        let w = 1.0;
        let t = (PI / 2.0) * P3DX.half_track / (P3DX.wheel_radius_left * w);
        for integ in [Integrator::Euler, Integrator::Rk2, Integrator::Exact] {
            let mut odo = Odometry::new(P3DX, integ, InputMode::Velocity, WheelReading::default());
            odo.update(WheelReading {
                t,
                omega_l: -w,
                omega_r: w,
                ..Default::default()
            });
            let p = odo.pose();
            assert!(
                p.x == 0.0 && p.y == 0.0 && (p.yaw - PI / 2.0).abs() < 1e-12,
                "{p:?}"
            );
        }
    }
}
