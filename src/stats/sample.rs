//! Reading a sample of numbers from a file, for `shoal compare` (docs/model.md section 8).

use std::path::Path;

use crate::{DataError, Error, Result};

/// Reads a sample of finite numbers from `path`.
///
/// Without `column`, the file holds one number a line; blank lines and `#` comments (whole lines
/// or the rest of a line) are skipped. With `column`, the file is a CSV with a header row and the
/// sample is the named column (`#` lines are comments there too). Errors name the file, the line
/// and what was expected; a file without any value is an error.
pub fn read_sample(path: &Path, column: Option<&str>) -> Result<Vec<f64>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let values = match column {
        None => read_lines(path, &text)?,
        Some(name) => read_csv_column(path, &text, name)?,
    };
    if values.is_empty() {
        let what = match column {
            None => "no number found; expected one number a line".to_string(),
            Some(name) => format!("column `{name}` has no rows; expected at least one number"),
        };
        return Err(Error::Data(DataError::file(path, what)));
    }
    Ok(values)
}

fn read_lines(path: &Path, text: &str) -> Result<Vec<f64>> {
    let mut values = Vec::new();
    for (index, line) in text.lines().enumerate() {
        let content = line.split('#').next().unwrap_or("").trim();
        if content.is_empty() {
            continue;
        }
        let line_number = index as u64 + 1;
        values.push(parse_number(content).map_err(|expected| {
            Error::Data(DataError::line(
                path,
                line_number,
                format!("found `{content}`; {expected}"),
            ))
        })?);
    }
    Ok(values)
}

fn read_csv_column(path: &Path, text: &str, name: &str) -> Result<Vec<f64>> {
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let csv_error = |e: csv::Error| {
        let line = e.position().map_or(0, |p| p.line());
        Error::Data(DataError::line(path, line, format!("malformed CSV: {e}")))
    };
    let headers = reader.headers().map_err(csv_error)?.clone();
    let Some(position) = headers.iter().position(|h| h == name) else {
        let found: Vec<&str> = headers.iter().collect();
        return Err(Error::Data(DataError::line(
            path,
            1,
            format!("no column `{name}` in the header; found: {}", found.join(", ")),
        )));
    };
    let mut values = Vec::new();
    for record in reader.records() {
        let record = record.map_err(csv_error)?;
        let line = record.position().map_or(0, |p| p.line());
        let field = record.get(position).ok_or_else(|| {
            Error::Data(DataError::line(
                path,
                line,
                format!("the row has {} fields; expected column `{name}`", record.len()),
            ))
        })?;
        values.push(parse_number(field).map_err(|expected| {
            Error::Data(DataError::line(
                path,
                line,
                format!("column `{name}`: found `{field}`; {expected}"),
            ))
        })?);
    }
    Ok(values)
}

/// Parses one finite number, or says what was expected.
fn parse_number(text: &str) -> std::result::Result<f64, &'static str> {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err("expected a finite number, not NaN or infinity"),
        Err(_) => Err("expected a number"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn file_with(text: &str) -> tempfile::NamedTempFile {
        let mut file = tempfile::NamedTempFile::new().unwrap();
        file.write_all(text.as_bytes()).unwrap();
        file
    }

    #[test]
    fn one_number_a_line_skips_blanks_and_comments() {
        let file = file_with("# best S per run\n0.5\n\n  0.25  # run 2\n1e-1\n");
        assert_eq!(read_sample(file.path(), None).unwrap(), vec![0.5, 0.25, 0.1]);
    }

    #[test]
    fn a_bad_line_is_named_with_what_was_expected() {
        let file = file_with("0.5\n\nabc\n");
        let err = read_sample(file.path(), None).unwrap_err().to_string();
        assert!(
            err.contains("line 3") && err.contains("`abc`") && err.contains("a number"),
            "{err}"
        );
        let file = file_with("0.5\nnan\n");
        let err = read_sample(file.path(), None).unwrap_err().to_string();
        assert!(err.contains("line 2") && err.contains("finite"), "{err}");
    }

    #[test]
    fn csv_column_is_read_by_name() {
        let file = file_with("run,best_s\n0,0.75\n# skipped\n1, 0.5\n");
        assert_eq!(read_sample(file.path(), Some("best_s")).unwrap(), vec![0.75, 0.5]);
    }

    #[test]
    fn missing_csv_column_lists_the_header() {
        let file = file_with("run,best_s\n0,0.75\n");
        let err = read_sample(file.path(), Some("score")).unwrap_err().to_string();
        assert!(
            err.contains("line 1") && err.contains("`score`") && err.contains("run, best_s"),
            "{err}"
        );
    }

    #[test]
    fn bad_csv_field_names_its_line() {
        let file = file_with("run,best_s\n0,0.75\n1,\n");
        let err = read_sample(file.path(), Some("best_s")).unwrap_err().to_string();
        assert!(err.contains("line 3") && err.contains("best_s"), "{err}");
    }

    #[test]
    fn a_file_without_values_is_an_error() {
        let file = file_with("# nothing\n\n");
        let err = read_sample(file.path(), None).unwrap_err().to_string();
        assert!(err.contains("no number"), "{err}");
    }

    #[test]
    fn a_missing_file_is_an_io_error_naming_it() {
        let err = read_sample(Path::new("/nonexistent/sample.txt"), None).unwrap_err();
        assert!(matches!(err, Error::Io { .. }));
        assert!(err.to_string().contains("/nonexistent/sample.txt"));
    }
}
