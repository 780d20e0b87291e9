//! Where tracking data comes from: a source names its format, files, units, fps and arena
//! (pipeline.toml `[[control.sources]]`, and the flags of `shoal import`).

use std::path::PathBuf;

use crate::choice::Choice;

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

/// The name of a [`Format`], without the data some formats carry (a long CSV's columns): the
/// words of `--format` and of pipeline.toml's `format`, one table read by both through
/// [`Choice`] (so an unknown word is refused with the list of accepted ones).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FormatName {
    /// One row per frame and individual (column names from --columns / `columns`).
    LongCsv,
    /// idtracker.ai wide CSV.
    IdtrackerCsv,
    /// idtracker.ai trajectories.h5.
    IdtrackerH5,
    /// idtracker.ai trajectories.npy.
    IdtrackerNpy,
    /// TRex CSV, one file per individual.
    TrexCsv,
    /// TRex NPZ, one file per individual.
    TrexNpz,
    /// Frame,X,Y CSV, one file per individual.
    PerFishCsv,
    /// NumPy array (frames, individuals, 2).
    Npy,
    /// Guess from the file name and contents.
    Auto,
}

impl FormatName {
    /// The format, with `columns` for a long CSV (ignored by the others).
    pub fn with_columns(self, columns: LongColumns) -> Format {
        match self {
            FormatName::LongCsv => Format::LongCsv(columns),
            FormatName::IdtrackerCsv => Format::IdtrackerCsv,
            FormatName::IdtrackerH5 => Format::IdtrackerH5,
            FormatName::IdtrackerNpy => Format::IdtrackerNpy,
            FormatName::TrexCsv => Format::TrexCsv,
            FormatName::TrexNpz => Format::TrexNpz,
            FormatName::PerFishCsv => Format::PerFishCsv,
            FormatName::Npy => Format::Npy,
            FormatName::Auto => Format::Auto,
        }
    }
}

impl Choice for FormatName {
    const ALL: &'static [FormatName] = &[
        FormatName::LongCsv,
        FormatName::IdtrackerCsv,
        FormatName::IdtrackerH5,
        FormatName::IdtrackerNpy,
        FormatName::TrexCsv,
        FormatName::TrexNpz,
        FormatName::PerFishCsv,
        FormatName::Npy,
        FormatName::Auto,
    ];

    fn word(self) -> &'static str {
        match self {
            FormatName::LongCsv => "long-csv",
            FormatName::IdtrackerCsv => "idtracker-csv",
            FormatName::IdtrackerH5 => "idtracker-h5",
            FormatName::IdtrackerNpy => "idtracker-npy",
            FormatName::TrexCsv => "trex-csv",
            FormatName::TrexNpz => "trex-npz",
            FormatName::PerFishCsv => "per-fish-csv",
            FormatName::Npy => "npy",
            FormatName::Auto => "auto",
        }
    }
}

/// The name that `--format` and pipeline.toml accept.
impl std::fmt::Display for FormatName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.word())
    }
}

impl Format {
    /// Whether one trial is made of one file per individual.
    pub fn is_per_individual(&self) -> bool {
        matches!(self, Format::TrexCsv | Format::TrexNpz | Format::PerFishCsv)
    }

    /// The format's name as used on the command line and in pipeline.toml.
    pub fn name(&self) -> FormatName {
        match self {
            Format::LongCsv(_) => FormatName::LongCsv,
            Format::IdtrackerCsv => FormatName::IdtrackerCsv,
            Format::IdtrackerH5 => FormatName::IdtrackerH5,
            Format::IdtrackerNpy => FormatName::IdtrackerNpy,
            Format::TrexCsv => FormatName::TrexCsv,
            Format::TrexNpz => FormatName::TrexNpz,
            Format::PerFishCsv => FormatName::PerFishCsv,
            Format::Npy => FormatName::Npy,
            Format::Auto => FormatName::Auto,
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

/// The name of a [`Units`], without its scale: the words of `--units` and of pipeline.toml's
/// `units` (one table, as [`FormatName`]). The scale comes from each side's own keys: `--scale`
/// or `px_per_m` for `px`, `arena_size` for `arena`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UnitsName {
    /// Metres.
    M,
    /// Centimetres.
    Cm,
    /// Pixels (with --scale / `px_per_m`).
    Px,
    /// Units in which the arena measures `arena_size` (pipeline.toml only).
    Arena,
}

impl Choice for UnitsName {
    const ALL: &'static [UnitsName] =
        &[UnitsName::M, UnitsName::Cm, UnitsName::Px, UnitsName::Arena];

    fn word(self) -> &'static str {
        match self {
            UnitsName::M => "m",
            UnitsName::Cm => "cm",
            UnitsName::Px => "px",
            UnitsName::Arena => "arena",
        }
    }
}

/// The name that `--units` and pipeline.toml accept.
impl std::fmt::Display for UnitsName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.word())
    }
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
    /// Whether this source is the synthetic Control of docs/model.md section 9.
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
    fn format_and_units_names_are_the_documented_words() {
        let names: Vec<String> = FormatName::ALL.iter().map(|f| f.to_string()).collect();
        assert_eq!(
            names,
            [
                "long-csv",
                "idtracker-csv",
                "idtracker-h5",
                "idtracker-npy",
                "trex-csv",
                "trex-npz",
                "per-fish-csv",
                "npy",
                "auto"
            ]
        );
        for name in FormatName::ALL {
            assert_eq!(name.with_columns(LongColumns::default()).name(), *name);
            assert_eq!(FormatName::from_word(&name.to_string()), Some(*name));
        }
        let units: Vec<String> = UnitsName::ALL.iter().map(|u| u.to_string()).collect();
        assert_eq!(units, ["m", "cm", "px", "arena"]);
    }
}
