//! The executor: the budget is met exactly, results do not depend on the thread count, and a run
//! stopped and resumed from its checkpoint ends exactly as an uninterrupted one, for every method.

use shoal::calibrate::*;
use shoal::seed::evaluation_seed;
use shoal::seed::Rng;

/// Any of the four emitters, so that one executor type runs (and checkpoints) each of them.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
enum AnyEmitter {
    MapElites(MapElites),
    CmaEs(Box<CmaEs>),
    Nsga3(Nsga3),
    RandomSearch(RandomSearch),
}

impl AnyEmitter {
    fn inner(&mut self) -> &mut dyn Emitter {
        match self {
            AnyEmitter::MapElites(e) => e,
            AnyEmitter::CmaEs(e) => e.as_mut(),
            AnyEmitter::Nsga3(e) => e,
            AnyEmitter::RandomSearch(e) => e,
        }
    }

    fn inner_ref(&self) -> &dyn Emitter {
        match self {
            AnyEmitter::MapElites(e) => e,
            AnyEmitter::CmaEs(e) => e.as_ref(),
            AnyEmitter::Nsga3(e) => e,
            AnyEmitter::RandomSearch(e) => e,
        }
    }
}

impl Emitter for AnyEmitter {
    fn ask(&mut self, archive: Option<&CvtArchive>, rng: &mut Rng) -> shoal::Result<Vec<Vec<f64>>> {
        self.inner().ask(archive, rng)
    }

    fn tell(
        &mut self,
        genomes: &[Vec<f64>],
        evaluations: &[Evaluation],
        first: u64,
        rng: &mut Rng,
    ) {
        self.inner().tell(genomes, evaluations, first, rng)
    }

    fn needs_archive(&self) -> bool {
        self.inner_ref().needs_archive()
    }

    fn population(&self) -> Vec<Member> {
        self.inner_ref().population()
    }

    fn log(&self) -> Vec<(String, f64)> {
        self.inner_ref().log()
    }
}

/// A stochastic problem: its noise comes from the evaluation index, as the simulator's initial
/// state does. Two features in [0, 1]; about one evaluation in 50 is NaN.
struct NoisyProblem;

impl Problem for NoisyProblem {
    fn dimension(&self) -> usize {
        6
    }

    fn n_features(&self) -> usize {
        2
    }

    fn evaluate(&self, x: &[f64], index: u64) -> Evaluation {
        let noise = (evaluation_seed(7, index) % 1000) as f64 / 1e5;
        if evaluation_seed(8, index) % 50 == 0 {
            return Evaluation::new(f64::NAN, vec![0.5, 0.5]);
        }
        let objective = -x.iter().map(|v| (v - 0.3).powi(2)).sum::<f64>() + noise;
        let features = vec![(x[0] + 1.0) / 2.0, (x[1] * x[2] + 1.0) / 2.0];
        Evaluation::new(objective, features)
    }
}

fn domain() -> Bounds {
    Bounds::uniform(6, -1.0, 1.0).unwrap()
}

fn methods() -> Vec<(&'static str, AnyEmitter)> {
    let mut cma = CmaEsSettings::new(Start::Uniform, 0.5);
    cma.domain = Some(domain());
    cma.population = Some(12);
    cma.tol_fun = 1e-3; // restart often, to exercise restarts across a resume
    vec![
        (
            "map_elites",
            AnyEmitter::MapElites(MapElites::new(
                MapElitesSettings { initial_batch: 50, batch: 13, mutation: Mutation::PAPER }
                    .check()
                    .unwrap(),
                domain(),
            )),
        ),
        (
            "map_elites_iso_line",
            AnyEmitter::MapElites(MapElites::new(
                MapElitesSettings {
                    initial_batch: 50,
                    batch: 13,
                    mutation: Mutation::IsoLineDd { sigma_iso: 0.01, sigma_line: 0.2 },
                }
                .check()
                .unwrap(),
                domain(),
            )),
        ),
        ("cma_es", AnyEmitter::CmaEs(Box::new(CmaEs::new(cma.check().unwrap(), 6).unwrap()))),
        (
            "nsga3",
            AnyEmitter::Nsga3(
                Nsga3::new(
                    Nsga3Settings { population: 12, divisions: 5, ..Default::default() }
                        .check()
                        .unwrap(),
                    domain(),
                    2,
                )
                .unwrap(),
            ),
        ),
        ("random_search", AnyEmitter::RandomSearch(RandomSearch::new(domain(), 17).unwrap())),
    ]
}

fn archive() -> CvtArchive {
    let centroids = Centroids::kmeans(&Bounds::uniform(2, 0.0, 1.0).unwrap(), 16, 2000, 5).unwrap();
    CvtArchive::new(centroids, 6, -10.0)
}

fn run(method: AnyEmitter, settings: ExecutorSettings) -> RunResult {
    Executor::new(&NoisyProblem, method, settings).with_archive(archive()).unwrap().run().unwrap()
}

/// Results compared through their exact serialisation (NaN-safe, bit-exact).
fn exact(result: &RunResult) -> String {
    serde_json::to_string(result).unwrap()
}

const BUDGET: u64 = 1000;

#[test]
fn executor_spends_exactly_the_budget() {
    for (name, method) in methods() {
        let result = run(method, ExecutorSettings::new(BUDGET, 2));
        assert_eq!((result.stop, result.evaluations), (StopCause::Budget, BUDGET), "{name}");
        assert_eq!(result.history.last().unwrap().evaluations, BUDGET, "{name}");
        assert!(result.invalid > 0, "{name}: the NaN evaluations were not counted");
        let stats = result.archive_stats.unwrap();
        assert_eq!((stats.offered, stats.invalid), (BUDGET, result.invalid), "{name}");
        let best = result.best.unwrap();
        assert_eq!(best.evaluation, NoisyProblem.evaluate(&best.genome, best.index), "{name}");
    }
}

#[test]
fn executor_results_do_not_depend_on_the_thread_count() {
    for (name, method) in methods() {
        let on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| exact(&run(method.clone(), ExecutorSettings::new(BUDGET, 4))))
        };
        assert_eq!(on(1), on(2), "{name}");
    }
}

#[test]
fn executor_resumed_run_ends_exactly_as_an_uninterrupted_one() {
    let dir = tempfile::tempdir().unwrap();
    for (name, method) in methods() {
        let uninterrupted = run(method.clone(), ExecutorSettings::new(BUDGET, 9));
        let path = dir.path().join(format!("{name}.json"));
        let mut first = ExecutorSettings::new(BUDGET, 9);
        first.checkpoint = Some(CheckpointSettings {
            path: path.clone(),
            every_batches: Some(2),
            every_seconds: None,
        });
        first.stop_after_batches = Some(7);
        let stopped = run(method, first);
        assert_eq!((stopped.stop, stopped.batches), (StopCause::Requested, 7), "{name}");

        let mut second = ExecutorSettings::new(BUDGET, 9);
        second.checkpoint = Some(CheckpointSettings {
            path: path.clone(),
            every_batches: None,
            every_seconds: None,
        });
        let resumed =
            Executor::<_, AnyEmitter>::resume(&NoisyProblem, &path, second).unwrap().run().unwrap();
        assert_eq!(exact(&resumed), exact(&uninterrupted), "{name}");
    }
}

#[test]
fn resume_refuses_a_checkpoint_of_another_run() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.json");
    let mut settings = ExecutorSettings::new(100, 1);
    settings.checkpoint =
        Some(CheckpointSettings { path: path.clone(), every_batches: None, every_seconds: None });
    let (_, method) = methods().pop().unwrap();
    run(method, settings);
    let error =
        Executor::<_, AnyEmitter>::resume(&NoisyProblem, &path, ExecutorSettings::new(100, 2))
            .err()
            .unwrap();
    assert!(error.to_string().contains("seed"), "{error}");
}

#[test]
fn target_objective_stops_the_run_early() {
    let problem = FnProblem::new(2, 0, |x: &[f64]| (-(x[0].powi(2) + x[1].powi(2)), vec![]));
    let mut settings = ExecutorSettings::new(100_000, 0);
    settings.target_objective = Some(-0.01);
    let mut progress = Vec::new();
    let result = Executor::new(
        &problem,
        RandomSearch::new(Bounds::uniform(2, -1.0, 1.0).unwrap(), 10).unwrap(),
        settings,
    )
    .on_progress(|p| progress.push(p.evaluations))
    .run()
    .unwrap();
    assert_eq!(result.stop, StopCause::Target);
    assert!(result.best_objective().unwrap() >= -0.01);
    assert_eq!(progress.len() as u64, result.batches);
    assert_eq!(*progress.last().unwrap(), result.evaluations);
}

#[test]
fn map_elites_without_archive_is_a_usage_error() {
    let (_, method) = methods().remove(0);
    let error =
        Executor::new(&NoisyProblem, method, ExecutorSettings::new(10, 0)).run().err().unwrap();
    assert!(error.to_string().contains("archive"), "{error}");
}
