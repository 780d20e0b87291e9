//! The generalisation gap: each method's S where calibration measured it, then on fresh seeds
//! and against held-out Control trials (median and quartiles over runs), one line per method.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use serde::{Deserialize, Serialize};

use super::check_cases;
use super::style::{
    case_colour, decimals_for, draw_legend, inches, padded_range, render, text, titled, DrawResult,
    Figure, FigureFiles, Swatch, LABEL_PX, LINE_PX, NOTE_PX, TICK_MARK_PX, TICK_PX,
};
use crate::Result;

/// Median and quartiles of one method's runs at one stage.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GapPoint {
    /// Median over runs.
    pub median: f64,
    /// First quartile.
    pub q1: f64,
    /// Third quartile.
    pub q3: f64,
}

/// One method's S at each stage (`None` where the stage was not measured).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GapMethod {
    /// Method name in the legend.
    pub label: String,
    /// One entry per stage of [`GeneralisationInput::stages`].
    pub points: Vec<Option<GapPoint>>,
}

/// Input of [`generalisation`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GeneralisationInput {
    /// Figure title.
    pub title: String,
    /// Stage names along x ("calibration", "fresh seeds", "held-out trials").
    pub stages: Vec<String>,
    /// One line per method.
    pub methods: Vec<GapMethod>,
}

/// Draws each method's median S at each stage joined by a line, with its interquartile range
/// as a bar, to `dir/stem.png` and `dir/stem.svg`.
pub fn generalisation(dir: &Path, stem: &str, input: &GeneralisationInput) -> Result<FigureFiles> {
    check_cases("generalisation", input.methods.len())?;
    if input.stages.is_empty() || input.methods.iter().any(|m| m.points.len() != input.stages.len())
    {
        return Err(super::invalid("generalisation", "expected one point per stage and method"));
    }
    render(dir, stem, &GapFigure { input })
}

struct GapFigure<'a> {
    input: &'a GeneralisationInput,
}

const FOOTER_H: u32 = 170;

impl Figure for GapFigure<'_> {
    fn size(&self) -> (u32, u32) {
        inches(6.0, 4.0)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let body = titled(root, &self.input.title)?;
        let (_, h) = body.dim_in_pixel();
        let (area, footer) = body.split_vertically(h - FOOTER_H);
        let stages = self.input.stages.len();
        let all = self.input.methods.iter().flat_map(|m| m.points.iter().flatten());
        let (y_lo, y_hi) = padded_range(all.flat_map(|p| [p.q1, p.q3]), 0.1, (0.0, 1.0));
        let mut chart = ChartBuilder::on(&area)
            .margin(20)
            .margin_right(100)
            .x_label_area_size(130)
            .y_label_area_size(180)
            .build_cartesian_2d(-0.5..stages as f64 - 0.5, y_lo..y_hi)?;
        let y_dec = decimals_for((y_hi - y_lo) / 5.0);
        let names = self.input.stages.clone();
        chart
            .configure_mesh()
            .set_all_tick_mark_size(TICK_MARK_PX)
            .x_labels(stages.max(2) * 2 + 1)
            .y_labels(6)
            .x_label_formatter(&|v| {
                let k = v.round();
                if (v - k).abs() < 1e-6 && k >= 0.0 {
                    names.get(k as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .y_label_formatter(&|v| format!("{v:.y_dec$}"))
            .label_style(text(TICK_PX))
            .axis_desc_style(text(LABEL_PX))
            .bold_line_style(RGBColor(225, 225, 225).stroke_width(1))
            .light_line_style(TRANSPARENT)
            .disable_x_mesh()
            .y_desc("biomimetism score S")
            .draw()?;
        let count = self.input.methods.len() as f64;
        for (index, method) in self.input.methods.iter().enumerate() {
            // Methods side by side within each stage, so that their bars do not overlap.
            let shift = (index as f64 - (count - 1.0) / 2.0) * 0.08;
            let colour = case_colour(index + 1);
            let points: Vec<(f64, GapPoint)> = method
                .points
                .iter()
                .enumerate()
                .filter_map(|(k, p)| p.map(|p| (k as f64 + shift, p)))
                .filter(|(_, p)| p.median.is_finite())
                .collect();
            chart.draw_series(std::iter::once(PathElement::new(
                points.iter().map(|(x, p)| (*x, p.median)).collect::<Vec<_>>(),
                colour.stroke_width(LINE_PX),
            )))?;
            for (x, p) in &points {
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(*x, p.q1), (*x, p.q3)],
                    colour.stroke_width(LINE_PX),
                )))?;
                chart.draw_series(std::iter::once(Circle::new(
                    (*x, p.median),
                    10,
                    colour.filled(),
                )))?;
            }
        }
        let (legend, note) = footer.split_vertically(FOOTER_H / 2);
        let entries: Vec<(String, RGBColor, Swatch)> = self
            .input
            .methods
            .iter()
            .enumerate()
            .map(|(i, m)| (m.label.clone(), case_colour(i + 1), Swatch::Line))
            .collect();
        draw_legend(&legend, &entries)?;
        let (w, h) = note.dim_in_pixel();
        note.draw(&Text::new(
            "dot: median over runs; bar: first to third quartile",
            (w as i32 / 2, h as i32 / 2),
            text(NOTE_PX).pos(Pos::new(HPos::Center, VPos::Center)),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_method_without_a_point_per_stage_is_refused() {
        let input = GeneralisationInput {
            title: "gap".into(),
            stages: vec!["calibration".into(), "fresh seeds".into()],
            methods: vec![GapMethod {
                label: "cma-es".into(),
                points: vec![Some(GapPoint { median: 0.7, q1: 0.6, q3: 0.8 })],
            }],
        };
        let dir = std::env::temp_dir().join("shoal-gap-test-refused");
        assert!(generalisation(&dir, "gap", &input).is_err());
    }
}
