//! Column-wise logging for files: frames are buffered and sent as one chunk per entity every
//! few thousand steps (or every few seconds when paced), which keeps an `.rrd` near the raw data
//! size (each chunk costs ~1.4 KB of schema on disk) and the writer's memory bounded.

use super::frame::{Frame, Labels, Rigid};
use super::live::YAW_LIMIT_VALUES;
use super::paths::{
    APE_NOW, BASE_FRAMES, CHAIN_ENDS, FRAMES_PATH_GT, FRAMES_PATH_ODO, OFFSET, OFFSET_ARROW,
    PerTrack, RAW_RUN, RAW_SAMPLE, RPE_RUNNING, Series, TIMELINE_SIM_TIME, TIMELINE_STEP, Track,
    YAW_LIMITS, YAW_UNWRAPPED,
};
use rerun::{
    Arrows2D, LineStrips2D, LineStrips3D, Points2D, Quaternion, RecordingStream, Scalars,
    TimeColumn, Transform3D,
};

/// Buffered frames, column by column.
#[derive(Debug, Default)]
pub struct ColumnBuffer {
    times: Vec<f64>,
    steps: Vec<i64>,
    series: Vec<Vec<f64>>,
    offset: Vec<f64>,
    yaw_unwrapped: Vec<f64>,
    segments: PerTrack<Vec<[[f32; 2]; 2]>>,
    arrows: PerTrack<Vec<([f32; 2], [f32; 2])>>,
    offset_arrows: Vec<([f32; 2], [f32; 2])>,
    ape: Vec<f64>,
    rpe: Vec<f64>,
    raw: Vec<f64>,
    run: Sparse<[f64; 4]>,
    labels: Sparse<Labels>,
    /// Times and steps of the few rows of the ±180° lines.
    limits: Sparse<()>,
    /// Tab 5's base frames (GT, ODO), its chains' end, and the floor segments (GT, ODO), on
    /// the steps a file keeps them (fewer than live: see `Frame::file_tab5`).
    bases: Sparse<[Rigid; 2]>,
    chain_ends: Sparse<Rigid>,
    floor: Sparse<[[[f32; 3]; 2]; 2]>,
}

/// Values of the steps that have one, with their times.
#[derive(Debug)]
struct Sparse<T> {
    times: Vec<f64>,
    steps: Vec<i64>,
    values: Vec<T>,
}

impl<T> Default for Sparse<T> {
    fn default() -> Self {
        Self {
            times: Vec::new(),
            steps: Vec::new(),
            values: Vec::new(),
        }
    }
}

impl<T> Sparse<T> {
    fn push(&mut self, f: &Frame, value: Option<T>) {
        if let Some(v) = value {
            self.times.push(f.t);
            self.steps.push(f.step);
            self.values.push(v);
        }
    }

    fn time_columns(&self) -> [TimeColumn; 2] {
        [
            TimeColumn::new_duration_secs(TIMELINE_SIM_TIME, self.times.iter().copied()),
            TimeColumn::new_sequence(TIMELINE_STEP, self.steps.iter().copied()),
        ]
    }
}

/// Poses as the columns of a `Transform3D` (translation and quaternion only).
fn poses<'a>(
    poses: impl Iterator<Item = &'a Rigid> + Clone,
) -> rerun::RecordingStreamResult<impl Iterator<Item = rerun::SerializedComponentColumn>> {
    Ok(Transform3D::update_fields()
        .with_many_translation(poses.clone().map(|p| p.0))
        .with_many_quaternion(poses.map(|p| Quaternion::from_xyzw(p.1)))
        .columns_of_unit_batches()?)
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
        self.yaw_unwrapped.extend(f.yaw_unwrapped);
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
        self.run.push(f, f.run);
        self.labels.push(f, f.labels.clone());
        self.limits.push(f, f.yaw_limits.then_some(()));
        let (bases, chain_end) = f.file_tab5;
        self.bases.push(f, bases.then_some(f.bases));
        self.chain_ends.push(f, chain_end.then_some(f.chain_end));
        self.floor.push(f, f.floor);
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
        // The run's state first: a file cut short holds a prefix of what was sent, so a step
        // whose raw sample reached the file has its state there too (it is logged only when it
        // changes; readers take the latest at each step).
        if !self.run.values.is_empty() {
            rec.send_columns(
                RAW_RUN,
                self.run.time_columns(),
                Scalars::new(self.run.values.iter().flatten().copied())
                    .columns(std::iter::repeat_n(4, self.run.values.len()))?,
            )?;
        }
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
        rec.send_columns(
            YAW_UNWRAPPED,
            times(),
            Scalars::new(self.yaw_unwrapped.iter().copied()).columns(std::iter::repeat_n(4, n))?,
        )?;
        for (path, values) in [(APE_NOW, &self.ape), (RPE_RUNNING, &self.rpe)] {
            rec.send_columns(
                path,
                times(),
                Scalars::new(values.iter().copied()).columns_of_unit_batches()?,
            )?;
        }
        rec.send_columns(
            RAW_SAMPLE,
            times(),
            Scalars::new(self.raw.iter().copied()).columns(std::iter::repeat_n(6, n))?,
        )?;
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
        // The labels' places, on the markers' own entities (fewer rows than the markers).
        if !self.labels.values.is_empty() {
            for track in Track::ALL {
                let column = self.labels.values.iter().map(|l| l.tracks[track]);
                rec.send_columns(
                    track.pose(),
                    self.labels.time_columns(),
                    Points2D::new(column).columns_of_unit_batches()?,
                )?;
            }
            let column = self.labels.values.iter().map(|l| l.offset);
            rec.send_columns(
                OFFSET_ARROW,
                self.labels.time_columns(),
                Points2D::new(column).columns_of_unit_batches()?,
            )?;
        }
        // Tab 5 and the ±180° lines have rows at some steps only: none in a short chunk, perhaps.
        for (i, path) in BASE_FRAMES.into_iter().enumerate() {
            if self.bases.values.is_empty() {
                break;
            }
            let column = self.bases.values.iter().map(move |b| &b[i]);
            rec.send_columns(path, self.bases.time_columns(), poses(column)?)?;
        }
        for path in CHAIN_ENDS {
            if self.chain_ends.values.is_empty() {
                break;
            }
            let column = self.chain_ends.values.iter();
            rec.send_columns(path, self.chain_ends.time_columns(), poses(column)?)?;
        }
        for (i, path) in [FRAMES_PATH_GT, FRAMES_PATH_ODO].into_iter().enumerate() {
            if self.floor.values.is_empty() {
                break;
            }
            rec.send_columns(
                path,
                self.floor.time_columns(),
                LineStrips3D::new(self.floor.values.iter().map(|d| d[i]))
                    .columns_of_unit_batches()?,
            )?;
        }
        let n_limits = self.limits.values.len();
        if n_limits > 0 {
            rec.send_columns(
                YAW_LIMITS,
                self.limits.time_columns(),
                Scalars::new(std::iter::repeat_n(YAW_LIMIT_VALUES, n_limits).flatten())
                    .columns(std::iter::repeat_n(2, n_limits))?,
            )?;
        }
        *self = Self::new();
        Ok(())
    }
}
