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
        &["blueprint", "--tab", "6"],
    ]);
    // The message says what is accepted.
    let err = stderr(&odolab(&["run", "--integrator", "rk4"]));
    assert!(err.contains("euler") && err.contains("exact"), "{err}");
    let err = stderr(&odolab(&["run", "--duration", "-5"]));
    assert!(err.contains("--duration") && err.contains("> 0"), "{err}");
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
