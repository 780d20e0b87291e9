//! The tool commands that work on files a user brings: `import`, `metrics TRIAL`, `score`,
//! `simulate`, `compare`, `bench` and the batch `report --trials`.

use super::inputs::{read_trial, trial_name, ImportOptions, TrialInput};
use super::Global;
use crate::error::{Error, Result};
use crate::atomic::write_atomic_with;
use std::path::{Path, PathBuf};

/// `shoal import`: converts tracker files into one canonical trial CSV.
pub fn import(global: &Global, files: &[PathBuf], options: &ImportOptions, out: &Path) -> Result<()> {
    let settings = global.settings()?;
    let arena = options.input.arena(settings.arena)?;
    let name = trial_name(out);
    let (trial, fps) = read_trial(&name, files, &options.input, Some(options), arena, settings.fps)?;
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

/// `shoal metrics TRIAL...`: prints each trial's histograms.
pub fn metrics_of_files(global: &Global, files: &[PathBuf], input: &TrialInput, json: bool) -> Result<()> {
    let _ = (global, files, input, json);
    Err(Error::Other("shoal metrics TRIAL: not wired yet".into()))
}

/// `shoal score TRIAL...`: scores trials against the Control reference.
pub fn score_files(
    global: &Global,
    files: &[PathBuf],
    control: &[PathBuf],
    input: &TrialInput,
    json: bool,
) -> Result<()> {
    let _ = (global, files, control, input, json);
    Err(Error::Other("shoal score: not wired yet".into()))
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

/// `shoal compare A B`.
pub fn compare(
    a: &Path,
    b: &Path,
    column: Option<&str>,
    alternative: &str,
    method: &str,
    json: bool,
) -> Result<()> {
    let _ = (a, b, column, alternative, method, json);
    Err(Error::Other("shoal compare: not wired yet".into()))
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
