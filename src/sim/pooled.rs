//! Several simulations per evaluation (`calibrate.simulations_per_eval = k`): a genome is scored
//! on the histograms pooled over k simulations from k initial states.
//!
//! Pooled rather than the mean of the k scores: S is a concave function (through the square
//! roots of the Hellinger distance) of histograms that each short trial estimates with noise, so
//! the mean of k single-trial scores estimates the score of a *short* trial and keeps its
//! downward bias, whereas S of the pooled histograms estimates the score of the genome's
//! behaviour itself, with k times the samples; it is also how the Control reference is built
//! (trials' frequencies averaged, then scored). Both reduce the variance that the winner's curse
//! feeds on.

use crate::metrics::{score, HistogramSet, Scores};
use crate::sim::evaluate::Evaluator;

impl Evaluator {
    /// Scores every genome on the histograms pooled over `k` simulations: genome `g` is
    /// simulated from the random initial states of `seeds[g * k .. (g + 1) * k]`. The B genomes
    /// run as B x k lanes of the batched engine, so a batch gives the same bits whatever the
    /// thread count. With `k = 1` this is [`Evaluator::evaluate_batch`]. A genome with a
    /// non-finite value scores 0.
    ///
    /// # Panics
    /// When `k` is 0, `seeds.len() != genomes.len() * k`, or a genome's length is not
    /// `settings().genome_len()` (bugs in the caller).
    pub fn evaluate_pooled(&self, genomes: &[&[f64]], seeds: &[u64], k: usize) -> Vec<Scores> {
        self.pooled_histograms_batch(genomes, seeds, k)
            .into_iter()
            .map(|set| set.map_or(Scores::ZERO, |set| score(&set, self.reference())))
            .collect()
    }

    /// The pooled histograms of each genome, as [`Evaluator::evaluate_pooled`] scores them
    /// (`None` for a genome with a non-finite value).
    ///
    /// # Panics
    /// As [`Evaluator::evaluate_pooled`].
    pub fn pooled_histograms_batch(
        &self,
        genomes: &[&[f64]],
        seeds: &[u64],
        k: usize,
    ) -> Vec<Option<HistogramSet>> {
        assert!(k >= 1, "at least one simulation per evaluation");
        assert_eq!(seeds.len(), genomes.len() * k, "k seeds per genome");
        let lanes: Vec<&[f64]> = genomes.iter().flat_map(|g| std::iter::repeat_n(*g, k)).collect();
        let sets = self.histograms_batch(&lanes, seeds);
        if k == 1 {
            return sets;
        }
        sets.chunks(k)
            .map(|parts| {
                let parts: Option<Vec<HistogramSet>> = parts.iter().cloned().collect();
                // Parts of one evaluator share bins and agents, so pooling cannot fail.
                parts.and_then(|p| HistogramSet::pooled(&p).ok())
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use crate::metrics::{histograms, score, HistogramSet, Reference};
    use crate::sim::evaluate::tests::{paper_metrics, random_genome, SQUARE};
    use crate::sim::tests::{checked, paper_settings};
    use crate::sim::{simulate, Evaluator, InitialState, SimSettings};

    fn evaluator() -> Evaluator {
        let settings = checked(SimSettings { frames: 120, ..paper_settings() });
        let sets: Vec<HistogramSet> = (0..2)
            .map(|k| {
                let mut genome = random_genome(&settings, 200 + k);
                let len = genome.len();
                genome[len - 2] = 3.0;
                let init = InitialState::random(&settings, SQUARE, k);
                let trial = simulate(&genome, &init, &settings).unwrap();
                histograms(&trial, &paper_metrics()).unwrap()
            })
            .collect();
        let reference = Reference::from_sets(&sets).unwrap();
        Evaluator::new(settings, paper_metrics(), reference).unwrap()
    }

    #[test]
    fn pooled_score_is_the_score_of_the_summed_histograms_of_recorded_trials() {
        let evaluator = evaluator();
        let settings = evaluator.settings().clone();
        let genomes: Vec<Vec<f64>> = (0..3).map(|k| random_genome(&settings, k)).collect();
        let refs: Vec<&[f64]> = genomes.iter().map(Vec::as_slice).collect();
        let seeds: Vec<u64> = (0..9).map(|k| 500 + k).collect();
        let pooled = evaluator.evaluate_pooled(&refs, &seeds, 3);
        for (g, genome) in genomes.iter().enumerate() {
            let parts: Vec<HistogramSet> = seeds[g * 3..g * 3 + 3]
                .iter()
                .map(|&seed| {
                    let init = InitialState::random(&settings, SQUARE, seed);
                    let trial = simulate(genome, &init, &settings).unwrap();
                    histograms(&trial, &paper_metrics()).unwrap()
                })
                .collect();
            let expected = score(&HistogramSet::pooled(&parts).unwrap(), evaluator.reference());
            assert_eq!(pooled[g], expected, "genome {g}");
        }
    }

    #[test]
    fn one_simulation_per_evaluation_is_the_plain_batch() {
        let evaluator = evaluator();
        let settings = evaluator.settings().clone();
        let genomes: Vec<Vec<f64>> = (0..4).map(|k| random_genome(&settings, k)).collect();
        let refs: Vec<&[f64]> = genomes.iter().map(Vec::as_slice).collect();
        let seeds = [1, 2, 3, 4];
        assert_eq!(
            evaluator.evaluate_pooled(&refs, &seeds, 1),
            evaluator.evaluate_batch(&refs, &seeds)
        );
    }
}
