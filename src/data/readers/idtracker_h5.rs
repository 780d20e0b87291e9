//! idtracker.ai `trajectories.h5`: dataset `trajectories` of shape (frames, individuals, 2) in
//! pixels, NaN for gaps, and the root attribute `frames_per_second` when present. Read with the
//! pure-Rust `hdf5-reader` crate (no C library).

use std::path::Path;

use hdf5_reader::{Attribute, Hdf5File};

use super::{frame_count, RawRecording};
use crate::data::source::Format;
use crate::error::{DataError, Error, Result};

/// Reads `trajectories` and `frames_per_second` from an idtracker.ai HDF5 file.
pub(super) fn read(path: &Path) -> Result<RawRecording> {
    let bad = |message: String| -> Error { DataError::file(path, message).into() };
    let file = Hdf5File::open(path).map_err(|e| {
        bad(format!("not a readable HDF5 file ({e}); expected an idtracker.ai trajectories.h5"))
    })?;
    let dataset = file.dataset("trajectories").map_err(|e| {
        Error::from(DataError::at(
            path,
            "dataset `trajectories`",
            format!("cannot be opened ({e}); expected an idtracker.ai trajectories.h5"),
        ))
    })?;
    let shape: Vec<u64> = dataset.shape().to_vec();
    if shape.len() != 3 || shape[2] != 2 {
        return Err(DataError::at(
            path,
            "dataset `trajectories`",
            format!("has shape {shape:?}, expected (frames, individuals, 2)"),
        )
        .into());
    }
    let n_frames = usize::try_from(shape[0]).unwrap_or(usize::MAX);
    let n_agents = usize::try_from(shape[1]).unwrap_or(usize::MAX);
    frame_count(path, 0, n_frames as i64 - 1, n_agents)?;
    let values: Vec<f64> = match dataset.read_array::<f64>() {
        Ok(a) => a.iter().copied().collect(),
        Err(_) => match dataset.read_array::<f32>() {
            Ok(a) => a.iter().map(|&v| f64::from(v)).collect(),
            Err(e) => {
                return Err(DataError::at(
                    path,
                    "dataset `trajectories`",
                    format!("cannot be read as float32 or float64 ({e})"),
                )
                .into())
            }
        },
    };
    // Row-major (frames, individuals, xy): pairs in frame-major agent order.
    let x: Vec<f64> = values.iter().step_by(2).copied().map(gap_as_nan).collect();
    let y: Vec<f64> = values.iter().skip(1).step_by(2).copied().map(gap_as_nan).collect();
    let fps = match file.root_group().and_then(|root| root.attribute("frames_per_second")) {
        Ok(attribute) => attribute_number(&attribute).filter(|f| f.is_finite() && *f > 0.0),
        Err(_) => None,
    };
    Ok(RawRecording { n_agents, x, y, first_frame: 0, fps, format: Format::IdtrackerH5 })
}

/// Infinite coordinates are gaps too.
fn gap_as_nan(v: f64) -> f64 {
    if v.is_finite() {
        v
    } else {
        f64::NAN
    }
}

/// A scalar numeric attribute as f64, whatever its stored width.
fn attribute_number(attribute: &Attribute) -> Option<f64> {
    attribute
        .read_scalar::<f64>()
        .ok()
        .or_else(|| attribute.read_scalar::<f32>().ok().map(f64::from))
        .or_else(|| attribute.read_scalar::<i64>().ok().map(|v| v as f64))
        .or_else(|| attribute.read_scalar::<i32>().ok().map(f64::from))
}
