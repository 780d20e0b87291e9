//! Hostile but realistic use through the binary (issue 11): kills during a write, stale
//! temporaries, file permissions, configuration values that a profile hides, names that would
//! write outside the project, resource bombs, and what failures say.

use crate::common;
use common::{Project, TINY_CONFIG};
use std::os::unix::fs::PermissionsExt;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::Command;

/// `shoal ARGS` in the project, with umask 022 (as on most systems) whatever the test runner's.
fn shoal_022(p: &Project, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_shoal"));
    c.args(args).current_dir(p.dir.path());
    // SAFETY: umask is async-signal-safe and only affects the child.
    unsafe {
        c.pre_exec(|| {
            libc::umask(0o022);
            Ok(())
        });
    }
    c
}

/// Every file under `dir`.
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

fn temporaries_in(dir: &Path) -> Vec<PathBuf> {
    files_under(dir)
        .into_iter()
        .filter(|p| {
            let n = p.file_name().unwrap().to_string_lossy();
            n.starts_with(".shoal-tmp") || n.starts_with(".tmp")
        })
        .collect()
}

/// A (frames, 5, 2) float64 .npy of positions inside a 1 m arena: big enough that writing its
/// canonical CSV takes a while.
fn big_npy(path: &Path, frames: usize) {
    let values: Vec<f64> =
        (0..frames * 10).map(|k| 0.2 + 0.6 * ((k * 7919) % 1000) as f64 / 1000.0).collect();
    let a = ndarray::Array3::from_shape_vec((frames, 5, 2), values).unwrap();
    ndarray_npy::WriteNpyExt::write_npy(&a, std::fs::File::create(path).unwrap()).unwrap();
}

fn kill_mid_write(signal: i32) {
    let p = Project::with_config("");
    big_npy(&p.path("big.npy"), 400_000);
    std::fs::create_dir_all(p.path("out")).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(["import", "big.npy", "--format", "npy", "--out", "out/trial.csv"])
        .current_dir(p.dir.path())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let started = std::time::Instant::now();
    // Wait until the temporary exists and holds something: the write has begun.
    loop {
        let growing = temporaries_in(&p.path("out"))
            .iter()
            .any(|t| std::fs::metadata(t).map(|m| m.len() > 0).unwrap_or(false));
        if growing {
            break;
        }
        if let Some(status) = child.try_wait().unwrap() {
            panic!("import ended ({status}) before a temporary appeared: the input is too small");
        }
        assert!(started.elapsed().as_secs() < 60, "no temporary appeared");
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    // SAFETY: signals our own child by its pid.
    unsafe { libc::kill(child.id() as i32, signal) };
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(128 + signal), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(temporaries_in(&p.path("out")), Vec::<PathBuf>::new());
    assert!(!p.path("out/trial.csv").exists(), "no partial artefact");
}

#[test]
fn sigterm_during_an_import_leaves_no_temporary() {
    kill_mid_write(libc::SIGTERM);
}

#[test]
fn sigint_during_an_import_leaves_no_temporary() {
    kill_mid_write(libc::SIGINT);
}

/// Makes a file look an hour old (the sweep keeps younger ones).
fn age(path: &Path) {
    let hour_ago = std::time::SystemTime::now() - std::time::Duration::from_secs(3600);
    std::fs::File::options().write(true).open(path).unwrap().set_modified(hour_ago).unwrap();
}

#[test]
fn later_runs_sweep_stale_temporaries_of_dead_processes() {
    let p = Project::with_config(TINY_CONFIG);
    std::fs::create_dir_all(p.path("out")).unwrap();
    std::fs::write(p.path("t.csv"), "frame,id,x,y\n0,1,0.5,0.5\n1,1,0.6,0.5\n").unwrap();
    // A pid above the kernel's maximum (2^22) is never alive.
    let stale = p.path("out/.shoal-tmp-4999999-abcdef.csv");
    let unrelated = p.path("out/.tmpAbCdEf");
    for f in [&stale, &unrelated] {
        std::fs::write(f, "partial").unwrap();
        age(f);
    }
    p.shoal(&["import", "t.csv", "--format", "long-csv", "--out", "out/t.csv"])
        .ok()
        .says(&["removed", ".shoal-tmp-4999999-abcdef.csv"]);
    assert!(!stale.exists());
    assert!(unrelated.exists(), "outside derived/, names of other programs are left alone");

    std::fs::create_dir_all(p.path("derived/clean")).unwrap();
    let old_style = p.path("derived/clean/.tmpXy12Z9");
    let dead = p.path("derived/.shoal-tmp-4999998-q");
    for f in [&old_style, &dead] {
        std::fs::write(f, "partial").unwrap();
        age(f);
    }
    p.shoal(&["synth"]).ok();
    assert!(!old_style.exists() && !dead.exists());
}

#[test]
fn every_artefact_follows_the_umask() {
    let p = Project::with_config(TINY_CONFIG);
    let out = shoal_022(&p, &["-q", "run"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    std::fs::write(p.path("t.csv"), "frame,id,x,y\n0,1,0.5,0.5\n1,1,0.6,0.5\n").unwrap();
    let out = shoal_022(&p, &["import", "t.csv", "--format", "long-csv", "--out", "imported.csv"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let best = p.path("derived/calibrate/random/run-0/best.json");
    let best = best.to_string_lossy().to_string();
    let out = shoal_022(&p, &["simulate", "--genome", &best, "--frames", "50", "--out", "sim.csv"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let mut files = files_under(p.dir.path());
    files.retain(|f| !f.ends_with("pipeline.toml") && !f.ends_with("t.csv"));
    assert!(files.len() > 60, "{} files", files.len());
    let wrong: Vec<String> = files
        .iter()
        .filter_map(|f| {
            let mode = std::fs::metadata(f).unwrap().permissions().mode() & 0o777;
            (mode != 0o644).then(|| format!("{:o} {}", mode, f.display()))
        })
        .collect();
    assert!(wrong.is_empty(), "not 0644 under umask 022:\n{}", wrong.join("\n"));
}

#[test]
fn file_values_that_the_profile_overrides_are_validated_and_named() {
    for bad in ["budget = \"lots\"", "runs = 0", "budget = -5"] {
        let p = Project::with_config(&format!("[calibrate]\n{bad}\n"));
        p.shoal(&["status"]).code(2).says(&["pipeline.toml:2", "calibrate."]);
    }
    let p = Project::with_config("[sim]\nframes = 1\n");
    p.shoal(&["status"]).code(2).says(&["pipeline.toml:2", "sim.frames"]);

    let p = Project::with_config("[calibrate]\nbudget = 10000\n");
    let line = "calibrate.budget = 10000 is overridden by profile quick (3600); use --profile \
                paper or edit [profiles.quick]";
    p.shoal(&["status"]).ok().says(&[line]);
    p.shoal(&["run", "--dry-run"]).ok().says(&[line]);
}

#[test]
fn source_names_must_be_plain_and_unique() {
    let source = |name: &str| {
        format!(
            "[[control.sources]]\nname = \"{name}\"\nformat = \"long-csv\"\nfiles = [\"t.csv\"]\n\
             units = \"m\"\n"
        )
    };
    let p = Project::with_config(&source("../../../escaped"));
    p.shoal(&["status"]).code(2).says(&[
        "pipeline.toml:2",
        "control.sources[0].name",
        "plain identifier",
    ]);
    let p = Project::with_config(&format!("{}{}", source("lab"), source("lab")));
    p.shoal(&["status"]).code(2).says(&["pipeline.toml:7", "control.sources[1].name", "lab"]);
}

#[test]
fn resource_bombs_are_refused_with_key_and_estimate() {
    let p = Project::with_config("");
    for (set, cmd, needles) in [
        ("calibrate.runs=1000000000", "status", vec!["calibrate.runs", "1000"]),
        ("metrics.bins.D.bins=1000000000", "metrics", vec!["metrics.bins.D.bins", "limit"]),
        (
            "calibrate.map_elites.kmeans_samples=1000000000",
            "status",
            vec!["kmeans_samples", "limit"],
        ),
        ("calibrate.nsga3.divisions=1000", "status", vec!["calibrate.nsga3.divisions", "limit"]),
        ("sim.agents=1000000", "status", vec!["sim.agents", "limit"]),
        ("sim.hidden=1000000", "status", vec!["sim.hidden", "limit"]),
        ("sim.frames=1000000000000", "status", vec!["sim.frames", "limit"]),
        ("calibrate.budget=1000000000000", "status", vec!["calibrate.budget", "limit"]),
    ] {
        let mut all = vec!["--set"];
        all.extend(needles.iter().copied());
        p.shoal(&["--set", set, cmd]).code(2).says(&all);
    }
    p.shoal(&["--set", "sim.hidden=1000", "status"]).code(2).says(&[
        "sim.hidden",
        "GB",
        "estimate",
    ]);
    p.shoal(&["simulate", "--genome", "g.json", "--frames", "1000000000000", "--out", "s.csv"])
        .code(2)
        .says(&["--frames", "limit"]);
}

#[test]
fn dry_run_estimates_the_duration_of_each_simulation_stage() {
    let p = Project::with_config(TINY_CONFIG);
    let out = p.shoal(&["run", "--dry-run"]).ok();
    for stage in ["synth", "calibrate", "evaluate"] {
        let line = out.stdout.lines().find(|l| l.starts_with(&format!("estimated {stage} ")));
        assert!(line.is_some_and(|l| l.contains("agent steps/s")), "{stage}:\n{}", out.stdout);
    }
    assert!(!p.path("derived").exists(), "a dry run writes nothing");
}

#[test]
fn a_clean_stage_that_keeps_nothing_says_why() {
    let p = Project::with_config(TINY_CONFIG);
    p.shoal(&["-q", "--set", "clean.min_trial_frames=100000", "clean"]).code(1).says(&[
        "no Control trial survived",
        "clean.min_trial_frames = 100000",
        "rejected",
    ]);
    p.shoal(&["--set", "clean.min_trial_frames=1000000000", "clean"])
        .code(2)
        .says(&["clean.min_trial_frames", "limit"]);
}

#[test]
fn the_wall_histogram_follows_the_arena_unless_its_range_is_set() {
    let p = Project::with_config("");
    let mut text = String::from("frame,agent,x,y\n");
    for t in 0..20 {
        let x = 0.05 + 0.005 * t as f64;
        text.push_str(&format!("{t},0,{x},0.1\n{t},1,0.2,{x}\n"));
    }
    std::fs::write(p.path("small.csv"), text).unwrap();
    let edges = |args: &[&str]| -> (f64, f64) {
        let out = p.shoal(args).ok();
        let v: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
        let e = v["W"]["edges"].as_array().unwrap();
        (e[0].as_f64().unwrap(), e[e.len() - 1].as_f64().unwrap())
    };
    assert_eq!(edges(&["metrics", "small.csv", "--arena", "0.3,0.3", "--json"]), (0.0, 0.15));
    assert_eq!(
        edges(&[
            "--set",
            "metrics.bins.W.range=[0.0, 0.5]",
            "metrics",
            "small.csv",
            "--arena",
            "0.3,0.3",
            "--json"
        ]),
        (0.0, 0.5)
    );
}
