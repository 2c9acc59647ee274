//! The scene objects the twin serves: the P3DX base, its motor joints and wheel shapes, found by
//! CoppeliaSim-style paths, with poses computed from the built-in simulator's state.
//!
//! Frames as in the stock model: the base frame sits on the wheel axle (x forward, y left, z up),
//! the motor joints at y = ±L_half with their rotation axis (joint z) along the base's +y, so a
//! positive joint velocity rolls either wheel forward; each wheel turns with its joint.

use crate::sim::builtin::BuiltinSim;
use crate::sim::builtin::scene::Nominal;
use glam::{DAffine3, DQuat, DVec3};
use std::f64::consts::FRAC_PI_2;

/// The objects of the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    Base,
    LeftMotor,
    RightMotor,
    LeftWheel,
    RightWheel,
}

impl Part {
    pub fn is_joint(self) -> bool {
        matches!(self, Part::LeftMotor | Part::RightMotor)
    }

    pub fn is_shape(self) -> bool {
        !self.is_joint()
    }

    /// 0 left, 1 right (the built-in simulator's wheel index), for joints.
    pub fn side(self) -> Option<usize> {
        match self {
            Part::LeftMotor => Some(0),
            Part::RightMotor => Some(1),
            _ => None,
        }
    }

    fn parent(self) -> Option<Part> {
        match self {
            Part::Base => None,
            Part::LeftMotor | Part::RightMotor => Some(Part::Base),
            Part::LeftWheel => Some(Part::LeftMotor),
            Part::RightWheel => Some(Part::RightMotor),
        }
    }
}

/// One scene object.
#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    pub handle: i64,
    pub part: Part,
    /// The alias paths are made of (`leftMotor`).
    pub alias: String,
    /// The deprecated pre-4.3 object name (`PioneerP3DX_leftMotor`), still accepted by
    /// `sim.getObject` without a leading slash.
    pub name: String,
}

/// How a path failed to resolve.
#[derive(Debug, Clone, PartialEq)]
pub enum PathError {
    /// Well formed, but no object has it.
    NotFound,
    /// Relative paths (`./`, `:`) need a script object; wildcards and indices are not emulated.
    Unsupported,
}

/// The robot's objects and dimensions.
#[derive(Debug, Clone)]
pub struct Model {
    objects: Vec<Object>,
    wheel_radius: f64,
    half_track: f64,
}

/// Width of the wheel cylinders (reported in `getShapeGeomInfo`, not used by odometry).
pub const WHEEL_WIDTH: f64 = 0.0475;

impl Model {
    /// The P3DX under `robot_alias` (`PioneerP3DX` in the stock scene), sized by the scene.
    pub fn new(robot_alias: &str, nominal: &Nominal) -> Model {
        let object = |handle, part, alias: &str| Object {
            handle,
            part,
            alias: if part == Part::Base {
                robot_alias.to_owned()
            } else {
                alias.to_owned()
            },
            name: if part == Part::Base {
                robot_alias.to_owned()
            } else {
                format!("{robot_alias}_{alias}")
            },
        };
        // Handles as a CoppeliaSim scene might number them; clients must not rely on values.
        Model {
            objects: vec![
                object(15, Part::Base, ""),
                object(50, Part::LeftMotor, "leftMotor"),
                object(51, Part::RightMotor, "rightMotor"),
                object(52, Part::LeftWheel, "leftWheel"),
                object(53, Part::RightWheel, "rightWheel"),
            ],
            wheel_radius: nominal.wheel_radius,
            half_track: nominal.half_track,
        }
    }

    pub fn by_handle(&self, handle: i64) -> Option<&Object> {
        self.objects.iter().find(|o| o.handle == handle)
    }

    pub fn object(&self, part: Part) -> &Object {
        self.objects
            .iter()
            .find(|o| o.part == part)
            .expect("every part has an object")
    }

    /// Every object's full path, for error messages.
    pub fn paths(&self) -> Vec<String> {
        self.objects
            .iter()
            .map(|o| self.full_path(o.part))
            .collect()
    }

    pub fn full_path(&self, part: Part) -> String {
        let own = format!("/{}", self.object(part).alias);
        match part.parent() {
            Some(p) => self.full_path(p) + &own,
            None => own,
        }
    }

    /// Resolves an object path the way `sim.getObject` does for unassociated code: `/a/b/c`
    /// where `a` is any object whose alias is unique in the scene (every alias here is) and
    /// each further segment a child of the previous; or an old object name without a slash.
    pub fn find(&self, path: &str) -> Result<&Object, PathError> {
        if path.starts_with('.') || path.starts_with(':') || path.contains(['*', '[', '{']) {
            return Err(PathError::Unsupported);
        }
        let Some(rest) = path.strip_prefix('/') else {
            return self
                .objects
                .iter()
                .find(|o| o.name == path)
                .ok_or(PathError::NotFound);
        };
        let mut segments = rest.split('/');
        let first = segments.next().unwrap_or("");
        let mut current = self
            .objects
            .iter()
            .find(|o| o.alias == first)
            .ok_or(PathError::NotFound)?;
        for segment in segments {
            current = self
                .objects
                .iter()
                .find(|o| o.alias == segment && o.part.parent() == Some(current.part))
                .ok_or(PathError::NotFound)?;
        }
        Ok(current)
    }

    /// Parent handle, or -1 for the base (a child of the world).
    pub fn parent_handle(&self, part: Part) -> i64 {
        part.parent().map_or(-1, |p| self.object(p).handle)
    }

    /// The pose of `part` in its parent's frame, now.
    fn local_pose(&self, part: Part, sim: &BuiltinSim) -> DAffine3 {
        let sample = sim.current();
        let joint_axis_along_y = DQuat::from_rotation_x(-FRAC_PI_2);
        match part {
            Part::Base => {
                let p = sample.gt_world;
                DAffine3::from_rotation_translation(
                    DQuat::from_rotation_z(p.yaw),
                    DVec3::new(p.x, p.y, self.wheel_radius),
                )
            }
            Part::LeftMotor => DAffine3::from_rotation_translation(
                joint_axis_along_y,
                DVec3::new(0.0, self.half_track, 0.0),
            ),
            Part::RightMotor => DAffine3::from_rotation_translation(
                joint_axis_along_y,
                DVec3::new(0.0, -self.half_track, 0.0),
            ),
            Part::LeftWheel => DAffine3::from_quat(DQuat::from_rotation_z(sample.angle_l)),
            Part::RightWheel => DAffine3::from_quat(DQuat::from_rotation_z(sample.angle_r)),
        }
    }

    /// The pose of `part` in the world frame, now.
    pub fn world_pose(&self, part: Part, sim: &BuiltinSim) -> DAffine3 {
        let local = self.local_pose(part, sim);
        match part.parent() {
            Some(p) => self.world_pose(p, sim) * local,
            None => local,
        }
    }

    /// The pose of `part` relative to `frame` (None: the world). Relative to one of its
    /// ancestors it is the product of the local poses in between, exactly as the scene sets
    /// them (a motor is at y = L_half in the base frame, not L_half plus rounding).
    pub fn pose_in(&self, part: Part, frame: Option<Part>, sim: &BuiltinSim) -> DAffine3 {
        let mut chain = DAffine3::IDENTITY;
        let mut current = Some(part);
        while let Some(p) = current {
            if Some(p) == frame {
                return chain;
            }
            chain = self.local_pose(p, sim) * chain;
            current = p.parent();
        }
        match frame {
            Some(f) => self.world_pose(f, sim).inverse() * chain,
            None => chain,
        }
    }

    /// `getShapeGeomInfo`: (result bits, primitive type, dims). The wheels are primitive
    /// cylinders (primitive + convex, dims[0] = diameter); the base is a plain mesh.
    pub fn shape_geom_info(&self, part: Part) -> (i64, i64, [f64; 4]) {
        match part {
            Part::LeftWheel | Part::RightWheel => {
                let d = 2.0 * self.wheel_radius;
                (
                    6,
                    super::super::consts::PRIMITIVESHAPE_CYLINDER,
                    [d, d, WHEEL_WIDTH, 0.0],
                )
            }
            _ => (0, super::super::consts::PRIMITIVESHAPE_NONE, [0.0; 4]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::builtin::scene::Scene;

    fn model() -> (Model, BuiltinSim) {
        let scene = Scene::load("circle").unwrap();
        (
            Model::new("PioneerP3DX", &scene.robot),
            BuiltinSim::new(scene, None),
        )
    }

    #[test]
    fn paths_resolve_like_coppeliasim_unique_aliases() {
        let (m, _) = model();
        for (path, part) in [
            ("/PioneerP3DX", Part::Base),
            ("/PioneerP3DX/leftMotor", Part::LeftMotor),
            ("/leftMotor", Part::LeftMotor),
            ("/rightMotor", Part::RightMotor),
            ("/rightMotor/rightWheel", Part::RightWheel),
            ("/leftMotor/leftWheel", Part::LeftWheel),
            ("/PioneerP3DX/rightMotor/rightWheel", Part::RightWheel),
            ("PioneerP3DX", Part::Base),
            ("PioneerP3DX_rightWheel", Part::RightWheel),
        ] {
            assert_eq!(m.find(path).map(|o| o.part), Ok(part), "{path}");
        }
        for path in [
            "/Pioneer3DX",
            "/PioneerP3DX/rightWheel",
            "/leftMotor/rightWheel",
            "",
            "/",
        ] {
            assert_eq!(m.find(path), Err(PathError::NotFound), "{path}");
        }
        assert_eq!(m.find("./leftMotor"), Err(PathError::Unsupported));
        assert_eq!(m.find("/leftMotor*"), Err(PathError::Unsupported));
    }

    #[test]
    fn motors_sit_at_plus_minus_half_track_in_the_base_frame() {
        let (m, mut sim) = model();
        for _ in 0..37 {
            sim.advance();
        }
        let l = m
            .pose_in(Part::LeftMotor, Some(Part::Base), &sim)
            .translation;
        let r = m
            .pose_in(Part::RightMotor, Some(Part::Base), &sim)
            .translation;
        assert_eq!((l.y, r.y), (0.1655, -0.1655));
        // The base in the world is the simulator's ground truth.
        let base = m.world_pose(Part::Base, &sim);
        let gt = sim.current().gt_world;
        assert!((base.translation.x - gt.x).abs() < 1e-12);
        let (_, _, yaw) = DQuat::from_affine3(&base).to_euler(glam::EulerRot::XYZ);
        assert!((yaw - gt.yaw).abs() < 1e-12);
        // A positive wheel angle rolls the wheel forward: its bottom point moves backwards
        // relative to the axle.
        let wheel = m.pose_in(Part::LeftWheel, Some(Part::Base), &sim);
        let angle = sim.current().angle_l;
        let bottom_in_wheel = wheel
            .inverse()
            .transform_point3(DVec3::new(0.0, 0.1655, -0.0975));
        let turned = DAffine3::from_quat(DQuat::from_rotation_z(0.1)) * DAffine3::IDENTITY;
        let moved = wheel * turned;
        let after = moved.transform_point3(bottom_in_wheel);
        assert!(after.x < 0.0, "angle {angle}: {after}");
    }
}
