//! Row-by-row logging for live viewers: each step is logged as it happens.

use super::frame::Frame;
use super::paths::{
    APE_NOW, OFFSET, OFFSET_ARROW, PerTrack, RAW_RUN, RAW_SAMPLE, RPE_RUNNING, Series,
    TIMELINE_SIM_TIME, TIMELINE_STEP, YAW_LIMITS,
};
use rerun::{Arrows2D, EntityPath, LineStrips2D, RecordingStream, Scalars};

/// Logs frames one row at a time, with entity paths parsed once.
pub struct RowWriter {
    series: Vec<EntityPath>,
    offset: EntityPath,
    offset_arrow: EntityPath,
    /// APE now, RPE running, raw sample, raw run.
    extra: [EntityPath; 4],
    paths: PerTrack<EntityPath>,
    poses: PerTrack<EntityPath>,
}

impl Default for RowWriter {
    fn default() -> Self {
        Self {
            series: Series::ALL
                .iter()
                .map(|s| EntityPath::from(s.path()))
                .collect(),
            offset: EntityPath::from(OFFSET),
            offset_arrow: EntityPath::from(OFFSET_ARROW),
            extra: [APE_NOW, RPE_RUNNING, RAW_SAMPLE, RAW_RUN].map(EntityPath::from),
            paths: PerTrack::from_fn(|t| EntityPath::from(t.path())),
            poses: PerTrack::from_fn(|t| EntityPath::from(t.pose())),
        }
    }
}

impl RowWriter {
    pub fn write(&self, rec: &RecordingStream, f: &Frame) -> rerun::RecordingStreamResult<()> {
        rec.set_duration_secs(TIMELINE_SIM_TIME, f.t);
        rec.set_time_sequence(TIMELINE_STEP, f.step);
        for (path, v) in self.series.iter().zip(f.series) {
            rec.log(path.clone(), &Scalars::single(v))?;
        }
        rec.log(self.offset.clone(), &Scalars::new(f.offset))?;
        let [ape, rpe, raw, run] = &self.extra;
        rec.log(ape.clone(), &Scalars::single(f.ape))?;
        rec.log(rpe.clone(), &Scalars::single(f.rpe))?;
        rec.log(raw.clone(), &Scalars::new(f.raw))?;
        rec.log(run.clone(), &Scalars::new(f.run))?;
        for (track, path) in self.paths.iter() {
            rec.log(path.clone(), &LineStrips2D::new([f.segments[track]]))?;
            let (origin, vector) = f.arrows[track];
            rec.log(
                self.poses[track].clone(),
                &Arrows2D::from_vectors([vector]).with_origins([origin]),
            )?;
        }
        let (origin, vector) = f.offset_arrow;
        rec.log(
            self.offset_arrow.clone(),
            &Arrows2D::from_vectors([vector]).with_origins([origin]),
        )?;
        if f.yaw_limits {
            log_yaw_limits(rec)?;
        }
        Ok(())
    }
}

/// The ±180° lines' values, at the stream's current time.
pub fn log_yaw_limits(rec: &RecordingStream) -> rerun::RecordingStreamResult<()> {
    rec.log(YAW_LIMITS, &Scalars::new(YAW_LIMIT_VALUES))
}

/// +180° and −180°.
pub const YAW_LIMIT_VALUES: [f64; 2] = [180.0, -180.0];
