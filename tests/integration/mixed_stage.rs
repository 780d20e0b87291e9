//! The optional `mixed` stage of the pipeline (`[mixed]`): each method's best controller drives
//! robots among the Control's recorded fish or other recordings, with a report section and a
//! figure; off with `mixed.robots = 0`; bad values refused by key.

use crate::common;
use common::{Project, TINY_CONFIG};
use shoal::pipeline::table::{ColumnData, Table};

const METHODS: [&str; 4] = ["cvt-map-elites", "cma-es", "nsga3", "random"];

fn json(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The canonical CSV rows `(frame, agent, x, y)` of a cleaned trial.
fn canonical(path: &std::path::Path) -> Vec<(u64, u64, f64, f64)> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            (
                c[0].parse().unwrap(),
                c[1].parse().unwrap(),
                c[2].parse().unwrap(),
                c[3].parse().unwrap(),
            )
        })
        .collect()
}

#[test]
fn the_mixed_stage_puts_each_methods_robot_among_the_control_and_reports_it() {
    let p = Project::with_config(TINY_CONFIG);
    p.shoal(&["run"]).ok().says(&["mixed/cma-es: 1 robot(s) of run 0 in 2 recording(s)"]);
    let trial_names: Vec<String> = {
        let reference = json(&p.path("derived/metrics/reference.json"));
        reference["trials"].as_array().unwrap().iter().map(|t| t.as_str().unwrap().into()).collect()
    };
    for method in METHODS {
        let dir = p.path(&format!("derived/mixed/{method}"));
        let a = json(&dir.join("comparison.json"));
        assert_eq!(a["robots"], 1, "{method}");
        assert_eq!(a["recordings"], "Control");
        let trials: Vec<&str> =
            a["trials"].as_array().unwrap().iter().map(|t| t["trial"].as_str().unwrap()).collect();
        assert_eq!(trials, trial_names, "{method}: every cleaned Control trial, in order");
        for t in a["trials"].as_array().unwrap() {
            for group in ["recording", "mixed"] {
                let s = t[group]["s"].as_f64().unwrap();
                assert!((0.0..=1.0).contains(&s), "{method} {group}: S = {s}");
            }
        }
        assert_eq!(a["distributions"].as_array().unwrap().len(), 4);
        for f in
            ["mixed_scores.csv", "mixed_scores.parquet", "robots_vs_fish.csv", "groups.parquet"]
        {
            assert!(dir.join(f).is_file(), "{method}: {f}");
        }
        // The replayed fish are the recording, position for position; the robot is not.
        let table = Table::read_parquet(&dir.join("groups.parquet")).unwrap();
        let (Some(ColumnData::U64(trial)), Some(ColumnData::F64(x)), Some(ColumnData::U64(robot))) =
            (table.column("trial"), table.column("x"), table.column("robot"))
        else {
            panic!("groups.parquet columns");
        };
        let recorded = canonical(&p.path(&format!("derived/clean/{}.csv", trial_names[0])));
        let rows: Vec<usize> = (0..trial.len()).filter(|&r| trial[r] == 0).collect();
        assert_eq!(rows.len(), recorded.len());
        let mut robot_moved_off = false;
        for (&r, &(_, agent, rx, _)) in rows.iter().zip(&recorded) {
            assert_eq!(robot[r], u64::from(agent == 0));
            if agent == 0 {
                robot_moved_off |= (x[r] - rx).abs() > 1e-3;
            } else {
                assert!((x[r] - rx).abs() < 1e-12, "a replayed fish moved: {} vs {rx}", x[r]);
            }
        }
        assert!(robot_moved_off, "{method}: the robot replays the recorded fish it replaced");
    }
    for ext in ["png", "svg", "pdf"] {
        assert!(p.path(&format!("reports/figures/fig8_mixed_tracks.{ext}")).is_file(), "{ext}");
    }
    let report = std::fs::read_to_string(p.path("reports/report.md")).unwrap();
    assert!(report.contains("## Robots among recorded fish"), "{report}");
    assert!(report.contains("figures/fig8_mixed_tracks.png"), "{report}");
    assert!(report.contains("I robots vs fish: linear speed (m/s)"), "{report}");
    for method in METHODS {
        assert!(
            report.lines().any(|l| l.starts_with(&format!("| {method} | 0 | 2 |"))),
            "{report}"
        );
    }
    // `shoal mixed` without a genome is the stage: fresh now.
    p.shoal(&["mixed"]).ok();
    p.shoal(&["status"]).ok().says(&["mixed/random"]);
    p.shoal(&["mixed", "--dry-run", "--force"]).ok().says(&["mixed/cvt-map-elites"]);
}

#[test]
fn mixed_robots_zero_turns_the_stage_off() {
    let p = Project::with_config(&format!("{TINY_CONFIG}\n[mixed]\nrobots = 0\n"));
    p.shoal(&["run"]).ok();
    assert!(!p.path("derived/mixed").exists());
    assert!(!p.path("reports/figures/fig8_mixed_tracks.png").exists());
    let report = std::fs::read_to_string(p.path("reports/report.md")).unwrap();
    assert!(!report.contains("Robots among recorded fish"), "{report}");
    let status = p.shoal(&["status"]).ok();
    assert!(!status.stdout.contains("mixed/"), "{}", status.stdout);
}

#[test]
fn too_many_robots_or_a_synthetic_source_is_refused_by_key() {
    let p = Project::with_config(TINY_CONFIG);
    p.shoal(&["--set", "mixed.robots=5", "status"])
        .code(2)
        .says(&["mixed.robots", "at most sim.agents - 1 = 4"]);
    let p = Project::with_config(&format!("{TINY_CONFIG}\n[mixed]\nrobotz = 1\n"));
    p.shoal(&["status"]).code(2).says(&["robotz"]);
    let p = Project::with_config(&format!(
        "{TINY_CONFIG}\n[[mixed.trials]]\nname = \"x\"\nformat = \"auto\"\nfiles = [\"a.csv\"]\n\
         units = \"m\"\nsynthetic = true\n"
    ));
    p.shoal(&["status"]).code(2).says(&["mixed.trials[0].synthetic"]);
}

#[test]
fn mixed_trials_from_another_source_are_read_cleaned_and_checked() {
    let p = Project::with_config(TINY_CONFIG);
    p.shoal(&["run"]).ok();
    // Another recording of five fish: a cleaned Control trial written as a lab's long CSV.
    std::fs::create_dir_all(p.path("raw/lab")).unwrap();
    let text = std::fs::read_to_string(p.path("derived/clean/synthetic-trial-01.csv")).unwrap();
    std::fs::write(p.path("raw/lab/tank-a.csv"), text.replace("frame,agent,x,y", "t,fish,x,y"))
        .unwrap();
    let source = "[[mixed.trials]]\nname = \"lab\"\nformat = \"long-csv\"\n\
                  files = [\"raw/lab/*.csv\"]\nunits = \"m\"\nfps = 15.0\n\
                  columns = { frame = \"t\", id = \"fish\", x = \"x\", y = \"y\" }\n";
    std::fs::write(p.path("pipeline.toml"), format!("{TINY_CONFIG}\n{source}")).unwrap();
    let rerun =
        p.shoal(&["run"]).ok().says(&["mixed/random: 1 robot(s) of run 0 in 1 recording(s)"]);
    // Only the mixed stage and what reads it re-ran.
    for stage in ["clean", "metrics", "calibrate/", "evaluate/", "stats "] {
        assert!(
            !rerun.stderr.lines().any(|l| l.starts_with(stage) && l.contains("running")),
            "{stage} re-ran:\n{}",
            rerun.stderr
        );
    }
    for unit in ["mixed/cma-es", "figures", "report"] {
        assert!(
            rerun.stderr.lines().any(|l| l.starts_with(unit) && l.contains("running")),
            "{unit} did not re-run:\n{}",
            rerun.stderr
        );
    }
    let a = json(&p.path("derived/mixed/cma-es/comparison.json"));
    assert_eq!(a["recordings"], "lab");
    assert_eq!(a["trials"].as_array().unwrap().len(), 1);
    assert!(a["trials"][0]["trial"].as_str().unwrap().contains("tank-a"), "{a}");
    // A recording of three fish does not fit a controller of five.
    let three: String = std::fs::read_to_string(p.path("raw/lab/tank-a.csv"))
        .unwrap()
        .lines()
        .filter(|l| !l.split(',').nth(1).is_some_and(|f| f == "3" || f == "4"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(p.path("raw/lab/tank-b.csv"), three).unwrap();
    p.shoal(&["mixed"]).code(1).says(&["tank-b", "has 3 fish", "sim.agents = 5"]);
    // A glob that matches nothing names the source.
    std::fs::write(
        p.path("pipeline.toml"),
        format!("{TINY_CONFIG}\n{}", source.replace("raw/lab/*.csv", "raw/none/*.csv")),
    )
    .unwrap();
    p.shoal(&["mixed"]).code(2).says(&["mixed.trials source `lab`", "raw/none/*.csv"]);
}
