//! The Mann-Whitney U test (docs/model.md section 8), computed as `scipy.stats.mannwhitneyu` does in
//! scipy 1.7 to 1.12: midranks, U of the first sample, the exact null distribution or the normal
//! approximation with tie and continuity corrections, and the `auto` rule choosing between them.

use std::fmt;

use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, Normal};

use super::check_sample;
use crate::choice::Choice;
use crate::numeric::median;
use crate::Result;

/// The alternative hypothesis, about the first sample relative to the second.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Alternative {
    /// The two distributions differ (the default).
    #[default]
    TwoSided,
    /// The first sample tends to be smaller.
    Less,
    /// The first sample tends to be larger.
    Greater,
}

/// How the p-value is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PValueMethod {
    /// Exact unless both samples have more than 8 values or the pooled sample has ties, then
    /// asymptotic (docs/model.md section 8; scipy's `_mwu_choose_method`). Never in a result.
    #[default]
    Auto,
    /// The exact null distribution of U (with ties, of the untied ranks, as scipy: conservative).
    Exact,
    /// The normal approximation with tie-corrected variance and continuity correction 0.5.
    Asymptotic,
}

impl Alternative {
    /// The name used in configuration and reports (`two-sided`, `less`, `greater`).
    pub fn as_str(self) -> &'static str {
        match self {
            Alternative::TwoSided => "two-sided",
            Alternative::Less => "less",
            Alternative::Greater => "greater",
        }
    }
}

impl PValueMethod {
    /// The name used in configuration and reports (`auto`, `exact`, `asymptotic`).
    pub fn as_str(self) -> &'static str {
        match self {
            PValueMethod::Auto => "auto",
            PValueMethod::Exact => "exact",
            PValueMethod::Asymptotic => "asymptotic",
        }
    }
}

/// The words of the command line's `--alternative` and of pipeline.toml's `stats.alternative`.
impl Choice for Alternative {
    const ALL: &'static [Alternative] =
        &[Alternative::TwoSided, Alternative::Less, Alternative::Greater];

    fn word(self) -> &'static str {
        self.as_str()
    }
}

/// The words of the command line's `--method` and of pipeline.toml's `stats.method`.
impl Choice for PValueMethod {
    const ALL: &'static [PValueMethod] =
        &[PValueMethod::Auto, PValueMethod::Exact, PValueMethod::Asymptotic];

    fn word(self) -> &'static str {
        self.as_str()
    }
}

impl fmt::Display for Alternative {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl fmt::Display for PValueMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Result of a Mann-Whitney U test of a first sample against a second.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MannWhitney {
    /// U of the first sample: the number of pairs (x, y) with x > y, ties counting one half.
    pub u: f64,
    /// The p-value, in [0, 1].
    pub p: f64,
    /// The alternative tested.
    pub alternative: Alternative,
    /// The method that computed `p` (`Exact` or `Asymptotic`, never `Auto`).
    pub method: PValueMethod,
    /// Size of the first sample.
    pub n1: usize,
    /// Size of the second sample.
    pub n2: usize,
    /// Rank-biserial correlation `r = 2 U / (n1 n2) - 1`, in [-1, 1]: positive when the first
    /// sample tends to be larger, 1 when every value of it exceeds every value of the second.
    pub effect_size: f64,
    /// Median of the first sample.
    pub median1: f64,
    /// Median of the second sample.
    pub median2: f64,
}

/// Mann-Whitney U test of `first` against `second`.
///
/// An empty sample or a NaN is an error; infinities are ranked like any other value.
pub fn mann_whitney(
    first: &[f64],
    second: &[f64],
    alternative: Alternative,
    method: PValueMethod,
) -> Result<MannWhitney> {
    check_sample(first, "first sample")?;
    check_sample(second, "second sample")?;
    let (n1, n2) = (first.len(), second.len());
    let pooled: Vec<f64> = first.iter().chain(second).copied().collect();
    let ranking = midranks(&pooled);
    let rank_sum_first: f64 = ranking.ranks[..n1].iter().sum();
    let pairs = (n1 * n2) as f64;
    let u1 = rank_sum_first - (n1 * (n1 + 1)) as f64 / 2.0;
    let u2 = pairs - u1;

    let method = match method {
        PValueMethod::Auto if (n1 > 8 && n2 > 8) || ranking.has_ties() => PValueMethod::Asymptotic,
        PValueMethod::Auto => PValueMethod::Exact,
        chosen => chosen,
    };
    // The p-value is always an upper tail P(U >= u) of the statistic that the alternative
    // makes large, doubled for two sides (scipy's convention; the null is symmetric).
    let (u_tail, sides) = match alternative {
        Alternative::Greater => (u1, 1.0),
        Alternative::Less => (u2, 1.0),
        Alternative::TwoSided => (u1.max(u2), 2.0),
    };
    let upper_tail = match method {
        PValueMethod::Exact => exact_upper_tail(u_tail, n1, n2),
        _ => normal_upper_tail(u_tail, n1, n2, ranking.tie_term),
    };
    Ok(MannWhitney {
        u: u1,
        p: (sides * upper_tail).clamp(0.0, 1.0),
        alternative,
        method,
        n1,
        n2,
        effect_size: 2.0 * u1 / pairs - 1.0,
        median1: median(first),
        median2: median(second),
    })
}

/// Midranks of a pooled sample and the tie term `sum (t^3 - t)` over groups of t equal values.
struct Ranking {
    ranks: Vec<f64>,
    tie_term: f64,
}

impl Ranking {
    fn has_ties(&self) -> bool {
        self.tie_term > 0.0
    }
}

/// 1-based ranks, equal values sharing the mean of the ranks they span.
fn midranks(values: &[f64]) -> Ranking {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let mut ranks = vec![0.0; values.len()];
    let mut tie_term = 0.0;
    let mut start = 0;
    while start < order.len() {
        let mut end = start + 1;
        while end < order.len() && values[order[end]] == values[order[start]] {
            end += 1;
        }
        // Ranks start + 1 ..= end share their mean.
        let shared = (start + 1 + end) as f64 / 2.0;
        for &index in &order[start..end] {
            ranks[index] = shared;
        }
        let t = (end - start) as f64;
        tie_term += t * t * t - t;
        start = end;
    }
    Ranking { ranks, tie_term }
}

/// `P(U >= u)` under the null hypothesis, from the exact distribution for samples of `n1` and
/// `n2` values. A half-integer `u` (ties) is rounded down, as scipy does.
fn exact_upper_tail(u: f64, n1: usize, n2: usize) -> f64 {
    let counts = null_distribution_counts(n1, n2);
    let from = (u.floor().max(0.0) as usize).min(counts.len());
    let total: f64 = counts.iter().sum();
    counts[from..].iter().sum::<f64>() / total
}

/// `counts[u]`: the number of the `C(m + n, m)` orderings of m first-sample and n second-sample
/// values (no ties) in which U of the first sample is `u`, for u = 0 ..= m n.
///
/// The largest value is either from the first sample (it beats all n others:
/// `f(m, n, u) = f(m - 1, n, u - n)`) or from the second (`f(m, n - 1, u)`), so
/// `f(m, n, u) = f(m - 1, n, u - n) + f(m, n - 1, u)`, `f(m, 0, 0) = f(0, n, 0) = 1`
/// (Mann & Whitney 1947; scipy's `_MWU`). Only additions of non-negative numbers, so no
/// cancellation; the table is filled one n at a time, keeping a column over m, in
/// O(m^2 n^2 / 4) additions with m the smaller size (the distribution is symmetric in m and n):
/// about 2 ms for 5 against 200, 0.2 s for 8 against 1000 or 100 against 100 (debug build).
/// Counts beyond 2^53 are rounded but stay relatively accurate (1e-13 against scipy at 100
/// against 100).
pub(super) fn null_distribution_counts(n1: usize, n2: usize) -> Vec<f64> {
    let (m, n) = (n1.min(n2), n1.max(n2));
    // column[k] = f(k, j, .) for the current j, of length k j + 1.
    let mut column: Vec<Vec<f64>> = vec![vec![1.0]; m + 1];
    for j in 1..=n {
        let mut next: Vec<Vec<f64>> = Vec::with_capacity(m + 1);
        next.push(vec![1.0]);
        for k in 1..=m {
            let mut counts = vec![0.0; k * j + 1];
            // f(k, j - 1, u): U below the largest value, when that value is the second sample's.
            for (u, &c) in column[k].iter().enumerate() {
                counts[u] += c;
            }
            // f(k - 1, j, u - j): the largest value is the first sample's and beats all j.
            for (u, &c) in next[k - 1].iter().enumerate() {
                counts[u + j] += c;
            }
            next.push(counts);
        }
        column = next;
    }
    column.pop().unwrap_or_else(|| vec![1.0])
}

/// `P(U >= u)` under the normal approximation: mean `n1 n2 / 2`, tie-corrected standard
/// deviation `sqrt(n1 n2 / 12 ((n + 1) - sum(t^3 - t) / (n (n - 1))))` and continuity correction
/// `-0.5` (scipy's `_get_mwu_z`). When every pooled value is equal the standard deviation is 0:
/// U is then exactly its mean and, as scipy's `z = -0.5 / 0 = -inf`, the tail is 1.
fn normal_upper_tail(u: f64, n1: usize, n2: usize, tie_term: f64) -> f64 {
    let (a, b) = (n1 as f64, n2 as f64);
    let n = a + b;
    let variance = a * b / 12.0 * ((n + 1.0) - tie_term / (n * (n - 1.0)));
    let numerator = u - a * b / 2.0 - 0.5;
    if variance <= 0.0 {
        return if numerator > 0.0 { 0.0 } else { 1.0 };
    }
    let z = numerator / variance.sqrt();
    // The survival function, not 1 - cdf, keeps far-tail p-values accurate.
    Normal::standard().sf(z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const TWO: Alternative = Alternative::TwoSided;

    /// Counts of U over all `C(m + n, m)` placements of the first sample among the pooled ranks,
    /// by enumerating every subset: the oracle for the recurrence.
    fn brute_force_counts(m: usize, n: usize) -> Vec<u64> {
        let mut counts = vec![0u64; m * n + 1];
        for mask in 0u32..(1 << (m + n)) {
            if mask.count_ones() as usize != m {
                continue;
            }
            // Position p holds a first-sample value when bit p is set; U counts the
            // second-sample values below each first-sample value.
            let mut u = 0;
            let mut seconds_below = 0;
            for position in 0..m + n {
                if mask & (1 << position) != 0 {
                    u += seconds_below;
                } else {
                    seconds_below += 1;
                }
            }
            counts[u] += 1;
        }
        counts
    }

    #[test]
    fn recurrence_matches_enumeration_of_all_subsets() {
        for m in 0..=7 {
            for n in 0..=7 {
                let expected: Vec<f64> =
                    brute_force_counts(m, n).into_iter().map(|c| c as f64).collect();
                assert_eq!(null_distribution_counts(m, n), expected, "m = {m}, n = {n}");
            }
        }
    }

    #[test]
    fn recurrence_counts_by_hand_for_two_and_two() {
        // The 6 orderings of {x, x, y, y}: U = 0 (xxyy), 1 (xyxy), 2 (xyyx, yxxy), 3, 4.
        assert_eq!(null_distribution_counts(2, 2), vec![1.0, 1.0, 2.0, 1.0, 1.0]);
    }

    #[test]
    fn midranks_share_the_mean_rank_of_ties() {
        // By hand: 1 -> 1, 2 -> 2, the three 3s share (3 + 4 + 5) / 3 = 4; tie term 3^3 - 3.
        let ranking = midranks(&[3.0, 1.0, 3.0, 2.0, 3.0]);
        assert_eq!(ranking.ranks, vec![4.0, 1.0, 4.0, 2.0, 4.0]);
        assert_eq!(ranking.tie_term, 24.0);
        assert!(!midranks(&[2.0, 1.0]).has_ties());
    }

    #[test]
    fn exact_upper_tail_counts_orderings_and_rounds_half_u_down() {
        // Two and two: counts [1, 1, 2, 1, 1] of 6, so P(U >= 4) = 1/6, P(U >= 3) = 2/6.
        assert_eq!(exact_upper_tail(4.0, 2, 2), 1.0 / 6.0);
        assert_eq!(exact_upper_tail(3.5, 2, 2), 2.0 / 6.0);
        assert_eq!(exact_upper_tail(0.0, 2, 2), 1.0);
    }

    #[test]
    fn normal_tail_with_zero_variance_is_one_at_the_mean() {
        // Four equal values, two and two: tie term 60 = n (n - 1) (n + 1), variance 0, U = 2.
        assert_eq!(normal_upper_tail(2.0, 2, 2, 60.0), 1.0);
    }

    #[test]
    fn empty_or_nan_sample_is_an_error_naming_it() {
        let err = mann_whitney(&[], &[1.0], TWO, PValueMethod::Auto).unwrap_err().to_string();
        assert!(err.contains("first sample") && err.contains("empty"), "{err}");
        let err = mann_whitney(&[1.0], &[2.0, f64::NAN], TWO, PValueMethod::Auto)
            .unwrap_err()
            .to_string();
        assert!(err.contains("second sample") && err.contains("value 2"), "{err}");
    }

    #[test]
    fn names_parse_and_print_back() {
        for a in [TWO, Alternative::Less, Alternative::Greater] {
            assert_eq!(Alternative::from_word(a.as_str()).unwrap(), a);
        }
        for m in [PValueMethod::Auto, PValueMethod::Exact, PValueMethod::Asymptotic] {
            assert_eq!(PValueMethod::from_word(m.as_str()).unwrap(), m);
        }
        assert!(Alternative::from_word("both").is_none());
    }

    proptest! {
        #[test]
        fn exact_distribution_is_symmetric_and_sums_to_binomial(m in 0usize..12, n in 0usize..12) {
            let counts = null_distribution_counts(m, n);
            prop_assert_eq!(counts.len(), m * n + 1);
            let reversed: Vec<f64> = counts.iter().rev().copied().collect();
            prop_assert_eq!(&counts, &reversed);
            let binomial = (1..=m).fold(1.0, |c, k| c * (n + k) as f64 / k as f64);
            prop_assert!((counts.iter().sum::<f64>() - binomial).abs() < 1e-6 * binomial);
        }

        #[test]
        fn swapping_samples_mirrors_u_and_keeps_two_sided_p(
            x in prop::collection::vec(-10i32..10, 1..12),
            y in prop::collection::vec(-10i32..10, 1..12),
        ) {
            let x: Vec<f64> = x.into_iter().map(f64::from).collect();
            let y: Vec<f64> = y.into_iter().map(f64::from).collect();
            let xy = mann_whitney(&x, &y, TWO, PValueMethod::Auto).unwrap();
            let yx = mann_whitney(&y, &x, TWO, PValueMethod::Auto).unwrap();
            prop_assert_eq!(xy.u + yx.u, (x.len() * y.len()) as f64);
            prop_assert!((xy.p - yx.p).abs() < 1e-12);
            prop_assert!((0.0..=1.0).contains(&xy.p));
            prop_assert!((xy.effect_size + yx.effect_size).abs() < 1e-12);
            let less = mann_whitney(&x, &y, Alternative::Less, PValueMethod::Auto).unwrap();
            let greater = mann_whitney(&y, &x, Alternative::Greater, PValueMethod::Auto).unwrap();
            prop_assert!((less.p - greater.p).abs() < 1e-12);
        }
    }
}
