//! What lets a student read coordinates off the top views: the initial frame {0}'s axes at the
//! origin, the world frame's axes, where the robot started, a metric grid with labelled lines
//! (one per scale of view, each with its own axes),
//! and the vectors of the composition lesson (t, R·t and (R − I)·t between them).
//!
//! Everything here lives under `world/` and so is drawn in the initial frame, like the paths.

use super::paths::{GRID_FAR, GRID_NEAR, PerTrack, START, Track};
use super::paths::{VECTOR_R_MINUS_I_T, VECTOR_RT, VECTOR_T};
use super::scenery::Rect;
use crate::frames::{Experiments, Pose2};
use glam::DVec2;
use rerun::{Arrows2D, Color, LineStrips2D, Points2D, RecordingStream, components::Radius};

/// x red, y green: the axis colours every textbook and rerun's own triads use (brighter than E3's
/// red and E2's green, which are paths, not axes).
pub const AXIS_X_COLOR: [u8; 3] = [230, 40, 40];
pub const AXIS_Y_COLOR: [u8; 3] = [40, 200, 40];
/// The world frame's axes: the same hues, darker, so {0} stays in front.
pub const WORLD_X_COLOR: [u8; 3] = [150, 45, 45];
pub const WORLD_Y_COLOR: [u8; 3] = [45, 130, 45];
pub const GRID_COLOR: [u8; 3] = [58, 58, 58];
pub const GRID_LABEL_COLOR: [u8; 3] = [150, 150, 150];
pub const START_COLOR: [u8; 3] = [220, 220, 220];
/// t (amber) and R·t (cyan): colours no path uses; (R − I)·t in the E2 → E3 arrow's teal.
pub const T_COLOR: [u8; 3] = [250, 220, 80];
pub const RT_COLOR: [u8; 3] = [77, 208, 225];

/// Axis arrows are a grid spacing long; their width in UI points keeps them visible at any
/// framing.
pub const AXIS_RADIUS_UI: f32 = 1.5;
pub const VECTOR_RADIUS_UI: f32 = 1.5;
pub const GRID_RADIUS_UI: f32 = 0.5;

/// At most this many grid lines across the larger side of the framed rectangle.
const MAX_GRID_LINES: f64 = 16.0;

fn rgb(c: [u8; 3]) -> Color {
    Color::from_rgb(c[0], c[1], c[2])
}

/// The grid spacing for a framed rectangle: 1 m, or the first of 2, 5, 10, 20, 50 … m that
/// keeps the lines at most [`MAX_GRID_LINES`] across its larger side.
///
/// A rectangle that is not finite (a NaN or an infinite extent: no such framing should reach
/// here, but a finish must never hang on one) gets 1 m, and [`grid_lines`] no lines.
pub fn grid_spacing(rect: Rect) -> f64 {
    let size = (rect.max - rect.min).max_element();
    if !size.is_finite() {
        return 1.0;
    }
    // 1, 2, 5, 10, …: about 3 steps a decade, so a finite size ends within ~925 steps even at
    // f64::MAX (spacing reaches at most f64::MAX / 16 before size / spacing <= 16).
    let mut spacing = 1.0;
    for step in [2.0, 2.5, 2.0].into_iter().cycle() {
        if size / spacing <= MAX_GRID_LINES || !(spacing * step).is_finite() {
            return spacing;
        }
        spacing *= step;
    }
    unreachable!("the cycle never ends")
}

/// One grid line: the coordinate it marks and its two end points.
pub type GridLine = (f64, [DVec2; 2]);

/// The grid lines (metres, initial frame) covering `rect` at `spacing`: vertical lines first,
/// then horizontal ones.
pub fn grid_lines(rect: Rect, spacing: f64) -> (Vec<GridLine>, Vec<GridLine>) {
    let finite = rect.min.is_finite() && rect.max.is_finite() && spacing.is_finite();
    let size = (rect.max - rect.min).max_element();
    if !finite || spacing <= 0.0 || size / spacing > 4.0 * MAX_GRID_LINES {
        // Nothing sensible to draw (and a line count that could exhaust memory).
        return (Vec::new(), Vec::new());
    }
    let lo = (rect.min / spacing).floor() * spacing;
    let hi = (rect.max / spacing).ceil() * spacing;
    if !(lo.is_finite() && hi.is_finite()) {
        // Rounded out past f64::MAX.
        return (Vec::new(), Vec::new());
    }
    let marks = |a: f64, b: f64| {
        let n = ((b - a) / spacing).round() as i64;
        (0..=n).map(move |k| a + k as f64 * spacing)
    };
    let vertical = marks(lo.x, hi.x)
        .map(|x| (x, [DVec2::new(x, lo.y), DVec2::new(x, hi.y)]))
        .collect();
    let horizontal = marks(lo.y, hi.y)
        .map(|y| (y, [DVec2::new(lo.x, y), DVec2::new(hi.x, y)]))
        .collect();
    (vertical, horizontal)
}

/// A coordinate as a grid label: "2 m", "−2.5 m".
fn metres(v: f64) -> String {
    let v = if v.abs() < 1e-9 { 0.0 } else { v };
    let s = format!("{v}");
    format!("{} m", s.replace('-', "−"))
}

fn f32x2(p: DVec2) -> [f32; 2] {
    [p.x as f32, p.y as f32]
}

/// Logs one grid (`root` = [`GRID_NEAR`] or [`GRID_FAR`]) over `rect`, statically (a new
/// framing replaces it): `root/lines`, and the coordinates along the bottom (`root/x_labels`)
/// and left (`root/y_labels`) edges.
pub fn log_grid(
    rec: &RecordingStream,
    root: &str,
    rect: Rect,
    initial_world: Option<Pose2>,
) -> rerun::RecordingStreamResult<()> {
    let spacing = grid_spacing(rect);
    log_axes(rec, root, spacing, initial_world)?;
    let (vertical, horizontal) = grid_lines(rect, spacing);
    let strips = vertical
        .iter()
        .chain(&horizontal)
        .map(|(_, [a, b])| [f32x2(*a), f32x2(*b)]);
    rec.log_static(
        format!("{root}/lines"),
        &LineStrips2D::new(strips)
            .with_colors([rgb(GRID_COLOR)])
            .with_radii([Radius::new_ui_points(GRID_RADIUS_UI)])
            .with_draw_order(-2.0),
    )?;
    // Along the lowest and leftmost lines inside the rectangle: the viewer may crop the outer
    // ones at the view's edge.
    let bottom = (rect.min.y / spacing).ceil() * spacing;
    let left = (rect.min.x / spacing).ceil() * spacing;
    // A third of a cell inside, so a line on the view's edge does not cut its labels in half.
    let inset = spacing / 3.0;
    let label_points = |marks: &[GridLine], at: &dyn Fn(f64) -> DVec2| {
        Points2D::new(marks.iter().map(|(v, _)| f32x2(at(*v))))
            .with_labels(marks.iter().map(|(v, _)| metres(*v)))
            .with_colors([rgb(GRID_LABEL_COLOR)])
            .with_radii([Radius::new_ui_points(0.0)])
            .with_show_labels(true)
            .with_draw_order(-2.0)
    };
    rec.log_static(
        format!("{root}/x_labels"),
        &label_points(&vertical, &|x| DVec2::new(x, bottom + inset)),
    )?;
    // Not at the corner where the bottom row of x labels already is.
    let rows: Vec<GridLine> = horizontal
        .iter()
        .filter(|(y, _)| (y - bottom).abs() > spacing / 2.0)
        .cloned()
        .collect();
    rec.log_static(
        format!("{root}/y_labels"),
        &label_points(&rows, &|y| DVec2::new(left + inset, y)),
    )?;
    Ok(())
}

/// Where the grids go before anything is known of the paths (CoppeliaSim: no arena), metres
/// around the origin.
pub const DEFAULT_GRID_HALF_SIZE: f64 = 5.0;

/// What the grids cover before anything is known of the paths.
pub fn default_grid_rect() -> Rect {
    Rect::point(DVec2::ZERO).grow(DEFAULT_GRID_HALF_SIZE)
}

/// The grids of every view, for these track bounds: `near` around GT and ODO (tab 1), `far`
/// around everything (tabs 3 and 4); around the origin without bounds. With each, the axes of
/// {0} and (once the first record told where it is) of the world frame.
pub fn log_grids(
    rec: &RecordingStream,
    bounds: Option<&PerTrack<Rect>>,
    initial_world: Option<Pose2>,
) -> rerun::RecordingStreamResult<()> {
    for (root, rect) in grid_rects(bounds) {
        log_grid(rec, root, rect, initial_world)?;
    }
    Ok(())
}

/// Each grid's root and the rectangle it covers, for these track bounds (see [`log_grids`]).
fn grid_rects(bounds: Option<&PerTrack<Rect>>) -> [(&'static str, Rect); 2] {
    let default = default_grid_rect();
    let union = |tracks: &[Track]| {
        bounds.map_or(default, |b| {
            tracks
                .iter()
                .map(|&t| b[t])
                .fold(Rect::point(DVec2::ZERO), Rect::union)
        })
    };
    [
        (GRID_NEAR, union(&[Track::Gt, Track::Odo])),
        (GRID_FAR, union(&Track::ALL)),
    ]
}

/// Where the static labels of [`log_grids`]' axes are (rerun draws an arrow's label at its
/// middle) and what they say, in the initial frame: the current poses' labels keep clear of
/// them (`frame::Framer`), or the robot driving out along x₀ would drive its label under "x₀".
pub fn axis_label_places(
    bounds: Option<&PerTrack<Rect>>,
    initial_world: Option<Pose2>,
) -> Vec<(DVec2, String)> {
    let mut places = Vec::new();
    for (_, rect) in grid_rects(bounds) {
        let spacing = grid_spacing(rect);
        for a in frame_axes(spacing, initial_world) {
            let (s, c) = a.pose.yaw.sin_cos();
            let half = spacing / 2.0;
            let [x, y] = a.labels;
            places.push((a.pose.position() + DVec2::new(c, s) * half, x));
            places.push((a.pose.position() + DVec2::new(-s, c) * half, y));
        }
        places.push((start_label_place(spacing), "start".to_owned()));
    }
    places
}

/// The axes of a frame with this pose (in the initial frame), `length` long, labelled.
fn axes(pose: Pose2, length: f64, labels: [&str; 2], colors: [[u8; 3]; 2]) -> Arrows2D {
    let (s, c) = pose.yaw.sin_cos();
    let x = DVec2::new(c, s) * length;
    let y = DVec2::new(-s, c) * length;
    Arrows2D::from_vectors([f32x2(x), f32x2(y)])
        .with_origins([f32x2(pose.position()); 2])
        .with_colors(colors.map(rgb))
        .with_radii([Radius::new_ui_points(AXIS_RADIUS_UI)])
        .with_labels(labels)
        .with_show_labels(true)
        .with_draw_order(5.0)
}

/// The world frame seen from the initial frame: the inverse of {0}'s world pose.
pub fn world_in_initial(initial_world: Pose2) -> Pose2 {
    let origin = crate::frames::to_initial_frame(initial_world, Pose2::ORIGIN);
    Pose2::new(origin.x, origin.y, -initial_world.yaw)
}

/// A frame's axes as the top views draw them.
struct FrameAxes {
    /// Under the grid's root: `root/initial_axes`, `root/world_axes`.
    entity: &'static str,
    pose: Pose2,
    labels: [String; 2],
    colors: [[u8; 3]; 2],
}

/// The axes of {0} at the origin and of the world frame where it is (once known), one grid
/// spacing long (1 m in an arena; longer when the view is large, or they would vanish).
fn frame_axes(spacing: f64, initial_world: Option<Pose2>) -> Vec<FrameAxes> {
    let mut axes = vec![FrameAxes {
        entity: "initial_axes",
        pose: Pose2::ORIGIN,
        labels: [format!("x₀ ({})", metres(spacing)), "y₀".to_owned()],
        colors: [AXIS_X_COLOR, AXIS_Y_COLOR],
    }];
    if let Some(initial_world) = initial_world {
        axes.push(FrameAxes {
            entity: "world_axes",
            pose: world_in_initial(initial_world),
            labels: ["x_W (world)".to_owned(), "y_W".to_owned()],
            colors: [WORLD_X_COLOR, WORLD_Y_COLOR],
        });
    }
    axes
}

/// Where "start" is written: in the quadrant no axis label uses (they sit at their middles).
fn start_label_place(spacing: f64) -> DVec2 {
    DVec2::splat(-0.45 * spacing)
}

/// Logs [`frame_axes`] and the "start" label under the grid's root.
fn log_axes(
    rec: &RecordingStream,
    root: &str,
    spacing: f64,
    initial_world: Option<Pose2>,
) -> rerun::RecordingStreamResult<()> {
    for a in frame_axes(spacing, initial_world) {
        let labels = [a.labels[0].as_str(), a.labels[1].as_str()];
        rec.log_static(
            format!("{root}/{}", a.entity),
            &axes(a.pose, spacing, labels, a.colors),
        )?;
    }
    rec.log_static(
        format!("{root}/start_label"),
        &Points2D::new([f32x2(start_label_place(spacing))])
            .with_labels(["start"])
            .with_colors([rgb(START_COLOR)])
            .with_radii([Radius::new_ui_points(0.0)])
            .with_show_labels(true)
            .with_draw_order(4.0),
    )?;
    Ok(())
}

/// Where the robot started (the origin of {0}), statically: a white dot (its label is logged
/// with each grid's axes, beside them).
pub fn log_start(rec: &RecordingStream) -> rerun::RecordingStreamResult<()> {
    rec.log_static(
        START,
        &Points2D::new([[0.0f32, 0.0]])
            .with_colors([rgb(START_COLOR)])
            .with_radii([Radius::new_ui_points(4.0)])
            .with_draw_order(4.0),
    )
}

/// A vector as its label shows it: "(−3.00, 2.00)".
fn pair(v: DVec2) -> String {
    let clean = |x: f64| if x.abs() < 5e-4 { 0.0 } else { x };
    format!("({:.2}, {:.2})", clean(v.x), clean(v.y)).replace('-', "−")
}

/// t from the origin, R·t from the origin and (R − I)·t from the tip of t to the tip of R·t,
/// labelled with their numbers, at the stream's current time (they change with the parameters).
pub fn log_vectors(rec: &RecordingStream, ex: &Experiments) -> rerun::RecordingStreamResult<()> {
    let t = ex.offset_t;
    let rt = ex.rotated_t();
    let d = ex.predicted_offset();
    let arrow = |origin: DVec2, v: DVec2, color: [u8; 3], label: String| {
        Arrows2D::from_vectors([f32x2(v)])
            .with_origins([f32x2(origin)])
            .with_colors([rgb(color)])
            .with_radii([Radius::new_ui_points(VECTOR_RADIUS_UI)])
            .with_labels([label])
            .with_show_labels(true)
            .with_draw_order(6.0)
    };
    rec.log(
        VECTOR_T,
        &arrow(DVec2::ZERO, t, T_COLOR, format!("t = {}", pair(t))),
    )?;
    rec.log(
        VECTOR_RT,
        &arrow(DVec2::ZERO, rt, RT_COLOR, format!("R·t = {}", pair(rt))),
    )?;
    rec.log(
        VECTOR_R_MINUS_I_T,
        &arrow(
            t,
            d,
            super::style::OFFSET_ARROW_COLOR,
            format!("(R − I)·t = {}", pair(d)),
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Rect {
        Rect {
            min: DVec2::new(x0, y0),
            max: DVec2::new(x1, y1),
        }
    }

    #[test]
    fn spacing_is_one_metre_for_an_arena_and_coarser_for_large_views() {
        assert_eq!(grid_spacing(rect(-3.0, -2.0, 5.0, 4.0)), 1.0);
        assert_eq!(grid_spacing(rect(0.0, 0.0, 16.0, 1.0)), 1.0);
        assert_eq!(grid_spacing(rect(0.0, 0.0, 17.0, 1.0)), 2.0);
        assert_eq!(grid_spacing(rect(-20.0, -20.0, 20.0, 5.0)), 5.0);
        assert_eq!(grid_spacing(rect(0.0, 0.0, 150.0, 1.0)), 10.0);
    }

    #[test]
    fn a_rectangle_that_is_not_finite_gets_a_spacing_and_no_lines_at_once() {
        // A NaN extent made the spacing loop for ever inside the sink's finish (issue 19).
        for bad in [
            rect(f64::NAN, 0.0, 1.0, 1.0),
            rect(0.0, 0.0, f64::NAN, f64::NAN),
            rect(0.0, 0.0, f64::INFINITY, 1.0),
            rect(f64::NEG_INFINITY, 0.0, 1.0, 1.0),
            rect(-f64::MAX, -f64::MAX, f64::MAX, f64::MAX),
        ] {
            let spacing = grid_spacing(bad);
            assert_eq!(spacing, 1.0, "{bad:?}");
            assert_eq!(grid_lines(bad, spacing), (vec![], vec![]), "{bad:?}");
        }
        // The largest finite sizes end too, with at most 16 lines across.
        let huge = rect(0.0, 0.0, f64::MAX, 1.0);
        let spacing = grid_spacing(huge);
        assert!(
            spacing.is_finite() && f64::MAX / spacing <= 16.0,
            "{spacing}"
        );
        let (v, _) = grid_lines(huge, spacing);
        assert!(v.len() <= 18, "{}", v.len());
        // A spacing far too fine for the rectangle draws nothing rather than millions.
        assert_eq!(grid_lines(rect(0.0, 0.0, 1e6, 1.0), 1e-3).0.len(), 0);
    }

    #[test]
    fn grid_lines_cover_the_rectangle_at_multiples_of_the_spacing() {
        let (v, h) = grid_lines(rect(-1.5, 0.2, 1.2, 2.0), 1.0);
        let xs: Vec<f64> = v.iter().map(|l| l.0).collect();
        let ys: Vec<f64> = h.iter().map(|l| l.0).collect();
        assert_eq!(xs, [-2.0, -1.0, 0.0, 1.0, 2.0]);
        assert_eq!(ys, [0.0, 1.0, 2.0]);
        assert_eq!(v[0].1, [DVec2::new(-2.0, 0.0), DVec2::new(-2.0, 2.0)]);
        assert_eq!(metres(-2.5), "−2.5 m");
        assert_eq!(metres(-0.0), "0 m");
    }

    #[test]
    fn the_world_frame_seen_from_the_initial_frame() {
        // {0} at (1, 2) in the world, facing +y (90°). By hand: dx = −1, dy = −2, so the world
        // origin is at x = c·dx + s·dy = −2, y = −s·dx + c·dy = 1 in {0}, and the world's x axis
        // points along {0}'s −y (yaw −90°).
        let w = world_in_initial(Pose2::new(1.0, 2.0, std::f64::consts::FRAC_PI_2));
        assert!(
            (w.x + 2.0).abs() < 1e-12 && (w.y - 1.0).abs() < 1e-12,
            "{w:?}"
        );
        assert!((w.yaw + std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }
}
