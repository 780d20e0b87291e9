//! Five-number summary and mean of a sample, as reported beside each test (docs/model.md section 8).

use serde::{Deserialize, Serialize};

use super::check_sample;
use crate::numeric::median;
use crate::Result;

/// Summary of a sample: size, median ([`crate::numeric::median`]), first and third quartiles
/// (linear interpolation between order statistics, numpy's default `percentile` method, of which
/// the median is the second quartile), extremes and mean.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Number of values.
    pub n: usize,
    /// Median (second quartile).
    pub median: f64,
    /// First quartile (25th percentile).
    pub q1: f64,
    /// Third quartile (75th percentile).
    pub q3: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Arithmetic mean.
    pub mean: f64,
}

impl Summary {
    /// Summarises `sample`; an empty sample or one holding NaN is an error.
    pub fn of(sample: &[f64]) -> Result<Summary> {
        check_sample(sample, "sample")?;
        let mut sorted = sample.to_vec();
        sorted.sort_by(f64::total_cmp);
        Ok(Summary {
            n: sorted.len(),
            median: median(&sorted),
            q1: quantile_of_sorted(&sorted, 0.25),
            q3: quantile_of_sorted(&sorted, 0.75),
            min: sorted[0],
            max: sorted[sorted.len() - 1],
            mean: sorted.iter().sum::<f64>() / sorted.len() as f64,
        })
    }
}

/// The `q` quantile of a sorted, non-empty sample: numpy's linear method, the value at fractional
/// position `(n - 1) q` between its two neighbouring order statistics.
fn quantile_of_sorted(sorted: &[f64], q: f64) -> f64 {
    let position = (sorted.len() - 1) as f64 * q;
    let below = position.floor() as usize;
    let above = (below + 1).min(sorted.len() - 1);
    let fraction = position - below as f64;
    if fraction == 0.0 {
        sorted[below]
    } else {
        sorted[below] + fraction * (sorted[above] - sorted[below])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quartiles_interpolate_linearly_as_numpy() {
        // numpy.percentile([3, 1, 4, 1, 5, 9, 2], [25, 50, 75]) = [1.5, 3.0, 4.5]
        let s = Summary::of(&[3.0, 1.0, 4.0, 1.0, 5.0, 9.0, 2.0]).unwrap();
        assert_eq!((s.q1, s.median, s.q3), (1.5, 3.0, 4.5));
        assert_eq!((s.n, s.min, s.max), (7, 1.0, 9.0));
        assert_eq!(s.mean, 25.0 / 7.0);
        // numpy.percentile([1, 2, 3, 4], [25, 50, 75]) = [1.75, 2.5, 3.25]
        let s = Summary::of(&[4.0, 2.0, 3.0, 1.0]).unwrap();
        assert_eq!((s.q1, s.median, s.q3), (1.75, 2.5, 3.25));
    }

    #[test]
    fn summary_of_one_value_is_that_value() {
        let s = Summary::of(&[0.25]).unwrap();
        assert_eq!(
            (s.q1, s.median, s.q3, s.min, s.max, s.mean),
            (0.25, 0.25, 0.25, 0.25, 0.25, 0.25)
        );
    }

    #[test]
    fn summary_refuses_empty_and_nan() {
        assert!(Summary::of(&[]).unwrap_err().to_string().contains("empty"));
        let err = Summary::of(&[1.0, f64::NAN]).unwrap_err().to_string();
        assert!(err.contains("value 2"), "{err}");
    }
}
