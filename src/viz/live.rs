//! Row-by-row logging for live viewers: each step is logged as it happens.

use super::frame::Frame;
use super::paths::{OFFSET, OFFSET_ARROW, Series, TIMELINE_SIM_TIME, TIMELINE_STEP, Track};
use rerun::{Arrows2D, EntityPath, LineStrips2D, RecordingStream, Scalars};

/// Logs frames one row at a time, with entity paths parsed once.
pub struct RowWriter {
    series: Vec<EntityPath>,
    offset: EntityPath,
    offset_arrow: EntityPath,
    paths: Vec<EntityPath>,
    poses: Vec<EntityPath>,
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
            paths: Track::ALL
                .iter()
                .map(|t| EntityPath::from(t.path()))
                .collect(),
            poses: Track::ALL
                .iter()
                .map(|t| EntityPath::from(t.pose()))
                .collect(),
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
        for i in 0..Track::ALL.len() {
            rec.log(self.paths[i].clone(), &LineStrips2D::new([f.segments[i]]))?;
            let (origin, vector) = f.arrows[i];
            rec.log(
                self.poses[i].clone(),
                &Arrows2D::from_vectors([vector]).with_origins([origin]),
            )?;
        }
        let (origin, vector) = f.offset_arrow;
        rec.log(
            self.offset_arrow.clone(),
            &Arrows2D::from_vectors([vector]).with_origins([origin]),
        )?;
        Ok(())
    }
}
