//! The check's sink, beside the run's: pairs each record of the loop (GT and the reference
//! odometry) with what the program published at that step, measures the student's estimate
//! (its APE and RPE against GT, evo's definitions, with `metrics`; its distance from the
//! reference), shows it (`viz::check`), keeps every step for the diagnosis, and at the end —
//! before the recording is closed — waits for the program, judges, and shows the verdict.

use super::observe::StudentStep;
use super::program::{Exit, Line, Stream};
use super::trace::{ObservedStep, Published};
use crate::estimator::StepRecord;
use crate::frames::{Experiments, Pose2, wrap_pi};
use crate::metrics::RunSummary;
use crate::metrics::standard::{StandardAccumulator, StandardMetrics};
use crate::pipeline::Sink;
use crate::viz::check::{CheckView, YoursFrame};
use crossbeam_channel::Receiver;
use std::time::Duration;

/// The end of the check, run in [`Sink::finish`] while the recording is still open: stop what
/// is still running, wait for the program, judge; returns the markdown the viewer shows.
pub type Conclude = Box<dyn FnOnce(&[ObservedStep]) -> String + Send>;

pub struct CheckSink {
    students: Receiver<StudentStep>,
    lines: Receiver<Line>,
    view: Option<CheckView>,
    experiments: Experiments,
    metrics: StandardAccumulator,
    steps: Vec<ObservedStep>,
    /// The last pose drawn, and E1–E3 then (the next segments start there).
    previous: Option<Pose2>,
    previous_experiments: Option<[([f64; 2], [f64; 2]); 3]>,
    poses: u64,
    max_deviation: Option<f64>,
    conclude: Option<Conclude>,
    lines_seen: u64,
}

/// How far back (steps) an estimate's t is looked for, and how near a step's sim time it must
/// be (the diagnosis pairs the same way).
const PAIRING_STEPS_BACK: usize = 3;
const PAIRING_TOLERANCE_S: f64 = 1e-6;

/// How long a record waits for its step's publication (sent before the record, so at once
/// unless something is badly wrong).
const PUBLICATION_PATIENCE: Duration = Duration::from_secs(5);

impl CheckSink {
    pub fn new(
        students: Receiver<StudentStep>,
        lines: Receiver<Line>,
        view: Option<CheckView>,
        experiments: Experiments,
        conclude: Conclude,
    ) -> Self {
        Self {
            students,
            lines,
            view,
            experiments,
            metrics: StandardAccumulator::default(),
            steps: Vec::new(),
            previous: None,
            previous_experiments: None,
            poses: 0,
            max_deviation: None,
            conclude: Some(conclude),
            lines_seen: 0,
        }
    }

    /// Every step observed, in order.
    pub fn steps(&self) -> &[ObservedStep] {
        &self.steps
    }

    /// The student's APE/RPE against GT over the steps it published a pose at.
    pub fn metrics(&self) -> StandardMetrics {
        self.metrics.metrics()
    }

    /// Steps with a published pose.
    pub fn poses(&self) -> u64 {
        self.poses
    }

    /// The program's output lines so far.
    pub fn lines_seen(&self) -> u64 {
        self.lines_seen
    }

    fn student_of(&mut self, step: u64) -> Option<StudentStep> {
        loop {
            match self.students.recv_timeout(PUBLICATION_PATIENCE) {
                Ok(s) if s.step == step => return Some(s),
                // An older one (never the case: sent in order, one per record).
                Ok(s) if s.step < step => continue,
                _ => return None,
            }
        }
    }

    /// The reference and GT an estimate published with time `t` is compared with: those of the
    /// step whose sim time `t` names (the publishing contract; evo pairs by time too), this one
    /// or up to [`PAIRING_STEPS_BACK`] before — a program that does not step publishes after the
    /// twin moved on. None when no step is at `t` (a clock of the program's own: the step seen
    /// is used, and the diagnosis aligns the whole track at the end).
    fn at_time(&self, t: f64, rec: &StepRecord) -> Option<(Pose2, Pose2)> {
        if (rec.t - t).abs() <= PAIRING_TOLERANCE_S {
            return Some((rec.odo, rec.gt));
        }
        self.steps
            .iter()
            .rev()
            .take(PAIRING_STEPS_BACK)
            .find(|s| (s.sim_time - t).abs() <= PAIRING_TOLERANCE_S)
            .map(|s| (s.reference, s.gt))
    }

    fn log_lines(&mut self) -> anyhow::Result<()> {
        let lines: Vec<Line> = self.lines.try_iter().collect();
        self.lines_seen += lines.len() as u64;
        if let Some(view) = &self.view {
            for l in lines {
                view.log_line(l.sim_time, l.step, &l.text, l.stream == Stream::Stderr)?;
            }
        }
        Ok(())
    }
}

impl Sink for CheckSink {
    fn record(&mut self, rec: &StepRecord) -> anyhow::Result<()> {
        let student = self.student_of(rec.step);
        let published = student.map(|s| s.published).unwrap_or_default();
        let reads = student.map(|s| s.reads).unwrap_or_default();
        let estimate = published.estimate(rec.t);
        let pose = estimate.map(|(_, p)| p);
        let points = published.experiment_points();
        let mut frame = YoursFrame {
            t: rec.t,
            step: rec.step,
            pose,
            previous: self.previous,
            ape: None,
            reference_ape: (rec.odo.position() - rec.gt.position()).length(),
            deviation: None,
            yaw_deviation_deg: None,
            experiments: None,
            previous_experiments: self.previous_experiments,
            label: None,
        };
        if let Some((t, p)) = estimate {
            let (reference, gt) = self.at_time(t, rec).unwrap_or((rec.odo, rec.gt));
            let deviation = (p.position() - reference.position()).length();
            frame.deviation = Some(deviation);
            frame.ape = Some((p.position() - gt.position()).length());
            frame.yaw_deviation_deg = Some(wrap_pi(p.yaw - reference.yaw).abs().to_degrees());
            frame.label = self.view.as_mut().and_then(|v| {
                v.place_label(
                    rec.step,
                    p.position(),
                    rec.gt.position(),
                    rec.odo.position(),
                )
            });
            self.max_deviation = Some(self.max_deviation.map_or(deviation, |m| m.max(deviation)));
            self.metrics.add(&StepRecord { odo: p, gt, ..*rec });
            self.poses += 1;
            if let Some(e) = points {
                let correct = self.experiments.apply(p.position());
                frame.experiments =
                    Some([(e[0], correct.e1), (e[1], correct.e2), (e[2], correct.e3)]);
            }
        }
        self.steps.push(ObservedStep {
            step: rec.step,
            sim_time: rec.t,
            gt: rec.gt,
            reference: rec.odo,
            omega_read: reads.omega_read(),
            angle_read: reads.angle_read(),
            commanded: reads.commanded(),
            student: estimate.map(|(t, pose)| Published { t, pose }),
            student_experiments: points,
        });
        if let Some(view) = &self.view {
            view.log(&frame)?;
        }
        if pose.is_some() {
            self.previous = pose;
        }
        if frame.experiments.is_some() {
            self.previous_experiments = frame.experiments;
        }
        self.log_lines()
    }

    fn segment_break(&mut self) -> anyhow::Result<()> {
        if let Some(view) = &mut self.view {
            view.break_paths();
        }
        self.previous = None;
        self.previous_experiments = None;
        self.metrics.restart();
        Ok(())
    }

    fn finish(&mut self, _summary: &RunSummary) -> anyhow::Result<()> {
        let markdown = self.conclude.take().map(|c| c(&self.steps));
        // What the program wrote up to its exit.
        self.log_lines()?;
        if let (Some(view), Some(md)) = (&self.view, markdown) {
            view.log_diagnosis(&md)?;
        }
        if let Some(view) = self.view.take() {
            view.finish();
        }
        Ok(())
    }
}

/// The program's exit as the verdict sees it: a criterion of its own.
pub fn exit_criterion(exit: &Exit) -> (bool, String) {
    (exit.success(), exit.describe())
}

/// The check's sinks as the loop's one sink: the recording (`run`'s viewer sink: GT, the
/// reference, every tab) and the check's beside it, which logs into the recording's streams —
/// so it finishes first, while the recording is still open.
pub struct CheckSinks {
    pub recording: crate::viz::sink::RerunSink,
    pub check: CheckSink,
}

impl Sink for CheckSinks {
    fn record(&mut self, rec: &StepRecord) -> anyhow::Result<()> {
        self.recording.record(rec)?;
        self.check.record(rec)
    }

    fn segment_break(&mut self) -> anyhow::Result<()> {
        self.recording.segment_break()?;
        self.check.segment_break()
    }

    fn finish(&mut self, summary: &RunSummary) -> anyhow::Result<()> {
        // Both finish even if one fails: each flushes what it holds.
        let check = self.check.finish(summary);
        let recording = self.recording.finish(summary);
        check.and(recording)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::observe::{Publication, Reads};
    use crate::frames::PoseError;

    fn record(step: u64, t: f64, gt: Pose2) -> StepRecord {
        StepRecord {
            step,
            t,
            elapsed: t,
            dt: 0.05,
            odo: gt,
            gt,
            initial_world: Pose2::ORIGIN,
            error: PoseError::between(gt, gt),
            sample: crate::sim::Sample::default(),
            experiments: crate::frames::ExperimentPoints::default(),
            covariance: Default::default(),
        }
    }

    #[test]
    fn an_estimate_is_compared_with_the_step_its_published_t_names() {
        let (students_tx, students) = crossbeam_channel::unbounded();
        let (_lines_tx, lines) = crossbeam_channel::unbounded();
        let experiments = crate::frames::ExperimentParams {
            rot_deg: 90.0,
            tx: 2.0,
            ty: 3.0,
        }
        .transforms();
        let mut sink = CheckSink::new(
            students,
            lines,
            None,
            experiments,
            Box::new(|_| String::new()),
        );
        let publish = |step: u64, sim_time: f64, pose: [f64; 4]| StudentStep {
            step,
            sim_time,
            published: Publication {
                pose: Some(pose),
                ..Publication::default()
            },
            reads: Reads::default(),
        };
        // GT (= the reference) at x = 0, 1, 2 m at t = 0, 0.05, 0.1 s. An unstepped program
        // publishes each step's pose one step late: at step 1 the pose of t = 0, at step 2
        // that of t = 0.05 — exactly right for the t it names.
        let at = |x: f64| Pose2::new(x, 0.0, 0.0);
        students_tx
            .send(publish(0, 0.0, [0.0, 0.0, 0.0, 0.0]))
            .unwrap();
        sink.record(&record(0, 0.0, at(0.0))).unwrap();
        students_tx
            .send(publish(1, 0.05, [0.0, 0.0, 0.0, 0.0]))
            .unwrap();
        sink.record(&record(1, 0.05, at(1.0))).unwrap();
        students_tx
            .send(publish(2, 0.1, [0.05, 1.0, 0.0, 0.0]))
            .unwrap();
        sink.record(&record(2, 0.1, at(2.0))).unwrap();
        // Paired by the step seen, the APE would be 1 m at steps 1 and 2; paired by t, 0.
        let m = sink.metrics();
        assert_eq!(sink.poses(), 3);
        assert_eq!(m.ape_trans.map(|s| s.max), Some(0.0), "{m:?}");
        // The difference from the reference (here GT's) is paired the same way.
        assert_eq!(sink.max_deviation, Some(0.0));
        // A t that names no step (a clock of the program's own, here 7 s) is compared at the
        // step seen: (3, 4) against step 3's (3, 0), 4 m.
        students_tx
            .send(publish(3, 0.15, [7.0, 3.0, 4.0, 0.0]))
            .unwrap();
        sink.record(&record(3, 0.15, at(3.0))).unwrap();
        let m = sink.metrics();
        assert_eq!(m.ape_trans.map(|s| s.max), Some(4.0), "{m:?}");
        assert_eq!(sink.max_deviation, Some(4.0));
    }
}
