//! The `odolab` binary: parse, dispatch, exit codes.

use clap::Parser;
use odolab::cli::{Cli, Command};
use odolab::error::exit_code_of;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return clap_exit(e),
    };
    odolab::viz::diagnostics::install();
    let result = match cli.command {
        Command::Run(args) => odolab::run::run(&args),
        Command::Blueprint(args) => {
            odolab::viz::blueprint::write_rbl(&args.out, args.tab.0).map(|()| {
                odolab::outln!(
                    "wrote the five-tab layout to {}; apply it with `rerun RECORDING.rrd {}`",
                    args.out.display(),
                    args.out.display()
                );
                0
            })
        }
        Command::Replay(args) => odolab::run::replay(&args),
        Command::Export(args) => odolab::export::command(&args),
        Command::Calibrate(args) => odolab::calibration::command::calibrate(&args),
        Command::ServeSim(args) => odolab::serve_sim::serve_sim(&args),
        Command::Check(args) => odolab::check::grade::check_command(
            &args.grading,
            odolab::check::grade::CheckInputs {
                command: &args.command,
                summary: args.summary.as_deref(),
                save: args.output.rerun.save.as_deref(),
                timeout: args
                    .timeout
                    .map(|t| std::time::Duration::from_secs_f64(t.0)),
                bind: args.bind.as_deref(),
            },
            |summary| {
                let mut a = (*args).clone();
                if summary.is_some() {
                    a.summary = summary;
                }
                odolab::check::check(&a)
            },
        ),
        Command::Watch(args) => odolab::check::watch::watch(&args),
    };
    match result {
        Ok(code) => ExitCode::from(code),
        Err(err) => {
            // The cause is said once, last: rerun's threads may still report the same failure.
            odolab::viz::diagnostics::silence();
            eprintln!("odolab: error: {err:#}");
            ExitCode::from(exit_code_of(&err))
        }
    }
}

/// Help and version print as clap prints them; usage errors become one line and exit 2.
fn clap_exit(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    match e.kind() {
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => {
            let _ = e.print();
            ExitCode::SUCCESS
        }
        // `odolab` alone: show what it can do, but it is still a usage error.
        ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            let _ = e.print();
            ExitCode::from(2)
        }
        _ => {
            // clap spreads one error over several lines (message, accepted values, usage):
            // keep what says what was wrong and what is accepted, on one line.
            let rendered = e.render().to_string();
            let parts: Vec<&str> = rendered
                .lines()
                .map(str::trim)
                .filter(|l| !l.is_empty() && !l.starts_with("Usage:") && !l.starts_with("For more"))
                .map(|l| l.strip_prefix("error: ").unwrap_or(l))
                .collect();
            eprintln!("odolab: error: {} (see `odolab --help`)", parts.join(" "));
            ExitCode::from(2)
        }
    }
}
