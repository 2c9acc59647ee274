//! `odolab check`: a student's own odometry program run against the twin, observed step by
//! step, diagnosed and judged.

pub mod diagnosis;
pub mod trace;
pub mod verdict;
