//! A status line on the terminal while a run goes: how much of `--duration` is simulated, the
//! step, the current position error and the pace. Drawn on stderr only when stderr is a
//! terminal, so pipes, CI logs and `.rrd`-only scripts stay exactly as they were.
//!
//! Messages printed during a run (a warning, "paused") go through [`say`], which prints them
//! above the status line instead of through it.

use crate::estimator::StepRecord;
use crate::metrics::RunSummary;
use crate::pipeline::Sink;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The status line currently drawn, if any (at most one run per process).
static ACTIVE: Mutex<Option<ProgressBar>> = Mutex::new(None);

/// How often the line is redrawn: often enough to look live, rarely enough to cost nothing at
/// 100k steps/s.
const REFRESH: Duration = Duration::from_millis(100);

/// Prints a line for the user on stderr, above the status line when one is drawn.
pub fn say(line: &str) {
    match ACTIVE.lock().ok().as_ref().and_then(|a| a.as_ref()) {
        Some(bar) => bar.println(line),
        None => eprintln!("{line}"),
    }
}

/// `sink` with a status line in front when stderr is a terminal; `sink` itself otherwise.
pub fn wrap(sink: Box<dyn Sink>, duration: f64) -> Box<dyn Sink> {
    if !std::io::stderr().is_terminal() {
        return sink;
    }
    Box::new(Progress::new(sink, duration, ProgressDrawTarget::stderr()))
}

/// The text before the bar (short enough for an 80-column terminal): sim time of the duration,
/// step, |ODO − GT|, and sim seconds per wall-clock second.
pub fn status(
    sim_elapsed: f64,
    duration: f64,
    step: u64,
    position_error: f64,
    pace: f64,
) -> String {
    format!(
        "{sim_elapsed:.1}/{duration:.1} s · step {step} · |ODO − GT| {position_error:.3} m · {pace:.1}×"
    )
}

/// A sink that draws the status line and passes every call on to the sink it wraps.
pub struct Progress {
    inner: Box<dyn Sink>,
    bar: ProgressBar,
    duration: f64,
    started: Instant,
    last_draw: Option<Instant>,
    /// Sim time covered by earlier segments (after simulator restarts), and this one's start.
    elapsed_before: f64,
    segment: Option<(f64, f64)>,
}

impl Progress {
    fn new(inner: Box<dyn Sink>, duration: f64, target: ProgressDrawTarget) -> Self {
        let bar = ProgressBar::with_draw_target(Some(millis(duration)), target);
        bar.set_style(
            ProgressStyle::with_template("{spinner:.green} {msg} [{wide_bar:.cyan/blue}]")
                .expect("a valid template")
                .progress_chars("=> "),
        );
        bar.enable_steady_tick(REFRESH);
        if let Ok(mut active) = ACTIVE.lock() {
            *active = Some(bar.clone());
        }
        Self {
            inner,
            bar,
            duration,
            started: Instant::now(),
            last_draw: None,
            elapsed_before: 0.0,
            segment: None,
        }
    }

    fn draw(&mut self, rec: &StepRecord) {
        let (t0, _) = *self.segment.get_or_insert((rec.t, rec.t));
        self.segment = Some((t0, rec.t));
        if self.last_draw.is_some_and(|t| t.elapsed() < REFRESH) {
            return;
        }
        self.last_draw = Some(Instant::now());
        let sim = self.elapsed_before + (rec.t - t0);
        let wall = self.started.elapsed().as_secs_f64().max(1e-3);
        self.bar.set_position(millis(sim));
        self.bar.set_message(status(
            sim,
            self.duration,
            rec.step,
            rec.error.x.hypot(rec.error.y),
            sim / wall,
        ));
    }
}

fn millis(seconds: f64) -> u64 {
    (seconds.max(0.0) * 1000.0).round() as u64
}

impl Sink for Progress {
    fn record(&mut self, rec: &StepRecord) -> anyhow::Result<()> {
        self.inner.record(rec)?;
        self.draw(rec);
        Ok(())
    }

    fn segment_break(&mut self) -> anyhow::Result<()> {
        if let Some((t0, t)) = self.segment.take() {
            self.elapsed_before += t - t0;
        }
        self.inner.segment_break()
    }

    fn finish(&mut self, summary: &RunSummary) -> anyhow::Result<()> {
        self.bar.finish_and_clear();
        if let Ok(mut active) = ACTIVE.lock() {
            *active = None;
        }
        self.inner.finish(summary)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_status_names_time_step_error_and_pace() {
        assert_eq!(
            status(12.345, 60.0, 247, 0.0519, 0.998),
            "12.3/60.0 s · step 247 · |ODO − GT| 0.052 m · 1.0×"
        );
    }

    #[test]
    fn the_bar_counts_milliseconds_of_simulation() {
        assert_eq!(millis(60.0), 60_000);
        assert_eq!(millis(0.05), 50);
        assert_eq!(millis(-1.0), 0);
    }
}
