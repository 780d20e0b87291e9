//! The step interface every optimiser implements (pyribs' emitter, argmin's solver step): `ask`
//! proposes a batch of genomes, `tell` receives their evaluations. The [`Executor`](super::Executor)
//! owns the loop around it.

use super::archive::CvtArchive;
use super::exact;
use super::problem::Evaluation;
use crate::seed::Rng;
use serde::{Deserialize, Serialize};

/// A genome with its evaluation (a member of a final population).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Member {
    /// Global index of the evaluation.
    pub index: u64,
    /// The genome as evaluated.
    #[serde(with = "exact::floats")]
    pub genome: Vec<f64>,
    /// Its evaluation.
    pub evaluation: Evaluation,
}

/// One step of an optimiser.
///
/// The executor calls `ask` then `tell` alternately. `tell` may receive fewer genomes than `ask`
/// proposed (the first ones, when the last batch is cut to fit the budget exactly); an emitter must
/// accept that. An emitter that has nothing more to propose returns an empty batch.
pub trait Emitter {
    /// The next batch of genomes to evaluate. `archive` is the run's archive when it has one
    /// (CVT-MAP-Elites draws its parents from it).
    fn ask(&mut self, archive: Option<&CvtArchive>, rng: &mut Rng) -> crate::Result<Vec<Vec<f64>>>;

    /// The evaluations of the first `genomes.len()` genomes of the last `ask`, in order;
    /// `first_index` is the global index of the first one. `rng` continues the stream `ask` used
    /// (NSGA-III's niching breaks ties at random).
    fn tell(
        &mut self,
        genomes: &[Vec<f64>],
        evaluations: &[Evaluation],
        first_index: u64,
        rng: &mut Rng,
    );

    /// Whether `ask` needs the run to keep an archive.
    fn needs_archive(&self) -> bool {
        false
    }

    /// The current population, for the run's result (empty for archive-based methods).
    fn population(&self) -> Vec<Member> {
        Vec::new()
    }

    /// Key-value state worth logging after each batch (e.g. CMA-ES's step size).
    fn log(&self) -> Vec<(String, f64)> {
        Vec::new()
    }
}
