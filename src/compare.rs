//! `--compare`: the same measurements integrated with every integrator and input at once
//! (euler, rk2, exact × velocity, encoder), each with its own estimator and standard metrics,
//! side by side in the summary — and, with a viewer or file, each one's path and APE in the
//! recording (`compare/<variant>/…`, `plots/compare/<variant>`).
//!
//! A sink: it reads the sample every record carries and runs its own estimators, so the run's
//! main estimator and everything it feeds stay as they were.

use crate::estimator::{Estimator, EstimatorConfig, StepRecord};
use crate::frames::ExperimentParams;
use crate::metrics::RunSummary;
use crate::metrics::standard::{StandardAccumulator, StandardMetrics};
use crate::odometry::VARIANTS;
use crate::pipeline::Sink;
use crate::steering::Position;
use crate::viz::compare::CompareView;
use serde::Serialize;

/// One variant's results.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareRow {
    pub integrator: &'static str,
    pub input: &'static str,
    pub final_position_error_m: f64,
    #[serde(flatten)]
    pub metrics: StandardMetrics,
}

struct Variant {
    config: EstimatorConfig,
    estimator: Option<Estimator>,
    metrics: StandardAccumulator,
    last: Option<StepRecord>,
}

/// Receives every step's record; see the module's note.
pub struct Compare {
    variants: Vec<Variant>,
    restart_next: bool,
    /// Where each variant's steps are shown (None: the summary only).
    view: Option<CompareView>,
    /// This step's record of each variant.
    step: Vec<StepRecord>,
    rows: Vec<CompareRow>,
}

impl Compare {
    /// Variants of `base` (its geometry and experiments, each integrator and input).
    pub fn new(base: EstimatorConfig) -> Self {
        Self {
            variants: VARIANTS
                .iter()
                .map(|&(integrator, input)| Variant {
                    config: EstimatorConfig {
                        integrator,
                        input,
                        ..base
                    },
                    estimator: None,
                    metrics: StandardAccumulator::default(),
                    last: None,
                })
                .collect(),
            restart_next: false,
            view: None,
            step: Vec::with_capacity(VARIANTS.len()),
            rows: Vec::new(),
        }
    }

    /// Also shows every variant in the recording's streams.
    pub fn with_view(mut self, view: CompareView) -> Self {
        self.view = Some(view);
        self
    }

    /// The results, once the sink has finished.
    pub fn rows(&self) -> &[CompareRow] {
        &self.rows
    }
}

impl Sink for Compare {
    fn record(&mut self, rec: &StepRecord) -> anyhow::Result<()> {
        let restart = std::mem::take(&mut self.restart_next);
        self.step.clear();
        for v in &mut self.variants {
            let r = match &mut v.estimator {
                None => {
                    let (est, r) = Estimator::start(v.config, &rec.sample);
                    v.estimator = Some(est);
                    r
                }
                Some(est) if restart => {
                    v.metrics.restart();
                    est.restart(&rec.sample)
                }
                Some(est) => est.update(&rec.sample),
            };
            v.metrics.add(&r);
            v.last = Some(r);
            self.step.push(r);
        }
        match &mut self.view {
            Some(view) => view.log(&self.step),
            None => Ok(()),
        }
    }

    fn segment_break(&mut self) -> anyhow::Result<()> {
        self.restart_next = true;
        if let Some(view) = &mut self.view {
            view.break_paths();
        }
        Ok(())
    }

    fn experiment_changed(
        &mut self,
        params: ExperimentParams,
        _at: Position,
    ) -> anyhow::Result<()> {
        for v in &mut self.variants {
            if let Some(est) = &mut v.estimator {
                est.set_experiments(params.transforms());
            }
        }
        Ok(())
    }

    fn finish(&mut self, _summary: &RunSummary) -> anyhow::Result<()> {
        // Before the recording's own sink finishes (see `run::RunSinks`): the file must hold
        // the last steps, and close when that sink lets it go.
        if let Some(view) = self.view.take() {
            view.finish()?;
        }
        self.rows = self
            .variants
            .iter()
            .map(|v| CompareRow {
                integrator: v.config.integrator.name(),
                input: v.config.input.name(),
                final_position_error_m: v
                    .last
                    .map_or(0.0, |r| crate::metrics::ape::translation_error(r.odo, r.gt)),
                metrics: v.metrics.metrics(),
            })
            .collect();
        Ok(())
    }
}

/// The comparison as a terminal table.
pub fn table(rows: &[CompareRow]) -> String {
    let mut s = format!(
        "  {:<16} {:>12} {:>12} {:>14} {:>14} {:>13} {:>12}\n",
        "variant",
        "APE rmse m",
        "APE max m",
        "APE yaw rmse°",
        "RPE rmse m",
        "RPE rot rmse°",
        "final err m"
    );
    for r in rows {
        let m = &r.metrics;
        let g = |s: Option<crate::metrics::stats::Stats>,
                 f: fn(&crate::metrics::stats::Stats) -> f64| {
            s.as_ref()
                .map_or("-".to_owned(), |s| format!("{:.6}", f(s)))
        };
        let e = |s: Option<crate::metrics::stats::Stats>| {
            s.as_ref()
                .map_or("-".to_owned(), |s| format!("{:.4e}", s.rmse))
        };
        s.push_str(&format!(
            "  {:<16} {:>12} {:>12} {:>14} {:>14} {:>13} {:>12.6}\n",
            format!("{} {}", r.integrator, r.input),
            g(m.ape_trans, |s| s.rmse),
            g(m.ape_trans, |s| s.max),
            g(m.ape_yaw, |s| s.rmse),
            e(m.rpe_trans),
            g(m.rpe_rot, |s| s.rmse),
            r.final_position_error_m
        ));
    }
    s
}
