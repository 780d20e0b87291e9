//! Where tracking data comes from: a source names its format, files, units, fps and arena
//! (pipeline.toml `[[control.sources]]`, and the flags of `shoal import`).

use std::path::PathBuf;

/// Column names of a long CSV (one row per frame and individual).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct LongColumns {
    /// Frame number column.
    pub frame: String,
    /// Individual identity column.
    pub id: String,
    /// x coordinate column.
    pub x: String,
    /// y coordinate column.
    pub y: String,
}

impl Default for LongColumns {
    fn default() -> Self {
        LongColumns { frame: "frame".into(), id: "id".into(), x: "x".into(), y: "y".into() }
    }
}

/// A supported tracker format.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Format {
    /// One row per (frame, individual), with configurable column names.
    LongCsv(LongColumns),
    /// idtracker.ai wide CSV `time,x1,y1,...` (with `attributes.json` beside it for fps).
    IdtrackerCsv,
    /// idtracker.ai `trajectories.h5`.
    IdtrackerH5,
    /// idtracker.ai `trajectories.npy` (a pickled dict).
    IdtrackerNpy,
    /// TRex per-individual CSV export (one file per individual).
    TrexCsv,
    /// TRex per-individual NPZ export (one file per individual).
    TrexNpz,
    /// Plain per-fish CSV `Frame,X,Y` (one file per individual, in the order given).
    PerFishCsv,
    /// NumPy `.npy` float array of shape (frames, individuals, 2).
    Npy,
    /// Guess from the file name and contents.
    Auto,
}

impl Format {
    /// Every format name, as accepted by [`Format::from_name`].
    pub const NAMES: [&'static str; 9] = [
        "long-csv",
        "idtracker-csv",
        "idtracker-h5",
        "idtracker-npy",
        "trex-csv",
        "trex-npz",
        "per-fish-csv",
        "npy",
        "auto",
    ];

    /// The format named `name` (`columns` are used by `long-csv`), `None` for an unknown name.
    pub fn from_name(name: &str, columns: LongColumns) -> Option<Format> {
        Some(match name {
            "long-csv" => Format::LongCsv(columns),
            "idtracker-csv" => Format::IdtrackerCsv,
            "idtracker-h5" => Format::IdtrackerH5,
            "idtracker-npy" => Format::IdtrackerNpy,
            "trex-csv" => Format::TrexCsv,
            "trex-npz" => Format::TrexNpz,
            "per-fish-csv" => Format::PerFishCsv,
            "npy" => Format::Npy,
            "auto" => Format::Auto,
            _ => return None,
        })
    }

    /// Whether one trial is made of one file per individual.
    pub fn is_per_individual(&self) -> bool {
        matches!(self, Format::TrexCsv | Format::TrexNpz | Format::PerFishCsv)
    }

    /// The format's name as used on the command line and in pipeline.toml.
    pub fn name(&self) -> &'static str {
        match self {
            Format::LongCsv(_) => "long-csv",
            Format::IdtrackerCsv => "idtracker-csv",
            Format::IdtrackerH5 => "idtracker-h5",
            Format::IdtrackerNpy => "idtracker-npy",
            Format::TrexCsv => "trex-csv",
            Format::TrexNpz => "trex-npz",
            Format::PerFishCsv => "per-fish-csv",
            Format::Npy => "npy",
            Format::Auto => "auto",
        }
    }
}

/// Length units of a source.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Units {
    /// Metres.
    Metres,
    /// Centimetres.
    Centimetres,
    /// Pixels, with a scale in pixels per metre.
    Pixels {
        /// Pixels per metre.
        px_per_m: f64,
    },
    /// Source units such that the arena measures `width x height` of them.
    ArenaSize {
        /// Arena width in source units.
        width: f64,
        /// Arena height in source units.
        height: f64,
    },
}

/// How to turn one source's files into trials in metres.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SourceSpec {
    /// Name of the source (used in trial names and messages).
    pub name: String,
    /// File format.
    pub format: Format,
    /// Files, after glob expansion and sorting. For per-individual formats the files of one
    /// trial are those of one directory (one trial per directory).
    pub files: Vec<PathBuf>,
    /// Length units.
    pub units: Units,
    /// Frame rate of the source; `None` reads it from the file's metadata where the format has it.
    pub fps: Option<f64>,
    /// Position of the arena's lower-left corner in source units (subtracted before scaling).
    pub offset: (f64, f64),
    /// Flip the y axis (image coordinates grow downwards): `y' = arena height - y`.
    pub flip_y: bool,
    /// Whether this source is the synthetic Control of MODEL.md section 9.
    pub synthetic: bool,
}

impl Units {
    /// Metres per source unit, for an arena of `arena_w x arena_h` metres.
    pub fn metres_per_unit(&self, arena_w: f64, arena_h: f64) -> f64 {
        match *self {
            Units::Metres => 1.0,
            Units::Centimetres => 0.01,
            Units::Pixels { px_per_m } => 1.0 / px_per_m,
            // Width and height should agree; use the mean of the two scales.
            Units::ArenaSize { width, height } => 0.5 * (arena_w / width + arena_h / height),
        }
    }
}

impl std::fmt::Display for Units {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Units::Metres => write!(f, "m"),
            Units::Centimetres => write!(f, "cm"),
            Units::Pixels { px_per_m } => write!(f, "px at {px_per_m} px/m"),
            Units::ArenaSize { width, height } => write!(f, "arena units ({width} x {height})"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_format_name_round_trips() {
        for name in Format::NAMES {
            let format = Format::from_name(name, LongColumns::default()).unwrap();
            assert_eq!(format.name(), name);
        }
        assert_eq!(Format::from_name("excel", LongColumns::default()), None);
    }
}
