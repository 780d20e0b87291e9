//! Random search (`random`, no table): the emitter of [`crate::calibrate::RandomSearch`], one
//! batch of uniform genomes after another.

use super::{Job, Method, MethodSettings, RunShape};
use crate::calibrate::{RandomSearch, RunResult};
use crate::validate::SettingsError;
use serde::Serialize;

/// The method.
pub struct RandomMethod;

/// Random search has no settings of its own (the run's batch and domain).
#[derive(Debug, Clone, PartialEq, Serialize)]
struct NoSettings {}

impl Method for RandomMethod {
    fn name(&self) -> &'static str {
        "random"
    }

    fn check(
        &self,
        _: Option<&toml::Value>,
        _: &RunShape<'_>,
    ) -> Result<MethodSettings, SettingsError> {
        Ok(MethodSettings::new(NoSettings {}))
    }

    fn run(&self, _: &MethodSettings, job: Job<'_>) -> crate::Result<RunResult> {
        let domain = job.bounds()?;
        let batch = job.batch;
        job.run("random_search", || RandomSearch::new(domain, batch), || Ok(None))
    }
}
