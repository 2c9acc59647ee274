//! Odometry's uncertainty in the viewer: the 1σ and 3σ position ellipses at the current ODO pose,
//! fainter 3σ ellipses left along the path every few metres, and the ±3σ_yaw band around the ODO
//! yaw series. Entities under `world/odo/` and `plots/yaw/`, so every view that shows ODO's path
//! or yaw shows them, with no change to the layout.
//!
//! Cost: the band is two scalars per step (buffered in columns for files, like the rest); the
//! current ellipses are drawn every [`ELLIPSE_EVERY`] steps; the trail is re-logged whole (at most
//! [`TRAIL_MAX`] ellipses) when it grows, so the viewer's "latest at the cursor" shows all of it.

use super::paths::{TIMELINE_SIM_TIME, TIMELINE_STEP};
use super::style::ODO_COLOR;
use crate::estimator::StepRecord;
use crate::uncertainty::ellipse_points;
use glam::DVec2;
use rerun::{Color, LineStrips2D, Radius, RecordingStream, Scalars, SeriesLines, TimeColumn};
use std::collections::VecDeque;

pub use super::paths::{UNCERTAINTY_ELLIPSE as ELLIPSE, UNCERTAINTY_TRAIL as TRAIL, YAW_BAND};

/// The current ellipses are redrawn every this many steps (0.5 s at the stock 50 ms).
pub const ELLIPSE_EVERY: u64 = 10;
/// ODO path length between two trail ellipses, metres.
pub const TRAIL_SPACING_M: f64 = 2.0;
/// The most trail ellipses kept (the oldest go first).
pub const TRAIL_MAX: usize = 60;
/// Points per ellipse.
const ELLIPSE_POINTS: usize = 36;

/// What one step adds.
#[derive(Debug, Clone, PartialEq)]
pub struct UncertaintyFrame {
    pub t: f64,
    pub step: i64,
    /// ODO's continuous yaw + 3σ and − 3σ, degrees (around the yaw plot without the ±180°
    /// jump: on the wrapped one the band would jump with it).
    pub band: [f64; 2],
    /// The 1σ and 3σ ellipses, on the steps they are redrawn.
    pub ellipses: Option<[Vec<[f32; 2]>; 2]>,
    /// The whole trail, when it grew.
    pub trail: Option<Vec<Vec<[f32; 2]>>>,
}

/// Turns records into uncertainty frames, remembering the trail.
#[derive(Debug, Clone, Default)]
pub struct UncertaintyLayer {
    last: Option<DVec2>,
    since_trail: f64,
    trail: VecDeque<Vec<[f32; 2]>>,
}

fn strip(points: Vec<[f64; 2]>) -> Vec<[f32; 2]> {
    points
        .into_iter()
        .map(|p| [p[0] as f32, p[1] as f32])
        .collect()
}

impl UncertaintyLayer {
    /// A restart: the path starts afresh (the trail so far stays).
    pub fn break_paths(&mut self) {
        self.last = None;
    }

    /// `odo_yaw_deg`: ODO's continuous yaw at `rec`, as `frame::Framer` made it for its plot
    /// (the band goes around that series).
    pub fn frame(&mut self, rec: &StepRecord, odo_yaw_deg: f64) -> UncertaintyFrame {
        let p = rec.odo.position();
        let cov = &rec.covariance;
        self.since_trail += self.last.map_or(0.0, |q| q.distance(p));
        self.last = Some(p);
        let sigma_deg = 3.0 * cov.sigma_yaw().to_degrees();
        let ellipses = rec
            .step
            .is_multiple_of(ELLIPSE_EVERY)
            .then(|| [1.0, 3.0].map(|n| strip(ellipse_points(p, cov, n, ELLIPSE_POINTS))));
        let trail = (self.since_trail >= TRAIL_SPACING_M).then(|| {
            self.since_trail = 0.0;
            self.trail
                .push_back(strip(ellipse_points(p, cov, 3.0, ELLIPSE_POINTS)));
            if self.trail.len() > TRAIL_MAX {
                self.trail.pop_front();
            }
            self.trail.iter().cloned().collect()
        });
        UncertaintyFrame {
            t: rec.t,
            step: rec.step as i64,
            band: [odo_yaw_deg + sigma_deg, odo_yaw_deg - sigma_deg],
            ellipses,
            trail,
        }
    }
}

fn odo(alpha: u8) -> Color {
    let [r, g, b] = ODO_COLOR;
    Color::from_unmultiplied_rgba(r, g, b, alpha)
}

/// The entities' looks, once, statically.
pub fn log_styling(rec: &RecordingStream) -> rerun::RecordingStreamResult<()> {
    rec.log_static(
        YAW_BAND,
        &SeriesLines::new()
            .with_names(["ODO yaw + 3σ [deg]", "ODO yaw − 3σ [deg]"])
            .with_colors([odo(110), odo(110)])
            .with_widths([1.0, 1.0]),
    )?;
    rec.log_static(
        ELLIPSE,
        &LineStrips2D::update_fields()
            .with_colors([odo(255), odo(150)])
            // UI points, like every other line: visible at any framing (TX = 20 m too).
            .with_radii([Radius::new_ui_points(1.0), Radius::new_ui_points(0.75)]),
    )?;
    rec.log_static(
        TRAIL,
        &LineStrips2D::update_fields()
            .with_colors([odo(70)])
            .with_radii([Radius::new_ui_points(0.6)]),
    )
}

/// The trail, logged as a row at the frame's time (it grows rarely: rows on both streams).
fn log_trail(rec: &RecordingStream, f: &UncertaintyFrame) -> rerun::RecordingStreamResult<()> {
    if let Some(trail) = &f.trail {
        rec.set_duration_secs(TIMELINE_SIM_TIME, f.t);
        rec.set_time_sequence(TIMELINE_STEP, f.step);
        rec.log(TRAIL, &LineStrips2D::new(trail.iter().cloned()))?;
    }
    Ok(())
}

/// Live: one row per step (the timelines are already set by the step's other rows).
pub fn write_row(rec: &RecordingStream, f: &UncertaintyFrame) -> rerun::RecordingStreamResult<()> {
    rec.set_duration_secs(TIMELINE_SIM_TIME, f.t);
    rec.set_time_sequence(TIMELINE_STEP, f.step);
    rec.log(YAW_BAND, &Scalars::new(f.band))?;
    if let Some(e) = &f.ellipses {
        rec.log(ELLIPSE, &LineStrips2D::new(e.iter().cloned()))?;
    }
    log_trail(rec, f)
}

/// Files: the band and the ellipses in columns, sent with the file's other chunks.
#[derive(Debug, Default)]
pub struct UncertaintyColumns {
    times: Vec<f64>,
    steps: Vec<i64>,
    band: Vec<f64>,
    ellipse_times: Vec<f64>,
    ellipse_steps: Vec<i64>,
    ellipses: Vec<Vec<[f32; 2]>>,
}

impl UncertaintyColumns {
    /// Buffers a frame; the trail goes out at once (rarely).
    pub fn push(&mut self, rec: &RecordingStream, f: &UncertaintyFrame) -> anyhow::Result<()> {
        self.times.push(f.t);
        self.steps.push(f.step);
        self.band.extend(f.band);
        if let Some(e) = &f.ellipses {
            self.ellipse_times.push(f.t);
            self.ellipse_steps.push(f.step);
            self.ellipses.extend(e.iter().cloned());
        }
        log_trail(rec, f)?;
        Ok(())
    }

    pub fn flush(&mut self, rec: &RecordingStream) -> anyhow::Result<()> {
        if self.times.is_empty() {
            return Ok(());
        }
        let times = |t: &[f64], s: &[i64]| {
            [
                TimeColumn::new_duration_secs(TIMELINE_SIM_TIME, t.iter().copied()),
                TimeColumn::new_sequence(TIMELINE_STEP, s.iter().copied()),
            ]
        };
        rec.send_columns(
            YAW_BAND,
            times(&self.times, &self.steps),
            Scalars::new(self.band.iter().copied())
                .columns(std::iter::repeat_n(2, self.times.len()))?,
        )?;
        if !self.ellipse_times.is_empty() {
            rec.send_columns(
                ELLIPSE,
                times(&self.ellipse_times, &self.ellipse_steps),
                LineStrips2D::new(self.ellipses.iter().cloned())
                    .columns(std::iter::repeat_n(2, self.ellipse_times.len()))?,
            )?;
        }
        *self = Self::default();
        Ok(())
    }
}
