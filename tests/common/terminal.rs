//! A run in a real pseudo-terminal (util-linux `script`): what it drew, and keys typed into it.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::time::{Duration, Instant};

/// `sh -c COMMAND` in a pseudo-terminal of its own, everything it draws copied to `typescript`
/// as it goes; keys written to the child's stdin are typed into it.
fn in_pseudo_terminal(command: &str, typescript: &Path) -> Child {
    Command::new("script")
        .args(["-qfec", command])
        .arg(typescript)
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("util-linux `script` makes the pseudo-terminal")
}

/// What has been drawn in the pseudo-terminal so far.
fn screen(typescript: &Path) -> String {
    String::from_utf8_lossy(&std::fs::read(typescript).unwrap_or_default()).into_owned()
}

/// The highest step number a status line ("… · step N · …") shows in `text`. The line is
/// redrawn every 100 ms, not every step, so a given step number may never be drawn: wait for a
/// step *or later*, never for one exact number.
fn highest_step(text: &str) -> Option<u64> {
    text.split(" · step ")
        .skip(1)
        .filter_map(|rest| {
            let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
            digits.parse().ok()
        })
        .max()
}

/// `odolab run ARGS --save RRD` in a pseudo-terminal COLS wide, then `EXIT=<its exit code>` and
/// `stty -a` in the same one (what the terminal mode was left as).
pub struct Terminal {
    child: Child,
    keys: ChildStdin,
    typescript: PathBuf,
    _dir: tempfile::TempDir,
    pub rrd: PathBuf,
}

impl Terminal {
    pub fn run(cols: u16, args: &str) -> Terminal {
        let dir = tempfile::tempdir().unwrap();
        let typescript = dir.path().join("typescript");
        let rrd = dir.path().join("steered.rrd");
        let command = format!(
            "stty cols {cols}; '{}' run {args} --save '{}'; echo EXIT=$?; stty -a",
            env!("CARGO_BIN_EXE_odolab"),
            rrd.display()
        );
        let mut child = in_pseudo_terminal(&command, &typescript);
        let keys = child.stdin.take().unwrap();
        Terminal {
            child,
            keys,
            typescript,
            _dir: dir,
            rrd,
        }
    }

    pub fn screen(&self) -> String {
        screen(&self.typescript)
    }

    /// Waits (generously: the machine may be busy) until the screen shows `needle`; returns the
    /// rest of the screen after it.
    pub fn wait_for(&self, needle: &str) -> String {
        let deadline = Instant::now() + Duration::from_secs(120);
        loop {
            let screen = self.screen();
            if let Some(i) = screen.find(needle) {
                return screen[i + needle.len()..].to_owned();
            }
            assert!(Instant::now() < deadline, "no {needle:?} in:\n{screen}");
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Like [`Terminal::wait_for`], for `needle` printed after `anchor`.
    pub fn wait_for_after(&self, anchor: &str, needle: &str) -> String {
        let deadline = Instant::now() + Duration::from_secs(120);
        loop {
            let after = self.wait_for(anchor);
            if let Some(i) = after.find(needle) {
                return after[i + needle.len()..].to_owned();
            }
            assert!(Instant::now() < deadline, "no {needle:?} after {anchor:?}");
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Waits (generously) until the status line, drawn after `anchor`, has shown step `n` or
    /// later.
    pub fn wait_for_step_after(&self, anchor: &str, n: u64) {
        let deadline = Instant::now() + Duration::from_secs(120);
        loop {
            let after = self.wait_for(anchor);
            if highest_step(&after).is_some_and(|s| s >= n) {
                return;
            }
            assert!(
                Instant::now() < deadline,
                "the status line never showed step {n} or later after {anchor:?}"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    pub fn press(&mut self, key: &str) {
        self.keys.write_all(key.as_bytes()).unwrap();
        self.keys.flush().unwrap();
    }

    pub fn finish(mut self) -> (String, PathBuf, tempfile::TempDir) {
        self.wait_for("EXIT=");
        let _ = self.child.wait();
        (self.screen(), self.rrd, self._dir)
    }
}

/// `odolab run ARGS --save RRD` with only its stderr in a pseudo-terminal (util-linux `script`),
/// so the status line ("… · step N · …") is drawn there as the run goes, while stdin is
/// /dev/null (no keys: a plain run, not a steered one) and stdout goes to a file. A test can
/// wait until the run has acquired N steps — a condition, not a guess at the machine's speed —
/// and then signal odolab itself (its pid is known: the shell `exec`s it).
pub struct StatusLine {
    child: Child,
    typescript: PathBuf,
    stdout: PathBuf,
    pid: PathBuf,
    _dir: tempfile::TempDir,
    pub rrd: PathBuf,
}

impl StatusLine {
    pub fn run(args: &str) -> StatusLine {
        let dir = tempfile::tempdir().unwrap();
        let typescript = dir.path().join("typescript");
        let stdout = dir.path().join("stdout");
        let pid = dir.path().join("pid");
        let rrd = dir.path().join("run.rrd");
        let command = format!(
            "stty cols 200; echo $$ > '{}'; exec '{}' run {args} --save '{}' > '{}' < /dev/null",
            pid.display(),
            env!("CARGO_BIN_EXE_odolab"),
            rrd.display(),
            stdout.display()
        );
        let child = in_pseudo_terminal(&command, &typescript);
        StatusLine {
            child,
            typescript,
            stdout,
            pid,
            _dir: dir,
            rrd,
        }
    }

    /// What odolab wrote to stderr so far (status lines included).
    pub fn screen(&self) -> String {
        screen(&self.typescript)
    }

    /// The highest step number the status line has shown so far.
    pub fn steps_shown(&self) -> Option<u64> {
        highest_step(&self.screen())
    }

    /// Waits (generously: the machine may be busy) until the status line shows step `n` or
    /// later; returns the step shown.
    pub fn wait_for_step(&self, n: u64) -> u64 {
        let deadline = Instant::now() + Duration::from_secs(120);
        loop {
            if let Some(step) = self.steps_shown().filter(|&s| s >= n) {
                return step;
            }
            assert!(
                Instant::now() < deadline,
                "the status line never showed step {n}:\n{}",
                self.screen()
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Sends SIGINT (what Ctrl-C sends) to odolab itself.
    pub fn interrupt(&self) {
        let deadline = Instant::now() + Duration::from_secs(120);
        let pid = loop {
            let text = std::fs::read_to_string(&self.pid).unwrap_or_default();
            if let Ok(pid) = text.trim().parse::<u32>() {
                break pid;
            }
            assert!(Instant::now() < deadline, "the shell never wrote its pid");
            std::thread::sleep(Duration::from_millis(20));
        };
        super::interrupt_pid(pid);
    }

    /// Waits for odolab to exit: its exit code (`script -e` passes it on), stdout and stderr.
    pub fn finish(mut self) -> (Option<i32>, String, String, PathBuf, tempfile::TempDir) {
        let status = self.child.wait().unwrap();
        let stdout = std::fs::read_to_string(&self.stdout).unwrap_or_default();
        (status.code(), stdout, self.screen(), self.rrd, self._dir)
    }
}
