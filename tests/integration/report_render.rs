//! Both reports render in Markdown and in self-contained HTML from small inputs: the sections
//! and tables are there, the synthetic Control is said first, figures are linked or embedded, and
//! every user string is escaped.
//!
//! Set `SHOAL_KEEP_FIGURES=<dir>` to keep the batch figure in `<dir>` for a look.

use std::path::{Path, PathBuf};

use shoal::metrics::{PerMetric, ScoreName, Scores};

use shoal::report::{
    batch_scores_figure, render_batch_html, render_batch_markdown, render_html, render_markdown,
    BatchReportData, GapRow, MethodRow, Protocol, Provenance, ReportData, ReportFigure, TestRow,
    TrialRow, CONTROL_GROUP,
};

/// A tiny valid PNG (1 x 1, white), enough to check embedding.
const PNG_1X1: [u8; 69] = [
    0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 0x00, 0x00, 0x00, 0x0d, 0x49, 0x48, 0x44, 0x52,
    0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x01, 0x08, 0x02, 0x00, 0x00, 0x00, 0x90, 0x77, 0x53,
    0xde, 0x00, 0x00, 0x00, 0x0c, 0x49, 0x44, 0x41, 0x54, 0x78, 0x9c, 0x63, 0xf8, 0xff, 0xff, 0x3f,
    0x00, 0x05, 0xfe, 0x02, 0xfe, 0x0d, 0xef, 0x46, 0xb8, 0x00, 0x00, 0x00, 0x00, 0x49, 0x45, 0x4e,
    0x44, 0xae, 0x42, 0x60, 0x82,
];

fn test_row(a: &str, b: &str, score: &str, p: f64) -> TestRow {
    TestRow {
        a: a.into(),
        b: b.into(),
        score: score.into(),
        u: 12.5,
        p,
        family: score.into(),
        p_adjusted: p,
        effect_size: 0.75,
        median_a: 0.8123,
        median_b: 0.6,
        method: "exact".into(),
    }
}

fn report(figure: PathBuf) -> ReportData {
    ReportData {
        title: "Calibration <quick> & co".into(),
        synthetic_control: Some(shoal::data::synth::FishModelKind::BurstAndCoast),
        protocol: Protocol {
            profile: "quick".into(),
            control: "10 trials of 5 agents".into(),
            data_sources: vec!["embedded synthetic Control".into()],
            methods: vec!["CVT-MAP-Elites".into(), "CMA-ES".into()],
            budgets: vec![("CVT-MAP-Elites".into(), 60000), ("CMA-ES".into(), 60000)],
            seeds: (0..10).collect(),
            settings: vec![("agents".into(), "5".into())],
        },
        results: vec![MethodRow {
            method: "CMA-ES|<b>".into(),
            runs: 10,
            best_s_median: 0.81234,
            best_s_q1: 0.8,
            best_s_q3: 0.83,
            medians: ScoreName::SHOWN.into_iter().zip([0.9, 0.85, 0.7, 0.8, 0.81]).collect(),
        }],
        generalisation: vec![GapRow {
            method: "CMA-ES".into(),
            calibration_s: 0.8,
            reevaluated_s: Some(0.75),
            fresh_s: 0.7,
            heldout_s: Some(0.6),
        }],
        heldout_control: Some(0.65),
        mixed: None,
        tests: vec![test_row("CMA-ES", "Random search", "S", 0.000_01)],
        correction: "Holm's step-down correction (family-wise error rate)".into(),
        figures: vec![ReportFigure { caption: "Scores \"best\"".into(), path: figure }],
        provenance: Provenance {
            config_hash: "ab12cd".into(),
            shoal_version: "0.1.0".into(),
            date: "2024-01-01".into(),
            stage_times: vec![("calibrate".into(), 12.34)],
        },
    }
}

fn write_png(dir: &Path, name: &str) -> PathBuf {
    std::fs::create_dir_all(dir.join("figures")).expect("figures folder");
    let relative = PathBuf::from("figures").join(name);
    std::fs::write(dir.join(&relative), PNG_1X1).expect("png written");
    relative
}

/// Whether `needle` comes before `later` in `text`, both present.
fn in_order(text: &str, needle: &str, later: &str) -> bool {
    match (text.find(needle), text.find(later)) {
        (Some(a), Some(b)) => a < b,
        _ => false,
    }
}

#[test]
fn markdown_report_has_every_section_and_says_synthetic_first() {
    let md = render_markdown(&report(PathBuf::from("figures/scores.png")));
    assert!(md.starts_with("# Calibration \\<quick\\> &amp; co\n"), "{md}");
    assert!(in_order(&md, "Synthetic Control", "## Protocol"), "warning first:\n{md}");
    assert!(md.contains("model burst-and-coast (docs/model.md section 9.2)"), "the kind:\n{md}");
    for section in [
        "## Protocol",
        "## Results",
        "## Appendix: statistical tests",
        "## Figures",
        "## Provenance",
    ] {
        assert!(md.contains(section), "missing {section}:\n{md}");
    }
    assert!(md.contains("| Run seeds | 0 .. 9 (10 seeds) |"), "{md}");
    assert!(md.contains("| CMA-ES\\|\\<b\\> | 10 | 0.812 (0.800–0.830) |"), "{md}");
    assert!(
        md.contains(
            "| CMA-ES | Random search | S | 0.812 | 0.600 | 12.5 | 1.0e-5 | 1.0e-5 | \\*\\*\\* |"
        ),
        "{md}"
    );
    assert!(md.contains("![Scores \"best\"](<figures/scores.png>)"), "{md}");
    assert!(md.contains("| calibrate | 12.3 |"), "{md}");
}

#[test]
fn markdown_report_leads_with_the_generalisation_gap_and_held_out_scores() {
    let md = render_markdown(&report(PathBuf::from("figures/scores.png")));
    assert!(in_order(&md, "## Results", "## Generalisation gap"), "{md}");
    assert!(in_order(&md, "## Generalisation gap", "## Held-out Control trials"), "{md}");
    assert!(in_order(&md, "## Held-out Control trials", "## Protocol"), "{md}");
    assert!(in_order(&md, "## Protocol", "## Appendix: statistical tests"), "{md}");
    // Calibration, re-evaluated, fresh seeds, held-out, gap = 0.8 - 0.7.
    assert!(md.contains("| CMA-ES | 0.800 | 0.750 | 0.700 | 0.600 | 0.100 |"), "{md}");
    // Train, held-out, their difference; and the Control's own held-out yardstick.
    assert!(md.contains("| CMA-ES | 0.700 | 0.600 | 0.100 |"), "{md}");
    assert!(md.contains("median S of 0.650"), "{md}");
    assert!(md.contains("Holm's step-down correction"), "{md}");
}

#[test]
fn markdown_report_without_synthetic_control_has_no_warning() {
    let mut data = report(PathBuf::from("f.png"));
    data.synthetic_control = None;
    data.tests.clear();
    let md = render_markdown(&data);
    assert!(!md.contains("Synthetic"), "{md}");
    assert!(md.contains("No test was run."), "{md}");
}

#[test]
fn html_report_is_self_contained_and_escaped() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let figure = write_png(dir.path(), "scores.png");
    let html = render_html(&report(figure), dir.path()).expect("report rendered");
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert!(html.contains("<style>"), "inline CSS");
    assert!(html.contains("<title>Calibration &lt;quick&gt; &amp; co</title>"), "title escaped");
    assert!(in_order(&html, "class=\"warning\"", "<h2>Protocol</h2>"), "warning first");
    assert!(html.contains("<td>CMA-ES|&lt;b&gt;</td>"), "cell escaped");
    assert!(!html.contains("<b>"), "no raw user markup");
    assert!(html.contains("src=\"data:image/png;base64,iVBORw0KGgo"), "figure embedded");
    assert!(html.contains("alt=\"Scores &quot;best&quot;\""), "caption escaped in attribute");
    assert_eq!(html.matches("<table>").count(), html.matches("</table>").count());
    assert!(html.trim_end().ends_with("</html>"));
}

#[test]
fn html_report_names_a_missing_figure() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let err = render_html(&report(PathBuf::from("figures/gone.png")), dir.path())
        .expect_err("figure missing");
    assert!(err.to_string().contains("gone.png"), "{err}");
}

fn trial(name: &str, group: Option<&str>, s: f64) -> TrialRow {
    TrialRow {
        name: name.into(),
        group: group.map(Into::into),
        scores: Scores {
            similarity: PerMetric::new([s + 0.05, s - 0.05, s, s + 0.01, 0.5, 0.6]),
            s,
        },
        agents: 5,
        frames: 900,
        fps: 60.0,
        flag: None,
        excluded: false,
    }
}

fn batch() -> BatchReportData {
    BatchReportData {
        title: "New trials".into(),
        reference: "Control: 10 synthetic trials <default>".into(),
        synthetic_control: true,
        trials: vec![
            trial("wild-1", Some("wild type"), 0.8),
            trial("wild-2", Some("wild type"), 0.9),
            trial("mut-1", Some("mutant & co"), 0.5),
            trial("mut-2", Some("mutant & co"), 0.6),
            trial("lone", None, 0.7),
            TrialRow {
                flag: Some("10 fish, the Control 5".into()),
                excluded: true,
                agents: 10,
                ..trial("big", Some("wild type"), 0.4)
            },
        ],
        control: vec![
            trial("c-1", Some(CONTROL_GROUP), 0.85),
            trial("c-2", Some(CONTROL_GROUP), 0.95),
        ],
        control_agents: Some(5),
        refused: vec![("solo".into(), "1 fish: no distance or polarisation".into())],
        tests: vec![test_row("wild type", "mutant & co", "S", 0.02)],
        correction: "Holm's step-down correction (family-wise error rate)".into(),
        figures: vec![],
    }
}

#[test]
fn batch_markdown_has_groups_trials_and_tests() {
    let md = render_batch_markdown(&batch());
    assert!(in_order(&md, "Synthetic Control", "## Reference"), "{md}");
    for section in
        ["## Reference", "## Refused trials", "## Groups", "## Trials", "## Tests between groups"]
    {
        assert!(md.contains(section), "missing {section}:\n{md}");
    }
    assert!(md.contains("Control: 10 synthetic trials \\<default\\>"), "{md}");
    // Medians per group: S of wild type is the median of 0.8 and 0.9.
    assert!(
        md.contains("| wild type | 2 | 0.900 | 0.800 | 0.850 | 0.860 | 0.500 | 0.600 | 0.850 |"),
        "{md}"
    );
    assert!(md.contains("| lone | (no group) | 5 | 900 | 15.0 | 60 |"), "{md}");
    assert!(md.contains("| solo | 1 fish: no distance or polarisation |"), "{md}");
    assert!(md.contains("10 fish, the Control 5: not tested |"), "{md}");
    assert!(md.contains("| Control (leave-one-out) | 2 |"), "{md}");
    assert!(md.contains("The Control trials have 5 fish"), "{md}");
    assert!(md.contains("| wild type | mutant &amp; co | S |"), "{md}");
    assert!(!md.contains("## Figures"), "no figure section without figures");
}

#[test]
fn batch_html_embeds_the_group_box_plots() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let mut data = batch();
    let files = batch_scores_figure(&dir.path().join("figures"), "batch-scores", &data)
        .expect("figure drawn");
    if let Some(keep) = std::env::var_os("SHOAL_KEEP_FIGURES") {
        std::fs::copy(&files.png, Path::new(&keep).join("batch-scores.png")).expect("copied");
    }
    assert!(files.png.is_file() && files.svg.is_file());
    let svg = std::fs::read_to_string(&files.svg).expect("svg");
    assert!(svg.contains("mutant &amp; co") && svg.contains("(no group)"), "groups in legend");
    assert!(svg.contains("\n*\n"), "the test's mark is drawn");
    assert!(svg.contains("grey band: range of the Control trials"), "the Control's range");
    data.figures.push(ReportFigure {
        caption: "Scores by group".into(),
        path: PathBuf::from("figures/batch-scores.png"),
    });
    let html = render_batch_html(&data, dir.path()).expect("report rendered");
    assert!(html.contains("<td>mutant &amp; co</td>"), "group escaped");
    assert!(html.contains("data:image/png;base64,"), "figure embedded");
    assert!(html.contains("<h2>Tests between groups and against the Control</h2>"));
}

#[test]
fn the_mixed_section_comes_after_the_results_with_one_row_per_method() {
    let mut data = report(PathBuf::from("figures/scores.png"));
    let md = render_markdown(&data);
    assert!(!md.contains("Robots among recorded fish"), "no section without the stage:\n{md}");
    data.mixed = Some(shoal::report::MixedSection {
        robots: 1,
        recordings: "Control".into(),
        quantities: vec!["linear speed (m/s)".into(), "angular speed (rad/s)".into()],
        rows: vec![shoal::report::MixedRow {
            method: "CMA-ES".into(),
            run: 3,
            trials: 10,
            recording_s: 0.8125,
            mixed_s: 0.7,
            similarities: vec![0.91, 0.5],
        }],
    });
    let md = render_markdown(&data);
    assert!(in_order(&md, "## Held-out Control trials", "## Robots among recorded fish"), "{md}");
    assert!(in_order(&md, "## Robots among recorded fish", "## Figures"), "{md}");
    assert!(md.contains("1 robot(s) driven by each method's best controller"), "{md}");
    assert!(md.contains("I robots vs fish: linear speed (m/s)"), "{md}");
    assert!(md.contains("| CMA-ES | 3 | 10 | 0.812 | 0.700 | 0.910 | 0.500 |"), "{md}");
}
