//! Calibration (docs/model.md section 7): archives, emitters (CVT-MAP-Elites, CMA-ES with IPOP
//! restarts, NSGA-III, random search) and the one executor that owns budgets, batched
//! evaluation, history, progress and checkpoints.
//!
//! The optimisers know nothing of the simulator: they optimise any [`Problem`] (a closure through
//! [`FnProblem`]), maximising its objective. The roles follow pyribs and argmin:
//!
//! - [`CvtArchive`]: storage, the insertion rule and statistics (coverage, QD score, best);
//! - an [`Emitter`]: `ask` proposes a batch of genomes, `tell` receives their evaluations;
//! - the [`Executor`]: the loop, the budget (the last batch is cut to fit it exactly), the
//!   evaluation index, the history, progress and checkpoint/resume;
//! - a [`Method`] of the registry ([`methods`]): a method's name, settings and runs, one file
//!   each, so that the configuration and the pipeline know every method without listing them.
//!
//! Rules every method shares: an evaluation with a NaN objective or feature is *invalid*: it is
//! counted (history, archive statistics) but never enters an archive, a ranking (CMA-ES ranks it
//! last; NSGA-III drops it) or the best-so-far. A run is a pure function of its inputs and seed:
//! the problem sees global evaluation indices, batch `b` draws from `rng_for("calibrate", [seed,
//! b])`, so thread count and checkpoint/resume never change a result.
//!
//! ```
//! use shoal::calibrate::*;
//! let problem = FnProblem::new(5, 0, |x: &[f64]| (-test_functions::sphere(x), vec![]));
//! let settings = CmaEsSettings::new(Start::Point(vec![0.5; 5]), 0.5).check().unwrap();
//! let cma = CmaEs::new(settings, 5).unwrap();
//! let mut run = Executor::new(&problem, cma, ExecutorSettings::new(2000, 0));
//! let result = run.run().unwrap();
//! assert!(result.best_objective().unwrap() > -1e-6);
//! ```

mod archive;
mod cma_es;
mod emitter;
pub mod exact;
mod executor;
mod linalg;
mod map_elites;
pub mod methods;
mod nsga3;
mod problem;
mod random_search;
mod settings;
pub mod test_functions;
mod variation;

/// The emitters take checked settings: [`Validate::check`] makes the [`Valid`] they take.
pub use crate::validate::{Valid, Validate};
pub use archive::{ArchiveStats, Centroids, CvtArchive, EliteRow, InsertOutcome};
pub use cma_es::{CmaEs, CmaEsSettings, Start, Stop, StopReason};
pub use emitter::{Emitter, Member};
pub use executor::{
    CheckpointSettings, Executor, ExecutorSettings, HistoryRow, LogValue, Observer, Progress,
    RunResult, StopCause,
};
pub use linalg::{symmetric_eigen, SymmetricEigen};
pub use map_elites::{MapElites, MapElitesSettings};
pub use methods::{
    register, CvtMapElitesSettings, Job, MemoryEstimate, Method, MethodName, MethodSettings,
    RunShape, Tagged,
};
pub use nsga3::{das_dennis, non_dominated_fronts, Nsga3, Nsga3Settings};
pub use problem::{Bounds, Evaluation, FnProblem, Problem};
pub use random_search::RandomSearch;
pub use settings::{CalibrateSettings, CentroidSettings, ReevaluateSettings};
pub use variation::{polynomial_bounded, sbx_bounded, Mutation};
