//! Cleaning tracked data into complete trials (docs/model.md section 6).
//!
//! [`clean_trial`] takes a trial already in metres (unit conversion and offset are done by
//! [`crate::data::import`]) and applies, in order: resampling to the pipeline's fps, dropping
//! detections that imply a speed above `max_speed`, filling gaps of at most `max_gap` frames,
//! splitting at longer gaps (or rejecting parts too short to keep), clipping into the arena and
//! optional smoothing. Every change is counted in a [`CleanReport`].
//!
//! Choices where docs/model.md leaves room, all reported:
//! - A source fps within [`SAME_FPS_TOLERANCE`] of the target is taken as equal: trackers
//!   write rates such as 15.00015 for a 15 fps video, and resampling would only blend every
//!   frame with its neighbour.
//! - A gap touching the first or last frame cannot be interpolated, whatever its length, so it
//!   is trimmed like a long gap.
//! - Frame numbers in the report count frames at the target fps, from 0.
//! - The speed filter compares each detection with the last one KEPT, as specified; the first
//!   detection of a track is always kept, and a track whose first detection is wrong recovers
//!   once the elapsed time allows the distance at `max_speed`.
//! - `source_fps` is the argument, not `trial.fps` (the caller knows the source's rate).
//! - Smoothing uses a centred window that shrinks symmetrically near the ends of a part, so it
//!   stays centred and the end points are kept.

use serde::{Deserialize, Serialize};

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

impl CleanSettings {
    /// Checks every setting, with its key in `[clean]` ([`crate::validate`]); cleaning trusts
    /// settings that passed.
    pub fn validate(&self) -> crate::validate::Checked {
        crate::validate::positive("max_speed", self.max_speed)?;
        crate::validate::at_least("min_trial_frames", self.min_trial_frames, 2)?;
        let window = self.smoothing_window;
        if window > 1 && window % 2 == 0 {
            return Err(crate::validate::SettingsError::new(
                "smoothing_window",
                format!("expected 0 (off) or an odd window, found {window}"),
            ));
        }
        Ok(())
    }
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
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct CleanReport {
    /// One entry per input trial.
    pub trials: Vec<TrialCleanReport>,
}

/// What cleaning changed in one input trial. Frames are counted at the target fps, from 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameStretch {
    /// First frame.
    pub start: usize,
    /// One past the last frame.
    pub end: usize,
    /// The agents whose gaps caused it.
    pub agents: Vec<usize>,
    /// Why, naming the trial, the agents and their frames.
    pub reason: String,
}

/// A part of the input kept as a clean trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
/// (docs/model.md section 6), with `settings` that passed [`CleanSettings::validate`]. Errors only for
/// invalid arguments; a trial with nothing worth keeping gives an outcome with no trials and the
/// reasons in the report.
pub fn clean_trial(
    trial: &Trial,
    source_fps: f64,
    target_fps: f64,
    settings: &CleanSettings,
) -> Result<CleanOutcome> {
    check_arguments(trial, source_fps, target_fps)?;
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
            let beside: Vec<&FrameStretch> =
                cuts.iter().filter(|c| c.end == start || c.start == end).collect();
            let mut agents: Vec<usize> = beside.iter().flat_map(|c| c.agents.clone()).collect();
            agents.sort_unstable();
            agents.dedup();
            let at: Vec<String> =
                beside.iter().map(|c| format!("{}..{}", c.start, c.end)).collect();
            // A stretch between gaps says which; a whole trial that is merely short has none.
            let why = if beside.is_empty() {
                "the whole trial".to_string()
            } else {
                format!(
                    "cut off by gaps of agent(s) {} at frames {}",
                    list(&agents),
                    at.join(" and ")
                )
            };
            rejected.push(FrameStretch {
                start,
                end,
                reason: format!(
                    "trial {}: frames {start}..{end} ({} frames) are not more than \
                     min_trial_frames = {}; {why}",
                    trial.name,
                    end - start,
                    settings.min_trial_frames,
                ),
                agents,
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

/// Refuses arguments no cleaning can honour (the settings arrive validated:
/// [`CleanSettings::validate`]).
fn check_arguments(trial: &Trial, source_fps: f64, target_fps: f64) -> Result<()> {
    for (what, fps) in [("source fps", source_fps), ("target fps", target_fps)] {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(Error::Other(format!(
                "clean {}: {what} is {fps}, expected a positive number",
                trial.name
            )));
        }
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
    /// Agent `i` of `trial`; a position with a NaN or infinite coordinate is missing.
    fn of_agent(trial: &Trial, i: usize) -> Track {
        let frames = trial.n_frames();
        let mut track = Track { x: Vec::with_capacity(frames), y: Vec::with_capacity(frames) };
        for t in 0..frames {
            let (x, y) = trial.position(t, i);
            let detected = x.is_finite() && y.is_finite();
            track.x.push(if detected { x } else { f64::NAN });
            track.y.push(if detected { y } else { f64::NAN });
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
        let mut agents = Vec::new();
        let mut reasons = Vec::new();
        for (agent, gaps) in unfilled.iter().enumerate() {
            for &(a, b) in gaps.iter().filter(|&&(a, b)| a < t && b > start) {
                if agents.last() != Some(&agent) {
                    agents.push(agent);
                }
                reasons.push(describe_gap(agent, a, b, frames, max_gap));
            }
        }
        cuts.push(FrameStretch {
            start,
            end: t,
            agents,
            reason: format!("trial {trial}: {}", reasons.join("; ")),
        });
    }
    (cuts, parts)
}

/// Numbers as `0, 4`.
fn list(values: &[usize]) -> String {
    values.iter().map(usize::to_string).collect::<Vec<_>>().join(", ")
}

/// Why agent `agent`'s gap `a..b` could not be filled.
fn describe_gap(agent: usize, a: usize, b: usize, frames: usize, max_gap: usize) -> String {
    let what = format!("agent {agent} missing in frames {a}..{b} ({} frame(s))", b - a);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::trial::Arena;
    use proptest::prelude::*;

    const NAN: f64 = f64::NAN;

    fn settings() -> CleanSettings {
        CleanSettings { max_speed: 1.0, max_gap: 3, min_trial_frames: 5, smoothing_window: 0 }
    }

    /// A one-agent trial with x as given and y = 0.5 (NaN where x is NaN).
    fn one_agent(xs: &[f64]) -> Trial {
        let mut t = Trial::new("t", 15.0, Arena { width: 1.0, height: 1.0 }, 1);
        for &x in xs {
            t.push_frame(&[x], &[if x.is_nan() { NAN } else { 0.5 }]);
        }
        t
    }

    /// Positions 0.5 everywhere except NaN in `gaps`.
    fn with_gaps(frames: usize, gaps: &[(usize, usize)]) -> Trial {
        let xs: Vec<f64> = (0..frames)
            .map(|t| if gaps.iter().any(|&(a, b)| (a..b).contains(&t)) { NAN } else { 0.5 })
            .collect();
        one_agent(&xs)
    }

    #[test]
    fn clean_leaves_complete_trial_unchanged() {
        let mut t = Trial::new("t", 15.0, Arena { width: 1.0, height: 1.0 }, 2);
        for k in 0..8 {
            let v = 0.25 + k as f64 / 64.0;
            t.push_frame(&[v, 1.0 - v], &[0.5, v]);
        }
        let out = clean_trial(&t, 15.0, 15.0, &settings()).unwrap();
        assert_eq!(out.trials, vec![t]);
        let r = &out.report.trials[0];
        assert!(!r.resampled && r.cuts.is_empty() && r.rejected.is_empty());
        assert_eq!(r.agents[1], AgentCleanReport { agent: 1, ..Default::default() });
    }

    #[test]
    fn clean_fills_gaps_up_to_max_gap() {
        let step = 1.0 / 128.0;
        let xs = [0.5, 0.5 + step, NAN, NAN, NAN, 0.5 + 5.0 * step, 0.5 + 6.0 * step];
        let out = clean_trial(&one_agent(&xs), 15.0, 15.0, &settings()).unwrap();
        let want: Vec<f64> = (0..7).map(|k| 0.5 + k as f64 * step).collect();
        assert_eq!(out.trials[0].x, want);
        assert_eq!(out.trials[0].y, vec![0.5; 7]);
        let a = &out.report.trials[0].agents[0];
        assert_eq!((a.gaps_filled, a.frames_filled, a.longest_gap), (1, 3, 3));
    }

    #[test]
    fn clean_splits_at_a_longer_gap_when_both_parts_are_long() {
        let out = clean_trial(&with_gaps(30, &[(10, 20)]), 15.0, 15.0, &settings()).unwrap();
        let names: Vec<&str> = out.trials.iter().map(|t| t.name.as_str()).collect();
        assert_eq!(names, ["t-part1", "t-part2"]);
        assert_eq!(out.trials.iter().map(Trial::n_frames).collect::<Vec<_>>(), [10, 10]);
        let r = &out.report.trials[0];
        assert_eq!((r.cuts[0].start, r.cuts[0].end), (10, 20));
        assert!(
            r.cuts[0].reason.contains("agent 0 missing in frames 10..20"),
            "{}",
            r.cuts[0].reason
        );
        assert_eq!(r.agents[0].longest_gap, 10);
    }

    #[test]
    fn clean_rejects_a_short_part_naming_trial_agent_and_frames() {
        let out = clean_trial(&with_gaps(30, &[(3, 15)]), 15.0, 15.0, &settings()).unwrap();
        assert_eq!(out.trials.len(), 1);
        assert_eq!((out.trials[0].name.as_str(), out.trials[0].n_frames()), ("t", 15));
        let r = &out.report.trials[0];
        assert_eq!((r.rejected[0].start, r.rejected[0].end), (0, 3));
        let why = &r.rejected[0].reason;
        assert!(
            why.contains("trial t") && why.contains("agent(s) 0") && why.contains("0..3"),
            "{why}"
        );
        assert_eq!(r.rejected[0].agents, vec![0]);
        assert_eq!((r.cuts[0].start, r.cuts[0].end, r.cuts[0].agents.clone()), (3, 15, vec![0]));
        assert_eq!((r.kept[0].start, r.kept[0].end), (15, 30));
    }

    #[test]
    fn a_trial_that_is_only_short_is_rejected_as_a_whole_without_gaps_named() {
        let out = clean_trial(&one_agent(&[0.1, 0.11, 0.12]), 15.0, 15.0, &settings()).unwrap();
        assert!(out.trials.is_empty());
        let why = &out.report.trials[0].rejected[0].reason;
        assert!(
            why.contains("frames 0..3 (3 frames)") && why.ends_with("the whole trial"),
            "{why}"
        );
        assert!(!why.contains("gaps"), "{why}");
    }

    #[test]
    fn clean_keeps_parts_of_more_than_min_trial_frames_only() {
        // Parts of exactly min_trial_frames (5) are rejected, of 6 kept.
        let out = clean_trial(&with_gaps(20, &[(5, 14)]), 15.0, 15.0, &settings()).unwrap();
        assert_eq!(out.trials.iter().map(Trial::n_frames).collect::<Vec<_>>(), [6]);
        assert_eq!(out.report.trials[0].rejected.len(), 1);
    }

    #[test]
    fn clean_trims_edge_gaps_even_when_short() {
        let out =
            clean_trial(&with_gaps(20, &[(0, 2), (19, 20)]), 15.0, 15.0, &settings()).unwrap();
        assert_eq!(out.trials[0].n_frames(), 17);
        let r = &out.report.trials[0];
        assert!(r.cuts[0].reason.contains("at the start"), "{}", r.cuts[0].reason);
        assert!(r.cuts[1].reason.contains("at the end"), "{}", r.cuts[1].reason);
        assert_eq!(r.agents[0].gaps_filled, 0);
    }

    #[test]
    fn clean_drops_detections_faster_than_max_speed_relative_to_last_kept() {
        // 0.25 m in one frame at 15 fps is 3.75 m/s. Frame 3 is compared with frame 1 (the last
        // kept), two frames back, and is also too far; frame 4 is back at 0.5.
        let xs = [0.5, 0.5, 0.75, 0.75, 0.5, 0.5, 0.5, 0.5];
        let out = clean_trial(&one_agent(&xs), 15.0, 15.0, &settings()).unwrap();
        let a = &out.report.trials[0].agents[0];
        assert_eq!((a.dropped_for_speed, a.gaps_filled, a.frames_filled), (2, 1, 2));
        assert_eq!(out.trials[0].x, vec![0.5; 8]);
    }

    #[test]
    fn clean_clips_positions_into_the_arena() {
        let xs = [-0.015625, 0.0, 0.5, 1.0, 1.015625, 1.0];
        let s = CleanSettings { max_speed: 100.0, min_trial_frames: 1, ..settings() };
        let out = clean_trial(&one_agent(&xs), 15.0, 15.0, &s).unwrap();
        assert_eq!(out.trials[0].x, vec![0.0, 0.0, 0.5, 1.0, 1.0, 1.0]);
        assert_eq!(out.report.trials[0].agents[0].positions_clipped, 2);
    }

    #[test]
    fn clean_smooths_with_a_centred_window_shrinking_at_the_ends() {
        let xs = [0.5, 0.5, 0.875, 0.5, 0.5];
        let s = CleanSettings {
            max_speed: 10.0,
            min_trial_frames: 1,
            smoothing_window: 3,
            ..settings()
        };
        let out = clean_trial(&one_agent(&xs), 15.0, 15.0, &s).unwrap();
        assert_eq!(out.trials[0].x, vec![0.5, 0.625, 0.625, 0.625, 0.5]);
    }

    #[test]
    fn clean_resamples_linearly_in_time() {
        // 9 frames at 20 fps span 0.4 s: 7 frames at 15 fps, frame k at source frame 4k/3.
        let xs: Vec<f64> = (0..9).map(|i| 0.5 + i as f64 / 128.0).collect();
        let mut t = one_agent(&xs);
        t.fps = 20.0;
        let s = CleanSettings { min_trial_frames: 1, ..settings() };
        let out = clean_trial(&t, 20.0, 15.0, &s).unwrap();
        let got = &out.trials[0];
        assert_eq!((got.n_frames(), got.fps), (7, 15.0));
        for k in 0..7 {
            let want = 0.5 + (4.0 * k as f64 / 3.0) / 128.0;
            assert!((got.x[k] - want).abs() < 1e-12, "frame {k}: {} vs {want}", got.x[k]);
        }
        let r = &out.report.trials[0];
        assert!(r.resampled);
        assert_eq!((r.source_frames, r.frames, r.agents[0].frames_resampled), (9, 7, 4));
    }

    #[test]
    fn resampling_next_to_a_gap_gives_a_gap() {
        let track = Track { x: vec![0.5, NAN, 0.5], y: vec![0.5, NAN, 0.5] };
        let (out, interpolated) = track.resampled(30.0, 20.0);
        // Output frame 1 sits at source frame 1.5, between the gap and frame 2.
        assert_eq!(out.x.len(), 2);
        assert!(out.x[1].is_nan());
        assert_eq!(interpolated, 0);
    }

    #[test]
    fn fps_within_tolerance_is_not_resampled() {
        let t = with_gaps(10, &[]);
        let out = clean_trial(&t, 15.00015, 15.0, &settings()).unwrap();
        assert!(!out.report.trials[0].resampled);
        assert_eq!(out.trials[0].x, t.x);
    }

    #[test]
    fn agent_never_detected_rejects_everything_with_reason() {
        let mut t = Trial::new("t", 15.0, Arena { width: 1.0, height: 1.0 }, 2);
        for _ in 0..10 {
            t.push_frame(&[0.5, NAN], &[0.5, NAN]);
        }
        let out = clean_trial(&t, 15.0, 15.0, &settings()).unwrap();
        assert!(out.trials.is_empty());
        assert!(out.report.trials[0].cuts[0].reason.contains("agent 1"));
        assert!(out.report.summary().contains("never detected"));
    }

    #[test]
    fn clean_refuses_even_smoothing_window_and_bad_fps() {
        let t = with_gaps(10, &[]);
        let s = CleanSettings { smoothing_window: 4, ..settings() };
        assert_eq!(s.validate().unwrap_err().key, "smoothing_window");
        let s = CleanSettings { max_speed: f64::NAN, ..settings() };
        assert_eq!(s.validate().unwrap_err().key, "max_speed");
        assert!(settings().validate().is_ok());
        assert!(clean_trial(&t, 0.0, 15.0, &settings()).is_err());
        assert!(clean_trial(&t, 15.0, f64::NAN, &settings()).is_err());
    }

    #[test]
    fn summary_names_trials_cuts_and_rejections() {
        let out = clean_trial(&with_gaps(30, &[(3, 15)]), 15.0, 15.0, &settings()).unwrap();
        let s = out.report.summary();
        assert!(s.contains("1 trial(s) in, 1 clean trial(s) out, 1 part(s) rejected"), "{s}");
        assert!(s.contains("cut frames 3..15") && s.contains("rejected frames 0..3"), "{s}");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Whatever the input, clean trials are complete, inside the arena, longer than
        /// min_trial_frames, and kept + cut + rejected frames account for every frame.
        #[test]
        fn clean_output_is_complete_inside_and_accounted_for(
            cells in proptest::collection::vec(prop_oneof![3 => -0.2f64..1.2, 1 => Just(f64::NAN)], 2..240),
            max_gap in 0usize..6,
            min_trial_frames in 0usize..10,
            smoothing in prop_oneof![Just(0usize), Just(3), Just(5)],
        ) {
            let n = 2;
            let frames = cells.len() / (2 * n);
            let mut t = Trial::new("p", 15.0, Arena { width: 1.0, height: 1.0 }, n);
            for f in 0..frames {
                let k = f * 2 * n;
                t.push_frame(&cells[k..k + n], &cells[k + n..k + 2 * n]);
            }
            let s = CleanSettings { max_speed: 3.0, max_gap, min_trial_frames, smoothing_window: smoothing };
            let out = clean_trial(&t, 15.0, 15.0, &s).unwrap();
            let r = &out.report.trials[0];
            let span = |a: usize, b: usize| b - a;
            let accounted: usize = r.kept.iter().map(|p| span(p.start, p.end)).sum::<usize>()
                + r.cuts.iter().map(|c| span(c.start, c.end)).sum::<usize>()
                + r.rejected.iter().map(|c| span(c.start, c.end)).sum::<usize>();
            prop_assert_eq!(accounted, frames);
            for trial in &out.trials {
                prop_assert!(!trial.has_gaps());
                prop_assert!(trial.n_frames() > min_trial_frames);
                prop_assert!(trial.x.iter().zip(&trial.y).all(|(&x, &y)| trial.arena.contains(x, y)));
            }
        }
    }
}
