//! The markdown text logged under `experiment/`: what this run is, the matrices with numbers,
//! and why E3 − E2 is constant. Pure string building.

use crate::estimator::EstimatorConfig;
use crate::sim::Geometry;
use glam::DMat4;

/// What the document needs to know about the run.
#[derive(Debug, Clone)]
pub struct RunDescription {
    /// The source, e.g. "built-in P3DX simulator, scene `arena` (drive: braitenberg, seed 1)".
    pub source: String,
    pub geometry: Geometry,
    /// What odometry uses and where each value comes from (`GeometryChoice::describe`).
    pub odometry_geometry: String,
    /// The estimator's settings, the experiment's transforms (and their parameters) included.
    pub estimator: EstimatorConfig,
    /// `--compare`: every integrator × input is shown too.
    pub compare: bool,
    /// `check`/`watch`: a student's estimate is shown too (the Check tab).
    pub check: bool,
}

/// The rows of a 4×4 matrix as printed in a textbook.
fn rows(m: &DMat4) -> [String; 4] {
    [0, 1, 2, 3].map(|r| {
        let row = m.row(r);
        format!(
            "[ {:>7.3} {:>7.3} {:>7.3} {:>7.3} ]",
            clean(row.x),
            clean(row.y),
            clean(row.z),
            clean(row.w)
        )
    })
}

/// Two matrices side by side, each under its name: half the height of one below the other, so
/// the four fit tab 4's text view at 1600×1000 without scrolling.
fn pair(a: (&str, &DMat4), b: (&str, &DMat4)) -> String {
    let (ra, rb) = (rows(a.1), rows(b.1));
    let width = ra[0].chars().count();
    let mut out = format!("{:<width$}   {}\n", a.0, b.0);
    for (x, y) in ra.iter().zip(&rb) {
        out.push_str(&format!("{x}   {y}\n"));
    }
    out
}

/// Shows −0.000 (and 6e-17 from cos 90°) as 0.
fn clean(v: f64) -> f64 {
    if v.abs() < 5e-13 { 0.0 } else { v }
}

/// The experiment description.
pub fn describe(run: &RunDescription) -> String {
    let ex = &run.estimator.experiments;
    let rt = ex.rotated_t();
    let off = ex.predicted_offset();
    let g = &run.geometry;
    format!(
        "**odolab** — odometry vs ground truth, and why order matters. \
         **Source:** {source}. \
         **Geometry read:** wheel radius R = {r} m, half-track L_half = {l} m, \
         step dt = {dt} s.\n\n\
         **Odometry geometry:** {used}. \
         **Odometry:** integrator `{integ}`, input `{input}`: v = (R_r·ω_r + R_l·ω_l)/2, \
         ω = (R_r·ω_r − R_l·ω_l)/(2·L_half), integrated with each step's own Δt; ground truth in \
         the robot's initial frame {{0}}, so both start at (0, 0, 0). **Uncertainty:** each \
         wheel's travel Δs has variance k·|Δs| (k_l = {k_l:e} m, k_r = {k_r:e} m) through the \
         step's Jacobians: the blue ellipses are ODO's 1σ and 3σ (faint ones every 2 m), the thin \
         lines around ODO's yaw its ±3σ.\n\n\
         **The transforms** (ROT_DEG = {rot}°, TX = {tx} m, TY = {ty} m), on every odometry \
         point p = [x y 0 1]^T: **E1 = R·p** rotates the path about the origin; \
         **E2 = T·R·p** rotates, then translates by t = (TX, TY); **E3 = R·T·p** translates, \
         then rotates: the translation is rotated too.\n\n\
         ```\n{m1}\n{m2}```\n\n\
         **Why E3 − E2 is constant:** R·T·p − T·R·p = (R·p + R·t) − (R·p + t) = **(R − I)·t**: \
         the p terms cancel, so every point is shifted by the same vector. Here \
         R·t = ({rtx:.4}, {rty:.4}) and **(R − I)·t = ({ox:.4}, {oy:.4}) m**, zero only if \
         t = 0 or R = I: the two flat lines of *3 Experiments*, the teal arrow from E2 to E3 \
         in the overlay.\n",
        source = run.source,
        r = g.wheel_radius,
        l = g.half_track,
        dt = g.dt,
        used = run.odometry_geometry,
        k_l = run.estimator.noise.k_l,
        k_r = run.estimator.noise.k_r,
        integ = run.estimator.integrator.name(),
        input = run.estimator.input.name(),
        rot = ex.params.rot_deg,
        tx = ex.params.tx,
        ty = ex.params.ty,
        m1 = pair(("R = Rz(ROT_DEG) =", &ex.r), ("T = T(TX, TY, 0) =", &ex.t)),
        m2 = pair(("T·R (E2) =", &ex.tr), ("R·T (E3) =", &ex.rt)),
        rtx = clean(rt.x),
        rty = clean(rt.y),
        ox = clean(off.x),
        oy = clean(off.y),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::Experiments;
    use crate::odometry::{InputMode, Integrator};

    #[test]
    fn the_document_carries_the_numbers() {
        let run = RunDescription {
            source: "test".into(),
            geometry: Geometry {
                wheel_radius: 0.0975,
                half_track: 0.1655,
                dt: 0.05,
            },
            odometry_geometry: "R_l = 0.0974 m (--wheel-radius-left)".into(),
            estimator: EstimatorConfig {
                wheels: crate::odometry::WheelGeometry::symmetric(0.0975, 0.1655),
                noise: crate::uncertainty::WheelNoise::default(),
                integrator: Integrator::Euler,
                input: InputMode::Velocity,
                experiments: Experiments::new(90.0, 2.0, 3.0),
            },
            compare: false,
            check: false,
        };
        let doc = describe(&run);
        for needle in [
            "R = 0.0975 m",
            "L_half = 0.1655 m",
            "dt = 0.05 s",
            "k_l = 1e-5 m, k_r = 1e-5 m",
            "**Odometry geometry:** R_l = 0.0974 m (--wheel-radius-left).",
            "(R − I)·t = (-5.0000, -1.0000) m",
            "R·t = (-3.0000, 2.0000)",
            // Rz(90°) first row: [0 −1 0 0] next to T's [1 0 0 2]; T·R's first row
            // [0 −1 0 2] next to R·T's, whose last column is R·t = (−3, 2).
            "[   0.000  -1.000   0.000   0.000 ]   [   1.000   0.000   0.000   2.000 ]",
            "[   0.000  -1.000   0.000   2.000 ]   [   0.000  -1.000   0.000  -3.000 ]",
            "T·R (E2) =",
        ] {
            assert!(doc.contains(needle), "{needle} missing from\n{doc}");
        }
    }
}
