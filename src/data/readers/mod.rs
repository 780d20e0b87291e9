//! Readers of tracker formats (docs/model.md section 1: data arrive in pixels or centimetres, with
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
/// absurd value (say 10^12) must give an error, not an attempt to allocate terabytes. 200
/// million positions is 5 fish for 40 million frames (over 30 days at 15 fps), 3.2 GB as x and
/// y in f64.
pub const MAX_CELLS: usize = 200_000_000;

/// A trial's frame range may hold at most this many times more positions than its rows give
/// (plus [`SPARSE_SLACK`]): a tracker loses fish for a while, but when more than half of a
/// trial would be gaps, a frame number is wrong (one renumbered 900 to 39 000 000), and the
/// trial is refused before the gaps are allocated.
pub const MAX_SPAN_PER_POSITION: usize = 2;

/// Positions of gap that any trial may have whatever its length, so that short files with a
/// few missing frames stay readable.
pub const SPARSE_SLACK: usize = 10_000;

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
    if resolved.is_per_individual() {
        refuse_duplicate_files(files)?;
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
    check_not_empty(files, &recording)?;
    Ok(recording)
}

/// The same file twice in one per-individual set would be two identical fish.
fn refuse_duplicate_files(files: &[PathBuf]) -> Result<()> {
    let mut seen: std::collections::HashMap<PathBuf, &PathBuf> = std::collections::HashMap::new();
    for file in files {
        // Two spellings of one path (`a/f.csv`, `./a/f.csv`, a link) are one file.
        let key = std::fs::canonicalize(file).unwrap_or_else(|_| file.clone());
        if let Some(first) = seen.insert(key, file) {
            return Err(DataError::file(
                file,
                format!(
                    "is given twice for one trial (also as {}); each individual's file must \
                     appear once",
                    first.display()
                ),
            )
            .into());
        }
    }
    Ok(())
}

/// Refuses a recording without individuals, frames or a single position: whatever the format,
/// a file that holds nothing must not become an empty trial.
fn check_not_empty(files: &[PathBuf], recording: &RawRecording) -> Result<()> {
    let blame: &Path = match files {
        [one] => one,
        _ => files[0].parent().unwrap_or(&files[0]),
    };
    if recording.n_agents == 0 {
        return Err(DataError::file(blame, "holds no individuals (zero tracks)").into());
    }
    if recording.n_frames() == 0 {
        return Err(DataError::file(blame, "holds no frames").into());
    }
    if !recording.x.iter().zip(&recording.y).any(|(x, y)| x.is_finite() && y.is_finite()) {
        return Err(DataError::file(
            blame,
            format!(
                "holds no position: all {} frames x {} individuals are missing (NaN, inf or \
                 empty)",
                recording.n_frames(),
                recording.n_agents
            ),
        )
        .into());
    }
    Ok(())
}

/// One individual's track from a per-individual file: strictly increasing frame numbers.
#[derive(Debug, Clone)]
struct IndividualTrack {
    /// The file it came from (for messages).
    path: PathBuf,
    /// Frame numbers, strictly increasing.
    frames: Vec<i64>,
    /// Where each frame's row is: a 1-based line (`text`) or a 0-based array row.
    places: Vec<u64>,
    /// Whether `places` are lines of a text file.
    text: bool,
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
    warn_identical_tracks(&tracks);
    let positions: usize = tracks.iter().map(|t| t.frames.len()).sum();
    let all_frames: Vec<i64> = tracks.iter().flat_map(|t| t.frames.iter().copied()).collect();
    check_density(&all_frames, n_agents, positions, |k| {
        let mut k = k;
        for track in &tracks {
            if k < track.frames.len() {
                let place = track.places[k];
                return if track.text {
                    DataError::line(&track.path, place, String::new())
                } else {
                    DataError::at(&track.path, format!("row {place}"), String::new())
                };
            }
            k -= track.frames.len();
        }
        DataError::file(&tracks[0].path, String::new())
    })?;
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

/// Warns when two files of one trial hold the same track, bit for bit: the same fish exported
/// twice, or a file copied under another name.
fn warn_identical_tracks(tracks: &[IndividualTrack]) {
    let same = |a: &[f64], b: &[f64]| {
        a.len() == b.len() && a.iter().zip(b).all(|(p, q)| p.to_bits() == q.to_bits())
    };
    for (i, a) in tracks.iter().enumerate() {
        for b in &tracks[i + 1..] {
            if a.frames == b.frames && same(&a.x, &b.x) && same(&a.y, &b.y) {
                eprintln!(
                    "warning: {} and {} hold identical tracks (the same fish twice?)",
                    a.path.display(),
                    b.path.display()
                );
            }
        }
    }
}

/// Refuses a frame range that `positions` rows cannot plausibly fill (see
/// [`MAX_SPAN_PER_POSITION`]), before anything is allocated for it. `frames` are the rows' frame
/// numbers in any order; `locate(k)` gives the error at row `k` (its message is filled here),
/// to name the line of the outlying frame: the end of the range farther from the median.
fn check_density(
    frames: &[i64],
    n_agents: usize,
    positions: usize,
    locate: impl Fn(usize) -> DataError,
) -> Result<()> {
    let (Some(lo_at), Some(hi_at)) = (
        frames.iter().enumerate().min_by_key(|(_, &f)| f).map(|(k, _)| k),
        frames.iter().enumerate().max_by_key(|(_, &f)| f).map(|(k, _)| k),
    ) else {
        return Ok(());
    };
    let (first, last) = (frames[lo_at], frames[hi_at]);
    let span = (last as i128 - first as i128 + 1).max(0) as u128;
    let cells = span.saturating_mul(n_agents.max(1) as u128);
    let allowed = (positions as u128) * MAX_SPAN_PER_POSITION as u128 + SPARSE_SLACK as u128;
    if cells <= allowed {
        return Ok(());
    }
    let mut sorted = frames.to_vec();
    let mid = sorted.len() / 2;
    let median = *sorted.select_nth_unstable(mid).1;
    let (at, outlier) = if (last as i128 - median as i128) >= (median as i128 - first as i128) {
        (hi_at, last)
    } else {
        (lo_at, first)
    };
    let mut error = locate(at);
    error.message = format!(
        "frame {outlier} is far from the others (median frame {median}): frames {first}..={last} \
         for {} individual(s) would be {cells} positions, but the file gives {positions}, so more \
         than half would be missing; is this frame number right?",
        n_agents.max(1)
    );
    Err(error.into())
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
    let (&f1, &t1) = timed.next_back()?;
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
        places: rows.iter().map(|r| r.place).collect(),
        text,
        x: rows.iter().map(|r| r.x).collect(),
        y: rows.iter().map(|r| r.y).collect(),
        fps,
    })
}

/// The name of a header cell without its unit: `X (cm)` and `X(cm)` give `X`.
fn column_base(header_cell: &str) -> &str {
    header_cell.split('(').next().unwrap_or("").trim()
}
