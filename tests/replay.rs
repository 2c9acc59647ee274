//! `odolab replay RUN.rrd`: a recording's measurements through the estimator again. With the
//! settings unchanged the replay's recording holds the very same values, bit for bit; with
//! others, the effect of the change alone.

mod common;

use common::{assert_bad_input, odolab, rrd, stderr};
use std::path::Path;

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn a_replay_with_unchanged_settings_reproduces_every_value() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.rrd"), dir.path().join("b.rrd"));
    let (ja, jb) = (dir.path().join("a.json"), dir.path().join("b.json"));
    let o = odolab(&[
        "run",
        "--scene",
        "figure8",
        "--duration",
        "15",
        "--integrator",
        "rk2",
        "--input",
        "encoder",
        "--rot-deg",
        "45",
        "--wheel-radius",
        "0.1",
        "--noise-k-left",
        "2e-6",
        "--noise-k-right",
        "3e-6",
        "--save",
        a.to_str().unwrap(),
        "--summary",
        ja.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = odolab(&[
        "replay",
        a.to_str().unwrap(),
        "--save",
        b.to_str().unwrap(),
        "--summary",
        jb.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (sa, sb) = (rrd::scalar_bits(&a), rrd::scalar_bits(&b));
    for ((entity, rows_a), (_, rows_b)) in sa.iter().zip(&sb) {
        // Every step, but the run's state: logged when it changes (here only at the start).
        let rows = if entity == odolab::viz::paths::RAW_RUN {
            1
        } else {
            301
        };
        assert_eq!(rows_a.len(), rows, "{entity}");
        assert!(rows_a == rows_b, "{entity} differs");
    }
    // The summaries too, but for the source (now the recording).
    let (mut va, mut vb) = (json(&ja), json(&jb));
    assert_eq!(vb["source"]["kind"], "replay");
    assert_eq!(vb["integrator"], "rk2");
    assert_eq!(vb["odometry_geometry"]["wheel_radius_left_m"], 0.1);
    va.as_object_mut().unwrap().remove("source");
    vb.as_object_mut().unwrap().remove("source");
    assert_eq!(va, vb);
}

#[test]
fn a_replay_with_another_setting_shows_its_effect_alone() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.rrd");
    let o = odolab(&[
        "run",
        "--scene",
        "circle",
        "--duration",
        "20",
        "--save",
        a.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let replay = |extra: &[&str]| {
        let json = dir.path().join(format!("r{}.json", extra.len()));
        let mut args = vec!["replay", a.to_str().unwrap(), "--save"];
        let out = dir.path().join("r.rrd");
        args.push(out.to_str().unwrap());
        args.extend(["--summary", json.to_str().unwrap()]);
        args.extend(extra);
        let o = odolab(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        json
    };
    let same = json(&replay(&[]));
    let wrong = json(&replay(&["--wheel-radius", "0.1"]));
    // The same ground truth and path; a 2.6 % too large radius: odometry runs 2.6 % long.
    assert_eq!(same["distance_m"], wrong["distance_m"]);
    let ape = |v: &serde_json::Value| v["ape_trans_rmse_m"].as_f64().unwrap();
    assert!(ape(&wrong) > 2.0 * ape(&same), "{same} vs {wrong}");
    let exact = json(&replay(&[
        "--integrator",
        "exact",
        "--tx",
        "0",
        "--ty",
        "0",
    ]));
    assert_eq!(exact["integrator"], "exact");
    assert_eq!(exact["initial_tx"], 0.0);
    // Without a translation, E3 − E2 = (R − I)·0 = 0.
    assert_eq!(exact["predicted_offset"], serde_json::json!([0.0, 0.0]));
}

#[test]
fn a_replay_refuses_a_simulators_settings_and_bad_recordings() {
    let dir = tempfile::tempdir().unwrap();
    let text = dir.path().join("notes.rrd");
    std::fs::write(&text, "not a recording").unwrap();
    let layout = Path::new(env!("CARGO_MANIFEST_DIR")).join("blueprints/four_windows.rbl");
    let cfg = dir.path().join("sim.toml");
    std::fs::write(&cfg, "scene = \"arena\"\n").unwrap();
    assert_bad_input(&[
        &[
            "replay",
            text.to_str().unwrap(),
            "--config",
            cfg.to_str().unwrap(),
        ],
        &["replay", text.to_str().unwrap(), "--scene", "arena"],
        &["replay", text.to_str().unwrap(), "--sim", "coppelia"],
        &["replay", text.to_str().unwrap()],
        &["replay", layout.to_str().unwrap()],
    ]);
}

#[test]
fn compare_integrates_the_same_measurements_six_ways() {
    let dir = tempfile::tempdir().unwrap();
    let (a, ja, jb) = (
        dir.path().join("a.rrd"),
        dir.path().join("a.json"),
        dir.path().join("b.json"),
    );
    let o = odolab(&[
        "run",
        "--scene",
        "square-cw",
        "--duration",
        "20",
        "--compare",
        "--save",
        a.to_str().unwrap(),
        "--summary",
        ja.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("exact encoder"));
    let o = odolab(&[
        "replay",
        a.to_str().unwrap(),
        "--compare",
        "--save",
        dir.path().join("b.rrd").to_str().unwrap(),
        "--summary",
        jb.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (va, vb) = (json(&ja), json(&jb));
    let rows = va["compare"].as_array().unwrap();
    let names: Vec<String> = rows
        .iter()
        .map(|r| format!("{} {}", r["integrator"], r["input"]))
        .collect();
    assert_eq!(names.len(), 6, "{names:?}");
    // The run's own estimator (euler, velocity) is one of the six: the very same numbers.
    assert_eq!(
        (&rows[0]["integrator"], &rows[0]["input"]),
        (&"euler".into(), &"velocity".into())
    );
    for key in [
        "ape_trans_rmse_m",
        "ape_yaw_max_deg",
        "rpe_trans_rmse_m",
        "rpe_1m_rot_mean_deg",
    ] {
        assert_eq!(rows[0][key], va[key], "{key}");
    }
    // Every variant integrates the same ω·Δt (velocity) or Δθ (encoder) for the heading.
    assert_eq!(rows[0]["ape_yaw_rmse_deg"], rows[2]["ape_yaw_rmse_deg"]);
    assert_ne!(rows[0]["ape_trans_rmse_m"], rows[2]["ape_trans_rmse_m"]);
    // The replay compares the same way.
    assert_eq!(va["compare"], vb["compare"]);
    // In the recording: every variant's path and APE at every step, and a Compare tab.
    let contents = rrd::read(&a);
    let rows = rrd::rows_per_entity(&contents.recording);
    for v in ["euler_velocity", "exact_encoder"] {
        assert_eq!(
            rows.get(&format!("/world/compare/{v}/path")),
            Some(&401),
            "{rows:?}"
        );
        assert_eq!(
            rows.get(&format!("/plots/compare/{v}")),
            Some(&401),
            "{rows:?}"
        );
    }
    let layout = rrd::canonical(&contents.blueprint).join("\n");
    assert!(layout.contains("Compare"), "no Compare tab");
    assert!(
        layout.contains("world/compare"),
        "no view of the variants' paths"
    );
}

/// A recording of odolab before the leaner format 2 (ω_l, ω_r among eight raw scalars, the
/// run's state at every step) reads as the same run as its format 2 twin.
#[test]
fn a_format_1_recording_reads_as_the_same_run() {
    use odolab::recording::read_raw_run;
    use odolab::viz::paths;
    let dir = tempfile::tempdir().unwrap();
    let (new, old) = (dir.path().join("new.rrd"), dir.path().join("old.rrd"));
    let o = odolab(&[
        "run",
        "--scene",
        "circle",
        "--duration",
        "5",
        "--rot-deg",
        "30",
        "--save",
        new.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let run = read_raw_run(&new).unwrap();
    assert_eq!((run.steps.len(), run.cut_short.as_deref()), (101, None));
    // The same run written as format 1 was.
    let rec = rerun::RecordingStreamBuilder::new(paths::APP_ID)
        .save(&old)
        .unwrap();
    let (g, w) = (run.geometry, run.wheels);
    rec.log_static(
        paths::RAW_GEOMETRY,
        &rerun::Scalars::new([
            w.wheel_radius_left,
            w.wheel_radius_right,
            w.half_track,
            g.wheel_radius,
            g.half_track,
            g.dt,
        ]),
    )
    .unwrap();
    let settings = serde_json::json!({
        "format": 1,
        "odolab_version": run.odolab_version,
        "integrator": run.integrator.name(),
        "input": run.input.name(),
        "source": run.source,
        "noise": run.noise,
    });
    rec.log_static(
        paths::RAW_SETTINGS,
        &rerun::TextDocument::new(settings.to_string()),
    )
    .unwrap();
    rec.log_static(
        paths::EXPERIMENT_SUMMARY,
        &rerun::TextDocument::new("the summary"),
    )
    .unwrap();
    for s in &run.steps {
        rec.set_duration_secs(paths::TIMELINE_SIM_TIME, s.sample.t);
        rec.set_time_sequence(paths::TIMELINE_STEP, s.step as i64);
        let m = s.sample;
        rec.log(
            paths::RAW_SAMPLE,
            &rerun::Scalars::new([
                m.t,
                m.omega_l,
                m.omega_r,
                m.angle_l,
                m.angle_r,
                m.gt_world.x,
                m.gt_world.y,
                m.gt_world.yaw,
            ]),
        )
        .unwrap();
        let p = s.params;
        rec.log(
            paths::RAW_RUN,
            &rerun::Scalars::new([s.segment as f64, p.rot_deg, p.tx, p.ty]),
        )
        .unwrap();
    }
    rec.flush_blocking().unwrap();
    drop(rec);
    let again = read_raw_run(&old).unwrap();
    assert_eq!(again, run);
    assert_eq!(run.steps[100].params.rot_deg, 30.0);
}
