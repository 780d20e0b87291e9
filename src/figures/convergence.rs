//! Figure 5: the best biomimetism score S found so far against the evaluations spent, per
//! calibration method: median over runs and the min-max band (docs/model.md section 7).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use serde::{Deserialize, Serialize};

use super::check_cases;
use super::style::{
    case_colour, decimals_for, draw_legend, inches, padded_range, render, summary_of_finite, text,
    titled, DrawResult, Figure, FigureFiles, Swatch, LABEL_PX, LINE_PX, NOTE_PX, TICK_MARK_PX,
    TICK_PX,
};
use crate::Result;

/// One calibration method's runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConvergenceMethod {
    /// Method name in the legend.
    pub label: String,
    /// Each run's history as `(evaluations so far, best S so far)`, in any order; NaN scores are
    /// skipped.
    pub runs: Vec<Vec<(u64, f64)>>,
}

/// Input of [`convergence`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConvergenceInput {
    /// Figure title.
    pub title: String,
    /// One curve per method, in this order.
    pub methods: Vec<ConvergenceMethod>,
}

/// Draws, per method, the median over runs of the best S against evaluations and the band from
/// the worst to the best run, to `dir/stem.png` and `dir/stem.svg`. A run's best S holds from one
/// record to the next (and after its last), so the curves are steps.
pub fn convergence(dir: &Path, stem: &str, input: &ConvergenceInput) -> Result<FigureFiles> {
    check_cases("convergence", input.methods.len())?;
    let summaries = input.methods.iter().map(|m| Summary::of(&m.runs)).collect();
    render(dir, stem, &ConvergenceFigure { input, summaries })
}

/// Median, min and max over the runs that have started, at every evaluation count where any run
/// has a record.
struct Summary {
    points: Vec<(f64, f64, f64, f64)>,
}

impl Summary {
    fn of(runs: &[Vec<(u64, f64)>]) -> Summary {
        let runs: Vec<Vec<(u64, f64)>> = runs
            .iter()
            .map(|run| {
                let mut run: Vec<(u64, f64)> =
                    run.iter().copied().filter(|(_, s)| s.is_finite()).collect();
                // Sorted by evaluations; a later record at the same count wins (stable sort).
                run.sort_by_key(|&(e, _)| e);
                run
            })
            .collect();
        let mut grid: Vec<u64> = runs.iter().flatten().map(|&(e, _)| e).collect();
        grid.sort_unstable();
        grid.dedup();
        let points = grid
            .iter()
            .filter_map(|&e| {
                let held: Vec<f64> = runs
                    .iter()
                    .filter_map(|run| {
                        let upto = run.partition_point(|&(re, _)| re <= e);
                        upto.checked_sub(1).map(|k| run[k].1)
                    })
                    .collect();
                let s = summary_of_finite(&held)?;
                Some((e as f64, s.median, s.min, s.max))
            })
            .collect();
        Summary { points }
    }
}

/// The corners of a step curve through `(x, y)` points: each value holds until the next x.
fn steps(points: impl Iterator<Item = (f64, f64)>) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    for (x, y) in points {
        if let Some(&(_, previous)) = out.last() {
            out.push((x, previous));
        }
        out.push((x, y));
    }
    out
}

/// Methods keep the colours they have in the figures where the Control comes first (black).
fn method_colour(index: usize) -> RGBColor {
    case_colour(index + 1)
}

struct ConvergenceFigure<'a> {
    input: &'a ConvergenceInput,
    summaries: Vec<Summary>,
}

const FOOTER_H: u32 = 170;

impl Figure for ConvergenceFigure<'_> {
    fn size(&self) -> (u32, u32) {
        inches(6.0, 4.0)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let body = titled(root, &self.input.title)?;
        let (_, h) = body.dim_in_pixel();
        let (area, footer) = body.split_vertically(h - FOOTER_H);
        let all = || self.summaries.iter().flat_map(|s| s.points.iter());
        let x_hi = all().map(|p| p.0).fold(0.0_f64, f64::max);
        let x_hi = if x_hi > 0.0 { x_hi } else { 1.0 };
        let (y_lo, y_hi) = padded_range(all().flat_map(|p| [p.2, p.3]), 0.05, (0.0, 1.0));
        let mut chart = ChartBuilder::on(&area)
            .margin(20)
            .margin_right(100)
            .x_label_area_size(130)
            .y_label_area_size(180)
            .build_cartesian_2d(0.0..x_hi, y_lo..y_hi)?;
        let y_dec = decimals_for((y_hi - y_lo) / 5.0);
        chart
            .configure_mesh()
            .set_all_tick_mark_size(TICK_MARK_PX)
            .x_labels(7)
            .y_labels(6)
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.y_dec$}"))
            .label_style(text(TICK_PX))
            .axis_desc_style(text(LABEL_PX))
            .bold_line_style(RGBColor(225, 225, 225).stroke_width(1))
            .light_line_style(TRANSPARENT)
            .x_desc("evaluations")
            .y_desc("best biomimetism score S")
            .draw()?;
        for (index, summary) in self.summaries.iter().enumerate() {
            if summary.points.is_empty() {
                continue;
            }
            let colour = method_colour(index);
            let mut band = steps(summary.points.iter().map(|p| (p.0, p.3)));
            // The lower edge, walked backwards, closes the band.
            band.extend(steps(summary.points.iter().map(|p| (p.0, p.2))).into_iter().rev());
            chart.draw_series(std::iter::once(Polygon::new(band, colour.mix(0.2).filled())))?;
            let median = steps(summary.points.iter().map(|p| (p.0, p.1)));
            if median.len() == 1 {
                chart.draw_series(std::iter::once(Circle::new(median[0], 10, colour.filled())))?;
            } else {
                chart.draw_series(std::iter::once(PathElement::new(
                    median,
                    colour.stroke_width(LINE_PX),
                )))?;
            }
        }
        let (legend, note) = footer.split_vertically(FOOTER_H / 2);
        let entries: Vec<(String, RGBColor, Swatch)> = self
            .input
            .methods
            .iter()
            .enumerate()
            .map(|(i, m)| (m.label.clone(), method_colour(i), Swatch::Line))
            .collect();
        draw_legend(&legend, &entries)?;
        let (w, h) = note.dim_in_pixel();
        note.draw(&Text::new(
            "line: median over runs; band: worst to best run",
            (w as i32 / 2, h as i32 / 2),
            text(NOTE_PX).pos(Pos::new(HPos::Center, VPos::Center)),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_holds_each_run_until_its_next_record() {
        let runs = vec![vec![(0, 0.1), (10, 0.5)], vec![(5, 0.3), (0, 0.2)]];
        let s = Summary::of(&runs);
        let expected = [(0.0, 0.15, 0.1, 0.2), (5.0, 0.2, 0.1, 0.3), (10.0, 0.4, 0.3, 0.5)];
        assert_eq!(s.points.len(), expected.len());
        for (got, want) in s.points.iter().zip(expected) {
            let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
            assert!(
                close(got.0, want.0)
                    && close(got.1, want.1)
                    && close(got.2, want.2)
                    && close(got.3, want.3),
                "{got:?} != {want:?}"
            );
        }
    }

    #[test]
    fn summary_skips_nan_and_runs_not_started() {
        let runs = vec![vec![(0, f64::NAN), (4, 0.5)], vec![]];
        let s = Summary::of(&runs);
        assert_eq!(s.points, vec![(4.0, 0.5, 0.5, 0.5)]);
    }

    #[test]
    fn steps_hold_the_previous_value() {
        let corners = steps([(0.0, 1.0), (2.0, 3.0)].into_iter());
        assert_eq!(corners, vec![(0.0, 1.0), (2.0, 1.0), (2.0, 3.0)]);
    }
}
