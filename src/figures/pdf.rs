//! A small vector PDF backend for plotters, so that every figure is also written as PDF (for
//! journals and LaTeX) without a PDF or SVG-rendering dependency: lines, rectangles, polygons
//! and circles become PDF paths, and text is set in the standard Helvetica fonts (every PDF
//! reader has them, so nothing is embedded).
//!
//! Pixel coordinates are kept (one PDF unit per pixel at the figures' 300 dpi, scaled to points
//! by the page's transformation), and the page is a single uncompressed content stream, so the
//! file is deterministic. Transparency is approximated by blending with the white background,
//! which is exact for the figures' translucent fills drawn on white.

use std::fmt::Write as _;

use plotters::style::text_anchor::{HPos, VPos};
use plotters::style::{FontStyle, FontTransform};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
};

/// The PDF backend: draws into a content stream held by the caller, which [`pdf_document`]
/// then wraps into the file (as the SVG backend writes into a caller's string).
pub(crate) struct PdfBackend<'a> {
    size: (u32, u32),
    content: &'a mut String,
}

/// Never produced: drawing into memory cannot fail.
#[derive(Debug)]
pub(crate) struct PdfError;

impl std::fmt::Display for PdfError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("PDF drawing error")
    }
}

impl std::error::Error for PdfError {}

type DrawResult = Result<(), DrawingErrorKind<PdfError>>;

/// A colour blended with white by its alpha, as PDF `r g b` in [0, 1].
fn rgb(color: BackendColor) -> (f64, f64, f64) {
    let a = color.alpha.clamp(0.0, 1.0);
    let blend = |c: u8| (c as f64 * a + 255.0 * (1.0 - a)) / 255.0;
    (blend(color.rgb.0), blend(color.rgb.1), blend(color.rgb.2))
}

/// A PDF literal string in WinAnsiEncoding: ASCII as is, Latin-1 and a few punctuation marks
/// by their codes, anything else as `?`.
fn pdf_string(text: &str) -> String {
    let mut out = String::from("(");
    for c in text.chars() {
        let code: u32 = match c {
            '–' => 0o226,
            '—' => 0o227,
            '‘' => 0o221,
            '’' => 0o222,
            '“' => 0o223,
            '”' => 0o224,
            '•' => 0o225,
            c if (c as u32) < 0x20 => ' ' as u32,
            c if (c as u32) < 0x100 => c as u32,
            _ => '?' as u32,
        };
        match code {
            0x28 | 0x29 | 0x5c => {
                out.push('\\');
                out.push(code as u8 as char);
            }
            0x20..=0x7e => out.push(code as u8 as char),
            _ => {
                let _ = write!(out, "\\{code:03o}");
            }
        }
    }
    out.push(')');
    out
}

impl<'a> PdfBackend<'a> {
    /// A page of `size` pixels drawn into `content` (emptied first).
    pub(crate) fn new(content: &'a mut String, size: (u32, u32)) -> PdfBackend<'a> {
        content.clear();
        // A white background; round caps and joins as the other backends draw.
        let _ = writeln!(content, "1 1 1 rg 0 0 {} {} re f", size.0, size.1);
        let _ = writeln!(content, "1 J 1 j");
        PdfBackend { size, content }
    }

    fn stroke_style(&mut self, color: BackendColor, width: u32) {
        let (r, g, b) = rgb(color);
        let _ = writeln!(self.content, "{r:.4} {g:.4} {b:.4} RG {} w", width.max(1));
    }

    fn fill_style(&mut self, color: BackendColor) {
        let (r, g, b) = rgb(color);
        let _ = writeln!(self.content, "{r:.4} {g:.4} {b:.4} rg");
    }

    fn path(&mut self, points: impl IntoIterator<Item = BackendCoord>) -> usize {
        let mut count = 0;
        for (k, (x, y)) in points.into_iter().enumerate() {
            let op = if k == 0 { "m" } else { "l" };
            let _ = writeln!(self.content, "{x} {y} {op}");
            count += 1;
        }
        count
    }
}

/// The whole PDF file of a drawing `content` of `size` pixels at `dpi`: catalog, one page, its
/// content and the two Helvetica fonts.
pub(crate) fn pdf_document(content: &str, size: (u32, u32), dpi: u32) -> Vec<u8> {
    {
        let scale = 72.0 / dpi as f64;
        let (w, h) = (size.0 as f64 * scale, size.1 as f64 * scale);
        // Flip y and scale pixels to points around the drawing.
        let stream = format!("q {scale:.6} 0 0 {neg:.6} 0 {h:.4} cm\n{content}Q\n", neg = -scale);
        let objects = [
            "<< /Type /Catalog /Pages 2 0 R >>".to_string(),
            "<< /Type /Pages /Kids [3 0 R] /Count 1 >>".to_string(),
            format!(
                "<< /Type /Page /Parent 2 0 R /MediaBox [0 0 {w:.4} {h:.4}] /Contents 4 0 R \
                 /Resources << /Font << /F1 5 0 R /F2 6 0 R >> >> >>"
            ),
            format!("<< /Length {} >>\nstream\n{stream}endstream", stream.len()),
            "<< /Type /Font /Subtype /Type1 /BaseFont /Helvetica /Encoding /WinAnsiEncoding >>"
                .to_string(),
            "<< /Type /Font /Subtype /Type1 /BaseFont /Helvetica-Bold /Encoding /WinAnsiEncoding >>"
                .to_string(),
        ];
        let mut out = String::from("%PDF-1.4\n");
        let mut offsets = Vec::new();
        for (k, body) in objects.iter().enumerate() {
            offsets.push(out.len());
            let _ = write!(out, "{} 0 obj\n{body}\nendobj\n", k + 1);
        }
        let xref = out.len();
        let _ = write!(out, "xref\n0 {}\n0000000000 65535 f \n", objects.len() + 1);
        for o in offsets {
            let _ = writeln!(out, "{o:010} 00000 n ");
        }
        let _ = write!(
            out,
            "trailer\n<< /Size {} /Root 1 0 R >>\nstartxref\n{xref}\n%%EOF\n",
            objects.len() + 1
        );
        out.into_bytes()
    }
}

impl DrawingBackend for PdfBackend<'_> {
    type ErrorType = PdfError;

    fn get_size(&self) -> (u32, u32) {
        self.size
    }

    fn ensure_prepared(&mut self) -> DrawResult {
        Ok(())
    }

    fn present(&mut self) -> DrawResult {
        Ok(())
    }

    fn draw_pixel(&mut self, (x, y): BackendCoord, color: BackendColor) -> DrawResult {
        if color.alpha > 0.0 {
            self.fill_style(color);
            let _ = writeln!(self.content, "{x} {y} 1 1 re f");
        }
        Ok(())
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> DrawResult {
        if style.color().alpha > 0.0 {
            self.stroke_style(style.color(), style.stroke_width());
            self.path([from, to]);
            self.content.push_str("S\n");
        }
        Ok(())
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        (x0, y0): BackendCoord,
        (x1, y1): BackendCoord,
        style: &S,
        fill: bool,
    ) -> DrawResult {
        if style.color().alpha <= 0.0 {
            return Ok(());
        }
        let (x, y, w, h) = (x0.min(x1), y0.min(y1), (x1 - x0).abs(), (y1 - y0).abs());
        if fill {
            self.fill_style(style.color());
            // Filled pixels include both corners, as in the bitmap backend.
            let _ = writeln!(self.content, "{x} {y} {} {} re f", w + 1, h + 1);
        } else {
            self.stroke_style(style.color(), style.stroke_width());
            let _ = writeln!(self.content, "{x} {y} {w} {h} re S");
        }
        Ok(())
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> DrawResult {
        if style.color().alpha > 0.0 {
            self.stroke_style(style.color(), style.stroke_width());
            if self.path(path) > 0 {
                self.content.push_str("S\n");
            }
        }
        Ok(())
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        (cx, cy): BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> DrawResult {
        if style.color().alpha <= 0.0 {
            return Ok(());
        }
        // Four cubic Bezier arcs; k = 4 (sqrt 2 - 1) / 3.
        let (x, y, r) = (cx as f64, cy as f64, radius as f64);
        let k = 0.552_284_749_8 * r;
        let _ = writeln!(
            self.content,
            "{} {y} m {} {} {} {} {x} {} c {} {} {} {} {} {y} c {} {} {} {} {x} {} c {} {} {} {} {} {y} c",
            x + r,
            x + r, y + k, x + k, y + r, y + r,
            x - k, y + r, x - r, y + k, x - r,
            x - r, y - k, x - k, y - r, y - r,
            x + k, y - r, x + r, y - k, x + r,
        );
        if fill {
            self.fill_style(style.color());
            self.content.push_str("f\n");
        } else {
            self.stroke_style(style.color(), style.stroke_width());
            self.content.push_str("S\n");
        }
        Ok(())
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> DrawResult {
        if style.color().alpha > 0.0 {
            self.fill_style(style.color());
            if self.path(vert) > 0 {
                self.content.push_str("h f\n");
            }
        }
        Ok(())
    }

    fn draw_text<TStyle: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &TStyle,
        (x, y): BackendCoord,
    ) -> DrawResult {
        let color = style.color();
        if color.alpha <= 0.0 || text.is_empty() {
            return Ok(());
        }
        // The size the SVG backend gives the same text, and its width measured in the
        // figures' own font, which Helvetica approximates.
        let size = style.size() / 1.24;
        let width = style
            .layout_box(text)
            .map(|((x0, _), (x1, _))| (x1 - x0) as f64 / 1.24)
            .unwrap_or(0.5 * size * text.chars().count() as f64);
        let dx = match style.anchor().h_pos {
            HPos::Left => 0.0,
            HPos::Center => -width / 2.0,
            HPos::Right => -width,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0.76 * size,
            VPos::Center => 0.26 * size,
            VPos::Bottom => -0.26 * size,
        };
        // Glyph space to pixels (y down): the baseline direction and the glyphs' up direction.
        let ((ax, ay), (bx, by)) = match style.transform() {
            FontTransform::Rotate90 => ((0.0, 1.0), (1.0, 0.0)),
            FontTransform::Rotate180 => ((-1.0, 0.0), (0.0, 1.0)),
            FontTransform::Rotate270 => ((0.0, -1.0), (-1.0, 0.0)),
            _ => ((1.0, 0.0), (0.0, -1.0)),
        };
        // The offsets are along the baseline (dx) and downwards from the glyphs' top (dy).
        let (ox, oy) = (x as f64 + dx * ax - dy * bx, y as f64 + dx * ay - dy * by);
        let font = if matches!(style.style(), FontStyle::Bold) { "F2" } else { "F1" };
        let (r, g, b) = rgb(color);
        let _ = writeln!(
            self.content,
            "BT /{font} {size:.3} Tf {r:.4} {g:.4} {b:.4} rg {ax} {ay} {bx} {by} {ox:.3} {oy:.3} Tm \
             {} Tj ET",
            pdf_string(text)
        );
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::prelude::*;

    #[test]
    fn strings_escape_parentheses_and_encode_latin1() {
        assert_eq!(pdf_string("a(b)\\c"), "(a\\(b\\)\\\\c)");
        assert_eq!(pdf_string("0.80–0.83 ×"), "(0.80\\2260.83 \\327)");
        assert_eq!(pdf_string("σ"), "(?)");
    }

    #[test]
    fn a_drawing_is_a_well_formed_pdf_whose_xref_points_at_its_objects() {
        let mut content = String::new();
        {
            let root = PdfBackend::new(&mut content, (300, 150)).into_drawing_area();
            root.draw(&Rectangle::new([(10, 10), (100, 50)], RED.filled())).unwrap();
            root.draw(&Circle::new((150, 75), 20, Color::stroke_width(&BLUE, 2))).unwrap();
            root.draw(&PathElement::new(vec![(0, 0), (300, 150)], BLACK)).unwrap();
        }
        let bytes = pdf_document(&content, (300, 150), 300);
        let text = String::from_utf8(bytes.clone()).unwrap();
        assert!(text.starts_with("%PDF-1.4\n") && text.ends_with("%%EOF\n"));
        // 300 x 150 pixels at 300 dpi are 72 x 36 points.
        assert!(text.contains("/MediaBox [0 0 72.0000 36.0000]"), "{text}");
        assert!(text.contains("1.0000 0.0000 0.0000 rg"), "red fill: {text}");
        let start: usize =
            text.rsplit("startxref\n").next().unwrap().lines().next().unwrap().parse().unwrap();
        assert!(text[start..].starts_with("xref\n0 7\n"));
        for (k, line) in text[start..].lines().skip(3).take(6).enumerate() {
            let offset: usize = line[..10].parse().unwrap();
            assert!(text[offset..].starts_with(&format!("{} 0 obj", k + 1)), "object {}", k + 1);
        }
        let length: usize =
            text.split("/Length ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
        let begin = text.find(">>\nstream\n").unwrap() + ">>\nstream\n".len();
        let stream = &text[begin..];
        assert_eq!(&stream[length..length + 9], "endstream");
    }
}
