//! The twin's simulation run: stopped, running or paused, like CoppeliaSim's, over the built-in
//! simulator. Stopping resets the scene (as CoppeliaSim restores the scene's initial state), so
//! the next start is a fresh, identical run for the same seed.

use crate::coppelia::consts::{
    SIMULATION_ADVANCING_RUNNING, SIMULATION_PAUSED, SIMULATION_STOPPED,
};
use crate::frames::Pose2;
use crate::sim::Sample;
use crate::sim::builtin::BuiltinSim;
use crate::sim::builtin::scene::Scene;
use std::time::{Duration, Instant};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunState {
    Stopped,
    Running,
    Paused,
}

/// What asking for one more step did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Advance {
    Stepped,
    /// `--stop-after` was reached on the previous step: the twin pressed Stop instead.
    StoppedByTwin,
}

#[derive(Debug)]
pub struct Simulation {
    scene: Scene,
    seed: Option<u64>,
    sim: BuiltinSim,
    state: RunState,
    /// Steps taken in this run (CoppeliaSim's `currentStep`).
    steps: u64,
    /// Counts starts, so a step that waited across a stop and a start knows the run changed.
    run_id: u64,
    stop_after: Option<f64>,
    stop_pending: bool,
    /// When the next step is due in real time (free running, or `--realtime`).
    due: Instant,
}

impl Simulation {
    pub fn new(scene: Scene, seed: Option<u64>, stop_after: Option<f64>) -> Self {
        let sim = BuiltinSim::new(scene.clone(), seed);
        Self {
            scene,
            seed,
            sim,
            state: RunState::Stopped,
            steps: 0,
            run_id: 0,
            stop_after,
            stop_pending: false,
            due: Instant::now(),
        }
    }

    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    pub fn sim(&self) -> &BuiltinSim {
        &self.sim
    }

    pub fn sim_mut(&mut self) -> &mut BuiltinSim {
        &mut self.sim
    }

    pub fn state(&self) -> RunState {
        self.state
    }

    pub fn is_running(&self) -> bool {
        self.state == RunState::Running
    }

    pub fn steps(&self) -> u64 {
        self.steps
    }

    pub fn run_id(&self) -> u64 {
        self.run_id
    }

    pub fn dt(&self) -> f64 {
        self.scene.robot.dt
    }

    /// `sim.getSimulationState`.
    pub fn state_code(&self) -> i64 {
        match self.state {
            RunState::Stopped => SIMULATION_STOPPED,
            RunState::Running => SIMULATION_ADVANCING_RUNNING,
            RunState::Paused => SIMULATION_PAUSED,
        }
    }

    /// What the last step reported (the scene's initial state while stopped).
    pub fn current(&self) -> Sample {
        self.sim.current()
    }

    /// `sim.getSimulationTime`: 0 while stopped.
    pub fn time(&self) -> f64 {
        match self.state {
            RunState::Stopped => 0.0,
            _ => self.sim.current().t,
        }
    }

    /// Starts a stopped run or resumes a paused one; returns whether anything changed.
    pub fn start(&mut self, now: Instant) -> bool {
        match self.state {
            RunState::Running => false,
            RunState::Stopped => {
                self.state = RunState::Running;
                self.run_id += 1;
                self.steps = 0;
                self.stop_pending = false;
                self.due = now + self.step_duration();
                true
            }
            RunState::Paused => {
                self.state = RunState::Running;
                self.due = now + self.step_duration();
                true
            }
        }
    }

    pub fn pause(&mut self) -> bool {
        if self.state == RunState::Running {
            self.state = RunState::Paused;
            true
        } else {
            false
        }
    }

    /// Ends the run and restores the scene's initial state.
    pub fn stop(&mut self) -> bool {
        if self.state == RunState::Stopped {
            return false;
        }
        self.state = RunState::Stopped;
        self.steps = 0;
        self.stop_pending = false;
        self.sim = BuiltinSim::new(self.scene.clone(), self.seed);
        true
    }

    /// Places the robot base at `pose` (world frame). While stopped this changes the scene
    /// itself (the next run starts there, as a pose set in CoppeliaSim's stopped scene is
    /// saved with it); during a run it is a teleport the ground truth follows, undone by the
    /// stop like everything a run changes.
    pub fn place_base(&mut self, pose: Pose2) {
        if self.state == RunState::Stopped {
            self.scene.start.x = pose.x;
            self.scene.start.y = pose.y;
            self.scene.start.yaw_deg = pose.yaw.to_degrees();
            self.sim = BuiltinSim::new(self.scene.clone(), self.seed);
        } else {
            self.sim.teleport(pose);
        }
    }

    fn step_duration(&self) -> Duration {
        Duration::from_secs_f64(self.dt())
    }

    /// Whether a real-time step is due.
    pub fn due(&self, now: Instant) -> bool {
        now >= self.due
    }

    pub fn until_due(&self, now: Instant) -> Duration {
        self.due.saturating_duration_since(now)
    }

    /// One step, or the twin's own Stop once `--stop-after` has been reached.
    pub fn advance(&mut self, now: Instant) -> Advance {
        if self.stop_pending {
            self.stop();
            return Advance::StoppedByTwin;
        }
        self.sim.advance();
        self.steps += 1;
        // Real-time pacing: the next step is due one dt later, but after a long hold-up (a
        // slow client) start afresh instead of rushing through the missed steps.
        self.due += self.step_duration();
        if self.due + self.step_duration() < now {
            self.due = now + self.step_duration();
        }
        if let Some(limit) = self.stop_after
            && self.sim.current().t >= limit - 1e-9
        {
            self.stop_pending = true;
        }
        Advance::Stepped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stop_after_lets_the_last_step_be_read_then_stops_on_the_next() {
        let scene = Scene::load("circle").unwrap();
        let mut s = Simulation::new(scene, None, Some(0.5));
        let now = Instant::now();
        assert_eq!(s.state_code(), SIMULATION_STOPPED);
        assert!(s.start(now));
        for i in 1..=10 {
            assert_eq!(s.advance(now), Advance::Stepped);
            assert!((s.time() - 0.05 * i as f64).abs() < 1e-12);
        }
        assert_eq!(s.state_code(), SIMULATION_ADVANCING_RUNNING);
        assert_eq!(s.advance(now), Advance::StoppedByTwin);
        assert_eq!(s.state_code(), SIMULATION_STOPPED);
        assert_eq!(s.time(), 0.0);
        // A new start is a fresh run.
        assert!(s.start(now));
        assert_eq!(s.advance(now), Advance::Stepped);
        assert!((s.time() - 0.05).abs() < 1e-12);
    }

    #[test]
    fn pause_and_resume_keep_the_run() {
        let scene = Scene::load("circle").unwrap();
        let mut s = Simulation::new(scene, None, None);
        let now = Instant::now();
        assert!(!s.pause(), "nothing to pause while stopped");
        s.start(now);
        s.advance(now);
        assert!(s.pause());
        assert_eq!(s.state_code(), SIMULATION_PAUSED);
        assert!((s.time() - 0.05).abs() < 1e-12);
        let id = s.run_id();
        assert!(s.start(now));
        assert_eq!(s.run_id(), id, "resuming is not a new run");
        assert!(s.stop());
        assert!(!s.stop());
    }
}
