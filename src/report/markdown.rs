//! Writes a [`Document`] as CommonMark (GitHub-flavoured tables), figures linked relatively.

use std::fmt::Write;
use std::path::Path;

use super::document::{Align, Block, Document};

/// Escapes text so that Markdown shows it literally, on one line (so it is also safe in a table
/// cell).
pub(crate) fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '\\' | '`' | '*' | '_' | '[' | ']' | '<' | '>' | '|' | '#' | '!' | '~' => {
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
                let _ = writeln!(out, "{}", escape(text));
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
    fn destinations_are_bracketed_with_forward_slashes() {
        assert_eq!(destination(Path::new("figures/my fig.png")), "<figures/my fig.png>");
        assert_eq!(destination(Path::new("a<b>.png")), "<a%3Cb%3E.png>");
    }
}
