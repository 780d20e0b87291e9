//! Every reader on the real tracking files in `shared/data` (see each folder's PROVENANCE.txt):
//! frame and agent counts, fps from metadata, and positions converted to metres in a plausible
//! range. Readers of the same recording in different formats must agree.

use crate::common;

use std::path::{Path, PathBuf};

use shoal::data::clean::{clean_trial, CleanSettings};
use shoal::data::import::{load_source, to_trial, Conversion};
use shoal::data::readers::{detect_format, read, RawRecording};
use shoal::data::{Arena, Format, LongColumns, SourceSpec, Trial, Units};

/// Reads a single-file trial.
fn read_one(path: &Path, format: &Format) -> shoal::Result<RawRecording> {
    read(&[path.to_path_buf()], format)
}

fn files(dir: &Path, names: &[&str]) -> Vec<PathBuf> {
    names.iter().map(|n| dir.join(n)).collect()
}

fn per_individual(dir: &Path, prefix: &str, ext: &str, n: usize, first: usize) -> Vec<PathBuf> {
    (first..first + n).map(|i| dir.join(format!("{prefix}{i}.{ext}"))).collect()
}

/// Converts and checks that every detected position lies in `[lo, hi]` metres on both axes and
/// that the fraction of gaps is at most `max_gaps`.
fn in_metres(
    raw: &RawRecording,
    units: Units,
    arena: Arena,
    lo: f64,
    hi: (f64, f64),
    max_gaps: f64,
) -> Trial {
    let conversion = Conversion { units, offset: (0.0, 0.0), flip_y: false };
    let trial = to_trial("real", raw, &conversion, arena, 15.0).unwrap();
    let (mut gaps, mut total) = (0usize, 0usize);
    for (&x, &y) in trial.x.iter().zip(&trial.y) {
        total += 1;
        if x.is_nan() || y.is_nan() {
            gaps += 1;
            continue;
        }
        assert!((lo..=hi.0).contains(&x) && (lo..=hi.1).contains(&y), "position ({x}, {y})");
    }
    assert!(gaps as f64 <= max_gaps * total as f64, "{gaps} gaps of {total}");
    trial
}

fn zef_columns() -> LongColumns {
    LongColumns { frame: "frame".into(), id: "id".into(), x: "3d_x".into(), y: "3d_y".into() }
}

#[test]
fn zef_long_csv_has_5_fish_900_frames_in_cm() {
    let Some(data) = common::shared_data() else { return };
    let file = data.join("3dzef20_cscan/3d_ZebraFish_07.csv");
    assert_eq!(detect_format(&file).unwrap(), Format::LongCsv(zef_columns()));
    let raw = read_one(&file, &Format::LongCsv(zef_columns())).unwrap();
    assert_eq!((raw.n_agents, raw.n_frames(), raw.first_frame), (5, 900, 1));
    let trial = in_metres(
        &raw,
        Units::Centimetres,
        Arena { width: 0.3, height: 0.3 },
        0.0,
        (0.3, 0.3),
        0.0,
    );
    // Fish 1 at frame 1 (first row of the file): 1.945110276, 7.715386925 cm.
    assert_eq!(trial.position(0, 0), (1.945110276 * 0.01, 7.715386925 * 0.01));
    let auto = read(&[file], &Format::Auto).unwrap();
    assert_eq!((auto.x, auto.format), (raw.x, Format::LongCsv(zef_columns())));
}

#[test]
fn idtracker_v6_csv_h5_and_npy_agree_on_one_animal() {
    let Some(data) = common::shared_data() else { return };
    let dir = data.join("idtrackerai_v6_format_example");
    let csv =
        read(&[dir.join("trajectories_csv/trajectories.csv")], &Format::IdtrackerCsv).unwrap();
    let h5 = read(&[dir.join("trajectories.h5")], &Format::IdtrackerH5).unwrap();
    let npy = read(&[dir.join("trajectories.npy")], &Format::Auto).unwrap();
    assert_eq!(npy.format, Format::IdtrackerNpy);
    assert_eq!((csv.n_agents, csv.n_frames()), (1, 899));
    assert_eq!((h5.n_agents, h5.n_frames()), (1, 899));
    assert_eq!((npy.n_agents, npy.n_frames()), (1, 899));
    let fps = 15.000150001500016;
    assert_eq!(csv.fps, Some(fps), "attributes.json");
    assert!((h5.fps.unwrap() - fps).abs() < 1e-9, "{:?}", h5.fps);
    assert!((npy.fps.unwrap() - fps).abs() < 1e-9, "{:?}", npy.fps);
    // The CSV has 3 decimals of the same pixels; H5 and NPY hold the same doubles.
    for k in 0..csv.x.len() {
        assert!((csv.x[k] - h5.x[k]).abs() <= 5e-4 + 1e-9, "frame {k}");
        assert!((csv.y[k] - h5.y[k]).abs() <= 5e-4 + 1e-9, "frame {k}");
    }
    assert_eq!(npy.x, h5.x);
    assert_eq!(npy.y, h5.y);
    // 2048 x 2048 px video of a Petri dish, mapped onto a 1 x 1 m arena.
    let units = Units::ArenaSize { width: 2048.0, height: 2048.0 };
    in_metres(&h5, units, Arena { width: 1.0, height: 1.0 }, 0.0, (1.0, 1.0), 0.0);
}

#[test]
fn trajectorytools_converted_csvs_have_8_and_15_fish() {
    let Some(data) = common::shared_data() else { return };
    let dir = data.join("trajectorytools/converted");
    let eight = dir.join("test_trajectories_idtrackerai_with_border/trajectories.csv");
    let raw = read(&[eight], &Format::Auto).unwrap();
    assert_eq!((raw.format.clone(), raw.n_agents, raw.n_frames()), (Format::IdtrackerCsv, 8, 508));
    assert_eq!(raw.fps, Some(28.0));
    // Circular arena of radius ~400 px around (580, 469) px; 1000 px per metre.
    let px = Units::Pixels { px_per_m: 1000.0 };
    in_metres(&raw, px, Arena { width: 1.2, height: 1.0 }, 0.0, (1.2, 1.0), 0.02);

    let fifteen = dir.join("trajectories_with_points/trajectories.csv");
    let raw = read(&[fifteen], &Format::IdtrackerCsv).unwrap();
    assert_eq!((raw.n_agents, raw.n_frames(), raw.fps), (15, 1000, Some(32.0)));
    // Border polygon spans ~134..3368 px: 3500 px onto a 1 m arena.
    let px = Units::Pixels { px_per_m: 3500.0 };
    in_metres(&raw, px, Arena { width: 1.0, height: 1.0 }, 0.0, (1.0, 1.0), 0.05);
}

#[test]
fn trajectorytools_pickled_npy_matches_its_plain_conversion() {
    let Some(data) = common::shared_data() else { return };
    let dir = data.join("trajectorytools");
    for (pickled, plain, agents, frames, fps) in [
        (
            "test_trajectories_idtrackerai_with_border.npy",
            "converted/test_trajectories_idtrackerai_with_border/trajectories_plain.npy",
            8,
            508,
            28.0,
        ),
        (
            "trajectories_with_points.npy",
            "converted/trajectories_with_points/trajectories_plain.npy",
            15,
            1000,
            32.0,
        ),
    ] {
        let a = read(&[dir.join(pickled)], &Format::IdtrackerNpy).unwrap();
        let b = read(&[dir.join(plain)], &Format::Auto).unwrap();
        assert_eq!(b.format, Format::Npy);
        assert_eq!((a.n_agents, a.n_frames(), a.fps), (agents, frames, Some(fps)), "{pickled}");
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a.x), bits(&b.x), "{pickled}");
        assert_eq!(bits(&a.y), bits(&b.y), "{pickled}");
    }
    // The idtracker.ai v3/v4 file (protocol 3) reads too.
    let old = read(&[dir.join("test_trajectories_idtrackerai.npy")], &Format::Auto).unwrap();
    assert_eq!((old.n_agents, old.n_frames(), old.fps), (8, 508, Some(28.0)));
}

#[test]
fn plain_npy_of_100_fish() {
    let Some(data) = common::shared_data() else { return };
    let raw = read(&[data.join("trajectorytools/test_trajectories.npy")], &Format::Npy).unwrap();
    assert_eq!((raw.n_agents, raw.n_frames(), raw.fps), (100, 300, None));
    let gaps = raw.x.iter().filter(|v| v.is_nan()).count() as f64 / raw.x.len() as f64;
    assert!((0.04..0.08).contains(&gaps), "gap fraction {gaps}");
    // Positions span ~340..2900 x 220..3180 px: 3300 px onto a 1 m arena.
    let px = Units::Pixels { px_per_m: 3300.0 };
    in_metres(&raw, px, Arena { width: 1.0, height: 1.0 }, 0.0, (1.0, 1.0), 0.08);
}

#[test]
fn trex_csv_and_npz_give_8_guppies() {
    let Some(data) = common::shared_data() else { return };
    let dir = data.join("trex_8guppies");
    let csv = read(&per_individual(&dir.join("raw_csv"), "test_fish", "csv", 8, 0), &Format::Auto)
        .unwrap();
    assert_eq!(csv.format, Format::TrexCsv);
    assert_eq!((csv.n_agents, csv.n_frames(), csv.first_frame), (8, 500, 0));
    assert!((csv.fps.unwrap() - 25.0).abs() < 1e-6, "{:?}", csv.fps);
    // "cm" as TRex computes them, ranges ~0.8-29: a 0.3 m square.
    let arena = Arena { width: 0.3, height: 0.3 };
    // About 10 % of the raw (uncorrected) detections are missing (inf).
    in_metres(&csv, Units::Centimetres, arena, 0.0, (0.3, 0.3), 0.15);

    let npz = read(
        &per_individual(&dir.join("corrected_npz"), "test_fish", "npz", 8, 0),
        &Format::TrexNpz,
    )
    .unwrap();
    // fish7 has 491 rows; aligned by frame number onto the others' 500.
    assert_eq!((npz.n_agents, npz.n_frames()), (8, 500));
    assert!((npz.fps.unwrap() - 25.0).abs() < 1e-3, "{:?}", npz.fps);
    in_metres(&npz, Units::Centimetres, arena, 0.0, (0.3, 0.3), 0.15);
}

#[test]
fn teelab_per_fish_csvs_give_5_fish_1884_frames_in_cm() {
    let Some(data) = common::shared_data() else { return };
    let dir = data.join("teelab_5fish");
    let names: Vec<String> = (1..=5).map(|i| format!("Clip0036_1C_4N_E4_4_bee{i}.csv")).collect();
    let paths = files(&dir, &names.iter().map(String::as_str).collect::<Vec<_>>());
    let raw = read(&paths, &Format::PerFishCsv).unwrap();
    assert_eq!((raw.n_agents, raw.n_frames(), raw.first_frame), (5, 1884, 0));
    // bee1 frame 0: 8.31935, 7.12953 cm.
    assert_eq!((raw.x[0], raw.y[0]), (8.31935, 7.12953));
    let arena = Arena { width: 0.5, height: 0.2 };
    in_metres(&raw, Units::Centimetres, arena, 0.0, (0.5, 0.2), 0.0);
}

#[test]
fn load_source_groups_and_names_trials_and_clean_keeps_them() {
    let Some(data) = common::shared_data() else { return };
    let dir = data.join("teelab_5fish");
    let mut teelab: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "csv"))
        .collect();
    teelab.sort();
    let spec = SourceSpec {
        name: "teelab".into(),
        format: Format::Auto,
        files: teelab,
        units: Units::Centimetres,
        fps: Some(25.0),
        offset: (0.0, 0.0),
        flip_y: false,
        synthetic: false,
    };
    let arena = Arena { width: 0.5, height: 0.2 };
    let trials = load_source(&spec, arena, 15.0).unwrap();
    assert_eq!(trials.len(), 1);
    let (trial, fps) = &trials[0];
    assert_eq!(
        (trial.name.as_str(), *fps, trial.n_agents, trial.n_frames()),
        ("teelab-teelab_5fish", 25.0, 5, 1884)
    );

    let settings =
        CleanSettings { max_speed: 1.0, max_gap: 15, min_trial_frames: 30, smoothing_window: 0 };
    let out = clean_trial(trial, *fps, 15.0, &settings).unwrap();
    // 1884 frames at 25 fps span 75.32 s: 1130 frames at 15 fps.
    assert_eq!(out.report.trials[0].frames, 1130);
    assert!(!out.trials.is_empty());
    for t in &out.trials {
        assert!(!t.has_gaps() && t.fps == 15.0);
    }

    let zef = SourceSpec {
        name: "zef".into(),
        format: Format::LongCsv(zef_columns()),
        files: (5..=8).map(|i| data.join(format!("3dzef20_cscan/3d_ZebraFish_0{i}.csv"))).collect(),
        units: Units::Centimetres,
        fps: Some(60.0),
        offset: (0.0, 0.0),
        flip_y: false,
        synthetic: false,
    };
    let trials = load_source(&zef, Arena { width: 0.3, height: 0.3 }, 15.0).unwrap();
    let summary: Vec<(String, usize)> =
        trials.iter().map(|(t, _)| (t.name.clone(), t.n_agents)).collect();
    let want: Vec<(String, usize)> = [(5, 1), (6, 2), (7, 5), (8, 10)]
        .iter()
        .map(|(k, n)| (format!("zef-3d_ZebraFish_0{k}"), *n))
        .collect();
    assert_eq!(summary, want);
}
