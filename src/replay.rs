//! Computes a recorded run again from its raw measurements ([`RawRun`]): the same estimator
//! the run used, fed the same samples with the same settings, restarts and parameter changes,
//! gives the very same records (the estimator is deterministic and the samples are stored as
//! f64). Pure: no I/O.

use crate::estimator::{Estimator, EstimatorConfig, StepRecord};
use crate::frames::ExperimentParams;
use crate::recording::RawRun;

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
