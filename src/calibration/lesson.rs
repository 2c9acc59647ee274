//! The recording of `odolab calibrate`: the UMBmark lesson in one tab — every lap's return
//! error before and after the correction with the clusters' centres of gravity and the
//! E_max,syst circles, the squares themselves (GT and ODO before/after, lap by lap), and the
//! numbers. Its own layout (blueprint id `odolab-calibration`), timeline `calibration_run`.

use super::command::CalibrationReport;
use super::{Calibration, SquareRun};
use crate::viz::blueprint::{self, Node, ViewKind, ViewSpec};
use rerun::blueprint::components::ContainerKind;
use rerun::{Color, LineStrips2D, Points2D, RecordingStream, TextDocument, Transform3D};
use uuid::Uuid;

/// The lesson's timeline: laps 1..=N before the correction, N+1..=2N after.
pub const TIMELINE_RUN: &str = "calibration_run";
/// The root (carries the y-up transform, as `world` does).
pub const ROOT: &str = "calibration";
/// Return errors ε = GT − ODO of every lap so far, one entity per phase and direction:
/// `calibration/returns/{before,after}/{cw,ccw}`.
pub const RETURNS: &str = "calibration/returns";
/// Where every lap should end (static).
pub const ORIGIN: &str = "calibration/returns/origin";
/// The squares of the current lap: `calibration/squares/{cw,ccw}/{gt,odo_before,odo_after}`.
pub const SQUARES: &str = "calibration/squares";
/// The numbers (markdown).
pub const REPORT: &str = "calibration/report";

const BLUEPRINT_ID: &str = "odolab-calibration";

const fn id(n: u128) -> Uuid {
    Uuid::from_u128(0x0d01_ab00_ca1b_4000_8000_0000_0000_0000 | n)
}

/// Colours: a phase and direction each.
const CW_BEFORE: [u8; 3] = [230, 120, 30];
const CCW_BEFORE: [u8; 3] = [40, 110, 220];
const CW_AFTER: [u8; 3] = [40, 170, 70];
const CCW_AFTER: [u8; 3] = [160, 80, 200];
const GT: [u8; 3] = [70, 70, 70];
const ODO_BEFORE: [u8; 3] = [220, 50, 50];
const ODO_AFTER: [u8; 3] = [40, 170, 70];

fn rgb(c: [u8; 3]) -> Color {
    Color::from_rgb(c[0], c[1], c[2])
}

/// The lesson's layout: one tab.
pub fn layout() -> Node {
    let view = |n, kind, name, contents: &[&str]| {
        Node::View(ViewSpec {
            id: id(n),
            kind,
            name,
            contents: contents.iter().map(|p| format!("+ /{p}/**")).collect(),
        })
    };
    let xy = || ViewKind::Spatial2D {
        tracks: vec![],
        frame: vec![],
    };
    Node::Container {
        id: id(1),
        kind: ContainerKind::Tabs,
        name: "odolab calibrate",
        shares: vec![],
        active: 0,
        children: vec![Node::Container {
            id: id(2),
            kind: ContainerKind::Horizontal,
            name: "UMBmark calibration",
            shares: vec![3.0, 2.0],
            active: 0,
            children: vec![
                Node::Container {
                    id: id(7),
                    kind: ContainerKind::Vertical,
                    name: "return errors",
                    shares: vec![2.0, 1.0],
                    active: 0,
                    children: vec![
                        view(
                            3,
                            xy(),
                            "Return errors ε = GT − ODO of every lap [m]: before (orange CW, \
                             blue CCW), after (green CW, purple CCW); large dots: their c.g.",
                            &[
                                ORIGIN,
                                "calibration/returns/before",
                                "calibration/returns/after/cw",
                                "calibration/returns/after/ccw",
                            ],
                        ),
                        view(
                            8,
                            xy(),
                            "After the correction, zoomed in: what is left is noise and slip [m] \
                             (green CW, purple CCW, large dots their c.g., grey the ideal return)",
                            &[ORIGIN, "calibration/returns/after"],
                        ),
                    ],
                },
                Node::Container {
                    id: id(4),
                    kind: ContainerKind::Vertical,
                    name: "the squares and the numbers",
                    shares: vec![1.0, 1.0],
                    active: 0,
                    children: vec![
                        view(
                            5,
                            xy(),
                            "This lap: GT (grey), ODO before (red), ODO after (green) [m]",
                            &[SQUARES],
                        ),
                        view(6, ViewKind::Text, "UMBmark", &[REPORT]),
                    ],
                },
            ],
        }],
    }
}

/// The points of a cluster, as rerun takes them.
fn points(runs: &[SquareRun]) -> Vec<[f32; 2]> {
    runs.iter()
        .map(|r| [r.return_error_m[0] as f32, r.return_error_m[1] as f32])
        .collect()
}

fn circle(radius: f64) -> Vec<[f32; 2]> {
    (0..=72)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 72.0;
            [(radius * a.cos()) as f32, (radius * a.sin()) as f32]
        })
        .collect()
}

fn path(p: &[[f64; 2]]) -> Vec<[f32; 2]> {
    p.iter().map(|q| [q[0] as f32, q[1] as f32]).collect()
}

/// Logs the whole lesson to `rec`: layout, styling, the laps in order, the numbers.
pub fn log_lesson(
    rec: &RecordingStream,
    c: &Calibration,
    report: &CalibrationReport,
) -> anyhow::Result<()> {
    blueprint::send_layout(
        rec,
        crate::viz::paths::CALIBRATION_APP_ID,
        BLUEPRINT_ID,
        &layout(),
        TIMELINE_RUN,
    )?;
    rec.log_static(ROOT, &Transform3D::from_scale([1.0, -1.0, 1.0]))?;
    // The origin: where every lap should end. No label: after the correction both c.g. sit on
    // it, and the zoomed view would pile three labels on one spot; the views' titles say it.
    rec.log_static(
        ORIGIN,
        &Points2D::new([[0.0f32, 0.0]])
            .with_colors([rgb(GT)])
            .with_radii([-6.0f32]),
    )?;
    rec.log_static(REPORT, &TextDocument::from_markdown(markdown(report)))?;
    let n = c.before.cw.len();
    for (phase, offset) in [(&c.before, 0), (&c.after, n)] {
        let after = offset > 0;
        let name = if after { "after" } else { "before" };
        let (cw_colour, ccw_colour) = if after {
            (CW_AFTER, CCW_AFTER)
        } else {
            (CW_BEFORE, CCW_BEFORE)
        };
        for k in 0..n {
            rec.set_time_sequence(TIMELINE_RUN, (offset + k + 1) as i64);
            for (runs, dir, colour) in [
                (&phase.cw, "cw", cw_colour),
                (&phase.ccw, "ccw", ccw_colour),
            ] {
                rec.log(
                    format!("{RETURNS}/{name}/{dir}"),
                    &Points2D::new(points(&runs[..=k]))
                        .with_colors([rgb(colour)])
                        .with_radii([-4.0f32]),
                )?;
                let base = format!("{SQUARES}/{dir}");
                let before_run = if dir == "cw" {
                    &c.before.cw[k]
                } else {
                    &c.before.ccw[k]
                };
                rec.log(
                    format!("{base}/gt"),
                    &LineStrips2D::new([path(&runs[k].gt_path)])
                        .with_colors([rgb(GT)])
                        .with_radii([-1.5f32]),
                )?;
                rec.log(
                    format!("{base}/odo_before"),
                    &LineStrips2D::new([path(&before_run.odo_path)])
                        .with_colors([rgb(ODO_BEFORE)])
                        .with_radii([-1.5f32]),
                )?;
                if after {
                    rec.log(
                        format!("{base}/odo_after"),
                        &LineStrips2D::new([path(&runs[k].odo_path)])
                            .with_colors([rgb(ODO_AFTER)])
                            .with_radii([-1.5f32]),
                    )?;
                }
            }
        }
        // The phase's conclusion, with its last lap: the centres of gravity and E_max,syst.
        // Labelled before the correction only, where they stand apart: after it they sit on
        // the origin and on each other (the titles name the colours).
        let u = &phase.umbmark;
        let f = |p: [f64; 2]| [p[0] as f32, p[1] as f32];
        let cg = Points2D::new([f(u.cg_cw_m), f(u.cg_ccw_m)])
            .with_colors([rgb(cw_colour), rgb(ccw_colour)])
            .with_radii([-9.0f32]);
        let cg = if after {
            cg
        } else {
            cg.with_labels([format!("c.g. CW {name}"), format!("c.g. CCW {name}")])
        };
        rec.log(format!("{RETURNS}/{name}/cg"), &cg)?;
        rec.log(
            format!("{RETURNS}/{name}/e_max_syst"),
            &LineStrips2D::new([circle(u.e_max_syst_m)])
                .with_colors([rgb(cw_colour)])
                .with_radii([-1.0f32]),
        )?;
    }
    Ok(())
}

/// The numbers, and what they mean.
pub fn markdown(r: &CalibrationReport) -> String {
    let g0 = &r.geometry_before;
    format!(
        "# UMBmark (Borenstein & Feng, 1996)\n\n\
         {runs} laps of a {side} m square each way. Every dot is one lap's **return error** \
         ε = GT − ODO: where the robot really ended minus where odometry believes it ended.\n\n\
         | | before | after |\n|---|---|---|\n\
         | c.g. CW (x, y) [m] | ({bx:+.4}, {by:+.4}) | ({ax:+.4}, {ay:+.4}) |\n\
         | c.g. CCW (x, y) [m] | ({bcx:+.4}, {bcy:+.4}) | ({acx:+.4}, {acy:+.4}) |\n\
         | **E_max,syst** [m] | **{eb:.4}** | **{ea:.4}** ({factor:.1}× smaller) |\n\n\
         α = {alpha:+.4}° per turn (type A: wheelbase), β = {beta:+.4}° per leg (type B: \
         unequal wheels).\n\n\
         E_d = D_R/D_L = **{e_d:.6}**, E_b = **{e_b:.6}**.\n\n\
         | R_l / R_r / L_half [m] | |\n|---|---|\n\
         | used before | {l0:.6} / {r0:.6} / {h0:.6} |\n\
         | corrected | {l1:.6} / {r1:.6} / {h1:.6} |\n\
         {truth}\n\
         Calibration fixes the **systematic** errors — unequal wheels, a wrong wheelbase. It \
         cannot fix slip and noise: they scatter the dots (that spread stays after \
         calibration), and what slip does the same way every turn is absorbed into E_b.\n",
        runs = r.runs,
        side = r.side_m,
        bx = r.before.umbmark.cg_cw_m[0],
        by = r.before.umbmark.cg_cw_m[1],
        ax = r.after.umbmark.cg_cw_m[0],
        ay = r.after.umbmark.cg_cw_m[1],
        bcx = r.before.umbmark.cg_ccw_m[0],
        bcy = r.before.umbmark.cg_ccw_m[1],
        acx = r.after.umbmark.cg_ccw_m[0],
        acy = r.after.umbmark.cg_ccw_m[1],
        eb = r.e_max_syst_before_m,
        ea = r.e_max_syst_after_m,
        factor = r.improvement_factor,
        alpha = r.alpha_deg,
        beta = r.beta_deg,
        e_d = r.e_d,
        e_b = r.e_b,
        l0 = g0.wheel_radius_left,
        r0 = g0.wheel_radius_right,
        h0 = g0.half_track,
        l1 = r.wheel_radius_left_m,
        r1 = r.wheel_radius_right_m,
        h1 = r.half_track_m,
        truth = r.truth.map_or(String::new(), |t| format!(
            "| scene's true robot | {:.6} / {:.6} / {:.6} |\n",
            t.wheel_radius_left_m, t.wheel_radius_right_m, t.half_track_m
        )),
    )
}
