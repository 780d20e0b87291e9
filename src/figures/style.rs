//! The look shared by every figure: the embedded font, the Okabe-Ito palette for cases, the
//! viridis colour map for values, print sizes and text sizes, and the one function that draws a
//! figure into both a PNG and an SVG file.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{register_font, FontStyle, RGBColor, TextStyle};

use crate::stats::Summary;
use crate::{Error, Result};

/// Resolution of the PNG files: a 6 x 4 inch figure is 1800 x 1200 pixels.
pub const DPI: u32 = 300;

/// Text sizes in pixels at [`DPI`] (about 13, 10.5, 9 and 8 points).
pub(crate) const TITLE_PX: f64 = 54.0;
pub(crate) const LABEL_PX: f64 = 44.0;
pub(crate) const TICK_PX: f64 = 36.0;
pub(crate) const NOTE_PX: f64 = 32.0;
/// Length of the axis tick marks in pixels.
pub(crate) const TICK_MARK_PX: u32 = 12;

/// Line widths in pixels at [`DPI`].
pub(crate) const LINE_PX: u32 = 4;
pub(crate) const THIN_PX: u32 = 2;

/// The files a figure is written to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FigureFiles {
    /// The raster version, for the HTML report.
    pub png: PathBuf,
    /// The vector version, for print and the web.
    pub svg: PathBuf,
    /// The vector PDF, for journals and LaTeX.
    pub pdf: PathBuf,
}

/// Registers the bundled DejaVu Sans as plotters' `sans-serif`, once, so that text renders on a
/// machine without any system font.
fn ensure_fonts() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        let normal = register_font(
            "sans-serif",
            FontStyle::Normal,
            include_bytes!("../../assets/DejaVuSans.ttf"),
        );
        let bold = register_font(
            "sans-serif",
            FontStyle::Bold,
            include_bytes!("../../assets/DejaVuSans-Bold.ttf"),
        );
        normal.is_ok() && bold.is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(Error::Other("the bundled DejaVu Sans font could not be loaded".into()))
    }
}

/// Text of `px` pixels in the figure font.
pub(crate) fn text(px: f64) -> TextStyle<'static> {
    TextStyle::from(("sans-serif", px).into_font()).color(&BLACK)
}

/// Bold text of `px` pixels, for titles.
pub(crate) fn bold(px: f64) -> TextStyle<'static> {
    TextStyle::from(("sans-serif", px, FontStyle::Bold).into_font()).color(&BLACK)
}

/// The Okabe-Ito palette (Okabe & Ito 2008), safe for the common colour-vision deficiencies, in
/// the order cases take them: black first (the Control), yellow last (weak on white).
pub const OKABE_ITO: [RGBColor; 8] = [
    RGBColor(0, 0, 0),       // black
    RGBColor(230, 159, 0),   // orange
    RGBColor(86, 180, 233),  // sky blue
    RGBColor(0, 158, 115),   // bluish green
    RGBColor(0, 114, 178),   // blue
    RGBColor(213, 94, 0),    // vermillion
    RGBColor(204, 121, 167), // reddish purple
    RGBColor(240, 228, 66),  // yellow
];

/// The colour of the `index`-th case (cycling after eight).
pub fn case_colour(index: usize) -> RGBColor {
    OKABE_ITO[index % OKABE_ITO.len()]
}

/// Matplotlib's viridis sampled at 0, 0.1, ..., 1 (perceptually uniform, colour-blind-safe,
/// readable in grey scale).
const VIRIDIS: [(u8, u8, u8); 11] = [
    (0x44, 0x01, 0x54),
    (0x48, 0x24, 0x75),
    (0x41, 0x44, 0x87),
    (0x35, 0x5f, 0x8d),
    (0x2a, 0x78, 0x8e),
    (0x21, 0x91, 0x8c),
    (0x22, 0xa8, 0x84),
    (0x44, 0xbf, 0x70),
    (0x7a, 0xd1, 0x51),
    (0xbd, 0xdf, 0x26),
    (0xfd, 0xe7, 0x25),
];

/// The viridis colour of `t` in [0, 1] (clamped; NaN gives the low end).
pub fn viridis(t: f64) -> RGBColor {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let scaled = t * (VIRIDIS.len() - 1) as f64;
    let low = (scaled.floor() as usize).min(VIRIDIS.len() - 2);
    let frac = scaled - low as f64;
    let (a, b) = (VIRIDIS[low], VIRIDIS[low + 1]);
    let mix = |u: u8, v: u8| (u as f64 + (v as f64 - u as f64) * frac).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The result of drawing on a backend.
pub(crate) type DrawResult<DB> =
    std::result::Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// A validated figure that can draw itself on any plotters backend.
pub(crate) trait Figure {
    /// Canvas size in pixels at [`DPI`].
    fn size(&self) -> (u32, u32);
    /// Draws the whole figure on a white `root`.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB>;
}

/// Canvas size in pixels of a `width_in` x `height_in` inch figure.
pub(crate) fn inches(width_in: f64, height_in: f64) -> (u32, u32) {
    ((width_in * DPI as f64).round() as u32, (height_in * DPI as f64).round() as u32)
}

fn paint<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    figure: &impl Figure,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    figure.draw(root)?;
    root.present()
}

/// Draws `figure` to `dir/stem.png` and `dir/stem.svg`. Each file is written to a temporary file
/// first and renamed into place, so a failed drawing never leaves a half-written figure.
pub(crate) fn render(dir: &Path, stem: &str, figure: &impl Figure) -> Result<FigureFiles> {
    ensure_fonts()?;
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let files = FigureFiles {
        png: dir.join(format!("{stem}.png")),
        svg: dir.join(format!("{stem}.svg")),
        pdf: dir.join(format!("{stem}.pdf")),
    };
    let size = figure.size();

    // The image encoder picks the format from the extension, hence the suffix.
    let png_tmp = crate::atomic::temporary_beside(dir, ".png")?;
    {
        let root = BitMapBackend::new(png_tmp.path(), size).into_drawing_area();
        paint(&root, figure).map_err(|e| drawing_failed(&files.png, e))?;
    }
    png_tmp.persist(&files.png)?;

    let mut svg_text = String::new();
    {
        let root = SVGBackend::with_string(&mut svg_text, size).into_drawing_area();
        paint(&root, figure).map_err(|e| drawing_failed(&files.svg, e))?;
    }
    crate::atomic::write_atomic(&files.svg, svg_text.as_bytes())?;

    let mut pdf_content = String::new();
    {
        let root = super::pdf::PdfBackend::new(&mut pdf_content, size).into_drawing_area();
        paint(&root, figure).map_err(|e| drawing_failed(&files.pdf, e))?;
    }
    crate::atomic::write_atomic(&files.pdf, &super::pdf::pdf_document(&pdf_content, size, DPI))?;
    Ok(files)
}

fn drawing_failed(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Other(format!("{}: drawing the figure failed: {e}", path.display()))
}

/// What a legend entry shows beside its label.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Swatch {
    /// A line of the colour.
    Line,
    /// A filled square of the colour.
    Square,
    /// A filled dot of the colour.
    Dot,
}

/// Draws a one-row legend centred in `area` (`entries` as label, colour, swatch).
pub(crate) fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(String, RGBColor, Swatch)],
) -> DrawResult<DB> {
    let style = text(LABEL_PX);
    let swatch_w = 70;
    let gap = 20;
    let spacing = 60;
    let widths: Vec<i32> = entries
        .iter()
        .map(|(label, _, _)| {
            let (w, _) = area.estimate_text_size(label, &style).unwrap_or((0, 0));
            swatch_w + gap + w as i32
        })
        .collect();
    let total: i32 =
        widths.iter().sum::<i32>() + spacing * (entries.len().saturating_sub(1) as i32);
    let (w, h) = area.dim_in_pixel();
    let mut x = ((w as i32 - total) / 2).max(0);
    let y = h as i32 / 2;
    for ((label, colour, swatch), width) in entries.iter().zip(widths) {
        match swatch {
            Swatch::Line => area.draw(&PathElement::new(
                vec![(x, y), (x + swatch_w, y)],
                colour.stroke_width(LINE_PX + 2),
            ))?,
            Swatch::Square => area.draw(&Rectangle::new(
                [(x + 10, y - 25), (x + swatch_w - 10, y + 25)],
                colour.mix(0.6).filled(),
            ))?,
            Swatch::Dot => area.draw(&Circle::new((x + swatch_w / 2, y), 14, colour.filled()))?,
        }
        area.draw(&Text::new(
            label.clone(),
            (x + swatch_w + gap, y),
            style.pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
        x += width + spacing;
    }
    Ok(())
}

/// Draws a vertical viridis colour bar for values in `[lo, hi]` in `area`, labelled `label`.
pub(crate) fn draw_colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    lo: f64,
    hi: f64,
    label: &str,
) -> DrawResult<DB> {
    const BAR_PX: u32 = 70;
    const LABELS_PX: u32 = 210;
    let (w, _) = area.dim_in_pixel();
    let mut chart = ChartBuilder::on(area)
        .margin_top(20)
        .margin_bottom(20)
        .margin_left(w.saturating_sub(BAR_PX + LABELS_PX + 20) / 2)
        .margin_right(w.saturating_sub(BAR_PX + LABELS_PX + 20) / 2)
        .x_label_area_size(0)
        .y_label_area_size(0)
        .right_y_label_area_size(LABELS_PX)
        .build_cartesian_2d(0.0..1.0, lo..hi)?;
    let (_, bar_h) = chart.plotting_area().dim_in_pixel();
    let steps = (bar_h as usize).max(2);
    let span = hi - lo;
    chart.draw_series((0..steps).map(|k| {
        let a = lo + span * k as f64 / steps as f64;
        let b = lo + span * (k + 1) as f64 / steps as f64;
        Rectangle::new([(0.0, a), (1.0, b)], viridis((k as f64 + 0.5) / steps as f64).filled())
    }))?;
    let decimals = decimals_for(span / 5.0);
    chart
        .configure_mesh()
        .set_all_tick_mark_size(TICK_MARK_PX)
        .disable_mesh()
        .disable_x_axis()
        .y_labels(6)
        .y_label_style(text(TICK_PX))
        .y_label_formatter(&|v| format!("{v:.decimals$}"))
        .y_desc(label)
        .axis_desc_style(text(LABEL_PX))
        .draw()?;
    chart
        .plotting_area()
        .draw(&Rectangle::new([(0.0, lo), (1.0, hi)], BLACK.stroke_width(THIN_PX)))?;
    Ok(())
}

/// Height of the title strip at the top of every figure, in pixels.
pub(crate) const HEADER_H: u32 = 110;

/// Draws `title` centred in a strip at the top of `root` (shrunk to fit the width) and returns
/// the area below it.
pub(crate) fn titled<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> std::result::Result<DrawingArea<DB, Shift>, DrawingAreaErrorKind<DB::ErrorType>> {
    let (header, body) = root.split_vertically(HEADER_H);
    let (w, h) = header.dim_in_pixel();
    let (text_w, _) = header.estimate_text_size(title, &bold(TITLE_PX))?;
    let fit = (0.95 * w as f64 / text_w.max(1) as f64).min(1.0);
    header.draw(&Text::new(
        title.to_string(),
        (w as i32 / 2, h as i32 / 2),
        bold(TITLE_PX * fit).pos(Pos::new(HPos::Center, VPos::Center)),
    ))?;
    Ok(body)
}

/// Height of the caption strip above a panel, in pixels.
pub(crate) const CAPTION_H: u32 = 70;

/// Draws `caption` centred over a panel's plot (the part of `area` between `left_px` and
/// `right_px` from its edges) and returns the area below it. plotters' own caption centres on
/// the whole area, labels included, which looks off-centre.
pub(crate) fn panel_caption<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: &str,
    left_px: u32,
    right_px: u32,
) -> std::result::Result<DrawingArea<DB, Shift>, DrawingAreaErrorKind<DB::ErrorType>> {
    let (strip, body) = area.split_vertically(CAPTION_H);
    let (w, h) = strip.dim_in_pixel();
    let centre = (left_px as i32 + (w as i32 - right_px as i32)) / 2;
    strip.draw(&Text::new(
        caption.to_string(),
        (centre, h as i32 / 2 + 5),
        text(LABEL_PX).pos(Pos::new(HPos::Center, VPos::Center)),
    ))?;
    Ok(body)
}

/// Width of the y-label area of an arena panel, in pixels.
pub(crate) const ARENA_Y_AREA: u32 = 150;
/// Height of the x-label area of an arena panel, in pixels.
pub(crate) const ARENA_X_AREA: u32 = 110;

/// A chart with metre axes over the arena.
pub(crate) type ArenaChart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// An arena chart on `area` (a panel below its caption), with x and y axes in metres over
/// the arena (plus a small pad that keeps the corner ticks off the drawing). Shared by every
/// figure drawn in the arena, so their panels line up.
pub(crate) fn arena_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    arena: crate::data::Arena,
) -> std::result::Result<ArenaChart<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    let crate::data::Arena { width, height } = arena;
    let pad = 0.02 * width.max(height);
    let mut chart = ChartBuilder::on(area)
        .margin(15)
        .margin_top(5)
        .margin_right(30)
        .x_label_area_size(ARENA_X_AREA)
        .y_label_area_size(ARENA_Y_AREA)
        .build_cartesian_2d(-pad..width + pad, -pad..height + pad)?;
    let x_dec = decimals_for(width / 4.0);
    let y_dec = decimals_for(height / 4.0);
    chart
        .configure_mesh()
        .set_all_tick_mark_size(TICK_MARK_PX)
        .disable_mesh()
        .x_labels(5)
        .y_labels(5)
        .x_label_formatter(&|v| format!("{v:.x_dec$}"))
        .y_label_formatter(&|v| format!("{v:.y_dec$}"))
        .label_style(text(TICK_PX))
        .axis_desc_style(text(LABEL_PX))
        .x_desc("x (m)")
        .y_desc("y (m)")
        .draw()?;
    Ok(chart)
}

/// Number of decimals that tell apart ticks `step` apart.
pub(crate) fn decimals_for(step: f64) -> usize {
    if !(step.is_finite() && step > 0.0) {
        return 2;
    }
    (-step.log10().floor()).clamp(0.0, 6.0) as usize
}

/// A finite, non-empty range that holds every finite value of `values`, padded by `pad` of its
/// width on each side; `fallback` when there is no finite value, and a unit-wide range around a
/// constant.
pub(crate) fn padded_range(
    values: impl IntoIterator<Item = f64>,
    pad: f64,
    fallback: (f64, f64),
) -> (f64, f64) {
    let (lo, hi) = values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if lo > hi {
        return fallback;
    }
    if hi - lo <= f64::EPSILON * lo.abs().max(1.0) {
        let half = if lo == 0.0 { 0.5 } else { 0.1 * lo.abs() };
        return (lo - half, hi + half);
    }
    let width = hi - lo;
    (lo - pad * width, hi + pad * width)
}

/// Summary (quartiles, extremes, mean) of the finite values of `values`, skipping NaN and
/// infinities; `None` when there is none.
pub(crate) fn summary_of_finite(values: &[f64]) -> Option<Summary> {
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    Summary::of(&finite).ok()
}

/// Rows and columns of a grid of `n` panels: at most `max_cols` per row, rows as even as possible.
pub(crate) fn grid_shape(n: usize, max_cols: usize) -> (usize, usize) {
    let n = n.max(1);
    let rows = n.div_ceil(max_cols.max(1));
    (rows, n.div_ceil(rows))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_ends_are_the_matplotlib_ends() {
        assert_eq!(viridis(0.0), RGBColor(0x44, 0x01, 0x54));
        assert_eq!(viridis(1.0), RGBColor(0xfd, 0xe7, 0x25));
        assert_eq!(viridis(0.5), RGBColor(0x21, 0x91, 0x8c));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
        assert_eq!(viridis(7.0), viridis(1.0));
    }

    #[test]
    fn viridis_interpolates_between_samples() {
        // Halfway between samples 0 and 1.
        assert_eq!(viridis(0.05), RGBColor(0x46, 0x13, 0x65));
    }

    #[test]
    fn summary_of_finite_skips_nan_and_infinities() {
        let s = summary_of_finite(&[4.0, f64::NAN, 1.0, f64::INFINITY, 3.0, 2.0]).expect("values");
        assert_eq!((s.n, s.q1, s.median, s.q3, s.min, s.max), (4, 1.75, 2.5, 3.25, 1.0, 4.0));
        assert!(summary_of_finite(&[f64::NAN]).is_none());
        assert!(summary_of_finite(&[]).is_none());
    }

    #[test]
    fn padded_range_handles_constant_empty_and_nan() {
        assert_eq!(padded_range([f64::NAN], 0.1, (0.0, 1.0)), (0.0, 1.0));
        let (lo, hi) = padded_range([2.0, 2.0], 0.1, (0.0, 1.0));
        assert!((lo - 1.8).abs() < 1e-12 && (hi - 2.2).abs() < 1e-12);
        assert_eq!(padded_range([0.0], 0.1, (0.0, 1.0)), (-0.5, 0.5));
        assert_eq!(padded_range([0.0, f64::NAN, 10.0], 0.1, (0.0, 1.0)), (-1.0, 11.0));
    }

    #[test]
    fn grid_shape_balances_rows() {
        assert_eq!(grid_shape(1, 3), (1, 1));
        assert_eq!(grid_shape(3, 3), (1, 3));
        assert_eq!(grid_shape(4, 3), (2, 2));
        assert_eq!(grid_shape(5, 3), (2, 3));
        assert_eq!(grid_shape(7, 3), (3, 3));
    }

    #[test]
    fn decimals_follow_the_tick_step() {
        assert_eq!(decimals_for(0.25), 1);
        assert_eq!(decimals_for(0.02), 2);
        assert_eq!(decimals_for(5.0), 0);
        assert_eq!(decimals_for(f64::NAN), 2);
    }
}
