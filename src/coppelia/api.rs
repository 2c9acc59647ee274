//! Typed calls for what the odometry experiment needs, and a generic call for anything else.
//!
//! Every function is called on the wire as `sim.<name>` (the server dispatches by name), so the
//! typed client needs no `zmqRemoteApi.info` round trip; `require("sim")` is still made once, as
//! the reference program does, and serves as the connection check.

use super::client::{Call, CallError, Client};
use super::codec::{self, Value, as_f64, as_i64, int, text};
use super::consts;

/// A pose as `sim.getObjectPose` returns it: position and unit quaternion (x, y, z, w).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose3 {
    pub position: [f64; 3],
    pub quaternion: [f64; 4],
}

impl Pose3 {
    /// Heading of the body's x axis projected on the ground plane, from the full orientation:
    /// exact even when the body tilts, unlike taking Euler gamma as the yaw.
    pub fn yaw(&self) -> f64 {
        let [x, y, z, w] = self.quaternion;
        (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
    }
}

/// What `sim.getShapeGeomInfo` says about a shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShapeGeomInfo {
    /// Bit 0 compound, bit 1 primitive, bit 2 convex.
    pub result: i64,
    pub pure_type: i64,
    pub dims: [f64; 4],
}

impl ShapeGeomInfo {
    pub fn is_primitive_cylinder(&self) -> bool {
        self.result & 2 != 0 && self.pure_type == consts::PRIMITIVESHAPE_CYLINDER
    }
}

/// The `sim` API over a [`Client`].
pub struct SimApi {
    client: Client,
}

impl SimApi {
    pub fn new(client: Client) -> Self {
        Self { client }
    }

    pub fn client(&self) -> &Client {
        &self.client
    }

    pub fn client_mut(&mut self) -> &mut Client {
        &mut self.client
    }

    /// Any function, by its full name (`sim.getObjectAlias`, `simIK.…`).
    pub fn call(&mut self, func: &str, args: Vec<Value>) -> Result<Vec<Value>, CallError> {
        self.client.call(func, args)
    }

    /// `zmqRemoteApi.require(name)`: loads a module on the server side.
    pub fn require(&mut self, module: &str) -> Result<(), CallError> {
        self.call("zmqRemoteApi.require", vec![text(module)])
            .map(drop)
    }

    /// An object's handle by path (`/PioneerP3DX/leftMotor`), or by a deprecated object name
    /// (`Pioneer_p3dx_leftMotor`, V-REP scenes): CoppeliaSim's `sim.getObject` takes paths only
    /// (one starting with `/`, `.` or `:`), so a name goes to `sim.getObjectHandle`, which
    /// still finds names.
    pub fn get_object(&mut self, path: &str) -> Result<i64, CallError> {
        let func = if path.starts_with(['/', '.', ':']) {
            "sim.getObject"
        } else {
            "sim.getObjectHandle"
        };
        let ret = self.call(func, vec![text(path)])?;
        integer(func, &ret, self.client.endpoint())
    }

    pub fn get_object_position(
        &mut self,
        handle: i64,
        relative_to: i64,
    ) -> Result<[f64; 3], CallError> {
        let func = "sim.getObjectPosition";
        let ret = self.call(func, vec![int(handle), int(relative_to)])?;
        floats::<3>(func, &ret, self.client.endpoint())
    }

    pub fn get_object_orientation(
        &mut self,
        handle: i64,
        relative_to: i64,
    ) -> Result<[f64; 3], CallError> {
        let func = "sim.getObjectOrientation";
        let ret = self.call(func, vec![int(handle), int(relative_to)])?;
        floats::<3>(func, &ret, self.client.endpoint())
    }

    pub fn get_object_pose(&mut self, handle: i64, relative_to: i64) -> Result<Pose3, CallError> {
        let call = Self::pose_call(handle, relative_to);
        let ret = self.call(&call.func, call.args)?;
        pose(&ret, self.client.endpoint())
    }

    pub fn get_shape_geom_info(&mut self, shape: i64) -> Result<ShapeGeomInfo, CallError> {
        let func = "sim.getShapeGeomInfo";
        let ret = self.call(func, vec![int(shape)])?;
        let endpoint = self.client.endpoint();
        let bad = |detail: &str| protocol(func, endpoint, detail);
        let result = ret
            .first()
            .and_then(as_i64)
            .ok_or_else(|| bad("no integer result"))?;
        let pure_type = ret
            .get(1)
            .and_then(as_i64)
            .ok_or_else(|| bad("no integer pure type"))?;
        let dims = ret
            .get(2)
            .and_then(float_array::<4>)
            .ok_or_else(|| bad("no array of 4 dimensions"))?;
        Ok(ShapeGeomInfo {
            result,
            pure_type,
            dims,
        })
    }

    pub fn get_simulation_time_step(&mut self) -> Result<f64, CallError> {
        let ret = self.call("sim.getSimulationTimeStep", vec![])?;
        number("sim.getSimulationTimeStep", &ret, self.client.endpoint())
    }

    pub fn get_simulation_time(&mut self) -> Result<f64, CallError> {
        let ret = self.call("sim.getSimulationTime", vec![])?;
        number("sim.getSimulationTime", &ret, self.client.endpoint())
    }

    pub fn get_simulation_state(&mut self) -> Result<i64, CallError> {
        let ret = self.call("sim.getSimulationState", vec![])?;
        integer("sim.getSimulationState", &ret, self.client.endpoint())
    }

    /// Turns stepping on or off for this client; returns the previous stepping level.
    pub fn set_stepping(&mut self, enabled: bool) -> Result<i64, CallError> {
        let ret = self.call("sim.setStepping", vec![Value::Bool(enabled)])?;
        // Older servers return nothing; count that as level 0.
        Ok(ret.first().and_then(as_i64).unwrap_or(0))
    }

    /// With stepping on: returns after exactly one simulation step (wait rounds handled).
    pub fn step(&mut self) -> Result<(), CallError> {
        self.call("sim.step", vec![]).map(drop)
    }

    pub fn start_simulation(&mut self) -> Result<(), CallError> {
        self.call("sim.startSimulation", vec![]).map(drop)
    }

    pub fn stop_simulation(&mut self) -> Result<(), CallError> {
        self.call("sim.stopSimulation", vec![]).map(drop)
    }

    pub fn pause_simulation(&mut self) -> Result<(), CallError> {
        self.call("sim.pauseSimulation", vec![]).map(drop)
    }

    pub fn add_log(&mut self, verbosity: i64, message: &str) -> Result<(), CallError> {
        self.call("sim.addLog", vec![int(verbosity), text(message)])
            .map(drop)
    }

    pub fn set_joint_target_velocity(&mut self, joint: i64, rad_s: f64) -> Result<(), CallError> {
        self.call(
            "sim.setJointTargetVelocity",
            vec![int(joint), Value::Float(rad_s)],
        )
        .map(drop)
    }

    /// Independent calls sent at once over the client's socket pool.
    #[allow(clippy::type_complexity)]
    pub fn pipelined(
        &mut self,
        calls: &[Call],
    ) -> Result<Vec<Result<Vec<Value>, CallError>>, CallError> {
        self.client.pipelined(calls)
    }

    // Calls as values, for pipelined batches; decode their results with the functions below.

    pub fn time_call() -> Call {
        Call::new("sim.getSimulationTime", vec![])
    }

    pub fn joint_velocity_call(joint: i64) -> Call {
        Call::new("sim.getJointVelocity", vec![int(joint)])
    }

    pub fn joint_position_call(joint: i64) -> Call {
        Call::new("sim.getJointPosition", vec![int(joint)])
    }

    pub fn pose_call(handle: i64, relative_to: i64) -> Call {
        Call::new("sim.getObjectPose", vec![int(handle), int(relative_to)])
    }

    pub fn target_velocity_call(joint: i64, rad_s: f64) -> Call {
        Call::new(
            "sim.setJointTargetVelocity",
            vec![int(joint), Value::Float(rad_s)],
        )
    }
}

fn protocol(func: &str, endpoint: &str, detail: &str) -> CallError {
    CallError::Protocol {
        func: func.to_owned(),
        endpoint: endpoint.to_owned(),
        detail: detail.to_owned(),
    }
}

/// The single number a function returned.
pub fn number(func: &str, ret: &[Value], endpoint: &str) -> Result<f64, CallError> {
    ret.first().and_then(as_f64).ok_or_else(|| {
        protocol(
            func,
            endpoint,
            &format!("expected a number, got {}", shown(ret)),
        )
    })
}

/// The single integer a function returned.
pub fn integer(func: &str, ret: &[Value], endpoint: &str) -> Result<i64, CallError> {
    ret.first().and_then(as_i64).ok_or_else(|| {
        protocol(
            func,
            endpoint,
            &format!(
                "expected an integer from {} to {}, got {}",
                i64::MIN,
                i64::MAX,
                shown(ret)
            ),
        )
    })
}

/// The single array of N numbers a function returned.
pub fn floats<const N: usize>(
    func: &str,
    ret: &[Value],
    endpoint: &str,
) -> Result<[f64; N], CallError> {
    ret.first().and_then(float_array::<N>).ok_or_else(|| {
        protocol(
            func,
            endpoint,
            &format!("expected an array of {N} numbers, got {}", shown(ret)),
        )
    })
}

/// The pose `sim.getObjectPose` returned.
pub fn pose(ret: &[Value], endpoint: &str) -> Result<Pose3, CallError> {
    let p = floats::<7>("sim.getObjectPose", ret, endpoint)?;
    Ok(Pose3 {
        position: [p[0], p[1], p[2]],
        quaternion: [p[3], p[4], p[5], p[6]],
    })
}

fn float_array<const N: usize>(v: &Value) -> Option<[f64; N]> {
    let Value::Array(items) = v else { return None };
    if items.len() < N {
        return None;
    }
    let mut out = [0.0; N];
    for (o, item) in out.iter_mut().zip(items) {
        *o = as_f64(item)?;
    }
    Some(out)
}

/// What a function returned, for a message: nothing, one value (numbers with their value,
/// so "an integer" is never the answer to "expected an integer"), or how many.
fn shown(ret: &[Value]) -> String {
    match ret {
        [] => "nothing".to_owned(),
        [Value::Integer(i)] => format!("the integer {}", i128::from(*i)),
        [Value::Float(x)] => format!("the float {x}"),
        [one] => codec::kind(one).to_owned(),
        many => format!("{} values", many.len()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_handle_out_of_range_is_named_with_its_value() {
        let ret = [Value::Integer(u64::MAX.into())];
        let e = integer("sim.getObject", &ret, "tcp://127.0.0.1:1").unwrap_err();
        assert_eq!(
            e.to_string(),
            "CoppeliaSim at tcp://127.0.0.1:1 sent a reply to `sim.getObject` odolab cannot \
             use: expected an integer from -9223372036854775808 to 9223372036854775807, got \
             the integer 18446744073709551615"
        );
        let e = integer("sim.getObject", &[Value::Float(1.5)], "e").unwrap_err();
        assert!(e.to_string().ends_with("got the float 1.5"), "{e}");
        let e = number("sim.getSimulationTime", &[codec::text("x")], "e").unwrap_err();
        assert!(
            e.to_string().ends_with("expected a number, got text"),
            "{e}"
        );
    }

    #[test]
    fn yaw_comes_from_the_quaternion_even_when_the_body_tilts() {
        use glam::{DQuat, EulerRot};
        for yaw in [-3.0, -1.2, 0.4, 2.9] {
            // Pitched by 0.3 rad after the heading: Euler gamma would no longer be the heading.
            let q = DQuat::from_euler(EulerRot::ZYX, yaw, 0.3, 0.0);
            let pose = Pose3 {
                position: [0.0; 3],
                quaternion: [q.x, q.y, q.z, q.w],
            };
            assert!((pose.yaw() - yaw).abs() < 1e-12, "{yaw} vs {}", pose.yaw());
            let (_, _, gamma) = q.to_euler(EulerRot::XYZ);
            assert!(
                (gamma - yaw).abs() > 1e-3,
                "gamma happens to equal yaw for {yaw}"
            );
        }
    }

    #[test]
    fn cylinder_check_needs_the_primitive_bit_and_the_cylinder_type() {
        let info = |result, pure_type| ShapeGeomInfo {
            result,
            pure_type,
            dims: [0.195, 0.195, 0.05, 0.0],
        };
        assert!(info(6, 5).is_primitive_cylinder());
        assert!(info(2, 5).is_primitive_cylinder());
        assert!(!info(4, 5).is_primitive_cylinder(), "convex mesh");
        assert!(!info(6, 3).is_primitive_cylinder(), "cuboid");
    }
}
