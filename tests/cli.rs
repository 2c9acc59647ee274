//! The `odolab` binary as a user runs it: exit codes, one-line errors, help, summary files.

mod common;

use common::{assert_bad_input, odolab, stderr};

#[test]
fn bad_values_exit_2_with_one_line() {
    assert_bad_input(&[
        &["run", "--rot-deg", "nan"],
        &["run", "--tx", "inf"],
        &["run", "--ty", "-inf"],
        &["run", "--duration", "-5"],
        &["run", "--duration", "0"],
        &["run", "--integrator", "rk4"],
        &["run", "--seed", "-1"],
        &["run", "--scene", "no-such-scene"],
        &["run", "--config", "/no/such/file.toml"],
        &["run", "--bogus"],
        &["run", "--speed", "0"],
        &["run", "--connect", "http://not-a-rerun-url"],
        &["blueprint", "--tab", "0"],
        &["blueprint", "--tab", "99"],
        &["run", "--tab", "99"],
        &["run", "--tab", "one"],
        &["run", "--wheel-radius", "-0.1"],
        &["run", "--wheel-radius-left", "0"],
        &["run", "--half-track", "nan"],
        &["run", "--geometry", "/no/such/geometry.toml"],
        &["blueprint", "--tab", "6"],
        &["run", "--tab", "6"],
    ]);
    let err = stderr(&odolab(&["run", "--half-track", "-1"]));
    assert!(
        err.contains("--half-track") && err.contains("metres > 0"),
        "{err}"
    );
    // The message says what is accepted.
    let err = stderr(&odolab(&["run", "--integrator", "rk4"]));
    assert!(err.contains("euler") && err.contains("exact"), "{err}");
    let err = stderr(&odolab(&["run", "--duration", "-5"]));
    assert!(err.contains("--duration") && err.contains("> 0"), "{err}");
    let err = stderr(&odolab(&["run", "--tab", "99"]));
    assert!(err.contains("--tab") && err.contains("4 Overlay"), "{err}");
}

#[test]
fn a_bad_scene_file_is_named_with_its_key() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(
        &path,
        "[truth]\nhalf_track = nan\n[drive]\nprogram = \"circle\"\n",
    )
    .unwrap();
    let o = odolab(&["run", "--scene", path.to_str().unwrap()]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("bad.toml") && err.contains("truth.half_track"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
}

#[test]
fn help_names_each_flag_with_unit_and_default() {
    let o = odolab(&["run", "--help"]);
    assert!(o.status.success());
    let help = String::from_utf8_lossy(&o.stdout);
    for needle in [
        "--rot-deg <DEG>",
        "[default: 90]",
        "--tx <METRES>",
        "[default: 2]",
        "--ty <METRES>",
        "[default: 3]",
        "--duration <SECONDS>",
        "--integrator",
        "--seed",
        "--summary",
        "--config",
    ] {
        assert!(help.contains(needle), "{needle} missing from:\n{help}");
    }
}

#[test]
fn run_prints_the_summary_and_writes_json_and_config_is_honoured() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("summary.json");
    let cfg = dir.path().join("exp.toml");
    std::fs::write(&cfg, "rot_deg = 0\ntx = 1\nintegrator = \"exact\"\n").unwrap();
    let rrd = dir.path().join("run.rrd");
    let o = odolab(&[
        "run",
        "--save",
        rrd.to_str().unwrap(),
        "--scene",
        "circle",
        "--duration",
        "10",
        "--config",
        cfg.to_str().unwrap(),
        "--ty",
        "-2",
        "--summary",
        json.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("RMS position error") && out.contains("integrator exact"),
        "{out}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["steps"], 200);
    assert!((v["sim_time_s"].as_f64().unwrap() - 10.0).abs() < 1e-9);
    // ROT_DEG 0 from the file: no rotation, so E3 − E2 = (R − I)·t = 0 for t = (1, −2).
    assert!(v["measured_offset_mean"][0].as_f64().unwrap().abs() < 1e-12);
    assert!(v["predicted_offset"][1].as_f64().unwrap().abs() < 1e-12);
    // What produced it: the source, the geometry read, the settings.
    assert_eq!(v["odolab_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(v["source"]["kind"], "builtin");
    assert_eq!(v["source"]["scene"], "circle");
    assert!(v["source"]["seed"].is_u64(), "{v}");
    assert_eq!(v["integrator"], "exact");
    assert_eq!(v["input"], "velocity");
    assert_eq!(
        (&v["initial_rot_deg"], &v["initial_tx"], &v["initial_ty"]),
        (&0.0.into(), &1.0.into(), &(-2.0).into())
    );
    assert_eq!(v["dt_s"], 0.05);
    assert_eq!(v["duration_s"], 10.0);
    assert_eq!(v["geometry"]["dt_s"], 0.05);
    assert!(v["geometry"]["wheel_radius_m"].as_f64().unwrap() > 0.0);
    // The standard metrics: every pose (201 of them, the initial one included); the live
    // series end on the summary's numbers.
    assert_eq!(v["ape_poses"], 201);
    assert_eq!(v["rpe_pairs"], 200);
    for key in [
        "ape_trans_rmse_m",
        "ape_trans_mean_m",
        "ape_trans_median_m",
        "ape_trans_std_m",
        "ape_trans_max_m",
        "ape_yaw_rmse_deg",
        "rpe_trans_rmse_m",
    ] {
        assert!(v[key].as_f64().unwrap() > 0.0, "{key}: {v}");
    }
    let chunks = common::rrd::read(&rrd).recording;
    let last = |entity: &str| {
        common::rrd::by_step::<rerun::components::Scalar>(
            &chunks,
            entity,
            rerun::Scalars::descriptor_scalars().component,
        )
        .last()
        .map(|(_, v)| v[0].0.0)
        .unwrap()
    };
    assert_eq!(last("plots/rpe"), v["rpe_trans_rmse_m"].as_f64().unwrap());
    // The same distance: the final error's hypot and evo's sqrt(x² + y²) may differ in the
    // last bit.
    let final_error = v["final_position_error_m"].as_f64().unwrap();
    assert!((last("plots/ape") - final_error).abs() <= 1e-15 * final_error);
}

#[test]
fn an_output_that_cannot_be_opened_is_bad_input_with_one_line() {
    // No `rerun` binary on PATH (an empty directory), and no viewer on a free port.
    let empty = tempfile::tempdir().unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_odolab"))
        .args(["run", "--spawn", "--duration", "1"])
        .env("PATH", empty.path())
        .output()
        .unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--spawn") && err.contains("pip install rerun-sdk"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    let url = format!("rerun+http://127.0.0.1:{}/proxy", common::free_port());
    let o = odolab(&["run", "--connect", &url, "--duration", "1"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("no Rerun viewer is listening"), "{err}");
}

#[test]
fn the_geometry_odometry_uses_is_printed_and_the_true_one_tracks_better() {
    // The circle scene's robot really has R_l = 0.09748, R_r = 0.09752, L_half = 0.1690 (its
    // `[truth]`), while the simulator reports 0.0975 and 0.1655: odometry given the true
    // geometry drifts less.
    let dir = tempfile::tempdir().unwrap();
    let geometry = dir.path().join("truth.toml");
    std::fs::write(
        &geometry,
        "wheel_radius_left = 0.09748\nwheel_radius_right = 0.09752\n",
    )
    .unwrap();
    let final_error = |extra: &[&str]| {
        let (out, v, _) = common::run_with_summary(dir.path(), "circle", "30", extra);
        (out, v["final_position_error_m"].as_f64().unwrap())
    };
    let (out, nominal) = final_error(&[]);
    assert!(
        out.contains(
            "odometry geometry: R_l = R_r = 0.0975 m, L_half = 0.1655 m, as read from the simulator"
        ),
        "{out}"
    );
    let (out, truth) = final_error(&[
        "--geometry",
        geometry.to_str().unwrap(),
        "--half-track",
        "0.169",
    ]);
    assert!(
        out.contains("R_l = 0.09748 m (--geometry ")
            && out.contains("L_half = 0.169 m (--half-track)")
            && out.contains("geometry read: R = 0.0975 m, L_half = 0.1655 m"),
        "{out}"
    );
    assert!(
        truth < nominal / 3.0,
        "true geometry {truth} m vs nominal {nominal} m"
    );
}

#[test]
fn a_reader_that_goes_away_does_not_stop_the_run_or_its_recording() {
    // `odolab run | head -1`: the report's reader closes the pipe before the summary. The run
    // still ends normally, says nothing of it, and its recording holds every step.
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("run.rrd");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_odolab"))
        .args(["run", "--duration", "5", "--save", rrd.to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{:?}: {err}", o.status);
    assert!(!err.contains("panicked"), "{err}");
    common::rrd::assert_every_step_kept(&rrd, 100);
}
