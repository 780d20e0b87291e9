//! The mixed-group report of `shoal mixed --out DIR`: the scores of each mixed group next to its
//! recording's, the robots' distributions beside the fish's (one table, one figure), the tables
//! as CSV and Parquet and the mixed trajectories as canonical CSV.

use std::path::{Path, PathBuf};

use super::document::{fixed3, Align, Block, Document, SYNTHETIC_CONTROL_WARNING};
use crate::atomic::write_atomic_with;
use crate::error::{Error, Result};
use crate::figures::{self, FigureFiles, HistogramCase, HistogramPanel, HistogramsInput, Spread};
use crate::metrics::ScoreName;
use crate::sim::mixed::{Comparison, MixedGroup};
use crate::table::{ColumnData, Table};

/// Stem of the distributions figure.
pub const FIGURE: &str = "mixed_distributions";
/// Stem of the tracks figure.
pub const TRACKS_FIGURE: &str = "mixed_tracks";
/// Seconds of each group the tracks figure shows.
pub const TRACK_SECONDS: f64 = 60.0;
/// Stem of the scores table.
pub const SCORES_TABLE: &str = "mixed_scores";
/// Stem of the robots-versus-fish table.
pub const DISTRIBUTIONS_TABLE: &str = "robots_vs_fish";

/// What the report says about how the comparison was made.
#[derive(Debug, Clone, PartialEq)]
pub struct Context {
    /// The genome file.
    pub genome: String,
    /// Robots per group (K).
    pub robots: usize,
    /// Names of the control trials of the reference.
    pub control: Vec<String>,
    /// Whether the Control is synthetic.
    pub synthetic: bool,
}

/// The scores table as the command prints it: per trial, the recording's row and the mixed
/// group's.
pub fn scores_text(c: &Comparison) -> String {
    let mut out = format!("{:<28} {:<10}", "trial", "group");
    for name in ScoreName::ALL {
        out.push_str(&format!(" {:>6}", name.name()));
    }
    out.push('\n');
    for (trial, own, mixed) in &c.scores {
        for (group, s) in [("recording", own), ("mixed", mixed)] {
            out.push_str(&format!("{trial:<28} {group:<10}"));
            for (_, v) in s.iter() {
                out.push_str(&format!(" {v:>6.3}"));
            }
            out.push('\n');
        }
    }
    out
}

/// The robots-versus-fish table as the command prints it.
pub fn distributions_text(c: &Comparison) -> String {
    let mut out = format!(
        "{:<30} {:>10} {:>12} {:>12} {:>10} {:>10}\n",
        "robots vs fish", "similarity", "median fish", "median robot", "n fish", "n robot"
    );
    for d in &c.distributions {
        out.push_str(&format!(
            "{:<30} {:>10.3} {:>12.4} {:>12.4} {:>10} {:>10}\n",
            format!("{} ({})", d.quantity, d.unit),
            d.similarity,
            d.fish.median_bin_centre(),
            d.robots.median_bin_centre(),
            d.fish.total(),
            d.robots.total()
        ));
    }
    out
}

/// The distributions figure: one panel per quantity, the fish's and the robots' frequencies
/// (mean over trials, band min to max), in the style of the paper's histograms figure.
pub fn distributions_figure(dir: &Path, c: &Comparison) -> Result<FigureFiles> {
    let panels = c
        .distributions
        .iter()
        .zip(&c.per_trial)
        .map(|(d, trials)| HistogramPanel {
            quantity: format!("{} (I = {:.3})", capitalised(d.quantity), d.similarity),
            unit: d.unit.into(),
            edges: d.bins.edges(),
            cases: vec![
                HistogramCase {
                    label: "Fish".into(),
                    trials: trials.iter().map(|(f, _)| f.clone()).collect(),
                },
                HistogramCase {
                    label: "Robots".into(),
                    trials: trials.iter().map(|(_, r)| r.clone()).collect(),
                },
            ],
        })
        .collect();
    figures::histograms(
        dir,
        FIGURE,
        &HistogramsInput {
            title: "Robots among recorded fish: their distributions beside the fish's".into(),
            spread: Spread::MinMax,
            panels,
        },
    )
}

/// The tracks figure: per group (at most six, in order, each captioned `label(k)`), the robots'
/// tracks over the fish's for the first [`TRACK_SECONDS`] (or the whole trial when shorter).
pub fn tracks_figure(
    dir: &Path,
    stem: &str,
    groups: &[MixedGroup],
    label: impl Fn(usize) -> String,
) -> Result<FigureFiles> {
    let arena = groups
        .first()
        .map(|g| g.trial.arena)
        .ok_or_else(|| Error::Other("figure `mixed tracks`: no mixed group to draw".into()))?;
    let cases = groups
        .iter()
        .take(6)
        .enumerate()
        .map(|(k, g)| {
            let t = &g.trial;
            let frames = ((TRACK_SECONDS * t.fps).round() as usize).clamp(1, t.n_frames());
            let track = |i: usize| -> (Vec<f64>, Vec<f64>) {
                (0..frames).map(|f| (t.x[f * t.n_agents + i], t.y[f * t.n_agents + i])).unzip()
            };
            figures::MixedTracksCase {
                label: label(k),
                fish: (0..t.n_agents).filter(|i| !g.robots.contains(i)).map(track).collect(),
                robots: g.robots.iter().map(|&i| track(i)).collect(),
            }
        })
        .collect();
    let seconds = groups
        .iter()
        .map(|g| (g.trial.n_frames() as f64 / g.trial.fps).min(TRACK_SECONDS))
        .fold(0.0, f64::max);
    figures::mixed_tracks(
        dir,
        stem,
        &figures::MixedTracksInput {
            title: format!("Robot tracks over the recorded fish's, first {seconds:.0} s"),
            arena,
            cases,
        },
    )
}

fn capitalised(text: &str) -> String {
    let mut chars = text.chars();
    match chars.next() {
        Some(first) => first.to_uppercase().chain(chars).collect(),
        None => String::new(),
    }
}

/// The scores table: per trial, the recording's row and the mixed group's.
pub fn scores_table(c: &Comparison) -> Table {
    let mut trials = Vec::new();
    let mut groups = Vec::new();
    let mut scores = Vec::new();
    for (trial, own, mixed) in &c.scores {
        for (group, s) in [("recording", own), ("mixed", mixed)] {
            trials.push(trial.clone());
            groups.push(group.to_string());
            scores.push(*s);
        }
    }
    Table::new()
        .with("trial", ColumnData::Str(trials))
        .with("group", ColumnData::Str(groups))
        .with_scores(&scores)
}

/// The robots-versus-fish table: one row per quantity.
pub fn distributions_table(c: &Comparison) -> Table {
    let d = &c.distributions;
    Table::new()
        .with("quantity", ColumnData::Str(d.iter().map(|d| d.quantity.to_string()).collect()))
        .with("unit", ColumnData::Str(d.iter().map(|d| d.unit.to_string()).collect()))
        .with("similarity", ColumnData::F64(d.iter().map(|d| d.similarity).collect()))
        .with(
            "median_fish",
            ColumnData::F64(d.iter().map(|d| d.fish.median_bin_centre()).collect()),
        )
        .with(
            "median_robots",
            ColumnData::F64(d.iter().map(|d| d.robots.median_bin_centre()).collect()),
        )
        .with("samples_fish", ColumnData::U64(d.iter().map(|d| d.fish.total()).collect()))
        .with("samples_robots", ColumnData::U64(d.iter().map(|d| d.robots.total()).collect()))
}

/// The report's blocks: the scores table, the robots-versus-fish table, the distributions
/// figure at `figure` and the tracks figure at `tracks` (paths relative to the report).
pub(crate) fn blocks(
    c: &Comparison,
    context: &Context,
    figure: &Path,
    tracks: Option<&Path>,
) -> Vec<Block> {
    let mut blocks = Vec::new();
    if context.synthetic {
        blocks.push(Block::Warning(SYNTHETIC_CONTROL_WARNING.into()));
    }
    blocks.push(Block::Paragraph(format!(
        "{} robot(s) driven by the controller of {} replace fish 0 .. {} of each recording, \
         starting where those fish were at the first frame; the other fish are replayed as \
         recorded (an open loop). Scores are against the Control of {} trial(s): {}.",
        context.robots,
        context.genome,
        context.robots - 1,
        context.control.len(),
        context.control.join(", ")
    )));
    let right = |name: &str| (name.to_string(), Align::Right);
    let mut columns = vec![("trial".to_string(), Align::Left), ("group".to_string(), Align::Left)];
    columns.extend(ScoreName::ALL.iter().map(|n| right(n.name())));
    let rows = c
        .scores
        .iter()
        .flat_map(|(trial, own, mixed)| {
            [("recording", own), ("mixed", mixed)].map(|(group, s)| {
                let mut row = vec![trial.clone(), group.to_string()];
                row.extend(s.iter().map(|(_, v)| fixed3(v)));
                row
            })
        })
        .collect();
    blocks.push(Block::Table { columns, rows });
    blocks.push(Block::Paragraph(
        "The robots' own distributions beside the fish's (every recorded fish of every \
         recording; for a robot, the distance to the nearest recorded fish), with the Hellinger \
         similarity I = 1 - H of docs/model.md section 4:"
            .into(),
    ));
    let columns = vec![
        ("quantity".to_string(), Align::Left),
        right("I (robots vs fish)"),
        right("median fish"),
        right("median robots"),
    ];
    let rows = c
        .distributions
        .iter()
        .map(|d| {
            vec![
                format!("{} ({})", d.quantity, d.unit),
                fixed3(d.similarity),
                format!("{:.4}", d.fish.median_bin_centre()),
                format!("{:.4}", d.robots.median_bin_centre()),
            ]
        })
        .collect();
    blocks.push(Block::Table { columns, rows });
    blocks.push(Block::Figure {
        number: 1,
        caption: "The robots' distributions beside the fish's: mean frequency over trials, band \
                  from min to max."
            .into(),
        path: figure.to_path_buf(),
    });
    if let Some(tracks) = tracks {
        blocks.push(Block::Figure {
            number: 2,
            caption: format!(
                "The robots' tracks (colour) over the recorded fish's (grey), first {TRACK_SECONDS:.0} s \
                 at most."
            ),
            path: tracks.to_path_buf(),
        });
    }
    blocks
}

/// Writes into `dir`: the two tables (CSV and Parquet), the two figures (PNG and SVG), each mixed
/// group's trajectory (`mixed-<trial>.csv`, canonical) and `report.md` / `report.html`.
pub fn write(
    dir: &Path,
    c: &Comparison,
    groups: &[MixedGroup],
    context: &Context,
) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut written = Vec::new();
    written.extend(scores_table(c).write_csv_and_parquet(dir, SCORES_TABLE)?);
    written.extend(distributions_table(c).write_csv_and_parquet(dir, DISTRIBUTIONS_TABLE)?);
    let figure = distributions_figure(dir, c)?;
    written.extend([figure.png.clone(), figure.svg.clone(), figure.pdf.clone()]);
    let tracks = tracks_figure(dir, TRACKS_FIGURE, groups, |k| groups[k].trial.name.clone())?;
    written.extend([tracks.png, tracks.svg, tracks.pdf]);
    for group in groups {
        let path = dir.join(format!("mixed-{}.csv", group.trial.name));
        write_atomic_with(&path, |w| crate::data::canonical::write_csv(&group.trial, w))?;
        written.push(path);
    }
    let document = Document {
        title: "Mixed groups of robots and recorded fish".into(),
        blocks: blocks(
            c,
            context,
            Path::new(&format!("{FIGURE}.png")),
            Some(Path::new(&format!("{TRACKS_FIGURE}.png"))),
        ),
    };
    let markdown = super::markdown::write(&document);
    let html = super::html::write(&document, dir)?;
    for (name, text) in [("report.md", markdown), ("report.html", html)] {
        let path = dir.join(name);
        write_atomic_with(&path, |w| {
            std::io::Write::write_all(w, text.as_bytes()).map_err(|e| Error::io(&path, e))
        })?;
        written.push(path);
    }
    Ok(written)
}
