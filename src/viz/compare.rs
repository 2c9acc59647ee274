//! `--compare` in the viewer: each integrator × input variant's path (over GT) and its APE over
//! time, one colour each, named in the legend and next to each path's current point.

use super::paths::{TIMELINE_SIM_TIME, TIMELINE_STEP};
use crate::compare::{VARIANTS, variant_name};
use crate::estimator::StepRecord;
use rerun::{Color, EntityPath, LineStrips2D, Points2D, RecordingStream, Scalars, SeriesLines};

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

/// Logs the variants' steps to some streams (the live one, the file's).
pub struct CompareView {
    streams: Vec<RecordingStream>,
    entities: Vec<[EntityPath; 3]>,
    previous: Option<Vec<[f32; 2]>>,
}

impl CompareView {
    /// Sends the styling (names, colours) to every stream.
    pub fn new(streams: Vec<RecordingStream>) -> anyhow::Result<Self> {
        for rec in &streams {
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
                        .with_radii([super::style::PATH_RADIUS]),
                )?;
                rec.log_static(
                    pose(i),
                    &Points2D::update_fields()
                        .with_colors([color])
                        .with_radii([super::style::POSE_RADIUS])
                        .with_labels([label(i)])
                        .with_show_labels(true),
                )?;
            }
        }
        Ok(Self {
            streams,
            entities: (0..VARIANTS.len())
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
        let points: Vec<[f32; 2]> = records
            .iter()
            .map(|r| [r.odo.x as f32, r.odo.y as f32])
            .collect();
        let previous = self
            .previous
            .replace(points.clone())
            .unwrap_or(points.clone());
        let Some(first) = records.first() else {
            return Ok(());
        };
        for rec in &self.streams {
            rec.set_duration_secs(TIMELINE_SIM_TIME, first.t);
            rec.set_time_sequence(TIMELINE_STEP, first.step as i64);
            for (i, r) in records.iter().enumerate() {
                let [path, pose, plot] = &self.entities[i];
                rec.log(path.clone(), &LineStrips2D::new([[previous[i], points[i]]]))?;
                rec.log(pose.clone(), &Points2D::new([points[i]]))?;
                rec.log(
                    plot.clone(),
                    &Scalars::single(crate::metrics::ape::translation_error(r.odo, r.gt)),
                )?;
            }
        }
        Ok(())
    }
}
