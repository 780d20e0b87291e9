//! The one loop of every calibration method (argmin's `Executor`, pyribs' scheduler): it asks the
//! emitter for a batch, cuts it to the remaining budget, evaluates it through
//! [`Problem::evaluate_batch`] with globally counted evaluation indices, feeds the archive, tells
//! the emitter, logs a history row, reports progress and writes checkpoints.
//!
//! Reproducibility: the random stream of batch `b` is `rng_for("calibrate", [seed, b])`, so a run
//! is a pure function of (problem, emitter, archive, seed, budget), whatever the thread count, and
//! a checkpoint needs no generator state. A checkpoint is written between batches only, with every
//! float stored exactly, so a resumed run ends bit-identical to an uninterrupted one.

use super::archive::{ArchiveStats, CvtArchive, EliteRow};
use super::emitter::{Emitter, Member};
use super::exact;
use super::problem::Problem;
use crate::atomic::{read_json, write_json as write_json_atomically};
use crate::seed::rng_for;
use crate::Error;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Budget, seed and stopping rules of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExecutorSettings {
    /// Total evaluations; the last batch is cut to meet it exactly (paper: 60 000).
    pub budget: u64,
    /// Seed of the run (batch random streams; the problem derives its own from the index).
    pub seed: u64,
    /// Stop as soon as the best objective reaches this value.
    #[serde(with = "exact::optional_float")]
    pub target_objective: Option<f64>,
    /// Where and how often to checkpoint (None: never).
    pub checkpoint: Option<CheckpointSettings>,
    /// Stop (and checkpoint) once the run has completed this many batches in total: for tests
    /// and for splitting a run over several sessions.
    pub stop_after_batches: Option<u64>,
}

impl ExecutorSettings {
    /// A run of `budget` evaluations from `seed`, no target, no checkpoint.
    pub fn new(budget: u64, seed: u64) -> Self {
        ExecutorSettings {
            budget,
            seed,
            target_objective: None,
            checkpoint: None,
            stop_after_batches: None,
        }
    }
}

/// Checkpointing: the state is written to `path` (atomically) after every `every_batches`
/// batches and/or whenever `every_seconds` have passed since the last one, and when the run stops.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointSettings {
    /// The checkpoint file (JSON).
    pub path: PathBuf,
    /// Checkpoint every this many batches.
    pub every_batches: Option<u64>,
    /// Checkpoint when this many seconds have passed since the last checkpoint.
    pub every_seconds: Option<f64>,
}

/// A named value an emitter logs after a batch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogValue {
    /// Name (e.g. `sigma`).
    pub name: String,
    /// Value.
    #[serde(with = "exact::float")]
    pub value: f64,
}

/// The history row of one batch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HistoryRow {
    /// Batch number, from 1.
    pub batch: u64,
    /// Evaluations so far.
    pub evaluations: u64,
    /// Best objective so far (None before the first valid evaluation).
    #[serde(with = "exact::optional_float")]
    pub best: Option<f64>,
    /// Mean objective of this batch's valid evaluations.
    #[serde(with = "exact::optional_float")]
    pub mean: Option<f64>,
    /// Archive coverage (runs with an archive).
    #[serde(with = "exact::optional_float")]
    pub coverage: Option<f64>,
    /// Archive QD score (runs with an archive).
    #[serde(with = "exact::optional_float")]
    pub qd_score: Option<f64>,
    /// Invalid (NaN) evaluations so far.
    pub invalid: u64,
    /// The emitter's own values ([`Emitter::log`]).
    pub values: Vec<LogValue>,
}

/// What the progress observer receives after each batch.
#[derive(Debug, Clone, PartialEq)]
pub struct Progress {
    /// Evaluations so far.
    pub evaluations: u64,
    /// The run's budget.
    pub budget: u64,
    /// Batches so far.
    pub batches: u64,
    /// Best objective so far.
    pub best: Option<f64>,
    /// Evaluations per second in this session (since `run` started).
    pub evaluations_per_second: f64,
}

/// Why a run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopCause {
    /// The budget is spent.
    Budget,
    /// The target objective was reached.
    Target,
    /// The emitter had nothing more to propose.
    EmitterFinished,
    /// `stop_after_batches` was reached: the run can be resumed from its checkpoint.
    Requested,
}

/// The outcome of [`Executor::run`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// Why the run stopped.
    pub stop: StopCause,
    /// Evaluations made (== budget when `stop` is `Budget`).
    pub evaluations: u64,
    /// Batches made.
    pub batches: u64,
    /// Invalid (NaN) evaluations.
    pub invalid: u64,
    /// The best valid evaluation of the run (highest objective, earliest on ties).
    pub best: Option<Member>,
    /// One row per batch.
    pub history: Vec<HistoryRow>,
    /// The archive's elites (runs with an archive).
    pub archive: Option<Vec<EliteRow>>,
    /// The archive's statistics (runs with an archive).
    pub archive_stats: Option<ArchiveStats>,
    /// The emitter's final population.
    pub population: Vec<Member>,
}

impl RunResult {
    /// The best genome (None if no evaluation was valid).
    pub fn best_genome(&self) -> Option<&[f64]> {
        self.best.as_ref().map(|m| m.genome.as_slice())
    }

    /// The best objective (None if no evaluation was valid).
    pub fn best_objective(&self) -> Option<f64> {
        self.best.as_ref().map(|m| m.evaluation.objective)
    }
}

const CHECKPOINT_FORMAT: &str = "shoal-calibrate-checkpoint-1";

/// Everything a run needs to continue.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct RunState<E> {
    format: String,
    seed: u64,
    budget: u64,
    #[serde(with = "exact::optional_float")]
    target_objective: Option<f64>,
    evaluations: u64,
    batches: u64,
    invalid: u64,
    stop: Option<StopCause>,
    emitter: E,
    archive: Option<CvtArchive>,
    best: Option<Member>,
    history: Vec<HistoryRow>,
}

/// Progress callback.
pub type Observer<'a> = Box<dyn FnMut(&Progress) + 'a>;

/// Runs an [`Emitter`] on a [`Problem`] within a budget.
pub struct Executor<'a, P: Problem + ?Sized, E: Emitter> {
    problem: &'a P,
    state: RunState<E>,
    checkpoint: Option<CheckpointSettings>,
    stop_after_batches: Option<u64>,
    observer: Option<Observer<'a>>,
}

impl<'a, P: Problem + ?Sized, E: Emitter + Serialize> Executor<'a, P, E> {
    /// A new run of `emitter` on `problem`.
    pub fn new(problem: &'a P, emitter: E, settings: ExecutorSettings) -> Self {
        Executor {
            problem,
            state: RunState {
                format: CHECKPOINT_FORMAT.into(),
                seed: settings.seed,
                budget: settings.budget,
                target_objective: settings.target_objective,
                evaluations: 0,
                batches: 0,
                invalid: 0,
                stop: None,
                emitter,
                archive: None,
                best: None,
                history: Vec::new(),
            },
            checkpoint: settings.checkpoint,
            stop_after_batches: settings.stop_after_batches,
            observer: None,
        }
    }

    /// Gives the run an archive: every valid evaluation is offered to it (CVT-MAP-Elites draws its
    /// parents from it; for other methods it records the spread of what they found).
    pub fn with_archive(mut self, archive: CvtArchive) -> crate::Result<Self> {
        if archive.solution_dim() != self.problem.dimension()
            || archive.centroids().n_features() != self.problem.n_features()
        {
            return Err(Error::Usage(format!(
                "archive for genomes of {} numbers and {} features, but the problem has {} and {}",
                archive.solution_dim(),
                archive.centroids().n_features(),
                self.problem.dimension(),
                self.problem.n_features()
            )));
        }
        self.state.archive = Some(archive);
        Ok(self)
    }

    /// Calls `observer` after every batch (e.g. to drive a progress bar).
    pub fn on_progress(mut self, observer: impl FnMut(&Progress) + 'a) -> Self {
        self.observer = Some(Box::new(observer));
        self
    }

    /// Continues the run saved in the checkpoint at `path`. `settings` must name the same seed,
    /// budget and target as the saved run; its checkpoint and stop rules apply from now on.
    pub fn resume(problem: &'a P, path: &Path, settings: ExecutorSettings) -> crate::Result<Self>
    where
        E: DeserializeOwned,
    {
        let state: RunState<E> = read_json(path)?;
        let mismatch = |what: &str, saved: String, asked: String| {
            Err(Error::Data(crate::DataError::at(
                path,
                what,
                format!("the checkpoint was made with {saved}, this run asks for {asked}"),
            )))
        };
        if state.format != CHECKPOINT_FORMAT {
            return mismatch("format", state.format.clone(), CHECKPOINT_FORMAT.into());
        }
        if state.seed != settings.seed {
            return mismatch("seed", state.seed.to_string(), settings.seed.to_string());
        }
        if state.budget != settings.budget {
            return mismatch("budget", state.budget.to_string(), settings.budget.to_string());
        }
        if state.target_objective.map(f64::to_bits) != settings.target_objective.map(f64::to_bits) {
            return mismatch(
                "target_objective",
                format!("{:?}", state.target_objective),
                format!("{:?}", settings.target_objective),
            );
        }
        Ok(Executor {
            problem,
            state,
            checkpoint: settings.checkpoint,
            stop_after_batches: settings.stop_after_batches,
            observer: None,
        })
    }

    /// The emitter (e.g. to read CMA-ES's restarts after a run).
    pub fn emitter(&self) -> &E {
        &self.state.emitter
    }

    /// Runs until the budget is spent, the target is reached, the emitter has finished or
    /// `stop_after_batches` batches are done.
    ///
    /// A SIGINT, SIGTERM or SIGUSR1 ([`crate::interrupt`]) stops the run between two batches:
    /// the checkpoint is written and [`Error::Interrupted`] returned, so that the same run
    /// resumed later ends bit-identical to an uninterrupted one.
    pub fn run(&mut self) -> crate::Result<RunResult> {
        if self.state.emitter.needs_archive() && self.state.archive.is_none() {
            return Err(Error::Usage("this method needs an archive: call with_archive".into()));
        }
        let _cooperation = crate::interrupt::Cooperation::begin();
        let started = Instant::now();
        let session_start = self.state.evaluations;
        let mut last_checkpoint = Instant::now();
        let stop = loop {
            if let Some(stop) = self.state.stop {
                break stop;
            }
            if let Some(signal) = crate::interrupt::requested() {
                return Err(self.interrupted(signal));
            }
            if let Some(stop) = self.stop_cause() {
                if stop != StopCause::Requested {
                    self.state.stop = Some(stop);
                }
                break stop;
            }
            if !self.step()? {
                self.state.stop = Some(StopCause::EmitterFinished);
                continue;
            }
            if let Some(observer) = self.observer.as_mut() {
                let seconds = started.elapsed().as_secs_f64().max(1e-9);
                observer(&Progress {
                    evaluations: self.state.evaluations,
                    budget: self.state.budget,
                    batches: self.state.batches,
                    best: self.state.best.as_ref().map(|m| m.evaluation.objective),
                    evaluations_per_second: (self.state.evaluations - session_start) as f64
                        / seconds,
                });
            }
            if let Some(c) = &self.checkpoint {
                let by_batches =
                    c.every_batches.is_some_and(|k| k > 0 && self.state.batches % k == 0);
                let by_time =
                    c.every_seconds.is_some_and(|s| last_checkpoint.elapsed().as_secs_f64() >= s);
                if by_batches || by_time {
                    self.save_checkpoint()?;
                    last_checkpoint = Instant::now();
                }
            }
        };
        if self.checkpoint.is_some() {
            self.save_checkpoint()?;
        }
        Ok(self.result(stop))
    }

    /// Writes the checkpoint (when configured) and describes what was kept.
    fn interrupted(&self, signal: crate::interrupt::Signal) -> Error {
        let s = &self.state;
        let what = match &self.checkpoint {
            Some(c) => match self.save_checkpoint() {
                Ok(()) => format!(
                    "checkpoint {} written after {} of {} evaluations; the same command resumes it",
                    c.path.display(),
                    s.evaluations,
                    s.budget
                ),
                Err(e) => format!("the checkpoint could not be written ({e})"),
            },
            None => format!(
                "stopped after {} of {} evaluations, without a checkpoint",
                s.evaluations, s.budget
            ),
        };
        Error::Interrupted { signal, what }
    }

    /// Writes the current state to the configured checkpoint file.
    pub fn save_checkpoint(&self) -> crate::Result<()> {
        match &self.checkpoint {
            Some(c) => write_json_atomically(&c.path, &self.state),
            None => Err(Error::Usage("no checkpoint file configured".into())),
        }
    }

    fn stop_cause(&self) -> Option<StopCause> {
        let s = &self.state;
        if s.evaluations >= s.budget {
            return Some(StopCause::Budget);
        }
        if let (Some(target), Some(best)) = (s.target_objective, &s.best) {
            if best.evaluation.objective >= target {
                return Some(StopCause::Target);
            }
        }
        if self.stop_after_batches.is_some_and(|k| s.batches >= k) {
            return Some(StopCause::Requested);
        }
        None
    }

    /// One batch; false when the emitter proposed nothing.
    fn step(&mut self) -> crate::Result<bool> {
        let s = &mut self.state;
        let mut rng = rng_for("calibrate", &[s.seed, s.batches]);
        let mut genomes = s.emitter.ask(s.archive.as_ref(), &mut rng)?;
        if genomes.is_empty() {
            return Ok(false);
        }
        let remaining = (s.budget - s.evaluations) as usize;
        genomes.truncate(remaining);
        let dimension = self.problem.dimension();
        if let Some(g) = genomes.iter().find(|g| g.len() != dimension) {
            return Err(Error::Other(format!(
                "the emitter proposed a genome of {} numbers, the problem takes {dimension}",
                g.len()
            )));
        }
        let first = s.evaluations;
        let evaluations = self.problem.evaluate_batch(&genomes, first);
        if evaluations.len() != genomes.len() {
            return Err(Error::Other(format!(
                "evaluate_batch returned {} evaluations for {} genomes",
                evaluations.len(),
                genomes.len()
            )));
        }
        let n_features = self.problem.n_features();
        let mut sum = 0.0;
        let mut valid = 0usize;
        for (i, (genome, evaluation)) in genomes.iter().zip(&evaluations).enumerate() {
            let index = first + i as u64;
            if n_features > 0 && evaluation.features.len() != n_features {
                return Err(Error::Other(format!(
                    "evaluation {index} has {} features, the problem declares {n_features}",
                    evaluation.features.len()
                )));
            }
            if let Some(archive) = s.archive.as_mut() {
                archive.insert(genome, evaluation, index);
            }
            if !evaluation.is_valid() {
                s.invalid += 1;
                continue;
            }
            sum += evaluation.objective;
            valid += 1;
            if s.best.as_ref().is_none_or(|b| evaluation.objective > b.evaluation.objective) {
                s.best =
                    Some(Member { index, genome: genome.clone(), evaluation: evaluation.clone() });
            }
        }
        s.emitter.tell(&genomes, &evaluations, first, &mut rng);
        s.evaluations += genomes.len() as u64;
        s.batches += 1;
        let stats = s.archive.as_ref().map(|a| a.stats());
        s.history.push(HistoryRow {
            batch: s.batches,
            evaluations: s.evaluations,
            best: s.best.as_ref().map(|m| m.evaluation.objective),
            mean: (valid > 0).then(|| sum / valid as f64),
            coverage: stats.as_ref().map(|t| t.coverage),
            qd_score: stats.as_ref().map(|t| t.qd_score),
            invalid: s.invalid,
            values: s
                .emitter
                .log()
                .into_iter()
                .map(|(name, value)| LogValue { name, value })
                .collect(),
        });
        Ok(true)
    }

    fn result(&self, stop: StopCause) -> RunResult {
        let s = &self.state;
        RunResult {
            stop,
            evaluations: s.evaluations,
            batches: s.batches,
            invalid: s.invalid,
            best: s.best.clone(),
            history: s.history.clone(),
            archive: s.archive.as_ref().map(|a| a.rows()),
            archive_stats: s.archive.as_ref().map(|a| a.stats()),
            population: s.emitter.population(),
        }
    }
}
