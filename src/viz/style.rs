//! How each series and path looks: one colour per source, used in every window, and names a
//! student understands. Logged once, statically.

use super::paths::{Series, Track};
use crate::estimator::StepRecord;
use crate::frames::Experiments;
use glam::DMat4;
use rerun::components::Radius;

/// RGB colours chosen to stay distinct and readable on the native viewer's dark background and on
/// the light one a browser in light mode gives the web viewer (and for the common colour-vision
/// deficiencies: blue/orange carry the main ODO/GT contrast).
pub const GT_COLOR: [u8; 3] = [255, 167, 38]; // orange: the truth
pub const ODO_COLOR: [u8; 3] = [66, 165, 245]; // blue: what odometry believes
pub const E1_COLOR: [u8; 3] = [171, 71, 188]; // purple
pub const E2_COLOR: [u8; 3] = [102, 187, 106]; // green
pub const E3_COLOR: [u8; 3] = [239, 83, 80]; // red
pub const ERROR_COLOR: [u8; 3] = [216, 27, 96]; // magenta: odo − gt (yellow vanished on white)
pub const WHEEL_LEFT_COLOR: [u8; 3] = [38, 198, 218]; // cyan
pub const WHEEL_RIGHT_COLOR: [u8; 3] = [175, 180, 43]; // olive
pub const OFFSET_ARROW_COLOR: [u8; 3] = [0, 150, 136]; // teal: neither E2 nor E3, seen on both themes
/// The y line of the E3 − E2 plot (its x line is the arrow's teal): a brown no track uses.
pub const OFFSET_Y_COLOR: [u8; 3] = [141, 110, 99];

/// Line width of the time series, UI points.
pub const SERIES_WIDTH: f32 = 2.0;
/// Line radii are in UI points, not metres, so lines and arrows keep their width on screen
/// however far the framing grows (TX = 20 m frames tens of metres).
/// Path line radius.
pub const PATH_RADIUS_UI: f32 = 1.0;
/// Pose arrow length in metres (at least; see `frame::arrow_length`) and line radius: the arrow
/// head is drawn in proportion to the radius, so it has the same size on screen at any zoom.
pub const POSE_ARROW_LENGTH: f64 = 0.35;
pub const POSE_RADIUS_UI: f32 = 2.5;
/// The E2 → E3 arrow: thinner than a pose marker, drawn above the paths.
pub const OFFSET_ARROW_RADIUS_UI: f32 = 1.75;
pub const OFFSET_ARROW_LABEL: &str = "E3 − E2 = (R − I)·t";

impl Track {
    pub fn color(self) -> [u8; 3] {
        match self {
            Track::Gt => GT_COLOR,
            Track::Odo => ODO_COLOR,
            Track::E1 => E1_COLOR,
            Track::E2 => E2_COLOR,
            Track::E3 => E3_COLOR,
        }
    }

    /// The label shown next to the pose marker.
    pub fn label(self) -> &'static str {
        match self {
            Track::Gt => "GT",
            Track::Odo => "ODO",
            Track::E1 => "E1 = R·p",
            Track::E2 => "E2 = T·R·p",
            Track::E3 => "E3 = R·T·p",
        }
    }

    /// Position and heading of this track at a step, as its entity logs them: GT and ODO in the
    /// initial frame; E1, E2, E3 as the ODO pose itself, which their entity's transform
    /// ([`Track::transform`]) carries to R·p, T·R·p and R·T·p — so a new ROT_DEG, TX or TY
    /// redraws each of them, whole history included, with one transform.
    pub fn logged_pose(self, rec: &StepRecord) -> ([f64; 2], f64) {
        match self {
            Track::Gt => ([rec.gt.x, rec.gt.y], rec.gt.yaw),
            Track::Odo | Track::E1 | Track::E2 | Track::E3 => ([rec.odo.x, rec.odo.y], rec.odo.yaw),
        }
    }

    /// Where the track is drawn at a step, in the initial frame (after its transform).
    pub fn drawn_point(self, rec: &StepRecord) -> [f64; 2] {
        match self {
            Track::Gt => [rec.gt.x, rec.gt.y],
            Track::Odo => [rec.odo.x, rec.odo.y],
            Track::E1 => rec.experiments.e1,
            Track::E2 => rec.experiments.e2,
            Track::E3 => rec.experiments.e3,
        }
    }

    /// The homogeneous transform from the logged to the drawn coordinates: R, T·R, R·T for
    /// E1, E2, E3; none for GT and ODO.
    pub fn transform(self, ex: &Experiments) -> Option<DMat4> {
        match self {
            Track::Gt | Track::Odo => None,
            Track::E1 => Some(ex.r),
            Track::E2 => Some(ex.tr),
            Track::E3 => Some(ex.rt),
        }
    }
}

/// Logs each experiment track's transform (R, T·R, R·T as rerun `Transform3D`s on
/// `world/e1`, `world/e2`, `world/e3`) at the stream's current time.
pub fn log_experiment_transforms(
    rec: &rerun::RecordingStream,
    ex: &Experiments,
) -> rerun::RecordingStreamResult<()> {
    for track in Track::ALL {
        let Some(m) = track.transform(ex) else {
            continue;
        };
        let column = |i: usize| {
            let c = m.col(i);
            rerun::datatypes::Vec3D([c.x as f32, c.y as f32, c.z as f32])
        };
        let mat = rerun::datatypes::Mat3x3::from([column(0), column(1), column(2)]);
        let t = m.col(3);
        rec.log(
            track.root(),
            &rerun::Transform3D::from_translation_mat3x3(
                [t.x as f32, t.y as f32, t.z as f32],
                rerun::components::TransformMat3x3(mat),
            ),
        )?;
    }
    Ok(())
}

/// Yaw of ODO and GT without wraps, radians.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContinuousYaw {
    pub odo: f64,
    pub gt: f64,
}

/// The ±180° lines of the yaw plots: grey, thin, named.
pub const YAW_LIMITS_COLOR: [u8; 3] = [140, 140, 140];

impl Series {
    /// The legend name.
    pub fn name(self) -> &'static str {
        match self {
            Series::XOdo => "ODO x [m]",
            Series::XGt => "GT x [m]",
            Series::YOdo => "ODO y [m]",
            Series::YGt => "GT y [m]",
            Series::YawOdo => "ODO yaw [deg]",
            Series::YawGt => "GT yaw [deg]",
            Series::ErrorX => "e_x = x_odo − x_gt [m]",
            Series::ErrorY => "e_y = y_odo − y_gt [m]",
            Series::ErrorYaw => "e_yaw [deg]",
            Series::WheelLeft => "left wheel ω_l [rad/s]",
            Series::WheelRight => "right wheel ω_r [rad/s]",
        }
    }

    pub fn color(self) -> [u8; 3] {
        match self {
            Series::XOdo | Series::YOdo | Series::YawOdo => ODO_COLOR,
            Series::XGt | Series::YGt | Series::YawGt => GT_COLOR,
            Series::ErrorX | Series::ErrorY | Series::ErrorYaw => ERROR_COLOR,
            Series::WheelLeft => WHEEL_LEFT_COLOR,
            Series::WheelRight => WHEEL_RIGHT_COLOR,
        }
    }

    /// The plotted value at a step (yaw and e_yaw in degrees, as the reference experiment).
    pub fn value(self, rec: &StepRecord) -> f64 {
        match self {
            Series::XOdo => rec.odo.x,
            Series::XGt => rec.gt.x,
            Series::YOdo => rec.odo.y,
            Series::YGt => rec.gt.y,
            Series::YawOdo => rec.odo.yaw.to_degrees(),
            Series::YawGt => rec.gt.yaw.to_degrees(),
            Series::ErrorX => rec.error.x,
            Series::ErrorY => rec.error.y,
            Series::ErrorYaw => rec.error.yaw.to_degrees(),
            Series::WheelLeft => rec.sample.omega_l,
            Series::WheelRight => rec.sample.omega_r,
        }
    }
}

/// Walls and obstacles: a quiet grey, so the paths stay in front.
pub const ARENA_COLOR: [u8; 3] = [110, 110, 110];
pub const ARENA_RADIUS_UI: f32 = 0.75;

/// Logs the arena's outlines (initial frame), once, statically.
pub fn log_arena(
    rec: &rerun::RecordingStream,
    outlines: &[Vec<glam::DVec2>],
) -> rerun::RecordingStreamResult<()> {
    let strips = outlines.iter().map(|o| {
        o.iter()
            .map(|p| [p.x as f32, p.y as f32])
            .collect::<Vec<_>>()
    });
    let [r, g, b] = ARENA_COLOR;
    rec.log_static(
        super::paths::ARENA,
        &rerun::LineStrips2D::new(strips)
            .with_colors([rerun::Color::from_rgb(r, g, b)])
            .with_radii([Radius::new_ui_points(ARENA_RADIUS_UI)])
            .with_draw_order(-1.0),
    )
}

/// A marker's label: an invisible point (no radius) on the marker's own entity, placed every 4th
/// step where it covers no other label (see `labels`); the arrow itself has no label, since
/// rerun puts an arrow's label at its middle, where GT's and ODO's sit on each other.
pub(crate) fn label_style(text: &str, color: [u8; 3]) -> rerun::Points2D {
    rerun::Points2D::update_fields()
        .with_labels([text])
        .with_colors([rerun::Color::from_rgb(color[0], color[1], color[2])])
        .with_radii([Radius::new_ui_points(0.0)])
        .with_show_labels(true)
        .with_draw_order(11.0)
}

/// Logs every entity's styling once, as static data: series names, colours and widths, path
/// colours and widths, pose marker colours and labels.
pub fn log_styling(rec: &rerun::RecordingStream) -> rerun::RecordingStreamResult<()> {
    use rerun::{Arrows2D, Color, LineStrips2D, SeriesLines, Transform3D};
    // Rerun's 2D views draw y downwards (screen convention); the robot's frames have y to the
    // left of x, so the world is mirrored once here and every path keeps its true coordinates.
    rec.log_static(
        super::paths::WORLD,
        &Transform3D::from_scale([1.0, -1.0, 1.0]),
    )?;
    let rgb = |c: [u8; 3]| Color::from_rgb(c[0], c[1], c[2]);
    let rgba = |c: [u8; 3], a: u8| Color::from_unmultiplied_rgba(c[0], c[1], c[2], a);
    for s in Series::ALL {
        rec.log_static(
            s.path(),
            &SeriesLines::new()
                .with_names([s.name()])
                .with_colors([rgb(s.color())])
                .with_widths([SERIES_WIDTH]),
        )?;
    }
    rec.log_static(
        super::paths::YAW_UNWRAPPED,
        &SeriesLines::new()
            .with_names([
                "ODO yaw, continuous [deg]",
                "GT yaw, continuous [deg]",
                "ODO yaw + 3σ [deg]",
                "ODO yaw − 3σ [deg]",
            ])
            // The band fainter and thinner than the yaw it surrounds.
            .with_colors([
                rgb(ODO_COLOR),
                rgb(GT_COLOR),
                rgba(ODO_COLOR, YAW_BAND_ALPHA),
                rgba(ODO_COLOR, YAW_BAND_ALPHA),
            ])
            .with_widths([SERIES_WIDTH, SERIES_WIDTH, 1.0, 1.0]),
    )?;
    rec.log_static(
        super::paths::YAW_LIMITS,
        &SeriesLines::new()
            .with_names(["+180°", "−180°"])
            .with_colors([rgb(YAW_LIMITS_COLOR); 2])
            .with_widths([1.0, 1.0]),
    )?;
    rec.log_static(
        super::paths::OFFSET,
        &SeriesLines::new()
            .with_names(["E3 − E2, x [m]", "E3 − E2, y [m]"])
            // Colours of their own: in E3's red and E2's green they read as "the E3 line" and
            // "the E2 line". Teal like the E2 → E3 arrow, and a brown for y.
            .with_colors([rgb(OFFSET_ARROW_COLOR), rgb(OFFSET_Y_COLOR)])
            .with_widths([SERIES_WIDTH, SERIES_WIDTH]),
    )?;
    for (path, name, color) in [
        (
            super::paths::APE_NOW,
            "APE now: ‖p_odo − p_gt‖ [m]",
            ERROR_COLOR,
        ),
        (
            super::paths::RPE_RUNNING,
            "RPE rmse so far, delta 1 frame [m]",
            ODO_COLOR,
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
    for t in Track::ALL {
        rec.log_static(
            t.path(),
            &LineStrips2D::update_fields()
                .with_colors([rgb(t.color())])
                .with_radii([Radius::new_ui_points(PATH_RADIUS_UI)]),
        )?;
        rec.log_static(
            t.pose(),
            &Arrows2D::update_fields()
                .with_colors([rgb(t.color())])
                .with_radii([Radius::new_ui_points(POSE_RADIUS_UI)]),
        )?;
        rec.log_static(t.pose(), &label_style(t.label(), t.color()))?;
    }
    rec.log_static(
        super::paths::OFFSET_ARROW,
        &Arrows2D::update_fields()
            .with_colors([rgb(OFFSET_ARROW_COLOR)])
            .with_radii([Radius::new_ui_points(OFFSET_ARROW_RADIUS_UI)])
            .with_draw_order(10.0),
    )?;
    rec.log_static(
        super::paths::OFFSET_ARROW,
        &label_style(OFFSET_ARROW_LABEL, OFFSET_ARROW_COLOR),
    )?;
    Ok(())
}

/// Live streams only: the path's tail on each marker's entity (`live::LIVE_PATH_SECONDS`)
/// drawn exactly like the path it continues.
pub fn log_live_tail_styling(rec: &rerun::RecordingStream) -> rerun::RecordingStreamResult<()> {
    for t in Track::ALL {
        rec.log_static(
            t.pose(),
            &rerun::LineStrips2D::update_fields()
                .with_colors([rerun::Color::from_rgb(
                    t.color()[0],
                    t.color()[1],
                    t.color()[2],
                )])
                .with_radii([Radius::new_ui_points(PATH_RADIUS_UI)]),
        )?;
    }
    Ok(())
}

/// The settings a replay needs besides the raw samples (see `paths::RAW_GEOMETRY`,
/// `paths::RAW_SETTINGS`), static.
pub fn log_raw_settings(
    rec: &rerun::RecordingStream,
    run: &super::experiment_doc::RunDescription,
) -> rerun::RecordingStreamResult<()> {
    let (g, w) = (run.geometry, run.estimator.wheels);
    rec.log_static(
        super::paths::RAW_GEOMETRY,
        &rerun::Scalars::new([
            w.wheel_radius_left,
            w.wheel_radius_right,
            w.half_track,
            g.wheel_radius,
            g.half_track,
            g.dt,
        ]),
    )?;
    let settings = serde_json::json!({
        "format": RAW_FORMAT,
        "odolab_version": env!("CARGO_PKG_VERSION"),
        "integrator": run.estimator.integrator.name(),
        "input": run.estimator.input.name(),
        "source": run.source,
        // The k_l, k_r odometry's covariance used: a replay propagates the same.
        "noise": run.estimator.noise,
    });
    rec.log_static(
        super::paths::RAW_SETTINGS,
        &rerun::TextDocument::new(settings.to_string()),
    )
}

/// The version of what `raw/` holds; a reader refuses other versions.
pub const RAW_FORMAT: u64 = 2;

/// The ±3σ_yaw band's opacity: fainter than the yaw it surrounds.
const YAW_BAND_ALPHA: u8 = 110;
