//! Planar poses, angle wrapping, the ground-truth projection into the robot's initial frame, and
//! the three educational homogeneous transforms E1, E2, E3 (glam `DMat4` on `[x y 0 1]ᵀ`).
//!
//! Pure math: no I/O, no state. Conventions are those of `DESIGN.md`.

use glam::{DMat4, DVec2, DVec3, DVec4};
use serde::Serialize;
use std::f64::consts::{PI, TAU};

/// A planar pose: position in metres, heading in radians.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Pose2 {
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
}

impl Pose2 {
    pub const ORIGIN: Pose2 = Pose2 {
        x: 0.0,
        y: 0.0,
        yaw: 0.0,
    };

    pub fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self { x, y, yaw }
    }

    pub fn position(&self) -> DVec2 {
        DVec2::new(self.x, self.y)
    }
}

/// Wraps an angle into [-π, π) the way the reference experiment does, via `atan2(sin, cos)`.
///
/// `atan2` returns (-π, π]; the single value π is mapped to -π so the interval is half-open and
/// every angle has exactly one representative.
pub fn wrap_pi(angle: f64) -> f64 {
    let wrapped = angle.sin().atan2(angle.cos());
    if wrapped >= PI {
        wrapped - TAU
    } else {
        wrapped
    }
}

/// Expresses a world pose in the frame of the robot's initial world pose `initial`:
/// `x = c0·dx + s0·dy`, `y = −s0·dx + c0·dy`, `yaw = wrap(yaw_w − yaw0)`.
pub fn to_initial_frame(initial: Pose2, world: Pose2) -> Pose2 {
    let (s0, c0) = initial.yaw.sin_cos();
    let dx = world.x - initial.x;
    let dy = world.y - initial.y;
    Pose2 {
        x: c0 * dx + s0 * dy,
        y: -s0 * dx + c0 * dy,
        yaw: wrap_pi(world.yaw - initial.yaw),
    }
}

/// The odometry error against ground truth: `e = odo − gt`, with the yaw difference wrapped.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct PoseError {
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
}

impl PoseError {
    pub fn between(odo: Pose2, gt: Pose2) -> Self {
        Self {
            x: odo.x - gt.x,
            y: odo.y - gt.y,
            yaw: wrap_pi(odo.yaw - gt.yaw),
        }
    }

    /// Euclidean position error in metres.
    pub fn position_norm(&self) -> f64 {
        self.x.hypot(self.y)
    }
}

/// Homogeneous rotation about z by `deg` degrees.
pub fn rot_z(deg: f64) -> DMat4 {
    DMat4::from_rotation_z(deg.to_radians())
}

/// Homogeneous translation by (tx, ty, 0).
pub fn translation(tx: f64, ty: f64) -> DMat4 {
    DMat4::from_translation(DVec3::new(tx, ty, 0.0))
}

/// The point `[x y 0 1]ᵀ` of a planar position.
pub fn homogeneous(p: DVec2) -> DVec4 {
    DVec4::new(p.x, p.y, 0.0, 1.0)
}

/// The experiment's own parameters: R = Rz(ROT_DEG), t = (TX, TY).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ExperimentParams {
    pub rot_deg: f64,
    pub tx: f64,
    pub ty: f64,
}

impl ExperimentParams {
    pub fn transforms(&self) -> Experiments {
        Experiments::new(self.rot_deg, self.tx, self.ty)
    }
}

/// The three transforms of the experiment, built once from ROT_DEG, TX, TY.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Experiments {
    /// R = Rz(ROT_DEG)
    pub r: DMat4,
    /// T = T(TX, TY, 0)
    pub t: DMat4,
    /// T·R: rotate first, then translate (E2).
    pub tr: DMat4,
    /// R·T: translate first, then rotate (E3).
    pub rt: DMat4,
    /// The translation vector t = (TX, TY).
    pub offset_t: DVec2,
    /// What they were built from.
    pub params: ExperimentParams,
}

/// The transformed positions of one odometry point.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct ExperimentPoints {
    pub e1: [f64; 2],
    pub e2: [f64; 2],
    pub e3: [f64; 2],
}

impl ExperimentPoints {
    /// The measured non-commutativity offset E3 − E2 at this point.
    pub fn e3_minus_e2(&self) -> DVec2 {
        DVec2::new(self.e3[0] - self.e2[0], self.e3[1] - self.e2[1])
    }
}

impl Experiments {
    pub fn new(rot_deg: f64, tx: f64, ty: f64) -> Self {
        let r = rot_z(rot_deg);
        let t = translation(tx, ty);
        Self {
            r,
            t,
            tr: t * r,
            rt: r * t,
            offset_t: DVec2::new(tx, ty),
            params: ExperimentParams { rot_deg, tx, ty },
        }
    }

    /// E1 = R·p, E2 = T·R·p, E3 = R·T·p for the planar point `p`.
    pub fn apply(&self, p: DVec2) -> ExperimentPoints {
        let h = homogeneous(p);
        let planar = |m: &DMat4| {
            let q = *m * h;
            [q.x, q.y]
        };
        ExperimentPoints {
            e1: planar(&self.r),
            e2: planar(&self.tr),
            e3: planar(&self.rt),
        }
    }

    /// The predicted E3 − E2 = (R − I)·t: the same for every point, because
    /// R·T·p − T·R·p = (R·p + R·t) − (R·p + t) = (R − I)·t — the p terms cancel.
    pub fn predicted_offset(&self) -> DVec2 {
        let rt = self.r.transform_vector3(self.offset_t.extend(0.0));
        DVec2::new(rt.x - self.offset_t.x, rt.y - self.offset_t.y)
    }

    /// R·t, the rotated translation vector (useful when explaining the offset).
    pub fn rotated_t(&self) -> DVec2 {
        self.r
            .transform_vector3(self.offset_t.extend(0.0))
            .truncate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const EPS: f64 = 1e-12;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < EPS
    }

    #[test]
    fn rz90_and_t_2_3_give_the_hand_computed_vectors() {
        let ex = Experiments::new(90.0, 2.0, 3.0);
        // R·t = (cos90·2 − sin90·3, sin90·2 + cos90·3) = (−3, 2)
        let rt = ex.rotated_t();
        assert!(close(rt.x, -3.0) && close(rt.y, 2.0), "R·t = {rt}");
        // (R − I)·t = (−3 − 2, 2 − 3) = (−5, −1)
        let off = ex.predicted_offset();
        assert!(close(off.x, -5.0) && close(off.y, -1.0), "(R−I)·t = {off}");
    }

    #[test]
    fn e1_e2_e3_of_a_point_by_hand() {
        let ex = Experiments::new(90.0, 2.0, 3.0);
        let pts = ex.apply(DVec2::new(1.0, 0.0));
        // E1 = R·(1,0) = (0,1); E2 = (0,1) + (2,3) = (2,4); E3 = R·(3,3) = (−3,3)
        assert!(close(pts.e1[0], 0.0) && close(pts.e1[1], 1.0));
        assert!(close(pts.e2[0], 2.0) && close(pts.e2[1], 4.0));
        assert!(close(pts.e3[0], -3.0) && close(pts.e3[1], 3.0));
    }

    #[test]
    fn e3_minus_e2_is_the_same_constant_for_arbitrary_points() {
        let ex = Experiments::new(90.0, 2.0, 3.0);
        for (x, y) in [
            (0.0, 0.0),
            (1.5, -2.25),
            (-100.0, 37.0),
            (1e3, 1e-3),
            (-0.7, 0.3),
        ] {
            let d = ex.apply(DVec2::new(x, y)).e3_minus_e2();
            assert!(
                (d.x + 5.0).abs() < 1e-9 && (d.y + 1.0).abs() < 1e-9,
                "{x},{y}: {d}"
            );
        }
        // Any angle: (R − I)·t with R = Rz(30°), t = (1, 0) is (cos30 − 1, sin30).
        let ex = Experiments::new(30.0, 1.0, 0.0);
        let d = ex.apply(DVec2::new(4.0, -9.0)).e3_minus_e2();
        assert!((d.x - (3f64.sqrt() / 2.0 - 1.0)).abs() < 1e-12 && (d.y - 0.5).abs() < 1e-12);
    }

    #[test]
    fn offset_vanishes_without_rotation_or_without_translation() {
        let no_rot = Experiments::new(0.0, 2.0, 3.0).predicted_offset();
        let no_t = Experiments::new(90.0, 0.0, 0.0).predicted_offset();
        assert!(no_rot.length() < EPS && no_t.length() < EPS);
    }

    #[test]
    fn wrap_pi_maps_into_half_open_interval() {
        assert!(close(wrap_pi(0.0), 0.0));
        assert_eq!(wrap_pi(PI), -PI);
        assert_eq!(wrap_pi(-PI), -PI);
        assert!(close(wrap_pi(PI + 0.1), -PI + 0.1));
        assert!(close(wrap_pi(-PI - 0.1), PI - 0.1));
        assert!(close(wrap_pi(3.0 * TAU + 0.5), 0.5));
        assert!(close(wrap_pi(-7.0 * PI / 2.0), PI / 2.0));
        for k in -50..50 {
            let a = k as f64 * 0.37;
            let w = wrap_pi(a);
            assert!((-PI..PI).contains(&w), "{a} -> {w}");
            assert!(((a - w) / TAU - ((a - w) / TAU).round()).abs() < 1e-9);
        }
    }

    #[test]
    fn projection_of_the_initial_pose_is_the_origin() {
        let p0 = Pose2::new(-1.5, 2.0, 2.5);
        let g = to_initial_frame(p0, p0);
        assert!(close(g.x, 0.0) && close(g.y, 0.0) && close(g.yaw, 0.0));
    }

    #[test]
    fn projection_with_a_rotated_translated_start() {
        // Start at (1, 2) facing +y (yaw0 = 90°). A point 1 m further along +y in the world is
        // 1 m straight ahead of the robot: (1, 0) in its initial frame; 1 m along world +x is to
        // the robot's right: (0, −1).
        let p0 = Pose2::new(1.0, 2.0, PI / 2.0);
        let ahead = to_initial_frame(p0, Pose2::new(1.0, 3.0, PI / 2.0));
        assert!(close(ahead.x, 1.0) && close(ahead.y, 0.0) && close(ahead.yaw, 0.0));
        let right = to_initial_frame(p0, Pose2::new(2.0, 2.0, 0.0));
        assert!(close(right.x, 0.0) && close(right.y, -1.0) && close(right.yaw, -PI / 2.0));
    }

    #[test]
    fn projection_with_yaw0_near_plus_minus_pi() {
        // Facing −x: yaw0 just below +π. World yaw just above −π is a tiny left turn, not a
        // near-full turn: the difference must wrap to +0.02.
        let p0 = Pose2::new(0.5, -0.5, PI - 0.01);
        let g = to_initial_frame(p0, Pose2::new(-0.5, -0.5, -PI + 0.01));
        assert!(
            (g.x - 1.0 * (PI - 0.01).cos().abs()).abs() < 1e-9,
            "x {}",
            g.x
        );
        assert!((g.yaw - 0.02).abs() < 1e-12, "yaw {}", g.yaw);
        // And the mirror case: yaw0 just above −π, world yaw just below +π.
        let p0 = Pose2::new(0.0, 0.0, -PI + 0.01);
        let g = to_initial_frame(p0, Pose2::new(-2.0, 0.0, PI - 0.01));
        assert!((g.yaw + 0.02).abs() < 1e-12, "yaw {}", g.yaw);
        // Moving 2 m along world −x is almost straight ahead, slightly to the right (heading points
        // 0.01 rad to the left of −x).
        assert!(
            (g.x - 2.0 * 0.01f64.cos()).abs() < 1e-12 && (g.y + 2.0 * 0.01f64.sin()).abs() < 1e-12
        );
    }

    #[test]
    fn errors_wrap_yaw_and_subtract_positions() {
        let e = PoseError::between(
            Pose2::new(1.0, 2.0, PI - 0.1),
            Pose2::new(0.5, 2.5, -PI + 0.1),
        );
        assert!(close(e.x, 0.5) && close(e.y, -0.5));
        assert!((e.yaw + 0.2).abs() < 1e-12, "e_yaw {}", e.yaw);
        assert!(close(e.position_norm(), 0.5f64.hypot(0.5)));
    }
}
