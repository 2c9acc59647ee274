//! `odolab check`'s grading side: `--each` grades a class's folder (see [`super::each`]), and
//! `--junit`, `--gradescope`, `--rubric` write a single check's reports. A single check's reports
//! are made from its summary JSON, the same way `--each` makes them from each child's, so this
//! needs nothing of the check but a way to run it with a summary file.

use super::each::{self, EachOptions};
use super::reports::{self, Graded};
use super::rubric::Rubric;
use crate::cli::GradingArgs;
use crate::error::bad_input;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// What grading needs to know of the check's own arguments.
#[derive(Debug, Clone, Copy)]
pub struct CheckInputs<'a> {
    /// The program's command (after `--`).
    pub command: &'a [String],
    /// `--summary`.
    pub summary: Option<&'a Path>,
    /// `--save`.
    pub save: Option<&'a Path>,
    /// `--timeout`.
    pub timeout: Option<Duration>,
    /// `--bind`.
    pub bind: Option<&'a str>,
}

/// The `check` command with its grading flags: a class with `--each`, else one check (run by
/// `run_check`, given the summary file to write when the reports need one it was not given);
/// returns the exit code.
pub fn check_command(
    grading: &GradingArgs,
    inputs: CheckInputs<'_>,
    run_check: impl FnOnce(Option<PathBuf>) -> anyhow::Result<u8>,
) -> anyhow::Result<u8> {
    let rubric = match &grading.rubric {
        Some(path) => Rubric::load(path).map_err(bad_input)?,
        None => Rubric::default(),
    };
    if let Some(pattern) = &grading.each {
        return each_command(grading, inputs, pattern, rubric);
    }
    if grading.junit.is_none() && grading.gradescope.is_none() {
        return run_check(None);
    }
    // The reports are read back from the summary: make sure there is one.
    let temporary = inputs
        .summary
        .is_none()
        .then(|| std::env::temp_dir().join(format!("odolab-check-{}.json", std::process::id())));
    let summary_path = inputs
        .summary
        .map(Path::to_path_buf)
        .or_else(|| temporary.clone())
        .expect("one of them");
    let started = Instant::now();
    let code = run_check(temporary.clone())?;
    let text = std::fs::read_to_string(&summary_path);
    if let Some(t) = &temporary {
        let _ = std::fs::remove_file(t);
    }
    let text =
        text.map_err(|e| anyhow::anyhow!("cannot read the summary back for the reports: {e}"))?;
    let summary: serde_json::Value = serde_json::from_str(&text)?;
    let graded = Graded {
        exit_code: Some(i32::from(code)),
        wall_s: started.elapsed().as_secs_f64(),
        recording: inputs.save.map(|p| p.to_string_lossy().into_owned()),
        ..each::graded_from_summary(
            &program_name(inputs.command),
            &inputs.command.join(" "),
            &summary,
        )
    };
    write_single(grading, &graded, &rubric)?;
    Ok(code)
}

/// A single check's name in the reports: the program file's stem (`my_odometry`).
fn program_name(command: &[String]) -> String {
    command
        .iter()
        .rev()
        .find(|a| Path::new(a).extension().is_some())
        .and_then(|a| Path::new(a).file_stem())
        .map_or("check".to_owned(), |s| s.to_string_lossy().into_owned())
}

fn write_single(grading: &GradingArgs, graded: &Graded, rubric: &Rubric) -> anyhow::Result<()> {
    let write = |path: &PathBuf, text: String| {
        std::fs::write(path, text)
            .map_err(|e| bad_input(format!("cannot write {}: {e}", path.display())))
    };
    if let Some(path) = &grading.junit {
        write(path, reports::junit(std::slice::from_ref(graded), rubric))?;
    }
    if let Some(path) = &grading.gradescope {
        let mut text = serde_json::to_string_pretty(&reports::gradescope(graded, rubric))?;
        text.push('\n');
        write(path, text)?;
    }
    Ok(())
}

fn each_command(
    grading: &GradingArgs,
    inputs: CheckInputs<'_>,
    pattern: &str,
    rubric: Rubric,
) -> anyhow::Result<u8> {
    // The flags as given, after `check`: every one --each does not handle itself is passed on.
    let argv: Vec<String> = std::env::args().collect();
    let after_check = argv
        .iter()
        .position(|a| a == "check")
        .map_or(&argv[..0], |i| &argv[i + 1..]);
    let options = EachOptions {
        pattern: pattern.to_owned(),
        command: inputs.command.to_vec(),
        timeout: inputs.timeout,
        out_dir: inputs
            .save
            .map_or_else(|| PathBuf::from("check-each"), Path::to_path_buf),
        summary: inputs.summary.map(Path::to_path_buf),
        junit: grading.junit.clone(),
        gradescope: grading.gradescope.clone(),
        rubric,
        bind: inputs.bind.map(str::to_owned),
        passthrough: each::passthrough(after_check).map_err(bad_input)?,
    };
    let outcome = each::run(&options).map_err(bad_input)?;
    let passed = outcome.results.iter().filter(|g| g.passed()).count();
    println!(
        "odolab check --each: {passed} of {} passed; recordings, summaries and logs in {}",
        outcome.results.len(),
        options.out_dir.display()
    );
    Ok(outcome.exit_code() as u8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_single_checks_name_is_its_programs() {
        let c = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert_eq!(
            program_name(&c(&["python3", "lab/my_odometry.py", "23000"])),
            "my_odometry"
        );
        assert_eq!(program_name(&c(&["./run"])), "check");
    }
}
