//! `shoal mixed`: robots driven by a controller among replayed recorded fish, on the 3D-ZeF
//! 5-fish recording and on the synthetic Control, and its clear errors on bad input.

use crate::common;
use common::{shared_data, Project, TINY_CONFIG, ZEF_READ_FLAGS};

/// A genome of `len` weights in [-1, 1].
fn write_genome(p: &Project, name: &str, len: usize) {
    let genome: Vec<f64> = (0..len).map(|k| ((k * 37 % 101) as f64 / 50.0) - 1.0).collect();
    std::fs::write(p.path(name), serde_json::json!({ "genome": genome }).to_string()).unwrap();
}

/// A canonical trial of `n` fish on circles in a 1 m arena, `frames` frames.
fn write_circles(p: &Project, name: &str, n: usize, frames: usize) {
    let mut text = String::from("frame,agent,x,y\n");
    for t in 0..frames {
        for i in 0..n {
            let a = t as f64 * 0.03 * (i + 1) as f64;
            let r = 0.1 + 0.06 * i as f64;
            text.push_str(&format!("{t},{i},{},{}\n", 0.5 + r * a.cos(), 0.5 + r * a.sin()));
        }
    }
    std::fs::write(p.path(name), text).unwrap();
}

/// The rows of a CSV table written by shoal (header, then cells).
fn csv_rows(path: &std::path::Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines().map(|l| l.split(',').map(str::to_string).collect()).collect()
}

#[test]
fn one_robot_among_the_3d_zef_five_fish() {
    let Some(data) = shared_data() else { return };
    let p = Project::with_config("");
    let zf = data.join("3dzef20_cscan/3d_ZebraFish_07.csv").to_string_lossy().to_string();
    let mut args = vec!["import", zf.as_str()];
    args.extend(ZEF_READ_FLAGS);
    args.extend(["--fps", "60", "--arena", "0.3,0.3", "--out", "zf07.csv"]);
    p.shoal(&args).ok();
    write_genome(&p, "best.json", 232);
    // The recording is its own Control here: the only 5-fish recording of that tank.
    let out = p
        .shoal(&[
            "mixed",
            "--genome",
            "best.json",
            "--trials",
            "zf07.csv",
            "--control",
            "zf07.csv",
            "--arena",
            "0.3,0.3",
            "--fps",
            "60",
            "--robots",
            "1",
            "--out",
            "mixed",
        ])
        .ok()
        .says(&["zf07", "recording", "mixed", "distance to the nearest fish", "report.md"]);
    assert!(out.stderr.contains("calibrated in 1 x 1 m"), "{}", out.stderr);
    let scores = csv_rows(&p.path("mixed/mixed_scores.csv"));
    assert_eq!(scores[0][..3], ["trial", "group", "I_D"]);
    assert_eq!(scores.len(), 3, "a recording row and a mixed row");
    let s: Vec<f64> = scores[1..].iter().map(|r| r[8].parse().unwrap()).collect();
    assert!(s.iter().all(|s| (0.0..=1.0).contains(s)), "{s:?}");
    let distributions = csv_rows(&p.path("mixed/robots_vs_fish.csv"));
    assert_eq!(distributions.len(), 5, "four quantities");
    // 15 s resampled from 60 to 15 fps: 225 frames, the robot in slot 0.
    let mixed = std::fs::read_to_string(p.path("mixed/mixed-zf07.csv")).unwrap();
    assert_eq!(mixed.lines().count(), 1 + 225 * 5);
    let report = std::fs::read_to_string(p.path("mixed/report.md")).unwrap();
    assert!(report.contains("mixed_distributions.png") && report.contains("I\\_D"), "{report}");
    assert!(p.path("mixed/mixed_distributions.svg").is_file());
    assert!(p.path("mixed/report.html").is_file());
}

#[test]
fn one_robot_in_the_synthetic_control() {
    let p = Project::with_config(TINY_CONFIG);
    p.shoal(&["-q", "clean"]).ok();
    let mut trials: Vec<String> = std::fs::read_dir(p.path("derived/clean"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|path| path.extension().is_some_and(|e| e == "csv"))
        .map(|path| path.strip_prefix(p.dir.path()).unwrap().to_string_lossy().to_string())
        .collect();
    trials.sort();
    assert_eq!(trials.len(), 2, "{trials:?}");
    write_genome(&p, "best.json", 232);
    let mut args =
        vec!["mixed", "--genome", "best.json", "--robots", "1", "--out", "m", "--trials"];
    args.extend(trials.iter().map(String::as_str));
    let out = p.shoal(&args).ok().says(&["SYNTHETIC Control", "linear speed"]);
    assert!(!out.stderr.contains("calibrated in"), "same arena, no note: {}", out.stderr);
    assert_eq!(csv_rows(&p.path("m/mixed_scores.csv")).len(), 1 + 2 * 2);
    let report = std::fs::read_to_string(p.path("m/report.md")).unwrap();
    assert!(report.contains("Synthetic Control"), "{report}");
}

#[test]
fn mixed_names_a_genome_that_does_not_fit_the_agents() {
    let p = Project::with_config("");
    write_circles(&p, "three.csv", 3, 40);
    write_genome(&p, "best.json", 232);
    // 3 agents: 12 inputs, 12 * 10 + 10 + 20 + 2 = 152 weights.
    p.shoal(&["mixed", "--genome", "best.json", "--trials", "three.csv", "--control", "three.csv"])
        .code(1)
        .says(&["best.json", "232 numbers", "trial `three`", "152"]);
    write_genome(&p, "three.json", 152);
    p.shoal(&[
        "mixed",
        "--genome",
        "three.json",
        "--trials",
        "three.csv",
        "--control",
        "three.csv",
    ])
    .ok()
    .says(&["three", "mixed"]);
}

#[test]
fn mixed_refuses_as_many_robots_as_fish() {
    let p = Project::with_config("");
    write_circles(&p, "five.csv", 5, 40);
    write_genome(&p, "best.json", 232);
    let base = ["mixed", "--genome", "best.json", "--trials", "five.csv", "--control", "five.csv"];
    let with = |k: &str| {
        let mut args = base.to_vec();
        args.extend(["--robots", k]);
        p.shoal(&args)
    };
    with("5").code(1).says(&["five", "has 5 fish", "6 needed for 5 robot(s)", "K + 1"]);
    with("7").code(1).says(&["has 5 fish", "K + 1"]);
    with("0").code(2).says(&["--robots", "at least 1"]);
    with("4").ok();
}

#[test]
fn mixed_names_the_trial_with_fewer_fish_than_k_plus_one() {
    let p = Project::with_config("");
    write_circles(&p, "five.csv", 5, 40);
    write_circles(&p, "two.csv", 2, 40);
    write_genome(&p, "best.json", 232);
    p.shoal(&[
        "mixed",
        "--genome",
        "best.json",
        "--trials",
        "five.csv",
        "two.csv",
        "--control",
        "five.csv",
        "--robots",
        "2",
    ])
    .code(1)
    .says(&["two", "has 2 fish", "3 needed for 2 robot(s)"]);
}
