//! Row-by-row logging for live viewers: each step is logged as it happens.

use super::frame::{Frame, Rigid};
use super::paths::{
    APE_NOW, BASE_FRAMES, CHAIN_ENDS, FRAMES_PATH_GT, FRAMES_PATH_ODO, OFFSET, OFFSET_ARROW,
    PerTrack, RAW_RUN, RAW_SAMPLE, RPE_RUNNING, Series, TIMELINE_SIM_TIME, TIMELINE_STEP,
    YAW_LIMITS, YAW_UNWRAPPED,
};
use rerun::{
    Arrows2D, EntityPath, LineStrips2D, LineStrips3D, Points2D, Quaternion, RecordingStream,
    Scalars, Transform3D,
};

/// Logs frames one row at a time, with entity paths parsed once.
pub struct RowWriter {
    series: Vec<EntityPath>,
    offset: EntityPath,
    yaw_unwrapped: EntityPath,
    /// APE now, RPE running, raw sample, raw run.
    extra: [EntityPath; 4],
    offset_arrow: EntityPath,
    paths: PerTrack<EntityPath>,
    poses: PerTrack<EntityPath>,
    bases: [EntityPath; 2],
    chain_ends: [EntityPath; 2],
    floor_paths: [EntityPath; 2],
}

impl Default for RowWriter {
    fn default() -> Self {
        Self {
            series: Series::ALL
                .iter()
                .map(|s| EntityPath::from(s.path()))
                .collect(),
            offset: EntityPath::from(OFFSET),
            yaw_unwrapped: EntityPath::from(YAW_UNWRAPPED),
            extra: [APE_NOW, RPE_RUNNING, RAW_SAMPLE, RAW_RUN].map(EntityPath::from),
            offset_arrow: EntityPath::from(OFFSET_ARROW),
            paths: PerTrack::from_fn(|t| EntityPath::from(t.path())),
            poses: PerTrack::from_fn(|t| EntityPath::from(t.pose())),
            bases: BASE_FRAMES.map(EntityPath::from),
            chain_ends: CHAIN_ENDS.map(EntityPath::from),
            floor_paths: [FRAMES_PATH_GT, FRAMES_PATH_ODO].map(EntityPath::from),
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
        rec.log(self.yaw_unwrapped.clone(), &Scalars::new(f.yaw_unwrapped))?;
        let [ape, rpe, raw, run] = &self.extra;
        rec.log(ape.clone(), &Scalars::single(f.ape))?;
        rec.log(rpe.clone(), &Scalars::single(f.rpe))?;
        rec.log(raw.clone(), &Scalars::new(f.raw))?;
        if let Some(state) = f.run {
            rec.log(run.clone(), &Scalars::new(state))?;
        }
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
        if let Some(labels) = &f.labels {
            for (track, path) in self.poses.iter() {
                rec.log(path.clone(), &Points2D::new([labels.tracks[track]]))?;
            }
            rec.log(self.offset_arrow.clone(), &Points2D::new([labels.offset]))?;
        }
        if f.yaw_limits {
            log_yaw_limits(rec)?;
        }
        let pose = |(translation, q): Rigid| {
            Transform3D::update_fields()
                .with_translation(translation)
                .with_quaternion(Quaternion::from_xyzw(q))
        };
        // Tab 5's moving frames every step: a live viewer follows the robot smoothly (a file
        // keeps fewer, see `Frame::file_tab5`).
        for (path, base) in self.bases.iter().zip(f.bases) {
            rec.log(path.clone(), &pose(base))?;
        }
        for path in &self.chain_ends {
            rec.log(path.clone(), &pose(f.chain_end))?;
        }
        if let Some(segments) = f.floor {
            for (path, segment) in self.floor_paths.iter().zip(segments) {
                rec.log(path.clone(), &LineStrips3D::new([segment]))?;
            }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::{Estimator, EstimatorConfig};
    use crate::frames::{ExperimentParams, Experiments, Pose2};
    use crate::odometry::{InputMode, Integrator, WheelGeometry};
    use crate::sim::Sample;
    use crate::viz::columns::ColumnBuffer;
    use crate::viz::frame::Framer;
    use crate::viz::frames3d::{BASES_EVERY, DETAIL_EVERY};
    use rerun::external::re_log_types::LogMsg;
    use std::collections::BTreeMap;

    /// Rows per entity of what a stream in memory received.
    fn rows(storage: rerun::sink::MemorySinkStorage) -> BTreeMap<String, usize> {
        let mut rows = BTreeMap::new();
        for msg in storage.take() {
            if let LogMsg::ArrowMsg(_, arrow) = msg {
                let chunk = rerun::log::Chunk::from_arrow_msg(&arrow).unwrap();
                if !chunk.is_static() {
                    *rows.entry(chunk.entity_path().to_string()).or_default() += chunk.num_rows();
                }
            }
        }
        rows
    }

    #[test]
    fn a_live_viewer_gets_tab_5s_moving_frames_every_step_and_a_file_fewer() {
        // A robot on a gentle left arc, 20 steps a second (what is counted is rows, not values).
        let sample = |k: u32| {
            let t = f64::from(k) * 0.05;
            Sample {
                t,
                omega_l: 4.0,
                omega_r: 4.4,
                angle_l: 4.0 * t,
                angle_r: 4.4 * t,
                gt_world: Pose2::new(0.4 * t, 0.01 * t * t, 0.05 * t),
            }
        };
        let first = sample(0);
        let params = ExperimentParams {
            rot_deg: 90.0,
            tx: 2.0,
            ty: 3.0,
        };
        let config = EstimatorConfig {
            wheels: WheelGeometry::symmetric(0.0975, 0.1655),
            noise: crate::uncertainty::WheelNoise::default(),
            integrator: Integrator::Euler,
            input: InputMode::Velocity,
            experiments: Experiments::new(params.rot_deg, params.tx, params.ty),
        };
        let (mut estimator, rec0) = Estimator::start(config, &first);
        let mut records = vec![rec0];
        records.extend((1..=40).map(|k| estimator.update(&sample(k))));
        let (live, live_storage) = rerun::RecordingStreamBuilder::new("test").memory().unwrap();
        let (file, file_storage) = rerun::RecordingStreamBuilder::new("test").memory().unwrap();
        let (mut framer, writer, mut buffer) = (
            Framer::new(params),
            RowWriter::default(),
            ColumnBuffer::new(),
        );
        for r in &records {
            let frame = framer.frame(r);
            writer.write(&live, &frame).unwrap();
            buffer.push(&frame);
        }
        buffer.flush(&file).unwrap();
        live.flush_blocking().unwrap();
        file.flush_blocking().unwrap();
        let (live, file) = (rows(live_storage), rows(file_storage));
        let every = |n: u64| (0..=40).filter(|k| k % n == 0).count();
        for entity in BASE_FRAMES.iter().chain(&CHAIN_ENDS) {
            assert_eq!(
                live.get(&format!("/{entity}")),
                Some(&41),
                "{entity}: {live:?}"
            );
        }
        for entity in BASE_FRAMES {
            let want = every(BASES_EVERY);
            assert_eq!(
                file.get(&format!("/{entity}")),
                Some(&want),
                "{entity}: {file:?}"
            );
        }
        for entity in CHAIN_ENDS {
            let want = every(DETAIL_EVERY);
            assert_eq!(
                file.get(&format!("/{entity}")),
                Some(&want),
                "{entity}: {file:?}"
            );
        }
        // The floor paths get a point every DETAIL_EVERY steps on both.
        for entity in [FRAMES_PATH_GT, FRAMES_PATH_ODO] {
            let want = every(DETAIL_EVERY);
            assert_eq!(live.get(&format!("/{entity}")), Some(&want), "{entity}");
            assert_eq!(file.get(&format!("/{entity}")), Some(&want), "{entity}");
        }
    }
}
