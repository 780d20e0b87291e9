//! Figure 6: the elites of a CVT-MAP-Elites archive in the six 2-D projections of its feature
//! space `(I_D, I_L, I_P, I_E)`, coloured by their biomimetism score S (docs/model.md section 7).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use serde::{Deserialize, Serialize};

use super::invalid;
use super::style::{
    draw_colour_bar, padded_range, render, text, titled, viridis, DrawResult, Figure, FigureFiles,
    HEADER_H, LABEL_PX, THIN_PX, TICK_MARK_PX, TICK_PX,
};
use crate::metrics::Metric;
use crate::Result;

/// The six pairs of features, one panel each.
const PAIRS: [(usize, usize); 6] = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)];

/// One elite of the archive.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Elite {
    /// Its features, the similarities of [`Metric::FEATURES`], each in [0, 1].
    pub features: [f64; 4],
    /// Its biomimetism score S.
    pub s: f64,
}

/// Input of [`archive`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArchiveInput {
    /// Figure title (name the method and run).
    pub title: String,
    /// The elites; those with a NaN feature or score are skipped.
    pub elites: Vec<Elite>,
}

/// Draws the elites in the six feature-pair panels, coloured by S on one viridis scale with a
/// colour bar, the best drawn last (on top), to `dir/stem.png` and `dir/stem.svg`.
pub fn archive(dir: &Path, stem: &str, input: &ArchiveInput) -> Result<FigureFiles> {
    let mut elites: Vec<Elite> = input
        .elites
        .iter()
        .copied()
        .filter(|e| e.s.is_finite() && e.features.iter().all(|f| f.is_finite()))
        .collect();
    if elites.is_empty() {
        return Err(invalid("archive", "no elite with finite features and score to draw"));
    }
    elites.sort_by(|a, b| a.s.total_cmp(&b.s));
    let scale = if elites.len() == 1 || elites[0].s == elites[elites.len() - 1].s {
        padded_range(elites.iter().map(|e| e.s), 0.0, (0.0, 1.0))
    } else {
        (elites[0].s, elites[elites.len() - 1].s)
    };
    render(dir, stem, &ArchiveFigure { title: &input.title, elites, scale })
}

struct ArchiveFigure<'a> {
    title: &'a str,
    elites: Vec<Elite>,
    scale: (f64, f64),
}

const PANEL: u32 = 720;
const BAR_W: u32 = 380;

impl ArchiveFigure<'_> {
    fn draw_panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        (fx, fy): (usize, usize),
    ) -> DrawResult<DB> {
        let mut chart = ChartBuilder::on(area)
            .margin(20)
            .margin_right(40)
            .x_label_area_size(130)
            .y_label_area_size(150)
            // Room for the markers of elites on the edges of the feature space.
            .build_cartesian_2d(-0.05..1.05, -0.05..1.05)?;
        chart
            .configure_mesh()
            .set_all_tick_mark_size(TICK_MARK_PX)
            .x_labels(6)
            .y_labels(6)
            .x_label_formatter(&|v| format!("{v:.1}"))
            .y_label_formatter(&|v| format!("{v:.1}"))
            .label_style(text(TICK_PX))
            .axis_desc_style(text(LABEL_PX))
            .bold_line_style(RGBColor(225, 225, 225).stroke_width(1))
            .light_line_style(TRANSPARENT)
            .x_desc(Metric::FEATURES[fx].score_name())
            .y_desc(Metric::FEATURES[fy].score_name())
            .draw()?;
        let (lo, hi) = self.scale;
        for elite in &self.elites {
            let at = (elite.features[fx], elite.features[fy]);
            chart.draw_series(std::iter::once(Circle::new(
                at,
                13,
                viridis((elite.s - lo) / (hi - lo)).filled(),
            )))?;
            chart.draw_series(std::iter::once(Circle::new(
                at,
                13,
                RGBColor(40, 40, 40).stroke_width(THIN_PX),
            )))?;
        }
        Ok(())
    }
}

impl Figure for ArchiveFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (3 * PANEL + BAR_W, HEADER_H + 2 * PANEL)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let body = titled(root, self.title)?;
        let (w, _) = body.dim_in_pixel();
        let (panels, bar) = body.split_horizontally(w - BAR_W);
        for (pair, area) in PAIRS.iter().zip(panels.split_evenly((2, 3))) {
            self.draw_panel(&area, *pair)?;
        }
        let bar = bar.margin(60, 150, 0, 0);
        draw_colour_bar(&bar, self.scale.0, self.scale.1, "biomimetism score S")
    }
}
