//! Command-line definitions (clap). Flags carry no clap defaults: a flag the user did not give
//! stays `None`, so a `--config` file can fill it; `config` applies the documented defaults.
//!
//! [`RunArgs`] is also what a `--config` file deserializes into (same keys, same value types
//! from `config::values`): each setting is defined once, here.

use crate::config::SimKind;
use crate::config::values::{
    Checked, Finite, QueueWindow, Seconds, Seed, SimUrl, Speed, Timeout, value_enum,
};
use crate::odometry::{InputMode, Integrator};
use crate::sim::drive::DriveProgram;
use clap::{Args, Parser, Subcommand};
use serde::{Deserialize, Serialize};
use std::net::IpAddr;
use std::path::PathBuf;

/// Where `--connect` streams when no URL is given: a viewer started with plain `rerun`.
pub const DEFAULT_CONNECT_URL: &str = "rerun+http://127.0.0.1:9876/proxy";

#[derive(Debug, Parser)]
#[command(
    name = "odolab",
    version,
    about = "Differential-drive odometry vs ground truth on a Pioneer P3DX, and why rotation and \
             translation do not commute — streamed live to Rerun",
    propagate_version = true
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the experiment (built-in simulator by default): stream it to Rerun and print the
    /// summary.
    Run(Box<RunArgs>),
    /// Serve the built-in simulator as a CoppeliaSim ZMQ Remote API (v2) server, for
    /// CoppeliaSim Python programs and `odolab run --sim coppelia` without CoppeliaSim.
    ServeSim(ServeSimArgs),
    /// Write the five-tab layout as a Rerun blueprint file (.rbl).
    Blueprint(BlueprintArgs),
}

#[derive(Debug, Clone, Args)]
pub struct BlueprintArgs {
    /// Where to write the layout; apply it with `rerun recording.rrd FILE.rbl`
    #[arg(
        long,
        value_name = "FILE.rbl",
        default_value = "blueprints/four_windows.rbl"
    )]
    pub out: PathBuf,

    /// The tab the layout opens on (1 ODO vs GT, 2 Error, 3 Experiments, 4 Overlay, 5 Frames)
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = clap::value_parser!(u8).range(1..=5))]
    pub tab: u8,
}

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

    /// Also write the summary as JSON to this file
    #[arg(long, value_name = "FILE.json")]
    pub summary: Option<PathBuf>,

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

    /// Serve the bundled web viewer and the live stream; open the printed URL in a browser
    #[arg(long, help_heading = "Rerun outputs (any combination)")]
    pub web: bool,

    /// Address --web listens on; a LAN address (or 0.0.0.0) lets a whole class connect
    /// [default: 127.0.0.1]
    #[arg(
        long,
        value_name = "ADDR",
        help_heading = "Rerun outputs (any combination)"
    )]
    pub bind: Option<IpAddr>,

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

    /// With --web: exit when the run ends instead of serving the viewer until Ctrl-C
    #[arg(long, help_heading = "Rerun outputs (any combination)")]
    pub no_linger: bool,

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

#[derive(Debug, Clone, Default, Args)]
pub struct ServeSimArgs {
    /// Scene to serve: a .toml file or a built-in name (arena, square-cw, square-ccw, circle,
    /// figure8) [default: arena]
    #[arg(long, value_name = "SCENE")]
    pub scene: Option<String>,

    /// ZeroMQ endpoint to listen on; other machines can reach it only if you name a wider
    /// interface; port * picks a free one [default: tcp://127.0.0.1:23000]
    #[arg(long, value_name = "ENDPOINT", value_parser = bind_endpoint)]
    pub bind: Option<String>,

    /// Seed of the simulator's noise [default: the scene's `seed`]
    #[arg(long, value_name = "N", value_parser = Seed::parse, allow_negative_numbers = true)]
    pub seed: Option<Seed>,

    /// Press Stop after this many simulated seconds, as a user would [default: never]
    #[arg(long, value_name = "SECONDS", value_parser = Seconds::parse, allow_negative_numbers = true)]
    pub stop_after: Option<Seconds>,

    /// Never step faster than real time (unstepped, the twin always runs in real time)
    /// [default: off: each sim.step is served at once]
    #[arg(long)]
    pub realtime: bool,

    /// Step as soon as a step's wait is acknowledged, without the request window CoppeliaSim's
    /// add-on serves before each step (2 ms x clients): faster, for tests — NOT how CoppeliaSim
    /// behaves [default: off: the add-on's window]
    #[arg(long)]
    pub no_queue_window: bool,

    /// Alias of the robot base in the served scene [default: PioneerP3DX]
    #[arg(long, value_name = "NAME")]
    pub robot_alias: Option<String>,

    /// Print no event lines (clients, start, stop, addLog) on stderr
    #[arg(long)]
    pub quiet: bool,
}

/// A ZeroMQ endpoint to bind: `tcp://HOST:PORT` or `tcp://HOST:*`.
pub fn bind_endpoint(s: &str) -> Result<String, String> {
    crate::coppelia::check_endpoint(s.trim(), true)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn cli_definition_is_consistent() {
        Cli::command().debug_assert();
    }
}
