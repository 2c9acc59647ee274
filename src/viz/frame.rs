//! What one step looks like in the viewer: the scalar values, the new path segment of each track
//! and its pose arrow. Computed once per step and shared by the live (row) and file (column)
//! writers, so both always log the same thing.

use super::paths::{PerTrack, Series, Track};
use super::style::POSE_ARROW_LENGTH;
use crate::estimator::StepRecord;
use crate::frames::ExperimentParams;
use crate::metrics::standard::LiveMetrics;

/// One step, ready to log.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub t: f64,
    pub step: i64,
    /// In the order of [`Series::ALL`].
    pub series: [f64; Series::ALL.len()],
    /// Measured E3 − E2 (x, y), metres.
    pub offset: [f64; 2],
    /// Per track: the segment from the previous point to this one.
    pub segments: PerTrack<[[f32; 2]; 2]>,
    /// Per track: arrow origin and vector (heading × arrow length).
    pub arrows: PerTrack<([f32; 2], [f32; 2])>,
    /// Origin (the E2 point) and vector (E3 − E2) of the offset arrow.
    pub offset_arrow: ([f32; 2], [f32; 2]),
    /// The current APE and the running RPE rmse (delta 1 frame), metres.
    pub ape: f64,
    pub rpe: f64,
    /// The raw measurement (see `paths::RAW_SAMPLE`) and the run's state (`paths::RAW_RUN`).
    pub raw: [f64; 8],
    pub run: [f64; 4],
}

/// Turns records into frames, remembering where each path was at the previous step, the
/// segment, the parameters in force and the live metrics.
#[derive(Debug, Clone)]
pub struct Framer {
    previous: Option<PerTrack<[f32; 2]>>,
    segment: u64,
    params: ExperimentParams,
    metrics: LiveMetrics,
}

impl Framer {
    pub fn new(params: ExperimentParams) -> Self {
        Self {
            previous: None,
            segment: 0,
            params,
            metrics: LiveMetrics::default(),
        }
    }

    /// The next path segment starts afresh (after a simulator restart).
    pub fn break_paths(&mut self) {
        self.previous = None;
        self.segment += 1;
        self.metrics.restart();
    }

    /// The records from the next one on are computed with these parameters.
    pub fn set_params(&mut self, params: ExperimentParams) {
        self.params = params;
    }

    pub fn frame(&mut self, rec: &StepRecord) -> Frame {
        let poses = PerTrack::from_fn(|track| track.logged_pose(rec));
        let points = poses.map(|(p, _)| [p[0] as f32, p[1] as f32]);
        let arrows = PerTrack::from_fn(|track| {
            let (s, c) = poses[track].1.sin_cos();
            let vector = [
                (c * POSE_ARROW_LENGTH) as f32,
                (s * POSE_ARROW_LENGTH) as f32,
            ];
            (points[track], vector)
        });
        let previous = self.previous.unwrap_or(points);
        let segments = PerTrack::from_fn(|track| [previous[track], points[track]]);
        self.previous = Some(points);
        let offset = rec.experiments.e3_minus_e2();
        let (ape, rpe) = self.metrics.add(rec);
        let s = &rec.sample;
        Frame {
            ape,
            rpe,
            raw: [
                s.t,
                s.omega_l,
                s.omega_r,
                s.angle_l,
                s.angle_r,
                s.gt_world.x,
                s.gt_world.y,
                s.gt_world.yaw,
            ],
            run: [
                self.segment as f64,
                self.params.rot_deg,
                self.params.tx,
                self.params.ty,
            ],
            t: rec.t,
            step: rec.step as i64,
            series: Series::ALL.map(|s| s.value(rec)),
            offset: [offset.x, offset.y],
            segments,
            arrows,
            offset_arrow: (
                Track::E2.drawn_point(rec).map(|v| v as f32),
                [offset.x as f32, offset.y as f32],
            ),
        }
    }
}
