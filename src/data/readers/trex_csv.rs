//! TRex per-individual CSV export (one file per individual): a header with units in
//! parentheses (`X (cm)`, `Y (cm)`), `frame` appearing twice (the first is used), `inf` for
//! missing values and a `missing` column (1 = not tracked) that is honoured too. The frame rate
//! comes from the `time` column when there is one.

use std::path::Path;

use super::table::CsvTable;
use super::{column_base, fps_from_times, track_from_rows, IndividualTrack, TrackRow};
use crate::error::Result;

const EXPECTED: &str = "a TRex CSV export with columns `frame`, `X (unit)`, `Y (unit)`";

/// Reads one individual's TRex CSV.
pub(super) fn read(path: &Path) -> Result<IndividualTrack> {
    let table = CsvTable::read(path, EXPECTED)?;
    let find = |name: &str| table.header.iter().position(|h| column_base(h) == name);
    let frame_col = table.require_column("frame")?;
    let x_col = find("X").ok_or_else(|| table.missing_column("`X` (e.g. `X (cm)`)"))?;
    let y_col = find("Y").ok_or_else(|| table.missing_column("`Y` (e.g. `Y (cm)`)"))?;
    let missing_col = table.column("missing");
    let time_col = table.column("time");
    let mut rows = Vec::with_capacity(table.rows.len());
    let mut times = Vec::with_capacity(table.rows.len());
    for row in &table.rows {
        let frame = table.frame(row, frame_col)?;
        let (mut x, mut y) = (table.coordinate(row, x_col)?, table.coordinate(row, y_col)?);
        if let Some(m) = missing_col {
            if table.coordinate(row, m)? == 1.0 {
                (x, y) = (f64::NAN, f64::NAN);
            }
        }
        if let Some(t) = time_col {
            times.push(table.coordinate(row, t)?);
        }
        rows.push(TrackRow { place: row.line, frame, x, y });
    }
    let frames: Vec<i64> = rows.iter().map(|r| r.frame).collect();
    let fps = time_col.and_then(|_| fps_from_times(&frames, &times));
    track_from_rows(path, rows, true, fps)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trex_csv_uses_first_frame_units_header_and_missing() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("fish0.csv");
        std::fs::write(
            &p,
            "frame,X#wcentroid (cm),X (cm),Y (cm),missing,frame,time\n\
             10,9,1.5,2.5,0,10,0.4\n\
             11,9,inf,inf,1,11,0.44\n\
             12,9,3.5,4.5,1,12,0.48\n\
             13,9,5.5,6.5,0,13,0.52\n",
        )
        .unwrap();
        let t = read(&p).unwrap();
        assert_eq!(t.frames, vec![10, 11, 12, 13]);
        assert_eq!((t.x[0], t.y[0], t.x[3]), (1.5, 2.5, 5.5));
        assert!(t.x[1].is_nan() && t.x[2].is_nan() && t.y[2].is_nan());
        assert!((t.fps.unwrap() - 25.0).abs() < 1e-9);
    }
}
