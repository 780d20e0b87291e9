//! Plain per-fish CSV `Frame,X(cm),Y(cm)` (one file per individual, agents in the order the
//! files are given), as in the teelab escape-response data. Empty or `nan` cells are gaps.

use std::path::Path;

use super::table::CsvTable;
use super::{column_base, track_from_rows, IndividualTrack, TrackRow};
use crate::error::{DataError, Result};

const EXPECTED: &str = "a per-fish CSV with header `Frame,X,Y` (units in parentheses allowed)";

/// Reads one individual's `Frame,X,Y` file.
pub(super) fn read(path: &Path) -> Result<IndividualTrack> {
    let table = CsvTable::read(path, EXPECTED)?;
    let bases: Vec<String> =
        table.header.iter().map(|h| column_base(h).to_ascii_lowercase()).collect();
    let xs = bases.iter().filter(|b| b.starts_with('x')).count();
    if xs > 1 {
        return Err(DataError::line(
            path,
            1,
            format!(
                "header `{}` has {xs} x columns: a per-fish file holds exactly one individual",
                table.header.join(",")
            ),
        )
        .into());
    }
    let find = |name: &str| bases.iter().position(|b| b == name);
    let frame_col = find("frame").ok_or_else(|| table.missing_column("`Frame`"))?;
    let x_col = find("x").ok_or_else(|| table.missing_column("`X` (e.g. `X(cm)`)"))?;
    let y_col = find("y").ok_or_else(|| table.missing_column("`Y` (e.g. `Y(cm)`)"))?;
    let rows = table
        .rows
        .iter()
        .map(|row| {
            Ok(TrackRow {
                place: row.line,
                frame: table.frame(row, frame_col)?,
                x: table.coordinate(row, x_col)?,
                y: table.coordinate(row, y_col)?,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    track_from_rows(path, rows, true, None)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn per_fish_csv_reads_frame_x_y_with_units() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bee1.csv");
        std::fs::write(&p, "Frame,X(cm),Y(cm)\n1,8.5,7.25\n0,8.0,7.0\n2,,\n").unwrap();
        let t = read(&p).unwrap();
        assert_eq!(t.frames, vec![0, 1, 2]);
        assert_eq!(t.x[..2], [8.0, 8.5]);
        assert!(t.x[2].is_nan() && t.y[2].is_nan());
    }

    #[test]
    fn per_fish_csv_with_two_individuals_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("two.csv");
        std::fs::write(&p, "Frame,X1,Y1,X2,Y2\n0,1,2,3,4\n").unwrap();
        let e = read(&p).unwrap_err().to_string();
        assert!(e.contains("line 1") && e.contains("exactly one individual"), "{e}");
    }
}
