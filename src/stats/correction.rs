//! Corrections for multiple comparisons: the p-values of a family of tests adjusted so that a
//! mark at level alpha controls the family-wise error rate (Holm 1979) or the false discovery
//! rate (Benjamini & Hochberg 1995). The adjusted values are those of statsmodels'
//! `multipletests(p, method="holm" | "fdr_bh")[1]`.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

use crate::{Error, Result};

/// How the p-values of one family of tests are adjusted (`stats.correction`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Correction {
    /// Holm's step-down Bonferroni: controls the family-wise error rate, for any dependence.
    #[serde(rename = "holm")]
    Holm,
    /// Benjamini-Hochberg step-up: controls the false discovery rate (independent or positively
    /// dependent tests).
    #[serde(rename = "bh")]
    BenjaminiHochberg,
    /// No correction: each p as it is.
    #[serde(rename = "none")]
    None,
}

impl Correction {
    /// Every correction, as accepted by [`Correction::from_str`].
    pub const NAMES: [&'static str; 3] = ["holm", "bh", "none"];

    /// The name used in configuration and tables.
    pub fn as_str(self) -> &'static str {
        match self {
            Correction::Holm => "holm",
            Correction::BenjaminiHochberg => "bh",
            Correction::None => "none",
        }
    }

    /// A phrase for reports ("Holm's step-down correction (family-wise error rate)").
    pub fn describe(self) -> &'static str {
        match self {
            Correction::Holm => "Holm's step-down correction (family-wise error rate)",
            Correction::BenjaminiHochberg => {
                "the Benjamini-Hochberg correction (false discovery rate)"
            }
            Correction::None => "no correction for multiple comparisons",
        }
    }

    /// The adjusted p-values of one family `p`, in the same order.
    ///
    /// With the `m` finite p-values sorted ascending, `p_(1) <= ... <= p_(m)`:
    /// - Holm: `p~_(i) = min(1, max_{j <= i} (m - j + 1) p_(j))`;
    /// - Benjamini-Hochberg: `p~_(i) = min(1, min_{j >= i} m p_(j) / j)`.
    ///
    /// A NaN p-value (no test) stays NaN and is not counted in `m`.
    pub fn adjust(self, p: &[f64]) -> Vec<f64> {
        let mut order: Vec<usize> = (0..p.len()).filter(|&i| !p[i].is_nan()).collect();
        // Tied p-values get the same adjusted value, so the order among ties does not matter.
        order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
        let m = order.len() as f64;
        let mut adjusted = p.to_vec();
        match self {
            Correction::None => {}
            Correction::Holm => {
                let mut running = 0.0f64;
                for (rank, &i) in order.iter().enumerate() {
                    running = running.max((m - rank as f64) * p[i]);
                    adjusted[i] = running.min(1.0);
                }
            }
            Correction::BenjaminiHochberg => {
                let mut running = f64::INFINITY;
                for (rank, &i) in order.iter().enumerate().rev() {
                    running = running.min(m * p[i] / (rank as f64 + 1.0));
                    adjusted[i] = running.min(1.0);
                }
            }
        }
        adjusted
    }
}

impl fmt::Display for Correction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Correction {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        match s {
            "holm" => Ok(Correction::Holm),
            "bh" => Ok(Correction::BenjaminiHochberg),
            "none" => Ok(Correction::None),
            _ => Err(Error::Usage(format!("unknown correction `{s}`; expected holm, bh or none"))),
        }
    }
}

/// Adjusts the p-values of every family: `families[k]` names the family of test `k`, and each
/// family is corrected on its own. Returns the adjusted p-values in the order of `p`.
pub fn adjust_by_family(p: &[f64], families: &[&str], correction: Correction) -> Vec<f64> {
    debug_assert_eq!(p.len(), families.len());
    let mut adjusted = vec![f64::NAN; p.len()];
    let mut seen: Vec<&str> = Vec::new();
    for &family in families {
        if seen.contains(&family) {
            continue;
        }
        seen.push(family);
        let members: Vec<usize> = (0..p.len()).filter(|&i| families[i] == family).collect();
        let values: Vec<f64> = members.iter().map(|&i| p[i]).collect();
        for (&i, v) in members.iter().zip(correction.adjust(&values)) {
            adjusted[i] = v;
        }
    }
    adjusted
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn close(a: &[f64], b: &[f64]) {
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() < 1e-12, "{a:?} != {b:?}");
        }
    }

    // Reference values: statsmodels 0.15.0, `multipletests(p, method="holm")[1]` and
    // `multipletests(p, method="fdr_bh")[1]`, computed once; the first case also by hand:
    // sorted p 0.005, 0.01, 0.03, 0.04, 0.04, 0.2 times m - j + 1 = 6..1 gives 0.03, 0.05, 0.12,
    // 0.12, 0.08, 0.2, whose running maximum is Holm's; times m / j = 6, 3, 2, 1.5, 1.2, 1 gives
    // 0.03, 0.03, 0.06, 0.06, 0.048, 0.2, whose running minimum from the end is BH's.
    const P1: [f64; 6] = [0.01, 0.04, 0.03, 0.005, 0.20, 0.04];
    const P2: [f64; 5] = [0.5, 0.001, 0.3, 0.02, 0.9];

    #[test]
    fn holm_matches_the_hand_computation_and_statsmodels() {
        close(&Correction::Holm.adjust(&P1), &[0.05, 0.12, 0.12, 0.03, 0.2, 0.12]);
        close(&Correction::Holm.adjust(&P2), &[1.0, 0.005, 0.9, 0.08, 1.0]);
    }

    #[test]
    fn benjamini_hochberg_matches_the_hand_computation_and_statsmodels() {
        close(&Correction::BenjaminiHochberg.adjust(&P1), &[0.03, 0.048, 0.048, 0.03, 0.2, 0.048]);
        close(&Correction::BenjaminiHochberg.adjust(&P2), &[0.625, 0.005, 0.5, 0.05, 0.9]);
    }

    #[test]
    fn no_correction_keeps_p_and_nan_is_left_out_of_the_family() {
        assert_eq!(Correction::None.adjust(&P1), P1.to_vec());
        let adjusted = Correction::Holm.adjust(&[0.01, f64::NAN, 0.04]);
        assert!(adjusted[1].is_nan());
        close(&[adjusted[0], adjusted[2]], &[0.02, 0.04]);
    }

    #[test]
    fn families_are_corrected_separately() {
        let p = [0.01, 0.01, 0.04, 0.04];
        let adjusted = adjust_by_family(&p, &["a", "b", "a", "b"], Correction::Holm);
        close(&adjusted, &[0.02, 0.02, 0.04, 0.04]);
    }

    #[test]
    fn names_round_trip() {
        for name in Correction::NAMES {
            assert_eq!(name.parse::<Correction>().unwrap().as_str(), name);
        }
        assert!("bonferroni".parse::<Correction>().is_err());
    }

    proptest! {
        #[test]
        fn adjusted_p_is_at_least_p_at_most_one_and_keeps_the_order(
            p in proptest::collection::vec(0.0f64..=1.0, 1..20)
        ) {
            for c in [Correction::Holm, Correction::BenjaminiHochberg] {
                let a = c.adjust(&p);
                for i in 0..p.len() {
                    prop_assert!(a[i] >= p[i] - 1e-15 && a[i] <= 1.0);
                    for j in 0..p.len() {
                        if p[i] < p[j] {
                            prop_assert!(a[i] <= a[j] + 1e-15);
                        }
                    }
                }
            }
            // Holm is never less conservative than BH.
            let (h, b) = (Correction::Holm.adjust(&p), Correction::BenjaminiHochberg.adjust(&p));
            for i in 0..p.len() {
                prop_assert!(h[i] >= b[i] - 1e-15);
            }
        }
    }
}
