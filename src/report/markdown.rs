//! Writes a [`Document`] as CommonMark (GitHub-flavoured tables), figures linked relatively.

use std::fmt::Write;
use std::path::Path;

use super::document::{Align, Block, Document};

/// Escapes text so that Markdown shows it literally, on one line: safe inside a table cell, a
/// heading or a link text.
pub(crate) fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            // Enough to stop emphasis, code, links, raw HTML and table cells (`]` and `!` are
            // harmless once `[` is escaped).
            '\\' | '`' | '*' | '_' | '[' | '<' | '>' | '|' | '~' => {
                out.push('\\');
                out.push(c);
            }
            '&' => out.push_str("&amp;"),
            '\n' | '\r' => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// Escapes text that opens a paragraph: as [`escape`], and it starts no heading, list or
/// thematic break (`# x`, `- x`, `+ x`, `1. x`, `---`).
pub(crate) fn escape_paragraph(text: &str) -> String {
    let escaped = escape(text.trim_start());
    let digits = escaped.len() - escaped.trim_start_matches(|c: char| c.is_ascii_digit()).len();
    let marker = if escaped.starts_with(['#', '-', '+', '=']) {
        Some(0)
    } else if (1..=9).contains(&digits)
        && escaped[digits..].starts_with(['.', ')'])
        && escaped[digits + 1..].chars().next().is_none_or(char::is_whitespace)
    {
        Some(digits)
    } else {
        None
    };
    match marker {
        Some(at) => format!("{}\\{}", &escaped[..at], &escaped[at..]),
        None => escaped,
    }
}

/// A link destination for a relative path: forward slashes, in angle brackets (CommonMark allows
/// spaces and parentheses there).
fn destination(path: &Path) -> String {
    let path = path.to_string_lossy().replace('\\', "/");
    let mut out = String::from("<");
    for c in path.chars() {
        match c {
            '<' | '>' | '\n' | '\r' => {
                let _ = write!(out, "%{:02X}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('>');
    out
}

/// The Markdown text of `document`.
pub(crate) fn write(document: &Document) -> String {
    let mut out = format!("# {}\n", escape(&document.title));
    for block in &document.blocks {
        out.push('\n');
        match block {
            Block::Heading { level, text } => {
                let _ = writeln!(out, "{} {}", "#".repeat(*level as usize), escape(text));
            }
            Block::Paragraph(text) => {
                let _ = writeln!(out, "{}", escape_paragraph(text));
            }
            Block::Warning(text) => {
                let _ = writeln!(out, "> **Warning.** {}", escape(text));
            }
            Block::Table { columns, rows } => {
                let header: Vec<String> = columns.iter().map(|(name, _)| escape(name)).collect();
                let _ = writeln!(out, "| {} |", header.join(" | "));
                let rule: Vec<&str> = columns
                    .iter()
                    .map(|(_, align)| match align {
                        Align::Left => ":---",
                        Align::Right => "---:",
                    })
                    .collect();
                let _ = writeln!(out, "| {} |", rule.join(" | "));
                for row in rows {
                    let cells: Vec<String> = row.iter().map(|c| escape(c)).collect();
                    let _ = writeln!(out, "| {} |", cells.join(" | "));
                }
            }
            Block::Figure { number, caption, path } => {
                let _ = writeln!(out, "![{}]({})", escape(caption), destination(path));
                out.push('\n');
                let _ = writeln!(out, "*Figure {number}.* {}", escape(caption));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escape_keeps_markup_literal_and_on_one_line() {
        assert_eq!(escape("a|b"), "a\\|b");
        assert_eq!(escape("*bold* <i>"), "\\*bold\\* \\<i\\>");
        assert_eq!(escape("two\nlines"), "two lines");
        assert_eq!(escape("R&D"), "R&amp;D");
    }

    #[test]
    fn paragraphs_start_no_heading_or_list() {
        assert_eq!(escape_paragraph("# not a heading"), "\\# not a heading");
        assert_eq!(escape_paragraph("- not a list"), "\\- not a list");
        assert_eq!(escape_paragraph("12. not a list"), "12\\. not a list");
        assert_eq!(escape_paragraph("12.5 mm, a - b"), "12.5 mm, a - b");
        assert_eq!(escape_paragraph("  *x*"), "\\*x\\*");
    }

    #[test]
    fn destinations_are_bracketed_with_forward_slashes() {
        assert_eq!(destination(Path::new("figures/my fig.png")), "<figures/my fig.png>");
        assert_eq!(destination(Path::new("a<b>.png")), "<a%3Cb%3E.png>");
    }
}
