//! Optimising your own objective with shoal's optimisers, independently of the fish simulator.
//!
//! Run with `cargo run --release --example custom_objective`.
//!
//! The objective is a closure `genome -> (objective, features)`; the objective is maximised and
//! the features place a genome in a CVT-MAP-Elites archive. Here: a 12-dimensional Styblinski-Tang
//! function (minimum -39.166 n at x_i = -2.9035) turned into a score to maximise, with two
//! features: the mean of the first and of the second half of the genome, scaled into [0, 1].

use shoal::calibrate::*;

fn styblinski_tang(x: &[f64]) -> f64 {
    x.iter().map(|v| v.powi(4) - 16.0 * v * v + 5.0 * v).sum::<f64>() / 2.0
}

fn main() -> shoal::Result<()> {
    let n = 12;
    let problem = FnProblem::new(n, 2, |x: &[f64]| {
        let half = x.len() / 2;
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let features = vec![(mean(&x[..half]) + 5.0) / 10.0, (mean(&x[half..]) + 5.0) / 10.0];
        (-styblinski_tang(x), features)
    });
    let domain = Bounds::uniform(n, -5.0, 5.0)?;
    let optimum = 39.16617 * n as f64;

    // CMA-ES with IPOP restarts, starting from a uniform point of the domain, searching the whole
    // space but evaluating reflections into the domain.
    let mut cma_settings = CmaEsSettings::new(Start::Uniform, 2.0);
    cma_settings.domain = Some(domain.clone());
    cma_settings.reflect_into_domain = true;
    let cma = CmaEs::new(cma_settings.check()?, n)?;
    let mut run = Executor::new(&problem, cma, ExecutorSettings::new(40_000, 1)).on_progress(|p| {
        if p.batches % 200 == 0 {
            println!(
                "  CMA-ES: {} evaluations, best {:.3}",
                p.evaluations,
                p.best.unwrap_or(f64::NAN)
            );
        }
    });
    let result = run.run()?;
    println!(
        "CMA-ES: best {:.4} (optimum {optimum:.4}) after {} evaluations and {} restarts",
        result.best_objective().unwrap_or(f64::NAN),
        result.evaluations,
        run.emitter().restarts()
    );

    // CVT-MAP-Elites with 64 cells over the two features, iso+line-dd mutation.
    let feature_domain = Bounds::uniform(2, 0.0, 1.0)?;
    let centroids = Centroids::kmeans(&feature_domain, 64, 20_000, 1)?;
    let settings = MapElitesSettings {
        initial_batch: 1000,
        batch: 100,
        mutation: Mutation::IsoLineDd { sigma_iso: 0.01, sigma_line: 0.2 },
    };
    let map_elites = MapElites::new(settings.check()?, domain);
    let result = Executor::new(&problem, map_elites, ExecutorSettings::new(40_000, 1))
        .with_archive(CvtArchive::new(centroids, n, -optimum))?
        .run()?;
    let Some(stats) = result.archive_stats else {
        return Err(shoal::Error::Other("a run with an archive reports its statistics".into()));
    };
    println!(
        "CVT-MAP-Elites: best {:.4}, coverage {:.2}, QD score {:.1} over {} cells",
        stats.best.unwrap_or(f64::NAN),
        stats.coverage,
        stats.qd_score,
        stats.cells
    );
    Ok(())
}
