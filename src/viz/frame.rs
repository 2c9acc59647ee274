//! What one step looks like in the viewer: the scalar values, the new path segment of each track
//! and its pose arrow. Computed once per step and shared by the live (row) and file (column)
//! writers, so both always log the same thing.

use super::paths::{Series, Track};
use super::style::POSE_ARROW_LENGTH;
use crate::estimator::StepRecord;

/// One step, ready to log.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub t: f64,
    pub step: i64,
    /// In the order of [`Series::ALL`].
    pub series: [f64; Series::ALL.len()],
    /// Measured E3 − E2 (x, y), metres.
    pub offset: [f64; 2],
    /// In the order of [`Track::ALL`]: the segment from the previous point to this one.
    pub segments: [[[f32; 2]; 2]; 5],
    /// In the order of [`Track::ALL`]: arrow origin and vector (heading × arrow length).
    pub arrows: [([f32; 2], [f32; 2]); 5],
    /// Origin (the E2 point) and vector (E3 − E2) of the offset arrow.
    pub offset_arrow: ([f32; 2], [f32; 2]),
}

/// Turns records into frames, remembering where each path was at the previous step.
#[derive(Debug, Clone)]
pub struct Framer {
    rot_rad: f64,
    previous: Option<[[f32; 2]; 5]>,
}

impl Framer {
    /// `rot_deg` rotates the E1/E2/E3 headings along with their positions.
    pub fn new(rot_deg: f64) -> Self {
        Self {
            rot_rad: rot_deg.to_radians(),
            previous: None,
        }
    }

    /// The next path segment starts afresh (after a simulator restart).
    pub fn break_paths(&mut self) {
        self.previous = None;
    }

    pub fn frame(&mut self, rec: &StepRecord) -> Frame {
        let mut points = [[0f32; 2]; 5];
        let mut arrows = [([0f32; 2], [0f32; 2]); 5];
        for (i, track) in Track::ALL.iter().enumerate() {
            let (p, heading) = track.pose_of(rec, self.rot_rad);
            points[i] = [p[0] as f32, p[1] as f32];
            let (s, c) = heading.sin_cos();
            arrows[i] = (
                points[i],
                [
                    (c * POSE_ARROW_LENGTH) as f32,
                    (s * POSE_ARROW_LENGTH) as f32,
                ],
            );
        }
        // The first point of a path is a zero-length segment, so every step has one row.
        let previous = self.previous.unwrap_or(points);
        let segments = std::array::from_fn(|i| [previous[i], points[i]]);
        self.previous = Some(points);
        let offset = rec.experiments.e3_minus_e2();
        let e2 = Track::ALL
            .iter()
            .position(|t| *t == Track::E2)
            .expect("a track");
        Frame {
            t: rec.t,
            step: rec.step as i64,
            series: Series::ALL.map(|s| s.value(rec)),
            offset: [offset.x, offset.y],
            segments,
            arrows,
            offset_arrow: (points[e2], [offset.x as f32, offset.y as f32]),
        }
    }
}
