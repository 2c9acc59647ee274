//! A recording as a source: [`Replay`] yields the samples a run recorded (`raw/sample`), with
//! its restarts where the run restarted and, unless the replay sets ROT_DEG, TX, TY itself, the
//! run's live parameter changes before the steps they applied to. Through the same estimator and
//! sinks as a live run, unchanged settings reproduce the recording's every value.

use super::{Geometry, Sample, SimEvent, Simulator, SourceProvenance};
use crate::frames::ExperimentParams;
use crate::recording::RawRun;

pub struct Replay {
    run: RawRun,
    recording: String,
    /// The next step to yield.
    next: usize,
    /// Replay the run's own parameter changes (false: the replay's settings hold throughout).
    follow_parameters: bool,
    params: ExperimentParams,
}

impl Replay {
    pub fn new(run: RawRun, recording: String, follow_parameters: bool) -> Self {
        let params = run.steps[0].params;
        Self {
            run,
            recording,
            next: 1,
            follow_parameters,
            params,
        }
    }
}

impl Simulator for Replay {
    fn geometry(&self) -> Geometry {
        self.run.geometry
    }

    fn name(&self) -> String {
        "replay".to_owned()
    }

    fn describe(&self) -> String {
        format!(
            "replay of {} ({} steps recorded by odolab {}{})",
            self.recording,
            self.run.steps.len() - 1,
            self.run.odolab_version,
            self.run
                .source
                .as_ref()
                .map_or(String::new(), |s| format!(" from: {s}"))
        )
    }

    fn provenance(&self) -> SourceProvenance {
        SourceProvenance::Replay {
            recording: self.recording.clone(),
            recorded_source: self.run.source.clone(),
        }
    }

    fn initial(&mut self) -> anyhow::Result<Sample> {
        Ok(self.run.steps[0].sample)
    }

    fn step(&mut self) -> anyhow::Result<SimEvent> {
        let Some(s) = self.run.steps.get(self.next) else {
            return Ok(SimEvent::Stopped);
        };
        let previous = self.run.steps[self.next - 1].segment;
        self.next += 1;
        Ok(if s.segment != previous {
            SimEvent::Restarted(s.sample)
        } else {
            SimEvent::Sample(s.sample)
        })
    }

    fn scheduled_parameters(&mut self) -> Option<ExperimentParams> {
        let s = self.run.steps.get(self.next)?;
        (self.follow_parameters && s.params != self.params).then(|| {
            self.params = s.params;
            s.params
        })
    }
}
