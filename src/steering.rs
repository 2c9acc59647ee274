//! When the stepping loop takes its next step: the pacing (sim time at `speed` × wall time) and
//! the live controls (pause, single step, restart, faster, slower, quit), between two steps.
//!
//! Every wait is sliced by [`STOP_CHECK`], so Ctrl-C (the `stop` flag) and keys are acted on
//! within that, however slow the pace.

use crate::controls::{Control, KEYS, ParamKey, Teleop};
use crate::frames::ExperimentParams;
use crate::terminal::{say, set_run_state};
use crossbeam_channel::{Receiver, RecvTimeoutError};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The slowest and fastest pace a run accepts (× real time): from a step every few minutes
/// to far beyond what any simulator here steps. The keys stay inside it; `--speed` is checked
/// against it.
pub const SPEED_RANGE: (f64, f64) = (1e-3, 1e4);

/// The longest the loop waits before it looks at the stop flag (and the keys) again.
pub const STOP_CHECK: Duration = Duration::from_millis(50);

/// What the loop does next.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Next {
    /// Take one step.
    Step,
    /// Start the simulation again (a new segment), then go on.
    Restart,
    /// Stop as Ctrl-C does.
    Quit,
    /// Hold the wheels at these targets (rad/s), or give them back to the scene (None).
    Drive(Option<(f64, f64)>),
    /// From the next step on, the experiment has these parameters.
    Experiment(ExperimentParams),
}

/// One press of `[` / `]` turns ROT_DEG by this much, degrees.
pub const ROT_STEP_DEG: f64 = 15.0;
/// One press of `t`/`T`/`y`/`Y` moves TX or TY by this much, metres.
pub const TRANSLATION_STEP_M: f64 = 0.5;

/// One press of an arrow key changes the wheel targets by this much, rad/s.
pub const TELEOP_STEP: f64 = 0.5;

/// The wheel targets teleoperation stays within, rad/s: the P3DX's top speed of about 1.2 m/s
/// on its 0.0975 m wheels.
pub const MAX_WHEEL_SPEED: f64 = 12.0;

/// Where the run stands, as the steering sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Position {
    /// Simulated seconds since the run started (all segments).
    pub elapsed: f64,
    pub step: u64,
    /// The simulator's own time at that step (the `sim_time` timeline).
    pub t: f64,
}

/// The pace and the keys of one run.
pub struct Steering {
    /// Sim seconds per wall second; None: as fast as possible.
    speed: Option<f64>,
    controls: Option<Receiver<Control>>,
    paused: bool,
    /// The wheel targets while driven by hand.
    teleop: Option<(f64, f64)>,
    /// The experiment's parameters as configured, and in force now.
    configured: ExperimentParams,
    experiment: ExperimentParams,
    /// The pace counts from here: this wall instant was this much sim time.
    anchor: (Instant, f64),
}

impl Steering {
    pub fn new(
        speed: Option<f64>,
        controls: Option<Receiver<Control>>,
        experiment: ExperimentParams,
    ) -> Self {
        let steering = Self {
            speed,
            controls,
            paused: false,
            teleop: None,
            configured: experiment,
            experiment,
            anchor: (Instant::now(), 0.0),
        };
        steering.show_state();
        steering
    }

    /// The state on the status line, when keys steer the run.
    fn show_state(&self) {
        if self.controls.is_none() {
            return;
        }
        let state = match (self.paused, self.speed) {
            (true, _) => "paused · space resumes · s steps".to_owned(),
            (false, Some(speed)) => format!("running {speed}× · ? keys"),
            (false, None) => "running · ? keys".to_owned(),
        };
        set_run_state(&state);
    }

    /// Waits until the step after `at` falls due (or a key says otherwise), acting on keys.
    pub fn next(&mut self, at: Position, stop: &AtomicBool) -> Next {
        loop {
            if stop.load(Ordering::SeqCst) {
                return Next::Quit;
            }
            let wait = if self.paused {
                STOP_CHECK
            } else {
                match self.left(at.elapsed) {
                    Some(left) if !left.is_zero() => left.min(STOP_CHECK),
                    _ => {
                        // Due now; a key already pressed still counts before the step.
                        match self.take(None) {
                            Some(control) => match self.act(control, at) {
                                Some(next) => return next,
                                None => continue,
                            },
                            None => return Next::Step,
                        }
                    }
                }
            };
            if let Some(control) = self.take(Some(wait))
                && let Some(next) = self.act(control, at)
            {
                return next;
            }
        }
    }

    /// Wall time left until sim time `elapsed` falls due; None when it never will (a pace too
    /// slow for a Duration) — the caller then just keeps waiting in slices.
    fn left(&self, elapsed: f64) -> Option<Duration> {
        let Some(speed) = self.speed else {
            return Some(Duration::ZERO);
        };
        let (wall, sim) = self.anchor;
        let due = Duration::try_from_secs_f64(((elapsed - sim) / speed).max(0.0)).ok()?;
        Some(
            wall.checked_add(due)?
                .saturating_duration_since(Instant::now()),
        )
    }

    /// The next key, waiting at most `wait` (None: not at all); sleeps `wait` without keys.
    fn take(&self, wait: Option<Duration>) -> Option<Control> {
        match (&self.controls, wait) {
            (Some(rx), None) => rx.try_recv().ok(),
            (Some(rx), Some(wait)) => match rx.recv_timeout(wait) {
                Ok(control) => Some(control),
                Err(RecvTimeoutError::Timeout) => None,
                Err(RecvTimeoutError::Disconnected) => {
                    std::thread::sleep(wait);
                    None
                }
            },
            (None, Some(wait)) => {
                std::thread::sleep(wait);
                None
            }
            (None, None) => None,
        }
    }

    /// Acts on a key; Some when the loop should do something now.
    fn act(&mut self, control: Control, at: Position) -> Option<Next> {
        match control {
            Control::TogglePause if self.paused => {
                self.paused = false;
                self.anchor = (Instant::now(), at.elapsed);
                say(&format!(
                    "odolab: resumed at step {} ({:.2} s)",
                    at.step, at.elapsed
                ));
                self.show_state();
                None
            }
            Control::TogglePause => {
                self.paused = true;
                say(&format!(
                    "odolab: paused at step {} ({:.2} s) — space resumes, s steps one",
                    at.step, at.elapsed
                ));
                self.show_state();
                None
            }
            Control::Step if self.paused => Some(Next::Step),
            Control::Step => None,
            Control::Restart => {
                self.anchor = (Instant::now(), at.elapsed);
                Some(Next::Restart)
            }
            Control::Faster | Control::Slower => {
                if let Some(speed) = self.speed {
                    let factor = if control == Control::Faster { 2.0 } else { 0.5 };
                    let new = (speed * factor).clamp(SPEED_RANGE.0, SPEED_RANGE.1);
                    self.speed = Some(new);
                    self.anchor = (Instant::now(), at.elapsed);
                    say(&format!("odolab: speed {new}× real time"));
                    self.show_state();
                }
                None
            }
            Control::Quit => Some(Next::Quit),
            Control::Experiment(key) => {
                let ExperimentParams { rot_deg, tx, ty } = self.experiment;
                let (r, m) = (ROT_STEP_DEG, TRANSLATION_STEP_M);
                self.experiment = match key {
                    ParamKey::RotDown => ExperimentParams {
                        rot_deg: rot_deg - r,
                        ..self.experiment
                    },
                    ParamKey::RotUp => ExperimentParams {
                        rot_deg: rot_deg + r,
                        ..self.experiment
                    },
                    ParamKey::TxDown => ExperimentParams {
                        tx: tx - m,
                        ..self.experiment
                    },
                    ParamKey::TxUp => ExperimentParams {
                        tx: tx + m,
                        ..self.experiment
                    },
                    ParamKey::TyDown => ExperimentParams {
                        ty: ty - m,
                        ..self.experiment
                    },
                    ParamKey::TyUp => ExperimentParams {
                        ty: ty + m,
                        ..self.experiment
                    },
                    ParamKey::Reset => self.configured,
                };
                let p = self.experiment;
                say(&format!(
                    "odolab: ROT_DEG {}, TX {}, TY {} from step {} ({:.2} s): E1, E2, E3 redrawn",
                    p.rot_deg, p.tx, p.ty, at.step, at.elapsed
                ));
                Some(Next::Experiment(p))
            }
            Control::Drive(key) => {
                let (l, r) = self.teleop.unwrap_or((0.0, 0.0));
                let step = TELEOP_STEP;
                self.teleop = match key {
                    Teleop::Forward => Some((l + step, r + step)),
                    Teleop::Back => Some((l - step, r - step)),
                    Teleop::Left => Some((l - step / 2.0, r + step / 2.0)),
                    Teleop::Right => Some((l + step / 2.0, r - step / 2.0)),
                    Teleop::Stop => Some((0.0, 0.0)),
                    Teleop::HandBack => None,
                }
                .map(|(l, r)| {
                    let bound = |w: f64| w.clamp(-MAX_WHEEL_SPEED, MAX_WHEEL_SPEED);
                    (bound(l), bound(r))
                });
                match self.teleop {
                    Some((l, r)) => say(&format!(
                        "odolab: driving by hand: left {l:+.2} rad/s, right {r:+.2} rad/s (g gives the wheels back)"
                    )),
                    None => say("odolab: the scene's program drives again"),
                }
                Some(Next::Drive(self.teleop))
            }
            Control::Help => {
                say(&format!("odolab: {KEYS}"));
                None
            }
        }
    }

    /// After a step taken while paused: the run stays paused.
    pub fn stepped_while_paused(&self, at: Position) {
        if self.paused {
            say(&format!(
                "odolab: stepped to step {} ({:.2} s)",
                at.step, at.elapsed
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crossbeam_channel::unbounded;

    const PARAMS: ExperimentParams = ExperimentParams {
        rot_deg: 90.0,
        tx: 2.0,
        ty: 3.0,
    };

    #[test]
    fn parameter_keys_step_rot_deg_and_t_and_0_resets() {
        let mut s = Steering::new(Some(1.0), None, PARAMS);
        let key = |s: &mut Steering, k| s.act(Control::Experiment(k), AT);
        key(&mut s, ParamKey::RotUp);
        key(&mut s, ParamKey::TxDown);
        assert_eq!(
            key(&mut s, ParamKey::TyUp),
            Some(Next::Experiment(ExperimentParams {
                rot_deg: 105.0,
                tx: 1.5,
                ty: 3.5
            }))
        );
        assert_eq!(key(&mut s, ParamKey::Reset), Some(Next::Experiment(PARAMS)));
    }

    const AT: Position = Position {
        elapsed: 1.0,
        step: 20,
        t: 1.0,
    };

    #[test]
    fn unpaced_steps_at_once_and_keys_come_first() {
        let stop = AtomicBool::new(false);
        let (tx, rx) = unbounded();
        let mut s = Steering::new(None, Some(rx), PARAMS);
        assert_eq!(s.next(AT, &stop), Next::Step);
        tx.send(Control::Restart).unwrap();
        assert_eq!(s.next(AT, &stop), Next::Restart);
        tx.send(Control::Quit).unwrap();
        assert_eq!(s.next(AT, &stop), Next::Quit);
    }

    #[test]
    fn paused_it_takes_exactly_the_steps_asked_for() {
        let stop = AtomicBool::new(false);
        let (tx, rx) = unbounded();
        let mut s = Steering::new(Some(1.0), Some(rx), PARAMS);
        for c in [Control::TogglePause, Control::Step] {
            tx.send(c).unwrap();
        }
        // Paused, then one step.
        assert_eq!(s.next(AT, &stop), Next::Step);
        assert!(s.paused);
        // Still paused: only a key (here quit) ends the wait.
        tx.send(Control::Quit).unwrap();
        assert_eq!(s.next(AT, &stop), Next::Quit);
        // A stop ends a pause too.
        stop.store(true, Ordering::SeqCst);
        assert_eq!(s.next(AT, &stop), Next::Quit);
    }

    #[test]
    fn arrows_step_the_wheels_within_the_p3dx_limits_and_g_hands_back() {
        let mut s = Steering::new(Some(1.0), None, PARAMS);
        let drive = |s: &mut Steering, t| s.act(Control::Drive(t), AT);
        assert_eq!(
            drive(&mut s, Teleop::Forward),
            Some(Next::Drive(Some((0.5, 0.5))))
        );
        assert_eq!(
            drive(&mut s, Teleop::Left),
            Some(Next::Drive(Some((0.25, 0.75))))
        );
        assert_eq!(
            drive(&mut s, Teleop::Stop),
            Some(Next::Drive(Some((0.0, 0.0))))
        );
        for _ in 0..100 {
            drive(&mut s, Teleop::Back);
        }
        assert_eq!(s.teleop, Some((-MAX_WHEEL_SPEED, -MAX_WHEEL_SPEED)));
        assert_eq!(drive(&mut s, Teleop::HandBack), Some(Next::Drive(None)));
    }

    #[test]
    fn speed_keys_double_and_halve_within_the_range() {
        let mut s = Steering::new(Some(1.0), None, PARAMS);
        s.act(Control::Faster, AT);
        assert_eq!(s.speed, Some(2.0));
        s.act(Control::Slower, AT);
        s.act(Control::Slower, AT);
        assert_eq!(s.speed, Some(0.5));
        for _ in 0..40 {
            s.act(Control::Faster, AT);
        }
        assert_eq!(s.speed, Some(SPEED_RANGE.1));
    }

    #[test]
    fn a_pace_too_slow_for_a_duration_waits_in_slices_and_still_stops() {
        let stop = AtomicBool::new(true);
        let mut s = Steering::new(Some(SPEED_RANGE.0), None, PARAMS);
        assert_eq!(s.left(1e300), None);
        assert_eq!(
            s.next(
                Position {
                    elapsed: 1e300,
                    step: 1,
                    t: 1e300,
                },
                &stop
            ),
            Next::Quit
        );
    }
}
