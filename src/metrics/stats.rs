//! The statistics evo reports for an error array (`evo.core.metrics.PE.get_all_statistics`):
//! rmse, mean, median, std (population, numpy's `np.std`), min, max, sse.
//!
//! Sums are compensated (Neumaier), so a one-hour run's 72 000 values sum to the last bits
//! whatever their order: numpy's pairwise sums agree with these to ~1e-15 relative.

use serde::Serialize;

/// A sum that carries the rounding error of every addition (Kahan–Babuška–Neumaier).
#[derive(Debug, Clone, Copy, Default)]
pub struct CompensatedSum {
    sum: f64,
    compensation: f64,
}

impl CompensatedSum {
    pub fn add(&mut self, v: f64) {
        let t = self.sum + v;
        if self.sum.abs() >= v.abs() {
            self.compensation += (self.sum - t) + v;
        } else {
            self.compensation += (v - t) + self.sum;
        }
        self.sum = t;
    }

    pub fn value(&self) -> f64 {
        self.sum + self.compensation
    }
}

/// The seven statistics of one error array.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stats {
    pub rmse: f64,
    pub mean: f64,
    pub median: f64,
    /// Population standard deviation (divides by n, as `np.std`).
    pub std: f64,
    pub min: f64,
    pub max: f64,
    /// Sum of squared errors.
    pub sse: f64,
}

/// An error array that grows one value at a time; the running rmse and mean are O(1), the
/// full statistics (the median needs every value) are computed on demand.
#[derive(Debug, Clone, Default)]
pub struct ErrorSeries {
    values: Vec<f64>,
    sum: CompensatedSum,
    sum_sq: CompensatedSum,
}

impl ErrorSeries {
    pub fn push(&mut self, v: f64) {
        self.values.push(v);
        self.sum.add(v);
        self.sum_sq.add(v * v);
    }

    pub fn len(&self) -> usize {
        self.values.len()
    }

    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// The rmse so far (0 before any value): what the viewer plots live.
    pub fn running_rmse(&self) -> f64 {
        if self.values.is_empty() {
            0.0
        } else {
            (self.sum_sq.value() / self.values.len() as f64).sqrt()
        }
    }

    /// evo's statistics, None for an empty array (evo refuses to compute them).
    pub fn stats(&self) -> Option<Stats> {
        let n = self.values.len();
        if n == 0 {
            return None;
        }
        let nf = n as f64;
        let mean = self.sum.value() / nf;
        // Two passes for the deviation, as numpy does: no cancellation of large squares.
        let mut dev = CompensatedSum::default();
        for v in &self.values {
            dev.add((v - mean) * (v - mean));
        }
        let mut sorted = self.values.clone();
        sorted.sort_unstable_by(f64::total_cmp);
        let median = if n % 2 == 1 {
            sorted[n / 2]
        } else {
            // np.median: the mean of the two middle values.
            (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0
        };
        let sse = self.sum_sq.value();
        Some(Stats {
            rmse: (sse / nf).sqrt(),
            mean,
            median,
            std: (dev.value() / nf).sqrt(),
            min: sorted[0],
            max: sorted[n - 1],
            sse,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics_of_a_hand_made_array() {
        let mut s = ErrorSeries::default();
        for v in [3.0, 1.0, 4.0, 2.0] {
            s.push(v);
        }
        let st = s.stats().unwrap();
        assert_eq!(st.mean, 2.5);
        assert_eq!(st.median, 2.5);
        assert_eq!(st.min, 1.0);
        assert_eq!(st.max, 4.0);
        assert_eq!(st.sse, 30.0);
        assert_eq!(st.rmse, 7.5f64.sqrt());
        // Population variance: ((0.5² + 1.5²)·2)/4 = 1.25.
        assert_eq!(st.std, 1.25f64.sqrt());
        assert_eq!(s.running_rmse(), st.rmse);
        s.push(10.0);
        assert_eq!(s.stats().unwrap().median, 3.0);
        assert!(ErrorSeries::default().stats().is_none());
    }

    #[test]
    fn compensated_sum_keeps_what_a_naive_sum_loses() {
        let mut c = CompensatedSum::default();
        let mut naive = 0.0;
        for v in [1.0, 1e100, 1.0, -1e100] {
            c.add(v);
            naive += v;
        }
        assert_eq!(c.value(), 2.0);
        assert_eq!(naive, 0.0);
    }
}
