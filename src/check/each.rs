//! Grading a folder: `odolab check --each 'submissions/*/odometry.py' -- python {}` runs one
//! `odolab check` (this executable, as a child process) per submission in turn, each against a
//! fresh twin, with its own recording, summary JSON and log in the output folder, then reads the
//! summaries back and writes the class's reports: the grades CSV (or JSON), JUnit XML, and one
//! Gradescope `results.json` per submission.
//!
//! The program is told where the twin is by `{port}` in the command: then every submission gets a
//! free port of its own. Without `{port}` the programs are run unchanged, one after the other,
//! on `--bind` (the official client's default, 127.0.0.1:23000) — which is why they run in turn.

use super::reports::{self, Graded};
use super::rubric::Rubric;
use super::verdict::Criterion;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// What `--each` was asked to do.
#[derive(Debug, Clone)]
pub struct EachOptions {
    /// The glob pattern naming the submissions.
    pub pattern: String,
    /// The command after `--`: `{}` is replaced by the submission's path (appended as the last
    /// argument when neither `{}` nor `{dir}` appears), `{dir}` by its folder, `{port}` by the twin's port.
    pub command: Vec<String>,
    /// Per submission: passed on to each check (which stops the program after it); a check
    /// itself still running a minute later is stopped too.
    pub timeout: Option<Duration>,
    /// Where each submission's `<name>.rrd`, `<name>.json` and `<name>.log` go.
    pub out_dir: PathBuf,
    /// The grades: `.csv` (one row per submission) or `.json`.
    pub summary: Option<PathBuf>,
    pub junit: Option<PathBuf>,
    /// A folder: `<name>.json` per submission, Gradescope's results.json format.
    pub gradescope: Option<PathBuf>,
    pub rubric: Rubric,
    /// The twin's endpoint when the command has no `{port}` (passed on as `--bind`).
    pub bind: Option<String>,
    /// The other `check` flags, passed on to every check as they were given.
    pub passthrough: Vec<String>,
}

/// The `check` flags `--each` handles itself (and the ones that take a value): everything else
/// on the command line is passed on to each submission's check.
const OWN_FLAGS: [&str; 8] = [
    "--each",
    "--timeout",
    "--summary",
    "--save",
    "--junit",
    "--gradescope",
    "--rubric",
    "--bind",
];

/// Live outputs watch one check; a class is graded into files.
const LIVE_FLAGS: [&str; 3] = ["--web", "--spawn", "--connect"];

/// The `check` flags of `args` (what follows `check`, up to `--`) less the ones `--each`
/// handles itself. Errors on a live output.
pub fn passthrough(args: &[String]) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let mut it = args.iter().take_while(|a| a.as_str() != "--");
    while let Some(a) = it.next() {
        let flag = a.split('=').next().unwrap_or(a);
        if LIVE_FLAGS.contains(&flag) {
            return Err(format!(
                "{flag} cannot be used with --each: each submission is recorded to a file in \
                 the output folder (watch one live with `odolab check {flag} -- …` alone)"
            ));
        }
        if OWN_FLAGS.contains(&flag) {
            if !a.contains('=') {
                it.next();
            }
            continue;
        }
        out.push(a.clone());
    }
    Ok(out)
}

/// A name for each submission from the part of its path that differs: `submissions/*/odometry.py`
/// gives the folder names, `submissions/*.py` the file stems; made unique with a number.
pub fn submission_names(paths: &[PathBuf]) -> Vec<String> {
    if let [only] = paths {
        return vec![only.file_stem().map_or("submission".to_owned(), |s| {
            s.to_string_lossy().into_owned()
        })];
    }
    let parts: Vec<Vec<String>> = paths
        .iter()
        .map(|p| {
            p.components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect()
        })
        .collect();
    let common_prefix = (0..)
        .take_while(|&i| {
            parts.len() > 1 && parts.iter().all(|p| p.len() > i + 1 && p[i] == parts[0][i])
        })
        .count();
    let same_file_name = parts.len() > 1
        && parts
            .iter()
            .all(|p| p.len() > common_prefix + 1 && p.last() == parts[0].last());
    let mut names: Vec<String> = parts
        .iter()
        .zip(paths)
        .map(|(p, path)| {
            let mut rest: Vec<String> = p[common_prefix.min(p.len() - 1)..].to_vec();
            if same_file_name {
                rest.pop();
            } else if let Some(last) = rest.last_mut() {
                *last = Path::new(last.as_str())
                    .file_stem()
                    .map_or(last.clone(), |s| s.to_string_lossy().into_owned());
            }
            let name: String = rest
                .join("_")
                .chars()
                .map(|c| {
                    if c.is_alphanumeric() || "-_.".contains(c) {
                        c
                    } else {
                        '_'
                    }
                })
                .collect();
            if name.is_empty() {
                path.file_stem().map_or("submission".to_owned(), |s| {
                    s.to_string_lossy().into_owned()
                })
            } else {
                name
            }
        })
        .collect();
    let original = names.clone();
    for i in 0..names.len() {
        if original.iter().filter(|n| **n == original[i]).count() > 1 {
            names[i] = format!("{}-{}", original[i], i + 1);
        }
    }
    names
}

/// The submissions the pattern names, sorted.
pub fn submissions(pattern: &str) -> Result<Vec<PathBuf>, String> {
    let paths = glob::glob(pattern)
        .map_err(|e| format!("--each '{pattern}': not a valid pattern: {e}"))?
        .filter_map(Result::ok)
        .filter(|p| p.is_file())
        .collect::<Vec<_>>();
    if paths.is_empty() {
        return Err(format!(
            "--each '{pattern}' names no file (quote the pattern, e.g. --each \
             'submissions/*/odometry.py')"
        ));
    }
    Ok(paths)
}

/// The command for one submission.
pub fn command_for(template: &[String], path: &Path, port: Option<u16>) -> Vec<String> {
    let p = path.to_string_lossy();
    let dir = path
        .parent()
        .map(|d| d.to_string_lossy().into_owned())
        .filter(|d| !d.is_empty())
        .unwrap_or_else(|| ".".to_owned());
    let port = port
        .map(|p| p.to_string())
        .unwrap_or_else(|| "23000".to_owned());
    let mut out: Vec<String> = template
        .iter()
        .map(|a| {
            a.replace("{}", &p)
                .replace("{dir}", &dir)
                .replace("{port}", &port)
        })
        .collect();
    if !template
        .iter()
        .any(|a| a.contains("{}") || a.contains("{dir}"))
    {
        out.push(p.into_owned());
    }
    out
}

/// A free loopback port (the OS picks it; it is free again when this returns, and the check binds
/// it a moment later).
fn free_port() -> Result<u16, String> {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .map_err(|e| format!("cannot find a free port on 127.0.0.1: {e}"))
}

/// Reads one check's summary JSON into its grade.
pub fn graded_from_summary(name: &str, path: &str, summary: &Value) -> Graded {
    let f = |k: &str| summary.get(k).and_then(Value::as_f64);
    let strings = |k: &str| -> Vec<String> {
        summary
            .get(k)
            .and_then(Value::as_array)
            .map(|a| {
                a.iter()
                    .filter_map(|v| v.as_str().map(str::to_owned))
                    .collect()
            })
            .unwrap_or_default()
    };
    let sentences = strings("diagnosis");
    let pass = summary.get("verdict").and_then(Value::as_str) == Some("pass");
    let mut criteria: Vec<Criterion> = summary
        .get("criteria")
        .and_then(Value::as_array)
        .map(|a| {
            a.iter()
                .map(|c| Criterion {
                    name: c["name"].as_str().unwrap_or("criterion").to_owned(),
                    passed: c["passed"].as_bool().unwrap_or(false),
                    detail: c["detail"].as_str().unwrap_or("").to_owned(),
                })
                .collect()
        })
        .unwrap_or_default();
    if criteria.is_empty() {
        // A summary without its criteria: the verdict is the one test.
        criteria.push(Criterion {
            name: "verdict".to_owned(),
            passed: pass,
            detail: sentences.first().cloned().unwrap_or_default(),
        });
    }
    let timed_out = summary
        .pointer("/program/timed_out")
        .and_then(Value::as_bool)
        .unwrap_or(false)
        || criteria
            .iter()
            .any(|c| c.name == "program_exit" && !c.passed && c.detail.contains("timeout"));
    Graded {
        name: name.to_owned(),
        path: path.to_owned(),
        criteria,
        error: None,
        max_deviation_from_reference_m: f("student_max_deviation_from_reference_m"),
        ape_rmse_m: f("student_ape_trans_rmse_m"),
        mistakes: strings("mistakes"),
        sentences,
        timed_out,
        exit_code: None,
        wall_s: 0.0,
        recording: None,
    }
}

/// The last line a failed check printed (its one-line error).
fn last_line(log: &Path) -> String {
    std::fs::read_to_string(log)
        .ok()
        .and_then(|t| {
            t.lines()
                .rev()
                .find(|l| !l.trim().is_empty())
                .map(str::to_owned)
        })
        .unwrap_or_else(|| "the check printed nothing".to_owned())
}

/// How `--each` ended.
#[derive(Debug)]
pub struct EachOutcome {
    pub results: Vec<Graded>,
    /// Ctrl-C stopped it (after the submission under way).
    pub interrupted: bool,
}

impl EachOutcome {
    /// 0 every submission passed, 1 one failed (or its check could not run), 130 interrupted.
    pub fn exit_code(&self) -> i32 {
        if self.interrupted {
            130
        } else if self.results.iter().all(Graded::passed) {
            0
        } else {
            1
        }
    }
}

/// Runs every submission's check in turn and writes the reports. Errors are one line.
pub fn run(opts: &EachOptions) -> Result<EachOutcome, String> {
    let paths = submissions(&opts.pattern)?;
    if opts.command.is_empty() {
        return Err(
            "--each needs the command after --, e.g. -- python {} ({} is each submission)"
                .to_owned(),
        );
    }
    if let Some(s) = &opts.summary {
        summary_kind(s)?;
    }
    std::fs::create_dir_all(&opts.out_dir)
        .map_err(|e| format!("cannot create {}: {e}", opts.out_dir.display()))?;
    let exe = std::env::current_exe().map_err(|e| format!("cannot find odolab itself: {e}"))?;
    let names = submission_names(&paths);
    let per_port = opts.command.iter().any(|a| a.contains("{port}"));
    let mut results = Vec::new();
    let mut interrupted = false;
    let total = paths.len();
    for (k, (path, name)) in paths.iter().zip(&names).enumerate() {
        let json = opts.out_dir.join(format!("{name}.json"));
        let rrd = opts.out_dir.join(format!("{name}.rrd"));
        let log = opts.out_dir.join(format!("{name}.log"));
        let _ = std::fs::remove_file(&json);
        let port = if per_port { Some(free_port()?) } else { None };
        let mut cmd = Command::new(&exe);
        cmd.arg("check").args(&opts.passthrough);
        if let Some(t) = opts.timeout {
            cmd.arg("--timeout").arg(format!("{}", t.as_secs_f64()));
        }
        match (port, &opts.bind) {
            (Some(p), _) => {
                cmd.arg("--bind").arg(format!("tcp://127.0.0.1:{p}"));
            }
            (None, Some(b)) => {
                cmd.arg("--bind").arg(b);
            }
            (None, None) => {}
        }
        cmd.arg("--summary")
            .arg(&json)
            .arg("--save")
            .arg(&rrd)
            .arg("--");
        cmd.args(command_for(&opts.command, path, port));
        let log_file = std::fs::File::create(&log)
            .map_err(|e| format!("cannot write {}: {e}", log.display()))?;
        let err_file = log_file
            .try_clone()
            .map_err(|e| format!("cannot write {}: {e}", log.display()))?;
        cmd.stdin(Stdio::null())
            .stdout(Stdio::from(log_file))
            .stderr(Stdio::from(err_file));
        let started = Instant::now();
        let mut child = cmd
            .spawn()
            .map_err(|e| format!("cannot start {}: {e}", exe.display()))?;
        // The check stops the program after --timeout itself; this only guards against a check
        // that does not end (it should never happen) a minute after that.
        let guard = opts.timeout.map(|t| t + Duration::from_secs(60));
        let status = loop {
            match child.try_wait() {
                Ok(Some(status)) => break Some(status),
                Ok(None) => {}
                Err(e) => return Err(format!("waiting for the check of {name}: {e}")),
            }
            if guard.is_some_and(|g| started.elapsed() > g) {
                let _ = child.kill();
                let _ = child.wait();
                break None;
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let wall_s = started.elapsed().as_secs_f64();
        let code = status.and_then(|s| s.code());
        let summary = std::fs::read_to_string(&json)
            .ok()
            .and_then(|t| serde_json::from_str::<Value>(&t).ok());
        let path_text = path.to_string_lossy().into_owned();
        let mut g = match (status, summary) {
            (None, _) => Graded {
                error: Some(format!(
                    "the check did not end within --timeout + 60 s and was stopped; its log: {}",
                    log.display()
                )),
                timed_out: true,
                ..empty(name, &path_text)
            },
            (Some(_), Some(summary)) => graded_from_summary(name, &path_text, &summary),
            (Some(_), None) => Graded {
                error: Some(last_line(&log)),
                ..empty(name, &path_text)
            },
        };
        g.exit_code = code;
        g.wall_s = wall_s;
        g.recording = rrd.exists().then(|| rrd.to_string_lossy().into_owned());
        let first = g
            .criteria
            .iter()
            .find(|c| !c.passed)
            .map(|c| format!(" ({})", c.name))
            .or_else(|| g.error.as_ref().map(|e| format!(": {e}")))
            .unwrap_or_default();
        eprintln!(
            "odolab check --each: [{}/{total}] {name}: {}{first}, {wall_s:.1} s",
            k + 1,
            g.verdict()
        );
        results.push(g);
        if code == Some(130) {
            interrupted = true;
            break;
        }
    }
    write_reports(opts, &results)?;
    Ok(EachOutcome {
        results,
        interrupted,
    })
}

fn empty(name: &str, path: &str) -> Graded {
    Graded {
        name: name.to_owned(),
        path: path.to_owned(),
        criteria: vec![],
        error: None,
        max_deviation_from_reference_m: None,
        ape_rmse_m: None,
        mistakes: vec![],
        sentences: vec![],
        timed_out: false,
        exit_code: None,
        wall_s: 0.0,
        recording: None,
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum SummaryKind {
    Csv,
    Json,
}

fn summary_kind(path: &Path) -> Result<SummaryKind, String> {
    match path.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case("csv") => Ok(SummaryKind::Csv),
        Some(e) if e.eq_ignore_ascii_case("json") => Ok(SummaryKind::Json),
        _ => Err(format!(
            "--summary {} with --each: the grades are written as .csv or .json",
            path.display()
        )),
    }
}

fn write(path: &Path, text: &str) -> Result<(), String> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// The class's reports from its graded checks.
pub fn write_reports(opts: &EachOptions, results: &[Graded]) -> Result<(), String> {
    let judged: Vec<&str> = results
        .iter()
        .flat_map(|g| g.criteria.iter().map(|c| c.name.as_str()))
        .collect();
    for name in opts.rubric.unjudged(&judged) {
        eprintln!(
            "odolab check --each: the rubric gives `{name}` points, but no check judged it \
             (see docs/src/grading.md): it counts for nothing"
        );
    }
    if let Some(path) = &opts.summary {
        let text = match summary_kind(path)? {
            SummaryKind::Csv => reports::grades_csv(results, &opts.rubric),
            SummaryKind::Json => {
                let mut t =
                    serde_json::to_string_pretty(&reports::grades_json(results, &opts.rubric))
                        .expect("JSON values serialise");
                t.push('\n');
                t
            }
        };
        write(path, &text)?;
    }
    if let Some(path) = &opts.junit {
        write(path, &reports::junit(results, &opts.rubric))?;
    }
    if let Some(dir) = &opts.gradescope {
        for g in results {
            let mut t = serde_json::to_string_pretty(&reports::gradescope(g, &opts.rubric))
                .expect("JSON values serialise");
            t.push('\n');
            write(&dir.join(format!("{}.json", g.name)), &t)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(v: &[&str]) -> Vec<String> {
        v.iter().map(|a| a.to_string()).collect()
    }

    #[test]
    fn names_from_the_part_that_differs() {
        let p = |v: &[&str]| v.iter().map(PathBuf::from).collect::<Vec<_>>();
        assert_eq!(
            submission_names(&p(&[
                "submissions/alice/odometry.py",
                "submissions/bob/odometry.py"
            ])),
            ["alice", "bob"]
        );
        assert_eq!(
            submission_names(&p(&["subs/alice.py", "subs/bob smith.py"])),
            ["alice", "bob_smith"]
        );
        assert_eq!(
            submission_names(&p(&["a/x/main.py", "a/y/z/main.py"])),
            ["x", "y_z"]
        );
        assert_eq!(submission_names(&p(&["only/odometry.py"])), ["odometry"]);
        assert_eq!(
            submission_names(&p(&["s/a/odo.py", "s/a/odo2.py", "t/a/odo.py"])),
            ["s_a_odo", "s_a_odo2", "t_a_odo"]
        );
    }

    #[test]
    fn the_command_gets_the_path_and_the_port() {
        let path = Path::new("submissions/alice/odometry.py");
        assert_eq!(
            command_for(&s(&["python", "{}", "--port", "{port}"]), path, Some(40123)),
            s(&["python", "submissions/alice/odometry.py", "--port", "40123"])
        );
        assert_eq!(
            command_for(&s(&["python"]), path, None),
            s(&["python", "submissions/alice/odometry.py"])
        );
        assert_eq!(
            command_for(
                &s(&["sh", "-c", "cd {dir} && python odometry.py"]),
                path,
                None
            ),
            s(&["sh", "-c", "cd submissions/alice && python odometry.py"])
        );
    }

    #[test]
    fn each_keeps_the_other_flags_for_every_check() {
        let args = s(&[
            "--each",
            "s/*.py",
            "--scene=circle",
            "--summary",
            "grades.csv",
            "--max-ape-rmse",
            "0.2",
            "--junit=j.xml",
            "--rubric",
            "r.toml",
            "--stop-after",
            "20",
            "--timeout",
            "30",
            "--",
            "python",
            "{}",
        ]);
        assert_eq!(
            passthrough(&args).unwrap(),
            s(&[
                "--scene=circle",
                "--max-ape-rmse",
                "0.2",
                "--stop-after",
                "20"
            ])
        );
        let e = passthrough(&s(&["--each", "x", "--web"])).unwrap_err();
        assert!(e.starts_with("--web cannot be used with --each"), "{e}");
    }

    #[test]
    fn a_summary_is_read_back_into_a_grade() {
        let summary: Value = serde_json::from_str(
            r#"{"verdict": "fail", "student_max_deviation_from_reference_m": 0.03,
                "student_ape_trans_rmse_m": 0.25, "diagnosis": ["a", "b"],
                "mistakes": ["wheels_swapped"], "program": {"timed_out": true},
                "criteria": [{"name": "estimate_published", "passed": true, "detail": "ok"},
                             {"name": "program_exit", "passed": false,
                              "detail": "stopped: it ran past --timeout"}]}"#,
        )
        .unwrap();
        let g = graded_from_summary("alice", "s/alice.py", &summary);
        assert_eq!(g.max_deviation_from_reference_m, Some(0.03));
        assert_eq!(g.ape_rmse_m, Some(0.25));
        assert_eq!(g.mistakes, ["wheels_swapped"]);
        assert_eq!(g.sentences, ["a", "b"]);
        assert!(g.timed_out);
        assert_eq!(g.verdict(), "timeout");
        // Without criteria, the verdict is the one test.
        let g = graded_from_summary("b", "b.py", &serde_json::json!({"verdict": "pass"}));
        assert!(g.passed());
        assert_eq!(g.criteria[0].name, "verdict");
    }

    #[test]
    fn bad_patterns_and_summaries_are_one_line_errors() {
        let e = submissions("/nonexistent-odolab/*/odometry.py").unwrap_err();
        assert!(e.contains("names no file"), "{e}");
        let e = submissions("[").unwrap_err();
        assert!(e.contains("not a valid pattern"), "{e}");
        let e = summary_kind(Path::new("grades.txt")).unwrap_err();
        assert!(e.contains(".csv or .json"), "{e}");
    }
}
