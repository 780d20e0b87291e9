//! The tool commands that work on files a user brings: `import`, `metrics TRIAL`, `score`,
//! `simulate`, `compare`, `bench` and the batch `report --trials`.

use super::inputs::{read_trial, trial_name, ImportOptions, TrialInput};
use super::{run_pipeline, Global};
use crate::atomic::write_atomic_with;
use crate::config::Settings;
use crate::data::{clean, Arena, Trial};
use crate::error::{DataError, Error, Result};
use crate::metrics::{self, ScoreName};
use crate::pipeline::artefacts::ReferenceArtefact;
use crate::pipeline::StageId;
use crate::pipeline::{RunOptions, Verbosity};
use crate::report;
use crate::sim;
use crate::stats;
use std::path::{Path, PathBuf};

/// `shoal import`: converts tracker files into one canonical trial CSV.
pub fn import(
    global: &Global,
    files: &[PathBuf],
    options: &ImportOptions,
    out: &Path,
) -> Result<()> {
    let settings = global.settings()?;
    let arena = options.input.arena(settings.arena)?;
    let name = trial_name(out);
    let (trial, fps) =
        read_trial(&name, files, &options.input, Some(options), arena, settings.fps)?;
    let out_dir = out.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    for stale in crate::atomic::sweep_stale_temporaries(out_dir, false, false) {
        eprintln!("removed {}, left by an interrupted import", stale.display());
    }
    write_atomic_with(out, |w| crate::data::canonical::write_csv(&trial, w))?;
    let gaps = trial.x.iter().filter(|v| !v.is_finite()).count();
    println!(
        "wrote {} frames x {} agents at {fps} fps ({gaps} missing positions) to {}",
        trial.n_frames(),
        trial.n_agents,
        out.display()
    );
    Ok(())
}

/// Reads the trials named on a command line: one trial per file, except for per-individual
/// formats, where all the files are the individuals of one trial. A trial with gaps (a raw
/// tracker file) is cleaned with the pipeline's `[clean]` settings first, and said so.
pub fn load_trials(
    settings: &Settings,
    files: &[PathBuf],
    input: &TrialInput,
    arena: Arena,
    fps: f64,
) -> Result<Vec<Trial>> {
    let format = input.read_format()?;
    let groups: Vec<Vec<PathBuf>> = if format.is_per_individual() {
        vec![files.to_vec()]
    } else {
        files.iter().map(|f| vec![f.clone()]).collect()
    };
    let mut trials = Vec::new();
    for group in groups {
        let name = trial_name(&group[0]);
        let (trial, source_fps) = read_trial(&name, &group, input, None, arena, fps)?;
        let needs_cleaning = trial.has_gaps()
            || (source_fps - fps).abs() > crate::data::clean::SAME_FPS_TOLERANCE * fps
            || trial.x.iter().zip(&trial.y).any(|(&x, &y)| !arena.contains(x, y));
        if !needs_cleaning {
            trials.push(trial);
            continue;
        }
        let outcome = clean::clean_trial(&trial, source_fps, fps, &settings.clean)?;
        eprintln!("{}: cleaned first (gaps, frame rate or positions outside the arena):", name);
        eprintln!("{}", outcome.report.summary());
        if outcome.trials.is_empty() {
            return Err(Error::Data(DataError::file(
                &group[0],
                "no part of the trial survived cleaning (see above)",
            )));
        }
        trials.extend(outcome.trials);
    }
    Ok(trials)
}

fn histogram_summary(key: &str, h: &crate::metrics::Histogram) -> String {
    let spec = h.x_bins();
    let freq = h.frequencies();
    let mean = freq.as_ref().map(|f| {
        let width = (spec.hi - spec.lo) / spec.bins as f64;
        f.iter().enumerate().map(|(k, p)| p * (spec.lo + (k as f64 + 0.5) * width)).sum::<f64>()
    });
    match (h.y_bins(), mean) {
        (Some(y), _) => format!("{key}: {} x {} cells, {} samples", spec.bins, y.bins, h.total()),
        (None, Some(m)) => format!(
            "{key}: {} bins over [{}, {}], {} samples, mean {m:.4}",
            spec.bins,
            spec.lo,
            spec.hi,
            h.total()
        ),
        (None, None) => format!("{key}: {} bins over [{}, {}], empty", spec.bins, spec.lo, spec.hi),
    }
}

/// `shoal metrics TRIAL...`: prints each trial's histograms (JSON with `--json`).
pub fn metrics_of_files(
    global: &Global,
    files: &[PathBuf],
    input: &TrialInput,
    json: bool,
) -> Result<()> {
    let settings = global.settings()?;
    let arena = input.arena(settings.arena)?;
    let fps = input.fps.unwrap_or(settings.fps);
    let trials = load_trials(&settings, files, input, arena, fps)?;
    let mut out = Vec::new();
    for trial in &trials {
        let set = metrics::histograms(trial, &settings.metrics_for(trial.arena))?;
        if json {
            let mut value = metrics::histograms_json(&set);
            if let serde_json::Value::Object(map) = &mut value {
                map.insert("trial".into(), serde_json::Value::String(trial.name.clone()));
            }
            out.push(value);
        } else {
            println!("{}: {} frames x {} agents", trial.name, set.frames, set.agents);
            for (key, h) in set.histograms.iter() {
                println!("  {}", histogram_summary(key.letter(), h));
            }
        }
    }
    if json {
        let value = if out.len() == 1 { out.remove(0) } else { serde_json::Value::Array(out) };
        println!("{}", serde_json::to_string_pretty(&value).unwrap_or_default());
    }
    Ok(())
}

/// The Control reference to score against: built from `control` files when given, else the
/// pipeline's (the metrics stage, brought up to date first).
pub fn control_reference(
    global: &Global,
    settings: &Settings,
    control: &[PathBuf],
    input: &TrialInput,
) -> Result<ReferenceArtefact> {
    if !control.is_empty() {
        let fps = input.fps.unwrap_or(settings.fps);
        return reference_from_files(settings, control, input, fps);
    }
    let quiet = Global { verbosity: Verbosity::Quiet, ..global.clone() };
    let options = RunOptions { targets: vec!["metrics".into()], ..RunOptions::default() };
    run_pipeline(&quiet, &options)?;
    let ctx = global.context(settings);
    ReferenceArtefact::read(&ReferenceArtefact::path(&ctx))
}

/// The reference of the control trials in `files`, read as `input` says and brought to `fps`.
pub fn reference_from_files(
    settings: &Settings,
    files: &[PathBuf],
    input: &TrialInput,
    fps: f64,
) -> Result<ReferenceArtefact> {
    let arena = input.arena(settings.arena)?;
    let trials = load_trials(settings, files, input, arena, fps)?;
    let metrics_settings = settings.metrics_for(arena);
    let sets = trials
        .iter()
        .map(|t| Ok(metrics::histograms(t, &metrics_settings)?.with_name(t.name.clone())))
        .collect::<Result<Vec<_>>>()?;
    Ok(ReferenceArtefact {
        reference: metrics::Reference::from_sets(&sets)?,
        metrics: metrics_settings,
        arena,
        fps,
        trials: trials.iter().map(|t| t.name.clone()).collect(),
        synthetic: false,
    })
}

/// `shoal score TRIAL...`: scores trials against the Control reference.
pub fn score_files(
    global: &Global,
    files: &[PathBuf],
    control: &[PathBuf],
    input: &TrialInput,
    json: bool,
) -> Result<()> {
    let settings = global.settings()?;
    let reference = control_reference(global, &settings, control, input)?;
    let arena = input.arena(reference.arena)?;
    if arena != reference.arena {
        return Err(Error::Usage(format!(
            "the trials' arena {} x {} m differs from the Control's {} x {} m: presence and wall \
             histograms would not be comparable",
            arena.width, arena.height, reference.arena.width, reference.arena.height
        )));
    }
    let trials = load_trials(&settings, files, input, arena, reference.fps)?;
    let mut rows = Vec::new();
    for trial in &trials {
        let set = metrics::histograms(trial, &reference.metrics)?;
        rows.push((trial, metrics::score(&set, &reference.reference)));
    }
    let synthetic = if reference.synthetic { " (SYNTHETIC Control)" } else { "" };
    if json {
        let value: Vec<serde_json::Value> = rows
            .iter()
            .map(|(t, s)| {
                let mut row = s.by_name();
                row.insert("trial".into(), t.name.clone().into());
                row.insert("frames".into(), t.n_frames().into());
                row.insert("agents".into(), t.n_agents.into());
                serde_json::Value::Object(row)
            })
            .collect();
        let doc = serde_json::json!({
            "reference": { "trials": reference.trials, "synthetic": reference.synthetic },
            "scores": value,
        });
        println!("{}", serde_json::to_string_pretty(&doc).unwrap_or_default());
    } else {
        println!("scored against {} control trial(s){synthetic}", reference.trials.len());
        let names: String = ScoreName::ALL.iter().map(|n| format!(" {:>6}", n.name())).collect();
        println!("{:<32}{names}", "trial");
        for (t, s) in &rows {
            let values: String = s.iter().map(|(_, v)| format!(" {v:>6.3}")).collect();
            println!("{:<32}{values}", t.name);
        }
    }
    Ok(())
}

/// Options of `shoal simulate`.
#[derive(Debug, Clone)]
pub struct SimulateOptions {
    /// Genome JSON.
    pub genome: PathBuf,
    /// Initial state JSON.
    pub init: Option<PathBuf>,
    /// Seed of a random initial state.
    pub seed: Option<u64>,
    /// Frames.
    pub frames: Option<usize>,
    /// Agents.
    pub agents: Option<usize>,
    /// Output CSV.
    pub out: Option<PathBuf>,
}

/// Reads a genome: a JSON array of numbers, or an object with a `genome` array (`best.json`).
pub fn read_genome(path: &Path) -> Result<Vec<f64>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
        Error::Data(DataError::line(path, e.line() as u64, format!("invalid JSON: {e}")))
    })?;
    let array = match &value {
        serde_json::Value::Array(a) => a,
        serde_json::Value::Object(o) => match o.get("genome") {
            Some(serde_json::Value::Array(a)) => a,
            _ => {
                return Err(Error::Data(DataError::file(
                    path,
                    "expected a JSON array of numbers or an object with a `genome` array",
                )))
            }
        },
        _ => {
            return Err(Error::Data(DataError::file(
                path,
                "expected a JSON array of numbers or an object with a `genome` array",
            )))
        }
    };
    array
        .iter()
        .enumerate()
        .map(|(i, v)| {
            v.as_f64().filter(|x| x.is_finite()).ok_or_else(|| {
                Error::Data(DataError::at(
                    path,
                    format!("genome[{i}]"),
                    format!("expected a finite number, found {v}"),
                ))
            })
        })
        .collect()
}

/// The initial state file of `shoal simulate`.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct InitialStateFile {
    x: Vec<f64>,
    y: Vec<f64>,
    heading: Vec<f64>,
    #[serde(default)]
    speed: Option<Vec<f64>>,
    #[serde(default)]
    angular_speed: Option<Vec<f64>>,
}

/// Reads an initial state; `speed` and `angular_speed` default to 0 for every agent.
pub fn read_initial_state(path: &Path) -> Result<sim::InitialState> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let raw: InitialStateFile = serde_json::from_str(&text).map_err(|e| {
        Error::Data(DataError::line(path, e.line() as u64, format!("invalid initial state: {e}")))
    })?;
    let n = raw.x.len();
    if raw.y.len() != n || raw.heading.len() != n {
        return Err(Error::Data(DataError::file(
            path,
            format!(
                "x, y and heading must have one value per agent ({n}, {}, {})",
                raw.y.len(),
                raw.heading.len()
            ),
        )));
    }
    Ok(sim::InitialState {
        x: raw.x,
        y: raw.y,
        heading: raw.heading,
        speed: raw.speed.unwrap_or_else(|| vec![0.0; n]),
        angular_speed: raw.angular_speed.unwrap_or_else(|| vec![0.0; n]),
    })
}

/// Refuses a trial of `frames` x `agents` positions (named `what`, as the user gave them) above
/// shoal's limit per trial, before anything is allocated for it.
fn check_trial_size(what: &str, frames: usize, agents: usize) -> Result<()> {
    let positions = frames as u64 * agents as u64;
    let limit = crate::config::settings::MAX_TRIAL_POSITIONS;
    if positions > limit {
        return Err(Error::Usage(format!(
            "{what} is {positions} positions, above shoal's limit of {limit} per trial"
        )));
    }
    Ok(())
}

/// `shoal simulate`: simulates a genome and writes the trajectory; prints its scores against the
/// Control reference when the metrics stage has made one.
pub fn simulate(global: &Global, options: &SimulateOptions) -> Result<()> {
    let settings = global.settings()?;
    let mut sim_settings = settings.sim.settings().clone();
    if let Some(f) = options.frames {
        sim_settings.frames = f;
    }
    if let Some(n) = options.agents {
        sim_settings.agents = n;
    }
    check_trial_size(
        &format!("--frames {} x --agents {}", sim_settings.frames, sim_settings.agents),
        sim_settings.frames,
        sim_settings.agents,
    )?;
    let genome = read_genome(&options.genome)?;
    if genome.len() != sim_settings.genome_len() {
        return Err(Error::Data(DataError::file(
            &options.genome,
            format!(
                "the genome has {} numbers; {} agents and {} hidden units need {}",
                genome.len(),
                sim_settings.agents,
                sim_settings.hidden,
                sim_settings.genome_len()
            ),
        )));
    }
    let init = match &options.init {
        Some(path) => read_initial_state(path)?,
        None => sim::InitialState::random(&sim_settings, settings.arena, options.seed.unwrap_or(0)),
    };
    // Settings that --frames or --agents change are a new value, checked as such.
    let sim = if sim_settings == *settings.sim.settings() {
        settings.sim.clone()
    } else {
        sim_settings.check(settings.arena, settings.fps)?
    };
    let mut trial = sim::simulate(&genome, &init, &sim)?;
    trial.name = trial_name(&options.genome);
    if let Some(out) = &options.out {
        write_atomic_with(out, |w| crate::data::canonical::write_csv(&trial, w))?;
        println!(
            "wrote {} frames x {} agents to {}",
            trial.n_frames(),
            trial.n_agents,
            out.display()
        );
    }
    let ctx = global.context(&settings);
    let reference_path = ReferenceArtefact::path(&ctx);
    if reference_path.is_file() {
        let reference = ReferenceArtefact::read(&reference_path)?;
        if reference.arena == settings.arena && trial.n_agents >= 2 {
            let set = metrics::histograms(&trial, &reference.metrics)?;
            let s = metrics::score(&set, &reference.reference);
            let synthetic = if reference.synthetic { " (SYNTHETIC Control)" } else { "" };
            let values: Vec<String> = s
                .iter()
                .map(|(name, v)| match name {
                    ScoreName::S => format!("{name} {v:.4}"),
                    ScoreName::Similarity(_) => format!("{name} {v:.3}"),
                })
                .collect();
            println!("scores against the Control{synthetic}: {}", values.join("  "));
        }
    } else if options.out.is_none() {
        println!(
            "simulated {} frames x {} agents (no --out given, and no Control reference yet: run `shoal metrics`)",
            trial.n_frames(),
            trial.n_agents
        );
    }
    Ok(())
}

/// `shoal compare A B`: the Mann-Whitney U test on two samples a user brings.
pub fn compare(
    a: &Path,
    b: &Path,
    column: Option<&str>,
    alternative: stats::Alternative,
    method: stats::PValueMethod,
    json: bool,
) -> Result<()> {
    let first = stats::read_sample(a, column)?;
    let second = stats::read_sample(b, column)?;
    let t = stats::mann_whitney(&first, &second, alternative, method)?;
    if json {
        let doc = serde_json::json!({
            "U": t.u, "p": t.p, "method": t.method.as_str(), "alternative": t.alternative.as_str(),
            "n1": t.n1, "n2": t.n2, "effect_size": t.effect_size,
            "median1": t.median1, "median2": t.median2,
        });
        println!("{}", serde_json::to_string_pretty(&doc).unwrap_or_default());
    } else {
        println!(
            "Mann-Whitney U ({}, {}): U = {}, p = {:.6}, n1 = {}, n2 = {}",
            t.alternative.as_str(),
            t.method.as_str(),
            t.u,
            t.p,
            t.n1,
            t.n2
        );
        println!(
            "medians {} vs {}; rank-biserial effect size {:+.3} (> 0: the first sample tends to be larger)",
            t.median1, t.median2, t.effect_size
        );
    }
    Ok(())
}

/// What `shoal bench` times.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BenchComponent {
    /// Simulate-and-score evaluations of random genomes.
    Evaluation,
    /// The histogram accumulator on one paper-sized trial.
    Metrics,
    /// CMA-ES's own cost per generation at the paper's size.
    CmaEs,
}

/// What `shoal bench --component` names: one component, or all of them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BenchSelection {
    /// Simulate-and-score evaluations.
    Evaluation,
    /// The histogram accumulator.
    Metrics,
    /// CMA-ES's own cost per generation.
    CmaEs,
    /// Every component, in that order.
    All,
}

impl BenchSelection {
    /// The components selected.
    pub fn components(self) -> Vec<BenchComponent> {
        use BenchComponent::*;
        match self {
            BenchSelection::Evaluation => vec![Evaluation],
            BenchSelection::Metrics => vec![Metrics],
            BenchSelection::CmaEs => vec![CmaEs],
            BenchSelection::All => vec![Evaluation, Metrics, CmaEs],
        }
    }
}

/// Options of `shoal bench`.
#[derive(Debug, Clone)]
pub struct BenchOptions {
    /// Evaluations of the evaluation benchmark.
    pub evals: usize,
    /// Frames per evaluation, and of the metrics benchmark's trial.
    pub frames: usize,
    /// What to time.
    pub components: Vec<BenchComponent>,
    /// Time the evaluations on 1, 2, ... up to the machine's cores instead.
    pub scaling: bool,
    /// Repeats of each measurement; the medians are printed.
    pub repeats: usize,
}

/// Dimension and population of the CMA-ES benchmark: the paper's genome and batch.
const CMA_ES_BENCH_SIZE: (usize, usize) = (232, 120);
/// Generations per CMA-ES repeat: enough for the lazy eigendecompositions to average out.
const CMA_ES_BENCH_GENERATIONS: usize = 100;

/// `shoal bench`: evaluations per second of the simulate-and-score hot path, and of its parts;
/// one `key=value` line per measurement.
pub fn bench(global: &Global, options: &BenchOptions) -> Result<()> {
    let settings = global.settings()?;
    let ctx = global.context(&settings);
    let repeats = options.repeats.max(1);
    if options.frames == 0 {
        return Err(Error::Usage("--frames: expected at least 1 frame, found 0".into()));
    }
    check_trial_size(
        &format!("--frames {} x {} agents", options.frames, settings.sim.agents),
        options.frames,
        settings.sim.agents,
    )?;
    if options.components.contains(&BenchComponent::Metrics) {
        // The metrics benchmark holds its 16 trials side by side, twice.
        let lanes = crate::bench::METRICS_LANES;
        check_trial_size(
            &format!(
                "--frames {} x {} agents x {lanes} trials of the metrics benchmark",
                options.frames, settings.sim.agents
            ),
            options.frames,
            settings.sim.agents * lanes,
        )?;
    }
    let needs_evaluation =
        options.scaling || options.components.contains(&BenchComponent::Evaluation);
    let evaluation = if needs_evaluation {
        // Score against the pipeline's reference when there is one, as a calibration does.
        let reference_path = ReferenceArtefact::path(&ctx);
        let reference = if reference_path.is_file() {
            Some(ReferenceArtefact::read(&reference_path)?.reference)
        } else {
            None
        };
        Some(crate::bench::EvaluationBench::new(
            &settings.sim,
            &settings.metrics,
            options.evals,
            options.frames,
            reference,
        )?)
    } else {
        None
    };
    let cpu = |ms: Option<f64>| ms.map_or_else(|| "n/a".to_string(), |ms| format!("{ms:.3}"));
    if let (true, Some(evaluation)) = (options.scaling, &evaluation) {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        for point in evaluation.scaling(cores, repeats)? {
            let r = &point.report;
            println!(
                "jobs={} evaluations_per_second={:.2} agent_steps_per_second={:.0} \
                 efficiency={:.3} cpu_seconds={} evals={} frames={} repeats={repeats}",
                point.jobs,
                r.evaluations_per_second,
                r.agent_steps_per_second,
                point.efficiency,
                r.cpu_seconds.map_or_else(|| "n/a".to_string(), |s| format!("{s:.3}")),
                r.evaluations,
                r.frames,
            );
        }
        return Ok(());
    }
    for component in &options.components {
        match component {
            BenchComponent::Evaluation => {
                let Some(evaluation) = &evaluation else { continue };
                let report =
                    crate::parallel::install(global.jobs, || Ok(evaluation.run_median(repeats)))?;
                println!(
                    "evaluations_per_second={:.2} agent_steps_per_second={:.0} \
                     agent_steps_per_cpu_second={} frames={} agents={} jobs={} evals={} \
                     repeats={repeats}",
                    report.evaluations_per_second,
                    report.agent_steps_per_second,
                    report
                        .agent_steps_per_cpu_second()
                        .map_or_else(|| "n/a".to_string(), |r| format!("{r:.0}")),
                    report.frames,
                    report.agents,
                    report.jobs,
                    report.evaluations,
                );
            }
            BenchComponent::Metrics => {
                let (t, single) = crate::bench::metrics_bench(
                    &settings.metrics,
                    settings.arena,
                    settings.fps,
                    settings.sim.agents,
                    options.frames,
                    repeats.max(5),
                );
                println!(
                    "metrics_ms_per_trial={:.3} metrics_cpu_ms_per_trial={} \
                     single_trial_cpu_ms={} frames={} agents={} repeats={}",
                    t.wall_ms,
                    cpu(t.cpu_ms),
                    cpu(single.cpu_ms),
                    options.frames,
                    settings.sim.agents,
                    t.repeats
                );
            }
            BenchComponent::CmaEs => {
                let (n, lambda) = CMA_ES_BENCH_SIZE;
                let t = crate::bench::cma_es_bench(n, lambda, CMA_ES_BENCH_GENERATIONS, repeats)?;
                println!(
                    "cma_es_ms_per_generation={:.3} cma_es_cpu_ms_per_generation={} n={n} \
                     lambda={lambda} generations={CMA_ES_BENCH_GENERATIONS} repeats={}",
                    t.wall_ms,
                    cpu(t.cpu_ms),
                    t.repeats
                );
            }
        }
    }
    Ok(())
}

/// The trials of a batch folder: each tracker file (for per-individual formats: the files
/// directly in `dir` form one trial, and each sub-folder another), sorted by name.
fn batch_trial_groups(dir: &Path, input: &TrialInput) -> Result<Vec<Vec<PathBuf>>> {
    let per_individual = input.read_format()?.is_per_individual();
    let listed = |d: &Path| -> Result<(Vec<PathBuf>, Vec<PathBuf>)> {
        let mut files = Vec::new();
        let mut dirs = Vec::new();
        for entry in std::fs::read_dir(d).map_err(|e| Error::io(d, e))?.flatten() {
            let path = entry.path();
            let name = entry.file_name().to_string_lossy().to_string();
            if name.starts_with('.') {
                continue;
            }
            if path.is_dir() {
                dirs.push(path);
            } else {
                let ext =
                    path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
                if ["csv", "h5", "npy", "npz"].contains(&ext.as_str()) {
                    files.push(path);
                }
            }
        }
        files.sort();
        dirs.sort();
        Ok((files, dirs))
    };
    let (files, dirs) = listed(dir)?;
    let mut groups = Vec::new();
    if per_individual {
        if !files.is_empty() {
            groups.push(files);
        }
        for d in dirs {
            let (f, _) = listed(&d)?;
            if !f.is_empty() {
                groups.push(f);
            }
        }
    } else {
        groups.extend(files.into_iter().map(|f| vec![f]));
    }
    if groups.is_empty() {
        return Err(Error::Data(DataError::file(
            dir,
            "no trial file (csv, h5, npy, npz) in this folder",
        )));
    }
    Ok(groups)
}

/// Reads `--groups`: a CSV with columns `trial,group` (trial = the file or folder stem).
fn read_groups(path: &Path) -> Result<std::collections::BTreeMap<String, String>> {
    let mut reader = csv::Reader::from_path(path).map_err(|e| {
        Error::Data(DataError::file(path, format!("cannot read the groups CSV: {e}")))
    })?;
    let headers = reader
        .headers()
        .map_err(|e| Error::Data(DataError::line(path, 1, format!("bad header: {e}"))))?
        .clone();
    let col = |name: &str| headers.iter().position(|h| h.trim() == name);
    let (Some(ti), Some(gi)) = (col("trial"), col("group")) else {
        return Err(Error::Data(DataError::line(path, 1, "expected the columns `trial,group`")));
    };
    let mut map = std::collections::BTreeMap::new();
    for (k, record) in reader.records().enumerate() {
        let line = k as u64 + 2;
        let record = record.map_err(|e| Error::Data(DataError::line(path, line, e.to_string())))?;
        let (Some(t), Some(g)) = (record.get(ti), record.get(gi)) else {
            return Err(Error::Data(DataError::line(path, line, "expected a trial and a group")));
        };
        map.insert(t.trim().to_string(), g.trim().to_string());
    }
    Ok(map)
}

/// The options of `shoal report --trials DIR`.
#[derive(Debug, Clone)]
pub struct BatchOptions {
    /// `--groups`: a CSV `trial,group`.
    pub groups: Option<PathBuf>,
    /// `--out`: the report's folder (default `reports/batch`).
    pub out: Option<PathBuf>,
    /// `--allow-group-size`: test trials whose fish count differs from the Control's too.
    pub allow_group_size: bool,
    /// How to read the trial files (the flags of `shoal import`).
    pub input: TrialInput,
}

/// `shoal report --trials DIR`: scores a batch of new experimental trials against the Control
/// and writes a report (Markdown, HTML, box plots, tests between the groups and against the
/// Control scored leave-one-out, corrected per score) into `options.out`
/// (default `reports/batch`). A trial with fewer than 2 fish is refused by name; one whose fish
/// count differs from the Control's is flagged and left out of the tests unless
/// `options.allow_group_size`.
pub fn batch_report(global: &Global, dir: &Path, options: &BatchOptions) -> Result<()> {
    let input = &options.input;
    let (groups, out) = (options.groups.as_deref(), options.out.as_deref());
    let settings = global.settings()?;
    let ctx = global.context(&settings);
    let reference = control_reference(global, &settings, &[], input)?;
    let arena = input.arena(reference.arena)?;
    if arena != reference.arena {
        return Err(Error::Usage(format!(
            "the trials' arena {} x {} m differs from the Control's {} x {} m: presence and wall \
             histograms would not be comparable",
            arena.width, arena.height, reference.arena.width, reference.arena.height
        )));
    }
    // The Control trials that built the reference, each scored against the others.
    let all_sets: Vec<metrics::HistogramSet> =
        crate::atomic::read_json(&ctx.stage_dir(StageId::Metrics).join("histograms.json"))?;
    let control_sets: Vec<metrics::HistogramSet> =
        all_sets.into_iter().filter(|h| reference.trials.contains(&h.name)).collect();
    let control_agents = control_sets.first().map(|h| h.agents);
    let control = if control_sets.len() >= 2 {
        metrics::score_controls(&control_sets, true)?
            .iter()
            .zip(&control_sets)
            .map(|(s, h)| {
                let group = Some(report::CONTROL_GROUP.into());
                report::TrialRow::scored(
                    h.name.clone(),
                    group,
                    *s,
                    h.agents,
                    h.frames,
                    reference.fps,
                )
            })
            .collect()
    } else {
        eprintln!("the Control has fewer than 2 trials: no leave-one-out Control group");
        Vec::new()
    };
    let group_of = match groups {
        Some(p) => read_groups(p)?,
        None => Default::default(),
    };
    let mut rows = Vec::new();
    let mut refused = Vec::new();
    for files in batch_trial_groups(dir, input)? {
        let stem = if files.len() > 1 || input.read_format()?.is_per_individual() {
            files[0].parent().map(trial_name).unwrap_or_else(|| trial_name(&files[0]))
        } else {
            trial_name(&files[0])
        };
        let is_multi = input.read_format()?.is_per_individual();
        let list = if is_multi { files.clone() } else { vec![files[0].clone()] };
        for mut trial in load_trials(&settings, &list, input, reference.arena, reference.fps)? {
            if is_multi {
                trial.name = trial.name.replacen(&trial_name(&files[0]), &stem, 1);
            }
            if trial.n_agents < 2 {
                let why = format!(
                    "{} fish: a trial needs at least 2 for the inter-individual distance D and \
                     the polarisation P, so S cannot be computed",
                    trial.n_agents
                );
                eprintln!("{}: refused: {why}", trial.name);
                refused.push((trial.name.clone(), why));
                continue;
            }
            let set = metrics::histograms(&trial, &reference.metrics)?;
            let s = metrics::score(&set, &reference.reference);
            let group = group_of.get(&stem).or_else(|| group_of.get(&trial.name)).cloned();
            let flag = control_agents
                .filter(|&n| n != trial.n_agents)
                .map(|n| format!("{} fish, the Control {n}", trial.n_agents));
            if let Some(f) = &flag {
                eprintln!(
                    "{}: {f}: {}",
                    trial.name,
                    if options.allow_group_size {
                        "tested anyway (--allow-group-size)"
                    } else {
                        "left out of the tests (--allow-group-size tests it)"
                    }
                );
            }
            let row = report::TrialRow::scored(
                trial.name.clone(),
                group,
                s,
                trial.n_agents,
                trial.n_frames(),
                trial.fps,
            );
            let excluded = flag.is_some() && !options.allow_group_size;
            rows.push(report::TrialRow { flag, excluded, ..row });
        }
    }
    if let Some(p) = groups {
        for name in group_of.keys() {
            if !rows.iter().any(|r| r.name == *name || r.name.starts_with(&format!("{name}-part")))
                && !refused.iter().any(|(r, _)| r == name)
            {
                eprintln!("{}: trial `{name}` is not in {}", p.display(), dir.display());
            }
        }
    }
    let tests = report::batch::tests(&control, &rows, &settings.stats)?;
    let out_dir = out.map(Path::to_path_buf).unwrap_or_else(|| ctx.reports().join("batch"));
    let (described, _) = report::describe_control(&settings.control, &settings.synth);
    let mut data = report::BatchReportData {
        title: format!("Batch report: {}", dir.display()),
        reference: format!("{} control trial(s): {described}", reference.trials.len()),
        synthetic_control: reference.synthetic,
        trials: rows,
        control,
        control_agents,
        refused,
        tests,
        correction: settings.stats.correction.describe().to_string(),
        figures: Vec::new(),
    };
    let (md, html) = report::batch::write(&out_dir, &mut data)?;
    println!(
        "scored {} trial(s) against the Control{}; {} refused; {} test(s) between groups and \
         against the Control",
        data.trials.len(),
        if reference.synthetic { " (SYNTHETIC)" } else { "" },
        data.refused.len(),
        data.tests.len()
    );
    println!("report: {} and {}", md.display(), html.display());
    Ok(())
}
