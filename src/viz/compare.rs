//! `--compare` in the viewer: each integrator × input variant's path (over GT) and its APE over
//! time, one colour each, named in the legend and next to each path's current point.

use super::paths::{TIMELINE_SIM_TIME, TIMELINE_STEP};
use crate::compare::{VARIANTS, variant_name};
use crate::estimator::StepRecord;
use rerun::{
    Color, EntityPath, LineStrips2D, Points2D, RecordingStream, Scalars, SeriesLines, TimeColumn,
};

/// The root of the variants' paths (under `world`, which carries the 2D views' y-up mirror).
pub const COMPARE_WORLD: &str = "world/compare";
/// The root of the variants' APE series.
pub const COMPARE_PLOTS: &str = "plots/compare";

/// One colour per variant, in [`VARIANTS`] order: velocity in reds and purple, encoder in
/// blues and green (GT keeps its orange).
const COLORS: [[u8; 3]; 6] = [
    [229, 57, 53],
    [236, 64, 122],
    [171, 71, 188],
    [30, 136, 229],
    [0, 172, 193],
    [124, 179, 66],
];

/// `world/compare/<variant>/path`: one segment per step.
pub fn path(i: usize) -> String {
    let (integrator, input) = VARIANTS[i];
    format!("{COMPARE_WORLD}/{}/path", variant_name(integrator, input))
}

fn pose(i: usize) -> String {
    let (integrator, input) = VARIANTS[i];
    format!("{COMPARE_WORLD}/{}/pose", variant_name(integrator, input))
}

fn plot(i: usize) -> String {
    let (integrator, input) = VARIANTS[i];
    format!("{COMPARE_PLOTS}/{}", variant_name(integrator, input))
}

fn label(i: usize) -> String {
    let (integrator, input) = VARIANTS[i];
    format!("{} {}", integrator.name(), input.name())
}

/// The file's steps, buffered per variant and sent as column chunks (row by row, six variants
/// × three entities per step would cost a headless hour ten times its time).
#[derive(Default)]
struct Columns {
    times: Vec<f64>,
    steps: Vec<i64>,
    segments: Vec<Vec<[[f32; 2]; 2]>>,
    points: Vec<Vec<[f32; 2]>>,
    ape: Vec<Vec<f64>>,
}

/// Logs the variants' steps: row by row to a live viewer, in column chunks to the file.
pub struct CompareView {
    live: Option<RecordingStream>,
    file: Option<RecordingStream>,
    columns: Columns,
    entities: Vec<[EntityPath; 3]>,
    previous: Option<Vec<[f32; 2]>>,
}

impl CompareView {
    /// Sends the styling (names, colours) to each stream.
    pub fn new(
        live: Option<RecordingStream>,
        file: Option<RecordingStream>,
    ) -> anyhow::Result<Self> {
        for rec in live.iter().chain(&file) {
            for (i, c) in COLORS.iter().enumerate() {
                let color = Color::from_rgb(c[0], c[1], c[2]);
                rec.log_static(
                    plot(i),
                    &SeriesLines::new()
                        .with_names([format!("APE {} [m]", label(i))])
                        .with_colors([color])
                        .with_widths([super::style::SERIES_WIDTH]),
                )?;
                rec.log_static(
                    path(i),
                    &LineStrips2D::update_fields()
                        .with_colors([color])
                        .with_radii([rerun::Radius::new_ui_points(super::style::PATH_RADIUS_UI)]),
                )?;
                rec.log_static(
                    pose(i),
                    &Points2D::update_fields()
                        .with_colors([color])
                        .with_radii([rerun::Radius::new_ui_points(
                            2.0 * super::style::POSE_RADIUS_UI,
                        )])
                        .with_labels([label(i)])
                        .with_show_labels(true),
                )?;
            }
        }
        let n = VARIANTS.len();
        Ok(Self {
            live,
            file,
            columns: Columns {
                segments: vec![Vec::new(); n],
                points: vec![Vec::new(); n],
                ape: vec![Vec::new(); n],
                ..Columns::default()
            },
            entities: (0..n)
                .map(|i| [path(i), pose(i), plot(i)].map(EntityPath::from))
                .collect(),
            previous: None,
        })
    }

    /// The next step starts new path segments (after a restart).
    pub fn break_paths(&mut self) {
        self.previous = None;
    }

    /// One step of every variant, in [`VARIANTS`] order.
    pub fn log(&mut self, records: &[StepRecord]) -> anyhow::Result<()> {
        let Some(first) = records.first() else {
            return Ok(());
        };
        let points: Vec<[f32; 2]> = records
            .iter()
            .map(|r| [r.odo.x as f32, r.odo.y as f32])
            .collect();
        let previous = self
            .previous
            .replace(points.clone())
            .unwrap_or(points.clone());
        let ape: Vec<f64> = records
            .iter()
            .map(|r| crate::metrics::ape::translation_error(r.odo, r.gt))
            .collect();
        if let Some(rec) = &self.live {
            rec.set_duration_secs(TIMELINE_SIM_TIME, first.t);
            rec.set_time_sequence(TIMELINE_STEP, first.step as i64);
            for i in 0..records.len() {
                let [path, pose, plot] = &self.entities[i];
                rec.log(path.clone(), &LineStrips2D::new([[previous[i], points[i]]]))?;
                rec.log(pose.clone(), &Points2D::new([points[i]]))?;
                rec.log(plot.clone(), &Scalars::single(ape[i]))?;
            }
        }
        if self.file.is_some() {
            let c = &mut self.columns;
            c.times.push(first.t);
            c.steps.push(first.step as i64);
            for i in 0..records.len() {
                c.segments[i].push([previous[i], points[i]]);
                c.points[i].push(points[i]);
                c.ape[i].push(ape[i]);
            }
            if c.times.len() >= super::sink::FILE_CHUNK_STEPS {
                self.flush()?;
            }
        }
        Ok(())
    }

    /// Sends the file's buffered steps.
    fn flush(&mut self) -> anyhow::Result<()> {
        let (Some(rec), false) = (&self.file, self.columns.times.is_empty()) else {
            return Ok(());
        };
        let c = std::mem::take(&mut self.columns);
        let times = || {
            [
                TimeColumn::new_duration_secs(TIMELINE_SIM_TIME, c.times.iter().copied()),
                TimeColumn::new_sequence(TIMELINE_STEP, c.steps.iter().copied()),
            ]
        };
        for (i, [path, pose, plot]) in self.entities.iter().enumerate() {
            rec.send_columns(
                path.clone(),
                times(),
                LineStrips2D::new(c.segments[i].iter().copied()).columns_of_unit_batches()?,
            )?;
            rec.send_columns(
                pose.clone(),
                times(),
                Points2D::new(c.points[i].iter().copied()).columns_of_unit_batches()?,
            )?;
            rec.send_columns(
                plot.clone(),
                times(),
                Scalars::new(c.ape[i].iter().copied()).columns_of_unit_batches()?,
            )?;
        }
        let n = VARIANTS.len();
        self.columns = Columns {
            segments: vec![Vec::new(); n],
            points: vec![Vec::new(); n],
            ape: vec![Vec::new(); n],
            ..Columns::default()
        };
        Ok(())
    }

    /// Sends what is buffered and lets the streams go (the file closes when its sink finishes).
    pub fn finish(mut self) -> anyhow::Result<()> {
        self.flush()
    }
}
