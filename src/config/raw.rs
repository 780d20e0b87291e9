//! The raw mirror of `pipeline.toml`: plain serde structs with `deny_unknown_fields`, no
//! validation. Every key is required here because the embedded default `pipeline.toml` is merged
//! under the user's file first, so the defaults live in exactly one place.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The whole file after merging.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawConfig {
    pub arena: RawArena,
    pub control: RawControl,
    pub synth: RawSynth,
    pub clean: RawClean,
    pub metrics: RawMetrics,
    pub sim: RawSim,
    pub calibrate: RawCalibrate,
    pub evaluate: RawEvaluate,
    pub mixed: RawMixed,
    pub stats: RawStats,
    pub figures: RawFigures,
    pub report: RawReport,
    pub slurm: RawSlurm,
    #[serde(default)]
    pub profiles: BTreeMap<String, toml::Table>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawArena {
    pub width: f64,
    pub height: f64,
    pub fps: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawControl {
    pub leave_one_out: bool,
    pub holdout: RawHoldout,
    pub holdout_seed: i64,
    pub sources: Vec<RawSource>,
}

/// `control.holdout`: a number of trials drawn with `control.holdout_seed`, or trial names.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
pub enum RawHoldout {
    Count(i64),
    Names(Vec<String>),
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSource {
    pub name: String,
    pub format: String,
    pub files: Vec<String>,
    pub units: String,
    #[serde(default)]
    pub px_per_m: Option<f64>,
    #[serde(default)]
    pub arena_size: Option<[f64; 2]>,
    #[serde(default)]
    pub fps: Option<f64>,
    #[serde(default)]
    pub offset: Option<[f64; 2]>,
    #[serde(default)]
    pub flip_y: bool,
    #[serde(default)]
    pub synthetic: bool,
    #[serde(default)]
    pub columns: Option<RawColumns>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawColumns {
    pub frame: String,
    pub id: String,
    pub x: String,
    pub y: String,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSynth {
    pub out_dir: String,
    pub trials: i64,
    pub agents: i64,
    pub frames: i64,
    pub seed: i64,
    pub drop_fraction: f64,
    pub noise_sd: f64,
    pub px_per_m: f64,
    pub model: RawSynthModel,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSynthModel {
    pub kind: String,
    pub margin: f64,
    #[serde(rename = "burst-and-coast")]
    pub burst_and_coast: RawBurstAndCoast,
    #[serde(rename = "turning-walker")]
    pub turning_walker: RawTurningWalker,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawBurstAndCoast {
    pub kick_s: f64,
    pub kick_sd: f64,
    pub v_kick: f64,
    pub v_sd: f64,
    pub tau_c: f64,
    pub sigma_coast: f64,
    pub sigma_heading: f64,
    pub refuge: [f64; 2],
    pub r_refuge: f64,
    pub refuge_wait: f64,
    pub refuge_speed: f64,
    pub gamma_wall: f64,
    pub wall_length: f64,
    pub gamma_att: f64,
    pub d_sat: f64,
    pub r_att: f64,
    pub gamma_rep: f64,
    pub d_rep: f64,
    pub gamma_ali: f64,
    pub r_ali: f64,
    pub field_of_view_deg: f64,
    pub group_variation: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTurningWalker {
    pub median_speed: f64,
    pub sigma_log_speed: f64,
    pub tau: f64,
    pub gamma_wall: f64,
    pub wall_length: f64,
    pub gamma_att: f64,
    pub d_sat: f64,
    pub r_att: f64,
    pub gamma_rep: f64,
    pub d_rep: f64,
    pub gamma_ali: f64,
    pub r_ali: f64,
    pub sigma_heading: f64,
    pub field_of_view_deg: f64,
    pub group_variation: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawClean {
    pub max_speed: f64,
    pub max_gap: i64,
    pub min_trial_frames: i64,
    pub smoothing_window: i64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMetrics {
    pub s_min: f64,
    pub bins: RawBins,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct RawBins {
    pub D: RawBinSpec,
    pub L: RawBinSpec,
    pub P: RawBinSpec,
    pub E: RawGrid,
    pub A: RawBinSpec,
    pub W: RawBinSpec,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawBinSpec {
    pub bins: i64,
    /// Required for every histogram but `W`, whose range follows the arena when unset.
    #[serde(default)]
    pub range: Option<[f64; 2]>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawGrid {
    pub bins: [i64; 2],
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSim {
    pub agents: i64,
    pub hidden: i64,
    pub v_max: f64,
    pub dv_max: f64,
    pub omega_max: f64,
    pub domega_max: f64,
    pub margin: f64,
    pub frames: i64,
    pub precision: String,
}

/// `[calibrate]`: the run's keys, and the tables of the methods (`[calibrate.cma_es]`...), kept
/// as written for each method to read ([`crate::calibrate::Method::check`]); a table that no
/// registered method owns is an unknown key ([`RawCalibrate::unknown_table`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RawCalibrate {
    pub methods: Vec<String>,
    pub runs: i64,
    pub budget: i64,
    pub batch: i64,
    pub domain: [f64; 2],
    pub checkpoint_every_s: f64,
    pub simulations_per_eval: i64,
    pub reevaluate: RawReevaluate,
    /// The methods' tables, by key.
    #[serde(flatten)]
    pub tables: BTreeMap<String, toml::Value>,
}

impl RawCalibrate {
    /// The keys of `[calibrate]` itself, in the order serde lists them.
    const KEYS: [&'static str; 8] = [
        "methods",
        "runs",
        "budget",
        "batch",
        "domain",
        "checkpoint_every_s",
        "simulations_per_eval",
        "reevaluate",
    ];

    /// The first key that is neither one of `[calibrate]` nor the table of a registered method,
    /// with serde's message for an unknown field (as when every table was a field).
    pub fn unknown_table(&self) -> Option<(String, String)> {
        let methods = crate::calibrate::MethodName::all();
        let tables: Vec<&str> = methods.iter().filter_map(|m| m.method().table()).collect();
        let key = self.tables.keys().find(|k| !tables.contains(&k.as_str()))?;
        let expected: Vec<&str> = Self::KEYS.iter().copied().chain(tables).collect();
        let message = format!(
            "unknown field `{key}`, {}",
            crate::calibrate::methods::expected_one_of(&expected)
        );
        Some((key.clone(), message))
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawReevaluate {
    pub top: i64,
    pub repeats: i64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawEvaluate {
    pub repeats: i64,
    pub seed: i64,
}

/// `[mixed]`: robots among recorded fish.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMixed {
    pub robots: i64,
    /// Recordings as `[[mixed.trials]]` tables (the keys of a Control source); empty: the
    /// cleaned Control trials.
    pub trials: Vec<RawSource>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawStats {
    pub alternative: String,
    pub method: String,
    pub alpha: f64,
    pub correction: String,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawFigures {
    pub trajectory_seconds: f64,
    pub trajectory_agent: i64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawReport {
    pub title: String,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSlurm {
    pub partition: String,
    pub account: String,
    pub qos: String,
    pub time: String,
    pub cpus_per_task: i64,
    pub mem: String,
    pub array_parallelism: i64,
    pub signal_grace_s: i64,
    pub sbatch: Vec<String>,
    pub setup: Vec<String>,
    pub shoal: String,
}
