//! Command-line definitions (clap): the commands and their flags. Flags carry no clap defaults:
//! a flag the user did not give stays `None`, so a `--config` file can fill it; `config`
//! applies the documented defaults.
//!
//! `run`'s settings ([`RunArgs`]) are also what a `--config` file deserializes into: they are
//! defined once, in `config::flags`, and flattened here into every command that takes them.

use crate::config::SimKind;
use crate::config::flags::{GeometryArgs, OutputArgs, RerunArgs, RunArgs, SimulatorArgs};
use crate::config::values::{
    Checked, Finite, Metres, Seconds, Seed, SimUrl, Tab, Timeout, WheelSpeed,
};
use crate::odometry::{InputMode, Integrator};
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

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
    /// Run a recording again: its measurements through the estimator with the same or other
    /// settings (integrator, input, geometry, ROT_DEG, TX, TY), to the same outputs as `run`.
    // `run`'s simulator flags are refused by replay: not shown in its help.
    #[command(
        mut_arg("scene", |a| a.hide(true)),
        mut_arg("seed", |a| a.hide(true)),
        mut_arg("sim", |a| a.hide(true)),
        mut_arg("sim_url", |a| a.hide(true)),
        mut_arg("sim_timeout", |a| a.hide(true)),
        mut_arg("no_stepping", |a| a.hide(true)),
        mut_arg("sim_queue_window", |a| a.hide(true)),
        mut_arg("drive", |a| a.hide(true)),
        mut_arg("base_path", |a| a.hide(true)),
        mut_arg("left_motor_path", |a| a.hide(true)),
        mut_arg("right_motor_path", |a| a.hide(true)),
        mut_arg("right_wheel_path", |a| a.hide(true)),
        mut_arg("duration", |a| a.help(
            "Simulated seconds to replay [default: the whole recording]"
        ))
    )]
    Replay(ReplayArgs),
    /// Export a recording's trajectories and steps (TUM, CSV, KITTI) for evo, pandas or a
    /// spreadsheet.
    Export(crate::export::ExportArgs),
    /// Calibrate odometry with UMBmark (Borenstein & Feng 1996), on the built-in simulator or
    /// CoppeliaSim:
    /// clockwise and counter-clockwise squares, the corrected wheel radii and half-track, and
    /// the squares again with them (before/after).
    // The flags it shares with `run`, said of what calibrate records and drives.
    #[command(mut_args(said_of_calibrate))]
    Calibrate(Box<CalibrateArgs>),
    /// Check your own odometry program: run it against the twin (where it expects CoppeliaSim)
    /// and show its published estimate against ground truth and odolab's reference odometry
    /// from the same wheel readings, with a diagnosis and a pass/fail verdict.
    #[command(mut_args(|a| said_of_check(a, "check")))]
    Check(Box<CheckArgs>),
    /// Observe a CoppeliaSim simulation that another client (your program, the scene's script)
    /// steps: odolab only reads — GT, the wheels, the published estimate — and shows the same
    /// views as `check`.
    #[command(mut_args(|a| said_of_check(a, "watch")))]
    Watch(Box<WatchArgs>),
}

/// The help of the flags `calibrate` shares with `run` ([`RerunArgs`], [`SimulatorArgs`]), said
/// of what calibrate records and drives (in place: the flags keep their order in `--help`).
fn said_of_calibrate(arg: clap::Arg) -> clap::Arg {
    let help = match arg.get_id().as_str() {
        "save" => {
            "Save the lesson (return points before/after, the squares, the numbers) to this \
             .rrd [default when no other output is chosen: calibration.rrd]"
        }
        "spawn" => "Start the native Rerun viewer (`rerun` on PATH) and stream the lesson to it",
        "connect" => {
            "Stream the lesson to a running Rerun viewer [default URL: \
             rerun+http://127.0.0.1:9876/proxy]"
        }
        "sim" => {
            "Simulator: the built-in P3DX simulator, or CoppeliaSim over its ZMQ Remote API \
             (odolab drives its `square` program there; the scene's start and arena are \
             CoppeliaSim's) [default: builtin]"
        }
        "sim_timeout" => "Seconds to wait for CoppeliaSim to answer (--sim coppelia) [default: 5]",
        _ => return arg,
    };
    arg.help(help)
}

/// The output flags `check` and `watch` share with `run` ([`OutputArgs`]), said of a check
/// (`command` is "check" or "watch"); the web viewer's address is `--web-bind` there, as
/// `check`'s `--bind` is where the twin listens.
fn said_of_check(arg: clap::Arg, command: &str) -> clap::Arg {
    match arg.get_id().as_str() {
        "save" => arg.help(format!(
            "Save the recording to this .rrd file; `rerun FILE.rrd` opens it on the Check tab \
             [default when no other output is chosen: {command}.rrd]"
        )),
        "web_bind" => arg.long("web-bind"),
        "tab" => arg.help(
            "The tab the viewer opens on (1 ODO vs GT, 2 Error, 3 Experiments, 4 Overlay, \
             5 Frames, 6 Check) [default: 6, Check]",
        ),
        "no_linger" => arg.help(format!(
            "With --web: exit when the {command} ends instead of serving the viewer until Ctrl-C"
        )),
        _ => arg,
    }
}

#[derive(Debug, Clone, Args)]
pub struct ReplayArgs {
    /// The recording (an .rrd written by `odolab run` or `odolab replay`)
    #[arg(value_name = "RUN.rrd")]
    pub recording: PathBuf,

    /// `run`'s settings (those of a simulator are refused); what is not given is the
    /// recording's, and --duration defaults to the whole recording
    #[command(flatten)]
    pub run: Box<RunArgs>,
}

#[derive(Debug, Clone, Default, Args)]
pub struct CalibrateArgs {
    /// Laps of each square (clockwise and counter-clockwise) [default: 5]
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub runs: Option<u32>,

    /// Side of the squares, metres; it must fit the scenes' arenas [default: 4]
    #[arg(long, value_name = "METRES", value_parser = Metres::parse, allow_negative_numbers = true)]
    pub side: Option<Metres>,

    /// Wheel speed on the squares' legs, rad/s [default: 4]
    #[arg(long, value_name = "RAD/S", value_parser = WheelSpeed::parse, allow_negative_numbers = true)]
    pub drive_speed: Option<WheelSpeed>,

    /// Wheel speed turning in place at the corners, rad/s; slow turns slip less [default: 0.25]
    #[arg(long, value_name = "RAD/S", value_parser = WheelSpeed::parse, allow_negative_numbers = true)]
    pub turn_speed: Option<WheelSpeed>,

    /// The clockwise square's scene (its start, arena and true robot) [default: square-cw]
    #[arg(long, value_name = "SCENE")]
    pub scene_cw: Option<String>,

    /// The counter-clockwise square's scene [default: square-ccw]
    #[arg(long, value_name = "SCENE")]
    pub scene_ccw: Option<String>,

    /// Noise seed of the first lap; lap i uses SEED + i [default: the scenes' `seed`]
    #[arg(long, value_name = "N", value_parser = Seed::parse, allow_negative_numbers = true)]
    pub seed: Option<Seed>,

    /// Where to write the corrected geometry (for `odolab run --geometry FILE`)
    /// [default: geometry.toml]
    #[arg(long, value_name = "FILE.toml")]
    pub out: Option<PathBuf>,

    /// Also write the results as JSON to this file
    #[arg(long, value_name = "FILE.json")]
    pub summary: Option<PathBuf>,

    #[command(flatten)]
    pub rerun: RerunArgs,

    #[command(flatten)]
    pub simulator: SimulatorArgs,

    /// The geometry odometry starts from (a previous calibration's file, say) [default: what
    /// the simulator reports]
    #[command(flatten)]
    pub geometry: GeometryArgs,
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
    #[arg(long, value_name = "N", default_value = "1", value_parser = Tab::parse)]
    pub tab: Tab,
}

/// Grading with `check`: a class's folder (`--each`) and the reports course tools read. `check`
/// flattens it into its arguments; [`crate::check::grade`] acts on it.
#[derive(Debug, Clone, Default, Args)]
pub struct GradingArgs {
    /// Check every program this glob pattern names, in turn, each against a fresh twin: `{}` in
    /// the command is the program's path, `{port}` the twin's (then each gets a free port of its
    /// own), `{dir}` its folder; --save names the folder for each one's .rrd, .json and .log,
    /// --summary the grades (.csv or .json) [e.g. 'submissions/*/odometry.py']
    #[arg(long, value_name = "GLOB", help_heading = "Grading")]
    pub each: Option<String>,

    /// Write a JUnit XML report: one test case per criterion (one test suite per submission)
    #[arg(long, value_name = "FILE.xml", help_heading = "Grading")]
    pub junit: Option<PathBuf>,

    /// Write Gradescope's autograder results.json (with --each: a folder, one NAME.json each)
    #[arg(long, value_name = "FILE", help_heading = "Grading")]
    pub gradescope: Option<PathBuf>,

    /// Points per criterion for the reports, from a TOML file (e.g. scenes/rubric.toml)
    /// [default: 1 point per criterion]
    #[arg(long, value_name = "FILE.toml", help_heading = "Grading")]
    pub rubric: Option<PathBuf>,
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

    /// For tests, hidden: hold back the first wait reply of a step another stepping client
    /// holds by SECONDS, once (an event line says when it begins), so a Ctrl-C lands while
    /// odolab waits for a held step every time — NOT how CoppeliaSim behaves
    #[arg(long, value_name = "SECONDS", value_parser = Timeout::parse, hide = true)]
    pub delay_held_step_reply: Option<Timeout>,
}

/// What the reference odometry integrates and the experiments' parameters (`check`, `watch`).
#[derive(Debug, Clone, Default, Args)]
pub struct ReferenceArgs {
    /// How the reference odometry integrates each step (yours may use another: then compare
    /// with that one) [default: euler]
    #[arg(long, value_enum)]
    pub integrator: Option<Integrator>,

    /// What the reference integrates: measured wheel velocity × Δt, or encoder (joint-angle)
    /// increments [default: velocity]
    #[arg(long, value_enum)]
    pub input: Option<InputMode>,

    /// ROT_DEG of the correct E1–E3 [default: 90]
    #[arg(long, value_name = "DEG", value_parser = Finite::parse, allow_negative_numbers = true)]
    pub rot_deg: Option<Finite>,

    /// TX of the correct E1–E3, metres [default: 2]
    #[arg(long, value_name = "METRES", value_parser = Finite::parse, allow_negative_numbers = true)]
    pub tx: Option<Finite>,

    /// TY of the correct E1–E3, metres [default: 3]
    #[arg(long, value_name = "METRES", value_parser = Finite::parse, allow_negative_numbers = true)]
    pub ty: Option<Finite>,
}

/// The verdict's thresholds (`check`, `watch`).
#[derive(Debug, Clone, Default, Args)]
pub struct ThresholdArgs {
    /// Largest distance allowed between your estimate and the reference from the same
    /// readings, metres (implementation error) [default: 1e-6]
    #[arg(long, value_name = "METRES", value_parser = Metres::parse, allow_negative_numbers = true, help_heading = "Verdict")]
    pub max_deviation_from_reference: Option<Metres>,

    /// Largest APE translation RMSE of your estimate against ground truth, metres
    /// [default: not judged]
    #[arg(long, value_name = "METRES", value_parser = Metres::parse, allow_negative_numbers = true, help_heading = "Verdict")]
    pub max_ape_rmse: Option<Metres>,

    /// E1, E2, E3 must be published (signal.odolab.e1/e2/e3) and correct to 1e-9 m
    #[arg(long, help_heading = "Verdict")]
    pub require_experiments: bool,
}

#[derive(Debug, Clone, Default, Args)]
pub struct CheckArgs {
    /// Scene the twin serves: a .toml file or a built-in name (arena, square-cw, square-ccw,
    /// circle, figure8) [default: arena]
    #[arg(long, value_name = "SCENE")]
    pub scene: Option<String>,

    /// Seed of the twin's noise [default: the scene's `seed`]
    #[arg(long, value_name = "N", value_parser = Seed::parse, allow_negative_numbers = true)]
    pub seed: Option<Seed>,

    /// ZeroMQ endpoint the twin listens on, where your program connects
    /// [default: tcp://127.0.0.1:23000, the official client's default]
    #[arg(long, value_name = "ENDPOINT", value_parser = bind_endpoint)]
    pub bind: Option<String>,

    /// Press Stop after this many simulated seconds, as CoppeliaSim's Stop button would
    #[arg(long, value_name = "SECONDS", value_parser = Seconds::parse, allow_negative_numbers = true, conflicts_with = "duration")]
    pub stop_after: Option<Seconds>,

    /// End the check after this many simulated seconds (the simulation is then stopped)
    /// [default: when the program exits or stops the simulation]
    #[arg(long, value_name = "SECONDS", value_parser = Seconds::parse, allow_negative_numbers = true)]
    pub duration: Option<Seconds>,

    /// Stop the program if it is still running after this many wall-clock seconds (it is
    /// reported and the verdict fails) [default: no limit]
    #[arg(long, value_name = "SECONDS", value_parser = Timeout::parse, allow_negative_numbers = true)]
    pub timeout: Option<Timeout>,

    #[command(flatten)]
    pub reference: ReferenceArgs,

    #[command(flatten)]
    pub thresholds: ThresholdArgs,

    /// Also write the summary (reference, yours, diagnosis, verdict) as JSON to this file
    #[arg(long, value_name = "FILE.json")]
    pub summary: Option<PathBuf>,

    #[command(flatten)]
    pub output: OutputArgs,

    #[command(flatten)]
    pub grading: GradingArgs,

    /// Your program and its arguments, after `--` (e.g. `-- python my_odometry.py`)
    #[arg(last = true, value_name = "COMMAND")]
    pub command: Vec<String>,
}

#[derive(Debug, Clone, Default, Args)]
pub struct WatchArgs {
    /// The simulator to watch (CoppeliaSim over its ZMQ Remote API; the twin answers the same)
    #[arg(long, value_enum, value_name = "SIM", default_value = "coppelia")]
    pub sim: SimKind,

    /// CoppeliaSim's ZMQ Remote API endpoint [default: tcp://127.0.0.1:23000]
    #[arg(long, value_name = "URL", value_parser = SimUrl::parse)]
    pub sim_url: Option<SimUrl>,

    /// Seconds to wait for CoppeliaSim to answer each call [default: 5]
    #[arg(long, value_name = "SECONDS", value_parser = Timeout::parse, allow_negative_numbers = true)]
    pub sim_timeout: Option<Timeout>,

    /// Seconds to wait for the simulation to start (someone else starts it) [default: 60]
    #[arg(long, value_name = "SECONDS", value_parser = Timeout::parse, allow_negative_numbers = true)]
    pub start_timeout: Option<Timeout>,

    /// Stop watching after this many simulated seconds [default: until the simulation stops]
    #[arg(long, value_name = "SECONDS", value_parser = Seconds::parse, allow_negative_numbers = true)]
    pub duration: Option<Seconds>,

    /// CoppeliaSim object path of the robot base
    /// [default: /PioneerP3DX, then /Pioneer3DX, then Pioneer_p3dx]
    #[arg(long, value_name = "PATH")]
    pub base_path: Option<String>,

    #[command(flatten)]
    pub reference: ReferenceArgs,

    #[command(flatten)]
    pub thresholds: ThresholdArgs,

    /// Also write the summary as JSON to this file
    #[arg(long, value_name = "FILE.json")]
    pub summary: Option<PathBuf>,

    #[command(flatten)]
    pub output: OutputArgs,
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
