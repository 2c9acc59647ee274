//! The settings of a run, resolved once: flags over an optional `--config FILE.toml` (the same
//! keys, deserialized into the same [`RunArgs`]) over the documented defaults. Everything a run
//! decides from its settings is decided here — the source and what only it needs, the default
//! `--save`, the pacing — so `run` only wires.

mod file;
pub mod flags;
pub mod geometry;
pub mod values;

use crate::config::flags::RunArgs;
use crate::coppelia::backend::{BackendOptions, ObjectPaths};
use crate::error::bad_input;
pub use crate::frames::ExperimentParams;
use crate::odometry::{InputMode, Integrator};
use crate::pipeline::Pacing;
use crate::source::Source;
use crate::viz::outputs::OutputOptions;
use geometry::GeometryChoice;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use values::Tab;

pub const DEFAULT_ROT_DEG: f64 = 90.0;
pub const DEFAULT_TX: f64 = 2.0;
pub const DEFAULT_TY: f64 = 3.0;
pub const DEFAULT_DURATION_S: f64 = 60.0;

/// Where `run` saves when no output is chosen.
pub const DEFAULT_SAVE: &str = "odolab.rrd";

/// Which simulator a run uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum SimKind {
    /// The embedded P3DX simulator (no install needed).
    #[default]
    Builtin,
    /// CoppeliaSim (or `odolab serve-sim`) over the ZMQ Remote API.
    Coppelia,
}

/// A fully resolved `run`.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSettings {
    pub source: Source,
    pub integrator: Integrator,
    pub input: InputMode,
    /// The odometry geometry chosen over the simulator's (none: the simulator's).
    pub geometry: GeometryChoice,
    pub experiment: ExperimentParams,
    /// Simulated seconds to run.
    pub duration: f64,
    pub pacing: Pacing,
    /// Where the recording goes (a file by default when nothing else is chosen).
    pub outputs: OutputOptions,
    /// Also write the summary as JSON here.
    pub summary: Option<PathBuf>,
    /// Also export TUM files and steps.csv into this directory.
    pub export: Option<PathBuf>,
    /// Also run every integrator × input side by side (`--compare`).
    pub compare: bool,
    /// With `--web`, keep serving after the run until Ctrl-C.
    pub linger: bool,
}

/// The flags with a `--config` file's settings merged in (flags win), and no `--config` left:
/// for callers that complete the settings themselves before [`RunSettings::resolve`] (replay).
pub fn with_config_file(flags: &RunArgs) -> anyhow::Result<RunArgs> {
    let mut args = match &flags.config {
        Some(path) => file::merged(path, flags)?,
        None => flags.clone(),
    };
    args.config = None;
    Ok(args)
}

impl RunSettings {
    /// Flags over file over defaults; every combination that makes no sense is refused here.
    pub fn resolve(flags: &RunArgs) -> anyhow::Result<RunSettings> {
        let args = match &flags.config {
            Some(path) => file::merged(path, flags)?,
            None => flags.clone(),
        };
        let outputs = outputs(&args);
        if outputs.tab == Tab::COMPARE.0 && !args.compare {
            return Err(bad_input(format!(
                "--tab {}: the Compare tab is there with --compare only; accepted without it: \
                 1 to {}",
                Tab::COMPARE.0 + 1,
                Tab::COMPARE.0
            )));
        }
        let pacing = if args.fast {
            Pacing::Fast
        } else if outputs.has_live_sink() || args.speed.is_some() {
            Pacing::RealTime {
                speed: args.speed.map_or(1.0, |s| s.0),
            }
        } else {
            Pacing::Fast
        };
        Ok(RunSettings {
            source: source(&args)?,
            integrator: args.integrator.unwrap_or_default(),
            input: args.input.unwrap_or_default(),
            geometry: match &flags.config {
                Some(path) => {
                    GeometryChoice::resolve(&args.geometry)?.from_config_file(&flags.geometry, path)
                }
                None => GeometryChoice::resolve(&args.geometry)?,
            },
            experiment: ExperimentParams {
                rot_deg: args.rot_deg.map_or(DEFAULT_ROT_DEG, |v| v.0),
                tx: args.tx.map_or(DEFAULT_TX, |v| v.0),
                ty: args.ty.map_or(DEFAULT_TY, |v| v.0),
            },
            duration: args.duration.map_or(DEFAULT_DURATION_S, |v| v.0),
            pacing,
            outputs,
            summary: args.summary,
            export: args.export,
            compare: args.compare,
            linger: !args.output.no_linger,
        })
    }
}

fn outputs(args: &RunArgs) -> OutputOptions {
    let mut outputs = args.output.options(0, DEFAULT_SAVE);
    if let Some(n) = args.file_chunk_steps {
        outputs.file_chunk_steps = n as usize;
    }
    outputs
}

/// The source, with only the settings that concern it; a setting of the other one is an error
/// rather than silently ignored.
fn source(args: &RunArgs) -> anyhow::Result<Source> {
    let coppelia_only = [
        ("--sim-url", args.simulator.sim_url.is_some()),
        ("--sim-timeout", args.simulator.sim_timeout.is_some()),
        ("--no-stepping", args.no_stepping),
        ("--sim-queue-window", args.sim_queue_window.is_some()),
        ("--base-path", args.base_path.is_some()),
        ("--left-motor-path", args.left_motor_path.is_some()),
        ("--right-motor-path", args.right_motor_path.is_some()),
        ("--right-wheel-path", args.right_wheel_path.is_some()),
    ];
    let builtin_only = [
        ("--scene", args.scene.is_some()),
        ("--seed", args.seed.is_some()),
    ];
    let first_given =
        |list: &[(&'static str, bool)]| list.iter().find(|(_, given)| *given).map(|(n, _)| *n);
    match args.simulator.sim.unwrap_or_default() {
        SimKind::Builtin => {
            if args.drive.is_some() {
                return Err(bad_input(
                    "--drive commands a CoppeliaSim robot (--sim coppelia); the built-in \
                     simulator drives with its scene's program: choose one with --scene",
                ));
            }
            if let Some(flag) = first_given(&coppelia_only) {
                return Err(bad_input(format!(
                    "{flag} concerns CoppeliaSim (--sim coppelia); the built-in simulator \
                     (the default source) has no such setting"
                )));
            }
            Ok(Source::Builtin {
                scene: args
                    .scene
                    .clone()
                    .unwrap_or_else(|| crate::sim::DEFAULT_SCENE.to_owned()),
                seed: args.seed.map(|s| s.0),
                drive: None,
            })
        }
        SimKind::Coppelia => {
            if let Some(flag) = first_given(&builtin_only) {
                return Err(bad_input(format!(
                    "{flag} concerns the built-in simulator; with --sim coppelia the scene is \
                     the one CoppeliaSim has loaded (for `odolab serve-sim`, give it there)"
                )));
            }
            if args.no_stepping && args.sim_queue_window.is_some() {
                // The window is what the add-on serves before each step odolab asks for;
                // running freely, odolab asks for none, and a window set for the run would
                // only slow every pass of CoppeliaSim (and every other client) down.
                return Err(bad_input(
                    "--sim-queue-window sets the request window CoppeliaSim serves before each \
                     step odolab asks for; with --no-stepping the simulation runs freely and \
                     odolab asks for none: accepted: one of the two",
                ));
            }
            Ok(Source::Coppelia(BackendOptions {
                stepping: !args.no_stepping,
                queue_window: args.sim_queue_window.map(|w| w.0),
                drive: args.drive,
                program: None,
                paths: ObjectPaths {
                    base: args.base_path.clone(),
                    left_motor: args.left_motor_path.clone(),
                    right_motor: args.right_motor_path.clone(),
                    right_wheel: args.right_wheel_path.clone(),
                },
                ..args.simulator.backend_options()
            }))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::values::{Finite, Speed};
    use std::io::Write;
    use std::time::Duration;

    fn file(text: &str) -> tempfile::NamedTempFile {
        let mut f = tempfile::Builder::new().suffix(".toml").tempfile().unwrap();
        f.write_all(text.as_bytes()).unwrap();
        f
    }

    fn with_file(text: &str) -> (tempfile::NamedTempFile, RunArgs) {
        let f = file(text);
        let args = RunArgs {
            config: Some(f.path().to_path_buf()),
            ..Default::default()
        };
        (f, args)
    }

    #[test]
    fn a_geometry_value_from_the_config_file_names_the_file_not_the_flag() {
        let (f, mut args) =
            with_file("wheel-radius-left = 0.09\nnoise_k = 0.002\nhalf-track = 0.3\n");
        args.geometry.half_track = Some(values::Metres(0.2));
        let s = RunSettings::resolve(&args).unwrap();
        let read = crate::sim::Geometry {
            wheel_radius: 0.0975,
            half_track: 0.1655,
            dt: 0.05,
        };
        let shown = f.path().display();
        assert_eq!(
            s.geometry.describe(&read),
            format!(
                "R_l = 0.09 m (wheel-radius-left in --config {shown}), R_r = 0.0975 m (read \
                 from the simulator), L_half = 0.2 m (--half-track)"
            )
        );
        assert_eq!(
            s.geometry.describe_noise(),
            format!(
                "k_l = 2e-3 m (noise-k in --config {shown}), k_r = 2e-3 m (noise-k in --config \
                 {shown})"
            )
        );
    }

    #[test]
    fn defaults_are_the_reference_experiment() {
        let s = RunSettings::resolve(&RunArgs::default()).unwrap();
        assert_eq!(
            s.experiment,
            ExperimentParams {
                rot_deg: 90.0,
                tx: 2.0,
                ty: 3.0
            }
        );
        assert_eq!(s.integrator, Integrator::Euler);
        assert_eq!(
            s.source,
            Source::Builtin {
                scene: "arena".into(),
                seed: None,
                drive: None,
            }
        );
        assert_eq!(s.duration, 60.0);
        // Nothing chosen: a file, written as fast as possible.
        assert_eq!(s.outputs.save, Some(PathBuf::from(DEFAULT_SAVE)));
        assert_eq!(s.pacing, Pacing::Fast);
    }

    #[test]
    fn flags_override_the_file_which_overrides_defaults() {
        let (_f, mut args) =
            with_file("rot_deg = 45\ntx = -1.5\nintegrator = \"rk2\"\nduration = 10\nweb = true\n");
        args.tx = Some(Finite(0.5));
        let s = RunSettings::resolve(&args).unwrap();
        assert_eq!(s.experiment.rot_deg, 45.0);
        assert_eq!(s.experiment.tx, 0.5);
        assert_eq!(s.experiment.ty, 3.0);
        assert_eq!(s.integrator, Integrator::Rk2);
        assert_eq!(s.duration, 10.0);
        // A live output from the file: paced, and no default file.
        assert!(s.outputs.web);
        assert_eq!(s.outputs.save, None);
        assert_eq!(s.pacing, Pacing::RealTime { speed: 1.0 });
    }

    #[test]
    fn geometry_keys_in_the_config_file_and_flags_over_them() {
        let (_f, mut args) = with_file("half_track = 0.17\nwheel-radius = 0.1\n");
        args.geometry.wheel_radius_left = Some(crate::config::values::Metres(0.09));
        let s = RunSettings::resolve(&args).unwrap();
        let read = crate::sim::Geometry {
            wheel_radius: 0.0975,
            half_track: 0.1655,
            dt: 0.05,
        };
        let used = s.geometry.apply(&read);
        assert_eq!(
            (
                used.wheel_radius_left,
                used.wheel_radius_right,
                used.half_track
            ),
            (0.09, 0.1, 0.17)
        );
        // Nothing given: the simulator's.
        let s = RunSettings::resolve(&RunArgs::default()).unwrap();
        assert!(s.geometry.is_simulator());
    }

    #[test]
    fn the_pacing_is_decided_with_the_settings() {
        let args = RunArgs {
            speed: Some(Speed(4.0)),
            ..Default::default()
        };
        assert_eq!(
            RunSettings::resolve(&args).unwrap().pacing,
            Pacing::RealTime { speed: 4.0 }
        );
        let args = RunArgs {
            output: crate::config::flags::OutputArgs {
                web: true,
                ..Default::default()
            },
            fast: true,
            ..Default::default()
        };
        assert_eq!(RunSettings::resolve(&args).unwrap().pacing, Pacing::Fast);
    }

    #[test]
    fn settings_of_the_other_source_are_refused() {
        for (text, needle) in [
            ("drive = \"circle\"\n", "--drive"),
            ("sim-url = \"tcp://127.0.0.1:1\"\n", "--sim-url"),
            ("no-stepping = true\n", "--no-stepping"),
            ("sim = \"coppelia\"\nscene = \"circle\"\n", "--scene"),
            ("sim = \"coppelia\"\nseed = 3\n", "--seed"),
        ] {
            let (_f, args) = with_file(text);
            let err = RunSettings::resolve(&args).unwrap_err();
            let msg = format!("{err:#}");
            assert!(msg.contains(needle), "{text:?} → {msg}");
            assert_eq!(crate::error::exit_code_of(&err), 2);
        }
        let (_f, args) = with_file("sim = \"coppelia\"\ndrive = \"square\"\nsim-timeout = 2\n");
        let s = RunSettings::resolve(&args).unwrap();
        let Source::Coppelia(opts) = s.source else {
            panic!("coppelia")
        };
        assert_eq!(opts.drive, Some(crate::sim::drive::DriveProgram::Square));
        assert_eq!(opts.timeout, Duration::from_secs(2));
    }

    #[test]
    fn the_flags_run_shares_with_calibrate_are_config_keys_as_the_others() {
        let (_f, mut args) = with_file(
            "sim = \"coppelia\"\nsim_url = \"tcp://127.0.0.1:5\"\nsim-timeout = 2.5\n\
             save = \"from-file.rrd\"\nconnect = \"rerun+http://127.0.0.1:1/proxy\"\n",
        );
        args.output.rerun.save = Some(PathBuf::from("flag.rrd"));
        let s = RunSettings::resolve(&args).unwrap();
        let Source::Coppelia(opts) = &s.source else {
            panic!("coppelia")
        };
        assert_eq!(opts.url, "tcp://127.0.0.1:5");
        assert_eq!(opts.timeout, Duration::from_secs_f64(2.5));
        // The flag over the file; the file's where no flag is given.
        assert_eq!(s.outputs.save, Some(PathBuf::from("flag.rrd")));
        assert_eq!(
            s.outputs.connect.as_deref(),
            Some("rerun+http://127.0.0.1:1/proxy")
        );
        // A bad value is named by its key; an unknown key gets the keys in --help's order.
        for (text, needle) in [
            (
                "sim-timeout = \"soon\"\n",
                "key `sim-timeout`: string \"soon\" is not accepted",
            ),
            ("spawn = 3\n", "key `spawn`: integer `3` is not accepted"),
            ("sim = \"gazebo\"\n", "key `sim`: `gazebo` is not accepted"),
            ("simulator = 1\n", "unknown key `simulator`"),
            ("rerun = 1\n", "unknown key `rerun`"),
        ] {
            let (_f, args) = with_file(text);
            let err = RunSettings::resolve(&args).unwrap_err();
            let msg = format!("{err:#}");
            assert!(msg.contains(needle), "{text:?} → {msg}");
            assert_eq!(crate::error::exit_code_of(&err), 2);
        }
        let (_f, args) = with_file("simulator = 1\n");
        let msg = format!("{:#}", RunSettings::resolve(&args).unwrap_err());
        assert!(
            msg.contains("summary, compare, export, save, spawn, connect, web,")
                && msg.contains("file-chunk-steps, sim, sim-url, sim-timeout, no-stepping,"),
            "{msg}"
        );
    }
}
