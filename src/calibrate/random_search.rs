//! Random search (docs/model.md section 7): uniform genomes in the domain, the floor every method must
//! beat.

use super::archive::CvtArchive;
use super::emitter::Emitter;
use super::problem::{Bounds, Evaluation};
use crate::seed::Rng;
use crate::Error;
use serde::{Deserialize, Serialize};

/// Proposes batches of `batch` genomes drawn uniformly in the domain.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RandomSearch {
    domain: Bounds,
    batch: usize,
}

impl RandomSearch {
    /// Random search in `domain`, `batch` genomes per batch (at least 1).
    pub fn new(domain: Bounds, batch: usize) -> crate::Result<Self> {
        if batch == 0 {
            return Err(Error::Usage("random search: batch must be at least 1".into()));
        }
        Ok(RandomSearch { domain, batch })
    }
}

impl Emitter for RandomSearch {
    fn ask(&mut self, _: Option<&CvtArchive>, rng: &mut Rng) -> crate::Result<Vec<Vec<f64>>> {
        Ok((0..self.batch).map(|_| self.domain.sample(rng)).collect())
    }

    fn tell(&mut self, _: &[Vec<f64>], _: &[Evaluation], _: u64, _: &mut Rng) {}
}
