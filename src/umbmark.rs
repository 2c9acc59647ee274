//! UMBmark (Borenstein & Feng, "Measurement and correction of systematic odometry errors in
//! mobile robots", IEEE Trans. Robotics and Automation 12(6), 1996): from the return-position
//! errors of clockwise and counter-clockwise squares, the systematic error measure E_max,syst and
//! the corrections of the wheel-diameter ratio (E_d) and of the wheelbase (E_b).
//!
//! Pure math, no I/O. Frame: the robot's initial frame, starting at the origin facing +x (the
//! paper's). A return error is ε = p_true − p_odometry at the end of a square, as the paper's
//! ε_x = x_abs − x_calc.
//!
//! The model, to first order (it is the paper's, derived here in our frame). Two systematic
//! errors: each 90° turn turns α less than odometry believes, in both directions (type A, a
//! wheelbase error: a true wheelbase E_b times the believed one turns 90°/E_b), and each straight
//! leg of length L curves by β to the left (type B, unequal wheels: a right wheel E_d times the
//! left one). Summing the four legs' sideways displacements, the β/2 of each leg's own curve
//! cancels, and what is left is
//!
//! ```text
//! clockwise:          x_cw  = −2L(β + α),   y_cw  = −2L(β + α)
//! counter-clockwise:  x_ccw = +2L(β − α),   y_ccw = −2L(β − α)
//! ```
//!
//! so α = (x_cw + x_ccw)/(−4L) = (y_cw − y_ccw)/(−4L) and β = (x_cw − x_ccw)/(−4L) =
//! (y_cw + y_ccw)/(−4L) — the paper's equations 10 and 13 — each taken here as the mean of its
//! x and y form (the least-squares fit of the four equations). The curve's radius is
//! R = (L/2)/sin(β/2), so E_d = D_R/D_L = (R + b/2)/(R − b/2) with b the (corrected) wheelbase,
//! and E_b = (π/2)/(π/2 − α). The corrections keep the mean wheel radius (UMBmark cannot see a
//! scale error: both wheels too large drive a larger square, but one that still closes).

use crate::odometry::WheelGeometry;
use glam::DVec2;
use serde::Serialize;
use std::f64::consts::FRAC_PI_2;

/// What UMBmark measures and concludes from one set of runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Umbmark {
    /// The square's side L, metres.
    pub side_m: f64,
    /// Centres of gravity of the clockwise and counter-clockwise return errors, metres.
    pub cg_cw_m: [f64; 2],
    pub cg_ccw_m: [f64; 2],
    /// E_max,syst = max(|c.g. cw|, |c.g. ccw|), metres.
    pub e_max_syst_m: f64,
    /// Type A: how much less each turn turns than odometry believes, radians.
    pub alpha_rad: f64,
    /// Type B: how much each straight leg curves to the left, radians.
    pub beta_rad: f64,
    /// The wheel-diameter ratio D_R/D_L of the true robot relative to odometry's.
    pub e_d: f64,
    /// The true wheelbase relative to odometry's.
    pub e_b: f64,
}

/// The centre of gravity of a cluster of points (None if empty).
pub fn centre_of_gravity(points: &[DVec2]) -> Option<DVec2> {
    (!points.is_empty()).then(|| points.iter().sum::<DVec2>() / points.len() as f64)
}

/// E_max,syst of two clusters: the larger distance of their centres of gravity from the origin.
pub fn e_max_syst(cw: &[DVec2], ccw: &[DVec2]) -> Option<f64> {
    Some(
        centre_of_gravity(cw)?
            .length()
            .max(centre_of_gravity(ccw)?.length()),
    )
}

impl Umbmark {
    /// UMBmark of the return errors `cw` and `ccw` (ε = true − odometry) of squares with side
    /// `side` driven with odometry's geometry `used`; None if a cluster is empty.
    pub fn from_errors(
        side: f64,
        cw: &[DVec2],
        ccw: &[DVec2],
        used: &WheelGeometry,
    ) -> Option<Umbmark> {
        let (c, cc) = (centre_of_gravity(cw)?, centre_of_gravity(ccw)?);
        let four_l = -4.0 * side;
        let alpha = ((c.x + cc.x) / four_l + (c.y - cc.y) / four_l) / 2.0;
        let beta = ((c.x - cc.x) / four_l + (c.y + cc.y) / four_l) / 2.0;
        let e_b = FRAC_PI_2 / (FRAC_PI_2 - alpha);
        let b = 2.0 * used.half_track * e_b;
        let e_d = if beta == 0.0 {
            1.0
        } else {
            let radius = (side / 2.0) / (beta / 2.0).sin();
            (radius + b / 2.0) / (radius - b / 2.0)
        };
        Some(Umbmark {
            side_m: side,
            cg_cw_m: c.to_array(),
            cg_ccw_m: cc.to_array(),
            e_max_syst_m: c.length().max(cc.length()),
            alpha_rad: alpha,
            beta_rad: beta,
            e_d,
            e_b,
        })
    }

    /// The corrected geometry: the ratio of the wheel radii multiplied by E_d with their mean
    /// kept — for odometry's usual equal radii the paper's c_L = 2/(E_d + 1) and
    /// c_R = 2/(1/E_d + 1) — and the half-track multiplied by E_b.
    pub fn corrected(&self, used: &WheelGeometry) -> WheelGeometry {
        let ratio = self.e_d * used.wheel_radius_right / used.wheel_radius_left;
        let mean = used.mean_radius();
        WheelGeometry {
            wheel_radius_left: mean * 2.0 / (1.0 + ratio),
            wheel_radius_right: mean * 2.0 * ratio / (1.0 + ratio),
            half_track: used.half_track * self.e_b,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NOMINAL: WheelGeometry = WheelGeometry::symmetric(0.0975, 0.1655);

    /// The model's return errors for turn error α and leg curve β (the equations above).
    fn model(side: f64, alpha: f64, beta: f64) -> (DVec2, DVec2) {
        let cw = -2.0 * side * (beta + alpha);
        let ccw = 2.0 * side * (beta - alpha);
        (DVec2::new(cw, cw), DVec2::new(ccw, -ccw))
    }

    #[test]
    fn alpha_and_beta_come_back_from_the_model() {
        for (alpha, beta) in [(0.01, 0.0), (0.0, -0.02), (0.015, 0.007), (-0.004, 0.03)] {
            let (cw, ccw) = model(4.0, alpha, beta);
            let u = Umbmark::from_errors(4.0, &[cw], &[ccw], &NOMINAL).unwrap();
            assert!((u.alpha_rad - alpha).abs() < 1e-15, "{u:?}");
            assert!((u.beta_rad - beta).abs() < 1e-15, "{u:?}");
            assert_eq!(u.e_max_syst_m, cw.length().max(ccw.length()));
        }
    }

    #[test]
    fn corrections_by_hand() {
        // α = 1° under-turn per 90°: E_b = 90/89.
        let (cw, ccw) = model(4.0, 1f64.to_radians(), 0.0);
        let u = Umbmark::from_errors(4.0, &[cw], &[ccw], &NOMINAL).unwrap();
        assert!((u.e_b - 90.0 / 89.0).abs() < 1e-12, "{}", u.e_b);
        assert_eq!(u.e_d, 1.0);
        let g = u.corrected(&NOMINAL);
        assert!((g.half_track - 0.1655 * 90.0 / 89.0).abs() < 1e-15);
        assert_eq!(g.wheel_radius_left, 0.0975);
        // β: a leg of 4 m on a circle of radius 100 m turns 2·asin(2/100); with b = 0.331 m,
        // E_d = (100 + 0.1655)/(100 − 0.1655).
        let beta = 2.0 * (2.0f64 / 100.0).asin();
        let (cw, ccw) = model(4.0, 0.0, beta);
        let u = Umbmark::from_errors(4.0, &[cw], &[ccw], &NOMINAL).unwrap();
        assert!((u.e_d - 100.1655 / 99.8345).abs() < 1e-12, "{}", u.e_d);
        let g = u.corrected(&NOMINAL);
        assert!((g.wheel_radius_left - 0.0975 * 2.0 / (u.e_d + 1.0)).abs() < 1e-15);
        assert!((g.wheel_radius_right - 0.0975 * 2.0 / (1.0 / u.e_d + 1.0)).abs() < 1e-15);
        assert!((g.mean_radius() - 0.0975).abs() < 1e-15);
        // Calibrating a calibrated geometry multiplies the ratio again.
        let again = u.corrected(&g);
        assert!((again.wheel_radius_right / again.wheel_radius_left - u.e_d * u.e_d).abs() < 1e-12);
    }

    #[test]
    fn centres_of_gravity_average_the_runs() {
        let cw = [DVec2::new(0.1, 0.2), DVec2::new(0.3, 0.0)];
        assert_eq!(centre_of_gravity(&cw), Some(DVec2::new(0.2, 0.1)));
        assert_eq!(centre_of_gravity(&[]), None);
        let ccw = [DVec2::new(0.0, -0.5)];
        assert_eq!(e_max_syst(&cw, &ccw), Some(0.5));
        assert!(Umbmark::from_errors(4.0, &cw, &[], &NOMINAL).is_none());
    }
}
