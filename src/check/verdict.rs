//! The verdict of a check: pass or fail, one criterion at a time, against thresholds a teacher
//! may set. Pure: it reads the trace and the diagnosis. Each criterion's `name` is stable — the
//! rubric gives it points, JUnit reports it as a test case.

use super::diagnosis::{Diagnosis, SAME_AS_REFERENCE};
use super::trace::CheckTrace;

/// What a check requires.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thresholds {
    /// The student's estimate may differ from the reference by at most this, metres (and its
    /// yaw by as many radians).
    pub max_deviation_from_reference_m: f64,
    /// The student's APE (translation RMSE against ground truth) may be at most this, metres.
    pub max_ape_rmse_m: Option<f64>,
    /// E1–E3 must be published and be the transforms of the student's own path (1e-9 m).
    pub require_experiments: bool,
}

impl Default for Thresholds {
    fn default() -> Self {
        Self {
            max_deviation_from_reference_m: 1e-6,
            max_ape_rmse_m: None,
            require_experiments: false,
        }
    }
}

/// One thing the check requires, and whether it held.
#[derive(Debug, Clone, PartialEq)]
pub struct Criterion {
    /// Stable name (rubric key, JUnit test case): `estimate_published`, `matches_reference`,
    /// `heading_matches_reference`, `ape_rmse`, `experiments`, `program_exit`.
    pub name: String,
    pub passed: bool,
    /// One line: the measured value against the threshold.
    pub detail: String,
}

/// Pass when every criterion passed.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    pub pass: bool,
    pub criteria: Vec<Criterion>,
}

impl Verdict {
    /// Adds a criterion decided elsewhere (the program's exit status, which `check` knows).
    pub fn push(&mut self, criterion: Criterion) {
        self.pass &= criterion.passed;
        self.criteria.push(criterion);
    }

    /// The first criterion that failed, for the one-line message of a failed check.
    pub fn first_failed(&self) -> Option<&Criterion> {
        self.criteria.iter().find(|c| !c.passed)
    }
}

/// The criterion for how the program ended (`check` adds it: a non-zero exit, a crash or a
/// timeout counts as a failure). `exit` is None when it was killed (`timed_out` says why).
pub fn program_exit(exit_code: Option<i32>, timed_out: bool) -> Criterion {
    let (passed, detail) = match (exit_code, timed_out) {
        (_, true) => (false, "stopped: it ran past --timeout".to_owned()),
        (Some(0), false) => (true, "exited with status 0".to_owned()),
        (Some(code), false) => (false, format!("exited with status {code}")),
        (None, false) => (false, "killed by a signal".to_owned()),
    };
    Criterion {
        name: "program_exit".to_owned(),
        passed,
        detail,
    }
}

/// Judges a check run.
pub fn judge(_trace: &CheckTrace, diagnosis: &Diagnosis, thresholds: &Thresholds) -> Verdict {
    let mut verdict = Verdict {
        pass: true,
        criteria: Vec::new(),
    };
    let published = diagnosis.student_poses > 0;
    verdict.push(Criterion {
        name: "estimate_published".to_owned(),
        passed: published,
        detail: if published {
            format!("{} estimates published", diagnosis.student_poses)
        } else {
            "nothing published on signal.odolab.pose".to_owned()
        },
    });
    let limit = thresholds.max_deviation_from_reference_m;
    verdict.push(match diagnosis.max_deviation_from_reference_m {
        Some(d) => Criterion {
            name: "matches_reference".to_owned(),
            passed: d <= limit,
            detail: format!("max deviation from the reference {d:.3e} m (allowed {limit:.1e} m)"),
        },
        None => Criterion {
            name: "matches_reference".to_owned(),
            passed: false,
            detail: "no estimate to compare with the reference".to_owned(),
        },
    });
    verdict.push(match diagnosis.max_heading_deviation_rad {
        Some(d) => Criterion {
            name: "heading_matches_reference".to_owned(),
            passed: d <= limit,
            detail: format!(
                "max yaw deviation from the reference {d:.3e} rad, not wrapped (allowed {limit:.1e} rad)"
            ),
        },
        None => Criterion {
            name: "heading_matches_reference".to_owned(),
            passed: false,
            detail: "no estimate to compare with the reference".to_owned(),
        },
    });
    if let Some(max) = thresholds.max_ape_rmse_m {
        verdict.push(match diagnosis.student_ape_trans_rmse_m {
            Some(ape) => Criterion {
                name: "ape_rmse".to_owned(),
                passed: ape <= max,
                detail: format!("APE translation RMSE {ape:.4} m (allowed {max} m)"),
            },
            None => Criterion {
                name: "ape_rmse".to_owned(),
                passed: false,
                detail: "no estimate, no APE".to_owned(),
            },
        });
    }
    if thresholds.require_experiments {
        verdict.push(match &diagnosis.experiments {
            Some(ex) => Criterion {
                name: "experiments".to_owned(),
                passed: ex.correct(),
                detail: format!(
                    "E1, E2, E3 at most {:.2e}, {:.2e}, {:.2e} m from the transforms of your path \
                     (allowed {SAME_AS_REFERENCE:.0e} m), {} steps",
                    ex.max_error_m[0], ex.max_error_m[1], ex.max_error_m[2], ex.published
                ),
            },
            None => Criterion {
                name: "experiments".to_owned(),
                passed: false,
                detail: "E1–E3 not published (signal.odolab.e1, e2, e3 as [x, y])".to_owned(),
            },
        });
    }
    verdict
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::diagnosis::{ExperimentsCheck, Mistake};

    fn trace() -> CheckTrace {
        CheckTrace {
            steps: vec![],
            wheels: crate::odometry::WheelGeometry::symmetric(0.0975, 0.1655),
            dt: 0.05,
            integrator: crate::odometry::Integrator::Euler,
            experiment: crate::frames::ExperimentParams {
                rot_deg: 90.0,
                tx: 2.0,
                ty: 3.0,
            },
        }
    }

    fn diagnosis(deviation: Option<f64>, heading: Option<f64>, ape: Option<f64>) -> Diagnosis {
        Diagnosis {
            max_deviation_from_reference_m: deviation,
            max_heading_deviation_rad: heading,
            student_ape_trans_rmse_m: ape,
            reference_final_error_m: Some(0.1),
            student_poses: if deviation.is_some() { 10 } else { 0 },
            student_integrator: None,
            fit: None,
            experiments: None,
            mistakes: if deviation.is_some() {
                vec![]
            } else {
                vec![Mistake::NothingPublished]
            },
            sentences: vec![],
        }
    }

    fn names(v: &Verdict) -> Vec<(&str, bool)> {
        v.criteria
            .iter()
            .map(|c| (c.name.as_str(), c.passed))
            .collect()
    }

    #[test]
    fn a_match_to_rounding_passes_the_default_thresholds() {
        let v = judge(
            &trace(),
            &diagnosis(Some(3e-13), Some(1e-14), Some(0.2)),
            &Thresholds::default(),
        );
        assert!(v.pass);
        assert_eq!(
            names(&v),
            [
                ("estimate_published", true),
                ("matches_reference", true),
                ("heading_matches_reference", true)
            ]
        );
        assert!(v.first_failed().is_none());
    }

    #[test]
    fn each_threshold_fails_on_its_own() {
        let t = Thresholds::default();
        // 2e-6 m > 1e-6 m.
        let v = judge(&trace(), &diagnosis(Some(2e-6), Some(0.0), None), &t);
        assert!(!v.pass);
        assert_eq!(v.first_failed().unwrap().name, "matches_reference");
        assert!(v.first_failed().unwrap().detail.contains("2.000e-6 m"));
        // A yaw off by 2π: the position is right, the heading is not.
        let v = judge(
            &trace(),
            &diagnosis(Some(0.0), Some(std::f64::consts::TAU), None),
            &t,
        );
        assert_eq!(v.first_failed().unwrap().name, "heading_matches_reference");
        // APE only when asked for: 0.2 m > 0.1 m.
        let t = Thresholds {
            max_ape_rmse_m: Some(0.1),
            ..Thresholds::default()
        };
        let v = judge(&trace(), &diagnosis(Some(0.0), Some(0.0), Some(0.2)), &t);
        assert_eq!(names(&v)[3], ("ape_rmse", false));
        let v = judge(&trace(), &diagnosis(Some(0.0), Some(0.0), Some(0.05)), &t);
        assert!(v.pass);
    }

    #[test]
    fn nothing_published_fails_first_on_publishing() {
        let t = Thresholds {
            max_ape_rmse_m: Some(1.0),
            require_experiments: true,
            ..Thresholds::default()
        };
        let v = judge(&trace(), &diagnosis(None, None, None), &t);
        assert!(!v.pass);
        assert_eq!(v.first_failed().unwrap().name, "estimate_published");
        assert!(v.criteria.iter().all(|c| !c.passed));
        assert_eq!(v.criteria.len(), 5);
    }

    #[test]
    fn experiments_are_judged_when_required() {
        let t = Thresholds {
            require_experiments: true,
            ..Thresholds::default()
        };
        let mut d = diagnosis(Some(0.0), Some(0.0), None);
        assert!(!judge(&trace(), &d, &t).pass);
        d.experiments = Some(ExperimentsCheck {
            published: 5,
            max_error_m: [0.0, 1e-10, 0.0],
        });
        assert!(judge(&trace(), &d, &t).pass);
        d.experiments = Some(ExperimentsCheck {
            published: 5,
            max_error_m: [0.0, 2e-9, 0.0],
        });
        let v = judge(&trace(), &d, &t);
        assert_eq!(v.first_failed().unwrap().name, "experiments");
    }

    #[test]
    fn the_program_exit_criterion() {
        let mut v = judge(
            &trace(),
            &diagnosis(Some(0.0), Some(0.0), None),
            &Thresholds::default(),
        );
        v.push(program_exit(Some(0), false));
        assert!(v.pass);
        v.push(program_exit(Some(1), false));
        assert!(!v.pass);
        assert_eq!(v.first_failed().unwrap().detail, "exited with status 1");
        assert!(!program_exit(None, true).passed);
        assert!(!program_exit(None, false).passed);
    }
}
