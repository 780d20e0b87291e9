//! How the tool commands (`import`, `metrics`, `score`, `report --trials`) read trial files
//! given on the command line: format, units and arena flags turned into the library's types.
//! `--format` and `--units` arrive parsed ([`FormatName`], [`UnitsName`]: the words that
//! pipeline.toml accepts too); their data (`--columns`, `--scale`) is joined to them here.

use crate::data::import::{self, Conversion};
use crate::data::{readers, Arena, Format, FormatName, LongColumns, Trial, Units, UnitsName};
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// The flags that say how to read trial files.
#[derive(Debug, Clone)]
pub struct TrialInput {
    /// `--format`.
    pub format: FormatName,
    /// `--units`.
    pub units: UnitsName,
    /// `--scale` (px per metre).
    pub scale: Option<f64>,
    /// `--fps`.
    pub fps: Option<f64>,
    /// `--arena W,H`.
    pub arena: Option<String>,
    /// `--columns frame=COL,id=COL,x=COL,y=COL` (long CSV).
    pub columns: Option<String>,
    /// `--offset X,Y`.
    pub offset: Option<String>,
    /// `--flip-y`.
    pub flip_y: bool,
}

/// The flags of `shoal import` (the conversion flags repeat [`TrialInput`]'s, which win where
/// both are given).
#[derive(Debug, Clone)]
pub struct ImportOptions {
    /// Format, units, fps and arena.
    pub input: TrialInput,
    /// `--columns frame=COL,id=COL,x=COL,y=COL`.
    pub columns: Option<String>,
    /// `--offset X,Y`.
    pub offset: Option<String>,
    /// `--flip-y`.
    pub flip_y: bool,
}

fn usage(message: String) -> Error {
    Error::Usage(message)
}

/// Parses `A,B` into two finite numbers.
pub fn parse_pair(flag: &str, text: &str) -> Result<(f64, f64)> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let bad = || usage(format!("{flag}: expected two numbers `A,B`, found `{text}`"));
    if parts.len() != 2 {
        return Err(bad());
    }
    let a: f64 = parts[0].parse().map_err(|_| bad())?;
    let b: f64 = parts[1].parse().map_err(|_| bad())?;
    if !(a.is_finite() && b.is_finite()) {
        return Err(bad());
    }
    Ok((a, b))
}

/// Parses `--columns frame=COL,id=COL,x=COL,y=COL` (missing names keep their defaults).
pub fn parse_columns(text: &str) -> Result<LongColumns> {
    let mut cols = LongColumns::default();
    for part in text.split(',') {
        let Some((k, v)) = part.split_once('=') else {
            return Err(usage(format!("--columns: expected NAME=COLUMN pairs, found `{part}`")));
        };
        let v = v.trim().to_string();
        match k.trim() {
            "frame" => cols.frame = v,
            "id" => cols.id = v,
            "x" => cols.x = v,
            "y" => cols.y = v,
            other => {
                return Err(usage(format!(
                    "--columns: unknown name `{other}`; expected frame, id, x or y"
                )))
            }
        }
    }
    Ok(cols)
}

impl TrialInput {
    /// The format named by `--format` (with `--columns` for long CSV).
    pub fn format(&self, columns: Option<&str>) -> Result<Format> {
        let cols = match columns {
            Some(c) => parse_columns(c)?,
            None => LongColumns::default(),
        };
        let f = self.format.with_columns(cols);
        if columns.is_some() && !matches!(f, Format::LongCsv(_)) {
            return Err(usage("--columns applies to --format long-csv only".into()));
        }
        Ok(f)
    }

    /// The format of `--format` with this input's own `--columns`.
    pub fn read_format(&self) -> Result<Format> {
        self.format(self.columns.as_deref())
    }

    /// The units named by `--units` (and `--scale`).
    pub fn units(&self) -> Result<Units> {
        match (self.units, self.scale) {
            (UnitsName::M, None) => Ok(Units::Metres),
            (UnitsName::Cm, None) => Ok(Units::Centimetres),
            (UnitsName::Px, Some(s)) if s.is_finite() && s > 0.0 => {
                Ok(Units::Pixels { px_per_m: s })
            }
            (UnitsName::Px, _) => {
                Err(usage("--units px needs --scale PX_PER_M (a positive number)".into()))
            }
            (UnitsName::M | UnitsName::Cm, Some(_)) => {
                Err(usage("--scale applies to --units px only".into()))
            }
            (UnitsName::Arena, _) => Err(usage(
                "--units arena applies to pipeline.toml sources (with arena_size); on the \
                 command line use m, cm, or px with --scale"
                    .into(),
            )),
        }
    }

    /// The arena: `--arena`, else the configuration's.
    pub fn arena(&self, default: Arena) -> Result<Arena> {
        match &self.arena {
            None => Ok(default),
            Some(text) => {
                let (w, h) = parse_pair("--arena", text)?;
                if w <= 0.0 || h <= 0.0 {
                    return Err(usage(format!("--arena: expected positive sizes, found `{text}`")));
                }
                Ok(Arena { width: w, height: h })
            }
        }
    }
}

/// Whether a file is a canonical trial CSV (header `frame,agent,x,y`).
pub fn is_canonical_csv(path: &Path) -> bool {
    use std::io::BufRead;
    let Ok(file) = std::fs::File::open(path) else { return false };
    let mut first = String::new();
    std::io::BufReader::new(file).read_line(&mut first).is_ok()
        && first.trim_end().trim_start_matches('\u{feff}') == "frame,agent,x,y"
}

/// Reads one trial from `files` (one file, or one per individual) as the flags say. Canonical
/// CSVs are recognised by their header whatever `--format` says when it is `auto`.
pub fn read_trial(
    name: &str,
    files: &[PathBuf],
    input: &TrialInput,
    import_options: Option<&ImportOptions>,
    arena: Arena,
    default_fps: f64,
) -> Result<(Trial, f64)> {
    let columns = import_options.and_then(|o| o.columns.as_deref()).or(input.columns.as_deref());
    let format = input.format(columns)?;
    let units = input.units()?;
    if matches!(format, Format::Auto) && files.len() == 1 && is_canonical_csv(&files[0]) {
        let fps = input.fps.unwrap_or(default_fps);
        let trial = crate::data::canonical::read_csv(&files[0], fps, arena)?;
        return Ok((trial, fps));
    }
    let raw = readers::read(files, &format)?;
    let fps = input.fps.or(raw.fps).unwrap_or(default_fps);
    let offset = match import_options.and_then(|o| o.offset.as_ref()).or(input.offset.as_ref()) {
        Some(t) => parse_pair("--offset", t)?,
        None => (0.0, 0.0),
    };
    let flip_y = import_options.is_some_and(|o| o.flip_y) || input.flip_y;
    let conversion = Conversion { units, offset, flip_y };
    let trial = import::to_trial_from_files(files, name, &raw, &conversion, arena, fps)?;
    Ok((trial, fps))
}

/// The name of a trial read from `path` (its file stem).
pub fn trial_name(path: &Path) -> String {
    path.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_else(|| "trial".into())
}
