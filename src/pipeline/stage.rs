//! Stages and units of work, their fingerprints, and the runner that brings stale units up to
//! date in dependency order (like `dvc repro`, with content hashes instead of file times).
//!
//! A stage declares its upstream stages, the configuration keys it reads and the version of its
//! code, and splits its work into units (one per calibration run, say, so that adding a seed runs
//! only the new one). A unit's fingerprint hashes the stage version, the values of the keys it
//! reads and the content of its inputs. A unit is fresh when the lock holds the same fingerprint
//! and every output still has the recorded hash.

use super::lock::{hash_file, relative, FileHash, Lock, UnitRecord};
use crate::config::Settings;
use crate::error::{Error, Result};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How much the runner prints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Verbosity {
    /// Errors only.
    Quiet,
    /// One line per unit that runs, and where the outputs went.
    Normal,
    /// Also the fresh units and the reasons.
    Verbose,
}

/// What every stage receives.
pub struct Context<'a> {
    /// The validated settings.
    pub settings: &'a Settings,
    /// Project root (the configuration's directory); `derived/`, `reports/` and `raw/` are in it.
    pub root: PathBuf,
    /// Worker threads for parallel work.
    pub jobs: usize,
    /// How much to print.
    pub verbosity: Verbosity,
    /// Stop each calibration after this many batches, leaving its checkpoint to resume from
    /// (for job time limits); the unit then fails as interrupted.
    pub stop_after_batches: Option<u64>,
}

impl Context<'_> {
    /// `root/derived`.
    pub fn derived(&self) -> PathBuf {
        self.root.join("derived")
    }

    /// `root/derived/<stage>`.
    pub fn stage_dir(&self, stage: &str) -> PathBuf {
        self.derived().join(stage)
    }

    /// `root/reports`.
    pub fn reports(&self) -> PathBuf {
        self.root.join("reports")
    }

    /// The lock file `root/derived/shoal.lock`.
    pub fn lock_path(&self) -> PathBuf {
        self.derived().join("shoal.lock")
    }

    /// The values of the given configuration keys (dotted paths of the effective configuration).
    pub fn params(&self, keys: &[&str]) -> BTreeMap<String, serde_json::Value> {
        keys.iter()
            .map(|k| {
                let v =
                    self.settings.effective_value(k).cloned().unwrap_or(serde_json::Value::Null);
                (k.to_string(), v)
            })
            .collect()
    }

    /// Whether progress bars and per-unit lines should be shown.
    pub fn shows_progress(&self) -> bool {
        self.verbosity >= Verbosity::Normal
    }
}

/// One unit of work of a stage.
#[derive(Debug, Clone, PartialEq)]
pub struct Unit {
    /// Identifier in the lock (`clean`, `calibrate/cma-es/run-3`).
    pub id: String,
    /// Files the unit reads.
    pub inputs: Vec<PathBuf>,
    /// Configuration values the unit reads, by key path (or a synthetic key such as `run.seed`).
    pub params: BTreeMap<String, serde_json::Value>,
}

/// A stage of the pipeline.
pub trait Stage: Sync {
    /// Name (also the subcommand and the folder under `derived/`).
    fn name(&self) -> &'static str;
    /// One line for `shoal status` and `--help`.
    fn about(&self) -> &'static str;
    /// Version of the stage's algorithm; bump it when outputs would change.
    fn version(&self) -> u32;
    /// Stages whose outputs this one reads.
    fn upstream(&self) -> &'static [&'static str];
    /// The units of work, given the lock (which records upstream outputs).
    fn plan(&self, ctx: &Context, lock: &Lock) -> Result<Vec<Unit>>;
    /// Runs one unit and returns the files it wrote.
    fn run(&self, ctx: &Context, unit: &Unit, lock: &Lock) -> Result<Vec<PathBuf>>;
    /// Whether the stage applies to this configuration at all (e.g. synth only with a
    /// synthetic source).
    fn enabled(&self, _settings: &Settings) -> bool {
        true
    }
}

/// The outputs that the lock records for every unit of `stage`, sorted.
pub fn stage_outputs(ctx: &Context, lock: &Lock, stage: &str) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = lock
        .units
        .values()
        .filter(|r| r.stage == stage)
        .flat_map(|r| r.outputs.keys().map(|k| ctx.root.join(k)))
        .collect();
    out.sort();
    out
}

/// The state of a unit.
#[derive(Debug, Clone, PartialEq)]
pub enum UnitState {
    /// Up to date.
    Fresh,
    /// Must re-run, with the reasons.
    Stale(Vec<String>),
    /// Never run.
    NeverRun,
}

struct Assessment {
    state: UnitState,
    fingerprint: String,
    inputs: BTreeMap<String, FileHash>,
}

fn fingerprint(
    stage: &dyn Stage,
    params: &BTreeMap<String, serde_json::Value>,
    inputs: &BTreeMap<String, FileHash>,
) -> String {
    let mut h = blake3::Hasher::new();
    h.update(stage.name().as_bytes());
    h.update(&stage.version().to_le_bytes());
    h.update(serde_json::to_string(params).unwrap_or_default().as_bytes());
    for (path, hash) in inputs {
        h.update(path.as_bytes());
        h.update(hash.blake3.as_bytes());
    }
    h.finalize().to_hex().to_string()
}

fn short(v: &serde_json::Value) -> String {
    let s = v.to_string();
    if s.len() > 60 {
        format!("{}...", &s[..57])
    } else {
        s
    }
}

/// Describes every leaf key whose value differs between `old` and `new`.
fn diff_values(
    key: &str,
    old: Option<&serde_json::Value>,
    new: Option<&serde_json::Value>,
    out: &mut Vec<String>,
) {
    use serde_json::Value;
    match (old, new) {
        (Some(Value::Object(a)), Some(Value::Object(b))) => {
            let keys: BTreeSet<&String> = a.keys().chain(b.keys()).collect();
            for k in keys {
                diff_values(&format!("{key}.{k}"), a.get(k), b.get(k), out);
            }
        }
        (a, b) if a != b => {
            let show = |v: Option<&Value>| v.map(short).unwrap_or_else(|| "unset".into());
            out.push(format!("key `{key}` changed ({} -> {})", show(a), show(b)));
        }
        _ => {}
    }
}

fn assess(ctx: &Context, stage: &dyn Stage, unit: &Unit, lock: &Lock) -> Result<Assessment> {
    let record = lock.units.get(&unit.id);
    let mut inputs = BTreeMap::new();
    let mut missing_inputs = Vec::new();
    for path in &unit.inputs {
        let rel = relative(&ctx.root, path);
        let previous = record.and_then(|r| r.inputs.get(&rel));
        if path.is_file() {
            inputs.insert(rel, hash_file(path, previous)?);
        } else {
            missing_inputs.push(rel);
        }
    }
    let fp = fingerprint(stage, &unit.params, &inputs);
    let Some(record) = record else {
        return Ok(Assessment { state: UnitState::NeverRun, fingerprint: fp, inputs });
    };
    let mut reasons = Vec::new();
    for m in &missing_inputs {
        reasons.push(format!("input {m} is missing"));
    }
    if record.version != stage.version() {
        reasons.push(format!("code version changed ({} -> {})", record.version, stage.version()));
    }
    let keys: BTreeSet<&String> = record.params.keys().chain(unit.params.keys()).collect();
    for k in keys {
        diff_values(k, record.params.get(k), unit.params.get(k), &mut reasons);
    }
    let paths: BTreeSet<&String> = record.inputs.keys().chain(inputs.keys()).collect();
    for p in paths {
        match (record.inputs.get(p), inputs.get(p)) {
            (Some(a), Some(b)) if a.blake3 != b.blake3 => {
                reasons.push(format!("input {p} changed"))
            }
            (None, Some(_)) => reasons.push(format!("input {p} is new")),
            (Some(_), None) if !missing_inputs.contains(p) => {
                reasons.push(format!("input {p} is no longer used"))
            }
            _ => {}
        }
    }
    for (p, recorded) in &record.outputs {
        let path = ctx.root.join(p);
        if !path.is_file() {
            reasons.push(format!("output {p} is missing"));
        } else if hash_file(&path, Some(recorded))?.blake3 != recorded.blake3 {
            reasons.push(format!("output {p} was edited"));
        }
    }
    if reasons.is_empty() && record.fingerprint != fp {
        reasons.push("fingerprint changed".into());
    }
    let state = if reasons.is_empty() { UnitState::Fresh } else { UnitState::Stale(reasons) };
    Ok(Assessment { state, fingerprint: fp, inputs })
}

/// The status of every unit of every enabled stage, in pipeline order, as printed by
/// `shoal status`. Units downstream of a stale one are reported as waiting on it.
pub fn status(ctx: &Context, stages: &[&dyn Stage]) -> Result<Vec<(String, UnitState)>> {
    let lock = Lock::read(&ctx.lock_path())?;
    let mut out = Vec::new();
    let mut not_fresh: BTreeSet<&str> = BTreeSet::new();
    for stage in stages {
        if !stage.enabled(ctx.settings) {
            continue;
        }
        let waits: Vec<&str> =
            stage.upstream().iter().copied().filter(|u| not_fresh.contains(u)).collect();
        if !waits.is_empty() {
            let reason = format!("upstream {} will re-run", waits.join(", "));
            let state = if lock.units.values().any(|r| r.stage == stage.name()) {
                UnitState::Stale(vec![reason])
            } else {
                UnitState::NeverRun
            };
            out.push((stage.name().to_string(), state));
            not_fresh.insert(stage.name());
            continue;
        }
        let units = stage.plan(ctx, &lock)?;
        for unit in &units {
            let a = assess(ctx, *stage, unit, &lock)?;
            if a.state != UnitState::Fresh {
                not_fresh.insert(stage.name());
            }
            out.push((unit.id.clone(), a.state));
        }
    }
    Ok(out)
}

/// What a run did.
#[derive(Debug, Clone, Default)]
pub struct RunSummary {
    /// Units that ran, with their seconds.
    pub ran: Vec<(String, f64)>,
    /// Units that were fresh.
    pub fresh: Vec<String>,
    /// Units that would run (dry run), with reasons.
    pub would_run: Vec<(String, Vec<String>)>,
    /// Folders and files the run wrote into.
    pub outputs: BTreeSet<PathBuf>,
}

/// Options of [`run`].
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Only these stages and their upstream (all when empty).
    pub targets: Vec<String>,
    /// Re-run these stages and everything downstream of them.
    pub force: Vec<String>,
    /// Print what would run and why, run nothing.
    pub dry_run: bool,
    /// Restrict a stage's units to those whose id contains this (e.g. `cma-es/run-3`).
    pub unit_filter: Option<String>,
}

fn downstream_closure(stages: &[&dyn Stage], roots: &[String]) -> BTreeSet<String> {
    let mut set: BTreeSet<String> = roots.iter().cloned().collect();
    for stage in stages {
        if stage.upstream().iter().any(|u| set.contains(*u)) {
            set.insert(stage.name().to_string());
        }
    }
    set
}

fn upstream_closure(stages: &[&dyn Stage], targets: &[String]) -> BTreeSet<String> {
    let mut set: BTreeSet<String> = targets.iter().cloned().collect();
    for stage in stages.iter().rev() {
        if set.contains(stage.name()) {
            set.extend(stage.upstream().iter().map(|s| s.to_string()));
        }
    }
    set
}

/// Brings every stale unit up to date, in pipeline order.
pub fn run(ctx: &Context, stages: &[&dyn Stage], options: &RunOptions) -> Result<RunSummary> {
    for name in options.targets.iter().chain(&options.force) {
        if !stages.iter().any(|s| s.name() == name) {
            let names: Vec<&str> = stages.iter().map(|s| s.name()).collect();
            return Err(Error::Usage(format!("unknown stage `{name}`; stages: {names:?}")));
        }
    }
    let wanted = if options.targets.is_empty() {
        None
    } else {
        Some(upstream_closure(stages, &options.targets))
    };
    let forced = downstream_closure(stages, &options.force);
    if !options.dry_run {
        sweep_project_temporaries(ctx);
    }
    let lock_path = ctx.lock_path();
    let mut lock = Lock::read(&lock_path)?;
    let mut summary = RunSummary::default();
    let mut pending: BTreeSet<&str> = BTreeSet::new();
    for stage in stages {
        if !stage.enabled(ctx.settings)
            || wanted.as_ref().is_some_and(|w| !w.contains(stage.name()))
        {
            continue;
        }
        if options.dry_run && stage.upstream().iter().any(|u| pending.contains(u)) {
            let waits: Vec<&str> =
                stage.upstream().iter().copied().filter(|u| pending.contains(u)).collect();
            summary.would_run.push((
                stage.name().to_string(),
                vec![format!("upstream {} will re-run", waits.join(", "))],
            ));
            pending.insert(stage.name());
            continue;
        }
        let filter = options
            .unit_filter
            .as_deref()
            .filter(|_| options.targets.iter().any(|t| t == stage.name()));
        for unit in stage.plan(ctx, &lock)? {
            if filter.is_some_and(|f| !unit.id.contains(f)) {
                continue;
            }
            let a = assess(ctx, *stage, &unit, &lock)?;
            let reasons = match (&a.state, forced.contains(stage.name())) {
                (_, true) => vec!["forced".to_string()],
                (UnitState::Fresh, false) => {
                    if ctx.verbosity >= Verbosity::Verbose {
                        eprintln!("{:<28} fresh", unit.id);
                    }
                    summary.fresh.push(unit.id.clone());
                    continue;
                }
                (UnitState::Stale(r), false) => r.clone(),
                (UnitState::NeverRun, false) => vec!["never run".to_string()],
            };
            if options.dry_run {
                summary.would_run.push((unit.id.clone(), reasons));
                pending.insert(stage.name());
                continue;
            }
            if ctx.verbosity >= Verbosity::Normal {
                eprintln!("{:<28} running ({})", unit.id, reasons.join("; "));
            }
            // The lock must never call fresh what is being rewritten.
            lock = Lock::update(&lock_path, |l| {
                l.units.remove(&unit.id);
            })?;
            let started = Instant::now();
            let outputs = stage.run(ctx, &unit, &lock)?;
            let seconds = started.elapsed().as_secs_f64();
            let mut hashed = BTreeMap::new();
            for p in &outputs {
                hashed.insert(relative(&ctx.root, p), hash_file(p, None)?);
                if let Some(dir) = p.parent() {
                    summary.outputs.insert(dir.to_path_buf());
                }
            }
            let record = UnitRecord {
                stage: stage.name().to_string(),
                version: stage.version(),
                fingerprint: a.fingerprint,
                params: unit.params.clone(),
                inputs: a.inputs,
                outputs: hashed,
                profile: ctx.settings.profile.clone(),
                shoal_version: env!("CARGO_PKG_VERSION").to_string(),
                seconds,
                finished_unix: std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map(|d| d.as_secs())
                    .unwrap_or(0),
            };
            lock = Lock::update(&lock_path, |l| {
                l.units.insert(unit.id.clone(), record);
            })?;
            if ctx.verbosity >= Verbosity::Normal {
                eprintln!("{:<28} done in {seconds:.2} s ({} files)", unit.id, outputs.len());
            }
            summary.ran.push((unit.id.clone(), seconds));
        }
    }
    Ok(summary)
}

/// Removes the temporaries that killed runs left in `derived/` and `reports/` (folders shoal
/// owns, so the names of older versions go too), saying so.
fn sweep_project_temporaries(ctx: &Context) {
    for dir in [ctx.derived(), ctx.root.join("reports")] {
        for path in crate::atomic::sweep_stale_temporaries(&dir, true, true) {
            if ctx.verbosity >= Verbosity::Normal {
                eprintln!("removed {}, left by an interrupted run", relative(&ctx.root, &path));
            }
        }
    }
}

/// Makes `path` relative to the root for display.
pub fn display_path(ctx: &Context, path: &Path) -> String {
    relative(&ctx.root, path)
}
