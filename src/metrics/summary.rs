//! The run summary: how far the robot went, how wrong odometry got (the standard metrics of
//! [`super::standard`] included), and how constant the measured E3 − E2 offset stayed. Pure
//! math over [`StepRecord`]s; formatting as a table is here too because it is a pure function
//! of the numbers.

use super::standard::{StandardAccumulator, StandardMetrics, named};
use crate::estimator::StepRecord;
use crate::frames::{ExperimentParams, PoseError};
use crate::uncertainty::{Consistency, ConsistencyAccumulator};
use glam::DVec2;
use serde::Serialize;
use std::fmt;

/// Folds step records into a [`RunSummary`] without keeping them.
#[derive(Debug, Clone)]
pub struct SummaryAccumulator {
    predicted_offset: DVec2,
    parameters: ExperimentParams,
    parameter_changes: Vec<ParameterChange>,
    steps: u64,
    started: bool,
    sim_time: f64,
    last_gt: Option<DVec2>,
    distance: f64,
    sum_sq: f64,
    sum: f64,
    max: f64,
    last_error: PoseError,
    offset_sum: DVec2,
    offset_count: u64,
    offset_max_dev: f64,
    standard: StandardAccumulator,
    /// GT against ODO's covariance, and the k the covariance was computed with.
    consistency: ConsistencyAccumulator,
    noise_k: f64,
}

/// A live change of the experiment's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ParameterChange {
    /// When, in simulated seconds since the run started.
    pub t_s: f64,
    pub rot_deg: f64,
    pub tx: f64,
    pub ty: f64,
}

/// The figures printed at the end of a run (and written as JSON by `--summary`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSummary {
    /// Integration steps (records after the initial one).
    pub steps: u64,
    /// Simulated seconds covered (over every segment: restarts do not count back).
    pub sim_time_s: f64,
    /// Ground-truth path length, metres.
    pub distance_m: f64,
    pub final_error_x_m: f64,
    pub final_error_y_m: f64,
    pub final_error_yaw_deg: f64,
    pub final_position_error_m: f64,
    /// Final position error as a percentage of the distance travelled (0 if it did not move).
    pub final_error_pct_of_distance: f64,
    /// odolab's own position-error figures from before the standard metrics: over the
    /// integration steps only (the initial pose, error 0, left out), so they differ from
    /// `ape_trans_rmse_m` etc. in the last digits. Kept for existing users of the JSON.
    pub rms_position_error_m: f64,
    pub mean_position_error_m: f64,
    pub max_position_error_m: f64,
    /// The predicted E3 − E2 = (R − I)·t.
    pub predicted_offset: [f64; 2],
    /// The mean of the measured E3 − E2 over every record.
    pub measured_offset_mean: [f64; 2],
    /// The largest |measured E3 − E2 − predicted| over every record, metres (each record
    /// against the prediction of the parameters it was computed with).
    pub measured_offset_max_deviation_m: f64,
    /// ROT_DEG, TX, TY in force at the end of the run.
    pub rot_deg: f64,
    pub tx: f64,
    pub ty: f64,
    /// Every live change of them, in order.
    pub parameter_changes: Vec<ParameterChange>,
    /// APE, RPE and drift as evo and KITTI define them (flat keys: `ape_trans_rmse_m`, …).
    #[serde(flatten)]
    pub metrics: StandardMetrics,
    /// How well ODO's covariance describes its error (fraction within 3σ, NEES).
    #[serde(flatten)]
    pub consistency: Consistency,
}

impl SummaryAccumulator {
    pub fn new(parameters: ExperimentParams) -> Self {
        Self {
            predicted_offset: parameters.transforms().predicted_offset(),
            parameters,
            parameter_changes: Vec::new(),
            steps: 0,
            started: false,
            sim_time: 0.0,
            last_gt: None,
            distance: 0.0,
            sum_sq: 0.0,
            sum: 0.0,
            max: 0.0,
            last_error: PoseError::default(),
            offset_sum: DVec2::ZERO,
            offset_count: 0,
            offset_max_dev: 0.0,
            standard: StandardAccumulator::default(),
            consistency: ConsistencyAccumulator::default(),
            noise_k: crate::uncertainty::DEFAULT_K,
        }
    }

    /// The k (mean of k_l, k_r) the records' covariance was computed with (for the fit).
    pub fn set_noise_k(&mut self, k: f64) {
        self.noise_k = k;
    }

    /// Adds one record. The first record of a run (step 0, error 0 by construction) counts for
    /// time, path and offset but not as an integration step.
    pub fn add(&mut self, rec: &StepRecord) {
        let gt = rec.gt.position();
        self.standard.add(rec);
        if self.started {
            self.steps += 1;
            let e = rec.error.position_norm();
            self.sum_sq += e * e;
            self.sum += e;
            self.max = self.max.max(e);
            self.consistency.add(&rec.error, &rec.covariance);
        }
        self.started = true;
        self.sim_time = rec.elapsed;
        if let Some(prev) = self.last_gt {
            self.distance += gt.distance(prev);
        }
        self.last_gt = Some(gt);
        self.last_error = rec.error;
        let offset = rec.experiments.e3_minus_e2();
        self.offset_sum += offset;
        self.offset_count += 1;
        self.offset_max_dev = self
            .offset_max_dev
            .max(offset.distance(self.predicted_offset));
    }

    /// The parameters change after `t_s` simulated seconds: later records are measured against
    /// the new (R − I)·t. The mean offset then mixes both (it describes the whole run).
    pub fn parameters_changed(&mut self, t_s: f64, parameters: ExperimentParams) {
        self.parameters = parameters;
        self.predicted_offset = parameters.transforms().predicted_offset();
        self.parameter_changes.push(ParameterChange {
            t_s,
            rot_deg: parameters.rot_deg,
            tx: parameters.tx,
            ty: parameters.ty,
        });
    }

    /// Starts a new segment of the path after a simulator restart: the GT path length does not
    /// jump from the old end to the new start.
    pub fn break_path(&mut self) {
        self.last_gt = None;
        self.standard.restart();
    }

    pub fn summary(&self) -> RunSummary {
        let n = self.steps.max(1) as f64;
        let final_pos = self.last_error.position_norm();
        let mean_offset = if self.offset_count > 0 {
            self.offset_sum / self.offset_count as f64
        } else {
            DVec2::ZERO
        };
        RunSummary {
            steps: self.steps,
            sim_time_s: self.sim_time,
            distance_m: self.distance,
            final_error_x_m: self.last_error.x,
            final_error_y_m: self.last_error.y,
            final_error_yaw_deg: self.last_error.yaw.to_degrees(),
            final_position_error_m: final_pos,
            final_error_pct_of_distance: if self.distance > 0.0 {
                100.0 * final_pos / self.distance
            } else {
                0.0
            },
            rms_position_error_m: (self.sum_sq / n).sqrt(),
            mean_position_error_m: self.sum / n,
            max_position_error_m: self.max,
            predicted_offset: self.predicted_offset.to_array(),
            measured_offset_mean: mean_offset.to_array(),
            measured_offset_max_deviation_m: self.offset_max_dev,
            rot_deg: self.parameters.rot_deg,
            tx: self.parameters.tx,
            ty: self.parameters.ty,
            parameter_changes: self.parameter_changes.clone(),
            metrics: self.standard.metrics(),
            consistency: self.consistency.figures(self.noise_k),
        }
    }
}

impl RunSummary {
    /// The summary as rows of (label, value) — shared by the terminal table and the markdown
    /// table logged into the recording.
    pub fn rows(&self) -> Vec<(String, String)> {
        // Rounding leaves ±1e-16 where the value is 0 (cos 90°, sin 360°): shown as 0, not −0.
        let v2 = |v: [f64; 2]| format!("({:+.6}, {:+.6}) m", clean(v[0]), clean(v[1]));
        vec![
            ("steps (after the initial state)", self.steps.to_string()),
            ("sim time", format!("{:.2} s", self.sim_time_s)),
            (
                "distance travelled (GT)",
                format!("{:.3} m", self.distance_m),
            ),
            (
                "final error x, y",
                format!(
                    "{:+.4} m, {:+.4} m",
                    self.final_error_x_m, self.final_error_y_m
                ),
            ),
            (
                "final error yaw",
                format!("{:+.3} deg", self.final_error_yaw_deg),
            ),
            (
                "final position error",
                format!(
                    "{:.4} m ({:.2} % of distance)",
                    self.final_position_error_m, self.final_error_pct_of_distance
                ),
            ),
            (
                "RMS position error, steps 1..n",
                format!(
                    "{:.4} m (mean {:.4} m, max {:.4} m; initial pose left out)",
                    self.rms_position_error_m,
                    self.mean_position_error_m,
                    self.max_position_error_m
                ),
            ),
            (
                "ROT_DEG, TX, TY at the end",
                format!("{} deg, {} m, {} m", self.rot_deg, self.tx, self.ty),
            ),
            (
                "live parameter changes",
                self.parameter_changes.len().to_string(),
            ),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_owned(), v))
        .chain(self.standard_rows())
        .chain(
            [
                ("predicted E3 - E2 = (R - I)t", v2(self.predicted_offset)),
                ("measured E3 - E2 (mean)", v2(self.measured_offset_mean)),
                (
                    "measured E3 - E2, max deviation",
                    deviation(self.measured_offset_max_deviation_m),
                ),
                (
                    "GT within ODO's 3 sigma ellipse",
                    format!(
                        "{:.1} % of {} steps (consistent: 98.9 %)",
                        100.0 * self.consistency.fraction_within_3sigma,
                        self.consistency.consistency_steps
                    ),
                ),
                (
                    "NEES (position, mean)",
                    format!(
                        "{:.2} (consistent: 2; k for 2: {:.3e} m)",
                        self.consistency.nees_mean, self.consistency.k_for_consistent_nees
                    ),
                ),
            ]
            .map(|(k, v)| (k.to_owned(), v)),
        )
        .collect()
    }

    /// The standard metrics' rows: one per error array (rmse first, as evo prints), one per
    /// drift length.
    fn standard_rows(&self) -> Vec<(String, String)> {
        let m = &self.metrics;
        let labels = [
            format!("APE translation, {} poses (evo)", m.ape_poses),
            format!("APE yaw, {} poses (evo)", m.ape_poses),
            format!("RPE translation, delta 1 frame, {} pairs", m.rpe_pairs),
            format!("RPE rotation, delta 1 frame, {} pairs", m.rpe_pairs),
            format!("RPE translation, delta 1 m, {} pairs", m.rpe_1m_pairs),
            format!("RPE rotation, delta 1 m, {} pairs", m.rpe_1m_pairs),
        ];
        let mut rows: Vec<(String, String)> = m
            .arrays()
            .into_iter()
            .zip(labels)
            .map(|((_, unit, stats), label)| {
                let value = match stats {
                    None => "none (no pose or pair to measure)".to_owned(),
                    Some(_) => {
                        named(stats)
                            .iter()
                            .filter(|(name, _)| *name != "sse")
                            .map(|(name, v)| format!("{name} {}", figure(v.unwrap_or(f64::NAN))))
                            .collect::<Vec<_>>()
                            .join(", ")
                            + " "
                            + unit.symbol()
                    }
                };
                (label, value)
            })
            .collect();
        for d in &m.drift {
            let label = format!("drift over {} m (KITTI)", d.length_m);
            let value = match (d.trans_pct, d.rot_deg_per_m) {
                (Some(t), Some(r)) => format!(
                    "{t:.3} % of distance, {r:.4} deg/m ({} sub-trajectories)",
                    d.segments
                ),
                _ => "run too short".to_owned(),
            };
            rows.push((label, value));
        }
        rows
    }

    /// The summary as a markdown table.
    pub fn to_markdown(&self) -> String {
        let mut s = String::from("| quantity | value |\n|---|---|\n");
        for (k, v) in self.viewer_rows() {
            s.push_str(&format!("| {k} | {v} |\n"));
        }
        s.push_str("\n*Every statistic: the printed summary and `--summary` JSON.*\n");
        s
    }

    /// The rows the viewer's summary view shows: the figures a lesson talks about, short enough
    /// that the table fits its view at 1600×1000 (the printed summary has every statistic).
    fn viewer_rows(&self) -> Vec<(String, String)> {
        let m = &self.metrics;
        let rmse = |s: Option<super::stats::Stats>, unit: &str| {
            s.map_or_else(
                || "none".to_owned(),
                |s| format!("{} {unit}", figure(s.rmse)),
            )
        };
        let drift = |f: &dyn Fn(&super::drift::Drift) -> Option<String>| {
            m.drift
                .iter()
                .map(|d| f(d).unwrap_or_else(|| "–".to_owned()))
                .collect::<Vec<_>>()
                .join(" / ")
        };
        let lengths = m
            .drift
            .iter()
            .map(|d| d.length_m.to_string())
            .collect::<Vec<_>>()
            .join(", ");
        let v2 = |v: [f64; 2]| format!("({:+.4}, {:+.4}) m", clean(v[0]), clean(v[1]));
        let c = &self.consistency;
        [
            (
                "steps, sim time, distance (GT)".to_owned(),
                format!(
                    "{}, {:.2} s, {:.3} m",
                    self.steps, self.sim_time_s, self.distance_m
                ),
            ),
            (
                "final error: position, yaw".to_owned(),
                format!(
                    "{:.3} m ({:.2} %), {:+.1}°",
                    self.final_position_error_m,
                    self.final_error_pct_of_distance,
                    self.final_error_yaw_deg
                ),
            ),
            ("APE rmse (evo)".to_owned(), rmse(m.ape_trans, "m")),
            ("APE yaw rmse".to_owned(), rmse(m.ape_yaw, "°")),
            ("RPE rmse, 1 frame".to_owned(), rmse(m.rpe_trans, "m")),
            ("RPE rot rmse, 1 frame".to_owned(), rmse(m.rpe_rot, "°")),
            ("RPE rmse, 1 m".to_owned(), rmse(m.rpe_1m_trans, "m")),
            (
                format!("drift over {lengths} m"),
                drift(&|d| d.trans_pct.map(|v| format!("{v:.2}"))) + " %",
            ),
            (
                format!("heading drift over {lengths} m"),
                drift(&|d| d.rot_deg_per_m.map(|v| format!("{v:.2}"))) + " °/m",
            ),
            (
                "GT in 3σ, NEES (ideal 98.9 %, 2)".to_owned(),
                format!(
                    "{:.1} %, {:.2}",
                    100.0 * c.fraction_within_3sigma,
                    c.nees_mean
                ),
            ),
            (
                "ROT_DEG, TX, TY (live changes)".to_owned(),
                format!(
                    "{}°, {} m, {} m ({})",
                    self.rot_deg,
                    self.tx,
                    self.ty,
                    self.parameter_changes.len()
                ),
            ),
            (
                "predicted E3 − E2 = (R − I)t".to_owned(),
                v2(self.predicted_offset),
            ),
            (
                "measured E3 − E2 (mean)".to_owned(),
                v2(self.measured_offset_mean),
            ),
            (
                "measured E3 − E2, max deviation".to_owned(),
                deviation(self.measured_offset_max_deviation_m),
            ),
        ]
        .into()
    }
}

/// A statistic for the table: six decimals, or four significant digits when smaller than a
/// thousandth (a per-frame RPE is some 1e-5 m).
fn figure(v: f64) -> String {
    if v != 0.0 && v.abs() < 1e-3 {
        format!("{v:.3e}")
    } else {
        format!("{v:.6}")
    }
}

/// Below this a value is floating-point rounding, not a figure.
const ROUNDING: f64 = 1e-12;

/// A value that is zero but for rounding, as 0.
fn clean(v: f64) -> f64 {
    if v.abs() < ROUNDING { 0.0 } else { v }
}

/// The deviation of the measured E3 − E2 from (R − I)·t, one way whatever the run: rounding
/// (which differs from run to run in the last bits) is said to be rounding.
fn deviation(metres: f64) -> String {
    if metres < ROUNDING {
        "0 m (< 1e-12 m: rounding only)".to_owned()
    } else {
        format!("{metres:.3e} m")
    }
}

impl fmt::Display for RunSummary {
    /// A plain two-column table for the terminal.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let rows = self.rows();
        let w = rows.iter().map(|(k, _)| k.len()).max().unwrap_or(0);
        for (k, v) in rows {
            writeln!(f, "  {k:<w$}  {v}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::{ExperimentPoints, Experiments, Pose2};

    fn record(step: u64, t: f64, odo: Pose2, gt: Pose2, ex: &Experiments) -> StepRecord {
        StepRecord {
            step,
            t,
            elapsed: step as f64 * 0.5,
            dt: if step == 0 { 0.0 } else { 0.5 },
            odo,
            gt,
            initial_world: Pose2::ORIGIN,
            error: PoseError::between(odo, gt),
            sample: crate::sim::Sample::default(),
            experiments: ex.apply(odo.position()),
            covariance: Default::default(),
        }
    }

    /// A fresh accumulator for ROT_DEG `rot_deg`, t = (2, 3), and its transforms.
    fn accumulator(rot_deg: f64) -> (SummaryAccumulator, Experiments) {
        let params = ExperimentParams {
            rot_deg,
            tx: 2.0,
            ty: 3.0,
        };
        (SummaryAccumulator::new(params), params.transforms())
    }

    #[test]
    fn summary_of_a_hand_made_run() {
        let (mut acc, ex) = accumulator(90.0);
        // GT moves 3 m then 4 m (a 3-4-5 corner: 7 m travelled). Odometry errs by 0, 0.3, 0.4 m.
        acc.add(&record(0, 1.0, Pose2::ORIGIN, Pose2::ORIGIN, &ex));
        acc.add(&record(
            1,
            1.5,
            Pose2::new(3.3, 0.0, 0.0),
            Pose2::new(3.0, 0.0, 0.0),
            &ex,
        ));
        acc.add(&record(
            2,
            2.0,
            Pose2::new(3.0, 4.4, 0.1),
            Pose2::new(3.0, 4.0, 0.0),
            &ex,
        ));
        let s = acc.summary();
        assert_eq!(s.steps, 2);
        assert!((s.sim_time_s - 1.0).abs() < 1e-12);
        assert!((s.distance_m - 7.0).abs() < 1e-12);
        assert!((s.final_position_error_m - 0.4).abs() < 1e-12);
        assert!((s.final_error_pct_of_distance - 100.0 * 0.4 / 7.0).abs() < 1e-9);
        assert!((s.max_position_error_m - 0.4).abs() < 1e-12);
        assert!((s.mean_position_error_m - 0.35).abs() < 1e-12);
        assert!((s.rms_position_error_m - ((0.09 + 0.16) / 2.0f64).sqrt()).abs() < 1e-12);
        assert!((s.final_error_yaw_deg - 0.1f64.to_degrees()).abs() < 1e-9);
        assert!((s.measured_offset_mean[0] + 5.0).abs() < 1e-9);
        assert!((s.measured_offset_mean[1] + 1.0).abs() < 1e-9);
        assert!(s.measured_offset_max_deviation_m < 1e-9);
    }

    #[test]
    fn offset_deviation_is_measured_not_assumed() {
        let (mut acc, ex) = accumulator(90.0);
        let mut rec = record(0, 0.0, Pose2::ORIGIN, Pose2::ORIGIN, &ex);
        rec.experiments = ExperimentPoints {
            e1: [0.0, 0.0],
            e2: [1.0, 1.0],
            e3: [-4.0, 0.5],
        };
        acc.add(&rec);
        // measured (−5, −0.5) vs predicted (−5, −1): 0.5 m off.
        assert!((acc.summary().measured_offset_max_deviation_m - 0.5).abs() < 1e-12);
    }

    #[test]
    fn table_names_every_quantity() {
        let (mut acc, ex) = accumulator(90.0);
        acc.add(&record(0, 0.0, Pose2::ORIGIN, Pose2::ORIGIN, &ex));
        let table = acc.summary().to_string();
        for label in [
            "steps", "sim time", "distance", "RMS", "mean", "max", "(R - I)t",
        ] {
            assert!(table.contains(label), "{label} missing from\n{table}");
        }
        let markdown = acc.summary().to_markdown();
        assert!(markdown.starts_with("| quantity | value |"), "{markdown}");
        // The viewer's table: the lesson's figures, short enough for its view.
        for label in [
            "APE rmse (evo)",
            "RPE rmse, 1 frame",
            "drift over 1, 2, 5, 10 m",
            "predicted E3 − E2",
        ] {
            assert!(markdown.contains(label), "{label} missing from\n{markdown}");
        }
        assert!(markdown.lines().count() <= 18, "{markdown}");
    }

    #[test]
    fn a_full_turn_prints_zero_not_minus_zero_and_rounding_prints_one_way() {
        // Rz(360°) has sin = −2.4e-16: (R − I)·t is (−7e-16, 5e-16), which is 0.
        let (mut acc, ex) = accumulator(360.0);
        acc.add(&record(0, 0.0, Pose2::ORIGIN, Pose2::ORIGIN, &ex));
        acc.add(&record(
            1,
            0.5,
            Pose2::new(1.0, 2.0, 0.0),
            Pose2::ORIGIN,
            &ex,
        ));
        let table = acc.summary().to_string();
        assert!(!table.contains("-0.000000"), "{table}");
        assert!(table.contains("(+0.000000, +0.000000) m"), "{table}");
        // 0 and 8.9e-16 are both rounding, and print the same.
        assert_eq!(deviation(0.0), deviation(8.881784197001252e-16));
        assert_eq!(deviation(0.5), "5.000e-1 m");
    }
}
