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
