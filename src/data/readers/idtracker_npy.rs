//! idtracker.ai `trajectories.npy`: a 0-d object array (`|O`) holding a pickled dict whose
//! `trajectories` entry is a float array (frames, individuals, 2) in pixels, NaN for gaps, and
//! whose `frames_per_second` is the fps.
//!
//! Python's loader would execute the pickle; here [`super::pickle`] only parses it and rebuilds
//! the NumPy arrays from their raw bytes, so a hostile file can do nothing but fail to parse.
//! Whatever cannot be read that way is refused with a message that points to the CSV and HDF5
//! exports idtracker.ai writes beside it.

use std::path::Path;

use super::npy::NpyHeader;
use super::pickle::Pickle;
use super::{frame_count, RawRecording};
use crate::data::source::Format;
use crate::error::{DataError, Error, Result};

/// Reads the trajectories and fps of an idtracker.ai `trajectories.npy`.
pub(super) fn read(path: &Path) -> Result<RawRecording> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let refuse = |why: String| -> Error {
        DataError::file(
            path,
            format!(
                "cannot read this idtracker.ai trajectories.npy safely ({why}); use the \
                 exports idtracker.ai writes beside it instead: \
                 `trajectories_csv/trajectories.csv` (format idtracker-csv) or \
                 `trajectories.h5` (format idtracker-h5)"
            ),
        )
        .into()
    };
    let header = NpyHeader::parse(&bytes).map_err(|e| refuse(format!("not a .npy file: {e}")))?;
    if header.descr != "|O" {
        return Err(DataError::file(
            path,
            format!(
                "holds a plain `{}` array, not idtracker.ai's pickled dict; use format npy",
                header.descr
            ),
        )
        .into());
    }
    let pickle = Pickle::parse(&bytes[header.data_offset..]).map_err(&refuse)?;
    // np.save of a dict: a 0-d object array whose one element is the dict.
    let root = pickle.root();
    let dict = match pickle.ndarray(root) {
        Ok(array) if array.dtype.kind == 'O' && array.items.len() == 1 => array.items[0],
        Ok(_) => return Err(refuse("the object array does not hold exactly one dict".into())),
        Err(_) => root,
    };
    let trajectories = pickle
        .dict_get(dict, "trajectories")
        .ok_or_else(|| refuse("no `trajectories` entry in the pickled dict".into()))?;
    let array = pickle.ndarray(trajectories).map_err(|e| refuse(format!("`trajectories`: {e}")))?;
    if array.shape.len() != 3 || array.shape[2] != 2 {
        return Err(DataError::at(
            path,
            "trajectories",
            format!("has shape {:?}, expected (frames, individuals, 2)", array.shape),
        )
        .into());
    }
    let (n_frames, n_agents) = (array.shape[0], array.shape[1]);
    frame_count(path, 0, n_frames as i64 - 1, n_agents)?;
    let values = array.to_f64().map_err(|e| refuse(format!("`trajectories`: {e}")))?;
    let gap = |v: f64| if v.is_finite() { v } else { f64::NAN };
    let x = values.iter().step_by(2).map(|&v| gap(v)).collect();
    let y = values.iter().skip(1).step_by(2).map(|&v| gap(v)).collect();
    let fps = pickle
        .dict_get(dict, "frames_per_second")
        .and_then(|id| pickle.number(id))
        .filter(|f| f.is_finite() && *f > 0.0);
    Ok(RawRecording { n_agents, x, y, first_frame: 0, fps, format: Format::IdtrackerNpy })
}
