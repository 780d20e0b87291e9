//! The pipeline's artefacts: each a typed path under `derived/` and a read/write pair, so that
//! stages and commands share them through this module instead of importing each other.
//!
//! | artefact | written by | type |
//! |---|---|---|
//! | `derived/clean/<trial>.csv` | clean | [`crate::data::Trial`] ([`clean_trials`], [`read_clean_trial`]) |
//! | `derived/metrics/reference.json` | metrics | [`ReferenceArtefact`] |
//! | `derived/metrics/heldout.json` | metrics (with `control.holdout`) | [`HeldOutArtefact`] |
//! | `derived/metrics/scores.json` | metrics | [`ControlScores`], one per trial |
//! | `derived/calibrate/<method>/run-<seed>/best.json` | calibrate | [`BestGenome`] ([`read_best`]) |
//! | `derived/evaluate/<method>/run-<seed>/scores.json` | evaluate | [`EvaluatedRun`] |
//! | `derived/mixed/<method>/comparison.json`, `groups.parquet` | mixed | [`MixedArtefact`], [`read_group`] |
//! | `derived/stats/stats.json` | stats | [`StatsArtefact`] ([`evaluated_inputs`]: what it reads) |
//! | `reports/figures/<stem>.png`, `.svg`, `.pdf` | figures | [`FIGURES`] (stems and captions) |
//!
//! Tables of scores (`scores.csv|parquet`) are written by [`scores_table`]; the raw files of a
//! data source (Control or `mixed.trials`) are listed by [`source_inputs`].

use crate::atomic::read_json;
use crate::config::MethodName;
use crate::data::{Arena, Trial};
use crate::error::{DataError, Error, Result};
use crate::metrics::{Metric, MetricsSettings, PerMetric, Reference, ScoreName, Scores};
use crate::pipeline::lock::Lock;
use crate::pipeline::stage::stage_outputs;
use crate::pipeline::table::{ColumnData, Table};
use crate::pipeline::{Project, RunKey, StageId};
use crate::sim::mixed::{Comparison, MixedGroup};
use crate::stats::{self, Summary};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

// ---------------------------------------------------------------------------------------------
// Raw data sources (clean and mixed stages).

/// The files of `sources` (`what` names them in errors: `Control source`), each followed by the
/// `attributes.json` beside it where there is one, or an error naming a source whose globs
/// match nothing.
pub fn source_inputs(
    ctx: &Project,
    sources: &[crate::config::ControlSource],
    what: &str,
) -> Result<Vec<PathBuf>> {
    let mut inputs = Vec::new();
    for source in sources {
        let spec = source.resolve(&ctx.root)?;
        if spec.files.is_empty() {
            return Err(Error::Usage(format!(
                "{what} `{}`: no file matches {:?} (relative to {})",
                spec.name,
                source.patterns,
                ctx.root.display()
            )));
        }
        for f in &spec.files {
            inputs.push(f.clone());
            if let Some(attributes) = f.parent().map(|d| d.join("attributes.json")) {
                if attributes.is_file() && !inputs.contains(&attributes) {
                    inputs.push(attributes);
                }
            }
        }
    }
    Ok(inputs)
}

// ---------------------------------------------------------------------------------------------
// The Control (metrics stage).

/// `derived/metrics/heldout.json` (with `control.holdout`): the reference of the held-out
/// Control trials, and each held-out trial's scores against the training reference.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct HeldOutArtefact {
    /// The reference built from the held-out trials only.
    pub reference: ReferenceArtefact,
    /// Each held-out trial against the training reference (what a fresh real group scores).
    pub scores: Vec<ControlScores>,
}

impl HeldOutArtefact {
    /// Path of the artefact under a project root.
    pub fn path(ctx: &Project) -> PathBuf {
        ctx.stage_dir(StageId::Metrics).join("heldout.json")
    }

    /// Reads the artefact.
    pub fn read(path: &Path) -> Result<HeldOutArtefact> {
        read_json(path)
    }
}

/// `derived/metrics/reference.json`: the Control reference and what it was computed with, so
/// that a trial scored against it later is binned the same way.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ReferenceArtefact {
    /// Mean frequencies of the control trials.
    pub reference: Reference,
    /// Bins and `s_min` used.
    pub metrics: MetricsSettings,
    /// Arena of the control trials.
    pub arena: Arena,
    /// Frame rate of the control trials.
    pub fps: f64,
    /// Names of the control trials.
    pub trials: Vec<String>,
    /// Whether the Control is the synthetic one (docs/model.md section 9).
    pub synthetic: bool,
}

impl ReferenceArtefact {
    /// Path of the artefact under a project root.
    pub fn path(ctx: &Project) -> PathBuf {
        ctx.stage_dir(StageId::Metrics).join("reference.json")
    }

    /// Reads the artefact.
    pub fn read(path: &Path) -> Result<ReferenceArtefact> {
        read_json(path)
    }
}

/// One row of `derived/metrics/scores.json`: a control trial's scores against the reference.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ControlScores {
    /// The control trial.
    pub trial: String,
    /// Its scores.
    pub scores: Scores,
}

pub use crate::table::scores_table;

/// The cleaned Control trials listed by the lock, in name order.
pub fn clean_trials(ctx: &Project, lock: &Lock) -> Vec<PathBuf> {
    stage_outputs(ctx, lock, StageId::Clean)
        .into_iter()
        .filter(|p| p.extension().is_some_and(|e| e == "csv"))
        .collect()
}

/// Reads a cleaned trial (canonical CSV).
pub fn read_clean_trial(path: &Path, fps: f64, arena: Arena) -> Result<Trial> {
    let mut trial = crate::data::canonical::read_csv(path, fps, arena)?;
    trial.name = path.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
    Ok(trial)
}

// ---------------------------------------------------------------------------------------------
// Calibration runs.

/// Folder of one run.
pub fn run_dir(ctx: &Project, method: MethodName, seed: u64) -> PathBuf {
    RunKey { method, seed }.dir(ctx, StageId::Calibrate)
}

/// `best.json`: the best genome of a run, usable by `shoal simulate --genome`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BestGenome {
    /// Method of the run.
    pub method: MethodName,
    /// Seed of the run.
    pub run: u64,
    /// The genome (docs/model.md section 5 layout).
    pub genome: Vec<f64>,
    /// Its biomimetism score S during the calibration.
    #[serde(rename = "S")]
    pub s: f64,
    /// Its six similarities, keyed `d` ... `w`. Files written before the keys existed hold an
    /// unlabelled list in the same order; they still read.
    #[serde(deserialize_with = "similarities_of_any_version")]
    pub scores: PerMetric<f64>,
    /// Global index of the evaluation that found it.
    pub evaluation_index: u64,
    /// Profile of the run.
    pub profile: String,
    /// Whether the Control was synthetic.
    pub synthetic_control: bool,
    /// Simulations pooled per evaluation (`calibrate.simulations_per_eval`); absent means 1.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub simulations_per_eval: usize,
    /// The re-evaluation on fresh seeds that chose this genome (`calibrate.reevaluate`); absent
    /// in runs without it (and in best.json files written before it existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reevaluated: Option<Reevaluated>,
}

/// The similarities of a best.json as written now (keyed) or before (a list in `Metric::ALL`
/// order).
fn similarities_of_any_version<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> std::result::Result<PerMetric<f64>, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Stored {
        Labelled(PerMetric<f64>),
        Unlabelled([f64; Metric::COUNT]),
    }
    match Stored::deserialize(d).map_err(|_| {
        serde::de::Error::custom(
            "`scores` must be an object with the keys d, l, p, e, a, w (or, as written by \
             older versions, a list of six numbers); recalibrate to write it again",
        )
    })? {
        Stored::Labelled(scores) => Ok(scores),
        Stored::Unlabelled(values) => Ok(PerMetric::new(values)),
    }
}

fn one() -> usize {
    1
}

fn is_one(k: &usize) -> bool {
    *k == 1
}

/// The re-evaluated score of a run's best genome.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Reevaluated {
    /// Mean S over the fresh evaluations.
    pub score: f64,
    /// Their standard deviation (n - 1 in the denominator; 0 for one repeat).
    pub spread: f64,
    /// Fresh evaluations (each pooling `simulations_per_eval` simulations).
    pub repeats: usize,
    /// Genomes re-evaluated, among which this one scored best.
    pub candidates: usize,
}

impl BestGenome {
    /// The score the run's best was chosen by: the re-evaluated one where there is one, else
    /// the calibration's S.
    pub fn selection_score(&self) -> f64 {
        self.reevaluated.map_or(self.s, |r| r.score)
    }
}

/// Reads a run's best genome.
pub fn read_best(path: &Path) -> Result<BestGenome> {
    read_json(path)
}

// ---------------------------------------------------------------------------------------------
// Evaluated runs.

/// Folder of the evaluation of one run.
pub fn eval_dir(ctx: &Project, method: MethodName, seed: u64) -> PathBuf {
    RunKey { method, seed }.dir(ctx, StageId::Evaluate)
}

/// `scores.json` of an evaluated run: one entry per fresh trial.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EvaluatedRun {
    /// Method of the run.
    pub method: MethodName,
    /// Seed of the run.
    pub run: u64,
    /// S of the best genome during calibration.
    pub calibration_s: f64,
    /// Seeds of the fresh trials.
    pub seeds: Vec<u64>,
    /// Scores of each fresh trial.
    pub scores: Vec<Scores>,
    /// The re-evaluated score that chose the genome (`calibrate.reevaluate`), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reevaluated_s: Option<f64>,
    /// With `calibrate.simulations_per_eval = k > 1`: S of each fresh repeat scored as in
    /// calibration, on the histograms pooled over k fresh simulations (the first is the trial).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pooled_s: Option<Vec<f64>>,
    /// With `control.holdout`: each fresh trial's scores against the held-out reference.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heldout_scores: Option<Vec<Scores>>,
    /// With both: the pooled S of each repeat against the held-out reference.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heldout_pooled_s: Option<Vec<f64>>,
}

impl EvaluatedRun {
    /// Reads `scores.json`.
    pub fn read(path: &Path) -> Result<EvaluatedRun> {
        read_json(path)
    }

    /// S on fresh seeds measured as in calibration (pooled over k simulations where k > 1).
    pub fn fresh_s(&self) -> Vec<f64> {
        self.pooled_s.clone().unwrap_or_else(|| self.scores.iter().map(|x| x.s).collect())
    }

    /// S against the held-out reference, measured as [`EvaluatedRun::fresh_s`]; `None` without
    /// held-out trials.
    pub fn heldout_s(&self) -> Option<Vec<f64>> {
        self.heldout_pooled_s
            .clone()
            .or_else(|| self.heldout_scores.as_ref().map(|v| v.iter().map(|x| x.s).collect()))
    }
}

// ---------------------------------------------------------------------------------------------
// Mixed groups.

/// `derived/mixed/<method>`.
pub fn mixed_dir(ctx: &Project, method: MethodName) -> PathBuf {
    ctx.stage_dir(StageId::Mixed).join(method.as_str())
}

/// Stem of the trajectories of every mixed group of a method.
pub const GROUPS: &str = "groups";

/// One recording and its mixed group, scored against the Control reference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MixedTrialScores {
    /// The recording.
    pub trial: String,
    /// The recording's own scores.
    pub recording: Scores,
    /// The mixed group's scores.
    pub mixed: Scores,
}

/// One of the robots' distributions beside the fish's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotDistribution {
    /// The quantity (distance to the nearest fish, wall distance, linear or angular speed).
    pub quantity: String,
    /// Its unit.
    pub unit: String,
    /// Hellinger similarity `1 - H` of the robots' and the fish's frequencies.
    pub similarity: f64,
    /// Median of the fish's values (bin centre).
    pub median_fish: f64,
    /// Median of the robots' values (bin centre).
    pub median_robots: f64,
    /// Values of the fish.
    pub samples_fish: u64,
    /// Values of the robots.
    pub samples_robots: u64,
}

/// `derived/mixed/<method>/comparison.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MixedArtefact {
    /// The method.
    pub method: MethodName,
    /// The run whose best genome drove the robots.
    pub run: u64,
    /// Its median S on the evaluate stage's fresh seeds (why it was chosen).
    pub fresh_median_s: f64,
    /// Robots per group (K), in place of fish 0 .. K-1.
    pub robots: usize,
    /// Where the recordings come from: `Control` or the `mixed.trials` source names.
    pub recordings: String,
    /// Per recording.
    pub trials: Vec<MixedTrialScores>,
    /// The robots' distributions beside the fish's, over every recording.
    pub distributions: Vec<RobotDistribution>,
}

impl MixedArtefact {
    /// Path of the artefact of `method`.
    pub fn path(ctx: &Project, method: MethodName) -> PathBuf {
        mixed_dir(ctx, method).join("comparison.json")
    }

    /// Reads the artefact.
    pub fn read(path: &Path) -> Result<MixedArtefact> {
        read_json(path)
    }

    /// The artefact of `c`, the comparison of `method`'s run `run` (chosen with that median
    /// fresh-seed S) with `robots` robots in the recordings of `recordings`.
    pub fn new(
        method: MethodName,
        run: u64,
        fresh_median_s: f64,
        robots: usize,
        recordings: String,
        c: &Comparison,
    ) -> MixedArtefact {
        MixedArtefact {
            method,
            run,
            fresh_median_s,
            robots,
            recordings,
            trials: c
                .scores
                .iter()
                .map(|(trial, recording, mixed)| MixedTrialScores {
                    trial: trial.clone(),
                    recording: *recording,
                    mixed: *mixed,
                })
                .collect(),
            distributions: c
                .distributions
                .iter()
                .map(|d| RobotDistribution {
                    quantity: d.quantity.to_string(),
                    unit: d.unit.to_string(),
                    similarity: d.similarity,
                    median_fish: d.fish.median_bin_centre(),
                    median_robots: d.robots.median_bin_centre(),
                    samples_fish: d.fish.total(),
                    samples_robots: d.robots.total(),
                })
                .collect(),
        }
    }
}

/// The first `frames` frames of mixed group `index` of `groups.parquet` (written by this stage),
/// named `name`, in `arena` at `fps`.
pub fn read_group(
    path: &Path,
    index: u64,
    frames: usize,
    name: &str,
    arena: crate::data::Arena,
    fps: f64,
) -> Result<MixedGroup> {
    let table = Table::read_parquet(path)?;
    let bad = |what: &str| Error::Data(DataError::file(path, what.to_string()));
    let (
        Some(ColumnData::U64(trial)),
        Some(ColumnData::U64(frame)),
        Some(ColumnData::U64(agent)),
        Some(ColumnData::F64(x)),
        Some(ColumnData::F64(y)),
        Some(ColumnData::U64(robot)),
    ) = (
        table.column("trial"),
        table.column("frame"),
        table.column("agent"),
        table.column("x"),
        table.column("y"),
        table.column("robot"),
    )
    else {
        return Err(bad(
            "expected the columns trial, frame, agent, x, y, robot of the mixed stage",
        ));
    };
    let rows: Vec<usize> =
        (0..trial.len()).filter(|&r| trial[r] == index && (frame[r] as usize) < frames).collect();
    let n =
        rows.iter().map(|&r| agent[r] as usize + 1).max().ok_or_else(|| bad("no such group"))?;
    if rows.len() % n != 0 {
        return Err(bad("a mixed group with a frame missing agents"));
    }
    let mut t = Trial::new(name, fps, arena, n);
    t.x = rows.iter().map(|&r| x[r]).collect();
    t.y = rows.iter().map(|&r| y[r]).collect();
    let mut robots: Vec<usize> =
        rows.iter().filter(|&&r| robot[r] == 1).map(|&r| agent[r] as usize).collect();
    robots.sort_unstable();
    robots.dedup();
    Ok(MixedGroup { trial: t, robots })
}

// ---------------------------------------------------------------------------------------------
// Statistics.

/// What the statistics read: the control scores, and every run's best genome and evaluated
/// scores.
pub fn evaluated_inputs(ctx: &Project, methods: &[MethodName], runs: u64) -> Vec<PathBuf> {
    let mut inputs = vec![ctx.stage_dir(StageId::Metrics).join("scores.json")];
    for &m in methods {
        for seed in 0..runs {
            inputs.push(run_dir(ctx, m, seed).join("best.json"));
            inputs.push(eval_dir(ctx, m, seed).join("scores.json"));
        }
    }
    inputs
}

/// Name of the Control group in tables and figures.
pub const CONTROL: &str = "Control";

/// What a test of `derived/stats/stats.json` compares, which also names its family.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TestKind {
    /// The best S of each method's runs (`best_s`).
    BestS,
    /// The scores of the re-simulated bests, the Control among the groups (`evaluated`).
    Evaluated,
    /// The fresh trials against the held-out Control trials (`heldout`).
    Heldout,
}

impl TestKind {
    /// The name in stats.json and the tests table.
    pub fn as_str(self) -> &'static str {
        match self {
            TestKind::BestS => "best_s",
            TestKind::Evaluated => "evaluated",
            TestKind::Heldout => "heldout",
        }
    }

    /// The family a test of this kind on `score` is corrected within: `best_s`, or
    /// `<kind>/<score>`.
    pub fn family(self, score: ScoreName) -> String {
        match self {
            TestKind::BestS => self.as_str().to_string(),
            _ => format!("{}/{score}", self.as_str()),
        }
    }
}

/// What a summary of `derived/stats/stats.json` summarises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SummaryKind {
    /// The best S of each method's runs.
    BestS,
    /// The scores of the re-simulated bests.
    Evaluated,
    /// Every fresh trial against the held-out Control trials, pooled over runs.
    Heldout,
    /// Per run: S of the run's best in calibration.
    CalibrationS,
    /// Per run: its re-evaluated S at the end of calibration.
    ReevaluatedS,
    /// Per run: mean S over the evaluate stage's fresh seeds.
    FreshS,
    /// Per run: mean S of the fresh trials against the held-out Control trials.
    HeldoutS,
}

impl SummaryKind {
    /// The name in stats.json and the summary table.
    pub fn as_str(self) -> &'static str {
        match self {
            SummaryKind::BestS => "best_s",
            SummaryKind::Evaluated => "evaluated",
            SummaryKind::Heldout => "heldout",
            SummaryKind::CalibrationS => "calibration_s",
            SummaryKind::ReevaluatedS => "reevaluated_s",
            SummaryKind::FreshS => "fresh_s",
            SummaryKind::HeldoutS => "heldout_s",
        }
    }
}

/// One test of `derived/stats/stats.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TestRecord {
    /// What it compares.
    pub kind: TestKind,
    /// Score tested (`S`, `I_D`, ...).
    pub score: ScoreName,
    /// First group (its U is reported).
    pub a: String,
    /// Second group.
    pub b: String,
    /// The family the test is corrected within (one table of the report),
    /// [`TestKind::family`].
    pub family: String,
    /// The test.
    pub test: stats::MannWhitney,
    /// Its p-value adjusted within the family (`stats.correction`); the figures' marks use it.
    pub p_adjusted: f64,
}

/// One group summary of `derived/stats/stats.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SummaryRecord {
    /// What it summarises.
    pub kind: SummaryKind,
    /// Score.
    pub score: ScoreName,
    /// Group (`Control` or a method).
    pub group: String,
    /// Median, quartiles, range, mean.
    pub summary: Summary,
}

/// `derived/stats/stats.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StatsArtefact {
    /// Every test.
    pub tests: Vec<TestRecord>,
    /// Every summary.
    pub summaries: Vec<SummaryRecord>,
    /// Significance level of the marks.
    pub alpha: f64,
    /// Correction applied within each family.
    pub correction: stats::Correction,
}

impl StatsArtefact {
    /// Path under the project.
    pub fn path(ctx: &Project) -> PathBuf {
        ctx.stage_dir(StageId::Stats).join("stats.json")
    }

    /// Reads the artefact.
    pub fn read(path: &Path) -> Result<StatsArtefact> {
        read_json(path)
    }

    /// The test of `kind` and `score` between `a` and `b` (in either order).
    pub fn find(&self, kind: TestKind, score: ScoreName, a: &str, b: &str) -> Option<&TestRecord> {
        self.tests.iter().find(|t| {
            t.kind == kind && t.score == score && ((t.a == a && t.b == b) || (t.a == b && t.b == a))
        })
    }
}

/// The evaluated runs of every method, in configuration order.
pub fn evaluated_runs(
    ctx: &Project,
    methods: &[MethodName],
    runs: u64,
) -> Result<Vec<(MethodName, Vec<EvaluatedRun>)>> {
    methods
        .iter()
        .map(|&m| {
            let runs = (0..runs)
                .map(|seed| EvaluatedRun::read(&eval_dir(ctx, m, seed).join("scores.json")))
                .collect::<Result<Vec<_>>>()?;
            Ok((m, runs))
        })
        .collect()
}

// ---------------------------------------------------------------------------------------------
// Figures (`reports/figures/<stem>.png`, `.svg`, `.pdf`).

/// Each figure's file stem and caption, in report order.
pub const FIGURES: [(&str, &str); 8] = [
    ("fig1_trajectories", "One minute of one agent's trajectory: the Control and the best run of each method."),
    ("fig2_presence", "Presence density in the arena (shared colour scale)."),
    ("fig3_scores", "Similarity scores and biomimetism score S of the Control trials and of each method's evaluated best controllers; stars mark Mann-Whitney tests against the Control and between methods, on p adjusted for multiple comparisons."),
    ("fig4_histograms", "Histograms of the behavioural metrics: mean over trials and min-max band."),
    ("fig5_convergence", "Best S against evaluations: median and range over the runs of each method."),
    ("fig6_archive", "The CVT-MAP-Elites archive of the best run: elites' S in 2-D projections of the feature space."),
    ("fig7_generalisation", "The generalisation gap: each run's best S in calibration, re-evaluated on fresh seeds at the end of calibration (where on), on the evaluate stage's fresh seeds, and against the held-out Control trials (where any); median and quartiles over the runs of each method."),
    (MIXED_TRACKS, "Robots among recorded fish (the mixed stage): the robots driven by each method's best controller (colour) over the replayed fish (grey), first minute of the first recording."),
];

/// Stem of the mixed stage's figure (drawn only with `mixed.robots > 0`).
pub const MIXED_TRACKS: &str = "fig8_mixed_tracks";
