//! Command-line definitions (clap). Flags carry no clap defaults: a flag the user did not give
//! stays `None`, so a `--config` file can fill it; `config.rs` applies the documented defaults.

use crate::config::SimKind;
use crate::coppelia::backend::DriveProgram;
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
    /// Run the experiment (built-in simulator by default) and print the summary.
    Run(RunArgs),
    /// Serve the built-in simulator as a CoppeliaSim ZMQ Remote API (v2) server, for
    /// CoppeliaSim Python programs and `odolab run --sim coppelia` without CoppeliaSim.
    ServeSim(ServeSimArgs),
}

#[derive(Debug, Clone, Default, Args)]
pub struct RunArgs {
    /// Experiment settings from a TOML file with the same keys as these flags (`rot-deg = 45` or
    /// `rot_deg = 45`); flags given here override the file.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,

    /// Scene for the built-in simulator: a .toml file or a built-in name (arena, square-cw,
    /// square-ccw, circle, figure8) [default: arena]
    #[arg(long, value_name = "SCENE")]
    pub scene: Option<String>,

    /// Simulated seconds to run [default: 60]
    #[arg(long, value_name = "SECONDS", value_parser = positive_seconds, allow_negative_numbers = true)]
    pub duration: Option<f64>,

    /// How each step's motion is integrated [default: euler]
    #[arg(long, value_enum)]
    pub integrator: Option<Integrator>,

    /// What odometry integrates: measured wheel velocity × Δt, or encoder (joint-angle)
    /// increments [default: velocity]
    #[arg(long, value_enum)]
    pub input: Option<InputMode>,

    /// ROT_DEG: rotation of the experiments' R = Rz(ROT_DEG), degrees [default: 90]
    #[arg(long, value_name = "DEG", value_parser = finite, allow_negative_numbers = true)]
    pub rot_deg: Option<f64>,

    /// TX: x of the experiments' translation T, metres [default: 2]
    #[arg(long, value_name = "METRES", value_parser = finite, allow_negative_numbers = true)]
    pub tx: Option<f64>,

    /// TY: y of the experiments' translation T, metres [default: 3]
    #[arg(long, value_name = "METRES", value_parser = finite, allow_negative_numbers = true)]
    pub ty: Option<f64>,

    /// Seed of the simulator's noise [default: the scene's `seed`]
    #[arg(long, value_name = "N", value_parser = seed, allow_negative_numbers = true)]
    pub seed: Option<u64>,

    /// Also write the summary as JSON to this file
    #[arg(long, value_name = "FILE.json")]
    pub summary: Option<PathBuf>,

    /// Simulator: the built-in P3DX simulator, or CoppeliaSim over its ZMQ Remote API
    /// [default: builtin]
    #[arg(long, value_enum)]
    pub sim: Option<SimKind>,

    /// CoppeliaSim's ZMQ Remote API endpoint (--sim coppelia)
    /// [default: tcp://127.0.0.1:23000]
    #[arg(long, value_name = "URL", value_parser = sim_url)]
    pub sim_url: Option<String>,

    /// Seconds to wait for CoppeliaSim to answer, on connecting and on every call
    /// (--sim coppelia) [default: 5]
    #[arg(long, value_name = "SECONDS", value_parser = timeout_seconds, allow_negative_numbers = true)]
    pub sim_timeout: Option<f64>,

    /// Let CoppeliaSim run freely and poll its time instead of stepping it (--sim coppelia)
    /// [default: off: odolab steps the simulation]
    #[arg(long)]
    pub no_stepping: bool,

    /// Command the wheels each step with a built-in drive program (--sim coppelia)
    /// [default: the scene's own script drives]
    #[arg(long, value_enum, value_name = "PROGRAM")]
    pub drive: Option<DriveProgram>,

    /// CoppeliaSim object path of the robot base
    /// [default: /PioneerP3DX, then /Pioneer3DX, then Pioneer_p3dx]
    #[arg(long, value_name = "PATH")]
    pub base_path: Option<String>,

    /// Object path of the left motor joint [default: BASE/leftMotor]
    #[arg(long, value_name = "PATH")]
    pub left_motor_path: Option<String>,

    /// Object path of the right motor joint [default: BASE/rightMotor]
    #[arg(long, value_name = "PATH")]
    pub right_motor_path: Option<String>,

    /// Object path of the right wheel's primitive cylinder, whose diameter gives R
    /// [default: RIGHT_MOTOR/rightWheel]
    #[arg(long, value_name = "PATH")]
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
    #[arg(long, value_name = "N", value_parser = seed, allow_negative_numbers = true)]
    pub seed: Option<u64>,

    /// Press Stop after this many simulated seconds, as a user would [default: never]
    #[arg(long, value_name = "SECONDS", value_parser = positive_seconds, allow_negative_numbers = true)]
    pub stop_after: Option<f64>,

    /// Never step faster than real time (unstepped, the twin always runs in real time)
    /// [default: off: each sim.step is served at once]
    #[arg(long)]
    pub realtime: bool,

    /// Alias of the robot base in the served scene [default: PioneerP3DX]
    #[arg(long, value_name = "NAME")]
    pub robot_alias: Option<String>,

    /// Print no event lines (clients, start, stop, addLog) on stderr
    #[arg(long)]
    pub quiet: bool,
}

/// The longest accepted `--sim-timeout`, seconds (a day).
pub const MAX_TIMEOUT_S: f64 = 86_400.0;

/// A timeout: seconds > 0, at most a day.
pub fn timeout_seconds(s: &str) -> Result<f64, String> {
    let v = positive_seconds(s)?;
    if v <= MAX_TIMEOUT_S {
        Ok(v)
    } else {
        Err(format!(
            "`{s}` is too long; accepted: a number of seconds > 0 and at most {MAX_TIMEOUT_S}"
        ))
    }
}

/// A ZeroMQ endpoint to connect to: `tcp://HOST:PORT`.
pub fn sim_url(s: &str) -> Result<String, String> {
    crate::coppelia::check_endpoint(s.trim(), false)
}

/// A ZeroMQ endpoint to bind: `tcp://HOST:PORT` or `tcp://HOST:*`.
pub fn bind_endpoint(s: &str) -> Result<String, String> {
    crate::coppelia::check_endpoint(s.trim(), true)
}

/// A finite number (rejects NaN and ±inf).
pub fn finite(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number; accepted: a finite decimal number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!(
            "`{s}` is not finite; accepted: a finite decimal number"
        ))
    }
}

/// A noise seed: a whole number that fits in 64 bits.
pub fn seed(s: &str) -> Result<u64, String> {
    s.trim().parse().map_err(|_| {
        format!(
            "`{s}` is not a seed; accepted: a whole number from 0 to {}",
            u64::MAX
        )
    })
}

/// A finite number of seconds greater than zero.
pub fn positive_seconds(s: &str) -> Result<f64, String> {
    let v = finite(s)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(format!(
            "`{s}` is not positive; accepted: a finite number of seconds > 0"
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn cli_definition_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn number_parsers_reject_non_finite_and_non_positive() {
        assert_eq!(finite("-2.5"), Ok(-2.5));
        for bad in ["nan", "NaN", "inf", "-inf", "abc", ""] {
            assert!(finite(bad).is_err(), "{bad}");
        }
        assert!(positive_seconds("0").is_err());
        assert!(positive_seconds("-5").is_err());
        assert_eq!(positive_seconds("12.5"), Ok(12.5));
    }
}
