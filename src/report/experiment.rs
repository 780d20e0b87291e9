//! The calibration experiment's report: protocol, results per method, statistical tests, figures
//! and provenance (docs/model.md sections 7 to 9).

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::metrics::ScoreName;
use crate::stats::{Comparison, PValueMethod};

use super::document::{
    fixed3, p_value, seed_list, stars, synthetic_control_warning, u_statistic, Align, Block,
    Document,
};

/// Everything the experiment report shows, as plain data.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReportData {
    /// Report title.
    pub title: String,
    /// The model that made the Control when it is the embedded synthetic one (docs/model.md
    /// section 9); the report then says so first, before anything else.
    pub synthetic_control: Option<crate::data::synth::FishModelKind>,
    /// How the experiment was run.
    pub protocol: Protocol,
    /// One row per calibration method.
    pub results: Vec<MethodRow>,
    /// The generalisation gap, one row per method (empty in reports made before it existed).
    #[serde(default)]
    pub generalisation: Vec<GapRow>,
    /// Median S of the held-out Control trials against the training reference: what a fresh
    /// real group scores, the yardstick of the held-out column (`None` without held-out trials).
    #[serde(default)]
    pub heldout_control: Option<f64>,
    /// Robots among recorded fish (the `mixed` stage), when it ran.
    #[serde(default)]
    pub mixed: Option<MixedSection>,
    /// Mann-Whitney U tests between methods (and against the Control).
    pub tests: Vec<TestRow>,
    /// The correction for multiple comparisons, as a phrase.
    pub correction: String,
    /// Figures, in order.
    pub figures: Vec<ReportFigure>,
    /// Where the numbers come from.
    pub provenance: Provenance,
}

/// How the experiment was run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Protocol {
    /// The configuration profile (`paper`, `quick`...).
    pub profile: String,
    /// What the Control is (e.g. "10 trials of 5 agents, 30 min at 15 fps").
    pub control: String,
    /// The tracking data sources (paths or descriptions).
    pub data_sources: Vec<String>,
    /// The calibration methods, in report order.
    pub methods: Vec<String>,
    /// Budgets and sizes of the protocol: `(what, how many)`.
    pub budgets: Vec<(String, u64)>,
    /// Seeds of the runs.
    pub seeds: Vec<u64>,
    /// Any other setting worth stating, as `(name, value)` (agents, frames, genome domain...).
    pub settings: Vec<(String, String)>,
}

/// One calibration method's results over its runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MethodRow {
    /// Method name.
    pub method: String,
    /// Number of runs.
    pub runs: usize,
    /// Median over runs of the best S.
    pub best_s_median: f64,
    /// First quartile over runs of the best S.
    pub best_s_q1: f64,
    /// Third quartile over runs of the best S.
    pub best_s_q3: f64,
    /// Median over the fresh trials of the best genomes of each score shown
    /// ([`ScoreName::SHOWN`]); a score missing here shows as NaN.
    pub medians: Vec<(ScoreName, f64)>,
}

impl MethodRow {
    /// The stored median of `score` (from [`MethodRow::medians`]), NaN where there is none.
    pub fn score_median(&self, score: ScoreName) -> f64 {
        self.medians.iter().find(|(n, _)| *n == score).map_or(f64::NAN, |(_, v)| *v)
    }
}

/// One method's S from calibration to unseen data: medians over runs of each run's value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GapRow {
    /// Method name.
    pub method: String,
    /// S of the run's best in calibration.
    pub calibration_s: f64,
    /// Its re-evaluated S on fresh seeds at the end of calibration (`calibrate.reevaluate`).
    pub reevaluated_s: Option<f64>,
    /// Mean S over the evaluate stage's fresh seeds (against the training reference).
    pub fresh_s: f64,
    /// Mean S of the same fresh trials against the held-out Control trials (`control.holdout`).
    pub heldout_s: Option<f64>,
}

/// The mixed stage's results: robots driven by each method's best controller among recorded
/// fish.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MixedSection {
    /// Robots per recording (K), in place of fish 0 .. K-1.
    pub robots: usize,
    /// Where the recordings come from (`Control`, or source names).
    pub recordings: String,
    /// The quantities of the robots-versus-fish similarities, with units, in column order.
    pub quantities: Vec<String>,
    /// One row per method.
    pub rows: Vec<MixedRow>,
}

/// One method's controller among recorded fish.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MixedRow {
    /// Method name.
    pub method: String,
    /// The run whose best genome drove the robots.
    pub run: u64,
    /// Recordings.
    pub trials: usize,
    /// Median over the recordings of their own S against the Control reference.
    pub recording_s: f64,
    /// Median over the recordings of the mixed groups' S.
    pub mixed_s: f64,
    /// Robots-versus-fish similarity of each quantity of [`MixedSection::quantities`].
    pub similarities: Vec<f64>,
}

/// One two-sided Mann-Whitney U test (docs/model.md section 8).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TestRow {
    /// The first sample (its U is reported).
    pub a: String,
    /// The second sample.
    pub b: String,
    /// The score compared (`S`, `I_D`...).
    pub score: String,
    /// U statistic of the first sample.
    pub u: f64,
    /// Two-sided p-value.
    pub p: f64,
    /// The family the test was corrected within (one table of the report).
    pub family: String,
    /// p adjusted within its family for multiple comparisons (the stars use it).
    pub p_adjusted: f64,
    /// Rank-biserial correlation.
    pub effect_size: f64,
    /// Median of the first sample.
    pub median_a: f64,
    /// Median of the second sample.
    pub median_b: f64,
    /// How p was computed (`exact` or `normal approximation`).
    pub method: String,
}

impl TestRow {
    /// The row of a comparison from [`crate::stats::compare_groups`] on `score`, in family
    /// `score`, with `p_adjusted` equal to p until [`adjust_rows`] corrects it.
    pub fn from_comparison(score: &str, comparison: &Comparison) -> TestRow {
        let test = &comparison.test;
        TestRow {
            a: comparison.first.clone(),
            b: comparison.second.clone(),
            score: score.to_string(),
            u: test.u,
            p: test.p,
            family: score.to_string(),
            p_adjusted: test.p,
            effect_size: test.effect_size,
            median_a: test.median1,
            median_b: test.median2,
            method: match test.method {
                PValueMethod::Exact => "exact",
                PValueMethod::Asymptotic => "normal approximation",
                PValueMethod::Auto => "auto",
            }
            .to_string(),
        }
    }
}

/// Sets `p_adjusted` of every row, correcting each family on its own.
pub fn adjust_rows(rows: &mut [TestRow], correction: crate::stats::Correction) {
    let p: Vec<f64> = rows.iter().map(|t| t.p).collect();
    let families: Vec<&str> = rows.iter().map(|t| t.family.as_str()).collect();
    let adjusted = crate::stats::adjust_by_family(&p, &families, correction);
    for (t, a) in rows.iter_mut().zip(adjusted) {
        t.p_adjusted = a;
    }
}

/// A figure of a report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReportFigure {
    /// Caption.
    pub caption: String,
    /// The PNG, relative to the report's folder.
    pub path: PathBuf,
}

/// Where the numbers come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// Content hash of the configuration.
    pub config_hash: String,
    /// Version of shoal that produced the results.
    pub shoal_version: String,
    /// When the report was made.
    pub date: String,
    /// Wall time of each stage: `(stage, seconds)`.
    pub stage_times: Vec<(String, f64)>,
}

/// The tests table, shared by both reports.
pub(crate) fn tests_table(tests: &[TestRow]) -> Block {
    let columns = vec![
        ("A".to_string(), Align::Left),
        ("B".to_string(), Align::Left),
        ("Score".to_string(), Align::Left),
        ("Median A".to_string(), Align::Right),
        ("Median B".to_string(), Align::Right),
        ("U".to_string(), Align::Right),
        ("p".to_string(), Align::Right),
        ("p adjusted".to_string(), Align::Right),
        ("".to_string(), Align::Left),
        ("Effect size (rank-biserial)".to_string(), Align::Right),
        ("p from".to_string(), Align::Left),
    ];
    let rows = tests
        .iter()
        .map(|t| {
            vec![
                t.a.clone(),
                t.b.clone(),
                t.score.clone(),
                fixed3(t.median_a),
                fixed3(t.median_b),
                u_statistic(t.u),
                p_value(t.p),
                p_value(t.p_adjusted),
                stars(t.p_adjusted),
                fixed3(t.effect_size),
                t.method.clone(),
            ]
        })
        .collect();
    Block::Table { columns, rows }
}

/// What the tests table shows, shared by both reports; `correction` as
/// [`crate::stats::Correction::describe`] says it, `family` what one family is.
pub(crate) fn tests_note(correction: &str, family: &str) -> Block {
    Block::Paragraph(format!(
        "Two-sided Mann-Whitney U tests with tie and continuity corrections (exact p for small \
         samples without ties, else the normal approximation). U is that of the first sample (A); \
         the effect size, the rank-biserial correlation 2U / (n_A n_B) - 1, is positive when A \
         tends to be larger. p adjusted: {correction}, within each family of tests ({family}); \
         the stars use it: * p < 0.05, ** p < 0.01, *** p < 0.001."
    ))
}

/// The numbered figure blocks of a report.
pub(crate) fn figure_blocks(figures: &[ReportFigure]) -> Vec<Block> {
    figures
        .iter()
        .enumerate()
        .map(|(k, f)| Block::Figure {
            number: k + 1,
            caption: f.caption.clone(),
            path: f.path.clone(),
        })
        .collect()
}

fn heading(text: &str) -> Block {
    Block::Heading { level: 2, text: text.into() }
}

fn key_value_table(rows: Vec<(String, String)>) -> Block {
    Block::Table {
        columns: vec![("Setting".into(), Align::Left), ("Value".into(), Align::Left)],
        rows: rows.into_iter().map(|(k, v)| vec![k, v]).collect(),
    }
}

/// The experiment report as blocks.
pub(crate) fn document(data: &ReportData) -> Document {
    let mut blocks = Vec::new();
    if let Some(kind) = data.synthetic_control {
        blocks.push(Block::Warning(synthetic_control_warning(kind)));
    }

    results_blocks(data, &mut blocks);
    if let Some(mixed) = &data.mixed {
        mixed_blocks(mixed, &mut blocks);
    }

    if !data.figures.is_empty() {
        blocks.push(heading("Figures"));
        blocks.extend(figure_blocks(&data.figures));
    }

    let protocol = &data.protocol;
    blocks.push(heading("Protocol"));
    let budgets = protocol
        .budgets
        .iter()
        .map(|(what, count)| format!("{what}: {count}"))
        .collect::<Vec<_>>()
        .join("; ");
    let mut rows = vec![
        ("Profile".to_string(), protocol.profile.clone()),
        ("Control".to_string(), protocol.control.clone()),
        ("Data sources".to_string(), protocol.data_sources.join("; ")),
        ("Methods".to_string(), protocol.methods.join(", ")),
        ("Budget per run".to_string(), budgets),
        ("Run seeds".to_string(), seed_list(&protocol.seeds)),
    ];
    rows.extend(protocol.settings.iter().cloned());
    blocks.push(key_value_table(rows));

    blocks.push(heading("Appendix: statistical tests"));
    if data.tests.is_empty() {
        blocks.push(Block::Paragraph("No test was run.".into()));
    } else {
        blocks.push(tests_note(&data.correction, "one family per table: per score"));
        blocks.push(tests_table(&data.tests));
    }

    let provenance = &data.provenance;
    blocks.push(heading("Provenance"));
    blocks.push(key_value_table(vec![
        ("Configuration hash".into(), provenance.config_hash.clone()),
        ("shoal version".into(), provenance.shoal_version.clone()),
        ("Date".into(), provenance.date.clone()),
    ]));
    if !provenance.stage_times.is_empty() {
        blocks.push(Block::Table {
            columns: vec![("Stage".into(), Align::Left), ("Wall time (s)".into(), Align::Right)],
            rows: provenance
                .stage_times
                .iter()
                .map(|(stage, seconds)| vec![stage.clone(), format!("{seconds:.1}")])
                .collect(),
        });
    }
    Document { title: data.title.clone(), blocks }
}

/// What the report leads with: the best-S comparison, the generalisation gap and the held-out
/// scores.
fn results_blocks(data: &ReportData, blocks: &mut Vec<Block>) {
    blocks.push(heading("Results"));
    blocks.push(Block::Paragraph(
        "Best S: median (first to third quartile) over runs of each run's best \
         biomimetism score during calibration. Score columns: medians over the fresh trials on \
         which each run's best genome was re-simulated (seeds the calibration never saw)."
            .into(),
    ));
    let right = |name: &str| (name.to_string(), Align::Right);
    let mut columns = vec![("Method".into(), Align::Left), right("Runs"), right("Best S")];
    columns.extend(ScoreName::SHOWN.iter().map(|n| right(n.name())));
    blocks.push(Block::Table {
        columns,
        rows: data
            .results
            .iter()
            .map(|r| {
                let mut row = vec![
                    r.method.clone(),
                    r.runs.to_string(),
                    format!(
                        "{} ({}–{})",
                        fixed3(r.best_s_median),
                        fixed3(r.best_s_q1),
                        fixed3(r.best_s_q3)
                    ),
                ];
                row.extend(ScoreName::SHOWN.iter().map(|&n| fixed3(r.score_median(n))));
                row
            })
            .collect(),
    });

    let best_tests: Vec<TestRow> =
        data.tests.iter().filter(|t| t.family == "best_s").cloned().collect();
    if !best_tests.is_empty() {
        blocks.push(Block::Paragraph(format!(
            "Best S between methods (Mann-Whitney U on the runs' best S; p adjusted: {}):",
            data.correction
        )));
        blocks.push(tests_table(&best_tests));
    }

    if !data.generalisation.is_empty() {
        blocks.push(heading("Generalisation gap"));
        let heldout = data.generalisation.iter().any(|g| g.heldout_s.is_some());
        let reevaluated = data.generalisation.iter().any(|g| g.reevaluated_s.is_some());
        blocks.push(Block::Paragraph(
            "Medians over runs. Calibration: the S of each run's best as the optimiser saw it (the \
             luckiest of many noisy draws: optimistic). Re-evaluated: its mean S on fresh seeds at \
             the end of calibration, which chose it. Fresh seeds: its mean S on the evaluate \
             stage's seeds, scored as in calibration. Held-out: the same fresh trials against the \
             Control trials that calibration never saw. Gap: calibration minus fresh seeds."
                .into(),
        ));
        let right = |name: &str| (name.to_string(), Align::Right);
        let mut columns = vec![("Method".to_string(), Align::Left), right("Calibration S")];
        if reevaluated {
            columns.push(right("Re-evaluated S"));
        }
        columns.push(right("Fresh-seed S"));
        if heldout {
            columns.push(right("Held-out S"));
        }
        columns.push(right("Gap"));
        let opt = |v: Option<f64>| v.map_or("–".to_string(), fixed3);
        let rows = data
            .generalisation
            .iter()
            .map(|g| {
                let mut row = vec![g.method.clone(), fixed3(g.calibration_s)];
                if reevaluated {
                    row.push(opt(g.reevaluated_s));
                }
                row.push(fixed3(g.fresh_s));
                if heldout {
                    row.push(opt(g.heldout_s));
                }
                row.push(fixed3(g.calibration_s - g.fresh_s));
                row
            })
            .collect();
        blocks.push(Block::Table { columns, rows });
        if heldout {
            blocks.push(heading("Held-out Control trials"));
            let mut text = "Train: the fresh trials against the reference of the training Control \
                            trials (the one calibration fitted); held-out: against the reference \
                            of the held-out trials."
                .to_string();
            if let Some(c) = data.heldout_control {
                text.push_str(&format!(
                    " Yardstick: the held-out Control trials themselves score a median S of {} \
                     against the training reference.",
                    fixed3(c)
                ));
            }
            blocks.push(Block::Paragraph(text));
            blocks.push(Block::Table {
                columns: vec![
                    ("Method".into(), Align::Left),
                    right("Train S"),
                    right("Held-out S"),
                    right("Train - held-out"),
                ],
                rows: data
                    .generalisation
                    .iter()
                    .map(|g| {
                        vec![
                            g.method.clone(),
                            fixed3(g.fresh_s),
                            opt(g.heldout_s),
                            opt(g.heldout_s.map(|h| g.fresh_s - h)),
                        ]
                    })
                    .collect(),
            });
        }
    }
}

/// The section of the mixed stage: per method, the mixed groups' S next to the recordings' and
/// the robots' distributions against the fish's.
fn mixed_blocks(mixed: &MixedSection, blocks: &mut Vec<Block>) {
    blocks.push(heading("Robots among recorded fish"));
    blocks.push(Block::Paragraph(format!(
        "{} robot(s) driven by each method's best controller (the run with the highest median S \
         on fresh seeds) replace {} of each recording ({}), starting where they were at the \
         first frame; the other fish are replayed as recorded (an open loop: a \
         recording cannot react). S: medians over the recordings, against the Control reference; \
         a robot that blends in leaves the mixed group's S near the recording's own. Robots vs \
         fish: Hellinger similarity I = 1 - H of the robots' distribution and the recorded \
         fish's, over every recording (for a robot, the distance to the nearest recorded fish). \
         The figures end with the robots' tracks over the fish's.",
        mixed.robots,
        if mixed.robots == 1 {
            "fish 0".to_string()
        } else {
            format!("fish 0 .. {}", mixed.robots.saturating_sub(1))
        },
        mixed.recordings
    )));
    let right = |name: &str| (name.to_string(), Align::Right);
    let mut columns = vec![
        ("Method".to_string(), Align::Left),
        right("Run"),
        right("Recordings"),
        right("S recorded"),
        right("S mixed"),
    ];
    columns.extend(mixed.quantities.iter().map(|q| right(&format!("I robots vs fish: {q}"))));
    let rows = mixed
        .rows
        .iter()
        .map(|r| {
            let mut row = vec![
                r.method.clone(),
                r.run.to_string(),
                r.trials.to_string(),
                fixed3(r.recording_s),
                fixed3(r.mixed_s),
            ];
            row.extend(r.similarities.iter().map(|v| fixed3(*v)));
            row
        })
        .collect();
    blocks.push(Block::Table { columns, rows });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::{compare_groups, Alternative};

    #[test]
    fn a_test_row_carries_the_comparison() {
        let groups =
            [("cvt".to_string(), vec![4.0, 5.0, 6.0]), ("cma".to_string(), vec![1.0, 2.0, 3.0])];
        let comparisons =
            compare_groups(&groups, Alternative::TwoSided, PValueMethod::Auto).expect("test");
        let row = TestRow::from_comparison("S", &comparisons[0]);
        assert_eq!((row.a.as_str(), row.b.as_str(), row.score.as_str()), ("cvt", "cma", "S"));
        assert_eq!((row.u, row.effect_size, row.median_a, row.median_b), (9.0, 1.0, 5.0, 2.0));
        assert_eq!(row.method, "exact");
        assert_eq!(row.p, comparisons[0].test.p);
    }
}
