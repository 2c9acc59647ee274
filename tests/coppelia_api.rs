//! The twin's `sim` API beyond the reference program's calls, over real sockets with odolab's
//! client: `info('sim')` lists CoppeliaSim's whole table, handles with flags, bounding boxes, the
//! ultrasonic sensors against a wall at a known distance, placing the base, `sim.wait`. (The
//! same groups through the official Python client: `.ci/checks/twin-api.sh`.)

mod common;

use common::{client, twin};
use odolab::coppelia::api::SimApi;
use odolab::coppelia::client::CallError;
use odolab::coppelia::codec::{Value, as_f64, int, text};

fn floats(v: &Value) -> Vec<f64> {
    match v {
        Value::Array(a) => a.iter().map(|x| as_f64(x).unwrap()).collect(),
        other => panic!("not an array: {other:?}"),
    }
}

fn call(sim: &mut SimApi, f: &str, args: Vec<Value>) -> Vec<Value> {
    sim.call(f, args).unwrap_or_else(|e| panic!("{f}: {e}"))
}

#[test]
fn info_lists_coppeliasims_table_and_unsimulated_functions_fail_naming_themselves() {
    let twin = twin("arena");
    let mut sim = SimApi::new(client(twin.endpoint()));
    let info = call(&mut sim, "zmqRemoteApi.info", vec![text("sim")]);
    let Some(Value::Map(m)) = info.first() else {
        panic!("{info:?}")
    };
    assert!(m.len() > 1300, "{} names", m.len());
    assert_eq!(
        call(
            &mut sim,
            "zmqRemoteApi.info",
            vec![text("sim.handleflag_wxyzquat")]
        ),
        vec![int(0x0100_0000)]
    );
    match sim.call("sim.getVisionSensorImg", vec![int(1)]) {
        Err(CallError::Remote { message, .. }) => {
            assert!(
                message.contains("in sim.getVisionSensorImg")
                    && message.contains("does not simulate"),
                "{message}"
            )
        }
        other => panic!("{other:?}"),
    }
    match sim.call("sim.noSuchThing", vec![]) {
        Err(CallError::Remote { message, .. }) => {
            assert_eq!(message, "No such function: sim.noSuchThing")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn flags_bounding_boxes_sensors_placing_and_wait_as_the_manual_says() {
    let twin = twin("arena");
    let mut sim = SimApi::new(client(twin.endpoint()));
    let base = sim.get_object("/PioneerP3DX").unwrap();
    let wheel = sim
        .get_object("/PioneerP3DX/rightMotor/rightWheel")
        .unwrap();
    // A quaternion with sim.handleflag_wxyzquat is the same rotation, w first.
    let q = floats(
        &call(
            &mut sim,
            "sim.getObjectQuaternion",
            vec![int(base), int(-1)],
        )[0],
    );
    let qw = floats(
        &call(
            &mut sim,
            "sim.getObjectQuaternion",
            vec![int(base | 0x0100_0000), int(-1)],
        )[0],
    );
    assert_eq!(qw, vec![q[3], q[0], q[1], q[2]]);
    let half = 35f64.to_radians() / 2.0;
    assert!((q[2] - half.sin()).abs() < 1e-12 && (q[3] - half.cos()).abs() < 1e-12);
    // The wheel's bounding box spans 2R across (R = 0.0975).
    let bbox = |sim: &mut SimApi, p: i64| {
        as_f64(&call(sim, "sim.getObjectFloatParam", vec![int(wheel), int(p)])[0]).unwrap()
    };
    assert!((bbox(&mut sim, 18) - bbox(&mut sim, 15) - 0.195).abs() < 1e-12);
    // Facing the east wall (inner face x = 3) from x = 2: sensor 4 (index 3, at x = 0.166,
    // looking 10° left with a 10° half cone) meets it 0.834 m away, straight along x.
    let left = sim.get_object("/leftMotor").unwrap();
    let right = sim.get_object("/rightMotor").unwrap();
    sim.set_stepping(true).unwrap();
    sim.start_simulation().unwrap();
    sim.set_joint_target_velocity(left, 0.0).unwrap();
    sim.set_joint_target_velocity(right, 0.0).unwrap();
    let at =
        |x: f64, y: f64| Value::Array(vec![Value::Float(x), Value::Float(y), Value::Float(0.0975)]);
    call(
        &mut sim,
        "sim.setObjectPosition",
        vec![int(base), at(2.0, 0.0), int(-1)],
    );
    call(
        &mut sim,
        "sim.setObjectOrientation",
        vec![int(base), Value::Array(vec![Value::Float(0.0); 3]), int(-1)],
    );
    sim.step().unwrap();
    let sensor = sim.get_object("/PioneerP3DX/ultrasonicSensor[3]").unwrap();
    let wall = sim.get_object("/wall[3]").unwrap();
    let r = call(&mut sim, "sim.readProximitySensor", vec![int(sensor)]);
    assert_eq!(r[0], int(1));
    let d = as_f64(&r[1]).unwrap();
    assert!((d - 0.834).abs() < 1e-9, "{d}");
    let point = floats(&r[2]);
    // 10° right of the sensor's axis: x (its left) negative, z forward.
    let a = 10f64.to_radians();
    assert!(
        (point[0] + d * a.sin()).abs() < 1e-9 && (point[2] - d * a.cos()).abs() < 1e-9,
        "{point:?}"
    );
    assert_eq!(r[3], int(wall));
    // The ground truth followed the teleport.
    let p = floats(&call(&mut sim, "sim.getObjectPosition", vec![int(base), int(-1)])[0]);
    assert!((p[0] - 2.0).abs() < 1e-9 && p[1].abs() < 1e-9, "{p:?}");
    // sim.wait(0.12): three steps of 0.05 s, the overshoot returned.
    let t0 = sim.get_simulation_time().unwrap();
    let left_over = as_f64(&call(&mut sim, "sim.wait", vec![Value::Float(0.12)])[0]).unwrap();
    let t1 = sim.get_simulation_time().unwrap();
    assert!((t1 - t0 - 0.15).abs() < 1e-9, "{t0} → {t1}");
    assert!((left_over - (t1 - t0 - 0.12)).abs() < 1e-12);
    sim.stop_simulation().unwrap();
    // While stopped, the placed pose is the next run's start.
    call(
        &mut sim,
        "sim.setObjectPosition",
        vec![int(base), at(-1.0, -1.0), int(-1)],
    );
    sim.start_simulation().unwrap();
    let p = floats(&call(&mut sim, "sim.getObjectPosition", vec![int(base), int(-1)])[0]);
    assert!(
        (p[0] + 1.0).abs() < 1e-9 && (p[1] + 1.0).abs() < 1e-9,
        "{p:?}"
    );
    sim.stop_simulation().unwrap();
}
