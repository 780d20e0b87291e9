//! Guessing a file's format ([`Format::Auto`]) from its extension and first bytes or header.
//!
//! Rules, in order: `.h5`/`.hdf5` is idtracker-h5; `.npz` is trex-npz; `.npy` is idtracker-npy
//! when its dtype is `|O` (a pickled dict), else npy; a text file is read by its header:
//! `time,x1,y1,...` (or `time,trajectories1,...`) is idtracker-csv, a header with `X (unit)`
//! and `frame` and more than three columns is trex-csv, exactly `frame,x,y` is per-fish-csv, and
//! `frame` + an identity column (`id`, `individual`, `track_id` or `agent`) + an x and a y
//! column (`x` or ending in `_x`, likewise for y) is long-csv with those names.

use std::io::Read;
use std::path::Path;

use super::column_base;
use super::npy::NpyHeader;
use super::table::{check_text, magic_name};
use crate::data::source::{Format, LongColumns};
use crate::error::{DataError, Error, Result};

/// The format of `path`, guessed from its extension and contents (never [`Format::Auto`]).
pub fn detect_format(path: &Path) -> Result<Format> {
    let extension =
        path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).unwrap_or_default();
    let head = read_head(path)?;
    let unknown = |why: &str| -> Error {
        DataError::file(
            path,
            format!("cannot guess the format ({why}); name it explicitly (long-csv, idtracker-csv, idtracker-h5, idtracker-npy, trex-csv, trex-npz, per-fish-csv or npy)"),
        )
        .into()
    };
    match extension.as_str() {
        "h5" | "hdf5" => return Ok(Format::IdtrackerH5),
        "npz" => return Ok(Format::TrexNpz),
        "npy" => {
            let header = NpyHeader::parse(&head)
                .map_err(|e| unknown(&format!(".npy without a NumPy header: {e}")))?;
            return Ok(if header.descr.ends_with('O') {
                Format::IdtrackerNpy
            } else {
                Format::Npy
            });
        }
        _ => {}
    }
    if let Some(name) = magic_name(&head) {
        return Err(unknown(&format!(
            "extension `.{extension}` but the content looks like {name}"
        )));
    }
    check_text(path, &head, "a text (CSV) file")?;
    let text = String::from_utf8_lossy(&head);
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let first_line = text.lines().next().unwrap_or("").trim();
    if first_line.is_empty() {
        return Err(DataError::file(path, "file is empty; cannot guess its format").into());
    }
    let header: Vec<String> = first_line.split(',').map(|c| c.trim().to_owned()).collect();
    header_format(&header)
        .ok_or_else(|| unknown(&format!("header `{first_line}` matches no known format")))
}

/// The format a CSV header belongs to.
fn header_format(header: &[String]) -> Option<Format> {
    let lower: Vec<String> = header.iter().map(|h| h.to_ascii_lowercase()).collect();
    let bases: Vec<String> = header.iter().map(|h| column_base(h).to_ascii_lowercase()).collect();
    if lower.first().map(String::as_str) == Some("time")
        && lower.get(1).is_some_and(|c| c == "x1" || c == "trajectories1")
    {
        return Some(Format::IdtrackerCsv);
    }
    let has_frame = lower.iter().any(|h| h == "frame");
    let has_unit_x = header.iter().any(|h| column_base(h) == "X" && h.contains('('));
    if has_frame && has_unit_x && header.len() > 3 {
        return Some(Format::TrexCsv);
    }
    if bases.len() == 3 && bases[0] == "frame" && bases[1] == "x" && bases[2] == "y" {
        return Some(Format::PerFishCsv);
    }
    let find =
        |pred: &dyn Fn(&str) -> bool| lower.iter().position(|h| pred(h)).map(|k| header[k].clone());
    let frame = find(&|h| h == "frame")?;
    let id = find(&|h| h == "id" || h == "individual" || h == "track_id" || h == "agent")?;
    let x = find(&|h| h == "x" || h.ends_with("_x"))?;
    let y = find(&|h| h == "y" || h.ends_with("_y"))?;
    Some(Format::LongCsv(LongColumns { frame, id, x, y }))
}

/// The first 64 KiB of a file: enough for any header.
fn read_head(path: &Path) -> Result<Vec<u8>> {
    let mut file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut head = Vec::new();
    file.by_ref().take(65_536).read_to_end(&mut head).map_err(|e| Error::io(path, e))?;
    Ok(head)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(s: &str) -> Vec<String> {
        s.split(',').map(str::to_owned).collect()
    }

    #[test]
    fn headers_map_to_formats() {
        assert_eq!(header_format(&header("time,x1,y1,x2,y2")), Some(Format::IdtrackerCsv));
        assert_eq!(
            header_format(&header("time,trajectories1,trajectories2")),
            Some(Format::IdtrackerCsv)
        );
        assert_eq!(
            header_format(&header("frame,ANGLE,X (cm),Y (cm),missing,frame")),
            Some(Format::TrexCsv)
        );
        assert_eq!(header_format(&header("Frame,X(cm),Y(cm)")), Some(Format::PerFishCsv));
        assert_eq!(
            header_format(&header("frame,id,3d_x,3d_y,3d_z")),
            Some(Format::LongCsv(LongColumns {
                frame: "frame".into(),
                id: "id".into(),
                x: "3d_x".into(),
                y: "3d_y".into()
            }))
        );
        assert_eq!(header_format(&header("a,b,c")), None);
    }
}
