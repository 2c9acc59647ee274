//! The built-in arena as the viewer shows it, in the robot's initial frame: the outlines of its
//! walls and obstacles (so students see what the robot avoided), and where each path can be, so
//! the 2D views frame it from the first step — the floor (ground truth cannot leave it), grown
//! by a margin for odometry's drift, and its images under E1, E2, E3.
//!
//! Rerun's automatic 2D framing crops paths that reach far from the first data it sees, so the
//! views get explicit bounds whenever the arena is known.

use crate::frames::{Experiments, Pose2, homogeneous, to_initial_frame};
use crate::sim::builtin::world::{Shape, World};
use glam::{DMat4, DVec2};

/// What the viewer is told about the arena.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenery {
    /// Per track, in `Track::ALL` order.
    pub bounds: [Rect; 5],
    /// Closed outlines of walls and obstacles, initial frame.
    pub outlines: Vec<Vec<DVec2>>,
}

impl Scenery {
    /// The scenery of a walled arena for a robot starting at `start`; None for an open floor.
    pub fn of(world: &World, start: Pose2, experiments: &Experiments) -> Option<Scenery> {
        let floor = world.floor?;
        let to_initial = |p: DVec2| to_initial_frame(start, Pose2::new(p.x, p.y, 0.0)).position();
        let outlines = world
            .shapes
            .iter()
            .map(|shape| outline(shape).into_iter().map(to_initial).collect())
            .collect();
        Some(Scenery {
            bounds: track_bounds(floor, start, experiments),
            outlines,
        })
    }
}

/// Points of a shape's boundary, closed (the last point repeats the first).
fn outline(shape: &Shape) -> Vec<DVec2> {
    match *shape {
        Shape::Box { min, max } => vec![
            min,
            DVec2::new(max.x, min.y),
            max,
            DVec2::new(min.x, max.y),
            min,
        ],
        Shape::Cylinder { centre, radius } => (0..=48)
            .map(|i| centre + DVec2::from_angle(i as f64 / 48.0 * std::f64::consts::TAU) * radius)
            .collect(),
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

    pub fn grow(self, margin: f64) -> Rect {
        Rect {
            min: self.min - DVec2::splat(margin),
            max: self.max + DVec2::splat(margin),
        }
    }
}

/// Room left for odometry drifting outside the arena, metres.
pub const ODOMETRY_MARGIN: f64 = 0.5;

/// Bounds of each track (in [`crate::viz::paths::Track::ALL`] order: GT, ODO, E1, E2, E3) for a
/// robot confined to the world rectangle `floor` and starting at `start`.
pub fn track_bounds(floor: (DVec2, DVec2), start: Pose2, experiments: &Experiments) -> [Rect; 5] {
    let (lo, hi) = floor;
    let corners = [lo, DVec2::new(hi.x, lo.y), hi, DVec2::new(lo.x, hi.y)]
        .map(|c| to_initial_frame(start, Pose2::new(c.x, c.y, 0.0)).position());
    let image = |m: &DMat4| {
        Rect::around(corners.iter().map(|&c| {
            let q = *m * homogeneous(c);
            DVec2::new(q.x, q.y)
        }))
        .expect("four corners")
        .grow(ODOMETRY_MARGIN)
    };
    let gt = Rect::around(corners).expect("four corners");
    [
        gt,
        gt.grow(ODOMETRY_MARGIN),
        image(&experiments.r),
        image(&experiments.tr),
        image(&experiments.rt),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_of_a_square_floor_by_hand() {
        // Floor [−1, 1]², robot at the origin facing +x: GT bounds are the floor itself.
        let ex = Experiments::new(90.0, 2.0, 3.0);
        let b = track_bounds((DVec2::splat(-1.0), DVec2::splat(1.0)), Pose2::ORIGIN, &ex);
        assert!(
            b[0].min.abs_diff_eq(DVec2::splat(-1.0), 1e-12)
                && b[0].max.abs_diff_eq(DVec2::ONE, 1e-12)
        );
        // E2 = T·R·p: the rotated square moved by (2, 3), plus the margin.
        let m = ODOMETRY_MARGIN;
        assert!(
            b[3].min.abs_diff_eq(DVec2::new(1.0 - m, 2.0 - m), 1e-12),
            "{:?}",
            b[3]
        );
        // E3 = R·T·p: the square moved by (2, 3) then rotated: centre R·(2, 3) = (−3, 2).
        let centre = (b[4].min + b[4].max) / 2.0;
        assert!(centre.abs_diff_eq(DVec2::new(-3.0, 2.0), 1e-12), "{centre}");
    }

    #[test]
    fn a_rotated_start_projects_the_floor() {
        // Facing +y from (0, −1): the floor [−1, 1]² is 0..2 ahead and −1..1 to the side.
        let ex = Experiments::new(0.0, 0.0, 0.0);
        let start = Pose2::new(0.0, -1.0, std::f64::consts::FRAC_PI_2);
        let gt = track_bounds((DVec2::splat(-1.0), DVec2::splat(1.0)), start, &ex)[0];
        assert!(gt.min.abs_diff_eq(DVec2::new(0.0, -1.0), 1e-12), "{gt:?}");
        assert!(gt.max.abs_diff_eq(DVec2::new(2.0, 1.0), 1e-12), "{gt:?}");
    }
}
