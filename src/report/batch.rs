//! The batch report: new experimental trials scored against the Control reference (docs/model.md
//! section 4), per trial and per group, with tests between groups and a box-plot figure.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::document::{fixed3, Align, Block, Document, SYNTHETIC_CONTROL_WARNING};
use super::experiment::{figure_blocks, tests_note, tests_table, ReportFigure, TestRow};
use crate::figures::{self, FigureFiles, ScoreCase, ScoresInput, SignificanceMark};
use crate::metrics::{ScoreName, Scores};
use crate::numeric::median;
use crate::Result;

/// Everything the batch report shows, as plain data.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BatchReportData {
    /// Report title.
    pub title: String,
    /// What the trials were scored against (the Control reference and its source).
    pub reference: String,
    /// Whether that Control is the embedded synthetic one (said first when it is).
    pub synthetic_control: bool,
    /// One row per scored trial.
    pub trials: Vec<TrialRow>,
    /// The Control trials, each scored against the mean of the others (leave-one-out): the
    /// yardstick group, tested against every other group.
    #[serde(default)]
    pub control: Vec<TrialRow>,
    /// Fish per Control trial, against which each trial's count is checked.
    #[serde(default)]
    pub control_agents: Option<usize>,
    /// Trials that cannot be scored, with why (e.g. fewer than 2 fish: no distance, no
    /// polarisation).
    #[serde(default)]
    pub refused: Vec<(String, String)>,
    /// Mann-Whitney U tests between groups.
    pub tests: Vec<TestRow>,
    /// The correction for multiple comparisons, as a phrase.
    pub correction: String,
    /// Figures, in order.
    pub figures: Vec<ReportFigure>,
}

/// The scores of one trial against the reference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialRow {
    /// Trial name.
    pub name: String,
    /// Its experimental group, if any.
    pub group: Option<String>,
    /// Its scores against the Control reference.
    #[serde(flatten)]
    pub scores: Scores,
    /// Fish in the trial.
    #[serde(default)]
    pub agents: usize,
    /// Frames scored (after cleaning and resampling).
    #[serde(default)]
    pub frames: usize,
    /// Frame rate of the frames scored.
    #[serde(default)]
    pub fps: f64,
    /// What is unlike the Control about the trial (its fish count), if anything.
    #[serde(default)]
    pub flag: Option<String>,
    /// Left out of the group summaries, the tests and the figure (a flagged trial, unless
    /// `--allow-group-size`).
    #[serde(default)]
    pub excluded: bool,
}

/// The group shown for trials without one.
pub const UNGROUPED: &str = "(no group)";

/// The group of the Control trials scored leave-one-out.
pub const CONTROL_GROUP: &str = "Control (leave-one-out)";

impl TrialRow {
    /// The row of a trial scored `scores`, neither flagged nor excluded.
    pub fn scored(
        name: String,
        group: Option<String>,
        scores: Scores,
        agents: usize,
        frames: usize,
        fps: f64,
    ) -> TrialRow {
        TrialRow { name, group, scores, agents, frames, fps, flag: None, excluded: false }
    }

    /// The trial's group, or [`UNGROUPED`].
    pub fn group_label(&self) -> &str {
        self.group.as_deref().unwrap_or(UNGROUPED)
    }

    /// Duration in seconds (frames / fps; NaN without a frame rate).
    pub fn duration_s(&self) -> f64 {
        if self.fps > 0.0 {
            self.frames as f64 / self.fps
        } else {
            f64::NAN
        }
    }
}

/// The groups of `trials` in order of first appearance, each with its trials that are not
/// excluded.
pub fn groups(trials: &[TrialRow]) -> Vec<(&str, Vec<&TrialRow>)> {
    let mut out: Vec<(&str, Vec<&TrialRow>)> = Vec::new();
    for trial in trials.iter().filter(|t| !t.excluded) {
        match out.iter_mut().find(|(g, _)| *g == trial.group_label()) {
            Some((_, members)) => members.push(trial),
            None => out.push((trial.group_label(), vec![trial])),
        }
    }
    out
}

/// The tests of the batch report: every score between every pair of groups of `control` and
/// `trials` (the Control first; excluded trials left out), p adjusted per score with
/// `settings.correction`. None with fewer than two groups.
pub fn tests(
    control: &[TrialRow],
    trials: &[TrialRow],
    settings: &crate::config::StatsSettings,
) -> Result<Vec<TestRow>> {
    let everyone: Vec<TrialRow> = control.iter().chain(trials).cloned().collect();
    let tested: Vec<(String, Vec<Scores>)> = groups(&everyone)
        .into_iter()
        .map(|(g, members)| (g.to_string(), members.iter().map(|r| r.scores).collect()))
        .collect();
    let mut rows = Vec::new();
    if tested.len() >= 2 {
        for (name, cmp) in
            crate::stats::compare_groups_by_score(&tested, settings.alternative, settings.method)?
        {
            rows.push(TestRow::from_comparison(name.name(), &cmp));
        }
    }
    super::experiment::adjust_rows(&mut rows, settings.correction);
    Ok(rows)
}

/// Writes the batch report into `out_dir`: the scores figure (`figures/batch_scores`, added to
/// `data.figures`), `batch_report.md`, `batch_report.html` and `scores.csv` (one row per trial
/// with its group, fish, frames, frame rate, duration, flag and whether it was tested). Returns
/// the Markdown and HTML paths.
pub fn write(out_dir: &Path, data: &mut BatchReportData) -> Result<(PathBuf, PathBuf)> {
    use crate::table::ColumnData;
    let figure = batch_scores_figure(&out_dir.join("figures"), "batch_scores", data)?;
    data.figures.push(ReportFigure {
        caption: "Scores of the trials against the Control, by group.".into(),
        path: figure.png.strip_prefix(out_dir).map(Path::to_path_buf).unwrap_or(figure.png.clone()),
    });
    let md = out_dir.join("batch_report.md");
    crate::atomic::write_atomic(&md, super::render_batch_markdown(data).as_bytes())?;
    let html = out_dir.join("batch_report.html");
    crate::atomic::write_atomic(&html, super::render_batch_html(data, out_dir)?.as_bytes())?;
    let t = &data.trials;
    let names: Vec<String> = t.iter().map(|t| t.name.clone()).collect();
    let scores: Vec<Scores> = t.iter().map(|t| t.scores).collect();
    let table = crate::table::scores_table(&names, &scores)
        .with(
            "group",
            ColumnData::Str(t.iter().map(|t| t.group.clone().unwrap_or_default()).collect()),
        )
        .with("fish", ColumnData::U64(t.iter().map(|t| t.agents as u64).collect()))
        .with("frames", ColumnData::U64(t.iter().map(|t| t.frames as u64).collect()))
        .with("fps", ColumnData::F64(t.iter().map(|t| t.fps).collect()))
        .with("duration_s", ColumnData::F64(t.iter().map(|t| t.duration_s()).collect()))
        .with(
            "flag",
            ColumnData::Str(t.iter().map(|t| t.flag.clone().unwrap_or_default()).collect()),
        )
        .with("tested", ColumnData::Str(t.iter().map(|t| (!t.excluded).to_string()).collect()));
    table.write_csv(&out_dir.join("scores.csv"))?;
    Ok((md, html))
}

/// The finite values of `values`: a group's median skips the trials a score is NaN or infinite
/// for.
fn finite(values: impl IntoIterator<Item = f64>) -> Vec<f64> {
    values.into_iter().filter(|v| v.is_finite()).collect()
}

/// Box plots of every score by group (the `scores` figure, one case per group), with the tests
/// of `data` between groups as significance marks, to `dir/stem.png` and `dir/stem.svg`. Tests on
/// a score or group the figure does not show are left out.
pub fn batch_scores_figure(dir: &Path, stem: &str, data: &BatchReportData) -> Result<FigureFiles> {
    let all: Vec<TrialRow> = data.control.iter().chain(&data.trials).cloned().collect();
    let groups = groups(&all);
    let cases = groups
        .iter()
        .map(|(label, members)| ScoreCase {
            label: label.to_string(),
            values: ScoreName::ALL
                .iter()
                .map(|&name| members.iter().map(|t| t.scores.get(name)).collect())
                .collect(),
        })
        .collect();
    let shown = |group: &str| groups.iter().any(|(g, _)| *g == group);
    let marks = data
        .tests
        .iter()
        .filter(|t| t.score.parse::<ScoreName>().is_ok() && shown(&t.a) && shown(&t.b))
        .map(|t| SignificanceMark {
            case_a: t.a.clone(),
            case_b: t.b.clone(),
            score: t.score.clone(),
            p: t.p_adjusted,
        })
        .collect();
    let band = (!data.control.is_empty()).then(|| figures::ScoreBand {
        label: "range of the Control trials (leave-one-out)".into(),
        ranges: ScoreName::ALL
            .iter()
            .map(|&name| {
                let v: Vec<f64> = data.control.iter().map(|t| t.scores.get(name)).collect();
                figures::summary_of_finite(&v).map_or((f64::NAN, f64::NAN), |s| (s.min, s.max))
            })
            .collect(),
    });
    let input = ScoresInput {
        title: format!("{}: scores against the Control by group", data.title),
        scores: ScoreName::ALL.iter().map(|s| s.to_string()).collect(),
        cases,
        marks,
        band,
    };
    figures::scores(dir, stem, &input)
}

/// The batch report as blocks.
pub(crate) fn document(data: &BatchReportData) -> Document {
    let mut blocks = Vec::new();
    if data.synthetic_control {
        blocks.push(Block::Warning(SYNTHETIC_CONTROL_WARNING.into()));
    }
    blocks.push(Block::Heading { level: 2, text: "Reference".into() });
    blocks.push(Block::Paragraph(data.reference.clone()));
    if let Some(n) = data.control_agents {
        blocks.push(Block::Paragraph(format!(
            "The Control trials have {n} fish; a trial with another count is flagged below and \
             left out of the tests unless `--allow-group-size` is given. The group {CONTROL_GROUP} \
             is each Control trial scored against the mean of the others: the yardstick of what a \
             real group scores."
        )));
    }
    if !data.refused.is_empty() {
        blocks.push(Block::Heading { level: 2, text: "Refused trials".into() });
        blocks.push(Block::Table {
            columns: vec![("Trial".into(), Align::Left), ("Why".into(), Align::Left)],
            rows: data.refused.iter().map(|(t, why)| vec![t.clone(), why.clone()]).collect(),
        });
    }
    blocks.push(Block::Paragraph(
        "I_D, I_L, I_P, I_E: similarities (1 - Hellinger distance) of the inter-individual \
         distance, linear speed, polarisation and presence histograms to the Control's; S: their \
         geometric mean. I_A (angular speed) and I_W (distance to the wall) are informative and \
         take no part in S."
            .into(),
    ));

    let score_columns = || ScoreName::ALL.iter().map(|s| (s.to_string(), Align::Right));
    blocks.push(Block::Heading { level: 2, text: "Groups".into() });
    let mut columns =
        vec![("Group".to_string(), Align::Left), ("Trials".to_string(), Align::Right)];
    columns.extend(score_columns());
    blocks.push(Block::Paragraph("Medians over each group's trials.".into()));
    blocks.push(Block::Table {
        columns,
        rows: groups(&data.control.iter().chain(&data.trials).cloned().collect::<Vec<_>>())
            .into_iter()
            .map(|(group, members)| {
                let mut row = vec![group.to_string(), members.len().to_string()];
                row.extend(ScoreName::ALL.iter().map(|&name| {
                    fixed3(median(&finite(members.iter().map(|t| t.scores.get(name)))))
                }));
                row
            })
            .collect(),
    });

    blocks.push(Block::Heading { level: 2, text: "Trials".into() });
    let mut columns = vec![
        ("Trial".to_string(), Align::Left),
        ("Group".to_string(), Align::Left),
        ("Fish".to_string(), Align::Right),
        ("Frames".to_string(), Align::Right),
        ("Duration (s)".to_string(), Align::Right),
        ("fps".to_string(), Align::Right),
    ];
    columns.extend(score_columns());
    columns.push(("Flag".to_string(), Align::Left));
    blocks.push(Block::Table {
        columns,
        rows: data
            .trials
            .iter()
            .map(|t| {
                let mut row = vec![
                    t.name.clone(),
                    t.group_label().to_string(),
                    t.agents.to_string(),
                    t.frames.to_string(),
                    format!("{:.1}", t.duration_s()),
                    format!("{}", t.fps),
                ];
                row.extend(t.scores.iter().map(|(_, v)| fixed3(v)));
                row.push(match (&t.flag, t.excluded) {
                    (Some(f), true) => format!("{f}: not tested"),
                    (Some(f), false) => format!("{f}: tested (--allow-group-size)"),
                    (None, _) => String::new(),
                });
                row
            })
            .collect(),
    });

    blocks.push(Block::Heading {
        level: 2,
        text: "Tests between groups and against the Control".into(),
    });
    if data.tests.is_empty() {
        blocks.push(Block::Paragraph("No test was run.".into()));
    } else {
        blocks.push(tests_note(&data.correction, "one family per score"));
        blocks.push(tests_table(&data.tests));
    }

    if !data.figures.is_empty() {
        blocks.push(Block::Heading { level: 2, text: "Figures".into() });
        blocks.extend(figure_blocks(&data.figures));
    }
    Document { title: data.title.clone(), blocks }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::PerMetric;

    fn row(name: &str, group: Option<&str>, s: f64) -> TrialRow {
        TrialRow {
            name: name.into(),
            group: group.map(Into::into),
            scores: Scores { similarity: PerMetric::splat(s), s },
            agents: 5,
            frames: 900,
            fps: 60.0,
            flag: None,
            excluded: false,
        }
    }

    #[test]
    fn groups_keep_first_appearance_order_and_collect_ungrouped() {
        let trials = [row("t1", Some("b"), 0.1), row("t2", None, 0.2), row("t3", Some("b"), 0.3)];
        let g = groups(&trials);
        let names: Vec<(&str, usize)> = g.iter().map(|(n, m)| (*n, m.len())).collect();
        assert_eq!(names, vec![("b", 2), (UNGROUPED, 1)]);
    }

    #[test]
    fn median_skips_nan_and_averages_the_middle_pair() {
        assert_eq!(median(&finite([3.0, f64::NAN, 1.0, 2.0, 4.0])), 2.5);
        assert_eq!(median(&finite([5.0, 1.0, 3.0])), 3.0);
        assert!(median(&finite([f64::NAN])).is_nan());
    }
}
