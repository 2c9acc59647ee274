//! Command-line definitions (clap). Flags carry no clap defaults: a flag the user did not give
//! stays `None`, so a `--config` file can fill it; `config.rs` applies the documented defaults.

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
