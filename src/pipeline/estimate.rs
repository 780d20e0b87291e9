//! Estimated durations of the work a dry run lists, so that a long but feasible job says how
//! long it will take before it starts (`shoal run --dry-run`).
//!
//! The simulation-bound stages (synth, calibrate, evaluate) cost agent steps: simulated frames
//! times agents. Their rate is measured on the spot by a short benchmark of the evaluation path
//! ([`measure_rate`], the same code as `shoal bench`), so the estimate fits the machine, the
//! `--jobs` and the settings in use. The other stages read and write files in seconds and are
//! not estimated.

use super::StageId;
use crate::config::Settings;
use crate::error::Result;
use crate::pipeline::UnitId;

/// Genomes the quick benchmark evaluates per thread.
const BENCH_EVALS_PER_JOB: usize = 2;
/// Frames of the quick benchmark's simulations: long enough to amortise the set-up.
const BENCH_FRAMES: usize = 400;

/// Agent steps per second of the evaluation path (simulate and score), measured by a short
/// benchmark (a fraction of a second) on the current rayon pool.
pub fn measure_rate(settings: &Settings) -> Result<f64> {
    let evals = BENCH_EVALS_PER_JOB * rayon::current_num_threads().max(1);
    let frames = BENCH_FRAMES.min(settings.sim.frames.max(3));
    let report = crate::bench::bench(&settings.sim, &settings.metrics, evals, frames, None)?;
    Ok(report.agent_steps_per_second)
}

/// Agent steps of the listed unit (an id such as `calibrate/cma-es/run-3`) or of a whole stage
/// (`calibrate`, when a dry run lists only the stage because its upstream will re-run first);
/// `None` for the stages that are not simulation-bound.
pub fn agent_steps(settings: &Settings, id: &UnitId) -> Option<f64> {
    let stage = id.stage;
    let whole_stage = *id == UnitId::whole(id.stage);
    let units = |per_method_runs: bool| -> f64 {
        if !whole_stage {
            return 1.0;
        }
        if per_method_runs {
            (settings.calibrate.methods.len() as u64 * settings.calibrate.runs) as f64
        } else {
            1.0
        }
    };
    let sim_steps = settings.sim.agents as f64 * settings.sim.frames.saturating_sub(1) as f64;
    match stage {
        StageId::Synth => Some(
            settings.synth.trials as f64
                * settings.synth.agents as f64
                * settings.synth.frames.saturating_sub(1) as f64,
        ),
        StageId::Calibrate => Some(units(true) * settings.calibrate.budget as f64 * sim_steps),
        StageId::Evaluate => Some(units(true) * settings.evaluate.repeats as f64 * sim_steps),
        _ => None,
    }
}

/// Estimated seconds per stage for the ids a dry run lists, in their order, at `rate` agent
/// steps per second; stages without an estimate are left out.
pub fn stage_seconds(settings: &Settings, ids: &[UnitId], rate: f64) -> Vec<(StageId, f64)> {
    let mut out: Vec<(StageId, f64)> = Vec::new();
    for id in ids {
        let Some(steps) = agent_steps(settings, id) else { continue };
        let stage = id.stage;
        let seconds = steps / rate.max(f64::MIN_POSITIVE);
        match out.iter_mut().find(|(s, _)| *s == stage) {
            Some((_, total)) => *total += seconds,
            None => out.push((stage, seconds)),
        }
    }
    out
}

/// A duration for people: `45 s`, `12 min`, `3.5 h`, `2.1 days`.
pub fn human_duration(seconds: f64) -> String {
    if seconds < 90.0 {
        format!("{:.0} s", seconds.max(0.0).ceil())
    } else if seconds < 5400.0 {
        format!("{:.0} min", seconds / 60.0)
    } else if seconds < 172_800.0 {
        format!("{:.1} h", seconds / 3600.0)
    } else {
        format!("{:.1} days", seconds / 86_400.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calibration_steps_scale_with_budget_frames_and_units() {
        let s = Settings::embedded("paper").unwrap();
        let id = |text: &str| text.parse::<UnitId>().unwrap();
        let one = agent_steps(&s, &id("calibrate/cma-es/run-0")).unwrap();
        assert_eq!(one, 60000.0 * 5.0 * 26999.0);
        let all = agent_steps(&s, &id("calibrate")).unwrap();
        assert_eq!(all, one * 4.0 * 10.0);
        assert_eq!(agent_steps(&s, &id("metrics")), None);
        let ids = [id("calibrate/cma-es/run-0"), id("calibrate/random/run-1")];
        assert_eq!(stage_seconds(&s, &ids, one), vec![(StageId::Calibrate, 2.0)]);
    }

    #[test]
    fn durations_read_naturally() {
        assert_eq!(human_duration(12.2), "13 s");
        assert_eq!(human_duration(600.0), "10 min");
        assert_eq!(human_duration(7200.0), "2.0 h");
        assert_eq!(human_duration(3.0 * 86_400.0), "3.0 days");
    }
}
