//! The field's standard metrics of one run, as evo and KITTI define them: APE (translation, yaw)
//! over every pose, RPE for delta = 1 frame and delta = 1 m, drift over 1, 2, 5, 10 m.
//!
//! After a restart (a new segment, odometry and the initial frame reset) APE goes on pose by
//! pose, but no RPE pair or drift sub-trajectory spans the break: it would compare poses of two
//! different initial frames. (evo, given an export of such a run, would pair across it.)

use super::ape;
use super::drift::{Drift, DriftAccumulator};
use super::rpe::{MetrePairs, relative_error};
use super::stats::{CompensatedSum, ErrorSeries, Stats};
use crate::estimator::StepRecord;
use crate::frames::Pose2;
use serde::ser::{Serialize, SerializeMap, Serializer};

/// evo_rpe's `--delta 1 --delta_unit m`.
pub const RPE_DELTA_M: f64 = 1.0;

/// Folds step records into [`StandardMetrics`].
#[derive(Debug, Clone)]
pub struct StandardAccumulator {
    ape_trans: ErrorSeries,
    ape_yaw: ErrorSeries,
    rpe_trans: ErrorSeries,
    rpe_rot: ErrorSeries,
    rpe_m_trans: ErrorSeries,
    rpe_m_rot: ErrorSeries,
    previous: Option<(Pose2, Pose2)>,
    metre_pairs: MetrePairs,
    drift: DriftAccumulator,
}

impl Default for StandardAccumulator {
    fn default() -> Self {
        Self {
            ape_trans: ErrorSeries::default(),
            ape_yaw: ErrorSeries::default(),
            rpe_trans: ErrorSeries::default(),
            rpe_rot: ErrorSeries::default(),
            rpe_m_trans: ErrorSeries::default(),
            rpe_m_rot: ErrorSeries::default(),
            previous: None,
            metre_pairs: MetrePairs::new(RPE_DELTA_M),
            drift: DriftAccumulator::default(),
        }
    }
}

impl StandardAccumulator {
    /// Adds the next pose (every record, the initial one included).
    pub fn add(&mut self, rec: &StepRecord) {
        let (odo, gt) = (rec.odo, rec.gt);
        self.ape_trans.push(ape::translation_error(odo, gt));
        self.ape_yaw.push(ape::yaw_error_deg(odo, gt));
        if let Some((po, pg)) = self.previous.replace((odo, gt)) {
            let (t, r) = relative_error(po, pg, odo, gt);
            self.rpe_trans.push(t);
            self.rpe_rot.push(r);
        }
        if let Some((po, pg)) = self.metre_pairs.add(odo, gt) {
            let (t, r) = relative_error(po, pg, odo, gt);
            self.rpe_m_trans.push(t);
            self.rpe_m_rot.push(r);
        }
        self.drift.add(odo, gt);
    }

    /// The next record starts a new segment (see the module's note).
    pub fn restart(&mut self) {
        self.previous = None;
        self.metre_pairs.restart();
        self.drift.restart();
    }

    pub fn metrics(&self) -> StandardMetrics {
        StandardMetrics {
            ape_poses: self.ape_trans.len() as u64,
            ape_trans: self.ape_trans.stats(),
            ape_yaw: self.ape_yaw.stats(),
            rpe_pairs: self.rpe_trans.len() as u64,
            rpe_trans: self.rpe_trans.stats(),
            rpe_rot: self.rpe_rot.stats(),
            rpe_1m_pairs: self.rpe_m_trans.len() as u64,
            rpe_1m_trans: self.rpe_m_trans.stats(),
            rpe_1m_rot: self.rpe_m_rot.stats(),
            drift: self.drift.drift(),
        }
    }
}

/// The standard metrics of a run. None: no pose or pair to compute them over (evo refuses, e.g.
/// delta = 1 m on a run shorter than 1 m).
#[derive(Debug, Clone, PartialEq)]
pub struct StandardMetrics {
    pub ape_poses: u64,
    /// ‖p_odo − p_gt‖ over every pose, metres.
    pub ape_trans: Option<Stats>,
    /// |wrap(yaw_odo − yaw_gt)| over every pose, degrees.
    pub ape_yaw: Option<Stats>,
    /// Pairs of consecutive frames.
    pub rpe_pairs: u64,
    pub rpe_trans: Option<Stats>,
    pub rpe_rot: Option<Stats>,
    /// Pairs 1 m apart along the odometry path.
    pub rpe_1m_pairs: u64,
    pub rpe_1m_trans: Option<Stats>,
    pub rpe_1m_rot: Option<Stats>,
    pub drift: Vec<Drift>,
}

impl StandardMetrics {
    /// (JSON key prefix, unit, statistics) of every error array, in report order.
    pub fn arrays(&self) -> [(&'static str, Unit, Option<Stats>); 6] {
        [
            ("ape_trans", Unit::Metres, self.ape_trans),
            ("ape_yaw", Unit::Degrees, self.ape_yaw),
            ("rpe_trans", Unit::Metres, self.rpe_trans),
            ("rpe_rot", Unit::Degrees, self.rpe_rot),
            ("rpe_1m_trans", Unit::Metres, self.rpe_1m_trans),
            ("rpe_1m_rot", Unit::Degrees, self.rpe_1m_rot),
        ]
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unit {
    Metres,
    Degrees,
}

impl Unit {
    /// Key suffix of a statistic in this unit (`sse` is squared).
    fn suffix(self, stat: &str) -> &'static str {
        match (self, stat == "sse") {
            (Unit::Metres, false) => "m",
            (Unit::Metres, true) => "m2",
            (Unit::Degrees, false) => "deg",
            (Unit::Degrees, true) => "deg2",
        }
    }

    pub fn symbol(self) -> &'static str {
        match self {
            Unit::Metres => "m",
            Unit::Degrees => "deg",
        }
    }
}

/// (name, value) of the seven statistics, in evo's order.
pub fn named(s: Option<Stats>) -> [(&'static str, Option<f64>); 7] {
    let g = |f: fn(&Stats) -> f64| s.as_ref().map(f);
    [
        ("rmse", g(|s| s.rmse)),
        ("mean", g(|s| s.mean)),
        ("median", g(|s| s.median)),
        ("std", g(|s| s.std)),
        ("min", g(|s| s.min)),
        ("max", g(|s| s.max)),
        ("sse", g(|s| s.sse)),
    ]
}

/// Flat keys: `ape_trans_rmse_m`, …, `ape_yaw_sse_deg2`, `rpe_1m_rot_max_deg`, the counts, and
/// `drift` (a list per length). Flattened into the run summary's JSON.
impl Serialize for StandardMetrics {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(None)?;
        map.serialize_entry("ape_poses", &self.ape_poses)?;
        map.serialize_entry("rpe_pairs", &self.rpe_pairs)?;
        map.serialize_entry("rpe_1m_pairs", &self.rpe_1m_pairs)?;
        for (prefix, unit, stats) in self.arrays() {
            for (name, value) in named(stats) {
                map.serialize_entry(&format!("{prefix}_{name}_{}", unit.suffix(name)), &value)?;
            }
        }
        map.serialize_entry("drift", &self.drift)?;
        map.end()
    }
}

/// What the viewer plots live, step by step: the current APE and the running RPE rmse
/// (delta = 1 frame) — the same numbers as the summary's `ape_trans` and `rpe_trans_rmse_m`
/// at the last step.
#[derive(Debug, Clone, Default)]
pub struct LiveMetrics {
    previous: Option<(Pose2, Pose2)>,
    pairs: u64,
    sum_sq: CompensatedSum,
}

impl LiveMetrics {
    /// (current APE translation m, running RPE translation rmse m) after this record.
    pub fn add(&mut self, rec: &StepRecord) -> (f64, f64) {
        if let Some((po, pg)) = self.previous.replace((rec.odo, rec.gt)) {
            let (t, _) = relative_error(po, pg, rec.odo, rec.gt);
            self.pairs += 1;
            self.sum_sq.add(t * t);
        }
        let rmse = if self.pairs == 0 {
            0.0
        } else {
            (self.sum_sq.value() / self.pairs as f64).sqrt()
        };
        (ape::translation_error(rec.odo, rec.gt), rmse)
    }

    pub fn restart(&mut self) {
        self.previous = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::{Experiments, PoseError};

    fn record(step: u64, odo: Pose2, gt: Pose2) -> StepRecord {
        StepRecord {
            step,
            t: step as f64 * 0.05,
            elapsed: step as f64 * 0.05,
            dt: 0.05,
            odo,
            gt,
            initial_world: Pose2::ORIGIN,
            covariance: Default::default(),
            error: PoseError::between(odo, gt),
            sample: crate::sim::Sample::default(),
            experiments: Experiments::new(0.0, 0.0, 0.0).apply(odo.position()),
        }
    }

    #[test]
    fn straight_line_with_a_constant_offset() {
        // GT drives along x at 0.25 m per frame; odometry is (0.75, 1) off from the first pose
        // on (a constant 1.25 m, every value exact in binary): APE 1.25 m at every pose, no relative error at all.
        let mut acc = StandardAccumulator::default();
        let mut live = LiveMetrics::default();
        for i in 0..9 {
            let gt = Pose2::new(0.25 * i as f64, 0.0, 0.0);
            let odo = Pose2::new(gt.x + 0.75, 1.0, 0.0);
            let rec = record(i, odo, gt);
            acc.add(&rec);
            assert_eq!(live.add(&rec), (1.25, 0.0));
        }
        let m = acc.metrics();
        assert_eq!(m.ape_poses, 9);
        let ape = m.ape_trans.unwrap();
        assert_eq!(
            (ape.rmse, ape.mean, ape.median, ape.std),
            (1.25, 1.25, 1.25, 0.0)
        );
        assert_eq!(ape.sse, 9.0 * 1.5625);
        assert_eq!(m.rpe_pairs, 8);
        assert_eq!(m.rpe_trans.unwrap().max, 0.0);
        // 2 m of odometry path: pairs at 1 m and 2 m.
        assert_eq!(m.rpe_1m_pairs, 2);
        assert_eq!(m.rpe_1m_trans.unwrap().max, 0.0);
        assert_eq!(m.ape_yaw.unwrap().max, 0.0);
    }

    #[test]
    fn circle_with_a_known_scale_error() {
        // GT on a circle of radius 1 m, 64 frames per turn; odometry on the same circle scaled
        // by 1.1 (a wheel-radius error: every distance 10 % long, headings right).
        let (r, k, n) = (1.0, 1.1, 64);
        let step = std::f64::consts::TAU / n as f64;
        let pose = |radius: f64, i: usize| {
            let a = step * i as f64;
            // Starts at the origin facing +x, turning left around (0, radius).
            Pose2::new(radius * a.sin(), radius * (1.0 - a.cos()), a)
        };
        let mut acc = StandardAccumulator::default();
        for i in 0..=n {
            acc.add(&record(i as u64, pose(k * r, i), pose(r, i)));
        }
        let m = acc.metrics();
        // APE at angle a: (k − 1)·r·‖(sin a, 1 − cos a)‖ = 0.1·2·sin(a/2).
        let ape: Vec<f64> = (0..=n)
            .map(|i| (k - 1.0) * r * 2.0 * (step * i as f64 / 2.0).sin().abs())
            .collect();
        let expected_rmse = (ape.iter().map(|e| e * e).sum::<f64>() / ape.len() as f64).sqrt();
        let a = m.ape_trans.unwrap();
        assert!((a.rmse - expected_rmse).abs() < 1e-12, "{a:?}");
        assert!((a.max - 0.2).abs() < 1e-12, "half way round: 0.1 · 2 m");
        assert!(a.min.abs() < 1e-15);
        // Every consecutive pair: the chord is 10 % long, 0.1 · 2·sin(step/2).
        let chord_err = (k - 1.0) * r * 2.0 * (step / 2.0).sin();
        let rpe = m.rpe_trans.unwrap();
        assert!((rpe.min - chord_err).abs() < 1e-12 && (rpe.max - chord_err).abs() < 1e-12);
        assert!(m.rpe_rot.unwrap().max < 1e-9);
        assert_eq!(m.rpe_pairs, n as u64);
        // KITTI drift over 1 m: the error of a chord spanning j frames is 0.1 of the GT chord.
        let d1 = m.drift[0];
        assert!(d1.segments > 0);
        assert!(d1.rot_deg_per_m.unwrap() < 1e-9);
        assert!(d1.trans_pct.unwrap() > 0.0 && d1.trans_pct.unwrap() < 10.0 * 1.2);
    }

    #[test]
    fn json_keys_are_flat_and_named_with_their_unit() {
        let mut acc = StandardAccumulator::default();
        acc.add(&record(0, Pose2::ORIGIN, Pose2::ORIGIN));
        acc.add(&record(1, Pose2::new(0.1, 0.0, 0.0), Pose2::ORIGIN));
        let v = serde_json::to_value(acc.metrics()).unwrap();
        assert_eq!(v["ape_trans_max_m"], 0.1);
        assert_eq!(v["ape_yaw_rmse_deg"], 0.0);
        assert!(v["ape_trans_sse_m2"].is_number());
        assert_eq!(v["rpe_pairs"], 1);
        assert!(v["rpe_1m_trans_rmse_m"].is_null(), "no pair 1 m apart: {v}");
        assert_eq!(v["drift"].as_array().unwrap().len(), 4);
    }
}
