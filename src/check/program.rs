//! The student's program as a child process: started with the student's own environment, its
//! stdout and stderr passed through line by line with a prefix (and kept for the recording as a
//! text log, each line stamped with the simulation time it was read at), its exit status, and a
//! wall-clock deadline after which it is killed.

use crossbeam_channel::{Receiver, Sender, unbounded};
use std::io::{BufRead, BufReader, Read};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Where a line of the program's output came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    Stdout,
    Stderr,
}

impl Stream {
    /// The prefix the line is passed through with.
    pub fn prefix(self) -> &'static str {
        match self {
            Stream::Stdout => "program │ ",
            Stream::Stderr => "program ! ",
        }
    }
}

/// One line the program wrote, and the simulation time it was read at.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    pub stream: Stream,
    pub text: String,
    /// The simulation time of the latest step observed when the line came (0 before the first).
    pub sim_time: f64,
    /// The step the line came at.
    pub step: u64,
}

/// The simulation time and step the observer saw last: the program's lines are stamped with it.
#[derive(Debug, Default)]
pub struct Clock {
    sim_time_bits: AtomicU64,
    step: AtomicU64,
}

impl Clock {
    pub fn set(&self, sim_time: f64, step: u64) {
        self.sim_time_bits
            .store(sim_time.to_bits(), Ordering::SeqCst);
        self.step.store(step, Ordering::SeqCst);
    }

    pub fn now(&self) -> (f64, u64) {
        (
            f64::from_bits(self.sim_time_bits.load(Ordering::SeqCst)),
            self.step.load(Ordering::SeqCst),
        )
    }
}

/// How the program ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    /// It exited by itself with this status.
    Exited(ExitStatus),
    /// odolab killed it: it had not finished `wall` after it was started (`--timeout`).
    TimedOut { wall: Duration },
    /// odolab killed it: the check was over (duration reached, simulation stopped, Ctrl-C) and
    /// it did not exit within the grace period.
    Killed { grace: Duration },
}

impl Exit {
    /// Exited by itself with status 0.
    pub fn success(&self) -> bool {
        matches!(self, Exit::Exited(s) if s.success())
    }

    /// The exit status, when the program exited by itself with one.
    pub fn code(&self) -> Option<i32> {
        match self {
            Exit::Exited(s) => s.code(),
            _ => None,
        }
    }

    /// One line for the student.
    pub fn describe(&self) -> String {
        match self {
            Exit::Exited(s) => match (s.code(), signal_of(s)) {
                (Some(0), _) => "the program exited normally (status 0)".to_owned(),
                (Some(c), _) => format!("the program exited with status {c}"),
                (None, Some(sig)) => format!("the program was ended by signal {sig}"),
                (None, None) => "the program ended without an exit status".to_owned(),
            },
            Exit::TimedOut { wall } => format!(
                "the program was still running after {} s of wall-clock time (--timeout) and \
                 was stopped",
                wall.as_secs_f64()
            ),
            Exit::Killed { grace } => format!(
                "the check was over but the program had not exited {} s later: it was stopped",
                grace.as_secs_f64()
            ),
        }
    }
}

#[cfg(unix)]
fn signal_of(s: &ExitStatus) -> Option<i32> {
    use std::os::unix::process::ExitStatusExt;
    s.signal()
}

#[cfg(not(unix))]
fn signal_of(_: &ExitStatus) -> Option<i32> {
    None
}

/// A running program.
pub struct Program {
    child: Child,
    started: Instant,
    readers: Vec<JoinHandle<()>>,
    lines: Receiver<Line>,
    exit: Option<Exit>,
}

/// The longest line kept (a program printing megabytes without a newline is cut, not kept
/// whole in memory).
const MAX_LINE_BYTES: usize = 16 * 1024;

impl Program {
    /// Starts `command` (program and arguments) with this process's environment, plus `env`
    /// and `PYTHONUNBUFFERED=1` unless it is set (so a Python program's lines come as it prints
    /// them, not all at its exit). `clock` stamps its lines; `echo` passes them through.
    pub fn spawn(
        command: &[String],
        env: &[(&str, String)],
        clock: Arc<Clock>,
        echo: bool,
    ) -> anyhow::Result<Program> {
        let (program, args) = command.split_first().ok_or_else(|| {
            crate::error::bad_input(
                "no program to check: give its command after `--`, e.g. `odolab check -- python \
                 my_odometry.py`",
            )
        })?;
        let mut cmd = Command::new(program);
        cmd.args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        cmd.envs(env.iter().map(|(k, v)| (k, v)));
        if std::env::var_os("PYTHONUNBUFFERED").is_none() {
            cmd.env("PYTHONUNBUFFERED", "1");
        }
        let mut child = cmd.spawn().map_err(|e| {
            crate::error::bad_input(format!(
                "cannot start the program `{}`: {e} (give a command on PATH or a path to an \
                 executable after `--`)",
                crate::untrusted::for_terminal(program)
            ))
        })?;
        let (tx, rx) = unbounded();
        let mut readers = Vec::new();
        if let Some(out) = child.stdout.take() {
            readers.push(read_lines(
                out,
                Stream::Stdout,
                tx.clone(),
                clock.clone(),
                echo,
            )?);
        }
        if let Some(err) = child.stderr.take() {
            readers.push(read_lines(err, Stream::Stderr, tx, clock, echo)?);
        }
        Ok(Program {
            child,
            started: Instant::now(),
            readers,
            lines: rx,
            exit: None,
        })
    }

    /// The program's process id.
    pub fn id(&self) -> u32 {
        self.child.id()
    }

    /// The lines written so far (and not taken yet).
    pub fn lines(&self) -> &Receiver<Line> {
        &self.lines
    }

    /// How the program ended, if it has (without waiting).
    pub fn poll(&mut self) -> anyhow::Result<Option<Exit>> {
        if self.exit.is_none()
            && let Some(status) = self.child.try_wait()?
        {
            self.exit = Some(Exit::Exited(status));
        }
        Ok(self.exit)
    }

    /// Wall-clock time since the program was started.
    pub fn running_for(&self) -> Duration {
        self.started.elapsed()
    }

    /// Kills the program now, saying why.
    pub fn kill(&mut self, why: Exit) -> anyhow::Result<Exit> {
        if let Some(exit) = self.poll()? {
            return Ok(exit);
        }
        // Already gone between the poll and the kill: its own status counts.
        let _ = self.child.kill();
        let status = self.child.wait()?;
        self.exit = Some(match why {
            Exit::Exited(_) => Exit::Exited(status),
            other => other,
        });
        Ok(self.exit.expect("set above"))
    }

    /// Waits up to `grace` for the program to exit by itself, then kills it.
    pub fn finish_within(&mut self, grace: Duration) -> anyhow::Result<Exit> {
        let deadline = Instant::now() + grace;
        loop {
            if let Some(exit) = self.poll()? {
                return Ok(exit);
            }
            if Instant::now() >= deadline {
                return self.kill(Exit::Killed { grace });
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Waits for the output readers (the program has ended: its pipes close) — bounded, since
    /// a grandchild the program left behind may hold them open.
    pub fn join_readers(&mut self, patience: Duration) {
        let deadline = Instant::now() + patience;
        for reader in std::mem::take(&mut self.readers) {
            while !reader.is_finished() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(10));
            }
            if reader.is_finished() {
                let _ = reader.join();
            }
        }
    }
}

impl Drop for Program {
    fn drop(&mut self) {
        // Never leave the student's program running behind the check.
        if self.exit.is_none() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// Reads `pipe` line by line on a thread of its own: each line is passed through with its
/// prefix (if `echo`) and sent, stamped, to `tx`.
fn read_lines(
    pipe: impl Read + Send + 'static,
    stream: Stream,
    tx: Sender<Line>,
    clock: Arc<Clock>,
    echo: bool,
) -> anyhow::Result<JoinHandle<()>> {
    Ok(std::thread::Builder::new()
        .name(format!("odolab-program-{stream:?}").to_lowercase())
        .spawn(move || {
            let mut reader = BufReader::new(pipe);
            let mut buf = Vec::new();
            loop {
                buf.clear();
                match (&mut reader)
                    .take(MAX_LINE_BYTES as u64)
                    .read_until(b'\n', &mut buf)
                {
                    Ok(0) | Err(_) => return,
                    Ok(_) => {}
                }
                let text = String::from_utf8_lossy(&buf)
                    .trim_end_matches(['\n', '\r'])
                    .to_owned();
                if echo {
                    let shown = crate::untrusted::for_terminal(&text);
                    match stream {
                        Stream::Stdout => crate::outln!("{}{shown}", stream.prefix()),
                        Stream::Stderr => {
                            crate::terminal::say(&format!("{}{shown}", stream.prefix()))
                        }
                    }
                }
                let (sim_time, step) = clock.now();
                let _ = tx.send(Line {
                    stream,
                    text,
                    sim_time,
                    step,
                });
            }
        })?)
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;

    fn sh(script: &str) -> Vec<String> {
        vec!["sh".into(), "-c".into(), script.into()]
    }

    #[test]
    fn lines_come_stamped_from_both_streams_and_the_exit_status_is_kept() {
        let clock = Arc::new(Clock::default());
        clock.set(1.25, 25);
        let mut p = Program::spawn(
            &sh("echo out; echo err >&2; exit $CODE"),
            &[("CODE", "3".into())],
            clock,
            false,
        )
        .unwrap();
        let exit = p.finish_within(Duration::from_secs(60)).unwrap();
        p.join_readers(Duration::from_secs(60));
        let lines: Vec<Line> = p.lines().try_iter().collect();
        assert_eq!(lines.len(), 2, "{lines:?}");
        let out = lines.iter().find(|l| l.stream == Stream::Stdout).unwrap();
        assert_eq!(
            (out.text.as_str(), out.sim_time, out.step),
            ("out", 1.25, 25)
        );
        assert!(
            lines
                .iter()
                .any(|l| l.stream == Stream::Stderr && l.text == "err")
        );
        assert!(!exit.success());
        assert_eq!(exit.describe(), "the program exited with status 3");
    }

    #[test]
    fn a_program_that_does_not_end_is_killed_after_the_grace() {
        let clock = Arc::new(Clock::default());
        let mut p = Program::spawn(&sh("sleep 600"), &[], clock, false).unwrap();
        let grace = Duration::from_millis(200);
        let exit = p.finish_within(grace).unwrap();
        assert_eq!(exit, Exit::Killed { grace });
        assert!(!exit.success());
    }

    #[test]
    fn a_command_that_cannot_start_is_bad_input() {
        let clock = Arc::new(Clock::default());
        let err = Program::spawn(&["/no/such/program".to_owned()], &[], clock.clone(), false)
            .err()
            .unwrap();
        assert_eq!(crate::error::exit_code_of(&err), 2);
        assert!(format!("{err:#}").contains("/no/such/program"), "{err:#}");
        let err = Program::spawn(&[], &[], clock, false).err().unwrap();
        assert_eq!(crate::error::exit_code_of(&err), 2);
    }
}
