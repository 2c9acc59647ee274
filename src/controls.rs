//! Single keys steer a live run from the terminal: pause, step, restart, faster, slower, quit.
//!
//! Only when stdin is a terminal: it is put into single-key mode (no line buffering, no echo;
//! Ctrl-C still raises SIGINT, output still translates newlines) and restored on every way out —
//! the end of the run, an error, a panic. A thread reads the keys and sends [`Control`]s to the
//! stepping loop, which acts on them between steps.

use crossbeam_channel::{Receiver, unbounded};
use rustix::termios::{self, LocalModes, OptionalActions, SpecialCodeIndex, Termios};
use std::io::{IsTerminal, Read};
use std::sync::{Mutex, Once};

/// What a key asks the loop to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    /// Space: pause, or resume.
    TogglePause,
    /// `s` (while paused): one step.
    Step,
    /// `r`: a new segment — the simulation, odometry and the initial frame start again.
    Restart,
    /// `+` / `-`: twice / half the pace.
    Faster,
    Slower,
    /// `q`: stop as Ctrl-C does (everything kept, exit 130).
    Quit,
    /// `?`: print the keys.
    Help,
    /// Arrow keys, `x`, `g`: drive the robot by hand.
    Drive(Teleop),
    /// `[` `]` `t` `T` `y` `Y` `0`: change the experiment's ROT_DEG, TX, TY.
    Experiment(ParamKey),
}

/// A key that changes the experiment's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamKey {
    /// `[` / `]`: ROT_DEG −15° / +15°.
    RotDown,
    RotUp,
    /// `t` / `T`: TX −0.5 m / +0.5 m.
    TxDown,
    TxUp,
    /// `y` / `Y`: TY −0.5 m / +0.5 m.
    TyDown,
    TyUp,
    /// `0`: back to the configured values.
    Reset,
}

/// A teleoperation key: a speed step per press, or stop, or hand back.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Teleop {
    /// ↑ / ↓: both wheels one step faster forward / backward.
    Forward,
    Back,
    /// ← / →: turn left / right (the wheels one step apart).
    Left,
    Right,
    /// `x`: both wheels to 0.
    Stop,
    /// `g`: give the wheels back to the scene's drive program.
    HandBack,
}

impl Control {
    /// The control a key stands for (public so the docs' key tables are checked against it).
    pub fn of_key(key: u8) -> Option<Control> {
        Some(match key {
            b' ' | b'p' => Control::TogglePause,
            b's' | b'.' => Control::Step,
            b'r' => Control::Restart,
            b'+' | b'=' => Control::Faster,
            b'-' | b'_' => Control::Slower,
            b'q' => Control::Quit,
            b'?' | b'h' => Control::Help,
            b'[' => Control::Experiment(ParamKey::RotDown),
            b']' => Control::Experiment(ParamKey::RotUp),
            b't' => Control::Experiment(ParamKey::TxDown),
            b'T' => Control::Experiment(ParamKey::TxUp),
            b'y' => Control::Experiment(ParamKey::TyDown),
            b'Y' => Control::Experiment(ParamKey::TyUp),
            b'0' => Control::Experiment(ParamKey::Reset),
            b'x' => Control::Drive(Teleop::Stop),
            b'g' => Control::Drive(Teleop::HandBack),
            _ => return None,
        })
    }

    /// The arrow keys, which a terminal sends as ESC [ A … D.
    fn of_arrow(key: u8) -> Option<Control> {
        Some(Control::Drive(match key {
            b'A' => Teleop::Forward,
            b'B' => Teleop::Back,
            b'C' => Teleop::Right,
            b'D' => Teleop::Left,
            _ => return None,
        }))
    }
}

/// The short legend on the status line.
pub const LEGEND: &str = "space pause · s step · r restart · +/− speed · [ ] ROT_DEG · t/T TX · \
    y/Y TY · 0 reset · arrows drive · q quit · ? keys";

/// Every key, for `?`.
pub const KEYS: &str = "keys: space (or p) pause / resume · s (or .) one step while paused · \
    r restart (a new segment) · + (or =) twice as fast · - half as fast · [ / ] ROT_DEG −/+ 15° · \
    t / T TX −/+ 0.5 m · y / Y TY −/+ 0.5 m · 0 ROT_DEG, TX, TY as configured · ↑/↓ both wheels \
    faster forward/backward · ←/→ turn left/right · x wheels to 0 · g give the wheels back to the \
    scene's program · q quit (like Ctrl-C: everything kept) · ? this list";

/// The terminal as it was before single-key mode, for the restore (and the panic hook).
static SAVED: Mutex<Option<Termios>> = Mutex::new(None);

/// The keyboard of a live run: restores the terminal when dropped.
pub struct Keyboard {
    pub controls: Receiver<Control>,
}

impl Keyboard {
    /// Single-key mode on stdin and a reader thread; None when stdin is not a terminal (pipes,
    /// CI) or cannot be switched.
    pub fn open() -> Option<Keyboard> {
        let stdin = std::io::stdin();
        if !stdin.is_terminal() {
            return None;
        }
        let saved = termios::tcgetattr(&stdin).ok()?;
        let mut single = saved.clone();
        single
            .local_modes
            .remove(LocalModes::ICANON | LocalModes::ECHO);
        single.special_codes[SpecialCodeIndex::VMIN] = 1;
        single.special_codes[SpecialCodeIndex::VTIME] = 0;
        *SAVED.lock().ok()? = Some(saved);
        install_panic_restore();
        termios::tcsetattr(&stdin, OptionalActions::Now, &single).ok()?;
        let (tx, rx) = unbounded();
        std::thread::Builder::new()
            .name("odolab-keys".into())
            .spawn(move || {
                let mut key = [0u8; 1];
                let mut stdin = std::io::stdin();
                // ESC [ X: an arrow key; `escape` counts how much of the sequence was seen.
                let mut escape = 0;
                while let Ok(1) = stdin.read(&mut key) {
                    let control = match (escape, key[0]) {
                        (_, 0x1b) => {
                            escape = 1;
                            None
                        }
                        (1, b'[') => {
                            escape = 2;
                            None
                        }
                        (2, k) => {
                            escape = 0;
                            Control::of_arrow(k)
                        }
                        (_, k) => {
                            escape = 0;
                            Control::of_key(k)
                        }
                    };
                    if let Some(control) = control
                        && tx.send(control).is_err()
                    {
                        return;
                    }
                }
            })
            .ok()?;
        Some(Keyboard { controls: rx })
    }
}

impl Drop for Keyboard {
    fn drop(&mut self) {
        restore();
    }
}

/// Puts the terminal back as it was (once; later calls do nothing): on drop, on a panic, and
/// before a third Ctrl-C ends the process at once.
pub(crate) fn restore() {
    if let Some(saved) = SAVED.lock().ok().and_then(|mut s| s.take()) {
        let _ = termios::tcsetattr(std::io::stdin(), OptionalActions::Now, &saved);
    }
}

/// A panic restores the terminal before the message is printed.
fn install_panic_restore() {
    static HOOK: Once = Once::new();
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            restore();
            previous(info);
        }));
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_map_to_controls() {
        assert_eq!(Control::of_key(b' '), Some(Control::TogglePause));
        assert_eq!(Control::of_key(b's'), Some(Control::Step));
        assert_eq!(Control::of_key(b'r'), Some(Control::Restart));
        assert_eq!(Control::of_key(b'+'), Some(Control::Faster));
        assert_eq!(Control::of_key(b'-'), Some(Control::Slower));
        assert_eq!(Control::of_key(b'q'), Some(Control::Quit));
        assert_eq!(Control::of_key(b'?'), Some(Control::Help));
        assert_eq!(Control::of_key(b'x'), Some(Control::Drive(Teleop::Stop)));
        assert_eq!(Control::of_key(b'z'), None);
        assert_eq!(
            Control::of_arrow(b'A'),
            Some(Control::Drive(Teleop::Forward))
        );
        assert_eq!(Control::of_arrow(b'D'), Some(Control::Drive(Teleop::Left)));
    }
}
