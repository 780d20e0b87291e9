//! `shoal slurm submit` against a real one-node Slurm cluster (tests/slurm/start-cluster.sh):
//! the submitted pipeline equals a local `shoal run`, and a task signalled before its time limit
//! checkpoints, requeues itself and ends as an uninterrupted run. Without Slurm these tests skip
//! with the reason; under `CI=true` they fail when the cluster cannot be started.

use crate::common;
use common::Project;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::{Arc, Mutex, Weak};

/// The running cluster; stopped (each daemon by its pid) when the last test holding it ends.
struct Cluster {
    dir: tempfile::TempDir,
}

impl Cluster {
    fn conf(&self) -> PathBuf {
        self.dir.path().join("slurm.conf")
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/slurm/stop-cluster.sh");
        let _ = Command::new("bash").arg(script).arg(self.dir.path()).status();
    }
}

static CLUSTER: Mutex<Weak<Cluster>> = Mutex::new(Weak::new());

fn ci() -> bool {
    std::env::var("CI").map(|v| v == "true").unwrap_or(false)
}

fn skip_or_fail(reason: &str) -> Option<Arc<Cluster>> {
    if ci() {
        panic!("CI=true but Slurm cannot be started: {reason}");
    }
    eprintln!("skipping: {reason}");
    None
}

/// Starts the cluster, or shares the one a concurrent test started.
fn cluster() -> Option<Arc<Cluster>> {
    let mut slot = CLUSTER.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(c) = slot.upgrade() {
        return Some(c);
    }
    let found = |tool: &str| {
        ["/usr/sbin", "/usr/bin", "/usr/local/sbin", "/usr/local/bin"]
            .iter()
            .any(|d| Path::new(d).join(tool).is_file())
    };
    for tool in ["slurmctld", "slurmd", "munged", "sbatch"] {
        if !found(tool) {
            return skip_or_fail(&format!(
                "{tool} is not installed (Debian: apt-get install slurmd slurmctld slurm-client munge)"
            ));
        }
    }
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        return skip_or_fail("the Slurm daemons must be started as root");
    }
    let dir = tempfile::tempdir().expect("temporary folder");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/slurm/start-cluster.sh");
    // A port of its own, so that a cluster already on the machine is not disturbed.
    let port = 20000 + (std::process::id() % 20000) as u16 / 2 * 2;
    let cluster = Cluster { dir };
    let out = Command::new("bash")
        .arg(&script)
        .arg(cluster.dir.path())
        .env("SHOAL_SLURM_PORT", port.to_string())
        .output()
        .expect("run start-cluster.sh");
    if !out.status.success() {
        let logs = std::fs::read_to_string(cluster.dir.path().join("log/slurmctld.log"))
            .unwrap_or_default();
        return skip_or_fail(&format!(
            "start-cluster.sh failed: {}{}\n{logs}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    let cluster = Arc::new(cluster);
    *slot = Arc::downgrade(&cluster);
    Some(cluster)
}

fn shoal(cluster: &Cluster, dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(args)
        .current_dir(dir)
        .env("SLURM_CONF", cluster.conf())
        .output()
        .expect("run shoal")
}

fn text(out: &Output) -> String {
    format!("{}\n{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr))
}

/// Every artefact under raw/, derived/ and reports/, except the submission's own folder, leases
/// and the lock; the lock separately, with its timings (seconds, finish and modification times)
/// removed.
fn artefacts(dir: &Path) -> (BTreeMap<String, Vec<u8>>, serde_json::Value) {
    fn untimed(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(map) => {
                for key in ["seconds", "finished_unix", "mtime_ns"] {
                    map.remove(key);
                }
                map.values_mut().for_each(untimed);
            }
            serde_json::Value::Array(items) => items.iter_mut().for_each(untimed),
            _ => {}
        }
    }
    let out = common::artefacts(dir);
    let mut lock: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("derived/shoal.lock")).unwrap()).unwrap();
    untimed(&mut lock);
    // The report prints the stage timings, so its hashes in the lock differ with them.
    if let Some(outputs) = lock.pointer_mut("/units/report/outputs").and_then(|o| o.as_object_mut())
    {
        outputs.retain(|k, _| !k.starts_with("reports/report."));
    }
    (out, lock)
}

/// Two methods × three runs, small budgets and frames.
const TINY: &str = r#"
[profiles.quick]
synth.trials = 2
synth.frames = 600
sim.frames = 150
calibrate.methods = ["cma-es", "random"]
calibrate.runs = 3
calibrate.budget = 120
calibrate.batch = 60
calibrate.map_elites.initial_batch = 60
calibrate.cma_es.population = 60
evaluate.repeats = 2
"#;

#[test]
fn a_submission_waited_for_ends_with_the_artefacts_of_a_local_run() {
    let Some(cluster) = cluster() else { return };
    let local = Project::with_config(TINY);
    local.shoal(&["-q", "--jobs", "1", "run"]).ok();
    let p = Project::with_config(TINY);
    let started = std::time::Instant::now();
    let out = shoal(
        &cluster,
        p.dir.path(),
        &["slurm", "submit", "--wait", "--cpus-per-task", "1", "--time", "10:00", "--mem", "500M"],
    );
    let seconds = started.elapsed().as_secs_f64();
    assert!(out.status.success(), "submit --wait failed:\n{}", text(&out));
    assert!(text(&out).contains("6 task(s)"), "{}", text(&out));
    eprintln!("tiny configuration: {seconds:.1} s from submit to report on the local cluster");
    let (a, lock_a) = artefacts(local.dir.path());
    let (b, lock_b) = artefacts(p.dir.path());
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (k, v) in &a {
        assert!(v == &b[k], "{k} differs between the Slurm submission and a local shoal run");
    }
    let units = |l: &serde_json::Value| l["units"].as_object().cloned().unwrap_or_default();
    let (ua, ub) = (units(&lock_a), units(&lock_b));
    assert_eq!(ua.keys().collect::<Vec<_>>(), ub.keys().collect::<Vec<_>>());
    for (id, record) in &ua {
        assert_eq!(record, &ub[id], "the locks' records of {id} differ beyond their timings");
    }
    // One log per task, named after its unit.
    let sub = std::fs::read_dir(p.path("derived/slurm")).unwrap().flatten().next().unwrap().path();
    for m in ["cma-es", "random"] {
        for r in 0..3 {
            let log = sub.join(format!("logs/calibrate-{m}-run-{r}.log"));
            assert!(log.is_file(), "{} is missing", log.display());
        }
    }
    let status = shoal(&cluster, p.dir.path(), &["slurm", "status"]);
    assert!(status.status.success(), "{}", text(&status));
    let st = text(&status);
    assert!(st.contains("calibrate/random/run-2") && st.contains("fresh"), "{st}");
    assert!(st.contains("final job (shoal run)") && st.contains("done"), "{st}");
}

#[test]
fn a_task_warned_before_its_time_limit_checkpoints_requeues_and_ends_as_an_uninterrupted_run() {
    let Some(cluster) = cluster() else { return };
    let config = r#"
[profiles.quick]
synth.trials = 2
synth.frames = 600
sim.frames = 250
calibrate.methods = ["cma-es"]
calibrate.runs = 1
calibrate.budget = 1200
calibrate.batch = 60
calibrate.map_elites.initial_batch = 60
calibrate.cma_es.population = 60
calibrate.checkpoint_every_s = 0.01
evaluate.repeats = 2
"#;
    let whole = Project::with_config(config);
    whole.shoal(&["-q", "--jobs", "1", "calibrate"]).ok();
    let p = Project::with_config(config);
    let child = Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(["slurm", "submit", "--wait", "--cpus-per-task", "1", "--time", "10:00"])
        .current_dir(p.dir.path())
        .env("SLURM_CONF", cluster.conf())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start shoal slurm submit");
    let checkpoint = p.path("derived/calibrate/cma-es/run-0/checkpoint.json");
    let started = std::time::Instant::now();
    while !checkpoint.is_file() {
        assert!(started.elapsed().as_secs() < 180, "no checkpoint after 180 s");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let sub = std::fs::read_dir(p.path("derived/slurm")).unwrap().flatten().next().unwrap().path();
    let submission: serde_json::Value =
        serde_json::from_slice(&std::fs::read(sub.join("submission.json")).unwrap()).unwrap();
    let array = submission["array_job"].as_str().expect("an array job").to_string();
    // Slurm's own warning, as `--signal=B:USR1@grace` sends it at the limit: to the batch shell.
    let sent = Command::new("scancel")
        .args(["--signal=USR1", "--batch", &format!("{array}_0")])
        .env("SLURM_CONF", cluster.conf())
        .output()
        .expect("run scancel");
    assert!(sent.status.success(), "scancel: {}", text(&sent));
    let out = child.wait_with_output().expect("wait for submit");
    assert!(out.status.success(), "submit --wait failed:\n{}", text(&out));
    let log = std::fs::read_to_string(sub.join("logs/calibrate-cma-es-run-0.log")).unwrap();
    assert!(log.contains("interrupted by SIGUSR1"), "{log}");
    assert!(log.contains("requeueing job"), "{log}");
    assert!(log.contains("restart 1") && log.contains("resuming"), "{log}");
    for f in ["best.json", "history.csv", "history.parquet", "population.csv"] {
        let rel = format!("derived/calibrate/cma-es/run-0/{f}");
        assert_eq!(
            std::fs::read(whole.path(&rel)).unwrap(),
            std::fs::read(p.path(&rel)).unwrap(),
            "{f}: the requeued run differs from the uninterrupted one"
        );
    }
}

#[test]
fn wait_fails_naming_the_unit_whose_task_failed_and_its_log() {
    let Some(cluster) = cluster() else { return };
    let p = Project::with_config(TINY);
    // Array task 1 fails before shoal starts; the final job can then never run.
    let fail = r#"if [ "${SLURM_ARRAY_TASK_ID:-}" = 1 ]; then exit 3; fi"#;
    let out = shoal(
        &cluster,
        p.dir.path(),
        &["slurm", "submit", "--wait", "--cpus-per-task", "1", "--time", "10:00", "--setup", fail],
    );
    let all = text(&out);
    assert_eq!(out.status.code(), Some(1), "{all}");
    assert!(
        all.contains("calibrate/cma-es/run-1: ") && all.contains("calibrate-cma-es-run-1.log"),
        "{all}"
    );
    assert!(all.contains("final shoal run"), "{all}");
    assert!(!all.contains("calibrate/cma-es/run-0: "), "a task that succeeded is named:\n{all}");
    let status = text(&shoal(&cluster, p.dir.path(), &["slurm", "status"]));
    assert!(status.contains("calibrate/cma-es/run-0") && status.contains("fresh"), "{status}");
}

#[test]
fn the_papers_protocol_dry_run_prints_an_array_of_40_tasks_and_the_dependent_final_job() {
    // No Slurm needed: nothing is submitted.
    let p = Project::with_config("");
    let out = p.shoal(&["--profile", "paper", "slurm", "submit", "--dry-run"]).ok();
    out.says(&[
        "#SBATCH --array=0-39",
        "#SBATCH --signal=B:USR1@",
        "calibrate --method \"$method\" --run \"$run\"",
        "39) method=random; run=9;",
        "--profile paper run --jobs",
        "--dependency=afterok:<calibrate job id>",
        "final.sh",
    ]);
    assert!(!p.path("derived/slurm").exists(), "a dry run wrote scripts");
}
