//! The twin's clients, by uuid, each with its own stepping state — as the CoppeliaSim add-on
//! keeps them: a stepping level, the step it wants next, and an idle timeout after which it is
//! forgotten (a client that vanished without `_*end*_` must not block stepping forever).

use super::signals::Target;
use std::collections::HashMap;
use std::time::{Duration, Instant};

/// A `sim.step` in progress: it waits for `_*executed*_` until the simulation has moved on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StepWait {
    /// The run and step the call started in.
    pub run_id: u64,
    pub from_step: u64,
    /// A stopped or paused simulation only costs one wait round.
    pub was_running: bool,
}

/// A `sim.wait(dt, simulationTime)` in progress: `sim-1.lua`'s loop `while
/// sim.getSimulationTime() - st < dt do sim.step() end`, one step (with its wait rounds) after
/// another until the time has passed — or a `sim.waitForSignal`, stepping until the signal
/// exists.
#[derive(Debug, Clone, PartialEq)]
pub enum WaitUntil {
    /// Simulation time: started at `start`, lasts `dt`.
    SimTime { start: f64, dt: f64 },
    /// System time.
    SystemTime { start: Instant, dt: f64 },
    /// A signal property (full name, `signal.x`) of a target.
    Signal(Target, String),
    /// A legacy signal: the Int32, else the float, else the string signal of that name.
    LegacySignal(String),
}

#[derive(Debug, Clone)]
pub struct ClientInfo {
    /// A pending `sim.wait`.
    pub wait_until: Option<WaitUntil>,
    /// `sim.setStepping(true)` adds one, `(false)` removes one; > 0 means stepping.
    pub stepping_level: i64,
    /// While stepping, the simulation waits until this client's `desired_step` is ahead of it.
    pub desired_step: u64,
    pub step_wait: Option<StepWait>,
    pub idle_since: Instant,
    pub timeout: Duration,
}

/// The most clients the twin remembers at once (each costs memory until it leaves or idles
/// out; a classroom needs a few dozen).
pub const MAX_CLIENTS: usize = 1024;

/// What the official client asks for when it says nothing (10 minutes).
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(600);

#[derive(Debug, Default)]
pub struct Clients {
    map: HashMap<String, ClientInfo>,
}

impl Clients {
    /// The client `uuid`, registered on first contact with its `timeout` (seconds); `None`
    /// when it is new and [`MAX_CLIENTS`] are already known.
    pub fn touch(
        &mut self,
        uuid: &str,
        now: Instant,
        timeout_s: Option<f64>,
        current_step: u64,
    ) -> Option<(&mut ClientInfo, bool)> {
        let new = !self.map.contains_key(uuid);
        if new && self.map.len() >= MAX_CLIENTS {
            return None;
        }
        let info = self
            .map
            .entry(uuid.to_owned())
            .or_insert_with(|| ClientInfo {
                wait_until: None,
                stepping_level: 0,
                desired_step: current_step,
                step_wait: None,
                idle_since: now,
                timeout: timeout_s
                    .filter(|t| t.is_finite() && *t > 0.0 && *t < 1e9)
                    .map_or(DEFAULT_TIMEOUT, Duration::from_secs_f64),
            });
        info.idle_since = now;
        Some((info, new))
    }

    pub fn get_mut(&mut self, uuid: &str) -> Option<&mut ClientInfo> {
        self.map.get_mut(uuid)
    }

    /// `_*end*_`: the client left.
    pub fn end(&mut self, uuid: &str) -> bool {
        self.map.remove(uuid).is_some()
    }

    /// Forgets clients idle for longer than their timeout; returns their uuids.
    pub fn forget_idle(&mut self, now: Instant) -> Vec<String> {
        let gone: Vec<String> = self
            .map
            .iter()
            .filter(|(_, c)| now.duration_since(c.idle_since) > c.timeout)
            .map(|(u, _)| u.clone())
            .collect();
        for u in &gone {
            self.map.remove(u);
        }
        gone
    }

    /// Whether any client is stepping (then the simulation only advances on their steps).
    pub fn any_stepping(&self) -> bool {
        self.map.values().any(|c| c.stepping_level > 0)
    }

    /// Some client waits in `sim.step`.
    pub fn any_step_waiting(&self) -> bool {
        self.map.values().any(|c| c.step_wait.is_some())
    }

    /// Every stepping client has asked for the step after `current_step`.
    pub fn steppers_ready(&self, current_step: u64) -> bool {
        self.map
            .values()
            .filter(|c| c.stepping_level > 0)
            .all(|c| c.desired_step > current_step)
    }

    /// A client's `sim.stopSimulation` resets stepping for every client; the add-on:
    /// `v.steppingLevel = 0; v.holdCalls = 0; v.desiredStep = currentStep + 10`.
    pub fn reset_stepping(&mut self, current_step: u64) {
        for c in self.map.values_mut() {
            c.stepping_level = 0;
            c.desired_step = current_step + 10;
        }
    }

    pub fn len(&self) -> usize {
        self.map.len()
    }

    pub fn is_empty(&self) -> bool {
        self.map.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn idle_clients_are_forgotten_after_their_own_timeout() {
        let mut c = Clients::default();
        let t0 = Instant::now();
        c.touch("a", t0, Some(1.0), 0).unwrap();
        c.touch("b", t0, None, 0).unwrap();
        assert!(c.forget_idle(t0 + Duration::from_millis(900)).is_empty());
        assert_eq!(c.forget_idle(t0 + Duration::from_millis(1100)), vec!["a"]);
        assert_eq!(c.len(), 1);
        assert!(c.forget_idle(t0 + Duration::from_secs(599)).is_empty());
    }

    #[test]
    fn a_stepping_client_holds_the_simulation_until_it_steps() {
        let mut c = Clients::default();
        let t0 = Instant::now();
        c.touch("a", t0, None, 5).unwrap().0.stepping_level = 1;
        assert!(!c.steppers_ready(5));
        c.get_mut("a").unwrap().desired_step = 6;
        assert!(c.steppers_ready(5));
        c.touch("b", t0, None, 5).unwrap().0.stepping_level = 1;
        assert!(!c.steppers_ready(5), "b has not stepped");
        c.reset_stepping(5);
        assert!(!c.any_stepping());
    }
}
