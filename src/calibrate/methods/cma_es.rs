//! CMA-ES with IPOP restarts (`cma-es`, `[calibrate.cma_es]`): the emitter of
//! [`crate::calibrate::CmaEs`], started uniformly in the genome domain.

use super::{parse_table, Job, MemoryEstimate, Method, MethodSettings, RunShape};
use crate::calibrate::{Bounds, CmaEs, CmaEsSettings, RunResult, Start};
use crate::validate::{SettingsError, Valid, Validate};
use serde::{Deserialize, Serialize};

/// The method.
pub struct CmaEsMethod;

/// `[calibrate.cma_es]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCmaEs {
    population: i64,
    sigma0: f64,
    ipop: bool,
    bounded: bool,
}

/// The checked settings of CMA-ES.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CmaEsMethodSettings {
    /// The emitter's.
    pub cma_es: Valid<CmaEsSettings>,
}

impl Method for CmaEsMethod {
    fn name(&self) -> &'static str {
        "cma-es"
    }

    fn table(&self) -> Option<&'static str> {
        Some("cma_es")
    }

    fn check(
        &self,
        table: Option<&toml::Value>,
        run: &RunShape<'_>,
    ) -> Result<MethodSettings, SettingsError> {
        let cm: RawCmaEs = parse_table("cma_es", table)?;
        let mut cma_es = CmaEsSettings::new(Start::Uniform, cm.sigma0);
        cma_es.population = Some((run.whole)("cma_es.population", cm.population)?);
        cma_es.reflect_into_domain = cm.bounded;
        if !cm.ipop {
            cma_es.max_restarts = Some(0);
        }
        // The domain places CMA-ES's uniform start. A range that is not one is left for
        // `CalibrateSettings::validate` to name (`calibrate.domain`).
        let (lo, hi) = run.domain;
        if lo.is_finite() && hi.is_finite() && lo < hi {
            let domain = Bounds::uniform(run.genome_len, lo, hi)
                .map_err(|e| SettingsError::new("domain", e.to_string()))?;
            cma_es.domain = Some(domain);
        }
        let cma_es = cma_es.check().map_err(|e| e.within("cma_es"))?;
        Ok(MethodSettings::new(CmaEsMethodSettings { cma_es }))
    }

    fn memory(
        &self,
        _settings: &MethodSettings,
        genome_len: usize,
        listed: bool,
    ) -> Option<MemoryEstimate> {
        // The covariance, its eigenvectors and a work matrix: 3 n^2 f64.
        let n = genome_len as u64;
        listed.then(|| MemoryEstimate {
            key: "sim.hidden",
            bytes: 3 * n * n * 8,
            what: format!("CMA-ES on a genome of {genome_len} weights (3 matrices of n^2)"),
            after_batch: false,
        })
    }

    fn run(&self, settings: &MethodSettings, job: Job<'_>) -> crate::Result<RunResult> {
        let s: &CmaEsMethodSettings = settings.expect(self.name())?;
        let dimension = job.problem.dimension();
        job.run("cma_es", || CmaEs::new(s.cma_es.clone(), dimension), || Ok(None))
    }
}
