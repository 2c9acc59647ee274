//! `odolab calibrate`: UMBmark recovers known systematic errors of a simulated robot, and the
//! command's outputs (terminal, JSON, geometry file, recording) say what it found.

mod common;

use common::{ServeSim, assert_bad_input, odolab, rrd, stderr};
use odolab::calibration::{self, SquareDrive};
use odolab::odometry::WheelGeometry;
use odolab::sim::drive::Turn;
use rerun::components::Position2D;
use std::io::Write;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

const NOMINAL: WheelGeometry = WheelGeometry::symmetric(0.0975, 0.1655);

/// A square scene file whose robot differs from the nominal one only in its wheels and track:
/// no slip, no noise, no motor lag.
fn scene(direction: &str, left: f64, right: f64, half_track: f64) -> tempfile::NamedTempFile {
    let text = format!(
        "[truth]\nwheel_radius_left = {left}\nwheel_radius_right = {right}\n\
         half_track = {half_track}\nmotor_time_constant = 0.0\nslip_accel = 0.0\n\
         slip_turn = 0.0\nvelocity_noise = 0.0\n\
         [start]\nx = -2.0\ny = 0.0\nyaw_deg = 0.0\n[arena]\nwidth = 10.0\nheight = 10.0\n\
         [drive]\nprogram = \"square\"\nside = 4.0\ndirection = \"{direction}\"\n"
    );
    let mut file = tempfile::Builder::new().suffix(".toml").tempfile().unwrap();
    file.write_all(text.as_bytes()).unwrap();
    file
}

/// UMBmark on the ideal robot with these true wheels and track; asserts the corrected geometry
/// is the true one to 1e-3 relative, and returns (corrected, E_max,syst before, after).
fn recovers(left: f64, right: f64, half_track: f64) -> (WheelGeometry, f64, f64) {
    let drive = SquareDrive {
        side: 4.0,
        speed: 4.0,
        turn_speed: 0.25,
    };
    let (cw, ccw) = (
        scene("cw", left, right, half_track),
        scene("ccw", left, right, half_track),
    );
    let square = |file: &tempfile::NamedTempFile, turn| {
        let path = file.path().to_str().unwrap();
        calibration::square_scene("--scene", path, turn, drive).unwrap()
    };
    let mut laps = calibration::SourceLaps {
        cw: square(&cw, Turn::Cw).source,
        ccw: square(&ccw, Turn::Ccw).source,
        first_seed: 1,
        stop: Arc::new(AtomicBool::new(false)),
    };
    let c = calibration::calibrate(&mut laps, 4.0, 1, NOMINAL).unwrap();
    let g = c.corrected;
    for (got, want, what) in [
        (g.wheel_radius_left, left, "R_l"),
        (g.wheel_radius_right, right, "R_r"),
        (g.half_track, half_track, "L_half"),
    ] {
        assert!(
            ((got - want) / want).abs() < 1e-3,
            "{what}: corrected {got} vs true {want} ({:?})",
            c.before.umbmark
        );
    }
    eprintln!(
        "true {left:.7} / {right:.7} / {half_track:.7}, corrected {:.7} / {:.7} / {:.7}; \
         E_max,syst {:.4} m → {:.5} m",
        g.wheel_radius_left,
        g.wheel_radius_right,
        g.half_track,
        c.before.umbmark.e_max_syst_m,
        c.after.umbmark.e_max_syst_m
    );
    (
        g,
        c.before.umbmark.e_max_syst_m,
        c.after.umbmark.e_max_syst_m,
    )
}

#[test]
fn a_wheel_diameter_error_alone_is_recovered() {
    // Right wheel 0.3 % larger than the left (E_d = 1.003), the mean radius nominal: each 4 m
    // leg curves by 4.2°.
    let (left, right) = (0.0975 * 2.0 / 2.003, 0.0975 * 2.0 * 1.003 / 2.003);
    let (g, before, after) = recovers(left, right, 0.1655);
    // The ratio itself, not only the radii: E_d − 1 = 0.003 recovered to within 2 % (UMBmark
    // is a first-order method).
    let e_d = g.wheel_radius_right / g.wheel_radius_left;
    assert!(((e_d - 1.0) / 0.003 - 1.0).abs() < 0.02, "E_d {e_d}");
    assert!((g.half_track / 0.1655 - 1.0).abs() < 1e-3, "{g:?}");
    assert!(before > 0.3 && after < before / 20.0, "{before} → {after}");
}

#[test]
fn a_wheelbase_error_alone_is_recovered() {
    // The true track 2 % wider: every turn falls 1.76° short.
    let (g, before, after) = recovers(0.0975, 0.0975, 0.1655 * 1.02);
    assert!(
        ((g.half_track / 0.1655 - 1.0) / 0.02 - 1.0).abs() < 0.02,
        "E_b {}",
        g.half_track / 0.1655
    );
    assert!(
        (g.wheel_radius_right / g.wheel_radius_left - 1.0).abs() < 1e-4,
        "{g:?}"
    );
    assert!(before > 0.3 && after < before / 20.0, "{before} → {after}");
}

#[test]
fn both_errors_together_are_recovered() {
    let (left, right) = (0.0975 * 2.0 / 1.998, 0.0975 * 2.0 * 0.998 / 1.998);
    let (_, before, after) = recovers(left, right, 0.1655 * 0.985);
    assert!(after < before / 10.0, "{before} → {after}");
}

#[test]
fn bad_input_exits_2_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let negative = dir.path().join("negative.toml");
    std::fs::write(&negative, "wheel_radius_left = -0.1\n").unwrap();
    assert_bad_input(&[
        &["calibrate", "--side", "10"],
        &["calibrate", "--side", "-1"],
        &["calibrate", "--runs", "0"],
        &["calibrate", "--geometry", negative.to_str().unwrap()],
        &["calibrate", "--turn-speed", "0"],
        &["calibrate", "--drive-speed", "50"],
        &["calibrate", "--scene-cw", "no-such-scene"],
        &["calibrate", "--noise-k", "1e-6"],
        &["calibrate", "--noise-k-right", "1e-6"],
    ]);
    let err = stderr(&odolab(&["calibrate", "--side", "10"]));
    assert!(
        err.contains("--side 10") && err.contains("leaves its arena"),
        "{err}"
    );
    let err = stderr(&odolab(&[
        "calibrate",
        "--geometry",
        negative.to_str().unwrap(),
    ]));
    assert!(
        err.contains("wheel-radius-left") && err.contains("not positive"),
        "{err}"
    );
}

/// The points logged at each lap of one entity, by `calibration_run`.
fn points_by_run(chunks: &[rerun::log::Chunk], entity: &str) -> Vec<(i64, Vec<Position2D>)> {
    let component = rerun::Points2D::descriptor_positions().component;
    let mut out = vec![];
    for c in chunks
        .iter()
        .filter(|c| !c.is_static() && c.entity_path().to_string() == format!("/{entity}"))
    {
        let runs = c
            .iter_component_indices("calibration_run".into(), component)
            .map(|(t, _)| t.as_i64());
        let values = c
            .iter_component::<Position2D>(component)
            .map(|v| v.to_vec());
        out.extend(runs.zip(values));
    }
    out.sort_by_key(|(r, _)| *r);
    out
}

#[test]
fn the_default_calibration_writes_its_geometry_json_and_lesson() {
    let dir = tempfile::tempdir().unwrap();
    let (out, json, rrd_path) = (
        dir.path().join("geometry.toml"),
        dir.path().join("calibration.json"),
        dir.path().join("calibration.rrd"),
    );
    let o = odolab(&[
        "calibrate",
        "--runs",
        "3",
        "--out",
        out.to_str().unwrap(),
        "--summary",
        json.to_str().unwrap(),
        "--save",
        rrd_path.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("E_max,syst") && stdout.contains("x smaller"),
        "{stdout}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let num = |k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k} in {v}"));
    let (before, after) = (num("e_max_syst_before_m"), num("e_max_syst_after_m"));
    assert!(after * 5.0 < before, "{before} → {after}");
    // The scene's truth: R_l 0.09748, R_r 0.09752, L_half 0.1690 (slip widens the effective
    // track a little, see the README).
    assert!(
        (num("wheel_radius_left_m") / 0.09748 - 1.0).abs() < 2e-4,
        "{v}"
    );
    assert!(
        (num("wheel_radius_right_m") / 0.09752 - 1.0).abs() < 2e-4,
        "{v}"
    );
    assert!((num("half_track_m") / 0.1690 - 1.0).abs() < 0.01, "{v}");
    assert!(num("e_d") > 1.0 && num("e_b") > 1.0, "{v}");
    assert_eq!(v["before"]["cw"].as_array().unwrap().len(), 3);

    // The geometry file is what `run --geometry` reads.
    let run = odolab(&[
        "run",
        "--scene",
        "square-cw",
        "--duration",
        "1",
        "--save",
        dir.path().join("run.rrd").to_str().unwrap(),
        "--geometry",
        out.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    let written: toml::Table = std::fs::read_to_string(&out).unwrap().parse().unwrap();
    let line = format!(
        "R_l = {} m (--geometry {})",
        written["wheel_radius_left"].as_float().unwrap(),
        out.display()
    );
    assert!(
        String::from_utf8_lossy(&run.stdout).contains(&line),
        "{line}"
    );

    // The lesson: every lap's return point, before (laps 1–3) and after (4–6), cumulative.
    let contents = rrd::read(&rrd_path);
    let before_cw = points_by_run(&contents.recording, "calibration/returns/before/cw");
    assert_eq!(
        before_cw
            .iter()
            .map(|(r, p)| (*r, p.len()))
            .collect::<Vec<_>>(),
        [(1, 1), (2, 2), (3, 3)]
    );
    let logged = before_cw[2].1[2];
    let want = &v["before"]["cw"][2]["return_error_m"];
    assert!((f64::from(logged.x()) - want[0].as_f64().unwrap()).abs() < 1e-6);
    assert!((f64::from(logged.y()) - want[1].as_f64().unwrap()).abs() < 1e-6);
    let after_ccw = points_by_run(&contents.recording, "calibration/returns/after/ccw");
    assert_eq!(
        after_ccw.iter().map(|(r, _)| *r).collect::<Vec<_>>(),
        [4, 5, 6]
    );
    // It opens on its own layout, under an application id of its own: the viewer keeps one
    // layout per application, so a run's (`odolab`) and the lesson's both stay.
    assert_eq!(contents.activations.len(), 1);
    assert!(contents.activations[0].make_active);
    assert_eq!(
        application_ids(&contents),
        [
            ("blueprint", "odolab-calibrate".to_owned()),
            ("recording", "odolab-calibrate".to_owned())
        ]
    );
    let run = rrd::read(&dir.path().join("run.rrd"));
    assert_eq!(
        application_ids(&run),
        [
            ("blueprint", "odolab".to_owned()),
            ("recording", "odolab".to_owned())
        ]
    );
    // No label in the zoomed "after" view (its entities: the origin and returns/after/**):
    // after the correction both c.g. sit on the origin, and three labels would pile up there.
    let labels = rerun::Points2D::descriptor_labels().component;
    let labelled: Vec<String> = contents
        .recording
        .iter()
        .filter(|c| c.components().iter().any(|(id, _)| *id == labels))
        .map(|c| c.entity_path().to_string())
        .collect();
    assert_eq!(
        labelled,
        ["/calibration/returns/before/cg"],
        "labelled entities"
    );
    // A replay is told what the file is.
    let o = odolab(&["replay", rrd_path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("it is the lesson of `odolab calibrate`"),
        "{}",
        stderr(&o)
    );
}

/// Each store's kind and application id, sorted.
fn application_ids(contents: &rrd::Contents) -> Vec<(&'static str, String)> {
    use rerun::external::re_log_types::{LogMsg, StoreKind};
    let mut ids: Vec<_> = contents
        .messages
        .iter()
        .filter_map(|m| match m {
            LogMsg::SetStoreInfo(info) => Some((
                match info.info.store_id.kind() {
                    StoreKind::Recording => "recording",
                    StoreKind::Blueprint => "blueprint",
                },
                info.info.application_id().to_string(),
            )),
            _ => None,
        })
        .collect();
    ids.sort();
    ids.dedup();
    ids
}

#[test]
fn calibrate_drives_coppeliasim_too() {
    // `odolab serve-sim` speaks CoppeliaSim's protocol over the built-in simulator: an open
    // floor (both squares fit from its start) with the square scenes' true robot.
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("floor.toml");
    std::fs::write(
        &scene,
        "[truth]\nwheel_radius_left = 0.09748\nwheel_radius_right = 0.09752\n\
         half_track = 0.1690\nmotor_time_constant = 0.08\nvelocity_noise = 0.0\n\
         [arena]\nwalls = false\n[drive]\nprogram = \"straight\"\n",
    )
    .unwrap();
    let twin = ServeSim::start(&["--scene", scene.to_str().unwrap(), "--no-queue-window"]);
    let json = dir.path().join("c.json");
    let o = odolab(&[
        "calibrate",
        "--sim",
        "coppelia",
        "--sim-url",
        &twin.endpoint,
        "--runs",
        "1",
        "--out",
        dir.path().join("g.toml").to_str().unwrap(),
        "--summary",
        json.to_str().unwrap(),
        "--save",
        dir.path().join("c.rrd").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("CoppeliaSim at"));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let num = |k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k} in {v}"));
    assert!(
        num("e_max_syst_after_m") * 5.0 < num("e_max_syst_before_m"),
        "{v}"
    );
    // The twin's true robot, recovered over the ZMQ API as on the built-in simulator (no slip
    // here: the half-track too).
    assert!(
        (num("wheel_radius_left_m") / 0.09748 - 1.0).abs() < 1e-3,
        "{v}"
    );
    assert!(
        (num("wheel_radius_right_m") / 0.09752 - 1.0).abs() < 1e-3,
        "{v}"
    );
    assert!((num("half_track_m") / 0.1690 - 1.0).abs() < 1e-3, "{v}");
    assert!(
        v["truth"].is_null(),
        "CoppeliaSim's truth is not known: {v}"
    );
    // Settings of the other simulator are refused.
    assert_bad_input(&[
        &["calibrate", "--sim", "coppelia", "--scene-cw", "square-cw"],
        &["calibrate", "--sim-url", "tcp://127.0.0.1:1"],
    ]);
}

/// `odolab calibrate --sim coppelia --runs 1` against `endpoint`, writing `out` and saving `rrd`,
/// its output piped.
fn spawn_one_lap_calibration(
    endpoint: &str,
    out: &std::path::Path,
    rrd: &std::path::Path,
) -> std::process::Child {
    std::process::Command::new(env!("CARGO_BIN_EXE_odolab"))
        .args(["calibrate", "--sim", "coppelia", "--sim-url", endpoint])
        .args(["--runs", "1", "--out"])
        .arg(out)
        .args(["--save"])
        .arg(rrd)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

#[test]
fn ctrl_c_during_a_coppeliasim_lap_stops_the_simulation_and_exits_130() {
    let twin = ServeSim::start(&["--scene", "square-cw", "--realtime"]);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("g.toml");
    let run = spawn_one_lap_calibration(&twin.endpoint, &out, &dir.path().join("c.rrd"));
    // A real-time twin: the first lap is under way after a second of simulation.
    common::wait_for_sim_time(&twin.endpoint, 1.0);
    common::interrupt(&run);
    let o = run.wait_with_output().unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted"), "{err}");
    assert!(
        !out.exists(),
        "nothing is written for an unfinished calibration"
    );
    let mut api = odolab::coppelia::api::SimApi::new(common::client(&twin.endpoint));
    assert_eq!(
        api.get_simulation_state().unwrap(),
        odolab::coppelia::consts::SIMULATION_STOPPED
    );
}

#[test]
fn ctrl_c_while_a_held_lap_steps_reply_is_held_back_stops_the_simulation_and_exits_130() {
    // As above, deterministically: a second stepping client holds the lap's next step, the twin
    // holds back that step's first wait reply for 2.5 s (`--delay-held-step-reply`, announced
    // on its event log), and the Ctrl-C comes during the hold.
    let twin = ServeSim::start_logged(&[
        "--scene",
        "square-cw",
        "--realtime",
        "--delay-held-step-reply",
        "2.5",
    ]);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("g.toml");
    let run = spawn_one_lap_calibration(&twin.endpoint, &out, &dir.path().join("c.rrd"));
    common::wait_for_sim_time(&twin.endpoint, 1.0);
    let mut other = odolab::coppelia::api::SimApi::new(common::client(&twin.endpoint));
    other.set_stepping(true).unwrap();
    twin.wait_for_held_back_reply();
    common::interrupt(&run);
    let o = run.wait_with_output().unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted"), "{err}");
    assert!(!err.contains("could not stop"), "{err}");
    assert!(
        !out.exists(),
        "nothing is written for an unfinished calibration"
    );
    assert_eq!(
        other.get_simulation_state().unwrap(),
        odolab::coppelia::consts::SIMULATION_STOPPED
    );
    // The stop was a client's: it reset the other client's stepping too.
    assert_eq!(other.set_stepping(false).unwrap(), 0);
}
