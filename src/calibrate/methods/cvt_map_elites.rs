//! CVT-MAP-Elites (`cvt-map-elites`, `[calibrate.map_elites]`): the emitter of
//! [`crate::calibrate::MapElites`] on an archive of seeded k-means centroids.

use super::{parse_table, Job, MemoryEstimate, Method, MethodSettings, RunShape};
use crate::calibrate::{
    CentroidSettings, CvtArchive, MapElites, MapElitesSettings, Mutation, RunResult,
};
use crate::validate::{at_least, Checked, SettingsError, Valid, Validate};
use serde::{Deserialize, Serialize};

/// The method.
pub struct CvtMapElites;

/// `[calibrate.map_elites]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMapElites {
    initial_batch: i64,
    centroids: i64,
    kmeans_samples: i64,
    kmeans_seed: i64,
    operator: String,
    eta: f64,
    mutation_prob: f64,
    sigma: f64,
    sigma_iso: f64,
    sigma_line: f64,
}

/// The checked settings of CVT-MAP-Elites: the emitter's and its centroids'.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CvtMapElitesSettings {
    /// The emitter's (its batch is the run's).
    pub map_elites: Valid<MapElitesSettings>,
    /// Its centroids.
    pub centroids: CentroidSettings,
}

impl CvtMapElitesSettings {
    /// The rules across the run and the centroids, keys in `[calibrate]`: the initial batch
    /// within the budget, at least one centroid and as many k-means samples.
    pub fn validate(&self, budget: usize) -> Checked {
        if self.map_elites.initial_batch > budget {
            return Err(SettingsError::new(
                "map_elites.initial_batch",
                format!(
                    "expected at most the budget ({budget}), found {}",
                    self.map_elites.initial_batch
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

impl Method for CvtMapElites {
    fn name(&self) -> &'static str {
        "cvt-map-elites"
    }

    fn table(&self) -> Option<&'static str> {
        Some("map_elites")
    }

    fn check(
        &self,
        table: Option<&toml::Value>,
        run: &RunShape<'_>,
    ) -> Result<MethodSettings, SettingsError> {
        let me: RawMapElites = parse_table("map_elites", table)?;
        let allowed = ["polynomial", "gaussian", "iso-line-dd"];
        let mutation = match me.operator.as_str() {
            "polynomial" => Mutation::Polynomial { eta: me.eta, probability: me.mutation_prob },
            // The genome domain bounds the weights, so Gaussian offspring are clamped into it.
            "gaussian" => Mutation::Gaussian { sigma: me.sigma, clip: true },
            "iso-line-dd" => {
                Mutation::IsoLineDd { sigma_iso: me.sigma_iso, sigma_line: me.sigma_line }
            }
            v => {
                return Err(SettingsError::new(
                    "map_elites.operator",
                    format!("expected one of {allowed:?}, found \"{v}\""),
                ))
            }
        };
        let settings = CvtMapElitesSettings {
            map_elites: MapElitesSettings {
                initial_batch: (run.whole)("map_elites.initial_batch", me.initial_batch)?,
                batch: run.batch,
                mutation,
            }
            .check()
            .map_err(|e| e.within("map_elites"))?,
            centroids: CentroidSettings {
                cells: (run.whole)("map_elites.centroids", me.centroids)?,
                samples: (run.whole)("map_elites.kmeans_samples", me.kmeans_samples)?,
                seed: (run.whole)("map_elites.kmeans_seed", me.kmeans_seed)? as u64,
            },
        };
        Ok(MethodSettings::new(settings))
    }

    fn validate_run(&self, settings: &MethodSettings, run: &RunShape<'_>) -> Checked {
        match settings.get::<CvtMapElitesSettings>() {
            Some(s) => s.validate(run.budget),
            None => Ok(()),
        }
    }

    fn memory(
        &self,
        settings: &MethodSettings,
        genome_len: usize,
        _listed: bool,
    ) -> Option<MemoryEstimate> {
        let CentroidSettings { cells, samples, .. } =
            settings.get::<CvtMapElitesSettings>()?.centroids;
        Some(MemoryEstimate {
            key: "calibrate.map_elites.kmeans_samples",
            bytes: samples as u64 * 4 * 8 + cells as u64 * genome_len as u64 * 8,
            what: "the CVT and archive".into(),
            after_batch: true,
        })
    }

    fn run(&self, settings: &MethodSettings, job: Job<'_>) -> crate::Result<RunResult> {
        let s: &CvtMapElitesSettings = settings.expect(self.name())?;
        let domain = job.bounds()?;
        let (centroids, dimension) = (job.centroids, job.problem.dimension());
        job.run(
            "map_elites",
            || Ok(MapElites::new(s.map_elites.clone(), domain)),
            || Ok(Some(CvtArchive::new(centroids(&s.centroids)?, dimension, 0.0))),
        )
    }
}
