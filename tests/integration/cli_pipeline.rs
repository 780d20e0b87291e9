//! The pipeline end to end through the binary, on a tiny configuration: caching, staleness
//! reasons, thread-count independence, interrupted calibrations that resume exactly.

use crate::common;
use common::{Project, TINY_CONFIG};
use std::collections::BTreeMap;
use std::path::Path;

/// Every file under `dir` (relative path -> content), except the lock and checkpoints.
fn files_under(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for entry in std::fs::read_dir(dir).unwrap().flatten() {
            let p = entry.path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel = p.strip_prefix(root).unwrap().to_string_lossy().to_string();
                if !rel.ends_with("shoal.lock") && !rel.contains("checkpoint") {
                    out.insert(rel, std::fs::read(&p).unwrap());
                }
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

#[test]
fn second_run_runs_nothing_and_status_names_the_changed_key() {
    let p = Project::with_config(TINY_CONFIG);
    p.shoal(&["run"]).ok().says(&["derived/calibrate", "reports"]);
    assert!(p.path("reports/report.md").is_file());
    assert!(p.path("reports/report.html").is_file());
    for stem in [
        "fig1_trajectories",
        "fig2_presence",
        "fig3_scores",
        "fig4_histograms",
        "fig5_convergence",
        "fig6_archive",
    ] {
        assert!(p.path(&format!("reports/figures/{stem}.png")).is_file(), "{stem}.png");
        assert!(p.path(&format!("reports/figures/{stem}.svg")).is_file(), "{stem}.svg");
    }
    p.shoal(&["run"]).ok().says(&["nothing to run"]);

    let edited = format!("{TINY_CONFIG}\n[clean]\nmax_gap = 10\n");
    std::fs::write(p.path("pipeline.toml"), edited).unwrap();
    let status = p.shoal(&["status"]).ok();
    let line = |id: &str| {
        status.stdout.lines().find(|l| l.starts_with(id)).unwrap_or_default().to_string()
    };
    assert!(line("synth").contains("fresh"), "{}", status.stdout);
    assert!(
        line("clean").contains("stale") && line("clean").contains("clean.max_gap"),
        "{}",
        status.stdout
    );
    assert!(line("metrics").contains("upstream clean"), "{}", status.stdout);
    p.shoal(&["run", "--dry-run"]).ok().says(&["would run clean", "clean.max_gap"]);
}

#[test]
fn an_edited_output_is_redone_and_nothing_else() {
    let p = Project::with_config(TINY_CONFIG);
    p.shoal(&["metrics"]).ok();
    std::fs::write(p.path("derived/metrics/scores.csv"), "edited").unwrap();
    p.shoal(&["status"]).ok().says(&["output derived/metrics/scores.csv was edited"]);
    let out = p.shoal(&["metrics"]).ok();
    assert!(out.stderr.contains("metrics") && !out.stderr.contains("clean    "), "{}", out.stderr);
    p.shoal(&["status"]).ok().says(&["metrics                      fresh"]);
}

#[test]
fn thread_count_does_not_change_any_artefact() {
    let one = Project::with_config(TINY_CONFIG);
    let two = Project::with_config(TINY_CONFIG);
    one.shoal(&["-q", "--jobs", "1", "stats"]).ok();
    two.shoal(&["-q", "--jobs", "2", "stats"]).ok();
    let (a, b) = (files_under(&one.path("derived")), files_under(&two.path("derived")));
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (k, v) in &a {
        assert!(v == &b[k], "{k} differs between --jobs 1 and --jobs 2");
    }
}

#[test]
fn an_interrupted_calibration_resumes_to_the_same_result() {
    let whole = Project::with_config(TINY_CONFIG);
    whole.shoal(&["-q", "calibrate", "--method", "cma-es"]).ok();
    let cut = Project::with_config(TINY_CONFIG);
    cut.shoal(&["-q", "calibrate", "--method", "cma-es", "--stop-after-batches", "2"])
        .code(1)
        .says(&["stopped after 2 batches"]);
    assert!(cut.path("derived/calibrate/cma-es/run-0/checkpoint.json").is_file());
    cut.shoal(&["status"]).ok().says(&["calibrate/cma-es/run-0", "never run"]);
    cut.shoal(&["calibrate", "--method", "cma-es"]).ok().says(&["resuming"]);
    for f in ["best.json", "history.csv", "population.csv"] {
        let rel = format!("derived/calibrate/cma-es/run-0/{f}");
        let a = std::fs::read(whole.path(&rel)).unwrap();
        let b = std::fs::read(cut.path(&rel)).unwrap();
        if f == "best.json" || f == "population.csv" {
            assert_eq!(a, b, "{f}: resumed run differs from the uninterrupted one");
        }
    }
    let h1 =
        std::fs::read_to_string(whole.path("derived/calibrate/cma-es/run-0/history.csv")).unwrap();
    let h2 =
        std::fs::read_to_string(cut.path("derived/calibrate/cma-es/run-0/history.csv")).unwrap();
    assert_eq!(h1, h2);
}

#[test]
fn adding_a_run_seed_runs_only_the_new_runs() {
    let p = Project::with_config(TINY_CONFIG);
    p.shoal(&["-q", "calibrate", "--method", "random"]).ok();
    let out = p.shoal(&["--set", "calibrate.runs=2", "calibrate", "--method", "random"]).ok();
    assert!(
        out.stderr.contains("calibrate/random/run-1")
            && !out.stderr.contains("calibrate/random/run-0 "),
        "{}",
        out.stderr
    );
}

#[test]
fn force_reruns_a_fresh_stage() {
    let p = Project::with_config(TINY_CONFIG);
    p.shoal(&["-q", "clean"]).ok();
    p.shoal(&["run", "--dry-run", "--force", "clean"]).ok().says(&["would run clean", "forced"]);
    p.shoal(&["clean", "--force"]).ok().says(&["clean                        running (forced)"]);
}

#[test]
fn simulate_writes_a_trajectory_and_scores_it() {
    let p = Project::with_config(TINY_CONFIG);
    p.shoal(&["-q", "calibrate", "--method", "random"]).ok();
    p.shoal(&[
        "simulate",
        "--genome",
        "derived/calibrate/random/run-0/best.json",
        "--seed",
        "3",
        "--frames",
        "50",
        "--out",
        "traj.csv",
    ])
    .ok()
    .says(&["wrote 50 frames x 5 agents", "S "]);
    let text = std::fs::read_to_string(p.path("traj.csv")).unwrap();
    assert!(text.starts_with("frame,agent,x,y\n"));
    assert_eq!(text.lines().count(), 1 + 50 * 5);
    std::fs::write(p.path("bad.json"), "[1, 2, 3]").unwrap();
    p.shoal(&["simulate", "--genome", "bad.json"]).code(1).says(&["bad.json", "232"]);
}

#[test]
fn score_rates_a_trial_against_the_control() {
    let p = Project::with_config(TINY_CONFIG);
    p.shoal(&["-q", "clean"]).ok();
    let trial = "derived/clean/synthetic-trial-00.csv";
    let out = p.shoal(&["score", trial, "--json"]).ok();
    let v: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    let s = v["scores"][0]["S"].as_f64().unwrap();
    assert!(s > 0.5 && s <= 1.0, "a control trial scores high against its own Control: {s}");
    assert_eq!(v["reference"]["synthetic"], serde_json::json!(true));
    // Against itself alone, a trial scores exactly 1.
    let alone = p.shoal(&["score", trial, "--control", trial, "--json"]).ok();
    let v: serde_json::Value = serde_json::from_str(&alone.stdout).unwrap();
    assert!((v["scores"][0]["S"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    p.shoal(&["score", trial, "--arena", "2,2"]).code(2).says(&["differs from the Control"]);
}

#[test]
fn metrics_json_has_every_histogram() {
    let p = Project::with_config(TINY_CONFIG);
    p.shoal(&["-q", "clean"]).ok();
    let out = p.shoal(&["metrics", "derived/clean/synthetic-trial-01.csv", "--json"]).ok();
    let v: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    for key in ["D", "L", "P", "E", "A", "W"] {
        assert!(v[key]["counts"].is_array(), "{key}");
        assert!(v[key]["freq"].is_array(), "{key}");
    }
    assert_eq!(v["D"]["edges"].as_array().unwrap().len(), 31);
    assert_eq!(v["E"]["counts"].as_array().unwrap().len(), 400);
    assert_eq!(v["agents"], serde_json::json!(5));
    // 600 frames, less any trailing gap the clean stage trimmed (dropped detections).
    let frames = v["frames"].as_u64().unwrap();
    assert!((590..=600).contains(&frames), "{frames}");
}

#[test]
fn compare_prints_scipy_values() {
    let p = Project::with_config("");
    std::fs::write(p.path("a.txt"), "1\n2\n3\n").unwrap();
    std::fs::write(p.path("b.txt"), "# second sample\n4\n5\n6\n").unwrap();
    let out = p.shoal(&["compare", "a.txt", "b.txt", "--json"]).ok();
    let v: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    // scipy.stats.mannwhitneyu([1,2,3], [4,5,6]): U = 0, p = 0.1 (exact).
    assert_eq!(v["U"], serde_json::json!(0.0));
    assert!((v["p"].as_f64().unwrap() - 0.1).abs() < 1e-12);
    assert_eq!(v["method"], serde_json::json!("exact"));
    assert_eq!(v["n1"], serde_json::json!(3));
    assert_eq!(v["effect_size"], serde_json::json!(-1.0));
    std::fs::write(p.path("c.txt"), "1\nx\n").unwrap();
    p.shoal(&["compare", "a.txt", "c.txt"]).code(1).says(&["c.txt", "line 2"]);
}

/// The keys of issue 13 on: several simulations per evaluation, re-evaluated elites, held-out
/// Control trials.
const HONEST: [&str; 8] = [
    "--set",
    "calibrate.simulations_per_eval=2",
    "--set",
    "calibrate.reevaluate.repeats=2",
    "--set",
    "calibrate.reevaluate.top=3",
    "--set",
    "control.holdout=1",
];

fn with_honest<'a>(args: &[&'a str]) -> Vec<&'a str> {
    HONEST.iter().copied().chain(args.iter().copied()).collect()
}

#[test]
fn pooled_reevaluated_held_out_runs_are_identical_with_one_and_two_threads() {
    let one = Project::with_config(TINY_CONFIG);
    let two = Project::with_config(TINY_CONFIG);
    one.shoal(&with_honest(&["-q", "--jobs", "1", "stats"])).ok();
    two.shoal(&with_honest(&["-q", "--jobs", "2", "stats"])).ok();
    let (a, b) = (files_under(&one.path("derived")), files_under(&two.path("derived")));
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (k, v) in &a {
        assert!(v == &b[k], "{k} differs between --jobs 1 and --jobs 2");
    }
    assert!(a.contains_key("metrics/heldout.json"));
    assert!(a.contains_key("calibrate/cvt-map-elites/run-0/reevaluated.csv"));
}

#[test]
fn reevaluation_chooses_the_best_and_the_report_shows_the_gap_and_held_out_scores() {
    let p = Project::with_config(TINY_CONFIG);
    p.shoal(&with_honest(&["-q", "run"])).ok();
    for method in ["cvt-map-elites", "cma-es", "nsga3", "random"] {
        let dir = format!("derived/calibrate/{method}/run-0");
        let best: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(p.path(&format!("{dir}/best.json"))).unwrap(),
        )
        .unwrap();
        assert_eq!(best["simulations_per_eval"], serde_json::json!(2), "{method}");
        let re = &best["reevaluated"];
        assert_eq!(re["repeats"], serde_json::json!(2), "{method}");
        // The chosen genome has the highest re-evaluated score of the candidates.
        let table = std::fs::read_to_string(p.path(&format!("{dir}/reevaluated.csv"))).unwrap();
        let max = table
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(2).unwrap().parse::<f64>().unwrap())
            .fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(re["score"].as_f64().unwrap(), max, "{method}");
        let rows = table.lines().count() - 1;
        assert_eq!(re["candidates"].as_u64().unwrap() as usize, rows, "{method}");
    }
    let scores: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(p.path("derived/evaluate/cma-es/run-0/scores.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(scores["pooled_s"].as_array().unwrap().len(), 2);
    assert_eq!(scores["heldout_scores"].as_array().unwrap().len(), 2);
    let md = std::fs::read_to_string(p.path("reports/report.md")).unwrap();
    for needle in [
        "## Generalisation gap",
        "Re-evaluated S",
        "Held-out S",
        "## Held-out Control trials",
        "## Appendix: statistical tests",
        "Holm",
    ] {
        assert!(md.contains(needle), "missing {needle}:\n{md}");
    }
    assert!(md.find("## Generalisation gap") < md.find("## Protocol"), "{md}");
    let tests = std::fs::read_to_string(p.path("derived/stats/tests.csv")).unwrap();
    let header: Vec<&str> = tests.lines().next().unwrap().split(',').collect();
    assert!(header.contains(&"family") && header.contains(&"p_adjusted"), "{header:?}");
    assert!(p.path("reports/figures/fig7_generalisation.png").is_file());
}

#[test]
fn an_interrupted_pooled_reevaluated_calibration_resumes_to_the_same_result() {
    let whole = Project::with_config(TINY_CONFIG);
    whole.shoal(&with_honest(&["-q", "calibrate", "--method", "cma-es"])).ok();
    let cut = Project::with_config(TINY_CONFIG);
    cut.shoal(&with_honest(&[
        "-q",
        "calibrate",
        "--method",
        "cma-es",
        "--stop-after-batches",
        "2",
    ]))
    .code(1)
    .says(&["stopped after 2 batches"]);
    cut.shoal(&with_honest(&["calibrate", "--method", "cma-es"])).ok().says(&["resuming"]);
    for f in ["best.json", "history.csv", "population.csv", "reevaluated.csv"] {
        let rel = format!("derived/calibrate/cma-es/run-0/{f}");
        let a = std::fs::read(whole.path(&rel)).unwrap();
        let b = std::fs::read(cut.path(&rel)).unwrap();
        assert_eq!(a, b, "{f}: resumed run differs from the uninterrupted one");
    }
}

#[test]
fn a_held_out_trial_that_does_not_exist_is_refused_by_name() {
    let p = Project::with_config(TINY_CONFIG);
    p.shoal(&["--set", "control.holdout=[\"nope\"]", "metrics"])
        .code(2)
        .says(&["nope", "synthetic-trial-00"]);
    p.shoal(&["--set", "control.holdout=2", "metrics"]).code(2).says(&["at least one must stay"]);
    p.shoal(&["--set", "calibrate.simulations_per_eval=0", "status"])
        .code(2)
        .says(&["calibrate.simulations_per_eval"]);
}
