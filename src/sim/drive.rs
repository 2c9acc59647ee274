//! Drive programs: what wheel speeds the robot is told to turn at, once per simulation step.
//!
//! A scene file names its program and parameters ([`Drive`]); `--drive` names one of the
//! scripted programs for a CoppeliaSim robot ([`DriveProgram`]). The scripted programs
//! (straight, square, circle, figure8) are open-loop schedules planned with the *nominal*
//! geometry — like a real controller, they do not know the robot's true wheel radii or track — so
//! the same schedule drives the built-in simulator and a CoppeliaSim robot. Braitenberg is the
//! stock P3DX child script, reacting to the 16 sonars.

use crate::odometry::WheelGeometry;
use serde::Deserialize;
use std::f64::consts::{FRAC_PI_2, TAU};

/// Distance seen by each of the P3DX's 16 sonars (None: nothing in range).
pub type SonarReadings = [Option<f64>; 16];

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Turn {
    /// Counter-clockwise (left turns).
    Ccw,
    /// Clockwise (right turns).
    Cw,
}

impl Turn {
    /// +1 for left (counter-clockwise), −1 for right.
    pub fn sign(self) -> f64 {
        match self {
            Turn::Ccw => 1.0,
            Turn::Cw => -1.0,
        }
    }
}

fn ccw() -> Turn {
    Turn::Ccw
}

/// The drive program and its parameters. Wheel speeds are in rad/s.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(tag = "program", rename_all = "lowercase", deny_unknown_fields)]
pub enum Drive {
    /// The stock P3DX Braitenberg obstacle avoidance (16 sonars).
    Braitenberg {
        #[serde(default = "default_v0")]
        v0: f64,
        #[serde(default = "default_no_detection")]
        no_detection_dist: f64,
        #[serde(default = "default_max_detection")]
        max_detection_dist: f64,
    },
    /// Straight ahead at `speed`.
    Straight {
        #[serde(default = "default_speed")]
        speed: f64,
    },
    /// The UMBmark square: `side` metres, 90° turns in place, `pause` seconds between moves.
    Square {
        #[serde(default = "default_side")]
        side: f64,
        #[serde(default = "ccw")]
        direction: Turn,
        #[serde(default = "default_speed")]
        speed: f64,
        #[serde(default = "default_turn_speed")]
        turn_speed: f64,
        #[serde(default = "default_pause")]
        pause: f64,
    },
    /// A circle of `radius` metres at a mean wheel speed of `speed`.
    Circle {
        #[serde(default = "default_radius")]
        radius: f64,
        #[serde(default = "default_speed")]
        speed: f64,
        #[serde(default = "ccw")]
        direction: Turn,
    },
    /// Two tangent circles of `radius`, the first to the left, then to the right.
    Figure8 {
        #[serde(default = "default_radius")]
        radius: f64,
        #[serde(default = "default_speed")]
        speed: f64,
    },
}

fn default_v0() -> f64 {
    2.0
}
fn default_no_detection() -> f64 {
    0.5
}
fn default_max_detection() -> f64 {
    0.2
}
fn default_speed() -> f64 {
    2.0
}
fn default_side() -> f64 {
    4.0
}
fn default_turn_speed() -> f64 {
    1.0
}
fn default_pause() -> f64 {
    0.5
}
fn default_radius() -> f64 {
    1.0
}

impl Drive {
    pub fn name(&self) -> &'static str {
        match self {
            Drive::Braitenberg { .. } => "braitenberg",
            Drive::Straight { .. } => "straight",
            Drive::Square { .. } => "square",
            Drive::Circle { .. } => "circle",
            Drive::Figure8 { .. } => "figure8",
        }
    }
}

/// A scripted program `--drive` can command a CoppeliaSim robot with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DriveProgram {
    Straight,
    Square,
    Circle,
    Figure8,
}

impl DriveProgram {
    /// The program with the default parameters a scene file that only names it gets.
    pub fn drive(self) -> Drive {
        match self {
            DriveProgram::Straight => Drive::Straight {
                speed: default_speed(),
            },
            DriveProgram::Square => Drive::Square {
                side: default_side(),
                direction: ccw(),
                speed: default_speed(),
                turn_speed: default_turn_speed(),
                pause: default_pause(),
            },
            DriveProgram::Circle => Drive::Circle {
                radius: default_radius(),
                speed: default_speed(),
                direction: ccw(),
            },
            DriveProgram::Figure8 => Drive::Figure8 {
                radius: default_radius(),
                speed: default_speed(),
            },
        }
    }
}

/// The stock P3DX Braitenberg weights for sensors 1..16 (the rear ring does not steer).
const BRAITENBERG_L: [f64; 16] = [
    -0.2, -0.4, -0.6, -0.8, -1.0, -1.2, -1.4, -1.6, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
];
const BRAITENBERG_R: [f64; 16] = [
    -1.6, -1.4, -1.2, -1.0, -0.8, -0.6, -0.4, -0.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
];

/// The stock obstacle avoidance: `wheel = v0 + Σ w·detect`, with
/// `detect = 1 − (d − max)/(no − max)` for d < no (d clamped at max), else 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Braitenberg {
    pub v0: f64,
    pub no_detection_dist: f64,
    pub max_detection_dist: f64,
}

impl Braitenberg {
    /// (left, right) wheel target speeds in rad/s.
    pub fn command(&self, sonar: &SonarReadings) -> (f64, f64) {
        let (mut left, mut right) = (self.v0, self.v0);
        for (i, reading) in sonar.iter().enumerate() {
            let detect = match *reading {
                Some(d) if d < self.no_detection_dist => {
                    let d = d.max(self.max_detection_dist);
                    1.0 - (d - self.max_detection_dist)
                        / (self.no_detection_dist - self.max_detection_dist)
                }
                _ => 0.0,
            };
            left += BRAITENBERG_L[i] * detect;
            right += BRAITENBERG_R[i] * detect;
        }
        (left, right)
    }
}

/// One phase of a scripted program: hold these wheel speeds for `duration` seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phase {
    pub duration: f64,
    pub left: f64,
    pub right: f64,
}

/// A cyclic schedule of phases (repeats forever).
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    phases: Vec<Phase>,
    period: f64,
}

impl Schedule {
    pub fn new(phases: Vec<Phase>) -> Self {
        let period = phases.iter().map(|p| p.duration).sum();
        Self { phases, period }
    }

    /// The wheel speeds to hold over the step [t, t + dt]: the schedule's time average over the
    /// step, so that phase boundaries that fall inside a step are honoured exactly on average
    /// (a square's legs come out the planned length, not rounded to whole steps).
    pub fn command(&self, t: f64, dt: f64) -> (f64, f64) {
        if dt <= 0.0 {
            return self.at(t);
        }
        let (l, r) = (self.integral(t + dt), self.integral(t));
        ((l.0 - r.0) / dt, (l.1 - r.1) / dt)
    }

    /// The wheel speeds in force at time `t`.
    pub fn at(&self, t: f64) -> (f64, f64) {
        let mut tau = t.rem_euclid(self.period);
        for p in &self.phases {
            if tau < p.duration {
                return (p.left, p.right);
            }
            tau -= p.duration;
        }
        let last = self.phases.last().expect("a schedule has phases");
        (last.left, last.right)
    }

    /// ∫₀ᵗ wheel speeds (left, right) — wheel angle commanded by time t.
    fn integral(&self, t: f64) -> (f64, f64) {
        let cycles = (t / self.period).floor();
        let per_cycle = self.phases.iter().fold((0.0, 0.0), |a, p| {
            (a.0 + p.left * p.duration, a.1 + p.right * p.duration)
        });
        let mut acc = (cycles * per_cycle.0, cycles * per_cycle.1);
        let mut tau = t - cycles * self.period;
        for p in &self.phases {
            let span = tau.min(p.duration);
            if span <= 0.0 {
                break;
            }
            acc.0 += p.left * span;
            acc.1 += p.right * span;
            tau -= span;
        }
        acc
    }

    pub fn period(&self) -> f64 {
        self.period
    }
}

/// A drive program ready to run.
#[derive(Debug, Clone, PartialEq)]
pub enum Program {
    Braitenberg(Braitenberg),
    Scripted(Schedule),
}

impl Program {
    /// Builds the program a scene asks for, planned with the nominal `geometry`.
    pub fn from_drive(drive: &Drive, geometry: WheelGeometry) -> Program {
        let (r, l) = (geometry.mean_radius(), geometry.half_track);
        let arc = |radius: f64, speed: f64, turn: f64, duration: f64| {
            let v = speed * r;
            let (left, right) = geometry.wheel_speeds(v, turn * v / radius);
            Phase {
                duration,
                left,
                right,
            }
        };
        match *drive {
            Drive::Braitenberg {
                v0,
                no_detection_dist,
                max_detection_dist,
            } => Program::Braitenberg(Braitenberg {
                v0,
                no_detection_dist,
                max_detection_dist,
            }),
            Drive::Straight { speed } => Program::Scripted(Schedule::new(vec![Phase {
                duration: 1.0,
                left: speed,
                right: speed,
            }])),
            Drive::Square {
                side,
                direction,
                speed,
                turn_speed,
                pause,
            } => {
                let forward = Phase {
                    duration: side / (speed * r),
                    left: speed,
                    right: speed,
                };
                // Turning in place: ω = R·turn_speed/L, a quarter turn takes (π/2)·L/(R·turn_speed).
                let s = direction.sign();
                let turn = Phase {
                    duration: FRAC_PI_2 * l / (r * turn_speed),
                    left: -s * turn_speed,
                    right: s * turn_speed,
                };
                let still = Phase {
                    duration: pause,
                    left: 0.0,
                    right: 0.0,
                };
                let leg = [forward, still, turn, still];
                Program::Scripted(Schedule::new(
                    leg.iter()
                        .cycle()
                        .take(16)
                        .copied()
                        .filter(|p| p.duration > 0.0)
                        .collect(),
                ))
            }
            Drive::Circle {
                radius,
                speed,
                direction,
            } => {
                let lap = TAU * radius / (speed * r);
                Program::Scripted(Schedule::new(vec![arc(
                    radius,
                    speed,
                    direction.sign(),
                    lap,
                )]))
            }
            Drive::Figure8 { radius, speed } => {
                let lap = TAU * radius / (speed * r);
                Program::Scripted(Schedule::new(vec![
                    arc(radius, speed, Turn::Ccw.sign(), lap),
                    arc(radius, speed, Turn::Cw.sign(), lap),
                ]))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::Pose2;
    use crate::odometry::{InputMode, Integrator, Odometry, WheelReading};

    const GEOM: WheelGeometry = WheelGeometry::symmetric(0.0975, 0.1655);

    /// Runs a scripted program through ideal odometry (exact arcs) for exactly `duration`
    /// seconds (the last step is shortened to land on it).
    fn ideal_path(program: &Program, duration: f64, dt: f64) -> Pose2 {
        let Program::Scripted(s) = program else {
            panic!("scripted")
        };
        let mut odo = Odometry::new(
            GEOM,
            Integrator::Exact,
            InputMode::Velocity,
            WheelReading::default(),
        );
        let mut t = 0.0;
        while t < duration - 1e-12 {
            let next = (t + dt).min(duration);
            let (l, r) = s.command(t, next - t);
            odo.update(WheelReading {
                t: next,
                omega_l: l,
                omega_r: r,
                ..Default::default()
            });
            t = next;
        }
        odo.pose()
    }

    #[test]
    fn drive_programs_have_the_scene_file_defaults() {
        // What a scene file that only names the program gets.
        for (p, name) in [
            (DriveProgram::Straight, "straight"),
            (DriveProgram::Square, "square"),
            (DriveProgram::Circle, "circle"),
            (DriveProgram::Figure8, "figure8"),
        ] {
            let from_file: Drive = toml::from_str(&format!("program = \"{name}\"")).unwrap();
            assert_eq!(p.drive(), from_file);
            assert_eq!(p.drive().name(), name);
        }
        assert_eq!(
            DriveProgram::Square.drive(),
            Drive::Square {
                side: 4.0,
                direction: Turn::Ccw,
                speed: 2.0,
                turn_speed: 1.0,
                pause: 0.5
            }
        );
    }

    #[test]
    fn braitenberg_with_nothing_in_sight_drives_straight_at_v0() {
        let b = Braitenberg {
            v0: 2.0,
            no_detection_dist: 0.5,
            max_detection_dist: 0.2,
        };
        assert_eq!(b.command(&[None; 16]), (2.0, 2.0));
        // An obstacle at 0.35 m on sensor 1 (left side): detect = 1 − 0.15/0.3 = 0.5; the right
        // wheel slows by 1.6·0.5 and the left by 0.2·0.5, so the robot turns right, away from it.
        let mut s = [None; 16];
        s[0] = Some(0.35);
        let (l, r) = b.command(&s);
        assert!(
            (l - 1.9).abs() < 1e-12 && (r - 1.2).abs() < 1e-12,
            "{l} {r}"
        );
        // Closer than max_detection_dist counts as fully detected; beyond 0.5 m as nothing.
        s[0] = Some(0.05);
        assert!((b.command(&s).1 - 0.4).abs() < 1e-12);
        s[0] = Some(0.6);
        assert_eq!(b.command(&s), (2.0, 2.0));
    }

    #[test]
    fn ideal_square_closes_on_itself() {
        for direction in [Turn::Ccw, Turn::Cw] {
            let drive = Drive::Square {
                side: 4.0,
                direction,
                speed: 4.0,
                turn_speed: 1.0,
                pause: 0.5,
            };
            let p = Program::from_drive(&drive, GEOM);
            let Program::Scripted(s) = &p else { panic!() };
            // Planned with the same geometry that integrates it, the square is exact: after one
            // period the robot is back at the start, heading unchanged.
            let end = ideal_path(&p, s.period(), 0.05);
            assert!(
                end.x.abs() < 1e-9 && end.y.abs() < 1e-9 && end.yaw.abs() < 1e-9,
                "{end:?}"
            );
            // Half a period later it is at the opposite corner (4, ±4).
            let half = ideal_path(&p, s.period() / 2.0, 0.05);
            let y = 4.0 * direction.sign();
            assert!(
                (half.x - 4.0).abs() < 1e-6 && (half.y - y).abs() < 1e-6,
                "{half:?}"
            );
        }
    }

    #[test]
    fn ideal_circle_has_the_planned_radius() {
        let drive = Drive::Circle {
            radius: 1.5,
            speed: 2.0,
            direction: Turn::Cw,
        };
        let p = Program::from_drive(&drive, GEOM);
        let Program::Scripted(s) = &p else { panic!() };
        // A quarter lap clockwise from the origin ends at (r, −r).
        let q = ideal_path(&p, s.period() / 4.0, 0.05);
        assert!(
            (q.x - 1.5).abs() < 1e-6 && (q.y + 1.5).abs() < 1e-6,
            "{q:?}"
        );
    }

    #[test]
    fn step_average_honours_boundaries_inside_a_step() {
        let s = Schedule::new(vec![
            Phase {
                duration: 0.125,
                left: 1.0,
                right: 1.0,
            },
            Phase {
                duration: 0.125,
                left: 3.0,
                right: -1.0,
            },
        ]);
        // [0.1, 0.15]: 0.025 s at (1, 1), 0.025 s at (3, −1).
        let (l, r) = s.command(0.1, 0.05);
        assert!((l - 2.0).abs() < 1e-12 && r.abs() < 1e-12, "{l} {r}");
        // Periodic: the same one period later.
        let (l2, _) = s.command(0.35, 0.05);
        assert!((l2 - 2.0).abs() < 1e-12);
    }
}
