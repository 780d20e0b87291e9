//! The stages of the pipeline, one file each, in order:
//!
//! `synth -> clean -> metrics -> calibrate -> evaluate -> mixed -> stats -> figures -> report`
//! (`synth` only for the synthetic Control, `mixed` only with `mixed.robots > 0`).

pub mod calibrate;
pub mod clean;
pub mod evaluate;
pub mod figures;
pub mod metrics;
pub mod mixed;
pub mod report;
pub mod stats;
pub mod synth;

use super::Stage;

/// Which stage: the typed name every stage, unit id and artefact path uses. The text
/// ([`StageId::as_str`]) is the subcommand, the folder under `derived/` and the stage's name in
/// the lock and in messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum StageId {
    /// The synthetic Control.
    Synth,
    /// Reading and cleaning the Control.
    Clean,
    /// The Control's histograms, scores and reference.
    Metrics,
    /// The calibration runs.
    Calibrate,
    /// The bests on fresh seeds.
    Evaluate,
    /// Robots among recorded fish.
    Mixed,
    /// The statistics.
    Stats,
    /// The figures.
    Figures,
    /// The report.
    Report,
}

impl StageId {
    /// Every stage, in pipeline order.
    pub const ALL: [StageId; 9] = [
        StageId::Synth,
        StageId::Clean,
        StageId::Metrics,
        StageId::Calibrate,
        StageId::Evaluate,
        StageId::Mixed,
        StageId::Stats,
        StageId::Figures,
        StageId::Report,
    ];

    /// The name: the subcommand, the folder under `derived/`, the stage in the lock.
    pub const fn as_str(self) -> &'static str {
        match self {
            StageId::Synth => "synth",
            StageId::Clean => "clean",
            StageId::Metrics => "metrics",
            StageId::Calibrate => "calibrate",
            StageId::Evaluate => "evaluate",
            StageId::Mixed => "mixed",
            StageId::Stats => "stats",
            StageId::Figures => "figures",
            StageId::Report => "report",
        }
    }

    /// The stage named `name`.
    pub fn parse(name: &str) -> Option<StageId> {
        StageId::ALL.into_iter().find(|s| s.as_str() == name)
    }
}

impl std::fmt::Display for StageId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // `pad`, so that widths and alignment apply (`{:<18}`).
        f.pad(self.as_str())
    }
}

/// Every stage, in pipeline order.
pub fn all() -> Vec<&'static dyn Stage> {
    vec![
        &synth::Synth,
        &clean::Clean,
        &metrics::Metrics,
        &calibrate::Calibrate,
        &evaluate::Evaluate,
        &mixed::Mixed,
        &stats::Stats,
        &figures::Figures,
        &report::Report,
    ]
}

/// The stage named `name`.
pub fn by_name(name: &str) -> Option<&'static dyn Stage> {
    all().into_iter().find(|s| s.name() == name)
}

/// The stage `id`.
pub fn by_id(id: StageId) -> &'static dyn Stage {
    match all().into_iter().find(|s| s.id() == id) {
        Some(stage) => stage,
        None => unreachable!("every StageId has its stage in `all`"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_stage_has_its_id_in_pipeline_order() {
        let ids: Vec<StageId> = all().iter().map(|s| s.id()).collect();
        assert_eq!(ids, StageId::ALL);
        for id in StageId::ALL {
            assert_eq!(StageId::parse(id.as_str()), Some(id));
            assert_eq!(by_id(id).name(), id.as_str());
        }
    }
}
