//! `shoal import`, `shoal metrics` and `shoal report --trials` through the binary, on the real
//! tracking files of `../shared/data` and on broken input.

use crate::common;
use common::{shared_data, Project, TINY_CONFIG, ZEF_READ_FLAGS};

/// Frames and agents of a canonical trial CSV, and the range of its coordinates.
fn canonical_shape(path: &std::path::Path) -> (usize, usize, f64, f64) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("frame,agent,x,y"));
    let (mut frames, mut agents, mut lo, mut hi) = (0, 0, f64::INFINITY, f64::NEG_INFINITY);
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        frames = frames.max(cells[0].parse::<usize>().unwrap() + 1);
        agents = agents.max(cells[1].parse::<usize>().unwrap() + 1);
        for c in &cells[2..] {
            if let Ok(v) = c.parse::<f64>() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
    }
    (frames, agents, lo, hi)
}

#[test]
fn import_converts_every_shared_format() {
    let Some(data) = shared_data() else { return };
    let p = Project::with_config("[arena]\nwidth = 2.0\nheight = 2.0\n");
    let d = |rel: &str| data.join(rel).to_string_lossy().to_string();
    let cases: Vec<(Vec<String>, Vec<&str>, usize, usize)> = vec![
        (vec![d("3dzef20_cscan/3d_ZebraFish_07.csv")], ZEF_READ_FLAGS.to_vec(), 900, 5),
        (
            (1..=5).map(|k| d(&format!("teelab_5fish/Clip0036_1C_4N_E4_4_bee{k}.csv"))).collect(),
            vec!["--format", "per-fish-csv", "--units", "cm", "--fps", "25"],
            1884,
            5,
        ),
        (
            vec![d("idtrackerai_v6_format_example/trajectories.h5")],
            vec!["--format", "idtracker-h5", "--units", "px", "--scale", "2048"],
            899,
            1,
        ),
        (
            vec![d("idtrackerai_v6_format_example/trajectories_csv/trajectories.csv")],
            vec!["--format", "idtracker-csv", "--units", "px", "--scale", "2048"],
            899,
            1,
        ),
        (
            vec![d("trajectorytools/converted/trajectories_with_points/trajectories.csv")],
            vec!["--format", "auto", "--units", "px", "--scale", "2048"],
            1000,
            15,
        ),
        (
            (0..8).map(|k| d(&format!("trex_8guppies/raw_csv/test_fish{k}.csv"))).collect(),
            vec!["--format", "trex-csv", "--units", "cm"],
            500,
            8,
        ),
        (
            (0..8).map(|k| d(&format!("trex_8guppies/corrected_npz/test_fish{k}.npz"))).collect(),
            vec!["--format", "trex-npz", "--units", "cm"],
            500,
            8,
        ),
        (
            vec![d("trajectorytools/test_trajectories.npy")],
            vec!["--format", "npy", "--units", "px", "--scale", "2000", "--fps", "32"],
            300,
            100,
        ),
    ];
    for (k, (files, flags, frames, agents)) in cases.iter().enumerate() {
        let out = p.path(&format!("out{k}.csv"));
        let mut args: Vec<&str> = vec!["import"];
        args.extend(files.iter().map(String::as_str));
        args.extend(flags.iter().copied());
        let out_s = out.to_string_lossy().to_string();
        args.extend(["--out", out_s.as_str()]);
        p.shoal(&args).ok().says(&["wrote"]);
        let (f, a, lo, hi) = canonical_shape(&out);
        assert_eq!((f, a), (*frames, *agents), "{files:?}");
        assert!(lo >= -0.5 && hi <= 2.5, "{files:?}: positions in metres, found [{lo}, {hi}]");
    }
}

#[test]
fn import_names_the_file_and_line_of_bad_input() {
    let p = Project::with_config("");
    std::fs::write(p.path("bad.csv"), "frame,id,x,y\n0,1,0.1,0.2\n1,1,abc,0.2\n").unwrap();
    p.shoal(&["import", "bad.csv", "--format", "long-csv", "--out", "o.csv"])
        .code(1)
        .says(&["bad.csv", "line 3", "abc"]);
    assert!(!p.path("o.csv").exists(), "no partial artefact");
    std::fs::write(p.path("empty.csv"), "").unwrap();
    p.shoal(&["import", "empty.csv", "--format", "long-csv", "--out", "o.csv"])
        .code(1)
        .says(&["empty.csv"]);
    std::fs::write(p.path("nocol.csv"), "frame,id,x\n0,1,0.1\n").unwrap();
    p.shoal(&["import", "nocol.csv", "--format", "long-csv", "--out", "o.csv"])
        .code(1)
        .says(&["nocol.csv", "y"]);
    p.shoal(&["import", "nocol.csv", "--format", "excel", "--out", "o.csv"]).code(2).says(&[
        "'excel'",
        "--format",
        "possible values: long-csv, idtracker-csv, idtracker-h5, idtracker-npy, trex-csv, \
         trex-npz, per-fish-csv, npy, auto",
    ]);
    p.shoal(&["import", "nocol.csv", "--units", "mm", "--out", "o.csv"]).code(2).says(&[
        "'mm'",
        "--units",
        "possible values: m, cm, px, arena",
    ]);
    p.shoal(&["import", "nocol.csv", "--units", "arena", "--out", "o.csv"])
        .code(2)
        .says(&["--units arena", "pipeline.toml"]);
    p.shoal(&["import", "nocol.csv", "--units", "px", "--out", "o.csv"]).code(2).says(&["--scale"]);
}

#[test]
fn metrics_refuses_a_trial_outside_the_arena() {
    let p = Project::with_config("");
    let mut text = String::from("frame,agent,x,y\n");
    for t in 0..10 {
        text.push_str(&format!("{t},0,{},0.5\n{t},1,0.5,0.5\n", 3.0 + t as f64 * 0.01));
    }
    std::fs::write(p.path("far.csv"), text).unwrap();
    p.shoal(&["metrics", "far.csv"]).code(1).says(&["far.csv", "outside"]);
}

#[test]
fn batch_report_scores_real_five_fish_recordings_against_the_control() {
    let Some(data) = shared_data() else { return };
    let p = Project::with_config(TINY_CONFIG);
    p.shoal(&["-q", "metrics"]).ok();
    // Two trials of the teelab recording (one folder each, linked, never copied into the repo).
    for (trial, group) in [("teelab-a", "first"), ("teelab-b", "second")] {
        let dir = p.path(&format!("batch/{trial}"));
        std::fs::create_dir_all(&dir).unwrap();
        for k in 1..=5 {
            let name = format!("Clip0036_1C_4N_E4_4_bee{k}.csv");
            std::os::unix::fs::symlink(data.join("teelab_5fish").join(&name), dir.join(&name))
                .unwrap();
        }
        let _ = group;
    }
    std::fs::write(p.path("groups.csv"), "trial,group\nteelab-a,first\nteelab-b,second\n").unwrap();
    p.shoal(&[
        "report",
        "--trials",
        "batch",
        "--format",
        "per-fish-csv",
        "--units",
        "cm",
        "--fps",
        "25",
        "--groups",
        "groups.csv",
    ])
    .ok()
    .says(&["scored 2 trial(s)", "SYNTHETIC"]);
    let md = std::fs::read_to_string(p.path("reports/batch/batch_report.md")).unwrap();
    assert!(md.contains("teelab-a") && md.contains("teelab-b"), "{md}");
    let scores = std::fs::read_to_string(p.path("reports/batch/scores.csv")).unwrap();
    assert_eq!(scores.lines().count(), 3, "{scores}");
    assert!(p.path("reports/batch/batch_report.html").is_file());
    assert!(p.path("reports/batch/figures/batch_scores.png").is_file());
}

/// Links the 3D-ZeF recordings `ids` into `dir` (never copied into the repository).
fn link_zebrafish(data: &std::path::Path, dir: &std::path::Path, ids: &[&str]) {
    std::fs::create_dir_all(dir).unwrap();
    for id in ids {
        let name = format!("3d_ZebraFish_{id}.csv");
        std::os::unix::fs::symlink(data.join("3dzef20_cscan").join(&name), dir.join(&name))
            .unwrap();
    }
}

const ZEF_FLAGS: [&str; 8] = [
    ZEF_READ_FLAGS[0],
    ZEF_READ_FLAGS[1],
    ZEF_READ_FLAGS[2],
    ZEF_READ_FLAGS[3],
    ZEF_READ_FLAGS[4],
    ZEF_READ_FLAGS[5],
    "--fps",
    "60",
];

#[test]
fn batch_report_of_real_groups_of_1_2_5_and_10_fish_flags_and_refuses_by_name() {
    let Some(data) = shared_data() else { return };
    let p = Project::with_config(TINY_CONFIG);
    p.shoal(&["-q", "metrics"]).ok();
    link_zebrafish(&data, &p.path("batch"), &["05", "06", "07", "08"]);
    // The long CSVs with their own column names are read directly, as by `shoal import`.
    let mut args = vec!["report", "--trials", "batch"];
    args.extend(ZEF_FLAGS);
    p.shoal(&args).ok().says(&[
        "3d_ZebraFish_05: refused: 1 fish",
        "3d_ZebraFish_08: 10 fish, the Control 5: left out of the tests",
        "scored 3 trial(s)",
        "1 refused",
    ]);
    let md = std::fs::read_to_string(p.path("reports/batch/batch_report.md")).unwrap();
    // Every trial's fish count, frames, duration and frame rate (15 s resampled to 15 fps).
    for (trial, fish) in [("06", 2), ("07", 5), ("08", 10)] {
        let row = md
            .lines()
            .find(|l| l.starts_with(&format!("| 3d\\_ZebraFish\\_{trial} |")))
            .unwrap_or_else(|| panic!("no row for {trial}:\n{md}"));
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        assert_eq!(cells[3], fish.to_string(), "{row}");
        let frames: usize = cells[4].parse().unwrap();
        assert!((224..=225).contains(&frames), "{row}");
        assert!(cells[5] == "15.0" || cells[5] == "14.9", "{row}");
        assert_eq!(cells[6], "15", "{row}");
    }
    assert!(md.contains("2 fish, the Control 5: not tested"), "{md}");
    assert!(md.contains("| 3d\\_ZebraFish\\_05 | 1 fish"), "refused by name:\n{md}");
    // The Control, scored leave-one-out, is a group tested against the 5-fish trial only.
    assert!(md.contains("| Control (leave-one-out) | 2 |"), "{md}");
    assert!(md.contains("| (no group) | 1 |"), "{md}");
    assert!(md.contains("| Control (leave-one-out) | (no group) | S |"), "{md}");
    assert!(md.contains("Holm's step-down correction"), "{md}");
    let svg = std::fs::read_to_string(p.path("reports/batch/figures/batch_scores.svg")).unwrap();
    assert!(svg.contains("grey band: range of the Control trials"), "the Control's range drawn");
    let scores = std::fs::read_to_string(p.path("reports/batch/scores.csv")).unwrap();
    assert!(scores.lines().next().unwrap().ends_with("fish,frames,fps,duration_s,flag,tested"));
    assert_eq!(scores.lines().count(), 4, "{scores}");

    // --allow-group-size tests the 2- and 10-fish trials too, still flagged.
    args.push("--allow-group-size");
    p.shoal(&args).ok().says(&["tested anyway"]);
    let md = std::fs::read_to_string(p.path("reports/batch/batch_report.md")).unwrap();
    assert!(md.contains("| (no group) | 3 |"), "{md}");
    assert!(md.contains("10 fish, the Control 5: tested (--allow-group-size)"), "{md}");
}
