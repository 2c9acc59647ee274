//! A recorded run again, from its raw measurements ([`RawRun`]), two ways (pure: no I/O):
//!
//! - [`records`]: the same estimator the run used, fed the same samples with the same
//!   settings, restarts and parameter changes, gives the very same records (the estimator is
//!   deterministic and the samples are stored as f64) — what `export` writes.
//! - [`Replay`], the recording as a source: it yields the samples the run recorded
//!   (`raw/sample`), with its restarts where the run restarted and, unless the replay sets
//!   ROT_DEG, TX, TY itself, the run's live parameter changes before the steps they applied to.
//!   Through the same estimator and sinks as a live run, unchanged settings reproduce the
//!   recording's every value (`odolab replay`, opened by `crate::source`).

use crate::estimator::{Estimator, EstimatorConfig, StepRecord};
use crate::frames::ExperimentParams;
use crate::recording::RawRun;
use crate::sim::{Geometry, Sample, SimEvent, Simulator, SourceProvenance};

/// A record computed again, with the segment it belongs to and the parameters in force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Replayed {
    pub record: StepRecord,
    pub segment: u64,
    pub params: ExperimentParams,
}

/// Every record of the run, in order, as the run computed them.
pub fn records(run: &RawRun) -> Vec<Replayed> {
    let mut out = Vec::with_capacity(run.steps.len());
    let Some(first) = run.steps.first() else {
        return out;
    };
    let config = EstimatorConfig {
        wheels: run.wheels,
        noise: run.noise,
        integrator: run.integrator,
        input: run.input,
        experiments: first.params.transforms(),
    };
    let (mut est, rec0) = Estimator::start(config, &first.sample);
    let (mut segment, mut params) = (first.segment, first.params);
    out.push(Replayed {
        record: rec0,
        segment,
        params,
    });
    for s in &run.steps[1..] {
        if s.params != params {
            params = s.params;
            est.set_experiments(params.transforms());
        }
        let record = if s.segment != segment {
            segment = s.segment;
            est.restart(&s.sample)
        } else {
            est.update(&s.sample)
        };
        out.push(Replayed {
            record,
            segment,
            params,
        });
    }
    out
}

/// A recording as a source; see the module's note.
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
