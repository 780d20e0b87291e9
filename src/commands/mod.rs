//! The commands of the `shoal` binary, as library functions: the binary only parses arguments
//! and calls these. One file per group of subcommands.

mod inputs;
mod pipeline_cmds;
mod robots;
mod tools;

pub use inputs::{ImportOptions, TrialInput};
pub use pipeline_cmds::{calibrate, run_pipeline, status};
pub use robots::{export_controller, mixed_groups, ExportOptions, MixedOptions};
pub use tools::{
    batch_report, bench, compare, import, metrics_of_files, score_files, simulate, BatchOptions,
    BenchComponent, BenchOptions, BenchSelection, SimulateOptions,
};

use crate::config::Settings;
use crate::pipeline::{Context, Verbosity};
use crate::Result;
use std::path::PathBuf;

/// Options shared by every command.
#[derive(Debug, Clone)]
pub struct Global {
    /// `--config`.
    pub config: Option<PathBuf>,
    /// `--profile`.
    pub profile: Option<String>,
    /// `--set` overrides.
    pub overrides: Vec<String>,
    /// `--jobs` (0 = all cores).
    pub jobs: usize,
    /// `-q` / `-v`.
    pub verbosity: Verbosity,
    /// `shoal calibrate --stop-after-batches`.
    pub stop_after_batches: Option<u64>,
}

impl Global {
    /// Loads and validates the configuration once.
    pub fn settings(&self) -> Result<Settings> {
        let settings =
            Settings::load(self.config.as_deref(), self.profile.as_deref(), &self.overrides)?;
        if settings.config_file.is_none() && self.verbosity >= Verbosity::Verbose {
            eprintln!("no ./pipeline.toml: using the embedded default configuration");
        }
        Ok(settings)
    }

    /// The context the stages receive.
    pub fn context<'a>(&self, settings: &'a Settings) -> Context<'a> {
        let mut ctx = Context::new(settings, self.jobs, self.verbosity);
        ctx.stop_after_batches = self.stop_after_batches;
        ctx
    }
}
