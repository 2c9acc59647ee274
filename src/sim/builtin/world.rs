//! The arena's geometry: walls and obstacles as axis-aligned boxes and cylinders, with the two
//! queries the simulator needs — does a disc overlap anything (collisions), and how far does a ray
//! travel before it hits something (sonar).

use super::scene::{ObstacleSpec, Scene};
use glam::DVec2;

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// Axis-aligned box given by its min and max corners.
    Box {
        min: DVec2,
        max: DVec2,
    },
    Cylinder {
        centre: DVec2,
        radius: f64,
    },
}

impl Shape {
    /// Points of the shape's boundary, closed (the last point repeats the first).
    pub fn outline(&self) -> Vec<DVec2> {
        match *self {
            Shape::Box { min, max } => vec![
                min,
                DVec2::new(max.x, min.y),
                max,
                DVec2::new(min.x, max.y),
                min,
            ],
            Shape::Cylinder { centre, radius } => (0..=48)
                .map(|i| {
                    centre + DVec2::from_angle(i as f64 / 48.0 * std::f64::consts::TAU) * radius
                })
                .collect(),
        }
    }

    /// The point of the shape closest to `p` (p itself when inside).
    fn closest_point(&self, p: DVec2) -> DVec2 {
        match *self {
            Shape::Box { min, max } => p.clamp(min, max),
            Shape::Cylinder { centre, radius } => {
                let d = p - centre;
                if d.length() <= radius {
                    p
                } else {
                    centre + d.normalize() * radius
                }
            }
        }
    }

    /// How far `p` must move, and in which direction, so that a disc of `radius` around it no
    /// longer overlaps the shape; `None` when it does not overlap.
    fn push_out(&self, p: DVec2, radius: f64) -> Option<DVec2> {
        let q = self.closest_point(p);
        let d = p - q;
        let dist = d.length();
        if dist >= radius {
            return None;
        }
        if dist > 1e-12 {
            return Some(d / dist * (radius - dist));
        }
        // The centre is inside the shape: leave by the nearest face.
        Some(match *self {
            Shape::Box { min, max } => {
                let exits = [
                    (p.x - min.x, DVec2::NEG_X),
                    (max.x - p.x, DVec2::X),
                    (p.y - min.y, DVec2::NEG_Y),
                    (max.y - p.y, DVec2::Y),
                ];
                let (depth, dir) = exits
                    .into_iter()
                    .min_by(|a, b| a.0.total_cmp(&b.0))
                    .expect("four faces");
                dir * (depth + radius)
            }
            Shape::Cylinder { centre, radius: r } => {
                let d = p - centre;
                let dir = if d.length() > 1e-12 {
                    d.normalize()
                } else {
                    DVec2::X
                };
                dir * (r - d.length() + radius)
            }
        })
    }

    /// Distance along the unit direction `dir` from `origin` to the shape's boundary, if hit.
    fn ray(&self, origin: DVec2, dir: DVec2) -> Option<f64> {
        match *self {
            Shape::Box { min, max } => {
                // Slab method.
                let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
                for (o, d, lo, hi) in [
                    (origin.x, dir.x, min.x, max.x),
                    (origin.y, dir.y, min.y, max.y),
                ] {
                    if d.abs() < 1e-15 {
                        if o < lo || o > hi {
                            return None;
                        }
                    } else {
                        let (a, b) = ((lo - o) / d, (hi - o) / d);
                        t0 = t0.max(a.min(b));
                        t1 = t1.min(a.max(b));
                    }
                }
                if t1 < t0 || t1 < 0.0 {
                    None
                } else {
                    Some(t0.max(0.0))
                }
            }
            Shape::Cylinder { centre, radius } => {
                let oc = origin - centre;
                let b = oc.dot(dir);
                let c = oc.length_squared() - radius * radius;
                if c <= 0.0 {
                    return Some(0.0);
                }
                let disc = b * b - c;
                if disc < 0.0 {
                    return None;
                }
                let t = -b - disc.sqrt();
                (t >= 0.0).then_some(t)
            }
        }
    }
}

/// Everything solid in the arena.
#[derive(Debug, Clone, PartialEq)]
pub struct World {
    pub shapes: Vec<Shape>,
    /// The free floor inside the walls (min, max corners), if walled.
    pub floor: Option<(DVec2, DVec2)>,
}

impl World {
    /// The floor's corners, counter-clockwise from the min corner.
    pub fn floor_corners(&self) -> Option<[DVec2; 4]> {
        self.floor
            .map(|(lo, hi)| [lo, DVec2::new(hi.x, lo.y), hi, DVec2::new(lo.x, hi.y)])
    }
}

impl World {
    pub fn from_scene(scene: &Scene) -> World {
        let a = &scene.arena;
        let mut shapes = Vec::new();
        let mut floor = None;
        if a.walls {
            let (hw, hh, t) = (a.width / 2.0, a.height / 2.0, a.wall_thickness);
            let boxed = |x0, y0, x1, y1| Shape::Box {
                min: DVec2::new(x0, y0),
                max: DVec2::new(x1, y1),
            };
            shapes.push(boxed(-hw - t, -hh - t, hw + t, -hh)); // south
            shapes.push(boxed(-hw - t, hh, hw + t, hh + t)); // north
            shapes.push(boxed(-hw - t, -hh, -hw, hh)); // west
            shapes.push(boxed(hw, -hh, hw + t, hh)); // east
            floor = Some((DVec2::new(-hw, -hh), DVec2::new(hw, hh)));
        }
        for o in &a.obstacles {
            shapes.push(match *o {
                ObstacleSpec::Box {
                    x,
                    y,
                    width,
                    height,
                } => {
                    let half = DVec2::new(width, height) / 2.0;
                    let c = DVec2::new(x, y);
                    Shape::Box {
                        min: c - half,
                        max: c + half,
                    }
                }
                ObstacleSpec::Cylinder { x, y, radius } => Shape::Cylinder {
                    centre: DVec2::new(x, y),
                    radius,
                },
            });
        }
        World { shapes, floor }
    }

    /// Does a disc of `radius` at (x, y) overlap any wall or obstacle (or lie outside the walls)?
    pub fn collides(&self, x: f64, y: f64, radius: f64) -> bool {
        let p = DVec2::new(x, y);
        if let Some((min, max)) = self.floor
            && (p.x - radius < min.x
                || p.x + radius > max.x
                || p.y - radius < min.y
                || p.y + radius > max.y)
        {
            return true;
        }
        self.shapes.iter().any(|s| s.push_out(p, radius).is_some())
    }

    /// Moves a disc from the free position `from` towards `to`: contacts push it back out along
    /// their normals (so it slides along walls); if it still overlaps something after a few
    /// rounds it stays at `from`. The result is always free when `from` is.
    pub fn resolve_motion(&self, from: DVec2, to: DVec2, radius: f64) -> DVec2 {
        let mut p = to;
        for _ in 0..4 {
            let mut moved = false;
            for s in &self.shapes {
                if let Some(push) = s.push_out(p, radius) {
                    // A hair more than needed, so the next check does not see a grazing contact.
                    p += push * (1.0 + 1e-9) + push.normalize_or_zero() * 1e-12;
                    moved = true;
                }
            }
            if !moved {
                break;
            }
        }
        if self.collides(p.x, p.y, radius) {
            from
        } else {
            p
        }
    }

    /// Distance from `origin` along the unit vector `dir` to the nearest surface, up to `max`.
    pub fn raycast(&self, origin: DVec2, dir: DVec2, max: f64) -> Option<f64> {
        self.raycast_hit(origin, dir, max).map(|h| h.distance)
    }

    /// The nearest surface along the unit vector `dir` from `origin`, up to `max`: how far,
    /// which shape (an index into [`World::shapes`]) and the surface's outward normal there.
    pub fn raycast_hit(&self, origin: DVec2, dir: DVec2, max: f64) -> Option<RayHit> {
        self.shapes
            .iter()
            .enumerate()
            .filter_map(|(i, s)| s.ray(origin, dir).map(|d| (i, d)))
            .filter(|&(_, d)| d <= max)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(shape, distance)| RayHit {
                distance,
                shape,
                normal: self.shapes[shape].normal_at(origin + dir * distance, dir),
            })
    }
}

/// Where a ray met a surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayHit {
    pub distance: f64,
    /// Index into [`World::shapes`].
    pub shape: usize,
    /// The surface's outward unit normal at the hit point (facing the ray).
    pub normal: DVec2,
}

impl Shape {
    /// The outward normal at boundary point `p`, for a ray along `dir` (a ray starting inside
    /// the shape gets the normal facing it).
    fn normal_at(&self, p: DVec2, dir: DVec2) -> DVec2 {
        let n = match *self {
            Shape::Box { min, max } => {
                // The face p lies on: the one it is closest to.
                let faces = [
                    ((p.x - min.x).abs(), DVec2::NEG_X),
                    ((p.x - max.x).abs(), DVec2::X),
                    ((p.y - min.y).abs(), DVec2::NEG_Y),
                    ((p.y - max.y).abs(), DVec2::Y),
                ];
                faces
                    .into_iter()
                    .min_by(|a, b| a.0.total_cmp(&b.0))
                    .map_or(-dir, |(_, n)| n)
            }
            Shape::Cylinder { centre, .. } => (p - centre).try_normalize().unwrap_or(-dir),
        };
        if n.dot(dir) > 0.0 { -dir } else { n }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world() -> World {
        let scene = super::super::scene::Scene::parse(
            concat!(
                "[arena]\nwidth = 4.0\nheight = 4.0\n",
                "[[arena.obstacles]]\nshape = \"cylinder\"\nx = 1.0\ny = 0.0\nradius = 0.5\n",
                "[drive]\nprogram = \"straight\"\n"
            ),
            "t",
            "t",
        )
        .unwrap();
        World::from_scene(&scene)
    }

    #[test]
    fn rays_hit_walls_and_cylinders_at_the_right_distance() {
        let w = world();
        // From the origin along +x the cylinder's near face is at 0.5.
        let d = w.raycast(DVec2::ZERO, DVec2::X, 10.0).unwrap();
        assert!((d - 0.5).abs() < 1e-12, "{d}");
        // Along −x the west wall's inner face is at 2.
        let d = w.raycast(DVec2::ZERO, DVec2::NEG_X, 10.0).unwrap();
        assert!((d - 2.0).abs() < 1e-12, "{d}");
        // Diagonally to the north-west corner: 2·√2.
        let dir = DVec2::new(-1.0, 1.0).normalize();
        let d = w.raycast(DVec2::ZERO, dir, 10.0).unwrap();
        assert!((d - 2.0 * 2f64.sqrt()).abs() < 1e-9, "{d}");
        // Out of range → nothing.
        assert!(w.raycast(DVec2::ZERO, DVec2::NEG_X, 1.0).is_none());
    }

    #[test]
    fn collisions_and_sliding() {
        let w = world();
        assert!(!w.collides(-1.0, 0.0, 0.25));
        assert!(w.collides(1.0, 0.7, 0.25)); // touching the cylinder
        assert!(w.collides(-1.9, 0.0, 0.25)); // through the west wall
        // Driving straight into the west wall stops at the wall, never past it.
        let p = w.resolve_motion(DVec2::new(-1.74, 0.3), DVec2::new(-1.80, 0.32), 0.25);
        assert!(p.x >= -1.75 && !w.collides(p.x, p.y, 0.25), "{p}");
        // ...while the motion along the wall is kept (sliding).
        assert!((p.y - 0.32).abs() < 1e-9, "{p}");
    }
}
