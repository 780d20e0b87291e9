//! Benchmarks of the optimisers, with the reference figures they are compared to.
//!
//! `cargo bench --bench calibrate [-- SECTION...]`, sections: `overhead` (CMA-ES cost per
//! generation at n = 232, lambda = 120; pycma 13.6 ms), `cma` (evaluations to f < 1e-8 against
//! pycma 4.6.0's medians over 11 seeds), `ipop` (Rastrigin 10-D, 5 seeds), `sphere` (pyribs'
//! sphere linear projection with 32 and 1000 cells), `nsga3` (DTLZ2 timing). No section: all.

use shoal::calibrate::test_functions::{rastrigin, rosenbrock, sphere, SphereLinearProjection};
use shoal::calibrate::*;
use shoal::seed::Rng;
use std::time::Instant;

fn main() {
    let wanted: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with('-')).collect();
    let run = |name: &str| wanted.is_empty() || wanted.iter().any(|w| w == name);
    if run("overhead") {
        overhead();
    }
    if run("cma") {
        cma_medians();
    }
    if run("ipop") {
        ipop_rastrigin();
    }
    if run("sphere") {
        sphere_projection(32, 10, (781.0, 44.0, 0.26));
        sphere_projection(1000, 10, (13_950.0, 1_460.0, 0.16));
    }
    if run("nsga3") {
        nsga3_timing();
    }
}

/// CMA-ES ask + tell cost (no objective cost) at the paper's size.
fn overhead() {
    let (n, lambda, generations) = (232, 120, 200);
    let mut settings = CmaEsSettings::new(Start::Point(vec![0.0; n]), 0.5);
    settings.population = Some(lambda);
    settings.max_restarts = Some(0);
    let mut cma = CmaEs::new(settings.check().unwrap(), n).unwrap();
    let mut rng: Rng = shoal::seed::rng_for("bench", &[0]);
    // Per-generation times; the median is robust to other processes on a shared machine.
    let mut times = Vec::with_capacity(generations as usize);
    for g in 0..generations {
        let t = Instant::now();
        let genomes = cma.ask(None, &mut rng).unwrap();
        let mut spent = t.elapsed().as_secs_f64();
        let evaluations: Vec<Evaluation> =
            genomes.iter().map(|x| Evaluation::new(-sphere(x), vec![])).collect();
        let t = Instant::now();
        cma.tell(&genomes, &evaluations, g * lambda as u64, &mut rng);
        spent += t.elapsed().as_secs_f64();
        times.push(spent * 1e3);
    }
    times.sort_by(f64::total_cmp);
    let mean_ms = times.iter().sum::<f64>() / times.len() as f64;
    let mut a = vec![0.0; n * n];
    let mut r: Rng = shoal::seed::rng_for("bench", &[1]);
    for i in 0..n {
        for j in 0..=i {
            let v: f64 = rand::Rng::gen_range(&mut r, -1.0..1.0);
            a[i * n + j] = v;
            a[j * n + i] = v;
        }
    }
    let mut eigen_ms: Vec<f64> = (0..10)
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(symmetric_eigen(&a, n));
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    eigen_ms.sort_by(f64::total_cmp);
    println!(
        "overhead: CMA-ES n={n} lambda={lambda}, {generations} generations: ask + tell median {:.2} ms, \
         mean {mean_ms:.2} ms, fastest {:.2} ms per generation (pycma 13.6 ms); \
         232x232 eigendecomposition median {:.1} ms (done every second generation)",
        times[times.len() / 2],
        times[0],
        eigen_ms[eigen_ms.len() / 2]
    );
}

fn evaluations_to_target(
    f: fn(&[f64]) -> f64,
    start: Start,
    sigma0: f64,
    domain: Option<Bounds>,
    n: usize,
    seed: u64,
    budget: u64,
) -> Option<u64> {
    let problem = FnProblem::new(n, 0, move |x: &[f64]| (-f(x), vec![]));
    let mut settings = CmaEsSettings::new(start, sigma0);
    settings.domain = domain;
    let cma = CmaEs::new(settings.check().unwrap(), n).unwrap();
    let mut run = ExecutorSettings::new(budget, seed);
    run.target_objective = Some(-1e-8);
    let result = Executor::new(&problem, cma, run).run().unwrap();
    (result.stop == StopCause::Target).then_some(result.evaluations)
}

fn median(mut v: Vec<u64>) -> u64 {
    v.sort_unstable();
    v[v.len() / 2]
}

fn cma_medians() {
    // (name, function, x0 coordinate, dimension, pycma's median)
    type Case = (&'static str, fn(&[f64]) -> f64, f64, usize, f64);
    let cases: [Case; 4] = [
        ("sphere", sphere, 0.5, 10, 1280.0),
        ("sphere", sphere, 0.5, 40, 4515.0),
        ("rosenbrock", rosenbrock, 0.0, 10, 5000.0),
        ("rosenbrock", rosenbrock, 0.0, 40, 61000.0),
    ];
    for (name, f, x0, n, pycma) in cases {
        let t = Instant::now();
        let runs: Vec<Option<u64>> = (0..11)
            .map(|s| {
                evaluations_to_target(f, Start::Point(vec![x0; n]), 0.5, None, n, s, 1_000_000)
            })
            .collect();
        let solved: Vec<u64> = runs.iter().flatten().copied().collect();
        let m = median(solved.clone());
        println!(
            "cma: {name} {n}-D: median {m} evaluations to f < 1e-8 over 11 seeds ({} solved), pycma {pycma}, ratio {:.2} ({:.2} s)",
            solved.len(),
            m as f64 / pycma,
            t.elapsed().as_secs_f64()
        );
    }
}

fn ipop_rastrigin() {
    let n = 10;
    let t = Instant::now();
    let domain = Bounds::uniform(n, -5.12, 5.12).unwrap();
    let runs: Vec<Option<u64>> = (0..5)
        .map(|s| {
            evaluations_to_target(
                rastrigin,
                Start::Uniform,
                2.56,
                Some(domain.clone()),
                n,
                s,
                1_000_000,
            )
        })
        .collect();
    let solved: Vec<u64> = runs.iter().flatten().copied().collect();
    println!(
        "ipop: Rastrigin 10-D: solved {}/5 within 1e6 evaluations, evaluations {:?}, median of solved {} (pycma IPOP: 5/5, median ~94 000) ({:.1} s)",
        solved.len(),
        runs,
        if solved.is_empty() { 0 } else { median(solved.clone()) },
        t.elapsed().as_secs_f64()
    );
}

fn sphere_projection(cells: usize, seeds: u64, pyribs: (f64, f64, f64)) {
    let t = Instant::now();
    let problem = SphereLinearProjection { dimension: 100 };
    let (lo, hi) = problem.feature_range();
    let mut scores = Vec::new();
    let mut coverages = Vec::new();
    for seed in 0..seeds {
        let centroids =
            Centroids::kmeans(&Bounds::uniform(2, lo, hi).unwrap(), cells, 50_000, seed).unwrap();
        let emitter = MapElites::new(
            MapElitesSettings {
                initial_batch: 6000,
                batch: 120,
                mutation: Mutation::Gaussian { sigma: 0.5, clip: false },
            }
            .check()
            .unwrap(),
            Bounds::uniform(100, -5.12, 5.12).unwrap(),
        );
        let result = Executor::new(&problem, emitter, ExecutorSettings::new(60_000, seed))
            .with_archive(CvtArchive::new(centroids, 100, 0.0))
            .unwrap()
            .run()
            .unwrap();
        let stats = result.archive_stats.unwrap();
        scores.push(stats.qd_score);
        coverages.push(stats.coverage);
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let sd = |v: &[f64]| {
        let m = mean(v);
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() as f64 - 1.0)).sqrt()
    };
    println!(
        "sphere: {cells} cells, {seeds} seeds: QD score {:.0} +- {:.0}, coverage {:.3} (pyribs 0.12: {} +- {}, coverage {}) ({:.1} s)",
        mean(&scores),
        sd(&scores),
        mean(&coverages),
        pyribs.0,
        pyribs.1,
        pyribs.2,
        t.elapsed().as_secs_f64()
    );
}

fn nsga3_timing() {
    let problem = FnProblem::new(232, 4, |x: &[f64]| {
        let f = shoal::calibrate::test_functions::dtlz2(
            &x.iter().map(|v| (v + 1.0) / 2.0).collect::<Vec<_>>(),
            4,
        );
        (-f.iter().sum::<f64>(), f.iter().map(|v| -v).collect())
    });
    let nsga = Nsga3::new(
        Nsga3Settings::default().check().unwrap(),
        Bounds::uniform(232, -1.0, 1.0).unwrap(),
        4,
    )
    .unwrap();
    let t = Instant::now();
    let result = Executor::new(&problem, nsga, ExecutorSettings::new(60_000, 0)).run().unwrap();
    println!(
        "nsga3: 4 objectives, 232 genes, population 120, 500 generations: {:.2} ms per generation (best {:?})",
        t.elapsed().as_secs_f64() * 1e3 / 500.0,
        result.best_objective()
    );
}
