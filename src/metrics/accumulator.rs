//! The incremental histogram accumulator (docs/model.md sections 2 and 3): the one implementation of
//! the six histograms, fed one frame at a time by the simulator's hot loop and by [`histograms`]
//! for stored trials. It keeps only the previous frame and each agent's last direction, and does
//! not allocate per frame.
//!
//! Directions are kept as unit vectors `v / |v|`, so the polarisation needs no trigonometry, and
//! the angular speed is binned through a pseudo-angle of the turn (see `TurnCounter`) rather than
//! an `atan2`; both give the bins of the definitions up to the last ulp.

use std::ops::Index;

use serde::{Deserialize, Serialize};

use super::histogram::{
    correct_bin, guess_index, slots, BinCounter, Histogram, Margin, Slot, ROUNDING_MAGIC,
};
use super::metric::{Metric, PerMetric};
use super::{BinSpec, MetricsSettings};
use crate::data::trial::{Arena, Trial};
use crate::error::{DataError, Error, Result};
use crate::simd::InstructionSet;

/// The six histograms of one trial, keyed as in docs/model.md section 3.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HistogramSet {
    /// The trial's name, for messages (empty for an unnamed simulation).
    pub name: String,
    /// The histogram of each metric; `E` is the presence grid, row-major (y rows, x columns).
    #[serde(flatten)]
    pub histograms: PerMetric<Histogram>,
    /// Frames T counted.
    pub frames: usize,
    /// Agents N.
    pub agents: usize,
}

impl HistogramSet {
    /// The same set under another name.
    pub fn with_name(mut self, name: impl Into<String>) -> Self {
        self.name = name.into();
        self
    }
}

impl Index<Metric> for HistogramSet {
    type Output = Histogram;

    fn index(&self, metric: Metric) -> &Histogram {
        &self.histograms[metric]
    }
}

/// Number of cells of the turn lookup table over the pseudo-angle range `[-2, 2]`; fine enough
/// that a cell rarely holds a bin edge, so the correction rarely runs.
const TURN_TABLE_CELLS: usize = 2048;

/// Counts the angular speeds `wrap(phi1 - phi0) * fps` of turns between two direction vectors
/// without `atan2`.
///
/// The turn angle of `(dot, cross)` is ordered like its *pseudo-angle* `1 - r` (cross >= 0) or
/// `r - 1` (cross < 0), `r = dot / (|dot| + |cross|)`, a monotone map of `(-pi, pi]` onto
/// `(-2, 2]`. The angular-speed edges are mapped once through it; a sample is then located by a
/// lookup table and checked against the mapped edges. That is the definition of the bins here.
///
/// Where every edge lies well inside `|angle| < asin(TURN_ARC_DOMAIN)` (the paper's bins at
/// 12 fps or more), [`TurnCounter::lane_bins`] first takes the bins of all lanes from the angle
/// itself (`TurnArc`), and uses the pseudo-angle only for a lane near an edge.
#[derive(Debug, Clone)]
struct TurnCounter {
    /// Bounds in pseudo-angle, and counts.
    slots: Box<[Slot]>,
    /// Bin of the lower end of each table cell.
    table: Box<[u32]>,
    /// Bin of a zero turn (an agent that keeps its direction).
    zero: usize,
    /// The bins from the angle, when the edges allow it.
    arc: Option<TurnArc>,
}

/// The largest `|cross|` (the sine of the turn of two unit vectors) whose turn [`TurnArc`] takes
/// from its arcsine series, and up to which every edge must lie for it.
const TURN_ARC_DOMAIN: f64 = 0.5;

/// How far from an edge, in radians, a turn from [`turn_arc`] must lie for its side to be
/// certain: the series' truncation (at most `x^15 c_7 / (1 - x^2)`, 5.7e-7 for `|x| <= 0.5`),
/// the rounding of the series and of `|(dot, cross)|` about 1 (some 1e-15), with room to spare.
const TURN_ARC_MARGIN: f64 = 2e-6;

/// The angle of a turn `(dot, cross)` of two unit vectors with `dot > 0` and
/// `|cross| <= TURN_ARC_DOMAIN`: `asin(cross)` by its Taylor series to `x^13` (within 5.7e-7;
/// the terms are positive, so the series falls short by at most that).
#[inline(always)]
fn turn_arc(cross: f64) -> f64 {
    // c_k = (2k)! / (4^k (k!)^2 (2k + 1)), k = 1..6.
    const C: [f64; 6] =
        [1.0 / 6.0, 3.0 / 40.0, 5.0 / 112.0, 35.0 / 1152.0, 63.0 / 2816.0, 231.0 / 13312.0];
    let x2 = cross * cross;
    let mut p = C[5];
    for c in C[..5].iter().rev() {
        p = p * x2 + c;
    }
    cross + cross * x2 * p
}

/// The angular-speed bins as a [`BinCounter`] of the turn angle times the frame rate, for turns
/// inside the arcsine's domain, and the bins of the turns outside it on either side.
#[derive(Debug, Clone)]
struct TurnArc {
    omega: BinCounter,
    fps: f64,
    /// [`TURN_ARC_MARGIN`] in bins.
    margin: Margin,
    /// The bins of turns beyond the domain: clockwise (cross < 0), anticlockwise (cross >= 0).
    below: u32,
    above: u32,
}

fn pseudo_angle(dot: f64, cross: f64) -> f64 {
    let r = dot / (dot.abs() + cross.abs());
    if cross >= 0.0 {
        1.0 - r
    } else {
        r - 1.0
    }
}

impl TurnCounter {
    fn new(spec: &BinSpec, fps: f64) -> Self {
        let pi = std::f64::consts::PI;
        let angles: Vec<f64> = spec.edges().iter().map(|omega| omega / fps).collect();
        let edges: Vec<f64> = angles
            .iter()
            .map(|&angle| {
                // Turns lie in (-pi, pi]: an edge beyond either end is never or always reached.
                if angle <= -pi {
                    f64::NEG_INFINITY
                } else if angle > pi {
                    f64::INFINITY
                } else if angle.abs() == std::f64::consts::FRAC_PI_2 {
                    // cos(pi/2) is 6e-17, not 0; axis-aligned moves (an agent sliding along a
                    // wall) turn by exactly pi/2, which atan2 reports exactly.
                    pseudo_angle(0.0, angle.signum())
                } else if angle == pi {
                    pseudo_angle(-1.0, 0.0)
                } else {
                    pseudo_angle(angle.cos(), angle.sin())
                }
            })
            .collect();
        let slots = slots(&edges);
        let locate = |q: f64| correct_bin(&slots, 0, q);
        let table = (0..TURN_TABLE_CELLS)
            .map(|c| locate(-2.0 + 4.0 * c as f64 / TURN_TABLE_CELLS as f64) as u32)
            .collect();
        let zero = locate(0.0);
        // Every inner edge well inside the domain, or beyond a half turn (never or always
        // passed): the bins beyond the domain on either side are then those of a half turn.
        let inner = &angles[1..angles.len().saturating_sub(1)];
        let reach = TURN_ARC_DOMAIN.asin() - 1e-3;
        let arc = inner.iter().all(|&a| a.abs() < reach || a <= -pi || a > pi).then(|| {
            let omega = BinCounter::new(spec);
            TurnArc {
                margin: Margin::new(
                    omega.position(TURN_ARC_MARGIN * fps) - omega.position(0.0) + 1e-9,
                    omega.len(),
                ),
                omega,
                fps,
                below: locate(-2.0) as u32,
                above: locate(2.0) as u32,
            }
        });
        TurnCounter { slots, table, zero, arc }
    }

    /// The bin of the pseudo-angle `q` from the table cell guessed by [`turn_cell_bits`].
    #[inline(always)]
    fn bin_of(&self, cell: usize, q: f64) -> usize {
        let guess = self.table.get(cell).map_or(0, |&k| k as usize);
        correct_bin(&self.slots, guess, q)
    }

    /// The bin of each lane's turn `(dot[l], cross[l])` (the dot and cross products of two unit
    /// vectors), as the pseudo-angle gives it.
    #[inline(always)]
    fn lane_bins<const L: usize>(&self, dot: &[f64; L], cross: &[f64; L]) -> [u32; L] {
        if let Some(arc) = &self.arc {
            let mut bins = [0u32; L];
            let mut near = false;
            for l in 0..L {
                let (d, c) = (dot[l], cross[l]);
                let inside = (d > 0.0) & (c.abs() <= TURN_ARC_DOMAIN);
                let t = arc.omega.position(turn_arc(c) * arc.fps);
                let (k, unsure) = arc.margin.bin_at(t);
                // cross = 0 with dot > 0 is a turn of exactly 0 (the pseudo-angle's 0).
                let straight = c == 0.0;
                let beyond = if c >= 0.0 { arc.above } else { arc.below };
                let k = if straight { self.zero as u32 } else { k };
                bins[l] = if inside { k } else { beyond };
                near |= inside & !straight & unsure;
            }
            if !near {
                return bins;
            }
        }
        self.table_bins(dot, cross)
    }

    /// [`TurnCounter::lane_bins`] by the pseudo-angle and the table, lane by lane.
    #[inline(never)]
    fn table_bins<const L: usize>(&self, dot: &[f64; L], cross: &[f64; L]) -> [u32; L] {
        std::array::from_fn(|l| {
            let q = pseudo_angle(dot[l], cross[l]);
            self.bin_of(guess_index(turn_cell_bits(q)), q) as u32
        })
    }
}

/// The table cell of [`TurnCounter`] whose lower end is nearest below the pseudo-angle `q`
/// (rounding to nearest after -0.5; an ulp off only costs a correction step), as the bits of
/// [`guess_index`].
#[inline(always)]
fn turn_cell_bits(q: f64) -> f64 {
    let v = (q + 2.0) * (TURN_TABLE_CELLS as f64 / 4.0) - 0.5;
    let v = if v > 0.0 { v } else { 0.0 };
    let max = (TURN_TABLE_CELLS - 1) as f64;
    let v = if v < max { v } else { max };
    v + ROUNDING_MAGIC
}

/// Accumulates the six histograms of a trial one frame at a time.
///
/// Frame t's positions give its distances, wall distances and presence cells at once; its
/// velocity-based quantities (speed, direction, polarisation at t-1 and angular speed at t-2)
/// come when frame t+1 arrives, as the forward differences of section 2 require.
///
/// This is [`LaneAccumulator`] with one lane, the form for stored trials.
#[derive(Debug, Clone)]
pub struct HistogramAccumulator {
    lanes: LaneAccumulator<1>,
    /// The frame being pushed, as one-lane values.
    x: Vec<[f64; 1]>,
    y: Vec<[f64; 1]>,
}

impl HistogramAccumulator {
    /// An accumulator for `n_agents` agents in `arena` recorded at `fps`, with validated settings.
    pub fn new(settings: &MetricsSettings, arena: Arena, fps: f64, n_agents: usize) -> Self {
        HistogramAccumulator {
            lanes: LaneAccumulator::new(settings, arena, fps, n_agents),
            x: vec![[0.0]; n_agents],
            y: vec![[0.0]; n_agents],
        }
    }

    /// Forgets every frame, keeping the bins, to accumulate a new trial.
    pub fn reset(&mut self) {
        self.lanes.reset();
    }

    /// Frames pushed so far.
    pub fn frames(&self) -> usize {
        self.lanes.frames()
    }

    /// Adds the next frame: the positions of all agents (finite, one per agent).
    ///
    /// # Panics
    /// When `x` or `y` does not hold one value per agent (a bug in the caller).
    pub fn push_frame(&mut self, x: &[f64], y: &[f64]) {
        let n = self.x.len();
        assert!(x.len() == n && y.len() == n, "push_frame needs {n} x and y values");
        for (lane, &v) in self.x.iter_mut().zip(x) {
            *lane = [v];
        }
        for (lane, &v) in self.y.iter_mut().zip(y) {
            *lane = [v];
        }
        self.lanes.push_frame(&self.x, &self.y);
    }

    /// The histograms of the frames pushed so far (unnamed).
    pub fn finish(&self) -> HistogramSet {
        self.lanes.finish(0)
    }
}

/// The bounds of the six histograms' bins, shared by every lane.
#[derive(Debug, Clone)]
struct Bins {
    distance: BinCounter,
    speed: BinCounter,
    polarisation: BinCounter,
    /// Bins of the presence grid's columns and rows.
    presence_x: BinCounter,
    presence_y: BinCounter,
    turn: TurnCounter,
    wall: BinCounter,
}

/// The counts of one histogram in every lane: lane `l`'s bin `k` at `l * bins + k`.
#[derive(Debug, Clone)]
struct LaneCounts {
    bins: usize,
    counts: Vec<u64>,
}

impl LaneCounts {
    fn new(bins: usize, lanes: usize) -> LaneCounts {
        LaneCounts { bins, counts: vec![0; bins * lanes] }
    }

    /// Counts one sample of every lane: lane `l`'s in its bin `k[l]` (a bin of this
    /// histogram, which [`BinCounter::lane_bins`] and the grid's cells give).
    #[inline(always)]
    fn count_bins<const L: usize>(&mut self, k: &[u32; L]) {
        self.count_bins_where(k, &[true; L]);
    }

    /// Counts the sample of each lane `l` where `counted[l]`, in its bin `k[l]`.
    #[inline(always)]
    fn count_bins_where<const L: usize>(&mut self, k: &[u32; L], counted: &[bool; L]) {
        let stride = self.bins;
        // One vectorised check of every lane's bin, so that the counts themselves are plain
        // additions without branches: bounds checks per lane (and a branch on whether to count)
        // were branches taken out of line, the largest cost of the counting.
        let mut inside = self.counts.len() >= stride.saturating_mul(L);
        for &k in k {
            inside &= (k as usize) < stride;
        }
        if !inside {
            return self.count_bins_checked(k, counted);
        }
        let counts = self.counts.as_mut_ptr();
        for (l, (&k, &counted)) in k.iter().zip(counted).enumerate() {
            // SAFETY: `k < stride` (checked above) and `l < L`, so `l * stride + k` is below
            // `stride * L`, which the counts' length is at least (checked above).
            unsafe { *counts.add(l * stride + k as usize) += counted as u64 };
        }
    }

    /// [`LaneCounts::count_bins`] lane by lane, where some bin is out of range (a presence cell
    /// outside the grid, which clamped bins never give): that sample counts nothing.
    #[cold]
    #[inline(never)]
    fn count_bins_checked<const L: usize>(&mut self, k: &[u32; L], counted: &[bool; L]) {
        let lanes = self.counts.chunks_exact_mut(self.bins.max(1));
        for ((lane, &k), &counted) in lanes.zip(k).zip(counted) {
            if counted {
                count_in(lane, k as usize);
            }
        }
    }

    fn of_lane(&self, lane: usize) -> Vec<u64> {
        self.counts[lane * self.bins..(lane + 1) * self.bins].to_vec()
    }
}

/// The counts of the six histograms, per lane.
#[derive(Debug, Clone)]
struct Counts {
    distance: LaneCounts,
    speed: LaneCounts,
    polarisation: LaneCounts,
    /// The presence grid, row-major.
    presence: LaneCounts,
    turn: LaneCounts,
    wall: LaneCounts,
}

/// Counts one sample in bin `k` of one lane's `counts`; a `k` out of range (a presence cell
/// outside the grid, which clamped bins never give) counts nothing.
#[inline(always)]
fn count_in(counts: &mut [u64], k: usize) {
    if let Some(count) = counts.get_mut(k) {
        *count += 1;
    }
}

/// Accumulates the six histograms of `L` trials of the same agents, arena and frame rate at
/// once, one frame of every trial (lane) at a time: the form of the simulator's hot loop, whose
/// engine advances `L` simulations in lockstep.
///
/// Each quantity and its bin are computed for all lanes by loops over lanes that vectorise; only
/// the additions to the counts, and the exact check of a value that lies near an edge, are per
/// lane. The lanes never mix: lane `l` counts exactly what a one-lane accumulator fed lane `l`'s
/// frames counts.
#[derive(Debug, Clone)]
pub(crate) struct LaneAccumulator<const L: usize> {
    settings: MetricsSettings,
    arena: Arena,
    fps: f64,
    bins: Bins,
    counts: Counts,
    agents: usize,
    prev_x: Vec<[f64; L]>,
    prev_y: Vec<[f64; L]>,
    /// Last defined direction of each agent as a unit vector (meaningless without `has_dir`).
    dir_x: Vec<[f64; L]>,
    dir_y: Vec<[f64; L]>,
    has_dir: Vec<[bool; L]>,
    frames: usize,
    /// The instruction set of [`LaneAccumulator::push_frames`].
    simd: InstructionSet,
}

fn presence_bins(cells: usize, side: f64) -> BinSpec {
    BinSpec { bins: cells, lo: 0.0, hi: side }
}

impl<const L: usize> LaneAccumulator<L> {
    /// An accumulator for `L` trials of `n_agents` agents in `arena` recorded at `fps`, with
    /// validated settings.
    pub(crate) fn new(settings: &MetricsSettings, arena: Arena, fps: f64, n_agents: usize) -> Self {
        let bins = Bins {
            distance: BinCounter::new(&settings.distance),
            speed: BinCounter::new(&settings.speed),
            polarisation: BinCounter::new(&settings.polarisation),
            presence_x: BinCounter::new(&presence_bins(settings.presence_x, arena.width)),
            presence_y: BinCounter::new(&presence_bins(settings.presence_y, arena.height)),
            turn: TurnCounter::new(&settings.angular_speed, fps),
            wall: BinCounter::new(&settings.wall),
        };
        let counts = Counts {
            distance: LaneCounts::new(bins.distance.len(), L),
            speed: LaneCounts::new(bins.speed.len(), L),
            polarisation: LaneCounts::new(bins.polarisation.len(), L),
            presence: LaneCounts::new(bins.presence_x.len() * bins.presence_y.len(), L),
            turn: LaneCounts::new(bins.turn.slots.len(), L),
            wall: LaneCounts::new(bins.wall.len(), L),
        };
        let lanes = || vec![[0.0; L]; n_agents];
        LaneAccumulator {
            settings: settings.clone(),
            arena,
            fps,
            bins,
            counts,
            agents: n_agents,
            prev_x: lanes(),
            prev_y: lanes(),
            dir_x: lanes(),
            dir_y: lanes(),
            has_dir: vec![[false; L]; n_agents],
            frames: 0,
            simd: accumulator_instruction_set(),
        }
    }

    /// The same accumulator on instruction set `simd` (one this CPU has), for the tests that
    /// every set counts the same.
    #[cfg(test)]
    pub(crate) fn with_instruction_set(mut self, simd: InstructionSet) -> Self {
        self.simd = simd;
        self
    }

    /// Forgets every frame, keeping the bins, to accumulate new trials.
    pub(crate) fn reset(&mut self) {
        let c = &mut self.counts;
        for counts in
            [&mut c.distance, &mut c.speed, &mut c.polarisation, &mut c.presence, &mut c.turn]
        {
            counts.counts.fill(0);
        }
        c.wall.counts.fill(0);
        for v in [&mut self.prev_x, &mut self.prev_y, &mut self.dir_x, &mut self.dir_y] {
            v.fill([0.0; L]);
        }
        self.has_dir.fill([false; L]);
        self.frames = 0;
    }

    /// Frames pushed so far.
    pub(crate) fn frames(&self) -> usize {
        self.frames
    }

    /// Adds the next frame of every lane: `x[i][l]`, `y[i][l]` is agent i's position in lane l
    /// (finite).
    ///
    /// # Panics
    /// When `x` or `y` does not hold one entry per agent (a bug in the caller).
    #[inline(always)]
    pub(crate) fn push_frame(&mut self, x: &[[f64; L]], y: &[[f64; L]]) {
        let n = self.agents;
        assert!(x.len() == n && y.len() == n, "push_frame needs {n} x and y values");
        debug_assert!(x.iter().chain(y).flatten().all(|v| v.is_finite()), "non-finite position");
        if self.frames > 0 {
            self.count_motion(x, y);
        } else {
            self.prev_x.copy_from_slice(x);
            self.prev_y.copy_from_slice(y);
        }
        self.count_positions(x, y);
        self.frames += 1;
    }

    /// [`LaneAccumulator::push_frame`] for each frame of `frames` (x of every agent, then y of
    /// every agent, frame after frame), with the accumulator's instruction set (the arithmetic
    /// is correctly rounded and has no fused multiply-add, so the counts are the same on every
    /// set).
    pub(crate) fn push_frames(&mut self, frames: &[[f64; L]]) {
        match self.simd {
            // SAFETY: `simd` is AVX-512 (F, VL, DQ and BW) only where the CPU has it, see
            // `accumulator_instruction_set`.
            #[cfg(target_arch = "x86_64")]
            InstructionSet::Avx512 => unsafe { self.push_frames_avx512(frames) },
            // SAFETY: `simd` is AVX2 only where the CPU has it.
            #[cfg(target_arch = "x86_64")]
            InstructionSet::Avx2 => unsafe { self.push_frames_avx2(frames) },
            _ => self.push_frames_with(frames),
        }
    }

    /// [`LaneAccumulator::push_frames_with`] compiled for AVX-512 (F, VL, DQ, BW): 8 lanes of
    /// doubles a register, and mask registers for the selects (about 13 % faster than AVX2).
    ///
    /// # Safety
    /// The CPU must support AVX-512F, VL, DQ and BW.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl,avx512dq,avx512bw")]
    unsafe fn push_frames_avx512(&mut self, frames: &[[f64; L]]) {
        self.push_frames_with(frames);
    }

    /// [`LaneAccumulator::push_frames_with`] compiled for AVX2.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn push_frames_avx2(&mut self, frames: &[[f64; L]]) {
        self.push_frames_with(frames);
    }

    #[inline(always)]
    fn push_frames_with(&mut self, frames: &[[f64; L]]) {
        let n = self.agents;
        if n == 0 {
            return;
        }
        for frame in frames.chunks_exact(2 * n) {
            let (x, y) = frame.split_at(n);
            self.push_frame(x, y);
        }
    }

    /// Counts the pair distances, wall distances and presence cells of one frame.
    #[inline(always)]
    fn count_positions(&mut self, x: &[[f64; L]], y: &[[f64; L]]) {
        let (b, c) = (&self.bins, &mut self.counts);
        let (width, height) = (self.arena.width, self.arena.height);
        for (i, (xi, yi)) in x.iter().zip(y).enumerate() {
            for (xj, yj) in x[i + 1..].iter().zip(&y[i + 1..]) {
                let mut squares = [0.0; L];
                for l in 0..L {
                    let (dx, dy) = (xi[l] - xj[l], yi[l] - yj[l]);
                    squares[l] = dx * dx + dy * dy;
                }
                c.distance.count_bins(&b.distance.lane_bins_of_roots(&squares, 1.0, f64::sqrt));
            }
            let mut wall = [0.0; L];
            for l in 0..L {
                wall[l] = wall_distance(width, height, xi[l], yi[l]);
            }
            c.wall.count_bins(&b.wall.lane_bins(&wall));
            let columns = b.presence_x.len();
            let (column, row) = (b.presence_x.lane_bins(xi), b.presence_y.lane_bins(yi));
            let mut cells = [0u32; L];
            for l in 0..L {
                cells[l] = row[l] * columns as u32 + column[l];
            }
            c.presence.count_bins(&cells);
        }
    }

    /// Counts the speed, direction and angular speed of each agent between the previous frame
    /// and this one, then the polarisation.
    #[inline(always)]
    fn count_motion(&mut self, x: &[[f64; L]], y: &[[f64; L]]) {
        let (fps, s_min) = (self.fps, self.settings.s_min);
        let (b, c) = (&self.bins, &mut self.counts);
        let (mut sum_x, mut sum_y) = ([0.0; L], [0.0; L]);
        // Whether every agent of the lane has a direction (the polarisation is then defined).
        let mut all_dir = [true; L];
        for i in 0..self.agents {
            // The lane loop works on copies, which LLVM knows not to overlap: on the fields
            // themselves it tested at run time, each agent, whether they overlap.
            let (xi, yi) = (x[i], y[i]);
            let (prev_x, prev_y) = (self.prev_x[i], self.prev_y[i]);
            let (mut dir_x, mut dir_y) = (self.dir_x[i], self.dir_y[i]);
            let had_dir = self.has_dir[i];
            let mut has_dir = had_dir;
            let mut speed = [0.0; L];
            let mut moved = [false; L];
            let (mut dot, mut cross) = ([0.0; L], [0.0; L]);
            for l in 0..L {
                let vx = (xi[l] - prev_x[l]) * fps;
                let vy = (yi[l] - prev_y[l]) * fps;
                let s = (vx * vx + vy * vy).sqrt();
                speed[l] = s;
                // A zero velocity never defines a direction, even with s_min = 0.
                let moving = s > 0.0 && s >= s_min;
                moved[l] = moving;
                let inv = 1.0 / s;
                let (ux, uy) = (vx * inv, vy * inv);
                let (px, py) = (dir_x[l], dir_y[l]);
                (dot[l], cross[l]) = (px * ux + py * uy, px * uy - py * ux);
                // A select and a plain store: a conditional store (a masked one, vectorised)
                // cannot forward to the load of the sums, which then waits for it.
                let (nx, ny) = if moving { (ux, uy) } else { (px, py) };
                (dir_x[l], dir_y[l]) = (nx, ny);
                has_dir[l] |= moving;
                sum_x[l] += nx;
                sum_y[l] += ny;
            }
            (self.prev_x[i], self.prev_y[i]) = (xi, yi);
            (self.dir_x[i], self.dir_y[i]) = (dir_x, dir_y);
            self.has_dir[i] = has_dir;
            c.speed.count_bins(&b.speed.lane_bins(&speed));
            // A lane with a direction before this step counts a turn: the turn to the new
            // direction where the agent moved, a turn of exactly 0 where it did not.
            let turns = b.turn.lane_bins(&dot, &cross);
            let zero = b.turn.zero as u32;
            let mut bins = [0u32; L];
            for l in 0..L {
                bins[l] = if moved[l] { turns[l] } else { zero };
            }
            c.turn.count_bins_where(&bins, &had_dir);
            for l in 0..L {
                all_dir[l] &= has_dir[l];
            }
        }
        let n = self.agents;
        if n == 0 {
            return;
        }
        let mut squares = [0.0; L];
        for l in 0..L {
            squares[l] = sum_x[l] * sum_x[l] + sum_y[l] * sum_y[l];
        }
        // The clamp to 1 needs no care: p near 1 is near the last edge, hi, not an inner one.
        let bins = b.polarisation.lane_bins_of_roots(&squares, n as f64, |square| {
            let v = square.sqrt() / n as f64;
            if v < 1.0 {
                v
            } else {
                1.0
            }
        });
        c.polarisation.count_bins_where(&bins, &all_dir);
    }

    /// The histograms of the frames of `lane` pushed so far (unnamed).
    pub(crate) fn finish(&self, lane: usize) -> HistogramSet {
        let (s, b, c) = (&self.settings, &self.bins, &self.counts);
        // The bin counts come from the counters, which take a (never validated) 0 bins as 1.
        let hist = |spec: BinSpec, counts: &LaneCounts| {
            Histogram::from_parts(BinSpec { bins: counts.bins, ..spec }, None, counts.of_lane(lane))
        };
        let ex = presence_bins(b.presence_x.len(), self.arena.width);
        let ey = presence_bins(b.presence_y.len(), self.arena.height);
        let histograms = PerMetric::new([
            hist(s.distance, &c.distance),
            hist(s.speed, &c.speed),
            hist(s.polarisation, &c.polarisation),
            Histogram::from_parts(ex, Some(ey), c.presence.of_lane(lane)),
            hist(s.angular_speed, &c.turn),
            hist(s.wall, &c.wall),
        ]);
        HistogramSet { name: String::new(), histograms, frames: self.frames, agents: self.agents }
    }
}

/// The instruction set of the accumulator: that of the engine, capped by `SHOAL_SIMD`,
/// AVX-512 only with the VL, DQ and BW extensions (the narrowing of 64-bit to 32-bit lanes and
/// the masks that the counting uses): [`InstructionSet::detect_avx512_vl_dq_bw`].
fn accumulator_instruction_set() -> InstructionSet {
    InstructionSet::detect_avx512_vl_dq_bw()
}

/// `min(x, W - x, y, H - y)` as [`Arena::wall_distance`], by comparisons: one instruction per
/// minimum, where `f64::min` adds NaN handling that finite positions do not need.
#[inline(always)]
fn wall_distance(width: f64, height: f64, x: f64, y: f64) -> f64 {
    let min = |a: f64, b: f64| if a < b { a } else { b };
    min(min(x, width - x), min(y, height - y))
}

/// The six histograms of a stored trial, named after it.
///
/// Errors (naming the trial and the frame) on a NaN or infinite position, a non-positive fps, or
/// position vectors that do not hold `n_agents` values per frame.
pub fn histograms(trial: &Trial, settings: &MetricsSettings) -> Result<HistogramSet> {
    let n = trial.n_agents;
    let name = trial.name.as_str();
    if !(trial.fps.is_finite() && trial.fps > 0.0) {
        return Err(
            DataError::file(name, format!("fps must be positive, got {}", trial.fps)).into()
        );
    }
    if n == 0 {
        return Err(DataError::file(name, "a trial needs at least one agent").into());
    }
    if trial.x.len() % n != 0 || trial.x.len() != trial.y.len() {
        return Err(Error::from(DataError::file(
            name,
            format!(
                "expected {n} agents' x and y per frame, got {} x and {} y values",
                trial.x.len(),
                trial.y.len()
            ),
        )));
    }
    let mut acc = HistogramAccumulator::new(settings, trial.arena, trial.fps, n);
    for t in 0..trial.n_frames() {
        let (xs, ys) = trial.frame(t);
        if let Some(i) = (0..n).find(|&i| !(xs[i].is_finite() && ys[i].is_finite())) {
            return Err(DataError::frame(
                name,
                t as u64,
                format!(
                    "agent {i} has a non-finite position ({}, {}); metrics need a clean trial",
                    xs[i], ys[i]
                ),
            )
            .into());
        }
        acc.push_frame(xs, ys);
    }
    Ok(acc.finish().with_name(name))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::metrics::quantities;
    use proptest::prelude::*;

    /// Small bins over ranges that random test trials fill.
    pub(crate) fn test_settings() -> MetricsSettings {
        let two_pi = 2.0 * std::f64::consts::PI;
        MetricsSettings {
            s_min: 0.001,
            distance: BinSpec { bins: 6, lo: 0.0, hi: 1.5 },
            speed: BinSpec { bins: 5, lo: 0.0, hi: 0.5 },
            polarisation: BinSpec { bins: 4, lo: 0.0, hi: 1.0 },
            presence_x: 3,
            presence_y: 2,
            angular_speed: BinSpec { bins: 8, lo: -two_pi, hi: two_pi },
            wall: BinSpec { bins: 5, lo: 0.0, hi: 0.5 },
            leave_one_out: false,
        }
    }

    fn unit_arena() -> Arena {
        Arena { width: 1.0, height: 1.0 }
    }

    fn count_into(spec: &BinSpec, values: impl IntoIterator<Item = f64>) -> Vec<u64> {
        let mut counts = vec![0; spec.bins];
        for v in values {
            counts[spec.bin_of(v)] += 1;
        }
        counts
    }

    /// The plain oracle: the definitions of section 2 binned one value at a time.
    fn plain_counts(trial: &Trial, s: &MetricsSettings) -> [Vec<u64>; 6] {
        let mut e = vec![0; s.presence_x * s.presence_y];
        for c in quantities::presence_cells(trial, s.presence_x, s.presence_y) {
            e[c] += 1;
        }
        [
            count_into(&s.distance, quantities::pair_distances(trial)),
            count_into(&s.speed, quantities::speeds(trial)),
            count_into(
                &s.polarisation,
                quantities::polarisations(trial, s.s_min).into_iter().flatten(),
            ),
            e,
            count_into(
                &s.angular_speed,
                quantities::angular_speeds(trial, s.s_min).into_iter().flatten(),
            ),
            count_into(&s.wall, quantities::wall_distances(trial)),
        ]
    }

    fn counts_of(set: &HistogramSet) -> [Vec<u64>; 6] {
        set.histograms.each_ref().map(|_, h| h.counts().to_vec()).into_array()
    }

    fn trial_from(n: usize, fps: f64, xy: &[(f64, f64)]) -> Trial {
        let mut t = Trial::new("random", fps, unit_arena(), n);
        for frame in xy.chunks(n) {
            let xs: Vec<f64> = frame.iter().map(|p| p.0).collect();
            let ys: Vec<f64> = frame.iter().map(|p| p.1).collect();
            t.push_frame(&xs, &ys);
        }
        t
    }

    /// Random trials: N agents, T frames, each step a random move or (often) none, so that the
    /// s_min rule is exercised.
    pub(crate) fn random_trial() -> impl Strategy<Value = Trial> {
        random_trial_sized(1..5, 0..25)
    }

    /// Random trials as [`random_trial`], with N and T drawn from the given ranges.
    pub(crate) fn random_trial_sized(
        agents: std::ops::Range<usize>,
        frames: std::ops::Range<usize>,
    ) -> impl Strategy<Value = Trial> {
        (agents, frames, prop::sample::select(vec![1.0, 2.5, 15.0])).prop_flat_map(
            |(n, frames, fps)| {
                let steps = prop::collection::vec(
                    (prop::bool::weighted(0.3), -0.2f64..0.2, -0.2f64..0.2),
                    n * frames,
                );
                let start = prop::collection::vec((0.0f64..1.0, 0.0f64..1.0), n);
                (Just(n), Just(fps), start, steps).prop_map(|(n, fps, start, steps)| {
                    let mut pos = start;
                    let mut xy = Vec::new();
                    for frame in steps.chunks(n) {
                        for (p, (stay, dx, dy)) in pos.iter_mut().zip(frame) {
                            if !stay {
                                *p = ((p.0 + dx).clamp(0.0, 1.0), (p.1 + dy).clamp(0.0, 1.0));
                            }
                        }
                        xy.extend_from_slice(&pos);
                    }
                    trial_from(n, fps, &xy)
                })
            },
        )
    }

    #[test]
    fn two_agents_on_a_known_path_fill_known_bins() {
        // fps 10; agent 0 moves 0.015 m right per frame (0.15 m/s), agent 1 stays still, 0.5 m
        // away at first. Values sit mid-bin except where an edge is meant.
        let t = trial_from(
            2,
            10.0,
            &[(0.25, 0.15), (0.75, 0.15), (0.265, 0.15), (0.75, 0.15), (0.28, 0.15), (0.75, 0.15)],
        );
        let set = histograms(&t, &test_settings()).unwrap();
        assert_eq!((set.frames, set.agents), (3, 2));
        // D: 0.5 (on an edge: upper bin), 0.485, 0.47 in bins of 0.25.
        assert_eq!(set[Metric::D].counts(), &[0, 2, 1, 0, 0, 0]);
        // L: two samples of 0.15 m/s (bin [0.1, 0.2)) and two of 0 (agent 1).
        assert_eq!(set[Metric::L].counts(), &[2, 2, 0, 0, 0]);
        // P: agent 1 never has a direction.
        assert_eq!(set[Metric::P].total(), 0);
        // A: one turn of agent 0, exactly 0 rad/s, on the middle edge -> upper bin.
        assert_eq!(set[Metric::A].counts(), &[0, 0, 0, 0, 1, 0, 0, 0]);
        // W: 0.15 m for both agents at every frame.
        assert_eq!(set[Metric::W].counts(), &[0, 6, 0, 0, 0]);
        // E: 3 x 2 grid; y = 0.15 -> row 0; agent 0 in column 0, agent 1 in column 2.
        assert_eq!(set[Metric::E].counts(), &[3, 0, 3, 0, 0, 0]);
    }

    #[test]
    fn aligned_agents_count_polarisation_in_the_last_bin_and_opposite_in_the_first() {
        let aligned = trial_from(2, 10.0, &[(0.2, 0.2), (0.5, 0.5), (0.21, 0.21), (0.51, 0.51)]);
        let set = histograms(&aligned, &test_settings()).unwrap();
        assert_eq!(set[Metric::P].counts(), &[0, 0, 0, 1]);
        let opposite = trial_from(2, 10.0, &[(0.2, 0.2), (0.5, 0.5), (0.21, 0.21), (0.49, 0.49)]);
        let set = histograms(&opposite, &test_settings()).unwrap();
        assert_eq!(set[Metric::P].counts(), &[1, 0, 0, 0]);
    }

    #[test]
    fn stationary_agent_keeps_its_direction_so_its_turns_are_zero() {
        // Moves up, stays for two frames, moves up again: three turns of 0.
        let t =
            trial_from(1, 10.0, &[(0.5, 0.5), (0.5, 0.51), (0.5, 0.51), (0.5, 0.51), (0.5, 0.52)]);
        let set = histograms(&t, &test_settings()).unwrap();
        assert_eq!(set[Metric::A].counts(), &[0, 0, 0, 0, 3, 0, 0, 0]);
        // N = 1: the polarisation is 1 wherever the agent has a direction (all 4 velocity frames).
        assert_eq!(set[Metric::P].counts(), &[0, 0, 0, 4]);
    }

    #[test]
    fn no_direction_before_the_first_move() {
        let t = trial_from(1, 10.0, &[(0.5, 0.5), (0.5, 0.5), (0.5, 0.5), (0.6, 0.5)]);
        let set = histograms(&t, &test_settings()).unwrap();
        assert_eq!(set[Metric::P].total(), 1);
        assert_eq!(set[Metric::A].total(), 0);
    }

    #[test]
    fn angular_speed_wraps_across_pi() {
        // fps 1: a turn from heading pi - 0.01 to -pi + 0.01 is +0.02 rad/s, bin [0, pi/2).
        let (a, b) = (std::f64::consts::PI - 0.01, -std::f64::consts::PI + 0.01);
        let p1 = (0.5 + 0.1 * a.cos(), 0.5 + 0.1 * a.sin());
        let p2 = (p1.0 + 0.1 * b.cos(), p1.1 + 0.1 * b.sin());
        let t = trial_from(1, 1.0, &[(0.5, 0.5), p1, p2]);
        let set = histograms(&t, &test_settings()).unwrap();
        assert_eq!(set[Metric::A].counts(), &[0, 0, 0, 0, 1, 0, 0, 0]);
        let back = trial_from(1, 1.0, &[p2, p1, (0.5, 0.5)]);
        assert_eq!(
            histograms(&back, &test_settings()).unwrap()[Metric::A].counts(),
            &[0, 0, 0, 1, 0, 0, 0, 0]
        );
    }

    #[test]
    fn right_angle_turn_on_an_edge_goes_to_the_upper_bin() {
        // fps 1: up then right is a turn of exactly -pi/2 rad/s, the edge between bins 2 and 3
        // (as a wall-sliding agent makes); up then left is +pi/2, between bins 4 and 5.
        let right = trial_from(1, 1.0, &[(0.5, 0.5), (0.5, 0.6), (0.7, 0.6)]);
        let left = trial_from(1, 1.0, &[(0.5, 0.5), (0.5, 0.6), (0.3, 0.6)]);
        for (t, bin) in [(right, 3), (left, 5)] {
            let set = histograms(&t, &test_settings()).unwrap();
            assert_eq!(set[Metric::A].counts()[bin], 1, "{:?}", set[Metric::A].counts());
            assert_eq!(counts_of(&set), plain_counts(&t, &test_settings()));
        }
    }

    #[test]
    fn out_of_range_speeds_count_in_the_last_bin() {
        let t = trial_from(1, 10.0, &[(0.0, 0.5), (1.0, 0.5)]);
        assert_eq!(histograms(&t, &test_settings()).unwrap()[Metric::L].counts(), &[0, 0, 0, 0, 1]);
    }

    #[test]
    fn nan_position_is_an_error_naming_trial_and_frame() {
        let mut t = trial_from(2, 10.0, &[(0.2, 0.2), (0.5, 0.5), (0.2, f64::NAN), (0.5, 0.5)]);
        t.name = "trial-07".into();
        let err = histograms(&t, &test_settings()).unwrap_err().to_string();
        assert!(
            err.contains("trial-07") && err.contains("frame 1") && err.contains("agent 0"),
            "{err}"
        );
    }

    #[test]
    fn bad_layout_and_fps_are_errors_naming_the_trial() {
        let mut t = trial_from(2, 10.0, &[(0.2, 0.2), (0.5, 0.5)]);
        t.name = "trial-02".into();
        t.x.pop();
        let err = histograms(&t, &test_settings()).unwrap_err().to_string();
        assert!(err.contains("trial-02") && err.contains("1 x and 2 y"), "{err}");
        let mut t = trial_from(2, 0.0, &[(0.2, 0.2), (0.5, 0.5)]);
        t.name = "trial-02".into();
        assert!(histograms(&t, &test_settings()).unwrap_err().to_string().contains("fps"));
        t.n_agents = 0;
        assert!(histograms(&t, &test_settings()).is_err());
    }

    #[test]
    fn histogram_set_round_trips_through_json() {
        let t = trial_from(2, 10.0, &[(0.2, 0.2), (0.5, 0.5), (0.25, 0.2), (0.5, 0.6)]);
        let set = histograms(&t, &test_settings()).unwrap();
        let text = serde_json::to_string(&set).unwrap();
        assert_eq!(serde_json::from_str::<HistogramSet>(&text).unwrap(), set);
    }

    /// The paper's bins (docs/model.md section 3 defaults) for a 1 m square arena.
    fn paper_settings() -> MetricsSettings {
        crate::config::Settings::embedded("paper").expect("embedded config").metrics
    }

    #[test]
    fn every_instruction_set_counts_the_same() {
        let arena = unit_arena();
        let sets: Vec<InstructionSet> = InstructionSet::available()
            .into_iter()
            .filter(|&set| set != InstructionSet::Avx512 || accumulator_instruction_set() == set)
            .collect();
        for (settings, fps, agents) in
            [(paper_settings(), 15.0, 5), (paper_settings(), 4.0, 3), (test_settings(), 15.0, 4)]
        {
            let trials: Vec<Trial> =
                (0..16).map(|k| crate::bench::random_walk(arena, fps, agents, 1500, k)).collect();
            let frames = crate::bench::lane_frames::<16>(&trials);
            for &set in &sets {
                let mut acc = LaneAccumulator::<16>::new(&settings, arena, fps, agents)
                    .with_instruction_set(set);
                for chunk in frames.chunks(32 * 2 * agents) {
                    acc.push_frames(chunk);
                }
                for (lane, trial) in trials.iter().enumerate() {
                    let single = histograms(trial, &settings).unwrap();
                    assert_eq!(acc.finish(lane).histograms, single.histograms, "{set:?} {lane}");
                }
            }
        }
    }

    #[test]
    fn turn_bins_from_the_angle_agree_with_the_pseudo_angle() {
        let spec = paper_settings().angular_speed;
        // At 4 fps the paper's edges reach 1.5 rad, beyond the arcsine's domain.
        assert!(TurnCounter::new(&spec, 4.0).arc.is_none());
        for fps in [12.0, 15.0, 30.0, 100.0] {
            let counter = TurnCounter::new(&spec, fps);
            assert!(counter.arc.is_some(), "{fps}");
            // Turns at, just beside and between the edges, straight on, reversed, at the
            // domain's end, and random ones; each from a random heading.
            let mut turns: Vec<f64> = Vec::new();
            for omega in spec.edges() {
                let a = omega / fps;
                turns.extend([a, a.next_up(), a.next_down(), a + 1e-7, a - 1e-7, a + 0.004]);
            }
            let end = TURN_ARC_DOMAIN.asin();
            turns.extend([0.0, -0.0, 3.0, -3.0, std::f64::consts::PI, end, -end, end.next_up()]);
            let mut rng = crate::seed::rng_for("turn-arc-test", &[fps.to_bits()]);
            turns.extend((0..4000).map(|_| rand::Rng::gen_range(&mut rng, -0.7..0.7)));
            for chunk in turns.chunks(16) {
                let (mut dot, mut cross) = ([0.0; 16], [0.0; 16]);
                // A short last chunk fills its lanes with its own turns again.
                for (l, &turn) in chunk.iter().cycle().take(16).enumerate() {
                    let heading: f64 = rand::Rng::gen_range(&mut rng, -3.2..3.2);
                    let (px, py) = (heading.cos(), heading.sin());
                    let (vx, vy) = ((heading + turn).cos(), (heading + turn).sin());
                    let inv = 1.0 / vx.hypot(vy);
                    let (ux, uy) = (vx * inv, vy * inv);
                    (dot[l], cross[l]) = (px * ux + py * uy, px * uy - py * ux);
                }
                let (fast, table) =
                    (counter.lane_bins(&dot, &cross), counter.table_bins(&dot, &cross));
                assert_eq!(fast, table, "fps {fps} turns {chunk:?}");
            }
        }
    }

    #[test]
    fn reset_forgets_frames_and_directions() {
        let s = test_settings();
        let a = trial_from(2, 10.0, &[(0.2, 0.2), (0.5, 0.5), (0.25, 0.2), (0.5, 0.6)]);
        let b = trial_from(
            2,
            10.0,
            &[(0.9, 0.2), (0.5, 0.1), (0.9, 0.2), (0.5, 0.1), (0.8, 0.3), (0.4, 0.1)],
        );
        let mut acc = HistogramAccumulator::new(&s, unit_arena(), 10.0, 2);
        for t in 0..a.n_frames() {
            let (x, y) = a.frame(t);
            acc.push_frame(x, y);
        }
        acc.reset();
        for t in 0..b.n_frames() {
            let (x, y) = b.frame(t);
            acc.push_frame(x, y);
        }
        assert_eq!(
            acc.finish().with_name("random"),
            histograms(&b, &s).unwrap().with_name("random")
        );
    }

    /// Four random trials of the same agents and frames (and frame rate), for the lanes.
    fn random_lanes() -> impl Strategy<Value = Vec<Trial>> {
        (1..6usize, 0..25usize).prop_flat_map(|(n, t)| {
            prop::collection::vec(random_trial_sized(n..n + 1, t..t + 1), 4).prop_map(|mut v| {
                let fps = v[0].fps;
                v.iter_mut().for_each(|trial| trial.fps = fps);
                v
            })
        })
    }

    /// Feeds `trials` (same agents and frames) to the lanes of one accumulator, through
    /// `push_frames` (the instruction-set dispatch) or `push_frame`.
    fn lane_sets(trials: &[Trial], s: &MetricsSettings, batched: bool) -> Vec<HistogramSet> {
        let first = &trials[0];
        let n = first.n_agents;
        let mut acc = LaneAccumulator::<4>::new(s, first.arena, first.fps, n);
        let mut frames = Vec::new();
        for t in 0..first.n_frames() {
            let mut x = vec![[0.0; 4]; n];
            let mut y = vec![[0.0; 4]; n];
            for (lane, trial) in trials.iter().enumerate() {
                let (xs, ys) = trial.frame(t);
                for i in 0..n {
                    (x[i][lane], y[i][lane]) = (xs[i], ys[i]);
                }
            }
            if batched {
                frames.extend(x.into_iter().chain(y));
            } else {
                acc.push_frame(&x, &y);
            }
        }
        acc.push_frames(&frames);
        (0..4).map(|lane| acc.finish(lane)).collect()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn each_lane_counts_what_a_one_lane_accumulator_counts(trials in random_lanes()) {
            let s = test_settings();
            for batched in [false, true] {
                for (set, trial) in lane_sets(&trials, &s, batched).into_iter().zip(&trials) {
                    prop_assert_eq!(set.with_name(&trial.name), histograms(trial, &s).unwrap());
                }
            }
        }

        #[test]
        fn accumulator_matches_the_plain_definitions(trial in random_trial()) {
            let s = test_settings();
            let set = histograms(&trial, &s).unwrap();
            prop_assert_eq!(counts_of(&set), plain_counts(&trial, &s));
            prop_assert_eq!(set.frames, trial.n_frames());
        }

        #[test]
        fn batch_equals_incremental_after_a_reset(trial in random_trial(), other in random_trial()) {
            let s = test_settings();
            let n = trial.n_agents;
            let mut acc = HistogramAccumulator::new(&s, trial.arena, trial.fps, n);
            // Some frames of another trial of the same N, then a reset.
            for frame in other.x.chunks(other.n_agents).zip(other.y.chunks(other.n_agents)) {
                if frame.0.len() == n {
                    acc.push_frame(frame.0, frame.1);
                }
            }
            acc.reset();
            for t in 0..trial.n_frames() {
                let (x, y) = trial.frame(t);
                acc.push_frame(x, y);
            }
            prop_assert_eq!(acc.finish().with_name(&trial.name), histograms(&trial, &s).unwrap());
        }

        #[test]
        fn translation_inside_the_arena_keeps_d_l_p_and_a(trial in random_trial(), dx in -0.5f64..0.5, dy in -0.5f64..0.5) {
            // Shrink into [0.5, 1] first so that the shift keeps every position inside a 1.5 m
            // arena without clamping, and put positions and shift on a 2^-20 grid so that the
            // shifted differences are exactly the same numbers (else a value on a bin edge, as
            // the walls' clamping makes, could move by an ulp to the next bin).
            let grid = |v: f64| (v * 1048576.0).round() / 1048576.0;
            let mut small = trial.clone();
            small.arena = Arena { width: 1.5, height: 1.5 };
            for v in small.x.iter_mut().chain(small.y.iter_mut()) {
                *v = grid(0.5 + *v * 0.5);
            }
            let mut shifted = small.clone();
            shifted.x.iter_mut().for_each(|x| *x += grid(dx));
            shifted.y.iter_mut().for_each(|y| *y += grid(dy));
            let s = test_settings();
            let (a, b) = (histograms(&small, &s).unwrap(), histograms(&shifted, &s).unwrap());
            prop_assert_eq!(a[Metric::D].counts(), b[Metric::D].counts());
            prop_assert_eq!(a[Metric::L].counts(), b[Metric::L].counts());
            prop_assert_eq!(a[Metric::P].counts(), b[Metric::P].counts());
            prop_assert_eq!(a[Metric::A].counts(), b[Metric::A].counts());
        }
    }
}
