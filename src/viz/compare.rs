//! `--compare` in the viewer: each integrator × input variant's path (over GT) and its APE over
//! time, one colour each, named in the legend and next to each path's current point. The
//! variants end close together, so their names are placed apart like the tracks' (`labels`),
//! clear of each other, of every variant's dot, and of GT's marker and label.

use super::labels;
use super::paths::{TIMELINE_SIM_TIME, TIMELINE_STEP};
use super::style::{POSE_ARROW_LENGTH, POSE_RADIUS_UI};
use crate::estimator::StepRecord;
use crate::odometry::{VARIANTS, variant_name};
use glam::DVec2;
use rerun::{
    Color, EntityPath, LineStrips2D, Points2D, RecordingStream, Scalars, SeriesLines, TimeColumn,
};
use std::sync::{Arc, Mutex};

/// GT's label where the run's viewer sink placed it at `step`, and the Compare view's scale
/// (metres per pixel, `labels::gt_odo_scale`): what the variants' labels keep clear of, and
/// the size they are placed for. The viewer sink
/// records a step before the Compare sink does, so the Compare sink reads this step's.
#[derive(Debug, Clone, PartialEq)]
pub struct GtLabel {
    pub step: u64,
    pub place: [f32; 2],
    /// ODO's label then (`check`'s "yours" keeps clear of both).
    pub odo_place: [f32; 2],
    pub scale: f64,
    /// The views' static labels (the axes', "start"): where and what.
    pub statics: Vec<(DVec2, String)>,
}

/// Shared between the viewer sink (writes) and the Compare view (reads).
pub type SharedGtLabel = Arc<Mutex<Option<GtLabel>>>;

/// The root of the variants' paths (under `world`, which carries the 2D views' y-up mirror).
pub const COMPARE_WORLD: &str = "world/compare";
/// The root of the variants' APE series.
pub const COMPARE_PLOTS: &str = "plots/compare";

/// The variants' current points: dots this big (UI points).
pub const DOT_RADIUS_UI: f32 = 2.0 * POSE_RADIUS_UI;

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

/// `world/compare/<variant>/label`: the variant's name, an invisible point placed apart.
fn label_entity(i: usize) -> String {
    let (integrator, input) = VARIANTS[i];
    format!("{COMPARE_WORLD}/{}/label", variant_name(integrator, input))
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
    /// The steps the labels moved at, and where each variant's went.
    label_times: Vec<f64>,
    label_steps: Vec<i64>,
    labels: Vec<Vec<[f32; 2]>>,
}

impl Columns {
    fn new() -> Self {
        let n = VARIANTS.len();
        Self {
            segments: vec![Vec::new(); n],
            points: vec![Vec::new(); n],
            ape: vec![Vec::new(); n],
            labels: vec![Vec::new(); n],
            ..Self::default()
        }
    }
}

/// Logs the variants' steps: row by row to a live viewer, in column chunks to the file.
pub struct CompareView {
    live: Option<RecordingStream>,
    file: Option<RecordingStream>,
    columns: Columns,
    entities: Vec<[EntityPath; 4]>,
    previous: Option<Vec<[f32; 2]>>,
    gt_label: SharedGtLabel,
    /// The names' last placement, and GT's label then: the next placement keeps clear of where
    /// they were (see `labels::place_steadily`).
    placed: Option<(Vec<DVec2>, DVec2)>,
}

impl CompareView {
    /// Sends the styling (names, colours) to each stream.
    pub fn new(
        live: Option<RecordingStream>,
        file: Option<RecordingStream>,
        gt_label: SharedGtLabel,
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
                        .with_radii([rerun::Radius::new_ui_points(DOT_RADIUS_UI)]),
                )?;
                rec.log_static(label_entity(i), &super::style::label_style(&label(i), *c))?;
            }
        }
        Ok(Self {
            live,
            file,
            columns: Columns::new(),
            entities: (0..VARIANTS.len())
                .map(|i| [path(i), pose(i), plot(i), label_entity(i)].map(EntityPath::from))
                .collect(),
            previous: None,
            gt_label,
            placed: None,
        })
    }

    /// Where the variants' labels go at this step, if GT's label was placed at it (every few
    /// steps): apart from each other, the dots, GT's arrow and label, and the static labels.
    fn labels(&mut self, step: u64, points: &[[f32; 2]], gt: DVec2) -> Option<Vec<[f32; 2]>> {
        let gt_label = self
            .gt_label
            .lock()
            .ok()?
            .clone()
            .filter(|l| l.step == step)?;
        let scale = gt_label.scale;
        let points: Vec<DVec2> = points
            .iter()
            .map(|p| DVec2::new(f64::from(p[0]), f64::from(p[1])))
            .collect();
        let sizes: Vec<DVec2> = (0..points.len())
            .map(|i| labels::label_size(&label(i), scale))
            .collect();
        let dot = 2.0 * (f64::from(DOT_RADIUS_UI) + labels::MARKER_MARGIN_PX) * scale;
        let mut obstacles: Vec<(DVec2, DVec2)> =
            points.iter().map(|&p| (p, DVec2::splat(dot))).collect();
        obstacles.push(labels::marker_box(gt, POSE_ARROW_LENGTH, scale));
        let [x, y] = gt_label.place;
        let gt_place = DVec2::new(f64::from(x), f64::from(y));
        let gt_size = labels::label_size(super::paths::Track::Gt.label(), scale);
        obstacles.push((gt_place, gt_size));
        // Where GT's label was: a viewer may show it there a moment longer.
        if let Some((_, before)) = &self.placed {
            obstacles.push((*before, gt_size));
        }
        obstacles.extend(
            gt_label
                .statics
                .iter()
                .map(|(p, text)| (*p, labels::label_size(text, scale))),
        );
        let previous = self.placed.as_ref().map(|(p, _)| p.as_slice());
        let centres = labels::place_steadily(&points, &sizes, &obstacles, previous);
        let logged = centres.iter().map(|c| [c.x as f32, c.y as f32]).collect();
        self.placed = Some((centres, gt_place));
        Some(logged)
    }

    /// The next step starts new path segments (after a restart).
    pub fn break_paths(&mut self) {
        self.previous = None;
        self.placed = None;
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
        let places = self.labels(first.step, &points, first.gt.position());
        if let Some(rec) = &self.live {
            rec.set_duration_secs(TIMELINE_SIM_TIME, first.t);
            rec.set_time_sequence(TIMELINE_STEP, first.step as i64);
            for i in 0..records.len() {
                let [path, pose, plot, label] = &self.entities[i];
                rec.log(path.clone(), &LineStrips2D::new([[previous[i], points[i]]]))?;
                rec.log(pose.clone(), &Points2D::new([points[i]]))?;
                rec.log(plot.clone(), &Scalars::single(ape[i]))?;
                if let Some(places) = &places {
                    rec.log(label.clone(), &Points2D::new([places[i]]))?;
                }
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
            if let Some(places) = places {
                c.label_times.push(first.t);
                c.label_steps.push(first.step as i64);
                for (column, place) in c.labels.iter_mut().zip(places) {
                    column.push(place);
                }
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
        for (i, [path, pose, plot, label]) in self.entities.iter().enumerate() {
            if !c.label_times.is_empty() {
                rec.send_columns(
                    label.clone(),
                    [
                        TimeColumn::new_duration_secs(
                            TIMELINE_SIM_TIME,
                            c.label_times.iter().copied(),
                        ),
                        TimeColumn::new_sequence(TIMELINE_STEP, c.label_steps.iter().copied()),
                    ],
                    Points2D::new(c.labels[i].iter().copied()).columns_of_unit_batches()?,
                )?;
            }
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
        self.columns = Columns::new();
        Ok(())
    }

    /// Sends what is buffered and lets the streams go (the file closes when its sink finishes).
    pub fn finish(mut self) -> anyhow::Result<()> {
        self.flush()
    }
}
