//! `check` in the viewer: the student's published estimate ("yours") as a track of its own next
//! to GT and the reference odometry (ODO), its error against GT and its difference from the
//! reference over time, E1–E3 as published beside the correct ones computed from the student's
//! own path, the diagnosis in words, and the program's output as a text log on the timeline.
//!
//! Entities (stable, like `paths`): `world/yours/{path,pose,label}`, `plots/{x,y,yaw}/yours` (so tab
//! 1's plots show yours beside ODO and GT), `plots/yours/{ape,deviation,yaw_deviation}`,
//! `world/yours_experiments/e{1,2,3}/{published,correct}`, `check/diagnosis`, `check/program`.

use super::compare::SharedGtLabel;
use super::labels;
use super::paths::{TIMELINE_SIM_TIME, TIMELINE_STEP, Track};
use super::style::{self, PATH_RADIUS_UI, POSE_ARROW_LENGTH, POSE_RADIUS_UI, SERIES_WIDTH};
use crate::frames::Pose2;
use glam::DVec2;
use rerun::components::Radius;
use rerun::{
    Arrows2D, Color, LineStrips2D, Points2D, RecordingStream, Scalars, SeriesLines, TextDocument,
    TextLog, TextLogLevel,
};

/// The student's track.
pub const YOURS_ROOT: &str = "world/yours";
pub const YOURS_PATH: &str = "world/yours/path";
pub const YOURS_POSE: &str = "world/yours/pose";
/// "yours" beside the student's marker: an invisible point placed apart from the other labels.
pub const YOURS_LABEL: &str = "world/yours/label";
/// The student's track's name, in the 2D views.
pub const YOURS_LABEL_TEXT: &str = "yours";
/// x, y (m) and yaw (deg) of the student's estimate, in tab 1's plots beside ODO and GT.
pub const X_YOURS: &str = "plots/x/yours";
pub const Y_YOURS: &str = "plots/y/yours";
pub const YAW_YOURS: &str = "plots/yaw/yours";
/// The root of the check's own series.
pub const YOURS_PLOTS: &str = "plots/yours";
/// ‖p_yours − p_gt‖, m: the student's APE pose by pose (odometry error plus implementation error).
pub const YOURS_APE: &str = "plots/yours/ape";
/// ‖p_yours − p_reference‖, m: implementation error alone (same readings).
pub const YOURS_DEVIATION: &str = "plots/yours/deviation";
/// |wrap(yaw_yours − yaw_reference)|, deg.
pub const YOURS_YAW_DEVIATION: &str = "plots/yours/yaw_deviation";
/// The reference's APE beside yours (the same values as `plots/ape`, in the check's root so
/// its colour can be ODO's: `plots/ape` is magenta like yours).
pub const REFERENCE_APE: &str = "plots/yours/reference_ape";
/// E1–E3 as published, and as they should be from the student's own path.
pub const YOURS_EXPERIMENTS: &str = "world/yours_experiments";
/// The diagnosis and verdict (markdown), static; replaced at the end of the check.
pub const DIAGNOSIS: &str = "check/diagnosis";
/// The program's stdout and stderr, one text log entry per line, at the step it came.
pub const PROGRAM_LOG: &str = "check/program";

/// The student's colour: magenta, which no other track uses (ERROR_COLOR is a series colour).
pub const YOURS_COLOR: [u8; 3] = [216, 27, 96];
/// The check's difference-from-reference series: dark cyan.
pub const DEVIATION_COLOR: [u8; 3] = [0, 131, 143];

/// What the diagnosis view says until the check ends.
pub const DIAGNOSIS_PENDING: &str = "*The diagnosis and the verdict appear here when the check \
ends.* Meanwhile: **yours** (magenta) is what your program published through \
`signal.odolab.pose`; **ODO** (blue) is odolab's reference odometry from the same wheel readings; \
**GT** (orange) is ground truth.";

fn experiment_entity(i: usize, which: &str) -> String {
    format!("{YOURS_EXPERIMENTS}/e{}/{which}", i + 1)
}

fn rgb(c: [u8; 3]) -> Color {
    Color::from_rgb(c[0], c[1], c[2])
}

/// One step of the student's track, ready to log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct YoursFrame {
    pub t: f64,
    pub step: u64,
    /// The student's estimate at this step (the latest published), if any yet.
    pub pose: Option<Pose2>,
    /// Where it was at the previous step drawn (the path's segment starts there).
    pub previous: Option<Pose2>,
    pub ape: Option<f64>,
    /// The reference's APE at this step.
    pub reference_ape: f64,
    pub deviation: Option<f64>,
    pub yaw_deviation_deg: Option<f64>,
    /// E1–E3 published, and the correct ones from the student's path: (published, correct).
    pub experiments: Option<[([f64; 2], [f64; 2]); 3]>,
    pub previous_experiments: Option<[([f64; 2], [f64; 2]); 3]>,
    /// Where "yours" goes, when it moves at this step ([`YoursLabel`]).
    pub label: Option<[f32; 2]>,
}

/// Places "yours" beside the student's marker, clear of every marker (GT's, ODO's, its own) and
/// of GT's and ODO's labels as the run's viewer sink placed them at this step (and where they
/// were before: a viewer may show them there a moment longer), and of the views' static labels.
/// The run's sink records a step before the check's, so this step's places are known.
pub struct YoursLabel {
    others: SharedGtLabel,
    /// GT's and ODO's labels at the last placement.
    before: Option<[DVec2; 2]>,
}

impl YoursLabel {
    pub fn new(others: SharedGtLabel) -> Self {
        Self {
            others,
            before: None,
        }
    }

    /// Where "yours" goes at `step` (None at the steps the other labels do not move at), for
    /// the student's estimate at `yours` and GT and the reference at `gt`, `odo`.
    pub fn place(&mut self, step: u64, yours: DVec2, gt: DVec2, odo: DVec2) -> Option<[f32; 2]> {
        let others = self
            .others
            .lock()
            .ok()?
            .clone()
            .filter(|l| l.step == step)?;
        let scale = others.scale;
        let f64x2 = |p: [f32; 2]| DVec2::new(f64::from(p[0]), f64::from(p[1]));
        let placed = [f64x2(others.place), f64x2(others.odo_place)];
        let sizes = [
            labels::label_size(Track::Gt.label(), scale),
            labels::label_size(Track::Odo.label(), scale),
        ];
        let mut obstacles: Vec<(DVec2, DVec2)> = [gt, odo, yours]
            .into_iter()
            .map(|p| labels::marker_box(p, POSE_ARROW_LENGTH, scale))
            .collect();
        for now_or_before in std::iter::once(placed).chain(self.before) {
            obstacles.extend(now_or_before.into_iter().zip(sizes));
        }
        obstacles.extend(
            others
                .statics
                .iter()
                .map(|(p, text)| (*p, labels::label_size(text, scale))),
        );
        self.before = Some(placed);
        let size = labels::label_size(YOURS_LABEL_TEXT, scale);
        let centre = labels::place(&[yours], &[size], &obstacles)[0];
        Some([centre.x as f32, centre.y as f32])
    }

    /// The next placement starts afresh (after a restart).
    pub fn break_paths(&mut self) {
        self.before = None;
    }
}

/// Logs the check's entities to the run's streams (the live one and the file's).
pub struct CheckView {
    streams: Vec<RecordingStream>,
    label: YoursLabel,
}

impl CheckView {
    /// Sends the styling and the pending diagnosis to each stream; `others`: GT's and ODO's
    /// labels as the run's viewer sink places them ([`crate::viz::sink::RerunSink::gt_label`]).
    pub fn new(
        live: Option<RecordingStream>,
        file: Option<RecordingStream>,
        others: SharedGtLabel,
    ) -> anyhow::Result<Self> {
        let streams: Vec<RecordingStream> = live.into_iter().chain(file).collect();
        for rec in &streams {
            rec.log_static(
                YOURS_PATH,
                &LineStrips2D::update_fields()
                    .with_colors([rgb(YOURS_COLOR)])
                    .with_radii([Radius::new_ui_points(PATH_RADIUS_UI * 1.5)])
                    .with_draw_order(5.0),
            )?;
            rec.log_static(
                YOURS_POSE,
                &Arrows2D::update_fields()
                    .with_colors([rgb(YOURS_COLOR)])
                    .with_radii([Radius::new_ui_points(POSE_RADIUS_UI)])
                    .with_draw_order(6.0),
            )?;
            rec.log_static(
                YOURS_LABEL,
                &style::label_style(YOURS_LABEL_TEXT, YOURS_COLOR),
            )?;
            for (path, name, color) in [
                (X_YOURS, "x yours [m]", YOURS_COLOR),
                (Y_YOURS, "y yours [m]", YOURS_COLOR),
                (YAW_YOURS, "yaw yours [deg]", YOURS_COLOR),
                (YOURS_APE, "yours vs GT: ‖p_yours − p_gt‖ [m]", YOURS_COLOR),
                (
                    YOURS_DEVIATION,
                    "yours vs reference (same readings): ‖p_yours − p_ref‖ [m]",
                    DEVIATION_COLOR,
                ),
                (
                    YOURS_YAW_DEVIATION,
                    "yours vs reference: |yaw_yours − yaw_ref| [deg]",
                    DEVIATION_COLOR,
                ),
                (
                    REFERENCE_APE,
                    "reference ODO vs GT: ‖p_odo − p_gt‖ [m]",
                    style::ODO_COLOR,
                ),
            ] {
                rec.log_static(
                    path,
                    &SeriesLines::new()
                        .with_names([name])
                        .with_colors([rgb(color)])
                        .with_widths([SERIES_WIDTH]),
                )?;
            }
            let e_colors = [style::E1_COLOR, style::E2_COLOR, style::E3_COLOR];
            for (i, c) in e_colors.iter().enumerate() {
                rec.log_static(
                    experiment_entity(i, "correct"),
                    &LineStrips2D::update_fields()
                        .with_colors([rgb(*c)])
                        .with_radii([Radius::new_ui_points(PATH_RADIUS_UI * 3.0)]),
                )?;
                rec.log_static(
                    experiment_entity(i, "published"),
                    &LineStrips2D::update_fields()
                        .with_colors([rgb(YOURS_COLOR)])
                        .with_radii([Radius::new_ui_points(PATH_RADIUS_UI)])
                        .with_draw_order(5.0),
                )?;
            }
            rec.log_static(DIAGNOSIS, &TextDocument::from_markdown(DIAGNOSIS_PENDING))?;
        }
        Ok(Self {
            streams,
            label: YoursLabel::new(others),
        })
    }

    /// Where "yours" goes at this step, if it moves now ([`YoursLabel::place`]).
    pub fn place_label(
        &mut self,
        step: u64,
        yours: DVec2,
        gt: DVec2,
        odo: DVec2,
    ) -> Option<[f32; 2]> {
        self.label.place(step, yours, gt, odo)
    }

    /// The next step starts afresh (after a restart).
    pub fn break_paths(&mut self) {
        self.label.break_paths();
    }

    /// One step of the student's track and series.
    pub fn log(&self, f: &YoursFrame) -> anyhow::Result<()> {
        for rec in &self.streams {
            rec.set_duration_secs(TIMELINE_SIM_TIME, f.t);
            rec.set_time_sequence(TIMELINE_STEP, f.step as i64);
            if let Some(p) = f.pose {
                let from = f.previous.unwrap_or(p);
                rec.log(
                    YOURS_PATH,
                    &LineStrips2D::new([[
                        [from.x as f32, from.y as f32],
                        [p.x as f32, p.y as f32],
                    ]]),
                )?;
                let (s, c) = p.yaw.sin_cos();
                let l = POSE_ARROW_LENGTH as f32;
                rec.log(
                    YOURS_POSE,
                    &Arrows2D::from_vectors([[l * c as f32, l * s as f32]])
                        .with_origins([[p.x as f32, p.y as f32]]),
                )?;
                if let Some(place) = f.label {
                    rec.log(YOURS_LABEL, &Points2D::new([place]))?;
                }
                rec.log(X_YOURS, &Scalars::single(p.x))?;
                rec.log(Y_YOURS, &Scalars::single(p.y))?;
                rec.log(YAW_YOURS, &Scalars::single(p.yaw.to_degrees()))?;
            }
            for (path, v) in [
                (REFERENCE_APE, Some(f.reference_ape)),
                (YOURS_APE, f.ape),
                (YOURS_DEVIATION, f.deviation),
                (YOURS_YAW_DEVIATION, f.yaw_deviation_deg),
            ] {
                if let Some(v) = v {
                    rec.log(path, &Scalars::single(v))?;
                }
            }
            if let Some(now) = f.experiments {
                let before = f.previous_experiments.unwrap_or(now);
                for i in 0..3 {
                    let seg = |a: [f64; 2], b: [f64; 2]| {
                        LineStrips2D::new([[
                            [a[0] as f32, a[1] as f32],
                            [b[0] as f32, b[1] as f32],
                        ]])
                    };
                    rec.log(
                        experiment_entity(i, "published"),
                        &seg(before[i].0, now[i].0),
                    )?;
                    rec.log(experiment_entity(i, "correct"), &seg(before[i].1, now[i].1))?;
                }
            }
        }
        Ok(())
    }

    /// A line the program wrote, at the step it came (stderr as a warning).
    pub fn log_line(&self, t: f64, step: u64, text: &str, stderr: bool) -> anyhow::Result<()> {
        let level = if stderr {
            TextLogLevel::WARN
        } else {
            TextLogLevel::INFO
        };
        for rec in &self.streams {
            rec.set_duration_secs(TIMELINE_SIM_TIME, t);
            rec.set_time_sequence(TIMELINE_STEP, step as i64);
            rec.log(PROGRAM_LOG, &TextLog::new(text).with_level(level))?;
        }
        Ok(())
    }

    /// The diagnosis and verdict, replacing the pending text.
    pub fn log_diagnosis(&self, markdown: &str) -> anyhow::Result<()> {
        for rec in &self.streams {
            rec.log_static(DIAGNOSIS, &TextDocument::from_markdown(markdown))?;
        }
        Ok(())
    }

    /// Lets the streams go (the file closes when the run's sink finishes).
    pub fn finish(self) {}
}
