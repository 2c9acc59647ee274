//! odolab: the classic differential-drive odometry experiment on a Pioneer P3DX — wheel
//! odometry against ground truth, and three homogeneous transforms that show rotation and
//! translation do not commute — on CoppeliaSim or the built-in simulator, streamed to Rerun.
//!
//! Data flows one way (see `DESIGN.md`): a [`sim::Simulator`] yields [`sim::Sample`]s, the
//! [`estimator`] turns each into a [`estimator::StepRecord`], and [`pipeline`] feeds the sinks.

pub mod calibration;
pub mod check;
pub mod cli;
pub mod compare;
pub mod config;
pub mod controls;
pub mod coppelia;
pub mod error;
pub mod estimator;
pub mod export;
pub mod frames;
pub mod metrics;
pub mod odometry;
pub mod pipeline;
pub mod progress;
pub mod recording;
pub mod replay;
pub mod report;
pub mod run;
pub mod serve_sim;
pub mod sim;
pub mod source;
pub mod steering;
pub mod terminal;
pub mod umbmark;
pub mod uncertainty;
pub mod untrusted;
pub mod viz;
