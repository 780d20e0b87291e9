//! CVT-MAP-Elites (docs/model.md section 7; Vassiliades et al. 2018, as QDpy runs it): an initial batch
//! of uniform genomes, then batches of offspring, each a uniformly chosen elite of the archive
//! mutated by the chosen operator. The archive itself belongs to the executor.

use super::archive::CvtArchive;
use super::emitter::Emitter;
use super::problem::{Bounds, Evaluation};
use super::variation::Mutation;
use crate::seed::Rng;
use crate::validate::{Valid, Validate};
use crate::Error;
use serde::{Deserialize, Serialize};

/// Settings of CVT-MAP-Elites.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MapElitesSettings {
    /// Uniform genomes of the first batch (paper: 6000).
    pub initial_batch: usize,
    /// Offspring per later batch (paper: 120).
    pub batch: usize,
    /// Mutation operator (paper: [`Mutation::PAPER`]).
    pub mutation: Mutation,
}

impl Default for MapElitesSettings {
    fn default() -> Self {
        MapElitesSettings { initial_batch: 6000, batch: 120, mutation: Mutation::PAPER }
    }
}

/// The CVT-MAP-Elites emitter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MapElites {
    settings: Valid<MapElitesSettings>,
    domain: Bounds,
    batches: u64,
}

impl Validate for MapElitesSettings {
    /// Checks the batch sizes (at least 1) and the operator, with their keys in
    /// `[calibrate.map_elites]` (`batch` is the run's, `[calibrate]`; [`crate::validate`]).
    fn validate(&self) -> crate::validate::Checked {
        crate::validate::at_least("initial_batch", self.initial_batch, 1)?;
        crate::validate::at_least("batch", self.batch, 1)?;
        self.mutation.validate()
    }
}

impl MapElites {
    /// CVT-MAP-Elites in `domain` (uniform initial genomes; bounded operators stay in it), with
    /// checked settings ([`Validate::check`]; the configuration's arrive checked).
    pub fn new(settings: Valid<MapElitesSettings>, domain: Bounds) -> Self {
        MapElites { settings, domain, batches: 0 }
    }
}

impl Emitter for MapElites {
    fn ask(&mut self, archive: Option<&CvtArchive>, rng: &mut Rng) -> crate::Result<Vec<Vec<f64>>> {
        let archive = archive.ok_or_else(|| {
            Error::Usage("CVT-MAP-Elites needs an archive: give the executor one".into())
        })?;
        let first = self.batches == 0;
        self.batches += 1;
        // Until some offspring is valid, keep sampling uniformly.
        if first || archive.filled() == 0 {
            let n = if first { self.settings.initial_batch } else { self.settings.batch };
            return Ok((0..n).map(|_| self.domain.sample(rng)).collect());
        }
        let mutation = self.settings.mutation;
        let mut out = Vec::with_capacity(self.settings.batch);
        for _ in 0..self.settings.batch {
            let parent = archive.sample_elite(rng).unwrap_or_default().to_vec();
            let other = if mutation.needs_second_parent() {
                archive.sample_elite(rng).unwrap_or_default().to_vec()
            } else {
                Vec::new()
            };
            out.push(mutation.apply(&parent, &other, &self.domain, rng));
        }
        Ok(out)
    }

    fn tell(&mut self, _: &[Vec<f64>], _: &[Evaluation], _: u64, _: &mut Rng) {}

    fn needs_archive(&self) -> bool {
        true
    }
}
