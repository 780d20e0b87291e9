//! What an optimiser works on: a [`Problem`] (a genome in, an [`Evaluation`] out) and the box
//! [`Bounds`] of the genome domain (docs/model.md section 7: *default* `[-1, 1]` for every weight).

use super::exact;
use crate::metrics::Scores;
use crate::seed::Rng;
use crate::Error;
use rand::Rng as _;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The result of evaluating one genome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// The objective, maximised (for shoal: the biomimetism score S).
    #[serde(with = "exact::float")]
    pub objective: f64,
    /// The features (measures) that place the genome in an archive; for shoal
    /// `(I_D, I_L, I_P, I_E)`. NSGA-III maximises them as its objective vector.
    #[serde(with = "exact::floats")]
    pub features: Vec<f64>,
    /// The genome's scores, where the problem is shoal's simulation (all six similarities
    /// and S); `None` for other problems.
    #[serde(default, with = "exact::scores")]
    pub scores: Option<Scores>,
}

impl Evaluation {
    /// An evaluation with an objective and features and no scores.
    pub fn new(objective: f64, features: Vec<f64>) -> Self {
        Evaluation { objective, features, scores: None }
    }

    /// Whether the objective and every feature are numbers (not NaN). Invalid evaluations are
    /// counted but never enter an archive, a ranking or the best-so-far.
    pub fn is_valid(&self) -> bool {
        !self.objective.is_nan() && self.features.iter().all(|f| !f.is_nan())
    }
}

/// A problem to optimise: a genome of `dimension` numbers, maximised objective, optional features.
///
/// `index` is the global, 0-based index of the evaluation in the run (counted by the
/// [`Executor`](super::Executor)); a stochastic problem derives its randomness from it (and its
/// run seed) so that results never depend on the thread count or on batch scheduling.
pub trait Problem: Sync {
    /// Length of a genome.
    fn dimension(&self) -> usize;

    /// Number of features of an evaluation (0: none, no archive).
    fn n_features(&self) -> usize {
        0
    }

    /// Evaluates one genome.
    fn evaluate(&self, genome: &[f64], index: u64) -> Evaluation;

    /// Evaluates a batch whose first genome has global index `first_index`; the default runs
    /// [`Problem::evaluate`] in parallel with rayon, results in the order of `genomes`.
    fn evaluate_batch(&self, genomes: &[Vec<f64>], first_index: u64) -> Vec<Evaluation> {
        genomes
            .par_iter()
            .enumerate()
            .map(|(i, g)| self.evaluate(g, first_index + i as u64))
            .collect()
    }
}

/// A [`Problem`] made from a closure `genome -> (objective, features)`.
pub struct FnProblem<F> {
    dimension: usize,
    n_features: usize,
    function: F,
}

impl<F> FnProblem<F>
where
    F: Fn(&[f64]) -> (f64, Vec<f64>) + Sync,
{
    /// Wraps `function`, which takes genomes of `dimension` numbers and returns `n_features`
    /// features (the executor checks that count).
    pub fn new(dimension: usize, n_features: usize, function: F) -> Self {
        FnProblem { dimension, n_features, function }
    }
}

impl<F> Problem for FnProblem<F>
where
    F: Fn(&[f64]) -> (f64, Vec<f64>) + Sync,
{
    fn dimension(&self) -> usize {
        self.dimension
    }

    fn n_features(&self) -> usize {
        self.n_features
    }

    fn evaluate(&self, genome: &[f64], _index: u64) -> Evaluation {
        let (objective, features) = (self.function)(genome);
        Evaluation::new(objective, features)
    }
}

/// A box `[lower_i, upper_i]` per coordinate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    #[serde(with = "exact::floats")]
    lower: Vec<f64>,
    #[serde(with = "exact::floats")]
    upper: Vec<f64>,
}

impl Bounds {
    /// The box with the given corners; every `lower_i < upper_i`, all finite.
    pub fn new(lower: Vec<f64>, upper: Vec<f64>) -> crate::Result<Self> {
        if lower.len() != upper.len() || lower.is_empty() {
            return Err(Error::Usage(format!(
                "bounds need as many lower as upper values, at least one (got {} and {})",
                lower.len(),
                upper.len()
            )));
        }
        for (i, (lo, hi)) in lower.iter().zip(&upper).enumerate() {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(Error::Usage(format!(
                    "bounds of coordinate {i}: expected finite lower < upper, got [{lo}, {hi}]"
                )));
            }
        }
        Ok(Bounds { lower, upper })
    }

    /// The cube `[lower, upper]^dimension`.
    pub fn uniform(dimension: usize, lower: f64, upper: f64) -> crate::Result<Self> {
        Bounds::new(vec![lower; dimension], vec![upper; dimension])
    }

    /// Number of coordinates.
    pub fn dimension(&self) -> usize {
        self.lower.len()
    }

    /// Lower corner.
    pub fn lower(&self) -> &[f64] {
        &self.lower
    }

    /// Upper corner.
    pub fn upper(&self) -> &[f64] {
        &self.upper
    }

    /// Width `upper_i - lower_i` of coordinate `i`.
    pub fn width(&self, i: usize) -> f64 {
        self.upper[i] - self.lower[i]
    }

    /// A point drawn uniformly in the box.
    pub fn sample(&self, rng: &mut Rng) -> Vec<f64> {
        self.lower.iter().zip(&self.upper).map(|(&lo, &hi)| rng.gen_range(lo..hi)).collect()
    }

    /// `x` with every coordinate clamped into the box.
    pub fn clip(&self, x: &mut [f64]) {
        for ((v, &lo), &hi) in x.iter_mut().zip(&self.lower).zip(&self.upper) {
            *v = v.clamp(lo, hi);
        }
    }

    /// `x` folded into the box by mirror reflection at the bounds (periodic with period twice the
    /// width, so any real number maps inside and the map is continuous).
    pub fn reflect(&self, x: &mut [f64]) {
        for ((v, &lo), &hi) in x.iter_mut().zip(&self.lower).zip(&self.upper) {
            if *v < lo || *v > hi {
                let width = hi - lo;
                let folded = (*v - lo).rem_euclid(2.0 * width);
                *v = if folded <= width { lo + folded } else { hi - (folded - width) };
                *v = v.clamp(lo, hi);
            }
        }
    }

    pub(crate) fn check_dimension(&self, dimension: usize, what: &str) -> crate::Result<()> {
        if self.dimension() != dimension {
            return Err(Error::Usage(format!(
                "{what}: the domain has {} coordinates but the problem's genome has {dimension}",
                self.dimension()
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn bounds_reject_empty_or_inverted_boxes() {
        assert!(Bounds::new(vec![], vec![]).is_err());
        assert!(Bounds::new(vec![1.0], vec![0.0]).is_err());
        assert!(Bounds::new(vec![0.0], vec![f64::INFINITY]).is_err());
        assert!(Bounds::new(vec![0.0, 1.0], vec![1.0]).is_err());
    }

    #[test]
    fn reflect_mirrors_at_the_bounds() {
        let b = Bounds::uniform(5, -1.0, 1.0).unwrap();
        let mut x = vec![1.5, -1.25, 3.5, 0.3, -5.0];
        b.reflect(&mut x);
        assert_eq!(x, vec![0.5, -0.75, -0.5, 0.3, -1.0]);
    }

    #[test]
    fn samples_lie_in_the_box() {
        let b = Bounds::new(vec![0.0, -3.0], vec![1.0, -2.0]).unwrap();
        let mut rng = Rng::seed_from_u64(1);
        for _ in 0..100 {
            let x = b.sample(&mut rng);
            assert!((0.0..1.0).contains(&x[0]) && (-3.0..-2.0).contains(&x[1]));
        }
    }

    #[test]
    fn evaluation_with_nan_feature_is_invalid() {
        assert!(Evaluation::new(1.0, vec![0.5]).is_valid());
        assert!(!Evaluation::new(f64::NAN, vec![0.5]).is_valid());
        assert!(!Evaluation::new(1.0, vec![f64::NAN]).is_valid());
    }
}
