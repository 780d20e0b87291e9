//! The options shared by every command of the binary (`--config`, `--profile`, `--set`, `--jobs`,
//! `-q` / `-v`): how to load the configuration and the context the stages run in. Here, below
//! [`crate::slurm`] (which passes them to its jobs) and [`crate::commands`].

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
