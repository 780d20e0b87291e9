//! Figure 3: the scores `I_D, I_L, I_P, I_E` and the biomimetism score S of the Control and of
//! each method over trials, as box plots with every point, and the significance of the
//! Mann-Whitney U tests between cases (docs/model.md sections 4 and 8).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use serde::{Deserialize, Serialize};

use super::style::{
    bold, case_colour, decimals_for, draw_legend, grid_shape, padded_range, panel_caption, render,
    summary_of_finite, text, titled, DrawResult, Figure, FigureFiles, Swatch, HEADER_H, LABEL_PX,
    LINE_PX, NOTE_PX, THIN_PX, TICK_MARK_PX, TICK_PX,
};
use super::{check_cases, invalid};
use crate::Result;

/// One case's samples: for each score of [`ScoresInput::scores`], in the same order, one value
/// per trial (or per run). NaN values are skipped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScoreCase {
    /// Case name in the legend (`Control`, `CMA-ES`...).
    pub label: String,
    /// One list of values per score.
    pub values: Vec<Vec<f64>>,
}

/// A test result to mark between two cases in one score's panel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SignificanceMark {
    /// Label of the first case.
    pub case_a: String,
    /// Label of the second case.
    pub case_b: String,
    /// The score (one of [`ScoresInput::scores`]).
    pub score: String,
    /// Two-sided p-value, adjusted for multiple comparisons where the caller corrects.
    pub p: f64,
}

/// Input of [`scores`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScoresInput {
    /// Figure title.
    pub title: String,
    /// Score names, one panel each (`I_D`, `I_L`, `I_P`, `I_E`, `S`).
    pub scores: Vec<String>,
    /// One box per case in each panel, in this order.
    pub cases: Vec<ScoreCase>,
    /// Brackets to draw; only p < 0.05 gets one.
    pub marks: Vec<SignificanceMark>,
    /// A reference range shaded across every panel (the Control's, in batch reports).
    #[serde(default)]
    pub band: Option<ScoreBand>,
}

/// A range of values shaded across each panel, behind the boxes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScoreBand {
    /// What the band is, for the note under the figure.
    pub label: String,
    /// `(low, high)` per score, in the order of [`ScoresInput::scores`].
    pub ranges: Vec<(f64, f64)>,
}

/// The conventional stars of a p-value: `***` below 0.001, `**` below 0.01, `*` below 0.05, and
/// `None` otherwise (or for NaN).
pub fn significance_stars(p: f64) -> Option<&'static str> {
    if p < 0.001 {
        Some("***")
    } else if p < 0.01 {
        Some("**")
    } else if p < 0.05 {
        Some("*")
    } else {
        None
    }
}

/// Draws one panel per score with a box plot (quartiles, median, whiskers at 1.5 interquartile
/// ranges) and the points of each case, and a bracket with stars for each significant mark, to
/// `dir/stem.png` and `dir/stem.svg`.
pub fn scores(dir: &Path, stem: &str, input: &ScoresInput) -> Result<FigureFiles> {
    check_cases("scores", input.cases.len())?;
    if input.scores.is_empty() {
        return Err(invalid("scores", "no score to draw; give at least one score name"));
    }
    for case in &input.cases {
        if case.values.len() != input.scores.len() {
            return Err(invalid(
                "scores",
                format!(
                    "case `{}` has {} lists of values, expected one per score ({})",
                    case.label,
                    case.values.len(),
                    input.scores.len()
                ),
            ));
        }
    }
    if let Some(band) = &input.band {
        if band.ranges.len() != input.scores.len() {
            return Err(invalid("scores", "the band needs one range per score"));
        }
    }
    let case_index = |label: &str| input.cases.iter().position(|c| c.label == label);
    let mut marks = Vec::new();
    for mark in &input.marks {
        let (Some(a), Some(b)) = (case_index(&mark.case_a), case_index(&mark.case_b)) else {
            return Err(invalid(
                "scores",
                format!(
                    "a mark names case `{}` or `{}`, which is not drawn",
                    mark.case_a, mark.case_b
                ),
            ));
        };
        let Some(score) = input.scores.iter().position(|s| *s == mark.score) else {
            return Err(invalid(
                "scores",
                format!("a mark names score `{}`, which is not drawn", mark.score),
            ));
        };
        if let (Some(stars), true) = (significance_stars(mark.p), a != b) {
            marks.push(Bracket { score, left: a.min(b), right: a.max(b), stars });
        }
    }
    // Short brackets sit lowest so that longer ones span over them.
    marks.sort_by_key(|m| (m.score, m.right - m.left, m.left));
    render(dir, stem, &ScoresFigure { input, marks })
}

struct Bracket {
    score: usize,
    left: usize,
    right: usize,
    stars: &'static str,
}

/// The five numbers of a box plot.
struct BoxStats {
    q1: f64,
    median: f64,
    q3: f64,
    whisker_low: f64,
    whisker_high: f64,
}

impl BoxStats {
    /// Tukey's box of the finite `values`: whiskers reach the furthest values within 1.5
    /// interquartile ranges of the box.
    fn of(values: &[f64]) -> Option<BoxStats> {
        let s = summary_of_finite(values)?;
        let reach = 1.5 * (s.q3 - s.q1);
        let finite = || values.iter().copied().filter(|v| v.is_finite());
        let whisker_low = finite().filter(|&v| v >= s.q1 - reach).fold(s.q1, f64::min);
        let whisker_high = finite().filter(|&v| v <= s.q3 + reach).fold(s.q3, f64::max);
        Some(BoxStats { q1: s.q1, median: s.median, q3: s.q3, whisker_low, whisker_high })
    }
}

struct ScoresFigure<'a> {
    input: &'a ScoresInput,
    marks: Vec<Bracket>,
}

const Y_AREA: u32 = 140;
const PANEL_H: u32 = 820;
const FOOTER_H: u32 = 170;
const BOX_HALF_WIDTH: f64 = 0.32;
/// Height of one bracket level as a fraction of the data range.
const LEVEL: f64 = 0.1;

impl ScoresFigure<'_> {
    fn panel_width(&self) -> u32 {
        (Y_AREA + 40 + 70 * self.input.cases.len() as u32).max(450)
    }

    fn draw_panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        score: usize,
    ) -> DrawResult<DB> {
        let cases = &self.input.cases;
        let band = self.input.band.as_ref().map(|b| b.ranges[score]);
        let (lo, hi) = padded_range(
            cases
                .iter()
                .flat_map(|c| c.values[score].iter().copied())
                .chain(band.into_iter().flat_map(|(a, b)| [a, b])),
            0.06,
            (0.0, 1.0),
        );
        let brackets: Vec<&Bracket> = self.marks.iter().filter(|m| m.score == score).collect();
        let span = hi - lo;
        let top = hi + LEVEL * span * brackets.len() as f64;
        let n = cases.len() as f64;
        let area = panel_caption(area, &self.input.scores[score], 15 + Y_AREA, 25)?;
        let mut chart = ChartBuilder::on(&area)
            .margin(15)
            .margin_top(5)
            .margin_right(25)
            .x_label_area_size(20)
            .y_label_area_size(Y_AREA)
            .build_cartesian_2d(0.0..n, lo..top)?;
        let decimals = decimals_for(span / 5.0);
        chart
            .configure_mesh()
            .set_all_tick_mark_size(TICK_MARK_PX)
            .disable_x_mesh()
            .x_labels(0)
            .x_label_formatter(&|_| String::new())
            .y_labels(6)
            .y_label_formatter(&|v| format!("{v:.decimals$}"))
            .label_style(text(TICK_PX))
            .axis_desc_style(text(LABEL_PX))
            .bold_line_style(RGBColor(225, 225, 225).stroke_width(1))
            .light_line_style(TRANSPARENT)
            .draw()?;
        let plot = chart.plotting_area();
        if let Some((low, high)) = band.filter(|(a, b)| a.is_finite() && b.is_finite()) {
            plot.draw(&Rectangle::new(
                [(0.0, low), (n, high)],
                RGBColor(200, 200, 200).mix(0.5).filled(),
            ))?;
        }
        for (index, case) in cases.iter().enumerate() {
            let colour = case_colour(index);
            let centre = index as f64 + 0.5;
            let (left, right) = (centre - BOX_HALF_WIDTH, centre + BOX_HALF_WIDTH);
            if let Some(b) = BoxStats::of(&case.values[score]) {
                let stroke = colour.stroke_width(LINE_PX);
                plot.draw(&Rectangle::new(
                    [(left, b.q1), (right, b.q3)],
                    colour.mix(0.3).filled(),
                ))?;
                plot.draw(&Rectangle::new([(left, b.q1), (right, b.q3)], stroke))?;
                for (from, to) in [(b.q1, b.whisker_low), (b.q3, b.whisker_high)] {
                    plot.draw(&PathElement::new(vec![(centre, from), (centre, to)], stroke))?;
                    let cap = BOX_HALF_WIDTH / 2.0;
                    plot.draw(&PathElement::new(
                        vec![(centre - cap, to), (centre + cap, to)],
                        stroke,
                    ))?;
                }
                plot.draw(&PathElement::new(
                    vec![(left, b.median), (right, b.median)],
                    BLACK.stroke_width(LINE_PX + 2),
                ))?;
            }
            // Every point, spread sideways by a fixed low-discrepancy sequence (no randomness).
            for (k, &v) in case.values[score].iter().enumerate().filter(|(_, v)| v.is_finite()) {
                let jitter = ((k as f64 * 0.618_033_988_75).fract() - 0.5) * BOX_HALF_WIDTH;
                plot.draw(&Circle::new((centre + jitter, v), 9, colour.filled()))?;
                plot.draw(&Circle::new((centre + jitter, v), 9, BLACK.stroke_width(THIN_PX)))?;
            }
        }
        for (level, bracket) in brackets.iter().enumerate() {
            let y = hi + LEVEL * span * (level as f64 + 0.35);
            let tick = 0.2 * LEVEL * span;
            let (xa, xb) = (bracket.left as f64 + 0.5, bracket.right as f64 + 0.5);
            plot.draw(&PathElement::new(
                vec![(xa, y - tick), (xa, y), (xb, y), (xb, y - tick)],
                BLACK.stroke_width(THIN_PX + 1),
            ))?;
            plot.draw(&Text::new(
                bracket.stars,
                ((xa + xb) / 2.0, y),
                bold(LABEL_PX).pos(Pos::new(HPos::Center, VPos::Bottom)),
            ))?;
        }
        Ok(())
    }
}

impl Figure for ScoresFigure<'_> {
    fn size(&self) -> (u32, u32) {
        let (rows, cols) = grid_shape(self.input.scores.len(), 5);
        (self.panel_width() * cols as u32, HEADER_H + FOOTER_H + PANEL_H * rows as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let body = titled(root, &self.input.title)?;
        let (_, h) = body.dim_in_pixel();
        let (panels, footer) = body.split_vertically(h - FOOTER_H);
        let (rows, cols) = grid_shape(self.input.scores.len(), 5);
        for (score, area) in
            panels.split_evenly((rows, cols)).iter().enumerate().take(self.input.scores.len())
        {
            self.draw_panel(area, score)?;
        }
        let (legend, note) = footer.split_vertically(FOOTER_H / 2);
        let entries: Vec<(String, RGBColor, Swatch)> = self
            .input
            .cases
            .iter()
            .enumerate()
            .map(|(i, c)| (c.label.clone(), case_colour(i), Swatch::Square))
            .collect();
        draw_legend(&legend, &entries)?;
        let mut notes = Vec::new();
        if let Some(band) = &self.input.band {
            notes.push(format!("grey band: {}", band.label));
        }
        if !self.marks.is_empty() {
            notes.push("Two-sided Mann-Whitney U: * p < 0.05, ** p < 0.01, *** p < 0.001".into());
        }
        if !notes.is_empty() {
            let (w, h) = note.dim_in_pixel();
            note.draw(&Text::new(
                notes.join("; "),
                (w as i32 / 2, h as i32 / 2),
                text(NOTE_PX).pos(Pos::new(HPos::Center, VPos::Center)),
            ))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn whiskers_stop_at_the_last_value_within_one_and_a_half_iqr() {
        // q1 = 2, q3 = 4, IQR = 2: values in [-1, 7] are within reach, 20 is an outlier.
        let b = BoxStats::of(&[1.0, 2.0, 3.0, 4.0, 20.0, f64::NAN]).expect("values");
        assert_eq!((b.q1, b.median, b.q3), (2.0, 3.0, 4.0));
        assert_eq!((b.whisker_low, b.whisker_high), (1.0, 4.0));
    }

    #[test]
    fn a_constant_sample_has_a_flat_box() {
        let b = BoxStats::of(&[0.7; 4]).expect("values");
        assert_eq!(
            (b.q1, b.median, b.q3, b.whisker_low, b.whisker_high),
            (0.7, 0.7, 0.7, 0.7, 0.7)
        );
        assert!(BoxStats::of(&[f64::NAN]).is_none());
    }
}
