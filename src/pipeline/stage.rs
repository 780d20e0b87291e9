//! Stages and units of work, their fingerprints, and the runner that brings stale units up to
//! date in dependency order (like `dvc repro`, with content hashes instead of file times).
//!
//! A stage declares its upstream stages, the configuration keys it reads and the version of its
//! code, and splits its work into units (one per calibration run, say, so that adding a seed runs
//! only the new one). A unit's fingerprint hashes the stage version, the values of the keys it
//! reads and the content of its inputs. A unit is fresh when the lock holds the same fingerprint
//! and every output still has the recorded hash.

use super::lease;
use super::lock::{hash_file, relative, FileHash, Lock, UnitRecord};
pub use super::stages::StageId;
use super::UnitId;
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

/// What a stage's run sees besides its inputs: where the project is and how to run, no
/// setting (those come as the stage's [`StageDef::Inputs`]).
#[derive(Debug, Clone)]
pub struct Project {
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

impl Project {
    /// `root/derived`.
    pub fn derived(&self) -> PathBuf {
        self.root.join("derived")
    }

    /// `root/derived/<stage>`.
    pub fn stage_dir(&self, stage: StageId) -> PathBuf {
        self.derived().join(stage.as_str())
    }

    /// `root/reports`.
    pub fn reports(&self) -> PathBuf {
        self.root.join("reports")
    }

    /// The lock file `root/derived/shoal.lock`.
    pub fn lock_path(&self) -> PathBuf {
        self.derived().join("shoal.lock")
    }

    /// Whether progress bars and per-unit lines should be shown.
    pub fn shows_progress(&self) -> bool {
        self.verbosity >= Verbosity::Normal
    }
}

/// What the runner and the stages' plans receive: the settings and the [`Project`] (whose
/// fields and methods it derefs to).
#[derive(Clone)]
pub struct Context<'a> {
    /// The validated settings.
    pub settings: &'a Settings,
    /// The project.
    pub project: Project,
}

impl<'a> Context<'a> {
    /// The context of `settings`' project (its root), with `jobs` threads, `verbosity` and no
    /// stop.
    pub fn new(settings: &'a Settings, jobs: usize, verbosity: Verbosity) -> Context<'a> {
        let project =
            Project { root: settings.root.clone(), jobs, verbosity, stop_after_batches: None };
        Context { settings, project }
    }
}

impl std::ops::Deref for Context<'_> {
    type Target = Project;

    fn deref(&self) -> &Project {
        &self.project
    }
}

impl std::ops::DerefMut for Context<'_> {
    fn deref_mut(&mut self) -> &mut Project {
        &mut self.project
    }
}

/// The parameters of a unit, built from the typed settings it reads: each entry is a named
/// slice of [`Settings`] (or a value of the unit's own, such as its run), serialised. A stage
/// names what it reads by passing the values themselves, so no key can be misspelt or read as
/// missing; `shoal status` names the leaf that changed (`key sim.agents changed (5 -> 6)`).
///
/// ```ignore
/// let params = Params::new().with("sim", &s.sim).with("arena", &s.arena).into();
/// ```
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Params(BTreeMap<String, serde_json::Value>);

impl Params {
    /// No parameters.
    pub fn new() -> Params {
        Params::default()
    }

    /// Adds `value`, serialised, under `name` (builder style).
    pub fn with(mut self, name: &str, value: &impl serde::Serialize) -> Params {
        // Settings are plain data: serialising them to a JSON value cannot fail (no map has
        // non-string keys), but a failure would still show in the fingerprint, not panic.
        let value = serde_json::to_value(value)
            .unwrap_or_else(|e| serde_json::Value::String(format!("not serialisable: {e}")));
        self.0.insert(name.to_string(), value);
        self
    }

    /// Adds which run of which method the unit is (calibrate and evaluate units).
    pub fn with_run(self, run: RunKey) -> Params {
        self.with(RUN_PARAM, &run)
    }

    /// The fields of `inputs` (a struct), serialised, each a parameter.
    pub fn of(inputs: &impl serde::Serialize) -> Params {
        match serde_json::to_value(inputs) {
            Ok(serde_json::Value::Object(fields)) => Params(fields.into_iter().collect()),
            _ => Params::new().with("inputs", inputs),
        }
    }
}

/// The name of a unit's [`RunKey`] among its parameters.
pub const RUN_PARAM: &str = "run";

/// Which run of which method a unit is (a calibrate or evaluate unit), kept in its parameters
/// so that a new run or method makes only its own units stale.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct RunKey {
    /// The method.
    pub method: crate::config::MethodName,
    /// The run (its seed).
    pub seed: u64,
}

impl RunKey {
    /// The id of this run's unit in `stage`: `<stage>/<method>/run-<seed>`.
    pub fn unit_id(self, stage: StageId) -> UnitId {
        UnitId::of_run(stage, self)
    }

    /// This run's folder under `stage`'s: `derived/<stage>/<method>/run-<seed>`.
    pub fn dir(self, ctx: &Project, stage: StageId) -> PathBuf {
        ctx.stage_dir(stage).join(self.method.as_str()).join(format!("run-{}", self.seed))
    }

    /// The run of `unit`, or `None` for a unit of no run (clean, stats...).
    pub fn of(unit: &Unit) -> Option<RunKey> {
        unit.id.run_key()
    }
}

impl From<Params> for BTreeMap<String, serde_json::Value> {
    fn from(params: Params) -> Self {
        params.0
    }
}

/// One unit of work of a stage.
#[derive(Debug, Clone, PartialEq)]
pub struct Unit {
    /// Identifier in the lock (`clean`, `calibrate/cma-es/run-3`).
    pub id: UnitId,
    /// Files the unit reads.
    pub inputs: Vec<PathBuf>,
    /// The settings the unit reads, by name ([`Params`]), and values of its own such as `run`.
    pub params: BTreeMap<String, serde_json::Value>,
}

/// A stage of the pipeline.
pub trait Stage: Sync {
    /// Which stage.
    fn id(&self) -> StageId;
    /// Name (also the subcommand and the folder under `derived/`).
    fn name(&self) -> &'static str {
        self.id().as_str()
    }
    /// One line for `shoal status` and `--help`.
    fn about(&self) -> &'static str;
    /// Version of the stage's algorithm; bump it when outputs would change.
    fn version(&self) -> u32;
    /// Stages whose outputs this one reads.
    fn upstream(&self) -> &'static [StageId];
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

/// A stage as written: what one unit reads of the settings is a value of its own type
/// ([`StageDef::Inputs`]) that is both the unit's parameters (its fingerprint) and all of the
/// settings its run receives, so that a run cannot read a setting its fingerprint leaves out.
/// Every `StageDef` is a [`Stage`].
pub trait StageDef: Sync {
    /// What one unit reads of the settings. Serialised, each field is a parameter of the unit
    /// (`shoal status` names a changed one by its key); a field that cannot change an output
    /// (how often a checkpoint is written, the profile's name) is `#[serde(skip)]`, in sight.
    type Inputs<'s>: serde::Serialize;
    /// Which stage.
    fn id(&self) -> StageId;
    /// One line for `shoal status` and `--help`.
    fn about(&self) -> &'static str;
    /// Version of the stage's algorithm; bump it when outputs would change.
    fn version(&self) -> u32;
    /// Stages whose outputs this one reads.
    fn upstream(&self) -> &'static [StageId];
    /// Whether the stage applies to this configuration at all.
    fn enabled(&self, _settings: &Settings) -> bool {
        true
    }
    /// The units of work, each with the files it reads, given the lock (which records upstream
    /// outputs). Which units there are and which files they read follow the settings; the
    /// fingerprint holds both (the ids and the files' paths and hashes).
    fn units(&self, ctx: &Context, lock: &Lock) -> Result<Vec<(UnitId, Vec<PathBuf>)>>;
    /// What unit `id` reads of `settings`.
    fn inputs<'s>(&self, settings: &'s Settings, id: &UnitId) -> Result<Self::Inputs<'s>>;
    /// Runs one unit with its inputs (no other setting) and returns the files it wrote.
    fn run(
        &self,
        project: &Project,
        inputs: &Self::Inputs<'_>,
        unit: &Unit,
        lock: &Lock,
    ) -> Result<Vec<PathBuf>>;
}

impl<T: StageDef> Stage for T {
    fn id(&self) -> StageId {
        StageDef::id(self)
    }

    fn about(&self) -> &'static str {
        StageDef::about(self)
    }

    fn version(&self) -> u32 {
        StageDef::version(self)
    }

    fn upstream(&self) -> &'static [StageId] {
        StageDef::upstream(self)
    }

    fn plan(&self, ctx: &Context, lock: &Lock) -> Result<Vec<Unit>> {
        self.units(ctx, lock)?
            .into_iter()
            .map(|(id, inputs)| {
                let params = Params::of(&self.inputs(ctx.settings, &id)?).into();
                Ok(Unit { id, inputs, params })
            })
            .collect()
    }

    fn run(&self, ctx: &Context, unit: &Unit, lock: &Lock) -> Result<Vec<PathBuf>> {
        let inputs = self.inputs(ctx.settings, &unit.id)?;
        StageDef::run(self, &ctx.project, &inputs, unit, lock)
    }

    fn enabled(&self, settings: &Settings) -> bool {
        StageDef::enabled(self, settings)
    }
}

/// The run of a unit of a stage of runs (calibrate, evaluate), or an error naming the unit.
pub fn run_of(id: &UnitId) -> Result<RunKey> {
    id.run_key().ok_or_else(|| Error::Other(format!("{id}: a unit without its run")))
}

/// The outputs that the lock records for every unit of `stage`, sorted.
pub fn stage_outputs(ctx: &Project, lock: &Lock, stage: StageId) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = lock
        .units
        .values()
        .filter(|r| r.stage == stage.as_str())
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
pub fn status(ctx: &Context, stages: &[&dyn Stage]) -> Result<Vec<(UnitId, UnitState)>> {
    let lock = Lock::read(&ctx.lock_path())?;
    let mut out = Vec::new();
    let mut not_fresh: BTreeSet<StageId> = BTreeSet::new();
    for stage in stages {
        if !stage.enabled(ctx.settings) {
            continue;
        }
        let waits = names(stage.upstream().iter().filter(|u| not_fresh.contains(u)));
        if !waits.is_empty() {
            let reason = format!("upstream {waits} will re-run");
            let state = if lock.units.values().any(|r| r.stage == stage.name()) {
                UnitState::Stale(vec![reason])
            } else {
                UnitState::NeverRun
            };
            out.push((UnitId::whole(stage.id()), state));
            not_fresh.insert(stage.id());
            continue;
        }
        let units = stage.plan(ctx, &lock)?;
        for unit in &units {
            let a = assess(ctx, *stage, unit, &lock)?;
            if a.state != UnitState::Fresh {
                not_fresh.insert(stage.id());
            }
            out.push((unit.id, a.state));
        }
    }
    Ok(out)
}

/// What a run did.
#[derive(Debug, Clone, Default)]
pub struct RunSummary {
    /// Units that ran, with their seconds.
    pub ran: Vec<(UnitId, f64)>,
    /// Units that were fresh.
    pub fresh: Vec<UnitId>,
    /// Units that would run (dry run), with reasons; a stage whose upstream will re-run first
    /// is listed as its whole-stage id.
    pub would_run: Vec<(UnitId, Vec<String>)>,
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
    /// Restrict the target stages' units to these (e.g. method cma-es, run 3).
    pub unit_filter: Option<UnitFilter>,
}

/// Selects units by their typed identity (method, run), never by a substring of their id, so
/// that `--run 1` is run-1 and not also run-10 and run-11.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct UnitFilter {
    /// Only this method.
    pub method: Option<crate::config::MethodName>,
    /// Only this run seed.
    pub run: Option<u64>,
}

impl UnitFilter {
    /// Whether `unit` is selected: units without a method and run (clean, stats...) are not.
    pub fn matches(&self, unit: &Unit) -> bool {
        let Some(RunKey { method, seed }) = RunKey::of(unit) else { return false };
        self.method.is_none_or(|m| m == method) && self.run.is_none_or(|r| r == seed)
    }

    /// Checks the selection against the configuration: an unknown method, one not in
    /// `calibrate.methods`, or a run outside `0 .. calibrate.runs` is a usage error listing the
    /// valid values.
    pub fn parse(
        settings: &Settings,
        method: Option<crate::config::MethodName>,
        run: Option<u64>,
    ) -> Result<Self> {
        let c = &settings.calibrate;
        if let Some(m) = method.filter(|m| !c.methods.contains(m)) {
            let methods: Vec<&str> = c.methods.iter().map(|m| m.as_str()).collect();
            return Err(Error::Usage(format!(
                "--method {m}: not a method of calibrate.methods; valid: {}",
                methods.join(", ")
            )));
        }
        if let Some(r) = run {
            if r >= c.runs {
                let valid = match c.runs {
                    0 => "none (calibrate.runs = 0)".to_string(),
                    1 => "0".to_string(),
                    n => format!("0 to {} (calibrate.runs = {n})", n - 1),
                };
                return Err(Error::Usage(format!(
                    "--run {r}: outside calibrate.runs; valid: {valid}"
                )));
            }
        }
        Ok(UnitFilter { method, run })
    }
}

/// The names of `ids`, joined with commas (for messages).
fn names<'s>(ids: impl Iterator<Item = &'s StageId>) -> String {
    ids.map(|s| s.as_str()).collect::<Vec<_>>().join(", ")
}

fn downstream_closure(stages: &[&dyn Stage], roots: &[StageId]) -> BTreeSet<StageId> {
    let mut set: BTreeSet<StageId> = roots.iter().copied().collect();
    for stage in stages {
        if stage.upstream().iter().any(|u| set.contains(u)) {
            set.insert(stage.id());
        }
    }
    set
}

fn upstream_closure(stages: &[&dyn Stage], targets: &[StageId]) -> BTreeSet<StageId> {
    let mut set: BTreeSet<StageId> = targets.iter().copied().collect();
    for stage in stages.iter().rev() {
        if set.contains(&stage.id()) {
            set.extend(stage.upstream().iter().copied());
        }
    }
    set
}

/// The number of threads that `jobs` (0: all cores) stands for.
pub fn resolve_jobs(jobs: usize) -> usize {
    if jobs > 0 {
        jobs
    } else {
        std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
    }
}

/// Every unit of `stage` with its state against `lock` (for `shoal slurm submit`).
pub fn unit_states(
    ctx: &Context,
    stage: &dyn Stage,
    lock: &Lock,
) -> Result<Vec<(Unit, UnitState)>> {
    stage
        .plan(ctx, lock)?
        .into_iter()
        .map(|u| {
            let a = assess(ctx, stage, &u, lock)?;
            Ok((u, a.state))
        })
        .collect()
}

/// Brings every stale unit up to date, in pipeline order. The stale units of one stage are
/// independent (calibration runs of every method, evaluations of every run): they run
/// concurrently, `--jobs` threads shared among them, with the same artefacts as one at a time.
/// A unit that another process holds (its lease) is skipped, with a message, and waited for at
/// the end of the stage; if that process did not complete it, this one runs it.
pub fn run(ctx: &Context, stages: &[&dyn Stage], options: &RunOptions) -> Result<RunSummary> {
    let ids = |names: &[String]| -> Result<Vec<StageId>> {
        names
            .iter()
            .map(|name| {
                stages.iter().find(|s| s.name() == name).map(|s| s.id()).ok_or_else(|| {
                    let names: Vec<&str> = stages.iter().map(|s| s.name()).collect();
                    Error::Usage(format!("unknown stage `{name}`; stages: {names:?}"))
                })
            })
            .collect()
    };
    let targets = ids(&options.targets)?;
    let force = ids(&options.force)?;
    let wanted = if targets.is_empty() { None } else { Some(upstream_closure(stages, &targets)) };
    let forced = downstream_closure(stages, &force);
    if !options.dry_run {
        sweep_project_temporaries(ctx);
    }
    let lock_path = ctx.lock_path();
    let mut lock = Lock::read(&lock_path)?;
    let mut summary = RunSummary::default();
    let mut pending: BTreeSet<StageId> = BTreeSet::new();
    for stage in stages {
        if !stage.enabled(ctx.settings) || wanted.as_ref().is_some_and(|w| !w.contains(&stage.id()))
        {
            continue;
        }
        if options.dry_run && stage.upstream().iter().any(|u| pending.contains(u)) {
            let waits = names(stage.upstream().iter().filter(|u| pending.contains(u)));
            summary
                .would_run
                .push((UnitId::whole(stage.id()), vec![format!("upstream {waits} will re-run")]));
            pending.insert(stage.id());
            continue;
        }
        let filter = options.unit_filter.as_ref().filter(|_| targets.contains(&stage.id()));
        let is_forced = forced.contains(&stage.id());
        let mut todo = Vec::new();
        for unit in stage.plan(ctx, &lock)? {
            if filter.is_some_and(|f| !f.matches(&unit)) {
                continue;
            }
            match stale_reasons(ctx, *stage, &unit, &lock, is_forced)? {
                None => summary.fresh.push(unit.id),
                Some(reasons) if options.dry_run => {
                    summary.would_run.push((unit.id, reasons));
                    pending.insert(stage.id());
                }
                Some(reasons) => todo.push((unit, reasons)),
            }
        }
        if !todo.is_empty() {
            run_units(ctx, *stage, todo, is_forced, &mut summary)?;
            lock = Lock::read(&lock_path)?;
        }
    }
    Ok(summary)
}

/// None when `unit` is fresh (and not forced), else why it must run.
fn stale_reasons(
    ctx: &Context,
    stage: &dyn Stage,
    unit: &Unit,
    lock: &Lock,
    forced: bool,
) -> Result<Option<Vec<String>>> {
    if forced {
        return Ok(Some(vec!["forced".to_string()]));
    }
    Ok(match assess(ctx, stage, unit, lock)?.state {
        UnitState::Fresh => {
            if ctx.verbosity >= Verbosity::Verbose {
                eprintln!("{:<28} fresh", unit.id);
            }
            None
        }
        UnitState::Stale(r) => Some(r),
        UnitState::NeverRun => Some(vec!["never run".to_string()]),
    })
}

/// What the workers of [`run_units`] share.
struct Shared {
    queue: std::collections::VecDeque<(Unit, Vec<String>)>,
    deferred: Vec<(Unit, Vec<String>)>,
    error: Option<Error>,
    summary: RunSummary,
}

/// The shared state; a worker that panicked leaves it consistent (it only pushes whole entries).
fn lock(s: &std::sync::Mutex<Shared>) -> std::sync::MutexGuard<'_, Shared> {
    s.lock().unwrap_or_else(|e| e.into_inner())
}

/// Runs the stale units of one stage, several at a time.
fn run_units(
    ctx: &Context,
    stage: &dyn Stage,
    todo: Vec<(Unit, Vec<String>)>,
    forced: bool,
    summary: &mut RunSummary,
) -> Result<()> {
    let jobs = resolve_jobs(ctx.jobs);
    let shared = std::sync::Mutex::new(Shared {
        queue: todo.into_iter().collect(),
        deferred: Vec::new(),
        error: None,
        summary: std::mem::take(summary),
    });
    loop {
        let n = lock(&shared).queue.len();
        if n == 0 {
            break;
        }
        let workers = n.min(jobs);
        let mut unit_ctx = ctx.clone();
        unit_ctx.jobs = (jobs / workers).max(1);
        std::thread::scope(|scope| {
            for _ in 0..workers {
                scope.spawn(|| worker(&unit_ctx, stage, forced, &shared));
            }
        });
        let mut s = lock(&shared);
        if let Some(e) = s.error.take() {
            *summary = std::mem::take(&mut s.summary);
            return Err(e);
        }
        // Units that other processes held: wait for them, then look again (they are fresh,
        // or their holder failed and this process runs them).
        let deferred = std::mem::take(&mut s.deferred);
        drop(s);
        for (unit, reasons) in deferred {
            lease::wait_until_free(&ctx.lock_path(), &unit.id);
            lock(&shared).queue.push_back((unit, reasons));
        }
    }
    *summary = std::mem::take(&mut lock(&shared).summary);
    Ok(())
}

fn worker(ctx: &Context, stage: &dyn Stage, forced: bool, shared: &std::sync::Mutex<Shared>) {
    loop {
        let next = {
            let mut s = lock(shared);
            if s.error.is_some() {
                return;
            }
            if let Some(signal) = crate::interrupt::requested() {
                if !s.queue.is_empty() {
                    s.error = Some(Error::Interrupted {
                        signal,
                        what: "stopped before the remaining units; run again to go on".into(),
                    });
                }
                return;
            }
            s.queue.pop_front()
        };
        let Some((unit, reasons)) = next else { return };
        match run_one(ctx, stage, &unit, &reasons, forced) {
            Ok(Outcome::Ran(seconds, outputs)) => {
                let mut s = lock(shared);
                for p in &outputs {
                    if let Some(dir) = p.parent() {
                        s.summary.outputs.insert(dir.to_path_buf());
                    }
                }
                s.summary.ran.push((unit.id, seconds));
            }
            Ok(Outcome::FreshNow) => lock(shared).summary.fresh.push(unit.id),
            Ok(Outcome::Held(holder)) => {
                if ctx.verbosity >= Verbosity::Normal {
                    eprintln!(
                        "{:<28} running in {holder}: skipped for now, waited for later",
                        unit.id
                    );
                }
                lock(shared).deferred.push((unit, reasons));
            }
            Err(e) => {
                let mut s = lock(shared);
                // An interruption reported by one unit is the one to show.
                if s.error.is_none() || matches!(e, Error::Interrupted { .. }) {
                    s.error = Some(e);
                }
                return;
            }
        }
    }
}

enum Outcome {
    Ran(f64, Vec<PathBuf>),
    FreshNow,
    Held(lease::Holder),
}

/// Runs one unit under its lease and records it in the lock.
fn run_one(
    ctx: &Context,
    stage: &dyn Stage,
    unit: &Unit,
    reasons: &[String],
    forced: bool,
) -> Result<Outcome> {
    let lock_path = ctx.lock_path();
    let _lease = match lease::try_acquire(&lock_path, &unit.id)? {
        lease::Acquired::Taken(l) => l,
        lease::Acquired::HeldBy(h) => return Ok(Outcome::Held(h)),
    };
    // Another process may have completed the unit since it was assessed.
    let current = Lock::read(&lock_path)?;
    let a = assess(ctx, stage, unit, &current)?;
    if a.state == UnitState::Fresh && !forced {
        if ctx.verbosity >= Verbosity::Verbose {
            eprintln!("{:<28} fresh (completed by another process)", unit.id);
        }
        return Ok(Outcome::FreshNow);
    }
    if ctx.verbosity >= Verbosity::Normal {
        eprintln!("{:<28} running ({})", unit.id, reasons.join("; "));
    }
    // The lock must never call fresh what is being rewritten.
    let lock = Lock::update(&lock_path, |l| {
        l.units.remove(&unit.id);
    })?;
    let started = Instant::now();
    let outputs = stage.run(ctx, unit, &lock)?;
    let seconds = started.elapsed().as_secs_f64();
    let mut hashed = BTreeMap::new();
    for p in &outputs {
        hashed.insert(relative(&ctx.root, p), hash_file(p, None)?);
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
    Lock::update(&lock_path, |l| {
        l.units.insert(unit.id, record);
    })?;
    if ctx.verbosity >= Verbosity::Normal {
        eprintln!("{:<28} done in {seconds:.2} s ({} files)", unit.id, outputs.len());
    }
    Ok(Outcome::Ran(seconds, outputs))
}

/// Removes the temporaries that killed runs left in `derived/` and `reports/` (folders shoal
/// owns, so the names of older versions go too), saying so.
fn sweep_project_temporaries(ctx: &Project) {
    for dir in [ctx.derived(), ctx.root.join("reports")] {
        for path in crate::atomic::sweep_stale_temporaries(&dir, true, true) {
            if ctx.verbosity >= Verbosity::Normal {
                eprintln!("removed {}, left by an interrupted run", relative(&ctx.root, &path));
            }
        }
    }
}

/// Makes `path` relative to the root for display.
pub fn display_path(ctx: &Project, path: &Path) -> String {
    relative(&ctx.root, path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::MethodName;

    #[test]
    fn params_name_typed_slices_and_report_the_changed_leaf() {
        #[derive(serde::Serialize)]
        struct Sim {
            agents: usize,
            frames: usize,
        }
        let old: BTreeMap<_, _> = Params::new().with("sim", &Sim { agents: 5, frames: 9 }).into();
        let new: BTreeMap<_, _> = Params::new().with("sim", &Sim { agents: 6, frames: 9 }).into();
        let mut reasons = Vec::new();
        diff_values("sim", old.get("sim"), new.get("sim"), &mut reasons);
        assert_eq!(reasons, ["key `sim.agents` changed (5 -> 6)"]);
    }

    #[test]
    fn a_unit_of_one_run_carries_its_run_key() {
        let run = RunKey { method: MethodName::CMA_ES, seed: 3 };
        let unit = |id: UnitId| Unit { id, inputs: Vec::new(), params: BTreeMap::new() };
        assert_eq!(RunKey::of(&unit(run.unit_id(StageId::Evaluate))), Some(run));
        assert_eq!(RunKey::of(&unit(UnitId::whole(StageId::Clean))), None);
        assert_eq!(run.unit_id(StageId::Evaluate).to_string(), "evaluate/cma-es/run-3");
    }
}
