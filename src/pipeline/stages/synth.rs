//! Stage `synth`: generates the synthetic Control (docs/model.md section 9) into `raw/synthetic/`, in
//! a tracker's raw format, so that the default pipeline goes through the clean stage like real
//! data.

use super::StageId;
use crate::config::Settings;
use crate::data::synth;
use crate::data::synth::SynthSettings;
use crate::data::Arena;
use crate::error::{Error, Result};
use crate::pipeline::lock::Lock;
use crate::pipeline::{Context, Project, StageDef, Unit, UnitId};
use serde::Serialize;
use std::path::PathBuf;

/// The synth stage.
pub struct Synth;

/// Folder of synthetic trial `index` under the output directory.
pub fn trial_dir_name(index: usize) -> String {
    format!("trial-{index:02}")
}

/// What the synth stage reads.
#[derive(Serialize)]
pub struct SynthInputs<'s> {
    synth: &'s SynthSettings,
    synth_out_dir: &'s PathBuf,
    arena: &'s Arena,
    fps: &'s f64,
}

impl StageDef for Synth {
    type Inputs<'s> = SynthInputs<'s>;

    fn id(&self) -> StageId {
        StageId::Synth
    }

    fn about(&self) -> &'static str {
        "generate the synthetic Control (reference fish model) as raw tracker files"
    }

    fn version(&self) -> u32 {
        1
    }

    fn upstream(&self) -> &'static [StageId] {
        &[]
    }

    fn enabled(&self, settings: &Settings) -> bool {
        settings.control_is_synthetic()
    }

    fn units(&self, _ctx: &Context, _lock: &Lock) -> Result<Vec<(UnitId, Vec<PathBuf>)>> {
        Ok(vec![(UnitId::whole(StageId::Synth), Vec::new())])
    }

    fn inputs<'s>(&self, s: &'s Settings, _id: &UnitId) -> Result<SynthInputs<'s>> {
        Ok(SynthInputs {
            synth: &s.synth,
            synth_out_dir: &s.synth_out_dir,
            arena: &s.arena,
            fps: &s.fps,
        })
    }

    fn run(
        &self,
        ctx: &Project,
        s: &SynthInputs<'_>,
        _unit: &Unit,
        _lock: &Lock,
    ) -> Result<Vec<PathBuf>> {
        let (arena, fps) = (*s.arena, *s.fps);
        let out_dir = ctx.root.join(s.synth_out_dir);
        std::fs::create_dir_all(&out_dir).map_err(|e| Error::io(&out_dir, e))?;
        // Trials of an earlier, larger configuration would otherwise be picked up by the globs.
        let keep: Vec<String> = (0..s.synth.trials).map(trial_dir_name).collect();
        for entry in std::fs::read_dir(&out_dir).map_err(|e| Error::io(&out_dir, e))?.flatten() {
            let name = entry.file_name().to_string_lossy().to_string();
            if name.starts_with("trial-") && !keep.contains(&name) {
                std::fs::remove_dir_all(entry.path()).map_err(|e| Error::io(entry.path(), e))?;
            }
        }
        let outputs: Vec<Vec<PathBuf>> = crate::parallel::install(ctx.jobs, || {
            use rayon::prelude::*;
            (0..s.synth.trials)
                .into_par_iter()
                .map(|i| {
                    let trial = synth::simulate_fish(s.synth, arena, fps, i);
                    let dir = out_dir.join(trial_dir_name(i));
                    synth::write_raw(&trial, &dir, s.synth, i)?;
                    Ok(vec![dir.join("trajectories.csv"), dir.join("attributes.json")])
                })
                .collect::<Result<Vec<_>>>()
        })?;
        if ctx.shows_progress() {
            eprintln!(
                "synth: {} SYNTHETIC control trials ({} agents, {} frames) written to {}",
                s.synth.trials,
                s.synth.agents,
                s.synth.frames,
                out_dir.display()
            );
        }
        Ok(outputs.into_iter().flatten().collect())
    }
}
