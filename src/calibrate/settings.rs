//! The calibrate stage's settings (pipeline.toml `[calibrate]`): the methods, the runs, the
//! budget and batch shared by every method, the genome domain, checkpoints and re-evaluation,
//! with each method's settings as its [`Method`](super::Method) checked them
//! ([`MethodSettings`]). [`CalibrateSettings::validate`] checks the run's own, once.

use super::methods::{MethodName, MethodSettings};
use crate::validate::{at_least, positive, range, Checked, SettingsError};
use serde::{Deserialize, Serialize};

/// The command line's `--method` takes the same names ([`MethodName::as_str`]), parsed once by
/// clap (through this, in `crate::commands`), which lists them when a word is not one.
impl crate::choice::Choice for MethodName {
    const ALL: &'static [MethodName] = &MethodName::BUILTIN;

    fn word(self) -> &'static str {
        self.as_str()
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

/// Calibration settings (pipeline.toml `[calibrate]`), with each registered method's settings.
/// Serialised as one object: the run's keys and each method's (its
/// [`MethodSettings::fingerprint`]: `map_elites`, `centroids`, `cma_es`, `nsga3`).
#[derive(Debug, Clone, PartialEq)]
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
    /// The settings of every registered method (listed in `methods` or not), in the order of
    /// the registry.
    pub method_settings: Vec<(MethodName, MethodSettings)>,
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

impl Serialize for CalibrateSettings {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = serializer.serialize_map(None)?;
        map.serialize_entry("methods", &self.methods)?;
        map.serialize_entry("runs", &self.runs)?;
        map.serialize_entry("budget", &self.budget)?;
        map.serialize_entry("batch", &self.batch)?;
        map.serialize_entry("domain", &self.domain)?;
        map.serialize_entry("checkpoint_every_s", &self.checkpoint_every_s)?;
        map.serialize_entry("simulations_per_eval", &self.simulations_per_eval)?;
        map.serialize_entry("reevaluate", &self.reevaluate)?;
        for (_, settings) in &self.method_settings {
            for (key, value) in settings.fingerprint() {
                map.serialize_entry(key, value)?;
            }
        }
        map.end()
    }
}

impl CalibrateSettings {
    /// The settings of `method`, when it was registered before these settings were checked.
    pub fn settings_of(&self, method: MethodName) -> Option<&MethodSettings> {
        self.method_settings.iter().find(|(m, _)| *m == method).map(|(_, s)| s)
    }

    /// The settings of `method` as their own type `T` (e.g.
    /// [`CvtMapElitesSettings`](super::CvtMapElitesSettings) for CVT-MAP-Elites).
    pub fn settings_as<T: std::any::Any>(&self, method: MethodName) -> Option<&T> {
        self.settings_of(method)?.get()
    }

    /// Checks the run's own settings, with their key in `[calibrate]` (`budget`,
    /// `reevaluate.top`...); each method's arrive checked by its [`Method`](super::Method),
    /// which checks how they fit the run after these ([`Method::validate_run`](super::Method)).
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
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::methods::{CmaEsMethodSettings, CvtMapElitesSettings, Nsga3MethodSettings};
    use super::super::{CmaEsSettings, MapElitesSettings, Nsga3Settings};
    use super::*;
    use crate::validate::{assert_spoils_name_their_keys, Spoil, Validate};

    #[test]
    fn validate_names_the_key_in_the_calibrate_table() {
        let good = crate::config::Settings::embedded("paper").unwrap().calibrate;
        let cases: [(Spoil<CalibrateSettings>, &str); 4] = [
            (|c| c.methods.clear(), "methods"),
            (|c| c.methods.push(MethodName::CMA_ES), "methods[4]"),
            (|c| c.budget = c.batch - 1, "budget"),
            (|c| c.domain = (1.0, -1.0), "domain"),
        ];
        assert_spoils_name_their_keys(&good, CalibrateSettings::validate, &cases);
        // How CVT-MAP-Elites' settings fit the run (its `validate_run`), keys in `[calibrate]`.
        let cvt = good.settings_as::<CvtMapElitesSettings>(MethodName::CVT_MAP_ELITES).unwrap();
        let cases: [(Spoil<CvtMapElitesSettings>, &str); 2] = [
            (
                |c| {
                    let elites = MapElitesSettings {
                        initial_batch: 1_000_000_000,
                        ..c.map_elites.clone().into_inner()
                    };
                    c.map_elites = elites.check().unwrap();
                },
                "map_elites.initial_batch",
            ),
            (|c| c.centroids.samples = c.centroids.cells - 1, "map_elites.kmeans_samples"),
        ];
        assert_eq!(good.budget, 60_000);
        assert_spoils_name_their_keys(cvt, |c| c.validate(60_000), &cases);
    }

    #[test]
    fn method_settings_check_names_the_key_in_their_table() {
        let good = crate::config::Settings::embedded("paper").unwrap().calibrate;
        let cvt = good.settings_as::<CvtMapElitesSettings>(MethodName::CVT_MAP_ELITES).unwrap();
        let elites: [(Spoil<MapElitesSettings>, &str); 2] = [
            (|m| m.initial_batch = 0, "initial_batch"),
            (|m| m.mutation = super::super::Mutation::Gaussian { sigma: 0.0, clip: true }, "sigma"),
        ];
        let check = |m: &MapElitesSettings| m.clone().check().map(drop);
        assert_spoils_name_their_keys(&cvt.map_elites.clone().into_inner(), check, &elites);
        let nsga3: [(Spoil<Nsga3Settings>, &str); 2] = [
            (|n| n.population = 3, "population"),
            (|n| n.mutation_probability = Some(1.5), "mutation_prob"),
        ];
        let check = |n: &Nsga3Settings| n.clone().check().map(drop);
        let ns = good.settings_as::<Nsga3MethodSettings>(MethodName::NSGA3).unwrap();
        assert_spoils_name_their_keys(&ns.nsga3.clone().into_inner(), check, &nsga3);
        let cma_es: [(Spoil<CmaEsSettings>, &str); 3] = [
            (|c| c.sigma0 = f64::INFINITY, "sigma0"),
            (|c| c.population = Some(1), "population"),
            (|c| c.population_increase = 0.5, "population_increase"),
        ];
        let check = |c: &CmaEsSettings| c.clone().check().map(drop);
        let cm = good.settings_as::<CmaEsMethodSettings>(MethodName::CMA_ES).unwrap();
        assert_spoils_name_their_keys(&cm.cma_es.clone().into_inner(), check, &cma_es);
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
