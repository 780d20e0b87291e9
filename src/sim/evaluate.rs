//! From a genome to a trajectory or to scores (docs/model.md section 5, scored by sections 2 to 4 as
//! section 7's objective).
//!
//! [`simulate`] records a trajectory; [`Evaluator::evaluate_batch`] scores many genomes without
//! storing any trajectory: blocks of genomes run as the lanes of one engine, each lane feeding
//! its own histogram accumulator frame by frame, and rayon spreads the blocks over the current
//! thread pool. A lane's result depends only on its genome and seed, so a batch gives the same
//! bits whatever the thread count, the block it lands in, or the batch it is part of.

use rayon::prelude::*;

use crate::data::trial::{Arena, Trial};
use crate::error::{Error, Result};
use crate::metrics::accumulator::LaneAccumulator;
use crate::metrics::{
    score, HistogramAccumulator, HistogramSet, MetricsSettings, Reference, Scores,
};
use crate::sim::engine::{simulate_frames, Engine};
use crate::sim::mlp::Mlp;
use crate::sim::real::Real;
use crate::sim::state::InitialState;
use crate::sim::{CheckedSim, Precision, SimSettings};

/// Lanes of a block, in either precision: a trip count the loop vectoriser takes (with 8 it
/// unrolls the lane loops instead and vectorises them poorly), two (f32) or four (f64) AVX2
/// registers per operation to hide latency, and few enough that the state stays in L1. Of 8, 16
/// and 32, 16 measured fastest for both precisions.
const F32_LANES: usize = 16;
/// See [`F32_LANES`].
const F64_LANES: usize = 16;

/// Simulates `genome` from `init` for `sim.frames` frames (docs/model.md section 5) in the precision,
/// arena and frame rate of `sim`, and records the trajectory as a trial named `simulation`.
///
/// Errors on a genome of the wrong length or with a non-finite value, and an initial state that
/// does not fit the settings and arena (the settings themselves were checked by
/// [`SimSettings::check`]).
pub fn simulate(genome: &[f64], init: &InitialState, sim: &CheckedSim) -> Result<Trial> {
    let (settings, arena, fps) = (sim.settings(), sim.arena(), sim.fps());
    let mlp = Mlp::new(genome, settings.layout())?;
    init.validate(settings, arena)?;
    Ok(match settings.precision {
        Precision::F32 => record::<f32>(&mlp, init, settings, arena, fps),
        Precision::F64 => record::<f64>(&mlp, init, settings, arena, fps),
    })
}

fn record<R: Real>(
    mlp: &Mlp<'_>,
    init: &InitialState,
    settings: &SimSettings,
    arena: Arena,
    fps: f64,
) -> Trial {
    let n = settings.agents;
    let mut engine = Engine::<R, 1>::new(settings, arena, fps);
    engine.load(0, mlp, init);
    let mut trial = Trial::new("simulation", fps, arena, n);
    trial.x.reserve_exact(settings.frames * n);
    trial.y.reserve_exact(settings.frames * n);
    let (mut xs, mut ys) = (vec![0.0; n], vec![0.0; n]);
    simulate_frames(&mut engine, settings.frames, |e| {
        e.positions(0, &mut xs, &mut ys);
        trial.push_frame(&xs, &ys);
    });
    trial
}

/// Scores genomes against the Control reference: the objective and features of calibration.
#[derive(Debug, Clone)]
pub struct Evaluator {
    sim: CheckedSim,
    metrics: MetricsSettings,
    reference: Reference,
}

impl Evaluator {
    /// An evaluator of trials of `sim` (in its arena at its frame rate), scored with `metrics`
    /// against `reference`. Errors on a reference whose bins differ from those of `metrics` (it
    /// must come from the same metrics settings).
    pub fn new(
        sim: CheckedSim,
        metrics: MetricsSettings,
        reference: Reference,
    ) -> Result<Evaluator> {
        let empty =
            HistogramAccumulator::new(&metrics, sim.arena(), sim.fps(), sim.agents).finish();
        for (key, histogram) in empty.histograms.iter() {
            let frequencies = &reference.frequencies[key];
            let bins = histogram.counts().len();
            if frequencies.len() != bins {
                return Err(Error::Other(format!(
                    "the reference has {} bins for {key}, the metrics settings {bins}: build it \
                     with the same metrics settings",
                    frequencies.len()
                )));
            }
        }
        Ok(Evaluator { sim, metrics, reference })
    }

    /// The simulator settings, with their arena and frame rate (genome length:
    /// `settings().genome_len()`).
    pub fn settings(&self) -> &CheckedSim {
        &self.sim
    }

    /// The Control reference the scores are computed against.
    pub fn reference(&self) -> &Reference {
        &self.reference
    }

    /// Scores one genome simulated from the random initial state of `seed`
    /// ([`InitialState::random`]); the same as its entry in [`Evaluator::evaluate_batch`].
    ///
    /// # Panics
    /// When the genome length is not `settings().genome_len()` (a bug in the caller).
    pub fn evaluate(&self, genome: &[f64], seed: u64) -> Scores {
        self.evaluate_batch(&[genome], &[seed])[0]
    }

    /// Scores every genome, genome `k` simulated from the random initial state of `seeds[k]`,
    /// in parallel on the current rayon pool. A genome that cannot be simulated (a non-finite
    /// weight) scores 0 ([`Scores::ZERO`]).
    ///
    /// # Panics
    /// When `genomes` and `seeds` differ in length or a genome's length is not
    /// `settings().genome_len()` (bugs in the caller).
    pub fn evaluate_batch(&self, genomes: &[&[f64]], seeds: &[u64]) -> Vec<Scores> {
        self.histograms_batch(genomes, seeds)
            .into_iter()
            .map(|set| set.map_or(Scores::ZERO, |set| score(&set, &self.reference)))
            .collect()
    }

    /// The histograms of each genome's simulation (`None` for a genome with a non-finite value),
    /// computed as [`Evaluator::evaluate_batch`] does.
    ///
    /// # Panics
    /// As [`Evaluator::evaluate_batch`].
    pub fn histograms_batch(&self, genomes: &[&[f64]], seeds: &[u64]) -> Vec<Option<HistogramSet>> {
        assert_eq!(genomes.len(), seeds.len(), "evaluate_batch needs one seed per genome");
        let expected = self.sim.genome_len();
        if let Some(bad) = genomes.iter().position(|g| g.len() != expected) {
            panic!("genome {bad} has {} values, expected {expected}", genomes[bad].len());
        }
        match self.sim.precision {
            Precision::F32 => self.run_blocks::<f32, F32_LANES>(genomes, seeds),
            Precision::F64 => self.run_blocks::<f64, F64_LANES>(genomes, seeds),
        }
    }

    fn run_blocks<R: Real, const L: usize>(
        &self,
        genomes: &[&[f64]],
        seeds: &[u64],
    ) -> Vec<Option<HistogramSet>> {
        genomes
            .par_chunks(L)
            .zip(seeds.par_chunks(L))
            .flat_map_iter(|(genomes, seeds)| self.run_block::<R, L>(genomes, seeds))
            .collect()
    }

    /// Up to `L` genomes as the lanes of one engine; spare lanes repeat the last genome and are
    /// not scored.
    fn run_block<R: Real, const L: usize>(
        &self,
        genomes: &[&[f64]],
        seeds: &[u64],
    ) -> Vec<Option<HistogramSet>> {
        let (n, arena, fps) = (self.sim.agents, self.sim.arena(), self.sim.fps());
        let count = genomes.len();
        let mut engine = Engine::<R, L>::new(&self.sim, arena, fps);
        // A genome with a non-finite value keeps the engine's zero weights (finite, unscored).
        let mut simulable: Vec<bool> = (0..L)
            .map(|lane| {
                let g = lane.min(count - 1);
                let mlp = Mlp::new(genomes[g], self.sim.layout());
                if let Ok(mlp) = &mlp {
                    let init = InitialState::random(&self.sim, arena, seeds[g]);
                    engine.load(lane, mlp, &init);
                }
                mlp.is_ok()
            })
            .collect();
        simulable.truncate(count);
        let accumulator = LaneAccumulator::<L>::new(&self.metrics, arena, fps, n);
        let mut frames = FrameBuffer::new(n, accumulator);
        simulate_frames(&mut engine, self.sim.frames, |e| frames.push(e));
        frames.flush();
        simulable
            .into_iter()
            .enumerate()
            .map(|(lane, ok)| ok.then(|| frames.accumulator.finish(lane)))
            .collect()
    }
}

/// Frames buffered between the engine and the histogram accumulator of its lanes.
///
/// Feeding the accumulator after every step makes the engine's and the accumulator's memory
/// take turns in the L1 cache; feeding it [`CHUNK`] frames in a row keeps one working set hot at
/// a time (L1 misses per agent-step: 14 before, 3 after, in cachegrind; about 4 % faster).
struct FrameBuffer<const L: usize> {
    accumulator: LaneAccumulator<L>,
    agents: usize,
    /// Positions, `[frame][x of every agent, then y of every agent][lane]`.
    positions: Vec<[f64; L]>,
    buffered: usize,
}

/// Frames buffered before they go to the accumulator.
const CHUNK: usize = 32;

impl<const L: usize> FrameBuffer<L> {
    fn new(agents: usize, accumulator: LaneAccumulator<L>) -> FrameBuffer<L> {
        FrameBuffer {
            accumulator,
            agents,
            positions: vec![[0.0; L]; CHUNK * 2 * agents],
            buffered: 0,
        }
    }

    /// Stores the current positions of every lane of `engine`.
    #[inline(always)]
    fn push<R: Real>(&mut self, engine: &Engine<R, L>) {
        let n = self.agents;
        let at = self.buffered * 2 * n;
        let (xs, ys) = self.positions[at..at + 2 * n].split_at_mut(n);
        engine.lane_positions(xs, ys);
        self.buffered += 1;
        if self.buffered == CHUNK {
            self.flush();
        }
    }

    /// Feeds the buffered frames to the accumulator.
    fn flush(&mut self) {
        let n = self.agents;
        self.accumulator.push_frames(&self.positions[..self.buffered * 2 * n]);
        self.buffered = 0;
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::metrics::{histograms, BinSpec};
    use crate::seed::rng_for;
    use crate::sim::tests::{checked, paper_settings};
    use rand::Rng as _;

    pub(crate) const SQUARE: Arena = Arena { width: 1.0, height: 1.0 };

    /// The metrics defaults of docs/model.md section 3.
    pub(crate) fn paper_metrics() -> MetricsSettings {
        let tau = std::f64::consts::TAU;
        MetricsSettings {
            s_min: 0.001,
            distance: BinSpec { bins: 30, lo: 0.0, hi: 1.5 },
            speed: BinSpec { bins: 30, lo: 0.0, hi: 0.3 },
            polarisation: BinSpec { bins: 20, lo: 0.0, hi: 1.0 },
            presence_x: 20,
            presence_y: 20,
            angular_speed: BinSpec { bins: 40, lo: -tau, hi: tau },
            wall: BinSpec { bins: 25, lo: 0.0, hi: 0.5 },
            leave_one_out: false,
        }
    }

    pub(crate) fn random_genome(settings: &SimSettings, k: u64) -> Vec<f64> {
        let mut rng = rng_for("test-genome", &[k]);
        (0..settings.genome_len()).map(|_| rng.gen_range(-1.0..=1.0)).collect()
    }

    /// A reference from simulations of a hand-made, always-moving genome family (biases that keep
    /// every agent swimming), so that no histogram is empty.
    fn reference(settings: &CheckedSim) -> Reference {
        let sets: Vec<HistogramSet> = (0..3)
            .map(|k| {
                let mut genome = random_genome(settings, 100 + k);
                let len = genome.len();
                genome[len - 2] = 3.0;
                let init = InitialState::random(settings, SQUARE, k);
                let trial = simulate(&genome, &init, settings).unwrap();
                histograms(&trial, &paper_metrics()).unwrap()
            })
            .collect();
        Reference::from_sets(&sets).unwrap()
    }

    fn evaluator(precision: Precision) -> Evaluator {
        let settings = checked(SimSettings { frames: 200, precision, ..paper_settings() });
        let reference = reference(&settings);
        Evaluator::new(settings, paper_metrics(), reference).unwrap()
    }

    #[test]
    fn simulate_records_frames_and_starts_at_the_initial_state() {
        let settings = checked(SimSettings { frames: 50, ..paper_settings() });
        let init = InitialState::random(&settings, SQUARE, 9);
        let trial = simulate(&random_genome(&settings, 1), &init, &settings).unwrap();
        assert_eq!((trial.n_frames(), trial.n_agents), (50, 5));
        let (xs, ys) = trial.frame(0);
        let rounded = |v: &[f64]| v.iter().map(|&a| a as f32 as f64).collect::<Vec<_>>();
        assert_eq!(xs, rounded(&init.x));
        assert_eq!(ys, rounded(&init.y));
        assert!(!trial.has_gaps());
        assert!(trial.x.iter().all(|&x| (0.0..=1.0).contains(&x)));
    }

    #[test]
    fn simulate_rejects_bad_inputs() {
        let settings = checked(paper_settings());
        let init = InitialState::random(&settings, SQUARE, 9);
        let short = vec![0.0; 231];
        assert!(simulate(&short, &init, &settings).is_err());
        let genome = random_genome(&settings, 1);
        let mut outside = init.clone();
        outside.x[0] = -0.1;
        assert!(simulate(&genome, &outside, &settings).is_err());
    }

    #[test]
    fn evaluation_equals_the_scores_of_the_recorded_trial() {
        for precision in [Precision::F32, Precision::F64] {
            let evaluator = evaluator(precision);
            let settings = evaluator.settings().clone();
            let genome = random_genome(&settings, 5);
            let trial =
                simulate(&genome, &InitialState::random(&settings, SQUARE, 77), &settings).unwrap();
            let expected =
                score(&histograms(&trial, &paper_metrics()).unwrap(), &evaluator.reference);
            assert_eq!(evaluator.evaluate(&genome, 77), expected, "{precision:?}");
        }
    }

    #[test]
    fn batch_entries_do_not_depend_on_their_neighbours_or_block() {
        let evaluator = evaluator(Precision::F32);
        let settings = evaluator.settings().clone();
        let genomes: Vec<Vec<f64>> = (0..19).map(|k| random_genome(&settings, k)).collect();
        let refs: Vec<&[f64]> = genomes.iter().map(|g| g.as_slice()).collect();
        let seeds: Vec<u64> = (0..19).map(|k| 1000 + k).collect();
        let batch = evaluator.evaluate_batch(&refs, &seeds);
        assert_eq!(batch.len(), 19);
        for k in [0, 15, 16, 18] {
            assert_eq!(batch[k], evaluator.evaluate(&genomes[k], seeds[k]), "genome {k}");
        }
        let shifted = evaluator.evaluate_batch(&refs[3..], &seeds[3..]);
        assert_eq!(shifted, batch[3..]);
    }

    #[test]
    fn batch_is_identical_with_one_and_two_threads() {
        let evaluator = evaluator(Precision::F32);
        let settings = evaluator.settings().clone();
        let genomes: Vec<Vec<f64>> = (0..40).map(|k| random_genome(&settings, k)).collect();
        let refs: Vec<&[f64]> = genomes.iter().map(|g| g.as_slice()).collect();
        let seeds: Vec<u64> = (0..40).map(|k| crate::seed::evaluation_seed(3, k)).collect();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| evaluator.evaluate_batch(&refs, &seeds))
        };
        assert_eq!(run(1), run(2));
    }

    #[test]
    fn non_finite_genome_scores_zero_without_disturbing_others() {
        let evaluator = evaluator(Precision::F32);
        let settings = evaluator.settings().clone();
        let good = random_genome(&settings, 2);
        let mut bad = good.clone();
        bad[7] = f64::NAN;
        let batch = evaluator.evaluate_batch(&[&bad, &good], &[1, 2]);
        assert_eq!(batch[0].s, 0.0);
        assert_eq!(batch[1], evaluator.evaluate(&good, 2));
    }

    #[test]
    fn evaluator_rejects_a_reference_with_other_bins() {
        let settings = checked(SimSettings { frames: 50, ..paper_settings() });
        let reference = reference(&settings);
        let mut metrics = paper_metrics();
        metrics.speed.bins = 25;
        let message = Evaluator::new(settings, metrics, reference).unwrap_err().to_string();
        assert!(message.contains("30 bins for L, the metrics settings 25"), "{message}");
    }

    #[test]
    #[should_panic(expected = "genome 1 has 3 values, expected 232")]
    fn batch_panics_on_a_wrong_genome_length() {
        let evaluator = evaluator(Precision::F32);
        let good = random_genome(evaluator.settings(), 2);
        evaluator.evaluate_batch(&[&good, &[0.0; 3]], &[1, 2]);
    }
}
