//! Validated, typed settings: what the stages receive. Built once from the merged raw
//! configuration; every out-of-range value is reported with its key path and line.
//!
//! Validation happens once, in the library ([`crate::validate`]): this module turns the raw
//! values into the typed settings (names into enums, whole numbers into counts held to
//! [`LIMITS`]), then calls each module's `validate` (metrics, clean, sim, calibrate with every
//! method's settings, stats, slurm) and adds the file, the line and the full key to its error.
//! It checks itself only what no one module owns: the arena, the sources, the synthetic model,
//! rules across tables (`mixed.robots < sim.agents`) and the memory estimates. The stages and
//! commands trust the settings they receive and do not check them again.

use super::load::MergedConfig;
use super::raw::{RawArena, RawBinSpec, RawConfig, RawHoldout, RawSource, RawSynthModel};
use super::slurm::SlurmSettings;
use crate::calibrate::{self, CalibrateSettings, MethodName, ReevaluateSettings};
use crate::choice::Choice as _;
use crate::data::clean::CleanSettings;
use crate::data::synth::{
    BurstAndCoastParams, FishModel, FishModelKind, SynthSettings, TurningWalkerParams,
};
use crate::data::{Arena, Format, FormatName, LongColumns, SourceSpec, Units, UnitsName};
use crate::error::ConfigError;
use crate::metrics::{BinSpec, MetricsSettings};
use crate::sim::{CheckedSim, Precision, SimSettings};
use crate::stats::StatsSettings;
use crate::validate::{self, Checked, SettingsError};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The largest value each whole-number key accepts: beyond it a run would exhaust memory or
/// never end (a billion runs, bins, agents), so the value is refused with its key and line
/// instead. Each is far above the paper's protocol; the README lists them.
pub const LIMITS: &[(&str, i64)] = &[
    ("synth.trials", 1_000),
    ("synth.agents", 100),
    ("synth.frames", 2_000_000),
    ("clean.max_gap", 10_000_000),
    ("clean.min_trial_frames", 10_000_000),
    ("clean.smoothing_window", 10_001),
    ("metrics.bins.D.bins", 100_000),
    ("metrics.bins.L.bins", 100_000),
    ("metrics.bins.P.bins", 100_000),
    ("metrics.bins.E.bins", 1_000),
    ("metrics.bins.A.bins", 100_000),
    ("metrics.bins.W.bins", 100_000),
    ("sim.agents", 100),
    ("sim.hidden", 1_000),
    ("sim.frames", 2_000_000),
    ("calibrate.runs", 1_000),
    ("calibrate.budget", 100_000_000),
    ("calibrate.batch", 100_000),
    ("calibrate.map_elites.initial_batch", 1_000_000),
    ("calibrate.map_elites.centroids", 100_000),
    ("calibrate.map_elites.kmeans_samples", 10_000_000),
    ("calibrate.cma_es.population", 100_000),
    ("calibrate.nsga3.population", 10_000),
    ("calibrate.nsga3.divisions", 100),
    ("evaluate.repeats", 10_000),
    ("mixed.robots", 99),
    ("figures.trajectory_agent", 99),
];

/// The most memory that the largest structures a configuration implies may take (the CMA-ES
/// covariance, the NSGA-III reference points, one trial's positions); checked up front.
pub const MAX_MEMORY_BYTES: u64 = 8 << 30;

/// The largest turning rate gamma of the reference fish models (rad/s): far beyond any fish
/// (the defaults are 2 to 4), and small enough that no sum of the terms overflows.
const MAX_TURNING_RATE: f64 = 1e4;

/// Frames x agents of one synthetic or simulated trial at most (160 MB of f64 positions).
pub const MAX_TRIAL_POSITIONS: u64 = 10_000_000;

fn limit_of(key: &str) -> Option<i64> {
    LIMITS.iter().find(|(k, _)| *k == key).map(|&(_, v)| v)
}

/// A byte count for messages (`4.2 GB`).
fn bytes_text(bytes: u64) -> String {
    let b = bytes as f64;
    if b >= 1e9 {
        format!("{:.1} GB", b / 1e9)
    } else {
        format!("{:.0} MB", b / 1e6)
    }
}

/// Whether a source name is a plain identifier: it names artefact files
/// (`derived/clean/<name>-<trial>.csv`), so it must not hold a path separator or `..`.
pub fn is_plain_identifier(name: &str) -> bool {
    let mut chars = name.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphanumeric())
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        && name.len() <= 64
}

/// Which Control trials are held out of the reference that calibration fits (`control.holdout`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Holdout {
    /// None: every trial is in the reference (the paper).
    None,
    /// This many trials, drawn with a seed among the cleaned trials.
    Count {
        /// How many.
        count: usize,
        /// Seed of the draw.
        seed: u64,
    },
    /// These trials, by name (the cleaned trial's file stem).
    Names(Vec<String>),
}

impl Holdout {
    /// Whether any trial is held out.
    pub fn enabled(&self) -> bool {
        !matches!(self, Holdout::None)
    }

    /// Splits `names` into (training, held out), each in the order of `names`. Errors when a
    /// named trial is not among them, or when no trial would be left for training.
    pub fn split(&self, names: &[String]) -> crate::Result<(Vec<usize>, Vec<usize>)> {
        let held: Vec<usize> = match self {
            Holdout::None => Vec::new(),
            Holdout::Count { count, seed } => {
                if *count >= names.len() {
                    return Err(crate::Error::Usage(format!(
                        "control.holdout = {count}, but the Control has {} trial(s): at least \
                         one must stay for training",
                        names.len()
                    )));
                }
                use rand::seq::SliceRandom;
                let mut order: Vec<usize> = (0..names.len()).collect();
                order.shuffle(&mut crate::seed::rng_for("holdout", &[*seed]));
                let mut held = order[..*count].to_vec();
                held.sort_unstable();
                held
            }
            Holdout::Names(wanted) => {
                let mut held = Vec::new();
                for w in wanted {
                    match names.iter().position(|n| n == w) {
                        Some(i) => held.push(i),
                        None => {
                            return Err(crate::Error::Usage(format!(
                                "control.holdout names trial `{w}`, which is not a cleaned \
                                 Control trial; the trials are: {}",
                                names.join(", ")
                            )))
                        }
                    }
                }
                held.sort_unstable();
                held.dedup();
                if held.len() >= names.len() {
                    return Err(crate::Error::Usage(
                        "control.holdout holds out every Control trial: at least one must stay \
                         for training"
                            .into(),
                    ));
                }
                held
            }
        };
        let train = (0..names.len()).filter(|i| !held.contains(i)).collect();
        Ok((train, held))
    }
}

/// Evaluate-stage settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvaluateSettings {
    /// Fresh trials per best genome.
    pub repeats: usize,
    /// First seed of the fresh trials.
    pub seed: u64,
}

/// The `mixed` stage (`[mixed]`): each method's best controller drives `robots` robots in place
/// of recorded fish.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MixedSettings {
    /// Robots K per recording, in place of fish 0 .. K-1; 0: the stage is off.
    pub robots: usize,
    /// The recordings, as data sources read and cleaned like the Control's; empty: the cleaned
    /// Control trials.
    pub trials: Vec<ControlSource>,
}

impl MixedSettings {
    /// Whether the `mixed` stage runs.
    pub fn enabled(&self) -> bool {
        self.robots > 0
    }
}

/// Figure settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FigureSettings {
    /// Seconds of trajectory in figure 1.
    pub trajectory_seconds: f64,
    /// Agent shown in figure 1.
    pub trajectory_agent: usize,
}

/// One Control data source: the spec (with its file list still to be resolved) and its globs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControlSource {
    /// The source; `files` is empty until [`ControlSource::resolve`].
    pub spec: SourceSpec,
    /// File globs, relative to the configuration's directory.
    pub patterns: Vec<String>,
}

impl ControlSource {
    /// Expands the globs (sorted, deduplicated) into `spec.files`.
    pub fn resolve(&self, root: &Path) -> crate::Result<SourceSpec> {
        let mut files = Vec::new();
        for pattern in &self.patterns {
            let full = root.join(pattern);
            let full = full.to_string_lossy();
            let paths = glob::glob(&full).map_err(|e| {
                crate::Error::Usage(format!(
                    "source `{}`: bad file pattern `{pattern}`: {e}",
                    self.spec.name
                ))
            })?;
            for p in paths.flatten() {
                if p.is_file() {
                    files.push(p);
                }
            }
        }
        files.sort();
        files.dedup();
        let mut spec = self.spec.clone();
        spec.files = files;
        Ok(spec)
    }
}

/// Every validated setting of the pipeline.
#[derive(Debug, Clone)]
pub struct Settings {
    /// The profile in effect.
    pub profile: String,
    /// The configuration file, `None` for the embedded default.
    pub config_file: Option<PathBuf>,
    /// Directory that relative paths are resolved against.
    pub root: PathBuf,
    /// The arena.
    pub arena: Arena,
    /// Frame rate of the pipeline.
    pub fps: f64,
    /// Control sources.
    pub control: Vec<ControlSource>,
    /// Leave-one-out scoring of the control trials.
    pub leave_one_out: bool,
    /// Control trials held out of the calibration's reference.
    pub holdout: Holdout,
    /// Synthetic Control generator.
    pub synth: SynthSettings,
    /// Where the synthetic raw files go (relative to `root`).
    pub synth_out_dir: PathBuf,
    /// Cleaning.
    pub clean: CleanSettings,
    /// Metrics.
    pub metrics: MetricsSettings,
    /// Simulator, checked against [`Settings::arena`] and [`Settings::fps`].
    pub sim: CheckedSim,
    /// Calibration.
    pub calibrate: CalibrateSettings,
    /// Evaluation of the bests.
    pub evaluate: EvaluateSettings,
    /// Robots among recorded fish.
    pub mixed: MixedSettings,
    /// Statistics.
    pub stats: StatsSettings,
    /// Figures.
    pub figures: FigureSettings,
    /// Report title.
    pub report_title: String,
    /// `shoal slurm submit` (pipeline.toml `[slurm]`).
    pub slurm: SlurmSettings,
    /// The effective merged configuration (profile applied, without `profiles`), as JSON, for
    /// `--set` and the profile's overrides (stage fingerprints come from the typed settings,
    /// [`crate::pipeline::Params`]).
    pub effective: serde_json::Value,
    /// The values of the user's file that the profile replaces (`run` and `status` say so).
    pub profile_overrides: Vec<super::load::ProfileOverride>,
    /// Whether `metrics.bins.W.range` was set; otherwise it follows the arena,
    /// [0, min(W, H) / 2] (see [`Settings::metrics_for`]).
    pub wall_range_explicit: bool,
}

impl Settings {
    /// Whether any Control source is the synthetic one.
    pub fn control_is_synthetic(&self) -> bool {
        self.control.iter().any(|s| s.spec.synthetic)
    }

    /// The value of a dotted key of the effective configuration (for fingerprints).
    pub fn effective_value(&self, key: &str) -> Option<&serde_json::Value> {
        key.split('.').try_fold(&self.effective, |v, k| v.get(k))
    }

    /// Loads, merges and validates the configuration (see [`super::load::load_merged`]).
    pub fn load(
        path: Option<&Path>,
        profile: Option<&str>,
        overrides: &[String],
    ) -> Result<Settings, ConfigError> {
        let merged = super::load::load_merged(path, profile, overrides)?;
        Settings::validate(&merged)
    }

    /// The embedded default configuration with `profile` (`paper` gives every default of
    /// docs/model.md), ignoring any `pipeline.toml` in the current directory.
    pub fn embedded(profile: &str) -> Result<Settings, ConfigError> {
        Settings::validate(&super::load::load_embedded(profile)?)
    }

    /// Validates a merged configuration. Every value of the user's file is validated, also
    /// those the profile replaces ([`MergedConfig::file_only`]).
    pub fn validate(merged: &MergedConfig) -> Result<Settings, ConfigError> {
        if let Some(file_only) = &merged.file_only {
            if let Err(e) = (Validator { merged: file_only }).settings() {
                // A check across keys that fails only for keys the file does not set (the
                // paper's values beside the file's) is not the file's fault.
                if e.key.is_empty() || file_only.file_sets(&e.key) {
                    return Err(e);
                }
            }
        }
        Validator { merged }.settings()
    }

    /// The metrics settings for trials in `arena`: those of the configuration, with the `W`
    /// range following `arena` unless `metrics.bins.W.range` was set (docs/model.md section 3).
    pub fn metrics_for(&self, arena: Arena) -> MetricsSettings {
        let mut m = self.metrics.clone();
        if !self.wall_range_explicit {
            m.wall = BinSpec { bins: m.wall.bins, lo: 0.0, hi: default_wall_hi(arena) };
        }
        m
    }
}

/// The upper end of the default `W` range: min(W, H) / 2, the largest distance to a wall.
pub fn default_wall_hi(arena: Arena) -> f64 {
    arena.width.min(arena.height) / 2.0
}

struct Validator<'a> {
    merged: &'a MergedConfig,
}

impl Validator<'_> {
    fn err(&self, key: &str, message: impl Into<String>) -> ConfigError {
        self.merged.error(key, message)
    }

    /// A rule of [`crate::validate`] applied to a key the configuration checks itself.
    fn check(&self, key: &str, v: f64, rule: fn(&str, f64) -> Checked) -> Result<f64, ConfigError> {
        rule(key, v).map_err(|e| self.err(&e.key, e.message))?;
        Ok(v)
    }

    fn positive(&self, key: &str, v: f64) -> Result<f64, ConfigError> {
        self.check(key, v, validate::positive)
    }

    fn non_negative(&self, key: &str, v: f64) -> Result<f64, ConfigError> {
        self.check(key, v, validate::non_negative)
    }

    /// A module's validation error, its key inside `table`, located in the file.
    fn delegated(&self, table: &str, e: SettingsError) -> ConfigError {
        let e = e.within(table);
        self.err(&e.key, e.message)
    }

    /// A whole number, at least `min` and at most shoal's limit for `key` ([`LIMITS`]).
    fn count(&self, key: &str, v: i64, min: i64) -> Result<usize, ConfigError> {
        if v < min {
            return Err(self.err(key, format!("expected a whole number >= {min}, found {v}")));
        }
        match limit_of(key) {
            Some(max) if v > max => Err(self.err(
                key,
                format!(
                    "expected a whole number <= {max}, found {v}; {max} is shoal's upper \
                     limit for this key (see README, Limits)"
                ),
            )),
            _ => Ok(v as usize),
        }
    }

    /// A whole number whose rules are its module's `validate` (held to shoal's limits here).
    fn whole(&self, key: &str, v: i64) -> Result<usize, ConfigError> {
        self.count(key, v, 0)
    }

    /// Refuses an estimate of memory above [`MAX_MEMORY_BYTES`] at `key`.
    fn memory(&self, key: &str, bytes: u64, what: &str) -> Result<(), ConfigError> {
        if bytes <= MAX_MEMORY_BYTES {
            return Ok(());
        }
        Err(self.err(
            key,
            format!(
                "{what} would need about {} of memory (estimate), above shoal's limit of {}",
                bytes_text(bytes),
                bytes_text(MAX_MEMORY_BYTES)
            ),
        ))
    }

    /// Refuses trials of more than [`MAX_TRIAL_POSITIONS`] positions at `key`.
    fn trial_size(&self, key: &str, frames: usize, agents: usize) -> Result<(), ConfigError> {
        let positions = frames as u64 * agents as u64;
        if positions <= MAX_TRIAL_POSITIONS {
            return Ok(());
        }
        Err(self.err(
            key,
            format!(
                "{frames} frames x {agents} agents is {positions} positions per trial (about {} \
                 as f64), above shoal's limit of {MAX_TRIAL_POSITIONS}",
                bytes_text(positions * 16)
            ),
        ))
    }

    fn one_of<'s>(&self, key: &str, v: &'s str, allowed: &[&str]) -> Result<&'s str, ConfigError> {
        if allowed.contains(&v) {
            Ok(v)
        } else {
            Err(self.err(key, format!("expected one of {allowed:?}, found \"{v}\"")))
        }
    }

    /// `v` finite within `[lo, hi]`.
    fn within(&self, key: &str, v: f64, lo: f64, hi: f64) -> Result<f64, ConfigError> {
        if v.is_finite() && (lo..=hi).contains(&v) {
            Ok(v)
        } else {
            Err(self.err(key, format!("expected a number in [{lo}, {hi}], found {v}")))
        }
    }

    /// `v` finite, > 0 and at most `hi`.
    fn positive_at_most(&self, key: &str, v: f64, hi: f64) -> Result<f64, ConfigError> {
        if v.is_finite() && v > 0.0 && v <= hi {
            Ok(v)
        } else {
            Err(self.err(key, format!("expected a number in (0, {hi}], found {v}")))
        }
    }

    /// `[synth.model]`: the kind, and the table named after it (docs/model.md sections 9.2 and
    /// 9.3). A key of the other kind's table that differs from the embedded default (set by the
    /// file, a profile or `--set`) would be silently unused, so it is refused by name.
    fn fish_model(&self, m: &RawSynthModel, arena: &RawArena) -> Result<FishModel, ConfigError> {
        let kind: FishModelKind = self.choice("synth.model.kind", &m.kind)?;
        let defaults: toml::Table = toml::from_str(super::load::DEFAULT_CONFIG)
            .map_err(|e| self.err("", format!("the embedded pipeline.toml does not parse: {e}")))?;
        let table = |t: &toml::Table, kind: FishModelKind| -> Option<toml::Table> {
            t.get("synth")?.get("model")?.get(kind.word())?.as_table().cloned()
        };
        for other in FishModelKind::ALL.iter().copied().filter(|&k| k != kind) {
            let set = table(&self.merged.effective, other).unwrap_or_default();
            let default = table(&defaults, other).unwrap_or_default();
            if let Some((key, _)) = set.iter().find(|(key, value)| default.get(*key) != Some(value))
            {
                return Err(self.err(
                    &format!("synth.model.{}.{key}", other.word()),
                    format!(
                        "a key of the {} model, but synth.model.kind = \"{}\": set \
                         synth.model.kind = \"{}\" to use it, or remove it",
                        other.word(),
                        kind.word(),
                        other.word()
                    ),
                ));
            }
        }
        let k = |name: &str| format!("synth.model.{}.{name}", kind.word());
        let field_of_view = |v: f64| self.within(&k("field_of_view_deg"), v, 0.0, 180.0);
        let group_variation = |v: f64| {
            if (0.0..1.0).contains(&v) {
                Ok(v)
            } else {
                Err(self.err(&k("group_variation"), "expected a number in [0, 1)"))
            }
        };
        Ok(match kind {
            FishModelKind::TurningWalker => {
                let m = &m.turning_walker;
                FishModel::TurningWalker(TurningWalkerParams {
                    median_speed: self.positive(&k("median_speed"), m.median_speed)?,
                    sigma_log_speed: self.non_negative(&k("sigma_log_speed"), m.sigma_log_speed)?,
                    tau: self.positive(&k("tau"), m.tau)?,
                    gamma_wall: self.within(
                        &k("gamma_wall"),
                        m.gamma_wall,
                        0.0,
                        MAX_TURNING_RATE,
                    )?,
                    wall_length: self.positive(&k("wall_length"), m.wall_length)?,
                    gamma_att: self.within(&k("gamma_att"), m.gamma_att, 0.0, MAX_TURNING_RATE)?,
                    d_sat: self.positive(&k("d_sat"), m.d_sat)?,
                    r_att: self.non_negative(&k("r_att"), m.r_att)?,
                    gamma_rep: self.within(&k("gamma_rep"), m.gamma_rep, 0.0, MAX_TURNING_RATE)?,
                    d_rep: self.non_negative(&k("d_rep"), m.d_rep)?,
                    gamma_ali: self.within(&k("gamma_ali"), m.gamma_ali, 0.0, MAX_TURNING_RATE)?,
                    r_ali: self.non_negative(&k("r_ali"), m.r_ali)?,
                    sigma_heading: self.non_negative(&k("sigma_heading"), m.sigma_heading)?,
                    field_of_view_deg: field_of_view(m.field_of_view_deg)?,
                    group_variation: group_variation(m.group_variation)?,
                })
            }
            FishModelKind::BurstAndCoast => {
                let m = &m.burst_and_coast;
                // Upper bounds keep every interval, speed and noise finite: an interval is
                // kick_s * exp(kick_sd * xi) * refuge_wait, a speed v_kick * exp(v_sd * xi).
                let [rx, ry] = m.refuge;
                if !(rx.is_finite()
                    && ry.is_finite()
                    && (0.0..=arena.width).contains(&rx)
                    && (0.0..=arena.height).contains(&ry))
                {
                    return Err(self.err(
                        &k("refuge"),
                        format!(
                            "expected a point of the arena [0, {}] x [0, {}] (m), found [{rx}, {ry}]",
                            arena.width, arena.height
                        ),
                    ));
                }
                FishModel::BurstAndCoast(BurstAndCoastParams {
                    kick_s: self.positive_at_most(&k("kick_s"), m.kick_s, 3600.0)?,
                    kick_sd: self.within(&k("kick_sd"), m.kick_sd, 0.0, 5.0)?,
                    v_kick: self.positive_at_most(&k("v_kick"), m.v_kick, 100.0)?,
                    v_sd: self.within(&k("v_sd"), m.v_sd, 0.0, 5.0)?,
                    tau_c: self.positive_at_most(&k("tau_c"), m.tau_c, 3600.0)?,
                    sigma_coast: self.within(&k("sigma_coast"), m.sigma_coast, 0.0, 100.0)?,
                    sigma_heading: self.within(&k("sigma_heading"), m.sigma_heading, 0.0, 100.0)?,
                    refuge: [rx, ry],
                    r_refuge: self.positive_at_most(&k("r_refuge"), m.r_refuge, 1e6)?,
                    refuge_wait: self.positive_at_most(&k("refuge_wait"), m.refuge_wait, 1000.0)?,
                    refuge_speed: self.positive_at_most(
                        &k("refuge_speed"),
                        m.refuge_speed,
                        1000.0,
                    )?,
                    gamma_wall: self.within(
                        &k("gamma_wall"),
                        m.gamma_wall,
                        0.0,
                        MAX_TURNING_RATE,
                    )?,
                    wall_length: self.positive(&k("wall_length"), m.wall_length)?,
                    gamma_att: self.within(&k("gamma_att"), m.gamma_att, 0.0, MAX_TURNING_RATE)?,
                    d_sat: self.positive(&k("d_sat"), m.d_sat)?,
                    r_att: self.non_negative(&k("r_att"), m.r_att)?,
                    gamma_rep: self.within(&k("gamma_rep"), m.gamma_rep, 0.0, MAX_TURNING_RATE)?,
                    d_rep: self.non_negative(&k("d_rep"), m.d_rep)?,
                    gamma_ali: self.within(&k("gamma_ali"), m.gamma_ali, 0.0, MAX_TURNING_RATE)?,
                    r_ali: self.non_negative(&k("r_ali"), m.r_ali)?,
                    field_of_view_deg: field_of_view(m.field_of_view_deg)?,
                    group_variation: group_variation(m.group_variation)?,
                })
            }
        })
    }

    /// The value of an enum named `v`, by the names the command line accepts too.
    fn choice<T: crate::choice::Choice>(&self, key: &str, v: &str) -> Result<T, ConfigError> {
        T::from_word(v).ok_or_else(|| {
            let allowed = T::words();
            self.err(key, format!("expected one of {allowed:?}, found \"{v}\""))
        })
    }

    /// A bin spec as written; its rules are [`BinSpec::validate`]'s.
    fn bin_spec(&self, key: &str, raw: &RawBinSpec) -> Result<BinSpec, ConfigError> {
        let bins = self.whole(&format!("{key}.bins"), raw.bins)?;
        let Some([lo, hi]) = raw.range else {
            return Err(self.err(&format!("{key}.range"), "expected a range [lo, hi]"));
        };
        Ok(BinSpec { bins, lo, hi })
    }

    fn settings(&self) -> Result<Settings, ConfigError> {
        let raw: &RawConfig = &self.merged.raw;
        let arena = Arena {
            width: self.positive("arena.width", raw.arena.width)?,
            height: self.positive("arena.height", raw.arena.height)?,
        };
        let fps = self.positive("arena.fps", raw.arena.fps)?;
        let root = self
            .merged
            .file
            .as_ref()
            .and_then(|f| f.parent().map(Path::to_path_buf))
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or_else(|| PathBuf::from("."));

        if raw.control.sources.is_empty() {
            return Err(self.err("control.sources", "expected at least one Control source"));
        }
        let control = raw
            .control
            .sources
            .iter()
            .enumerate()
            .map(|(i, s)| self.source("control.sources", i, s))
            .collect::<Result<Vec<_>, _>>()?;
        self.unique_names("control.sources", &control)?;

        let s = &raw.synth;
        let model = self.fish_model(&s.model, &raw.arena)?;
        let synth = SynthSettings {
            trials: self.count("synth.trials", s.trials, 1)?,
            agents: self.count("synth.agents", s.agents, 1)?,
            frames: self.count("synth.frames", s.frames, 2)?,
            seed: self.count("synth.seed", s.seed, 0)? as u64,
            drop_fraction: {
                let v = s.drop_fraction;
                if (0.0..0.5).contains(&v) {
                    v
                } else {
                    return Err(self.err("synth.drop_fraction", "expected a fraction in [0, 0.5)"));
                }
            },
            noise_sd: self.non_negative("synth.noise_sd", s.noise_sd)?,
            px_per_m: self.positive("synth.px_per_m", s.px_per_m)?,
            margin: {
                let half = 0.5 * raw.arena.width.min(raw.arena.height);
                let v = s.model.margin;
                if v.is_finite() && v >= 0.0 && v < half {
                    v
                } else {
                    return Err(self.err(
                        "synth.model.margin",
                        format!("expected a distance in [0, {half}) m (half the arena's side), found {v}"),
                    ));
                }
            },
            model,
        };
        if s.out_dir.trim().is_empty() {
            return Err(self.err("synth.out_dir", "expected a directory path"));
        }
        let out_dir = Path::new(&s.out_dir);
        if out_dir.is_absolute()
            || out_dir.components().any(|c| matches!(c, std::path::Component::ParentDir))
        {
            return Err(self.err(
                "synth.out_dir",
                format!(
                    "expected a folder inside the project (relative, without `..`), found \
                     \"{}\"",
                    s.out_dir
                ),
            ));
        }
        self.trial_size("synth.frames", synth.frames, synth.agents)?;

        let c = &raw.clean;
        let clean = CleanSettings {
            max_speed: c.max_speed,
            max_gap: self.whole("clean.max_gap", c.max_gap)?,
            min_trial_frames: self.whole("clean.min_trial_frames", c.min_trial_frames)?,
            smoothing_window: self.whole("clean.smoothing_window", c.smoothing_window)?,
        };
        clean.validate().map_err(|e| self.delegated("clean", e))?;

        let b = &raw.metrics.bins;
        let metrics = MetricsSettings {
            s_min: raw.metrics.s_min,
            distance: self.bin_spec("metrics.bins.D", &b.D)?,
            speed: self.bin_spec("metrics.bins.L", &b.L)?,
            polarisation: self.bin_spec("metrics.bins.P", &b.P)?,
            presence_x: self.whole("metrics.bins.E.bins", b.E.bins[0])?,
            presence_y: self.whole("metrics.bins.E.bins", b.E.bins[1])?,
            angular_speed: self.bin_spec("metrics.bins.A", &b.A)?,
            wall: match b.W.range {
                Some(_) => self.bin_spec("metrics.bins.W", &b.W)?,
                None => BinSpec {
                    bins: self.whole("metrics.bins.W.bins", b.W.bins)?,
                    lo: 0.0,
                    hi: default_wall_hi(arena),
                },
            },
            leave_one_out: raw.control.leave_one_out,
        };
        metrics.validate().map_err(|e| self.delegated("metrics", e))?;

        let sm = &raw.sim;
        // Whole numbers are converted (and held to shoal's limits) here; the simulator's own
        // rules are SimSettings::check's, with the file, line and key added.
        let sim = SimSettings {
            agents: self.count("sim.agents", sm.agents, 0)?,
            hidden: self.count("sim.hidden", sm.hidden, 0)?,
            v_max: sm.v_max,
            dv_max: sm.dv_max,
            omega_max: sm.omega_max,
            domega_max: sm.domega_max,
            margin: sm.margin,
            // Three frames: the pipeline's metrics need two steps (an angular speed).
            frames: self.count("sim.frames", sm.frames, 3)?,
            precision: self.choice::<Precision>("sim.precision", &sm.precision)?,
        };
        let sim = sim.check(arena, fps).map_err(|e| self.err(e.key, e.message))?;
        self.trial_size("sim.frames", sim.frames, sim.agents)?;

        let calibrate = self.calibrate(sim.genome_len())?;

        let e = &raw.evaluate;
        let evaluate = EvaluateSettings {
            repeats: self.count("evaluate.repeats", e.repeats, 1)?,
            seed: self.count("evaluate.seed", e.seed, 0)? as u64,
        };
        let st = &raw.stats;
        let stats = StatsSettings {
            alternative: self.choice("stats.alternative", &st.alternative)?,
            method: self.choice("stats.method", &st.method)?,
            alpha: st.alpha,
            correction: self
                .one_of("stats.correction", &st.correction, &crate::stats::Correction::NAMES)?
                .parse()
                .map_err(|e: crate::Error| self.err("stats.correction", e.to_string()))?,
        };
        stats.validate().map_err(|e| self.delegated("stats", e))?;
        let f = &raw.figures;
        let figures = FigureSettings {
            trajectory_seconds: self
                .positive("figures.trajectory_seconds", f.trajectory_seconds)?,
            trajectory_agent: self.count("figures.trajectory_agent", f.trajectory_agent, 0)?,
        };
        let mixed = self.mixed(&raw.mixed)?;
        if mixed.robots >= sim.agents {
            return Err(self.err(
                "mixed.robots",
                format!(
                    "expected at most sim.agents - 1 = {} robot(s): the controller sees {} agents, \
                     and each mixed group keeps at least one recorded fish",
                    sim.agents - 1,
                    sim.agents
                ),
            ));
        }
        if figures.trajectory_agent >= sim.agents {
            return Err(
                self.err("figures.trajectory_agent", "expected an agent index < sim.agents")
            );
        }

        let effective = serde_json::to_value(&self.merged.effective)
            .map_err(|e| self.err("", format!("cannot represent the configuration: {e}")))?;
        Ok(Settings {
            profile: self.merged.profile.clone(),
            config_file: self.merged.file.clone(),
            root,
            arena,
            fps,
            control,
            leave_one_out: raw.control.leave_one_out,
            holdout: self.holdout()?,
            synth,
            synth_out_dir: PathBuf::from(&s.out_dir),
            clean,
            metrics,
            sim,
            calibrate,
            evaluate,
            mixed,
            stats,
            figures,
            report_title: raw.report.title.clone(),
            slurm: self.slurm(&raw.slurm)?,
            effective,
            profile_overrides: self.merged.profile_overrides.clone(),
            wall_range_explicit: b.W.range.is_some(),
        })
    }

    /// The Slurm settings as written; their rules are [`SlurmSettings::validate`]'s.
    fn slurm(&self, r: &super::raw::RawSlurm) -> Result<SlurmSettings, ConfigError> {
        let grace = self.whole("slurm.signal_grace_s", r.signal_grace_s)?;
        let slurm = SlurmSettings {
            partition: r.partition.clone(),
            account: r.account.clone(),
            qos: r.qos.clone(),
            time: r.time.clone(),
            cpus_per_task: self.whole("slurm.cpus_per_task", r.cpus_per_task)?,
            mem: r.mem.clone(),
            array_parallelism: self.whole("slurm.array_parallelism", r.array_parallelism)?,
            // Beyond u32, the value is refused by validate as above 65535 all the same.
            signal_grace_s: u32::try_from(grace).unwrap_or(u32::MAX),
            sbatch: r.sbatch.clone(),
            setup: r.setup.clone(),
            shoal: r.shoal.clone(),
        };
        slurm.validate().map_err(|e| self.delegated("slurm", e))?;
        Ok(slurm)
    }

    fn holdout(&self) -> Result<Holdout, ConfigError> {
        let c = &self.merged.raw.control;
        let seed = self.count("control.holdout_seed", c.holdout_seed, 0)? as u64;
        Ok(match &c.holdout {
            RawHoldout::Count(0) => Holdout::None,
            RawHoldout::Count(n) => {
                Holdout::Count { count: self.count("control.holdout", *n, 0)?, seed }
            }
            RawHoldout::Names(names) if names.is_empty() => Holdout::None,
            RawHoldout::Names(names) => {
                if let Some(bad) = names.iter().find(|n| n.trim().is_empty()) {
                    return Err(self
                        .err("control.holdout", format!("expected trial names, found \"{bad}\"")));
                }
                Holdout::Names(names.clone())
            }
        })
    }

    /// Refuses two sources of `table` with one name.
    fn unique_names(&self, table: &str, sources: &[ControlSource]) -> Result<(), ConfigError> {
        for (i, source) in sources.iter().enumerate() {
            if let Some(j) = sources[..i].iter().position(|o| o.spec.name == source.spec.name) {
                return Err(self.err(
                    &format!("{table}[{i}].name"),
                    format!(
                        "name \"{}\" is also the name of source {j}: trials are named after \
                         their source, so two sources with one name would overwrite each \
                         other's trials",
                        source.spec.name
                    ),
                ));
            }
        }
        Ok(())
    }

    fn mixed(&self, raw: &super::raw::RawMixed) -> Result<MixedSettings, ConfigError> {
        let robots = self.count("mixed.robots", raw.robots, 0)?;
        let trials = raw
            .trials
            .iter()
            .enumerate()
            .map(|(i, s)| {
                if s.synthetic {
                    return Err(self.err(
                        &format!("mixed.trials[{i}].synthetic"),
                        "expected no synthetic source here: with `mixed.trials = []` the mixed \
                         stage uses the Control trials, synthetic or not",
                    ));
                }
                self.source("mixed.trials", i, s)
            })
            .collect::<Result<Vec<_>, _>>()?;
        self.unique_names("mixed.trials", &trials)?;
        Ok(MixedSettings { robots, trials })
    }

    fn source(&self, table: &str, i: usize, s: &RawSource) -> Result<ControlSource, ConfigError> {
        let key = |name: &str| format!("{table}[{i}].{name}");
        if s.name.trim().is_empty() {
            return Err(self.err(&key("name"), "expected a non-empty name"));
        }
        if !is_plain_identifier(&s.name) {
            return Err(self.err(
                &key("name"),
                format!(
                    "expected a plain identifier (letters, digits, `_` and `-`, starting with a \
                     letter or digit, at most 64 characters), found \"{}\": it names \
                     artefact files",
                    s.name
                ),
            ));
        }
        if s.files.is_empty() {
            return Err(self.err(&key("files"), "expected at least one file or glob"));
        }
        let name = self.choice::<FormatName>(&key("format"), &s.format)?;
        let columns = match &s.columns {
            Some(c) => LongColumns {
                frame: c.frame.clone(),
                id: c.id.clone(),
                x: c.x.clone(),
                y: c.y.clone(),
            },
            None => LongColumns::default(),
        };
        let format = name.with_columns(columns);
        if s.columns.is_some() && !matches!(format, Format::LongCsv(_)) {
            return Err(self.err(&key("columns"), "`columns` applies to format \"long-csv\" only"));
        }
        let units = match self.choice::<UnitsName>(&key("units"), &s.units)? {
            UnitsName::M => Units::Metres,
            UnitsName::Cm => Units::Centimetres,
            UnitsName::Px => {
                let Some(px) = s.px_per_m else {
                    return Err(self.err(&key("px_per_m"), "units = \"px\" needs px_per_m"));
                };
                Units::Pixels { px_per_m: self.positive(&key("px_per_m"), px)? }
            }
            UnitsName::Arena => {
                let Some([w, h]) = s.arena_size else {
                    return Err(self.err(&key("arena_size"), "units = \"arena\" needs arena_size"));
                };
                Units::ArenaSize {
                    width: self.positive(&key("arena_size"), w)?,
                    height: self.positive(&key("arena_size"), h)?,
                }
            }
        };
        let fps = match s.fps {
            Some(v) => Some(self.positive(&key("fps"), v)?),
            None => None,
        };
        let offset = s.offset.unwrap_or([0.0, 0.0]);
        if !offset.iter().all(|v| v.is_finite()) {
            return Err(self.err(&key("offset"), "expected two finite numbers"));
        }
        Ok(ControlSource {
            spec: SourceSpec {
                name: s.name.clone(),
                format,
                files: Vec::new(),
                units,
                fps,
                offset: (offset[0], offset[1]),
                flip_y: s.flip_y,
                synthetic: s.synthetic,
            },
            patterns: s.files.clone(),
        })
    }

    /// The calibrate settings as written (method names into their handles, whole numbers held
    /// to shoal's limits), each registered method's table checked by the method
    /// ([`calibrate::Method::check`]); the run's rules are [`CalibrateSettings::validate`]'s, and
    /// the memory estimates are checked here, on validated values.
    fn calibrate(&self, genome_len: usize) -> Result<CalibrateSettings, ConfigError> {
        let c = &self.merged.raw.calibrate;
        let mut methods = Vec::new();
        for (i, m) in c.methods.iter().enumerate() {
            let Some(method) = MethodName::parse(m) else {
                let names = MethodName::names();
                return Err(self.err(
                    &format!("calibrate.methods[{i}]"),
                    format!("expected one of {names:?}, found \"{m}\""),
                ));
            };
            methods.push(method);
        }
        let batch = self.whole("calibrate.batch", c.batch)?;
        let budget = self.whole("calibrate.budget", c.budget)?;
        let calibrate_error = |e: SettingsError| {
            let e = e.within("calibrate");
            self.err(&e.key, super::load::describe_serde_error(&e.message))
        };
        let whole = |key: &str, v: i64| {
            self.whole(&format!("calibrate.{key}"), v)
                .map_err(|e| SettingsError::new(key, e.message))
        };
        let run = calibrate::RunShape {
            budget,
            batch,
            domain: (c.domain[0], c.domain[1]),
            genome_len,
            whole: &whole,
        };
        let mut method_settings = Vec::new();
        for method in MethodName::all() {
            let table = method.method().table().and_then(|t| c.tables.get(t));
            let checked = method.method().check(table, &run).map_err(calibrate_error)?;
            method_settings.push((method, checked));
        }
        let settings = CalibrateSettings {
            methods,
            runs: self.whole("calibrate.runs", c.runs)? as u64,
            budget,
            batch,
            domain: (c.domain[0], c.domain[1]),
            checkpoint_every_s: c.checkpoint_every_s,
            simulations_per_eval: self
                .whole("calibrate.simulations_per_eval", c.simulations_per_eval)?,
            reevaluate: ReevaluateSettings {
                top: self.whole("calibrate.reevaluate.top", c.reevaluate.top)?,
                repeats: self.whole("calibrate.reevaluate.repeats", c.reevaluate.repeats)?,
            },
            method_settings,
        };
        settings.validate().map_err(|e| self.delegated("calibrate", e))?;
        for (method, s) in &settings.method_settings {
            method.method().validate_run(s, &run).map_err(calibrate_error)?;
        }

        let estimates: Vec<calibrate::MemoryEstimate> = settings
            .method_settings
            .iter()
            .filter_map(|(m, s)| m.method().memory(s, genome_len, settings.methods.contains(m)))
            .collect();
        let refuse = |e: &calibrate::MemoryEstimate| self.memory(e.key, e.bytes, &e.what);
        for e in estimates.iter().filter(|e| !e.after_batch) {
            refuse(e)?;
        }
        let pop_bytes = |p: usize| p as u64 * genome_len as u64 * 8 * 2;
        self.memory("calibrate.batch", pop_bytes(batch), "a batch of genomes")?;
        for e in estimates.iter().filter(|e| e.after_batch) {
            refuse(e)?;
        }
        Ok(settings)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn repo_config() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("pipeline.toml")
    }

    #[test]
    fn shipped_pipeline_toml_validates_for_every_profile() {
        for profile in ["quick", "paper"] {
            let s = Settings::load(Some(&repo_config()), Some(profile), &[]).unwrap();
            assert_eq!(s.profile, profile);
            assert_eq!(s.sim.genome_len(), 232);
        }
        let paper = Settings::load(Some(&repo_config()), Some("paper"), &[]).unwrap();
        assert_eq!(paper.calibrate.budget, 60000);
        assert_eq!(paper.synth.frames, 27000);
        assert_eq!(paper.calibrate.runs, 10);
    }

    #[test]
    fn embedded_paper_settings_are_the_model_defaults() {
        let s = Settings::embedded("paper").unwrap();
        assert_eq!(s.metrics.distance, BinSpec { bins: 30, lo: 0.0, hi: 1.5 });
        assert_eq!(s.metrics.angular_speed.hi, 2.0 * std::f64::consts::PI);
        assert_eq!(
            (s.sim.v_max, s.sim.dv_max, s.sim.omega_max, s.sim.domega_max),
            (0.4, 0.04, 6.0, 1.5)
        );
        assert_eq!(s.sim.frames, 27000);
        assert_eq!(s.clean.max_gap, 15);
    }

    #[test]
    fn quick_profile_scales_the_budget_down() {
        let s = Settings::load(Some(&repo_config()), None, &[]).unwrap();
        assert_eq!(s.profile, "quick");
        assert!(s.calibrate.budget < 60000);
        assert!(s.synth.frames < 27000);
    }

    #[test]
    fn set_overrides_a_key_after_the_profile() {
        let s = Settings::load(Some(&repo_config()), None, &["clean.max_gap=7".into()]).unwrap();
        assert_eq!(s.clean.max_gap, 7);
        assert_eq!(s.effective_value("clean.max_gap"), Some(&serde_json::json!(7)));
    }

    fn with_sets(sets: &[&str]) -> Result<Settings, ConfigError> {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        Settings::load(Some(&repo_config()), Some("paper"), &sets)
    }

    #[test]
    fn the_default_control_is_burst_and_coast_and_turning_walker_is_kept() {
        let s = with_sets(&[]).unwrap();
        assert_eq!(s.synth.model, FishModel::BurstAndCoast(BurstAndCoastParams::default()));
        let s = with_sets(&["synth.model.kind=turning-walker"]).unwrap();
        assert_eq!(s.synth.model, FishModel::TurningWalker(TurningWalkerParams::default()));
        let s = with_sets(&["synth.model.kind=turning-walker", "synth.model.turning-walker.tau=2"]);
        assert!(matches!(s.unwrap().synth.model, FishModel::TurningWalker(p) if p.tau == 2.0));
        let s = with_sets(&["synth.model.burst-and-coast.refuge=[1.0, 0.0]"]).unwrap();
        assert!(matches!(s.synth.model, FishModel::BurstAndCoast(p) if p.refuge == [1.0, 0.0]));
    }

    #[test]
    fn a_key_of_the_other_model_kind_is_refused_by_name() {
        let e = with_sets(&["synth.model.turning-walker.tau=2"]).unwrap_err();
        assert_eq!(e.key, "synth.model.turning-walker.tau", "{e}");
        assert!(e.message.contains("synth.model.kind = \"burst-and-coast\""), "{e}");
        let e =
            with_sets(&["synth.model.kind=turning-walker", "synth.model.burst-and-coast.kick_s=1"])
                .unwrap_err();
        assert_eq!(e.key, "synth.model.burst-and-coast.kick_s", "{e}");
        let (_dir, path) = write_config("[synth.model.turning-walker]\nmedian_speed = 0.05\n");
        let e = Settings::load(Some(&path), None, &[]).unwrap_err();
        assert_eq!((e.key.as_str(), e.line), ("synth.model.turning-walker.median_speed", Some(2)));
        let e = with_sets(&["synth.model.kind=zigzag"]).unwrap_err();
        assert_eq!(e.key, "synth.model.kind", "{e}");
        assert!(e.message.contains("burst-and-coast") && e.message.contains("turning-walker"));
    }

    #[test]
    fn a_refuge_outside_the_arena_or_without_radius_is_refused() {
        for (set, key) in [
            ("synth.model.burst-and-coast.refuge=[1.5, 0.0]", "refuge"),
            ("synth.model.burst-and-coast.refuge=[0.0, -0.1]", "refuge"),
            ("synth.model.burst-and-coast.refuge=[nan, 0.0]", "refuge"),
            ("synth.model.burst-and-coast.r_refuge=0", "r_refuge"),
            ("synth.model.burst-and-coast.r_refuge=-0.25", "r_refuge"),
            ("synth.model.burst-and-coast.kick_s=0", "kick_s"),
            ("synth.model.burst-and-coast.kick_s=1e308", "kick_s"),
            ("synth.model.burst-and-coast.tau_c=0", "tau_c"),
            ("synth.model.burst-and-coast.v_sd=inf", "v_sd"),
            ("synth.model.burst-and-coast.refuge_wait=0", "refuge_wait"),
            ("synth.model.burst-and-coast.gamma_att=1e308", "gamma_att"),
            ("synth.model.burst-and-coast.group_variation=1", "group_variation"),
        ] {
            let e = with_sets(&[set]).unwrap_err();
            assert_eq!(e.key, format!("synth.model.burst-and-coast.{key}"), "{set}: {e}");
        }
        for margin in ["0.5", "-0.01", "nan"] {
            let e = with_sets(&[&format!("synth.model.margin={margin}")]).unwrap_err();
            assert_eq!(e.key, "synth.model.margin", "{margin}: {e}");
        }
        // In a 2 m x 1 m arena the corner (2, 1) is a point of the arena.
        assert!(
            with_sets(&["arena.width=2", "synth.model.burst-and-coast.refuge=[2.0, 1.0]"]).is_ok()
        );
    }

    fn write_config(text: &str) -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("pipeline.toml");
        std::fs::write(&path, text).unwrap();
        (dir, path)
    }

    #[test]
    fn file_values_are_validated_even_where_the_profile_overrides_them() {
        for (text, key) in [
            ("[calibrate]\nbudget = \"lots\"\n", "calibrate.budget"),
            ("[calibrate]\nruns = 0\n", "calibrate.runs"),
            ("[calibrate]\nbudget = -5\n", "calibrate.budget"),
            ("[sim]\nframes = 1\n", "sim.frames"),
        ] {
            let (_dir, path) = write_config(text);
            let e = Settings::load(Some(&path), None, &[]).unwrap_err();
            assert_eq!((e.key.as_str(), e.line), (key, Some(2)), "{text}: {e}");
        }
    }

    #[test]
    fn file_values_the_profile_overrides_are_listed() {
        let (_dir, path) = write_config("[calibrate]\nbudget = 10000\nbatch = 120\n");
        let s = Settings::load(Some(&path), None, &[]).unwrap();
        let lines: Vec<String> = s.profile_overrides.iter().map(|o| o.to_string()).collect();
        assert_eq!(
            lines,
            vec![
                "calibrate.budget = 10000 is overridden by profile quick (3600); use --profile \
                 paper or edit [profiles.quick]"
            ]
        );
        assert!(Settings::load(Some(&path), Some("paper"), &[])
            .unwrap()
            .profile_overrides
            .is_empty());
    }

    #[test]
    fn every_limit_is_enforced_with_key_and_line() {
        for (key, max) in LIMITS {
            let (table, leaf) = key.rsplit_once('.').unwrap();
            let value = if *key == "metrics.bins.E.bins" {
                format!("[{}, 2]", max + 1)
            } else {
                (max + 1).to_string()
            };
            let text = if let Some(bin) = table.strip_prefix("metrics.bins.") {
                let range = if bin == "E" { String::new() } else { ", range = [0.0, 1.0]".into() };
                format!("[metrics.bins]\n{bin} = {{ {leaf} = {value}{range} }}\n")
            } else {
                format!("[{table}]\n{leaf} = {value}\n")
            };
            let (_dir, path) = write_config(&text);
            let e = Settings::load(Some(&path), Some("paper"), &[]).unwrap_err();
            assert_eq!(e.line, Some(2), "{key}: {e}");
            assert!(e.key.starts_with(table), "{key}: {e}");
            assert!(e.to_string().contains("limit"), "{key}: {e}");
        }
    }

    #[test]
    fn memory_bombs_are_refused_up_front_with_an_estimate() {
        for (set, key) in [
            ("sim.hidden=1000", "sim.hidden"),
            ("calibrate.nsga3.divisions=100", "calibrate.nsga3.divisions"),
            ("sim.agents=100", "sim.hidden"),
        ] {
            let mut s = vec![set.to_string()];
            if set.starts_with("sim.agents") {
                s.push("sim.hidden=1000".into());
            }
            if set.starts_with("calibrate.nsga3") {
                s.push("calibrate.nsga3.population=10000".into());
            }
            let e = Settings::load(Some(&repo_config()), None, &s).unwrap_err();
            assert_eq!(e.key, key, "{set}: {e}");
            assert!(e.message.contains("GB") && e.message.contains("estimate"), "{set}: {e}");
        }
    }

    #[test]
    fn source_names_are_plain_and_unique() {
        let source = |name: &str| {
            format!(
                "[[control.sources]]\nname = \"{name}\"\nformat = \"npy\"\nfiles = [\"a.npy\"]\n\
                 units = \"m\"\n"
            )
        };
        for bad in ["../../../escaped", "a/b", "", ".hidden", "x y"] {
            let (_dir, path) = write_config(&source(bad));
            let e = Settings::load(Some(&path), None, &[]).unwrap_err();
            assert_eq!((e.key.as_str(), e.line), ("control.sources[0].name", Some(2)), "{e}");
        }
        let (_dir, path) = write_config(&format!("{}{}", source("lab"), source("lab")));
        let e = Settings::load(Some(&path), None, &[]).unwrap_err();
        assert_eq!((e.key.as_str(), e.line), ("control.sources[1].name", Some(7)), "{e}");
        assert!(e.message.contains("also the name of source 0"), "{e}");
        let (_dir, path) = write_config("[synth]\nout_dir = \"../outside\"\n");
        let e = Settings::load(Some(&path), None, &[]).unwrap_err();
        assert_eq!(e.key, "synth.out_dir", "{e}");
    }

    #[test]
    fn wall_range_follows_the_arena_unless_set() {
        let (_dir, path) = write_config("[arena]\nwidth = 0.3\nheight = 0.4\n");
        let s = Settings::load(Some(&path), None, &[]).unwrap();
        assert_eq!(s.metrics.wall, BinSpec { bins: 25, lo: 0.0, hi: 0.15 });
        let small = Arena { width: 0.2, height: 0.3 };
        assert_eq!(s.metrics_for(small).wall.hi, 0.1);
        let set = ["metrics.bins.W.range=[0.0, 0.5]".to_string()];
        let s = Settings::load(Some(&path), None, &set).unwrap();
        assert_eq!(s.metrics_for(small).wall, BinSpec { bins: 25, lo: 0.0, hi: 0.5 });
    }

    #[test]
    fn method_names_round_trip() {
        for m in MethodName::all() {
            assert_eq!(MethodName::parse(m.as_str()), Some(m));
        }
    }
}
