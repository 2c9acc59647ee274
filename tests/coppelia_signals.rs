//! Signals through the twin over real sockets, both forms CoppeliaSim 4.x serves: properties
//! named `signal.*` (`sim.setFloatProperty(sim.handle_scene, "signal.x", v)`, `noError`) and the
//! older `sim.setFloatSignal` family — shared by all clients, typed, kept across stops (a remote
//! client's signals belong to the add-on's script, which outlives simulation runs); and the
//! per-step observation a host (`odolab check`) reads: GT, the wheel readings each client was
//! served, the targets set, the signals published.

mod common;

use common::{client, twin, twin_with};
use odolab::coppelia::api::SimApi;
use odolab::coppelia::client::CallError;
use odolab::coppelia::codec::{Value, int, text};
use odolab::coppelia::consts::{HANDLE_APP, HANDLE_SCENE};
use odolab::coppelia::server::observe::{Motor, Observation, Quantity, WindowEnd};
use odolab::coppelia::server::signals::SignalValue;
use std::time::Duration;

fn floats(xs: &[f64]) -> Value {
    Value::Array(xs.iter().map(|&x| Value::Float(x)).collect())
}

fn no_error() -> Value {
    Value::Map(vec![(text("noError"), Value::Bool(true))])
}

fn err(r: Result<Vec<Value>, CallError>) -> String {
    match r {
        Err(CallError::Remote { message, .. }) => message,
        other => panic!("expected an error reply, got {other:?}"),
    }
}

fn call(sim: &mut SimApi, f: &str, args: Vec<Value>) -> Vec<Value> {
    sim.call(f, args).unwrap_or_else(|e| panic!("{f}: {e}"))
}

#[test]
fn a_signal_property_set_by_one_client_is_read_by_another_with_its_type() {
    let twin = twin("arena");
    let mut a = SimApi::new(client(twin.endpoint()));
    let mut b = SimApi::new(client(twin.endpoint()));
    let scene = int(HANDLE_SCENE);
    let pose = [1.25, 0.5, -0.25, 0.125];
    assert!(
        call(
            &mut a,
            "sim.setFloatArrayProperty",
            vec![scene.clone(), text("signal.odolab.pose"), floats(&pose)],
        )
        .is_empty()
    );
    assert_eq!(
        call(
            &mut b,
            "sim.getFloatArrayProperty",
            vec![scene.clone(), text("signal.odolab.pose")]
        ),
        vec![floats(&pose)]
    );
    call(
        &mut a,
        "sim.setIntProperty",
        vec![scene.clone(), text("signal.n"), int(37)],
    );
    call(
        &mut a,
        "sim.setStringProperty",
        vec![scene.clone(), text("signal.who"), text("student 7")],
    );
    assert_eq!(
        call(
            &mut b,
            "sim.getIntProperty",
            vec![scene.clone(), text("signal.n")]
        ),
        vec![int(37)]
    );
    assert_eq!(
        call(
            &mut b,
            "sim.getStringProperty",
            vec![scene.clone(), text("signal.who")]
        ),
        vec![text("student 7")]
    );
    // Read with another type's getter: an error, or nil with noError.
    let e = err(b.call(
        "sim.getFloatProperty",
        vec![scene.clone(), text("signal.n")],
    ));
    assert!(
        e.contains("in sim.getFloatProperty") && e.contains("type mismatch"),
        "{e}"
    );
    assert_eq!(
        call(
            &mut b,
            "sim.getFloatProperty",
            vec![scene.clone(), text("signal.n"), no_error()]
        ),
        vec![Value::Null]
    );
    // A new type replaces the old value.
    call(
        &mut b,
        "sim.setFloatProperty",
        vec![scene.clone(), text("signal.n"), Value::Float(2.5)],
    );
    assert_eq!(
        call(
            &mut a,
            "sim.getFloatProperty",
            vec![scene.clone(), text("signal.n")]
        ),
        vec![Value::Float(2.5)]
    );
    // The app's signal of the same name is another one.
    let e = err(a.call(
        "sim.getFloatProperty",
        vec![int(HANDLE_APP), text("signal.n")],
    ));
    assert!(e.contains("'signal.n' property is unknown."), "{e}");
    // removeProperty: gone for everyone; removing again fails unless noError.
    call(
        &mut b,
        "sim.removeProperty",
        vec![scene.clone(), text("signal.n")],
    );
    let e = err(a.call(
        "sim.getFloatProperty",
        vec![scene.clone(), text("signal.n")],
    ));
    assert!(e.contains("property is unknown"), "{e}");
    let e = err(a.call("sim.removeProperty", vec![scene.clone(), text("signal.n")]));
    assert!(e.contains("in sim.removeProperty"), "{e}");
    assert!(
        call(
            &mut a,
            "sim.removeProperty",
            vec![scene.clone(), text("signal.n"), no_error()]
        )
        .is_empty()
    );
    // Ill-typed values are refused, naming the argument.
    let e = err(a.call(
        "sim.setFloatProperty",
        vec![scene.clone(), text("signal.x"), text("1.0")],
    ));
    assert!(e.contains("argument 3"), "{e}");
    let e = err(a.call(
        "sim.setIntProperty",
        vec![scene.clone(), text("signal.x"), int(1 << 40)],
    ));
    assert!(e.contains("32-bit"), "{e}");
    let e = err(a.call(
        "sim.setFloatProperty",
        vec![int(99_999), text("signal.x"), Value::Float(1.0)],
    ));
    assert!(e.contains("target does not exist"), "{e}");
    // Properties the twin does not simulate say so.
    let e = err(a.call(
        "sim.getFloatProperty",
        vec![scene.clone(), text("simulationTime")],
    ));
    assert!(e.contains("does not simulate"), "{e}");
}

#[test]
fn legacy_signals_are_the_scenes_flegacy_properties_and_read_nil_when_absent() {
    let twin = twin("arena");
    let mut a = SimApi::new(client(twin.endpoint()));
    let mut b = SimApi::new(client(twin.endpoint()));
    assert_eq!(
        call(&mut b, "sim.getFloatSignal", vec![text("odolab.x")]),
        vec![Value::Null]
    );
    call(
        &mut a,
        "sim.setFloatSignal",
        vec![text("odolab.x"), Value::Float(0.75)],
    );
    call(&mut a, "sim.setInt32Signal", vec![text("k"), int(-4)]);
    call(
        &mut a,
        "sim.setStringSignal",
        vec![text("s"), text("hello")],
    );
    assert_eq!(
        call(&mut b, "sim.getFloatSignal", vec![text("odolab.x")]),
        vec![Value::Float(0.75)]
    );
    assert_eq!(
        call(&mut b, "sim.getInt32Signal", vec![text("k")]),
        vec![int(-4)]
    );
    assert_eq!(
        call(&mut b, "sim.getStringSignal", vec![text("s")]),
        vec![text("hello")]
    );
    // Legacy float signal x is the float property signal.FLEGACY.x, not signal.x.
    assert_eq!(
        call(
            &mut b,
            "sim.getFloatProperty",
            vec![int(HANDLE_SCENE), text("signal.FLEGACY.odolab.x")]
        ),
        vec![Value::Float(0.75)]
    );
    assert_eq!(
        call(
            &mut b,
            "sim.getFloatProperty",
            vec![int(HANDLE_SCENE), text("signal.odolab.x"), no_error()]
        ),
        vec![Value::Null]
    );
    // A float signal and an int signal of the same name are different signals.
    assert_eq!(
        call(&mut b, "sim.getInt32Signal", vec![text("odolab.x")]),
        vec![Value::Null]
    );
    call(&mut b, "sim.clearFloatSignal", vec![text("odolab.x")]);
    call(&mut b, "sim.clearFloatSignal", vec![text("odolab.x")]);
    assert_eq!(
        call(&mut a, "sim.getFloatSignal", vec![text("odolab.x")]),
        vec![Value::Null]
    );
    let e = err(a.call("sim.setInt32Signal", vec![text("k"), Value::Float(1.5)]));
    assert!(
        e.contains("in sim.setInt32Signal") && e.contains("argument 2"),
        "{e}"
    );
}

#[test]
fn signals_survive_the_end_of_a_simulation_as_a_remote_clients_do() {
    let twin = twin("arena");
    let mut sim = SimApi::new(client(twin.endpoint()));
    sim.start_simulation().unwrap();
    call(
        &mut sim,
        "sim.setFloatSignal",
        vec![text("kept"), Value::Float(1.0)],
    );
    call(
        &mut sim,
        "sim.setFloatProperty",
        vec![int(HANDLE_SCENE), text("signal.kept"), Value::Float(2.0)],
    );
    sim.stop_simulation().unwrap();
    // The add-on's script, where a client's calls run, is not a simulation script: it lives on,
    // and its signals with it.
    assert_eq!(
        call(&mut sim, "sim.getFloatSignal", vec![text("kept")]),
        vec![Value::Float(1.0)]
    );
    assert_eq!(
        call(
            &mut sim,
            "sim.getFloatProperty",
            vec![int(HANDLE_SCENE), text("signal.kept")]
        ),
        vec![Value::Float(2.0)]
    );
}

#[test]
fn the_observer_gets_each_step_with_gt_the_reads_served_the_targets_and_the_signals() {
    let (tx, rx) = crossbeam_channel::unbounded::<Observation>();
    let twin = twin_with("arena", |o| o.observer = Some(tx));
    let mut sim = SimApi::new(client(twin.endpoint()));
    let left = sim.get_object("/leftMotor").unwrap();
    let right = sim.get_object("/rightMotor").unwrap();
    sim.set_stepping(true).unwrap();
    sim.start_simulation().unwrap();
    let mut served = Vec::new();
    for k in 0..3 {
        sim.set_joint_target_velocity(left, 1.0 + k as f64).unwrap();
        let wl = call(&mut sim, "sim.getJointVelocity", vec![int(left)]);
        let wr = call(&mut sim, "sim.getJointVelocity", vec![int(right)]);
        let t = sim.get_simulation_time().unwrap();
        served.push((wl, wr));
        call(
            &mut sim,
            "sim.setFloatArrayProperty",
            vec![
                int(HANDLE_SCENE),
                text("signal.odolab.pose"),
                floats(&[t, 0.1 * k as f64, 0.0, 0.0]),
            ],
        );
        sim.step().unwrap();
    }
    sim.stop_simulation().unwrap();
    let obs: Vec<Observation> = (0..4)
        .map(|_| {
            rx.recv_timeout(Duration::from_secs(30))
                .expect("an observation")
        })
        .collect();
    for (k, o) in obs.iter().take(3).enumerate() {
        assert_eq!((o.run, o.step, o.end), (1, k as u64, WindowEnd::Stepped));
        assert!(
            (o.sample.t - 0.05 * k as f64).abs() < 1e-12,
            "{}",
            o.sample.t
        );
        assert_eq!(o.reads.len(), 2);
        assert_eq!(
            (o.reads[0].motor, o.reads[0].quantity),
            (Motor::Left, Quantity::Velocity)
        );
        assert_eq!(o.reads[1].motor, Motor::Right);
        assert_eq!(o.reads[0].client, sim.client().uuid());
        assert_eq!(vec![Value::Float(o.reads[0].value)], served[k].0);
        assert_eq!(vec![Value::Float(o.reads[1].value)], served[k].1);
        assert_eq!(vec![Value::Float(o.sample.omega_r)], served[k].1);
        assert_eq!(o.targets, [Some(1.0 + k as f64), None]);
        assert_eq!(
            o.signals.scene("odolab.pose"),
            Some(&SignalValue::FloatArray(vec![
                o.sample.t,
                0.1 * k as f64,
                0.0,
                0.0
            ]))
        );
    }
    // The last window: the state after three steps, ended by the stop; nothing read in it.
    let last = &obs[3];
    assert_eq!((last.step, last.end), (3, WindowEnd::Stopped));
    assert!((last.sample.t - 0.15).abs() < 1e-12);
    assert!(last.reads.is_empty());
    // GT is the base's world pose the clients would read.
    assert!(obs[3].sample.gt_world.x != obs[0].sample.gt_world.x);
    assert!(rx.try_recv().is_err(), "nothing while stopped");
}
