//! The one median of the crate, in the lowest layer so that every user may import it: the
//! statistics and reports (per-sample summaries, Mann-Whitney medians, medians over runs and
//! trials), CMA-ES (the median f-value of each generation and its stagnation test) and the
//! benchmarks (the median of repeated timings).
//!
//! Users that need another behaviour say so at the call site: a report that skips NaN and
//! infinities filters them out first.

/// The median of `values`, NaN when `values` is empty or holds a NaN.
///
/// The values are sorted (IEEE total order, so -0 before +0). An odd count gives the middle
/// value; an even count the midpoint of the middle two, `lower + (upper - lower) / 2` when both
/// are finite (the linear interpolation between order statistics of numpy's default percentile
/// method, in the form [`crate::stats::Summary`] interpolates its quartiles); with an infinite
/// one, `(lower + upper) / 2`, that infinity (NaN for -inf and +inf), where the first form would
/// give NaN for two equal infinities (a CMA-ES generation mostly of invalid members, ranked as
/// +inf).
pub fn median(values: &[f64]) -> f64 {
    if values.is_empty() || values.iter().any(|v| v.is_nan()) {
        return f64::NAN;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let middle = sorted.len() / 2;
    if sorted.len() % 2 == 1 {
        return sorted[middle];
    }
    let (lower, upper) = (sorted[middle - 1], sorted[middle]);
    if lower.is_finite() && upper.is_finite() {
        lower + 0.5 * (upper - lower)
    } else {
        0.5 * (lower + upper)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_is_the_middle_value_or_the_midpoint_of_the_middle_two() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[5.0, 1.0, 3.0]), 3.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(median(&[0.25]), 0.25);
        // numpy.percentile([3, 1, 4, 1, 5, 9, 2], 50) = 3.0
        assert_eq!(median(&[3.0, 1.0, 4.0, 1.0, 5.0, 9.0, 2.0]), 3.0);
    }

    #[test]
    fn median_of_an_even_count_is_lower_plus_half_the_gap() {
        // lower + (upper - lower) / 2 and (lower + upper) / 2 differ in the last bit here.
        let (a, b) = (-0.005290426708831046, 0.037511310353046785);
        assert_ne!(a + 0.5 * (b - a), 0.5 * (a + b));
        assert_eq!(median(&[b, a]).to_bits(), (a + 0.5 * (b - a)).to_bits());
    }

    #[test]
    fn median_of_empty_or_nan_is_nan_and_infinities_are_kept() {
        assert!(median(&[]).is_nan());
        assert!(median(&[1.0, f64::NAN, 2.0]).is_nan());
        assert!(median(&[f64::NAN]).is_nan());
        let inf = f64::INFINITY;
        assert_eq!(median(&[1.0, inf, inf, 2.0]), inf);
        assert_eq!(median(&[inf, inf]), inf);
        assert_eq!(median(&[-inf, 0.0]), -inf);
        assert_eq!(median(&[1.0, inf]), inf);
        assert!(median(&[-inf, inf]).is_nan());
    }
}
