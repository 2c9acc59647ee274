//! Object functions: poses (with handle flags and every `relativeTo` the manual allows),
//! matrices, velocities, bounding boxes and joint parameters, and placing the robot base.
//!
//! From CoppeliaSim (`simInternal.cpp`, coppeliaSimLib c7b6447): a handle may carry flags
//! (`handle & sim_handleflag_flagmask`, 0x0fc00000), the object is `handle &
//! sim_handleflag_handlemask` (0x003fffff); `sim.handleflag_wxyzquat` turns a quaternion's order
//! at the interface from x y z w into w x y z. `relativeTo` is `sim.handle_world` (-1, the
//! default), `sim.handle_parent` (-11), `sim.handle_inverse` (-14: the world relative to the
//! object) or an object. Matrices are 12 numbers, row by row, of the 3 × 4 [R | t].

use super::args::Args;
use super::model::Part;
use super::simulation::RunState;
use super::state::TwinState;
use crate::coppelia::codec::{Value, int};
use crate::coppelia::consts;
use crate::frames::Pose2;
use glam::{DAffine3, DMat3, DQuat, DVec3, EulerRot};

/// The object functions the twin serves.
pub const FUNCTIONS: &[&str] = &[
    "getObjectPosition",
    "getObjectOrientation",
    "getObjectQuaternion",
    "getObjectPose",
    "getObjectMatrix",
    "getObjectVelocity",
    "setObjectPosition",
    "setObjectOrientation",
    "setObjectQuaternion",
    "setObjectPose",
    "setObjectMatrix",
    "getObjectFloatParam",
    "getObjectInt32Param",
    "getObjectType",
    "getJointTargetVelocity",
    "getJointType",
    "getObjectChild",
];

const HANDLE_MASK: i64 = 0x003f_ffff;
const FLAG_MASK: i64 = 0x0fc0_0000;
const HANDLE_INVERSE: i64 = -14;
const HANDLEFLAG_WXYZQUAT: i64 = 0x0100_0000;

// Parameter identifiers (simConst.h).
const OBJFLOATPARAM_ABS_X_VELOCITY: i64 = 11;
const OBJFLOATPARAM_ABS_ROT_VELOCITY: i64 = 14;
const OBJFLOATPARAM_OBJBBOX_MIN_X: i64 = 15;
const OBJFLOATPARAM_OBJBBOX_MAX_Z: i64 = 20;
const OBJFLOATPARAM_MODELBBOX_MIN_X: i64 = 21;
const OBJFLOATPARAM_MODELBBOX_MAX_Z: i64 = 26;
const JOINTINTPARAM_MOTOR_ENABLED: i64 = 2000;
const JOINTINTPARAM_CTRL_ENABLED: i64 = 2001;
const JOINTINTPARAM_DYNCTRLMODE: i64 = 2039;
const JOINTDYNCTRL_FREE: i64 = 0;
const JOINTDYNCTRL_VELOCITY: i64 = 4;
const OBJECT_SHAPE_TYPE: i64 = 0;
const OBJECT_JOINT_TYPE: i64 = 1;
const OBJECT_PROXIMITYSENSOR_TYPE: i64 = 5;
const JOINT_REVOLUTE_SUBTYPE: i64 = 10;

fn floats(xs: &[f64]) -> Value {
    Value::Array(xs.iter().map(|&x| Value::Float(x)).collect())
}

/// An object handle with its flags.
fn object(args: &Args, i: usize, state: &TwinState) -> Result<(Part, i64), String> {
    let h = args.int(i)?;
    let (handle, flags) = if h >= 0 {
        (h & HANDLE_MASK, h & FLAG_MASK)
    } else {
        (h, 0)
    };
    state
        .model
        .by_handle(handle)
        .map(|o| (o.part, flags))
        .ok_or_else(|| args.error(format!("object does not exist (handle {h}).")))
}

/// Where a pose is expressed: the world (`None`), an object, or inverted (`handle_inverse`).
enum Frame {
    World,
    Object(Part),
    Inverse,
}

fn frame(args: &Args, i: usize, of: Part, state: &TwinState) -> Result<Frame, String> {
    match args.int_or(i, consts::HANDLE_WORLD)? {
        consts::HANDLE_WORLD => Ok(Frame::World),
        HANDLE_INVERSE => Ok(Frame::Inverse),
        consts::HANDLE_PARENT => {
            let parent = state.model.parent_handle(of);
            Ok(state
                .model
                .by_handle(parent)
                .map_or(Frame::World, |o| Frame::Object(o.part)))
        }
        _ => object(args, i, state).map(|(p, _)| Frame::Object(p)),
    }
}

/// The pose of argument 0 relative to argument `rel`, and its handle's flags.
fn pose_of(args: &Args, rel: usize, state: &TwinState) -> Result<(DAffine3, i64), String> {
    let (part, flags) = object(args, 0, state)?;
    let sim = state.simulation.sim();
    let pose = match frame(args, rel, part, state)? {
        Frame::World => state.model.pose_in(part, None, sim),
        Frame::Object(f) => state.model.pose_in(part, Some(f), sim),
        Frame::Inverse => state.model.world_pose(part, sim).inverse(),
    };
    Ok((pose, flags))
}

fn quaternion(q: DQuat, flags: i64) -> [f64; 4] {
    if flags & HANDLEFLAG_WXYZQUAT != 0 {
        [q.w, q.x, q.y, q.z]
    } else {
        [q.x, q.y, q.z, q.w]
    }
}

fn read_quaternion(args: &Args, xs: &[f64], flags: i64) -> Result<DQuat, String> {
    let q = if flags & HANDLEFLAG_WXYZQUAT != 0 {
        DQuat::from_xyzw(xs[1], xs[2], xs[3], xs[0])
    } else {
        DQuat::from_xyzw(xs[0], xs[1], xs[2], xs[3])
    };
    let n = q.length();
    if n.is_nan() || n <= 1e-9 {
        return Err(args.error("the quaternion has no length."));
    }
    Ok(q / n)
}

/// `n` numbers at argument `i`.
fn numbers(args: &Args, i: usize, n: usize) -> Result<Vec<f64>, String> {
    let xs = args.numbers(i)?;
    if xs.len() < n {
        return Err(args.error(format!(
            "argument {} has {} numbers; {n} expected.",
            i + 1,
            xs.len()
        )));
    }
    Ok(xs[..n].to_vec())
}

fn matrix12(pose: &DAffine3) -> [f64; 12] {
    let m = pose.matrix3;
    let t = pose.translation;
    [
        m.x_axis.x, m.y_axis.x, m.z_axis.x, t.x, //
        m.x_axis.y, m.y_axis.y, m.z_axis.y, t.y, //
        m.x_axis.z, m.y_axis.z, m.z_axis.z, t.z,
    ]
}

/// Runs object function `name`; `None` if it is not one.
pub fn call(state: &mut TwinState, args: &Args, name: &str) -> Option<Result<Vec<Value>, String>> {
    if !FUNCTIONS.contains(&name) {
        return None;
    }
    Some(run(state, args, name))
}

fn run(state: &mut TwinState, args: &Args, name: &str) -> Result<Vec<Value>, String> {
    match name {
        "getObjectPosition" => {
            args.count(1, 2)?;
            Ok(vec![floats(
                &pose_of(args, 1, state)?.0.translation.to_array(),
            )])
        }
        "getObjectOrientation" => {
            args.count(1, 2)?;
            let (pose, _) = pose_of(args, 1, state)?;
            let (a, b, g) = DQuat::from_affine3(&pose).to_euler(EulerRot::XYZ);
            Ok(vec![floats(&[a, b, g])])
        }
        "getObjectQuaternion" => {
            args.count(1, 2)?;
            let (pose, flags) = pose_of(args, 1, state)?;
            Ok(vec![floats(&quaternion(DQuat::from_affine3(&pose), flags))])
        }
        "getObjectPose" => {
            args.count(1, 2)?;
            let (pose, flags) = pose_of(args, 1, state)?;
            let p = pose.translation;
            let q = quaternion(DQuat::from_affine3(&pose), flags);
            Ok(vec![floats(&[p.x, p.y, p.z, q[0], q[1], q[2], q[3]])])
        }
        "getObjectMatrix" => {
            args.count(1, 2)?;
            Ok(vec![floats(&matrix12(&pose_of(args, 1, state)?.0))])
        }
        "getObjectVelocity" => {
            args.count(1, 1)?;
            let (part, _) = object(args, 0, state)?;
            let (linear, angular) = state.model.velocity(part, state.simulation.sim());
            Ok(vec![
                floats(&linear.to_array()),
                floats(&angular.to_array()),
            ])
        }
        "setObjectPosition"
        | "setObjectOrientation"
        | "setObjectQuaternion"
        | "setObjectPose"
        | "setObjectMatrix" => set_pose(state, args, name),
        "getObjectFloatParam" => {
            args.count(2, 2)?;
            let (part, _) = object(args, 0, state)?;
            let param = args.int(1)?;
            float_param(state, args, part, param).map(|x| vec![Value::Float(x)])
        }
        "getObjectInt32Param" => {
            args.count(2, 2)?;
            let (part, _) = object(args, 0, state)?;
            let param = args.int(1)?;
            // The motors: motor enabled, velocity control; the caster's free joints: motor
            // disabled, free (`sim.jointdynctrl_free`).
            let motor = part.side().is_some();
            let value = match (part.is_joint(), param) {
                (true, JOINTINTPARAM_MOTOR_ENABLED) => i64::from(motor),
                (true, JOINTINTPARAM_CTRL_ENABLED) => 0,
                (true, JOINTINTPARAM_DYNCTRLMODE) if motor => JOINTDYNCTRL_VELOCITY,
                (true, JOINTINTPARAM_DYNCTRLMODE) => JOINTDYNCTRL_FREE,
                _ => return Err(unsimulated_param(args, param)),
            };
            Ok(vec![int(value)])
        }
        "getObjectType" => {
            args.count(1, 1)?;
            let (part, _) = object(args, 0, state)?;
            Ok(vec![int(match part.kind() {
                super::model::Kind::Shape => OBJECT_SHAPE_TYPE,
                super::model::Kind::Joint => OBJECT_JOINT_TYPE,
                super::model::Kind::ProximitySensor => OBJECT_PROXIMITYSENSOR_TYPE,
            })])
        }
        "getObjectChild" => {
            // `int childHandle = sim.getObjectChild(int objectHandle, int index)`: -1 past the
            // last child; the world's children are the objects at the root.
            args.count(2, 2)?;
            let parent = match args.int(0)? {
                consts::HANDLE_WORLD => None,
                _ => Some(object(args, 0, state)?.0),
            };
            let index = args.int(1)?;
            let parent_handle = parent.map_or(-1, |p| state.model.object(p).handle);
            let child = usize::try_from(index).ok().and_then(|i| {
                state
                    .model
                    .objects()
                    .iter()
                    .filter(|o| state.model.parent_handle(o.part) == parent_handle)
                    .nth(i)
            });
            Ok(vec![int(child.map_or(-1, |o| o.handle))])
        }
        "getJointType" => {
            args.count(1, 1)?;
            args.joint(0, state)?;
            Ok(vec![int(JOINT_REVOLUTE_SUBTYPE)])
        }
        "getJointTargetVelocity" => {
            args.count(1, 1)?;
            let side = args.motor(0, state)?;
            Ok(vec![Value::Float(
                state.wheel_targets()[side].unwrap_or(0.0),
            )])
        }
        _ => Err(format!("No such function: sim.{name}")),
    }
}

fn unsimulated_param(args: &Args, param: i64) -> String {
    args.error(format!(
        "the odolab twin does not simulate parameter {param} of this object (it serves the \
         bounding boxes of shapes, absolute velocities, and the motors' velocity)."
    ))
}

fn float_param(state: &TwinState, args: &Args, part: Part, param: i64) -> Result<f64, String> {
    let sim = state.simulation.sim();
    match param {
        OBJFLOATPARAM_OBJBBOX_MIN_X..=OBJFLOATPARAM_OBJBBOX_MAX_Z
        | OBJFLOATPARAM_MODELBBOX_MIN_X..=OBJFLOATPARAM_MODELBBOX_MAX_Z => {
            let (min, max) = state.model.bbox(part).ok_or_else(|| {
                args.error(
                    "the odolab twin gives bounding boxes of shapes only (the base, the wheels, \
                     the caster's link and wheel, the floor, the walls and the obstacles).",
                )
            })?;
            let k = if param >= OBJFLOATPARAM_MODELBBOX_MIN_X {
                param - OBJFLOATPARAM_MODELBBOX_MIN_X
            } else {
                param - OBJFLOATPARAM_OBJBBOX_MIN_X
            } as usize;
            Ok(if k < 3 { min[k] } else { max[k - 3] })
        }
        OBJFLOATPARAM_ABS_X_VELOCITY..=OBJFLOATPARAM_ABS_ROT_VELOCITY => {
            let (linear, angular) = state.model.velocity(part, sim);
            Ok(match param - OBJFLOATPARAM_ABS_X_VELOCITY {
                0 => linear.x,
                1 => linear.y,
                2 => linear.z,
                _ => angular.length(),
            })
        }
        consts::JOINTFLOATPARAM_VELOCITY if part.is_joint() => {
            let s = sim.current();
            Ok(if args.motor(0, state)? == 0 {
                s.omega_l
            } else {
                s.omega_r
            })
        }
        _ => Err(unsimulated_param(args, param)),
    }
}

/// `sim.setObject{Position,Orientation,Quaternion,Pose,Matrix}(handle, value, relativeTo)`:
/// only the robot base moves (a teleport while running, a new start pose while stopped). The
/// simulator takes x, y and the heading; a height other than the floor's or a tilt is shown as
/// set until the next step, where the robot is back on the floor, upright — as CoppeliaSim's
/// dynamics would drop it and let it settle (over a few steps there, within one here).
///
/// The older argument order `(handle, relativeTo, value)` is accepted as CoppeliaSim does
/// ("old": the second argument is not a table).
fn set_pose(state: &mut TwinState, args: &Args, name: &str) -> Result<Vec<Value>, String> {
    args.count(2, 3)?;
    let (at, rel) = match args.present(1) {
        Some(Value::Array(_)) | None => (1, 2),
        Some(_) => (2, 1),
    };
    let (part, flags) = object(args, 0, state)?;
    if part != Part::Base {
        return Err(args.error(format!(
            "the odolab twin moves only the robot base ({}); the other objects are fixed to \
             it or to the scene.",
            state.model.full_path(Part::Base)
        )));
    }
    let sim = state.simulation.sim();
    let reference = match frame(args, rel, part, state)? {
        Frame::World => DAffine3::IDENTITY,
        Frame::Object(f) => state.model.world_pose(f, sim),
        Frame::Inverse => return Err(args.error("sim.handle_inverse cannot be set.")),
    };
    let current = reference.inverse() * state.model.world_pose(part, sim);
    let rotation = DQuat::from_affine3(&current);
    let local = match name {
        "setObjectPosition" => {
            let p = numbers(args, at, 3)?;
            DAffine3::from_rotation_translation(rotation, DVec3::new(p[0], p[1], p[2]))
        }
        "setObjectOrientation" => {
            let e = numbers(args, at, 3)?;
            DAffine3::from_rotation_translation(
                DQuat::from_euler(EulerRot::XYZ, e[0], e[1], e[2]),
                current.translation,
            )
        }
        "setObjectQuaternion" => {
            let q = numbers(args, at, 4)?;
            DAffine3::from_rotation_translation(
                read_quaternion(args, &q, flags)?,
                current.translation,
            )
        }
        "setObjectPose" => {
            let p = numbers(args, at, 7)?;
            DAffine3::from_rotation_translation(
                read_quaternion(args, &p[3..7], flags)?,
                DVec3::new(p[0], p[1], p[2]),
            )
        }
        _ => {
            let m = numbers(args, at, 12)?;
            let rotation = DMat3::from_cols(
                DVec3::new(m[0], m[4], m[8]),
                DVec3::new(m[1], m[5], m[9]),
                DVec3::new(m[2], m[6], m[10]),
            );
            DAffine3::from_mat3_translation(rotation, DVec3::new(m[3], m[7], m[11]))
        }
    };
    let world = reference * local;
    // The heading the robot keeps once upright: the rotation's twist about the vertical (its
    // swing-twist decomposition), what is left when the tilt is undone by the shortest
    // rotation that brings the base's z up again — as a robot set down tilted falls back
    // about a horizontal axis. (The x axis's direction seen from above would differ: a tilt
    // about x by 10° at a heading of 30° shows x at 29.6°.)
    // A matrix that is not a rotation is read through its quaternion (glam's `from_mat3`,
    // normalized), as CoppeliaSim turns a matrix into a quaternion; not the nearest rotation in
    // the least-squares sense.
    let q = DQuat::from_mat3(&world.matrix3);
    let n = q.length();
    if !(n.is_finite() && n > 1e-9 && q.z.hypot(q.w) > 1e-9 * n) {
        return Err(args.error(
            "the base would be upside down (turned half a turn about a horizontal axis) or the \
             rotation is degenerate; the odolab twin keeps the robot upright on the floor.",
        ));
    }
    let world = DAffine3::from_rotation_translation(q / n, world.translation);
    let yaw = 2.0 * q.z.atan2(q.w);
    let t = world.translation;
    state
        .simulation
        .place_base(Pose2::new(t.x, t.y, crate::frames::wrap_pi(yaw)));
    state.model.overrides.base = None;
    let on_floor = state.model.world_pose(Part::Base, state.simulation.sim());
    let off = (world.translation - on_floor.translation).length() > 1e-9
        || (world.matrix3 * DVec3::Z).z < 1.0 - 1e-12;
    state.model.overrides.base = off.then_some(world);
    if state.simulation.state() == RunState::Stopped {
        // The scene's own pose: a stop restores it, in the air or tilted as it was set.
        state.model.overrides.scene_base = state.model.overrides.base;
    }
    Ok(vec![])
}
