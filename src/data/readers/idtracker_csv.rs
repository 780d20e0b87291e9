//! idtracker.ai wide CSV (`trajectories_csv/trajectories.csv`): `time,x1,y1,...,xN,yN`, one row
//! per frame, `nan` for gaps. For one animal idtracker.ai squeezes the array and writes
//! `time,trajectories1,trajectories2`. The frame rate comes from `attributes.json` beside the
//! file (`frames_per_second`), else from the time column.
//!
//! Rows are frames in order: a time that does not increase is an error (a wide file cannot be
//! reordered safely, since its rows carry no frame number).

use std::path::Path;

use super::table::CsvTable;
use super::{fps_from_times, RawRecording};
use crate::data::source::Format;
use crate::error::{DataError, Error, Result};

const EXPECTED: &str = "an idtracker.ai CSV with header `time,x1,y1,...,xN,yN`";

/// Reads an idtracker.ai trajectories CSV and the fps of its `attributes.json`, if present.
pub(super) fn read(path: &Path) -> Result<RawRecording> {
    let table = CsvTable::read(path, EXPECTED)?;
    let n_agents = individuals_in_header(path, &table.header)?;
    let mut x = Vec::with_capacity(table.rows.len() * n_agents);
    let mut y = Vec::with_capacity(table.rows.len() * n_agents);
    let mut times = Vec::with_capacity(table.rows.len());
    for row in &table.rows {
        let time = table.coordinate(row, 0)?;
        if let Some(&previous) = times.last() {
            if time.is_finite() && f64::is_finite(previous) && time <= previous {
                return Err(DataError::line(
                    path,
                    row.line,
                    format!(
                        "time {time} does not increase (previous row {previous}); rows of a \
                         wide CSV must be frames in order"
                    ),
                )
                .into());
            }
        }
        times.push(time);
        for agent in 0..n_agents {
            x.push(table.coordinate(row, 1 + 2 * agent)?);
            y.push(table.coordinate(row, 2 + 2 * agent)?);
        }
    }
    let attributes = path.with_file_name("attributes.json");
    let fps = if attributes.is_file() { fps_from_attributes(&attributes)? } else { None };
    let frames: Vec<i64> = (0..times.len() as i64).collect();
    let fps = fps.or_else(|| fps_from_times(&frames, &times));
    Ok(RawRecording { n_agents, x, y, first_frame: 0, fps, format: Format::IdtrackerCsv })
}

/// Number of individuals a header `time,x1,y1,...` (or the one-animal form) declares.
pub(super) fn individuals_in_header(path: &Path, header: &[String]) -> Result<usize> {
    let bad = |message: String| -> Error { DataError::line(path, 1, message).into() };
    if header.first().map(|h| h.eq_ignore_ascii_case("time")) != Some(true) {
        return Err(bad(format!(
            "first column is `{}`, expected `time` ({EXPECTED})",
            header.first().map_or("", String::as_str)
        )));
    }
    let rest = &header[1..];
    let lower: Vec<String> = rest.iter().map(|h| h.to_ascii_lowercase()).collect();
    if lower == ["trajectories1", "trajectories2"] {
        return Ok(1);
    }
    if rest.is_empty() || rest.len() % 2 != 0 {
        return Err(bad(format!(
            "{} coordinate columns after `time`, expected pairs x1,y1,... ({EXPECTED})",
            rest.len()
        )));
    }
    for (k, pair) in lower.chunks(2).enumerate() {
        let (want_x, want_y) = (format!("x{}", k + 1), format!("y{}", k + 1));
        if pair[0] != want_x || pair[1] != want_y {
            return Err(bad(format!(
                "columns {} and {} are `{}`,`{}`, expected `{want_x}`,`{want_y}` ({EXPECTED})",
                2 + 2 * k,
                3 + 2 * k,
                rest[2 * k],
                rest[2 * k + 1]
            )));
        }
    }
    Ok(rest.len() / 2)
}

/// `frames_per_second` of an idtracker.ai `attributes.json`; `None` when absent or null.
///
/// idtracker.ai writes Python's bare `NaN` / `Infinity` tokens, which are not JSON; they are
/// replaced by `null` (outside strings) before parsing.
pub(super) fn fps_from_attributes(path: &Path) -> Result<Option<f64>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let value: serde_json::Value = serde_json::from_str(&replace_non_json_numbers(&text))
        .map_err(|e| DataError::line(path, e.line() as u64, format!("not valid JSON: {e}")))?;
    match value.get("frames_per_second") {
        None | Some(serde_json::Value::Null) => Ok(None),
        Some(v) => match v.as_f64() {
            Some(fps) if fps.is_finite() && fps > 0.0 => Ok(Some(fps)),
            _ => Err(DataError::at(
                path,
                "frames_per_second",
                format!("is {v}, expected a positive number"),
            )
            .into()),
        },
    }
}

/// Replaces the tokens `NaN`, `Infinity` and `-Infinity` outside JSON strings by `null`.
fn replace_non_json_numbers(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut in_string = false;
    let mut escaped = false;
    let mut rest = text;
    while let Some(c) = rest.chars().next() {
        if in_string {
            match c {
                _ if escaped => escaped = false,
                '\\' => escaped = true,
                '"' => in_string = false,
                _ => {}
            }
        } else if c == '"' {
            in_string = true;
        } else if let Some(token) =
            ["NaN", "-Infinity", "Infinity"].iter().find(|t| rest.starts_with(**t))
        {
            out.push_str("null");
            rest = &rest[token.len()..];
            continue;
        }
        out.push(c);
        rest = &rest[c.len_utf8()..];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_json_numbers_become_null_outside_strings_only() {
        let text = r#"{"a": NaN, "b": "NaN \" Infinity", "c": [-Infinity, Infinity]}"#;
        assert_eq!(
            replace_non_json_numbers(text),
            r#"{"a": null, "b": "NaN \" Infinity", "c": [null, null]}"#
        );
    }

    #[test]
    fn header_pairs_and_one_animal_form() {
        let h = |s: &str| s.split(',').map(str::to_owned).collect::<Vec<_>>();
        let p = Path::new("t.csv");
        assert_eq!(individuals_in_header(p, &h("time,x1,y1,x2,y2")).unwrap(), 2);
        assert_eq!(individuals_in_header(p, &h("time,trajectories1,trajectories2")).unwrap(), 1);
        assert!(individuals_in_header(p, &h("time,x1,y1,x3,y3")).is_err());
        assert!(individuals_in_header(p, &h("t,x1,y1")).is_err());
        assert!(individuals_in_header(p, &h("time,x1")).is_err());
    }

    #[test]
    fn fps_read_from_attributes_with_nan_tokens() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("trajectories.csv"), "time,x1,y1\n0.0,1,2\n0.5,3,nan\n")
            .unwrap();
        std::fs::write(
            dir.path().join("attributes.json"),
            "{\"frames_per_second\": 15.5, \"accuracy\": NaN}",
        )
        .unwrap();
        let r = read(&dir.path().join("trajectories.csv")).unwrap();
        assert_eq!(r.fps, Some(15.5));
        assert_eq!((r.n_agents, r.n_frames()), (1, 2));
        assert_eq!(r.x, vec![1.0, 3.0]);
        assert!(r.y[1].is_nan());
    }

    #[test]
    fn fps_from_time_column_without_attributes() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.csv");
        std::fs::write(&path, "time,x1,y1\n0.000,1,2\n0.033,3,4\n0.067,5,6\n0.100,7,8\n").unwrap();
        let r = read(&path).unwrap();
        assert!((r.fps.unwrap() - 30.0).abs() < 1e-9, "{:?}", r.fps);
    }
}
