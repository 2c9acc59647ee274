//! Scene files (`scenes/*.toml`): the robot odometry believes in, the robot that really drives,
//! where it starts, the arena, and the drive program. Every key is documented in
//! `scenes/README.md`; every value is checked before a run starts.

use crate::sim::drive::Drive;
use serde::Deserialize;
use std::fmt;
use std::path::Path;

/// Scenes shipped inside the binary, so `--scene arena` works from any directory.
pub const EMBEDDED: &[(&str, &str)] = &[
    ("arena", include_str!("../../../scenes/arena.toml")),
    ("square-cw", include_str!("../../../scenes/square-cw.toml")),
    (
        "square-ccw",
        include_str!("../../../scenes/square-ccw.toml"),
    ),
    ("circle", include_str!("../../../scenes/circle.toml")),
    ("figure8", include_str!("../../../scenes/figure8.toml")),
];

/// The most physics sub-steps a simulation step may take (1000: 50 µs at the stock 50 ms).
pub const MAX_SUBSTEPS: u32 = 1000;

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Short name shown in the viewer (defaults to the file name).
    #[serde(default)]
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Default seed for the noise (the `--seed` flag overrides it).
    #[serde(default = "default_seed")]
    pub seed: u64,
    #[serde(default)]
    pub robot: Nominal,
    #[serde(default)]
    pub truth: Truth,
    #[serde(default)]
    pub start: Start,
    #[serde(default)]
    pub arena: Arena,
    pub drive: Drive,
}

fn default_seed() -> u64 {
    1
}

/// What the simulator reports and odometry uses: the stock CoppeliaSim P3DX.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Nominal {
    pub wheel_radius: f64,
    pub half_track: f64,
    pub dt: f64,
    pub substep: f64,
}

impl Default for Nominal {
    fn default() -> Self {
        Self {
            wheel_radius: 0.0975,
            half_track: 0.1655,
            dt: 0.05,
            substep: 0.005,
        }
    }
}

/// The robot as it really is, which odometry cannot know exactly.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Truth {
    pub wheel_radius_left: f64,
    pub wheel_radius_right: f64,
    pub half_track: f64,
    /// First-order motor lag from target to actual wheel speed, seconds (0 = none).
    pub motor_time_constant: f64,
    /// Slip ratio per m/s² of wheel-surface acceleration.
    pub slip_accel: f64,
    /// Slip ratio per rad/s of body turn rate.
    pub slip_turn: f64,
    /// Upper bound of the slip ratio.
    pub max_slip: f64,
    /// Standard deviation of the reported joint velocity noise, rad/s.
    pub velocity_noise: f64,
    /// Radius of the disc the robot occupies for collisions, metres.
    pub collision_radius: f64,
}

impl Default for Truth {
    fn default() -> Self {
        Self {
            wheel_radius_left: 0.0975,
            wheel_radius_right: 0.0975,
            half_track: 0.1655,
            motor_time_constant: 0.0,
            slip_accel: 0.0,
            slip_turn: 0.0,
            max_slip: 0.3,
            velocity_noise: 0.0,
            collision_radius: 0.26,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Start {
    pub x: f64,
    pub y: f64,
    pub yaw_deg: f64,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Arena {
    /// Surround the floor with four walls (false: an open floor).
    pub walls: bool,
    /// Inner size of the walled area, metres, centred on the world origin.
    pub width: f64,
    pub height: f64,
    pub wall_thickness: f64,
    pub obstacles: Vec<ObstacleSpec>,
}

impl Default for Arena {
    fn default() -> Self {
        Self {
            walls: true,
            width: 6.0,
            height: 6.0,
            wall_thickness: 0.1,
            obstacles: Vec::new(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(tag = "shape", rename_all = "lowercase", deny_unknown_fields)]
pub enum ObstacleSpec {
    /// An axis-aligned box: centre and full size.
    Box {
        x: f64,
        y: f64,
        width: f64,
        height: f64,
    },
    /// A vertical cylinder: centre and radius.
    Cylinder { x: f64, y: f64, radius: f64 },
}

/// A scene that could not be used: which file, which key, what is accepted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct SceneError {
    pub file: String,
    pub key: String,
    pub message: String,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.key.is_empty() {
            write!(f, "scene {}: {}", self.file, self.message)
        } else {
            write!(
                f,
                "scene {}: key `{}`: {}",
                self.file, self.key, self.message
            )
        }
    }
}

impl Scene {
    /// Loads `spec`: a path to a `.toml` file, or the name of an embedded scene.
    pub fn load(spec: &str) -> Result<Scene, SceneError> {
        let path = Path::new(spec);
        if !path.exists()
            && let Some((name, text)) = EMBEDDED.iter().find(|(n, _)| *n == spec)
        {
            return Scene::parse(text, &format!("{name} (built in)"), name);
        }
        let text = std::fs::read_to_string(path).map_err(|e| SceneError {
            file: spec.to_string(),
            key: String::new(),
            message: format!(
                "cannot read it ({e}); give a scene file path or one of: {}",
                EMBEDDED
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        })?;
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("scene");
        Scene::parse(&text, spec, stem)
    }

    /// Parses and validates scene text; `file` names it in errors, `default_name` fills `name`.
    pub fn parse(text: &str, file: &str, default_name: &str) -> Result<Scene, SceneError> {
        let de = toml::Deserializer::new(text);
        let mut scene: Scene = serde_path_to_error::deserialize(de).map_err(|e| {
            let key = e.path().to_string();
            let inner = e.into_inner();
            let line = inner
                .span()
                .map(|s| text[..s.start.min(text.len())].lines().count().max(1));
            let message = inner.message().replace('\n', " ");
            SceneError {
                file: match line {
                    Some(l) => format!("{file}:{l}"),
                    None => file.to_string(),
                },
                key: if key == "." { String::new() } else { key },
                message,
            }
        })?;
        if scene.name.is_empty() {
            scene.name = default_name.to_string();
        }
        scene.validate().map_err(|(key, message)| SceneError {
            file: file.to_string(),
            key,
            message,
        })?;
        Ok(scene)
    }

    /// Checks every value's range; returns the first offending key and what is accepted.
    fn validate(&self) -> Result<(), (String, String)> {
        let r = &self.robot;
        positive("robot.wheel_radius", r.wheel_radius, 1.0)?;
        positive("robot.half_track", r.half_track, 2.0)?;
        positive("robot.dt", r.dt, 1.0)?;
        positive("robot.substep", r.substep, r.dt)?;
        // A tiny substep divides dt "exactly" (the ratio is huge, inf or NaN) and would make every
        // step endless: the count of sub-steps is bounded as well as whole.
        let ratio = r.dt / r.substep;
        if !(ratio.round() <= MAX_SUBSTEPS as f64 && (ratio - ratio.round()).abs() <= 1e-6) {
            return Err((
                "robot.substep".into(),
                format!(
                    "{:?} does not divide robot.dt = {:?} into a whole number of sub-steps up to \
                     {MAX_SUBSTEPS}; accepted: dt / substep a whole number from 1 to {MAX_SUBSTEPS}",
                    r.substep, r.dt
                ),
            ));
        }
        let t = &self.truth;
        positive("truth.wheel_radius_left", t.wheel_radius_left, 1.0)?;
        positive("truth.wheel_radius_right", t.wheel_radius_right, 1.0)?;
        positive("truth.half_track", t.half_track, 2.0)?;
        in_range(
            "truth.motor_time_constant",
            t.motor_time_constant,
            0.0,
            10.0,
        )?;
        in_range("truth.slip_accel", t.slip_accel, 0.0, 1.0)?;
        in_range("truth.slip_turn", t.slip_turn, 0.0, 1.0)?;
        in_range("truth.max_slip", t.max_slip, 0.0, 0.9)?;
        in_range("truth.velocity_noise", t.velocity_noise, 0.0, 10.0)?;
        positive("truth.collision_radius", t.collision_radius, 2.0)?;
        in_range("start.x", self.start.x, -1e3, 1e3)?;
        in_range("start.y", self.start.y, -1e3, 1e3)?;
        in_range("start.yaw_deg", self.start.yaw_deg, -360.0, 360.0)?;
        let a = &self.arena;
        positive("arena.width", a.width, 1e3)?;
        positive("arena.height", a.height, 1e3)?;
        positive("arena.wall_thickness", a.wall_thickness, 10.0)?;
        for (i, o) in a.obstacles.iter().enumerate() {
            let k = |f: &str| format!("arena.obstacles[{i}].{f}");
            match *o {
                ObstacleSpec::Box {
                    x,
                    y,
                    width,
                    height,
                } => {
                    in_range(&k("x"), x, -1e3, 1e3)?;
                    in_range(&k("y"), y, -1e3, 1e3)?;
                    positive(&k("width"), width, 1e3)?;
                    positive(&k("height"), height, 1e3)?;
                }
                ObstacleSpec::Cylinder { x, y, radius } => {
                    in_range(&k("x"), x, -1e3, 1e3)?;
                    in_range(&k("y"), y, -1e3, 1e3)?;
                    positive(&k("radius"), radius, 1e3)?;
                }
            }
        }
        self.validate_drive()?;
        let world = super::world::World::from_scene(self);
        if world.collides(self.start.x, self.start.y, t.collision_radius) {
            return Err((
                "start".into(),
                format!(
                    "the robot (collision radius {} m) at ({}, {}) overlaps a wall or an obstacle; accepted: a free spot on the floor",
                    t.collision_radius, self.start.x, self.start.y
                ),
            ));
        }
        Ok(())
    }

    fn validate_drive(&self) -> Result<(), (String, String)> {
        match self.drive {
            Drive::Braitenberg {
                v0,
                no_detection_dist,
                max_detection_dist,
            } => {
                in_range("drive.v0", v0, -20.0, 20.0)?;
                positive(
                    "drive.no_detection_dist",
                    no_detection_dist,
                    super::sonar::RANGE,
                )?;
                positive(
                    "drive.max_detection_dist",
                    max_detection_dist,
                    no_detection_dist,
                )?;
                if max_detection_dist >= no_detection_dist {
                    return Err((
                        "drive.max_detection_dist".into(),
                        format!(
                            "{max_detection_dist} must be smaller than drive.no_detection_dist = {no_detection_dist}"
                        ),
                    ));
                }
            }
            Drive::Straight { speed } => positive("drive.speed", speed, 20.0)?,
            Drive::Square {
                side,
                speed,
                turn_speed,
                pause,
                ..
            } => {
                positive("drive.side", side, 100.0)?;
                positive("drive.speed", speed, 20.0)?;
                positive("drive.turn_speed", turn_speed, 20.0)?;
                in_range("drive.pause", pause, 0.0, 60.0)?;
            }
            Drive::Circle { radius, speed, .. } | Drive::Figure8 { radius, speed } => {
                positive("drive.radius", radius, 100.0)?;
                positive("drive.speed", speed, 20.0)?;
            }
        }
        Ok(())
    }
}

/// `0 < value <= max`, finite.
fn positive(key: &str, value: f64, max: f64) -> Result<(), (String, String)> {
    if value.is_finite() && value > 0.0 && value <= max {
        Ok(())
    } else {
        Err((
            key.to_string(),
            format!("{value:?} is out of range; accepted: a finite number > 0 and <= {max}"),
        ))
    }
}

/// `min <= value <= max`, finite.
fn in_range(key: &str, value: f64, min: f64, max: f64) -> Result<(), (String, String)> {
    if value.is_finite() && (min..=max).contains(&value) {
        Ok(())
    } else {
        Err((
            key.to_string(),
            format!("{value:?} is out of range; accepted: a finite number from {min} to {max}"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> SceneError {
        Scene::parse(text, "bad.toml", "bad").expect_err("scene should be rejected")
    }

    #[test]
    fn every_embedded_scene_parses_and_validates() {
        for (name, text) in EMBEDDED {
            let s = Scene::parse(text, name, name).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(&s.name, name);
        }
    }

    #[test]
    fn scene_files_on_disk_match_the_embedded_copies() {
        for (name, text) in EMBEDDED {
            let path = format!("{}/scenes/{name}.toml", env!("CARGO_MANIFEST_DIR"));
            assert_eq!(std::fs::read_to_string(&path).unwrap(), *text, "{path}");
        }
    }

    #[test]
    fn minimal_scene_takes_stock_defaults() {
        let s = Scene::parse("[drive]\nprogram = \"straight\"\n", "m.toml", "m").unwrap();
        assert_eq!(s.robot, Nominal::default());
        assert_eq!(s.drive, Drive::Straight { speed: 2.0 });
        assert_eq!(s.name, "m");
    }

    #[test]
    fn unknown_key_is_named_with_file_and_line() {
        let e = err("[drive]\nprogram = \"straight\"\n[truth]\nhalf_trak = 0.17\n");
        let msg = e.to_string();
        // The file with the line of the offending table, the full key, and the accepted keys.
        assert!(
            msg.starts_with("scene bad.toml:3: key `truth.half_trak`"),
            "{msg}"
        );
        assert!(
            msg.contains("expected one of") && msg.contains("`half_track`"),
            "{msg}"
        );
        assert!(!msg.contains('\n'));
    }

    #[test]
    fn wrong_type_is_named() {
        let e = err("[drive]\nprogram = \"straight\"\n[robot]\ndt = \"fast\"\n");
        assert_eq!(e.key, "robot.dt", "{e}");
        assert!(
            e.to_string().contains("f64") || e.to_string().contains("float"),
            "{e}"
        );
    }

    #[test]
    fn unknown_drive_program_lists_the_accepted_ones() {
        let msg = err("[drive]\nprogram = \"zigzag\"\n").to_string();
        assert!(
            msg.contains("zigzag") && msg.contains("braitenberg"),
            "{msg}"
        );
    }

    #[test]
    fn non_finite_and_out_of_range_values_are_rejected() {
        for (text, key) in [
            ("[robot]\nwheel_radius = nan\n", "robot.wheel_radius"),
            ("[robot]\ndt = inf\n", "robot.dt"),
            ("[robot]\ndt = -0.05\n", "robot.dt"),
            ("[robot]\nsubstep = 0.003\n", "robot.substep"),
            // These divide dt "exactly" (inf or NaN ratios) but would never finish a step.
            ("[robot]\nsubstep = 1e-300\n", "robot.substep"),
            ("[robot]\nsubstep = 1e-9\n", "robot.substep"),
            ("[robot]\nsubstep = 5e-324\n", "robot.substep"),
            ("[robot]\nsubstep = 0.00001\n", "robot.substep"),
            ("[truth]\nmax_slip = 1.5\n", "truth.max_slip"),
            ("[start]\nyaw_deg = -inf\n", "start.yaw_deg"),
            (
                "[[arena.obstacles]]\nshape = \"cylinder\"\nx = 0\ny = 0\nradius = -1\n",
                "arena.obstacles[0].radius",
            ),
        ] {
            let e = err(&format!("{text}[drive]\nprogram = \"straight\"\n"));
            assert_eq!(e.key, key, "{e}");
            assert!(e.message.contains("accepted"), "{e}");
        }
    }

    #[test]
    fn start_inside_an_obstacle_is_rejected() {
        let e = err(concat!(
            "[start]\nx = 1.0\ny = 1.0\n",
            "[[arena.obstacles]]\nshape = \"box\"\nx = 1.0\ny = 1.0\nwidth = 0.5\nheight = 0.5\n",
            "[drive]\nprogram = \"straight\"\n"
        ));
        assert_eq!(e.key, "start", "{e}");
    }

    #[test]
    fn missing_file_names_the_embedded_scenes() {
        let msg = Scene::load("no/such/scene.toml").unwrap_err().to_string();
        assert!(
            msg.contains("no/such/scene.toml") && msg.contains("square-cw"),
            "{msg}"
        );
    }
}
