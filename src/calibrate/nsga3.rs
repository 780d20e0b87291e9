//! NSGA-III (docs/model.md section 7; Deb & Jain 2014): reference-point based many-objective selection.
//! The objective vector is an evaluation's features (for shoal the four similarities
//! `I_D, I_L, I_P, I_E`), all maximised. Parents are paired at random; children come from SBX
//! crossover (DEAP's bounded SBX) and bounded polynomial mutation, as in Deb & Jain's experiments
//! (crossover probability 1, eta_c = 30; mutation probability 1/n per gene, eta_m = 20).
//! Invalid evaluations (a NaN anywhere) never enter the population.

use super::archive::CvtArchive;
use super::emitter::{Emitter, Member};
use super::exact;
use super::problem::{Bounds, Evaluation};
use super::variation::{polynomial_bounded, sbx_bounded};
use crate::seed::Rng;
use crate::validate::{Valid, Validate};
use crate::Error;
use rand::seq::SliceRandom;
use rand::Rng as _;
use serde::{Deserialize, Serialize};

/// Settings of NSGA-III.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Nsga3Settings {
    /// Population size, also the offspring per generation (paper: 120).
    pub population: usize,
    /// Das-Dennis divisions per objective (paper: 7, giving 120 points for 4 objectives).
    pub divisions: usize,
    /// Probability that a pair of parents is crossed (Deb & Jain: 1).
    #[serde(with = "exact::float")]
    pub crossover_probability: f64,
    /// SBX distribution index (Deb & Jain: 30).
    #[serde(with = "exact::float")]
    pub eta_crossover: f64,
    /// Polynomial mutation distribution index (Deb & Jain: 20).
    #[serde(with = "exact::float")]
    pub eta_mutation: f64,
    /// Per-gene mutation probability; None: 1 / genome length.
    #[serde(with = "exact::optional_float")]
    pub mutation_probability: Option<f64>,
}

impl Default for Nsga3Settings {
    fn default() -> Self {
        Nsga3Settings {
            population: 120,
            divisions: 7,
            crossover_probability: 1.0,
            eta_crossover: 30.0,
            eta_mutation: 20.0,
            mutation_probability: None,
        }
    }
}

impl Validate for Nsga3Settings {
    /// Checks every setting, with its key in `[calibrate.nsga3]` ([`crate::validate`]).
    fn validate(&self) -> crate::validate::Checked {
        use crate::validate::{at_least, fraction, positive};
        at_least("population", self.population, 4)?;
        at_least("divisions", self.divisions, 1)?;
        fraction("crossover_prob", self.crossover_probability)?;
        positive("crossover_eta", self.eta_crossover)?;
        positive("mutation_eta", self.eta_mutation)?;
        match self.mutation_probability {
            Some(p) => fraction("mutation_prob", p),
            None => Ok(()),
        }
    }
}

/// The Das-Dennis reference points: every vector of `n_objectives` multiples of `1 / divisions`
/// that sum to 1 (`C(divisions + n_objectives - 1, n_objectives - 1)` points).
pub fn das_dennis(n_objectives: usize, divisions: usize) -> Vec<Vec<f64>> {
    fn fill(left: usize, slots: usize, prefix: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
        if slots == 1 {
            prefix.push(left);
            out.push(prefix.clone());
            prefix.pop();
            return;
        }
        for k in 0..=left {
            prefix.push(k);
            fill(left - k, slots - 1, prefix, out);
            prefix.pop();
        }
    }
    if n_objectives == 0 {
        return Vec::new();
    }
    let mut counts = Vec::new();
    fill(divisions, n_objectives, &mut Vec::new(), &mut counts);
    let p = divisions.max(1) as f64;
    counts.into_iter().map(|c| c.into_iter().map(|k| k as f64 / p).collect()).collect()
}

/// Fronts of non-dominated points (minimisation), each a list of indices in increasing order.
pub fn non_dominated_fronts(points: &[Vec<f64>]) -> Vec<Vec<usize>> {
    let n = points.len();
    let dominates = |a: &[f64], b: &[f64]| {
        a.iter().zip(b).all(|(x, y)| x <= y) && a.iter().zip(b).any(|(x, y)| x < y)
    };
    let mut dominated_by_count = vec![0usize; n];
    let mut dominates_list = vec![Vec::new(); n];
    for i in 0..n {
        for j in i + 1..n {
            if dominates(&points[i], &points[j]) {
                dominates_list[i].push(j);
                dominated_by_count[j] += 1;
            } else if dominates(&points[j], &points[i]) {
                dominates_list[j].push(i);
                dominated_by_count[i] += 1;
            }
        }
    }
    let mut fronts = Vec::new();
    let mut current: Vec<usize> = (0..n).filter(|&i| dominated_by_count[i] == 0).collect();
    while !current.is_empty() {
        let mut next = Vec::new();
        for &i in &current {
            for &j in &dominates_list[i] {
                dominated_by_count[j] -= 1;
                if dominated_by_count[j] == 0 {
                    next.push(j);
                }
            }
        }
        next.sort_unstable();
        fronts.push(std::mem::replace(&mut current, next));
    }
    fronts
}

/// The NSGA-III emitter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Nsga3 {
    settings: Valid<Nsga3Settings>,
    domain: Bounds,
    #[serde(with = "exact::float_rows")]
    reference_points: Vec<Vec<f64>>,
    population: Vec<Member>,
    started: bool,
}

impl Nsga3 {
    /// NSGA-III in `domain` with `n_objectives` objectives (the features of an evaluation), with
    /// checked settings ([`Validate::check`]; the configuration's arrive checked).
    pub fn new(
        settings: Valid<Nsga3Settings>,
        domain: Bounds,
        n_objectives: usize,
    ) -> crate::Result<Self> {
        if n_objectives < 2 {
            return Err(Error::Usage(format!(
                "NSGA-III needs at least 2 objectives (the problem's features), got {n_objectives}"
            )));
        }
        let reference_points = das_dennis(n_objectives, settings.divisions);
        Ok(Nsga3 { settings, domain, reference_points, population: Vec::new(), started: false })
    }

    /// The reference points.
    pub fn reference_points(&self) -> &[Vec<f64>] {
        &self.reference_points
    }

    /// Environmental selection of `target` members from `pool` (Deb & Jain 2014, algorithm 1).
    fn select(&self, pool: Vec<Member>, target: usize, rng: &mut Rng) -> Vec<Member> {
        if pool.len() <= target {
            return pool;
        }
        let costs: Vec<Vec<f64>> =
            pool.iter().map(|m| m.evaluation.features.iter().map(|f| -f).collect()).collect();
        let fronts = non_dominated_fronts(&costs);
        let mut chosen: Vec<usize> = Vec::with_capacity(target);
        let mut last: Vec<usize> = Vec::new();
        for front in fronts {
            if chosen.len() + front.len() <= target {
                chosen.extend(&front);
                if chosen.len() == target {
                    break;
                }
            } else {
                last = front;
                break;
            }
        }
        if !last.is_empty() {
            let candidates: Vec<usize> = chosen.iter().chain(&last).copied().collect();
            let normalised = normalise(&costs, &candidates);
            let (niche, distance): (Vec<usize>, Vec<f64>) =
                normalised.iter().map(|f| associate(f, &self.reference_points)).unzip();
            let mut count = vec![0usize; self.reference_points.len()];
            for slot in 0..chosen.len() {
                count[niche[slot]] += 1;
            }
            // Slots of `candidates` still available, from the last front.
            let mut open: Vec<usize> = (chosen.len()..candidates.len()).collect();
            let mut excluded = vec![false; self.reference_points.len()];
            while chosen.len() < target {
                let least = (0..count.len()).filter(|&j| !excluded[j]).map(|j| count[j]).min();
                let Some(least) = least else { break };
                let tied: Vec<usize> =
                    (0..count.len()).filter(|&j| !excluded[j] && count[j] == least).collect();
                let j = tied[rng.gen_range(0..tied.len())];
                let members: Vec<usize> = open.iter().copied().filter(|&s| niche[s] == j).collect();
                if members.is_empty() {
                    excluded[j] = true;
                    continue;
                }
                let pick = if count[j] == 0 {
                    *members
                        .iter()
                        .min_by(|&&a, &&b| distance[a].total_cmp(&distance[b]).then(a.cmp(&b)))
                        .unwrap_or(&members[0])
                } else {
                    members[rng.gen_range(0..members.len())]
                };
                chosen.push(candidates[pick]);
                open.retain(|&s| s != pick);
                count[j] += 1;
            }
        }
        let mut pool: Vec<Option<Member>> = pool.into_iter().map(Some).collect();
        chosen.iter().filter_map(|&i| pool[i].take()).collect()
    }

    fn offspring(&self, rng: &mut Rng) -> Vec<Vec<f64>> {
        let n = self.settings.population;
        let genes = self.domain.dimension();
        let mutation = self.settings.mutation_probability.unwrap_or(1.0 / genes as f64);
        let mut out = Vec::with_capacity(n + 1);
        while out.len() < n {
            let mut order: Vec<usize> = (0..self.population.len()).collect();
            order.shuffle(rng);
            for pair in order.chunks(2) {
                let mut a = self.population[pair[0]].genome.clone();
                let mut b = self.population[pair[pair.len() - 1]].genome.clone();
                if rng.gen::<f64>() < self.settings.crossover_probability {
                    sbx_bounded(&mut a, &mut b, self.settings.eta_crossover, &self.domain, rng);
                }
                polynomial_bounded(&mut a, self.settings.eta_mutation, mutation, &self.domain, rng);
                polynomial_bounded(&mut b, self.settings.eta_mutation, mutation, &self.domain, rng);
                out.push(a);
                out.push(b);
            }
        }
        out.truncate(n);
        out
    }
}

/// Normalised costs of `members` (Deb & Jain 2014, section IV-C): translated by the ideal point,
/// divided by the intercepts of the hyperplane through the extreme points; when that hyperplane is
/// degenerate (singular, or an intercept not positive and finite), by the nadir of `members`.
fn normalise(costs: &[Vec<f64>], members: &[usize]) -> Vec<Vec<f64>> {
    let m = costs[members[0]].len();
    let ideal: Vec<f64> = (0..m)
        .map(|j| members.iter().map(|&i| costs[i][j]).fold(f64::INFINITY, f64::min))
        .collect();
    let translated: Vec<Vec<f64>> = members
        .iter()
        .map(|&i| costs[i].iter().zip(&ideal).map(|(c, z)| c - z).collect())
        .collect();
    let extremes: Vec<Vec<f64>> = (0..m)
        .map(|axis| {
            let asf = |f: &Vec<f64>| {
                f.iter()
                    .enumerate()
                    .map(|(j, v)| v / if j == axis { 1.0 } else { 1e-6 })
                    .fold(f64::NEG_INFINITY, f64::max)
            };
            let best = (0..translated.len())
                .min_by(|&a, &b| {
                    asf(&translated[a]).total_cmp(&asf(&translated[b])).then(a.cmp(&b))
                })
                .unwrap_or(0);
            translated[best].clone()
        })
        .collect();
    let nadir: Vec<f64> =
        (0..m).map(|j| translated.iter().map(|f| f[j]).fold(0.0, f64::max)).collect();
    let intercepts = match solve(&extremes, &vec![1.0; m]) {
        Some(b) if b.iter().all(|&x| x > 0.0) => {
            let a: Vec<f64> = b.iter().map(|x| 1.0 / x).collect();
            if a.iter().all(|x| x.is_finite() && *x > 1e-10) {
                a
            } else {
                nadir
            }
        }
        _ => nadir,
    };
    translated
        .into_iter()
        .map(|f| {
            f.iter().zip(&intercepts).map(|(v, a)| if *a > 1e-10 { v / a } else { *v }).collect()
        })
        .collect()
}

/// The nearest reference line to `f` and the perpendicular distance to it.
fn associate(f: &[f64], reference_points: &[Vec<f64>]) -> (usize, f64) {
    let mut best = (0, f64::INFINITY);
    for (j, w) in reference_points.iter().enumerate() {
        let ww: f64 = w.iter().map(|x| x * x).sum();
        let t = f.iter().zip(w).map(|(a, b)| a * b).sum::<f64>() / ww;
        let d2: f64 = f.iter().zip(w).map(|(a, b)| (a - t * b).powi(2)).sum();
        if d2 < best.1 {
            best = (j, d2);
        }
    }
    (best.0, best.1.sqrt())
}

/// Solves `a x = b` (rows of `a`) by Gaussian elimination with partial pivoting; None if singular.
fn solve(a: &[Vec<f64>], b: &[f64]) -> Option<Vec<f64>> {
    let n = b.len();
    let mut m: Vec<Vec<f64>> =
        a.iter().zip(b).map(|(row, &r)| row.iter().copied().chain([r]).collect()).collect();
    for col in 0..n {
        let pivot = (col..n).max_by(|&i, &j| m[i][col].abs().total_cmp(&m[j][col].abs()))?;
        if m[pivot][col].abs() < 1e-12 {
            return None;
        }
        m.swap(col, pivot);
        let (upper, lower) = m.split_at_mut(col + 1);
        let pivot_row = &upper[col];
        for row in lower.iter_mut() {
            let factor = row[col] / pivot_row[col];
            for (r, p) in row[col..].iter_mut().zip(&pivot_row[col..]) {
                *r -= factor * p;
            }
        }
    }
    let mut x = vec![0.0; n];
    for row in (0..n).rev() {
        let s: f64 = (row + 1..n).map(|k| m[row][k] * x[k]).sum();
        x[row] = (m[row][n] - s) / m[row][row];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

impl Emitter for Nsga3 {
    fn ask(&mut self, _: Option<&CvtArchive>, rng: &mut Rng) -> crate::Result<Vec<Vec<f64>>> {
        if !self.started || self.population.is_empty() {
            return Ok((0..self.settings.population).map(|_| self.domain.sample(rng)).collect());
        }
        Ok(self.offspring(rng))
    }

    fn tell(
        &mut self,
        genomes: &[Vec<f64>],
        evaluations: &[Evaluation],
        first_index: u64,
        rng: &mut Rng,
    ) {
        self.started = true;
        let newcomers =
            genomes.iter().zip(evaluations).enumerate().filter(|(_, (_, e))| e.is_valid()).map(
                |(i, (g, e))| Member {
                    index: first_index + i as u64,
                    genome: g.clone(),
                    evaluation: e.clone(),
                },
            );
        let mut pool = std::mem::take(&mut self.population);
        pool.extend(newcomers);
        self.population = self.select(pool, self.settings.population, rng);
    }

    fn population(&self) -> Vec<Member> {
        self.population.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn das_dennis_gives_120_points_for_4_objectives_and_7_divisions() {
        let points = das_dennis(4, 7);
        assert_eq!(points.len(), 120);
        assert!(points.iter().all(|p| (p.iter().sum::<f64>() - 1.0).abs() < 1e-12));
        assert_eq!(das_dennis(3, 2).len(), 6);
        assert!(das_dennis(3, 2).contains(&vec![0.5, 0.0, 0.5]));
    }

    #[test]
    fn non_dominated_fronts_layer_points() {
        let points = vec![
            vec![1.0, 1.0],
            vec![0.0, 2.0],
            vec![2.0, 2.0],
            vec![2.0, 0.0],
            vec![3.0, 3.0],
            vec![1.0, 1.0],
        ];
        assert_eq!(non_dominated_fronts(&points), vec![vec![0, 1, 3, 5], vec![2], vec![4]]);
    }

    #[test]
    fn intercepts_normalise_a_simplex_front_to_the_unit_simplex() {
        // Points on the plane f1/2 + f2/4 = 1 (after translation by the ideal point 0).
        let costs = vec![vec![2.0, 0.0], vec![0.0, 4.0], vec![1.0, 2.0]];
        let n = normalise(&costs, &[0, 1, 2]);
        assert_eq!(n, vec![vec![1.0, 0.0], vec![0.0, 1.0], vec![0.5, 0.5]]);
    }

    #[test]
    fn association_picks_the_nearest_reference_line() {
        let refs = das_dennis(2, 2); // (0,1), (0.5,0.5), (1,0)
        assert_eq!(associate(&[0.9, 1.0], &refs).0, 1);
        let (j, d) = associate(&[2.0, 0.0], &refs);
        assert_eq!((j, d), (2, 0.0));
    }

    #[test]
    fn solve_finds_the_exact_solution_or_reports_singular() {
        let x = solve(&[vec![2.0, 1.0], vec![1.0, 3.0]], &[3.0, 5.0]).unwrap();
        assert!((x[0] - 0.8).abs() < 1e-15 && (x[1] - 1.4).abs() < 1e-15);
        assert!(solve(&[vec![1.0, 2.0], vec![2.0, 4.0]], &[1.0, 1.0]).is_none());
    }
}
