//! The scene objects the twin serves — the P3DX base, its motor joints and wheel shapes, its 16
//! ultrasonic sensors, the floor, the walls and the obstacles — found by CoppeliaSim-style
//! paths, with poses, sizes and velocities computed from the built-in simulator's state.
//!
//! Frames as in the stock model: the base frame sits on the wheel axle (x forward, y left, z up),
//! the motor joints at y = ±L_half with their rotation axis (joint z) along the base's +y, so a
//! positive joint velocity rolls either wheel forward; each wheel turns with its joint, its
//! cylinder along its own z (so its bounding box spans ±R in x and y). A proximity sensor
//! detects along its own +z: each ultrasonic sensor's z points along its heading in the sonar
//! ring, its y up. The floor's frame is its top surface's centre; a wall's or an obstacle's its
//! centre.

use crate::coppelia::consts::{PRIMITIVESHAPE_CYLINDER, PRIMITIVESHAPE_NONE};
use crate::sim::builtin::BuiltinSim;
use crate::sim::builtin::scene::Nominal;
use crate::sim::builtin::sonar;
use crate::sim::builtin::world::{Shape, World};
use glam::{DAffine3, DMat3, DQuat, DVec3};
use std::f64::consts::FRAC_PI_2;

/// `sim.primitiveshape_cuboid`.
const PRIMITIVESHAPE_CUBOID: i64 = 3;

/// The objects of the scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    Base,
    LeftMotor,
    RightMotor,
    LeftWheel,
    RightWheel,
    /// `ultrasonicSensor[i]`, i in 0..16.
    Sonar(usize),
    Floor,
    /// A wall or an obstacle: index into the built-in world's shapes.
    Solid(usize),
}

/// What kind of scene object a part is (`sim.sceneobject_*`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Shape,
    Joint,
    ProximitySensor,
}

impl Part {
    pub fn kind(self) -> Kind {
        match self {
            Part::LeftMotor | Part::RightMotor => Kind::Joint,
            Part::Sonar(_) => Kind::ProximitySensor,
            _ => Kind::Shape,
        }
    }

    pub fn is_joint(self) -> bool {
        self.kind() == Kind::Joint
    }

    pub fn is_shape(self) -> bool {
        self.kind() == Kind::Shape
    }

    /// 0 left, 1 right (the built-in simulator's wheel index), for joints.
    pub fn side(self) -> Option<usize> {
        match self {
            Part::LeftMotor => Some(0),
            Part::RightMotor => Some(1),
            _ => None,
        }
    }

    /// Whether it moves with the robot.
    pub fn on_robot(self) -> bool {
        !matches!(self, Part::Floor | Part::Solid(_))
    }

    fn parent(self) -> Option<Part> {
        match self {
            Part::Base | Part::Floor | Part::Solid(_) => None,
            Part::LeftMotor | Part::RightMotor | Part::Sonar(_) => Some(Part::Base),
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
    /// The alias paths are made of (`leftMotor`, `ultrasonicSensor`).
    pub alias: String,
    /// The deprecated pre-4.3 object name (`PioneerP3DX_leftMotor`,
    /// `PioneerP3DX_ultrasonicSensor4`), still accepted by `sim.getObject` without a slash.
    pub name: String,
}

/// How a path failed to resolve.
#[derive(Debug, Clone, PartialEq)]
pub enum PathError {
    /// Well formed, but no object has it.
    NotFound,
    /// Relative paths (`./`, `:`) need a script object; wildcards are not emulated.
    Unsupported,
}

/// Height of the walls and obstacles (the built-in world is flat; CoppeliaSim's are solids).
pub const SOLID_HEIGHT: f64 = 0.4;
/// The floor's size when the scene has no walls (CoppeliaSim's default floor is 25 m × 25 m).
pub const OPEN_FLOOR_SIZE: f64 = 25.0;
/// The floor's thickness (its top is z = 0).
pub const FLOOR_THICKNESS: f64 = 0.1;
/// Width of the wheel cylinders.
pub const WHEEL_WIDTH: f64 = 0.0475;
/// Height of the sonar ring above the wheel axle.
pub const SONAR_HEIGHT: f64 = 0.09;
/// The P3DX body's bounding box in the base frame, metres: 455 × 381 × 237 mm, the axle 0.19 m
/// behind its front and the floor R below.
const BASE_BBOX: ([f64; 3], [f64; 3]) = ([-0.265, -0.19, -0.0975], [0.19, 0.19, 0.14]);

/// The scene's objects and dimensions.
#[derive(Debug, Clone)]
pub struct Model {
    objects: Vec<Object>,
    wheel_radius: f64,
    half_track: f64,
    solids: Vec<Shape>,
    floor: (glam::DVec2, glam::DVec2),
}

impl Model {
    /// The P3DX under `robot_alias` (`PioneerP3DX` in the stock scene), sized by the scene, in
    /// `world`.
    pub fn new(robot_alias: &str, nominal: &Nominal, world: &World) -> Model {
        let robot = |handle, part, alias: &str, old: &str| Object {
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
                format!("{robot_alias}_{old}")
            },
        };
        // Handles as a CoppeliaSim scene might number them; clients must not rely on values.
        // Hierarchy order: the order `[n]` and `{n}` count in.
        let mut objects = vec![
            Object {
                handle: 10,
                part: Part::Floor,
                alias: "Floor".into(),
                name: "Floor".into(),
            },
            robot(15, Part::Base, "", ""),
            robot(50, Part::LeftMotor, "leftMotor", "leftMotor"),
            robot(52, Part::LeftWheel, "leftWheel", "leftWheel"),
            robot(51, Part::RightMotor, "rightMotor", "rightMotor"),
            robot(53, Part::RightWheel, "rightWheel", "rightWheel"),
        ];
        for i in 0..16 {
            objects.push(robot(
                60 + i as i64,
                Part::Sonar(i),
                "ultrasonicSensor",
                &format!("ultrasonicSensor{}", i + 1),
            ));
        }
        let walls = if world.floor.is_some() { 4 } else { 0 };
        let (mut boxes, mut cylinders) = (0, 0);
        for (i, shape) in world.shapes.iter().enumerate() {
            let alias = if i < walls {
                "wall"
            } else if matches!(shape, Shape::Box { .. }) {
                boxes += 1;
                "Cuboid"
            } else {
                cylinders += 1;
                "Cylinder"
            };
            let n = if i < walls {
                i
            } else if alias == "Cuboid" {
                boxes - 1
            } else {
                cylinders - 1
            };
            objects.push(Object {
                handle: 100 + i as i64,
                part: Part::Solid(i),
                alias: alias.into(),
                name: format!("{alias}{n}"),
            });
        }
        let half = OPEN_FLOOR_SIZE / 2.0;
        Model {
            objects,
            wheel_radius: nominal.wheel_radius,
            half_track: nominal.half_track,
            solids: world.shapes.clone(),
            floor: world
                .floor
                .unwrap_or((glam::DVec2::new(-half, -half), glam::DVec2::new(half, half))),
        }
    }

    pub fn objects(&self) -> &[Object] {
        &self.objects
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

    /// The object a world shape (wall or obstacle) is.
    pub fn solid_handle(&self, shape: usize) -> i64 {
        self.object(Part::Solid(shape)).handle
    }

    /// Every object's full path, for error messages (the sixteen sensors as one).
    pub fn paths(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for o in &self.objects {
            let p = self.full_path(o.part);
            if !out.contains(&p) {
                out.push(p);
            }
        }
        out.into_iter()
            .map(|p| {
                if p.ends_with("/ultrasonicSensor") {
                    p + "[0..15]"
                } else {
                    p
                }
            })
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
    /// where `a` is any object with that alias (the first in the hierarchy if several) and
    /// each further segment a child of the previous; `alias[n]` is the n-th such object at
    /// that level, `alias{n}` the n-th in the (sub)tree; or an old object name without a slash.
    /// `index` (the options' `index`) picks the n-th match of the whole path.
    pub fn find(&self, path: &str, index: usize) -> Result<&Object, PathError> {
        if path.starts_with('.') || path.starts_with(':') || path.contains('*') {
            return Err(PathError::Unsupported);
        }
        let Some(rest) = path.strip_prefix('/') else {
            return self
                .objects
                .iter()
                .filter(|o| o.name == path)
                .nth(index)
                .ok_or(PathError::NotFound);
        };
        let mut current: Option<&Object> = None;
        let segments: Vec<&str> = rest.split('/').collect();
        for (k, segment) in segments.iter().enumerate() {
            let (alias, pick) = parse_segment(segment).ok_or(PathError::NotFound)?;
            let candidates = self.objects.iter().filter(|o| {
                o.alias == alias
                    && match (current, pick) {
                        // The first segment: anywhere in the scene.
                        (None, _) => true,
                        (Some(c), Pick::Tree(_)) => self.descends_from(o.part, c.part),
                        (Some(c), _) => o.part.parent() == Some(c.part),
                    }
            });
            let last = k + 1 == segments.len();
            let n = match pick {
                Pick::First => {
                    if last {
                        index
                    } else {
                        0
                    }
                }
                Pick::Level(n) | Pick::Tree(n) => n,
            };
            current = Some(candidates.into_iter().nth(n).ok_or(PathError::NotFound)?);
        }
        current.ok_or(PathError::NotFound)
    }

    fn descends_from(&self, part: Part, ancestor: Part) -> bool {
        let mut p = part.parent();
        while let Some(q) = p {
            if q == ancestor {
                return true;
            }
            p = q.parent();
        }
        false
    }

    /// Parent handle, or -1 for an object at the root (a child of the world).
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
            Part::Sonar(i) => {
                let (x, y, heading_deg) = sonar::LAYOUT[i];
                let (s, c) = heading_deg.to_radians().sin_cos();
                // z along the heading, y up, x = y × z.
                let rotation =
                    DMat3::from_cols(DVec3::new(-s, c, 0.0), DVec3::Z, DVec3::new(c, s, 0.0));
                DAffine3::from_mat3_translation(rotation, DVec3::new(x, y, SONAR_HEIGHT))
            }
            Part::Floor => {
                let (min, max) = self.floor;
                let c = (min + max) / 2.0;
                DAffine3::from_translation(DVec3::new(c.x, c.y, 0.0))
            }
            Part::Solid(i) => {
                let c = match self.solids[i] {
                    Shape::Box { min, max } => (min + max) / 2.0,
                    Shape::Cylinder { centre, .. } => centre,
                };
                DAffine3::from_translation(DVec3::new(c.x, c.y, SOLID_HEIGHT / 2.0))
            }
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
    /// cylinders (primitive + convex, dims[0] = diameter), the floor, walls and box obstacles
    /// primitive cuboids, the round obstacles cylinders; the base is a plain mesh.
    pub fn shape_geom_info(&self, part: Part) -> (i64, i64, [f64; 4]) {
        match part {
            Part::LeftWheel | Part::RightWheel => {
                let d = 2.0 * self.wheel_radius;
                (6, PRIMITIVESHAPE_CYLINDER, [d, d, WHEEL_WIDTH, 0.0])
            }
            Part::Floor | Part::Solid(_) => {
                let (min, max) = self.bbox(part).expect("a shape has a bounding box");
                let size = [max[0] - min[0], max[1] - min[1], max[2] - min[2]];
                let pure = match part {
                    Part::Solid(i) if matches!(self.solids[i], Shape::Cylinder { .. }) => {
                        PRIMITIVESHAPE_CYLINDER
                    }
                    _ => PRIMITIVESHAPE_CUBOID,
                };
                (6, pure, [size[0], size[1], size[2], 0.0])
            }
            _ => (0, PRIMITIVESHAPE_NONE, [0.0; 4]),
        }
    }

    /// A shape's bounding box in its own frame (`objfloatparam_objbbox_{min,max}_{x,y,z}`);
    /// `None` for joints and sensors.
    pub fn bbox(&self, part: Part) -> Option<([f64; 3], [f64; 3])> {
        let r = self.wheel_radius;
        let h = SOLID_HEIGHT / 2.0;
        Some(match part {
            Part::Base => BASE_BBOX,
            Part::LeftWheel | Part::RightWheel => {
                ([-r, -r, -WHEEL_WIDTH / 2.0], [r, r, WHEEL_WIDTH / 2.0])
            }
            Part::Floor => {
                let (min, max) = self.floor;
                let half = (max - min) / 2.0;
                ([-half.x, -half.y, -FLOOR_THICKNESS], [half.x, half.y, 0.0])
            }
            Part::Solid(i) => match self.solids[i] {
                Shape::Box { min, max } => {
                    let half = (max - min) / 2.0;
                    ([-half.x, -half.y, -h], [half.x, half.y, h])
                }
                Shape::Cylinder { radius, .. } => ([-radius, -radius, -h], [radius, radius, h]),
            },
            _ => return None,
        })
    }

    /// Linear and angular velocity of `part` in the world frame (`sim.getObjectVelocity`),
    /// from the base's motion over the last step and, for a wheel, its own spin.
    pub fn velocity(&self, part: Part, sim: &BuiltinSim) -> (DVec3, DVec3) {
        if !part.on_robot() {
            return (DVec3::ZERO, DVec3::ZERO);
        }
        let (v, w) = sim.base_velocity();
        let omega = DVec3::new(0.0, 0.0, w);
        let base = self.world_pose(Part::Base, sim).translation;
        let at = self.world_pose(part, sim).translation;
        let linear = DVec3::new(v.x, v.y, 0.0) + omega.cross(at - base);
        let spin = match part {
            Part::LeftWheel => sim.current().omega_l,
            Part::RightWheel => sim.current().omega_r,
            _ => 0.0,
        };
        // A wheel spins about its joint's z: the base's +y.
        let axle = self.world_pose(Part::Base, sim).matrix3 * DVec3::Y;
        (linear, omega + axle * spin)
    }
}

/// How a path segment picks among objects with its alias.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Pick {
    First,
    /// `alias[n]`: among siblings.
    Level(usize),
    /// `alias{n}`: in the whole (sub)tree.
    Tree(usize),
}

fn parse_segment(segment: &str) -> Option<(&str, Pick)> {
    let index = |s: &str, close: char| s.strip_suffix(close)?.parse::<usize>().ok();
    if let Some((alias, rest)) = segment.split_once('[') {
        Some((alias, Pick::Level(index(rest, ']')?)))
    } else if let Some((alias, rest)) = segment.split_once('{') {
        Some((alias, Pick::Tree(index(rest, '}')?)))
    } else {
        Some((segment, Pick::First))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::builtin::scene::Scene;

    fn model() -> (Model, BuiltinSim) {
        let scene = Scene::load("arena").unwrap();
        let sim = BuiltinSim::new(scene.clone(), None);
        (Model::new("PioneerP3DX", &scene.robot, sim.world()), sim)
    }

    #[test]
    fn paths_resolve_like_coppeliasim_unique_aliases_and_indices() {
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
            ("/PioneerP3DX/ultrasonicSensor[3]", Part::Sonar(3)),
            ("/PioneerP3DX/ultrasonicSensor", Part::Sonar(0)),
            ("/ultrasonicSensor[15]", Part::Sonar(15)),
            ("/PioneerP3DX/ultrasonicSensor{7}", Part::Sonar(7)),
            ("PioneerP3DX_ultrasonicSensor4", Part::Sonar(3)),
            ("/Floor", Part::Floor),
            ("/wall[2]", Part::Solid(2)),
            ("/Cylinder[1]", Part::Solid(7)),
        ] {
            assert_eq!(m.find(path, 0).map(|o| o.part), Ok(part), "{path}");
        }
        assert_eq!(
            m.find("/PioneerP3DX/ultrasonicSensor", 5).map(|o| o.part),
            Ok(Part::Sonar(5))
        );
        for path in [
            "/Pioneer3DX",
            "/PioneerP3DX/rightWheel",
            "/leftMotor/rightWheel",
            "/PioneerP3DX/ultrasonicSensor[16]",
            "/PioneerP3DX/ultrasonicSensor[x]",
            "",
            "/",
        ] {
            assert_eq!(m.find(path, 0), Err(PathError::NotFound), "{path}");
        }
        assert_eq!(m.find("./leftMotor", 0), Err(PathError::Unsupported));
        assert_eq!(m.find("/leftMotor*", 0), Err(PathError::Unsupported));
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
        let bottom_in_wheel = wheel
            .inverse()
            .transform_point3(DVec3::new(0.0, 0.1655, -0.0975));
        let moved = wheel * DAffine3::from_quat(DQuat::from_rotation_z(0.1));
        assert!(moved.transform_point3(bottom_in_wheel).x < 0.0);
    }

    #[test]
    fn a_sonars_z_axis_points_along_its_heading() {
        let (m, sim) = model();
        for i in [0, 3, 8, 12] {
            let pose = m.pose_in(Part::Sonar(i), Some(Part::Base), &sim);
            let z = pose.matrix3 * DVec3::Z;
            let a = sonar::LAYOUT[i].2.to_radians();
            assert!(
                (z - DVec3::new(a.cos(), a.sin(), 0.0)).length() < 1e-12,
                "{i}"
            );
            assert!((pose.matrix3.determinant() - 1.0).abs() < 1e-12);
        }
    }
}
