//! Import: raw recordings in source units become trials in metres (the first steps of docs/model.md
//! section 6: unit conversion to metres and the arena offset), and a source's files are grouped
//! into trials.
//!
//! Nothing is resampled or filled here; gaps stay NaN for [`crate::data::clean`]. A recording
//! whose positions lie far outside the declared arena is refused, since that means wrong units,
//! scale, offset or arena size, which no later step could repair.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::data::readers::{self, detect_format, RawRecording};
use crate::data::source::{Format, SourceSpec, Units};
use crate::data::trial::{Arena, Trial};
use crate::error::{DataError, Error, Result};

/// How far beyond a wall a position may lie, as a fraction of the arena's size along that axis,
/// before the recording is taken to be in the wrong units. Tracking noise and a loosely measured
/// arena stay well within it; a cm/m or px/m mix-up does not.
pub const OUTSIDE_TOLERANCE: f64 = 0.25;

/// How source coordinates map to arena metres: `metres = (source - offset) * scale`, then
/// optionally `y = H - y`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conversion {
    /// Length units of the source.
    pub units: Units,
    /// Arena's lower-left corner in source units (subtracted before scaling).
    pub offset: (f64, f64),
    /// Flip the y axis (image coordinates grow downwards).
    pub flip_y: bool,
}

impl Conversion {
    /// The conversion a source declares.
    pub fn of_source(spec: &SourceSpec) -> Conversion {
        Conversion { units: spec.units, offset: spec.offset, flip_y: spec.flip_y }
    }
}

/// Converts a raw recording into a trial named `name` in metres, origin at the arena's corner,
/// frames renumbered from 0 (gaps kept as NaN). Errors when `fps` is not a positive number, or
/// when positions lie more than [`OUTSIDE_TOLERANCE`] of the arena's size beyond a wall.
pub fn to_trial(
    name: &str,
    raw: &RawRecording,
    conversion: &Conversion,
    arena: Arena,
    fps: f64,
) -> Result<Trial> {
    if !(fps.is_finite() && fps > 0.0) {
        return Err(DataError::file(
            name,
            format!("frame rate is {fps}, expected a positive number"),
        )
        .into());
    }
    if raw.n_agents == 0 {
        return Err(DataError::file(name, "holds no individuals").into());
    }
    if raw.x.len() != raw.y.len() || raw.x.len() % raw.n_agents != 0 {
        return Err(DataError::file(
            name,
            format!(
                "{} x and {} y values for {} individuals: not a frames x individuals grid",
                raw.x.len(),
                raw.y.len(),
                raw.n_agents
            ),
        )
        .into());
    }
    let scale = conversion.units.metres_per_unit(arena.width, arena.height);
    if !(scale.is_finite() && scale > 0.0) {
        return Err(DataError::file(
            name,
            format!(
                "units {} give {scale} metres per unit, expected a positive number",
                conversion.units
            ),
        )
        .into());
    }
    let (ox, oy) = conversion.offset;
    let x: Vec<f64> = raw.x.iter().map(|&v| (v - ox) * scale).collect();
    let y: Vec<f64> = raw
        .y
        .iter()
        .map(|&v| {
            let m = (v - oy) * scale;
            if conversion.flip_y {
                arena.height - m
            } else {
                m
            }
        })
        .collect();
    let trial = Trial { name: name.to_owned(), fps, arena, n_agents: raw.n_agents, x, y };
    check_inside(&trial, raw.first_frame, conversion, scale)?;
    Ok(trial)
}

/// [`to_trial`] for a recording read from `files`: its errors name the file (the directory of
/// a per-individual set) rather than the trial, so that a user knows which input to fix.
pub fn to_trial_from_files(
    files: &[PathBuf],
    name: &str,
    raw: &RawRecording,
    conversion: &Conversion,
    arena: Arena,
    fps: f64,
) -> Result<Trial> {
    to_trial(name, raw, conversion, arena, fps).map_err(|e| match e {
        Error::Data(mut d) if d.file == Path::new(name) => {
            // Per-individual files: agent k is file k, so a position names its file.
            let agent_file = match d.location {
                crate::error::Location::Frame(_) if files.len() == raw.n_agents => d
                    .message
                    .strip_prefix("agent ")
                    .and_then(|m| m.split(' ').next())
                    .and_then(|k| k.parse::<usize>().ok())
                    .and_then(|k| files.get(k)),
                _ => None,
            };
            if let Some(blame) = agent_file.map(PathBuf::as_path).or_else(|| blamed_file(files)) {
                d.file = blame.to_path_buf();
            }
            Error::Data(d)
        }
        other => other,
    })
}

/// The path an error about a trial read from `files` names.
fn blamed_file(files: &[PathBuf]) -> Option<&Path> {
    match files {
        [] => None,
        [one] => Some(one),
        [first, ..] => Some(first.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(first)),
    }
}

/// A number for a message: three decimals, or scientific notation when that would be long
/// (a 1e308 cell must not print 309 digits).
pub fn compact(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-3..1e6).contains(&v.abs()) {
        format!("{v:.3e}")
    } else {
        format!("{v:.3}")
    }
}

/// Refuses a trial with positions far outside its arena, naming the first one (by its frame
/// number in the file, `first_frame` + index) and the extent.
fn check_inside(
    trial: &Trial,
    first_frame: i64,
    conversion: &Conversion,
    scale: f64,
) -> Result<()> {
    let Arena { width: w, height: h } = trial.arena;
    let (mx, my) = (OUTSIDE_TOLERANCE * w, OUTSIDE_TOLERANCE * h);
    let far = |x: f64, y: f64| x < -mx || x > w + mx || y < -my || y > h + my;
    let mut first: Option<(usize, usize)> = None;
    let mut count = 0usize;
    let (mut lo_x, mut hi_x, mut lo_y, mut hi_y) =
        (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for (k, (&x, &y)) in trial.x.iter().zip(&trial.y).enumerate() {
        if !(x.is_finite() && y.is_finite()) {
            continue;
        }
        (lo_x, hi_x, lo_y, hi_y) = (lo_x.min(x), hi_x.max(x), lo_y.min(y), hi_y.max(y));
        if far(x, y) {
            count += 1;
            first.get_or_insert((k / trial.n_agents, k % trial.n_agents));
        }
    }
    let Some((frame, agent)) = first else { return Ok(()) };
    let (x, y) = trial.position(frame, agent);
    let c = compact;
    Err(DataError::frame(
        &trial.name,
        (first_frame + frame as i64).max(0) as u64,
        format!(
            "agent {agent} is at ({}, {}) m, far outside the {w} x {h} m arena \
             ({count} positions lie more than {:.0} % of the arena's size beyond a wall; \
             positions span x {}..{} m, y {}..{} m). The units \
             ({}, {scale} m per unit), the offset {:?} or the arena size must be wrong",
            c(x),
            c(y),
            OUTSIDE_TOLERANCE * 100.0,
            c(lo_x),
            c(hi_x),
            c(lo_y),
            c(hi_y),
            conversion.units,
            conversion.offset
        ),
    )
    .into())
}

/// Reads every trial of a source, in metres at the source's fps: one file per trial for
/// single-file formats, the files of one directory (sorted by name) per trial for
/// per-individual formats. The fps is `spec.fps`, else the file's metadata, else `default_fps`;
/// it is returned beside each trial (and is the trial's `fps`).
///
/// Trials are named `<source>-<file stem>` (single-file) or `<source>-<directory name>`
/// (per-individual); where two would share a name, the parent directory names the trial instead
/// (`<source>-<parent>`), then a counter.
pub fn load_source(spec: &SourceSpec, arena: Arena, default_fps: f64) -> Result<Vec<(Trial, f64)>> {
    if spec.files.is_empty() {
        return Err(Error::Usage(format!("source `{}` lists no files", spec.name)));
    }
    let groups = group_files(&spec.files, &spec.format)?;
    let names = trial_names(&spec.name, &groups);
    let conversion = Conversion::of_source(spec);
    let mut trials = Vec::with_capacity(groups.len());
    for (group, name) in groups.iter().zip(names) {
        let raw = readers::read(&group.files, &spec.format)?;
        let fps = spec.fps.or(raw.fps).unwrap_or(default_fps);
        let trial = to_trial_from_files(&group.files, &name, &raw, &conversion, arena, fps)?;
        trials.push((trial, fps));
    }
    Ok(trials)
}

/// The files of one trial and the path its name derives from.
#[derive(Debug, Clone, PartialEq)]
struct FileGroup {
    /// The trial's files (one per individual for per-individual formats).
    files: Vec<PathBuf>,
    /// The file (single-file formats) or directory (per-individual formats) naming the trial.
    named_by: PathBuf,
    /// Whether `named_by` is a directory (its name is used whole, not its stem).
    is_directory: bool,
}

/// Groups files into trials, keeping the order in which groups first appear.
fn group_files(files: &[PathBuf], format: &Format) -> Result<Vec<FileGroup>> {
    let mut groups: Vec<FileGroup> = Vec::new();
    let mut group_of_dir: HashMap<PathBuf, usize> = HashMap::new();
    for file in files {
        let per_individual = match format {
            Format::Auto => detect_format(file)?.is_per_individual(),
            other => other.is_per_individual(),
        };
        if !per_individual {
            groups.push(FileGroup {
                files: vec![file.clone()],
                named_by: file.clone(),
                is_directory: false,
            });
            continue;
        }
        let dir = file.parent().map(Path::to_path_buf).unwrap_or_default();
        match group_of_dir.get(&dir) {
            Some(&k) => groups[k].files.push(file.clone()),
            None => {
                group_of_dir.insert(dir.clone(), groups.len());
                groups.push(FileGroup {
                    files: vec![file.clone()],
                    named_by: dir,
                    is_directory: true,
                });
            }
        }
    }
    for group in &mut groups {
        if group.is_directory {
            group.files.sort_by(|a, b| a.file_name().cmp(&b.file_name()));
        }
    }
    Ok(groups)
}

/// Unique trial names `<source>-<name>` for the groups (see [`load_source`]).
fn trial_names(source: &str, groups: &[FileGroup]) -> Vec<String> {
    let own_name = |path: &Path, is_directory: bool| -> String {
        let part = if is_directory { path.file_name() } else { path.file_stem() };
        part.map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "trial".into())
    };
    let short: Vec<String> = groups.iter().map(|g| own_name(&g.named_by, g.is_directory)).collect();
    let mut counts: HashMap<&str, usize> = HashMap::new();
    for s in &short {
        *counts.entry(s).or_default() += 1;
    }
    let longer: Vec<String> = groups
        .iter()
        .zip(&short)
        .map(|(g, s)| {
            if counts[s.as_str()] == 1 {
                return s.clone();
            }
            match g.named_by.parent().and_then(Path::file_name) {
                // Trackers write one generic file name per session folder
                // (idtracker.ai's `trajectories.csv`): the folder names the trial.
                Some(parent) => parent.to_string_lossy().into_owned(),
                None => s.clone(),
            }
        })
        .collect();
    let mut seen: HashMap<String, usize> = HashMap::new();
    longer
        .into_iter()
        .map(|s| {
            let n = seen.entry(s.clone()).or_default();
            *n += 1;
            if *n == 1 {
                format!("{source}-{s}")
            } else {
                format!("{source}-{s}-{n}")
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn raw(xs: Vec<f64>, ys: Vec<f64>, n_agents: usize) -> RawRecording {
        RawRecording { n_agents, x: xs, y: ys, first_frame: 7, fps: None, format: Format::Npy }
    }

    #[test]
    fn to_trial_scales_offsets_and_flips() {
        let r = raw(vec![110.0, 60.0], vec![20.0, f64::NAN], 1);
        let conv = Conversion { units: Units::Centimetres, offset: (10.0, 0.0), flip_y: true };
        let arena = Arena { width: 2.0, height: 1.0 };
        let t = to_trial("s-a", &r, &conv, arena, 15.0).unwrap();
        assert_eq!((t.n_frames(), t.n_agents, t.fps), (2, 1, 15.0));
        assert_eq!(t.x, vec![1.0, 0.5]);
        assert_eq!(t.y[0], 0.8);
        assert!(t.y[1].is_nan());
    }

    #[test]
    fn to_trial_refuses_positions_far_outside_arena() {
        // Centimetres declared as metres: 30 "m" in a 1 m arena.
        let r = raw(vec![0.5, 30.0], vec![0.5, 0.5], 1);
        let conv = Conversion { units: Units::Metres, offset: (0.0, 0.0), flip_y: false };
        let e = to_trial("s-a", &r, &conv, Arena { width: 1.0, height: 1.0 }, 15.0)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("s-a: frame 8") && e.contains("far outside") && e.contains("units"),
            "{e}"
        );
    }

    #[test]
    fn errors_name_the_input_file_the_frame_as_in_the_file_and_compact_values() {
        let r = raw(vec![0.5, 1e308], vec![0.5, 0.5], 1);
        let conv = Conversion { units: Units::Centimetres, offset: (0.0, 0.0), flip_y: false };
        let files = [PathBuf::from("in/long.csv")];
        let e =
            to_trial_from_files(&files, "out", &r, &conv, Arena { width: 1.0, height: 1.0 }, 15.0)
                .unwrap_err()
                .to_string();
        assert!(e.contains("in/long.csv: frame 8"), "{e}");
        assert!(e.contains("1.000e306") && e.len() < 600, "{e}");
        let none = RawRecording { n_agents: 0, x: vec![], y: vec![], ..r };
        let e = to_trial_from_files(
            &files,
            "out",
            &none,
            &conv,
            Arena { width: 1.0, height: 1.0 },
            15.0,
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("data error: in/long.csv:"), "{e}");
    }

    #[test]
    fn to_trial_accepts_positions_just_past_a_wall() {
        let r = raw(vec![-0.2, 1.2], vec![1.24, -0.24], 1);
        let conv = Conversion { units: Units::Metres, offset: (0.0, 0.0), flip_y: false };
        assert!(to_trial("s", &r, &conv, Arena { width: 1.0, height: 1.0 }, 15.0).is_ok());
    }

    #[test]
    fn groups_per_individual_files_by_directory_and_names_uniquely() {
        let files: Vec<PathBuf> =
            ["a/t1/f1.csv", "a/t1/f0.csv", "a/t2/f0.csv"].iter().map(PathBuf::from).collect();
        let groups = group_files(&files, &Format::PerFishCsv).unwrap();
        assert_eq!(groups.len(), 2);
        assert_eq!(
            groups[0].files,
            vec![PathBuf::from("a/t1/f0.csv"), PathBuf::from("a/t1/f1.csv")]
        );
        assert_eq!(trial_names("src", &groups), vec!["src-t1", "src-t2"]);

        let files: Vec<PathBuf> = ["x/trajectories.csv", "y/trajectories.csv", "z.csv"]
            .iter()
            .map(PathBuf::from)
            .collect();
        let groups = group_files(&files, &Format::IdtrackerCsv).unwrap();
        assert_eq!(trial_names("s", &groups), vec!["s-x", "s-y", "s-z"]);
    }
}
