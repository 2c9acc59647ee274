//! Row-by-row logging for live viewers: each step is logged as it happens.

use super::frame::{Frame, Labels, Rigid};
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
    /// Each track's path since its last live path row (see [`LIVE_PATH_SECONDS`]).
    pending: PerTrack<PendingPath>,
    /// The labels' latest places, logged again with every step's markers (see `write`).
    labels: Option<Labels>,
}

/// A live viewer draws every row of a path each frame (the paths show their whole history): one
/// row per step made that work grow by 20 rows a second per track, most of what a browser on
/// software rendering spent its frames on half an hour into a lesson. Live viewers get a path
/// row (a strip of the points since the previous one) every this many seconds of sim time; the
/// part since then rides on the marker's entity (`world/<track>/pose`, latest at the cursor) as
/// its "tail", so the drawn path still reaches the marker at every step. Files keep a segment
/// per step.
pub const LIVE_PATH_SECONDS: f64 = 1.0;

/// A track's points not yet in a live path row, and when the strip started.
#[derive(Debug, Clone, Default)]
struct PendingPath {
    points: Vec<[f32; 2]>,
    since: f64,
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
            pending: PerTrack::default(),
            labels: None,
        }
    }
}

impl RowWriter {
    pub fn write(&mut self, rec: &RecordingStream, f: &Frame) -> rerun::RecordingStreamResult<()> {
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
        if let Some(labels) = &f.labels {
            self.labels = Some(labels.clone());
        }
        // Every step's marker row holds the marker, the path's tail and the label (placed every
        // few steps, repeated in between): one chunk per entity and flush for the live viewers,
        // not one for the markers and another for the labels.
        for (track, path) in self.paths.iter() {
            let tail = self.pending[track].add(f.segments[track], f.t, |strip| {
                rec.log(path.clone(), &LineStrips2D::new([strip]))
            })?;
            let (origin, vector) = f.arrows[track];
            let arrow = Arrows2D::from_vectors([vector]).with_origins([origin]);
            let tail = LineStrips2D::new([tail]);
            match &self.labels {
                Some(labels) => {
                    let label = Points2D::new([labels.tracks[track]]);
                    rec.log(
                        self.poses[track].clone(),
                        &[&arrow as &dyn rerun::AsComponents, &tail, &label],
                    )?
                }
                None => rec.log(
                    self.poses[track].clone(),
                    &[&arrow as &dyn rerun::AsComponents, &tail],
                )?,
            }
        }
        let (origin, vector) = f.offset_arrow;
        let arrow = Arrows2D::from_vectors([vector]).with_origins([origin]);
        match &self.labels {
            Some(labels) => rec.log(
                self.offset_arrow.clone(),
                &[
                    &arrow as &dyn rerun::AsComponents,
                    &Points2D::new([labels.offset]),
                ],
            )?,
            None => rec.log(self.offset_arrow.clone(), &arrow)?,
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

    /// The paths' last points into path rows, at the stream's current time (the end of the run:
    /// a reader that saves the stream gets whole paths without the tails).
    pub fn finish(&mut self, rec: &RecordingStream) -> rerun::RecordingStreamResult<()> {
        for (track, path) in self.paths.iter() {
            let pending = &mut self.pending[track];
            if pending.points.len() >= 2 {
                let last = *pending.points.last().expect("two points");
                rec.log(
                    path.clone(),
                    &LineStrips2D::new([std::mem::replace(&mut pending.points, vec![last])]),
                )?;
            }
        }
        Ok(())
    }
}

impl PendingPath {
    /// Takes this step's segment; hands `log` a strip for a path row when one is due (and what
    /// was left of the previous segment when the path starts afresh); returns the tail.
    fn add(
        &mut self,
        [from, to]: [[f32; 2]; 2],
        t: f64,
        mut log: impl FnMut(Vec<[f32; 2]>) -> rerun::RecordingStreamResult<()>,
    ) -> rerun::RecordingStreamResult<Vec<[f32; 2]>> {
        if self.points.last() != Some(&from) {
            // The first step, or a restart (its segment starts at its own point).
            if self.points.len() >= 2 {
                log(std::mem::take(&mut self.points))?;
            }
            self.points = vec![from];
            self.since = t;
        }
        // A first step's segment is its point twice; a robot standing still repeats its point.
        if self.points.last() != Some(&to) {
            self.points.push(to);
        }
        if t - self.since >= LIVE_PATH_SECONDS - 1e-9 {
            if self.points.len() >= 2 {
                log(std::mem::replace(&mut self.points, vec![to]))?;
            }
            self.since = t;
        }
        Ok(self.points.clone())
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
        let (mut framer, mut writer, mut buffer) = (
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

    #[test]
    fn live_paths_come_in_one_row_a_second_and_the_tail_reaches_the_marker_at_every_step() {
        // A track on a straight line, a point every 50 ms: 45 steps, then a restart elsewhere
        // and 10 more steps.
        let point = |k: u32| [0.1 * k as f32, 0.0];
        let mut pending = PendingPath::default();
        let mut rows: Vec<(f64, Vec<[f32; 2]>)> = Vec::new();
        let mut previous = None;
        let mut seen = Vec::new();
        for k in 0..45u32 {
            let t = f64::from(k) * 0.05;
            let p = point(k);
            let segment = [previous.unwrap_or(p), p];
            previous = Some(p);
            seen.push(p);
            let tail = pending
                .add(segment, t, |strip| {
                    rows.push((t, strip));
                    Ok(())
                })
                .unwrap();
            // What is drawn: every path row, then the tail; it ends at the marker.
            assert_eq!(tail.last(), Some(&p), "step {k}");
            let mut drawn: Vec<[f32; 2]> = Vec::new();
            for (_, strip) in rows
                .iter()
                .map(|(t, s)| (t, s.as_slice()))
                .chain([(&t, &tail[..])])
            {
                // Each strip starts where the one before it ended.
                if let Some(last) = drawn.last() {
                    assert_eq!(strip.first(), Some(last), "step {k}: a gap in the path");
                    drawn.extend(&strip[1..]);
                } else {
                    drawn.extend(strip);
                }
            }
            drawn.dedup();
            assert_eq!(
                drawn, seen,
                "step {k}: the path drawn is every point so far"
            );
        }
        // A row at 1.0 s and 2.0 s (steps 20 and 40), 21 points each.
        let times: Vec<f64> = rows.iter().map(|(t, _)| *t).collect();
        assert_eq!(times.len(), 2, "{times:?}");
        assert!(
            (times[0] - 1.0).abs() < 1e-9 && (times[1] - 2.0).abs() < 1e-9,
            "{times:?}"
        );
        assert!(rows.iter().all(|(_, s)| s.len() == 21));
        // A restart: what was left (steps 40..44) becomes a row, the new strip starts afresh.
        let restart = [5.0, 5.0];
        let tail = pending
            .add([restart, restart], 2.25, |strip| {
                rows.push((2.25, strip));
                Ok(())
            })
            .unwrap();
        assert_eq!(rows.len(), 3);
        assert_eq!(rows[2].1, (40..45).map(point).collect::<Vec<_>>());
        assert_eq!(tail, vec![restart]);
    }
}
