//! The calibrate stage's settings (pipeline.toml `[calibrate]`): the methods, the runs, the
//! budget and batch shared by every method, the genome domain, checkpoints and re-evaluation,
//! with each method's settings in the optimisers' own types. [`CalibrateSettings::validate`]
//! checks them, once, besides CVT-MAP-Elites' and NSGA-III's, which arrive checked
//! ([`crate::validate::Valid`]).

use super::{CmaEsSettings, MapElitesSettings, Nsga3Settings};
use crate::validate::{at_least, positive, range, Checked, SettingsError, Valid};
use serde::{Deserialize, Serialize};

/// A calibration method (MODEL.md section 7).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum MethodName {
    /// CVT-MAP-Elites (quality diversity).
    #[serde(rename = "cvt-map-elites")]
    CvtMapElites,
    /// CMA-ES with IPOP restarts.
    #[serde(rename = "cma-es")]
    CmaEs,
    /// NSGA-III on the four similarity scores.
    #[serde(rename = "nsga3")]
    Nsga3,
    /// Uniform random search (the floor).
    #[serde(rename = "random")]
    Random,
}

impl MethodName {
    /// Every method, in the order of the report.
    pub const ALL: [MethodName; 4] =
        [MethodName::CvtMapElites, MethodName::CmaEs, MethodName::Nsga3, MethodName::Random];

    /// The name used in pipeline.toml, on the command line and in artefact paths.
    pub fn as_str(&self) -> &'static str {
        match self {
            MethodName::CvtMapElites => "cvt-map-elites",
            MethodName::CmaEs => "cma-es",
            MethodName::Nsga3 => "nsga3",
            MethodName::Random => "random",
        }
    }

    /// Parses a method name.
    pub fn parse(name: &str) -> Option<MethodName> {
        MethodName::ALL.into_iter().find(|m| m.as_str() == name)
    }
}

/// The command line's `--method` takes the same names ([`MethodName::as_str`]), parsed once by
/// clap (through this, in `crate::commands`), which lists them when a word is not one.
impl crate::choice::Choice for MethodName {
    const ALL: &'static [MethodName] = &MethodName::ALL;

    fn word(self) -> &'static str {
        self.as_str()
    }
}

impl std::fmt::Display for MethodName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The CVT of CVT-MAP-Elites: seeded k-means centroids of the feature space `[0, 1]^4`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CentroidSettings {
    /// Number of cells K.
    pub cells: usize,
    /// Uniform samples of the feature space for k-means (Lloyd).
    pub samples: usize,
    /// Seed of the samples.
    pub seed: u64,
}

/// Calibration settings (pipeline.toml `[calibrate]`), with each method's settings in the
/// optimiser library's own types.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrateSettings {
    /// Methods to run.
    pub methods: Vec<MethodName>,
    /// Runs per method (seeds 0 .. runs - 1).
    pub runs: u64,
    /// Evaluations per run.
    pub budget: usize,
    /// Genomes per batch.
    pub batch: usize,
    /// Genome domain `[lo, hi]` for every weight.
    pub domain: (f64, f64),
    /// Seconds between checkpoints.
    pub checkpoint_every_s: f64,
    /// Simulations k per evaluation, from k initial states, scored on their pooled histograms
    /// (1: the paper). The budget counts evaluations (genomes): a run simulates budget x k trials.
    pub simulations_per_eval: usize,
    /// Re-evaluation of the final candidates on fresh seeds.
    pub reevaluate: ReevaluateSettings,
    /// CVT-MAP-Elites, checked by its own [`crate::validate::Validate`].
    pub map_elites: Valid<MapElitesSettings>,
    /// Its centroids.
    pub centroids: CentroidSettings,
    /// CMA-ES (the start is uniform in the domain), checked by its own
    /// [`crate::validate::Validate`].
    pub cma_es: Valid<CmaEsSettings>,
    /// NSGA-III, checked by its own [`crate::validate::Validate`].
    pub nsga3: Valid<Nsga3Settings>,
}

/// Re-evaluation at the end of a calibration run (`[calibrate.reevaluate]`): the best genomes
/// re-simulated on fresh seeds, and the run's best chosen by that score.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ReevaluateSettings {
    /// Genomes of the final population re-evaluated, best first (with the run's best); for
    /// CVT-MAP-Elites every elite of the archive is.
    pub top: usize,
    /// Fresh evaluations per genome (each of `simulations_per_eval` simulations); 0 = off.
    pub repeats: usize,
}

impl ReevaluateSettings {
    /// Whether re-evaluation is on.
    pub fn enabled(&self) -> bool {
        self.repeats > 0
    }
}

impl CalibrateSettings {
    /// Checks every setting, with its key in `[calibrate]` (`budget`, `map_elites.centroids`,
    /// `cma_es.sigma0`...), CMA-ES's by its own `validate`; CVT-MAP-Elites' and NSGA-III's arrive
    /// checked ([`Valid`]), and only how they fit the run (`map_elites.initial_batch` within the
    /// budget) is checked here.
    pub fn validate(&self) -> Checked {
        if self.methods.is_empty() {
            return Err(SettingsError::new("methods", "expected at least one method"));
        }
        for (i, m) in self.methods.iter().enumerate() {
            if self.methods[..i].contains(m) {
                return Err(SettingsError::new(
                    format!("methods[{i}]"),
                    format!("method \"{m}\" is listed twice"),
                ));
            }
        }
        at_least("runs", usize::try_from(self.runs).unwrap_or(usize::MAX), 1)?;
        at_least("batch", self.batch, 1)?;
        at_least("budget", self.budget, 1)?;
        if self.budget < self.batch {
            return Err(SettingsError::new(
                "budget",
                format!(
                    "expected a budget of at least one batch ({}), found {}",
                    self.batch, self.budget
                ),
            ));
        }
        range("domain", self.domain.0, self.domain.1)?;
        positive("checkpoint_every_s", self.checkpoint_every_s)?;
        at_least("simulations_per_eval", self.simulations_per_eval, 1)?;
        at_least("reevaluate.top", self.reevaluate.top, 1)?;
        if self.map_elites.initial_batch > self.budget {
            return Err(SettingsError::new(
                "map_elites.initial_batch",
                format!(
                    "expected at most the budget ({}), found {}",
                    self.budget, self.map_elites.initial_batch
                ),
            ));
        }
        let CentroidSettings { cells, samples, .. } = self.centroids;
        at_least("map_elites.centroids", cells, 1)?;
        at_least("map_elites.kmeans_samples", samples, 1)?;
        if samples < cells {
            return Err(SettingsError::new(
                "map_elites.kmeans_samples",
                format!("expected at least as many samples as centroids ({cells})"),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::validate::{assert_spoils_name_their_keys, Spoil, Validate};

    #[test]
    fn validate_names_the_key_in_the_calibrate_table() {
        let good = crate::config::Settings::embedded("paper").unwrap().calibrate;
        let cases: [(Spoil<CalibrateSettings>, &str); 6] = [
            (|c| c.methods.clear(), "methods"),
            (|c| c.methods.push(MethodName::CmaEs), "methods[4]"),
            (|c| c.budget = c.batch - 1, "budget"),
            (|c| c.domain = (1.0, -1.0), "domain"),
            (
                |c| {
                    let elites = MapElitesSettings {
                        initial_batch: c.budget + 1,
                        ..c.map_elites.clone().into_inner()
                    };
                    c.map_elites = elites.check().unwrap();
                },
                "map_elites.initial_batch",
            ),
            (|c| c.centroids.samples = c.centroids.cells - 1, "map_elites.kmeans_samples"),
        ];
        assert_spoils_name_their_keys(&good, CalibrateSettings::validate, &cases);
    }

    #[test]
    fn method_settings_check_names_the_key_in_their_table() {
        let good = crate::config::Settings::embedded("paper").unwrap().calibrate;
        let elites: [(Spoil<MapElitesSettings>, &str); 2] = [
            (|m| m.initial_batch = 0, "initial_batch"),
            (|m| m.mutation = super::super::Mutation::Gaussian { sigma: 0.0, clip: true }, "sigma"),
        ];
        let check = |m: &MapElitesSettings| m.clone().check().map(drop);
        assert_spoils_name_their_keys(&good.map_elites.clone().into_inner(), check, &elites);
        let nsga3: [(Spoil<Nsga3Settings>, &str); 2] = [
            (|n| n.population = 3, "population"),
            (|n| n.mutation_probability = Some(1.5), "mutation_prob"),
        ];
        let check = |n: &Nsga3Settings| n.clone().check().map(drop);
        assert_spoils_name_their_keys(&good.nsga3.clone().into_inner(), check, &nsga3);
        let cma_es: [(Spoil<CmaEsSettings>, &str); 3] = [
            (|c| c.sigma0 = f64::INFINITY, "sigma0"),
            (|c| c.population = Some(1), "population"),
            (|c| c.population_increase = 0.5, "population_increase"),
        ];
        let check = |c: &CmaEsSettings| c.clone().check().map(drop);
        assert_spoils_name_their_keys(&good.cma_es.clone().into_inner(), check, &cma_es);
    }

    #[test]
    fn the_configuration_adds_the_table_and_the_origin_to_the_modules_errors() {
        for (set, key) in [
            ("calibrate.nsga3.divisions=0", "calibrate.nsga3.divisions"),
            ("metrics.bins.P.bins=0", "metrics.bins.P.bins"),
            ("clean.min_trial_frames=1", "clean.min_trial_frames"),
            ("stats.alpha=0.0", "stats.alpha"),
            ("slurm.mem=\"lots\"", "slurm.mem"),
        ] {
            let e = crate::config::Settings::load(None, None, &[set.to_string()]).unwrap_err();
            assert_eq!(e.key, key, "{set}: {e}");
            assert!(e.to_string().contains("--set"), "{set}: {e}");
        }
    }
}
