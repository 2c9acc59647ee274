//! What one step looks like in the viewer: the scalar values, the new path segment of each track
//! and its pose arrow. Computed once per step and shared by the live (row) and file (column)
//! writers, so both always log the same thing.

use super::frames3d::{self, rigid};
use super::labels;
use super::paths::{PerTrack, Series, Track, YAW_LIMITS_EVERY};
use super::style::{ContinuousYaw, POSE_ARROW_LENGTH};
use crate::estimator::StepRecord;
use crate::frames::{ExperimentParams, wrap_pi};
use crate::metrics::standard::LiveMetrics;
use glam::{DMat2, DVec2};
use std::collections::VecDeque;

/// One step, ready to log.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub t: f64,
    pub step: i64,
    /// In the order of [`Series::ALL`].
    pub series: [f64; Series::ALL.len()],
    /// Continuous yaw (ODO, GT), then ODO's ± 3σ_yaw band (ODO + 3σ, ODO − 3σ), degrees.
    pub yaw_unwrapped: [f64; 4],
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
    /// The raw measurement (see `paths::RAW_SAMPLE`; ω_l and ω_r are the wheels' own series).
    pub raw: [f64; 6],
    /// The run's state (`paths::RAW_RUN`: segment, ROT_DEG, TX, TY) on the steps it changes
    /// (a restart, a change of parameters) and the first.
    pub run: Option<[f64; 4]>,
    /// Every [`LABELS_EVERY`] steps: where each track's label goes (in its logged coordinates,
    /// like its arrow), and the E2 → E3 arrow's, apart from each other (see `labels`).
    pub labels: Option<Labels>,
    /// Whether the ±180° lines of the yaw plots get a point at this step.
    pub yaw_limits: bool,
    /// Tab 5: the GT and ODO base frames' poses and the ODO pose at the end of both chains,
    /// every step (live viewers get them all; files keep those of [`Frame::file_tab5`]).
    pub bases: [Rigid; 2],
    pub chain_end: Rigid,
    /// Which of tab 5's poses a file keeps at this step: the bases every
    /// [`frames3d::BASES_EVERY`] steps, the chains' end every [`frames3d::DETAIL_EVERY`] (and
    /// both at a segment's start).
    pub file_tab5: (bool, bool),
    /// Tab 5: the GT and ODO floor paths' new segments, every [`frames3d::DETAIL_EVERY`] steps.
    pub floor: Option<[[[f32; 3]; 2]; 2]>,
}

/// The labels' places: one per track, and the E2 → E3 arrow's.
#[derive(Debug, Clone, PartialEq)]
pub struct Labels {
    pub tracks: PerTrack<[f32; 2]>,
    pub offset: [f32; 2],
}

/// The labels move every this many steps (0.2 s at dt = 50 ms; they sit beside the markers, so
/// the lag does not show, and the file stays small).
pub const LABELS_EVERY: u64 = 4;

/// A translation and a rotation (quaternion x, y, z, w), f32 as logged.
pub type Rigid = ([f32; 3], [f32; 4]);

/// Turns records into frames, remembering where each path was at the previous step, the
/// segment, the parameters in force, the live metrics and the continuous yaw so far.
#[derive(Debug, Clone)]
pub struct Framer {
    previous: Option<PerTrack<[f32; 2]>>,
    segment: u64,
    params: ExperimentParams,
    metrics: LiveMetrics,
    yaw: Option<ContinuousYaw>,
    /// The run's state last logged ([`Frame::run`]).
    logged_run: Option<[f64; 4]>,
    /// Where tab 5's GT and ODO floor paths last got a point.
    floor_previous: Option<[[f32; 3]; 2]>,
    /// Metres per pixel of the most crowded view, for the labels' sizes.
    label_scale: f64,
    /// ROT_DEG in radians: E1–E3's labels are logged before their transform, so their offsets
    /// are turned back by R.
    rotation: f64,
    /// The static labels of the views (the axes', "start"), which the current poses' labels
    /// keep clear of: where and what (`reference::axis_label_places`).
    static_labels: Vec<(DVec2, String)>,
    /// The labels' last placement (drawn coordinates), which the next one starts from.
    placed_labels: Option<Vec<DVec2>>,
    /// Each track's path behind its marker (drawn coordinates, newest last, points
    /// [`RECENT_SPACING_M`] apart): the labels keep off it.
    recent: PerTrack<VecDeque<DVec2>>,
}

/// The path behind a marker that labels keep off: points this far apart…
const RECENT_SPACING_M: f64 = 0.1;
/// …this many (1.5 m of path).
const RECENT_POINTS: usize = 15;

impl Framer {
    pub fn new(params: ExperimentParams) -> Self {
        Self {
            previous: None,
            segment: 0,
            params,
            metrics: LiveMetrics::default(),
            yaw: None,
            logged_run: None,
            floor_previous: None,
            label_scale: labels::default_scale(),
            rotation: 0.0,
            static_labels: Vec::new(),
            placed_labels: None,
            recent: PerTrack::default(),
        }
    }
}

/// The continuous angle after `previous` that has the wrapped value `wrapped`: the previous
/// one plus the wrapped change, so a turn through ±180° goes on instead of jumping by 360°.
pub fn unwrap_after(previous: f64, wrapped: f64) -> f64 {
    previous + wrap_pi(wrapped - previous)
}

impl Framer {
    /// The records from the next one on are computed with these parameters.
    pub fn set_params(&mut self, params: ExperimentParams) {
        self.params = params;
        // E1–E3 are drawn elsewhere from now on: their labels start afresh.
        self.placed_labels = None;
        self.recent = PerTrack::default();
    }

    /// The views' static labels from now on (where and what), for the current poses' labels to
    /// keep clear of.
    pub fn set_static_labels(&mut self, labels: Vec<(DVec2, String)>) {
        self.static_labels = labels;
    }

    /// The views' static labels the current poses' labels keep clear of (where and what).
    pub fn static_labels(&self) -> &[(DVec2, String)] {
        &self.static_labels
    }

    /// The labels' scale (metres per pixel of the most crowded view) and ROT_DEG, from now on.
    pub fn set_labels(&mut self, m_per_px: f64, rot_deg: f64) {
        self.label_scale = m_per_px;
        self.rotation = rot_deg.to_radians();
    }

    /// The labels' places at this record: GT, ODO, E1, E2, E3, then the E2 → E3 arrow's (at
    /// its middle), each in the coordinates its entity logs.
    fn labels(&mut self, rec: &StepRecord) -> Labels {
        let drawn = PerTrack::from_fn(|t| DVec2::from(t.drawn_point(rec)));
        let offset_mid = (drawn[Track::E2] + drawn[Track::E3]) / 2.0;
        let points: Vec<DVec2> = Track::ALL
            .iter()
            .map(|&t| drawn[t])
            .chain([offset_mid])
            .collect();
        let sizes: Vec<DVec2> = Track::ALL
            .iter()
            .map(|t| t.label())
            .chain([super::style::OFFSET_ARROW_LABEL])
            .map(|text| labels::label_size(text, self.label_scale))
            .collect();
        // The pose markers, which no label may hide,
        let mut obstacles: Vec<_> = Track::ALL
            .iter()
            .map(|&t| labels::marker_box(drawn[t], POSE_ARROW_LENGTH, self.label_scale))
            .collect();
        // The paths just behind the markers (a label there lies on its own path),
        obstacles.extend(self.recent.iter().flat_map(|(_, points)| {
            points.iter().map(|&p| {
                labels::path_box(p, f64::from(super::style::PATH_RADIUS_UI), self.label_scale)
            })
        }));
        // And the views' static labels, which would hide a label under them (or show above it).
        obstacles.extend(
            self.static_labels
                .iter()
                .map(|(p, text)| (*p, labels::label_size(text, self.label_scale))),
        );
        let centres =
            labels::place_steadily(&points, &sizes, &obstacles, self.placed_labels.as_deref());
        self.placed_labels = Some(centres.clone());
        let back = DMat2::from_angle(-self.rotation);
        let f32x2 = |p: DVec2| [p.x as f32, p.y as f32];
        let logged = PerTrack::from_fn(|t| {
            let i = t as usize;
            match t {
                Track::Gt | Track::Odo => f32x2(centres[i]),
                // Logged as the ODO point under R, T·R or R·T: the same offset, turned back.
                Track::E1 | Track::E2 | Track::E3 => {
                    let odo = DVec2::new(rec.odo.x, rec.odo.y);
                    f32x2(odo + back * (centres[i] - drawn[t]))
                }
            }
        });
        Labels {
            tracks: logged,
            offset: f32x2(centres[5]),
        }
    }

    /// The next path segment starts afresh (after a simulator restart), and so do the live
    /// metrics and the continuous yaw (odometry starts again at 0).
    pub fn break_paths(&mut self) {
        self.previous = None;
        self.segment += 1;
        self.metrics.restart();
        self.yaw = None;
        self.floor_previous = None;
        self.placed_labels = None;
        self.recent = PerTrack::default();
    }

    /// Tab 5's floor path segments, every [`frames3d::DETAIL_EVERY`] steps (and at a
    /// segment's start, from the point to itself).
    fn floor_segments(&mut self, rec: &StepRecord) -> Option<[[[f32; 3]; 2]; 2]> {
        let fresh = self.floor_previous.is_none();
        if !fresh && !rec.step.is_multiple_of(frames3d::DETAIL_EVERY) {
            return None;
        }
        let now = [rec.gt, rec.odo].map(|p| [p.x as f32, p.y as f32, 0.0]);
        let before = self.floor_previous.unwrap_or(now);
        self.floor_previous = Some(now);
        Some([[before[0], now[0]], [before[1], now[1]]])
    }

    /// The continuous yaw at this record (the wrapped yaw itself at the start of a segment).
    fn continuous_yaw(&mut self, rec: &StepRecord) -> ContinuousYaw {
        let yaw = match self.yaw {
            None => ContinuousYaw {
                odo: rec.odo.yaw,
                gt: rec.gt.yaw,
            },
            Some(prev) => ContinuousYaw {
                odo: unwrap_after(prev.odo, rec.odo.yaw),
                gt: unwrap_after(prev.gt, rec.gt.yaw),
            },
        };
        self.yaw = Some(yaw);
        yaw
    }

    /// Keeps each track's path behind its marker up to date (see `recent`).
    fn remember_paths(&mut self, rec: &StepRecord) {
        for (track, points) in self.recent.iter_mut() {
            let p = DVec2::from(track.drawn_point(rec));
            if points
                .back()
                .is_none_or(|q| q.distance(p) >= RECENT_SPACING_M)
            {
                points.push_back(p);
                if points.len() > RECENT_POINTS {
                    points.pop_front();
                }
            }
        }
    }

    pub fn frame(&mut self, rec: &StepRecord) -> Frame {
        self.remember_paths(rec);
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
        let yaw = self.continuous_yaw(rec);
        let (ape, rpe) = self.metrics.add(rec);
        let s = &rec.sample;
        let labels = (self.floor_previous.is_none() || rec.step.is_multiple_of(LABELS_EVERY))
            .then(|| self.labels(rec));
        let fresh = self.floor_previous.is_none();
        let file_tab5 = (
            fresh || rec.step.is_multiple_of(frames3d::BASES_EVERY),
            fresh || rec.step.is_multiple_of(frames3d::DETAIL_EVERY),
        );
        let floor = self.floor_segments(rec);
        let run = [
            self.segment as f64,
            self.params.rot_deg,
            self.params.tx,
            self.params.ty,
        ];
        let changed = self.logged_run != Some(run);
        self.logged_run = Some(run);
        let band = 3.0 * rec.covariance.sigma_yaw().to_degrees();
        let (odo_yaw, gt_yaw) = (yaw.odo.to_degrees(), yaw.gt.to_degrees());
        Frame {
            ape,
            rpe,
            raw: [
                s.t,
                s.angle_l,
                s.angle_r,
                s.gt_world.x,
                s.gt_world.y,
                s.gt_world.yaw,
            ],
            run: changed.then_some(run),
            t: rec.t,
            step: rec.step as i64,
            series: Series::ALL.map(|s| s.value(rec)),
            yaw_unwrapped: [odo_yaw, gt_yaw, odo_yaw + band, odo_yaw - band],
            offset: [offset.x, offset.y],
            segments,
            arrows,
            labels,
            yaw_limits: rec.step.is_multiple_of(YAW_LIMITS_EVERY),
            bases: [rigid(rec.gt), rigid(rec.odo)],
            chain_end: rigid(rec.odo),
            file_tab5,
            floor,
            offset_arrow: (
                Track::E2.drawn_point(rec).map(|v| v as f32),
                [offset.x as f32, offset.y as f32],
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unwrapping_goes_on_through_180_degrees() {
        // 179° then −179° (wrapped): 2° further, at 181°, not 358° back.
        let a = 179f64.to_radians();
        let b = unwrap_after(a, (-179f64).to_radians());
        assert!((b.to_degrees() - 181.0).abs() < 1e-9, "{}", b.to_degrees());
        // Two whole turns counter-clockwise in 10° steps end at 720°.
        let mut yaw = 0.0;
        for k in 1..=72 {
            yaw = unwrap_after(yaw, wrap_pi((10.0 * k as f64).to_radians()));
        }
        assert!(
            (yaw.to_degrees() - 720.0).abs() < 1e-9,
            "{}",
            yaw.to_degrees()
        );
        // And back the other way.
        assert!((unwrap_after(yaw, 0.0) - yaw).abs() < 1e-9);
        // Clockwise through −180°: from −179° to 179° (wrapped) is −181°.
        assert!((unwrap_after(-a, a).to_degrees() + 181.0).abs() < 1e-9);
    }
}
