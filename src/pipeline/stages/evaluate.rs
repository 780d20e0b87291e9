//! Stage `evaluate`: the best genome of every calibration run re-simulated on fresh seeds that
//! the optimiser never saw (`evaluate.repeats` trials each), with trajectories, histograms and
//! scores, for the figures and statistics.

use super::StageId;
use crate::atomic::write_json;
use crate::config::MethodName;
use crate::config::{EvaluateSettings, Settings};
use crate::data::Arena;
use crate::data::Trial;
use crate::error::{Error, Result};
use crate::metrics::{self, HistogramSet, Scores};
use crate::pipeline::artefacts::{
    eval_dir, read_best, run_dir, scores_table, BestGenome, EvaluatedRun, HeldOutArtefact,
    ReferenceArtefact,
};
use crate::pipeline::lock::Lock;
use crate::pipeline::stage::run_of;
use crate::pipeline::table::ColumnData;
use crate::pipeline::{Context, Project, RunKey, StageDef, Unit, UnitId};
use crate::sim::CheckedSim;
use crate::sim::{self, InitialState};
use serde::Serialize;
use std::path::PathBuf;

/// The evaluate stage.
pub struct Evaluate;

/// The seed of fresh trial `repeat` of run `run` (never one the calibration used).
pub fn fresh_seed(base: u64, method: MethodName, run: u64, repeat: u64) -> u64 {
    crate::seed::fresh_trial_seed(base, method.as_str(), run, repeat, 0)
}

/// Seed of simulation `j` of the pooled fresh repeat `repeat` (`j = 0` is the fresh trial).
pub fn pooled_seed(base: u64, method: MethodName, run: u64, repeat: u64, j: u64) -> u64 {
    crate::seed::fresh_trial_seed(base, method.as_str(), run, repeat, j)
}

/// The settings one evaluate unit reads.
#[derive(Serialize)]
pub struct EvaluateInputs<'s> {
    evaluate: &'s EvaluateSettings,
    sim: &'s CheckedSim,
    arena: &'s Arena,
    fps: &'s f64,
    simulations_per_eval: &'s usize,
    run: RunKey,
}

impl StageDef for Evaluate {
    type Inputs<'s> = EvaluateInputs<'s>;

    fn id(&self) -> StageId {
        StageId::Evaluate
    }

    fn about(&self) -> &'static str {
        "re-simulate the best genome of every run on fresh seeds"
    }

    fn version(&self) -> u32 {
        1
    }

    fn upstream(&self) -> &'static [StageId] {
        &[StageId::Calibrate]
    }

    fn units(&self, ctx: &Context, _lock: &Lock) -> Result<Vec<(UnitId, Vec<PathBuf>)>> {
        let c = &ctx.settings.calibrate;
        let mut units = Vec::new();
        for &method in &c.methods {
            for seed in 0..c.runs {
                let mut inputs = vec![
                    run_dir(ctx, method, seed).join("best.json"),
                    ReferenceArtefact::path(ctx),
                ];
                if ctx.settings.holdout.enabled() {
                    inputs.push(HeldOutArtefact::path(ctx));
                }
                units.push((RunKey { method, seed }.unit_id(StageId::Evaluate), inputs));
            }
        }
        Ok(units)
    }

    fn inputs<'s>(&self, s: &'s Settings, id: &UnitId) -> Result<EvaluateInputs<'s>> {
        Ok(EvaluateInputs {
            evaluate: &s.evaluate,
            sim: &s.sim,
            arena: &s.arena,
            fps: &s.fps,
            simulations_per_eval: &s.calibrate.simulations_per_eval,
            run: run_of(id)?,
        })
    }

    fn run(
        &self,
        ctx: &Project,
        s: &EvaluateInputs<'_>,
        unit: &Unit,
        _lock: &Lock,
    ) -> Result<Vec<PathBuf>> {
        let best: BestGenome = read_best(&unit.inputs[0])?;
        let reference = ReferenceArtefact::read(&unit.inputs[1])?;
        let repeats = s.evaluate.repeats as u64;
        let seeds: Vec<u64> =
            (0..repeats).map(|r| fresh_seed(s.evaluate.seed, best.method, best.run, r)).collect();
        let trials: Vec<(Trial, HistogramSet)> = crate::parallel::install(ctx.jobs, || {
            use rayon::prelude::*;
            seeds
                .par_iter()
                .enumerate()
                .map(|(r, &seed)| {
                    // The reference was made in the configuration's arena and frame rate (both
                    // are in this unit's fingerprint), those `s.sim` was checked against.
                    let init = InitialState::random(s.sim, s.sim.arena(), seed);
                    let mut trial = sim::simulate(&best.genome, &init, s.sim)?;
                    trial.name = format!("{}-run-{}-trial-{r}", best.method, best.run);
                    let set = metrics::histograms(&trial, &reference.metrics)?
                        .with_name(trial.name.clone());
                    Ok((trial, set))
                })
                .collect::<Result<Vec<_>>>()
        })?;
        let scores: Vec<Scores> =
            trials.iter().map(|(_, h)| metrics::score(h, &reference.reference)).collect();
        let heldout = match unit.inputs.get(2) {
            Some(p) => Some(HeldOutArtefact::read(p)?.reference),
            None => None,
        };
        let heldout_scores: Option<Vec<Scores>> = heldout
            .as_ref()
            .map(|h| trials.iter().map(|(_, set)| metrics::score(set, &h.reference)).collect());
        // Scored as in calibration: k simulations pooled, the first being the fresh trial.
        let k = *s.simulations_per_eval;
        let (pooled_s, heldout_pooled_s) = if k > 1 {
            let evaluator = sim::Evaluator::new(
                s.sim.clone(),
                reference.metrics.clone(),
                reference.reference.clone(),
            )?;
            let pooled_seeds: Vec<u64> = (0..repeats)
                .flat_map(|r| (0..k as u64).map(move |j| (r, j)))
                .map(|(r, j)| pooled_seed(s.evaluate.seed, best.method, best.run, r, j))
                .collect();
            let genomes = vec![best.genome.as_slice(); repeats as usize];
            let sets = crate::parallel::install(ctx.jobs, || {
                Ok(evaluator.pooled_histograms_batch(&genomes, &pooled_seeds, k))
            })?;
            let s_of = |r: &metrics::Reference| -> Vec<f64> {
                sets.iter()
                    .map(|set| set.as_ref().map_or(0.0, |set| metrics::score(set, r).s))
                    .collect()
            };
            (Some(s_of(&reference.reference)), heldout.as_ref().map(|h| s_of(&h.reference)))
        } else {
            (None, None)
        };
        let dir = eval_dir(ctx, best.method, best.run);
        let mut outputs = Vec::new();

        // Trajectories of every fresh trial, canonical columns plus the trial number.
        let table = crate::pipeline::table::trials_table(trials.iter().map(|(t, _)| t));
        let traj = dir.join("trajectories.parquet");
        table.write_parquet(&traj)?;
        outputs.push(traj);

        let sets: Vec<HistogramSet> = trials.into_iter().map(|(_, h)| h).collect();
        let hist = dir.join("histograms.json");
        write_json(&hist, &sets)?;
        outputs.push(hist);

        let names: Vec<String> = sets.iter().map(|h| h.name.clone()).collect();
        let t = scores_table(&names, &scores).with("seed", ColumnData::U64(seeds.clone()));
        outputs.extend(t.write_csv_and_parquet(&dir, "scores")?);
        let run = EvaluatedRun {
            method: best.method,
            run: best.run,
            calibration_s: best.s,
            seeds,
            scores,
            reevaluated_s: best.reevaluated.map(|r| r.score),
            pooled_s,
            heldout_scores,
            heldout_pooled_s,
        };
        let json = dir.join("scores.json");
        write_json(&json, &run)?;
        outputs.push(json);
        if ctx.shows_progress() {
            let median =
                crate::numeric::median(&run.scores.iter().map(|x| x.s).collect::<Vec<_>>());
            eprintln!(
                "{}: S {:.4} in calibration, median {median:.4} over {repeats} fresh trials -> {}",
                unit.id,
                best.s,
                dir.display()
            );
            if let Some(h) = run.heldout_s() {
                eprintln!(
                    "{}: mean S {:.4} against the held-out trials",
                    unit.id,
                    crate::stats::mean(&h)
                );
            }
        }
        if run.scores.is_empty() {
            return Err(Error::Other(format!("{}: no fresh trial", unit.id)));
        }
        Ok(outputs)
    }
}
