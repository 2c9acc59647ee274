//! Odometry's covariance end to end: the consistency figures in the summary, and the ellipses
//! and the yaw band in the recording.

mod common;

use common::rrd;
use odolab::viz::paths;
use odolab::viz::uncertainty::{ELLIPSE, ELLIPSE_EVERY, TRAIL};
use rerun::components::{LineStrip2D, Scalar, TransformMat3x3, Translation3D};
use rerun::{LineStrips2D, Scalars, Transform3D};

fn run(dir: &std::path::Path, extra: &[&str]) -> (serde_json::Value, std::path::PathBuf) {
    let (_, v, rrd) = common::run_with_summary(dir, "circle", "20", extra);
    (v, rrd)
}

#[test]
fn nees_is_inversely_proportional_to_k_and_the_summary_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let (a, _) = run(dir.path(), &["--noise-k", "1e-5"]);
    let (b, _) = run(dir.path(), &["--noise-k", "4e-5"]);
    let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k}: {v}"));
    // The covariance starts at zero and is linear in k: 4× k, a quarter of the NEES, and the
    // same k for a consistent NEES of 2.
    assert!((f(&a, "nees_mean") / f(&b, "nees_mean") - 4.0).abs() < 1e-6);
    assert!((f(&a, "k_for_consistent_nees") / f(&b, "k_for_consistent_nees") - 1.0).abs() < 1e-6);
    // Every step but the first: after one step from the exact start only the along-track
    // variance exists (the lateral one needs a heading variance first), so the position
    // covariance is singular there and the step is not counted.
    assert_eq!(a["consistency_steps"], 399);
    let (inside_a, inside_b) = (
        f(&a, "fraction_within_3sigma"),
        f(&b, "fraction_within_3sigma"),
    );
    assert!((0.0..=1.0).contains(&inside_a) && inside_b >= inside_a);
    // With the k it says would be consistent, the NEES is 2.
    let k = format!("{:e}", f(&a, "k_for_consistent_nees"));
    let (c, _) = run(dir.path(), &["--noise-k", &k]);
    assert!((f(&c, "nees_mean") - 2.0).abs() < 1e-6, "{c}");
}

#[test]
fn the_recording_carries_the_ellipses_and_the_yaw_band() {
    let dir = tempfile::tempdir().unwrap();
    let (_, path) = run(dir.path(), &[]);
    let contents = rrd::read(&path);
    let c = &contents.recording;
    let scalars = Scalars::descriptor_scalars().component;
    // The band is the continuous yaw plot's third and fourth series, around its first (ODO's),
    // not around the wrapped yaw.
    let yaw = rrd::by_step::<Scalar>(c, paths::YAW_UNWRAPPED, scalars);
    assert_eq!(yaw.len(), 401);
    for (step, y) in &yaw {
        // ODO yaw ± 3σ: symmetric around the ODO yaw, zero width at the start only.
        let (mid, hi, lo) = (y[0].0.0, y[2].0.0, y[3].0.0);
        assert!((hi + lo - 2.0 * mid).abs() < 1e-9, "step {step}");
        assert!(if *step == 0 { hi == lo } else { hi > lo }, "step {step}");
    }
    // The current ellipses: the unit circle and its triple (static), placed every
    // ELLIPSE_EVERY steps by a transform at ODO's position.
    let strips = LineStrips2D::descriptor_strips().component;
    let shapes = rrd::static_value::<LineStrip2D>(c, ELLIPSE, strips).expect("static shapes");
    assert_eq!(shapes.len(), 2);
    for (p1, p3) in shapes[0].0.iter().zip(&shapes[1].0) {
        assert!((p1.x().hypot(p1.y()) - 1.0).abs() < 1e-6, "{p1:?}");
        assert!((p3.x() - 3.0 * p1.x()).abs() < 1e-6 && (p3.y() - 3.0 * p1.y()).abs() < 1e-6);
    }
    let translations =
        rrd::by_step::<Translation3D>(c, ELLIPSE, Transform3D::descriptor_translation().component);
    let matrices =
        rrd::by_step::<TransformMat3x3>(c, ELLIPSE, Transform3D::descriptor_mat3x3().component);
    let ellipse_steps: Vec<u64> = translations.iter().map(|(s, _)| *s as u64).collect();
    assert_eq!(
        ellipse_steps,
        (0..=400)
            .step_by(ELLIPSE_EVERY as usize)
            .collect::<Vec<_>>()
    );
    let odo = |entity: &str, step: i64| {
        let rows = rrd::by_step::<Scalar>(c, entity, scalars);
        rows[step as usize].1[0].0.0
    };
    let mut traces = Vec::new();
    for ((step, t), (_, m)) in translations.iter().zip(&matrices) {
        let (t, m) = (t[0].0.0, m[0].0.0);
        assert!(
            (f64::from(t[0]) - odo(paths::X_ODO, *step)).abs() < 1e-5,
            "step {step}"
        );
        assert!(
            (f64::from(t[1]) - odo(paths::Y_ODO, *step)).abs() < 1e-5,
            "step {step}"
        );
        // Column-major: the semi-axes are the first two columns, perpendicular, in the plane,
        // the major one first; z is kept.
        let (major, minor) = ([m[0], m[1]], [m[3], m[4]]);
        assert_eq!((m[2], m[5], m[6], m[7], m[8]), (0.0, 0.0, 0.0, 0.0, 1.0));
        let dot = major[0] * minor[0] + major[1] * minor[1];
        let (a, b) = (major[0].hypot(major[1]), minor[0].hypot(minor[1]));
        assert!(dot.abs() <= 1e-6 * a * a.max(b), "step {step}: {m:?}");
        assert!(a >= b && b > 0.0, "step {step}: {m:?}");
        traces.push(a * a + b * b);
    }
    // σ grows along the path: the last ellipse is far larger than the first that moved.
    assert!(traces.last().unwrap() > &(100.0 * traces[1]), "{traces:?}");
    // 20 s at 0.195 m/s: 3.9 m of path, one trail ellipse left at 2 m: the 3σ ellipse there,
    // the current 3σ one's shape at ODO's position then.
    let trail = rrd::by_step::<LineStrip2D>(c, TRAIL, strips);
    assert_eq!(
        trail.len(),
        1,
        "{:?}",
        trail.iter().map(|t| t.0).collect::<Vec<_>>()
    );
    let (step, strip) = &trail[0];
    assert_eq!(strip.len(), 1);
    let (x, y) = (odo(paths::X_ODO, *step), odo(paths::Y_ODO, *step));
    let n = (strip[0].0.len() - 1) as f64;
    let centre = strip[0].0[..strip[0].0.len() - 1]
        .iter()
        .fold([0.0, 0.0], |a, p| {
            [a[0] + f64::from(p.x()) / n, a[1] + f64::from(p.y()) / n]
        });
    assert!(
        (centre[0] - x).abs() < 1e-5 && (centre[1] - y).abs() < 1e-5,
        "{centre:?}"
    );
    // Between the current ellipses before and after it, in size.
    let size = |s: &LineStrip2D| {
        s.0.iter()
            .map(|p| (f64::from(p.x()) - x).hypot(f64::from(p.y()) - y))
            .fold(0.0, f64::max)
    };
    let k = translations.iter().position(|(s, _)| s > step).unwrap();
    let semi_major = |i: usize| {
        let m = matrices[i].1[0].0.0;
        3.0 * f64::from(m[0].hypot(m[1]))
    };
    assert!(semi_major(k - 1) <= size(&strip[0]) && size(&strip[0]) <= semi_major(k));
}
