//! TRex per-individual NPZ export (one file per individual): one array per column (`X`, `Y`,
//! `frame`, `missing`, `time`...), usually float32; `inf` (and `missing` = 1) mark frames where
//! the individual was not tracked. The frame rate comes from `time` when present.

use std::fs::File;
use std::path::Path;

use ndarray_npy::NpzReader;

use super::table::magic_name;
use super::{fps_from_times, track_from_rows, IndividualTrack, TrackRow};
use crate::error::{DataError, Error, Result};

/// Reads one individual's TRex NPZ.
pub(super) fn read(path: &Path) -> Result<IndividualTrack> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let mut npz = NpzReader::new(file).map_err(|e| {
        let head = std::fs::read(path).unwrap_or_default();
        let looks_like =
            magic_name(&head).map(|n| format!(", it looks like {n}")).unwrap_or_default();
        Error::from(DataError::file(
            path,
            format!("not a readable .npz archive ({e}{looks_like}); expected a TRex NPZ export"),
        ))
    })?;
    let names = npz.names().map_err(|e| {
        Error::from(DataError::file(path, format!("unreadable .npz archive ({e})")))
    })?;
    let has = |name: &str| names.iter().any(|n| n == name);
    for required in ["frame", "X", "Y"] {
        if !has(required) {
            return Err(DataError::at(
                path,
                format!("array `{required}`"),
                format!("missing; the archive holds {}", names.join(", ")),
            )
            .into());
        }
    }
    let used = ["frame", "X", "Y", "missing", "time"];
    verify_members(path, &used)?;
    let frames = column(&mut npz, path, "frame")?;
    let x = column(&mut npz, path, "X")?;
    let y = column(&mut npz, path, "Y")?;
    let missing = if has("missing") { Some(column(&mut npz, path, "missing")?) } else { None };
    let times = if has("time") { Some(column(&mut npz, path, "time")?) } else { None };
    let n = frames.len();
    for (name, len) in [("X", x.len()), ("Y", y.len())]
        .into_iter()
        .chain(missing.as_ref().map(|m| ("missing", m.len())))
        .chain(times.as_ref().map(|t| ("time", t.len())))
    {
        if len != n {
            return Err(DataError::at(
                path,
                format!("array `{name}`"),
                format!("has {len} values but `frame` has {n}"),
            )
            .into());
        }
    }
    let mut rows = Vec::with_capacity(n);
    for k in 0..n {
        let f = frames[k];
        if !(f.is_finite() && f.fract() == 0.0 && f.abs() < 9.0e15) {
            return Err(DataError::at(
                path,
                format!("array `frame`, row {k}"),
                format!("{f} is not a frame number"),
            )
            .into());
        }
        let untracked = missing.as_ref().is_some_and(|m| m[k] == 1.0);
        let gap = |v: f64| if v.is_finite() && !untracked { v } else { f64::NAN };
        rows.push(TrackRow { place: k as u64, frame: f as i64, x: gap(x[k]), y: gap(y[k]) });
    }
    let frame_numbers: Vec<i64> = rows.iter().map(|r| r.frame).collect();
    let fps = times.and_then(|t| fps_from_times(&frame_numbers, &t));
    track_from_rows(path, rows, false, fps)
}

/// Checks the members the reader uses: their declared sizes stay below what
/// [`super::MAX_CELLS`] positions need (a small archive must not inflate to gigabytes), and
/// their CRC-32 matches, read to the end. ndarray-npy reads only the bytes an array needs, so
/// without this a flipped byte inside the data would go unnoticed.
fn verify_members(path: &Path, names: &[&str]) -> Result<()> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let mut archive = zip::ZipArchive::new(file).map_err(|e| {
        Error::from(DataError::file(path, format!("unreadable .npz archive ({e})")))
    })?;
    let max_bytes = (super::MAX_CELLS as u64) * 8;
    for name in names {
        let Ok(mut member) = archive.by_name(&format!("{name}.npy")) else { continue };
        if member.size() > max_bytes {
            return Err(DataError::at(
                path,
                format!("array `{name}`"),
                format!(
                    "inflates to {} bytes, more than the {max_bytes} of the largest trial",
                    member.size()
                ),
            )
            .into());
        }
        if let Err(e) = std::io::copy(&mut member, &mut std::io::sink()) {
            return Err(DataError::at(
                path,
                format!("array `{name}`"),
                format!("is corrupt ({e}); the file was damaged after TRex wrote it"),
            )
            .into());
        }
    }
    Ok(())
}

/// One 1-D array as f64, whatever its numeric dtype.
fn column(npz: &mut NpzReader<File>, path: &Path, name: &str) -> Result<Vec<f64>> {
    if let Ok(a) = npz.by_name::<ndarray::OwnedRepr<f32>, ndarray::Ix1>(name) {
        return Ok(a.iter().map(|&v| f64::from(v)).collect());
    }
    if let Ok(a) = npz.by_name::<ndarray::OwnedRepr<f64>, ndarray::Ix1>(name) {
        return Ok(a.to_vec());
    }
    if let Ok(a) = npz.by_name::<ndarray::OwnedRepr<i64>, ndarray::Ix1>(name) {
        return Ok(a.iter().map(|&v| v as f64).collect());
    }
    match npz.by_name::<ndarray::OwnedRepr<i32>, ndarray::Ix1>(name) {
        Ok(a) => Ok(a.iter().map(|&v| f64::from(v)).collect()),
        Err(e) => Err(DataError::at(
            path,
            format!("array `{name}`"),
            format!("is not a 1-D float or integer array ({e})"),
        )
        .into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array1;
    use ndarray_npy::NpzWriter;

    #[test]
    fn trex_npz_inf_and_missing_are_gaps() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("fish0.npz");
        let mut w = NpzWriter::new(File::create(&p).unwrap());
        w.add_array("frame", &Array1::from(vec![0.0f32, 1.0, 2.0])).unwrap();
        w.add_array("X", &Array1::from(vec![1.0f32, f32::INFINITY, 3.0])).unwrap();
        w.add_array("Y", &Array1::from(vec![4.0f32, f32::INFINITY, 6.0])).unwrap();
        w.add_array("missing", &Array1::from(vec![0.0f32, 1.0, 1.0])).unwrap();
        w.add_array("time", &Array1::from(vec![0.0f32, 0.04, 0.08])).unwrap();
        w.finish().unwrap();
        let t = read(&p).unwrap();
        assert_eq!(t.frames, vec![0, 1, 2]);
        assert_eq!((t.x[0], t.y[0]), (1.0, 4.0));
        assert!(t.x[1].is_nan() && t.x[2].is_nan() && t.y[2].is_nan());
        assert!((t.fps.unwrap() - 25.0).abs() < 1e-4, "{:?}", t.fps);
    }
}
