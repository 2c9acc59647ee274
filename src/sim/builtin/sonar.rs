//! The P3DX's 16 ultrasonic sensors, ray-cast against the arena.
//!
//! Sensor positions and headings are the Pioneer's sonar ring (front 1..8 from left to right,
//! rear 9..16 from right to left), in the robot frame (x forward, y left), metres and degrees.
//! A real sonar is a cone, so each reading is the nearest of a small fan of rays.

use super::world::{RayHit, World};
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
    let mut out = [None; 16];
    for (i, slot) in out.iter_mut().enumerate() {
        *slot = echo(world, pose, i).map(|e| e.distance);
    }
    out
}

/// What one sensor detects: the nearest hit of its fan of rays.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Echo {
    pub distance: f64,
    /// The ray's direction relative to the sensor's heading, radians (counter-clockwise).
    pub off_axis: f64,
    pub hit: RayHit,
}

/// Sensor `index` (0..16, the stock scene's `ultrasonicSensor[index]`) of a robot at `pose`.
pub fn echo(world: &World, pose: Pose2, index: usize) -> Option<Echo> {
    let (x, y, heading_deg) = LAYOUT[index];
    let (s, c) = pose.yaw.sin_cos();
    let origin = DVec2::new(pose.x + c * x - s * y, pose.y + s * x + c * y);
    (0..RAYS_PER_SENSOR)
        .filter_map(|i| {
            let frac = i as f64 / (RAYS_PER_SENSOR - 1) as f64 * 2.0 - 1.0;
            let off_axis = (frac * CONE_HALF_ANGLE_DEG).to_radians();
            // Summed in degrees first, as the readings always were: adding the two angles in
            // radians rounds differently, and the arena's Braitenberg drive steers by the
            // readings, so its path was no longer the same value for value from step 185 on
            // (by 1e-13 m after 60 s; tests/builtin_sim.rs pins the end of that run).
            let a = pose.yaw + (heading_deg + frac * CONE_HALF_ANGLE_DEG).to_radians();
            world
                .raycast_hit(origin, DVec2::from_angle(a), RANGE)
                .map(|hit| Echo {
                    distance: hit.distance,
                    off_axis,
                    hit,
                })
        })
        .min_by(|a, b| a.distance.total_cmp(&b.distance))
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
        // The echo behind a reading: the east wall (shape 3), its normal facing the robot, the
        // nearest ray the one straight along x (sensor 4 looks 10° left, its cone reaches 0°).
        let e = echo(&world, Pose2::new(1.5, 0.0, 0.0), 3).unwrap();
        assert_eq!(Some(e.distance), r[3]);
        assert_eq!(e.hit.shape, 3);
        assert_eq!(e.hit.normal, DVec2::NEG_X);
        assert!((e.off_axis + 10f64.to_radians()).abs() < 1e-12);
        assert!((e.distance - 0.334).abs() < 1e-12);
    }
}
