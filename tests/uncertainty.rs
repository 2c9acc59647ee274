//! Odometry's covariance end to end: the consistency figures in the summary, and the ellipses
//! and the yaw band in the recording.

mod common;

use common::rrd;
use odolab::viz::paths;
use odolab::viz::uncertainty::{ELLIPSE, ELLIPSE_EVERY, TRAIL, YAW_BAND};
use rerun::components::{LineStrip2D, Scalar};
use rerun::{LineStrips2D, Scalars};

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
    let scalars = Scalars::descriptor_scalars().component;
    let band = rrd::by_step::<Scalar>(&contents.recording, YAW_BAND, scalars);
    // Around the continuous yaw (ODO's is the first of the two), not the wrapped one.
    let yaw = rrd::by_step::<Scalar>(&contents.recording, paths::YAW_UNWRAPPED, scalars);
    assert_eq!(band.len(), 401);
    assert_eq!(band.len(), yaw.len());
    for ((step, b), (_, y)) in band.iter().zip(&yaw) {
        // ODO yaw ± 3σ: symmetric around the ODO yaw, zero width at the start only.
        let (hi, lo, mid) = (b[0].0.0, b[1].0.0, y[0].0.0);
        assert!((hi + lo - 2.0 * mid).abs() < 1e-9, "step {step}");
        assert!(if *step == 0 { hi == lo } else { hi > lo }, "step {step}");
    }
    let strips = LineStrips2D::descriptor_strips().component;
    let ellipses = rrd::by_step::<LineStrip2D>(&contents.recording, ELLIPSE, strips);
    assert_eq!(
        ellipses.iter().map(|(s, _)| *s as u64).collect::<Vec<_>>(),
        (0..=400)
            .step_by(ELLIPSE_EVERY as usize)
            .collect::<Vec<_>>()
    );
    // The 3σ ellipse is the 1σ one scaled by 3 about the same centre.
    let (_, last) = ellipses.last().unwrap();
    let centre = |s: &LineStrip2D| {
        let n = (s.0.len() - 1) as f32;
        s.0[..s.0.len() - 1]
            .iter()
            .fold([0.0f32; 2], |a, p| [a[0] + p.x() / n, a[1] + p.y() / n])
    };
    let (c1, c3) = (centre(&last[0]), centre(&last[1]));
    for (p1, p3) in last[0].0.iter().zip(&last[1].0) {
        let (d1, d3) = (
            [p1.x() - c1[0], p1.y() - c1[1]],
            [p3.x() - c3[0], p3.y() - c3[1]],
        );
        assert!((d3[0] - 3.0 * d1[0]).abs() < 1e-4 && (d3[1] - 3.0 * d1[1]).abs() < 1e-4);
    }
    // 20 s at 0.195 m/s: 3.9 m of path, one trail ellipse left at 2 m.
    let trail = rrd::by_step::<LineStrip2D>(&contents.recording, TRAIL, strips);
    assert_eq!(
        trail.len(),
        1,
        "{:?}",
        trail.iter().map(|t| t.0).collect::<Vec<_>>()
    );
    assert_eq!(trail[0].1.len(), 1);
}
