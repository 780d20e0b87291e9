//! Stage `mixed` (optional, `[mixed]` in pipeline.toml): the best controller of each method
//! drives `mixed.robots` robots among recorded fish, as `shoal mixed` does for one genome
//! (see [`crate::sim::mixed`]).
//!
//! The recordings are the cleaned Control trials, or the `[[mixed.trials]]` sources read and
//! cleaned as the Control is. A method's controller is the best genome of its run with the
//! highest median S on the evaluate stage's fresh seeds (the lowest run on ties): the honest
//! choice, where the highest calibration S would pick the luckiest draw. One unit per method
//! writes, under `derived/mixed/<method>/`:
//! - `comparison.json` ([`MixedArtefact`]): the scores of each mixed group and of its recording
//!   against the Control reference, and the robots' distributions beside the fish's;
//! - `mixed_scores.csv|parquet` and `robots_vs_fish.csv|parquet`, the same as tables;
//! - `groups.parquet`: every mixed group's trajectory (`trial, frame, agent, x, y, robot`).
//!
//! The figures stage draws the robots' tracks over the fish's from `groups.parquet`
//! (`fig8_mixed_tracks`) and the report stage has a section with the tables.

use super::StageId;
use crate::atomic::write_json;
use crate::config::MethodName;
use crate::config::{MixedSettings, Settings};
use crate::data::clean::CleanSettings;
use crate::data::Arena;
use crate::data::{clean, import, Trial};
use crate::error::{DataError, Error, Result};
use crate::pipeline::artefacts::{
    clean_trials, eval_dir, mixed_dir, read_best, read_clean_trial, run_dir, source_inputs,
    EvaluatedRun, MixedArtefact, MixedTrialScores, ReferenceArtefact, GROUPS,
};
use crate::pipeline::lock::Lock;
use crate::pipeline::table::{trials_table, ColumnData, Table};
use crate::pipeline::{Context, Project, StageDef, Unit, UnitId};
use crate::sim::mixed::{self, MixedGroup};
use crate::sim::CheckedSim;
use serde::Serialize;
use std::path::PathBuf;

/// The mixed stage.
pub struct Mixed;

/// The run of `method` whose best genome has the highest median S over the evaluate stage's
/// fresh seeds (the lowest run on ties), with that median.
pub fn best_fresh_run(ctx: &Project, runs: u64, method: MethodName) -> Result<(u64, f64)> {
    let mut best = (0, f64::NEG_INFINITY);
    for run in 0..runs {
        let evaluated = EvaluatedRun::read(&eval_dir(ctx, method, run).join("scores.json"))?;
        let median = crate::numeric::median(&evaluated.fresh_s());
        if median > best.1 {
            best = (run, median);
        }
    }
    Ok(best)
}

/// The recordings the robots join: the cleaned Control trials, or the `mixed.trials` sources
/// read and cleaned as the Control is, in order.
fn recordings(ctx: &Project, s: &MixedInputs<'_>, lock: &Lock) -> Result<Vec<Trial>> {
    let (arena, fps) = (*s.arena, *s.fps);
    if s.mixed.trials.is_empty() {
        return clean_trials(ctx, lock).iter().map(|p| read_clean_trial(p, fps, arena)).collect();
    }
    let mut trials = Vec::new();
    for source in &s.mixed.trials {
        let spec = source.resolve(&ctx.root)?;
        for (raw, source_fps) in import::load_source(&spec, arena, fps)? {
            let outcome = clean::clean_trial(&raw, source_fps, fps, s.clean)?;
            if outcome.trials.is_empty() {
                return Err(Error::Data(DataError::file(
                    &raw.name,
                    format!(
                        "no part of this `mixed.trials` recording survived cleaning:\n{}",
                        outcome.report.summary().trim_end()
                    ),
                )));
            }
            trials.extend(outcome.trials);
        }
    }
    Ok(trials)
}

/// Every mixed group's trajectory as one table: the columns of [`trials_table`] (`trial` is the
/// group's index in the artefact's list) and `robot` (1 for a robot, 0 for a replayed fish).
fn groups_table(groups: &[MixedGroup]) -> Table {
    let robot = groups
        .iter()
        .flat_map(|g| {
            let n = g.trial.n_agents.max(1);
            (0..g.trial.x.len()).map(move |k| u64::from(g.robots.contains(&(k % n))))
        })
        .collect();
    trials_table(groups.iter().map(|g| &g.trial)).with("robot", ColumnData::U64(robot))
}

/// The settings one mixed unit (a method's) reads.
#[derive(Serialize)]
pub struct MixedInputs<'s> {
    mixed: &'s MixedSettings,
    sim: &'s CheckedSim,
    arena: &'s Arena,
    fps: &'s f64,
    clean: &'s CleanSettings,
    s_min: &'s f64,
    runs: &'s u64,
    method: MethodName,
}

impl StageDef for Mixed {
    type Inputs<'s> = MixedInputs<'s>;

    fn id(&self) -> StageId {
        StageId::Mixed
    }

    fn about(&self) -> &'static str {
        "robots driven by each method's best controller among recorded fish ([mixed])"
    }

    fn version(&self) -> u32 {
        1
    }

    fn upstream(&self) -> &'static [StageId] {
        &[StageId::Clean, StageId::Metrics, StageId::Calibrate, StageId::Evaluate]
    }

    fn enabled(&self, settings: &Settings) -> bool {
        settings.mixed.enabled()
    }

    fn units(&self, ctx: &Context, lock: &Lock) -> Result<Vec<(UnitId, Vec<PathBuf>)>> {
        let c = &ctx.settings.calibrate;
        let mut shared = vec![ReferenceArtefact::path(ctx)];
        if ctx.settings.mixed.trials.is_empty() {
            shared.extend(clean_trials(ctx, lock));
        } else {
            shared.extend(source_inputs(ctx, &ctx.settings.mixed.trials, "mixed.trials source")?);
        }
        let mut units = Vec::new();
        for &method in &c.methods {
            let mut inputs = shared.clone();
            for run in 0..c.runs {
                inputs.push(eval_dir(ctx, method, run).join("scores.json"));
                inputs.push(run_dir(ctx, method, run).join("best.json"));
            }
            units.push((UnitId::of_method(StageId::Mixed, method), inputs));
        }
        Ok(units)
    }

    fn inputs<'s>(&self, s: &'s Settings, id: &UnitId) -> Result<MixedInputs<'s>> {
        let method =
            id.method.ok_or_else(|| Error::Other(format!("{id}: no method in the unit")))?;
        Ok(MixedInputs {
            mixed: &s.mixed,
            sim: &s.sim,
            arena: &s.arena,
            fps: &s.fps,
            clean: &s.clean,
            s_min: &s.metrics.s_min,
            runs: &s.calibrate.runs,
            method,
        })
    }

    fn run(
        &self,
        ctx: &Project,
        s: &MixedInputs<'_>,
        unit: &Unit,
        lock: &Lock,
    ) -> Result<Vec<PathBuf>> {
        let method = s.method;
        let reference = ReferenceArtefact::read(&ReferenceArtefact::path(ctx))?;
        let (run, fresh_median_s) = best_fresh_run(ctx, *s.runs, method)?;
        let best = read_best(&run_dir(ctx, method, run).join("best.json"))?;
        let recordings = recordings(ctx, s, lock)?;
        if recordings.is_empty() {
            return Err(Error::Other(format!("{}: no recording to mix robots into", unit.id)));
        }
        let robots = s.mixed.robots;
        if let Some(r) = recordings.iter().find(|r| r.n_agents != s.sim.agents) {
            return Err(Error::Data(DataError::file(
                &r.name,
                format!(
                    "has {} fish; the controllers were calibrated for groups of sim.agents = {} \
                     (give `mixed.trials` recordings of {} fish)",
                    r.n_agents, s.sim.agents, s.sim.agents
                ),
            )));
        }
        let groups = crate::parallel::install(ctx.jobs, || {
            use rayon::prelude::*;
            recordings
                .par_iter()
                .map(|recording| {
                    mixed::mixed_group(
                        &best.genome,
                        recording,
                        robots,
                        s.sim,
                        reference.metrics.s_min,
                    )
                })
                .collect::<Result<Vec<_>>>()
        })?;
        let comparison =
            mixed::compare(&recordings, &groups, &reference.reference, &reference.metrics)?;
        let source_names = if s.mixed.trials.is_empty() {
            "Control".to_string()
        } else {
            s.mixed.trials.iter().map(|t| t.spec.name.as_str()).collect::<Vec<_>>().join(", ")
        };
        let artefact =
            MixedArtefact::new(method, run, fresh_median_s, robots, source_names, &comparison);
        let dir = mixed_dir(ctx, method);
        let mut outputs = Vec::new();
        use crate::report::mixed as tables;
        outputs.extend(
            tables::scores_table(&comparison).write_csv_and_parquet(&dir, tables::SCORES_TABLE)?,
        );
        outputs.extend(
            tables::distributions_table(&comparison)
                .write_csv_and_parquet(&dir, tables::DISTRIBUTIONS_TABLE)?,
        );
        let groups_path = dir.join(format!("{GROUPS}.parquet"));
        groups_table(&groups).write_parquet(&groups_path)?;
        outputs.push(groups_path);
        let json = MixedArtefact::path(ctx, method);
        write_json(&json, &artefact)?;
        outputs.push(json);
        if ctx.shows_progress() {
            let median = |pick: fn(&MixedTrialScores) -> f64| {
                crate::numeric::median(&artefact.trials.iter().map(pick).collect::<Vec<_>>())
            };
            eprintln!(
                "{}: {robots} robot(s) of run {run} in {} recording(s): median S {:.4} mixed, \
                 {:.4} recorded -> {}",
                unit.id,
                artefact.trials.len(),
                median(|t| t.mixed.s),
                median(|t| t.recording.s),
                dir.display()
            );
        }
        Ok(outputs)
    }
}
