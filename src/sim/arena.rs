//! What a simulator can tell the viewer about the space the robot drives in: the floor and the
//! outlines of walls and obstacles, in the robot's **initial frame** (the frame every path is
//! drawn in), so that nothing outside the simulator needs to know the world frame.

use glam::DVec2;

/// The arena, initial frame. CoppeliaSim scenes have none (odolab cannot read their geometry).
#[derive(Debug, Clone, PartialEq)]
pub struct Arena {
    /// The corners of the free floor inside the walls, in order around it (a world-aligned
    /// rectangle, rotated here by the robot's start heading); None on an open floor.
    pub floor: Option<[DVec2; 4]>,
    /// Closed outlines (last point = first) of the walls and obstacles.
    pub outlines: Vec<Vec<DVec2>>,
    /// Radius of the disc the robot occupies: where walls and obstacles stop it, metres.
    pub robot_radius: f64,
}

impl Arena {
    /// Would the robot centred at `p` (initial frame) overlap a wall or an obstacle, or reach
    /// past the floor's edge? As the simulator's collisions see it, with round obstacles taken
    /// as their outlines (48 sides: within 0.22 % of their radius).
    pub fn blocks(&self, p: DVec2) -> bool {
        let r = self.robot_radius;
        if let Some(floor) = self.floor {
            // The floor's corners go counter-clockwise: inside is to the left of every edge,
            // and the disc must stay at least r inside each.
            let outside = (0..4).any(|i| {
                let (a, b) = (floor[i], floor[(i + 1) % 4]);
                let inward = (b - a).perp().normalize();
                (p - a).dot(inward) < r
            });
            if outside {
                return true;
            }
        }
        self.outlines.iter().any(|outline| {
            let edges = outline.windows(2);
            let near = edges
                .clone()
                .any(|e| distance_to_segment(p, e[0], e[1]) < r);
            near || contains(outline, p)
        })
    }
}

/// Distance from `p` to the segment a–b.
fn distance_to_segment(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let t = if ab.length_squared() > 0.0 {
        ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * t - p).length()
}

/// Whether `p` lies inside the closed outline (even-odd rule).
fn contains(outline: &[DVec2], p: DVec2) -> bool {
    let mut inside = false;
    for e in outline.windows(2) {
        let (a, b) = (e[0], e[1]);
        if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x) {
            inside = !inside;
        }
    }
    inside
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 4 m × 2 m floor centred on (1, 0) in the initial frame, a 1 m box at (2, 0.5)…(3, 1)
    /// and a robot of radius 0.25 m.
    fn arena() -> Arena {
        let v = DVec2::new;
        Arena {
            floor: Some([v(-1.0, -1.0), v(3.0, -1.0), v(3.0, 1.0), v(-1.0, 1.0)]),
            outlines: vec![vec![
                v(2.0, 0.5),
                v(3.0, 0.5),
                v(3.0, 1.0),
                v(2.0, 1.0),
                v(2.0, 0.5),
            ]],
            robot_radius: 0.25,
        }
    }

    #[test]
    fn the_robot_is_blocked_by_the_floors_edge_and_by_obstacles_not_elsewhere() {
        let a = arena();
        let v = DVec2::new;
        assert!(!a.blocks(v(0.0, 0.0)));
        // 0.25 m from the west edge is still free; closer is not.
        assert!(!a.blocks(v(-0.75, 0.0)));
        assert!(a.blocks(v(-0.76, 0.0)));
        assert!(a.blocks(v(0.0, 0.8)));
        // The box: its edge 0.2 m away, its corner 0.3 m away (free), inside it.
        assert!(a.blocks(v(2.5, 0.3)));
        assert!(!a.blocks(v(2.0 - 0.3 / 2f64.sqrt(), 0.5 - 0.3 / 2f64.sqrt())));
        assert!(a.blocks(v(2.5, 0.75)));
        // Rotated floors (a start heading of 90°) are checked the same way.
        let turned = Arena {
            floor: a.floor.map(|c| c.map(|p| v(-p.y, p.x))),
            outlines: vec![],
            robot_radius: 0.25,
        };
        assert!(!turned.blocks(v(0.0, -0.75)));
        assert!(turned.blocks(v(0.0, -0.76)));
    }
}
