//! `odolab calibrate`: settings, the experiment, the report (terminal, JSON, geometry file) and
//! the recording of the lesson.

use super::{
    Calibration, DEFAULT_PAUSE, DEFAULT_SIDE, SourceLaps, SquareDrive,
    calibrate as run_calibration, square_scene,
};
use crate::cli::CalibrateArgs;
use crate::config::SimKind;
use crate::config::geometry::{GeometryChoice, GeometryFile};
use crate::coppelia::backend::BackendOptions;
use crate::error::bad_input;
use crate::odometry::WheelGeometry;
use crate::sim::Geometry;
use crate::sim::drive::Turn;
use crate::source::{self, Source};
use crate::viz::outputs::{self, OutputOptions, RERUN_VERSION, VIEWER_INSTALL};
use serde::Serialize;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

pub const DEFAULT_RUNS: u32 = 5;
pub const DEFAULT_DRIVE_SPEED: f64 = 4.0;
pub const DEFAULT_TURN_SPEED: f64 = 0.25;
pub const DEFAULT_OUT: &str = "geometry.toml";
pub const DEFAULT_SAVE: &str = "calibration.rrd";

/// What the JSON summary holds (the keys first).
#[derive(Debug, Serialize)]
pub struct CalibrationReport<'a> {
    pub e_max_syst_before_m: f64,
    pub e_max_syst_after_m: f64,
    /// E_max,syst before / after.
    pub improvement_factor: f64,
    pub e_d: f64,
    pub e_b: f64,
    /// The corrected geometry.
    pub wheel_radius_left_m: f64,
    pub wheel_radius_right_m: f64,
    pub half_track_m: f64,
    pub alpha_deg: f64,
    pub beta_deg: f64,
    /// The error model's k (= k_l = k_r) fitted on the corrected laps (mean NEES 2), metres.
    pub noise_k_fitted_m: f64,
    /// NEES and fraction within 3σ of the corrected laps with the default k.
    pub nees_after_default_k: f64,
    pub fraction_within_3sigma_after_default_k: f64,
    pub runs: u32,
    pub side_m: f64,
    pub drive_speed_rad_s: f64,
    pub turn_speed_rad_s: f64,
    /// The geometry odometry used before.
    pub geometry_before: WheelGeometry,
    /// The scene's true robot (built-in simulator: `[truth]` of the clockwise scene; unknown
    /// for CoppeliaSim: the simulator does not tell).
    pub truth: Option<TrueGeometry>,
    /// Corrected minus true, relative to true.
    pub corrected_vs_truth_rel: Option<[f64; 3]>,
    pub before: &'a super::Phase,
    pub after: &'a super::Phase,
}

/// The scene's true wheel radii and half-track.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrueGeometry {
    pub wheel_radius_left_m: f64,
    pub wheel_radius_right_m: f64,
    pub half_track_m: f64,
}

impl TrueGeometry {
    pub fn of(truth: &WheelGeometry) -> Self {
        Self {
            wheel_radius_left_m: truth.wheel_radius_left,
            wheel_radius_right_m: truth.wheel_radius_right,
            half_track_m: truth.half_track,
        }
    }
}

impl<'a> CalibrationReport<'a> {
    pub fn new(c: &'a Calibration, settings: &Settings) -> Self {
        let (b, a) = (&c.before.umbmark, &c.after.umbmark);
        let truth = settings.truth();
        let rel = |got: f64, want: f64| (got - want) / want;
        Self {
            e_max_syst_before_m: b.e_max_syst_m,
            e_max_syst_after_m: a.e_max_syst_m,
            improvement_factor: b.e_max_syst_m / a.e_max_syst_m,
            e_d: b.e_d,
            e_b: b.e_b,
            wheel_radius_left_m: c.corrected.wheel_radius_left,
            wheel_radius_right_m: c.corrected.wheel_radius_right,
            half_track_m: c.corrected.half_track,
            alpha_deg: b.alpha_rad.to_degrees(),
            beta_deg: b.beta_rad.to_degrees(),
            noise_k_fitted_m: c.fitted_noise.k_l,
            nees_after_default_k: c.after.consistency.nees_mean,
            fraction_within_3sigma_after_default_k: c.after.consistency.fraction_within_3sigma,
            runs: settings.runs,
            side_m: settings.drive.side,
            drive_speed_rad_s: settings.drive.speed,
            turn_speed_rad_s: settings.drive.turn_speed,
            geometry_before: c.before.wheels,
            truth,
            corrected_vs_truth_rel: truth.map(|t| {
                [
                    rel(c.corrected.wheel_radius_left, t.wheel_radius_left_m),
                    rel(c.corrected.wheel_radius_right, t.wheel_radius_right_m),
                    rel(c.corrected.half_track, t.half_track_m),
                ]
            }),
            before: &c.before,
            after: &c.after,
        }
    }
}

/// `calibrate`'s resolved settings.
#[derive(Debug, Clone)]
pub struct Settings {
    /// Where the laps are driven: the clockwise and counter-clockwise squares' sources, their
    /// drive programs set to the squares (see [`SourceLaps`]).
    pub cw: Source,
    pub ccw: Source,
    pub drive: SquareDrive,
    pub runs: u32,
    /// The built-in simulator's noise seed of the first lap (unused with CoppeliaSim).
    pub first_seed: u64,
    /// The true robot, where the simulator tells it (the clockwise scene's `[truth]`).
    pub truth: Option<TrueGeometry>,
    pub geometry: GeometryChoice,
    pub out: PathBuf,
    pub summary: Option<PathBuf>,
    pub outputs: OutputOptions,
}

impl Settings {
    pub fn resolve(args: &CalibrateArgs) -> anyhow::Result<Settings> {
        // The laps' k does not change what is fitted (the NEES is linear in k): a k given here
        // would be ignored, so it is refused rather than silently dropped.
        let g = &args.geometry;
        if g.noise_k.is_some() || g.noise_k_left.is_some() || g.noise_k_right.is_some() {
            return Err(bad_input(
                "calibrate fits the error model's k itself and writes it to the geometry file; \
                 --noise-k, --noise-k-left and --noise-k-right are for run and replay",
            ));
        }
        let drive = SquareDrive {
            side: args.side.map_or(DEFAULT_SIDE, |v| v.0),
            speed: args.drive_speed.map_or(DEFAULT_DRIVE_SPEED, |v| v.0),
            turn_speed: args.turn_speed.map_or(DEFAULT_TURN_SPEED, |v| v.0),
        };
        let (cw, ccw, first_seed, truth) = match args.simulator.sim.unwrap_or_default() {
            SimKind::Builtin => {
                let coppelia_only = [
                    ("--sim-url", args.simulator.sim_url.is_some()),
                    ("--sim-timeout", args.simulator.sim_timeout.is_some()),
                ];
                if let Some((flag, _)) = coppelia_only.iter().find(|(_, given)| *given) {
                    return Err(bad_input(format!(
                        "{flag} concerns CoppeliaSim (--sim coppelia); the built-in simulator \
                         has no such setting"
                    )));
                }
                let scene = |spec: &Option<String>, default: &str| {
                    spec.clone().unwrap_or_else(|| default.to_owned())
                };
                let cw = square_scene(
                    "--scene-cw",
                    &scene(&args.scene_cw, "square-cw"),
                    Turn::Cw,
                    drive,
                )?;
                let ccw = square_scene(
                    "--scene-ccw",
                    &scene(&args.scene_ccw, "square-ccw"),
                    Turn::Ccw,
                    drive,
                )?;
                let first_seed = args.seed.map_or(cw.seed, |s| s.0);
                let truth = cw.truth.as_ref().map(TrueGeometry::of);
                (cw.source, ccw.source, first_seed, truth)
            }
            SimKind::Coppelia => {
                let builtin_only = [
                    ("--scene-cw", args.scene_cw.is_some()),
                    ("--scene-ccw", args.scene_ccw.is_some()),
                    ("--seed", args.seed.is_some()),
                ];
                if let Some((flag, _)) = builtin_only.iter().find(|(_, given)| *given) {
                    return Err(bad_input(format!(
                        "{flag} concerns the built-in simulator; with --sim coppelia the robot, \
                         its start and its arena are the scene CoppeliaSim has loaded"
                    )));
                }
                let options = args.simulator.backend_options();
                // CoppeliaSim's arena is not known here: its squares are not checked. Each
                // lap drives odolab's square program with the default rests.
                let square = |turn: Turn| {
                    Source::Coppelia(BackendOptions {
                        program: Some(drive.program(turn, DEFAULT_PAUSE)),
                        ..options.clone()
                    })
                };
                (square(Turn::Cw), square(Turn::Ccw), 0, None)
            }
        };
        let outputs = args.rerun.outputs(OutputOptions::default(), DEFAULT_SAVE);
        Ok(Settings {
            cw,
            ccw,
            drive,
            runs: args.runs.unwrap_or(DEFAULT_RUNS),
            first_seed,
            truth,
            geometry: GeometryChoice::resolve(&args.geometry)?,
            out: args
                .out
                .clone()
                .unwrap_or_else(|| PathBuf::from(DEFAULT_OUT)),
            summary: args.summary.clone(),
            outputs,
        })
    }

    /// The true robot, where it is known (the built-in simulator's `[truth]`).
    pub fn truth(&self) -> Option<TrueGeometry> {
        self.truth
    }

    /// Runs the experiment: before, correction, after; `read` is the geometry the simulator
    /// reports.
    pub fn run(&self, read: &Geometry, stop: Arc<AtomicBool>) -> anyhow::Result<Calibration> {
        let wheels = self.geometry.apply(read);
        run_calibration(
            &mut SourceLaps {
                cw: self.cw.clone(),
                ccw: self.ccw.clone(),
                first_seed: self.first_seed,
                stop,
            },
            self.drive.side,
            self.runs,
            wheels,
        )
    }

    /// The geometry the simulator reports (CoppeliaSim: read over one connection), and what
    /// the laps run on, for the first line.
    pub fn read_geometry(&self, stop: Arc<AtomicBool>) -> anyhow::Result<(Geometry, String)> {
        Ok(match &self.cw {
            Source::Builtin { .. } => {
                let cw = source::open(&self.cw, stop.clone())?;
                let ccw = source::open(&self.ccw, stop)?;
                (
                    cw.geometry(),
                    format!(
                        "the built-in simulator (scenes `{}` and `{}`)",
                        cw.name(),
                        ccw.name()
                    ),
                )
            }
            Source::Coppelia(options) => {
                // Read with the scene's own program: no square is driven yet.
                let options = BackendOptions {
                    program: None,
                    ..options.clone()
                };
                let url = options.url.clone();
                let sim = source::open(&Source::Coppelia(options), stop)?;
                (
                    sim.geometry(),
                    format!("CoppeliaSim at {url} (odolab's square program)"),
                )
            }
        })
    }
}

/// `odolab calibrate`; returns the exit code.
pub fn calibrate(args: &CalibrateArgs) -> anyhow::Result<u8> {
    let settings = Settings::resolve(args)?;
    // Ctrl-C ends a CoppeliaSim lap between two steps; the lap stops the simulation.
    let stop = crate::run::install_ctrl_c()?;
    let (read, source) = settings.read_geometry(stop.clone())?;
    let outputs = outputs::open(
        &settings.outputs,
        crate::viz::paths::CALIBRATION_APP_ID,
        "odolab · calibration (UMBmark)",
    )?;
    crate::outln!(
        "odolab {} — UMBmark calibration on {source}: {} laps each of a {} m square, clockwise \
         and counter-clockwise, legs at {} rad/s, turns at {} rad/s",
        env!("CARGO_PKG_VERSION"),
        settings.runs,
        settings.drive.side,
        settings.drive.speed,
        settings.drive.turn_speed
    );
    crate::outln!("odometry geometry: {}", settings.geometry.describe(&read));
    let c = match settings.run(&read, stop.clone()) {
        Err(_) if stop.load(std::sync::atomic::Ordering::SeqCst) => {
            eprintln!("odolab: interrupted; the calibration was not finished, nothing written");
            return Ok(crate::error::EXIT_INTERRUPTED);
        }
        other => other?,
    };
    let report = CalibrationReport::new(&c, &settings);
    crate::outln!("\n{}", terminal_report(&report));
    let toml = GeometryFile::to_toml(
        &c.corrected,
        Some(&c.fitted_noise),
        &format!(
            "Odometry geometry from `odolab calibrate` (UMBmark, {} laps of each {} m square):\n\
             E_d = {:.6}, E_b = {:.6}; E_max,syst {:.4} m before, {:.4} m after.\n\
             Use it with `odolab run --geometry FILE`.",
            settings.runs,
            settings.drive.side,
            report.e_d,
            report.e_b,
            report.e_max_syst_before_m,
            report.e_max_syst_after_m
        ),
    );
    std::fs::write(&settings.out, toml).map_err(|e| {
        bad_input(format!(
            "--out {}: cannot write it ({e})",
            settings.out.display()
        ))
    })?;
    crate::outln!(
        "wrote the corrected geometry to {}; use it with `odolab run --geometry {}`",
        settings.out.display(),
        settings.out.display()
    );
    if let Some(path) = &settings.summary {
        let json = serde_json::to_string_pretty(&report)?;
        std::fs::write(path, json + "\n")
            .map_err(|e| anyhow::anyhow!("cannot write the summary to {}: {e}", path.display()))?;
        crate::outln!("summary written to {}", path.display());
    }
    for notice in &outputs.notices {
        crate::outln!("{notice}");
    }
    let streams = outputs
        .live
        .iter()
        .chain(outputs.file.as_ref().map(|(rec, _)| rec));
    for rec in streams {
        super::lesson::log_lesson(rec, &c, &report)?;
    }
    if let Some(live) = &outputs.live {
        live.flush_blocking()?;
    }
    if let Some((rec, path)) = outputs.file {
        rec.flush_blocking()?;
        drop(rec);
        crate::outln!(
            "saved the lesson to {}; open it with `rerun {}` (Rerun viewer {RERUN_VERSION}: \
             `{VIEWER_INSTALL}`)",
            path.display(),
            path.display()
        );
    }
    Ok(0)
}

/// The table the terminal shows.
pub fn terminal_report(r: &CalibrationReport) -> String {
    let (b, a) = (&r.before.umbmark, &r.after.umbmark);
    let pt = |p: [f64; 2]| format!("({:+.4}, {:+.4}) m", p[0], p[1]);
    let geom = |g: (f64, f64, f64)| format!("{:.6} / {:.6} / {:.6}", g.0, g.1, g.2);
    let g0 = &r.geometry_before;
    let truth = match (&r.truth, &r.corrected_vs_truth_rel) {
        (Some(t), Some(rel)) => format!(
            "\n  scene's [truth]              {}\n  corrected vs truth           {:+.3} % / \
             {:+.3} % / {:+.3} %",
            geom((
                t.wheel_radius_left_m,
                t.wheel_radius_right_m,
                t.half_track_m
            )),
            100.0 * rel[0],
            100.0 * rel[1],
            100.0 * rel[2]
        ),
        _ => String::new(),
    };
    let (e_before, e_after) = (
        format!("{:.4} m", b.e_max_syst_m),
        format!("{:.4} m", a.e_max_syst_m),
    );
    format!(
        "UMBmark                          before                 after\n\
         \x20 c.g. of CW returns (x, y)      {:<22} {}\n\
         \x20 c.g. of CCW returns (x, y)     {:<22} {}\n\
         \x20 E_max,syst                     {:<22} {}   ({:.1}x smaller)\n\
         \x20 alpha (turn error), beta (leg curve): {:+.4} deg, {:+.4} deg\n\
         \x20 E_d (D_R/D_L) = {:.6}, E_b (wheelbase factor) = {:.6}\n\
         geometry                       R_l / R_r / L_half [m]\n\
         \x20 used before                  {}\n\
         \x20 corrected                    {}{truth}\n\
         error model: with k = {:e} m the corrected laps' NEES is {:.2}, GT within 3 sigma \
         {:.1} % of the steps; fitted k_l = k_r = {:.3e} m (NEES 2)",
        pt(b.cg_cw_m),
        pt(a.cg_cw_m),
        pt(b.cg_ccw_m),
        pt(a.cg_ccw_m),
        e_before,
        e_after,
        r.improvement_factor,
        r.alpha_deg,
        r.beta_deg,
        r.e_d,
        r.e_b,
        geom((g0.wheel_radius_left, g0.wheel_radius_right, g0.half_track)),
        geom((
            r.wheel_radius_left_m,
            r.wheel_radius_right_m,
            r.half_track_m
        )),
        crate::uncertainty::DEFAULT_K,
        r.nees_after_default_k,
        100.0 * r.fraction_within_3sigma_after_default_k,
        r.noise_k_fitted_m,
    )
}
