//! Stage `evaluate`: the best genome of every calibration run re-simulated on fresh seeds that
//! the optimiser never saw (`evaluate.repeats` trials each), with trajectories, histograms and
//! scores, for the figures and statistics.

use super::calibrate::{read_best, run_dir, BestGenome};
use super::metrics::{scores_table, ReferenceArtefact};
use crate::atomic::{read_json, write_json};
use crate::config::MethodName;
use crate::data::Trial;
use crate::error::{Error, Result};
use crate::metrics::{self, HistogramSet, Scores};
use crate::pipeline::lock::Lock;
use crate::pipeline::table::{ColumnData, Table};
use crate::pipeline::{Context, Stage, Unit};
use crate::seed::derive_seed;
use crate::sim::{self, InitialState};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The evaluate stage.
pub struct Evaluate;

const PARAMS: &[&str] = &["evaluate", "sim", "arena"];

/// Folder of the evaluation of one run.
pub fn eval_dir(ctx: &Context, method: MethodName, seed: u64) -> PathBuf {
    ctx.stage_dir("evaluate").join(method.as_str()).join(format!("run-{seed}"))
}

/// The seed of fresh trial `repeat` of run `run` (never one the calibration used).
pub fn fresh_seed(base: u64, method: MethodName, run: u64, repeat: u64) -> u64 {
    derive_seed(
        "evaluate",
        &[base, MethodName::ALL.iter().position(|m| *m == method).unwrap_or(0) as u64, run, repeat],
    )
}

/// `scores.json` of an evaluated run: one entry per fresh trial.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EvaluatedRun {
    /// Method of the run.
    pub method: MethodName,
    /// Seed of the run.
    pub run: u64,
    /// S of the best genome during calibration.
    pub calibration_s: f64,
    /// Seeds of the fresh trials.
    pub seeds: Vec<u64>,
    /// Scores of each fresh trial.
    pub scores: Vec<Scores>,
}

impl EvaluatedRun {
    /// Reads `scores.json`.
    pub fn read(path: &Path) -> Result<EvaluatedRun> {
        read_json(path)
    }
}

impl Stage for Evaluate {
    fn name(&self) -> &'static str {
        "evaluate"
    }

    fn about(&self) -> &'static str {
        "re-simulate the best genome of every run on fresh seeds"
    }

    fn version(&self) -> u32 {
        1
    }

    fn upstream(&self) -> &'static [&'static str] {
        &["calibrate"]
    }

    fn plan(&self, ctx: &Context, _lock: &Lock) -> Result<Vec<Unit>> {
        let c = &ctx.settings.calibrate;
        let mut units = Vec::new();
        for &method in &c.methods {
            for seed in 0..c.runs {
                let mut params = ctx.params(PARAMS);
                params.insert("run.method".into(), serde_json::json!(method));
                params.insert("run.seed".into(), serde_json::json!(seed));
                units.push(Unit {
                    id: format!("evaluate/{method}/run-{seed}"),
                    inputs: vec![
                        run_dir(ctx, method, seed).join("best.json"),
                        ReferenceArtefact::path(ctx),
                    ],
                    params,
                });
            }
        }
        Ok(units)
    }

    fn run(&self, ctx: &Context, unit: &Unit, _lock: &Lock) -> Result<Vec<PathBuf>> {
        let s = ctx.settings;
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
                    let init = InitialState::random(&s.sim, reference.arena, seed);
                    let mut trial =
                        sim::simulate(&best.genome, &init, &s.sim, reference.arena, reference.fps)?;
                    trial.name = format!("{}-run-{}-trial-{r}", best.method, best.run);
                    let set = metrics::histograms(&trial, &reference.metrics)?
                        .with_name(trial.name.clone());
                    Ok((trial, set))
                })
                .collect::<Result<Vec<_>>>()
        })?;
        let scores: Vec<Scores> =
            trials.iter().map(|(_, h)| metrics::score(h, &reference.reference)).collect();
        let dir = eval_dir(ctx, best.method, best.run);
        let mut outputs = Vec::new();

        // Trajectories of every fresh trial, canonical columns plus the trial number.
        let n = s.sim.agents;
        let mut table = Table::new();
        let mut repeat_col = Vec::new();
        let (mut frame, mut agent, mut xs, mut ys) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (r, (trial, _)) in trials.iter().enumerate() {
            for k in 0..trial.x.len() {
                repeat_col.push(r as u64);
                frame.push((k / n) as u64);
                agent.push((k % n) as u64);
            }
            xs.extend_from_slice(&trial.x);
            ys.extend_from_slice(&trial.y);
        }
        table = table
            .with("trial", ColumnData::U64(repeat_col))
            .with("frame", ColumnData::U64(frame))
            .with("agent", ColumnData::U64(agent))
            .with("x", ColumnData::F64(xs))
            .with("y", ColumnData::F64(ys));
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
        };
        let json = dir.join("scores.json");
        write_json(&json, &run)?;
        outputs.push(json);
        if ctx.shows_progress() {
            let median =
                crate::stats::Summary::of(&run.scores.iter().map(|x| x.s).collect::<Vec<_>>())
                    .map(|m| m.median)
                    .unwrap_or(f64::NAN);
            eprintln!(
                "{}: S {:.4} in calibration, median {median:.4} over {repeats} fresh trials -> {}",
                unit.id,
                best.s,
                dir.display()
            );
        }
        if run.scores.is_empty() {
            return Err(Error::Other(format!("{}: no fresh trial", unit.id)));
        }
        Ok(outputs)
    }
}
