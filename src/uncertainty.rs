//! How uncertain odometry is: the pose covariance propagated step by step with the standard
//! per-wheel error model (Siegwart & Nourbakhsh, *Introduction to Autonomous Mobile Robots*,
//! ch. 5), and how consistent it is with ground truth.
//!
//! Pure math, no I/O. Each step the wheels travel Δs_l, Δs_r; their errors are independent with
//! variances k_l·|Δs_l| and k_r·|Δs_r| (k in metres: variance per metre travelled). The step
//! f(pose, Δs_r, Δs_l) is the estimator's own integrator; with F_p = ∂f/∂pose and
//! F_rl = ∂f/∂(Δs_r, Δs_l),
//!
//! ```text
//! Σ' = F_p · Σ · F_pᵀ + F_rl · diag(k_r|Δs_r|, k_l|Δs_l|) · F_rlᵀ
//! ```
//!
//! Every integrator moves the robot by g(Δθ)·Δs along the heading φ = θ + c·Δθ: Euler c = 0,
//! g = 1; RK2 c = ½, g = 1; exact arcs c = ½, g = sin(Δθ/2)/(Δθ/2) (the chord). That gives the
//! Jacobians below in one form, with Δs = (Δs_r + Δs_l)/2 and Δθ = (Δs_r − Δs_l)/(2·L_half).

use crate::frames::{Pose2, PoseError};
use crate::odometry::{EXACT_ARC_MIN_DTHETA, Integrator};
use glam::{DMat2, DMat3, DVec2, DVec3};
use serde::{Deserialize, Serialize};

/// Default k_l = k_r, metres: fitted to the built-in robot's joint-velocity noise after
/// calibration (see `odolab calibrate`, which prints the fit for the default scenes).
pub const DEFAULT_K: f64 = 1e-5;

/// The per-wheel error model's constants.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WheelNoise {
    /// Variance of the left / right wheel's travel per metre travelled, metres.
    pub k_l: f64,
    pub k_r: f64,
}

impl Default for WheelNoise {
    fn default() -> Self {
        Self {
            k_l: DEFAULT_K,
            k_r: DEFAULT_K,
        }
    }
}

/// The Jacobians of one step: ∂f/∂(x, y, θ) and the columns ∂f/∂Δs_r, ∂f/∂Δs_l.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepJacobians {
    pub pose: DMat3,
    pub right: DVec3,
    pub left: DVec3,
}

/// g(Δθ) and g'(Δθ) of the integrator, and its c.
fn chord(dtheta: f64, integrator: Integrator) -> (f64, f64, f64) {
    match integrator {
        Integrator::Euler => (1.0, 0.0, 0.0),
        Integrator::Rk2 => (1.0, 0.0, 0.5),
        // Below the threshold the integrator takes an Euler step.
        Integrator::Exact if dtheta.abs() < EXACT_ARC_MIN_DTHETA => (1.0, 0.0, 0.0),
        Integrator::Exact => {
            let h = dtheta / 2.0;
            let g = h.sin() / h;
            let dg = 0.5 * (h * h.cos() - h.sin()) / (h * h);
            (g, dg, 0.5)
        }
    }
}

/// The Jacobians of `odometry::integrate(pose, Δs, Δθ, integrator)` with respect to the pose and
/// to the wheels' travel, for a half-track `half_track`.
pub fn jacobians(
    pose: Pose2,
    ds: f64,
    dtheta: f64,
    half_track: f64,
    integrator: Integrator,
) -> StepJacobians {
    let (g, dg, c) = chord(dtheta, integrator);
    let phi = pose.yaw + c * dtheta;
    let dir = DVec2::new(phi.cos(), phi.sin());
    let d = dir * (g * ds);
    let perp = DVec2::new(-d.y, d.x);
    // ∂f/∂θ: the displacement turns with the heading.
    let pose_j = DMat3::from_cols(DVec3::X, DVec3::Y, DVec3::new(perp.x, perp.y, 1.0));
    // ∂f/∂Δs and ∂f/∂Δθ, then the chain to the wheels.
    let by_ds = (dir * g).extend(0.0);
    let by_dtheta = (dir * (ds * dg) + perp * c).extend(1.0);
    let b = 2.0 * half_track;
    StepJacobians {
        pose: pose_j,
        right: by_ds * 0.5 + by_dtheta / b,
        left: by_ds * 0.5 - by_dtheta / b,
    }
}

/// The pose covariance after one step from `cov` at `pose`, the wheels having travelled
/// `travel_l`, `travel_r` metres.
pub fn propagate(
    cov: DMat3,
    pose: Pose2,
    (travel_l, travel_r): (f64, f64),
    half_track: f64,
    integrator: Integrator,
    noise: WheelNoise,
) -> DMat3 {
    let ds = (travel_r + travel_l) / 2.0;
    let dtheta = (travel_r - travel_l) / (2.0 * half_track);
    let j = jacobians(pose, ds, dtheta, half_track, integrator);
    let outer = |v: DVec3| DMat3::from_cols(v * v.x, v * v.y, v * v.z);
    j.pose * cov * j.pose.transpose()
        + outer(j.right) * (noise.k_r * travel_r.abs())
        + outer(j.left) * (noise.k_l * travel_l.abs())
}

/// The pose covariance as the records carry it (row-major 3×3 over x, y, yaw: m², m·rad, rad²).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct PoseCovariance(pub [[f64; 3]; 3]);

impl PoseCovariance {
    pub fn from_mat(m: DMat3) -> Self {
        Self(m.transpose().to_cols_array_2d())
    }

    /// The position block (x, y).
    pub fn position(&self) -> DMat2 {
        let c = &self.0;
        DMat2::from_cols(DVec2::new(c[0][0], c[1][0]), DVec2::new(c[0][1], c[1][1]))
    }

    /// σ_yaw, radians.
    pub fn sigma_yaw(&self) -> f64 {
        self.0[2][2].max(0.0).sqrt()
    }

    /// The squared Mahalanobis distance of a position error under the position block, None
    /// where the block is not positive definite (the start, before anything moved).
    pub fn mahalanobis_sq(&self, error: DVec2) -> Option<f64> {
        let p = self.position();
        let det = p.determinant();
        (det > 0.0 && p.x_axis.x > 0.0 && det.is_finite()).then(|| error.dot(p.inverse() * error))
    }

    /// The linear map that takes the unit circle onto the 1σ position ellipse (about its
    /// centre): the rotation to the major axis times the semi-axes, so M·Mᵀ is the position
    /// block of the covariance.
    pub fn ellipse_matrix(&self) -> DMat2 {
        let (major, minor, angle) = self.ellipse();
        DMat2::from_angle(angle) * DMat2::from_diagonal(DVec2::new(major, minor))
    }

    /// The position ellipse: semi-axes (1σ, metres, major first) and the major axis' angle.
    pub fn ellipse(&self) -> (f64, f64, f64) {
        let p = self.position();
        let (a, b, c) = (p.x_axis.x, p.x_axis.y, p.y_axis.y);
        let mean = (a + c) / 2.0;
        let spread = (((a - c) / 2.0).powi(2) + b * b).sqrt();
        let angle = 0.5 * (2.0 * b).atan2(a - c);
        (
            (mean + spread).max(0.0).sqrt(),
            (mean - spread).max(0.0).sqrt(),
            angle,
        )
    }
}

/// `points` + 1 points around the unit circle, the first repeated at the end (a closed strip).
pub fn unit_circle(points: usize) -> Vec<[f64; 2]> {
    (0..=points)
        .map(|k| {
            let t = k as f64 * std::f64::consts::TAU / points as f64;
            [t.cos(), t.sin()]
        })
        .collect()
}

/// Whether ground truth is inside odometry's 3σ ellipse: the squared Mahalanobis distance of
/// the position error at most 9.
pub const THREE_SIGMA_SQ: f64 = 9.0;

/// Folds (error, covariance) pairs into the consistency figures.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ConsistencyAccumulator {
    steps: u64,
    inside: u64,
    sum: f64,
}

/// How well odometry's covariance describes its actual error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Consistency {
    /// Steps with a positive-definite position covariance (the others are not counted).
    pub consistency_steps: u64,
    /// Fraction of them where GT is within ODO's 3σ ellipse (a consistent filter: 98.9 %).
    pub fraction_within_3sigma: f64,
    /// Mean squared Mahalanobis distance of the position error (consistent: 2).
    pub nees_mean: f64,
    /// The k (= k_l = k_r) that would make this run's mean NEES 2: the covariance is linear in
    /// k, so k · NEES / 2.
    pub k_for_consistent_nees: f64,
}

impl ConsistencyAccumulator {
    /// Both accumulators' steps together.
    pub fn merge(&mut self, other: &ConsistencyAccumulator) {
        self.steps += other.steps;
        self.inside += other.inside;
        self.sum += other.sum;
    }

    pub fn add(&mut self, error: &PoseError, cov: &PoseCovariance) {
        if let Some(d2) = cov.mahalanobis_sq(DVec2::new(error.x, error.y)) {
            self.steps += 1;
            self.sum += d2;
            if d2 <= THREE_SIGMA_SQ {
                self.inside += 1;
            }
        }
    }

    /// The figures, for covariances computed with `k` (= k_l = k_r; the mean if they differ).
    pub fn figures(&self, k: f64) -> Consistency {
        let n = self.steps.max(1) as f64;
        let nees = self.sum / n;
        Consistency {
            consistency_steps: self.steps,
            fraction_within_3sigma: self.inside as f64 / n,
            nees_mean: nees,
            k_for_consistent_nees: k * nees / 2.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::odometry::integrate;

    /// f(x, y, θ, Δs_r, Δs_l) through the real integrator.
    fn step(v: [f64; 5], half_track: f64, integrator: Integrator) -> DVec3 {
        let ds = (v[3] + v[4]) / 2.0;
        let dtheta = (v[3] - v[4]) / (2.0 * half_track);
        let p = integrate(Pose2::new(v[0], v[1], v[2]), ds, dtheta, integrator);
        // Unwrapped yaw: the derivative of θ + Δθ (integrate wraps; the test stays off ±π).
        DVec3::new(p.x, p.y, v[2] + dtheta)
    }

    #[test]
    fn jacobians_match_finite_differences_of_the_integrators() {
        let l = 0.1655;
        for integrator in [Integrator::Euler, Integrator::Rk2, Integrator::Exact] {
            for v in [
                [0.3, -1.2, 0.7, 0.021, 0.017],
                [2.0, 1.0, -2.1, 0.05, -0.04],
                [0.0, 0.0, 1.3, -0.02, -0.03],
            ] {
                let ds = (v[3] + v[4]) / 2.0;
                let dtheta = (v[3] - v[4]) / (2.0 * l);
                let j = jacobians(Pose2::new(v[0], v[1], v[2]), ds, dtheta, l, integrator);
                let cols = [j.pose.x_axis, j.pose.y_axis, j.pose.z_axis, j.right, j.left];
                for (i, analytic) in cols.iter().enumerate() {
                    let h = 1e-6;
                    let (mut a, mut b) = (v, v);
                    a[i] += h;
                    b[i] -= h;
                    let fd = (step(a, l, integrator) - step(b, l, integrator)) / (2.0 * h);
                    assert!(
                        (fd - *analytic).abs().max_element() < 1e-7,
                        "{integrator:?} {v:?} column {i}: {analytic} vs {fd}"
                    );
                }
            }
        }
    }

    #[test]
    fn straight_line_sigma_grows_as_the_square_root_of_the_distance() {
        // Straight ahead along x, both wheels travelling the same: the along-track variance is
        // the mean of the wheels', σ_x² = (k_l + k_r)/4 · s, exactly, at every step.
        let noise = WheelNoise {
            k_l: 2e-4,
            k_r: 1e-4,
        };
        let (l, travel) = (0.1655, 0.02);
        let mut cov = DMat3::ZERO;
        let mut pose = Pose2::ORIGIN;
        for k in 1..=500 {
            cov = propagate(cov, pose, (travel, travel), l, Integrator::Euler, noise);
            pose = integrate(pose, travel, 0.0, Integrator::Euler);
            let s = k as f64 * travel;
            let want = (noise.k_l + noise.k_r) / 4.0 * s;
            assert!((cov.x_axis.x - want).abs() < 1e-15, "step {k}");
            // Heading: σ_θ² = (k_l + k_r)/(2·L_half)² · s.
            let want_yaw = (noise.k_l + noise.k_r) / (4.0 * l * l) * s;
            assert!((cov.z_axis.z - want_yaw).abs() < 1e-12 * want_yaw.max(1.0));
        }
        // σ_x after 10 m is √10 times σ_x after 1 m.
        let sigma = |m: f64| ((noise.k_l + noise.k_r) / 4.0 * m).sqrt();
        assert!((cov.x_axis.x.sqrt() / sigma(1.0) - 10f64.sqrt()).abs() < 1e-12);
        // The lateral error is the heading's, integrated: Σ_yy = Σ_k (s_k)² σ_θ²-steps, which
        // grows as s³ — it overtakes the along-track one.
        assert!(cov.y_axis.y > cov.x_axis.x);
    }

    #[test]
    fn mahalanobis_and_ellipse_by_hand() {
        // Σ = diag(4, 1): the 1σ ellipse has semi-axes 2 (along x) and 1.
        let cov = PoseCovariance([[4.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.25]]);
        let (major, minor, angle) = cov.ellipse();
        assert!((major - 2.0).abs() < 1e-15 && (minor - 1.0).abs() < 1e-15 && angle == 0.0);
        assert_eq!(cov.sigma_yaw(), 0.5);
        assert_eq!(cov.mahalanobis_sq(DVec2::new(2.0, 1.0)), Some(2.0));
        assert_eq!(PoseCovariance::default().mahalanobis_sq(DVec2::X), None);
        // Rotated by 45°: Σ = R diag(4, 1) Rᵀ.
        let r = DMat2::from_angle(std::f64::consts::FRAC_PI_4);
        let m = r * DMat2::from_diagonal(DVec2::new(4.0, 1.0)) * r.transpose();
        let cov = PoseCovariance([
            [m.x_axis.x, m.y_axis.x, 0.0],
            [m.x_axis.y, m.y_axis.y, 0.0],
            [0.0, 0.0, 0.0],
        ]);
        let (major, minor, angle) = cov.ellipse();
        assert!((major - 2.0).abs() < 1e-12 && (minor - 1.0).abs() < 1e-12);
        assert!((angle - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
        // The map from the unit circle: (1, 0) goes to the major semi-axis, and M·Mᵀ is the
        // position block (here R diag(4, 1) Rᵀ).
        let e = cov.ellipse_matrix();
        assert!((e * DVec2::X - 2.0 * r.x_axis).length() < 1e-12);
        let back = e * e.transpose();
        assert!(
            (back - m).to_cols_array().iter().all(|d| d.abs() < 1e-12),
            "{back}"
        );
        let mut acc = ConsistencyAccumulator::default();
        acc.add(
            &PoseError {
                x: 2.0,
                y: 1.0,
                yaw: 0.0,
            },
            &PoseCovariance([[4.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
        );
        acc.add(
            &PoseError {
                x: 8.0,
                y: 0.0,
                yaw: 0.0,
            },
            &PoseCovariance([[4.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
        );
        let f = acc.figures(1e-4);
        assert_eq!(f.consistency_steps, 2);
        assert_eq!(f.fraction_within_3sigma, 0.5);
        assert_eq!(f.nees_mean, 9.0);
        assert!((f.k_for_consistent_nees - 4.5e-4).abs() < 1e-18);
    }
}
