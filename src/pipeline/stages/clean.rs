//! Stage `clean`: reads every Control source and turns it into complete trials in metres
//! (docs/model.md section 6), one canonical CSV and one Parquet file per trial, plus
//! `derived/clean/report.json` of what was changed.

use super::StageId;
use crate::atomic::{write_atomic_with, write_json};
use crate::config::ControlSource;
use crate::config::Settings;
use crate::data::clean::CleanSettings;
use crate::data::Arena;
use crate::data::{clean, import};
use crate::error::{Error, Result};
use crate::pipeline::lock::Lock;
use crate::pipeline::table::trial_table;
use crate::pipeline::{Context, Project, StageDef, Unit, UnitId};
use serde::Serialize;
use std::path::PathBuf;

/// The clean stage.
pub struct Clean;

/// The settings the clean stage reads.
#[derive(Serialize)]
pub struct CleanInputs<'s> {
    arena: &'s Arena,
    fps: &'s f64,
    control_sources: &'s [ControlSource],
    clean: &'s CleanSettings,
}

impl StageDef for Clean {
    type Inputs<'s> = CleanInputs<'s>;

    fn id(&self) -> StageId {
        StageId::Clean
    }

    fn about(&self) -> &'static str {
        "convert, resample, filter, fill and clip the Control trials (canonical CSV + Parquet)"
    }

    fn version(&self) -> u32 {
        1
    }

    fn upstream(&self) -> &'static [StageId] {
        &[StageId::Synth]
    }

    fn units(&self, ctx: &Context, _lock: &Lock) -> Result<Vec<(UnitId, Vec<PathBuf>)>> {
        let inputs = crate::pipeline::artefacts::source_inputs(
            ctx,
            &ctx.settings.control,
            "Control source",
        )?;
        Ok(vec![(UnitId::whole(StageId::Clean), inputs)])
    }

    fn inputs<'s>(&self, s: &'s Settings, _id: &UnitId) -> Result<CleanInputs<'s>> {
        Ok(CleanInputs {
            arena: &s.arena,
            fps: &s.fps,
            control_sources: &s.control,
            clean: &s.clean,
        })
    }

    fn run(
        &self,
        ctx: &Project,
        s: &CleanInputs<'_>,
        _unit: &Unit,
        _lock: &Lock,
    ) -> Result<Vec<PathBuf>> {
        let (arena, fps) = (*s.arena, *s.fps);
        let dir = ctx.stage_dir(StageId::Clean);
        if dir.exists() {
            std::fs::remove_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        }
        let mut outputs = Vec::new();
        let mut report = clean::CleanReport::default();
        let mut kept = 0usize;
        for source in s.control_sources {
            let spec = source.resolve(&ctx.root)?;
            for (raw, source_fps) in import::load_source(&spec, arena, fps)? {
                let outcome = clean::clean_trial(&raw, source_fps, fps, s.clean)?;
                for trial in &outcome.trials {
                    let csv = dir.join(format!("{}.csv", trial.name));
                    write_atomic_with(&csv, |w| crate::data::canonical::write_csv(trial, w))?;
                    let parquet = dir.join(format!("{}.parquet", trial.name));
                    trial_table(trial).write_parquet(&parquet)?;
                    outputs.push(csv);
                    outputs.push(parquet);
                    kept += 1;
                }
                report.extend(outcome.report);
            }
        }
        if kept == 0 {
            return Err(Error::Data(crate::DataError::file(
                &dir,
                format!(
                    "no Control trial survived cleaning: every part was rejected as at most \
                     clean.min_trial_frames = {} frames long, or cut off by gaps longer than \
                     clean.max_gap = {} frames. What cleaning found:\n{}",
                    s.clean.min_trial_frames,
                    s.clean.max_gap,
                    report.summary().trim_end()
                ),
            )));
        }
        let report_path = dir.join("report.json");
        write_json(&report_path, &report)?;
        outputs.push(report_path);
        if ctx.shows_progress() {
            // The summary of what cleaning changed is the stage's result: stdout.
            println!("{}", report.summary());
            let synthetic = if s.control_sources.iter().any(|c| c.spec.synthetic) {
                " (SYNTHETIC Control)"
            } else {
                ""
            };
            eprintln!("clean: {kept} trials{synthetic} written to {}", dir.display());
        }
        Ok(outputs)
    }
}
