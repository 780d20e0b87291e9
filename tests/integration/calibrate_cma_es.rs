//! CMA-ES against pycma 4.6.0's medians (evaluations to reach f < 1e-8, pycma's defaults:
//! population `4 + floor(3 ln n)`, sigma0 = 0.5, x0 = 0.5 for the sphere and 0 for Rosenbrock).
//! Rosenbrock 40-D and IPOP on Rastrigin are measured in `benches/calibrate.rs`.

use shoal::calibrate::test_functions::{rosenbrock, sphere};
use shoal::calibrate::*;

/// Evaluations CMA-ES needs to reach `f < 1e-8` from `x0`, for one seed.
fn evaluations_to_target(f: fn(&[f64]) -> f64, x0: f64, n: usize, seed: u64) -> u64 {
    let problem = FnProblem::new(n, 0, move |x: &[f64]| (-f(x), vec![]));
    let cma =
        CmaEs::new(CmaEsSettings::new(Start::Point(vec![x0; n]), 0.5).check().unwrap(), n).unwrap();
    let mut settings = ExecutorSettings::new(200_000, seed);
    settings.target_objective = Some(-1e-8);
    let result = Executor::new(&problem, cma, settings).run().unwrap();
    assert_eq!(result.stop, StopCause::Target, "seed {seed} did not reach the target");
    result.evaluations
}

fn median_evaluations(f: fn(&[f64]) -> f64, x0: f64, n: usize, seeds: u64) -> f64 {
    let mut e: Vec<u64> = (0..seeds).map(|s| evaluations_to_target(f, x0, n, s)).collect();
    e.sort_unstable();
    e[e.len() / 2] as f64
}

fn assert_within_25_percent(ours: f64, pycma: f64, what: &str) {
    let ratio = ours / pycma;
    eprintln!("{what}: median {ours} evaluations, pycma {pycma}");
    assert!(
        (0.75..=1.25).contains(&ratio),
        "{what}: {ours} evaluations vs pycma {pycma} (ratio {ratio:.2})"
    );
}

#[test]
fn cma_es_sphere_10d_matches_pycma_median() {
    assert_within_25_percent(median_evaluations(sphere, 0.5, 10, 11), 1280.0, "sphere 10-D");
}

#[test]
fn cma_es_sphere_40d_matches_pycma_median() {
    assert_within_25_percent(median_evaluations(sphere, 0.5, 40, 11), 4515.0, "sphere 40-D");
}

#[test]
fn cma_es_rosenbrock_10d_matches_pycma_median() {
    assert_within_25_percent(
        median_evaluations(rosenbrock, 0.0, 10, 11),
        5000.0,
        "Rosenbrock 10-D",
    );
}

#[test]
fn ipop_restarts_double_the_population_and_share_the_budget() {
    // A 2-D sphere converges to tol_fun within a few hundred evaluations, then restarts.
    let problem = FnProblem::new(2, 0, |x: &[f64]| (-sphere(x), vec![]));
    let domain = Bounds::uniform(2, -5.0, 5.0).unwrap();
    let mut settings = CmaEsSettings::new(Start::Uniform, 1.0);
    settings.domain = Some(domain);
    let mut run = Executor::new(
        &problem,
        CmaEs::new(settings.check().unwrap(), 2).unwrap(),
        ExecutorSettings::new(5000, 3),
    );
    let result = run.run().unwrap();
    assert_eq!((result.stop, result.evaluations), (StopCause::Budget, 5000));
    let stops = run.emitter().stops();
    assert!(stops.len() >= 2, "{stops:?}");
    assert_eq!(stops[0].population, 6);
    assert_eq!(stops[1].population, 12);
    assert_eq!(run.emitter().restarts(), stops.len() as u64);
    assert!(result.best_objective().unwrap() > -1e-10, "{:?}", result.best_objective());
}

#[test]
fn reflected_cma_es_only_evaluates_genomes_in_the_domain() {
    let domain = Bounds::uniform(3, -1.0, 1.0).unwrap();
    // Optimum outside the domain: the best reachable point is the corner (1, 1, 1).
    let problem = FnProblem::new(3, 0, |x: &[f64]| {
        assert!(x.iter().all(|v| (-1.0..=1.0).contains(v)), "{x:?}");
        (-x.iter().map(|v| (v - 3.0).powi(2)).sum::<f64>(), vec![])
    });
    let mut settings = CmaEsSettings::new(Start::Uniform, 0.5);
    settings.domain = Some(domain);
    settings.reflect_into_domain = true;
    let result = Executor::new(
        &problem,
        CmaEs::new(settings.check().unwrap(), 3).unwrap(),
        ExecutorSettings::new(3000, 1),
    )
    .run()
    .unwrap();
    assert!(result.best_genome().unwrap().iter().all(|v| *v > 0.999), "{:?}", result.best_genome());
}
