//! Plain NumPy `.npy` float array of shape (frames, individuals, 2), float32 or float64, NaN
//! (or inf) for gaps; no metadata, so no fps.

use std::path::Path;

use ndarray::Array3;
use ndarray_npy::ReadNpyExt;

use super::numpy_header::NpyHeader;
use super::{frame_count, RawRecording};
use crate::data::source::Format;
use crate::error::{DataError, Error, Result};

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
    // ndarray-npy reads only the exact dtype asked for, so try both float widths.
    let values: Vec<f64> = match Array3::<f64>::read_npy(bytes.as_slice()) {
        Ok(a) => a.iter().copied().collect(),
        Err(first) => match Array3::<f32>::read_npy(bytes.as_slice()) {
            Ok(a) => a.iter().map(|&v| f64::from(v)).collect(),
            Err(_) => {
                return Err(DataError::file(
                    path,
                    format!("cannot read dtype `{}` as float64 or float32 ({first})", header.descr),
                )
                .into())
            }
        },
    };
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
}
