//! Plain NumPy `.npy` float array of shape (frames, individuals, 2), float32 or float64, NaN
//! (or inf) for gaps; no metadata, so no fps. Also the `.npy` header, read by ndarray-npy, that
//! format detection and the idtracker.ai reader look at.

use std::path::Path;

use ndarray::Array3;
use ndarray_npy::npy::header::{Header, ParseHeaderError, ReadHeaderError};
use ndarray_npy::ReadNpyExt;

use super::{frame_count, RawRecording};
use crate::data::source::Format;
use crate::error::{DataError, Error, Result};

/// The header of a `.npy` file (a dict with `descr`, `fortran_order` and `shape` after the magic,
/// the version and the dict's length), as ndarray-npy reads it, and where the payload starts.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct NpyHeader {
    /// The dtype descriptor, e.g. `<f8` or `|O`.
    pub descr: String,
    /// Whether the data are stored column-major.
    pub fortran_order: bool,
    /// The array's shape.
    pub shape: Vec<usize>,
    /// Byte offset of the data (or the pickle) after the header.
    pub data_offset: usize,
}

impl NpyHeader {
    /// Reads the header at the start of `bytes`, without trusting it; the error says what is
    /// wrong. A header without its final newline is accepted, as NumPy's reader accepts it
    /// (ndarray-npy's does not).
    pub fn parse(bytes: &[u8]) -> std::result::Result<NpyHeader, String> {
        let mut rest = bytes;
        let header = match Header::from_reader(&mut rest) {
            Ok(header) => header,
            Err(ReadHeaderError::Parse(ParseHeaderError::MissingNewline)) => {
                let end = bytes.len() - rest.len();
                let patched = with_final_newline(&bytes[..end])
                    .ok_or_else(|| describe(ParseHeaderError::MissingNewline.into()))?;
                Header::from_reader(&mut patched.as_slice()).map_err(describe)?
            }
            Err(e) => return Err(describe(e)),
        };
        let descr = header.type_descriptor.as_string().ok_or("header has no `descr`")?.clone();
        Ok(NpyHeader {
            descr,
            fortran_order: header.layout.is_fortran(),
            shape: header.shape,
            data_offset: bytes.len() - rest.len(),
        })
    }
}

/// `header` (magic, version, the dict's length and the dict, the first three checked by
/// ndarray-npy) with a newline after the dict, its length one more: a little-endian u16 at
/// bytes 8..10 in version 1.0, a u32 at 8..12 in versions 2.0 and 3.0. `None` when the length
/// would overflow.
fn with_final_newline(header: &[u8]) -> Option<Vec<u8>> {
    let mut patched = header.to_vec();
    if header[6] == 1 {
        let len = u16::from_le_bytes([header[8], header[9]]).checked_add(1)?;
        patched[8..10].copy_from_slice(&len.to_le_bytes());
    } else {
        let len = u32::from_le_bytes([header[8], header[9], header[10], header[11]]);
        patched[8..12].copy_from_slice(&len.checked_add(1)?.to_le_bytes());
    }
    patched.push(b'\n');
    Some(patched)
}

/// What is wrong with a header, in words.
fn describe(e: ReadHeaderError) -> String {
    match e {
        ReadHeaderError::Parse(ParseHeaderError::MagicString) => {
            "no NumPy magic `\\x93NUMPY` at the start".into()
        }
        ReadHeaderError::Io(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
            "truncated header".into()
        }
        ReadHeaderError::Io(e) => e.to_string(),
        ReadHeaderError::Parse(e) => e.to_string(),
    }
}

/// Reads a plain (frames, individuals, 2) float array.
pub(super) fn read(path: &Path) -> Result<RawRecording> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let header = NpyHeader::parse(&bytes).map_err(|e| {
        Error::from(DataError::file(
            path,
            format!("not a .npy file ({e}); expected a float array (frames, individuals, 2)"),
        ))
    })?;
    if header.descr.ends_with('O') {
        return Err(DataError::file(
            path,
            "holds a pickled object array, not a plain float array; for idtracker.ai's \
             trajectories.npy use format idtracker-npy",
        )
        .into());
    }
    if header.shape.len() != 3 || header.shape[2] != 2 {
        return Err(DataError::file(
            path,
            format!("array has shape {:?}, expected (frames, individuals, 2)", header.shape),
        )
        .into());
    }
    let (n_frames, n_agents) = (header.shape[0], header.shape[1]);
    frame_count(path, 0, n_frames as i64 - 1, n_agents)?;
    // The header's dtype picks the element type: float32 (either byte order) is read as f32,
    // anything else as f64, which ndarray-npy refuses unless it is float64 (either byte order).
    // It also undoes the byte order and the Fortran order.
    let values: std::result::Result<Vec<f64>, _> = match header.descr.as_str() {
        "<f4" | ">f4" => Array3::<f32>::read_npy(bytes.as_slice())
            .map(|a| a.iter().map(|&v| f64::from(v)).collect()),
        _ => Array3::<f64>::read_npy(bytes.as_slice()).map(|a| a.iter().copied().collect()),
    };
    let values = values.map_err(|e| {
        DataError::file(
            path,
            format!("cannot read dtype `{}` as float64 or float32 ({e})", header.descr),
        )
    })?;
    let gap = |v: f64| if v.is_finite() { v } else { f64::NAN };
    let x = values.iter().step_by(2).map(|&v| gap(v)).collect();
    let y = values.iter().skip(1).step_by(2).map(|&v| gap(v)).collect();
    Ok(RawRecording { n_agents, x, y, first_frame: 0, fps: None, format: Format::Npy })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array3;
    use ndarray_npy::WriteNpyExt;

    #[test]
    fn npy_reads_f4_and_f8_frame_major() {
        let dir = tempfile::tempdir().unwrap();
        let a =
            Array3::from_shape_vec((2, 2, 2), vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0, f64::NAN, 8.0])
                .unwrap();
        let p64 = dir.path().join("a.npy");
        a.write_npy(std::fs::File::create(&p64).unwrap()).unwrap();
        let p32 = dir.path().join("b.npy");
        a.mapv(|v| v as f32).write_npy(std::fs::File::create(&p32).unwrap()).unwrap();
        for p in [p64, p32] {
            let r = read(&p).unwrap();
            assert_eq!((r.n_agents, r.n_frames()), (2, 2));
            assert_eq!(r.x[..3], [1.0, 3.0, 5.0]);
            assert!(r.x[3].is_nan());
            assert_eq!(r.y, vec![2.0, 4.0, 6.0, 8.0]);
        }
    }

    #[test]
    fn npy_of_wrong_shape_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.npy");
        Array3::<f64>::zeros((2, 2, 3)).write_npy(std::fs::File::create(&p).unwrap()).unwrap();
        let e = read(&p).unwrap_err().to_string();
        assert!(e.contains("expected (frames, individuals, 2)"), "{e}");
    }

    fn npy(header: &str) -> Vec<u8> {
        let mut b = b"\x93NUMPY\x01\x00".to_vec();
        b.extend_from_slice(&(header.len() as u16).to_le_bytes());
        b.extend_from_slice(header.as_bytes());
        b
    }

    #[test]
    fn parses_plain_and_object_headers() {
        let text = "{'descr': '<f8', 'fortran_order': False, 'shape': (300, 100, 2), }\n";
        let h = NpyHeader::parse(&npy(text)).unwrap();
        assert_eq!(h.descr, "<f8");
        assert!(!h.fortran_order);
        assert_eq!(h.shape, vec![300, 100, 2]);
        assert_eq!(h.data_offset, 10 + text.len());
        let h = NpyHeader::parse(&npy("{'descr': '|O', 'fortran_order': True, 'shape': (), }"))
            .unwrap();
        assert_eq!((h.descr.as_str(), h.fortran_order, h.shape.len()), ("|O", true, 0));
    }

    #[test]
    fn refuses_non_npy() {
        assert!(NpyHeader::parse(b"frame,x,y\n").is_err());
        assert!(NpyHeader::parse(b"\x93NUMPY\x01\x00\xff\x00{").is_err());
    }
}
