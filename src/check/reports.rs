//! Reports of graded checks in the formats course tools read: JUnit XML (one test suite per
//! submission, one test case per criterion: what GitLab, Jenkins and GitHub Actions' test
//! reporters show), Gradescope's autograder `results.json` (`score`, `tests` with `name`,
//! `score`, `max_score`, `status`, `output`), and the grades CSV (one row per submission).
//!
//! Pure formatting: [`Graded`] is what one check came to, read back from its summary JSON.

use super::rubric::Rubric;
use super::verdict::Criterion;
use quick_xml::Writer;
use quick_xml::events::{BytesDecl, BytesText, Event};
use serde_json::{Value, json};
use std::io;

/// What one graded check came to.
#[derive(Debug, Clone, PartialEq)]
pub struct Graded {
    /// The submission's name (`alice` for `submissions/alice/odometry.py`).
    pub name: String,
    /// The program, as given (the path `--each` matched).
    pub path: String,
    /// The verdict's criteria; empty when the check could not judge (see `error`).
    pub criteria: Vec<Criterion>,
    /// The check failed before it could judge (bad input, simulator fault, no summary): why.
    pub error: Option<String>,
    pub max_deviation_from_reference_m: Option<f64>,
    pub ape_rmse_m: Option<f64>,
    /// `Mistake::code()`s.
    pub mistakes: Vec<String>,
    /// The diagnosis, in words.
    pub sentences: Vec<String>,
    /// The program ran past `--timeout` and was stopped.
    pub timed_out: bool,
    /// The check's own exit code (0 pass, 1 fail, 2 bad input, 3 simulator, 130 interrupted).
    pub exit_code: Option<i32>,
    /// Wall-clock seconds the check took.
    pub wall_s: f64,
    /// Where its recording is.
    pub recording: Option<String>,
}

impl Graded {
    /// Passed every criterion.
    pub fn passed(&self) -> bool {
        self.error.is_none() && !self.criteria.is_empty() && self.criteria.iter().all(|c| c.passed)
    }

    /// `pass`, `fail`, `timeout` or `error`: the verdict column.
    pub fn verdict(&self) -> &'static str {
        if self.error.is_some() {
            "error"
        } else if self.timed_out {
            "timeout"
        } else if self.passed() {
            "pass"
        } else {
            "fail"
        }
    }

    /// (score, max score) under `rubric`: the points of the criteria that passed, of all the
    /// criteria judged. A check that could not judge scores 0 of what the judged ones of a
    /// default check would be worth.
    pub fn score(&self, rubric: &Rubric) -> (f64, f64) {
        if self.criteria.is_empty() {
            let max = [
                "estimate_published",
                "matches_reference",
                "heading_matches_reference",
                "program_exit",
            ]
            .iter()
            .map(|n| rubric.weight(n).points)
            .sum();
            return (0.0, max);
        }
        self.criteria.iter().fold((0.0, 0.0), |(s, m), c| {
            let w = rubric.weight(&c.name).points;
            (if c.passed { s + w } else { s }, m + w)
        })
    }

    fn first_failed(&self) -> Option<&Criterion> {
        self.criteria.iter().find(|c| !c.passed)
    }
}

/// Characters XML 1.0 cannot carry at all, even escaped (most C0 controls — a program's output
/// may contain them): each becomes U+FFFD.
fn xml_safe(text: &str) -> String {
    text.chars()
        .map(|c| match c {
            '\t' | '\n' | '\r' => c,
            c if (c as u32) < 0x20 || c == '\u{FFFE}' || c == '\u{FFFF}' => '\u{FFFD}',
            c => c,
        })
        .collect()
}

/// JUnit XML: `<testsuites>` with one `<testsuite>` per submission, one `<testcase>` per
/// criterion (classname `odolab.check.<submission>`), a `<failure>` carrying the criterion's
/// detail and the diagnosis, an `<error>` test case `check` for a check that could not judge,
/// and the diagnosis as the suite's `<system-out>`.
pub fn junit(results: &[Graded], rubric: &Rubric) -> String {
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    write_junit(&mut w, results, rubric).expect("writing to memory cannot fail");
    String::from_utf8(w.into_inner()).expect("quick-xml writes UTF-8")
}

fn write_junit(w: &mut Writer<Vec<u8>>, results: &[Graded], rubric: &Rubric) -> io::Result<()> {
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))?;
    let cases = |g: &Graded| g.criteria.len().max(1);
    let failures = |g: &Graded| g.criteria.iter().filter(|c| !c.passed).count();
    let errors = |g: &Graded| usize::from(g.error.is_some());
    let total_time: f64 = results.iter().map(|g| g.wall_s).sum();
    w.create_element("testsuites")
        .with_attribute(("name", "odolab check"))
        .with_attribute((
            "tests",
            results
                .iter()
                .map(cases)
                .sum::<usize>()
                .to_string()
                .as_str(),
        ))
        .with_attribute((
            "failures",
            results
                .iter()
                .map(failures)
                .sum::<usize>()
                .to_string()
                .as_str(),
        ))
        .with_attribute((
            "errors",
            results
                .iter()
                .map(errors)
                .sum::<usize>()
                .to_string()
                .as_str(),
        ))
        .with_attribute(("time", format!("{total_time:.3}").as_str()))
        .write_inner_content(|w| {
            for g in results {
                let (score, max) = g.score(rubric);
                let name = xml_safe(&g.name);
                let classname = format!("odolab.check.{name}");
                let diagnosis = xml_safe(&g.sentences.join("\n"));
                w.create_element("testsuite")
                    .with_attribute(("name", name.as_str()))
                    .with_attribute(("tests", cases(g).to_string().as_str()))
                    .with_attribute(("failures", failures(g).to_string().as_str()))
                    .with_attribute(("errors", errors(g).to_string().as_str()))
                    .with_attribute(("skipped", "0"))
                    .with_attribute(("time", format!("{:.3}", g.wall_s).as_str()))
                    .write_inner_content(|w| {
                        w.create_element("properties").write_inner_content(|w| {
                            for (k, v) in [
                                ("program", xml_safe(&g.path)),
                                ("verdict", g.verdict().to_owned()),
                                ("score", format!("{score}")),
                                ("max_score", format!("{max}")),
                            ] {
                                w.create_element("property")
                                    .with_attribute(("name", k))
                                    .with_attribute(("value", v.as_str()))
                                    .write_empty()?;
                            }
                            Ok(())
                        })?;
                        if let Some(error) = &g.error {
                            w.create_element("testcase")
                                .with_attribute(("name", "check"))
                                .with_attribute(("classname", classname.as_str()))
                                .with_attribute(("time", format!("{:.3}", g.wall_s).as_str()))
                                .write_inner_content(|w| {
                                    let msg = xml_safe(error);
                                    w.create_element("error")
                                        .with_attribute(("message", msg.as_str()))
                                        .with_attribute(("type", "check"))
                                        .write_text_content(BytesText::new(&msg))?;
                                    Ok(())
                                })?;
                        }
                        for c in &g.criteria {
                            let title = xml_safe(&rubric.weight(&c.name).title);
                            let detail = xml_safe(&c.detail);
                            let case = w
                                .create_element("testcase")
                                .with_attribute(("name", format!("{} — {title}", c.name).as_str()))
                                .with_attribute(("classname", classname.as_str()))
                                .with_attribute(("time", "0"));
                            if c.passed {
                                case.write_inner_content(|w| {
                                    w.create_element("system-out")
                                        .write_text_content(BytesText::new(&detail))?;
                                    Ok(())
                                })?;
                            } else {
                                case.write_inner_content(|w| {
                                    let body = format!("{detail}\n\n{diagnosis}");
                                    w.create_element("failure")
                                        .with_attribute(("message", detail.as_str()))
                                        .with_attribute(("type", "criterion"))
                                        .write_text_content(BytesText::new(&body))?;
                                    Ok(())
                                })?;
                            }
                        }
                        w.create_element("system-out")
                            .write_text_content(BytesText::new(&diagnosis))?;
                        Ok(())
                    })?;
            }
            Ok(())
        })?;
    Ok(())
}

/// Gradescope's autograder `results.json` for one submission: `score`, `output` (the
/// diagnosis), and one test per criterion with `name`, `score`, `max_score`, `status`, `output`.
pub fn gradescope(g: &Graded, rubric: &Rubric) -> Value {
    let (score, _) = g.score(rubric);
    let mut tests: Vec<Value> = Vec::new();
    if let Some(error) = &g.error {
        tests.push(json!({
            "name": "The check ran",
            "score": 0.0,
            "max_score": 0.0,
            "status": "failed",
            "output": error,
        }));
    }
    for c in &g.criteria {
        let w = rubric.weight(&c.name);
        tests.push(json!({
            "name": w.title,
            "number": c.name,
            "score": if c.passed { w.points } else { 0.0 },
            "max_score": w.points,
            "status": if c.passed { "passed" } else { "failed" },
            "output": c.detail,
        }));
    }
    if g.criteria.is_empty() {
        // Not judged: the criteria a check always has, each failed, so the maximum is visible.
        for name in [
            "estimate_published",
            "matches_reference",
            "heading_matches_reference",
            "program_exit",
        ] {
            let w = rubric.weight(name);
            tests.push(json!({
                "name": w.title,
                "number": name,
                "score": 0.0,
                "max_score": w.points,
                "status": "failed",
                "output": "not judged: the check could not run",
            }));
        }
    }
    json!({
        "score": score,
        "output": g.sentences.join("\n"),
        "tests": tests,
    })
}

/// The grades CSV's header.
pub const CSV_HEADER: [&str; 14] = [
    "submission",
    "verdict",
    "score",
    "max_score",
    "max_deviation_from_reference_m",
    "ape_trans_rmse_m",
    "first_failed",
    "mistakes",
    "diagnosis",
    "timed_out",
    "exit_code",
    "wall_s",
    "recording",
    "program",
];

/// The grades CSV: one row per submission (RFC 4180 quoting, by the `csv` crate).
pub fn grades_csv(results: &[Graded], rubric: &Rubric) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(CSV_HEADER).expect("in memory");
    let opt = |v: Option<f64>| v.map(|v| format!("{v:e}")).unwrap_or_default();
    for g in results {
        let (score, max) = g.score(rubric);
        let first = g
            .first_failed()
            .map(|c| c.name.clone())
            .or_else(|| g.error.as_ref().map(|_| "check".to_owned()))
            .unwrap_or_default();
        let diagnosis = match &g.error {
            Some(e) => e.clone(),
            None => g.sentences.join(" "),
        };
        w.write_record([
            g.name.clone(),
            g.verdict().to_owned(),
            format!("{score}"),
            format!("{max}"),
            opt(g.max_deviation_from_reference_m),
            opt(g.ape_rmse_m),
            first,
            g.mistakes.join(";"),
            diagnosis,
            g.timed_out.to_string(),
            g.exit_code.map(|c| c.to_string()).unwrap_or_default(),
            format!("{:.2}", g.wall_s),
            g.recording.clone().unwrap_or_default(),
            g.path.clone(),
        ])
        .expect("in memory");
    }
    String::from_utf8(w.into_inner().expect("in memory")).expect("UTF-8 in, UTF-8 out")
}

/// The rows as JSON (`--each --summary FILE.json`): one object per submission, the CSV's columns
/// with numbers as numbers and the criteria in full.
pub fn grades_json(results: &[Graded], rubric: &Rubric) -> Value {
    Value::Array(
        results
            .iter()
            .map(|g| {
                let (score, max) = g.score(rubric);
                json!({
                    "submission": g.name,
                    "program": g.path,
                    "verdict": g.verdict(),
                    "score": score,
                    "max_score": max,
                    "max_deviation_from_reference_m": g.max_deviation_from_reference_m,
                    "ape_trans_rmse_m": g.ape_rmse_m,
                    "mistakes": g.mistakes,
                    "diagnosis": g.sentences,
                    "error": g.error,
                    "timed_out": g.timed_out,
                    "exit_code": g.exit_code,
                    "wall_s": g.wall_s,
                    "recording": g.recording,
                    "criteria": g.criteria.iter().map(|c| json!({
                        "name": c.name, "passed": c.passed, "detail": c.detail
                    })).collect::<Vec<_>>(),
                })
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn criterion(name: &str, passed: bool, detail: &str) -> Criterion {
        Criterion {
            name: name.to_owned(),
            passed,
            detail: detail.to_owned(),
        }
    }

    fn alice() -> Graded {
        Graded {
            name: "alice".to_owned(),
            path: "submissions/alice/odometry.py".to_owned(),
            criteria: vec![
                criterion("estimate_published", true, "401 estimates published"),
                criterion(
                    "matches_reference",
                    false,
                    "max deviation 3.1e-2 m > 1e-6 m",
                ),
                criterion("program_exit", true, "exited with status 0"),
            ],
            error: None,
            max_deviation_from_reference_m: Some(0.031),
            ape_rmse_m: Some(0.2),
            mistakes: vec!["wheels_swapped".to_owned()],
            sentences: vec![
                "Implementation error: <x> & \"y\" 'z'".to_owned(),
                "Left and right wheels are swapped,\nsee\u{1b}[0m".to_owned(),
            ],
            timed_out: false,
            exit_code: Some(1),
            wall_s: 2.5,
            recording: Some("grades/alice.rrd".to_owned()),
        }
    }

    fn bob_error() -> Graded {
        Graded {
            name: "bob".to_owned(),
            path: "submissions/bob/odometry.py".to_owned(),
            criteria: vec![],
            error: Some("odolab: the twin's port 23000 is taken".to_owned()),
            max_deviation_from_reference_m: None,
            ape_rmse_m: None,
            mistakes: vec![],
            sentences: vec![],
            timed_out: false,
            exit_code: Some(3),
            wall_s: 0.1,
            recording: None,
        }
    }

    #[test]
    fn scores_by_the_rubric() {
        let r = Rubric::parse("[points]\nestimate_published = 1\nmatches_reference = 6\n").unwrap();
        // Published (1) passed, matches (6) failed, program_exit not in the rubric (0).
        assert_eq!(alice().score(&r), (1.0, 7.0));
        assert_eq!(alice().score(&Rubric::default()), (2.0, 3.0));
        assert_eq!(bob_error().score(&Rubric::default()), (0.0, 4.0));
        assert_eq!(alice().verdict(), "fail");
        assert_eq!(bob_error().verdict(), "error");
    }

    #[test]
    fn junit_by_hand() {
        let xml = junit(&[alice(), bob_error()], &Rubric::default());
        // Counts: alice 3 cases, 1 failure; bob 1 case (the error).
        assert!(
            xml.contains(
                r#"<testsuites name="odolab check" tests="4" failures="1" errors="1" time="2.600">"#
            ),
            "{xml}"
        );
        assert!(xml.contains(
            r#"<testsuite name="alice" tests="3" failures="1" errors="0" skipped="0" time="2.500">"#
        ));
        assert!(xml.contains(r#"classname="odolab.check.alice""#));
        // Markup and quotes escaped; the ESC control character replaced (XML cannot carry it).
        assert!(
            xml.contains("&lt;x&gt; &amp; &quot;y&quot; &apos;z&apos;"),
            "{xml}"
        );
        assert!(!xml.contains('\u{1b}'));
        assert!(xml.contains("see\u{FFFD}[0m"));
        assert!(
            xml.contains(
                r#"<failure message="max deviation 3.1e-2 m &gt; 1e-6 m" type="criterion">"#
            ),
            "{xml}"
        );
        assert!(
            xml.contains(
                r#"<error message="odolab: the twin&apos;s port 23000 is taken" type="check">"#
            ),
            "{xml}"
        );
        assert!(xml.starts_with(r#"<?xml version="1.0" encoding="UTF-8"?>"#));
    }

    #[test]
    fn gradescope_by_hand() {
        let r = Rubric::parse("[points]\nestimate_published = 1\nmatches_reference = 6\n").unwrap();
        let v = gradescope(&alice(), &r);
        assert_eq!(v["score"], 1.0);
        let tests = v["tests"].as_array().unwrap();
        assert_eq!(tests.len(), 3);
        assert_eq!(tests[1]["max_score"], 6.0);
        assert_eq!(tests[1]["score"], 0.0);
        assert_eq!(tests[1]["status"], "failed");
        assert_eq!(tests[1]["output"], "max deviation 3.1e-2 m > 1e-6 m");
        assert_eq!(
            tests[1]["name"],
            "The estimate matches odolab's reference from the same wheel readings"
        );
        let v = gradescope(&bob_error(), &r);
        assert_eq!(v["score"], 0.0);
        assert_eq!(
            v["tests"][0]["output"],
            "odolab: the twin's port 23000 is taken"
        );
    }

    #[test]
    fn csv_rows_quote_what_needs_it() {
        let text = grades_csv(&[alice(), bob_error()], &Rubric::default());
        let mut r = csv::Reader::from_reader(text.as_bytes());
        assert_eq!(r.headers().unwrap(), CSV_HEADER.as_slice());
        let rows: Vec<csv::StringRecord> = r.records().map(Result::unwrap).collect();
        assert_eq!(rows.len(), 2);
        assert_eq!(&rows[0][0], "alice");
        assert_eq!(&rows[0][1], "fail");
        assert_eq!(&rows[0][2], "2");
        assert_eq!(&rows[0][4], "3.1e-2");
        assert_eq!(&rows[0][6], "matches_reference");
        assert_eq!(&rows[0][7], "wheels_swapped");
        // The diagnosis with its quote, comma and newline comes back whole.
        assert!(rows[0][8].contains("\"y\" 'z' Left and right wheels are swapped,\nsee"));
        assert_eq!(&rows[1][1], "error");
        assert_eq!(&rows[1][6], "check");
        assert_eq!(&rows[1][10], "3");
    }
}
