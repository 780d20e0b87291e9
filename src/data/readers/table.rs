//! A whole CSV file as header and rows with their line numbers, and the cell parsers every CSV
//! reader shares, so that all of them give the same messages for the same faults.

use std::path::{Path, PathBuf};

use crate::error::{DataError, Error, Result};

/// A CSV file read whole: tracker exports are small enough, and messages need line numbers.
#[derive(Debug)]
pub(super) struct CsvTable {
    /// The file (for messages).
    pub path: PathBuf,
    /// Header cells, trimmed.
    pub header: Vec<String>,
    /// Data rows, each as long as the header.
    pub rows: Vec<CsvRow>,
}

/// One data row and the 1-based line it starts on.
#[derive(Debug)]
pub(super) struct CsvRow {
    /// 1-based line number in the file.
    pub line: u64,
    /// Cells, trimmed.
    pub cells: Vec<String>,
}

impl CsvTable {
    /// Reads `path`; `expected` describes the format for messages (e.g. "a TRex CSV export").
    /// Refuses empty files, binary files, files with a header but no rows and ragged rows.
    pub fn read(path: &Path, expected: &str) -> Result<CsvTable> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        if bytes.iter().all(u8::is_ascii_whitespace) {
            return Err(DataError::file(path, format!("file is empty; expected {expected}")).into());
        }
        check_text(path, &bytes, expected)?;
        let bytes = unix_line_ends(bytes);
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(bytes.as_slice());
        let mut records = reader.records();
        let header: Vec<String> = match records.next() {
            Some(Ok(record)) => record.iter().map(str::to_owned).collect(),
            Some(Err(e)) => return Err(csv_error(path, &e, expected)),
            None => {
                return Err(
                    DataError::file(path, format!("file is empty; expected {expected}")).into()
                )
            }
        };
        let mut rows = Vec::new();
        for record in records {
            let record = record.map_err(|e| csv_error(path, &e, expected))?;
            let line = record.position().map_or(0, |p| p.line());
            let mut cells: Vec<String> = record.iter().map(str::to_owned).collect();
            // Some exporters end every data line with a comma; accept one empty trailing cell.
            if cells.len() == header.len() + 1 && cells.last().is_some_and(String::is_empty) {
                cells.pop();
            }
            if cells.len() != header.len() {
                return Err(DataError::line(
                    path,
                    line,
                    format!("{} fields, but the header has {}", cells.len(), header.len()),
                )
                .into());
            }
            rows.push(CsvRow { line, cells });
        }
        if rows.is_empty() {
            return Err(DataError::line(
                path,
                2,
                format!("no data rows after the header; expected {expected}"),
            )
            .into());
        }
        Ok(CsvTable { path: path.to_path_buf(), header, rows })
    }

    /// Index of the first column named exactly `name` (case-insensitive).
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h.eq_ignore_ascii_case(name))
    }

    /// Index of the column named `name`, or an error that lists the header.
    pub fn require_column(&self, name: &str) -> Result<usize> {
        self.column(name).ok_or_else(|| self.missing_column(&format!("`{name}`")))
    }

    /// The error for a missing column described by `what`.
    pub fn missing_column(&self, what: &str) -> Error {
        DataError::line(
            &self.path,
            1,
            format!("no column {what} in the header `{}`", self.header.join(",")),
        )
        .into()
    }

    /// Cell `column` of `row` as a coordinate (see [`parse_coordinate`]).
    pub fn coordinate(&self, row: &CsvRow, column: usize) -> Result<f64> {
        parse_coordinate(&self.path, row.line, &self.header[column], &row.cells[column])
    }

    /// Cell `column` of `row` as a frame number (see [`parse_frame`]).
    pub fn frame(&self, row: &CsvRow, column: usize) -> Result<i64> {
        parse_frame(&self.path, row.line, &self.header[column], &row.cells[column])
    }
}

/// The text with every line ending as `\n`: the csv crate counts lines by `\n` alone, so CRLF
/// files (3D-ZeF's) and CR-only files (old Mac exports) would get wrong line numbers.
fn unix_line_ends(bytes: Vec<u8>) -> Vec<u8> {
    if !bytes.contains(&b'\r') {
        return bytes;
    }
    let mut out = Vec::with_capacity(bytes.len());
    let mut k = 0;
    while k < bytes.len() {
        match bytes[k] {
            b'\r' if bytes.get(k + 1) == Some(&b'\n') => {}
            b'\r' => out.push(b'\n'),
            b => out.push(b),
        }
        k += 1;
    }
    out
}

/// A coordinate cell: a number, with an empty cell, `nan` or `inf` (any case) meaning missing.
pub(super) fn parse_coordinate(path: &Path, line: u64, column: &str, text: &str) -> Result<f64> {
    if text.is_empty() {
        return Ok(f64::NAN);
    }
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Ok(f64::NAN),
        Err(_) => Err(DataError::line(
            path,
            line,
            format!(
                "column `{column}`: `{text}` is not a number (expected a number or an empty cell)"
            ),
        )
        .into()),
    }
}

/// A frame-number cell: an integer (an integral float such as `12.0` is accepted, since some
/// exporters write every column as float).
pub(super) fn parse_frame(path: &Path, line: u64, column: &str, text: &str) -> Result<i64> {
    if let Ok(v) = text.parse::<i64>() {
        return Ok(v);
    }
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() && v.fract() == 0.0 && v.abs() < 9.0e15 => Ok(v as i64),
        _ => Err(DataError::line(
            path,
            line,
            format!("column `{column}`: `{text}` is not a frame number (expected an integer)"),
        )
        .into()),
    }
}

/// Refuses binary content, naming what the file looks like when its magic bytes say so.
pub(super) fn check_text(path: &Path, bytes: &[u8], expected: &str) -> Result<()> {
    let binary_at =
        bytes.iter().position(|&b| b == 0).or_else(|| match std::str::from_utf8(bytes) {
            Ok(_) => None,
            Err(e) => Some(e.valid_up_to()),
        });
    let Some(at) = binary_at else { return Ok(()) };
    let looks_like =
        magic_name(bytes).map(|name| format!(" (it looks like {name})")).unwrap_or_default();
    Err(DataError::file(
        path,
        format!("not a text file: binary content at byte {at}{looks_like}; expected {expected}"),
    )
    .into())
}

/// What a file's first bytes say it is, for messages about a wrong format.
pub(super) fn magic_name(bytes: &[u8]) -> Option<&'static str> {
    if bytes.starts_with(b"PK\x03\x04") || bytes.starts_with(b"PK\x05\x06") {
        Some("a zip archive such as an .npz")
    } else if bytes.starts_with(b"\x93NUMPY") {
        Some("a NumPy .npy file")
    } else if bytes.starts_with(b"\x89HDF\r\n\x1a\n") {
        Some("an HDF5 file")
    } else {
        None
    }
}

/// A csv-crate error as a [`DataError`] with its line.
fn csv_error(path: &Path, error: &csv::Error, expected: &str) -> Error {
    let line = error.position().map_or(0, |p| p.line());
    DataError::line(path, line, format!("unreadable CSV ({error}); expected {expected}")).into()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coordinate_gaps_are_empty_nan_or_inf() {
        let p = Path::new("f.csv");
        assert!(parse_coordinate(p, 2, "x", "").unwrap().is_nan());
        assert!(parse_coordinate(p, 2, "x", "nan").unwrap().is_nan());
        assert!(parse_coordinate(p, 2, "x", "NaN").unwrap().is_nan());
        assert!(parse_coordinate(p, 2, "x", "inf").unwrap().is_nan());
        assert!(parse_coordinate(p, 2, "x", "-inf").unwrap().is_nan());
        assert_eq!(parse_coordinate(p, 2, "x", "-1.5e2").unwrap(), -150.0);
    }

    #[test]
    fn coordinate_error_names_line_column_and_text() {
        let e = parse_coordinate(Path::new("f.csv"), 7, "x", "abc").unwrap_err().to_string();
        assert!(e.contains("f.csv: line 7") && e.contains("`x`") && e.contains("`abc`"), "{e}");
    }

    #[test]
    fn frame_accepts_integral_floats_only() {
        let p = Path::new("f.csv");
        assert_eq!(parse_frame(p, 2, "frame", "12").unwrap(), 12);
        assert_eq!(parse_frame(p, 2, "frame", "12.0").unwrap(), 12);
        assert!(parse_frame(p, 2, "frame", "12.5").is_err());
        assert!(parse_frame(p, 2, "frame", "nan").is_err());
        assert!(parse_frame(p, 2, "frame", "").is_err());
    }

    #[test]
    fn line_numbers_count_crlf_and_cr_only_line_ends() {
        let dir = tempfile::tempdir().unwrap();
        for end in ["\n", "\r\n", "\r"] {
            let text = ["frame,x", "0,1", "1,2", "2,abc", ""].join(end);
            let path = dir.path().join("t.csv");
            std::fs::write(&path, text).unwrap();
            let table = CsvTable::read(&path, "a CSV").unwrap();
            let lines: Vec<u64> = table.rows.iter().map(|r| r.line).collect();
            assert_eq!(lines, vec![2, 3, 4], "line end {end:?}");
            let e = table.coordinate(&table.rows[2], 1).unwrap_err().to_string();
            assert!(e.contains("line 4"), "{end:?}: {e}");
        }
    }

    #[test]
    fn binary_content_is_named() {
        let e =
            check_text(Path::new("a.csv"), b"PK\x03\x04\x00\x01", "a CSV").unwrap_err().to_string();
        assert!(e.contains("not a text file") && e.contains("npz"), "{e}");
    }
}
