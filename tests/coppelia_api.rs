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

fn remote_error(sim: &mut SimApi, f: &str, args: Vec<Value>) -> String {
    match sim.call(f, args) {
        Err(CallError::Remote { message, .. }) => message,
        other => panic!("{f}: expected an error, got {other:?}"),
    }
}

fn handle(sim: &mut SimApi, path: &str) -> i64 {
    odolab::coppelia::codec::as_i64(&call(sim, "sim.getObject", vec![text(path)])[0]).unwrap()
}

#[test]
fn the_caster_hangs_below_the_base_with_the_stock_models_names_and_touches_the_floor() {
    let twin = twin("arena");
    let mut sim = SimApi::new(client(twin.endpoint()));
    let base = handle(&mut sim, "/PioneerP3DX");
    let swivel = handle(&mut sim, "/PioneerP3DX/caster_freeJoint1");
    let link = handle(&mut sim, "/PioneerP3DX/caster_freeJoint1/caster_link");
    let axle = handle(&mut sim, "/PioneerP3DX/caster_freeJoint2");
    let wheel = handle(
        &mut sim,
        "/PioneerP3DX/caster_freeJoint1/caster_link/caster_freeJoint2/caster_wheel",
    );
    // getObjectParent climbs wheel → axle → link → swivel → base.
    let mut up = vec![];
    let mut h = wheel;
    while h != -1 {
        up.push(h);
        h = odolab::coppelia::codec::as_i64(
            &call(&mut sim, "sim.getObjectParent", vec![int(h)])[0],
        )
        .unwrap();
    }
    assert_eq!(up, vec![wheel, axle, link, swivel, base]);
    // getObjectChild finds the swivel among the base's children, and the link as its only one.
    let children: Vec<i64> = (0..40)
        .map(|i| {
            odolab::coppelia::codec::as_i64(
                &call(&mut sim, "sim.getObjectChild", vec![int(base), int(i)])[0],
            )
            .unwrap()
        })
        .take_while(|&c| c != -1)
        .collect();
    assert!(children.contains(&swivel), "{children:?}");
    assert_eq!(
        children.len(),
        2 + 1 + 16,
        "two motors, the caster, 16 sensors"
    );
    assert_eq!(
        call(&mut sim, "sim.getObjectChild", vec![int(swivel), int(0)]),
        vec![int(link)]
    );
    assert_eq!(
        call(&mut sim, "sim.getObjectChild", vec![int(swivel), int(1)]),
        vec![int(-1)]
    );
    // The wheel: 75 mm across, its centre 37.5 mm above the floor, behind the axle.
    let bbox = |sim: &mut SimApi, p: i64| {
        as_f64(&call(sim, "sim.getObjectFloatParam", vec![int(wheel), int(p)])[0]).unwrap()
    };
    assert!((bbox(&mut sim, 18) - bbox(&mut sim, 15) - 0.075).abs() < 1e-12);
    let geom = call(&mut sim, "sim.getShapeGeomInfo", vec![int(wheel)]);
    assert_eq!(geom[1], int(5), "a primitive cylinder");
    let p = floats(&call(&mut sim, "sim.getObjectPosition", vec![int(wheel), int(-1)])[0]);
    assert!((p[2] - 0.0375).abs() < 1e-12, "{p:?}");
    let in_base = floats(
        &call(
            &mut sim,
            "sim.getObjectPosition",
            vec![int(wheel), int(base)],
        )[0],
    );
    assert!(
        (in_base[0] + 0.225).abs() < 1e-12 && in_base[1].abs() < 1e-12,
        "{in_base:?}"
    );
    // Its joints are free joints (motor disabled) the twin does not simulate: reading them is
    // an error saying so, never a made-up angle.
    assert_eq!(
        call(&mut sim, "sim.getJointType", vec![int(swivel)]),
        vec![int(10)]
    );
    assert_eq!(
        call(
            &mut sim,
            "sim.getObjectInt32Param",
            vec![int(axle), int(2000)]
        ),
        vec![int(0)]
    );
    let m = remote_error(&mut sim, "sim.getJointPosition", vec![int(swivel)]);
    assert!(
        m.starts_with("in sim.getJointPosition: the odolab twin does not simulate the caster")
            && m.contains("/PioneerP3DX/caster_freeJoint1"),
        "{m}"
    );
    let m = remote_error(
        &mut sim,
        "sim.setJointTargetVelocity",
        vec![int(axle), Value::Float(1.0)],
    );
    assert!(m.contains("caster"), "{m}");
    // Old names, as sim.getObjectHandle finds them.
    assert_eq!(
        call(
            &mut sim,
            "sim.getObjectHandle",
            vec![text("PioneerP3DX_caster_wheel")]
        ),
        vec![int(wheel)]
    );
}

#[test]
fn object_paths_resolve_as_coppeliasims_get_object_resolves_them() {
    let twin = twin("arena");
    let mut sim = SimApi::new(client(twin.endpoint()));
    let base = handle(&mut sim, "/PioneerP3DX");
    let left = handle(&mut sim, "/PioneerP3DX/leftMotor");
    let right_wheel = handle(&mut sim, "/PioneerP3DX/rightMotor/rightWheel");
    let sonar =
        |sim: &mut SimApi, i: usize| handle(sim, &format!("/PioneerP3DX/ultrasonicSensor[{i}]"));
    let s3 = sonar(&mut sim, 3);
    let s9 = sonar(&mut sim, 9);
    let options = |pairs: Vec<(&str, Value)>| {
        Value::Map(pairs.into_iter().map(|(k, v)| (text(k), v)).collect())
    };
    for (path, opts, expected) in [
        // A segment is searched for anywhere below the previous one.
        ("/PioneerP3DX/rightWheel", None, right_wheel),
        ("/rightWheel", None, right_wheel),
        // Wildcards.
        ("/PioneerP3DX/left*", None, left),
        ("/Pioneer*/ultrasonicSensor[3]", None, s3),
        (
            "/PioneerP3DX/ultrasonic*",
            Some(options(vec![("index", int(9))])),
            s9,
        ),
        ("/PioneerP3DX/ultrasonicSensor{9}", None, s9),
        // Relative paths: from a proxy object, or (a remote client has no object of its own)
        // from the scene's root.
        (
            "./leftMotor",
            Some(options(vec![("proxy", int(base))])),
            left,
        ),
        (".", Some(options(vec![("proxy", int(base))])), base),
        ("..", Some(options(vec![("proxy", int(left))])), base),
        (
            ":/rightWheel",
            Some(options(vec![("proxy", int(s3))])),
            right_wheel,
        ),
        ("./leftMotor", None, left),
        (
            "./ultrasonicSensor[9]",
            Some(options(vec![("proxy", int(base))])),
            s9,
        ),
    ] {
        let mut args = vec![text(path)];
        args.extend(opts);
        let got = call(&mut sim, "sim.getObject", args.clone());
        assert_eq!(got, vec![int(expected)], "{path} {args:?}");
    }
    // Deprecated names: sim.getObject takes paths only; sim.getObjectHandle still finds names.
    let m = remote_error(
        &mut sim,
        "sim.getObject",
        vec![text("PioneerP3DX_leftMotor")],
    );
    assert!(
        m.starts_with(
            "in sim.getObject: object does not exist, or alias/path ('PioneerP3DX_leftMotor') \
             is ill formatted.\n"
        ),
        "{m}"
    );
    assert_eq!(
        call(
            &mut sim,
            "sim.getObjectHandle",
            vec![text("PioneerP3DX_leftMotor")]
        ),
        vec![int(left)]
    );
    assert_eq!(sim.get_object("PioneerP3DX_leftMotor").unwrap(), left);
    for path in [
        "/leftMotor/rightWheel",
        "/PioneerP3DX/ultrasonicSensor[16]",
        "//x",
        ".",
    ] {
        let m = remote_error(&mut sim, "sim.getObject", vec![text(path)]);
        assert!(
            m.starts_with(&format!(
                "in sim.getObject: object does not exist, or alias/path ('{path}') is ill formatted."
            )),
            "{m}"
        );
    }
    assert_eq!(
        remote_error(
            &mut sim,
            "sim.getObject",
            vec![text("./leftMotor"), options(vec![("proxy", int(4242))])]
        ),
        "in sim.getObject: proxy object does not exist."
    );
    assert_eq!(
        call(
            &mut sim,
            "sim.getObject",
            vec![
                text("/ultrasonic*"),
                options(vec![("index", int(16)), ("noError", Value::Bool(true))])
            ]
        ),
        vec![int(-1)]
    );
}

#[test]
fn a_sonar_reading_is_the_last_steps_so_a_teleport_shows_after_the_next_step() {
    let twin = twin("arena");
    let mut sim = SimApi::new(client(twin.endpoint()));
    let base = sim.get_object("/PioneerP3DX").unwrap();
    let sensor = sim.get_object("/PioneerP3DX/ultrasonicSensor[3]").unwrap();
    let wall = sim.get_object("/wall[3]").unwrap();
    let place = |sim: &mut SimApi, x: f64| {
        call(
            sim,
            "sim.setObjectPose",
            vec![
                int(base),
                Value::Array(
                    [x, 0.0, 0.0975, 0.0, 0.0, 0.0, 1.0]
                        .map(Value::Float)
                        .to_vec(),
                ),
                int(-1),
            ],
        );
    };
    let read = |sim: &mut SimApi| call(sim, "sim.readProximitySensor", vec![int(sensor)]);
    let distance = |r: &[Value]| as_f64(&r[1]).unwrap();
    sim.set_stepping(true).unwrap();
    sim.start_simulation().unwrap();
    // Before the run's first step no sensor has been handled.
    assert_eq!(read(&mut sim)[0], int(0));
    for m in ["/leftMotor", "/rightMotor"] {
        let h = sim.get_object(m).unwrap();
        sim.set_joint_target_velocity(h, 0.0).unwrap();
    }
    place(&mut sim, 2.0);
    assert_eq!(read(&mut sim)[0], int(0), "placed, not handled yet");
    sim.step().unwrap();
    let r = read(&mut sim);
    assert!(
        (distance(&r) - 0.834).abs() < 1e-9 && r[3] == int(wall),
        "{r:?}"
    );
    // 0.3 m closer to the wall: the reading is still the last step's; checking computes now.
    place(&mut sim, 2.3);
    assert_eq!(read(&mut sim), r);
    let now = call(
        &mut sim,
        "sim.checkProximitySensor",
        vec![int(sensor), int(-2)],
    );
    assert!((distance(&now) - 0.534).abs() < 1e-9, "{now:?}");
    // A threshold below the distance: nothing.
    let near = call(
        &mut sim,
        "sim.checkProximitySensor",
        vec![int(sensor), int(wall), int(-1), Value::Float(0.5)],
    );
    assert_eq!(near[0], int(0));
    sim.step().unwrap();
    assert_eq!(read(&mut sim), now);
    // handleProximitySensor: all sensors now, the closest detection returned; one sensor
    // alone is refused, as the stock sensors are not tagged for explicit handling.
    place(&mut sim, 2.0);
    let all = call(&mut sim, "sim.handleProximitySensor", vec![int(-2)]);
    assert_eq!(all[0], int(1));
    assert!(distance(&all) <= 0.834 + 1e-9, "{all:?}");
    assert!(
        (distance(&read(&mut sim)) - 0.834).abs() < 1e-9,
        "handled: read anew"
    );
    assert_eq!(
        remote_error(&mut sim, "sim.handleProximitySensor", vec![int(sensor)]),
        "in sim.handleProximitySensor: object not tagged for explicit handling."
    );
    // Resetting one sensor is explicit handling too; sim.handle_all resets every one.
    assert_eq!(
        remote_error(&mut sim, "sim.resetProximitySensor", vec![int(sensor)]),
        "in sim.resetProximitySensor: object not tagged for explicit handling."
    );
    assert_eq!(read(&mut sim)[0], int(1));
    call(&mut sim, "sim.resetProximitySensor", vec![int(-2)]);
    assert_eq!(read(&mut sim)[0], int(0));
    // Handling one object that is not a sensor: -1, no error (coppeliaSimLib sets none).
    let wall_handled = call(&mut sim, "sim.handleProximitySensor", vec![int(wall)]);
    assert_eq!(wall_handled[0], int(-1));
    sim.stop_simulation().unwrap();
    assert_eq!(read(&mut sim)[0], int(0), "stopped: nothing handled");
}

#[test]
fn a_base_placed_in_the_air_or_tilted_is_back_on_the_floor_after_the_next_step() {
    let twin = twin("arena");
    let mut sim = SimApi::new(client(twin.endpoint()));
    let base = sim.get_object("/PioneerP3DX").unwrap();
    let wheel = sim.get_object("/PioneerP3DX/leftMotor/leftWheel").unwrap();
    let position = |sim: &mut SimApi, h: i64| {
        floats(&call(sim, "sim.getObjectPosition", vec![int(h), int(-1)])[0])
    };
    sim.set_stepping(true).unwrap();
    sim.start_simulation().unwrap();
    // The wheels held still: only the placing moves the robot.
    for m in ["/leftMotor", "/rightMotor"] {
        let h = sim.get_object(m).unwrap();
        sim.set_joint_target_velocity(h, 0.0).unwrap();
    }
    call(
        &mut sim,
        "sim.setObjectPosition",
        vec![
            int(base),
            Value::Array([1.0, 0.5, 0.6].map(Value::Float).to_vec()),
            int(-1),
        ],
    );
    // As set, until the dynamics take over: the wheels are lifted with the base.
    assert_eq!(position(&mut sim, base), vec![1.0, 0.5, 0.6]);
    assert!((position(&mut sim, wheel)[2] - 0.6).abs() < 1e-12);
    sim.step().unwrap();
    let p = position(&mut sim, base);
    assert!(
        (p[0] - 1.0).abs() < 1e-9 && (p[1] - 0.5).abs() < 1e-9 && (p[2] - 0.0975).abs() < 1e-12,
        "{p:?}"
    );
    // A tilt (10° about x, heading 30°): read back as set, then upright with the heading kept.
    let tilt = vec![
        Value::Float(10f64.to_radians()),
        Value::Float(0.0),
        Value::Float(30f64.to_radians()),
    ];
    call(
        &mut sim,
        "sim.setObjectOrientation",
        vec![int(base), Value::Array(tilt), int(-1)],
    );
    let e = floats(
        &call(
            &mut sim,
            "sim.getObjectOrientation",
            vec![int(base), int(-1)],
        )[0],
    );
    assert!(
        (e[0] - 10f64.to_radians()).abs() < 1e-12 && (e[2] - 30f64.to_radians()).abs() < 1e-12,
        "{e:?}"
    );
    sim.step().unwrap();
    let e = floats(
        &call(
            &mut sim,
            "sim.getObjectOrientation",
            vec![int(base), int(-1)],
        )[0],
    );
    assert!(e[0].abs() < 1e-12 && e[1].abs() < 1e-12, "{e:?}");
    assert!((e[2] - 30f64.to_radians()).abs() < 1e-9, "{e:?}");
    sim.stop_simulation().unwrap();
    // Set while stopped, it is the scene's pose: the run's first step puts the robot down, the
    // stop restores the scene, in the air again.
    let air = [0.5, -0.5, 0.3];
    call(
        &mut sim,
        "sim.setObjectPosition",
        vec![
            int(base),
            Value::Array(air.map(Value::Float).to_vec()),
            int(-1),
        ],
    );
    assert_eq!(position(&mut sim, base), air.to_vec());
    sim.start_simulation().unwrap();
    sim.step().unwrap();
    assert!((position(&mut sim, base)[2] - 0.0975).abs() < 1e-12);
    sim.stop_simulation().unwrap();
    assert_eq!(position(&mut sim, base), air.to_vec());
}

#[test]
fn joint_target_positions_are_kept_and_ignored_positions_set_and_forces_not_simulated() {
    let twin = twin("arena");
    let mut sim = SimApi::new(client(twin.endpoint()));
    let left = sim.get_object("/PioneerP3DX/leftMotor").unwrap();
    let right = sim.get_object("/PioneerP3DX/rightMotor").unwrap();
    let position = |sim: &mut SimApi, h: i64| {
        as_f64(&call(sim, "sim.getJointPosition", vec![int(h)])[0]).unwrap()
    };
    // Set while stopped: the scene's; the run starts there.
    call(
        &mut sim,
        "sim.setJointPosition",
        vec![int(left), Value::Float(1.0)],
    );
    assert_eq!(position(&mut sim, left), 1.0);
    call(
        &mut sim,
        "sim.setJointTargetPosition",
        vec![int(right), Value::Float(0.25)],
    );
    // A cyclic joint's angles are normalized (atan2(sin a, cos a)).
    call(
        &mut sim,
        "sim.setJointTargetPosition",
        vec![int(left), Value::Float(7.0)],
    );
    let normalized =
        as_f64(&call(&mut sim, "sim.getJointTargetPosition", vec![int(left)])[0]).unwrap();
    assert!(
        (normalized - (7.0 - std::f64::consts::TAU)).abs() < 1e-12,
        "{normalized}"
    );
    sim.set_stepping(true).unwrap();
    sim.start_simulation().unwrap();
    sim.set_joint_target_velocity(left, 2.0).unwrap();
    sim.set_joint_target_velocity(right, 2.0).unwrap();
    // A target position is stored; in velocity control it changes nothing.
    call(
        &mut sim,
        "sim.setJointTargetPosition",
        vec![int(left), Value::Float(-0.5)],
    );
    assert_eq!(
        call(&mut sim, "sim.getJointTargetPosition", vec![int(left)]),
        vec![Value::Float(-0.5)]
    );
    for _ in 0..20 {
        sim.step().unwrap();
    }
    let (a_left, a_right) = (position(&mut sim, left), position(&mut sim, right));
    // Both wheels turned the same (2 rad/s), the left one from 1 rad.
    let turned = |a: f64, from: f64| odolab::frames::wrap_pi(a - from);
    assert!(
        (turned(a_left, 1.0) - turned(a_right, 0.0)).abs() < 1e-9,
        "{a_left} {a_right}"
    );
    assert!(turned(a_right, 0.0) > 0.5, "{a_right}");
    // Set during a run: shown until the next step, then the engine's angle again.
    call(
        &mut sim,
        "sim.setJointPosition",
        vec![int(right), Value::Float(3.0)],
    );
    assert_eq!(position(&mut sim, right), 3.0);
    sim.step().unwrap();
    let after = position(&mut sim, right);
    let v = as_f64(&call(&mut sim, "sim.getJointVelocity", vec![int(right)])[0]).unwrap();
    assert!(
        (turned(after, a_right) - v * 0.05).abs() < 0.05,
        "{a_right} → {after} at {v} rad/s"
    );
    let m = remote_error(&mut sim, "sim.getJointForce", vec![int(left)]);
    assert!(
        m.starts_with("in sim.getJointForce: the odolab twin does not simulate sim.getJointForce")
            && m.contains("no dynamics engine"),
        "{m}"
    );
    sim.stop_simulation().unwrap();
    // The stop restores the scene: the target positions as they were at the start (set while
    // stopped), the stopped-scene angle.
    let target = |sim: &mut SimApi, h: i64| {
        as_f64(&call(sim, "sim.getJointTargetPosition", vec![int(h)])[0]).unwrap()
    };
    assert!((target(&mut sim, left) - (7.0 - std::f64::consts::TAU)).abs() < 1e-12);
    assert_eq!(target(&mut sim, right), 0.25);
    assert_eq!(position(&mut sim, left), 1.0);
}

#[test]
fn wait_for_signal_steps_until_another_client_sets_the_signal() {
    let twin = twin("arena");
    let endpoint = twin.endpoint().to_owned();
    let mut sim = SimApi::new(client(&endpoint));
    // Already there: at once, both forms.
    call(&mut sim, "sim.setInt32Signal", vec![text("ready"), int(3)]);
    assert_eq!(
        call(&mut sim, "sim.waitForSignal", vec![text("ready")]),
        vec![int(3)]
    );
    // A legacy name first: the second argument is not looked at (sim-1's `type(target) ==
    // 'number'` decides).
    assert_eq!(
        call(
            &mut sim,
            "sim.waitForSignal",
            vec![text("ready"), text("anything")]
        ),
        vec![int(3)]
    );
    // A signal that is `false` is waited past (sim-1's `if retVal then break end`).
    call(
        &mut sim,
        "sim.setBoolProperty",
        vec![int(-12), text("signal.go"), Value::Bool(false)],
    );
    sim.start_simulation().unwrap();
    // Free running: the waiting client's sim.step calls follow the clock; another client
    // sets the signal once 0.25 s of simulation have passed.
    let setter = std::thread::spawn(move || {
        let mut other = SimApi::new(client(&endpoint));
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
        while other.get_simulation_time().unwrap() < 0.25 {
            assert!(
                std::time::Instant::now() < deadline,
                "the simulation does not advance"
            );
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        other
            .call(
                "sim.setFloatProperty",
                vec![int(-12), text("signal.go"), Value::Float(2.5)],
            )
            .unwrap();
    });
    let got = call(&mut sim, "sim.waitForSignal", vec![int(-12), text("go")]);
    setter.join().unwrap();
    assert_eq!(got, vec![Value::Float(2.5)]);
    assert!(sim.get_simulation_time().unwrap() >= 0.25);
    sim.stop_simulation().unwrap();
}

#[test]
fn set_object_quaternion_with_the_flag_and_set_object_matrix_place_the_base() {
    let twin = twin("arena");
    let mut sim = SimApi::new(client(twin.endpoint()));
    let base = sim.get_object("/PioneerP3DX").unwrap();
    let yaw = |sim: &mut SimApi| {
        floats(&call(sim, "sim.getObjectOrientation", vec![int(base), int(-1)])[0])[2]
    };
    let position =
        |sim: &mut SimApi| floats(&call(sim, "sim.getObjectPosition", vec![int(base), int(-1)])[0]);
    let start = position(&mut sim);
    // w first with sim.handleflag_wxyzquat: a turn about z by 0.8 rad, in place.
    let wxyz = [0.4f64.cos(), 0.0, 0.0, 0.4f64.sin()];
    call(
        &mut sim,
        "sim.setObjectQuaternion",
        vec![
            int(base | 0x0100_0000),
            Value::Array(wxyz.map(Value::Float).to_vec()),
            int(-1),
        ],
    );
    assert!((yaw(&mut sim) - 0.8).abs() < 1e-12);
    let p = position(&mut sim);
    assert!(
        (p[0] - start[0]).abs() < 1e-12 && (p[1] - start[1]).abs() < 1e-12,
        "{p:?}"
    );
    // The same four numbers without the flag are x, y, z, w: another rotation (about x, so
    // tilted: read back as set until the next step).
    call(
        &mut sim,
        "sim.setObjectQuaternion",
        vec![
            int(base),
            Value::Array(wxyz.map(Value::Float).to_vec()),
            int(-1),
        ],
    );
    let q = floats(
        &call(
            &mut sim,
            "sim.getObjectQuaternion",
            vec![int(base), int(-1)],
        )[0],
    );
    assert!(
        q.iter().zip(wxyz).all(|(a, b)| (a - b).abs() < 1e-12),
        "{q:?}"
    );
    // A matrix [R | t] row by row: at (0.2, -0.3), turned by -1 rad.
    let (s, c) = (-1.0f64).sin_cos();
    let m = [c, -s, 0.0, 0.2, s, c, 0.0, -0.3, 0.0, 0.0, 1.0, 0.0975];
    call(
        &mut sim,
        "sim.setObjectMatrix",
        vec![
            int(base),
            Value::Array(m.map(Value::Float).to_vec()),
            int(-1),
        ],
    );
    let p = position(&mut sim);
    assert!(
        (p[0] - 0.2).abs() < 1e-12 && (p[1] + 0.3).abs() < 1e-12 && (p[2] - 0.0975).abs() < 1e-12,
        "{p:?}"
    );
    assert!((yaw(&mut sim) + 1.0).abs() < 1e-12);
    let back = floats(&call(&mut sim, "sim.getObjectMatrix", vec![int(base), int(-1)])[0]);
    assert!(
        back.iter().zip(m).all(|(a, b)| (a - b).abs() < 1e-12),
        "{back:?}"
    );
}
