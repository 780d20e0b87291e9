//! Figure 1: a stretch of one agent's trajectory per case (Control and each calibrated model), one
//! panel per case inside the arena outline (docs/model.md sections 1 and 5).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use serde::{Deserialize, Serialize};

use super::style::ARENA_X_AREA;
use super::style::{
    arena_chart, case_colour, draw_legend, grid_shape, panel_caption, render, titled, DrawResult,
    Figure, FigureFiles, Swatch, ARENA_Y_AREA, CAPTION_H, HEADER_H, LINE_PX, THIN_PX,
};
use super::{check_arena, check_cases, invalid};
use crate::data::trial::Arena;
use crate::Result;

/// One case's trajectory: the positions of one agent, frame by frame, in metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryCase {
    /// Case name shown above its panel (`Control`, `CVT-MAP-Elites`...).
    pub label: String,
    /// x positions (m); NaN breaks the line.
    pub xs: Vec<f64>,
    /// y positions (m), as many as `xs`.
    pub ys: Vec<f64>,
}

/// Input of [`trajectories`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrajectoriesInput {
    /// Figure title (say the duration shown, e.g. "One agent over one minute").
    pub title: String,
    /// The arena all cases live in.
    pub arena: Arena,
    /// One panel per case, in this order.
    pub cases: Vec<TrajectoryCase>,
}

/// Draws one panel per case with the agent's path in the case's colour, a dot where it starts and
/// the arena outline, to `dir/stem.png` and `dir/stem.svg`.
pub fn trajectories(dir: &Path, stem: &str, input: &TrajectoriesInput) -> Result<FigureFiles> {
    check_cases("trajectories", input.cases.len())?;
    check_arena("trajectories", input.arena)?;
    for case in &input.cases {
        if case.xs.len() != case.ys.len() {
            return Err(invalid(
                "trajectories",
                format!(
                    "case `{}` has {} x positions but {} y positions",
                    case.label,
                    case.xs.len(),
                    case.ys.len()
                ),
            ));
        }
    }
    render(dir, stem, &TrajectoriesFigure { input })
}

struct TrajectoriesFigure<'a> {
    input: &'a TrajectoriesInput,
}

const PANEL_W: u32 = 780;
const LEGEND_H: u32 = 90;

impl TrajectoriesFigure<'_> {
    fn panel_height(&self) -> u32 {
        let plot_w = (PANEL_W - ARENA_Y_AREA - 40) as f64;
        let aspect = self.input.arena.height / self.input.arena.width;
        // Equal scales on both axes; very elongated arenas are squeezed to stay printable.
        (plot_w * aspect.clamp(0.25, 2.0)).round() as u32 + ARENA_X_AREA + CAPTION_H + 30
    }

    fn draw_panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        case: &TrajectoryCase,
        colour: RGBColor,
    ) -> DrawResult<DB> {
        let Arena { width, height } = self.input.arena;
        let area = panel_caption(area, &case.label, 15 + ARENA_Y_AREA, 30)?;
        let mut chart = arena_chart(&area, self.input.arena)?;
        chart.draw_series(std::iter::once(Rectangle::new(
            [(0.0, 0.0), (width, height)],
            RGBColor(90, 90, 90).stroke_width(LINE_PX),
        )))?;
        let points: Vec<(f64, f64)> =
            case.xs.iter().copied().zip(case.ys.iter().copied()).collect();
        for segment in points.split(|(x, y)| !(x.is_finite() && y.is_finite())) {
            if segment.len() >= 2 {
                chart.draw_series(std::iter::once(PathElement::new(
                    segment.to_vec(),
                    colour.stroke_width(THIN_PX + 1),
                )))?;
            }
        }
        if let Some(&start) = points.iter().find(|(x, y)| x.is_finite() && y.is_finite()) {
            chart.draw_series(std::iter::once(Circle::new(start, 16, colour.filled())))?;
            chart.draw_series(std::iter::once(Circle::new(
                start,
                16,
                WHITE.stroke_width(THIN_PX),
            )))?;
        }
        Ok(())
    }
}

impl Figure for TrajectoriesFigure<'_> {
    fn size(&self) -> (u32, u32) {
        let (rows, cols) = grid_shape(self.input.cases.len(), 3);
        (PANEL_W * cols as u32, HEADER_H + LEGEND_H + rows as u32 * self.panel_height())
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let body = titled(root, &self.input.title)?;
        let (_, h) = body.dim_in_pixel();
        let (panels, legend) = body.split_vertically(h - LEGEND_H);
        let (rows, cols) = grid_shape(self.input.cases.len(), 3);
        for (index, (case, area)) in
            self.input.cases.iter().zip(panels.split_evenly((rows, cols))).enumerate()
        {
            self.draw_panel(&area, case, case_colour(index))?;
        }
        draw_legend(&legend, &[("start".to_string(), RGBColor(90, 90, 90), Swatch::Dot)])
    }
}
