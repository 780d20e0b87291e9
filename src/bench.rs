//! Throughput of the evaluation path (the objective of docs/model.md section 7) and of its parts:
//! what `shoal bench` and the `cargo bench` targets report.
//!
//! - [`EvaluationBench`]: simulate-and-score evaluations per second of a batch of random genomes,
//!   on one thread pool ([`EvaluationBench::run`]) or on pools of 1, 2, ... threads
//!   ([`EvaluationBench::scaling`]);
//! - [`metrics_bench`]: the histogram accumulator on one paper-sized trial;
//! - [`cma_es_bench`]: CMA-ES's own cost (ask and tell, no objective) per generation.
//!
//! Every figure is the median of several repeats, in wall-clock time and, on Linux, in time spent
//! on a CPU (`/proc/.../schedstat`), which a machine shared with other processes inflates far
//! less.

use std::f64::consts::PI;
use std::time::Instant;

use rand::Rng as _;

use crate::calibrate::{CmaEs, CmaEsSettings, Emitter, Evaluation, Start};
use crate::data::trial::{Arena, Trial};
use crate::error::{Error, Result};
use crate::metrics::accumulator::LaneAccumulator;
use crate::metrics::{histograms, HistogramAccumulator, MetricsSettings, Reference};
use crate::numeric::median;
use crate::seed::{evaluation_seed, rng_for};
use crate::sim::evaluate::{simulate, Evaluator};
use crate::sim::state::InitialState;
use crate::sim::{CheckedSim, SimSettings};
use crate::validate::Validate;

/// Random genomes simulated to build a reference when none is given.
const REFERENCE_TRIALS: usize = 3;
/// Random genomes tried for those trials (some never move, and give empty histograms).
const REFERENCE_TRIES: u64 = 64;
/// Frames of those trials at most: frequencies need no more, and the set-up stays short.
const REFERENCE_FRAMES: usize = 3000;

/// What one benchmark run measured.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BenchReport {
    /// Genomes evaluated.
    pub evaluations: usize,
    /// Frames T of each simulation.
    pub frames: usize,
    /// Agents N.
    pub agents: usize,
    /// Threads of the rayon pool the evaluations ran on.
    pub jobs: usize,
    /// Wall-clock time of the evaluations (s), excluding the reference.
    pub seconds: f64,
    /// Evaluations (simulation and scores) per second.
    pub evaluations_per_second: f64,
    /// Agent steps per second: `evaluations * agents * (frames - 1) / seconds`.
    pub agent_steps_per_second: f64,
    /// CPU time of all the process's threads during the evaluations (s), where the kernel
    /// reports it (Linux): on a shared machine `seconds` also counts time spent waiting for a
    /// core, this does not.
    pub cpu_seconds: Option<f64>,
}

impl BenchReport {
    fn new(
        evaluations: usize,
        frames: usize,
        agents: usize,
        jobs: usize,
        seconds: f64,
        cpu_seconds: Option<f64>,
    ) -> BenchReport {
        let mut report = BenchReport {
            evaluations,
            frames,
            agents,
            jobs,
            seconds,
            evaluations_per_second: evaluations as f64 / seconds,
            agent_steps_per_second: 0.0,
            cpu_seconds,
        };
        report.agent_steps_per_second = report.agent_steps() / seconds;
        report
    }

    /// Agent steps per CPU second: the throughput of one fully available core.
    pub fn agent_steps_per_cpu_second(&self) -> Option<f64> {
        self.cpu_seconds.map(|cpu| self.agent_steps() / cpu.max(f64::MIN_POSITIVE))
    }

    fn agent_steps(&self) -> f64 {
        (self.evaluations * self.agents * self.frames.saturating_sub(1)) as f64
    }
}

/// Nanoseconds that the threads of this process have spent on a CPU, from
/// `/proc/self/task/*/schedstat` (Linux); `None` elsewhere.
fn process_cpu_ns() -> Option<u64> {
    let mut total = 0;
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let stat = std::fs::read_to_string(task.ok()?.path().join("schedstat")).ok()?;
        total += stat.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(total)
}

/// Nanoseconds that the calling thread has spent on a CPU, from `/proc/thread-self/schedstat`
/// (Linux); `None` elsewhere.
fn thread_cpu_ns() -> Option<u64> {
    let stat = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    stat.split_whitespace().next()?.parse().ok()
}

/// A batch of random genomes ready to be evaluated and timed, possibly several times and on pools
/// of different sizes (the reference and the genomes are built once, before any clock starts).
#[derive(Debug, Clone)]
pub struct EvaluationBench {
    evaluator: Evaluator,
    genomes: Vec<Vec<f64>>,
    seeds: Vec<u64>,
}

impl EvaluationBench {
    /// `evals` random genomes (uniform in [-1, 1]) of `frames` frames with `sim` otherwise (its
    /// arena and frame rate too; the settings with those frames are checked as a new value),
    /// scored against `reference`, or, when `None`, against a reference of a few simulated random
    /// genomes. Genomes and seeds come from fixed seeds, so runs are comparable.
    pub fn new(
        sim: &CheckedSim,
        metrics: &MetricsSettings,
        evals: usize,
        frames: usize,
        reference: Option<Reference>,
    ) -> Result<EvaluationBench> {
        let sim = SimSettings { frames, ..sim.settings().clone() }.check(sim.arena(), sim.fps())?;
        let reference = match reference {
            Some(reference) => reference,
            None => random_reference(&sim, metrics)?,
        };
        let genomes = (0..evals as u64).map(|k| random_genome(&sim, k)).collect();
        let seeds = (0..evals as u64).map(|k| evaluation_seed(0, k)).collect();
        let evaluator = Evaluator::new(sim, metrics.clone(), reference)?;
        Ok(EvaluationBench { evaluator, genomes, seeds })
    }

    /// Evaluates the batch once on the current rayon pool, and times it.
    pub fn run(&self) -> BenchReport {
        let genome_refs: Vec<&[f64]> = self.genomes.iter().map(Vec::as_slice).collect();
        let (start, cpu_start) = (Instant::now(), process_cpu_ns());
        let evaluations = self.evaluator.evaluate_batch(&genome_refs, &self.seeds);
        let seconds = start.elapsed().as_secs_f64().max(f64::MIN_POSITIVE);
        let cpu_seconds = match (cpu_start, process_cpu_ns()) {
            (Some(a), Some(b)) => Some(b.saturating_sub(a) as f64 * 1e-9),
            _ => None,
        };
        debug_assert_eq!(evaluations.len(), self.genomes.len());
        let settings = self.evaluator.settings();
        BenchReport::new(
            self.genomes.len(),
            settings.frames,
            settings.agents,
            rayon::current_num_threads(),
            seconds,
            cpu_seconds,
        )
    }

    /// [`EvaluationBench::run`] `repeats` times (at least once): the median wall-clock and the
    /// median CPU time.
    pub fn run_median(&self, repeats: usize) -> BenchReport {
        let runs: Vec<BenchReport> = (0..repeats.max(1)).map(|_| self.run()).collect();
        let seconds = median(&runs.iter().map(|r| r.seconds).collect::<Vec<_>>());
        let cpu: Option<Vec<f64>> = runs.iter().map(|r| r.cpu_seconds).collect();
        let first = &runs[0];
        BenchReport::new(
            first.evaluations,
            first.frames,
            first.agents,
            first.jobs,
            seconds,
            cpu.map(|cpu| median(&cpu)),
        )
    }

    /// [`EvaluationBench::run_median`] on pools of 1, 2, ... `max_jobs` threads, with the parallel
    /// efficiency of each: its rate over `jobs` times the rate of one thread.
    pub fn scaling(&self, max_jobs: usize, repeats: usize) -> Result<Vec<ScalingPoint>> {
        let mut points: Vec<ScalingPoint> = Vec::new();
        for jobs in 1..=max_jobs.max(1) {
            let report = crate::parallel::install(jobs, || Ok(self.run_median(repeats)))?;
            let single = points
                .first()
                .map_or(report.evaluations_per_second, |p| p.report.evaluations_per_second);
            let efficiency = report.evaluations_per_second / (jobs as f64 * single);
            points.push(ScalingPoint { jobs, report, efficiency });
        }
        Ok(points)
    }
}

/// One thread count of [`EvaluationBench::scaling`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ScalingPoint {
    /// Threads of the pool.
    pub jobs: usize,
    /// What the evaluations measured on it.
    pub report: BenchReport,
    /// `rate(jobs) / (jobs * rate(1))`: 1 is perfect scaling.
    pub efficiency: f64,
}

/// Evaluates `evals` random genomes of `frames` frames once on the current rayon pool, and times
/// it: [`EvaluationBench::new`] then [`EvaluationBench::run`].
pub fn bench(
    sim: &CheckedSim,
    metrics: &MetricsSettings,
    evals: usize,
    frames: usize,
    reference: Option<Reference>,
) -> Result<BenchReport> {
    Ok(EvaluationBench::new(sim, metrics, evals, frames, reference)?.run())
}

/// Median times of one repeated measurement of a component.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ComponentTiming {
    /// Median wall-clock milliseconds per unit (trial, generation).
    pub wall_ms: f64,
    /// Median milliseconds on a CPU per unit, where the kernel reports it (Linux).
    pub cpu_ms: Option<f64>,
    /// Repeats the medians are taken over.
    pub repeats: usize,
}

/// Times `run` `repeats` times (at least once) on the calling thread; each run does `units`
/// units of work.
fn time_repeats(repeats: usize, units: usize, mut run: impl FnMut()) -> ComponentTiming {
    let repeats = repeats.max(1);
    let per_unit = 1e3 / units.max(1) as f64;
    let (mut wall, mut cpu) = (Vec::new(), Vec::new());
    for _ in 0..repeats {
        let (start, cpu_start) = (Instant::now(), thread_cpu_ns());
        run();
        wall.push(start.elapsed().as_secs_f64() * per_unit);
        if let (Some(a), Some(b)) = (cpu_start, thread_cpu_ns()) {
            cpu.push(b.saturating_sub(a) as f64 * 1e-9 * per_unit);
        }
    }
    let cpu_ms = (cpu.len() == repeats).then(|| median(&cpu));
    ComponentTiming { wall_ms: median(&wall), cpu_ms, repeats }
}

/// A persistent random walk of `agents` agents bouncing inside `arena`, `frames` frames at `fps`,
/// with 5 % of still steps: a stand-in for a tracked trial with every histogram filled.
pub fn random_walk(arena: Arena, fps: f64, agents: usize, frames: usize, seed: u64) -> Trial {
    let mut rng = rng_for("bench-walk", &[seed]);
    let mut trial = Trial::new("bench", fps, arena, agents);
    let mut x: Vec<f64> = (0..agents).map(|_| rng.gen_range(0.1..0.9) * arena.width).collect();
    let mut y: Vec<f64> = (0..agents).map(|_| rng.gen_range(0.1..0.9) * arena.height).collect();
    let mut heading: Vec<f64> = (0..agents).map(|_| rng.gen_range(-PI..PI)).collect();
    for _ in 0..frames {
        trial.push_frame(&x, &y);
        for i in 0..agents {
            heading[i] += rng.gen_range(-0.3..0.3);
            if rng.gen_bool(0.05) {
                continue;
            }
            let step = rng.gen_range(0.0..0.2) / fps;
            x[i] = (x[i] + step * heading[i].cos()).clamp(0.0, arena.width);
            y[i] = (y[i] + step * heading[i].sin()).clamp(0.0, arena.height);
        }
    }
    trial
}

/// The frames of `L` trials (the same agents and frames) side by side, as the evaluation buffers
/// them for the lane accumulator: `[frame][x of every agent, then y of every agent][lane]`.
pub(crate) fn lane_frames<const L: usize>(trials: &[Trial]) -> Vec<[f64; L]> {
    let Some(first) = trials.first() else { return Vec::new() };
    let (agents, frames) = (first.n_agents, first.n_frames());
    let mut lanes = vec![[0.0; L]; frames * 2 * agents];
    for (lane, trial) in trials.iter().enumerate().take(L) {
        for t in 0..frames {
            let (xs, ys) = trial.frame(t);
            for i in 0..agents {
                lanes[(t * 2) * agents + i][lane] = xs[i];
                lanes[(t * 2 + 1) * agents + i][lane] = ys[i];
            }
        }
    }
    lanes
}

/// Lanes of the accumulator in [`metrics_bench`]: those of the engine's blocks.
pub const METRICS_LANES: usize = 16;

/// The histogram accumulator (all six histograms, `metrics` bins) on [`random_walk`]s of
/// `agents` agents and `frames` frames, fed as the evaluation path feeds it (16 trials side by
/// side, in chunks of frames): milliseconds per trial. Also returns the same for one stored trial
/// at a time ([`HistogramAccumulator`], what `shoal metrics` uses).
pub fn metrics_bench(
    metrics: &MetricsSettings,
    arena: Arena,
    fps: f64,
    agents: usize,
    frames: usize,
    repeats: usize,
) -> (ComponentTiming, ComponentTiming) {
    const L: usize = METRICS_LANES;
    let trials: Vec<Trial> =
        (0..L as u64).map(|k| random_walk(arena, fps, agents, frames, k)).collect();
    let lanes = lane_frames::<L>(&trials);
    let mut accumulator = LaneAccumulator::<L>::new(metrics, arena, fps, agents);
    let chunk = 32 * 2 * agents.max(1);
    let batched = time_repeats(repeats, L, || {
        accumulator.reset();
        for frames in lanes.chunks(chunk) {
            accumulator.push_frames(frames);
        }
        for lane in 0..L {
            std::hint::black_box(accumulator.finish(lane));
        }
    });
    let mut single = HistogramAccumulator::new(metrics, arena, fps, agents);
    let trial = &trials[0];
    let one = time_repeats(repeats, 1, || {
        single.reset();
        for t in 0..trial.n_frames() {
            let (x, y) = trial.frame(t);
            single.push_frame(x, y);
        }
        std::hint::black_box(single.finish());
    });
    (batched, one)
}

/// CMA-ES's own cost per generation (sampling, ranking, the updates and the eigendecompositions
/// they trigger; the objective, a sphere, is negligible) over `generations` generations at
/// dimension `n` and population `lambda`: the mean per generation, median over repeats.
pub fn cma_es_bench(
    n: usize,
    lambda: usize,
    generations: usize,
    repeats: usize,
) -> Result<ComponentTiming> {
    let mut settings = CmaEsSettings::new(Start::Point(vec![0.0; n]), 0.5);
    settings.population = Some(lambda);
    settings.max_restarts = Some(0);
    let settings = settings.check()?;
    // A run that stops (it cannot on a sphere this short) would time nothing: an error.
    let mut failure = None;
    let timing = time_repeats(repeats, generations, || {
        let mut cma = match CmaEs::new(settings.clone(), n) {
            Ok(cma) => cma,
            Err(e) => return failure = Some(e),
        };
        let mut rng = rng_for("bench-cma-es", &[0]);
        for g in 0..generations as u64 {
            let genomes = match cma.ask(None, &mut rng) {
                Ok(genomes) if genomes.len() == lambda => genomes,
                Ok(_) => return failure = Some(Error::Other("bench: CMA-ES stopped".into())),
                Err(e) => return failure = Some(e),
            };
            let fitness: Vec<Evaluation> = genomes
                .iter()
                .map(|x| Evaluation::new(-x.iter().map(|v| v * v).sum::<f64>(), vec![]))
                .collect();
            cma.tell(&genomes, &fitness, g * lambda as u64, &mut rng);
        }
    });
    match failure {
        Some(e) => Err(e),
        None => Ok(timing),
    }
}

/// Genome `k` of the benchmark, uniform in [-1, 1].
fn random_genome(settings: &SimSettings, k: u64) -> Vec<f64> {
    let mut rng = rng_for("bench-genome", &[k]);
    (0..settings.genome_len()).map(|_| rng.gen_range(-1.0..=1.0)).collect()
}

/// A reference from the first random genomes whose simulations fill every histogram.
fn random_reference(sim: &CheckedSim, metrics: &MetricsSettings) -> Result<Reference> {
    let (arena, fps) = (sim.arena(), sim.fps());
    let settings =
        &SimSettings { frames: sim.frames.min(REFERENCE_FRAMES), ..sim.settings().clone() }
            .check(arena, fps)?;
    let mut sets = Vec::with_capacity(REFERENCE_TRIALS);
    for k in 0..REFERENCE_TRIES {
        let genome = random_genome(settings, u64::MAX - k);
        let init = InitialState::random(settings, arena, evaluation_seed(u64::MAX, k));
        let trial = simulate(&genome, &init, settings)?;
        let set = histograms(&trial, metrics)?;
        if set.histograms.values().all(|histogram| !histogram.is_empty()) {
            sets.push(set);
            if sets.len() == REFERENCE_TRIALS {
                return Reference::from_sets(&sets);
            }
        }
    }
    Err(Error::Other(format!(
        "bench: fewer than {REFERENCE_TRIALS} of {REFERENCE_TRIES} random genomes fill every \
         histogram in {} frames; give a reference or more frames",
        settings.frames
    )))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::evaluate::tests::{paper_metrics, SQUARE};
    use crate::sim::tests::{checked, paper_settings};

    #[test]
    fn bench_counts_agent_steps() {
        let report = bench(&checked(paper_settings()), &paper_metrics(), 3, 40, None).unwrap();
        assert_eq!((report.evaluations, report.frames, report.agents), (3, 40, 5));
        let expected = report.evaluations_per_second * 5.0 * 39.0;
        assert!((report.agent_steps_per_second - expected).abs() <= 1e-9 * expected);
        assert!(report.jobs >= 1);
        if let Some(cpu) = report.agent_steps_per_cpu_second() {
            assert!(cpu > 0.0);
        }
    }

    #[test]
    fn scaling_starts_at_one_thread_with_efficiency_one() {
        let bench = EvaluationBench::new(&checked(paper_settings()), &paper_metrics(), 2, 30, None)
            .unwrap();
        let points = bench.scaling(2, 1).unwrap();
        assert_eq!(points.iter().map(|p| p.jobs).collect::<Vec<_>>(), [1, 2]);
        assert_eq!(points[0].efficiency, 1.0);
        assert!(points.iter().all(|p| p.report.evaluations == 2 && p.efficiency > 0.0));
    }

    #[test]
    fn component_benches_time_every_repeat() {
        let (lanes, one) = metrics_bench(&paper_metrics(), SQUARE, 15.0, 5, 50, 3);
        assert_eq!((lanes.repeats, one.repeats), (3, 3));
        assert!(lanes.wall_ms > 0.0 && one.wall_ms > 0.0);
        let cma = cma_es_bench(6, 8, 4, 2).unwrap();
        assert_eq!(cma.repeats, 2);
        assert!(cma.wall_ms > 0.0);
    }

    #[test]
    fn random_walks_stay_inside_the_arena() {
        let arena = Arena { width: 2.0, height: 0.5 };
        let trial = random_walk(arena, 15.0, 3, 500, 1);
        assert_eq!((trial.n_frames(), trial.n_agents), (500, 3));
        assert!(trial.x.iter().all(|x| (0.0..=2.0).contains(x)));
        assert!(trial.y.iter().all(|y| (0.0..=0.5).contains(y)));
    }
}
