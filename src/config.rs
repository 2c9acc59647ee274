//! The experiment configuration: flags, an optional `--config FILE.toml` with the same keys, and
//! the documented defaults — merged in that order of precedence and validated once.

use crate::cli::{self, RunArgs};
use crate::coppelia::backend::{BackendOptions, DriveProgram, ObjectPaths};
use crate::error::bad_input;
use crate::odometry::{InputMode, Integrator};
use crate::viz::outputs::OutputOptions;
use serde::Deserialize;
use std::net::IpAddr;
use std::path::{Path, PathBuf};

pub const DEFAULT_ROT_DEG: f64 = 90.0;
pub const DEFAULT_TX: f64 = 2.0;
pub const DEFAULT_TY: f64 = 3.0;
pub const DEFAULT_DURATION_S: f64 = 60.0;

/// Which simulator a run uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum SimKind {
    /// The embedded P3DX simulator (no install needed).
    #[default]
    Builtin,
    /// CoppeliaSim (or `odolab serve-sim`) over the ZMQ Remote API.
    Coppelia,
}

/// A fully resolved `run` configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct RunConfig {
    pub scene: String,
    pub duration: f64,
    pub integrator: Integrator,
    pub input: InputMode,
    pub rot_deg: f64,
    pub tx: f64,
    pub ty: f64,
    pub seed: Option<u64>,
    pub summary: Option<PathBuf>,
    pub outputs: OutputOptions,
    /// `--speed`, if given.
    pub speed: Option<f64>,
    pub fast: bool,
    pub linger: bool,
    pub sim: SimKind,
    /// How to reach and drive CoppeliaSim (`--sim coppelia`).
    pub coppelia: BackendOptions,
}

/// The keys a config file may hold (the flags' names, with `-` or `_`).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct FileConfig {
    scene: Option<String>,
    duration: Option<f64>,
    integrator: Option<Integrator>,
    input: Option<InputMode>,
    rot_deg: Option<f64>,
    tx: Option<f64>,
    ty: Option<f64>,
    seed: Option<u64>,
    summary: Option<PathBuf>,
    save: Option<PathBuf>,
    spawn: Option<bool>,
    connect: Option<String>,
    web: Option<bool>,
    bind: Option<IpAddr>,
    web_port: Option<u16>,
    grpc_port: Option<u16>,
    no_linger: Option<bool>,
    speed: Option<f64>,
    fast: Option<bool>,
    sim: Option<SimKind>,
    sim_url: Option<String>,
    sim_timeout: Option<f64>,
    no_stepping: Option<bool>,
    drive: Option<DriveProgram>,
    base_path: Option<String>,
    left_motor_path: Option<String>,
    right_motor_path: Option<String>,
    right_wheel_path: Option<String>,
}

impl RunConfig {
    /// Flags over file over defaults.
    pub fn resolve(args: &RunArgs) -> anyhow::Result<RunConfig> {
        let file = match &args.config {
            Some(path) => load_file(path)?,
            None => FileConfig::default(),
        };
        let cfg = RunConfig {
            scene: args
                .scene
                .clone()
                .or(file.scene)
                .unwrap_or_else(|| crate::sim::builtin::scene::DEFAULT_SCENE.to_string()),
            duration: args
                .duration
                .or(file.duration)
                .unwrap_or(DEFAULT_DURATION_S),
            integrator: args.integrator.or(file.integrator).unwrap_or_default(),
            input: args.input.or(file.input).unwrap_or_default(),
            rot_deg: args.rot_deg.or(file.rot_deg).unwrap_or(DEFAULT_ROT_DEG),
            tx: args.tx.or(file.tx).unwrap_or(DEFAULT_TX),
            ty: args.ty.or(file.ty).unwrap_or(DEFAULT_TY),
            seed: args.seed.or(file.seed),
            summary: args.summary.clone().or(file.summary),
            outputs: {
                let defaults = OutputOptions::default();
                OutputOptions {
                    save: args.save.clone().or(file.save),
                    spawn: args.spawn || file.spawn.unwrap_or(false),
                    connect: args.connect.clone().or(file.connect),
                    web: args.web || file.web.unwrap_or(false),
                    bind: args.bind.or(file.bind).unwrap_or(defaults.bind),
                    web_port: args.web_port.or(file.web_port).unwrap_or(defaults.web_port),
                    grpc_port: args
                        .grpc_port
                        .or(file.grpc_port)
                        .unwrap_or(defaults.grpc_port),
                    viewer_port: defaults.viewer_port,
                    file_chunk_steps: args
                        .file_chunk_steps
                        .map_or(defaults.file_chunk_steps, |n| n as usize),
                }
            },
            speed: args.speed.or(file.speed),
            fast: args.fast || file.fast.unwrap_or(false),
            linger: !(args.no_linger || file.no_linger.unwrap_or(false)),
            sim: args.sim.or(file.sim).unwrap_or_default(),
            coppelia: BackendOptions {
                url: args
                    .sim_url
                    .clone()
                    .or(file.sim_url)
                    .unwrap_or_else(|| crate::coppelia::DEFAULT_URL.to_owned()),
                timeout: std::time::Duration::from_secs_f64(
                    args.sim_timeout
                        .or(file.sim_timeout)
                        .unwrap_or(crate::coppelia::backend::DEFAULT_TIMEOUT_S),
                ),
                stepping: !(args.no_stepping || file.no_stepping.unwrap_or(false)),
                queue_window: args.sim_queue_window,
                drive: args.drive.or(file.drive),
                paths: ObjectPaths {
                    base: args.base_path.clone().or(file.base_path),
                    left_motor: args.left_motor_path.clone().or(file.left_motor_path),
                    right_motor: args.right_motor_path.clone().or(file.right_motor_path),
                    right_wheel: args.right_wheel_path.clone().or(file.right_wheel_path),
                },
            },
        };
        Ok(cfg)
    }
}

fn load_file(path: &Path) -> anyhow::Result<FileConfig> {
    let shown = path.display();
    let text = std::fs::read_to_string(path)
        .map_err(|e| bad_input(format!("config {shown}: cannot read it ({e})")))?;
    let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        bad_input(format!("config {shown}: {}", one_line(e.message())))
    })?;
    // Accept `rot_deg` as well as the flag spelling `rot-deg`.
    let normalized: toml::Table = table
        .into_iter()
        .map(|(k, v)| (k.replace('_', "-"), v))
        .collect();
    let file: FileConfig = serde_path_to_error::deserialize(normalized).map_err(|e| {
        let key = e.path().to_string();
        bad_input(format!(
            "config {shown}: key `{key}`: {}",
            one_line(&e.into_inner().to_string())
        ))
    })?;
    // The same rules as the flags': one definition of what each key accepts.
    type Rule = fn(&str) -> Result<f64, String>;
    let numbers: [(&str, Option<f64>, Rule); 6] = [
        ("rot-deg", file.rot_deg, cli::finite),
        ("tx", file.tx, cli::finite),
        ("ty", file.ty, cli::finite),
        ("speed", file.speed, cli::positive_factor),
        ("duration", file.duration, cli::positive_seconds),
        ("sim-timeout", file.sim_timeout, cli::timeout_seconds),
    ];
    for (key, value, rule) in numbers {
        if let Some(v) = value {
            rule(&format!("{v:?}"))
                .map_err(|e| bad_input(format!("config {shown}: key `{key}`: {e}")))?;
        }
    }
    if let Some(url) = &file.sim_url {
        cli::sim_url(url).map_err(|e| bad_input(format!("config {shown}: key `sim-url`: {e}")))?;
    }
    Ok(file)
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn file(text: &str) -> tempfile::NamedTempFile {
        let mut f = tempfile::Builder::new().suffix(".toml").tempfile().unwrap();
        f.write_all(text.as_bytes()).unwrap();
        f
    }

    #[test]
    fn defaults_are_the_reference_experiment() {
        let cfg = RunConfig::resolve(&RunArgs::default()).unwrap();
        assert_eq!((cfg.rot_deg, cfg.tx, cfg.ty), (90.0, 2.0, 3.0));
        assert_eq!(cfg.integrator, Integrator::Euler);
        assert_eq!(cfg.scene, "arena");
        assert_eq!(cfg.duration, 60.0);
    }

    #[test]
    fn flags_override_the_file_which_overrides_defaults() {
        let f = file("rot_deg = 45\ntx = -1.5\nintegrator = \"rk2\"\nduration = 10\n");
        let args = RunArgs {
            config: Some(f.path().to_path_buf()),
            tx: Some(0.5),
            ..Default::default()
        };
        let cfg = RunConfig::resolve(&args).unwrap();
        assert_eq!(cfg.rot_deg, 45.0);
        assert_eq!(cfg.tx, 0.5);
        assert_eq!(cfg.ty, 3.0);
        assert_eq!(cfg.integrator, Integrator::Rk2);
        assert_eq!(cfg.duration, 10.0);
    }

    #[test]
    fn bad_files_name_the_key() {
        for (text, needle) in [
            ("rot-deg = nan\n", "`rot-deg`"),
            ("duration = -3\n", "`duration`"),
            ("integrator = \"rk4\"\n", "`integrator`"),
            ("tx = \"two\"\n", "`tx`"),
            ("speling = 1\n", "speling"),
            ("tx = = 1\n", "config"),
        ] {
            let f = file(text);
            let args = RunArgs {
                config: Some(f.path().to_path_buf()),
                ..Default::default()
            };
            let err = RunConfig::resolve(&args).unwrap_err();
            let msg = format!("{err:#}");
            assert!(
                msg.contains(needle) && !msg.contains('\n'),
                "{text:?} → {msg}"
            );
            assert_eq!(crate::error::exit_code_of(&err), 2);
        }
    }
}
