//! The commands of the `shoal` binary, as library functions: the binary only parses arguments
//! and calls these. One file per group of subcommands.

mod inputs;
mod pipeline_cmds;
mod robots;
mod tools;
mod values;

pub use inputs::{ImportOptions, TrialInput};
pub use pipeline_cmds::{calibrate, run_pipeline, status};
pub use robots::{export_controller, mixed_groups, ExportOptions, MixedOptions};
pub use tools::{
    batch_report, bench, compare, import, metrics_of_files, score_files, simulate, BatchOptions,
    BenchComponent, BenchOptions, BenchSelection, SimulateOptions,
};

/// The options shared by every command (kept at this path; the pipeline defines them, so that
/// [`crate::slurm`] can pass them to its jobs).
pub use crate::pipeline::Global;
