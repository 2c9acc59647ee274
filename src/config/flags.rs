//! `run`'s settings as the user gives them: the flags, and the same keys in a `--config` TOML
//! file ([`RunArgs`] is what the file deserializes into: same keys, same value types from
//! [`super::values`]). Each setting is defined once, here; `cli` flattens these into the
//! commands, `config` resolves them (defaults, precedence, checks).

use super::SimKind;
use super::values::{
    Checked, Finite, HistorySize, Metres, NoiseK, QueueWindow, Seconds, Seed, SimUrl, Speed, Tab,
    Timeout, value_enum,
};
use crate::coppelia::backend::{BackendOptions, DEFAULT_TIMEOUT_S};
use crate::odometry::{InputMode, Integrator};
use crate::sim::drive::DriveProgram;
use crate::viz::outputs::OutputOptions;
use clap::Args;
use serde::{Deserialize, Serialize};
use std::net::IpAddr;
use std::path::PathBuf;
use std::time::Duration;

/// Where `--connect` streams when no URL is given: a viewer started with plain `rerun`.
pub const DEFAULT_CONNECT_URL: &str = "rerun+http://127.0.0.1:9876/proxy";

#[derive(Debug, Clone, Default, Args, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields, rename_all = "kebab-case")]
pub struct RunArgs {
    /// Experiment settings from a TOML file with the same keys as these flags (`rot-deg = 45` or
    /// `rot_deg = 45`); flags given here override the file.
    #[arg(long, value_name = "FILE.toml")]
    #[serde(skip)]
    pub config: Option<PathBuf>,

    /// Scene for the built-in simulator: a .toml file or a built-in name (arena, square-cw,
    /// square-ccw, circle, figure8) [default: arena]
    #[arg(long, value_name = "SCENE")]
    pub scene: Option<String>,

    /// Simulated seconds to run [default: 60]
    #[arg(long, value_name = "SECONDS", value_parser = Seconds::parse, allow_negative_numbers = true)]
    pub duration: Option<Seconds>,

    /// How each step's motion is integrated [default: euler]
    #[arg(long, value_enum)]
    #[serde(deserialize_with = "value_enum")]
    pub integrator: Option<Integrator>,

    /// What odometry integrates: measured wheel velocity × Δt, or encoder (joint-angle)
    /// increments [default: velocity]
    #[arg(long, value_enum)]
    #[serde(deserialize_with = "value_enum")]
    pub input: Option<InputMode>,

    /// ROT_DEG: rotation of the experiments' R = Rz(ROT_DEG), degrees [default: 90]
    #[arg(long, value_name = "DEG", value_parser = Finite::parse, allow_negative_numbers = true)]
    pub rot_deg: Option<Finite>,

    /// TX: x of the experiments' translation T, metres [default: 2]
    #[arg(long, value_name = "METRES", value_parser = Finite::parse, allow_negative_numbers = true)]
    pub tx: Option<Finite>,

    /// TY: y of the experiments' translation T, metres [default: 3]
    #[arg(long, value_name = "METRES", value_parser = Finite::parse, allow_negative_numbers = true)]
    pub ty: Option<Finite>,

    /// Seed of the simulator's noise [default: the scene's `seed`]
    #[arg(long, value_name = "N", value_parser = Seed::parse, allow_negative_numbers = true)]
    pub seed: Option<Seed>,

    #[command(flatten)]
    #[serde(flatten)]
    pub geometry: GeometryArgs,

    /// Also write the summary as JSON to this file
    #[arg(long, value_name = "FILE.json")]
    pub summary: Option<PathBuf>,

    /// Also integrate the same measurements with every integrator and input (euler, rk2, exact
    /// × velocity, encoder) and show them side by side: in the summary, the JSON's `compare`,
    /// and a Compare tab
    #[arg(long)]
    #[serde(default)]
    pub compare: bool,

    /// Also write the trajectories as TUM files (gt.tum, odo.tum, e1.tum, e2.tum, e3.tum) and
    /// every step as steps.csv into this directory, as `odolab export` does
    #[arg(long, value_name = "DIR")]
    pub export: Option<PathBuf>,

    #[command(flatten)]
    #[serde(flatten)]
    pub output: OutputArgs,

    /// Pace: simulated seconds per wall-clock second with a live viewer (2 = twice real time)
    /// [default: 1]
    #[arg(long, value_name = "FACTOR", value_parser = Speed::parse, allow_negative_numbers = true, help_heading = "Pacing")]
    pub speed: Option<Speed>,

    /// Run as fast as possible even with a live viewer (without one, runs are always unpaced)
    #[arg(long, help_heading = "Pacing")]
    pub fast: bool,

    /// Benchmarks only: steps per file chunk (real time writes a chunk every 10 s = 200 steps)
    #[arg(long, hide = true, value_name = "STEPS", value_parser = clap::value_parser!(u64).range(1..))]
    pub file_chunk_steps: Option<u64>,

    #[command(flatten)]
    #[serde(flatten)]
    pub simulator: SimulatorArgs,

    /// Let CoppeliaSim run freely and poll its time instead of stepping it (--sim coppelia)
    /// [default: off: odolab steps the simulation]
    #[arg(long, help_heading = "Simulator")]
    pub no_stepping: bool,

    /// Set CoppeliaSim's request window before each step (sim.setThreadSwitchTiming, the
    /// add-on's 2 ms by default) to SECONDS for the run, restored to 0.002 at its end; the
    /// setting is global: other connected clients see it too (--sim coppelia, stepping)
    /// [default: leave it]
    #[arg(long, value_name = "SECONDS", value_parser = QueueWindow::parse, allow_negative_numbers = true, help_heading = "Simulator")]
    pub sim_queue_window: Option<QueueWindow>,

    /// Command the wheels each step with a built-in drive program (--sim coppelia)
    /// [default: the scene's own script drives]
    #[arg(long, value_enum, value_name = "PROGRAM", help_heading = "Simulator")]
    #[serde(deserialize_with = "value_enum")]
    pub drive: Option<DriveProgram>,

    /// CoppeliaSim object path of the robot base
    /// [default: /PioneerP3DX, then /Pioneer3DX, then Pioneer_p3dx]
    #[arg(long, value_name = "PATH", help_heading = "Simulator")]
    pub base_path: Option<String>,

    /// Object path of the left motor joint [default: BASE/leftMotor]
    #[arg(long, value_name = "PATH", help_heading = "Simulator")]
    pub left_motor_path: Option<String>,

    /// Object path of the right motor joint [default: BASE/rightMotor]
    #[arg(long, value_name = "PATH", help_heading = "Simulator")]
    pub right_motor_path: Option<String>,

    /// Object path of the right wheel's primitive cylinder, whose diameter gives R
    /// [default: RIGHT_MOTOR/rightWheel]
    #[arg(long, value_name = "PATH", help_heading = "Simulator")]
    pub right_wheel_path: Option<String>,
}

/// Where a command's Rerun recording goes: `run` and `calibrate` take the same flags (each
/// command says in its help what it records).
#[derive(Debug, Clone, Default, PartialEq, Args, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case")]
pub struct RerunArgs {
    /// Save the recording to this .rrd file; `rerun FILE.rrd` opens it on the five tabs
    /// [default when no other output is chosen: odolab.rrd]
    #[arg(
        long,
        value_name = "FILE.rrd",
        help_heading = "Rerun outputs (any combination)"
    )]
    pub save: Option<PathBuf>,

    /// Start the native Rerun viewer (`rerun` on PATH) and stream to it live
    #[arg(long, help_heading = "Rerun outputs (any combination)")]
    pub spawn: bool,

    /// Stream live to a running Rerun viewer [default URL: rerun+http://127.0.0.1:9876/proxy]
    #[arg(
        long,
        value_name = "URL",
        num_args = 0..=1,
        default_missing_value = DEFAULT_CONNECT_URL,
        help_heading = "Rerun outputs (any combination)"
    )]
    pub connect: Option<String>,
}

impl RerunArgs {
    /// The outputs these flags choose over `others` (the rest of a command's outputs), saving
    /// to `default_save` when no output at all is chosen.
    pub fn outputs(&self, others: OutputOptions, default_save: &str) -> OutputOptions {
        let mut outputs = OutputOptions {
            save: self.save.clone(),
            spawn: self.spawn,
            connect: self.connect.clone(),
            ..others
        };
        if !outputs.has_live_sink() && outputs.save.is_none() {
            outputs.save = Some(PathBuf::from(default_save));
        }
        outputs
    }
}

/// A command's Rerun outputs, the live web viewer with them: `run`, `replay`, `check` and
/// `watch` take the same flags (`check` and `watch` say some of them of what they record, and
/// name the address `--web-bind` there, their `--bind` being the twin's endpoint).
// In a `--config` file the keys are flat (`save`, `web`, …) and `RunArgs` flattens this struct:
// serde loses the keys of a flatten within a flatten (`deny_unknown_fields` of `RunArgs` then
// refuses `save`), so the file's form is the one-level [`OutputKeys`].
#[derive(Debug, Clone, Default, PartialEq, Args, Serialize, Deserialize)]
#[serde(from = "OutputKeys", into = "OutputKeys")]
pub struct OutputArgs {
    #[command(flatten)]
    pub rerun: RerunArgs,

    /// Serve the bundled web viewer and the live stream; open the printed URL in a browser
    #[arg(long, help_heading = "Rerun outputs (any combination)")]
    pub web: bool,

    /// Address --web listens on; a LAN address (or 0.0.0.0) lets a whole class connect
    /// [default: 127.0.0.1]
    #[arg(
        id = "web_bind",
        long = "bind",
        value_name = "ADDR",
        help_heading = "Rerun outputs (any combination)"
    )]
    pub web_bind: Option<IpAddr>,

    /// HTTP port of the --web viewer page [default: 9090]
    #[arg(
        long,
        value_name = "PORT",
        help_heading = "Rerun outputs (any combination)"
    )]
    pub web_port: Option<u16>,

    /// gRPC port of the --web live stream [default: 9877]
    #[arg(
        long,
        value_name = "PORT",
        help_heading = "Rerun outputs (any combination)"
    )]
    pub grpc_port: Option<u16>,

    /// History --web keeps for students who join late (or reload): e.g. 512MB, 2GB, unlimited
    /// [default: 512MB, about 5 h of lesson]
    #[arg(
        long,
        value_name = "SIZE",
        value_parser = HistorySize::parse,
        help_heading = "Rerun outputs (any combination)"
    )]
    pub web_history: Option<HistorySize>,

    /// The tab the viewer opens on (1 ODO vs GT, 2 Error, 3 Experiments, 4 Overlay, 5 Frames;
    /// 6 Compare with --compare) [default: 1]
    #[arg(
        long,
        value_name = "N",
        value_parser = Tab::parse,
        help_heading = "Rerun outputs (any combination)"
    )]
    pub tab: Option<Tab>,

    /// With --web: exit when the run ends instead of serving the viewer until Ctrl-C
    #[arg(long, help_heading = "Rerun outputs (any combination)")]
    pub no_linger: bool,
}

/// [`OutputArgs`] as a `--config` file gives them: one level of keys.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case")]
struct OutputKeys {
    save: Option<PathBuf>,
    spawn: bool,
    connect: Option<String>,
    web: bool,
    bind: Option<IpAddr>,
    web_port: Option<u16>,
    grpc_port: Option<u16>,
    web_history: Option<HistorySize>,
    tab: Option<Tab>,
    no_linger: bool,
}

impl From<OutputKeys> for OutputArgs {
    fn from(k: OutputKeys) -> Self {
        Self {
            rerun: RerunArgs {
                save: k.save,
                spawn: k.spawn,
                connect: k.connect,
            },
            web: k.web,
            web_bind: k.bind,
            web_port: k.web_port,
            grpc_port: k.grpc_port,
            web_history: k.web_history,
            tab: k.tab,
            no_linger: k.no_linger,
        }
    }
}

impl From<OutputArgs> for OutputKeys {
    fn from(a: OutputArgs) -> Self {
        Self {
            save: a.rerun.save,
            spawn: a.rerun.spawn,
            connect: a.rerun.connect,
            web: a.web,
            bind: a.web_bind,
            web_port: a.web_port,
            grpc_port: a.grpc_port,
            web_history: a.web_history,
            tab: a.tab,
            no_linger: a.no_linger,
        }
    }
}

impl OutputArgs {
    /// The outputs these flags choose, opening on `default_tab` (0-based) unless `--tab` says
    /// otherwise and saving to `default_save` when no output at all is chosen.
    pub fn options(&self, default_tab: usize, default_save: &str) -> OutputOptions {
        let defaults = OutputOptions::default();
        let others = OutputOptions {
            web: self.web,
            bind: self.web_bind.unwrap_or(defaults.bind),
            web_port: self.web_port.unwrap_or(defaults.web_port),
            grpc_port: self.grpc_port.unwrap_or(defaults.grpc_port),
            tab: self.tab.map_or(default_tab, |t| t.0),
            web_history: self.web_history.map_or(defaults.web_history, |h| h.limit()),
            ..defaults
        };
        self.rerun.outputs(others, default_save)
    }

    /// Whether the command serves the web viewer on after its end (until Ctrl-C).
    pub fn lingers(&self) -> bool {
        self.web && !self.no_linger
    }
}

/// Which simulator a command drives, and how CoppeliaSim is reached: `run` and `calibrate`
/// take the same flags.
#[derive(Debug, Clone, Default, PartialEq, Args, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case")]
pub struct SimulatorArgs {
    /// Simulator: the built-in P3DX simulator, or CoppeliaSim over its ZMQ Remote API
    /// [default: builtin]
    #[arg(long, value_enum, help_heading = "Simulator")]
    #[serde(deserialize_with = "value_enum")]
    pub sim: Option<SimKind>,

    /// CoppeliaSim's ZMQ Remote API endpoint (--sim coppelia)
    /// [default: tcp://127.0.0.1:23000]
    #[arg(long, value_name = "URL", value_parser = SimUrl::parse, help_heading = "Simulator")]
    pub sim_url: Option<SimUrl>,

    /// Seconds to wait for CoppeliaSim to answer, on connecting and on every call
    /// (--sim coppelia) [default: 5]
    #[arg(long, value_name = "SECONDS", value_parser = Timeout::parse, allow_negative_numbers = true, help_heading = "Simulator")]
    pub sim_timeout: Option<Timeout>,
}

impl SimulatorArgs {
    /// CoppeliaSim's endpoint and answer timeout as given (their defaults otherwise), every
    /// other backend option at its default.
    pub fn backend_options(&self) -> BackendOptions {
        BackendOptions {
            url: self
                .sim_url
                .clone()
                .map_or_else(|| crate::coppelia::DEFAULT_URL.to_owned(), |u| u.0),
            timeout: Duration::from_secs_f64(self.sim_timeout.map_or(DEFAULT_TIMEOUT_S, |t| t.0)),
            ..BackendOptions::default()
        }
    }
}

/// The geometry odometry uses when it should not be the one read from the simulator (a
/// calibrated robot's): shared by every subcommand that runs the estimator. Precedence, per
/// value: `--wheel-radius-left`/`-right`, then `--wheel-radius`, then `--geometry FILE`, then
/// what the simulator reports.
#[derive(Debug, Clone, Default, PartialEq, Args, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case")]
pub struct GeometryArgs {
    /// Odometry's radius of both wheels, metres [default: the radius read from the simulator]
    #[arg(long, value_name = "METRES", value_parser = Metres::parse, allow_negative_numbers = true, help_heading = "Odometry geometry")]
    pub wheel_radius: Option<Metres>,

    /// Odometry's left wheel radius, metres (over --wheel-radius)
    /// [default: the radius read from the simulator]
    #[arg(long, value_name = "METRES", value_parser = Metres::parse, allow_negative_numbers = true, help_heading = "Odometry geometry")]
    pub wheel_radius_left: Option<Metres>,

    /// Odometry's right wheel radius, metres (over --wheel-radius)
    /// [default: the radius read from the simulator]
    #[arg(long, value_name = "METRES", value_parser = Metres::parse, allow_negative_numbers = true, help_heading = "Odometry geometry")]
    pub wheel_radius_right: Option<Metres>,

    /// Odometry's half-track L_half (half the distance between the wheels), metres
    /// [default: the half-track read from the simulator]
    #[arg(long, value_name = "METRES", value_parser = Metres::parse, allow_negative_numbers = true, help_heading = "Odometry geometry")]
    pub half_track: Option<Metres>,

    /// Odometry geometry from a TOML file with the keys wheel_radius_left, wheel_radius_right,
    /// half_track, noise_k_left, noise_k_right (any of them; `odolab calibrate` writes one);
    /// the flags override it
    #[arg(long, value_name = "FILE.toml", help_heading = "Odometry geometry")]
    pub geometry: Option<PathBuf>,

    /// k_l = k_r of the covariance's per-wheel error model: the variance of a wheel's travel
    /// per metre travelled, metres [default: 1e-5]
    #[arg(long, value_name = "METRES", value_parser = NoiseK::parse, allow_negative_numbers = true, help_heading = "Odometry geometry")]
    pub noise_k: Option<NoiseK>,

    /// k_l of the error model (over --noise-k), metres [default: 1e-5]
    #[arg(long, value_name = "METRES", value_parser = NoiseK::parse, allow_negative_numbers = true, help_heading = "Odometry geometry")]
    pub noise_k_left: Option<NoiseK>,

    /// k_r of the error model (over --noise-k), metres [default: 1e-5]
    #[arg(long, value_name = "METRES", value_parser = NoiseK::parse, allow_negative_numbers = true, help_heading = "Odometry geometry")]
    pub noise_k_right: Option<NoiseK>,
}
