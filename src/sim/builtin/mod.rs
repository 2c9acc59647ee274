//! The embedded P3DX simulator: odolab's default source, and the engine behind `serve-sim`.
//!
//! It reports what CoppeliaSim's stock P3DX reports (nominal R, L_half and dt; joint velocity
//! measured as the joint-angle change over the step / Δt, plus noise; joint angles wrapped like a
//! cyclic revolute joint), while the robot it moves differs from the nominal one in the ways the
//! scene sets — so odometry drifts from ground truth, as on a real robot.

pub mod physics;
pub mod scene;
pub mod sonar;
pub mod world;

use crate::frames::{Pose2, to_initial_frame, wrap_pi};
use crate::odometry::WheelGeometry;
use crate::sim::arena::Arena;
use crate::sim::drive::{Drive, Program};
use crate::sim::{Geometry, Sample, SimEvent, Simulator};
use glam::DVec2;
use physics::{Physics, RobotState};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use scene::Scene;
use world::World;

/// The built-in simulator, stepped one nominal `dt` at a time.
#[derive(Debug, Clone)]
pub struct BuiltinSim {
    scene: Scene,
    physics: Physics,
    program: Program,
    state: RobotState,
    rng: ChaCha8Rng,
    seed: u64,
    step: u64,
    substeps: u32,
    /// Wheel targets set from outside (a remote client's setJointTargetVelocity); they take over
    /// that wheel from the drive program.
    target_override: [Option<f64>; 2],
    /// What the last step reported (read many times, drawn once).
    last: Sample,
    /// The robot's pose in the world at the start: the origin of the initial frame.
    start: Pose2,
    /// The base's world-frame velocity over the last step: (vx, vy) m/s and yaw rate rad/s.
    velocity: (DVec2, f64),
}

impl BuiltinSim {
    /// A simulator for `scene`, with the noise seeded by `seed` (the scene's own seed if None).
    pub fn new(scene: Scene, seed: Option<u64>) -> Self {
        let seed = seed.unwrap_or(scene.seed);
        let world = World::from_scene(&scene);
        let physics = Physics::new(scene.truth, world, scene.robot.substep);
        let program = Program::from_drive(&scene.drive, Self::nominal(&scene).wheels());
        let substeps = (scene.robot.dt / scene.robot.substep).round() as u32;
        let start = Pose2::new(
            scene.start.x,
            scene.start.y,
            wrap_pi(scene.start.yaw_deg.to_radians()),
        );
        let state = RobotState {
            pose: start,
            omega_l: 0.0,
            omega_r: 0.0,
            angle_l: 0.0,
            angle_r: 0.0,
        };
        let last = Sample {
            gt_world: start,
            ..Sample::default()
        };
        Self {
            scene,
            physics,
            program,
            state,
            rng: ChaCha8Rng::seed_from_u64(seed),
            seed,
            step: 0,
            substeps,
            target_override: [None, None],
            last,
            start,
            velocity: (DVec2::ZERO, 0.0),
        }
    }

    fn nominal(scene: &Scene) -> Geometry {
        Geometry {
            wheel_radius: scene.robot.wheel_radius,
            half_track: scene.robot.half_track,
            dt: scene.robot.dt,
        }
    }

    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The true robot state now.
    pub fn state(&self) -> &RobotState {
        &self.state
    }

    pub fn world(&self) -> &World {
        self.physics.world()
    }

    /// What the last step reported (the initial state before the first step).
    pub fn current(&self) -> Sample {
        self.last
    }

    /// Steps taken since the start.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// Moves the robot to `pose` (world frame) at once, as a teleport: the wheels keep turning
    /// as they did, and what the simulator reports as ground truth is the new pose from now on.
    pub fn teleport(&mut self, pose: Pose2) {
        let pose = Pose2::new(pose.x, pose.y, wrap_pi(pose.yaw));
        self.state.pose = pose;
        self.last.gt_world = pose;
    }

    /// The base's world-frame velocity over the last step: ((vx, vy) m/s, yaw rate rad/s).
    pub fn base_velocity(&self) -> (DVec2, f64) {
        self.velocity
    }

    /// Takes wheel `side` (0 left, 1 right) away from the drive program and holds it at
    /// `target` rad/s.
    pub fn set_wheel_target(&mut self, side: usize, target: f64) {
        self.target_override[side] = Some(target);
    }

    /// The target the drive program (or an override) gives each wheel for the coming step.
    fn targets(&self, t: f64) -> (f64, f64) {
        let (l, r) = match &self.program {
            Program::Braitenberg(b) => b.command(&sonar::read(self.world(), self.state.pose)),
            Program::Scripted(s) => s.command(t, self.scene.robot.dt),
        };
        (
            self.target_override[0].unwrap_or(l),
            self.target_override[1].unwrap_or(r),
        )
    }

    /// Advances exactly one nominal step and returns what the simulator reports for it.
    pub fn advance(&mut self) -> Sample {
        let dt = self.scene.robot.dt;
        let t0 = self.step as f64 * dt;
        let (target_l, target_r) = self.targets(t0);
        let (start_l, start_r) = (self.state.angle_l, self.state.angle_r);
        let from = self.state.pose;
        for _ in 0..self.substeps {
            self.physics.substep(&mut self.state, target_l, target_r);
        }
        self.step += 1;
        let to = self.state.pose;
        self.velocity = (
            DVec2::new(to.x - from.x, to.y - from.y) / dt,
            wrap_pi(to.yaw - from.yaw) / dt,
        );
        // Like CoppeliaSim: the joint velocity is the angle change over the step / Δt, and the
        // measurement carries a little noise.
        let sigma = self.scene.truth.velocity_noise;
        let noise_l: f64 = StandardNormal.sample(&mut self.rng);
        let noise_r: f64 = StandardNormal.sample(&mut self.rng);
        self.last = Sample {
            // Time from the step count, not accumulated, so it never drifts.
            t: self.step as f64 * dt,
            omega_l: (self.state.angle_l - start_l) / dt + sigma * noise_l,
            omega_r: (self.state.angle_r - start_r) / dt + sigma * noise_r,
            angle_l: wrap_pi(self.state.angle_l),
            angle_r: wrap_pi(self.state.angle_r),
            gt_world: self.state.pose,
        };
        self.last
    }
}

impl Simulator for BuiltinSim {
    fn geometry(&self) -> Geometry {
        Self::nominal(&self.scene)
    }

    fn name(&self) -> String {
        self.scene.name.clone()
    }

    /// The world's floor and shapes seen from where the robot starts.
    fn arena(&self) -> Option<Arena> {
        let start = self.start;
        let to_initial = |p: DVec2| to_initial_frame(start, Pose2::new(p.x, p.y, 0.0)).position();
        let world = self.world();
        Some(Arena {
            floor: world.floor_corners().map(|c| c.map(to_initial)),
            outlines: world
                .shapes
                .iter()
                .map(|shape| shape.outline().into_iter().map(to_initial).collect())
                .collect(),
            robot_radius: self.scene.truth.collision_radius,
        })
    }

    /// The scene's `[truth]`: the wheels and track the physics drives with.
    fn true_wheels(&self) -> Option<WheelGeometry> {
        let t = &self.scene.truth;
        Some(WheelGeometry {
            wheel_radius_left: t.wheel_radius_left,
            wheel_radius_right: t.wheel_radius_right,
            half_track: t.half_track,
        })
    }

    fn drive(&self) -> Option<Drive> {
        Some(self.scene.drive)
    }

    fn provenance(&self) -> crate::sim::SourceProvenance {
        crate::sim::SourceProvenance::Builtin {
            scene: self.scene.name.clone(),
            drive: self.scene.drive.name().to_owned(),
            seed: self.seed,
        }
    }

    fn describe(&self) -> String {
        format!(
            "built-in P3DX simulator, scene `{}` (drive: {}, seed {})",
            self.scene.name,
            self.scene.drive.name(),
            self.seed
        )
    }

    fn initial(&mut self) -> anyhow::Result<Sample> {
        Ok(self.last)
    }

    fn step(&mut self) -> anyhow::Result<SimEvent> {
        Ok(SimEvent::Sample(self.advance()))
    }

    fn command_wheels(&mut self, targets: Option<(f64, f64)>) -> anyhow::Result<()> {
        self.target_override = match targets {
            Some((l, r)) => [Some(l), Some(r)],
            None => [None, None],
        };
        Ok(())
    }

    /// The scene from its start again, with the same noise seed: the same run, replayed.
    fn restart(&mut self) -> anyhow::Result<Sample> {
        *self = BuiltinSim::new(self.scene.clone(), Some(self.seed));
        Ok(self.last)
    }
}
