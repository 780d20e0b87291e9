//! Stage `metrics`: the histograms of every cleaned Control trial (MODEL.md sections 2 and 3),
//! the Control reference and each control trial's scores (section 4).

use crate::atomic::{read_json, write_json};
use crate::config::Settings;
use crate::data::{Arena, Trial};
use crate::error::{Error, Result};
use crate::metrics::{self, HistogramSet, MetricsSettings, Reference, Scores};
use crate::pipeline::lock::Lock;
use crate::pipeline::stage::stage_outputs;
use crate::pipeline::table::{ColumnData, Table};
use crate::pipeline::{Context, Params, Stage, Unit};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The metrics stage.
pub struct Metrics;

/// The settings the metrics stage reads.
pub fn params(s: &Settings) -> Params {
    Params::new()
        .with("metrics", &s.metrics)
        .with("leave_one_out", &s.leave_one_out)
        .with("holdout", &s.holdout)
        .with("arena", &s.arena)
        .with("fps", &s.fps)
}

/// `derived/metrics/heldout.json` (with `control.holdout`): the reference of the held-out
/// Control trials, and each held-out trial's scores against the training reference.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct HeldOutArtefact {
    /// The reference built from the held-out trials only.
    pub reference: ReferenceArtefact,
    /// Each held-out trial against the training reference (what a fresh real group scores).
    pub scores: Vec<ControlScores>,
}

impl HeldOutArtefact {
    /// Path of the artefact under a project root.
    pub fn path(ctx: &Context) -> PathBuf {
        ctx.stage_dir("metrics").join("heldout.json")
    }

    /// Reads the artefact.
    pub fn read(path: &Path) -> Result<HeldOutArtefact> {
        read_json(path)
    }
}

/// `derived/metrics/reference.json`: the Control reference and what it was computed with, so
/// that a trial scored against it later is binned the same way.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ReferenceArtefact {
    /// Mean frequencies of the control trials.
    pub reference: Reference,
    /// Bins and `s_min` used.
    pub metrics: MetricsSettings,
    /// Arena of the control trials.
    pub arena: Arena,
    /// Frame rate of the control trials.
    pub fps: f64,
    /// Names of the control trials.
    pub trials: Vec<String>,
    /// Whether the Control is the synthetic one (MODEL.md section 9).
    pub synthetic: bool,
}

impl ReferenceArtefact {
    /// Path of the artefact under a project root.
    pub fn path(ctx: &Context) -> PathBuf {
        ctx.stage_dir("metrics").join("reference.json")
    }

    /// Reads the artefact.
    pub fn read(path: &Path) -> Result<ReferenceArtefact> {
        read_json(path)
    }
}

/// One row of `derived/metrics/scores.json`: a control trial's scores against the reference.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ControlScores {
    /// The control trial.
    pub trial: String,
    /// Its scores.
    pub scores: Scores,
}

/// A table of scores, one row per trial: `trial, I_D, I_L, I_P, I_E, I_A, I_W, S`.
pub fn scores_table(names: &[String], scores: &[Scores]) -> Table {
    Table::new().with("trial", ColumnData::Str(names.to_vec())).with_scores(scores)
}

/// The cleaned Control trials listed by the lock, in name order.
pub fn clean_trials(ctx: &Context, lock: &Lock) -> Vec<PathBuf> {
    stage_outputs(ctx, lock, "clean")
        .into_iter()
        .filter(|p| p.extension().is_some_and(|e| e == "csv"))
        .collect()
}

/// Reads a cleaned trial (canonical CSV).
pub fn read_clean_trial(ctx: &Context, path: &Path) -> Result<Trial> {
    let mut trial = crate::data::canonical::read_csv(path, ctx.settings.fps, ctx.settings.arena)?;
    trial.name = path.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
    Ok(trial)
}

impl Stage for Metrics {
    fn name(&self) -> &'static str {
        "metrics"
    }

    fn about(&self) -> &'static str {
        "histograms D, L, P, E, A, W of the Control, the reference and the control scores"
    }

    fn version(&self) -> u32 {
        1
    }

    fn upstream(&self) -> &'static [&'static str] {
        &["clean"]
    }

    fn plan(&self, ctx: &Context, lock: &Lock) -> Result<Vec<Unit>> {
        Ok(vec![Unit {
            id: "metrics".into(),
            inputs: clean_trials(ctx, lock),
            params: params(ctx.settings).into(),
        }])
    }

    fn run(&self, ctx: &Context, unit: &Unit, _lock: &Lock) -> Result<Vec<PathBuf>> {
        let s = ctx.settings;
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
                    let trial = read_clean_trial(ctx, p)?;
                    Ok(metrics::histograms(&trial, &s.metrics)?.with_name(trial.name.clone()))
                })
                .collect::<Result<Vec<_>>>()
        })?;
        // Calibration fits the training trials only; the held-out ones are kept for the
        // evaluate stage.
        let all_names: Vec<String> = sets.iter().map(|h| h.name.clone()).collect();
        let (train, held) = s.holdout.split(&all_names)?;
        let training: Vec<HistogramSet> = train.iter().map(|&i| sets[i].clone()).collect();
        let reference = Reference::from_sets(&training)?;
        let scores = metrics::score_controls(&training, s.leave_one_out)?;
        let names: Vec<String> = training.iter().map(|h| h.name.clone()).collect();
        let dir = ctx.stage_dir("metrics");
        let artefact = ReferenceArtefact {
            reference,
            metrics: s.metrics.clone(),
            arena: s.arena,
            fps: s.fps,
            trials: names.clone(),
            synthetic: s.control_is_synthetic(),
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
            let how = if s.leave_one_out { "leave-one-out" } else { "including itself" };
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
