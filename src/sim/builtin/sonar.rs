//! The P3DX's 16 ultrasonic sensors, ray-cast against the arena.
//!
//! Sensor positions and headings are the Pioneer's sonar ring (front 1..8 from left to right,
//! rear 9..16 from right to left), in the robot frame (x forward, y left), metres and degrees.
//! A real sonar is a cone, so each reading is the nearest of a small fan of rays.

use super::world::World;
use crate::frames::Pose2;
use glam::DVec2;

/// Detection range of the stock CoppeliaSim P3DX ultrasonic sensors, metres.
pub const RANGE: f64 = 1.0;

/// Half-angle of the fan of rays that stands in for the sonar cone, degrees.
const CONE_HALF_ANGLE_DEG: f64 = 10.0;
const RAYS_PER_SENSOR: usize = 5;

/// (x, y, heading°) of sensors 1..16.
pub const LAYOUT: [(f64, f64, f64); 16] = [
    (0.069, 0.136, 90.0),
    (0.114, 0.119, 50.0),
    (0.148, 0.078, 30.0),
    (0.166, 0.027, 10.0),
    (0.166, -0.027, -10.0),
    (0.148, -0.078, -30.0),
    (0.114, -0.119, -50.0),
    (0.069, -0.136, -90.0),
    (-0.157, -0.136, -90.0),
    (-0.203, -0.119, -130.0),
    (-0.237, -0.078, -150.0),
    (-0.255, -0.027, -170.0),
    (-0.255, 0.027, 170.0),
    (-0.237, 0.078, 150.0),
    (-0.203, 0.119, 130.0),
    (-0.157, 0.136, 90.0),
];

pub use crate::sim::drive::SonarReadings;

/// Reads all 16 sensors for a robot at `pose` (world frame).
pub fn read(world: &World, pose: Pose2) -> SonarReadings {
    let (s, c) = pose.yaw.sin_cos();
    let to_world = |x: f64, y: f64| DVec2::new(pose.x + c * x - s * y, pose.y + s * x + c * y);
    let mut out = [None; 16];
    for (slot, &(x, y, heading_deg)) in out.iter_mut().zip(LAYOUT.iter()) {
        let origin = to_world(x, y);
        *slot = (0..RAYS_PER_SENSOR)
            .filter_map(|i| {
                let frac = i as f64 / (RAYS_PER_SENSOR - 1) as f64 * 2.0 - 1.0;
                let a = pose.yaw + (heading_deg + frac * CONE_HALF_ANGLE_DEG).to_radians();
                world.raycast(origin, DVec2::from_angle(a), RANGE)
            })
            .min_by(f64::total_cmp);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::builtin::scene::Scene;

    #[test]
    fn facing_a_wall_the_front_sensors_see_it_and_the_rear_do_not() {
        let scene = Scene::parse(
            "[arena]\nwidth = 4.0\nheight = 4.0\n[drive]\nprogram = \"straight\"\n",
            "t",
            "t",
        )
        .unwrap();
        let world = World::from_scene(&scene);
        // Robot at x = 1.5 facing +x: the east wall's inner face is at x = 2, 0.334 m ahead of the
        // front sensors 4 and 5 (mounted at x = 0.166).
        let r = read(&world, Pose2::new(1.5, 0.0, 0.0));
        let d4 = r[3].expect("sensor 4 sees the wall");
        assert!(d4 > 0.334 - 1e-9 && d4 < 0.34, "{d4}");
        assert!(r[4].is_some());
        for rear in &r[8..16] {
            assert!(rear.is_none(), "{r:?}");
        }
    }
}
