//! Robots among recorded fish: per mixed group, the robots' tracks drawn over the fish's in the
//! arena outline, for a stretch of the trial (`shoal mixed`, the `mixed` stage).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use serde::{Deserialize, Serialize};

use super::style::{
    arena_chart, case_colour, draw_legend, grid_shape, panel_caption, render, titled, DrawResult,
    Figure, FigureFiles, Swatch, ARENA_X_AREA, ARENA_Y_AREA, CAPTION_H, HEADER_H, LINE_PX, THIN_PX,
};
use super::{check_arena, check_cases, invalid};
use crate::data::trial::Arena;
use crate::Result;

/// One mixed group's tracks: one polyline per agent, in metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MixedTracksCase {
    /// Panel caption (the trial, or the method and trial).
    pub label: String,
    /// The recorded fish's tracks, `(xs, ys)` each.
    pub fish: Vec<(Vec<f64>, Vec<f64>)>,
    /// The robots' tracks.
    pub robots: Vec<(Vec<f64>, Vec<f64>)>,
}

/// Input of [`mixed_tracks`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MixedTracksInput {
    /// Figure title (say the duration shown).
    pub title: String,
    /// The arena of every case.
    pub arena: Arena,
    /// One panel per case.
    pub cases: Vec<MixedTracksCase>,
}

/// Draws one panel per case, the fish's tracks in grey and the robots' in colour (a dot where
/// each robot starts), to `dir/stem.png` and `dir/stem.svg`.
pub fn mixed_tracks(dir: &Path, stem: &str, input: &MixedTracksInput) -> Result<FigureFiles> {
    check_cases("mixed tracks", input.cases.len())?;
    check_arena("mixed tracks", input.arena)?;
    for case in &input.cases {
        if case.fish.iter().chain(&case.robots).any(|(xs, ys)| xs.len() != ys.len()) {
            return Err(invalid(
                "mixed tracks",
                format!("case `{}` has a track with unequal x and y lengths", case.label),
            ));
        }
    }
    render(dir, stem, &TracksFigure { input })
}

struct TracksFigure<'a> {
    input: &'a MixedTracksInput,
}

const PANEL_W: u32 = 780;
const LEGEND_H: u32 = 90;
const FISH: RGBColor = RGBColor(160, 160, 160);

impl TracksFigure<'_> {
    fn panel_height(&self) -> u32 {
        let plot_w = (PANEL_W - ARENA_Y_AREA - 40) as f64;
        let aspect = self.input.arena.height / self.input.arena.width;
        (plot_w * aspect.clamp(0.25, 2.0)).round() as u32 + ARENA_X_AREA + CAPTION_H + 30
    }

    fn draw_panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        case: &MixedTracksCase,
    ) -> DrawResult<DB> {
        let Arena { width, height } = self.input.arena;
        let area = panel_caption(area, &case.label, 15 + ARENA_Y_AREA, 30)?;
        let mut chart = arena_chart(&area, self.input.arena)?;
        chart.draw_series(std::iter::once(Rectangle::new(
            [(0.0, 0.0), (width, height)],
            RGBColor(90, 90, 90).stroke_width(LINE_PX),
        )))?;
        let path = |(xs, ys): &(Vec<f64>, Vec<f64>)| -> Vec<(f64, f64)> {
            xs.iter()
                .copied()
                .zip(ys.iter().copied())
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .collect()
        };
        for track in &case.fish {
            chart.draw_series(std::iter::once(PathElement::new(
                path(track),
                FISH.stroke_width(THIN_PX),
            )))?;
        }
        for (k, track) in case.robots.iter().enumerate() {
            let colour = case_colour(k + 1);
            let points = path(track);
            chart.draw_series(std::iter::once(PathElement::new(
                points.clone(),
                colour.stroke_width(THIN_PX + 2),
            )))?;
            if let Some(&start) = points.first() {
                chart.draw_series(std::iter::once(Circle::new(start, 16, colour.filled())))?;
            }
        }
        Ok(())
    }
}

impl Figure for TracksFigure<'_> {
    fn size(&self) -> (u32, u32) {
        let (rows, cols) = grid_shape(self.input.cases.len(), 3);
        (PANEL_W * cols as u32, HEADER_H + LEGEND_H + rows as u32 * self.panel_height())
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let body = titled(root, &self.input.title)?;
        let (_, h) = body.dim_in_pixel();
        let (panels, legend) = body.split_vertically(h - LEGEND_H);
        let (rows, cols) = grid_shape(self.input.cases.len(), 3);
        for (case, area) in self.input.cases.iter().zip(panels.split_evenly((rows, cols))) {
            self.draw_panel(&area, case)?;
        }
        draw_legend(
            &legend,
            &[
                ("recorded fish".to_string(), FISH, Swatch::Line),
                ("robot".to_string(), case_colour(1), Swatch::Line),
                ("robot start".to_string(), case_colour(1), Swatch::Dot),
            ],
        )
    }
}
