//! A student's odometry program written in Rust against odolab's own ZMQ Remote API client:
//! what `tests/check.rs` runs under `odolab check` (the CI scripts run Python programs with the
//! official client; `cargo test` needs only Rust). It does what the assignment asks, in the
//! reference program's call sequence: read R and L_half from the scene, step the simulation,
//! read both wheels, integrate Euler odometry with each step's own Δt, and publish the estimate
//! (and E1–E3) through signals — optionally with one of the classic mistakes.
//!
//! Usage: student_odometry [--url tcp://127.0.0.1:23000] [--steps N] [--free]
//!        [--mistake none|swap|silent|legacy|crash|hang] [--stop]

use odolab::coppelia::api::SimApi;
use odolab::coppelia::client::{Client, ClientOptions};
use odolab::coppelia::codec::{Value, int, text};
use std::time::Duration;

fn floats(xs: &[f64]) -> Value {
    Value::Array(xs.iter().map(|&x| Value::Float(x)).collect())
}

fn number(v: &[Value]) -> f64 {
    odolab::coppelia::codec::as_f64(&v[0]).expect("a number")
}

fn wrap(a: f64) -> f64 {
    a.sin().atan2(a.cos())
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    // Where odolab check serves (it says so in ODOLAB_CHECK_ENDPOINT), else the default.
    let url = value("--url")
        .or_else(|| std::env::var("ODOLAB_CHECK_ENDPOINT").ok())
        .unwrap_or_else(|| "tcp://127.0.0.1:23000".to_owned());
    let steps: u64 = value("--steps").map_or(u64::MAX, |s| s.parse().expect("--steps N"));
    let mistake = value("--mistake").unwrap_or_else(|| "none".to_owned());
    let free = args.iter().any(|a| a == "--free");
    let stop_at_end = args.iter().any(|a| a == "--stop");

    let client = Client::connect(
        &url,
        ClientOptions {
            timeout: Duration::from_secs(30),
            ..ClientOptions::default()
        },
    )
    .expect("connect");
    let mut sim = SimApi::new(client);
    sim.require("sim").expect("require sim");
    let base = sim.get_object("/PioneerP3DX").expect("base");
    let left = sim
        .get_object("/PioneerP3DX/leftMotor")
        .expect("left motor");
    let right = sim
        .get_object("/PioneerP3DX/rightMotor")
        .expect("right motor");
    let wheel = sim
        .get_object("/PioneerP3DX/rightMotor/rightWheel")
        .expect("right wheel");
    let r = sim.get_shape_geom_info(wheel).expect("wheel").dims[0] / 2.0;
    let pl = sim.get_object_position(left, base).expect("left position");
    let pr = sim
        .get_object_position(right, base)
        .expect("right position");
    let l_half = 0.5 * (pr[1] - pl[1]).abs();
    println!("R = {r} m, L_half = {l_half} m");

    if !free {
        sim.set_stepping(true).expect("setStepping");
    }
    sim.start_simulation().expect("startSimulation");
    let (mut x, mut y, mut th) = (0.0f64, 0.0f64, 0.0f64);
    let mut last_t = sim.get_simulation_time().expect("time");
    let (c, s) = (90f64.to_radians().cos(), 90f64.to_radians().sin());
    let publish = |sim: &mut SimApi, t: f64, x: f64, y: f64, th: f64| {
        if mistake == "silent" {
            return;
        }
        if mistake == "legacy" {
            for (name, v) in [("odolab.x", x), ("odolab.y", y), ("odolab.yaw", th)] {
                sim.call("sim.setFloatSignal", vec![text(name), Value::Float(v)])
                    .expect("setFloatSignal");
            }
            return;
        }
        let set = |sim: &mut SimApi, name: &str, v: &[f64]| {
            sim.call(
                "sim.setFloatArrayProperty",
                vec![
                    int(odolab::coppelia::consts::HANDLE_SCENE),
                    text(name),
                    floats(v),
                ],
            )
            .expect("setFloatArrayProperty");
        };
        set(sim, "signal.odolab.pose", &[t, x, y, th]);
        // E1 = R·p, E2 = T·R·p, E3 = R·T·p with ROT_DEG 90, T = (2, 3).
        let (rx, ry) = (c * x - s * y, s * x + c * y);
        set(sim, "signal.odolab.e1", &[rx, ry]);
        set(sim, "signal.odolab.e2", &[rx + 2.0, ry + 3.0]);
        let (tx, ty) = (x + 2.0, y + 3.0);
        set(sim, "signal.odolab.e3", &[c * tx - s * ty, s * tx + c * ty]);
    };
    publish(&mut sim, last_t, x, y, th);
    let mut taken = 0u64;
    while taken < steps {
        let state = sim.get_simulation_state().expect("state");
        if state == odolab::coppelia::consts::SIMULATION_STOPPED {
            break;
        }
        if free {
            std::thread::sleep(Duration::from_millis(5));
        } else {
            sim.step().expect("step");
        }
        let t = sim.get_simulation_time().expect("time");
        if t <= last_t {
            continue;
        }
        let mut wl = number(
            &sim.call("sim.getJointVelocity", vec![int(left)])
                .expect("wl"),
        );
        let mut wr = number(
            &sim.call("sim.getJointVelocity", vec![int(right)])
                .expect("wr"),
        );
        if mistake == "swap" {
            std::mem::swap(&mut wl, &mut wr);
        }
        let dt = t - last_t;
        let v = r * (wr + wl) / 2.0;
        let w = r * (wr - wl) / (2.0 * l_half);
        x += v * th.cos() * dt;
        y += v * th.sin() * dt;
        th = wrap(th + w * dt);
        last_t = t;
        taken += 1;
        publish(&mut sim, t, x, y, th);
        if mistake == "crash" && taken == 20 {
            eprintln!("Traceback: the student's program crashed at step {taken}");
            std::process::exit(1);
        }
    }
    if mistake == "hang" {
        loop {
            std::thread::sleep(Duration::from_millis(100));
        }
    }
    println!("done: {taken} steps, final estimate ({x:.4}, {y:.4}, {th:.4})");
    if stop_at_end {
        sim.stop_simulation().expect("stopSimulation");
    }
}
