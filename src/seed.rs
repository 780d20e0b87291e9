//! The one place where seeds are derived (docs/model.md section 7: "each evaluation draws its initial
//! state from a seed derived from the run's seed and the evaluation's index").
//!
//! A seed is `blake3(domain || parts as little-endian u64)` truncated to 64 bits, so streams for
//! different purposes (`"eval"`, `"synth"`, `"kmeans"`, ...) never collide and a seed does not
//! depend on thread count or on the order in which work is scheduled.
//!
//! The rule: a stream is named by stable names only, the stage, the method's configuration name
//! (`cma-es`, `map-elites`, ...) and the purpose, joined by `/` into the domain; the numbers are
//! the configured seeds, run seeds and indices of the work. Never a position in a list (reordering
//! `calibrate.methods` or an enum changes nothing) and never a display string such as a unit id.

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

/// The random number generator used everywhere in shoal (fast, small state, reproducible).
pub type Rng = Pcg64Mcg;

/// Derives a 64-bit seed from a domain name and a list of integers.
pub fn derive_seed(domain: &str, parts: &[u64]) -> u64 {
    let mut hasher = blake3::Hasher::new();
    hasher.update(domain.as_bytes());
    hasher.update(&[0]);
    for p in parts {
        hasher.update(&p.to_le_bytes());
    }
    let bytes = hasher.finalize();
    u64::from_le_bytes(bytes.as_bytes()[..8].try_into().expect("blake3 output has 32 bytes"))
}

/// A generator seeded from [`derive_seed`].
pub fn rng_for(domain: &str, parts: &[u64]) -> Rng {
    Rng::seed_from_u64(derive_seed(domain, parts))
}

/// The stream of calibration run `run` of `method`: its initial genomes, variations and the
/// simulator's initial states all derive from it, so runs of different methods are independent.
pub fn calibration_stream(method: &str, run: u64) -> u64 {
    derive_seed(&format!("calibrate/{method}/run"), &[run])
}

/// Seed of simulation `j` of fresh trial `repeat` of the best genome of run `run` of `method`,
/// in the evaluate stage (`base` is `evaluate.seed`); `j > 0` only when evaluations pool
/// several simulations.
pub fn fresh_trial_seed(base: u64, method: &str, run: u64, repeat: u64, j: u64) -> u64 {
    derive_seed(&format!("evaluate/{method}/fresh"), &[base, run, repeat, j])
}

/// Seed of evaluation `index` of a calibration run with seed `run_seed` (the simulator's initial
/// state is drawn from it).
pub fn evaluation_seed(run_seed: u64, index: u64) -> u64 {
    derive_seed("eval", &[run_seed, index])
}

/// Seed of simulation `j` of evaluation `index` when an evaluation pools several simulations
/// (`calibrate.simulations_per_eval`): the first is [`evaluation_seed`], so that one simulation
/// per evaluation is the paper's protocol, bit for bit.
pub fn simulation_seed(run_seed: u64, index: u64, j: u64) -> u64 {
    if j == 0 {
        evaluation_seed(run_seed, index)
    } else {
        derive_seed("eval", &[run_seed, index, j])
    }
}

/// Seed of repeat `repeat` of simulation `j` when the elite found at evaluation `index` of run
/// `run_seed` is re-evaluated at the end of the run (`calibrate.reevaluate`): a stream that the
/// calibration and the evaluate stage never draw from.
pub fn reevaluation_seed(run_seed: u64, index: u64, repeat: u64, j: u64) -> u64 {
    derive_seed("reevaluate", &[run_seed, index, repeat, j])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derive_seed_separates_domains_and_parts() {
        assert_ne!(derive_seed("a", &[1]), derive_seed("b", &[1]));
        assert_ne!(derive_seed("a", &[1, 2]), derive_seed("a", &[2, 1]));
        assert_eq!(derive_seed("a", &[7]), derive_seed("a", &[7]));
    }

    #[test]
    fn named_streams_separate_methods_runs_and_stages() {
        assert_ne!(calibration_stream("cma-es", 0), calibration_stream("map-elites", 0));
        assert_ne!(calibration_stream("cma-es", 0), calibration_stream("cma-es", 1));
        assert_ne!(fresh_trial_seed(1, "cma-es", 0, 0, 0), fresh_trial_seed(1, "random", 0, 0, 0));
        assert_ne!(fresh_trial_seed(1, "cma-es", 0, 0, 0), fresh_trial_seed(1, "cma-es", 0, 1, 0));
        assert_ne!(fresh_trial_seed(1, "cma-es", 0, 0, 0), fresh_trial_seed(1, "cma-es", 0, 0, 1));
        assert_ne!(fresh_trial_seed(1, "cma-es", 0, 0, 0), fresh_trial_seed(2, "cma-es", 0, 0, 0));
    }

    #[test]
    fn first_simulation_of_an_evaluation_is_the_single_simulation_seed() {
        assert_eq!(simulation_seed(4, 9, 0), evaluation_seed(4, 9));
        let seeds: Vec<u64> = (0..3).map(|j| simulation_seed(4, 9, j)).collect();
        assert!(seeds[0] != seeds[1] && seeds[1] != seeds[2] && seeds[0] != seeds[2]);
        assert_ne!(simulation_seed(4, 9, 1), simulation_seed(4, 10, 1));
        assert_ne!(reevaluation_seed(4, 9, 0, 0), evaluation_seed(4, 9));
    }
}
