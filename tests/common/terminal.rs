//! A run in a real pseudo-terminal (util-linux `script`): what it drew, and keys typed into it.

use std::io::Write;
use std::path::PathBuf;
use std::process::{Child, ChildStdin, Command, Stdio};
use std::time::{Duration, Instant};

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
        let mut child = Command::new("script")
            .args(["-qfec", &command])
            .arg(&typescript)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("util-linux `script` makes the pseudo-terminal");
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
        String::from_utf8_lossy(&std::fs::read(&self.typescript).unwrap_or_default()).into_owned()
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
