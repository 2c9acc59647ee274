//! `odolab check`: a student's own odometry program run against the twin, observed step by
//! step, diagnosed and judged.

pub mod diagnosis;
pub mod each;
pub mod grade;
pub mod reports;
pub mod rubric;
pub mod trace;
pub mod verdict;
