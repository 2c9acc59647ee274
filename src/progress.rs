//! A status line on the terminal while a run goes: how much of `--duration` is simulated, the
//! step, the current position error and the pace. Drawn on stderr only when stderr is a
//! terminal, so pipes, CI logs and `.rrd`-only scripts stay exactly as they were. Lines printed
//! meanwhile go through [`crate::terminal::say`], above it.

use crate::estimator::StepRecord;
use crate::frames::ExperimentParams;
use crate::metrics::RunSummary;
use crate::pipeline::Sink;
use crate::steering::Position;
use crate::terminal;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// How often the line is redrawn: often enough to look live, rarely enough to cost nothing at
/// 100k steps/s.
const REFRESH: Duration = Duration::from_millis(100);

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
pub struct Progress<S> {
    inner: S,

    bar: ProgressBar,
    duration: f64,
    started: Instant,
    last_draw: Option<Instant>,
}

impl<S: Sink> Progress<S> {
    /// `inner` with a status line in front, drawn when stderr is a terminal.
    /// `steered`: the run is steered by keys, and the line shows its state (`terminal::set_run_state`).
    pub fn new(inner: S, duration: f64, steered: bool) -> Self {
        let target = if std::io::stderr().is_terminal() {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        };
        let bar = ProgressBar::with_draw_target(Some(millis(duration)), target);
        if !bar.is_hidden() {
            // Steered from the keys: the state ("running 1×", "paused") and the legend too.
            let template = match steered {
                true => "{spinner:.green} {msg} · {prefix:.bold} [{wide_bar:.cyan/blue}]",
                false => "{spinner:.green} {msg} [{wide_bar:.cyan/blue}]",
            };
            bar.set_style(
                ProgressStyle::with_template(template)
                    .expect("a valid template")
                    .progress_chars("=> "),
            );
            bar.enable_steady_tick(REFRESH);
            terminal::set_status_line(&bar);
        }
        Self {
            inner,
            bar,
            duration,
            started: Instant::now(),
            last_draw: None,
        }
    }

    /// The sink behind the status line.
    pub fn inner(&self) -> &S {
        &self.inner
    }

    fn draw(&mut self, rec: &StepRecord) {
        if self.bar.is_hidden() || self.last_draw.is_some_and(|t| t.elapsed() < REFRESH) {
            return;
        }
        self.last_draw = Some(Instant::now());
        let wall = self.started.elapsed().as_secs_f64().max(1e-3);
        self.bar.set_position(millis(rec.elapsed));
        let line = status(
            rec.elapsed,
            self.duration,
            rec.step,
            rec.error.position_norm(),
            rec.elapsed / wall,
        );
        self.bar.set_message(line);
    }
}

fn millis(seconds: f64) -> u64 {
    (seconds.max(0.0) * 1000.0).round() as u64
}

impl<S: Sink> Sink for Progress<S> {
    fn record(&mut self, rec: &StepRecord) -> anyhow::Result<()> {
        self.inner.record(rec)?;
        self.draw(rec);
        Ok(())
    }

    fn segment_break(&mut self) -> anyhow::Result<()> {
        self.inner.segment_break()
    }

    fn experiment_changed(&mut self, params: ExperimentParams, at: Position) -> anyhow::Result<()> {
        self.inner.experiment_changed(params, at)
    }

    fn finish(&mut self, summary: &RunSummary) -> anyhow::Result<()> {
        self.bar.finish_and_clear();
        terminal::clear_status_line();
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
