//! Standard test problems for checking and comparing the optimisers (sphere, Rosenbrock,
//! Rastrigin, DTLZ1/DTLZ2, pyribs' sphere with linear-projection measures). They are public so
//! that tests, benches and users check an optimiser the same way.

use super::problem::{Evaluation, Problem};

/// `sum x_i^2` (minimum 0 at the origin).
pub fn sphere(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

/// `sum 100 (x_{i+1} - x_i^2)^2 + (1 - x_i)^2` (minimum 0 at all-ones).
pub fn rosenbrock(x: &[f64]) -> f64 {
    x.windows(2).map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2)).sum()
}

/// `10 n + sum x_i^2 - 10 cos(2 pi x_i)` (minimum 0 at the origin, a local minimum near every
/// integer point).
pub fn rastrigin(x: &[f64]) -> f64 {
    10.0 * x.len() as f64
        + x.iter().map(|v| v * v - 10.0 * (2.0 * std::f64::consts::PI * v).cos()).sum::<f64>()
}

/// DTLZ2 (Deb et al. 2002) with `m` objectives, minimised; `x` in `[0, 1]^n`, `n >= m`. The
/// Pareto front is the unit sphere's positive orthant (`sum f_i^2 = 1`), reached when
/// `x_i = 0.5` for `i >= m - 1`.
pub fn dtlz2(x: &[f64], m: usize) -> Vec<f64> {
    let g: f64 = x[m - 1..].iter().map(|v| (v - 0.5).powi(2)).sum();
    let half_pi = std::f64::consts::FRAC_PI_2;
    (0..m)
        .map(|i| {
            let mut f = 1.0 + g;
            for v in &x[..m - 1 - i] {
                f *= (v * half_pi).cos();
            }
            if i > 0 {
                f *= (x[m - 1 - i] * half_pi).sin();
            }
            f
        })
        .collect()
}

/// DTLZ1 (Deb et al. 2002) with `m` objectives, minimised; `x` in `[0, 1]^n`. The Pareto front is
/// the simplex `sum f_i = 0.5`, reached when `x_i = 0.5` for `i >= m - 1`.
pub fn dtlz1(x: &[f64], m: usize) -> Vec<f64> {
    let tail = &x[m - 1..];
    let g = 100.0
        * (tail.len() as f64
            + tail
                .iter()
                .map(|v| (v - 0.5).powi(2) - (20.0 * std::f64::consts::PI * (v - 0.5)).cos())
                .sum::<f64>());
    (0..m)
        .map(|i| {
            let mut f = 0.5 * (1.0 + g);
            for v in &x[..m - 1 - i] {
                f *= v;
            }
            if i > 0 {
                f *= 1.0 - x[m - 1 - i];
            }
            f
        })
        .collect()
}

/// pyribs' `examples/sphere.py` problem: a shifted sphere in `dimension` numbers, objective
/// `100 (raw - worst) / (0 - worst)` in `[0, 100]` with `raw = sum (x_i - 2.048)^2` and
/// `worst = dimension (-5.12 - 2.048)^2`; features `(sum_{i < n/2} c(x_i), sum_{i >= n/2} c(x_i))`
/// with `c(x) = x` if `|x| <= 5.12`, else `5.12 / x`.
#[derive(Debug, Clone, Copy)]
pub struct SphereLinearProjection {
    /// Genome length (pyribs: 100).
    pub dimension: usize,
}

impl SphereLinearProjection {
    /// The feature domain pyribs uses: `[-5.12 n/2, 5.12 n/2]^2`.
    pub fn feature_range(&self) -> (f64, f64) {
        let half = 5.12 * (self.dimension / 2) as f64;
        (-half, half)
    }
}

impl Problem for SphereLinearProjection {
    fn dimension(&self) -> usize {
        self.dimension
    }

    fn n_features(&self) -> usize {
        2
    }

    fn evaluate(&self, x: &[f64], _index: u64) -> Evaluation {
        let shift = 5.12 * 0.4;
        let worst = (-5.12f64 - shift).powi(2) * x.len() as f64;
        let raw: f64 = x.iter().map(|v| (v - shift).powi(2)).sum();
        let objective = (raw - worst) * 100.0 / (0.0 - worst);
        let clip = |v: f64| if v.abs() <= 5.12 { v } else { 5.12 / v };
        let half = x.len() / 2;
        let features = vec![
            x[..half].iter().map(|&v| clip(v)).sum(),
            x[half..].iter().map(|&v| clip(v)).sum(),
        ];
        Evaluation::new(objective, features)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_functions_vanish_at_their_optima() {
        assert_eq!(sphere(&[0.0; 5]), 0.0);
        assert_eq!(rosenbrock(&[1.0; 5]), 0.0);
        assert!(rastrigin(&[0.0; 5]).abs() < 1e-12);
        assert_eq!(rosenbrock(&[0.0, 0.0]), 1.0);
    }

    #[test]
    fn dtlz_fronts_hold_at_half_tails() {
        let x = [0.3, 0.8, 0.5, 0.5, 0.5];
        let f2 = dtlz2(&x, 3);
        assert!((f2.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-12);
        let f1 = dtlz1(&x, 3);
        assert!((f1.iter().sum::<f64>() - 0.5).abs() < 1e-12);
    }

    #[test]
    fn sphere_projection_scores_100_at_the_shift_and_0_at_the_worst_corner() {
        let p = SphereLinearProjection { dimension: 4 };
        let best = p.evaluate(&[2.048; 4], 0);
        assert!((best.objective - 100.0).abs() < 1e-12);
        assert_eq!(best.features, vec![4.096, 4.096]);
        let worst = p.evaluate(&[-5.12; 4], 0);
        assert!(worst.objective.abs() < 1e-12);
        assert_eq!(p.evaluate(&[10.24, 0.0, 0.0, 0.0], 0).features, vec![0.5, 0.0]);
    }
}
