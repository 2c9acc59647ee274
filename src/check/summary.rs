//! What a check concludes, and how it is told: the verdict with the program's own exit as one
//! more criterion, the text printed at the end, the markdown in the viewer, and the `--summary`
//! JSON — `run`'s keys for the reference, the student's APE/RPE under the same keys prefixed
//! `student_`, and the check's own keys (README / docs/src/reference/summary-json.md).

use super::diagnosis::Diagnosis;
use super::program::Exit;
use super::trace::CheckTrace;
use super::verdict::{Thresholds, Verdict, program_exit};
use crate::metrics::RunSummary;
use crate::metrics::standard::StandardMetrics;
use crate::report::{Provenance, Report};
use serde_json::{Map, Value, json};

/// What became of the program, for the verdict.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ProgramEnd {
    /// No program was run (`watch`): no criterion about it.
    NotRun,
    /// It ended so.
    Ended(Exit),
    /// odolab could not tell (it could not wait for it).
    Unknown,
}

/// The diagnosis and the verdict of one check.
#[derive(Debug, Clone)]
pub struct Conclusion {
    pub diagnosis: Diagnosis,
    pub verdict: Verdict,
    /// How the program ended (None: odolab could not tell).
    pub exit: Option<Exit>,
    pub reference_integrator: &'static str,
}

impl Conclusion {
    /// Diagnoses and judges `trace`; the program's exit is a criterion of the verdict.
    pub fn judge(trace: &CheckTrace, thresholds: &Thresholds, program: ProgramEnd) -> Self {
        let diagnosis = super::diagnosis::diagnose(trace);
        let mut verdict = super::verdict::judge(trace, &diagnosis, thresholds);
        let exit = match program {
            ProgramEnd::NotRun => None,
            ProgramEnd::Ended(e) => {
                let mut c = program_exit(e.code(), matches!(e, Exit::TimedOut { .. }));
                // odolab's own words: they say who stopped it and why.
                c.detail = e.describe();
                verdict.push(c);
                Some(e)
            }
            ProgramEnd::Unknown => {
                verdict.push(program_exit(None, false));
                None
            }
        };
        Conclusion {
            diagnosis,
            verdict,
            exit,
            reference_integrator: trace.integrator.name(),
        }
    }

    /// `watch`: how many steps were seen of how many, as the diagnosis's last sentence.
    pub fn note_coverage(&mut self, seen: u64, total: u64) {
        self.diagnosis.sentences.push(format!(
            "odolab watched {seen} of the {total} steps the simulation made ({} missed between \
             two of its polls); the reference integrates the steps seen{}.",
            total.saturating_sub(seen),
            if seen < total {
                ", so it differs from an estimate made from every step (with --input encoder \
                 it stays exact across the gaps)"
            } else {
                ""
            }
        ));
    }

    /// 0 on pass, 1 on a failed verdict.
    pub fn exit_code(&self) -> u8 {
        if self.verdict.pass { 0 } else { 1 }
    }

    /// The first failed criterion, as one line (None on pass).
    pub fn failure_line(&self) -> Option<String> {
        let c = self.verdict.first_failed()?;
        Some(format!("FAIL — {}: {}", c.name, c.detail))
    }

    /// The diagnosis and verdict for the viewer.
    pub fn to_markdown(&self) -> String {
        let mut md = format!(
            "## Verdict: **{}**\n\n",
            if self.verdict.pass { "PASS" } else { "FAIL" }
        );
        for c in &self.verdict.criteria {
            md.push_str(&format!(
                "- {} **{}**: {}\n",
                if c.passed { "✔" } else { "✘" },
                c.name,
                c.detail
            ));
        }
        md.push_str("\n## Diagnosis\n\n");
        for s in &self.diagnosis.sentences {
            md.push_str(&format!("- {s}\n"));
        }
        md
    }
}

/// Everything the end of a check reports.
pub struct CheckReport<'a> {
    /// The reference odometry's summary (`run`'s).
    pub summary: &'a RunSummary,
    pub provenance: &'a Provenance,
    /// The student's estimate against GT, over the steps it published a pose at.
    pub student: StandardMetrics,
    pub student_poses: u64,
    pub conclusion: &'a Conclusion,
    pub thresholds: &'a Thresholds,
    pub command: &'a [String],
    /// What ended the check.
    pub ended: String,
    pub program_lines: u64,
}

impl CheckReport<'_> {
    /// The lines printed after the reference's summary.
    pub fn to_text(&self) -> String {
        let c = self.conclusion;
        let mut out = String::new();
        out.push_str(&format!(
            "your estimate: {} poses published (of {} steps)",
            self.student_poses,
            self.summary.steps + 1
        ));
        if let Some(ape) = self.student.ape_trans {
            out.push_str(&format!(
                "; APE against GT: rmse {:.6} m, max {:.6} m",
                ape.rmse, ape.max
            ));
        }
        if let Some(rpe) = self.student.rpe_trans {
            out.push_str(&format!("; RPE (1 frame) rmse {:.6} m", rpe.rmse));
        }
        out.push('\n');
        match c.diagnosis.max_deviation_from_reference_m {
            Some(d) => out.push_str(&format!(
                "largest distance from the reference (same readings, {}): {d:.3e} m\n",
                c.reference_integrator
            )),
            None => out.push_str("nothing was published: no distance from the reference\n"),
        }
        match (&c.exit, self.command.is_empty()) {
            (_, true) => out.push_str(&format!("watching ended: {}\n", self.ended)),
            (Some(e), false) => out.push_str(&format!(
                "the check ended: {}; {}\n",
                self.ended,
                e.describe()
            )),
            (None, false) => out.push_str(&format!(
                "the check ended: {}; the program's end is unknown\n",
                self.ended
            )),
        }
        out.push_str("diagnosis:\n");
        for s in &c.diagnosis.sentences {
            out.push_str(&format!("  - {s}\n"));
        }
        out.push_str(&format!(
            "verdict: {}\n",
            if c.verdict.pass { "PASS" } else { "FAIL" }
        ));
        for cr in &c.verdict.criteria {
            out.push_str(&format!(
                "  {} {}: {}\n",
                if cr.passed { "pass" } else { "FAIL" },
                cr.name,
                cr.detail
            ));
        }
        out
    }

    /// The `--summary` JSON.
    pub fn to_json(&self) -> anyhow::Result<String> {
        self.to_json_with(json!({}))
    }

    /// The `--summary` JSON with more keys (`watch`'s coverage).
    pub fn to_json_with(&self, more: Value) -> anyhow::Result<String> {
        let base = serde_json::to_value(Report {
            provenance: self.provenance,
            summary: self.summary,
            compare: None,
        })?;
        let Value::Object(mut map) = base else {
            anyhow::bail!("the run's summary is not a JSON object")
        };
        let Value::Object(student) = serde_json::to_value(&self.student)? else {
            anyhow::bail!("the student's metrics are not a JSON object")
        };
        for (k, v) in student {
            map.insert(format!("student_{k}"), v);
        }
        let c = self.conclusion;
        let mut extra = Map::new();
        extra.insert("student_poses".into(), json!(self.student_poses));
        extra.insert(
            "student_max_deviation_from_reference_m".into(),
            json!(c.diagnosis.max_deviation_from_reference_m),
        );
        extra.insert("reference_integrator".into(), json!(c.reference_integrator));
        extra.insert("reference_input".into(), json!(self.provenance.input));
        extra.insert("diagnosis".into(), json!(c.diagnosis.sentences));
        extra.insert(
            "mistakes".into(),
            json!(
                c.diagnosis
                    .mistakes
                    .iter()
                    .map(|m| m.code())
                    .collect::<Vec<_>>()
            ),
        );
        extra.insert(
            "verdict".into(),
            json!(if c.verdict.pass { "pass" } else { "fail" }),
        );
        extra.insert(
            "criteria".into(),
            Value::Array(
                c.verdict
                    .criteria
                    .iter()
                    .map(|cr| json!({"name": cr.name, "passed": cr.passed, "detail": cr.detail}))
                    .collect(),
            ),
        );
        extra.insert(
            "thresholds".into(),
            json!({
                "max_deviation_from_reference_m": self.thresholds.max_deviation_from_reference_m,
                "max_ape_rmse_m": self.thresholds.max_ape_rmse_m,
                "require_experiments": self.thresholds.require_experiments,
            }),
        );
        extra.insert(
            "program".into(),
            json!({
                "command": self.command,
                "exit": c.exit.as_ref().map(Exit::describe),
                "exit_code": c.exit.as_ref().and_then(Exit::code),
                "exited_normally": c.exit.as_ref().is_some_and(Exit::success),
                "timed_out": matches!(c.exit, Some(Exit::TimedOut { .. })),
                "output_lines": self.program_lines,
            }),
        );
        extra.insert("ended_by".into(), json!(self.ended));
        if !self.command.is_empty() {
            map.extend(extra);
        } else {
            extra.remove("program");
            map.extend(extra);
        }
        if let Value::Object(more) = more {
            map.extend(more);
        }
        Ok(serde_json::to_string_pretty(&Value::Object(map))? + "\n")
    }
}
