//! Exports as a student uses them: `odolab run --export DIR` and `odolab export RUN.rrd`, read
//! back as plain text and compared with the values the recording itself holds; bad recordings.

mod common;

use common::{assert_bad_input, odolab, rrd, stderr};
use odolab::viz::paths;
use std::collections::BTreeMap;
use std::path::Path;

/// The columns of a CSV file by header name.
fn csv(path: &Path) -> BTreeMap<String, Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let mut cols: BTreeMap<String, Vec<f64>> =
        header.iter().map(|h| (h.clone(), Vec::new())).collect();
    for line in lines {
        let values: Vec<&str> = line.split(',').collect();
        assert_eq!(values.len(), header.len(), "{line}");
        for (h, v) in header.iter().zip(values) {
            cols.get_mut(h)
                .unwrap()
                .push(v.parse().expect("a plain number"));
        }
    }
    cols
}

/// The rows of a TUM file: t x y z qx qy qz qw.
fn tum(path: &Path) -> Vec<[f64; 8]> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| {
            let v: Vec<f64> = l.split(' ').map(|x| x.parse().unwrap()).collect();
            v.try_into().expect("eight columns")
        })
        .collect()
}

/// One scalar series of a recording, by step.
fn series(chunks: &[rerun::log::Chunk], entity: &str) -> Vec<f64> {
    rrd::by_step::<rerun::components::Scalar>(
        chunks,
        entity,
        rerun::Scalars::descriptor_scalars().component,
    )
    .into_iter()
    .map(|(_, v)| v[0].0.0)
    .collect()
}

#[test]
fn exports_hold_the_recordings_values_and_export_repeats_run_export() {
    let dir = tempfile::tempdir().unwrap();
    let rrd_path = dir.path().join("run.rrd");
    let (live, later) = (dir.path().join("live"), dir.path().join("later"));
    let o = odolab(&[
        "run",
        "--scene",
        "figure8",
        "--duration",
        "20",
        "--rot-deg",
        "30",
        "--save",
        rrd_path.to_str().unwrap(),
        "--export",
        live.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = odolab(&[
        "export",
        rrd_path.to_str().unwrap(),
        "--format",
        "tum,csv,kitti",
        "--out",
        later.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("the initial state and 400 steps"), "{out}");
    // The recording computed again gives byte for byte what the run wrote.
    for f in [
        "gt.tum",
        "odo.tum",
        "e1.tum",
        "e2.tum",
        "e3.tum",
        "steps.csv",
    ] {
        assert_eq!(
            std::fs::read(live.join(f)).unwrap(),
            std::fs::read(later.join(f)).unwrap(),
            "{f}"
        );
    }
    // Every CSV value is the recording's own (the plots are logged in f64; yaw in degrees).
    let chunks = rrd::read(&rrd_path).recording;
    let c = csv(&later.join("steps.csv"));
    assert_eq!(c["step"].len(), 401);
    for (column, entity, degrees) in [
        ("odo_x_m", paths::X_ODO, false),
        ("gt_y_m", paths::Y_GT, false),
        ("odo_yaw_rad", paths::YAW_ODO, true),
        ("err_yaw_rad", paths::ERROR_YAW, true),
        ("omega_r_rad_s", paths::WHEEL_RIGHT, false),
        ("ape_trans_m", paths::APE_NOW, false),
    ] {
        let exported: Vec<f64> = c[column]
            .iter()
            .map(|&v| if degrees { v.to_degrees() } else { v })
            .collect();
        assert_eq!(exported, series(&chunks, entity), "{column}");
    }
    // E1 = R·p with ROT_DEG 30.
    let (s, co) = 30f64.to_radians().sin_cos();
    for i in [0, 200, 400] {
        let (x, y) = (c["odo_x_m"][i], c["odo_y_m"][i]);
        assert!((c["e1_x_m"][i] - (co * x - s * y)).abs() < 1e-12);
        assert!((c["e1_y_m"][i] - (s * x + co * y)).abs() < 1e-12);
    }
    // TUM: t, x, y as in the table, z = 0, the yaw as a unit quaternion about z.
    let odo = tum(&later.join("odo.tum"));
    assert_eq!(odo.len(), 401);
    for (i, row) in odo.iter().enumerate() {
        assert_eq!(
            (row[0], row[1], row[2]),
            (c["t_s"][i], c["odo_x_m"][i], c["odo_y_m"][i])
        );
        assert_eq!((row[3], row[4], row[5]), (0.0, 0.0, 0.0));
        let yaw = 2.0 * row[6].atan2(row[7]);
        let d = odolab::frames::wrap_pi(yaw - c["odo_yaw_rad"][i]);
        assert!(
            d.abs() < 1e-14,
            "step {i}: {yaw} vs {}",
            c["odo_yaw_rad"][i]
        );
    }
    // KITTI: [R | t] rows, the same translation.
    let kitti = std::fs::read_to_string(later.join("gt.txt")).unwrap();
    let last: Vec<f64> = kitti
        .lines()
        .last()
        .unwrap()
        .split(' ')
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(last.len(), 12);
    assert_eq!((last[3], last[7]), (c["gt_x_m"][400], c["gt_y_m"][400]));
    assert_eq!(
        std::fs::read_to_string(later.join("times.txt"))
            .unwrap()
            .lines()
            .count(),
        401
    );
}

#[test]
fn a_recording_cut_short_exports_what_it_holds() {
    let dir = tempfile::tempdir().unwrap();
    let rrd_path = dir.path().join("run.rrd");
    let o = odolab(&[
        "run",
        "--duration",
        "30",
        "--file-chunk-steps",
        "50",
        "--save",
        rrd_path.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // As after a crash: the file stops in the middle of a message, without its footer.
    let bytes = std::fs::read(&rrd_path).unwrap();
    let cut = dir.path().join("cut.rrd");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let out_dir = dir.path().join("out");
    let o = odolab(&[
        "export",
        cut.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    let steps: u64 = out
        .rsplit("the initial state and ")
        .next()
        .and_then(|rest| rest.split(' ').next()?.parse().ok())
        .expect("a step count");
    assert!(out.contains("ends early"), "{out}");
    assert!(steps > 0 && steps < 600, "{out}");
    let c = csv(&out_dir.join("steps.csv"));
    assert_eq!(c["step"].len() as u64, steps + 1);
    assert_eq!(c["step"].last().copied(), Some(steps as f64));
}

#[test]
fn recordings_that_are_not_odolabs_are_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let text = dir.path().join("notes.rrd");
    std::fs::write(&text, "this is not a recording\n").unwrap();
    let empty = dir.path().join("empty.rrd");
    std::fs::write(&empty, "").unwrap();
    // A layout file: a Rerun file of odolab's, but without a recording in it.
    let layout = Path::new(env!("CARGO_MANIFEST_DIR")).join("blueprints/four_windows.rbl");
    // The layout file as if written by Rerun 0.9 (the header's version bytes).
    let mut old = std::fs::read(&layout).unwrap();
    assert_eq!(&old[..4], b"RRF2");
    old[4..7].copy_from_slice(&[0, 9, 0]);
    let old_version = dir.path().join("old.rrd");
    std::fs::write(&old_version, old).unwrap();
    let out = dir.path().join("out");
    let out = out.to_str().unwrap();
    assert_bad_input(&[
        &["export", old_version.to_str().unwrap(), "--out", out],
        &["export", text.to_str().unwrap(), "--out", out],
        &["export", empty.to_str().unwrap(), "--out", out],
        &["export", layout.to_str().unwrap(), "--out", out],
        &["export", "/nonexistent/run.rrd", "--out", out],
        &[
            "export",
            text.to_str().unwrap(),
            "--out",
            out,
            "--format",
            "xml",
        ],
    ]);
    let o = odolab(&["export", layout.to_str().unwrap(), "--out", out]);
    assert!(stderr(&o).contains("no recording store"), "{}", stderr(&o));
    let o = odolab(&["export", text.to_str().unwrap(), "--out", out]);
    assert!(
        stderr(&o).contains("is not a Rerun 0.36.3 recording"),
        "{}",
        stderr(&o)
    );
}
