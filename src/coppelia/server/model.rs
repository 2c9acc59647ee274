//! The scene objects the twin serves — the P3DX base, its motor joints and wheel shapes, its
//! caster, its 16 ultrasonic sensors, the floor, the walls and the obstacles — found by object
//! paths resolved as CoppeliaSim resolves them, with poses, sizes and velocities computed from
//! the built-in simulator's state.
//!
//! Frames as in the stock model: the base frame sits on the wheel axle (x forward, y left, z up),
//! the motor joints at y = ±L_half with their rotation axis (joint z) along the base's +y, so a
//! positive joint velocity rolls either wheel forward; each wheel turns with its joint, its
//! cylinder along its own z (so its bounding box spans ±R in x and y). A proximity sensor
//! detects along its own +z: each ultrasonic sensor's z points along its heading in the sonar
//! ring, its y up. The floor's frame is its top surface's centre; a wall's or an obstacle's its
//! centre.
//!
//! The caster, as in the stock model (`caster_freeJoint1` → `caster_link` → `caster_freeJoint2`
//! → `caster_wheel`, below the base): a swivel joint with a vertical axis behind the axle, a
//! fork, an axle joint along the base's y and a 75 mm wheel touching the floor. The built-in
//! simulator has no caster (its robot is a kinematic differential drive), so both free joints
//! are held at 0: the caster trails straight behind and moves rigidly with the base.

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
    /// `caster_freeJoint1`: the caster's swivel (a free joint, vertical axis).
    CasterSwivel,
    /// `caster_link`: the caster's fork.
    CasterLink,
    /// `caster_freeJoint2`: the caster wheel's axle (a free joint).
    CasterAxle,
    /// `caster_wheel`.
    CasterWheel,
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
            Part::LeftMotor | Part::RightMotor | Part::CasterSwivel | Part::CasterAxle => {
                Kind::Joint
            }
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

    /// One of the caster's free joints (passive; not simulated).
    pub fn is_caster_joint(self) -> bool {
        matches!(self, Part::CasterSwivel | Part::CasterAxle)
    }

    /// 0 left, 1 right (the built-in simulator's wheel index), for the motors.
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
            Part::CasterSwivel => Some(Part::Base),
            Part::CasterLink => Some(Part::CasterSwivel),
            Part::CasterAxle => Some(Part::CasterLink),
            Part::CasterWheel => Some(Part::CasterAxle),
        }
    }

    /// Whether it is a model base (what `:` in a path climbs to): the robot, and the floor
    /// (CoppeliaSim's default floor is a model).
    fn is_model_base(self) -> bool {
        matches!(self, Part::Base | Part::Floor)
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

/// The longest object path the twin resolves (longer ones are not found). CoppeliaSim has no
/// limit; a bound keeps a hostile path with thousands of wildcards from costing seconds.
pub const MAX_PATH_BYTES: usize = 1024;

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
/// The caster's swivel axis in the base frame: behind the axle, under the body.
pub const CASTER_SWIVEL: [f64; 3] = [-0.2, 0.0, -0.02];
/// The caster wheel's axle in the fork's (= the swivel's) frame: trailing 25 mm behind the
/// swivel, low enough for the wheel to touch the floor.
pub const CASTER_AXLE: [f64; 3] = [-0.025, 0.0, -0.04];
/// The caster wheel's radius (the P3DX's 75 mm caster) and width.
pub const CASTER_RADIUS: f64 = 0.0375;
pub const CASTER_WIDTH: f64 = 0.025;
/// The fork's bounding box in its own frame (from the swivel down to the axle and around it).
const CASTER_LINK_BBOX: ([f64; 3], [f64; 3]) = ([-0.04, -0.02, -0.05], [0.01, 0.02, 0.0]);

/// What clients changed in the scene beyond the built-in simulator's state: a base pose with a
/// height or a tilt (shown until the next step, when the robot is back on the floor), motor
/// positions set by `sim.setJointPosition`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides {
    /// The base's world pose as a client set it, when off the floor or tilted.
    pub base: Option<DAffine3>,
    /// The same, set while the simulation was stopped: the scene's, restored by a stop.
    pub scene_base: Option<DAffine3>,
    /// A motor's position set during a run: shown until the next step (the dynamics engine
    /// owns a dynamic joint's position and reports its own at every step).
    pub joint: [Option<f64>; 2],
    /// Added to each motor's angle: positions set while the simulation is stopped change the
    /// scene itself, so every later run starts from them.
    pub joint_offset: [f64; 2],
}

/// The scene's objects and dimensions.
#[derive(Debug, Clone)]
pub struct Model {
    objects: Vec<Object>,
    wheel_radius: f64,
    half_track: f64,
    solids: Vec<Shape>,
    floor: (glam::DVec2, glam::DVec2),
    /// See [`Overrides`].
    pub overrides: Overrides,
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
            robot(
                54,
                Part::CasterSwivel,
                "caster_freeJoint1",
                "caster_freeJoint1",
            ),
            robot(55, Part::CasterLink, "caster_link", "caster_link"),
            robot(
                56,
                Part::CasterAxle,
                "caster_freeJoint2",
                "caster_freeJoint2",
            ),
            robot(57, Part::CasterWheel, "caster_wheel", "caster_wheel"),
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
            overrides: Overrides::default(),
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

    /// An object by its deprecated name (`PioneerP3DX_leftMotor`), as `sim.getObjectHandle`
    /// still finds them; `index` picks the n-th of several.
    pub fn find_name(&self, name: &str, index: i64) -> Option<&Object> {
        self.objects
            .iter()
            .filter(|o| o.name == name)
            .nth(usize::try_from(index.max(0)).ok()?)
    }

    /// Resolves an object path as `sim.getObject` does (coppeliaSimLib's
    /// `CSceneObjectContainer::getObjectFromPath`, c7b6447, followed line by line): `from` is
    /// the object relative paths start at (the `proxy` option; a remote client is unassociated
    /// code, so without a proxy `./` and `:/` start at the scene's root), `index` the options'
    /// `index` (-1: none). A segment matches an object with that alias (`*` and `?` wildcards)
    /// anywhere below the previous one, that level first; `alias[n]` is the n-th match among
    /// siblings, `alias{n}` the n-th match in the (sub)tree, `index` the n-th match of the last
    /// segment; `.`, `..`, `:` and `::` climb to the object, its parent, its model and the
    /// parent model. Anything else (an old name without a leading `/`, `.` or `:`) is no path.
    pub fn find(&self, path: &str, index: i64, from: Option<Part>) -> Option<&Object> {
        if path.len() > MAX_PATH_BYTES {
            return None;
        }
        let mut path = path.to_owned();
        let mut emitting = from;
        while !path.is_empty() {
            let it = self.complex_path(emitting, &mut path, index)?;
            if path.is_empty() {
                return Some(self.object(it));
            }
            emitting = Some(it);
        }
        None
    }

    /// `_getObjectFromComplexPath`: for `/a{i}/b/c`, returns `a{i}` and leaves `./b/c` in `path`.
    fn complex_path(&self, emitting: Option<Part>, path: &mut String, index: i64) -> Option<Part> {
        if let (Some(p1), Some(p2)) = (path.find('{'), path.find('}'))
            && p2 > p1 + 1
            && (p2 != path.len() - 1 || index == -1)
            && let Ok(n) = path[p1 + 1..p2].parse::<i32>()
        {
            let head = path[..p1].to_owned();
            let rest = &path[p2 + 1..];
            *path = if rest.is_empty() {
                String::new()
            } else {
                format!(".{rest}")
            };
            return self.simple_path(emitting, &head, i64::from(n));
        }
        let whole = std::mem::take(path);
        self.simple_path(emitting, &whole, index)
    }

    /// The model `part` is in (itself if it is one), climbing from `part`.
    fn model_of(&self, mut part: Option<Part>) -> Option<Part> {
        while let Some(p) = part {
            if p.is_model_base() {
                return Some(p);
            }
            part = p.parent();
        }
        None
    }

    /// `_getObjectFromSimplePath`.
    fn simple_path(&self, emitting: Option<Part>, path: &str, mut index: i64) -> Option<Part> {
        let mut nm = path;
        let first = nm.chars().next()?;
        let mut em: Option<Part> = None;
        match first {
            '/' => {
                nm = &nm[1..];
                if nm.starts_with(['.', ':', '/']) {
                    return None;
                }
            }
            '.' | ':' => {
                em = emitting;
                if nm == ":" {
                    return self.model_of(em);
                }
                if nm == "." {
                    return em;
                }
                if let Some(rest) = nm.strip_prefix("./") {
                    nm = rest;
                }
                if let Some(rest) = nm.strip_prefix(":/") {
                    nm = rest;
                    em = self.model_of(em);
                }
                while nm.starts_with("::") || nm.starts_with("..") {
                    let here = em?;
                    let model = nm.starts_with("::");
                    nm = &nm[2..];
                    let mut up = if model {
                        self.model_of(Some(here))?.parent()
                    } else {
                        here.parent()
                    };
                    if model {
                        up = self.model_of(up);
                    }
                    em = up;
                    if nm.is_empty() {
                        return em;
                    }
                    nm = nm.strip_prefix('/')?;
                }
            }
            _ => return None,
        }
        self.in_tree(em, nm, &mut index)
    }

    /// The children of `parent` (the scene's root objects for None), in hierarchy order.
    fn children(&self, parent: Option<Part>) -> impl Iterator<Item = &Object> {
        self.objects
            .iter()
            .filter(move |o| o.part.parent() == parent)
    }

    /// `_getObjectInTree`: the first segment of `path` among `base`'s children, then further
    /// down; each match's subtree is searched for the rest of the path.
    fn in_tree(&self, base: Option<Part>, path: &str, index: &mut i64) -> Option<Part> {
        let (segment, rest) = match path.split_once('/') {
            Some((a, b)) => (a, b),
            None => (path, ""),
        };
        let mut alias = segment;
        let mut name_index: i64 = 0;
        let mut using_name_index = false;
        if let Some(ob) = segment.find('[') {
            using_name_index = true;
            if let Some(inner) = segment.strip_suffix(']') {
                // An invalid number leaves `alias[x` as the alias: it matches nothing.
                if let Ok(n) = inner[ob + 1..].parse::<i32>() {
                    name_index = i64::from(n);
                    alias = &segment[..ob];
                } else {
                    alias = inner;
                }
            }
        }
        let mut next_level = Vec::new();
        for it in self.children(base) {
            let mut explore = true;
            if wildcard_match(alias, &it.alias) {
                explore = !using_name_index;
                if name_index == 0 {
                    if rest.is_empty() {
                        if *index > 0 {
                            *index -= 1;
                        } else {
                            return Some(it.part);
                        }
                    } else if let Some(r) = self.in_tree(Some(it.part), rest, index) {
                        return Some(r);
                    }
                }
                if using_name_index {
                    name_index -= 1;
                }
            }
            if explore {
                next_level.push(it.part);
            }
        }
        next_level
            .into_iter()
            .find_map(|p| self.in_tree(Some(p), path, index))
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
            Part::Base if self.overrides.base.is_some() => {
                self.overrides.base.unwrap_or(DAffine3::IDENTITY)
            }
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
            Part::LeftWheel => {
                DAffine3::from_quat(DQuat::from_rotation_z(self.joint_position(0, sim)))
            }
            Part::RightWheel => {
                DAffine3::from_quat(DQuat::from_rotation_z(self.joint_position(1, sim)))
            }
            // The swivel's axis is the base's z; the link hangs from it; the axle (joint z)
            // along the base's +y like the motors'; the wheel turns with its joint (held at 0).
            Part::CasterSwivel => DAffine3::from_translation(DVec3::from_array(CASTER_SWIVEL)),
            Part::CasterLink => DAffine3::IDENTITY,
            Part::CasterAxle => DAffine3::from_rotation_translation(
                joint_axis_along_y,
                DVec3::from_array(CASTER_AXLE),
            ),
            Part::CasterWheel => DAffine3::IDENTITY,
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

    /// Motor `side`'s position as `sim.getJointPosition` reports it: the simulator's angle, or
    /// what a client set (see [`Overrides`]), wrapped to (-π, π] like a cyclic joint.
    pub fn joint_position(&self, side: usize, sim: &BuiltinSim) -> f64 {
        if let Some(p) = self.overrides.joint[side] {
            return p;
        }
        let s = sim.current();
        let raw = if side == 0 { s.angle_l } else { s.angle_r };
        let offset = self.overrides.joint_offset[side];
        if offset == 0.0 {
            raw
        } else {
            crate::frames::wrap_pi(raw + offset)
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
            Part::CasterWheel => {
                let d = 2.0 * CASTER_RADIUS;
                (6, PRIMITIVESHAPE_CYLINDER, [d, d, CASTER_WIDTH, 0.0])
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
            Part::CasterLink => CASTER_LINK_BBOX,
            Part::CasterWheel => {
                let (r, w) = (CASTER_RADIUS, CASTER_WIDTH / 2.0);
                ([-r, -r, -w], [r, r, w])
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

/// CoppeliaSim's `utils::doStringMatch_wildcard`: `?` is any one character, `*` any run of
/// them — with its one quirk kept (a `*` that is not the pattern's last character matches no
/// empty rest, so `a**` does not match `a`). Table-driven rather than recursive, so a pattern
/// of many `*` costs len(pattern) × len(alias), not exponential time.
fn wildcard_match(pattern: &str, text: &str) -> bool {
    let w: Vec<char> = pattern.chars().collect();
    let s: Vec<char> = text.chars().collect();
    // row[j]: whether w[i..] matches s[j..], computed from the pattern's end back.
    let mut row: Vec<bool> = (0..=s.len()).map(|j| j == s.len()).collect();
    for i in (0..w.len()).rev() {
        let mut next = vec![false; s.len() + 1];
        for j in (0..=s.len()).rev() {
            next[j] = if j == s.len() {
                w[i] == '*' && i + 1 == w.len()
            } else if w[i] == '*' {
                row[j] || next[j + 1]
            } else {
                (w[i] == '?' || w[i] == s[j]) && row[j + 1]
            };
        }
        row = next;
    }
    row[0]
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
        let found =
            |path: &str, index: i64, from: Option<Part>| m.find(path, index, from).map(|o| o.part);
        for (path, part) in [
            ("/PioneerP3DX", Part::Base),
            ("/PioneerP3DX/leftMotor", Part::LeftMotor),
            ("/leftMotor", Part::LeftMotor),
            ("/rightMotor", Part::RightMotor),
            ("/rightMotor/rightWheel", Part::RightWheel),
            ("/leftMotor/leftWheel", Part::LeftWheel),
            ("/PioneerP3DX/rightMotor/rightWheel", Part::RightWheel),
            // A segment matches anywhere below the previous one, not only a child.
            ("/PioneerP3DX/rightWheel", Part::RightWheel),
            ("/PioneerP3DX/caster_freeJoint2", Part::CasterAxle),
            (
                "/PioneerP3DX/caster_freeJoint1/caster_link/caster_freeJoint2/caster_wheel",
                Part::CasterWheel,
            ),
            ("/caster_wheel", Part::CasterWheel),
            ("/PioneerP3DX/ultrasonicSensor[3]", Part::Sonar(3)),
            ("/PioneerP3DX/ultrasonicSensor", Part::Sonar(0)),
            ("/ultrasonicSensor[15]", Part::Sonar(15)),
            ("/PioneerP3DX/ultrasonicSensor{7}", Part::Sonar(7)),
            ("/PioneerP3DX{0}/ultrasonicSensor{7}", Part::Sonar(7)),
            ("/Floor", Part::Floor),
            ("/wall[2]", Part::Solid(2)),
            ("/Cylinder[1]", Part::Solid(7)),
            // Wildcards: the first match, that level first.
            ("/PioneerP3DX/*Motor", Part::LeftMotor),
            ("/PioneerP3DX/right*", Part::RightMotor),
            ("/PioneerP3DX/ultrasonicSens?r", Part::Sonar(0)),
            ("/Pioneer*", Part::Base),
            ("/*/leftWheel", Part::LeftWheel),
            // Relative paths of unassociated code start at the root.
            ("./leftMotor", Part::LeftMotor),
            (":/rightWheel", Part::RightWheel),
        ] {
            assert_eq!(found(path, -1, None), Some(part), "{path}");
        }
        assert_eq!(
            found("/PioneerP3DX/ultrasonicSensor", 5, None),
            Some(Part::Sonar(5))
        );
        assert_eq!(found("/ultrasonicSensor*", 15, None), Some(Part::Sonar(15)));
        assert_eq!(found("/ultrasonicSensor*", 16, None), None);
        // The n-th match of the whole search: the sensors come after the motors, wheels and
        // caster in the base's subtree.
        assert_eq!(found("/PioneerP3DX/*", 0, None), Some(Part::LeftMotor));
        // Relative to a proxy object.
        let base = Some(Part::Base);
        assert_eq!(found("./leftMotor", -1, base), Some(Part::LeftMotor));
        assert_eq!(found(".", -1, base), Some(Part::Base));
        assert_eq!(
            found("./ultrasonicSensor[4]", -1, base),
            Some(Part::Sonar(4))
        );
        assert_eq!(
            found("..", -1, Some(Part::LeftWheel)),
            Some(Part::LeftMotor)
        );
        assert_eq!(found("../..", -1, Some(Part::LeftWheel)), Some(Part::Base));
        assert_eq!(found(":", -1, Some(Part::CasterWheel)), Some(Part::Base));
        assert_eq!(
            found(":/rightWheel", -1, Some(Part::LeftWheel)),
            Some(Part::RightWheel)
        );
        assert_eq!(
            found("../rightWheel", -1, Some(Part::RightWheel)),
            Some(Part::RightWheel)
        );
        assert_eq!(found("./rightWheel", -1, Some(Part::LeftMotor)), None);
        for path in [
            "/Pioneer3DX",
            "/leftMotor/rightWheel",
            "/PioneerP3DX/ultrasonicSensor[16]",
            "/PioneerP3DX/ultrasonicSensor[x]",
            "/PioneerP3DX/ultrasonicSensor[-1]",
            "/Floor/leftMotor",
            // Old names are for sim.getObjectHandle only.
            "PioneerP3DX",
            "PioneerP3DX_rightWheel",
            "",
            "/",
            "//leftMotor",
            "/./leftMotor",
            ".",
            "..",
            ":",
            "/leftMotor**",
        ] {
            assert_eq!(found(path, -1, None), None, "{path}");
        }
        assert_eq!(
            m.find_name("PioneerP3DX_rightWheel", -1).map(|o| o.part),
            Some(Part::RightWheel)
        );
        assert_eq!(
            m.find_name("PioneerP3DX_ultrasonicSensor4", -1)
                .map(|o| o.part),
            Some(Part::Sonar(3))
        );
        assert_eq!(
            m.find_name("PioneerP3DX_caster_wheel", -1).map(|o| o.part),
            Some(Part::CasterWheel)
        );
        // A path of many wildcards is refused quickly.
        let stars = format!("/{}", "*".repeat(MAX_PATH_BYTES - 2));
        assert_eq!(found(&stars, -1, None), Some(Part::Floor));
        assert_eq!(found(&"*".repeat(MAX_PATH_BYTES + 1), -1, None), None);
    }

    #[test]
    fn wildcards_match_as_coppeliasims_matcher() {
        for (w, s, ok) in [
            ("a", "a", true),
            ("a", "ab", false),
            ("*", "", true),
            ("*", "abc", true),
            ("a*", "a", true),
            ("a**", "a", false),
            ("*c", "abc", true),
            ("a?c", "abc", true),
            ("a?c", "ac", false),
            ("*Motor", "leftMotor", true),
            ("left*r", "leftMotor", true),
            ("", "", true),
            ("", "a", false),
        ] {
            assert_eq!(wildcard_match(w, s), ok, "{w} vs {s}");
        }
    }

    #[test]
    fn the_caster_wheel_touches_the_floor_behind_the_axle() {
        let (m, sim) = model();
        let wheel = m.world_pose(Part::CasterWheel, &sim);
        let (min, max) = m.bbox(Part::CasterWheel).unwrap();
        assert_eq!((max[0] - min[0], max[1] - min[1]), (0.075, 0.075));
        // The wheel's centre is its radius above the floor (z = 0).
        assert!(
            (wheel.translation.z - CASTER_RADIUS).abs() < 1e-12,
            "{wheel:?}"
        );
        let in_base = m
            .pose_in(Part::CasterWheel, Some(Part::Base), &sim)
            .translation;
        assert!(
            (in_base - DVec3::new(-0.225, 0.0, -0.06)).length() < 1e-12,
            "{in_base}"
        );
        // Its axle is along the base's y, like the motors'.
        let axle = m.pose_in(Part::CasterAxle, Some(Part::Base), &sim).matrix3 * DVec3::Z;
        assert!((axle - DVec3::Y).length() < 1e-12);
        assert!(m.bbox(Part::CasterSwivel).is_none());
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
