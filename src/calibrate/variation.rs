//! Variation operators: the mutations of CVT-MAP-Elites (docs/model.md section 7) and the SBX crossover
//! and polynomial mutation of NSGA-III. Polynomial mutation and SBX follow DEAP's
//! `mutPolynomialBounded` and `cxSimulatedBinaryBounded` (which QDpy uses) line by line.

use super::exact;
use super::problem::Bounds;
use crate::seed::Rng;
use rand::Rng as _;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// A mutation operator of CVT-MAP-Elites.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "operator", rename_all = "snake_case")]
pub enum Mutation {
    /// DEAP's bounded polynomial mutation: each gene mutates with `probability`, with
    /// distribution index `eta`, and stays in the domain (docs/model.md: eta 20, probability 0.2).
    Polynomial {
        /// Distribution index (larger: smaller steps).
        #[serde(with = "exact::float")]
        eta: f64,
        /// Per-gene mutation probability.
        #[serde(with = "exact::float")]
        probability: f64,
    },
    /// `x + sigma * N(0, I)`, `sigma` in genome units (not scaled by the domain); clamped into the
    /// domain when `clip` (pyribs' GaussianEmitter clips only when given bounds).
    Gaussian {
        /// Standard deviation of every gene's step.
        #[serde(with = "exact::float")]
        sigma: f64,
        /// Clamp the offspring into the domain.
        clip: bool,
    },
    /// Iso+line-dd (Vassiliades & Mouret 2018): `x + sigma_iso * width * N(0, I) +
    /// sigma_line * (y - x) * N(0, 1)`, `y` a second uniformly chosen elite, `width` the domain's
    /// width per gene; clamped into the domain.
    IsoLineDd {
        /// Isotropic part, as a fraction of the domain width (default 0.01).
        #[serde(with = "exact::float")]
        sigma_iso: f64,
        /// Directional part along the line to the second elite (default 0.2).
        #[serde(with = "exact::float")]
        sigma_line: f64,
    },
}

impl Mutation {
    /// The paper's operator: polynomial bounded mutation, eta 20, per-gene probability 0.2.
    pub const PAPER: Mutation = Mutation::Polynomial { eta: 20.0, probability: 0.2 };

    /// Checks the operator's parameters, with their keys in `[calibrate.map_elites]` (`eta`,
    /// `mutation_prob`, `sigma`, `sigma_iso`, `sigma_line`; [`crate::validate`]).
    pub fn validate(&self) -> crate::validate::Checked {
        use crate::validate::{fraction, non_negative, positive};
        match *self {
            Mutation::Polynomial { eta, probability } => {
                positive("eta", eta)?;
                fraction("mutation_prob", probability)
            }
            Mutation::Gaussian { sigma, .. } => positive("sigma", sigma),
            Mutation::IsoLineDd { sigma_iso, sigma_line } => {
                non_negative("sigma_iso", sigma_iso)?;
                non_negative("sigma_line", sigma_line)
            }
        }
    }

    /// Whether the operator needs a second parent.
    pub fn needs_second_parent(&self) -> bool {
        matches!(self, Mutation::IsoLineDd { .. })
    }

    /// Offspring of `parent` (and `other` for iso+line-dd; ignored otherwise).
    pub fn apply(&self, parent: &[f64], other: &[f64], bounds: &Bounds, rng: &mut Rng) -> Vec<f64> {
        let mut child = parent.to_vec();
        match *self {
            Mutation::Polynomial { eta, probability } => {
                polynomial_bounded(&mut child, eta, probability, bounds, rng)
            }
            Mutation::Gaussian { sigma, clip } => {
                for v in child.iter_mut() {
                    *v += sigma * rng.sample::<f64, _>(StandardNormal);
                }
                if clip {
                    bounds.clip(&mut child);
                }
            }
            Mutation::IsoLineDd { sigma_iso, sigma_line } => {
                let line: f64 = rng.sample(StandardNormal);
                for (i, v) in child.iter_mut().enumerate() {
                    let iso: f64 = rng.sample(StandardNormal);
                    *v += sigma_iso * bounds.width(i) * iso
                        + sigma_line * (other[i] - parent[i]) * line;
                }
                bounds.clip(&mut child);
            }
        }
        child
    }
}

/// DEAP's `mutPolynomialBounded(individual, eta, low, up, indpb)`, in place.
pub fn polynomial_bounded(
    x: &mut [f64],
    eta: f64,
    probability: f64,
    bounds: &Bounds,
    rng: &mut Rng,
) {
    let mut_pow = 1.0 / (eta + 1.0);
    for (i, v) in x.iter_mut().enumerate() {
        if rng.gen::<f64>() > probability {
            continue;
        }
        let (xl, xu) = (bounds.lower()[i], bounds.upper()[i]);
        let delta_1 = (*v - xl) / (xu - xl);
        let delta_2 = (xu - *v) / (xu - xl);
        let rand: f64 = rng.gen();
        let delta_q = if rand < 0.5 {
            let xy = 1.0 - delta_1;
            let val = 2.0 * rand + (1.0 - 2.0 * rand) * xy.powf(eta + 1.0);
            val.powf(mut_pow) - 1.0
        } else {
            let xy = 1.0 - delta_2;
            let val = 2.0 * (1.0 - rand) + 2.0 * (rand - 0.5) * xy.powf(eta + 1.0);
            1.0 - val.powf(mut_pow)
        };
        *v = (*v + delta_q * (xu - xl)).clamp(xl, xu);
    }
}

/// DEAP's `cxSimulatedBinaryBounded(ind1, ind2, eta, low, up)`, in place: each gene crosses with
/// probability 0.5 (when the parents differ by more than 1e-14), children stay in the domain.
pub fn sbx_bounded(a: &mut [f64], b: &mut [f64], eta: f64, bounds: &Bounds, rng: &mut Rng) {
    let power = 1.0 / (eta + 1.0);
    let spread = |beta: f64, rand: f64| {
        let alpha = 2.0 - beta.powf(-(eta + 1.0));
        if rand <= 1.0 / alpha {
            (rand * alpha).powf(power)
        } else {
            (1.0 / (2.0 - rand * alpha)).powf(power)
        }
    };
    for i in 0..a.len() {
        if rng.gen::<f64>() > 0.5 || (a[i] - b[i]).abs() <= 1e-14 {
            continue;
        }
        let (xl, xu) = (bounds.lower()[i], bounds.upper()[i]);
        let (x1, x2) = (a[i].min(b[i]), a[i].max(b[i]));
        let rand: f64 = rng.gen();
        let beta_q = spread(1.0 + 2.0 * (x1 - xl) / (x2 - x1), rand);
        let c1 = (0.5 * (x1 + x2 - beta_q * (x2 - x1))).clamp(xl, xu);
        let beta_q = spread(1.0 + 2.0 * (xu - x2) / (x2 - x1), rand);
        let c2 = (0.5 * (x1 + x2 + beta_q * (x2 - x1))).clamp(xl, xu);
        if rng.gen::<f64>() <= 0.5 {
            (a[i], b[i]) = (c2, c1);
        } else {
            (a[i], b[i]) = (c1, c2);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seed::Rng;
    use proptest::prelude::*;
    use rand::SeedableRng;

    fn unit(d: usize) -> Bounds {
        Bounds::uniform(d, -1.0, 1.0).unwrap()
    }

    proptest! {
        #[test]
        fn bounded_operators_keep_offspring_in_the_domain(seed in 0u64..1000, x in proptest::collection::vec(-1.0f64..1.0, 6), y in proptest::collection::vec(-1.0f64..1.0, 6)) {
            let mut rng = Rng::seed_from_u64(seed);
            let b = unit(6);
            for m in [Mutation::PAPER, Mutation::Gaussian { sigma: 3.0, clip: true }, Mutation::IsoLineDd { sigma_iso: 0.5, sigma_line: 2.0 }] {
                let c = m.apply(&x, &y, &b, &mut rng);
                prop_assert!(c.iter().all(|v| (-1.0..=1.0).contains(v)));
            }
            let (mut p, mut q) = (x.clone(), y.clone());
            sbx_bounded(&mut p, &mut q, 30.0, &b, &mut rng);
            prop_assert!(p.iter().chain(&q).all(|v| (-1.0..=1.0).contains(v)));
        }
    }

    #[test]
    fn polynomial_mutation_with_probability_zero_is_identity() {
        let mut rng = Rng::seed_from_u64(3);
        let mut x = vec![0.3, -0.2, 0.9];
        polynomial_bounded(&mut x, 20.0, 0.0, &unit(3), &mut rng);
        assert_eq!(x, vec![0.3, -0.2, 0.9]);
    }

    #[test]
    fn polynomial_mutation_changes_about_the_expected_fraction_of_genes() {
        let mut rng = Rng::seed_from_u64(4);
        let x = vec![0.0; 10_000];
        let mut y = x.clone();
        polynomial_bounded(&mut y, 20.0, 0.2, &unit(10_000), &mut rng);
        let changed = y.iter().filter(|v| **v != 0.0).count() as f64 / 10_000.0;
        assert!((changed - 0.2).abs() < 0.02, "{changed}");
        // eta 20 makes small, centred steps: mean |delta| of the mutated genes is about
        // width / (eta + 2) = 2 / 22.
        let mean_step =
            y.iter().filter(|v| **v != 0.0).map(|v| v.abs()).sum::<f64>() / (changed * 10_000.0);
        assert!((mean_step - 2.0 / 22.0).abs() < 0.02, "{mean_step}");
    }

    #[test]
    fn sbx_keeps_the_parents_mean_per_gene_when_unclipped() {
        let mut rng = Rng::seed_from_u64(5);
        let b = Bounds::uniform(50, -100.0, 100.0).unwrap();
        let (mut p, mut q): (Vec<f64>, Vec<f64>) =
            ((0..50).map(|i| i as f64 * 0.01).collect(), vec![0.2; 50]);
        let sums: Vec<f64> = p.iter().zip(&q).map(|(a, b)| a + b).collect();
        sbx_bounded(&mut p, &mut q, 30.0, &b, &mut rng);
        for i in 0..50 {
            assert!((p[i] + q[i] - sums[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn iso_line_with_zero_sigmas_copies_the_parent() {
        let mut rng = Rng::seed_from_u64(6);
        let m = Mutation::IsoLineDd { sigma_iso: 0.0, sigma_line: 0.0 };
        assert_eq!(m.apply(&[0.1, 0.2], &[0.5, 0.5], &unit(2), &mut rng), vec![0.1, 0.2]);
    }
}
