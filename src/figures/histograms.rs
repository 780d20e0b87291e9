//! Figure 4: the distributions behind the scores (inter-individual distance, linear speed,
//! angular speed, polarisation, distance to the wall): per case the mean frequency over trials and
//! its spread (docs/model.md sections 2 and 3).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use serde::{Deserialize, Serialize};

use super::style::{
    case_colour, decimals_for, draw_legend, grid_shape, render, summary_of_finite, text, titled,
    DrawResult, Figure, FigureFiles, Swatch, HEADER_H, LABEL_PX, LINE_PX, NOTE_PX, TICK_MARK_PX,
    TICK_PX,
};
use super::{check_cases, invalid};
use crate::Result;

/// How the band around the mean frequency is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Spread {
    /// From the smallest to the largest frequency over trials.
    MinMax,
    /// From the first to the third quartile over trials.
    Quartiles,
}

impl Spread {
    fn describe(self) -> &'static str {
        match self {
            Spread::MinMax => "band: min to max over trials",
            Spread::Quartiles => "band: first to third quartile over trials",
        }
    }
}

/// One case's histograms of one quantity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HistogramCase {
    /// Case name; the same name gets the same colour in every panel.
    pub label: String,
    /// One frequency vector per trial, one value per bin; NaN values are skipped.
    pub trials: Vec<Vec<f64>>,
}

/// One quantity's panel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HistogramPanel {
    /// Name of the quantity (`Inter-individual distance`).
    pub quantity: String,
    /// Its unit (`m`, `m/s`, `rad/s`), empty for none.
    pub unit: String,
    /// Bin edges, increasing: one more than the bins.
    pub edges: Vec<f64>,
    /// The cases drawn in this panel.
    pub cases: Vec<HistogramCase>,
}

/// Input of [`histograms`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HistogramsInput {
    /// Figure title.
    pub title: String,
    /// What the band around each mean shows.
    pub spread: Spread,
    /// One panel per quantity, in this order.
    pub panels: Vec<HistogramPanel>,
}

/// Draws one panel per quantity with, per case, the mean frequency of each bin over trials as a
/// line through the bin centres and a band for the spread, to `dir/stem.png` and `dir/stem.svg`.
pub fn histograms(dir: &Path, stem: &str, input: &HistogramsInput) -> Result<FigureFiles> {
    if input.panels.is_empty() {
        return Err(invalid("histograms", "no quantity to draw; give at least one panel"));
    }
    let mut labels: Vec<String> = Vec::new();
    let mut panels = Vec::with_capacity(input.panels.len());
    for panel in &input.panels {
        let edges = &panel.edges;
        if edges.len() < 2
            || edges.iter().any(|e| !e.is_finite())
            || edges.windows(2).any(|w| w[1] <= w[0])
        {
            return Err(invalid(
                "histograms",
                format!(
                    "panel `{}` needs at least two finite, strictly increasing bin edges",
                    panel.quantity
                ),
            ));
        }
        let bins = edges.len() - 1;
        let mut curves = Vec::with_capacity(panel.cases.len());
        for case in &panel.cases {
            if let Some(bad) = case.trials.iter().position(|t| t.len() != bins) {
                return Err(invalid(
                    "histograms",
                    format!(
                        "panel `{}`, case `{}`: trial {bad} has {} frequencies, expected {bins} \
                         (one per bin)",
                        panel.quantity,
                        case.label,
                        case.trials[bad].len()
                    ),
                ));
            }
            let colour_index = match labels.iter().position(|l| *l == case.label) {
                Some(i) => i,
                None => {
                    labels.push(case.label.clone());
                    labels.len() - 1
                }
            };
            curves.push(Curve::of(case, edges, input.spread, colour_index));
        }
        panels.push(curves);
    }
    check_cases("histograms", labels.len())?;
    render(dir, stem, &HistogramsFigure { input, labels, panels })
}

/// One bin of a curve, at its centre `x`: the mean over trials and the band.
#[derive(Clone, Copy)]
struct BinSummary {
    x: f64,
    mean: f64,
    low: f64,
    high: f64,
}

/// Summary of one case in one panel: per bin, `None` where no trial has a finite value.
struct Curve {
    colour_index: usize,
    bins: Vec<Option<BinSummary>>,
}

impl Curve {
    fn of(case: &HistogramCase, edges: &[f64], spread: Spread, colour_index: usize) -> Curve {
        let bins = (0..edges.len() - 1)
            .map(|b| {
                let column: Vec<f64> = case.trials.iter().map(|t| t[b]).collect();
                let s = summary_of_finite(&column)?;
                let (low, high) = match spread {
                    Spread::MinMax => (s.min, s.max),
                    Spread::Quartiles => (s.q1, s.q3),
                };
                Some(BinSummary { x: 0.5 * (edges[b] + edges[b + 1]), mean: s.mean, low, high })
            })
            .collect();
        Curve { colour_index, bins }
    }
}

struct HistogramsFigure<'a> {
    input: &'a HistogramsInput,
    labels: Vec<String>,
    panels: Vec<Vec<Curve>>,
}

const PANEL_W: u32 = 800;
const PANEL_H: u32 = 720;
const FOOTER_H: u32 = 170;

impl HistogramsFigure<'_> {
    fn draw_panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        panel: &HistogramPanel,
        curves: &[Curve],
    ) -> DrawResult<DB> {
        let edges = &panel.edges;
        let (x_lo, x_hi) = (edges[0], edges[edges.len() - 1]);
        let largest = curves
            .iter()
            .flat_map(|c| c.bins.iter().flatten().map(|b| b.mean.max(b.high)))
            .filter(|v| v.is_finite())
            .fold(0.0_f64, f64::max);
        let y_hi = if largest > 0.0 { 1.08 * largest } else { 1.0 };
        let x_desc = if panel.unit.is_empty() {
            panel.quantity.clone()
        } else {
            format!("{} ({})", panel.quantity, panel.unit)
        };
        let mut chart = ChartBuilder::on(area)
            .margin(20)
            .margin_right(40)
            .x_label_area_size(130)
            .y_label_area_size(170)
            .build_cartesian_2d(x_lo..x_hi, 0.0..y_hi)?;
        let x_dec = decimals_for((x_hi - x_lo) / 5.0);
        let y_dec = decimals_for(y_hi / 5.0);
        chart
            .configure_mesh()
            .set_all_tick_mark_size(TICK_MARK_PX)
            .x_labels(6)
            .y_labels(5)
            .x_label_formatter(&|v| format!("{v:.x_dec$}"))
            .y_label_formatter(&|v| format!("{v:.y_dec$}"))
            .label_style(text(TICK_PX))
            .axis_desc_style(text(LABEL_PX))
            .bold_line_style(RGBColor(225, 225, 225).stroke_width(1))
            .light_line_style(TRANSPARENT)
            .x_desc(x_desc)
            .y_desc("frequency")
            .draw()?;
        for curve in curves {
            let colour = case_colour(curve.colour_index);
            // Bins without any finite value split the curve into runs.
            for run in curve.bins.split(Option::is_none) {
                let run: Vec<BinSummary> = run.iter().flatten().copied().collect();
                if run.is_empty() {
                    continue;
                }
                let mut band: Vec<(f64, f64)> = run.iter().map(|b| (b.x, b.high)).collect();
                band.extend(run.iter().rev().map(|b| (b.x, b.low)));
                chart
                    .draw_series(std::iter::once(Polygon::new(band, colour.mix(0.22).filled())))?;
                let mean: Vec<(f64, f64)> = run.iter().map(|b| (b.x, b.mean)).collect();
                if mean.len() == 1 {
                    chart.draw_series(std::iter::once(Circle::new(mean[0], 8, colour.filled())))?;
                } else {
                    chart.draw_series(std::iter::once(PathElement::new(
                        mean,
                        colour.stroke_width(LINE_PX),
                    )))?;
                }
            }
        }
        Ok(())
    }
}

impl Figure for HistogramsFigure<'_> {
    fn size(&self) -> (u32, u32) {
        let (rows, cols) = grid_shape(self.input.panels.len(), 3);
        (PANEL_W * cols as u32, HEADER_H + FOOTER_H + PANEL_H * rows as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let body = titled(root, &self.input.title)?;
        let (_, h) = body.dim_in_pixel();
        let (grid, footer) = body.split_vertically(h - FOOTER_H);
        let (rows, cols) = grid_shape(self.input.panels.len(), 3);
        for ((panel, curves), area) in
            self.input.panels.iter().zip(&self.panels).zip(grid.split_evenly((rows, cols)))
        {
            self.draw_panel(&area, panel, curves)?;
        }
        let (legend, note) = footer.split_vertically(FOOTER_H / 2);
        let entries: Vec<(String, RGBColor, Swatch)> = self
            .labels
            .iter()
            .enumerate()
            .map(|(i, l)| (l.clone(), case_colour(i), Swatch::Line))
            .collect();
        draw_legend(&legend, &entries)?;
        let (w, h) = note.dim_in_pixel();
        note.draw(&Text::new(
            format!("line: mean frequency over trials; {}", self.input.spread.describe()),
            (w as i32 / 2, h as i32 / 2),
            text(NOTE_PX).pos(Pos::new(HPos::Center, VPos::Center)),
        ))
    }
}
