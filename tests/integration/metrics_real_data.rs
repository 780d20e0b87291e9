//! Metrics of real tracking data (docs/model.md sections 2 to 4): 3D-ZeF20 ZebraFish_07 (5 adult
//! zebrafish, 60 fps, cm) and the teelab 5-fish clip (25 fps, cm, one file per fish). The files
//! are parsed minimally here; the project's readers live in `data::readers`.

use crate::common;

use std::path::Path;

use shoal::data::trial::{Arena, Trial};
use shoal::metrics::quantities::speeds;
use shoal::metrics::{histograms, score_controls, BinSpec, HistogramSet, Metric, MetricsSettings};

/// Section 3's defaults (the embedded pipeline.toml), with the wall range fitted to `arena`.
fn settings_for(arena: Arena) -> MetricsSettings {
    let mut m = shoal::config::Settings::embedded("paper").expect("valid embedded config").metrics;
    m.wall = BinSpec { bins: 25, lo: 0.0, hi: arena.half_min_side() };
    m
}

fn field(record: &csv::StringRecord, k: usize) -> f64 {
    record[k].trim().parse().unwrap_or_else(|e| panic!("column {k} of {record:?}: {e}"))
}

/// 3D-ZeF `frame,id,3d_x,3d_y,3d_z` (cm, frames and ids from 1), projected onto x, y in metres.
fn read_3dzef(path: &Path, fps: f64, arena: Arena) -> Trial {
    let mut reader = csv::Reader::from_path(path).expect("open 3D-ZeF csv");
    let rows: Vec<(usize, usize, f64, f64)> = reader
        .records()
        .map(|r| {
            let r = r.expect("csv record");
            (
                field(&r, 0) as usize,
                field(&r, 1) as usize,
                field(&r, 2) / 100.0,
                field(&r, 3) / 100.0,
            )
        })
        .collect();
    let frames = rows.iter().map(|r| r.0).max().unwrap_or(0);
    let agents = rows.iter().map(|r| r.1).max().unwrap_or(0);
    assert_eq!(rows.len(), frames * agents, "3D-ZeF file is complete");
    let mut trial = Trial::new("3d_ZebraFish_07", fps, arena, agents);
    trial.x = vec![f64::NAN; frames * agents];
    trial.y = vec![f64::NAN; frames * agents];
    for (frame, id, x, y) in rows {
        trial.x[(frame - 1) * agents + id - 1] = x;
        trial.y[(frame - 1) * agents + id - 1] = y;
    }
    trial
}

/// teelab per-fish `Frame,X(cm),Y(cm)` files, one agent each, in metres.
fn read_teelab(files: &[std::path::PathBuf], fps: f64, arena: Arena) -> Trial {
    let columns: Vec<Vec<(f64, f64)>> = files
        .iter()
        .map(|f| {
            csv::Reader::from_path(f)
                .expect("open teelab csv")
                .records()
                .map(|r| {
                    let r = r.expect("csv record");
                    (field(&r, 1) / 100.0, field(&r, 2) / 100.0)
                })
                .collect()
        })
        .collect();
    let frames = columns.iter().map(Vec::len).min().unwrap_or(0);
    let mut trial = Trial::new("teelab_Clip0036", fps, arena, columns.len());
    for t in 0..frames {
        let xs: Vec<f64> = columns.iter().map(|c| c[t].0).collect();
        let ys: Vec<f64> = columns.iter().map(|c| c[t].1).collect();
        trial.push_frame(&xs, &ys);
    }
    trial
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Checks that hold for any plausible group of fish in `trial`'s arena, with the median speed in
/// `speed_range` (m/s).
fn check_plausible(trial: &Trial, set: &HistogramSet, speed_range: std::ops::RangeInclusive<f64>) {
    let n = trial.n_agents;
    let t = trial.n_frames();
    assert!(trial.x.iter().zip(&trial.y).all(|(x, y)| trial.arena.contains(*x, *y)));
    assert_eq!((set.frames, set.agents), (t, n));
    assert_eq!(set[Metric::D].total() as usize, t * n * (n - 1) / 2);
    assert_eq!(set[Metric::L].total() as usize, (t - 1) * n);
    assert_eq!(set[Metric::E].total() as usize, t * n);
    assert_eq!(set[Metric::W].total() as usize, t * n);
    assert!(set[Metric::P].total() > 0 && set[Metric::A].total() > 0);
    for (key, h) in set.histograms.iter() {
        let f = h.frequencies().unwrap_or_else(|| panic!("{key} empty"));
        assert!(f.iter().all(|v| v.is_finite() && *v >= 0.0), "{key}");
        assert!((f.iter().sum::<f64>() - 1.0).abs() < 1e-9, "{key}");
    }
    // A 1.5 m distance range holds every pair of a small tank: nothing in the last bin.
    assert_eq!(set[Metric::D].counts().last(), Some(&0));
    let med = median(speeds(trial));
    assert!(speed_range.contains(&med), "{}: median speed {med} m/s", trial.name);
    // Few frames at the speed histogram's upper end (0.3 m/s).
    let fast = *set[Metric::L].counts().last().unwrap_or(&0) as f64 / set[Metric::L].total() as f64;
    assert!(fast < 0.05, "{}: {fast} of speeds >= 0.3 m/s", trial.name);
    eprintln!(
        "{}: {t} frames x {n} fish, median speed {med:.4} m/s, P samples {}, A samples {}",
        trial.name,
        set[Metric::P].total(),
        set[Metric::A].total()
    );
}

#[test]
fn zebrafish_07_metrics_are_finite_and_plausible() {
    let Some(data) = common::shared_data() else { return };
    let arena = Arena { width: 0.3, height: 0.3 };
    let trial = read_3dzef(&data.join("3dzef20_cscan/3d_ZebraFish_07.csv"), 60.0, arena);
    assert_eq!((trial.n_frames(), trial.n_agents), (900, 5));
    let set = histograms(&trial, &settings_for(arena)).expect("clean 3D-ZeF trial");
    check_plausible(&trial, &set, 0.02..=0.2);
    // Two halves of the same group score each other well on the social and speed metrics.
    let s = settings_for(arena);
    let halves = [
        histograms(&trial.slice_frames("first", 0, 450), &s).unwrap(),
        histograms(&trial.slice_frames("second", 450, 900), &s).unwrap(),
    ];
    let scores = score_controls(&halves, true).expect("two halves");
    for sc in &scores {
        eprintln!("half against the other half: {sc:?}");
        assert!(sc.s > 0.5 && sc.s < 1.0, "{sc:?}");
    }
}

#[test]
fn teelab_five_fish_metrics_are_finite_and_plausible() {
    let Some(data) = common::shared_data() else { return };
    let files: Vec<_> = (1..=5)
        .map(|k| data.join(format!("teelab_5fish/Clip0036_1C_4N_E4_4_bee{k}.csv")))
        .collect();
    let arena = Arena { width: 0.5, height: 0.2 };
    let trial = read_teelab(&files, 25.0, arena);
    assert_eq!((trial.n_frames(), trial.n_agents), (1884, 5));
    let set = histograms(&trial, &settings_for(arena)).expect("clean teelab trial");
    // These fish are slow: the five files' median speeds are 1.2 to 1.9 cm/s (computed
    // independently from the CSVs), below the 2 cm/s of free-swimming zebrafish.
    check_plausible(&trial, &set, 0.01..=0.2);
}
