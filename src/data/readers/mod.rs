//! Readers of tracker formats (MODEL.md section 1: data arrive in pixels or centimetres, with
//! gaps). Each reader returns one [`RawRecording`] in SOURCE units with NaN for every missing
//! detection; unit conversion, offsets and frame renumbering belong to [`crate::data::import`].
//!
//! One file per format; [`read`] dispatches on [`Format`] and [`detect_format`] resolves
//! [`Format::Auto`] from the file name and contents.

mod detect;
mod idtracker_csv;
mod idtracker_h5;
mod idtracker_npy;
mod long_csv;
mod npy;
mod numpy_header;
mod per_fish_csv;
mod pickle;
mod table;
mod trex_csv;
mod trex_npz;

use std::path::{Path, PathBuf};

use crate::data::source::Format;
use crate::error::{DataError, Error, Result};

pub use detect::detect_format;

/// Largest number of positions (frames x agents) a reader accepts: a frame column with one
/// absurd value (say 10^12) must give an error, not an attempt to allocate terabytes.
const MAX_CELLS: usize = 200_000_000;

/// One recording as a tracker wrote it: positions in source units, gaps as NaN.
#[derive(Debug, Clone, PartialEq)]
pub struct RawRecording {
    /// Number of individuals N.
    pub n_agents: usize,
    /// x coordinates, frame-major (`x[t * n_agents + i]`), NaN where not detected.
    pub x: Vec<f64>,
    /// y coordinates, same layout as `x`.
    pub y: Vec<f64>,
    /// Source frame number of the first frame (frames are consecutive from there).
    pub first_frame: i64,
    /// Frame rate read from the file's metadata (or its time column), when it has one.
    pub fps: Option<f64>,
    /// The format actually read (the guess, when [`Format::Auto`] was asked for).
    pub format: Format,
}

impl RawRecording {
    /// Number of frames T.
    pub fn n_frames(&self) -> usize {
        self.x.len().checked_div(self.n_agents).unwrap_or(0)
    }
}

/// Reads one trial's files in `format`: one file for single-file formats, one file per
/// individual (agents in the order given) for [`Format::is_per_individual`] formats.
pub fn read(files: &[PathBuf], format: &Format) -> Result<RawRecording> {
    let Some(first) = files.first() else {
        return Err(Error::Usage(format!("no file given to read as {}", format.name())));
    };
    let resolved = match format {
        Format::Auto => {
            let guess = detect_format(first)?;
            for other in &files[1..] {
                let other_guess = detect_format(other)?;
                if other_guess.name() != guess.name() {
                    return Err(DataError::file(
                        other,
                        format!(
                            "looks like {} but {} looks like {}; all files of a trial must \
                             share one format",
                            other_guess.name(),
                            first.display(),
                            guess.name()
                        ),
                    )
                    .into());
                }
            }
            guess
        }
        other => other.clone(),
    };
    if !resolved.is_per_individual() && files.len() > 1 {
        return Err(DataError::file(
            &files[1],
            format!(
                "format {} holds a whole trial in one file, but {} files were given for one \
                 trial ({} first)",
                resolved.name(),
                files.len(),
                first.display()
            ),
        )
        .into());
    }
    let mut recording = match &resolved {
        Format::LongCsv(columns) => long_csv::read(first, columns)?,
        Format::IdtrackerCsv => idtracker_csv::read(first)?,
        Format::IdtrackerH5 => idtracker_h5::read(first)?,
        Format::IdtrackerNpy => idtracker_npy::read(first)?,
        Format::Npy => npy::read(first)?,
        Format::TrexCsv => {
            merge_individuals(files.iter().map(|f| trex_csv::read(f)).collect::<Result<_>>()?)?
        }
        Format::TrexNpz => {
            merge_individuals(files.iter().map(|f| trex_npz::read(f)).collect::<Result<_>>()?)?
        }
        Format::PerFishCsv => {
            merge_individuals(files.iter().map(|f| per_fish_csv::read(f)).collect::<Result<_>>()?)?
        }
        Format::Auto => {
            return Err(Error::Other(format!(
                "internal: format detection of {} returned auto",
                first.display()
            )))
        }
    };
    recording.format = resolved;
    Ok(recording)
}

/// One individual's track from a per-individual file: strictly increasing frame numbers.
#[derive(Debug, Clone)]
struct IndividualTrack {
    /// The file it came from (for messages).
    path: PathBuf,
    /// Frame numbers, strictly increasing.
    frames: Vec<i64>,
    /// x per frame, NaN where missing.
    x: Vec<f64>,
    /// y per frame, NaN where missing.
    y: Vec<f64>,
    /// Frame rate from the file's time column, when it has one.
    fps: Option<f64>,
}

/// Joins per-individual tracks into one recording, aligned by frame number: agent i is file i,
/// the frame range is the union of the files' ranges and frames a file lacks are NaN. The files
/// must overlap in time (otherwise they cannot be one trial) and agree on fps.
fn merge_individuals(tracks: Vec<IndividualTrack>) -> Result<RawRecording> {
    let ranges: Vec<(i64, i64)> = tracks
        .iter()
        .map(|t| match (t.frames.first(), t.frames.last()) {
            (Some(&a), Some(&b)) => Ok((a, b)),
            _ => Err(DataError::file(&t.path, "holds no frames")),
        })
        .collect::<std::result::Result<_, _>>()?;
    let first = ranges.iter().map(|r| r.0).min().unwrap_or(0);
    let last = ranges.iter().map(|r| r.1).max().unwrap_or(0);
    // Every file must share at least one frame with every other: max of starts <= min of ends.
    let (latest_start_at, latest_start) =
        ranges.iter().enumerate().max_by_key(|(_, r)| r.0).map(|(k, r)| (k, r.0)).unwrap_or((0, 0));
    let (earliest_end_at, earliest_end) =
        ranges.iter().enumerate().min_by_key(|(_, r)| r.1).map(|(k, r)| (k, r.1)).unwrap_or((0, 0));
    if latest_start > earliest_end {
        let a = &tracks[latest_start_at];
        let b = &tracks[earliest_end_at];
        return Err(DataError::file(
            &a.path,
            format!(
                "frames {}..={} do not overlap frames {}..={} of {}: the files of one trial \
                 must cover a common time span",
                ranges[latest_start_at].0,
                ranges[latest_start_at].1,
                ranges[earliest_end_at].0,
                ranges[earliest_end_at].1,
                b.path.display()
            ),
        )
        .into());
    }
    let fps = agreed_fps(&tracks)?;
    let n_agents = tracks.len();
    let n_frames = frame_count(&tracks[0].path, first, last, n_agents)?;
    let mut x = vec![f64::NAN; n_frames * n_agents];
    let mut y = vec![f64::NAN; n_frames * n_agents];
    for (agent, track) in tracks.iter().enumerate() {
        for (k, &frame) in track.frames.iter().enumerate() {
            let cell = (frame - first) as usize * n_agents + agent;
            x[cell] = track.x[k];
            y[cell] = track.y[k];
        }
    }
    Ok(RawRecording { n_agents, x, y, first_frame: first, fps, format: Format::Auto })
}

/// The fps the tracks agree on (relative difference below 1e-6), if any of them has one.
fn agreed_fps(tracks: &[IndividualTrack]) -> Result<Option<f64>> {
    let mut agreed: Option<(f64, &Path)> = None;
    for track in tracks {
        let Some(fps) = track.fps else { continue };
        match agreed {
            None => agreed = Some((fps, &track.path)),
            Some((a, path)) if ((fps - a) / a).abs() > 1e-6 => {
                return Err(DataError::file(
                    &track.path,
                    format!(
                        "frame rate {fps} (from its time column) differs from {a} of {}",
                        path.display()
                    ),
                )
                .into());
            }
            Some(_) => {}
        }
    }
    Ok(agreed.map(|(fps, _)| fps))
}

/// Number of frames in `first..=last`, refusing ranges too large to hold `n_agents` agents.
fn frame_count(path: &Path, first: i64, last: i64, n_agents: usize) -> Result<usize> {
    let span = last.checked_sub(first).and_then(|d| d.checked_add(1)).unwrap_or(i64::MAX);
    let frames = usize::try_from(span).unwrap_or(usize::MAX);
    if frames.saturating_mul(n_agents.max(1)) > MAX_CELLS {
        return Err(DataError::file(
            path,
            format!(
                "frames run from {first} to {last} for {n_agents} individual(s): more than \
                 {MAX_CELLS} positions; is the frame column right?"
            ),
        )
        .into());
    }
    Ok(frames)
}

/// Frame rate from a time column in seconds beside frame numbers: frames elapsed over seconds
/// elapsed between the first and last rows with a finite time, which averages away the rounding
/// of times written with few decimals.
fn fps_from_times(frames: &[i64], times: &[f64]) -> Option<f64> {
    let mut timed = frames.iter().zip(times).filter(|(_, t)| t.is_finite());
    let (&f0, &t0) = timed.next()?;
    let (&f1, &t1) = timed.last()?;
    let fps = (f1 - f0) as f64 / (t1 - t0);
    (fps.is_finite() && fps > 0.0).then_some(fps)
}

/// One row of a per-individual file: where it is (line, or row index for binary files) and
/// what it says.
#[derive(Debug, Clone, Copy)]
struct TrackRow {
    /// 1-based line of a text file, or 0-based row of an array file.
    place: u64,
    /// Frame number.
    frame: i64,
    /// x, NaN when missing.
    x: f64,
    /// y, NaN when missing.
    y: f64,
}

/// A track from rows in any order (they carry their frame numbers, so sorting is safe); a frame
/// given twice is an error naming both places. `text` says whether places are lines.
fn track_from_rows(
    path: &Path,
    mut rows: Vec<TrackRow>,
    text: bool,
    fps: Option<f64>,
) -> Result<IndividualTrack> {
    rows.sort_by_key(|r| r.frame);
    for pair in rows.windows(2) {
        if pair[0].frame == pair[1].frame {
            let (a, b) =
                if pair[0].place < pair[1].place { (pair[0], pair[1]) } else { (pair[1], pair[0]) };
            let message = format!(
                "frame {} appears twice (also at {} {}); expected one row per frame",
                b.frame,
                if text { "line" } else { "row" },
                a.place
            );
            return Err(if text {
                DataError::line(path, b.place, message)
            } else {
                DataError::frame(path, b.frame.max(0) as u64, message)
            }
            .into());
        }
    }
    Ok(IndividualTrack {
        path: path.to_path_buf(),
        frames: rows.iter().map(|r| r.frame).collect(),
        x: rows.iter().map(|r| r.x).collect(),
        y: rows.iter().map(|r| r.y).collect(),
        fps,
    })
}

/// The name of a header cell without its unit: `X (cm)` and `X(cm)` give `X`.
fn column_base(header_cell: &str) -> &str {
    header_cell.split('(').next().unwrap_or("").trim()
}
