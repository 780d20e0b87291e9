//! NSGA-III (`nsga3`, `[calibrate.nsga3]`): the emitter of [`crate::calibrate::Nsga3`] on the
//! problem's features as objectives.

use super::{parse_table, Job, MemoryEstimate, Method, MethodSettings, RunShape};
use crate::calibrate::{Nsga3, Nsga3Settings, RunResult};
use crate::validate::{SettingsError, Valid, Validate};
use serde::{Deserialize, Serialize};

/// The method.
pub struct Nsga3Method;

/// `[calibrate.nsga3]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawNsga3 {
    population: i64,
    divisions: i64,
    crossover_prob: f64,
    crossover_eta: f64,
    mutation_eta: f64,
    mutation_prob: f64,
}

/// The checked settings of NSGA-III.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Nsga3MethodSettings {
    /// The emitter's.
    pub nsga3: Valid<Nsga3Settings>,
}

impl Method for Nsga3Method {
    fn name(&self) -> &'static str {
        "nsga3"
    }

    fn table(&self) -> Option<&'static str> {
        Some("nsga3")
    }

    fn check(
        &self,
        table: Option<&toml::Value>,
        run: &RunShape<'_>,
    ) -> Result<MethodSettings, SettingsError> {
        let ns: RawNsga3 = parse_table("nsga3", table)?;
        let nsga3 = Nsga3Settings {
            population: (run.whole)("nsga3.population", ns.population)?,
            divisions: (run.whole)("nsga3.divisions", ns.divisions)?,
            crossover_probability: ns.crossover_prob,
            eta_crossover: ns.crossover_eta,
            eta_mutation: ns.mutation_eta,
            mutation_probability: match ns.mutation_prob {
                0.0 => None,
                p => Some(p),
            },
        }
        .check()
        .map_err(|e| e.within("nsga3"))?;
        Ok(MethodSettings::new(Nsga3MethodSettings { nsga3 }))
    }

    fn memory(
        &self,
        settings: &MethodSettings,
        _genome_len: usize,
        listed: bool,
    ) -> Option<MemoryEstimate> {
        let s = settings.get::<Nsga3MethodSettings>().filter(|_| listed)?;
        // Das-Dennis points on the 4-objective simplex: C(divisions + 3, 3), each kept with its
        // niche counts and distances to the population.
        let d = s.nsga3.divisions as u64;
        let points = (d + 3) * (d + 2) * (d + 1) / 6;
        let pop = s.nsga3.population as u64;
        Some(MemoryEstimate {
            key: "calibrate.nsga3.divisions",
            bytes: points * (4 * 8 + 2 * pop * 8),
            what: format!("NSGA-III with {points} reference points"),
            after_batch: false,
        })
    }

    fn run(&self, settings: &MethodSettings, job: Job<'_>) -> crate::Result<RunResult> {
        let s: &Nsga3MethodSettings = settings.expect(self.name())?;
        let domain = job.bounds()?;
        let objectives = job.problem.n_features();
        job.run("nsga3", || Nsga3::new(s.nsga3.clone(), domain, objectives), || Ok(None))
    }
}
