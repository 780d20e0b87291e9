//! The CVT archive of CVT-MAP-Elites (docs/model.md section 7; Vassiliades et al. 2018): the feature
//! domain is cut into the Voronoi cells of centroids from seeded k-means, each cell keeps its best
//! genome (its elite). Storage is struct-of-arrays, as in pyribs.

use super::exact;
use super::problem::{Bounds, Evaluation};
use crate::atomic::{read_json, write_json as write_json_atomically};
use crate::metrics::Scores;
use crate::seed::{rng_for, Rng};
use crate::Error;
use rand::Rng as _;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Centroids of a centroidal Voronoi tessellation of a box of features.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Centroids {
    n_features: usize,
    /// Centroid `c` is `points[c * n_features .. (c + 1) * n_features]`.
    #[serde(with = "exact::floats")]
    points: Vec<f64>,
}

impl Centroids {
    /// Centroids given explicitly, `n_features` numbers each.
    pub fn from_points(n_features: usize, points: Vec<Vec<f64>>) -> crate::Result<Self> {
        if n_features == 0 || points.is_empty() {
            return Err(Error::Usage("centroids need at least one feature and one cell".into()));
        }
        if let Some((c, p)) = points.iter().enumerate().find(|(_, p)| p.len() != n_features) {
            return Err(Error::Usage(format!(
                "centroid {c} has {} coordinates, expected {n_features}",
                p.len()
            )));
        }
        Ok(Centroids { n_features, points: points.concat() })
    }

    /// `cells` centroids by Lloyd's k-means on `samples` points drawn uniformly in `domain`, from
    /// `seed` (initial centroids: `cells` distinct samples chosen at random; an empty cluster is
    /// re-seeded with the sample farthest from its centroid; stops when the squared centroid shift
    /// falls below `1e-4` times the mean per-feature variance of the samples, as scikit-learn,
    /// or after 300 iterations).
    pub fn kmeans(domain: &Bounds, cells: usize, samples: usize, seed: u64) -> crate::Result<Self> {
        if cells == 0 || samples < cells {
            return Err(Error::Usage(format!(
                "k-means needs at least one cell and at least as many samples as cells \
                 (got {cells} cells, {samples} samples)"
            )));
        }
        let d = domain.dimension();
        let mut rng = rng_for("kmeans", &[seed]);
        let data: Vec<f64> = (0..samples).flat_map(|_| domain.sample(&mut rng)).collect();
        let tolerance = 1e-4 * mean_variance(&data, d);

        let chosen = rand::seq::index::sample(&mut rng, samples, cells);
        let mut centres: Vec<f64> =
            chosen.iter().flat_map(|s| data[s * d..(s + 1) * d].to_vec()).collect();
        for _ in 0..300 {
            let assignment: Vec<(usize, f64)> =
                data.par_chunks(d).map(|x| nearest(&centres, d, x)).collect();
            let mut sums = vec![0.0; cells * d];
            let mut counts = vec![0usize; cells];
            for (x, &(c, _)) in data.chunks(d).zip(&assignment) {
                counts[c] += 1;
                for (s, v) in sums[c * d..(c + 1) * d].iter_mut().zip(x) {
                    *s += v;
                }
            }
            let mut taken = vec![false; samples];
            let mut shift = 0.0;
            for c in 0..cells {
                let new: Vec<f64> = if counts[c] > 0 {
                    sums[c * d..(c + 1) * d].iter().map(|s| s / counts[c] as f64).collect()
                } else {
                    let far = (0..samples)
                        .filter(|&s| !taken[s])
                        .max_by(|&a, &b| {
                            assignment[a].1.total_cmp(&assignment[b].1).then(b.cmp(&a))
                        })
                        .unwrap_or(0);
                    taken[far] = true;
                    data[far * d..(far + 1) * d].to_vec()
                };
                shift += squared_distance(&centres[c * d..(c + 1) * d], &new);
                centres[c * d..(c + 1) * d].copy_from_slice(&new);
            }
            if shift <= tolerance {
                break;
            }
        }
        Ok(Centroids { n_features: d, points: centres })
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.points.len() / self.n_features
    }

    /// Whether there is no cell (never true for a constructed value).
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Number of features (coordinates of a centroid).
    pub fn n_features(&self) -> usize {
        self.n_features
    }

    /// Centroid of `cell`.
    pub fn centroid(&self, cell: usize) -> &[f64] {
        &self.points[cell * self.n_features..(cell + 1) * self.n_features]
    }

    /// The cell of `features`: its nearest centroid (Euclidean; ties to the lower index).
    pub fn cell_of(&self, features: &[f64]) -> usize {
        nearest(&self.points, self.n_features, features).0
    }

    /// Saves the centroids as JSON (atomically), to keep them as an artefact.
    pub fn save(&self, path: &Path) -> crate::Result<()> {
        write_json_atomically(path, self)
    }

    /// Loads centroids saved by [`Centroids::save`].
    pub fn load(path: &Path) -> crate::Result<Self> {
        let c: Centroids = read_json(path)?;
        if c.n_features == 0 || c.points.is_empty() || c.points.len() % c.n_features != 0 {
            return Err(Error::Data(crate::DataError::file(
                path,
                "centroids: expected a non-empty list of points of n_features numbers each",
            )));
        }
        Ok(c)
    }
}

fn squared_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// Index of the nearest centre and the squared distance to it.
fn nearest(centres: &[f64], d: usize, x: &[f64]) -> (usize, f64) {
    let mut best = (0, f64::INFINITY);
    for (c, centre) in centres.chunks_exact(d).enumerate() {
        let dist = squared_distance(centre, x);
        if dist < best.1 {
            best = (c, dist);
        }
    }
    best
}

fn mean_variance(data: &[f64], d: usize) -> f64 {
    let n = (data.len() / d) as f64;
    (0..d)
        .map(|j| {
            let mean = data.iter().skip(j).step_by(d).sum::<f64>() / n;
            data.iter().skip(j).step_by(d).map(|v| (v - mean) * (v - mean)).sum::<f64>() / n
        })
        .sum::<f64>()
        / d as f64
}

/// What [`CvtArchive::insert`] did with an offspring.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InsertOutcome {
    /// It filled an empty cell.
    New,
    /// It replaced a worse elite.
    Improved,
    /// Its cell's elite is at least as good: discarded.
    NotImproved,
    /// NaN objective or feature, or a genome or feature vector of the wrong length: discarded
    /// and counted in [`ArchiveStats::invalid`].
    Invalid,
}

/// Summary statistics of an archive (pyribs' `ArchiveStats`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArchiveStats {
    /// Number of cells.
    pub cells: usize,
    /// Number of filled cells.
    pub filled: usize,
    /// `filled / cells`.
    pub coverage: f64,
    /// Sum over filled cells of `objective - qd_score_offset`.
    pub qd_score: f64,
    /// `qd_score / cells`.
    pub normalised_qd_score: f64,
    /// Highest elite objective (None when empty).
    pub best: Option<f64>,
    /// Mean elite objective (None when empty).
    pub mean: Option<f64>,
    /// Offspring offered to [`CvtArchive::insert`].
    pub offered: u64,
    /// Offspring discarded as invalid (NaN objective or feature).
    pub invalid: u64,
}

/// One elite, for output rows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EliteRow {
    /// Cell index.
    pub cell: usize,
    /// Global index of the evaluation that produced the elite.
    pub index: u64,
    /// The elite's genome.
    #[serde(with = "exact::floats")]
    pub genome: Vec<f64>,
    /// Its evaluation.
    pub evaluation: Evaluation,
}

/// One elite's scores, checkpointed bit-exactly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
struct ExactScores(#[serde(with = "exact::scores")] Option<Scores>);

/// A CVT archive: one elite per Voronoi cell, replaced by a strictly better offspring.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CvtArchive {
    centroids: Centroids,
    solution_dim: usize,
    #[serde(with = "exact::float")]
    qd_score_offset: f64,
    occupied: Vec<bool>,
    /// Elite genomes, `solution_dim` numbers per cell.
    #[serde(with = "exact::floats")]
    genomes: Vec<f64>,
    #[serde(with = "exact::floats")]
    objectives: Vec<f64>,
    /// Elite features, `n_features` numbers per cell.
    #[serde(with = "exact::floats")]
    features: Vec<f64>,
    /// Elite scores (where the problem gives them).
    scores: Vec<ExactScores>,
    indices: Vec<u64>,
    /// Filled cells in the order they were first filled (uniform elite sampling).
    filled: Vec<usize>,
    offered: u64,
    invalid: u64,
}

impl CvtArchive {
    /// An empty archive over `centroids` for genomes of `solution_dim` numbers. The QD score sums
    /// `objective - qd_score_offset` (pyribs' offset; 0 for objectives in `[0, 1]` or `[0, 100]`).
    pub fn new(centroids: Centroids, solution_dim: usize, qd_score_offset: f64) -> Self {
        let k = centroids.len();
        let nf = centroids.n_features();
        CvtArchive {
            centroids,
            solution_dim,
            qd_score_offset,
            occupied: vec![false; k],
            genomes: vec![0.0; k * solution_dim],
            objectives: vec![f64::NAN; k],
            features: vec![f64::NAN; k * nf],
            scores: vec![ExactScores(None); k],
            indices: vec![0; k],
            filled: Vec::new(),
            offered: 0,
            invalid: 0,
        }
    }

    /// The centroids.
    pub fn centroids(&self) -> &Centroids {
        &self.centroids
    }

    /// Genome length.
    pub fn solution_dim(&self) -> usize {
        self.solution_dim
    }

    /// Offers an offspring (produced by evaluation `index`): it goes to the cell of its nearest
    /// centroid and becomes the elite there if the cell is empty or its objective is strictly
    /// higher. An offspring with a NaN objective or feature (or of the wrong shape) is discarded
    /// and counted.
    pub fn insert(&mut self, genome: &[f64], evaluation: &Evaluation, index: u64) -> InsertOutcome {
        self.offered += 1;
        let shaped = genome.len() == self.solution_dim
            && evaluation.features.len() == self.centroids.n_features();
        if !shaped || !evaluation.is_valid() {
            self.invalid += 1;
            return InsertOutcome::Invalid;
        }
        let cell = self.centroids.cell_of(&evaluation.features);
        let outcome = if !self.occupied[cell] {
            self.occupied[cell] = true;
            self.filled.push(cell);
            InsertOutcome::New
        } else if evaluation.objective > self.objectives[cell] {
            InsertOutcome::Improved
        } else {
            return InsertOutcome::NotImproved;
        };
        let (dim, nf) = (self.solution_dim, self.centroids.n_features());
        self.genomes[cell * dim..(cell + 1) * dim].copy_from_slice(genome);
        self.objectives[cell] = evaluation.objective;
        self.features[cell * nf..(cell + 1) * nf].copy_from_slice(&evaluation.features);
        self.scores[cell] = ExactScores(evaluation.scores);
        self.indices[cell] = index;
        outcome
    }

    /// Number of filled cells.
    pub fn filled(&self) -> usize {
        self.filled.len()
    }

    /// The genome of an elite chosen uniformly among the filled cells (None when empty).
    pub fn sample_elite(&self, rng: &mut Rng) -> Option<&[f64]> {
        if self.filled.is_empty() {
            return None;
        }
        let cell = self.filled[rng.gen_range(0..self.filled.len())];
        Some(&self.genomes[cell * self.solution_dim..(cell + 1) * self.solution_dim])
    }

    /// The elite of `cell`, if filled.
    pub fn elite(&self, cell: usize) -> Option<EliteRow> {
        if !self.occupied.get(cell).copied().unwrap_or(false) {
            return None;
        }
        let (dim, nf) = (self.solution_dim, self.centroids.n_features());
        Some(EliteRow {
            cell,
            index: self.indices[cell],
            genome: self.genomes[cell * dim..(cell + 1) * dim].to_vec(),
            evaluation: Evaluation {
                objective: self.objectives[cell],
                features: self.features[cell * nf..(cell + 1) * nf].to_vec(),
                scores: self.scores[cell].0,
            },
        })
    }

    /// All elites, by cell index.
    pub fn rows(&self) -> Vec<EliteRow> {
        (0..self.centroids.len()).filter_map(|c| self.elite(c)).collect()
    }

    /// The elite with the highest objective (lowest cell on ties).
    pub fn best_elite(&self) -> Option<EliteRow> {
        let mut best: Option<usize> = None;
        for c in 0..self.occupied.len() {
            if self.occupied[c] && best.is_none_or(|b| self.objectives[c] > self.objectives[b]) {
                best = Some(c);
            }
        }
        best.and_then(|c| self.elite(c))
    }

    /// Coverage, QD score, best and mean elite objective, counters.
    pub fn stats(&self) -> ArchiveStats {
        let cells = self.centroids.len();
        let values: Vec<f64> = self.filled.iter().map(|&c| self.objectives[c]).collect();
        let qd_score = values.iter().map(|v| v - self.qd_score_offset).sum::<f64>();
        let n = values.len();
        ArchiveStats {
            cells,
            filled: n,
            coverage: n as f64 / cells as f64,
            qd_score,
            normalised_qd_score: qd_score / cells as f64,
            best: values.iter().copied().reduce(f64::max),
            mean: (n > 0).then(|| values.iter().sum::<f64>() / n as f64),
            offered: self.offered,
            invalid: self.invalid,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square_centroids() -> Centroids {
        Centroids::from_points(2, vec![vec![0.0, 0.0], vec![1.0, 0.0], vec![0.0, 1.0]]).unwrap()
    }

    #[test]
    fn insert_goes_to_the_nearest_centroid_and_keeps_the_strictly_better() {
        let mut a = CvtArchive::new(square_centroids(), 1, 0.0);
        assert_eq!(a.insert(&[1.0], &Evaluation::new(0.5, vec![0.9, 0.2]), 0), InsertOutcome::New);
        assert_eq!(a.elite(1).unwrap().genome, vec![1.0]);
        let same = Evaluation::new(0.5, vec![0.8, 0.0]);
        assert_eq!(a.insert(&[2.0], &same, 1), InsertOutcome::NotImproved);
        let better = Evaluation::new(0.6, vec![0.7, 0.1]);
        assert_eq!(a.insert(&[3.0], &better, 2), InsertOutcome::Improved);
        let elite = a.elite(1).unwrap();
        assert_eq!(
            (elite.genome, elite.index, elite.evaluation.features),
            (vec![3.0], 2, vec![0.7, 0.1])
        );
        assert_eq!(a.filled(), 1);
    }

    #[test]
    fn nan_or_misshapen_offspring_are_discarded_and_counted() {
        let mut a = CvtArchive::new(square_centroids(), 1, 0.0);
        let wrong_features = Evaluation::new(1.0, vec![0.0]);
        assert_eq!(a.insert(&[0.0], &wrong_features, 2), InsertOutcome::Invalid);
        let good = Evaluation::new(1.0, vec![0.0, 0.0]);
        assert_eq!(a.insert(&[0.0, 1.0], &good, 3), InsertOutcome::Invalid);
        assert_eq!(
            a.insert(&[0.0], &Evaluation::new(f64::NAN, vec![0.0, 0.0]), 0),
            InsertOutcome::Invalid
        );
        assert_eq!(
            a.insert(&[0.0], &Evaluation::new(1.0, vec![f64::NAN, 0.0]), 1),
            InsertOutcome::Invalid
        );
        let s = a.stats();
        assert_eq!((s.filled, s.offered, s.invalid), (0, 4, 4));
    }

    #[test]
    fn stats_sum_objectives_over_filled_cells() {
        let mut a = CvtArchive::new(square_centroids(), 1, 0.25);
        a.insert(&[0.0], &Evaluation::new(1.0, vec![0.0, 0.1]), 0);
        a.insert(&[0.0], &Evaluation::new(3.0, vec![0.0, 0.9]), 1);
        let s = a.stats();
        assert_eq!(s.filled, 2);
        assert_eq!(s.coverage, 2.0 / 3.0);
        assert_eq!(s.qd_score, 3.5);
        assert_eq!(s.normalised_qd_score, 3.5 / 3.0);
        assert_eq!((s.best, s.mean), (Some(3.0), Some(2.0)));
        assert_eq!(a.best_elite().unwrap().cell, 2);
    }

    #[test]
    fn kmeans_is_seeded_and_spreads_centroids_over_the_domain() {
        let domain = Bounds::uniform(2, 0.0, 1.0).unwrap();
        let a = Centroids::kmeans(&domain, 4, 2000, 7).unwrap();
        let b = Centroids::kmeans(&domain, 4, 2000, 7).unwrap();
        assert_eq!(a, b);
        // Four k-means centroids of the uniform unit square sit near the quadrant centres.
        let mut quadrants: Vec<usize> = (0..4)
            .map(|c| {
                let p = a.centroid(c);
                assert!((p[0] - 0.5).abs() > 0.15 && (p[1] - 0.5).abs() > 0.15, "{p:?}");
                (p[0] > 0.5) as usize * 2 + (p[1] > 0.5) as usize
            })
            .collect();
        quadrants.sort();
        assert_eq!(quadrants, vec![0, 1, 2, 3]);
    }

    #[test]
    fn centroids_survive_save_and_load() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("centroids.json");
        let c = Centroids::kmeans(&Bounds::uniform(3, 0.0, 1.0).unwrap(), 5, 500, 1).unwrap();
        c.save(&path).unwrap();
        assert_eq!(Centroids::load(&path).unwrap(), c);
    }
}
