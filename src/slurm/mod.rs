//! The pipeline on a Slurm cluster: `shoal slurm submit` writes sbatch scripts under
//! `derived/slurm/<submission-id>/` and submits
//!
//! 1. a job that brings synth, clean and metrics up to date, when any of them is stale;
//! 2. a job array with one task per stale calibration unit (`shoal calibrate --method M --run
//!    R`), depending on it;
//! 3. a job `shoal run` (evaluate, stats, figures, report), `--dependency=afterok` on the array.
//!
//! Every task runs with the global options given to `submit`, so the jobs compute what a local
//! `shoal run` with the same options would. Array tasks ask for SIGUSR1 before their time limit:
//! shoal writes its checkpoint and exits with 138, and the task requeues itself
//! (`scontrol requeue`) to resume. Each script writes `results/<name>.exit`, and
//! `shoal slurm status` reads those, the lock and `squeue`.

pub mod script;

pub use crate::config::slurm::{valid_mem, valid_time, SlurmSettings};
use crate::error::{Error, Result};
use crate::pipeline::lock::Lock;
use crate::pipeline::stage::unit_states;
use crate::pipeline::Global;
use crate::pipeline::StageId;
use crate::pipeline::{stages, UnitState};
use script::{Kind, ScriptInputs, Task};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// Flags of `shoal slurm submit` that override `[slurm]`.
#[derive(Debug, Clone, Default)]
pub struct SubmitOptions {
    /// `--partition`.
    pub partition: Option<String>,
    /// `--account`.
    pub account: Option<String>,
    /// `--qos`.
    pub qos: Option<String>,
    /// `--time`.
    pub time: Option<String>,
    /// `--cpus-per-task`.
    pub cpus_per_task: Option<usize>,
    /// `--mem`.
    pub mem: Option<String>,
    /// `--array-parallelism`.
    pub array_parallelism: Option<usize>,
    /// `--signal-grace`.
    pub signal_grace_s: Option<u32>,
    /// `--sbatch` (added to the configured lines).
    pub sbatch: Vec<String>,
    /// `--setup` (added to the configured lines).
    pub setup: Vec<String>,
    /// `--shoal`.
    pub shoal: Option<String>,
    /// Print the scripts and sbatch command lines; submit nothing.
    pub dry_run: bool,
    /// Block until the final job ends; fail naming the units that failed.
    pub wait: bool,
}

impl SubmitOptions {
    /// `settings` with these flags applied, checked as the configuration is
    /// ([`SlurmSettings::validate`], with the flag's name in the error).
    pub fn apply(&self, mut s: SlurmSettings) -> Result<SlurmSettings> {
        let set = |target: &mut String, v: &Option<String>| {
            if let Some(v) = v {
                *target = v.clone();
            }
        };
        set(&mut s.partition, &self.partition);
        set(&mut s.account, &self.account);
        set(&mut s.qos, &self.qos);
        set(&mut s.time, &self.time);
        set(&mut s.mem, &self.mem);
        set(&mut s.shoal, &self.shoal);
        if let Some(c) = self.cpus_per_task {
            s.cpus_per_task = c;
        }
        if let Some(k) = self.array_parallelism {
            s.array_parallelism = k;
        }
        if let Some(g) = self.signal_grace_s {
            s.signal_grace_s = g;
        }
        s.sbatch.extend(self.sbatch.iter().cloned());
        s.setup.extend(self.setup.iter().cloned());
        s.validate().map_err(|e| {
            // The configuration's values passed already: the flag is at fault.
            let flag = match e.key.as_str() {
                "signal_grace_s" => "signal-grace".to_string(),
                key => key.replace('_', "-"),
            };
            Error::Usage(format!("--{flag}: {}", e.message))
        })?;
        Ok(s)
    }
}

/// `derived/slurm/<id>/submission.json`: what was submitted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Submission {
    /// The submission id (its folder's name).
    pub id: String,
    /// When it was submitted (seconds since the epoch).
    pub created_unix: u64,
    /// Job id of the upstream job, if any.
    pub upstream_job: Option<String>,
    /// Job id of the calibration array, if any.
    pub array_job: Option<String>,
    /// Job id of the final `shoal run`, if any.
    pub final_job: Option<String>,
    /// The array's tasks.
    pub tasks: Vec<Task>,
}

impl Submission {
    /// Its folder under the project.
    pub fn dir(derived: &Path, id: &str) -> PathBuf {
        derived.join("slurm").join(id)
    }

    /// Reads `derived/slurm/<id>/submission.json`; without `id`, the latest submission.
    pub fn read(derived: &Path, id: Option<&str>) -> Result<Option<Submission>> {
        let id = match id {
            Some(id) => id.to_string(),
            None => {
                let root = derived.join("slurm");
                let mut ids: Vec<String> = match std::fs::read_dir(&root) {
                    Ok(entries) => entries
                        .filter_map(|e| e.ok())
                        .filter(|e| e.path().join("submission.json").is_file())
                        .map(|e| e.file_name().to_string_lossy().into_owned())
                        .collect(),
                    Err(_) => return Ok(None),
                };
                ids.sort();
                match ids.pop() {
                    Some(id) => id,
                    None => return Ok(None),
                }
            }
        };
        let path = Submission::dir(derived, &id).join("submission.json");
        if !path.is_file() {
            return Err(Error::Usage(format!("no submission {id}: {} is missing", path.display())));
        }
        crate::atomic::read_json(&path).map(Some)
    }

    /// The job id of array task `index` (`<array>_<index>`).
    pub fn task_job(&self, index: usize) -> Option<String> {
        self.array_job.as_ref().map(|a| format!("{a}_{index}"))
    }
}

/// What is stale: the data stages, and the calibration units (typed) to run.
struct Stale {
    upstream: bool,
    tasks: Vec<Task>,
    downstream: bool,
}

fn stale(ctx: &crate::pipeline::Context) -> Result<Stale> {
    let lock = Lock::read(&ctx.lock_path())?;
    let mut upstream = false;
    for id in [StageId::Synth, StageId::Clean, StageId::Metrics] {
        let stage = stages::by_id(id);
        if !stage.enabled(ctx.settings) {
            continue;
        }
        if unit_states(ctx, stage, &lock)?.iter().any(|(_, s)| *s != UnitState::Fresh) {
            upstream = true;
            break;
        }
    }
    let calibrate = stages::by_id(StageId::Calibrate);
    let units = if upstream {
        calibrate.plan(ctx, &lock)?.into_iter().map(|u| (u, UnitState::NeverRun)).collect()
    } else {
        unit_states(ctx, calibrate, &lock)?
    };
    let mut tasks = Vec::new();
    for (unit, state) in units {
        if state == UnitState::Fresh {
            continue;
        }
        let crate::pipeline::RunKey { method, seed: run } = crate::pipeline::RunKey::of(&unit)
            .ok_or_else(|| Error::Other(format!("{}: a unit without its run", unit.id)))?;
        tasks.push(Task { index: tasks.len(), method: method.to_string(), run, unit: unit.id });
    }
    let downstream = upstream
        || !tasks.is_empty()
        || crate::pipeline::status(ctx, &stages::all())?
            .iter()
            .any(|(_, s)| *s != UnitState::Fresh);
    Ok(Stale { upstream, tasks, downstream })
}

fn now_unix() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0)
}

/// `YYYYMMDD-HHMMSS` (UTC) of a Unix time.
pub fn timestamp(unix: u64) -> String {
    // The report's calendar date, `YYYY-MM-DD HH:MM UTC`, with the seconds added.
    let date = crate::report::utc_date(unix);
    let digits: String = date.trim_end_matches(" UTC").replace(['-', ':'], "").replace(' ', "-");
    format!("{digits}{:02}", unix % 60)
}

/// The global options to pass to every job, unchanged.
fn global_args(global: &Global) -> Vec<String> {
    let mut args = Vec::new();
    if let Some(c) = &global.config {
        args.push("--config".to_string());
        args.push(c.display().to_string());
    }
    if let Some(p) = &global.profile {
        args.push("--profile".to_string());
        args.push(p.clone());
    }
    for s in &global.overrides {
        args.push("--set".to_string());
        args.push(s.clone());
    }
    args
}

fn tool(name: &str, args: &[String]) -> Result<String> {
    let out = Command::new(name).args(args).output().map_err(|e| {
        Error::Other(format!(
            "cannot run `{name}` ({e}): is Slurm installed here? `shoal slurm submit --dry-run` \
             prints the scripts without it"
        ))
    })?;
    if !out.status.success() {
        return Err(Error::Other(format!(
            "`{name} {}` failed: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        )));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Submits the stale part of the pipeline; returns the submission (None when nothing is stale
/// or on a dry run).
pub fn submit(global: &Global, options: &SubmitOptions) -> Result<Option<Submission>> {
    let settings = global.settings()?;
    let slurm = options.apply(settings.slurm.clone())?;
    let ctx = global.context(&settings);
    let started = Instant::now();
    let stale = stale(&ctx)?;
    if !stale.downstream {
        println!("nothing to submit: every stage is fresh (profile {})", settings.profile);
        return Ok(None);
    }
    let workdir = std::env::current_dir().map_err(|e| Error::io(".", e))?;
    let root = std::fs::canonicalize(&ctx.root).map_err(|e| Error::io(&ctx.root, e))?;
    let derived = root.join("derived");
    let mut id = timestamp(now_unix());
    let mut n = 2;
    while Submission::dir(&derived, &id).exists() {
        id = format!("{}-{n}", timestamp(now_unix()));
        n += 1;
    }
    let dir = Submission::dir(&derived, &id);
    let shoal = if slurm.shoal.is_empty() {
        std::env::current_exe()
            .map_err(|e| Error::Other(format!("cannot find this binary's path: {e}")))?
            .display()
            .to_string()
    } else {
        slurm.shoal.clone()
    };
    let globals = global_args(global);
    let inputs = ScriptInputs {
        slurm: &slurm,
        dir: &dir,
        workdir: &workdir,
        shoal: &shoal,
        globals: &globals,
    };
    let mut jobs: Vec<(Kind, String)> = Vec::new();
    if stale.upstream {
        jobs.push((Kind::Upstream, script::render(Kind::Upstream, &inputs, &[])));
    }
    if !stale.tasks.is_empty() {
        jobs.push((Kind::Array, script::render(Kind::Array, &inputs, &stale.tasks)));
    }
    jobs.push((Kind::Final, script::render(Kind::Final, &inputs, &[])));

    let script_path = |kind: Kind| dir.join(format!("{}.sh", kind.name()));
    if options.dry_run {
        for (kind, text) in &jobs {
            println!("# ---- {} ----", script_path(*kind).display());
            println!("{text}");
        }
        println!("# ---- sbatch command lines (nothing submitted: --dry-run) ----");
        let mut dependency: Option<String> = None;
        for (kind, _) in &jobs {
            let dep = dependency
                .as_ref()
                .map(|d| format!(" --dependency=afterok:{d}"))
                .unwrap_or_default();
            println!("sbatch --parsable{dep} {}", script_path(*kind).display());
            dependency = Some(format!("<{} job id>", kind.name()));
        }
        if !stale.tasks.is_empty() {
            println!(
                "# array: {} task(s), one per stale calibration unit; final job afterok on it",
                stale.tasks.len()
            );
        }
        return Ok(None);
    }

    std::fs::create_dir_all(dir.join("logs")).map_err(|e| Error::io(&dir, e))?;
    std::fs::create_dir_all(dir.join("results")).map_err(|e| Error::io(&dir, e))?;
    let mut submission = Submission {
        id: id.clone(),
        created_unix: now_unix(),
        upstream_job: None,
        array_job: None,
        final_job: None,
        tasks: stale.tasks.clone(),
    };
    let json_path = dir.join("submission.json");
    let mut dependency: Option<String> = None;
    for (kind, text) in &jobs {
        let path = script_path(*kind);
        crate::atomic::write_atomic(&path, text.as_bytes())?;
        let mut args = vec!["--parsable".to_string()];
        if let Some(d) = &dependency {
            args.push(format!("--dependency=afterok:{d}"));
        }
        args.push(path.display().to_string());
        let out = tool("sbatch", &args)?;
        // `--parsable` prints `jobid` or `jobid;cluster`.
        let job = out.trim().split(';').next().unwrap_or("").to_string();
        if job.is_empty() {
            return Err(Error::Other(format!("sbatch printed no job id for {}", path.display())));
        }
        match kind {
            Kind::Upstream => submission.upstream_job = Some(job.clone()),
            Kind::Array => submission.array_job = Some(job.clone()),
            Kind::Final => submission.final_job = Some(job.clone()),
        }
        crate::atomic::write_json(&json_path, &submission)?;
        dependency = Some(job);
    }
    println!(
        "submitted {id}: {}{} task(s){}, final job {}",
        submission.upstream_job.as_ref().map(|j| format!("upstream job {j}, ")).unwrap_or_default(),
        submission.tasks.len(),
        submission.array_job.as_ref().map(|j| format!(" in array {j}")).unwrap_or_default(),
        submission.final_job.as_deref().unwrap_or("-"),
    );
    println!("scripts and logs in {}; follow with `shoal slurm status`", dir.display());
    if options.wait {
        wait(&ctx, &submission, &dir)?;
        println!(
            "submission {id}: every job succeeded, {:.1} s from submit to report",
            started.elapsed().as_secs_f64()
        );
    }
    Ok(Some(submission))
}

/// A job's state in squeue: (state, reason).
type QueueStates = BTreeMap<String, (String, String)>;

/// The states squeue knows of `jobs` (array tasks one per line, as `<array>_<index>`).
fn queue_states(jobs: &[&str]) -> QueueStates {
    if jobs.is_empty() {
        return QueueStates::new();
    }
    let args = vec![
        "-h".to_string(),
        "-r".to_string(),
        "--states=all".to_string(),
        "-o".to_string(),
        "%i|%T|%r".to_string(),
        "-j".to_string(),
        jobs.join(","),
    ];
    // Jobs that slurmctld has forgotten make squeue fail: they are over.
    let Ok(out) = tool("squeue", &args) else { return QueueStates::new() };
    out.lines()
        .filter_map(|l| {
            let mut parts = l.trim().splitn(3, '|');
            Some((
                parts.next()?.to_string(),
                (parts.next()?.to_string(), parts.next().unwrap_or("").to_string()),
            ))
        })
        .collect()
}

fn is_active(state: &str) -> bool {
    matches!(
        state,
        "PENDING"
            | "RUNNING"
            | "CONFIGURING"
            | "COMPLETING"
            | "SUSPENDED"
            | "REQUEUED"
            | "REQUEUE_HOLD"
            | "REQUEUE_FED"
            | "RESIZING"
            | "SIGNALING"
            | "STAGE_OUT"
            | "RESV_DEL_HOLD"
    )
}

fn exit_code(dir: &Path, name: &str) -> Option<i32> {
    std::fs::read_to_string(dir.join("results").join(format!("{name}.exit")))
        .ok()
        .and_then(|s| s.trim().parse().ok())
}

fn jobs_of(s: &Submission) -> Vec<&str> {
    [&s.upstream_job, &s.array_job, &s.final_job]
        .into_iter()
        .flatten()
        .map(String::as_str)
        .collect()
}

/// Blocks until every job of the submission has ended; fails naming the failed units and logs.
fn wait(ctx: &crate::pipeline::Context, s: &Submission, dir: &Path) -> Result<()> {
    let jobs = jobs_of(s);
    loop {
        let states = queue_states(&jobs);
        let mut active = false;
        for (job, (state, reason)) in &states {
            if state == "PENDING" && reason == "DependencyNeverSatisfied" {
                eprintln!("job {job} can never start (a job it depends on failed): cancelling it");
                let _ = tool("scancel", std::slice::from_ref(job));
            } else if is_active(state) {
                active = true;
            }
        }
        if !active {
            break;
        }
        std::thread::sleep(Duration::from_secs(1));
    }
    let lock = Lock::read(&ctx.lock_path())?;
    let mut failed = Vec::new();
    let log = |name: &str| dir.join("logs").join(format!("{name}.log")).display().to_string();
    if s.upstream_job.is_some() && exit_code(dir, "upstream") != Some(0) {
        failed
            .push(format!("upstream (synth, clean, metrics): {}", describe(dir, "upstream", &log)));
    }
    for t in &s.tasks {
        let code = exit_code(dir, &t.stem());
        if code != Some(0) || !lock.units.contains_key(&t.unit) {
            failed.push(format!("{}: {}", t.unit, describe(dir, &t.stem(), &log)));
        }
    }
    if exit_code(dir, "final") != Some(0) {
        failed.push(format!("final shoal run: {}", describe(dir, "final", &log)));
    }
    if failed.is_empty() {
        Ok(())
    } else {
        Err(Error::Other(format!(
            "submission {}: {} job(s) did not succeed:\n  {}",
            s.id,
            failed.len(),
            failed.join("\n  ")
        )))
    }
}

fn describe(dir: &Path, name: &str, log: &dyn Fn(&str) -> String) -> String {
    match exit_code(dir, name) {
        Some(code) => format!("exit {code}, log {}", log(name)),
        None => format!(
            "did not run to the end (cancelled, killed or never started), log {}",
            log(name)
        ),
    }
}

/// `shoal slurm status`: each calibration unit as fresh (lock), pending or running (squeue),
/// failed (exit code and log) or never run, and the upstream and final jobs.
pub fn status(global: &Global, id: Option<&str>) -> Result<()> {
    let settings = global.settings()?;
    let ctx = global.context(&settings);
    let derived = ctx.derived();
    let submission = Submission::read(&derived, id)?;
    let lock = Lock::read(&ctx.lock_path())?;
    let states = submission.as_ref().map(|s| queue_states(&jobs_of(s))).unwrap_or_default();
    let dir = submission.as_ref().map(|s| Submission::dir(&derived, &s.id));
    match &submission {
        Some(s) => println!("submission {} (profile {})", s.id, settings.profile),
        None => println!(
            "no submission under {} (profile {})",
            derived.join("slurm").display(),
            settings.profile
        ),
    }
    let job_line = |label: &str, job: &Option<String>, name: &str| {
        let (Some(job), Some(dir)) = (job, &dir) else { return };
        let text = match states.get(job) {
            Some((state, reason)) if is_active(state) => {
                format!("{} (job {job}{})", state.to_lowercase(), paren(reason))
            }
            _ => match exit_code(dir, name) {
                Some(0) => format!("done (job {job})"),
                Some(code) => format!(
                    "failed (job {job}, exit {code}), log {}",
                    dir.join("logs").join(format!("{name}.log")).display()
                ),
                None => format!("ended without a result (job {job})"),
            },
        };
        println!("{label:<28} {text}");
    };
    if let Some(s) = &submission {
        job_line("upstream job", &s.upstream_job, "upstream");
    }
    let calibrate = stages::by_id(StageId::Calibrate);
    let units = unit_states(&ctx, calibrate, &lock)?;
    for (unit, state) in units {
        let task = submission.as_ref().and_then(|s| s.tasks.iter().find(|t| t.unit == unit.id));
        let queued = task
            .and_then(|t| submission.as_ref().and_then(|s| s.task_job(t.index)))
            .and_then(|job| states.get(&job).map(|st| (job, st.clone())));
        let text = match (&state, queued, task) {
            (UnitState::Fresh, _, _) => "fresh".to_string(),
            (_, Some((job, (st, reason))), _) if is_active(&st) => {
                format!("{} (job {job}{})", st.to_lowercase(), paren(&reason))
            }
            (_, _, Some(t))
                if dir.as_ref().and_then(|d| exit_code(d, &t.stem())).is_some_and(|c| c != 0) =>
            {
                let d = dir.as_deref().unwrap_or(Path::new("."));
                format!(
                    "failed (exit {}), log {}",
                    exit_code(d, &t.stem()).unwrap_or(-1),
                    d.join("logs").join(format!("{}.log", t.stem())).display()
                )
            }
            _ => match crate::pipeline::lease::holder(&ctx.lock_path(), &unit.id) {
                Some(h) => format!("running ({h})"),
                None if state == UnitState::NeverRun => "never run".to_string(),
                None => "stale".to_string(),
            },
        };
        println!("{:<28} {text}", unit.id);
    }
    if let Some(s) = &submission {
        job_line("final job (shoal run)", &s.final_job, "final");
    }
    Ok(())
}

fn paren(reason: &str) -> String {
    if reason.is_empty() || reason == "None" {
        String::new()
    } else {
        format!(", {reason}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slurm_times_and_sizes_are_recognised() {
        for t in ["30", "30:00", "4:00:00", "1-12", "1-12:00", "2-00:00:00", "UNLIMITED"] {
            assert!(valid_time(t), "{t}");
        }
        for t in ["", "4h", "1:2:3:4", "a-1", "-1", "1:"] {
            assert!(!valid_time(t), "{t}");
        }
        for m in ["4G", "500M", "1024", "2t"] {
            assert!(valid_mem(m), "{m}");
        }
        for m in ["", "G", "4GB", "1.5G"] {
            assert!(!valid_mem(m), "{m}");
        }
    }

    #[test]
    fn a_bad_flag_is_refused_by_the_settings_rules_naming_the_flag() {
        let settings = crate::config::Settings::embedded("paper").unwrap().slurm;
        assert!(settings.validate().is_ok());
        for (options, flag) in [
            (SubmitOptions { time: Some("4h".into()), ..Default::default() }, "--time: "),
            (SubmitOptions { cpus_per_task: Some(0), ..Default::default() }, "--cpus-per-task: "),
            (
                SubmitOptions { signal_grace_s: Some(70_000), ..Default::default() },
                "--signal-grace: ",
            ),
            (SubmitOptions { qos: Some("a b".into()), ..Default::default() }, "--qos: "),
        ] {
            let message = options.apply(settings.clone()).unwrap_err().to_string();
            assert!(message.contains(flag), "{message}");
        }
    }

    #[test]
    fn timestamps_are_utc_calendar_dates() {
        assert_eq!(timestamp(0), "19700101-000000");
        assert_eq!(timestamp(951_782_400), "20000229-000000");
        assert_eq!(timestamp(1_765_830_000 + 45), "20251215-202045");
    }
}
