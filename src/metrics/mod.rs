//! Everything measured about a run: the summary (distance, final error, the E3 − E2 offset) and
//! the field's standard trajectory metrics as evo defines them (APE, RPE) and KITTI's drift.
//! Pure math over [`crate::estimator::StepRecord`]s, computed incrementally so that what the
//! viewer shows live is the same number the summary reports at the end.

pub mod ape;
pub mod drift;
pub mod rpe;
pub mod standard;
pub mod stats;
mod summary;

pub use summary::{ParameterChange, RunSummary, SummaryAccumulator};
