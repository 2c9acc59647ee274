//! Column-wise logging for files: frames are buffered and sent as one chunk per entity every
//! few thousand steps (or every few seconds when paced), which keeps an `.rrd` near the raw data
//! size (each chunk costs ~1.4 KB of schema on disk) and the writer's memory bounded.

use super::frame::Frame;
use super::live::YAW_LIMIT_VALUES;
use super::paths::{
    APE_NOW, OFFSET, OFFSET_ARROW, PerTrack, RAW_RUN, RAW_SAMPLE, RPE_RUNNING, Series,
    TIMELINE_SIM_TIME, TIMELINE_STEP, YAW_LIMITS,
};
use rerun::{Arrows2D, LineStrips2D, RecordingStream, Scalars, TimeColumn};

/// Buffered frames, column by column.
#[derive(Debug, Default)]
pub struct ColumnBuffer {
    times: Vec<f64>,
    steps: Vec<i64>,
    series: Vec<Vec<f64>>,
    offset: Vec<f64>,
    segments: PerTrack<Vec<[[f32; 2]; 2]>>,
    arrows: PerTrack<Vec<([f32; 2], [f32; 2])>>,
    offset_arrows: Vec<([f32; 2], [f32; 2])>,
    ape: Vec<f64>,
    rpe: Vec<f64>,
    raw: Vec<f64>,
    run: Vec<f64>,
    /// Times and steps of the few rows of the ±180° lines.
    limit_times: Vec<f64>,
    limit_steps: Vec<i64>,
}

impl ColumnBuffer {
    pub fn new() -> Self {
        Self {
            series: vec![Vec::new(); Series::ALL.len()],
            ..Default::default()
        }
    }

    pub fn len(&self) -> usize {
        self.times.len()
    }

    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    pub fn push(&mut self, f: &Frame) {
        self.times.push(f.t);
        self.steps.push(f.step);
        for (col, v) in self.series.iter_mut().zip(f.series) {
            col.push(v);
        }
        self.offset.extend(f.offset);
        for (track, segments) in self.segments.iter_mut() {
            segments.push(f.segments[track]);
        }
        for (track, arrows) in self.arrows.iter_mut() {
            arrows.push(f.arrows[track]);
        }
        self.offset_arrows.push(f.offset_arrow);
        self.ape.push(f.ape);
        self.rpe.push(f.rpe);
        self.raw.extend(f.raw);
        self.run.extend(f.run);
        if f.yaw_limits {
            self.limit_times.push(f.t);
            self.limit_steps.push(f.step);
        }
    }

    /// Sends everything buffered as one chunk per entity and empties the buffer.
    pub fn flush(&mut self, rec: &RecordingStream) -> anyhow::Result<()> {
        if self.is_empty() {
            return Ok(());
        }
        let n = self.len();
        let times = || {
            [
                TimeColumn::new_duration_secs(TIMELINE_SIM_TIME, self.times.iter().copied()),
                TimeColumn::new_sequence(TIMELINE_STEP, self.steps.iter().copied()),
            ]
        };
        for (s, values) in Series::ALL.iter().zip(&self.series) {
            rec.send_columns(
                s.path(),
                times(),
                Scalars::new(values.iter().copied()).columns_of_unit_batches()?,
            )?;
        }
        rec.send_columns(
            OFFSET,
            times(),
            Scalars::new(self.offset.iter().copied()).columns(std::iter::repeat_n(2, n))?,
        )?;
        for (path, values) in [(APE_NOW, &self.ape), (RPE_RUNNING, &self.rpe)] {
            rec.send_columns(
                path,
                times(),
                Scalars::new(values.iter().copied()).columns_of_unit_batches()?,
            )?;
        }
        for (path, values, width) in [(RAW_SAMPLE, &self.raw, 8), (RAW_RUN, &self.run, 4)] {
            rec.send_columns(
                path,
                times(),
                Scalars::new(values.iter().copied()).columns(std::iter::repeat_n(width, n))?,
            )?;
        }
        for (track, segments) in self.segments.iter() {
            rec.send_columns(
                track.path(),
                times(),
                LineStrips2D::new(segments.iter().copied()).columns_of_unit_batches()?,
            )?;
            let arrows = &self.arrows[track];
            rec.send_columns(
                track.pose(),
                times(),
                Arrows2D::from_vectors(arrows.iter().map(|a| a.1))
                    .with_origins(arrows.iter().map(|a| a.0))
                    .columns_of_unit_batches()?,
            )?;
        }
        rec.send_columns(
            OFFSET_ARROW,
            times(),
            Arrows2D::from_vectors(self.offset_arrows.iter().map(|a| a.1))
                .with_origins(self.offset_arrows.iter().map(|a| a.0))
                .columns_of_unit_batches()?,
        )?;
        if !self.limit_times.is_empty() {
            rec.send_columns(
                YAW_LIMITS,
                [
                    TimeColumn::new_duration_secs(
                        TIMELINE_SIM_TIME,
                        self.limit_times.iter().copied(),
                    ),
                    TimeColumn::new_sequence(TIMELINE_STEP, self.limit_steps.iter().copied()),
                ],
                Scalars::new(
                    std::iter::repeat_n(YAW_LIMIT_VALUES, self.limit_times.len()).flatten(),
                )
                .columns(std::iter::repeat_n(2, self.limit_times.len()))?,
            )?;
        }
        *self = Self::new();
        Ok(())
    }
}
