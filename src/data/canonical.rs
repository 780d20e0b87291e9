//! The canonical trial CSV (docs/model.md section 1): the one text form of a [`Trial`] that shoal
//! writes and reads back, e.g. for imported and cleaned data.
//!
//! Header exactly `frame,agent,x,y`; positions in metres; one row per frame and agent, sorted by
//! frame then agent, frames and agents numbered from 0; values printed with `{}`, which for f64
//! is the shortest text that parses back to the same bits; an empty cell is a gap. The reader is
//! strict: anything else is an error naming the line.

use std::io::Write;
use std::path::Path;

use crate::data::trial::{Arena, Trial};
use crate::error::{DataError, Error, Result};

/// The header line of a canonical trial CSV.
pub const HEADER: &str = "frame,agent,x,y";

/// Writes `trial` as a canonical CSV to `w`. Non-finite positions (gaps) become empty cells.
pub fn write_csv(trial: &Trial, w: impl Write) -> Result<()> {
    let io = |e| Error::io(&trial.name, e);
    let mut w = std::io::BufWriter::new(w);
    writeln!(w, "{HEADER}").map_err(io)?;
    let cell = |v: f64| if v.is_finite() { v.to_string() } else { String::new() };
    for t in 0..trial.n_frames() {
        for agent in 0..trial.n_agents {
            let (x, y) = trial.position(t, agent);
            writeln!(w, "{t},{agent},{},{}", cell(x), cell(y)).map_err(io)?;
        }
    }
    w.flush().map_err(io)
}

/// Reads a canonical CSV written by [`write_csv`]; the trial is named after the file's stem.
///
/// Refuses anything but the exact header, rows in order (frame 0 agents 0..N, frame 1 agents
/// 0..N, ...), a complete grid of frames x agents and cells that are numbers or empty.
pub fn read_csv(path: &Path, fps: f64, arena: Arena) -> Result<Trial> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let text = std::str::from_utf8(&bytes).map_err(|e| {
        Error::from(DataError::file(
            path,
            format!(
                "not a text file (binary content at byte {}); expected a canonical trial CSV",
                e.valid_up_to()
            ),
        ))
    })?;
    // A byte-order mark (spreadsheet programs write one) is not part of the header.
    let mut lines = text.strip_prefix('\u{feff}').unwrap_or(text).lines();
    let header = lines.next().unwrap_or("");
    if header.trim_end_matches('\r') != HEADER {
        return Err(DataError::line(
            path,
            1,
            format!("header is `{header}`, expected exactly `{HEADER}`"),
        )
        .into());
    }
    let name = path.file_stem().and_then(|s| s.to_str()).unwrap_or("trial").to_owned();
    let mut rows: Vec<(u64, u64, f64, f64)> = Vec::new();
    for (k, raw) in lines.enumerate() {
        let line = k as u64 + 2;
        let row = raw.trim_end_matches('\r');
        let cells: Vec<&str> = row.split(',').collect();
        if cells.len() != 4 {
            return Err(DataError::line(
                path,
                line,
                format!("{} fields, expected 4 (`{HEADER}`)", cells.len()),
            )
            .into());
        }
        let index = |column: &str, text: &str| -> Result<u64> {
            text.parse::<u64>().map_err(|_| {
                DataError::line(
                    path,
                    line,
                    format!("{column} `{text}` is not a non-negative integer"),
                )
                .into()
            })
        };
        let value = |column: &str, text: &str| -> Result<f64> {
            if text.is_empty() {
                return Ok(f64::NAN);
            }
            match text.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(DataError::line(
                    path,
                    line,
                    format!("{column} `{text}` is not a finite number (a gap is an empty cell)"),
                )
                .into()),
            }
        };
        rows.push((
            index("frame", cells[0])?,
            index("agent", cells[1])?,
            value("x", cells[2])?,
            value("y", cells[3])?,
        ));
    }
    if rows.is_empty() {
        return Err(DataError::line(path, 2, "no rows after the header").into());
    }
    // Agents are those of frame 0; every frame must list them all, in order.
    let n_agents = rows.iter().take_while(|r| r.0 == 0).count().max(1);
    let mut trial = Trial::new(name, fps, arena, n_agents);
    trial.x.reserve(rows.len());
    trial.y.reserve(rows.len());
    for (k, &(frame, agent, x, y)) in rows.iter().enumerate() {
        let (want_frame, want_agent) = ((k / n_agents) as u64, (k % n_agents) as u64);
        if (frame, agent) != (want_frame, want_agent) {
            return Err(DataError::line(
                path,
                k as u64 + 2,
                format!(
                    "frame {frame} agent {agent}, expected frame {want_frame} agent {want_agent} \
                     (rows sorted by frame then agent, all {n_agents} agents in every frame)"
                ),
            )
            .into());
        }
        trial.x.push(x);
        trial.y.push(y);
    }
    if rows.len() % n_agents != 0 {
        let last_frame = rows.len() / n_agents;
        return Err(DataError::frame(
            path,
            last_frame as u64,
            format!(
                "has {} of the {n_agents} agents; the file is cut short",
                rows.len() % n_agents
            ),
        )
        .into());
    }
    Ok(trial)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arena() -> Arena {
        Arena { width: 1.0, height: 1.0 }
    }

    fn write_to_string(trial: &Trial) -> String {
        let mut out = Vec::new();
        write_csv(trial, &mut out).unwrap();
        String::from_utf8(out).unwrap()
    }

    #[test]
    fn canonical_csv_layout_is_exact() {
        let mut t = Trial::new("t", 15.0, arena(), 2);
        t.push_frame(&[0.1, 0.5], &[0.25, f64::NAN]);
        t.push_frame(&[1.0 / 3.0, 1e-7], &[0.0, 1.0]);
        assert_eq!(
            write_to_string(&t),
            "frame,agent,x,y\n0,0,0.1,0.25\n0,1,0.5,\n1,0,0.3333333333333333,0\n1,1,0.0000001,1\n"
        );
    }

    #[test]
    fn canonical_csv_round_trips_bit_for_bit() {
        let mut t = Trial::new("round", 25.0, arena(), 3);
        let mut v = 0.123456789012345_f64;
        for _ in 0..5 {
            let xs = [v, v.sqrt(), 1.0 - v];
            let ys = [v * v, f64::NAN, v / 7.0];
            t.push_frame(&xs, &ys);
            v = (v * 3.7).fract();
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("round.csv");
        write_csv(&t, std::fs::File::create(&path).unwrap()).unwrap();
        let back = read_csv(&path, 25.0, arena()).unwrap();
        assert_eq!(back.name, "round");
        assert_eq!(back.n_agents, 3);
        let bits = |v: &[f64]| {
            v.iter().map(|x| if x.is_nan() { u64::MAX } else { x.to_bits() }).collect::<Vec<_>>()
        };
        assert_eq!(bits(&back.x), bits(&t.x));
        assert_eq!(bits(&back.y), bits(&t.y));
    }

    fn read_text(text: &str) -> Result<Trial> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.csv");
        std::fs::write(&path, text).unwrap();
        read_csv(&path, 15.0, arena())
    }

    #[test]
    fn canonical_reader_accepts_a_byte_order_mark() {
        let t = read_text("\u{feff}frame,agent,x,y\n0,0,0.5,0.25\n").unwrap();
        assert_eq!((t.x.clone(), t.y.clone()), (vec![0.5], vec![0.25]));
    }

    #[test]
    fn canonical_reader_refuses_other_header() {
        let e = read_text("frame,id,x,y\n0,0,1,1\n").unwrap_err().to_string();
        assert!(e.contains("line 1") && e.contains("frame,agent,x,y"), "{e}");
    }

    #[test]
    fn canonical_reader_refuses_unsorted_rows() {
        let e = read_text("frame,agent,x,y\n0,0,1,1\n0,1,1,1\n1,1,1,1\n1,0,1,1\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 4") && e.contains("expected frame 1 agent 0"), "{e}");
    }

    #[test]
    fn canonical_reader_refuses_incomplete_grid_and_text_cells() {
        let e = read_text("frame,agent,x,y\n0,0,1,1\n0,1,1,1\n1,0,1,1\n").unwrap_err().to_string();
        assert!(e.contains("frame 1") && e.contains("1 of the 2 agents"), "{e}");
        let e = read_text("frame,agent,x,y\n0,0,nan,1\n").unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("`nan`"), "{e}");
    }
}
