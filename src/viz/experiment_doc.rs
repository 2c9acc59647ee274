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
}

/// A 4×4 matrix as a markdown code block, rows as printed in a textbook.
fn matrix(name: &str, m: &DMat4) -> String {
    let rows = (0..4)
        .map(|r| {
            let row = m.row(r);
            format!(
                "  [ {:>7.3} {:>7.3} {:>7.3} {:>7.3} ]",
                clean(row.x),
                clean(row.y),
                clean(row.z),
                clean(row.w)
            )
        })
        .collect::<Vec<_>>()
        .join("\n");
    format!("{name} =\n{rows}")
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
        "# odolab — odometry vs ground truth, and why order matters\n\n\
         **Source:** {source}\n\n\
         **Geometry read from the simulator:** wheel radius R = {r} m, half-track L_half = {l} m, \
         step dt = {dt} s.\n\n\
         **Geometry odometry uses:** {used}.\n\n\
         **Odometry:** integrator `{integ}`, input `{input}`: v = (R_r·ω_r + R_l·ω_l)/2, \
         ω = (R_r·ω_r − R_l·ω_l)/(2·L_half), integrated with each step's own Δt. \
         Ground truth is expressed in the robot's initial frame, so both start at (0, 0, 0).\n\n\
         **Uncertainty:** each wheel's travel Δs has variance k·|Δs| (k_l = {k_l:e} m, \
         k_r = {k_r:e} m), propagated through the integration step's Jacobians: the blue \
         ellipses are ODO's 1σ and 3σ position uncertainty (faint ones every 2 m along the \
         path), the thin lines around ODO's yaw its ±3σ.\n\n\
         ## The transforms (ROT_DEG = {rot}°, TX = {tx} m, TY = {ty} m)\n\n\
         Applied to every odometry point p = [x y 0 1]^T:\n\n\
         - **E1 = R·p** — rotate the path about the origin by ROT_DEG.\n\
         - **E2 = T·R·p** — rotate, then translate by t = (TX, TY).\n\
         - **E3 = R·T·p** — translate, then rotate: the translation is rotated too.\n\n\
         ```\n{mr}\n\n{mt}\n\n{mtr}\n\n{mrt}\n```\n\n\
         ## Why E3 − E2 is constant\n\n\
         E3 − E2 = R·T·p − T·R·p = (R·p + R·t) − (R·p + t) = **(R − I)·t**: the p terms cancel, \
         so every point of the path is shifted by the same vector. Here R·t = ({rtx:.4}, {rty:.4}) \
         and **(R − I)·t = ({ox:.4}, {oy:.4}) m**, zero only if t = 0 or R = I. \
         The window *3 Experiments* plots the measured E3 − E2 at every step: two flat lines; \
         in *4 Overlay* the teal arrow from the current E2 pose to the current E3 pose is that \
         vector, the same length and direction all run long.\n",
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
        mr = matrix("R = Rz(ROT_DEG)", &ex.r),
        mt = matrix("T = T(TX, TY, 0)", &ex.t),
        mtr = matrix("T·R (E2)", &ex.tr),
        mrt = matrix("R·T (E3)", &ex.rt),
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
        };
        let doc = describe(&run);
        for needle in [
            "R = 0.0975 m",
            "L_half = 0.1655 m",
            "dt = 0.05 s",
            "k_l = 1e-5 m, k_r = 1e-5 m",
            "**Geometry odometry uses:** R_l = 0.0974 m (--wheel-radius-left).",
            "(R − I)·t = (-5.0000, -1.0000) m",
            "R·t = (-3.0000, 2.0000)",
            // Rz(90°) first row: [0 −1 0 0]; R·T's last column: R·t = (−3, 2).
            "[   0.000  -1.000   0.000   0.000 ]",
            "[   0.000  -1.000   0.000  -3.000 ]",
        ] {
            assert!(doc.contains(needle), "{needle} missing from\n{doc}");
        }
    }
}
