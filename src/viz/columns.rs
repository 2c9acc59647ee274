//! Column-wise logging for files: frames are buffered and sent as one chunk per entity every
//! few thousand steps (or every few seconds when paced), which keeps an `.rrd` near the raw data
//! size (each chunk costs ~1.4 KB of schema on disk) and the writer's memory bounded.

use super::frame::Frame;
use super::paths::{OFFSET, OFFSET_ARROW, Series, TIMELINE_SIM_TIME, TIMELINE_STEP, Track};
use rerun::{Arrows2D, LineStrips2D, RecordingStream, Scalars, TimeColumn};

/// Buffered frames, column by column.
#[derive(Debug, Default)]
pub struct ColumnBuffer {
    times: Vec<f64>,
    steps: Vec<i64>,
    series: Vec<Vec<f64>>,
    offset: Vec<f64>,
    segments: Vec<Vec<[[f32; 2]; 2]>>,
    origins: Vec<Vec<[f32; 2]>>,
    vectors: Vec<Vec<[f32; 2]>>,
    offset_arrows: Vec<([f32; 2], [f32; 2])>,
}

impl ColumnBuffer {
    pub fn new() -> Self {
        Self {
            series: vec![Vec::new(); Series::ALL.len()],
            segments: vec![Vec::new(); Track::ALL.len()],
            origins: vec![Vec::new(); Track::ALL.len()],
            vectors: vec![Vec::new(); Track::ALL.len()],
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
        for i in 0..Track::ALL.len() {
            self.segments[i].push(f.segments[i]);
            self.origins[i].push(f.arrows[i].0);
            self.vectors[i].push(f.arrows[i].1);
        }
        self.offset_arrows.push(f.offset_arrow);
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
        for (i, t) in Track::ALL.iter().enumerate() {
            rec.send_columns(
                t.path(),
                times(),
                LineStrips2D::new(self.segments[i].iter().copied()).columns_of_unit_batches()?,
            )?;
            rec.send_columns(
                t.pose(),
                times(),
                Arrows2D::from_vectors(self.vectors[i].iter().copied())
                    .with_origins(self.origins[i].iter().copied())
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
        *self = Self::new();
        Ok(())
    }
}
