//! A calibration method added from outside the library: a (1+1)-ES of a few lines, registered
//! at run time ([`shoal::calibrate::register`]) and run through the pipeline's calibrate stage
//! like the built-in methods, with its own table of pipeline.toml checked by key.

use serde::{Deserialize, Serialize};
use shoal::calibrate::methods::parse_table;
use shoal::calibrate::{
    Bounds, CvtArchive, Emitter, Evaluation, Job, Member, Method, MethodName, MethodSettings,
    RunResult, RunShape,
};
use shoal::config::Settings;
use shoal::pipeline::{self, stages, Context, RunOptions, StageId, Verbosity};
use shoal::seed::Rng;
use shoal::validate::SettingsError;

/// The (1+1)-ES: one Gaussian offspring of the parent per batch, kept when it is no worse.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct OnePlusOne {
    domain: Bounds,
    sigma: f64,
    parent: Option<Member>,
}

impl Emitter for OnePlusOne {
    fn ask(&mut self, _: Option<&CvtArchive>, rng: &mut Rng) -> shoal::Result<Vec<Vec<f64>>> {
        let Some(parent) = &self.parent else { return Ok(vec![self.domain.sample(rng)]) };
        let normal = rand_distr::Normal::new(0.0, self.sigma).expect("a positive sigma");
        let mut child: Vec<f64> =
            parent.genome.iter().map(|g| g + rand::Rng::sample(rng, normal)).collect();
        self.domain.clip(&mut child);
        Ok(vec![child])
    }

    fn tell(&mut self, genomes: &[Vec<f64>], evaluations: &[Evaluation], first: u64, _: &mut Rng) {
        for (i, (genome, evaluation)) in genomes.iter().zip(evaluations).enumerate() {
            let better = self.parent.as_ref().is_none_or(|p| {
                evaluation.objective >= p.evaluation.objective || p.evaluation.objective.is_nan()
            });
            if better && !evaluation.objective.is_nan() {
                let (index, genome, evaluation) =
                    (first + i as u64, genome.clone(), evaluation.clone());
                self.parent = Some(Member { index, genome, evaluation });
            }
        }
    }

    fn population(&self) -> Vec<Member> {
        self.parent.iter().cloned().collect()
    }
}

/// `[calibrate.one_plus_one]`; absent, its defaults.
#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
struct RawOnePlusOne {
    sigma: f64,
}

impl Default for RawOnePlusOne {
    fn default() -> Self {
        RawOnePlusOne { sigma: 0.1 }
    }
}

/// Its checked settings, under its table's key in the runs' fingerprints.
#[derive(Serialize)]
struct OnePlusOneSettings {
    one_plus_one: Sigma,
}

#[derive(Serialize)]
struct Sigma {
    sigma: f64,
}

/// The method: the one file's worth of code that registering an optimiser takes.
struct OnePlusOneMethod;

impl Method for OnePlusOneMethod {
    fn name(&self) -> &'static str {
        "one-plus-one"
    }

    fn table(&self) -> Option<&'static str> {
        Some("one_plus_one")
    }

    fn check(
        &self,
        table: Option<&toml::Value>,
        _: &RunShape<'_>,
    ) -> Result<MethodSettings, SettingsError> {
        let raw: RawOnePlusOne = parse_table("one_plus_one", table)?;
        shoal::validate::positive("one_plus_one.sigma", raw.sigma)?;
        Ok(MethodSettings::new(OnePlusOneSettings { one_plus_one: Sigma { sigma: raw.sigma } }))
    }

    fn run(&self, settings: &MethodSettings, job: Job<'_>) -> shoal::Result<RunResult> {
        let sigma = settings.expect::<OnePlusOneSettings>(self.name())?.one_plus_one.sigma;
        let domain = job.bounds()?;
        job.run("one_plus_one", || Ok(OnePlusOne { domain, sigma, parent: None }), || Ok(None))
    }
}

/// A tiny pipeline whose only method is the toy.
const CONFIG: &str = r#"
[synth]
trials = 2
frames = 600

[calibrate]
methods = ["one-plus-one"]

[calibrate.one_plus_one]
sigma = 0.2

[profiles.quick]
synth.trials = 2
synth.frames = 600
sim.frames = 200
calibrate.runs = 2
calibrate.budget = 30
calibrate.batch = 10
calibrate.map_elites.initial_batch = 10
"#;

fn register() -> MethodName {
    shoal::calibrate::register(&OnePlusOneMethod).expect("the name is free")
}

fn project(config: &str) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("pipeline.toml");
    std::fs::write(&path, config).unwrap();
    (dir, path)
}

fn calibrate(settings: &Settings) -> pipeline::RunSummary {
    let ctx = Context::new(settings, 2, Verbosity::Quiet);
    let options = RunOptions { targets: vec!["calibrate".into()], ..Default::default() };
    pipeline::run(&ctx, &stages::all(), &options).unwrap()
}

#[test]
fn a_registered_method_runs_through_the_calibrate_stage_with_its_artefacts() {
    let toy = register();
    assert_eq!(MethodName::parse("one-plus-one"), Some(toy));
    assert!(register() == toy, "registering the same method again is a no-op");
    let (dir, path) = project(CONFIG);
    let settings = Settings::load(Some(&path), None, &[]).unwrap();
    assert_eq!(settings.calibrate.methods, [toy]);

    let summary = calibrate(&settings);
    let ran: Vec<String> = summary.ran.iter().map(|(id, _)| id.to_string()).collect();
    assert!(ran.contains(&"calibrate/one-plus-one/run-0".to_string()), "{ran:?}");
    assert!(ran.contains(&"calibrate/one-plus-one/run-1".to_string()), "{ran:?}");
    for run in 0..2 {
        let run_dir = dir.path().join(format!("derived/calibrate/one-plus-one/run-{run}"));
        for file in ["best.json", "history.csv", "population.csv", "provenance.json"] {
            assert!(run_dir.join(file).is_file(), "run {run}: {file}");
        }
        let best: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(run_dir.join("best.json")).unwrap())
                .unwrap();
        assert_eq!(best["method"], "one-plus-one");
        assert!(best["S"].as_f64().unwrap() > 0.0);
        let history = std::fs::read_to_string(run_dir.join("history.csv")).unwrap();
        assert_eq!(history.lines().count(), 1 + 30, "one genome per batch, the budget is 30");
    }
    // Its settings are in its runs' fingerprints: the lock names them by key.
    let lock = std::fs::read_to_string(dir.path().join("derived/shoal.lock")).unwrap();
    let lock: serde_json::Value = serde_json::from_str(&lock).unwrap();
    let unit = &lock["units"]["calibrate/one-plus-one/run-0"];
    assert_eq!(unit["params"]["calibrate"]["one_plus_one"]["sigma"], 0.2);
    assert!(unit["params"]["calibrate"].get("cma_es").is_none());

    // Fresh on a second run; a change of its setting makes its runs stale, and only them.
    assert!(calibrate(&settings).ran.is_empty());
    let changed =
        Settings::load(Some(&path), None, &["calibrate.one_plus_one.sigma=0.3".into()]).unwrap();
    let ctx = Context::new(&changed, 1, Verbosity::Quiet);
    let states = pipeline::status(&ctx, &stages::all()).unwrap();
    let ran_before = [StageId::Synth, StageId::Clean, StageId::Metrics, StageId::Calibrate];
    for (id, state) in states.into_iter().filter(|(id, _)| ran_before.contains(&id.stage)) {
        let stale = state != pipeline::UnitState::Fresh;
        assert_eq!(stale, id.method == Some(toy), "{id}: {state:?}");
    }
}

#[test]
fn a_registered_methods_table_is_checked_by_key() {
    register();
    for (text, key, message) in [
        ("[calibrate.one_plus_one]\nsgma = 0.2\n", "calibrate.one_plus_one.sgma", "unknown field"),
        ("[calibrate.one_plus_one]\nsigma = -1.0\n", "calibrate.one_plus_one.sigma", "expected"),
        ("[calibrate.one_pls_one]\nsigma = 0.2\n", "calibrate.one_pls_one", "`one_plus_one`"),
    ] {
        let (_dir, path) = project(text);
        let e = Settings::load(Some(&path), None, &[]).unwrap_err();
        assert_eq!(e.key, key, "{text}: {e}");
        assert!(e.line.is_some(), "{text}: {e}");
        assert!(e.message.contains(message), "{text}: {e}");
    }
    // Without its table, its defaults.
    let (_dir, path) = project("[calibrate]\nmethods = [\"one-plus-one\", \"random\"]\n");
    assert!(Settings::load(Some(&path), None, &[]).is_ok());
}
