//! The robot commands: `shoal export` (a calibrated controller for a robot) and `shoal mixed`
//! (robots driven by it among replayed recorded fish).

use std::path::{Path, PathBuf};

use super::inputs::TrialInput;
use super::tools::{control_reference, load_trials, read_genome, reference_from_files};
use super::Global;
use crate::error::{DataError, Error, Result};
use crate::export::{self, Controller};
use crate::sim::mixed;

/// Options of `shoal export`.
#[derive(Debug, Clone)]
pub struct ExportOptions {
    /// `--genome`: a JSON array or a `best.json`.
    pub genome: PathBuf,
    /// `--format`: what to write.
    pub format: export::Format,
    /// `--out`: the folder of `shoal_controller.*`.
    pub out: PathBuf,
}

/// The genome of `path`, checked against 4N inputs of `agents` agents and `hidden` units.
fn genome_for(path: &Path, agents: usize, hidden: usize, what: &str) -> Result<Vec<f64>> {
    let genome = read_genome(path)?;
    let expected = crate::sim::MlpLayout::new(4 * agents, hidden).genome_len();
    if genome.len() != expected {
        return Err(Error::Data(DataError::file(
            path,
            format!(
                "the genome has {} numbers; {what} of {agents} agents (4N = {} inputs) and \
                 {hidden} hidden units need {expected}",
                genome.len(),
                4 * agents
            ),
        )));
    }
    Ok(genome)
}

/// `shoal export`: writes the controller of a genome, with the configuration's agents, arena,
/// frame rate and motion limits, as C, ONNX or JSON.
pub fn export_controller(global: &Global, options: &ExportOptions) -> Result<()> {
    let format = options.format;
    let settings = global.settings()?;
    let sim = settings.sim.clone();
    let genome = genome_for(&options.genome, sim.agents, sim.hidden, "the configuration")?;
    let controller =
        Controller::new(genome, sim, settings.metrics.s_min, options.genome.display().to_string())?;
    for path in export::export(&controller, format, &options.out)? {
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// Options of `shoal mixed`.
#[derive(Debug, Clone)]
pub struct MixedOptions {
    /// `--genome`.
    pub genome: PathBuf,
    /// `--trials`: the recordings.
    pub trials: Vec<PathBuf>,
    /// `--robots K`.
    pub robots: usize,
    /// How to read the trials (`--format`, `--units`, `--arena`, `--fps`).
    pub input: TrialInput,
    /// `--control`: control trials of the reference (default: the pipeline's Control).
    pub control: Vec<PathBuf>,
    /// `--out`: where the tables, figure, trajectories and report go.
    pub out: Option<PathBuf>,
}

/// `shoal mixed`: K robots in place of K fish of each recording; prints the scores of the mixed
/// groups next to the recordings' and the robots' distributions beside the fish's, and with
/// `--out` writes them as tables, a figure, the mixed trajectories and a short report.
pub fn mixed_groups(global: &Global, options: &MixedOptions) -> Result<()> {
    let settings = global.settings()?;
    if options.robots == 0 {
        return Err(Error::Usage("--robots: expected at least 1 robot, got 0".into()));
    }
    // Everything runs at the controller's frame rate: recordings (and given control trials)
    // are resampled to it by the clean step of `load_trials`.
    let reference = if options.control.is_empty() {
        control_reference(global, &settings, &[], &options.input)?
    } else {
        reference_from_files(&settings, &options.control, &options.input, settings.fps)?
    };
    if reference.fps != settings.fps {
        return Err(Error::Usage(format!(
            "the Control is at {} fps but the controller runs at the configuration's {} fps",
            reference.fps, settings.fps
        )));
    }
    let arena = options.input.arena(reference.arena)?;
    if arena != reference.arena {
        return Err(Error::Usage(format!(
            "the trials' arena {} x {} m differs from the Control's {} x {} m: presence and wall \
             histograms would not be comparable; give control trials of that arena with --control",
            arena.width, arena.height, reference.arena.width, reference.arena.height
        )));
    }
    let recordings = load_trials(&settings, &options.trials, &options.input, arena, settings.fps)?;
    let mut groups = Vec::with_capacity(recordings.len());
    for recording in &recordings {
        // The trial first: one too small for K robots is the likelier mistake.
        mixed::check_trial(recording, options.robots)?;
        let genome = genome_for(
            &options.genome,
            recording.n_agents,
            settings.sim.hidden,
            &format!("trial `{}`", recording.name),
        )?;
        if let Some(note) = mixed::arena_note(settings.arena, recording) {
            eprintln!("note: {note}");
        }
        groups.push(mixed::mixed_group(
            &genome,
            recording,
            options.robots,
            &settings.sim,
            reference.metrics.s_min,
        )?);
    }
    let comparison =
        mixed::compare(&recordings, &groups, &reference.reference, &reference.metrics)?;
    let synthetic = if reference.synthetic { " (SYNTHETIC Control)" } else { "" };
    println!(
        "{} robot(s) in place of fish 0..{} of each trial; scored against {} control trial(s){synthetic}",
        options.robots,
        options.robots - 1,
        reference.trials.len()
    );
    print!("{}", crate::report::mixed::scores_text(&comparison));
    print!("{}", crate::report::mixed::distributions_text(&comparison));
    if let Some(out) = &options.out {
        let written = crate::report::mixed::write(
            out,
            &comparison,
            &groups,
            &crate::report::mixed::Context {
                genome: options.genome.display().to_string(),
                robots: options.robots,
                control: reference.trials.clone(),
                synthetic: reference.synthetic,
            },
        )?;
        for path in written {
            println!("wrote {}", path.display());
        }
    }
    Ok(())
}
