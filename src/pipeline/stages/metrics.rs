//! Stage `metrics`: the histograms of every cleaned Control trial (docs/model.md sections 2 and 3),
//! the Control reference and each control trial's scores (section 4).

use super::StageId;
use crate::atomic::write_json;
use crate::config::Holdout;
use crate::config::Settings;
use crate::data::Arena;
use crate::error::{Error, Result};
use crate::metrics::MetricsSettings;
use crate::metrics::{self, HistogramSet, Reference};
use crate::pipeline::artefacts::{
    clean_trials, read_clean_trial, scores_table, ControlScores, HeldOutArtefact, ReferenceArtefact,
};
use crate::pipeline::lock::Lock;
use crate::pipeline::{Context, Project, StageDef, Unit, UnitId};
use serde::Serialize;
use std::path::PathBuf;

/// The metrics stage.
pub struct Metrics;

/// The settings the metrics stage reads.
#[derive(Serialize)]
pub struct MetricsInputs<'s> {
    metrics: &'s MetricsSettings,
    leave_one_out: &'s bool,
    holdout: &'s Holdout,
    arena: &'s Arena,
    fps: &'s f64,
    /// Written into the reference (and shown by the report).
    synthetic_control: bool,
}

impl StageDef for Metrics {
    type Inputs<'s> = MetricsInputs<'s>;

    fn id(&self) -> StageId {
        StageId::Metrics
    }

    fn about(&self) -> &'static str {
        "histograms D, L, P, E, A, W of the Control, the reference and the control scores"
    }

    fn version(&self) -> u32 {
        1
    }

    fn upstream(&self) -> &'static [StageId] {
        &[StageId::Clean]
    }

    fn units(&self, ctx: &Context, lock: &Lock) -> Result<Vec<(UnitId, Vec<PathBuf>)>> {
        Ok(vec![(UnitId::whole(StageId::Metrics), clean_trials(ctx, lock))])
    }

    fn inputs<'s>(&self, s: &'s Settings, _id: &UnitId) -> Result<MetricsInputs<'s>> {
        Ok(MetricsInputs {
            metrics: &s.metrics,
            leave_one_out: &s.leave_one_out,
            holdout: &s.holdout,
            arena: &s.arena,
            fps: &s.fps,
            synthetic_control: s.control_is_synthetic(),
        })
    }

    fn run(
        &self,
        ctx: &Project,
        s: &MetricsInputs<'_>,
        unit: &Unit,
        _lock: &Lock,
    ) -> Result<Vec<PathBuf>> {
        let (arena, fps, leave_one_out) = (*s.arena, *s.fps, *s.leave_one_out);
        if unit.inputs.is_empty() {
            return Err(Error::Other(
                "metrics: no cleaned Control trial; run `shoal clean`".into(),
            ));
        }
        let sets: Vec<HistogramSet> = crate::parallel::install(ctx.jobs, || {
            use rayon::prelude::*;
            unit.inputs
                .par_iter()
                .map(|p| {
                    let trial = read_clean_trial(p, fps, arena)?;
                    Ok(metrics::histograms(&trial, s.metrics)?.with_name(trial.name.clone()))
                })
                .collect::<Result<Vec<_>>>()
        })?;
        // Calibration fits the training trials only; the held-out ones are kept for the
        // evaluate stage.
        let all_names: Vec<String> = sets.iter().map(|h| h.name.clone()).collect();
        let (train, held) = s.holdout.split(&all_names)?;
        let training: Vec<HistogramSet> = train.iter().map(|&i| sets[i].clone()).collect();
        let reference = Reference::from_sets(&training)?;
        let scores = metrics::score_controls(&training, leave_one_out)?;
        let names: Vec<String> = training.iter().map(|h| h.name.clone()).collect();
        let dir = ctx.stage_dir(StageId::Metrics);
        let artefact = ReferenceArtefact {
            reference,
            metrics: s.metrics.clone(),
            arena,
            fps,
            trials: names.clone(),
            synthetic: s.synthetic_control,
        };
        let reference_path = dir.join("reference.json");
        write_json(&reference_path, &artefact)?;
        let histograms_path = dir.join("histograms.json");
        write_json(&histograms_path, &sets)?;
        let mut extra = Vec::new();
        if !held.is_empty() {
            let held_sets: Vec<HistogramSet> = held.iter().map(|&i| sets[i].clone()).collect();
            let heldout = HeldOutArtefact {
                reference: ReferenceArtefact {
                    reference: Reference::from_sets(&held_sets)?,
                    trials: held_sets.iter().map(|h| h.name.clone()).collect(),
                    ..artefact.clone()
                },
                scores: held_sets
                    .iter()
                    .map(|h| ControlScores {
                        trial: h.name.clone(),
                        scores: metrics::score(h, &artefact.reference),
                    })
                    .collect(),
            };
            let path = HeldOutArtefact::path(ctx);
            write_json(&path, &heldout)?;
            extra.push(path);
            if ctx.shows_progress() {
                eprintln!(
                    "metrics: held out of the reference: {}",
                    heldout.reference.trials.join(", ")
                );
            }
        }
        let table = scores_table(&names, &scores);
        let [csv, parquet] = table.write_csv_and_parquet(&dir, "scores")?;
        let json = dir.join("scores.json");
        let rows: Vec<ControlScores> = names
            .iter()
            .zip(&scores)
            .map(|(trial, scores)| ControlScores { trial: trial.clone(), scores: *scores })
            .collect();
        write_json(&json, &rows)?;
        if ctx.shows_progress() {
            let mean_s = scores.iter().map(|x| x.s).sum::<f64>() / scores.len() as f64;
            let how = if leave_one_out { "leave-one-out" } else { "including itself" };
            eprintln!(
                "metrics: {} Control trials, mean S of a control trial against the reference \
                 ({how}) {mean_s:.3}; written to {}",
                sets.len(),
                dir.display()
            );
        }
        let mut outputs = vec![reference_path, histograms_path, csv, parquet, json];
        outputs.extend(extra);
        Ok(outputs)
    }
}
