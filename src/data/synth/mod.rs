//! The reference fish models that generate the embedded default Control (docs/model.md
//! section 9), and the writer that stores their trials in a tracker's raw format so that they go
//! through the clean stage like real data.
//!
//! Two kinds (`synth.model.kind`), each a file of its own on the terms of section 9.1
//! ([`interactions`]): burst-and-coast swimming with a refuge corner (section 9.2, the default,
//! [`burst_and_coast`]) and the persistent turning walker (section 9.3, the earlier default, kept
//! bit for bit, [`turning_walker`]).

mod burst_and_coast;
mod interactions;
mod turning_walker;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use rand::Rng as _;
use rand_distr::StandardNormal;
use rayon::prelude::*;

use interactions::TrialShape;

pub use burst_and_coast::BurstAndCoastParams;
pub use turning_walker::TurningWalkerParams;

use crate::choice::Choice;
use crate::data::trial::{Arena, Trial};
use crate::seed::{rng_for, Rng};
use crate::{Error, Result};

/// The kind of reference fish model (`synth.model.kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FishModelKind {
    /// Burst-and-coast swimming with a refuge corner (docs/model.md section 9.2), the default.
    BurstAndCoast,
    /// The persistent turning walker (docs/model.md section 9.3), the earlier default.
    TurningWalker,
}

impl Choice for FishModelKind {
    const ALL: &'static [FishModelKind] =
        &[FishModelKind::BurstAndCoast, FishModelKind::TurningWalker];

    fn word(self) -> &'static str {
        match self {
            FishModelKind::BurstAndCoast => "burst-and-coast",
            FishModelKind::TurningWalker => "turning-walker",
        }
    }
}

impl FishModelKind {
    /// Its section of docs/model.md.
    pub fn section(self) -> &'static str {
        match self {
            FishModelKind::BurstAndCoast => "9.2",
            FishModelKind::TurningWalker => "9.3",
        }
    }
}

/// The model of the synthetic Control, with the parameters of its kind (pipeline.toml
/// `[synth.model]`: `kind`, and the table named after it).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum FishModel {
    /// Section 9.2.
    BurstAndCoast(BurstAndCoastParams),
    /// Section 9.3.
    TurningWalker(TurningWalkerParams),
}

impl Default for FishModel {
    /// Burst-and-coast with the defaults of docs/model.md section 9.2.
    fn default() -> Self {
        FishModel::BurstAndCoast(BurstAndCoastParams::default())
    }
}

impl FishModel {
    /// The model's kind.
    pub fn kind(&self) -> FishModelKind {
        match self {
            FishModel::BurstAndCoast(_) => FishModelKind::BurstAndCoast,
            FishModel::TurningWalker(_) => FishModelKind::TurningWalker,
        }
    }

    /// One group's parameters, the group factors drawn from `rng` (see each kind's
    /// `draw_group`).
    fn draw_group(&self, rng: &mut Rng) -> FishModel {
        match self {
            FishModel::BurstAndCoast(p) => FishModel::BurstAndCoast(p.draw_group(rng)),
            FishModel::TurningWalker(p) => FishModel::TurningWalker(p.draw_group(rng)),
        }
    }

    /// The parameters alone, as `attributes.json` lists them under `group_parameters`.
    fn parameters_json(&self) -> serde_json::Value {
        let value = match self {
            FishModel::BurstAndCoast(p) => serde_json::to_value(p),
            FishModel::TurningWalker(p) => serde_json::to_value(p),
        };
        // Structs of f64 fields always serialise.
        value.unwrap_or(serde_json::Value::Null)
    }
}

/// Validated settings of the synth stage (pipeline.toml `[synth]`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SynthSettings {
    /// Number of trials; trial k (0-based) is generated from `seed` and k.
    pub trials: usize,
    /// Agents per trial.
    pub agents: usize,
    /// Frames per trial.
    pub frames: usize,
    /// Seed of the synthetic Control: trial k draws from `rng_for("synth", [seed, k])`.
    pub seed: u64,
    /// Fraction of detections dropped in the written raw file.
    pub drop_fraction: f64,
    /// Standard deviation of the position noise added to the written raw file (m).
    pub noise_sd: f64,
    /// Scale of the written raw file (px per metre).
    pub px_per_m: f64,
    /// Initial positions are uniform in `[margin, W - margin] x [margin, H - margin]` (m), for
    /// either kind (`synth.model.margin`).
    pub margin: f64,
    /// The model and its parameters.
    pub model: FishModel,
}

impl Default for SynthSettings {
    /// The defaults of docs/model.md section 9 (10 trials of 5 agents, 27 000 frames, 0.5 % dropped
    /// detections, 2 mm noise, burst-and-coast) and pipeline.toml's 500 px/m.
    fn default() -> Self {
        SynthSettings {
            trials: 10,
            agents: 5,
            frames: 27_000,
            seed: 0,
            drop_fraction: 0.005,
            noise_sd: 0.002,
            px_per_m: 500.0,
            margin: 0.05,
            model: FishModel::default(),
        }
    }
}

/// Name of trial `trial_index` of the synthetic Control, also the folder of its raw files.
pub fn trial_name(trial_index: usize) -> String {
    format!("trial-{trial_index:02}")
}

/// The group parameters of trial `trial_index`: `settings.model` with each parameter marked (g)
/// in docs/model.md multiplied by its own factor uniform in `[1 - v, 1 + v]`, the first draws of
/// the trial's generator.
pub fn group_parameters(settings: &SynthSettings, trial_index: usize) -> FishModel {
    settings.model.draw_group(&mut trial_rng(settings, trial_index))
}

fn trial_rng(settings: &SynthSettings, trial_index: usize) -> Rng {
    rng_for("synth", &[settings.seed, trial_index as u64])
}

/// Simulates trial `trial_index` of the reference fish model (docs/model.md section 9):
/// `settings.agents` agents of `settings.model`'s kind for `settings.frames` frames at `fps` in
/// `arena`. Everything is drawn from `rng_for("synth", [settings.seed, trial_index])`: the group
/// factors ([`group_parameters`]), then the initial state and the steps as the kind says.
pub fn simulate_fish(
    settings: &SynthSettings,
    arena: Arena,
    fps: f64,
    trial_index: usize,
) -> Trial {
    let mut rng = trial_rng(settings, trial_index);
    let group = settings.model.draw_group(&mut rng);
    let (n, frames) = (settings.agents, settings.frames);
    let shape = TrialShape { agents: n, frames, arena, fps, margin: settings.margin };
    let mut trial = Trial::new(trial_name(trial_index), fps, arena, n);
    trial.x.reserve(frames * n);
    trial.y.reserve(frames * n);
    match &group {
        FishModel::BurstAndCoast(g) => burst_and_coast::simulate(g, shape, &mut rng, &mut trial),
        FishModel::TurningWalker(g) => turning_walker::simulate(g, shape, &mut rng, &mut trial),
    }
    trial
}

/// Label of the generator in `attributes.json`; the turning walker's is the label it had when it
/// was the only kind, so that its raw files stay byte for byte the same.
fn generator(kind: FishModelKind) -> &'static str {
    match kind {
        FishModelKind::BurstAndCoast => {
            "shoal reference fish model, burst-and-coast (docs/model.md section 9.2)"
        }
        FishModelKind::TurningWalker => "shoal reference fish model (docs/model.md section 9)",
    }
}

/// Writes `trial` (trial `trial_index` of the synthetic Control) as a tracker would, into `dir`
/// (created if missing): an idtracker.ai-style wide `trajectories.csv`
/// (`time,x1,y1,...,xN,yN`, time = frame / fps, positions in pixels at `settings.px_per_m`, no
/// flip, 3 decimals) and `attributes.json` (fps, scale, arena size in pixels, seed, marked
/// synthetic).
///
/// Each agent-frame is dropped (both coordinates `nan`) with probability
/// `settings.drop_fraction`; the others get independent Gaussian noise of `settings.noise_sd`
/// metres on each coordinate. Drops and noise come from their own stream,
/// `rng_for("synth-raw", [seed, trial_index])`, so they do not change the trajectories. Each file
/// is written to a temporary file in `dir` and renamed, so a reader never sees half a file.
pub fn write_raw(
    trial: &Trial,
    dir: &Path,
    settings: &SynthSettings,
    trial_index: usize,
) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let scale = settings.px_per_m;
    let mut rng = rng_for("synth-raw", &[settings.seed, trial_index as u64]);
    let mut table = String::with_capacity(trial.n_frames() * (8 + 20 * trial.n_agents));
    table.push_str("time");
    for agent in 1..=trial.n_agents {
        // Writing to a String cannot fail.
        let _ = write!(table, ",x{agent},y{agent}");
    }
    table.push('\n');
    for t in 0..trial.n_frames() {
        let _ = write!(table, "{:.3}", t as f64 / trial.fps);
        let (xs, ys) = trial.frame(t);
        for (&x, &y) in xs.iter().zip(ys) {
            // Every agent-frame draws the same three numbers, dropped or not, so one drop does
            // not shift the noise of all later detections.
            let dropped = rng.gen::<f64>() < settings.drop_fraction;
            let noise_x: f64 = rng.sample(StandardNormal);
            let noise_y: f64 = rng.sample(StandardNormal);
            if dropped {
                table.push_str(",nan,nan");
            } else {
                let px = (x + settings.noise_sd * noise_x) * scale;
                let py = (y + settings.noise_sd * noise_y) * scale;
                let _ = write!(table, ",{px:.3},{py:.3}");
            }
        }
        table.push('\n');
    }
    crate::atomic::write_atomic(&dir.join("trajectories.csv"), table.as_bytes())?;

    let attributes = serde_json::json!({
        "frames_per_second": trial.fps,
        "synthetic": true,
        "generator": generator(settings.model.kind()),
        "seed": settings.seed,
        "trial_index": trial_index,
        "agents": trial.n_agents,
        "frames": trial.n_frames(),
        "px_per_m": scale,
        "width": trial.arena.width * scale,
        "height": trial.arena.height * scale,
        "group_parameters": group_parameters(settings, trial_index).parameters_json(),
    });
    let json = serde_json::to_string_pretty(&attributes)
        .map_err(|e| Error::Other(format!("cannot serialise attributes.json: {e}")))?;
    crate::atomic::write_atomic(&dir.join("attributes.json"), json.as_bytes())
}

/// Simulates and writes every trial of the synthetic Control into `out_dir/trial-XX/` (trials in
/// parallel; each is deterministic from its own seeds, so the thread count does not matter) and
/// returns the folders in trial order.
pub fn generate_control(
    settings: &SynthSettings,
    arena: Arena,
    fps: f64,
    out_dir: &Path,
) -> Result<Vec<PathBuf>> {
    (0..settings.trials)
        .into_par_iter()
        .map(|trial_index| {
            let dir = out_dir.join(trial_name(trial_index));
            let trial = simulate_fish(settings, arena, fps, trial_index);
            write_raw(&trial, &dir, settings, trial_index)?;
            Ok(dir)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const ARENA: Arena = Arena { width: 1.0, height: 1.0 };

    fn small_settings(agents: usize, frames: usize) -> SynthSettings {
        SynthSettings { agents, frames, ..SynthSettings::default() }
    }

    fn kinds() -> [FishModel; 2] {
        [
            FishModel::BurstAndCoast(BurstAndCoastParams::default()),
            FishModel::TurningWalker(TurningWalkerParams::default()),
        ]
    }

    #[test]
    fn no_group_variation_keeps_the_model_parameters() {
        for model in kinds() {
            let model = match model {
                FishModel::BurstAndCoast(p) => {
                    FishModel::BurstAndCoast(BurstAndCoastParams { group_variation: 0.0, ..p })
                }
                FishModel::TurningWalker(p) => {
                    FishModel::TurningWalker(TurningWalkerParams { group_variation: 0.0, ..p })
                }
            };
            let settings = SynthSettings { model, ..small_settings(5, 10) };
            assert_eq!(group_parameters(&settings, 3), settings.model);
        }
    }

    #[test]
    fn group_parameters_keep_their_kind_and_differ_between_trials() {
        for model in kinds() {
            let settings = SynthSettings { model, ..small_settings(5, 10) };
            let (a, b) = (group_parameters(&settings, 0), group_parameters(&settings, 1));
            assert_eq!(a.kind(), settings.model.kind());
            assert_ne!(a, b);
        }
    }

    #[test]
    fn simulation_is_reproducible_and_stays_inside_the_arena() {
        for model in kinds() {
            let settings = SynthSettings { model, ..small_settings(5, 400) };
            let a = simulate_fish(&settings, ARENA, 15.0, 2);
            assert_eq!(a, simulate_fish(&settings, ARENA, 15.0, 2));
            assert_ne!(a.x, simulate_fish(&settings, ARENA, 15.0, 3).x);
            assert_eq!((a.n_frames(), a.n_agents, a.name.as_str()), (400, 5, "trial-02"));
            assert!(!a.has_gaps());
            assert!(a.x.iter().zip(&a.y).all(|(&x, &y)| ARENA.contains(x, y)));
            let (xs, ys) = a.frame(0);
            assert!(xs.iter().chain(ys).all(|&v| (0.05..=0.95).contains(&v)));
        }
    }

    #[test]
    fn the_generator_label_names_the_kind_and_its_section() {
        assert!(generator(FishModelKind::BurstAndCoast).contains("burst-and-coast"));
        assert!(generator(FishModelKind::BurstAndCoast).contains("section 9.2"));
        // The turning walker's label is the one it had as the only kind (its raw files are kept
        // byte for byte).
        assert_eq!(
            generator(FishModelKind::TurningWalker),
            "shoal reference fish model (docs/model.md section 9)"
        );
    }

    #[test]
    fn zero_frames_give_an_empty_trial() {
        for model in kinds() {
            let settings = SynthSettings { model, ..small_settings(5, 0) };
            assert_eq!(simulate_fish(&settings, ARENA, 15.0, 0).n_frames(), 0);
        }
    }

    fn sample_trial() -> Trial {
        let mut trial = Trial::new("trial-00", 10.0, ARENA, 2);
        trial.push_frame(&[0.1, 0.25], &[0.5, 0.75]);
        trial.push_frame(&[0.2, 0.125], &[0.625, 1.0]);
        trial
    }

    #[test]
    fn raw_file_without_noise_is_the_trial_in_pixels() {
        let dir = tempfile::tempdir().unwrap();
        let settings =
            SynthSettings { drop_fraction: 0.0, noise_sd: 0.0, ..SynthSettings::default() };
        write_raw(&sample_trial(), dir.path(), &settings, 0).unwrap();
        let csv = std::fs::read_to_string(dir.path().join("trajectories.csv")).unwrap();
        assert_eq!(
            csv,
            "time,x1,y1,x2,y2\n0.000,50.000,250.000,125.000,375.000\n\
             0.100,100.000,312.500,62.500,500.000\n"
        );
        let text = std::fs::read_to_string(dir.path().join("attributes.json")).unwrap();
        let json: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(json["frames_per_second"], 10.0);
        assert_eq!(json["synthetic"], true);
        assert_eq!(json["agents"], 2);
        assert_eq!((json["width"].as_f64(), json["height"].as_f64()), (Some(500.0), Some(500.0)));
        assert_eq!(json["px_per_m"], 500.0);
        assert_eq!(json["seed"], 0);
        assert!(json["generator"].as_str().unwrap().contains("docs/model.md section 9"));
        // Nothing but the two files (the temporary files were renamed).
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    }

    #[test]
    fn dropped_detections_are_nan_and_noise_is_reproducible() {
        let dir = tempfile::tempdir().unwrap();
        let all_dropped = SynthSettings { drop_fraction: 1.0, ..SynthSettings::default() };
        write_raw(&sample_trial(), dir.path(), &all_dropped, 0).unwrap();
        let csv = std::fs::read_to_string(dir.path().join("trajectories.csv")).unwrap();
        assert!(csv.ends_with("0.100,nan,nan,nan,nan\n"), "{csv}");

        let noisy = SynthSettings { drop_fraction: 0.0, ..SynthSettings::default() };
        let read = |index| {
            write_raw(&sample_trial(), dir.path(), &noisy, index).unwrap();
            std::fs::read_to_string(dir.path().join("trajectories.csv")).unwrap()
        };
        let (first, again, other) = (read(0), read(0), read(1));
        assert_eq!(first, again);
        assert_ne!(first, other);
        // 2 mm of noise is 1 px at 500 px/m: the first x (50 px) moves, but by a few px at most.
        let x1: f64 = first.lines().nth(1).unwrap().split(',').nth(1).unwrap().parse().unwrap();
        assert!(x1 != 50.0 && (x1 - 50.0).abs() < 6.0, "{x1}");
    }

    #[test]
    fn control_is_written_one_folder_per_trial() {
        let dir = tempfile::tempdir().unwrap();
        let settings = SynthSettings { trials: 2, frames: 20, ..SynthSettings::default() };
        let folders = generate_control(&settings, ARENA, 15.0, dir.path()).unwrap();
        assert_eq!(folders, [dir.path().join("trial-00"), dir.path().join("trial-01")]);
        let csv = std::fs::read_to_string(folders[1].join("trajectories.csv")).unwrap();
        assert_eq!(csv.lines().count(), 21);
    }
}
