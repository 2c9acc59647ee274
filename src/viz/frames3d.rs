//! Tab 5, "Frames": the lesson's frames in 3D, as rerun's own transform tree. Every frame is an
//! entity whose `Transform3D` is its pose relative to its parent (hover it to see the pose):
//!
//! ```text
//! frames                       world W (z up)
//! └─ initial                   {0}: the robot's initial pose in W (static, from the first record)
//!    ├─ gt_base                {B}: ground truth's base pose in {0}, every step; the P3DX model
//!    ├─ odo_base               odometry's base pose in {0}, every step
//!    ├─ arena, paths/gt, paths/odo
//!    ├─ t_r/T/R/p              {0}·T·R·p: translate by t, rotate by R, then the ODO pose = E2
//!    └─ r_t/R/T/p              {0}·R·T·p: rotate by R, translate by t (along the rotated axes),
//!                              then the ODO pose = E3
//! ```
//! Triads are `TransformAxes3D`; their names are static `Points3D` labels on the same entity.
//! A live viewer gets the moving frames (the bases, the chains' ends) every step. To keep this
//! tab's share of a file small (about 26 B/step of the headless figure), a file keeps the base
//! frames every [`BASES_EVERY`] steps (4 Hz at dt = 50 ms) and the chains' ends every
//! [`DETAIL_EVERY`]; the paths on the floor get a point every [`DETAIL_EVERY`] steps on both
//! (2 Hz; points 20 cm apart at 0.4 m/s).

use super::paths::{
    FRAMES, FRAMES_ARENA, FRAMES_DOC, FRAMES_GT_BASE, FRAMES_GT_MODEL, FRAMES_INITIAL,
    FRAMES_ODO_BASE, FRAMES_PATH_GT, FRAMES_PATH_ODO, FRAMES_RT_P, FRAMES_RT_R, FRAMES_RT_T,
    FRAMES_TR, FRAMES_TR_P, FRAMES_TR_R, FRAMES_TR_T,
};
use super::style::{E2_COLOR, E3_COLOR, GT_COLOR, ODO_COLOR};
use crate::frames::{Experiments, Pose2};
use crate::sim::Geometry;
use glam::{DVec2, Quat};
use rerun::components::{FillMode, Radius};
use rerun::{
    Arrows3D, Boxes3D, Color, Cylinders3D, Ellipsoids3D, LineStrips3D, Points3D, RecordingStream,
    RecordingStreamResult, Transform3D, TransformAxes3D, ViewCoordinates,
};

/// The GT and ODO base frames get a pose every this many steps…
pub const BASES_EVERY: u64 = 5;
/// …the chains' ends and the floor paths every this many.
pub const DETAIL_EVERY: u64 = 10;

/// Triad lengths, metres: the world and {0} long, the moving frames shorter.
pub const BIG_AXES: f32 = 1.0;
pub const SMALL_AXES: f32 = 0.5;

fn rgb(c: [u8; 3]) -> Color {
    Color::from_rgb(c[0], c[1], c[2])
}

/// Tab 5's text: what each triad is and what the two chains show.
pub const DOC: &str = "\
Every frame is a triad: **x red, y green, z blue**. Hover one to see its pose \
relative to its parent (rerun's own transform tree).

- **world W**: the simulator's frame.
- **{0} initial**: where the robot started, as a pose in W. Every path of tabs 1–4 \
  is drawn in {0}.
- **{B} GT base**: the robot's true base frame (with a P3DX model built from the \
  geometry read: wheels of radius R at ±L_half, a caster behind), relative to {0}.
- **ODO base**: where odometry believes the base is, relative to {0}.

**The order of transforms** (green: E2, red: E3), both ending at the ODO pose p:

- **{0}·T·R·p** = E2: move by t along {0}'s own axes, then turn by R there.
- **{0}·R·T·p** = E3: turn by R first, then move by t along the *rotated* axes, \
  which lands at R·t.

The two end triads are (R − I)·t apart, the constant E3 − E2 of tab 3.

The camera follows {B}; drag to orbit, scroll to zoom, double-click to reset.
";

/// A pose in the plane as a translation and a rotation about z, f32 as logged.
pub fn rigid(pose: Pose2) -> super::frame::Rigid {
    let q = Quat::from_rotation_z(pose.yaw as f32);
    ([pose.x as f32, pose.y as f32, 0.0], q.to_array())
}

/// A frame's name, shown at `height` above its origin (so names of frames that share an origin
/// do not sit on each other).
fn name(label: &str, height: f32, color: [u8; 3]) -> Points3D {
    Points3D::new([[0.0, 0.0, height]])
        .with_labels([label])
        .with_colors([rgb(color)])
        .with_radii([Radius::new_ui_points(2.0)])
        .with_show_labels(true)
}

/// Everything of the tab that never changes: the world's axes and up direction, the triads and
/// names of every frame, the P3DX model from the geometry read, the arena, the paths' styling.
pub fn log_static(
    rec: &RecordingStream,
    geometry: &Geometry,
    outlines: &[Vec<DVec2>],
) -> RecordingStreamResult<()> {
    const WHITE: [u8; 3] = [230, 230, 230];
    rec.log_static(FRAMES_DOC, &rerun::TextDocument::from_markdown(DOC))?;
    rec.log_static(FRAMES, &ViewCoordinates::RIGHT_HAND_Z_UP())?;
    rec.log_static(FRAMES, &TransformAxes3D::new(BIG_AXES))?;
    rec.log_static(FRAMES, &name("world W", 0.15, WHITE))?;
    rec.log_static(FRAMES_INITIAL, &TransformAxes3D::new(BIG_AXES))?;
    rec.log_static(FRAMES_INITIAL, &name("{0} initial", 0.3, WHITE))?;
    for (path, label, height, color) in [
        (FRAMES_GT_BASE, "{B} GT base", 0.55, GT_COLOR),
        (FRAMES_ODO_BASE, "ODO base", 1.05, ODO_COLOR),
        (FRAMES_TR_T, "{0}·T", 0.3, E2_COLOR),
        (FRAMES_TR_R, "{0}·T·R", 0.5, E2_COLOR),
        (FRAMES_TR_P, "E2 = {0}·T·R·p", 0.3, E2_COLOR),
        (FRAMES_RT_R, "{0}·R", 0.5, E3_COLOR),
        (FRAMES_RT_T, "{0}·R·T", 0.3, E3_COLOR),
        (FRAMES_RT_P, "E3 = {0}·R·T·p", 0.3, E3_COLOR),
    ] {
        rec.log_static(path, &TransformAxes3D::new(SMALL_AXES))?;
        rec.log_static(path, &name(label, height, color))?;
    }
    log_model(rec, geometry)?;
    let floor = outlines.iter().map(|o| {
        o.iter()
            .map(|p| [p.x as f32, p.y as f32, 0.0])
            .collect::<Vec<_>>()
    });
    rec.log_static(
        FRAMES_ARENA,
        &LineStrips3D::new(floor)
            .with_colors([rgb(super::style::ARENA_COLOR)])
            .with_radii([Radius::new_ui_points(1.0)]),
    )?;
    for (path, color) in [(FRAMES_PATH_GT, GT_COLOR), (FRAMES_PATH_ODO, ODO_COLOR)] {
        rec.log_static(
            path,
            &LineStrips3D::update_fields()
                .with_colors([rgb(color)])
                .with_radii([Radius::new_ui_points(1.5)]),
        )?;
    }
    Ok(())
}

/// A simple P3DX in its base frame {B} (x forward, z up, origin between the wheels on the
/// floor): a body between the wheels, two wheels of radius R at ±L_half, a caster behind.
fn log_model(rec: &RecordingStream, g: &Geometry) -> RecordingStreamResult<()> {
    let r = g.wheel_radius as f32;
    let l = g.half_track as f32;
    const WHEEL_WIDTH: f32 = 0.047;
    const BODY_LENGTH: f32 = 0.42;
    const BODY_HEIGHT: f32 = 0.18;
    const CASTER_RADIUS: f32 = 0.04;
    let body_half_width = (l - WHEEL_WIDTH / 2.0 - 0.01).max(0.05);
    rec.log_static(
        format!("{FRAMES_GT_MODEL}/body"),
        &Boxes3D::from_centers_and_half_sizes(
            [[-0.04, 0.0, 0.06 + BODY_HEIGHT / 2.0]],
            [[BODY_LENGTH / 2.0, body_half_width, BODY_HEIGHT / 2.0]],
        )
        .with_colors([Color::from_unmultiplied_rgba(200, 45, 35, 170)])
        .with_fill_mode(FillMode::Solid),
    )?;
    // Cylinders stand along z: turned a quarter about x, their axle is the y axis.
    let axle = Quat::from_rotation_x(std::f32::consts::FRAC_PI_2).to_array();
    rec.log_static(
        format!("{FRAMES_GT_MODEL}/wheels"),
        &Cylinders3D::from_lengths_and_radii([WHEEL_WIDTH; 2], [r; 2])
            .with_centers([[0.0, l, r], [0.0, -l, r]])
            .with_quaternions([rerun::Quaternion::from_xyzw(axle); 2])
            .with_colors([Color::from_rgb(40, 40, 40)])
            .with_fill_mode(FillMode::Solid),
    )?;
    rec.log_static(
        format!("{FRAMES_GT_MODEL}/caster"),
        &Ellipsoids3D::from_centers_and_radii(
            [[-BODY_LENGTH / 2.0 - 0.02, 0.0, CASTER_RADIUS]],
            [CASTER_RADIUS],
        )
        .with_colors([Color::from_rgb(90, 90, 90)])
        .with_fill_mode(FillMode::Solid),
    )
}

/// {0} in the world, from the first record: statically.
pub fn log_initial(rec: &RecordingStream, initial_world: Pose2) -> RecordingStreamResult<()> {
    let (t, q) = rigid(initial_world);
    rec.log_static(
        FRAMES_INITIAL,
        &Transform3D::from_translation_rotation(t, rerun::Quaternion::from_xyzw(q)),
    )
}

/// The two chains' fixed links for these parameters, at the stream's current time: T then R
/// ({0}·T·R) and R then T ({0}·R·T), and an arrow along each translation as its chain sees it.
pub fn log_chains(rec: &RecordingStream, ex: &Experiments) -> RecordingStreamResult<()> {
    let t = [ex.offset_t.x as f32, ex.offset_t.y as f32, 0.0];
    let r = rerun::Quaternion::from_xyzw(
        Quat::from_rotation_z(ex.params.rot_deg.to_radians() as f32).to_array(),
    );
    let none = rerun::Quaternion::from_xyzw(Quat::IDENTITY.to_array());
    rec.log(
        FRAMES_TR_T,
        &Transform3D::from_translation_rotation(t, none),
    )?;
    rec.log(
        FRAMES_TR_R,
        &Transform3D::from_translation_rotation([0.0; 3], r),
    )?;
    rec.log(
        FRAMES_RT_R,
        &Transform3D::from_translation_rotation([0.0; 3], r),
    )?;
    rec.log(
        FRAMES_RT_T,
        &Transform3D::from_translation_rotation(t, none),
    )?;
    // t in {0} (the T·R chain moves along {0}'s axes) and t in {0}·R (the R·T chain moves along
    // the rotated axes: R·t in {0}).
    let arrow = |color: [u8; 3], label: &str| {
        Arrows3D::from_vectors([t])
            .with_colors([rgb(color)])
            .with_radii([Radius::new_ui_points(1.5)])
            .with_labels([label])
            .with_show_labels(true)
    };
    rec.log(FRAMES_TR, &arrow(E2_COLOR, "t along {0}'s axes"))?;
    rec.log(
        FRAMES_RT_R,
        &arrow(E3_COLOR, "t along the rotated axes (R·t)"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_planar_pose_as_translation_and_rotation_about_z() {
        let (t, q) = rigid(Pose2::new(1.0, -2.0, std::f64::consts::FRAC_PI_2));
        assert_eq!(t, [1.0, -2.0, 0.0]);
        // A quarter turn about z: (0, 0, sin 45°, cos 45°).
        let h = std::f32::consts::FRAC_1_SQRT_2;
        assert!(q[0].abs() < 1e-7 && q[1].abs() < 1e-7);
        assert!((q[2] - h).abs() < 1e-6 && (q[3] - h).abs() < 1e-6, "{q:?}");
    }
}
