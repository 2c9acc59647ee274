//! The `--summary` JSON: what produced the run (provenance) and what it measured (the
//! [`RunSummary`]), in one flat object with stable snake-case keys (listed in the README).

use crate::estimator::EstimatorConfig;
use crate::metrics::RunSummary;
use crate::sim::{Geometry, SourceProvenance};
use serde::Serialize;

/// What produced a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Provenance {
    pub odolab_version: &'static str,
    pub source: SourceProvenance,
    /// The geometry read from the simulator.
    pub geometry: GeometryReport,
    /// The geometry odometry used (what was read, unless `--wheel-radius` & co. said otherwise).
    pub odometry_geometry: OdometryGeometryReport,
    pub integrator: &'static str,
    pub input: &'static str,
    /// ROT_DEG, TX, TY at the start (the summary's `rot_deg`, `tx`, `ty` are those at the end,
    /// `parameter_changes` every change between).
    pub initial_rot_deg: f64,
    pub initial_tx: f64,
    pub initial_ty: f64,
    /// The simulator's step, seconds.
    pub dt_s: f64,
    /// The simulated seconds asked for (`--duration`); `sim_time_s` is what was run.
    pub duration_s: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GeometryReport {
    pub wheel_radius_m: f64,
    pub half_track_m: f64,
    pub dt_s: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OdometryGeometryReport {
    pub wheel_radius_left_m: f64,
    pub wheel_radius_right_m: f64,
    pub half_track_m: f64,
}

impl Provenance {
    pub fn new(
        source: SourceProvenance,
        geometry: Geometry,
        estimator: &EstimatorConfig,
        duration_s: f64,
    ) -> Self {
        let p = estimator.experiments.params;
        Self {
            odolab_version: env!("CARGO_PKG_VERSION"),
            source,
            geometry: GeometryReport {
                wheel_radius_m: geometry.wheel_radius,
                half_track_m: geometry.half_track,
                dt_s: geometry.dt,
            },
            odometry_geometry: OdometryGeometryReport {
                wheel_radius_left_m: estimator.wheels.wheel_radius_left,
                wheel_radius_right_m: estimator.wheels.wheel_radius_right,
                half_track_m: estimator.wheels.half_track,
            },
            integrator: estimator.integrator.name(),
            input: estimator.input.name(),
            initial_rot_deg: p.rot_deg,
            initial_tx: p.tx,
            initial_ty: p.ty,
            dt_s: geometry.dt,
            duration_s,
        }
    }
}

/// The JSON document: provenance and summary keys side by side.
#[derive(Debug, Serialize)]
pub struct Report<'a> {
    #[serde(flatten)]
    pub provenance: &'a Provenance,
    #[serde(flatten)]
    pub summary: &'a RunSummary,
    /// `--compare`: every integrator × input, each with its metrics.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub compare: Option<&'a [crate::compare::CompareRow]>,
}

impl Report<'_> {
    pub fn to_json(&self) -> serde_json::Result<String> {
        serde_json::to_string_pretty(self).map(|s| s + "\n")
    }
}
