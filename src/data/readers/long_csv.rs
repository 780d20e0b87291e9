//! Long ("tidy") CSV: one row per (frame, individual) with configurable column names, e.g. the
//! 3D-ZeF ground truth `frame,id,3d_x,3d_y,3d_z` (extra columns are ignored).
//!
//! Rows may come in any order (3D-ZeF sorts by id, then frame), so they are reordered; frames
//! absent for an individual, or absent altogether, are gaps. A (frame, id) pair given twice is
//! an error, since one of the two would be silently lost.

use std::collections::HashMap;
use std::path::Path;

use super::table::CsvTable;
use super::{check_density, frame_count, RawRecording};
use crate::data::source::{Format, LongColumns};
use crate::error::{DataError, Result};

/// Reads a long CSV with the given column names.
pub(super) fn read(path: &Path, columns: &LongColumns) -> Result<RawRecording> {
    let expected = format!(
        "a long CSV with columns `{}`, `{}`, `{}`, `{}`",
        columns.frame, columns.id, columns.x, columns.y
    );
    let table = CsvTable::read(path, &expected)?;
    let frame_col = table.require_column(&columns.frame)?;
    let id_col = table.require_column(&columns.id)?;
    let x_col = table.require_column(&columns.x)?;
    let y_col = table.require_column(&columns.y)?;

    struct Detection {
        frame: i64,
        id: usize,
        x: f64,
        y: f64,
    }
    let mut ids: HashMap<String, usize> = HashMap::new();
    // Spellings of each id as written (`1`, `1.0`), to warn about a mix.
    let mut spellings: Vec<Vec<String>> = Vec::new();
    let mut detections = Vec::with_capacity(table.rows.len());
    for row in &table.rows {
        let id_text = &row.cells[id_col];
        if id_text.is_empty() {
            return Err(DataError::line(
                path,
                row.line,
                format!("column `{}` is empty (expected an individual's id)", columns.id),
            )
            .into());
        }
        let next = ids.len();
        let id = *ids.entry(canonical_id(id_text)).or_insert(next);
        if id == spellings.len() {
            spellings.push(Vec::new());
        }
        if !spellings[id].iter().any(|s| s == id_text) {
            spellings[id].push(id_text.clone());
        }
        detections.push(Detection {
            frame: table.frame(row, frame_col)?,
            id,
            x: table.coordinate(row, x_col)?,
            y: table.coordinate(row, y_col)?,
        });
    }

    for mixed in spellings.iter().filter(|s| s.len() > 1) {
        eprintln!(
            "warning: {}: column `{}` spells one individual as {}; read as one",
            path.display(),
            columns.id,
            mixed.iter().map(|s| format!("`{s}`")).collect::<Vec<_>>().join(" and ")
        );
    }
    let agent_of_id = agent_order(&ids);
    let n_agents = ids.len();
    let frames: Vec<i64> = detections.iter().map(|d| d.frame).collect();
    check_density(&frames, n_agents, detections.len(), |k| {
        DataError::line(path, table.rows[k].line, String::new())
    })?;
    let first = detections.iter().map(|d| d.frame).min().unwrap_or(0);
    let last = detections.iter().map(|d| d.frame).max().unwrap_or(0);
    let n_frames = frame_count(path, first, last, n_agents)?;
    let mut x = vec![f64::NAN; n_frames * n_agents];
    let mut y = vec![f64::NAN; n_frames * n_agents];
    let mut line_of_cell: Vec<u64> = vec![0; n_frames * n_agents];
    for (d, row) in detections.iter().zip(&table.rows) {
        let cell = (d.frame - first) as usize * n_agents + agent_of_id[d.id];
        if line_of_cell[cell] != 0 {
            return Err(DataError::line(
                path,
                row.line,
                format!(
                    "frame {} of individual `{}` appears twice (first on line {}); expected one \
                     row per frame and individual",
                    d.frame, row.cells[id_col], line_of_cell[cell]
                ),
            )
            .into());
        }
        line_of_cell[cell] = row.line;
        x[cell] = d.x;
        y[cell] = d.y;
    }
    Ok(RawRecording {
        n_agents,
        x,
        y,
        first_frame: first,
        fps: None,
        format: Format::LongCsv(columns.clone()),
    })
}

/// The id a cell names: ids that parse to the same whole number (`1`, `1.0`, `01`) are one
/// individual; anything else is taken as text.
fn canonical_id(text: &str) -> String {
    if let Ok(v) = text.parse::<i64>() {
        return v.to_string();
    }
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() && v.fract() == 0.0 && v.abs() < 9.0e15 => (v as i64).to_string(),
        _ => text.to_owned(),
    }
}

/// Agent index of each id (indexed by order of first appearance): ids sorted numerically when
/// all are integers (so `10` comes after `9`), else as text.
fn agent_order(ids: &HashMap<String, usize>) -> Vec<usize> {
    let mut sorted: Vec<(&String, usize)> = ids.iter().map(|(k, &v)| (k, v)).collect();
    let numeric: Option<Vec<i64>> = sorted.iter().map(|(k, _)| k.parse::<i64>().ok()).collect();
    match numeric {
        Some(_) => sorted.sort_by_key(|(k, _)| k.parse::<i64>().unwrap_or(0)),
        None => sorted.sort_by(|a, b| a.0.cmp(b.0)),
    }
    let mut agent_of_id = vec![0; ids.len()];
    for (agent, (_, first_seen)) in sorted.into_iter().enumerate() {
        agent_of_id[first_seen] = agent;
    }
    agent_of_id
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn write(text: &str) -> tempfile::NamedTempFile {
        let mut f = tempfile::Builder::new().suffix(".csv").tempfile().unwrap();
        f.write_all(text.as_bytes()).unwrap();
        f
    }

    #[test]
    fn long_csv_reorders_rows_and_sorts_ids_numerically() {
        let f = write("frame,id,x,y,z\n2,10,5,6,0\n1,10,3,4,0\n1,9,1,2,0\n2,9,7,8,0\n");
        let r = read(f.path(), &LongColumns::default()).unwrap();
        assert_eq!((r.n_agents, r.n_frames(), r.first_frame), (2, 2, 1));
        assert_eq!(r.x, vec![1.0, 3.0, 7.0, 5.0]);
        assert_eq!(r.y, vec![2.0, 4.0, 8.0, 6.0]);
    }

    #[test]
    fn long_csv_missing_frames_are_nan() {
        let f = write("frame,id,x,y\n0,a,1,1\n0,b,2,2\n3,a,4,4\n");
        let r = read(f.path(), &LongColumns::default()).unwrap();
        assert_eq!((r.n_agents, r.n_frames()), (2, 4));
        assert_eq!(r.x[0..2], [1.0, 2.0]);
        assert!(r.x[2..6].iter().all(|v| v.is_nan()));
        assert_eq!(r.x[6], 4.0);
        assert!(r.x[7].is_nan());
    }

    #[test]
    fn long_csv_header_may_start_with_a_byte_order_mark() {
        let f = write("\u{feff}frame,id,x,y\n0,1,2,3\n");
        let r = read(f.path(), &LongColumns::default()).unwrap();
        assert_eq!((r.x[0], r.y[0]), (2.0, 3.0));
    }

    #[test]
    fn long_csv_custom_columns() {
        let cols = LongColumns {
            frame: "f".into(),
            id: "fish".into(),
            x: "3d_x".into(),
            y: "3d_y".into(),
        };
        let f = write("fish,f,3d_x,3d_y\n1,5,0.5,0.25\n");
        let r = read(f.path(), &cols).unwrap();
        assert_eq!((r.x[0], r.y[0], r.first_frame), (0.5, 0.25, 5));
    }

    #[test]
    fn ids_that_parse_to_one_number_are_one_individual() {
        let f = write("frame,id,x,y\n0,1,1,1\n1,1.0,2,2\n0,2,3,3\n1,2,4,4\n");
        let r = read(f.path(), &LongColumns::default()).unwrap();
        assert_eq!((r.n_agents, r.n_frames()), (2, 2));
        assert_eq!(r.x, vec![1.0, 3.0, 2.0, 4.0]);
    }

    #[test]
    fn one_far_frame_is_refused_before_allocating_naming_its_line() {
        let mut text = String::from("frame,id,x,y\n");
        for t in 0..900 {
            for id in 0..5 {
                let frame = if (t, id) == (400, 3) { 39_000_000 } else { t };
                text.push_str(&format!("{frame},{id},1,1\n"));
            }
        }
        let f = write(&text);
        let e = read(f.path(), &LongColumns::default()).unwrap_err().to_string();
        assert!(e.contains(&format!("line {}", 2 + 400 * 5 + 3)), "{e}");
        assert!(e.contains("frame 39000000") && e.contains("missing"), "{e}");
    }

    #[test]
    fn long_csv_duplicate_pair_names_both_lines() {
        let f = write("frame,id,x,y\n0,1,1,1\n1,1,2,2\n0,1,3,3\n");
        let e = read(f.path(), &LongColumns::default()).unwrap_err().to_string();
        assert!(e.contains("line 4") && e.contains("frame 0") && e.contains("line 2"), "{e}");
    }
}
