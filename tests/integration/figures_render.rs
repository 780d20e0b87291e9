//! Every figure renders from small synthetic inputs into a PNG that decodes and shows a real
//! drawing, and into an SVG that carries its title; degenerate inputs give errors, not panics.
//!
//! Set `SHOAL_KEEP_FIGURES=<dir>` to keep the figures in `<dir>` for a look.

use std::collections::HashSet;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use shoal::data::trial::Arena;
use shoal::figures::{
    archive, convergence, histograms, presence, scores, trajectories, ArchiveInput,
    ConvergenceInput, ConvergenceMethod, Elite, FigureFiles, HistogramCase, HistogramPanel,
    HistogramsInput, PresenceCase, PresenceInput, ScoreCase, ScoresInput, SignificanceMark, Spread,
    TrajectoriesInput, TrajectoryCase,
};

const CASES: [&str; 5] = ["Control", "CVT-MAP-Elites", "CMA-ES", "NSGA-III", "Random search"];

/// The folder figures go to: `SHOAL_KEEP_FIGURES` when set, else a fresh temporary folder.
fn output_dir() -> (Option<tempfile::TempDir>, PathBuf) {
    match std::env::var_os("SHOAL_KEEP_FIGURES") {
        Some(dir) => (None, PathBuf::from(dir)),
        None => {
            let tmp = tempfile::tempdir().expect("a temporary folder");
            let path = tmp.path().to_path_buf();
            (Some(tmp), path)
        }
    }
}

/// The PNG decodes at print size and is a drawing: several colours, many non-white pixels.
fn assert_real_png(path: &Path, min_colours: usize) {
    let image = image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).to_rgb8();
    let (w, h) = image.dimensions();
    assert!(w >= 1500 && h >= 1000, "{}: {w} x {h} is below print size", path.display());
    let colours: HashSet<[u8; 3]> = image.pixels().map(|p| p.0).collect();
    assert!(colours.len() >= min_colours, "{}: only {} colours", path.display(), colours.len());
    let inked = image.pixels().filter(|p| p.0 != [255, 255, 255]).count();
    let fraction = inked as f64 / (w as f64 * h as f64);
    assert!(fraction > 0.02, "{}: only {:.2} % of pixels drawn", path.display(), 100.0 * fraction);
    // The title is drawn with the bundled font: dark pixels in the top strip.
    let title_ink = (0..100).flat_map(|y| (0..w).map(move |x| (x, y)));
    let dark = title_ink.filter(|&(x, y)| image.get_pixel(x, y).0.iter().all(|&c| c < 80)).count();
    assert!(dark > 500, "{}: no title text ({dark} dark pixels at the top)", path.display());
}

/// The SVG is an SVG document with `title` (XML-escaped) in it.
fn assert_svg_with_title(path: &Path, title: &str) {
    let svg = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(svg.contains("<svg"), "{}: no <svg element", path.display());
    assert!(svg.trim_end().ends_with("</svg>"), "{}: not closed", path.display());
    let escaped = title.replace('&', "&amp;").replace('<', "&lt;");
    assert!(svg.contains(&escaped), "{}: title `{title}` missing", path.display());
}

fn assert_figure(files: &FigureFiles, dir: &Path, stem: &str, title: &str, min_colours: usize) {
    assert_eq!(files.png, dir.join(format!("{stem}.png")));
    assert_eq!(files.svg, dir.join(format!("{stem}.svg")));
    assert_real_png(&files.png, min_colours);
    assert_svg_with_title(&files.svg, title);
}

fn arena() -> Arena {
    Arena { width: 1.0, height: 1.0 }
}

/// A loop around the arena centre, different for each case.
fn trajectory_case(index: usize, label: &str) -> TrajectoryCase {
    let n = 900;
    let (xs, ys) = (0..n)
        .map(|t| {
            let a = 2.0 * PI * t as f64 / n as f64;
            let r = 0.2 + 0.04 * index as f64 + 0.05 * (5.0 * a).sin();
            (0.5 + r * a.cos(), 0.5 + r * (a + 0.1 * index as f64).sin())
        })
        .unzip();
    TrajectoryCase { label: label.into(), xs, ys }
}

#[test]
fn trajectories_render_one_panel_per_case() {
    let (_keep, dir) = output_dir();
    let mut cases: Vec<TrajectoryCase> =
        CASES.iter().enumerate().map(|(i, l)| trajectory_case(i, l)).collect();
    // A tracking gap breaks the line instead of failing.
    cases[1].xs[100] = f64::NAN;
    let input =
        TrajectoriesInput { title: "One agent over one minute".into(), arena: arena(), cases };
    let files = trajectories(&dir, "trajectories", &input).expect("figure drawn");
    assert_figure(&files, &dir, "trajectories", &input.title, 6);
}

#[test]
fn trajectories_refuse_empty_and_mismatched_input() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let mut input = TrajectoriesInput { title: "t".into(), arena: arena(), cases: vec![] };
    let err = trajectories(dir.path(), "t", &input).expect_err("no case");
    assert!(err.to_string().contains("no case"), "{err}");
    input.cases.push(TrajectoryCase { label: "odd".into(), xs: vec![0.1, 0.2], ys: vec![0.1] });
    let err = trajectories(dir.path(), "t", &input).expect_err("lengths differ");
    assert!(err.to_string().contains("`odd`"), "{err}");
    assert!(!dir.path().join("t.png").exists(), "nothing written on error");
}

#[test]
fn presence_renders_heat_maps_on_a_shared_scale() {
    let (_keep, dir) = output_dir();
    let (gx, gy) = (20, 20);
    let cases = CASES[..4]
        .iter()
        .enumerate()
        .map(|(k, l)| {
            let mut frequencies: Vec<f64> = (0..gx * gy)
                .map(|c| {
                    let (row, col) = ((c / gx) as f64, (c % gx) as f64);
                    // Walls are visited most, more so for later cases.
                    let wall = (row.min(19.0 - row)).min(col.min(19.0 - col));
                    (-(wall) / (1.0 + k as f64)).exp()
                })
                .collect();
            let total: f64 = frequencies.iter().sum();
            frequencies.iter_mut().for_each(|f| *f /= total);
            PresenceCase { label: l.to_string(), frequencies }
        })
        .collect();
    let input = PresenceInput {
        title: "Presence in the arena".into(),
        arena: arena(),
        cells_x: gx,
        cells_y: gy,
        cases,
    };
    let files = presence(&dir, "presence", &input).expect("figure drawn");
    assert_figure(&files, &dir, "presence", &input.title, 20);
}

#[test]
fn presence_refuses_a_grid_of_the_wrong_size() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let input = PresenceInput {
        title: "p".into(),
        arena: arena(),
        cells_x: 3,
        cells_y: 2,
        cases: vec![PresenceCase { label: "short".into(), frequencies: vec![0.5; 5] }],
    };
    let err = presence(dir.path(), "p", &input).expect_err("5 cells for 3 x 2");
    assert!(err.to_string().contains("expected Gy x Gx = 2 x 3 = 6"), "{err}");
}

#[test]
fn presence_draws_an_all_zero_grid() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let input = PresenceInput {
        title: "Empty presence".into(),
        arena: arena(),
        cells_x: 4,
        cells_y: 4,
        cases: vec![PresenceCase { label: "zero".into(), frequencies: vec![0.0; 16] }],
    };
    let files = presence(dir.path(), "p", &input).expect("figure drawn");
    assert_svg_with_title(&files.svg, &input.title);
}

fn score_cases() -> Vec<ScoreCase> {
    CASES
        .iter()
        .enumerate()
        .map(|(k, l)| ScoreCase {
            label: l.to_string(),
            values: (0..5)
                .map(|s| {
                    (0..10)
                        .map(|t| {
                            0.9 - 0.06 * k as f64 - 0.01 * s as f64 + 0.004 * ((t * 7) % 10) as f64
                        })
                        .collect()
                })
                .collect(),
        })
        .collect()
}

#[test]
fn scores_render_boxes_and_significance_marks() {
    let (_keep, dir) = output_dir();
    let mut cases = score_cases();
    // A constant series and a NaN value are drawn, not refused.
    cases[2].values[0] = vec![0.7; 10];
    cases[3].values[1][4] = f64::NAN;
    let score_names: Vec<String> =
        ["I_D", "I_L", "I_P", "I_E", "S"].iter().map(|s| s.to_string()).collect();
    let marks = CASES[1..]
        .iter()
        .zip([0.0004, 0.004, 0.04, 0.5])
        .flat_map(|(m, p)| {
            score_names.iter().map(move |s| SignificanceMark {
                case_a: m.to_string(),
                case_b: "Control".into(),
                score: s.clone(),
                p,
            })
        })
        .collect();
    let input = ScoresInput {
        title: "Scores of the best genomes & the Control".into(),
        scores: score_names,
        cases,
        marks,
        band: None,
    };
    let files = scores(&dir, "scores", &input).expect("figure drawn");
    assert_figure(&files, &dir, "scores", &input.title, 6);
    let svg = std::fs::read_to_string(&files.svg).expect("svg");
    assert!(svg.contains("\n***\n") && svg.contains("\n*\n"), "stars in the SVG");
}

#[test]
fn scores_refuse_marks_of_unknown_cases() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let input = ScoresInput {
        title: "s".into(),
        scores: vec!["S".into()],
        cases: vec![ScoreCase { label: "Control".into(), values: vec![vec![0.5, 0.6]] }],
        marks: vec![SignificanceMark {
            case_a: "Ghost".into(),
            case_b: "Control".into(),
            score: "S".into(),
            p: 0.01,
        }],
        band: None,
    };
    let err = scores(dir.path(), "s", &input).expect_err("unknown case");
    assert!(err.to_string().contains("`Ghost`"), "{err}");
    let empty = ScoresInput { cases: vec![], marks: vec![], ..input.clone() };
    assert!(scores(dir.path(), "s", &empty).is_err());
    let band = ScoresInput {
        marks: vec![],
        band: Some(shoal::figures::ScoreBand { label: "Control".into(), ranges: vec![] }),
        ..input
    };
    let err = scores(dir.path(), "s", &band).expect_err("a band without a range per score");
    assert!(err.to_string().contains("one range per score"), "{err}");
}

fn histogram_panel(quantity: &str, unit: &str, lo: f64, hi: f64, bins: usize) -> HistogramPanel {
    let edges: Vec<f64> = (0..=bins).map(|k| lo + (hi - lo) * k as f64 / bins as f64).collect();
    let cases = CASES[..3]
        .iter()
        .enumerate()
        .map(|(c, l)| HistogramCase {
            label: l.to_string(),
            trials: (0..4)
                .map(|t| {
                    let peak = bins as f64 * (0.3 + 0.1 * c as f64) + t as f64 * 0.5;
                    let raw: Vec<f64> =
                        (0..bins).map(|b| (-((b as f64 - peak) / 3.0).powi(2)).exp()).collect();
                    let total: f64 = raw.iter().sum();
                    raw.iter().map(|v| v / total).collect()
                })
                .collect(),
        })
        .collect();
    HistogramPanel { quantity: quantity.into(), unit: unit.into(), edges, cases }
}

#[test]
fn histograms_render_one_panel_per_quantity() {
    let (_keep, dir) = output_dir();
    let mut panels = vec![
        histogram_panel("Inter-individual distance", "m", 0.0, 1.5, 30),
        histogram_panel("Linear speed", "m/s", 0.0, 0.3, 30),
        histogram_panel("Angular speed", "rad/s", -2.0 * PI, 2.0 * PI, 40),
        histogram_panel("Polarisation", "", 0.0, 1.0, 20),
        histogram_panel("Distance to the nearest wall", "m", 0.0, 0.5, 25),
    ];
    // A single trial and a NaN bin are drawn, not refused.
    panels[1].cases[0].trials.truncate(1);
    panels[3].cases[1].trials[0][5] = f64::NAN;
    let input = HistogramsInput { title: "Distributions".into(), spread: Spread::MinMax, panels };
    let files = histograms(&dir, "histograms", &input).expect("figure drawn");
    assert_figure(&files, &dir, "histograms", &input.title, 6);
    let quartiles = HistogramsInput { spread: Spread::Quartiles, ..input };
    histograms(&dir, "histograms-quartiles", &quartiles).expect("figure drawn");
}

#[test]
fn histograms_refuse_frequencies_that_do_not_match_the_bins() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let mut panel = histogram_panel("Linear speed", "m/s", 0.0, 0.3, 30);
    panel.cases[0].trials[2].pop();
    let input = HistogramsInput { title: "h".into(), spread: Spread::MinMax, panels: vec![panel] };
    let err = histograms(dir.path(), "h", &input).expect_err("29 frequencies for 30 bins");
    assert!(err.to_string().contains("trial 2 has 29 frequencies, expected 30"), "{err}");
    let mut panel = histogram_panel("Speed", "m/s", 0.0, 0.3, 3);
    panel.edges = vec![0.0, 0.2, 0.1, 0.3];
    let input = HistogramsInput { panels: vec![panel], ..input };
    assert!(histograms(dir.path(), "h", &input).is_err(), "decreasing edges");
}

#[test]
fn convergence_renders_median_and_band() {
    let (_keep, dir) = output_dir();
    let methods = CASES[1..]
        .iter()
        .enumerate()
        .map(|(m, l)| ConvergenceMethod {
            label: l.to_string(),
            runs: (0..3)
                .map(|r| {
                    (0..=50)
                        .map(|b| {
                            let e = 6000 + 1080 * b as u64;
                            let s =
                                0.8 - 0.1 * m as f64 - 0.4 * (-(b as f64) / (8.0 + r as f64)).exp();
                            (e, s)
                        })
                        .collect()
                })
                .collect(),
        })
        .collect();
    let input = ConvergenceInput { title: "Convergence of the best S".into(), methods };
    let files = convergence(&dir, "convergence", &input).expect("figure drawn");
    assert_figure(&files, &dir, "convergence", &input.title, 6);
}

#[test]
fn convergence_draws_a_single_constant_run() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let input = ConvergenceInput {
        title: "One run".into(),
        methods: vec![
            ConvergenceMethod { label: "CMA-ES".into(), runs: vec![vec![(0, 0.5), (100, 0.5)]] },
            ConvergenceMethod { label: "empty".into(), runs: vec![] },
        ],
    };
    let files = convergence(dir.path(), "c", &input).expect("figure drawn");
    assert_svg_with_title(&files.svg, "One run");
    let none = ConvergenceInput { title: "none".into(), methods: vec![] };
    assert!(convergence(dir.path(), "c", &none).is_err());
}

#[test]
fn archive_renders_six_projections_coloured_by_s() {
    let (_keep, dir) = output_dir();
    let mut elites: Vec<Elite> = (0..32)
        .map(|k| {
            let f = |m: usize| ((k * m + 3) % 17) as f64 / 16.0;
            let features = [f(5), f(7), f(11), f(13)];
            Elite { features, s: features.iter().product::<f64>().powf(0.25) }
        })
        .collect();
    elites.push(Elite { features: [f64::NAN, 0.1, 0.1, 0.1], s: 0.2 });
    let input = ArchiveInput { title: "CVT-MAP-Elites archive, run 0".into(), elites };
    let files = archive(&dir, "archive", &input).expect("figure drawn");
    assert_figure(&files, &dir, "archive", &input.title, 10);
}

#[test]
fn archive_handles_one_elite_and_refuses_none() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let one = ArchiveInput {
        title: "One elite".into(),
        elites: vec![Elite { features: [0.5; 4], s: 0.5 }],
    };
    archive(dir.path(), "a", &one).expect("figure drawn");
    let none = ArchiveInput {
        title: "None".into(),
        elites: vec![Elite { features: [0.5; 4], s: f64::NAN }],
    };
    assert!(archive(dir.path(), "a", &none).is_err());
}
