//! Several shoal processes on one project (issue 9): concurrent `shoal calibrate` jobs on a fresh
//! project build the upstream stages once and all end fresh in the lock; two `shoal run` run each
//! unit once; units are selected by (method, run), never by substring; Ctrl-C checkpoints;
//! `shoal status` names the process running a unit.

use crate::common;
use common::Project;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::{Child, Command, Stdio};

/// Two methods × two runs of a few hundred simulated frames: each repetition takes seconds.
const SMALL_BASE: &str = r#"
[profiles.quick]
synth.trials = 2
synth.frames = 600
sim.frames = 120
calibrate.methods = ["cma-es", "random"]
calibrate.budget = 120
calibrate.batch = 60
calibrate.map_elites.initial_batch = 60
calibrate.cma_es.population = 60
evaluate.repeats = 2
"#;

/// [`SMALL_BASE`] with two runs per method.
fn small() -> String {
    format!("{SMALL_BASE}calibrate.runs = 2\n")
}

fn spawn(dir: &Path, args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start shoal")
}

fn finish(child: Child) -> (i32, String) {
    let out = child.wait_with_output().expect("wait for shoal");
    let text = format!(
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.code().unwrap_or(-1), text)
}

fn lock_units(p: &Project) -> BTreeSet<String> {
    let text = std::fs::read_to_string(p.path("derived/shoal.lock")).expect("read the lock");
    let lock: serde_json::Value = serde_json::from_str(&text).expect("lock is JSON");
    lock["units"].as_object().expect("units").keys().cloned().collect()
}

/// How many times each unit was started ("<id>   running (...)") across `outputs`.
fn starts(outputs: &[String]) -> BTreeMap<String, usize> {
    let mut n = BTreeMap::new();
    for out in outputs {
        for line in out.lines() {
            let mut words = line.split_whitespace();
            if let (Some(id), Some("running")) = (words.next(), words.next()) {
                if line.contains("running (") {
                    *n.entry(id.to_string()).or_insert(0) += 1;
                }
            }
        }
    }
    n
}

#[test]
fn four_concurrent_calibrations_on_a_fresh_project_all_succeed_and_build_upstream_once() {
    let units = [("cma-es", "0"), ("cma-es", "1"), ("random", "0"), ("random", "1")];
    for repetition in 0..20 {
        let p = Project::with_config(&small());
        let children: Vec<Child> = units
            .iter()
            .map(|(m, r)| {
                spawn(p.dir.path(), &["--jobs", "1", "calibrate", "--method", m, "--run", r])
            })
            .collect();
        let outputs: Vec<String> = children
            .into_iter()
            .map(|c| {
                let (code, text) = finish(c);
                assert_eq!(code, 0, "repetition {repetition}: a calibration failed:\n{text}");
                text
            })
            .collect();
        let locked = lock_units(&p);
        for (m, r) in units {
            let id = format!("calibrate/{m}/run-{r}");
            assert!(locked.contains(&id), "repetition {repetition}: {id} missing from the lock");
        }
        let n = starts(&outputs);
        for stage in ["synth", "clean", "metrics"] {
            assert_eq!(n.get(stage), Some(&1), "repetition {repetition}: {stage} ran {n:?} times");
        }
    }
}

#[test]
fn a_run_number_selects_that_run_only_not_every_run_that_starts_with_it() {
    let config = format!("{SMALL_BASE}calibrate.runs = 12\n");
    let p = Project::with_config(&config);
    p.shoal(&["-q", "--jobs", "1", "calibrate", "--method", "cma-es", "--run", "1"]).ok();
    let calibrated: Vec<String> =
        lock_units(&p).into_iter().filter(|u| u.starts_with("calibrate/")).collect();
    assert_eq!(calibrated, vec!["calibrate/cma-es/run-1".to_string()]);
}

#[test]
fn an_unknown_method_or_a_run_outside_calibrate_runs_is_a_usage_error_listing_the_valid_ones() {
    let p = Project::with_config(&small());
    // Not a method at all: clap lists every method.
    p.shoal(&["calibrate", "--method", "pso", "--run", "0"]).code(2).says(&[
        "'pso'",
        "--method",
        "possible values: cvt-map-elites, cma-es, nsga3, random",
    ]);
    // A method that this configuration does not calibrate: the configured ones.
    p.shoal(&["calibrate", "--method", "nsga3", "--run", "0"]).code(2).says(&[
        "--method nsga3",
        "calibrate.methods",
        "cma-es, random",
    ]);
    p.shoal(&["calibrate", "--method", "random", "--run", "99"])
        .code(2)
        .says(&["--run 99", "0 to 1"]);
    assert!(!p.path("derived/shoal.lock").exists(), "a usage error ran stages");
}

#[test]
fn two_shoal_runs_at_once_run_every_unit_once_and_match_one_run() {
    let alone = Project::with_config(&small());
    alone.shoal(&["-q", "--jobs", "1", "run"]).ok();
    let p = Project::with_config(&small());
    let a = spawn(p.dir.path(), &["--jobs", "1", "run"]);
    let b = spawn(p.dir.path(), &["--jobs", "1", "run"]);
    let outputs: Vec<String> = [a, b]
        .into_iter()
        .map(|c| {
            let (code, text) = finish(c);
            assert_eq!(code, 0, "a shoal run failed:\n{text}");
            text
        })
        .collect();
    let n = starts(&outputs);
    assert!(!n.is_empty(), "no unit ran:\n{}", outputs.join("\n"));
    for (unit, times) in &n {
        assert_eq!(*times, 1, "{unit} ran {times} times:\n{}", outputs.join("\n----\n"));
    }
    assert_eq!(
        n.keys().cloned().collect::<BTreeSet<_>>(),
        lock_units(&p),
        "every unit of the lock ran exactly once"
    );
    let one = common::artefacts(alone.dir.path());
    let two = common::artefacts(p.dir.path());
    assert_eq!(one.keys().collect::<Vec<_>>(), two.keys().collect::<Vec<_>>());
    for (k, v) in &one {
        assert!(v == &two[k], "{k} differs between one shoal run and two at once");
    }
}

#[test]
fn ctrl_c_during_a_calibration_checkpoints_exits_130_and_resumes_to_the_same_result() {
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
"#;
    let whole = Project::with_config(config);
    whole.shoal(&["-q", "--jobs", "1", "calibrate"]).ok();
    let p = Project::with_config(config);
    let child = spawn(p.dir.path(), &["--jobs", "1", "calibrate"]);
    let checkpoint = p.path("derived/calibrate/cma-es/run-0/checkpoint.json");
    let started = std::time::Instant::now();
    while !checkpoint.is_file() {
        assert!(started.elapsed().as_secs() < 120, "no checkpoint after 120 s");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    p.shoal(&["status"])
        .ok()
        .says(&["calibrate/cma-es/run-0", &format!("running in pid {}", child.id())]);
    // SAFETY: signalling the child this test started.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let (code, text) = finish(child);
    assert_eq!(code, 130, "{text}");
    assert!(text.contains("interrupted by SIGINT") && text.contains("checkpoint"), "{text}");
    p.shoal(&["--jobs", "1", "calibrate"]).ok().says(&["resuming"]);
    for f in ["best.json", "history.csv", "population.csv"] {
        let rel = format!("derived/calibrate/cma-es/run-0/{f}");
        assert_eq!(
            std::fs::read(whole.path(&rel)).unwrap(),
            std::fs::read(p.path(&rel)).unwrap(),
            "{f}: the run interrupted by Ctrl-C differs from the uninterrupted one"
        );
    }
}

#[test]
fn the_lease_of_a_killed_calibration_is_taken_over_and_the_run_resumes_from_its_checkpoint() {
    let config = SMALL_BASE
        .replace("sim.frames = 120", "sim.frames = 250")
        .replace("calibrate.budget = 120", "calibrate.budget = 1200")
        + "calibrate.runs = 1\ncalibrate.checkpoint_every_s = 0.01\n";
    let p = Project::with_config(&config);
    let mut child = spawn(p.dir.path(), &["--jobs", "1", "calibrate", "--method", "cma-es"]);
    let checkpoint = p.path("derived/calibrate/cma-es/run-0/checkpoint.json");
    let started = std::time::Instant::now();
    while !checkpoint.is_file() {
        assert!(started.elapsed().as_secs() < 120, "no checkpoint after 120 s");
        if let Ok(Some(status)) = child.try_wait() {
            panic!("the calibration ended ({status}) before its first checkpoint");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // kill -9: no handler runs, the lease stays behind with a dead pid.
    child.kill().expect("kill the calibration");
    child.wait().expect("reap it");
    assert!(p.path("derived/leases/calibrate.cma-es.run-0.lease").is_file());
    p.shoal(&["--jobs", "1", "calibrate", "--method", "cma-es"]).ok().says(&[
        "taking over the lease",
        "no longer running",
        "resuming",
    ]);
    assert!(lock_units(&p).contains("calibrate/cma-es/run-0"));
}
