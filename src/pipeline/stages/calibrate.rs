//! Stage `calibrate` (docs/model.md section 7): for each method and run seed, one calibration of the
//! MLP's weights against the Control reference, each its own cached unit under
//! `derived/calibrate/<method>/run-<seed>/`, checkpointed and resumable.

use super::StageId;
use crate::atomic::write_json;
use crate::calibrate::{
    self, Bounds, Centroids, CheckpointSettings, ExecutorSettings, Member, Problem, RunResult,
};
use crate::config::{
    CalibrateSettings, CentroidSettings, MethodName, ReevaluateSettings, Settings,
};
use crate::data::Arena;
use crate::error::{Error, Result};
use crate::metrics::{Metric, PerMetric, Scores};
use crate::pipeline::artefacts::{read_best, run_dir, BestGenome, Reevaluated, ReferenceArtefact};
use crate::pipeline::lock::{hash_file, Lock};
use crate::pipeline::stage::run_of;
use crate::pipeline::table::{ColumnData, Table};
use crate::pipeline::{Context, Project, RunKey, StageDef, Unit, UnitId};
use crate::seed::{reevaluation_seed, simulation_seed};
use crate::sim::CheckedSim;
use crate::sim::Evaluator;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The calibrate stage.
pub struct Calibrate;

/// The calibration settings one run of `method` reads. `runs` and `methods` are not among
/// them: adding a seed or a method runs only the new units; nor are other methods' settings.
/// The method's own are its [`calibrate::MethodSettings::fingerprint`] (`map_elites` and
/// `centroids`, `cma_es`, `nsga3`, or none), beside the run's.
#[derive(Debug, Serialize)]
struct RunSettings<'a> {
    budget: usize,
    batch: usize,
    domain: (f64, f64),
    simulations_per_eval: usize,
    reevaluate: &'a ReevaluateSettings,
    #[serde(flatten)]
    method: &'a calibrate::MethodSettings,
}

impl<'a> RunSettings<'a> {
    fn of(c: &'a CalibrateSettings, method: &'a calibrate::MethodSettings) -> RunSettings<'a> {
        RunSettings {
            budget: c.budget,
            batch: c.batch,
            domain: c.domain,
            simulations_per_eval: c.simulations_per_eval,
            reevaluate: &c.reevaluate,
            method,
        }
    }
}

/// The settings one calibration run reads.
#[derive(Serialize)]
pub struct CalibrateInputs<'s> {
    sim: &'s CheckedSim,
    arena: &'s Arena,
    fps: &'s f64,
    calibrate: RunSettings<'s>,
    run: RunKey,
    /// How often a running calibration checkpoints: it cannot change an output.
    #[serde(skip)]
    checkpoint_every_s: f64,
    /// The profile's name, written into best.json and the provenance; a profile of the same
    /// values is the same calibration.
    #[serde(skip)]
    profile: &'s str,
}

/// The settings of `method`, which must have been registered before the settings were loaded.
fn method_settings(
    c: &CalibrateSettings,
    method: MethodName,
) -> Result<&calibrate::MethodSettings> {
    c.settings_of(method).ok_or_else(|| {
        Error::Usage(format!(
            "method `{method}` was registered after the configuration was loaded; register it \
             first"
        ))
    })
}

/// The unit id of one run.
pub fn unit_id(method: MethodName, seed: u64) -> crate::pipeline::UnitId {
    RunKey { method, seed }.unit_id(StageId::Calibrate)
}

/// A genome re-evaluated at the end of a run, with its calibration evaluation.
struct Candidate<'a> {
    index: u64,
    genome: &'a [f64],
    evaluation: &'a calibrate::Evaluation,
    reevaluated: Reevaluated,
}

/// The candidates of `result` (every elite of an archive, else the best `top` of the final
/// population and the run's best), each re-evaluated `repeats` times on fresh seeds, in the
/// order they were listed.
fn reevaluate<'a>(
    problem: &SimProblem,
    result: &'a RunResult,
    stream: u64,
    top: usize,
    repeats: usize,
) -> Vec<Candidate<'a>> {
    let mut listed: Vec<(u64, &[f64], &calibrate::Evaluation)> = match &result.archive {
        Some(elites) => {
            elites.iter().map(|e| (e.index, e.genome.as_slice(), &e.evaluation)).collect()
        }
        None => {
            let mut pop: Vec<&Member> =
                result.population.iter().filter(|m| !m.evaluation.objective.is_nan()).collect();
            pop.sort_by(|a, b| {
                b.evaluation
                    .objective
                    .total_cmp(&a.evaluation.objective)
                    .then(a.index.cmp(&b.index))
            });
            pop.into_iter()
                .take(top)
                .map(|m| (m.index, m.genome.as_slice(), &m.evaluation))
                .collect()
        }
    };
    if let Some(best) = &result.best {
        if !listed.iter().any(|(i, _, _)| *i == best.index) {
            listed.insert(0, (best.index, best.genome.as_slice(), &best.evaluation));
        }
    }
    let genomes: Vec<Vec<f64>> =
        listed.iter().flat_map(|(_, g, _)| std::iter::repeat_n(g.to_vec(), repeats)).collect();
    let scores = problem.evaluate_with_seeds(&genomes, |g, j| {
        reevaluation_seed(stream, listed[g / repeats].0, (g % repeats) as u64, j)
    });
    listed
        .iter()
        .zip(scores.chunks(repeats))
        .map(|(&(index, genome, evaluation), s)| {
            let values: Vec<f64> = s.iter().map(|e| e.objective).collect();
            let n = values.len() as f64;
            let mean = values.iter().sum::<f64>() / n;
            let spread = if values.len() > 1 {
                (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
            } else {
                0.0
            };
            Candidate {
                index,
                genome,
                evaluation,
                reevaluated: Reevaluated { score: mean, spread, repeats, candidates: listed.len() },
            }
        })
        .collect()
}

/// The calibration problem: a genome is simulated from the initial state of
/// `evaluation_seed(run seed, evaluation index)` and scored against the Control.
pub struct SimProblem {
    evaluator: Evaluator,
    run_seed: u64,
    simulations: usize,
}

impl SimProblem {
    /// The problem of run `run_seed` against `reference`, with the simulator `sim`, each
    /// evaluation pooling `simulations` simulations (`calibrate.simulations_per_eval`).
    pub fn new(
        sim: &CheckedSim,
        simulations: usize,
        reference: &ReferenceArtefact,
        run_seed: u64,
    ) -> Result<Self> {
        // The reference was made in the arena and frame rate `sim` was checked against (both
        // are in the calibration's fingerprint).
        let evaluator =
            Evaluator::new(sim.clone(), reference.metrics.clone(), reference.reference.clone())?;
        Ok(SimProblem { evaluator, run_seed, simulations })
    }

    /// Scores `genomes`, genome `g` on `simulations` simulations whose seeds
    /// `seed(g, j)` gives, pooled (see [`Evaluator::evaluate_pooled`]).
    pub fn evaluate_with_seeds(
        &self,
        genomes: &[Vec<f64>],
        seed: impl Fn(usize, u64) -> u64,
    ) -> Vec<calibrate::Evaluation> {
        let k = self.simulations;
        let refs: Vec<&[f64]> = genomes.iter().map(Vec::as_slice).collect();
        let seeds: Vec<u64> = (0..genomes.len())
            .flat_map(|g| (0..k as u64).map(move |j| (g, j)))
            .map(|(g, j)| seed(g, j))
            .collect();
        self.evaluator
            .evaluate_pooled(&refs, &seeds, k)
            .into_iter()
            .map(|s| calibrate::Evaluation {
                objective: s.s,
                features: s.features().to_vec(),
                scores: Some(s),
            })
            .collect()
    }
}

impl Problem for SimProblem {
    fn dimension(&self) -> usize {
        self.evaluator.settings().genome_len()
    }

    fn n_features(&self) -> usize {
        Metric::FEATURES.len()
    }

    fn evaluate(&self, genome: &[f64], index: u64) -> calibrate::Evaluation {
        self.evaluate_batch(&[genome.to_vec()], index).remove(0)
    }

    fn evaluate_batch(&self, genomes: &[Vec<f64>], first_index: u64) -> Vec<calibrate::Evaluation> {
        self.evaluate_with_seeds(genomes, |g, j| {
            simulation_seed(self.run_seed, first_index + g as u64, j)
        })
    }
}

/// The centroids of the CVT, computed once per (cells, samples, seed) and kept as an artefact
/// under `derived/calibrate/centroids/`.
pub fn centroids(ctx: &Project, c: &CentroidSettings) -> Result<Centroids> {
    // Concurrent runs of one process compute them once.
    static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _once = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let path = ctx
        .stage_dir(StageId::Calibrate)
        .join("centroids")
        .join(format!("cvt-{}-{}-{}.json", c.cells, c.samples, c.seed));
    if let Ok(saved) = Centroids::load(&path) {
        if saved.len() == c.cells && saved.n_features() == Metric::FEATURES.len() {
            return Ok(saved);
        }
    }
    let domain = Bounds::uniform(Metric::FEATURES.len(), 0.0, 1.0)?;
    let centroids = Centroids::kmeans(&domain, c.cells, c.samples, c.seed)?;
    centroids.save(&path)?;
    Ok(centroids)
}

fn genome_columns(mut table: Table, members: &[(u64, &[f64])]) -> Table {
    let len = members.first().map(|(_, g)| g.len()).unwrap_or(0);
    for k in 0..len {
        let col = ColumnData::F64(members.iter().map(|(_, g)| g[k]).collect());
        table = table.with(&format!("g{k:03}"), col);
    }
    table
}

/// The score columns of `evaluations`; S is the objective, and an evaluation without scores
/// has NaN similarities.
fn score_columns(table: Table, evaluations: &[&calibrate::Evaluation]) -> Table {
    let scores: Vec<Scores> = evaluations
        .iter()
        .map(|e| Scores {
            similarity: e.scores.map_or(PerMetric::splat(f64::NAN), |s| s.similarity),
            s: e.objective,
        })
        .collect();
    table.with_scores(&scores)
}

/// Writes the outputs of a finished run; returns their paths. With `candidates` (the
/// re-evaluated genomes), the best by re-evaluated score (the earliest on ties) is the run's best.
fn write_outputs(
    inputs: &CalibrateInputs<'_>,
    dir: &Path,
    method: MethodName,
    seed: u64,
    result: &RunResult,
    candidates: &[Candidate<'_>],
    synthetic: bool,
) -> Result<Vec<PathBuf>> {
    let best: &Member = result.best.as_ref().ok_or_else(|| {
        Error::Other(format!("{}: no valid evaluation in the whole run", unit_id(method, seed)))
    })?;
    let chosen = candidates.iter().fold(None::<&Candidate>, |acc, c| match acc {
        Some(a)
            if a.reevaluated.score > c.reevaluated.score
                || (a.reevaluated.score == c.reevaluated.score && a.index <= c.index) =>
        {
            Some(a)
        }
        _ if c.reevaluated.score.is_nan() => acc,
        _ => Some(c),
    });
    let (index, genome, evaluation, reevaluated) = match chosen {
        Some(c) => (c.index, c.genome, c.evaluation, Some(c.reevaluated)),
        None => (best.index, best.genome.as_slice(), &best.evaluation, None),
    };
    let scores = evaluation.scores.map_or(PerMetric::splat(0.0), |s| s.similarity);
    let best_genome = BestGenome {
        method,
        run: seed,
        genome: genome.to_vec(),
        s: evaluation.objective,
        scores,
        evaluation_index: index,
        profile: inputs.profile.to_string(),
        synthetic_control: synthetic,
        simulations_per_eval: inputs.calibrate.simulations_per_eval,
        reevaluated,
    };
    let mut outputs = Vec::new();
    let best_path = dir.join("best.json");
    write_json(&best_path, &best_genome)?;
    outputs.push(best_path);
    if !candidates.is_empty() {
        let col = |f: fn(&Candidate) -> f64| ColumnData::F64(candidates.iter().map(f).collect());
        let table = Table::new()
            .with("index", ColumnData::U64(candidates.iter().map(|c| c.index).collect()))
            .with("S", col(|c| c.evaluation.objective))
            .with("reevaluated_S", col(|c| c.reevaluated.score))
            .with("reevaluated_sd", col(|c| c.reevaluated.spread));
        outputs.extend(table.write_csv_and_parquet(dir, "reevaluated")?);
    }

    let h = &result.history;
    let opt = |f: fn(&calibrate::HistoryRow) -> Option<f64>| {
        ColumnData::F64(h.iter().map(|r| f(r).unwrap_or(f64::NAN)).collect())
    };
    // The archive's cells (a run without an archive has no QD score to normalise).
    let cells = result.archive_stats.as_ref().map_or(f64::NAN, |a| a.cells as f64);
    let history = Table::new()
        .with("batch", ColumnData::U64(h.iter().map(|r| r.batch).collect()))
        .with("evaluations", ColumnData::U64(h.iter().map(|r| r.evaluations).collect()))
        .with("best_s", opt(|r| r.best))
        .with("mean_s", opt(|r| r.mean))
        .with("coverage", opt(|r| r.coverage))
        .with("qd_score", opt(|r| r.qd_score))
        .with(
            "normalised_qd_score",
            ColumnData::F64(
                h.iter().map(|r| r.qd_score.map(|q| q / cells).unwrap_or(f64::NAN)).collect(),
            ),
        )
        .with("invalid", ColumnData::U64(h.iter().map(|r| r.invalid).collect()));
    outputs.extend(history.write_csv_and_parquet(dir, "history")?);

    // The final archive (CVT-MAP-Elites) or population (the others).
    let (name, table) = match &result.archive {
        Some(elites) => {
            let members: Vec<(u64, &[f64])> =
                elites.iter().map(|e| (e.index, e.genome.as_slice())).collect();
            let evals: Vec<&calibrate::Evaluation> = elites.iter().map(|e| &e.evaluation).collect();
            let t = Table::new()
                .with("cell", ColumnData::U64(elites.iter().map(|e| e.cell as u64).collect()))
                .with("index", ColumnData::U64(elites.iter().map(|e| e.index).collect()));
            ("archive", genome_columns(score_columns(t, &evals), &members))
        }
        None => {
            let pop = &result.population;
            let members: Vec<(u64, &[f64])> =
                pop.iter().map(|m| (m.index, m.genome.as_slice())).collect();
            let evals: Vec<&calibrate::Evaluation> = pop.iter().map(|m| &m.evaluation).collect();
            let t =
                Table::new().with("index", ColumnData::U64(pop.iter().map(|m| m.index).collect()));
            ("population", genome_columns(score_columns(t, &evals), &members))
        }
    };
    outputs.extend(table.write_csv_and_parquet(dir, name)?);

    let provenance = serde_json::json!({
        "method": method,
        "run": seed,
        "profile": inputs.profile,
        "shoal_version": env!("CARGO_PKG_VERSION"),
        "evaluations": result.evaluations,
        "batches": result.batches,
        "invalid": result.invalid,
        "stop": result.stop,
        "archive": result.archive_stats,
        "synthetic_control": synthetic,
    });
    let prov = dir.join("provenance.json");
    write_json(&prov, &provenance)?;
    outputs.push(prov);
    Ok(outputs)
}

/// A key of the unit's parameters and reference, stored beside a checkpoint, so that a
/// checkpoint of other settings is never resumed.
fn checkpoint_key(unit: &Unit, reference_path: &Path) -> Result<String> {
    let mut h = blake3::Hasher::new();
    h.update(serde_json::to_string(&unit.params).unwrap_or_default().as_bytes());
    h.update(hash_file(reference_path, None)?.blake3.as_bytes());
    Ok(h.finalize().to_hex().to_string())
}

impl StageDef for Calibrate {
    type Inputs<'s> = CalibrateInputs<'s>;

    fn id(&self) -> StageId {
        StageId::Calibrate
    }

    fn about(&self) -> &'static str {
        "calibrate the MLP controller with every method and run seed"
    }

    fn version(&self) -> u32 {
        1
    }

    fn upstream(&self) -> &'static [StageId] {
        &[StageId::Metrics]
    }

    fn units(&self, ctx: &Context, _lock: &Lock) -> Result<Vec<(UnitId, Vec<PathBuf>)>> {
        let c = &ctx.settings.calibrate;
        let reference = ReferenceArtefact::path(ctx);
        let mut units = Vec::new();
        for &method in &c.methods {
            for seed in 0..c.runs {
                units.push((unit_id(method, seed), vec![reference.clone()]));
            }
        }
        Ok(units)
    }

    fn inputs<'s>(&self, s: &'s Settings, id: &UnitId) -> Result<CalibrateInputs<'s>> {
        let run = run_of(id)?;
        let c = &s.calibrate;
        Ok(CalibrateInputs {
            sim: &s.sim,
            arena: &s.arena,
            fps: &s.fps,
            calibrate: RunSettings::of(c, method_settings(c, run.method)?),
            run,
            checkpoint_every_s: c.checkpoint_every_s,
            profile: &s.profile,
        })
    }

    fn run(
        &self,
        ctx: &Project,
        inputs: &CalibrateInputs<'_>,
        unit: &Unit,
        _lock: &Lock,
    ) -> Result<Vec<PathBuf>> {
        let RunKey { method, seed } = inputs.run;
        let c = &inputs.calibrate;
        let reference_path = ReferenceArtefact::path(ctx);
        let reference = ReferenceArtefact::read(&reference_path)?;
        let dir = run_dir(ctx, method, seed);
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        // Each method's run `seed` draws its own streams (initial genomes, mutations and the
        // simulator's initial states), so that runs of different methods are independent samples.
        let stream = crate::seed::calibration_stream(method.as_str(), seed);
        let problem = SimProblem::new(inputs.sim, c.simulations_per_eval, &reference, stream)?;
        let checkpoint = dir.join("checkpoint.json");
        let key_path = dir.join("checkpoint.key");
        let key = checkpoint_key(unit, &reference_path)?;
        let mut exec_settings = ExecutorSettings::new(c.budget as u64, stream);
        exec_settings.checkpoint = Some(CheckpointSettings {
            path: checkpoint.clone(),
            every_batches: None,
            every_seconds: Some(inputs.checkpoint_every_s),
        });
        exec_settings.stop_after_batches = ctx.stop_after_batches;
        let resumable = checkpoint.is_file()
            && std::fs::read_to_string(&key_path).map(|k| k.trim() == key).unwrap_or(false);
        let bar = progress_bar(ctx, &unit.id.to_string(), c.budget as u64);
        let started = std::time::Instant::now();
        let result = crate::parallel::install(ctx.jobs, || {
            if resumable {
                if ctx.shows_progress() {
                    eprintln!("{}: resuming from {}", unit.id, checkpoint.display());
                }
            } else {
                crate::atomic::write_atomic(&key_path, key.as_bytes())?;
            }
            let bar = bar.clone();
            let observer: calibrate::Observer = Box::new(move |p: &calibrate::Progress| {
                if let Some(bar) = &bar {
                    bar.set_position(p.evaluations);
                    bar.set_message(format!(
                        "best S {:.4}  {:.0} evals/s",
                        p.best.unwrap_or(0.0),
                        p.evaluations_per_second
                    ));
                }
            });
            let centroids = |c: &CentroidSettings| centroids(ctx, c);
            let job = calibrate::Job {
                problem: &problem,
                domain: c.domain,
                batch: c.batch,
                executor: exec_settings.clone(),
                resume: resumable.then_some(checkpoint.as_path()),
                observer: Some(observer),
                centroids: &centroids,
            };
            method.method().run(c.method, job)
        })
        .map_err(|e| match e {
            Error::Interrupted { signal, what } => {
                Error::Interrupted { signal, what: format!("{}: {what}", unit.id) }
            }
            e => e,
        })?;
        if let Some(bar) = bar {
            bar.finish_and_clear();
        }
        if result.stop == calibrate::StopCause::Requested {
            return Err(Error::Other(format!(
                "{}: stopped after {} batches as asked; its checkpoint {} resumes it at the next run",
                unit.id,
                result.batches,
                checkpoint.display()
            )));
        }
        let r = *c.reevaluate;
        let candidates = if r.enabled() {
            crate::parallel::install(ctx.jobs, || {
                Ok(reevaluate(&problem, &result, stream, r.top, r.repeats))
            })?
        } else {
            Vec::new()
        };
        let seconds = started.elapsed().as_secs_f64();
        let outputs =
            write_outputs(inputs, &dir, method, seed, &result, &candidates, reference.synthetic)?;
        let _ = std::fs::remove_file(&checkpoint);
        let _ = std::fs::remove_file(&key_path);
        if ctx.shows_progress() {
            eprintln!(
                "{}: best S {:.4} after {} evaluations in {seconds:.1} s -> {}",
                unit.id,
                result.best_objective().unwrap_or(f64::NAN),
                result.evaluations,
                dir.display()
            );
            if let Ok(best) = read_best(&dir.join("best.json")) {
                if let Some(r) = best.reevaluated {
                    eprintln!(
                        "{}: {} genomes re-evaluated {} times; best S {:.4} (sd {:.4}) on fresh \
                         seeds, S {:.4} in calibration",
                        unit.id, r.candidates, r.repeats, r.score, r.spread, best.s
                    );
                }
            }
        }
        Ok(outputs)
    }
}

/// A progress bar of `len` evaluations, when progress is shown.
pub fn progress_bar(ctx: &Project, label: &str, len: u64) -> Option<indicatif::ProgressBar> {
    if !ctx.shows_progress() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(len);
    let style = indicatif::ProgressStyle::with_template(
        "{prefix:<26} [{bar:30}] {pos}/{len} evals  {msg}  ETA {eta}",
    )
    .map(|s| s.progress_chars("=> "))
    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    bar.set_prefix(label.to_string());
    // Units running concurrently (`--jobs`) each get a line.
    static BARS: std::sync::OnceLock<indicatif::MultiProgress> = std::sync::OnceLock::new();
    Some(BARS.get_or_init(indicatif::MultiProgress::new).add(bar))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A best.json as `shoal` writes it, with `scores` replaced by `scores`.
    fn best_json(scores: &str) -> String {
        format!(
            r#"{{"method": "cma-es", "run": 3, "genome": [0.5, -0.25], "S": 0.75,
                "scores": {scores}, "evaluation_index": 42, "profile": "quick",
                "synthetic_control": true}}"#
        )
    }

    #[test]
    fn best_json_stores_labelled_scores_and_reads_them_back() {
        let json = best_json(r#"{"d": 0.9, "l": 0.8, "p": 0.7, "e": 0.6, "a": 0.5, "w": 0.4}"#);
        let best: BestGenome = serde_json::from_str(&json).unwrap();
        assert_eq!(best.scores, PerMetric::new([0.9, 0.8, 0.7, 0.6, 0.5, 0.4]));
        let written = serde_json::to_value(&best).unwrap();
        assert_eq!(written["scores"]["e"], 0.6);
        let back: BestGenome = serde_json::from_value(written).unwrap();
        assert_eq!(back.scores, best.scores);
    }

    #[test]
    fn best_json_of_older_versions_with_an_unlabelled_list_still_reads() {
        let best: BestGenome = serde_json::from_str(&best_json("[0.9, 0.8, 0.7, 0.6, 0.5, 0.4]"))
            .expect("a list of six reads");
        assert_eq!(best.scores[Metric::D], 0.9);
        assert_eq!(best.scores[Metric::W], 0.4);
        let err = serde_json::from_str::<BestGenome>(&best_json("[0.9, 0.8]")).unwrap_err();
        assert!(err.to_string().contains("recalibrate"), "{err}");
    }
}
