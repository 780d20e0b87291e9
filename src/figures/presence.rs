//! Figure 2: presence density in the arena per case, as heat maps on one shared colour scale
//! (the `E` histogram of docs/model.md sections 2 and 3).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use serde::{Deserialize, Serialize};

use super::style::ARENA_X_AREA;
use super::style::{
    arena_chart, draw_colour_bar, grid_shape, panel_caption, render, titled, viridis, DrawResult,
    Figure, FigureFiles, ARENA_Y_AREA, CAPTION_H, HEADER_H, THIN_PX,
};
use super::{check_arena, check_cases, invalid};
use crate::data::trial::Arena;
use crate::Result;

/// One case's presence grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PresenceCase {
    /// Case name shown above its panel.
    pub label: String,
    /// `Gy x Gx` frequencies, row-major: row `r` covers `y` in `[r H / Gy, (r + 1) H / Gy)`, so
    /// row 0 is the bottom of the arena (y up, as in docs/model.md). NaN cells are left blank.
    pub frequencies: Vec<f64>,
}

/// Input of [`presence`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PresenceInput {
    /// Figure title.
    pub title: String,
    /// The arena the grid covers.
    pub arena: Arena,
    /// Cells along x (Gx).
    pub cells_x: usize,
    /// Cells along y (Gy).
    pub cells_y: usize,
    /// One panel per case, in this order.
    pub cases: Vec<PresenceCase>,
}

/// Draws one heat map per case, all on the colour scale `[0, largest frequency]` shown by one
/// colour bar, to `dir/stem.png` and `dir/stem.svg`.
pub fn presence(dir: &Path, stem: &str, input: &PresenceInput) -> Result<FigureFiles> {
    check_cases("presence", input.cases.len())?;
    check_arena("presence", input.arena)?;
    if input.cells_x == 0 || input.cells_y == 0 {
        return Err(invalid(
            "presence",
            format!("the grid must have cells, got {} x {}", input.cells_x, input.cells_y),
        ));
    }
    let expected = input.cells_x * input.cells_y;
    for case in &input.cases {
        if case.frequencies.len() != expected {
            return Err(invalid(
                "presence",
                format!(
                    "case `{}` has {} cells, expected Gy x Gx = {} x {} = {expected}",
                    case.label,
                    case.frequencies.len(),
                    input.cells_y,
                    input.cells_x
                ),
            ));
        }
    }
    let largest = input
        .cases
        .iter()
        .flat_map(|c| c.frequencies.iter().copied())
        .filter(|v| v.is_finite())
        .fold(0.0_f64, f64::max);
    // An all-zero (or all-NaN) input still gets a usable scale.
    let scale_max = if largest > 0.0 { largest } else { 1.0 };
    render(dir, stem, &PresenceFigure { input, scale_max })
}

struct PresenceFigure<'a> {
    input: &'a PresenceInput,
    scale_max: f64,
}

const PANEL_W: u32 = 720;
const BAR_W: u32 = 380;

impl PresenceFigure<'_> {
    fn panel_height(&self) -> u32 {
        let plot_w = (PANEL_W - ARENA_Y_AREA - 40) as f64;
        let aspect = self.input.arena.height / self.input.arena.width;
        (plot_w * aspect.clamp(0.25, 2.0)).round() as u32 + ARENA_X_AREA + CAPTION_H + 30
    }

    fn draw_panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        case: &PresenceCase,
    ) -> DrawResult<DB> {
        let Arena { width, height } = self.input.arena;
        let (gx, gy) = (self.input.cells_x, self.input.cells_y);
        let area = panel_caption(area, &case.label, 15 + ARENA_Y_AREA, 30)?;
        let mut chart = arena_chart(&area, self.input.arena)?;
        let (cell_w, cell_h) = (width / gx as f64, height / gy as f64);
        chart.draw_series(
            case.frequencies.iter().enumerate().filter(|(_, v)| v.is_finite()).map(|(k, &v)| {
                let (row, col) = (k / gx, k % gx);
                let (x0, y0) = (col as f64 * cell_w, row as f64 * cell_h);
                Rectangle::new(
                    [(x0, y0), (x0 + cell_w, y0 + cell_h)],
                    viridis(v / self.scale_max).filled(),
                )
            }),
        )?;
        chart.draw_series(std::iter::once(Rectangle::new(
            [(0.0, 0.0), (width, height)],
            BLACK.stroke_width(THIN_PX),
        )))?;
        Ok(())
    }
}

impl Figure for PresenceFigure<'_> {
    fn size(&self) -> (u32, u32) {
        let (rows, cols) = grid_shape(self.input.cases.len(), 3);
        (PANEL_W * cols as u32 + BAR_W, HEADER_H + rows as u32 * self.panel_height())
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let body = titled(root, &self.input.title)?;
        let (w, h) = body.dim_in_pixel();
        let (panels, bar) = body.split_horizontally(w - BAR_W);
        let (rows, cols) = grid_shape(self.input.cases.len(), 3);
        for (case, area) in self.input.cases.iter().zip(panels.split_evenly((rows, cols))) {
            self.draw_panel(&area, case)?;
        }
        // A bar as tall as one panel's plot, level with the first row.
        let bar_h = h.min(self.panel_height());
        let (bar, _) = bar.split_vertically(bar_h);
        let bar = bar.margin(CAPTION_H - 40, ARENA_X_AREA - 40, 40, 0);
        draw_colour_bar(&bar, 0.0, self.scale_max, "presence frequency")
    }
}
