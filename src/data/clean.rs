//! Cleaning tracked data into complete trials (MODEL.md section 6).
//!
//! [`clean_trial`] takes a trial already in metres (unit conversion and offset are done by
//! [`crate::data::import`]) and applies, in order: resampling to the pipeline's fps, dropping
//! detections that imply a speed above `max_speed`, filling gaps of at most `max_gap` frames,
//! splitting at longer gaps (or rejecting parts too short to keep), clipping into the arena and
//! optional smoothing. Every change is counted in a [`CleanReport`].
//!
//! Choices where MODEL.md leaves room, all reported:
//! - A source fps within [`SAME_FPS_TOLERANCE`] of the target is taken as equal: trackers
//!   write rates such as 15.00015 for a 15 fps video, and resampling would only blend every
//!   frame with its neighbour.
//! - A gap touching the first or last frame cannot be interpolated, whatever its length, so it
//!   is trimmed like a long gap.
//! - Frame numbers in the report count frames at the target fps, from 0.
//! - Smoothing uses a centred window that shrinks symmetrically near the ends of a part, so it
//!   stays centred and the end points are kept.

use serde::Serialize;

use crate::data::trial::Trial;
use crate::error::{DataError, Error, Result};

/// Validated settings of the clean stage (pipeline.toml `[clean]`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CleanSettings {
    /// Detections implying a speed above this are dropped (m/s).
    pub max_speed: f64,
    /// Gaps of at most this many frames are filled by linear interpolation.
    pub max_gap: usize,
    /// A trial split at a longer gap keeps only parts of more than this many frames.
    pub min_trial_frames: usize,
    /// Centred moving-average window in frames (odd); 0 or 1 is off.
    pub smoothing_window: usize,
}

/// Relative difference between source and target fps below which no resampling is done.
pub const SAME_FPS_TOLERANCE: f64 = 1e-4;

/// The clean trials made from one input trial, and what was changed.
#[derive(Debug, Clone, PartialEq)]
pub struct CleanOutcome {
    /// Complete trials at the target fps (none when everything was rejected).
    pub trials: Vec<Trial>,
    /// What was changed, for `derived/clean/report.json`.
    pub report: CleanReport,
}

/// What cleaning changed, per trial and agent (serialised to `derived/clean/report.json`).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct CleanReport {
    /// One entry per input trial.
    pub trials: Vec<TrialCleanReport>,
}

/// What cleaning changed in one input trial. Frames are counted at the target fps, from 0.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialCleanReport {
    /// The input trial's name.
    pub trial: String,
    /// Frame rate of the input.
    pub source_fps: f64,
    /// Frame rate of the output.
    pub target_fps: f64,
    /// Whether the input was resampled (fps differed by more than [`SAME_FPS_TOLERANCE`]).
    pub resampled: bool,
    /// Frames in the input.
    pub source_frames: usize,
    /// Frames after resampling.
    pub frames: usize,
    /// Counts per agent.
    pub agents: Vec<AgentCleanReport>,
    /// Stretches removed because some agent's gap could not be filled.
    pub cuts: Vec<FrameStretch>,
    /// Parts between cuts that were too short to keep.
    pub rejected: Vec<FrameStretch>,
    /// Parts kept as clean trials.
    pub kept: Vec<KeptPart>,
}

/// Counts of changes to one agent's track.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct AgentCleanReport {
    /// Agent index.
    pub agent: usize,
    /// Output frames interpolated between two source frames by resampling.
    pub frames_resampled: usize,
    /// Detections dropped for implying a speed above `max_speed`.
    pub dropped_for_speed: usize,
    /// Gaps of at most `max_gap` frames filled by interpolation.
    pub gaps_filled: usize,
    /// Frames filled in those gaps.
    pub frames_filled: usize,
    /// Longest run of missing frames after the speed filter (gaps at the ends included).
    pub longest_gap: usize,
    /// Positions moved into the arena (in kept parts).
    pub positions_clipped: usize,
}

/// A frame range `start..end` (end exclusive) and why it was removed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameStretch {
    /// First frame.
    pub start: usize,
    /// One past the last frame.
    pub end: usize,
    /// Why, naming the trial, the agents and their frames.
    pub reason: String,
}

/// A part of the input kept as a clean trial.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KeptPart {
    /// Name of the clean trial.
    pub name: String,
    /// First frame.
    pub start: usize,
    /// One past the last frame.
    pub end: usize,
}

impl CleanReport {
    /// Appends the trials of another report (one per cleaned input trial).
    pub fn extend(&mut self, other: CleanReport) {
        self.trials.extend(other.trials);
    }

    /// A human summary for stdout: one line per trial, one per cut or rejected part.
    pub fn summary(&self) -> String {
        let kept: usize = self.trials.iter().map(|t| t.kept.len()).sum();
        let rejected: usize = self.trials.iter().map(|t| t.rejected.len()).sum();
        let mut out = format!(
            "clean: {} trial(s) in, {kept} clean trial(s) out, {rejected} part(s) rejected\n",
            self.trials.len()
        );
        for t in &self.trials {
            let sum = |f: fn(&AgentCleanReport) -> usize| t.agents.iter().map(f).sum::<usize>();
            let longest = t.agents.iter().map(|a| a.longest_gap).max().unwrap_or(0);
            out += &format!("  {}: {} frames", t.trial, t.source_frames);
            if t.resampled {
                out += &format!(
                    " at {} fps resampled to {} at {} fps",
                    t.source_fps, t.frames, t.target_fps
                );
            }
            out += &format!(
                "; dropped {} for speed; filled {} gap(s) ({} frames); longest gap {}; clipped {}; kept {} part(s)\n",
                sum(|a| a.dropped_for_speed),
                sum(|a| a.gaps_filled),
                sum(|a| a.frames_filled),
                longest,
                sum(|a| a.positions_clipped),
                t.kept.len()
            );
            for c in &t.cuts {
                out += &format!("    cut frames {}..{}: {}\n", c.start, c.end, c.reason);
            }
            for r in &t.rejected {
                out += &format!("    rejected frames {}..{}: {}\n", r.start, r.end, r.reason);
            }
        }
        out
    }
}

/// Cleans one trial (metres, `source_fps`, NaN gaps) into complete trials at `target_fps`
/// (MODEL.md section 6). Errors only for invalid arguments; a trial with nothing worth keeping
/// gives an outcome with no trials and the reasons in the report.
pub fn clean_trial(
    trial: &Trial,
    source_fps: f64,
    target_fps: f64,
    settings: &CleanSettings,
) -> Result<CleanOutcome> {
    check_arguments(trial, source_fps, target_fps, settings)?;
    let n = trial.n_agents;
    let resampled = ((source_fps - target_fps) / target_fps).abs() > SAME_FPS_TOLERANCE;
    let mut agents: Vec<AgentCleanReport> =
        (0..n).map(|agent| AgentCleanReport { agent, ..Default::default() }).collect();
    let mut tracks: Vec<Track> = (0..n)
        .map(|i| {
            let source = Track::of_agent(trial, i);
            if resampled {
                let (track, interpolated) = source.resampled(source_fps, target_fps);
                agents[i].frames_resampled = interpolated;
                track
            } else {
                source
            }
        })
        .collect();
    let frames = tracks.first().map_or(0, |t| t.x.len());
    let dt = 1.0 / target_fps;
    let mut unfilled: Vec<Vec<(usize, usize)>> = Vec::with_capacity(n);
    for (track, report) in tracks.iter_mut().zip(&mut agents) {
        report.dropped_for_speed = track.drop_fast_detections(settings.max_speed, dt);
        let gaps = track.gaps();
        report.longest_gap = gaps.iter().map(|(a, b)| b - a).max().unwrap_or(0);
        let mut long = Vec::new();
        for (a, b) in gaps {
            if a > 0 && b < frames && b - a <= settings.max_gap {
                track.interpolate(a, b);
                report.gaps_filled += 1;
                report.frames_filled += b - a;
            } else {
                long.push((a, b));
            }
        }
        unfilled.push(long);
    }

    let (cuts, parts) = cut_at_gaps(&trial.name, frames, &unfilled, settings.max_gap);
    let mut rejected = Vec::new();
    let mut kept_ranges = Vec::new();
    for (start, end) in parts {
        if end - start > settings.min_trial_frames {
            kept_ranges.push((start, end));
        } else {
            let around: Vec<String> = cuts
                .iter()
                .filter(|c| c.end == start || c.start == end)
                .map(|c| format!("frames {}..{} ({})", c.start, c.end, c.reason))
                .collect();
            rejected.push(FrameStretch {
                start,
                end,
                reason: format!(
                    "trial {}: part of {} frames, not more than min_trial_frames = {}, beside the cut {}",
                    trial.name,
                    end - start,
                    settings.min_trial_frames,
                    around.join(" and ")
                ),
            });
        }
    }

    let mut kept = Vec::new();
    let mut trials = Vec::new();
    for (k, &(start, end)) in kept_ranges.iter().enumerate() {
        let name = if kept_ranges.len() == 1 {
            trial.name.clone()
        } else {
            format!("{}-part{}", trial.name, k + 1)
        };
        let mut part = Trial::new(name.clone(), target_fps, trial.arena, n);
        let mut columns: Vec<(Vec<f64>, Vec<f64>)> = Vec::with_capacity(n);
        for (track, report) in tracks.iter().zip(&mut agents) {
            let mut x = track.x[start..end].to_vec();
            let mut y = track.y[start..end].to_vec();
            report.positions_clipped +=
                clip_into(&mut x, &mut y, trial.arena.width, trial.arena.height);
            if settings.smoothing_window > 1 {
                x = centred_moving_average(&x, settings.smoothing_window);
                y = centred_moving_average(&y, settings.smoothing_window);
            }
            columns.push((x, y));
        }
        part.x.reserve((end - start) * n);
        part.y.reserve((end - start) * n);
        for t in 0..end - start {
            part.x.extend(columns.iter().map(|c| c.0[t]));
            part.y.extend(columns.iter().map(|c| c.1[t]));
        }
        kept.push(KeptPart { name, start, end });
        trials.push(part);
    }

    let report = TrialCleanReport {
        trial: trial.name.clone(),
        source_fps,
        target_fps,
        resampled,
        source_frames: trial.n_frames(),
        frames,
        agents,
        cuts,
        rejected,
        kept,
    };
    Ok(CleanOutcome { trials, report: CleanReport { trials: vec![report] } })
}

/// Refuses arguments no cleaning can honour.
fn check_arguments(
    trial: &Trial,
    source_fps: f64,
    target_fps: f64,
    settings: &CleanSettings,
) -> Result<()> {
    for (what, fps) in [("source fps", source_fps), ("target fps", target_fps)] {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(Error::Other(format!(
                "clean {}: {what} is {fps}, expected a positive number",
                trial.name
            )));
        }
    }
    if settings.max_speed.is_nan() || settings.max_speed <= 0.0 {
        return Err(Error::Other(format!(
            "clean.max_speed is {}, expected a positive number of m/s",
            settings.max_speed
        )));
    }
    if settings.smoothing_window > 1 && settings.smoothing_window % 2 == 0 {
        return Err(Error::Other(format!(
            "clean.smoothing_window is {}, expected an odd number (or 0 / 1 for none)",
            settings.smoothing_window
        )));
    }
    if trial.n_agents == 0 || trial.x.len() != trial.y.len() || trial.x.len() % trial.n_agents != 0
    {
        return Err(DataError::file(
            &trial.name,
            format!(
                "{} x and {} y values for {} agents: not a frames x agents grid",
                trial.x.len(),
                trial.y.len(),
                trial.n_agents
            ),
        )
        .into());
    }
    Ok(())
}

/// One agent's positions over time, NaN where missing.
#[derive(Debug, Clone, PartialEq)]
struct Track {
    x: Vec<f64>,
    y: Vec<f64>,
}

impl Track {
    /// Agent `i` of `trial`; infinite values count as missing.
    fn of_agent(trial: &Trial, i: usize) -> Track {
        let gap = |v: f64| if v.is_finite() { v } else { f64::NAN };
        let frames = trial.n_frames();
        let mut track = Track { x: Vec::with_capacity(frames), y: Vec::with_capacity(frames) };
        for t in 0..frames {
            let (x, y) = trial.position(t, i);
            let missing = !(x.is_finite() && y.is_finite());
            track.x.push(if missing { f64::NAN } else { gap(x) });
            track.y.push(if missing { f64::NAN } else { gap(y) });
        }
        track
    }

    /// The track sampled at `to` fps over the time it spans at `from` fps, by linear
    /// interpolation between the two nearest source frames (missing if either is). Also returns
    /// how many output frames fell strictly between two source frames and were interpolated.
    fn resampled(&self, from: f64, to: f64) -> (Track, usize) {
        let source_frames = self.x.len();
        if source_frames == 0 {
            return (self.clone(), 0);
        }
        // A tolerance keeps the last frame when (T - 1) * to / from is an integer up to rounding.
        let last = (source_frames - 1) as f64 * to / from;
        let frames = (last + 1e-9).floor() as usize + 1;
        let ratio = from / to;
        let mut out = Track { x: Vec::with_capacity(frames), y: Vec::with_capacity(frames) };
        let mut interpolated = 0;
        for k in 0..frames {
            let at = k as f64 * ratio;
            let i = ((at + 1e-9).floor() as usize).min(source_frames - 1);
            let w = at - i as f64;
            if w <= 1e-9 || i + 1 >= source_frames {
                out.x.push(self.x[i]);
                out.y.push(self.y[i]);
                continue;
            }
            let x = self.x[i] + w * (self.x[i + 1] - self.x[i]);
            let y = self.y[i] + w * (self.y[i + 1] - self.y[i]);
            if x.is_finite() && y.is_finite() {
                interpolated += 1;
            }
            out.x.push(x);
            out.y.push(y);
        }
        (out, interpolated)
    }

    /// Drops (sets missing) each detection that implies a speed above `max_speed` relative to
    /// the last detection kept; returns how many were dropped.
    fn drop_fast_detections(&mut self, max_speed: f64, dt: f64) -> usize {
        let mut last: Option<(usize, f64, f64)> = None;
        let mut dropped = 0;
        for t in 0..self.x.len() {
            let (x, y) = (self.x[t], self.y[t]);
            if x.is_nan() {
                continue;
            }
            if let Some((t0, x0, y0)) = last {
                let speed = (x - x0).hypot(y - y0) / ((t - t0) as f64 * dt);
                if speed > max_speed {
                    self.x[t] = f64::NAN;
                    self.y[t] = f64::NAN;
                    dropped += 1;
                    continue;
                }
            }
            last = Some((t, x, y));
        }
        dropped
    }

    /// Maximal runs `start..end` of missing frames.
    fn gaps(&self) -> Vec<(usize, usize)> {
        let mut gaps = Vec::new();
        let mut start = None;
        for (t, v) in self.x.iter().enumerate() {
            match (v.is_nan(), start) {
                (true, None) => start = Some(t),
                (false, Some(a)) => {
                    gaps.push((a, t));
                    start = None;
                }
                _ => {}
            }
        }
        if let Some(a) = start {
            gaps.push((a, self.x.len()));
        }
        gaps
    }

    /// Fills the interior gap `a..b` linearly between frames `a - 1` and `b`.
    fn interpolate(&mut self, a: usize, b: usize) {
        let span = (b - (a - 1)) as f64;
        for t in a..b {
            let w = (t - (a - 1)) as f64 / span;
            self.x[t] = self.x[a - 1] + w * (self.x[b] - self.x[a - 1]);
            self.y[t] = self.y[a - 1] + w * (self.y[b] - self.y[a - 1]);
        }
    }
}

/// The stretches to cut (frames where some agent is still missing, with the reasons) and the
/// complete parts between them.
fn cut_at_gaps(
    trial: &str,
    frames: usize,
    unfilled: &[Vec<(usize, usize)>],
    max_gap: usize,
) -> (Vec<FrameStretch>, Vec<(usize, usize)>) {
    let mut missing = vec![false; frames];
    for gaps in unfilled {
        for &(a, b) in gaps {
            missing[a..b].iter_mut().for_each(|m| *m = true);
        }
    }
    let mut cuts = Vec::new();
    let mut parts = Vec::new();
    let mut t = 0;
    while t < frames {
        let start = t;
        let cut = missing[t];
        while t < frames && missing[t] == cut {
            t += 1;
        }
        if !cut {
            parts.push((start, t));
            continue;
        }
        let reasons: Vec<String> = unfilled
            .iter()
            .enumerate()
            .flat_map(|(agent, gaps)| {
                gaps.iter()
                    .filter(move |&&(a, b)| a < t && b > start)
                    .map(move |&(a, b)| describe_gap(agent, a, b, frames, max_gap))
            })
            .collect();
        cuts.push(FrameStretch {
            start,
            end: t,
            reason: format!("trial {trial}: {}", reasons.join("; ")),
        });
    }
    (cuts, parts)
}

/// Why agent `agent`'s gap `a..b` could not be filled.
fn describe_gap(agent: usize, a: usize, b: usize, frames: usize, max_gap: usize) -> String {
    let what = format!("agent {agent} missing in frames {a}..{b} ({} frames)", b - a);
    if a == 0 && b == frames {
        format!("{what}: never detected")
    } else if a == 0 {
        format!("{what} at the start: cannot be interpolated, trimmed")
    } else if b == frames {
        format!("{what} at the end: cannot be interpolated, trimmed")
    } else {
        format!("{what}, longer than max_gap = {max_gap}: trial split")
    }
}

/// Clamps every position into `[0, w] x [0, h]`; returns how many positions moved.
fn clip_into(x: &mut [f64], y: &mut [f64], w: f64, h: f64) -> usize {
    let mut clipped = 0;
    for (px, py) in x.iter_mut().zip(y.iter_mut()) {
        let (cx, cy) = (px.clamp(0.0, w), py.clamp(0.0, h));
        if cx != *px || cy != *py {
            clipped += 1;
            (*px, *py) = (cx, cy);
        }
    }
    clipped
}

/// Centred moving average over `window` (odd) frames, the window shrinking symmetrically near
/// the ends so that it stays centred.
fn centred_moving_average(values: &[f64], window: usize) -> Vec<f64> {
    let half = window / 2;
    let n = values.len();
    (0..n)
        .map(|t| {
            let r = half.min(t).min(n - 1 - t);
            let sum: f64 = values[t - r..=t + r].iter().sum();
            sum / (2 * r + 1) as f64
        })
        .collect()
}
