//! Atomic JSON files for checkpoints and centroids: written to a temporary file in the target's
//! folder, then renamed over it, so a killed run never leaves a half-written file.

use crate::{DataError, Error};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::io::{BufWriter, Write};
use std::path::Path;

/// Writes `value` as JSON to `path` atomically (temporary file in the same folder + rename).
pub fn write_json_atomically<T: Serialize>(path: &Path, value: &T) -> crate::Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let temp = tempfile::NamedTempFile::new_in(dir).map_err(|e| Error::io(dir, e))?;
    {
        let mut writer = BufWriter::new(temp.as_file());
        serde_json::to_writer(&mut writer, value)
            .map_err(|e| Error::Other(format!("{}: cannot serialise: {e}", path.display())))?;
        writer.flush().map_err(|e| Error::io(path, e))?;
    }
    temp.as_file().sync_all().map_err(|e| Error::io(path, e))?;
    temp.persist(path).map_err(|e| Error::io(path, e.error))?;
    Ok(())
}

/// Reads a JSON file written by [`write_json_atomically`].
pub fn read_json<T: DeserializeOwned>(path: &Path) -> crate::Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| {
        Error::Data(DataError::line(path, e.line() as u64, format!("invalid JSON: {e}")))
    })
}
