//! CVT-MAP-Elites on pyribs' "sphere linear projection" (pyribs `examples/sphere.py`) with the
//! paper's schedule: 6000 uniform genomes in [-5.12, 5.12]^100, then 450 batches of 120 Gaussian
//! mutations (sigma 0.5, unclipped as in pyribs) of uniformly chosen elites. pyribs 0.12 reaches
//! a QD score of 781 +- 44 (coverage 0.26) with 32 cells. The 1000-cell case is in the bench.

use shoal::calibrate::test_functions::SphereLinearProjection;
use shoal::calibrate::*;

fn run_sphere(cells: usize, seed: u64) -> ArchiveStats {
    let problem = SphereLinearProjection { dimension: 100 };
    let (lo, hi) = problem.feature_range();
    let centroids =
        Centroids::kmeans(&Bounds::uniform(2, lo, hi).unwrap(), cells, 50_000, seed).unwrap();
    let archive = CvtArchive::new(centroids, 100, 0.0);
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
    let mut run = Executor::new(&problem, emitter, ExecutorSettings::new(60_000, seed))
        .with_archive(archive)
        .unwrap();
    let result = run.run().unwrap();
    assert_eq!((result.evaluations, result.batches), (60_000, 451));
    result.archive_stats.unwrap()
}

/// pyribs' figure is a mean over seeds with a spread of 44: ours must not fall below it by more
/// than two standard errors of a five-seed mean (seeds 0..5, the first five).
#[test]
fn map_elites_reaches_pyribs_qd_score_on_sphere_with_32_cells() {
    let (pyribs_mean, pyribs_sd, seeds) = (781.0, 44.0, 5);
    let scores: Vec<f64> = (0..seeds).map(|seed| run_sphere(32, seed).qd_score).collect();
    let mean = scores.iter().sum::<f64>() / scores.len() as f64;
    let floor = pyribs_mean - 2.0 * pyribs_sd / (seeds as f64).sqrt();
    eprintln!("QD scores {scores:?}, mean {mean:.0}, floor {floor:.0}");
    assert!(
        mean >= floor,
        "mean QD score {mean:.0} over seeds 0..{seeds} ({scores:?}) below {floor:.0}"
    );
}
