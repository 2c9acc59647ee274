//! The grading rubric: points per criterion of a check's verdict, from a small TOML file
//! (`--rubric FILE`). Every key names a criterion ([`CRITERIA`]); its value is the points, or a
//! table with `points` and a `title` to show instead of the built-in one:
//!
//! ```toml
//! [points]
//! matches_reference = 6
//! heading_matches_reference = 2
//! experiments = { points = 2, title = "E1, E2, E3 are the transforms of your path" }
//! ```
//!
//! A criterion the rubric leaves out is still reported, for 0 points. Without a rubric every
//! criterion is worth 1 point.

use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The criteria a check can judge, in the verdict's order, with their built-in titles.
pub const CRITERIA: [(&str, &str); 6] = [
    (
        "estimate_published",
        "An estimate is published on signal.odolab.pose",
    ),
    (
        "matches_reference",
        "The estimate matches odolab's reference from the same wheel readings",
    ),
    (
        "heading_matches_reference",
        "The heading matches the reference's, wrapped into [-π, π)",
    ),
    (
        "ape_rmse",
        "APE against ground truth within the allowed RMSE",
    ),
    (
        "experiments",
        "E1, E2, E3 are published and are the transforms of your path",
    ),
    ("program_exit", "The program ends by itself with status 0"),
];

/// What one criterion is worth.
#[derive(Debug, Clone, PartialEq)]
pub struct Weight {
    pub points: f64,
    pub title: String,
}

/// Points per criterion name.
#[derive(Debug, Clone, PartialEq)]
pub struct Rubric {
    weights: BTreeMap<String, Weight>,
    /// Criteria the rubric did not name get this many points (1 without a rubric, 0 with one).
    default_points: f64,
}

impl Default for Rubric {
    /// One point per criterion.
    fn default() -> Self {
        Self {
            weights: BTreeMap::new(),
            default_points: 1.0,
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    points: BTreeMap<String, Entry>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum Entry {
    Points(f64),
    Table {
        points: f64,
        #[serde(default)]
        title: Option<String>,
    },
}

/// The built-in title of a criterion (its name if it is not one of [`CRITERIA`]).
pub fn title(name: &str) -> &str {
    CRITERIA
        .iter()
        .find(|(n, _)| *n == name)
        .map_or(name, |(_, t)| t)
}

impl Rubric {
    /// Reads a rubric file; the error says what was wrong and what is accepted.
    pub fn load(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read the rubric {}: {e}", path.display()))?;
        Self::parse(&text).map_err(|e| format!("rubric {}: {e}", path.display()))
    }

    /// Parses a rubric's TOML text.
    pub fn parse(text: &str) -> Result<Self, String> {
        let file: File = toml::from_str(text).map_err(|e| {
            format!(
                "{} (expected a [points] table: criterion = points, or criterion = {{ points = N, title = \"…\" }})",
                e.message()
            )
        })?;
        let mut weights = BTreeMap::new();
        for (name, entry) in file.points {
            if !CRITERIA.iter().any(|(n, _)| *n == name) {
                let names: Vec<&str> = CRITERIA.iter().map(|(n, _)| *n).collect();
                return Err(format!(
                    "unknown criterion `{name}` (the criteria are {})",
                    names.join(", ")
                ));
            }
            let (points, custom) = match entry {
                Entry::Points(p) => (p, None),
                Entry::Table { points, title } => (points, title),
            };
            if !points.is_finite() || points < 0.0 {
                return Err(format!(
                    "`{name}` has {points} points (a finite number ≥ 0 is accepted)"
                ));
            }
            let title = custom.unwrap_or_else(|| title(&name).to_owned());
            weights.insert(name, Weight { points, title });
        }
        Ok(Self {
            weights,
            default_points: 0.0,
        })
    }

    /// What criterion `name` is worth.
    pub fn weight(&self, name: &str) -> Weight {
        self.weights.get(name).cloned().unwrap_or_else(|| Weight {
            points: self.default_points,
            title: title(name).to_owned(),
        })
    }

    /// Criteria that carry points but were not judged (a rubric that gives `experiments` points
    /// on a check without --require-experiments): they count for nothing, and the teacher is told.
    pub fn unjudged<'a>(&'a self, judged: &[&str]) -> Vec<&'a str> {
        self.weights
            .iter()
            .filter(|(n, w)| w.points > 0.0 && !judged.contains(&n.as_str()))
            .map(|(n, _)| n.as_str())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_and_titles() {
        let r = Rubric::parse(
            "[points]\nmatches_reference = 6\nexperiments = { points = 2.5, title = \"E's\" }\n",
        )
        .unwrap();
        assert_eq!(r.weight("matches_reference").points, 6.0);
        assert_eq!(
            r.weight("matches_reference").title,
            "The estimate matches odolab's reference from the same wheel readings"
        );
        assert_eq!(r.weight("experiments").points, 2.5);
        assert_eq!(r.weight("experiments").title, "E's");
        // Left out: reported for 0 points.
        assert_eq!(r.weight("program_exit").points, 0.0);
        assert_eq!(r.unjudged(&["matches_reference"]), vec!["experiments"]);
        // Without a rubric: 1 each.
        assert_eq!(Rubric::default().weight("ape_rmse").points, 1.0);
    }

    #[test]
    fn bad_rubrics_say_what_is_accepted() {
        let e = Rubric::parse("[points]\nmatches = 1\n").unwrap_err();
        assert!(e.contains("unknown criterion `matches`"), "{e}");
        assert!(e.contains("estimate_published, matches_reference"), "{e}");
        let e = Rubric::parse("[points]\nmatches_reference = -1\n").unwrap_err();
        assert!(e.contains("a finite number ≥ 0"), "{e}");
        let e = Rubric::parse("matches_reference = 1\n").unwrap_err();
        assert!(e.contains("expected a [points] table"), "{e}");
        let e = Rubric::parse("[points]\nmatches_reference = \"six\"\n").unwrap_err();
        assert!(e.contains("expected a [points] table"), "{e}");
    }

    #[test]
    fn the_example_rubric_parses() {
        let text = include_str!("../../scenes/rubric.toml");
        let r = Rubric::parse(text).unwrap();
        let total: f64 = CRITERIA.iter().map(|(n, _)| r.weight(n).points).sum();
        assert_eq!(total, 10.0);
    }
}
