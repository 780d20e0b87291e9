//! Throughput of the evaluation path (the objective of MODEL.md section 7): what `shoal bench`
//! and `benches/sim.rs` report.

use std::time::Instant;

use rand::Rng as _;

use crate::data::trial::Arena;
use crate::error::{Error, Result};
use crate::metrics::{histograms, MetricsSettings, Reference};
use crate::seed::{evaluation_seed, rng_for};
use crate::sim::evaluate::{simulate, Evaluator};
use crate::sim::state::InitialState;
use crate::sim::SimSettings;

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

/// Evaluates `evals` random genomes (uniform in [-1, 1]) of `frames` frames with `settings`
/// otherwise, on the current rayon pool, and times it. The scores are computed against
/// `reference`, or, when `None`, against a reference of a few simulated random genomes (built
/// before the clock starts). Genomes and seeds come from fixed seeds, so runs are comparable.
pub fn bench(
    settings: &SimSettings,
    metrics: &MetricsSettings,
    arena: Arena,
    fps: f64,
    evals: usize,
    frames: usize,
    reference: Option<Reference>,
) -> Result<BenchReport> {
    let settings = SimSettings { frames, ..settings.clone() };
    settings.validate(arena, fps)?;
    let reference = match reference {
        Some(reference) => reference,
        None => random_reference(&settings, metrics, arena, fps)?,
    };
    let evaluator = Evaluator::new(settings.clone(), arena, fps, metrics.clone(), reference)?;
    let genomes: Vec<Vec<f64>> = (0..evals as u64).map(|k| random_genome(&settings, k)).collect();
    let genome_refs: Vec<&[f64]> = genomes.iter().map(Vec::as_slice).collect();
    let seeds: Vec<u64> = (0..evals as u64).map(|k| evaluation_seed(0, k)).collect();

    let (start, cpu_start) = (Instant::now(), process_cpu_ns());
    let evaluations = evaluator.evaluate_batch(&genome_refs, &seeds);
    let seconds = start.elapsed().as_secs_f64().max(f64::MIN_POSITIVE);
    let cpu_seconds = match (cpu_start, process_cpu_ns()) {
        (Some(a), Some(b)) => Some(b.saturating_sub(a) as f64 * 1e-9),
        _ => None,
    };
    debug_assert_eq!(evaluations.len(), evals);

    let mut report = BenchReport {
        evaluations: evals,
        frames,
        agents: settings.agents,
        jobs: rayon::current_num_threads(),
        seconds,
        evaluations_per_second: evals as f64 / seconds,
        agent_steps_per_second: 0.0,
        cpu_seconds,
    };
    report.agent_steps_per_second = report.agent_steps() / seconds;
    Ok(report)
}

/// Genome `k` of the benchmark, uniform in [-1, 1].
fn random_genome(settings: &SimSettings, k: u64) -> Vec<f64> {
    let mut rng = rng_for("bench-genome", &[k]);
    (0..settings.genome_len()).map(|_| rng.gen_range(-1.0..=1.0)).collect()
}

/// A reference from the first random genomes whose simulations fill every histogram.
fn random_reference(
    settings: &SimSettings,
    metrics: &MetricsSettings,
    arena: Arena,
    fps: f64,
) -> Result<Reference> {
    let settings =
        &SimSettings { frames: settings.frames.min(REFERENCE_FRAMES), ..settings.clone() };
    let mut sets = Vec::with_capacity(REFERENCE_TRIALS);
    for k in 0..REFERENCE_TRIES {
        let genome = random_genome(settings, u64::MAX - k);
        let init = InitialState::random(settings, arena, evaluation_seed(u64::MAX, k));
        let trial = simulate(&genome, &init, settings, arena, fps)?;
        let set = histograms(&trial, metrics)?;
        if set.keyed().iter().all(|(_, histogram)| !histogram.is_empty()) {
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
    use crate::sim::tests::paper_settings;

    #[test]
    fn bench_counts_agent_steps() {
        let report = bench(&paper_settings(), &paper_metrics(), SQUARE, 15.0, 3, 40, None).unwrap();
        assert_eq!((report.evaluations, report.frames, report.agents), (3, 40, 5));
        let expected = report.evaluations_per_second * 5.0 * 39.0;
        assert!((report.agent_steps_per_second - expected).abs() <= 1e-9 * expected);
        assert!(report.jobs >= 1);
        if let Some(cpu) = report.agent_steps_per_cpu_second() {
            assert!(cpu > 0.0);
        }
    }
}
