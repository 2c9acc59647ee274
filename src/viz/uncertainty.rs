//! Odometry's uncertainty in the viewer: the 1σ and 3σ position ellipses at the current ODO pose
//! and fainter 3σ ellipses left along the path every few metres, under `world/odo/` so every
//! view that shows ODO's path shows them (the ±3σ_yaw band is two series of the continuous yaw
//! plot, `paths::YAW_UNWRAPPED`, made by `frame::Framer`).
//!
//! Cost: the current ellipses are the unit circle and its triple, logged once, and placed by a
//! `Transform3D` (ODO's position and the map from the unit circle, [`PoseCovariance::ellipse_matrix`])
//! every [`ELLIPSE_EVERY`] steps: 48 bytes instead of two 37-point strips. The trail is one row
//! per ellipse (its 3σ strip), shown with its whole history like the paths (the blueprint), so
//! the views show every trail ellipse up to the time cursor.

use super::paths::{TIMELINE_SIM_TIME, TIMELINE_STEP};
use super::style::ODO_COLOR;
use crate::estimator::StepRecord;
use crate::uncertainty::{PoseCovariance, unit_circle};
use glam::DVec2;
use rerun::{Color, LineStrips2D, Radius, RecordingStream, TimeColumn, Transform3D};

pub use super::paths::{UNCERTAINTY_ELLIPSE as ELLIPSE, UNCERTAINTY_TRAIL as TRAIL};

/// The current ellipses are redrawn every this many steps (0.5 s at the stock 50 ms).
pub const ELLIPSE_EVERY: u64 = 10;
/// ODO path length between two trail ellipses, metres.
pub const TRAIL_SPACING_M: f64 = 2.0;
/// Points per ellipse.
const ELLIPSE_POINTS: usize = 36;
/// The current ellipses' sizes in σ: the two strips of [`ELLIPSE`], in this order.
pub const ELLIPSE_SIGMAS: [f64; 2] = [1.0, 3.0];
/// The smallest semi-axis drawn, metres: at the start (and across the path, before the heading
/// is uncertain) the ellipse is a point, which a singular transform would not place.
const MIN_SEMI_AXIS_M: f64 = 1e-6;

/// Where the current ellipses are: a translation and a 3×3 matrix (column-major) as logged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EllipsePose {
    pub translation: [f32; 3],
    pub matrix: [f32; 9],
}

impl EllipsePose {
    /// ODO's position and the map from the unit circle onto the 1σ ellipse (z kept).
    pub fn new(centre: DVec2, cov: &PoseCovariance) -> Self {
        let m = cov.ellipse_matrix();
        let (mut major, mut minor) = (m.x_axis, m.y_axis);
        // A zero axis has no direction of its own: perpendicular to the other (or along x, y).
        let along = if major.length() > 0.0 {
            major.normalize()
        } else {
            DVec2::X
        };
        if major.length() < MIN_SEMI_AXIS_M {
            major = along * MIN_SEMI_AXIS_M;
        }
        if minor.length() < MIN_SEMI_AXIS_M {
            minor = along.perp() * MIN_SEMI_AXIS_M;
        }
        let f = |v: f64| v as f32;
        Self {
            translation: [f(centre.x), f(centre.y), 0.0],
            matrix: [
                f(major.x),
                f(major.y),
                0.0,
                f(minor.x),
                f(minor.y),
                0.0,
                0.0,
                0.0,
                1.0,
            ],
        }
    }

    fn transform(&self) -> Transform3D {
        Transform3D::update_fields()
            .with_translation(self.translation)
            .with_mat3x3(rerun::datatypes::Mat3x3(self.matrix))
    }
}

/// What one step adds.
#[derive(Debug, Clone, PartialEq)]
pub struct UncertaintyFrame {
    pub t: f64,
    pub step: i64,
    /// Where the current ellipses go, on the steps they are redrawn.
    pub ellipse: Option<EllipsePose>,
    /// A new trail ellipse (its 3σ strip), when the path went [`TRAIL_SPACING_M`] further.
    pub trail: Option<Vec<[f32; 2]>>,
}

/// Turns records into uncertainty frames, remembering the trail.
#[derive(Debug, Clone, Default)]
pub struct UncertaintyLayer {
    last: Option<DVec2>,
    since_trail: f64,
}

impl UncertaintyLayer {
    /// A restart: the path starts afresh (the trail so far stays).
    pub fn break_paths(&mut self) {
        self.last = None;
    }

    pub fn frame(&mut self, rec: &StepRecord) -> UncertaintyFrame {
        let p = rec.odo.position();
        let cov = &rec.covariance;
        self.since_trail += self.last.map_or(0.0, |q| q.distance(p));
        self.last = Some(p);
        let ellipse = rec
            .step
            .is_multiple_of(ELLIPSE_EVERY)
            .then(|| EllipsePose::new(p, cov));
        let trail = (self.since_trail >= TRAIL_SPACING_M).then(|| {
            self.since_trail = 0.0;
            let shape = cov.ellipse_matrix();
            unit_circle(ELLIPSE_POINTS)
                .into_iter()
                .map(|u| {
                    let q = p + 3.0 * (shape * DVec2::from(u));
                    [q.x as f32, q.y as f32]
                })
                .collect()
        });
        UncertaintyFrame {
            t: rec.t,
            step: rec.step as i64,
            ellipse,
            trail,
        }
    }
}

fn odo(alpha: u8) -> Color {
    let [r, g, b] = ODO_COLOR;
    Color::from_unmultiplied_rgba(r, g, b, alpha)
}

/// The entities' looks and the current ellipses' shapes (the unit circle times 1 and 3, which
/// their transform places), once, statically.
pub fn log_styling(rec: &RecordingStream) -> rerun::RecordingStreamResult<()> {
    rec.log_static(
        ELLIPSE,
        &LineStrips2D::new(ELLIPSE_SIGMAS.map(circle))
            .with_colors([odo(255), odo(150)])
            // UI points, like every other line: visible at any framing (TX = 20 m too), and not
            // scaled by the transform.
            .with_radii([Radius::new_ui_points(1.0), Radius::new_ui_points(0.75)]),
    )?;
    rec.log_static(
        TRAIL,
        &LineStrips2D::update_fields()
            .with_colors([odo(70)])
            .with_radii([Radius::new_ui_points(0.6)]),
    )
}

/// The unit circle times `n`, a closed strip.
fn circle(n: f64) -> Vec<[f32; 2]> {
    unit_circle(ELLIPSE_POINTS)
        .iter()
        .map(|p| [(n * p[0]) as f32, (n * p[1]) as f32])
        .collect()
}

/// Live: a row on the steps that have something.
pub fn write_row(rec: &RecordingStream, f: &UncertaintyFrame) -> rerun::RecordingStreamResult<()> {
    if f.ellipse.is_none() && f.trail.is_none() {
        return Ok(());
    }
    rec.set_duration_secs(TIMELINE_SIM_TIME, f.t);
    rec.set_time_sequence(TIMELINE_STEP, f.step);
    if let Some(e) = &f.ellipse {
        rec.log(ELLIPSE, &e.transform())?;
    }
    if let Some(strip) = &f.trail {
        rec.log(TRAIL, &LineStrips2D::new([strip.clone()]))?;
    }
    Ok(())
}

/// Files: the ellipses' transforms and the trail's new ellipses in columns, sent with the
/// file's other chunks (an entity's chunk costs a schema: rows one by one would cost more than
/// their data).
#[derive(Debug, Default)]
pub struct UncertaintyColumns {
    times: Vec<f64>,
    steps: Vec<i64>,
    ellipses: Vec<EllipsePose>,
    trail_times: Vec<f64>,
    trail_steps: Vec<i64>,
    trail: Vec<Vec<[f32; 2]>>,
}

impl UncertaintyColumns {
    pub fn push(&mut self, f: &UncertaintyFrame) {
        if let Some(e) = f.ellipse {
            self.times.push(f.t);
            self.steps.push(f.step);
            self.ellipses.push(e);
        }
        if let Some(strip) = &f.trail {
            self.trail_times.push(f.t);
            self.trail_steps.push(f.step);
            self.trail.push(strip.clone());
        }
    }

    pub fn flush(&mut self, rec: &RecordingStream) -> anyhow::Result<()> {
        let times = |t: &[f64], s: &[i64]| {
            [
                TimeColumn::new_duration_secs(TIMELINE_SIM_TIME, t.iter().copied()),
                TimeColumn::new_sequence(TIMELINE_STEP, s.iter().copied()),
            ]
        };
        if !self.trail.is_empty() {
            rec.send_columns(
                TRAIL,
                times(&self.trail_times, &self.trail_steps),
                LineStrips2D::new(self.trail.iter().cloned()).columns_of_unit_batches()?,
            )?;
        }
        if self.times.is_empty() {
            *self = Self::default();
            return Ok(());
        }
        rec.send_columns(
            ELLIPSE,
            times(&self.times, &self.steps),
            Transform3D::update_fields()
                .with_many_translation(self.ellipses.iter().map(|e| e.translation))
                .with_many_mat3x3(
                    self.ellipses
                        .iter()
                        .map(|e| rerun::datatypes::Mat3x3(e.matrix)),
                )
                .columns_of_unit_batches()?,
        )?;
        *self = Self::default();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The two semi-axes a pose's matrix holds (its first two columns).
    fn axes(e: &EllipsePose) -> (DVec2, DVec2) {
        let m = e.matrix.map(f64::from);
        (DVec2::new(m[0], m[1]), DVec2::new(m[3], m[4]))
    }

    #[test]
    fn an_ellipse_pose_maps_the_unit_circle_onto_the_1_sigma_ellipse() {
        // Σ = diag(4, 1) m²: semi-axes 2 m along x and 1 m along y, at (3, −1).
        let cov = PoseCovariance([[4.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.1]]);
        let e = EllipsePose::new(DVec2::new(3.0, -1.0), &cov);
        assert_eq!(e.translation, [3.0, -1.0, 0.0]);
        let (major, minor) = axes(&e);
        assert!((major - DVec2::new(2.0, 0.0)).length() < 1e-6, "{major}");
        assert!(
            minor.x.abs() < 1e-6 && (minor.y.abs() - 1.0).abs() < 1e-6,
            "{minor}"
        );
        assert_eq!(e.matrix[8], 1.0);
    }

    #[test]
    fn a_point_covariance_still_gives_a_placeable_transform() {
        // At the start the covariance is zero; along a straight line only the along-track
        // variance exists at first. Neither may give a singular matrix.
        let zero = EllipsePose::new(DVec2::ZERO, &PoseCovariance::default());
        let line = EllipsePose::new(
            DVec2::ZERO,
            &PoseCovariance([[1e-4, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]),
        );
        for e in [zero, line] {
            let (a, b) = axes(&e);
            let det = a.perp_dot(b);
            assert!(det.abs() > 0.0, "{:?}", e.matrix);
            assert!(a.dot(b).abs() < 1e-12, "perpendicular: {:?}", e.matrix);
            assert!(b.length() >= MIN_SEMI_AXIS_M * 0.999);
        }
        assert!((axes(&line).0.length() - 1e-2).abs() < 1e-6);
    }
}
