//! The built-in arena as the viewer shows it, in the robot's initial frame: the outlines of its
//! walls and obstacles (so students see what the robot avoided), and where each path can be, so
//! the 2D views frame it from the first step — the floor (ground truth cannot leave it), grown
//! by a margin for odometry's drift, and its images under E1, E2, E3.
//!
//! Rerun's automatic 2D framing crops paths that reach far from the first data it sees, so the
//! views get explicit bounds whenever the arena is known.

use super::paths::{PerTrack, Track};
use crate::frames::{Experiments, homogeneous};
use crate::sim::arena::Arena;
use glam::{DMat4, DVec2};

/// What the viewer is told about the arena.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenery {
    /// Where each track can be.
    pub bounds: PerTrack<Rect>,
    /// The floor's corners: where ground truth can be (E1–E3 are its images).
    pub floor: [DVec2; 4],
    /// Closed outlines of walls and obstacles, initial frame.
    pub outlines: Vec<Vec<DVec2>>,
}

impl Scenery {
    /// The scenery of a walled arena; None for an open floor (nothing bounds the paths).
    pub fn of(arena: &Arena, experiments: &Experiments) -> Option<Scenery> {
        let floor = arena.floor?;
        Some(Scenery {
            bounds: track_bounds(floor, experiments),
            floor,
            outlines: arena.outlines.clone(),
        })
    }
}

/// An axis-aligned rectangle, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    pub min: DVec2,
    pub max: DVec2,
}

impl Rect {
    pub fn point(p: DVec2) -> Rect {
        Rect { min: p, max: p }
    }

    /// The smallest rectangle holding this one and `p`.
    pub fn include(self, p: DVec2) -> Rect {
        Rect {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    pub fn around(points: impl IntoIterator<Item = DVec2>) -> Option<Rect> {
        points.into_iter().fold(None, |acc: Option<Rect>, p| {
            Some(acc.map_or(Rect::point(p), |r| r.include(p)))
        })
    }

    pub fn union(self, other: Rect) -> Rect {
        Rect {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    /// The four corners, counter-clockwise from `min`.
    pub fn corners(self) -> [DVec2; 4] {
        [
            self.min,
            DVec2::new(self.max.x, self.min.y),
            self.max,
            DVec2::new(self.min.x, self.max.y),
        ]
    }

    pub fn grow(self, margin: f64) -> Rect {
        Rect {
            min: self.min - DVec2::splat(margin),
            max: self.max + DVec2::splat(margin),
        }
    }
}

/// Room left for odometry drifting outside the arena, metres.
pub const ODOMETRY_MARGIN: f64 = 0.5;

/// Bounds of each track for a robot confined to the floor with these `corners` (initial frame).
pub fn track_bounds(corners: [DVec2; 4], experiments: &Experiments) -> PerTrack<Rect> {
    let image = |m: &DMat4| {
        Rect::around(corners.iter().map(|&c| {
            let q = *m * homogeneous(c);
            DVec2::new(q.x, q.y)
        }))
        .expect("four corners")
        .grow(ODOMETRY_MARGIN)
    };
    let gt = Rect::around(corners).expect("four corners");
    PerTrack::from_fn(|track| match track {
        Track::Gt => gt,
        Track::Odo => gt.grow(ODOMETRY_MARGIN),
        Track::E1 => image(&experiments.r),
        Track::E2 => image(&experiments.tr),
        Track::E3 => image(&experiments.rt),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_of_a_square_floor_by_hand() {
        // Floor [−1, 1]², robot at the origin facing +x: GT bounds are the floor itself.
        let ex = Experiments::new(90.0, 2.0, 3.0);
        let square = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
        let b = track_bounds(square.map(|(x, y)| DVec2::new(x, y)), &ex);
        assert!(
            b[Track::Gt].min.abs_diff_eq(DVec2::splat(-1.0), 1e-12)
                && b[Track::Gt].max.abs_diff_eq(DVec2::ONE, 1e-12)
        );
        // E2 = T·R·p: the rotated square moved by (2, 3), plus the margin.
        let m = ODOMETRY_MARGIN;
        assert!(
            b[Track::E2]
                .min
                .abs_diff_eq(DVec2::new(1.0 - m, 2.0 - m), 1e-12),
            "{:?}",
            b[Track::E2]
        );
        // E3 = R·T·p: the square moved by (2, 3) then rotated: centre R·(2, 3) = (−3, 2).
        let centre = (b[Track::E3].min + b[Track::E3].max) / 2.0;
        assert!(centre.abs_diff_eq(DVec2::new(-3.0, 2.0), 1e-12), "{centre}");
    }
}
