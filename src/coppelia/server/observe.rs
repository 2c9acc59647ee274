//! The twin as an observer's source: what its clients saw of each simulation step, and what
//! they did during it — for a host (`odolab check`) that runs the twin in-process while a
//! student's program drives it.
//!
//! A *window* is the stretch of a run in which the simulation shows one state: from a start
//! (step 0, the scene's initial state) or a step, to the next step or the stop. Everything a
//! client reads in a window is that state; everything it publishes there (an estimate for that
//! state's time) is a reaction to it. At the end of each window the twin sends one
//! [`Observation`] on the channel given in [`super::TwinOptions::observer`]:
//! - `sample`: the state the window showed — sim time, the measured wheel velocities and
//!   angles every client was served, the ground-truth pose of the base in the world;
//! - `reads`: each `sim.getJointVelocity` / `sim.getJointPosition` answered in the window, by
//!   client, in order (so a host can integrate the *reference* odometry from exactly the
//!   readings a program received, and tell whether it read them at all);
//! - `targets`: the last `sim.setJointTargetVelocity` per motor, in force at the window's end;
//! - `signals`: every signal as it stood at the window's end (`signal.odolab.pose` through
//!   [`super::signals::Signals::scene`], legacy `odolab.x` through
//!   [`super::signals::Signals::legacy_float`]).
//!
//! The twin's thread sends with `send`: with a bounded channel it waits while the channel is
//! full (so the host misses no step, and slows the twin if it falls behind); a host that is
//! gone (the receiver dropped) is ignored. Nothing is sent, and nothing is collected, without an
//! observer.

use super::signals::Signals;
use crate::sim::Sample;

/// Where observations go.
pub type Observer = crossbeam_channel::Sender<Observation>;

/// Which motor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Motor {
    Left,
    Right,
}

/// What a wheel read returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// `sim.getJointVelocity`, rad/s.
    Velocity,
    /// `sim.getJointPosition`, rad.
    Position,
}

/// One wheel reading served to a client.
#[derive(Debug, Clone, PartialEq)]
pub struct WheelRead {
    /// The client's uuid.
    pub client: String,
    pub motor: Motor,
    pub quantity: Quantity,
    pub value: f64,
}

/// How a window ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WindowEnd {
    /// The simulation took its next step.
    Stepped,
    /// The simulation stopped (a client's `sim.stopSimulation`, or `--stop-after`).
    Stopped,
}

/// One window of a run: see the module's documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Counts starts: a new run after a stop has the next number (the first run is 1).
    pub run: u64,
    /// Steps taken before the window (0: the state at start).
    pub step: u64,
    /// The state the window showed.
    pub sample: Sample,
    pub reads: Vec<WheelRead>,
    /// Reads left out of `reads` past [`MAX_READS_PER_WINDOW`].
    pub reads_dropped: u64,
    /// (left, right) rad/s, `None` for a motor no client has set in this run.
    pub targets: [Option<f64>; 2],
    pub signals: Signals,
    pub end: WindowEnd,
}

/// The most reads one observation keeps (a program reads a few per step).
pub const MAX_READS_PER_WINDOW: usize = 4096;

/// What the twin collects for the current window.
#[derive(Debug, Default)]
pub(super) struct Window {
    pub reads: Vec<WheelRead>,
    pub dropped: u64,
}

impl Window {
    pub fn read(&mut self, client: &str, motor: Motor, quantity: Quantity, value: f64) {
        if self.reads.len() < MAX_READS_PER_WINDOW {
            self.reads.push(WheelRead {
                client: client.to_owned(),
                motor,
                quantity,
                value,
            });
        } else {
            self.dropped += 1;
        }
    }
}
