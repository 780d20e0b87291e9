//! The tool commands that work on files a user brings: `import`, `metrics TRIAL`, `score`,
//! `simulate`, `compare`, `bench` and the batch `report --trials`.

use super::inputs::{read_trial, trial_name, ImportOptions, TrialInput};
use super::{run_pipeline, Global};
use crate::atomic::write_atomic_with;
use crate::config::Settings;
use crate::data::{clean, Arena, Trial};
use crate::error::{DataError, Error, Result};
use crate::metrics;
use crate::pipeline::stages::metrics::ReferenceArtefact;
use crate::pipeline::{RunOptions, Verbosity};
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
    let format = input.format(None)?;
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
        let set = metrics::histograms(trial, &settings.metrics)?;
        if json {
            let mut value = metrics::histograms_json(&set);
            if let serde_json::Value::Object(map) = &mut value {
                map.insert("trial".into(), serde_json::Value::String(trial.name.clone()));
            }
            out.push(value);
        } else {
            println!("{}: {} frames x {} agents", trial.name, set.frames, set.agents);
            for (key, h) in set.keyed() {
                println!("  {}", histogram_summary(key, h));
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
        let arena = input.arena(settings.arena)?;
        let fps = input.fps.unwrap_or(settings.fps);
        let trials = load_trials(settings, control, input, arena, fps)?;
        let sets = trials
            .iter()
            .map(|t| Ok(metrics::histograms(t, &settings.metrics)?.with_name(t.name.clone())))
            .collect::<Result<Vec<_>>>()?;
        return Ok(ReferenceArtefact {
            reference: metrics::Reference::from_sets(&sets)?,
            metrics: settings.metrics.clone(),
            arena,
            fps,
            trials: trials.iter().map(|t| t.name.clone()).collect(),
            synthetic: false,
        });
    }
    let quiet = Global { verbosity: Verbosity::Quiet, ..global.clone() };
    let options = RunOptions { targets: vec!["metrics".into()], ..RunOptions::default() };
    run_pipeline(&quiet, &options)?;
    let ctx = global.context(settings);
    ReferenceArtefact::read(&ReferenceArtefact::path(&ctx))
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
                serde_json::json!({
                    "trial": t.name, "frames": t.n_frames(), "agents": t.n_agents,
                    "I_D": s.d, "I_L": s.l, "I_P": s.p, "I_E": s.e, "I_A": s.a, "I_W": s.w, "S": s.s,
                })
            })
            .collect();
        let doc = serde_json::json!({
            "reference": { "trials": reference.trials, "synthetic": reference.synthetic },
            "scores": value,
        });
        println!("{}", serde_json::to_string_pretty(&doc).unwrap_or_default());
    } else {
        println!("scored against {} control trial(s){synthetic}", reference.trials.len());
        println!(
            "{:<32} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6}",
            "trial", "I_D", "I_L", "I_P", "I_E", "I_A", "I_W", "S"
        );
        for (t, s) in &rows {
            println!(
                "{:<32} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3}",
                t.name, s.d, s.l, s.p, s.e, s.a, s.w, s.s
            );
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

/// `shoal simulate`.
pub fn simulate(global: &Global, options: &SimulateOptions) -> Result<()> {
    let _ = (global, options);
    Err(Error::Other("shoal simulate: not wired yet".into()))
}

/// `shoal compare A B`: the Mann-Whitney U test on two samples a user brings.
pub fn compare(
    a: &Path,
    b: &Path,
    column: Option<&str>,
    alternative: &str,
    method: &str,
    json: bool,
) -> Result<()> {
    let alternative: stats::Alternative = alternative.parse()?;
    let method: stats::Method = method.parse()?;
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

/// `shoal bench`.
pub fn bench(global: &Global, evals: usize, frames: usize) -> Result<()> {
    let _ = (global, evals, frames);
    Err(Error::Other("shoal bench: not wired yet".into()))
}

/// `shoal report --trials DIR`.
pub fn batch_report(
    global: &Global,
    dir: &Path,
    groups: Option<&Path>,
    out: Option<&Path>,
    input: &TrialInput,
) -> Result<()> {
    let _ = (global, dir, groups, out, input);
    Err(Error::Other("shoal report --trials: not wired yet".into()))
}
