//! The diagnosis of a check, from the numbers alone: how far the student's estimate is from
//! odolab's reference integrated from the same wheel readings (implementation error), how far
//! that reference is from ground truth (odometry error), and — when the two estimates differ —
//! which known mistake explains the difference.
//!
//! The mistakes are recognised by fitting the student's motion against the reference's over the
//! same intervals: the yaw change and the distance between successive published poses, against
//! the reference's over the same steps (scale, sign and offset), the published clock against the
//! simulation's, the published yaw against the reference's (multiples of π), a re-integration of
//! the commanded wheel speeds, and the published E1–E3 against the ones the student's own path
//! gives. Pure math: no I/O.

use super::trace::{CheckTrace, ObservedStep, Published};
use crate::frames::{Experiments, Pose2, wrap_pi};
use crate::odometry::{Integrator, integrate};
use glam::DVec2;
use std::f64::consts::PI;

/// Below this the student's estimate counts as the reference's (rounding), metres / radians.
pub const SAME_AS_REFERENCE: f64 = 1e-9;

/// Above this a difference is a mistake worth naming (smaller ones are rounding or an
/// integrator of the student's own choice), metres / radians.
const MISTAKE_MIN: f64 = 1e-6;

/// How close a fitted factor must be to a known mistake's factor (relative).
const FACTOR_TOLERANCE: f64 = 0.02;

/// A known mistake the numbers point to. Each has one sentence in [`Diagnosis::sentences`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Mistake {
    /// Nothing was published on `signal.odolab.pose` (nor the older float signals).
    NothingPublished,
    /// The half-track used where the full track belongs, ω = (v_r − v_l)/L_half: yaw rate ×2.
    HalfTrackAsFull,
    /// The full track used where the half-track belongs, ω = (v_r − v_l)/(2·track): yaw rate ×0.5.
    FullTrackAsHalf,
    /// Left and right wheels swapped: yaw rate negated, speed unchanged.
    WheelsSwapped,
    /// Degrees where radians belong: yaw rate ×180/π (or ×π/180).
    Degrees,
    /// The commanded target velocities integrated instead of the measured joint velocities.
    CommandedSpeeds,
    /// A wrong wheel radius: speed (and with it yaw rate) scaled by R_used/R.
    WrongWheelRadius,
    /// The yaw is not wrapped into [-π, π), or wrapped wrongly (off by multiples of π).
    AngleWrap,
    /// A fixed Δt integrated where the simulation time advanced otherwise.
    WrongTimeStep,
    /// E2 and E3 exchanged: E2 published as R·T·p and E3 as T·R·p.
    E2E3Swapped,
    /// E2's or E3's translation applied in another frame (the robot's, or the rotated one).
    TranslationInWrongFrame,
    /// E1–E3 published but not the transforms of the student's own path, and no known pattern.
    ExperimentsWrong,
}

impl Mistake {
    /// A stable name for files (CSV, JSON, JUnit).
    pub fn code(&self) -> &'static str {
        match self {
            Mistake::NothingPublished => "nothing_published",
            Mistake::HalfTrackAsFull => "half_track_as_full",
            Mistake::FullTrackAsHalf => "full_track_as_half",
            Mistake::WheelsSwapped => "wheels_swapped",
            Mistake::Degrees => "degrees",
            Mistake::CommandedSpeeds => "commanded_speeds",
            Mistake::WrongWheelRadius => "wrong_wheel_radius",
            Mistake::AngleWrap => "angle_wrap",
            Mistake::WrongTimeStep => "wrong_time_step",
            Mistake::E2E3Swapped => "e2_e3_swapped",
            Mistake::TranslationInWrongFrame => "translation_in_wrong_frame",
            Mistake::ExperimentsWrong => "experiments_wrong",
        }
    }
}

/// The student's motion fitted against the reference's over the same intervals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionFit {
    /// Student yaw change = scale × reference yaw change + offset × Δt.
    pub yaw_rate_scale: Option<f64>,
    /// rad/s.
    pub yaw_rate_offset: Option<f64>,
    /// Student distance = scale × reference distance.
    pub speed_scale: Option<f64>,
    /// Median of (published Δt / simulation Δt).
    pub clock_scale: Option<f64>,
    /// Intervals the fit used.
    pub intervals: usize,
}

/// How the published E1–E3 compare with the transforms of the student's own path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExperimentsCheck {
    /// Steps at which E1–E3 were published.
    pub published: usize,
    /// Largest distance of the published E1, E2, E3 from the correct ones, metres.
    pub max_error_m: [f64; 3],
}

impl ExperimentsCheck {
    pub fn correct(&self) -> bool {
        self.published > 0 && self.max_error_m.iter().all(|e| *e <= SAME_AS_REFERENCE)
    }
}

/// What the check found, in numbers and in the words the student reads.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnosis {
    /// Largest |student − reference| position distance (None when nothing was published).
    pub max_deviation_from_reference_m: Option<f64>,
    /// Largest |student yaw − reference yaw|, not wrapped (a yaw off by 2π counts), radians.
    pub max_heading_deviation_rad: Option<f64>,
    /// The student's APE (translation RMSE against GT, evo's definition, every published pose).
    pub student_ape_trans_rmse_m: Option<f64>,
    /// The reference's position error against GT at the last step (odometry's own drift).
    pub reference_final_error_m: Option<f64>,
    /// Distinct estimates the student published.
    pub student_poses: usize,
    /// When the student's estimate matches another integrator of the same readings better.
    pub student_integrator: Option<Integrator>,
    pub fit: Option<MotionFit>,
    pub experiments: Option<ExperimentsCheck>,
    pub mistakes: Vec<Mistake>,
    /// The first says implementation error vs odometry error; then one per mistake.
    pub sentences: Vec<String>,
}

/// One distinct published estimate and the step of the reference it is compared with.
#[derive(Debug, Clone, Copy)]
struct Matched {
    published: Published,
    /// Index into `trace.steps` where it was first seen.
    seen: usize,
    /// Index into `trace.steps` of the reference it is compared with.
    at: usize,
}

/// Diagnoses a check run.
pub fn diagnose(trace: &CheckTrace) -> Diagnosis {
    let reference_final_error_m = trace
        .steps
        .last()
        .map(|s| (s.reference.position() - s.gt.position()).length());
    let integrator = trace.integrator.name();
    let seen = distinct_estimates(&trace.steps);
    if seen.is_empty() {
        let drift = reference_final_error_m
            .map(|e| {
                format!(
                    " (the reference, {integrator} integration, ended {e:.4} m from ground truth)"
                )
            })
            .unwrap_or_default();
        return Diagnosis {
            max_deviation_from_reference_m: None,
            max_heading_deviation_rad: None,
            student_ape_trans_rmse_m: None,
            reference_final_error_m,
            student_poses: 0,
            student_integrator: None,
            fit: None,
            experiments: None,
            mistakes: vec![Mistake::NothingPublished],
            sentences: vec![format!(
                "No estimate was published, so there is nothing to compare{drift}: after each \
                 odometry update add sim.setFloatArrayProperty(sim.handle_scene, \
                 'signal.odolab.pose', [t, x, y, yaw])."
            )],
        };
    }
    let matched = align(&trace.steps, &seen);
    let deviation = matched
        .iter()
        .map(|m| position_distance(m.published.pose, trace.steps[m.at].reference))
        .fold(0.0, f64::max);
    let heading = matched
        .iter()
        .map(|m| heading_deviation(m.published.pose.yaw, trace.steps[m.at].reference.yaw))
        .fold(0.0, f64::max);
    let ape = (matched
        .iter()
        .map(|m| position_distance(m.published.pose, trace.steps[m.at].gt).powi(2))
        .sum::<f64>()
        / matched.len() as f64)
        .sqrt();
    let fit = fit_motion(trace, &matched);
    let experiments = check_experiments(trace);

    let mut mistakes = Vec::new();
    let mut sentences = vec![];
    let drift = reference_final_error_m.unwrap_or(0.0);
    let student_integrator = if deviation > SAME_AS_REFERENCE {
        other_integrator(trace, &matched)
    } else {
        None
    };
    sentences.push(if deviation <= SAME_AS_REFERENCE && heading <= SAME_AS_REFERENCE {
        format!(
            "Implementation: your estimate matches odolab's reference ({integrator} integration of \
             the same wheel readings) to rounding (at most {deviation:.1e} m), so the whole \
             difference from ground truth ({drift:.4} m at the end) is odometry's own error, \
             not your code."
        )
    } else if let Some(other) = student_integrator {
        format!(
            "Implementation: your estimate is up to {deviation:.2e} m from odolab's reference, \
             which used the {integrator} integrator; it matches the {} integration of the same \
             wheel readings to rounding, so you chose {}: run check with --integrator {} to \
             compare with that one. Odometry: the reference ended {drift:.4} m from ground truth.",
            other.name(),
            other.name(),
            other.name()
        )
    } else {
        format!(
            "Implementation error: your estimate is up to {deviation:.4} m (heading up to \
             {heading:.4} rad) from odolab's reference, integrated ({integrator}) from the same \
             wheel readings your program received — that difference is in your code. Odometry \
             error: the reference itself ended {drift:.4} m from ground truth."
        )
    });
    if (deviation > MISTAKE_MIN || heading > MISTAKE_MIN) && student_integrator.is_none() {
        if let Some((mistake, sentence)) = odometry_mistake(trace, &matched, &fit, deviation) {
            mistakes.push(mistake);
            sentences.push(sentence);
        } else {
            sentences.push(unexplained(&fit));
        }
    }
    if let Some(ex) = &experiments
        && let Some((mistake, sentence)) = experiments_mistake(trace, ex)
    {
        mistakes.push(mistake);
        sentences.push(sentence);
    }
    Diagnosis {
        max_deviation_from_reference_m: Some(deviation),
        max_heading_deviation_rad: Some(heading),
        student_ape_trans_rmse_m: Some(ape),
        reference_final_error_m,
        student_poses: seen.len(),
        student_integrator,
        fit: Some(fit),
        experiments,
        mistakes,
        sentences,
    }
}

fn position_distance(a: Pose2, b: Pose2) -> f64 {
    (a.position() - b.position()).length()
}

/// |yaw − reference| without wrapping (a yaw off by 2π is a wrong yaw), except that ±π are
/// the same angle on the boundary of [-π, π).
fn heading_deviation(yaw: f64, reference: f64) -> f64 {
    let raw = (yaw - reference).abs();
    let wrapped = wrap_pi(yaw - reference).abs();
    if wrapped < SAME_AS_REFERENCE && reference.abs() > PI - 1e-6 && yaw.abs() <= PI + 1e-9 {
        wrapped
    } else {
        raw
    }
}

/// Each published estimate once, with the index of the step where it was first seen.
fn distinct_estimates(steps: &[ObservedStep]) -> Vec<(usize, Published)> {
    let mut out: Vec<(usize, Published)> = Vec::new();
    for (i, s) in steps.iter().enumerate() {
        if let Some(p) = s.student
            && out.last().is_none_or(|(_, last)| *last != p)
        {
            out.push((i, p));
        }
    }
    out
}

/// Which reference step each estimate is compared with. The published t is the simulation
/// time the estimate belongs to (the documented meaning): when it is, for nearly every estimate,
/// the time of a step at or a few steps before the one it was seen at, that step is the one.
/// Else, when t is the simulation time less a constant (a program that counts from its own
/// start while the simulation was already running), the constant that puts the estimates
/// nearest to where they were seen. Else (a clock of the program's own) the step it was seen
/// at, or one to three before, whichever fits the reference best.
fn align(steps: &[ObservedStep], seen: &[(usize, Published)]) -> Vec<Matched> {
    let by_time = |offset: f64| {
        let mut missed = 0;
        let matched: Vec<Matched> = seen
            .iter()
            .map(|&(i, p)| {
                let lo = i.saturating_sub(3);
                let hi = (i + 1).min(steps.len() - 1);
                let want = p.t + offset;
                let at = (lo..=hi)
                    .filter(|&j| (steps[j].sim_time - want).abs() <= 1e-6)
                    .min_by(|&a, &b| {
                        let da = (steps[a].sim_time - want).abs();
                        let db = (steps[b].sim_time - want).abs();
                        da.total_cmp(&db)
                    });
                if at.is_none() {
                    missed += 1;
                }
                Matched {
                    published: p,
                    seen: i,
                    at: at.unwrap_or(i),
                }
            })
            .collect();
        (missed as f64 <= 0.05 * seen.len() as f64).then_some(matched)
    };
    if let Some(m) = by_time(0.0) {
        return m;
    }
    let lag_of = |m: &Vec<Matched>| {
        let mut lags: Vec<f64> = m.iter().map(|m| m.seen as f64 - m.at as f64).collect();
        median(&mut lags).unwrap_or(0.0)
    };
    let (i0, p0) = seen[0];
    let offsets = (0..=3usize)
        .filter_map(|lag| i0.checked_sub(lag))
        .filter_map(|j| by_time(steps[j].sim_time - p0.t))
        .filter(|m| lag_of(m) >= 0.0)
        .min_by(|a, b| lag_of(a).total_cmp(&lag_of(b)));
    if let Some(m) = offsets {
        return m;
    }
    let by_lag = |lag: usize| {
        seen.iter()
            .map(|&(i, p)| Matched {
                published: p,
                seen: i,
                at: i.saturating_sub(lag),
            })
            .collect::<Vec<_>>()
    };
    let score = |c: &Vec<Matched>| {
        let mut d: Vec<f64> = c
            .iter()
            .map(|m| position_distance(m.published.pose, steps[m.at].reference))
            .collect();
        median(&mut d).unwrap_or(0.0)
    };
    (0..=3)
        .map(by_lag)
        .min_by(|a, b| score(a).total_cmp(&score(b)))
        .expect("four candidates")
}

fn median(values: &mut [f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    Some(if n % 2 == 1 {
        values[n / 2]
    } else {
        (values[n / 2 - 1] + values[n / 2]) / 2.0
    })
}

/// One interval between two successive published estimates.
#[derive(Debug, Clone, Copy)]
struct Interval {
    /// Student's yaw change, not wrapped (a wrap shows as a jump of about 2π).
    student_dyaw: f64,
    student_ds: f64,
    reference_dyaw: f64,
    reference_ds: f64,
    sim_dt: f64,
    published_dt: f64,
}

fn intervals(trace: &CheckTrace, matched: &[Matched]) -> Vec<Interval> {
    matched
        .windows(2)
        .filter(|w| w[1].at > w[0].at)
        .map(|w| {
            let (a, b) = (w[0], w[1]);
            let (ra, rb) = (trace.steps[a.at].reference, trace.steps[b.at].reference);
            let (sa, sb) = (a.published.pose, b.published.pose);
            Interval {
                student_dyaw: sb.yaw - sa.yaw,
                student_ds: position_distance(sb, sa),
                reference_dyaw: wrap_pi(rb.yaw - ra.yaw),
                reference_ds: position_distance(rb, ra),
                sim_dt: trace.steps[b.at].sim_time - trace.steps[a.at].sim_time,
                published_dt: b.published.t - a.published.t,
            }
        })
        .collect()
}

/// The smallest reference yaw change (rad) and distance (m) an interval needs to count in a fit.
const MIN_DYAW: f64 = 1e-4;
const MIN_DS: f64 = 1e-5;

fn fit_motion(trace: &CheckTrace, matched: &[Matched]) -> MotionFit {
    let iv = intervals(trace, matched);
    let mut yaw_ratios: Vec<f64> = iv
        .iter()
        .filter(|i| i.reference_dyaw.abs() >= MIN_DYAW)
        .map(|i| i.student_dyaw / i.reference_dyaw)
        .collect();
    let yaw_rate_scale = median(&mut yaw_ratios);
    let yaw_rate_offset = yaw_rate_scale.and_then(|a| {
        let mut rest: Vec<f64> = iv
            .iter()
            .filter(|i| i.sim_dt > 0.0)
            .map(|i| (i.student_dyaw - a * i.reference_dyaw) / i.sim_dt)
            .collect();
        median(&mut rest)
    });
    let mut speed_ratios: Vec<f64> = iv
        .iter()
        .filter(|i| i.reference_ds >= MIN_DS)
        .map(|i| i.student_ds / i.reference_ds)
        .collect();
    let mut clock: Vec<f64> = iv
        .iter()
        .filter(|i| i.sim_dt > 0.0)
        .map(|i| i.published_dt / i.sim_dt)
        .collect();
    MotionFit {
        yaw_rate_scale,
        yaw_rate_offset,
        speed_scale: median(&mut speed_ratios),
        clock_scale: median(&mut clock),
        intervals: iv.len(),
    }
}

fn near(value: Option<f64>, target: f64) -> bool {
    value.is_some_and(|v| (v - target).abs() <= FACTOR_TOLERANCE * target.abs())
}

/// Where a re-integration of the readings starts: odometry is at the origin at `t0`, and the
/// first reading is integrated over (t0, its time] unless it is the start itself.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Start {
    t0: f64,
}

/// Re-integrates the wheel inputs `input` gives at each step the program read its wheels, from
/// the origin at `start`, with `integrator`, each step over its own Δt.
/// Returns the pose at every step (None before the start).
fn integrate_readings(
    trace: &CheckTrace,
    start: Start,
    integrator: Integrator,
    input: impl Fn(usize) -> Option<(f64, f64)>,
) -> Vec<Option<Pose2>> {
    let mut out = Vec::with_capacity(trace.steps.len());
    let mut state: Option<(Pose2, f64)> = None;
    for (i, s) in trace.steps.iter().enumerate() {
        if state.is_none() && s.sim_time >= start.t0 - 1e-12 {
            state = Some((Pose2::ORIGIN, start.t0));
        }
        if let (Some((pose, t_prev)), Some(_)) = (state, s.omega_read)
            && s.sim_time > t_prev + 1e-12
        {
            let dt = s.sim_time - t_prev;
            let (wl, wr) = input(i).unwrap_or((0.0, 0.0));
            let (ds, dth) = trace.wheels.body_twist(wl * dt, wr * dt);
            state = Some((integrate(pose, ds, dth, integrator), s.sim_time));
        }
        out.push(state.map(|(p, _)| p));
    }
    out
}

/// The start from which re-integrating the measured readings reproduces the trace's own
/// reference (then it can stand in for it with other inputs or integrators): at the first
/// reading, or at the step before it (a program that steps before it first reads).
fn faithful_start(trace: &CheckTrace) -> Option<Start> {
    let first = trace.steps.iter().position(|s| s.omega_read.is_some())?;
    let mut candidates = vec![Start {
        t0: trace.steps[first].sim_time,
    }];
    if first > 0 {
        candidates.push(Start {
            t0: trace.steps[first - 1].sim_time,
        });
    }
    candidates.push(Start {
        t0: trace.steps[0].sim_time,
    });
    candidates.into_iter().find(|&start| {
        let own = integrate_readings(trace, start, trace.integrator, |i| {
            trace.steps[i].omega_read
        });
        own.iter()
            .zip(&trace.steps)
            .all(|(p, s)| p.is_none_or(|p| position_distance(p, s.reference) <= SAME_AS_REFERENCE))
    })
}

/// The largest distance of the student's estimates from a re-integrated path, if it covers them.
fn deviation_from(path: &[Option<Pose2>], matched: &[Matched]) -> Option<f64> {
    matched.iter().try_fold(0.0f64, |acc, m| {
        path[m.at].map(|p| acc.max(position_distance(p, m.published.pose)))
    })
}

/// Another integrator of the same readings that the student matches to rounding.
fn other_integrator(trace: &CheckTrace, matched: &[Matched]) -> Option<Integrator> {
    let start = faithful_start(trace)?;
    [Integrator::Euler, Integrator::Rk2, Integrator::Exact]
        .into_iter()
        .filter(|i| *i != trace.integrator)
        .find(|&integ| {
            let path = integrate_readings(trace, start, integ, |i| trace.steps[i].omega_read);
            deviation_from(&path, matched).is_some_and(|d| d <= 1e-7)
        })
}

/// The student's estimate is much closer to an integration of the commanded wheel speeds than
/// to the reference: returns that closest deviation.
fn commanded_fits(trace: &CheckTrace, matched: &[Matched], deviation: f64) -> Option<f64> {
    if trace.steps.iter().all(|s| s.commanded.is_none()) {
        return None;
    }
    let start = faithful_start(trace)?;
    // The command in force during the step the reading ends, or the one before it.
    let now = integrate_readings(trace, start, trace.integrator, |i| trace.steps[i].commanded);
    let before = integrate_readings(trace, start, trace.integrator, |i| {
        trace.steps[i.saturating_sub(1)].commanded
    });
    let best = [
        deviation_from(&now, matched),
        deviation_from(&before, matched),
    ]
    .into_iter()
    .flatten()
    .fold(f64::INFINITY, f64::min);
    (best < 0.1 * deviation).then_some(best)
}

/// The effective time step the student integrated with, when it is constant while the
/// simulation's advanced otherwise (or the published clock runs at another rate).
fn fixed_time_step(trace: &CheckTrace, matched: &[Matched], fit: &MotionFit) -> Option<f64> {
    let iv = intervals(trace, matched);
    if iv.len() < 3 {
        return None;
    }
    // The student's own clock advanced by a different amount than the simulation's.
    if let Some(k) = fit.clock_scale
        && (k - 1.0).abs() > FACTOR_TOLERANCE
        && near(fit.speed_scale, k)
        && (fit.yaw_rate_scale.is_none() || near(fit.yaw_rate_scale, k))
    {
        let mut p: Vec<f64> = iv.iter().map(|i| i.published_dt).collect();
        return median(&mut p);
    }
    // The simulation's Δt varied, the student's effective Δt did not: the student's distance
    // over the reference's speed is its Δt, the same every time, while the ratio of the two
    // distances follows the simulation's Δt.
    let sim: Vec<f64> = iv.iter().map(|i| i.sim_dt).collect();
    let usable: Vec<&Interval> = iv
        .iter()
        .filter(|i| i.reference_ds >= MIN_DS && i.sim_dt > 0.0)
        .collect();
    if usable.len() < 3 || spread(&sim)? < 0.05 {
        return None;
    }
    let effective: Vec<f64> = usable
        .iter()
        .map(|i| i.student_ds / (i.reference_ds / i.sim_dt))
        .collect();
    let ratios: Vec<f64> = usable
        .iter()
        .map(|i| i.student_ds / i.reference_ds)
        .collect();
    (spread(&effective)? < 0.01 && spread(&ratios)? > 0.05)
        .then(|| median(&mut effective.clone()))
        .flatten()
}

/// (90th − 10th percentile) / median: how much a set of positive values varies, ignoring the
/// odd outlier (an estimate the observer missed).
fn spread(values: &[f64]) -> Option<f64> {
    let mut v = values.to_vec();
    let med = median(&mut v)?;
    let n = v.len();
    let (p10, p90) = (v[n / 10], v[(9 * n / 10).min(n - 1)]);
    Some((p90 - p10) / med.abs().max(1e-12))
}

/// Whether the student's yaw differs from the reference's by non-zero multiples of π while its
/// motion is right (a missing wrap, a wrap into [0, 2π), a wrap by π).
fn wrap_offsets(trace: &CheckTrace, matched: &[Matched]) -> Option<(f64, f64)> {
    let mut largest: f64 = 0.0;
    let mut outside: f64 = 0.0;
    for m in matched {
        let d = m.published.pose.yaw - trace.steps[m.at].reference.yaw;
        let n = (d / PI).round();
        if n != 0.0
            && (d - n * PI).abs() <= 1e-6
            && heading_deviation(m.published.pose.yaw, trace.steps[m.at].reference.yaw)
                > MISTAKE_MIN
        {
            largest = largest.max(d.abs());
        }
        let yaw = m.published.pose.yaw;
        if !(-PI..=PI).contains(&yaw) {
            outside = outside.max(yaw.abs());
        }
    }
    (largest > 0.0).then_some((largest, outside))
}

fn odometry_mistake(
    trace: &CheckTrace,
    matched: &[Matched],
    fit: &MotionFit,
    deviation: f64,
) -> Option<(Mistake, String)> {
    let a = fit.yaw_rate_scale;
    let c = fit.speed_scale;
    let show = |v: Option<f64>| v.map_or("?".to_owned(), |v| format!("{v:.4}"));
    if let Some(best) = commanded_fits(trace, matched, deviation) {
        return Some((
            Mistake::CommandedSpeeds,
            format!(
                "You integrated the commanded wheel speeds (the values given to \
                 sim.setJointTargetVelocity) instead of the measured ones: your estimate is \
                 within {best:.1e} m of odometry from the commands but up to {deviation:.4} m \
                 from odometry from sim.getJointVelocity, which the motors only approach — \
                 read the joints' velocities every step."
            ),
        ));
    }
    if let Some(step) = fixed_time_step(trace, matched, fit) {
        return Some((
            Mistake::WrongTimeStep,
            format!(
                "Wrong time step: you integrated with a fixed Δt of about {step:.4} s, but the \
                 simulation time advanced by {:.4} s (median) between your estimates — use the \
                 difference of successive sim.getSimulationTime() values.",
                {
                    let mut d: Vec<f64> =
                        intervals(trace, matched).iter().map(|i| i.sim_dt).collect();
                    median(&mut d).unwrap_or(trace.dt)
                }
            ),
        ));
    }
    let deg = 180.0 / PI;
    if near(a, deg) || near(a, 1.0 / deg) {
        return Some((
            Mistake::Degrees,
            format!(
                "Degrees where radians belong: your yaw changes {} times as fast as the \
                 reference's (180/π = 57.30) — keep angles in radians (math.cos and math.sin \
                 take radians; convert only to print or plot).",
                show(a)
            ),
        ));
    }
    if near(c, 1.0) {
        let half = trace.wheels.half_track;
        if near(a, 0.5) {
            return Some((
                Mistake::FullTrackAsHalf,
                format!(
                    "Your yaw rate is {} × the reference's with the right speed: the full \
                     track (2·L = {:.4} m) is used where the half-track belongs — \
                     ω = (v_r − v_l)/(2·L) with L = {half:.4} m.",
                    show(a),
                    2.0 * half
                ),
            ));
        }
        if near(a, 2.0) {
            return Some((
                Mistake::HalfTrackAsFull,
                format!(
                    "Your yaw rate is {} × the reference's with the right speed: the \
                     half-track (L = {half:.4} m) is used where the full track belongs — \
                     ω = (v_r − v_l)/(2·L), or (v_r − v_l)/{:.4}.",
                    show(a),
                    2.0 * half
                ),
            ));
        }
        if near(a, -1.0) {
            return Some((
                Mistake::WheelsSwapped,
                "Left and right wheels are swapped: your yaw rate is the reference's negated \
                 with the same speed — ω = (v_right − v_left)/(2·L); check which motor handle \
                 is which."
                    .to_owned(),
            ));
        }
    }
    if let Some(c) = c
        && (c - 1.0).abs() > 1e-4
        && (a.is_none() || near(a, c) || near(a, 1.0))
    {
        let r = trace.wheels.mean_radius();
        return Some((
            Mistake::WrongWheelRadius,
            format!(
                "Wrong wheel radius: your speed is {c:.4} × the reference's (yaw rate {}×), \
                     as with a radius of {:.4} m where the wheels have {r:.4} m — read it from \
                     the scene or use R = {r:.4} m (the same factor on both would also come \
                     from a fixed Δt {c:.4} × the simulation's, if the radius is right).",
                show(Some(a.unwrap_or(c))),
                r * c
            ),
        ));
    }
    if (near(a, 1.0) || a.is_none())
        && let Some((largest, outside)) = wrap_offsets(trace, matched)
    {
        let detail = if outside > 0.0 {
            format!("your yaw reached {outside:.3} rad, outside [-π, π)")
        } else {
            format!("your yaw differs from the reference's by {largest:.3} rad, a multiple of π")
        };
        return Some((
            Mistake::AngleWrap,
            format!(
                "Angle wrap: {detail} while your motion is right — wrap the yaw with \
                     math.atan2(math.sin(yaw), math.cos(yaw)) after every update."
            ),
        ));
    }
    None
}

fn unexplained(fit: &MotionFit) -> String {
    let show = |v: Option<f64>| v.map_or("unknown".to_owned(), |v| format!("{v:.4}"));
    format!(
        "No known mistake explains the difference: against the reference your yaw rate is {} × \
         (offset {} rad/s) and your speed {} ×, over {} intervals — compare your formulas with \
         v = R·(ω_r + ω_l)/2, ω = R·(ω_r − ω_l)/(2·L), x += v·cos(θ)·Δt, y += v·sin(θ)·Δt.",
        show(fit.yaw_rate_scale),
        show(fit.yaw_rate_offset),
        show(fit.speed_scale),
        fit.intervals
    )
}

/// The published E1–E3 against the transforms of the student's own pose at the same step.
fn check_experiments(trace: &CheckTrace) -> Option<ExperimentsCheck> {
    let ex = trace.experiment.transforms();
    let mut published = 0;
    let mut max_error_m = [0.0f64; 3];
    for s in &trace.steps {
        let (Some(st), Some(pts)) = (s.student, s.student_experiments) else {
            continue;
        };
        published += 1;
        let want = ex.apply(st.pose.position());
        for (k, w) in [want.e1, want.e2, want.e3].iter().enumerate() {
            let d = (DVec2::from(pts[k]) - DVec2::from(*w)).length();
            max_error_m[k] = max_error_m[k].max(d);
        }
    }
    (published > 0).then_some(ExperimentsCheck {
        published,
        max_error_m,
    })
}

/// The largest distance of the published points `k` from `candidate` over all steps.
fn points_match(
    trace: &CheckTrace,
    k: usize,
    candidate: impl Fn(&Experiments, Pose2) -> DVec2,
) -> bool {
    let ex = trace.experiment.transforms();
    trace
        .steps
        .iter()
        .all(|s| match (s.student, s.student_experiments) {
            (Some(st), Some(pts)) => {
                (DVec2::from(pts[k]) - candidate(&ex, st.pose)).length() <= MISTAKE_MIN
            }
            _ => true,
        })
}

fn experiments_mistake(trace: &CheckTrace, check: &ExperimentsCheck) -> Option<(Mistake, String)> {
    if check.correct() {
        return None;
    }
    let e2 = |ex: &Experiments, p: Pose2| DVec2::from(ex.apply(p.position()).e2);
    let e3 = |ex: &Experiments, p: Pose2| DVec2::from(ex.apply(p.position()).e3);
    let e1_ok = check.max_error_m[0] <= MISTAKE_MIN;
    if e1_ok && points_match(trace, 1, e3) && points_match(trace, 2, e2) {
        return Some((
            Mistake::E2E3Swapped,
            "E2 and E3 are swapped: your E2 is R·T·p (translate, then rotate) and your E3 is \
             T·R·p — E2 = T·R·p rotates first, then translates."
                .to_owned(),
        ));
    }
    // The translation t expressed in the robot's frame (rotated by its heading) instead of the
    // initial frame, as composing with the robot's pose on the wrong side does.
    let body = |ex: &Experiments, p: Pose2| {
        let t = DVec2::from_angle(p.yaw).rotate(ex.offset_t);
        let rp = ex.r.transform_point3(p.position().extend(0.0)).truncate();
        (rp, t)
    };
    let e2_body = |ex: &Experiments, p: Pose2| {
        let (rp, t) = body(ex, p);
        rp + t
    };
    let e3_body = |ex: &Experiments, p: Pose2| {
        let (_, t) = body(ex, p);
        ex.r.transform_point3((p.position() + t).extend(0.0))
            .truncate()
    };
    let e2_ok = check.max_error_m[1] <= MISTAKE_MIN;
    let e3_ok = check.max_error_m[2] <= MISTAKE_MIN;
    let moved = trace.experiment.tx != 0.0 || trace.experiment.ty != 0.0;
    if e1_ok && moved {
        let e2_wrong_frame =
            !e2_ok && (points_match(trace, 1, e2_body) || (e3_ok && points_match(trace, 1, e3)));
        let e3_wrong_frame =
            !e3_ok && (points_match(trace, 2, e3_body) || (e2_ok && points_match(trace, 2, e2)));
        if (e2_wrong_frame || e2_ok) && (e3_wrong_frame || e3_ok) {
            let which = match (e2_wrong_frame, e3_wrong_frame) {
                (true, true) => "E2's and E3's",
                (true, false) => "E2's",
                _ => "E3's",
            };
            return Some((
                Mistake::TranslationInWrongFrame,
                format!(
                    "{which} translation is applied in the wrong frame: T = ({:.3}, {:.3}) is a \
                     translation in the initial frame (multiply T on the left of the point, \
                     p' = T·R·p for E2), not in the robot's frame nor the rotated one.",
                    trace.experiment.tx, trace.experiment.ty
                ),
            ));
        }
    }
    Some((
        Mistake::ExperimentsWrong,
        format!(
            "Your E1, E2, E3 are up to {:.2e}, {:.2e}, {:.2e} m from R·p, T·R·p and R·T·p of \
             your own path (R = Rz({}°), T = ({}, {})).",
            check.max_error_m[0],
            check.max_error_m[1],
            check.max_error_m[2],
            trace.experiment.rot_deg,
            trace.experiment.tx,
            trace.experiment.ty
        ),
    ))
}

#[cfg(test)]
mod tests {
    //! Synthetic traces with closed forms: constant wheel speeds give, under Euler, a heading
    //! k·α and a position ds·Σ_{j<k}(cos jα, sin jα) after k steps,
    //! Σ_{j<k} cos jα = sin(kα/2)·cos((k−1)α/2)/sin(α/2) (sin likewise). Each mistake changes
    //! ds or α (or the clock) in a known way, so the student's path is a closed form too.
    use super::*;
    use crate::frames::ExperimentParams;
    use crate::odometry::{InputMode, Odometry, WheelGeometry, WheelReading};

    const P3DX: WheelGeometry = WheelGeometry::symmetric(0.0975, 0.1655);
    const DT: f64 = 0.05;
    /// ω_l = 1, ω_r = 2 rad/s: ds = 0.0975·1.5·0.05 m, α = 0.0975·1·0.05/0.331 rad per step.
    const WL: f64 = 1.0;
    const WR: f64 = 2.0;
    const DS: f64 = 0.0975 * 1.5 * DT;
    const ALPHA: f64 = 0.0975 * 1.0 * DT / 0.331;
    const STEPS: usize = 400;

    /// Euler from the origin, k steps of (ds, α): the closed form, yaw not wrapped.
    fn euler_closed_form(ds: f64, alpha: f64, k: usize) -> Pose2 {
        let k = k as f64;
        if alpha == 0.0 {
            return Pose2::new(ds * k, 0.0, 0.0);
        }
        let common = (k * alpha / 2.0).sin() / (alpha / 2.0).sin();
        let mid = (k - 1.0) * alpha / 2.0;
        Pose2::new(ds * common * mid.cos(), ds * common * mid.sin(), k * alpha)
    }

    fn wrapped(p: Pose2) -> Pose2 {
        Pose2::new(p.x, p.y, wrap_pi(p.yaw))
    }

    /// A stepped run: the program reads ω every step (measured `measured(t)`, commanded
    /// `commanded`), the reference integrates them with the real estimator, ground truth is the
    /// exact arc of wheels 1 % larger; the student's estimate is `student(k, t)` for step k.
    fn stepped(
        measured: impl Fn(f64) -> (f64, f64),
        commanded: (f64, f64),
        student: impl Fn(usize, f64) -> Option<Published>,
    ) -> CheckTrace {
        let mut odo = Odometry::new(
            P3DX,
            Integrator::Euler,
            InputMode::Velocity,
            WheelReading::default(),
        );
        let truth = WheelGeometry::symmetric(0.0975 * 1.01, 0.1655);
        let (v, w) = truth.body_twist(WL, WR);
        let steps = (0..=STEPS)
            .map(|k| {
                let t = k as f64 * DT;
                let (ml, mr) = measured(t);
                let reference = if k == 0 {
                    Pose2::ORIGIN
                } else {
                    odo.update(WheelReading {
                        t,
                        omega_l: ml,
                        omega_r: mr,
                        ..Default::default()
                    })
                    .0
                };
                ObservedStep {
                    step: k as u64,
                    sim_time: t,
                    gt: Pose2::new(
                        v / w * (w * t).sin(),
                        v / w * (1.0 - (w * t).cos()),
                        wrap_pi(w * t),
                    ),
                    reference,
                    omega_read: Some((ml, mr)),
                    angle_read: None,
                    commanded: Some(commanded),
                    student: student(k, t),
                    student_experiments: None,
                }
            })
            .collect();
        CheckTrace {
            steps,
            wheels: P3DX,
            dt: DT,
            integrator: Integrator::Euler,
            experiment: ExperimentParams {
                rot_deg: 30.0,
                tx: 0.5,
                ty: -0.25,
            },
        }
    }

    fn constant(_: f64) -> (f64, f64) {
        (WL, WR)
    }

    /// A student whose step k is the closed form with (ds, α), published at sim time.
    fn closed(ds: f64, alpha: f64, wrap: bool) -> impl Fn(usize, f64) -> Option<Published> {
        move |k, t| {
            let p = euler_closed_form(ds, alpha, k);
            Some(Published {
                t,
                pose: if wrap { wrapped(p) } else { p },
            })
        }
    }

    fn only(trace: &CheckTrace, mistake: Mistake) -> Diagnosis {
        let d = diagnose(trace);
        assert_eq!(d.mistakes, vec![mistake], "{:#?}", d.sentences);
        assert!(d.max_deviation_from_reference_m.unwrap() > 1e-3 || mistake == Mistake::AngleWrap);
        assert_eq!(d.sentences.len(), 2, "{:#?}", d.sentences);
        d
    }

    #[test]
    fn the_reference_of_the_synthetic_trace_is_the_closed_form() {
        let trace = stepped(constant, (WL, WR), |_, _| None);
        for (k, s) in trace.steps.iter().enumerate() {
            let want = wrapped(euler_closed_form(DS, ALPHA, k));
            assert!(position_distance(s.reference, want) < 1e-12, "step {k}");
            assert!(wrap_pi(s.reference.yaw - want.yaw).abs() < 1e-12);
        }
    }

    #[test]
    fn a_correct_euler_implementation_matches_to_rounding() {
        let trace = stepped(constant, (WL, WR), closed(DS, ALPHA, true));
        let d = diagnose(&trace);
        assert!(d.mistakes.is_empty(), "{:#?}", d.sentences);
        assert!(d.max_deviation_from_reference_m.unwrap() <= 1e-9);
        assert!(d.max_heading_deviation_rad.unwrap() <= 1e-9);
        assert_eq!(d.student_poses, STEPS + 1);
        assert_eq!(d.sentences.len(), 1);
        assert!(d.sentences[0].contains("euler"), "{}", d.sentences[0]);
        assert!(d.sentences[0].contains("odometry's own error"));
        let fit = d.fit.unwrap();
        assert!((fit.yaw_rate_scale.unwrap() - 1.0).abs() < 1e-9);
        assert!((fit.speed_scale.unwrap() - 1.0).abs() < 1e-9);
        // APE against GT: the reference's own error, which the estimate shares.
        let ape = (trace
            .steps
            .iter()
            .map(|s| position_distance(s.reference, s.gt).powi(2))
            .sum::<f64>()
            / trace.steps.len() as f64)
            .sqrt();
        assert!((d.student_ape_trans_rmse_m.unwrap() - ape).abs() < 1e-12);
    }

    #[test]
    fn an_estimate_seen_one_step_late_is_compared_where_its_time_says() {
        // Published at step k, observed at step k + 1 (its t still says step k).
        let trace = stepped(constant, (WL, WR), |k, _| {
            (k >= 1).then(|| Published {
                t: (k - 1) as f64 * DT,
                pose: wrapped(euler_closed_form(DS, ALPHA, k - 1)),
            })
        });
        let d = diagnose(&trace);
        assert!(d.max_deviation_from_reference_m.unwrap() <= 1e-9, "{d:#?}");
        assert!(d.mistakes.is_empty());
    }

    #[test]
    fn nothing_published() {
        let d = diagnose(&stepped(constant, (WL, WR), |_, _| None));
        assert_eq!(d.mistakes, vec![Mistake::NothingPublished]);
        assert_eq!(d.max_deviation_from_reference_m, None);
        assert!(d.sentences[0].contains("signal.odolab.pose"));
    }

    #[test]
    fn full_track_where_the_half_track_belongs_halves_the_yaw_rate() {
        let d = only(
            &stepped(constant, (WL, WR), closed(DS, ALPHA / 2.0, true)),
            Mistake::FullTrackAsHalf,
        );
        assert!((d.fit.unwrap().yaw_rate_scale.unwrap() - 0.5).abs() < 1e-9);
    }

    #[test]
    fn half_track_where_the_full_track_belongs_doubles_the_yaw_rate() {
        only(
            &stepped(constant, (WL, WR), closed(DS, ALPHA * 2.0, true)),
            Mistake::HalfTrackAsFull,
        );
    }

    #[test]
    fn swapped_wheels_negate_the_yaw_rate() {
        only(
            &stepped(constant, (WL, WR), closed(DS, -ALPHA, true)),
            Mistake::WheelsSwapped,
        );
    }

    #[test]
    fn degrees_scale_the_yaw_rate_by_180_over_pi() {
        // θ kept in degrees and fed to cos/sin: the closed form with α·180/π.
        only(
            &stepped(constant, (WL, WR), closed(DS, ALPHA.to_degrees(), false)),
            Mistake::Degrees,
        );
    }

    #[test]
    fn a_wrong_wheel_radius_scales_speed_and_yaw_rate() {
        // R = 0.1 instead of 0.0975: both ×0.1/0.0975.
        let k = 0.1 / 0.0975;
        let d = only(
            &stepped(constant, (WL, WR), closed(DS * k, ALPHA * k, true)),
            Mistake::WrongWheelRadius,
        );
        assert!((d.fit.unwrap().speed_scale.unwrap() - k).abs() < 1e-9);
        assert!(d.sentences[1].contains("0.1000 m"), "{}", d.sentences[1]);
    }

    #[test]
    fn a_missing_wrap_is_an_angle_wrap_mistake() {
        // The path is right; the yaw runs past π (5.9 rad after 400 steps).
        let d = only(
            &stepped(constant, (WL, WR), closed(DS, ALPHA, false)),
            Mistake::AngleWrap,
        );
        assert!(d.max_deviation_from_reference_m.unwrap() < 1e-9);
        assert!((d.max_heading_deviation_rad.unwrap() - 2.0 * PI).abs() < 1e-6);
    }

    #[test]
    fn the_commanded_speeds_are_not_the_measured_ones() {
        // The motors approach the command with a 0.3 s lag; the student integrates the command.
        let lag = |t: f64| {
            let f = 1.0 - (-t / 0.3).exp();
            (WL * f, WR * f)
        };
        only(
            &stepped(lag, (WL, WR), closed(DS, ALPHA, true)),
            Mistake::CommandedSpeeds,
        );
    }

    #[test]
    fn a_fixed_time_step_on_the_programs_own_clock() {
        // The scene runs at 0.05 s; the program integrates (and counts its t) in 0.1 s steps.
        let d = only(
            &stepped(constant, (WL, WR), |k, _| {
                Some(Published {
                    t: k as f64 * 0.1,
                    pose: wrapped(euler_closed_form(DS * 2.0, ALPHA * 2.0, k)),
                })
            }),
            Mistake::WrongTimeStep,
        );
        assert!(d.sentences[1].contains("0.1000 s"), "{}", d.sentences[1]);
    }

    #[test]
    fn a_fixed_time_step_where_the_simulation_advanced_irregularly() {
        // Not stepped: the program reads at steps 0, 1, 3, 4, 6, 7, … (one or two sim steps
        // between readings), integrates a fixed 0.05 s and publishes the sim time.
        let mut trace = stepped(constant, (WL, WR), |_, _| None);
        let reads: Vec<usize> = (0..=STEPS).filter(|k| k % 3 != 2).collect();
        let mut odo = Odometry::new(
            P3DX,
            Integrator::Euler,
            InputMode::Velocity,
            WheelReading::default(),
        );
        let mut n = 0;
        let mut reference = Pose2::ORIGIN;
        for (k, s) in trace.steps.iter_mut().enumerate() {
            if reads.contains(&k) {
                if k > 0 {
                    reference = odo
                        .update(WheelReading {
                            t: s.sim_time,
                            omega_l: WL,
                            omega_r: WR,
                            ..Default::default()
                        })
                        .0;
                }
                s.student = Some(Published {
                    t: s.sim_time,
                    pose: wrapped(euler_closed_form(DS, ALPHA, n)),
                });
                n += 1;
            } else {
                s.omega_read = None;
                s.student = None;
            }
            s.reference = reference;
        }
        // Carry the latest estimate into the steps without a reading.
        let mut last = None;
        for s in &mut trace.steps {
            if s.student.is_some() {
                last = s.student;
            }
            s.student = last;
        }
        only(&trace, Mistake::WrongTimeStep);
    }

    #[test]
    fn another_integrator_is_named_not_blamed() {
        let mut trace = stepped(constant, (WL, WR), |_, _| None);
        let mut odo = Odometry::new(
            P3DX,
            Integrator::Rk2,
            InputMode::Velocity,
            WheelReading::default(),
        );
        for (k, s) in trace.steps.iter_mut().enumerate() {
            let pose = if k == 0 {
                Pose2::ORIGIN
            } else {
                odo.update(WheelReading {
                    t: s.sim_time,
                    omega_l: WL,
                    omega_r: WR,
                    ..Default::default()
                })
                .0
            };
            s.student = Some(Published {
                t: s.sim_time,
                pose,
            });
        }
        let d = diagnose(&trace);
        assert_eq!(d.student_integrator, Some(Integrator::Rk2));
        assert!(d.mistakes.is_empty(), "{:#?}", d.sentences);
        assert!(
            d.sentences[0].contains("--integrator rk2"),
            "{}",
            d.sentences[0]
        );
    }

    /// The correct estimate with E1–E3 from `points(experiments, pose)`.
    fn with_experiments(points: impl Fn(&Experiments, Pose2) -> [[f64; 2]; 3]) -> CheckTrace {
        let mut trace = stepped(constant, (WL, WR), closed(DS, ALPHA, true));
        let ex = trace.experiment.transforms();
        for s in &mut trace.steps {
            s.student_experiments = s.student.map(|p| points(&ex, p.pose));
        }
        trace
    }

    #[test]
    fn correct_experiments() {
        let d = diagnose(&with_experiments(|ex, p| {
            let e = ex.apply(p.position());
            [e.e1, e.e2, e.e3]
        }));
        assert!(d.mistakes.is_empty(), "{:#?}", d.sentences);
        assert!(d.experiments.unwrap().correct());
    }

    #[test]
    fn e2_and_e3_swapped() {
        // Hand-computed at one point first: R = Rz(30°), t = (0.5, −0.25), p = (1, 0):
        // E2 = (cos30 + 0.5, sin30 − 0.25), E3 = R·(1.5, −0.25).
        let ex = Experiments::new(30.0, 0.5, -0.25);
        let e = ex.apply(DVec2::new(1.0, 0.0));
        let (c, s) = (30f64.to_radians().cos(), 0.5);
        assert!((e.e2[0] - (c + 0.5)).abs() < 1e-12 && (e.e2[1] - (s - 0.25)).abs() < 1e-12);
        assert!((e.e3[0] - (1.5 * c + 0.25 * s)).abs() < 1e-12);
        assert!((e.e3[1] - (1.5 * s - 0.25 * c)).abs() < 1e-12);
        let d = diagnose(&with_experiments(|ex, p| {
            let e = ex.apply(p.position());
            [e.e1, e.e3, e.e2]
        }));
        assert_eq!(d.mistakes, vec![Mistake::E2E3Swapped], "{:#?}", d.sentences);
    }

    #[test]
    fn a_translation_in_the_robots_frame() {
        // E2 = R·p + Rz(yaw)·t: the translation turns with the robot.
        let d = diagnose(&with_experiments(|ex, p| {
            let e = ex.apply(p.position());
            let t = DVec2::from_angle(p.yaw).rotate(DVec2::new(0.5, -0.25));
            let rp = DVec2::from(e.e1);
            [e.e1, (rp + t).into(), e.e3]
        }));
        assert_eq!(
            d.mistakes,
            vec![Mistake::TranslationInWrongFrame],
            "{:#?}",
            d.sentences
        );
        assert!(d.sentences[1].starts_with("E2's"), "{}", d.sentences[1]);
    }

    #[test]
    fn a_translation_in_the_rotated_frame_makes_e2_equal_e3() {
        let d = diagnose(&with_experiments(|ex, p| {
            let e = ex.apply(p.position());
            [e.e1, e.e3, e.e3]
        }));
        assert_eq!(d.mistakes, vec![Mistake::TranslationInWrongFrame]);
    }

    #[test]
    fn heading_deviation_counts_a_full_turn_but_not_the_boundary() {
        assert!((heading_deviation(PI + 0.5, -PI + 0.5) - 2.0 * PI).abs() < 1e-12);
        assert!(heading_deviation(PI, -PI) < 1e-15);
        assert!((heading_deviation(0.3, 0.1) - 0.2).abs() < 1e-15);
    }
}
