//! The pipeline: stages, their fingerprints, the content-addressed cache under `derived/`
//! (`derived/shoal.lock`), atomic writes, status and dry runs.
//!
//! This is the only module that touches the cache; the stages in [`stages`] call the library's
//! data, metrics, simulation, calibration, statistics, figure and report modules.

pub mod artefacts;
pub mod estimate;
mod global;
pub mod lease;
pub mod lock;
pub mod stage;
pub mod stages;
pub mod unit_id;

pub use global::Global;
pub use stage::{
    run, status, Context, Params, Project, RunKey, RunOptions, RunSummary, Stage, StageDef,
    StageId, Unit, UnitFilter, UnitState, Verbosity,
};
pub use unit_id::UnitId;

/// The tables of the artefacts, kept at their former path ([`crate::table`] is below the
/// report, which writes tables too).
pub use crate::table;
