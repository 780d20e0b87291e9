//! The incremental histogram accumulator (MODEL.md sections 2 and 3): the one implementation of
//! the six histograms, fed one frame at a time by the simulator's hot loop and by [`histograms`]
//! for stored trials. It keeps only the previous frame and each agent's last direction, and does
//! not allocate per frame.
//!
//! Directions are kept as unit vectors `v / |v|`, so the polarisation needs no trigonometry, and
//! the angular speed is binned through a pseudo-angle of the turn (see `TurnCounter`) rather than
//! an `atan2`; both give the bins of the definitions up to the last ulp.

use serde::{Deserialize, Serialize};

use super::histogram::{
    clear_slots, correct_bin, count_in, round_clamped, slot_counts, slots, BinCounter, Histogram,
    Slot,
};
use super::{BinSpec, MetricsSettings};
use crate::data::trial::{Arena, Trial};
use crate::error::{DataError, Error, Result};

/// The six histograms of one trial, keyed as in MODEL.md section 3.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HistogramSet {
    /// The trial's name, for messages (empty for an unnamed simulation).
    pub name: String,
    /// `D`: inter-individual distances.
    pub d: Histogram,
    /// `L`: linear speeds.
    pub l: Histogram,
    /// `P`: polarisation.
    pub p: Histogram,
    /// `E`: presence grid, row-major (y rows, x columns).
    pub e: Histogram,
    /// `A`: angular speeds (informative).
    pub a: Histogram,
    /// `W`: distances to the nearest wall (informative).
    pub w: Histogram,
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

    /// The histograms with their keys, in the order D, L, P, E, A, W.
    pub fn keyed(&self) -> [(&'static str, &Histogram); 6] {
        [
            ("D", &self.d),
            ("L", &self.l),
            ("P", &self.p),
            ("E", &self.e),
            ("A", &self.a),
            ("W", &self.w),
        ]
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
/// lookup table and checked against the mapped edges.
#[derive(Debug, Clone)]
struct TurnCounter {
    /// Bounds in pseudo-angle, and counts.
    slots: Box<[Slot]>,
    /// Bin of the lower end of each table cell.
    table: Box<[u32]>,
    /// Bin of a zero turn (an agent that keeps its direction).
    zero: usize,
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
        let edges: Vec<f64> = spec
            .edges()
            .iter()
            .map(|omega| {
                let angle = omega / fps;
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
        TurnCounter { slots, table, zero }
    }

    /// Counts the turn from direction `(px, py)` to `(ux, uy)`.
    #[inline(always)]
    fn add(&mut self, (px, py): (f64, f64), (ux, uy): (f64, f64)) {
        let q = pseudo_angle(px * ux + py * uy, px * uy - py * ux);
        // The cell whose lower end is nearest below q (rounding to nearest after -0.5); an ulp
        // off only costs a correction step.
        let cell = round_clamped(
            (q + 2.0) * (TURN_TABLE_CELLS as f64 / 4.0) - 0.5,
            (TURN_TABLE_CELLS - 1) as f64,
        );
        let guess = self.table.get(cell).map_or(0, |&k| k as usize);
        count_in(&mut self.slots, guess, q);
    }

    /// Counts a turn of exactly 0.
    #[inline(always)]
    fn add_zero(&mut self) {
        count_in(&mut self.slots, self.zero, 0.0);
    }
}

/// Accumulates the six histograms of a trial one frame at a time.
///
/// Frame t's positions give its distances, wall distances and presence cells at once; its
/// velocity-based quantities (speed, direction, polarisation at t-1 and angular speed at t-2)
/// come when frame t+1 arrives, as the forward differences of section 2 require.
#[derive(Debug, Clone)]
pub struct HistogramAccumulator {
    settings: MetricsSettings,
    arena: Arena,
    fps: f64,
    counters: Counters,
    agents: Vec<AgentMotion>,
    /// Number of agents with a direction.
    with_dir: usize,
    frames: usize,
}

/// The bins and counts of the six histograms.
#[derive(Debug, Clone)]
struct Counters {
    distance: BinCounter,
    speed: BinCounter,
    polarisation: BinCounter,
    /// Bins of the presence grid's columns and rows (their own counts unused).
    presence_x: BinCounter,
    presence_y: BinCounter,
    /// Counts of the presence grid, row-major.
    presence: Vec<u64>,
    turn: TurnCounter,
    wall: BinCounter,
}

/// What carries over from one frame to the next for one agent.
#[derive(Debug, Clone, Copy, Default)]
struct AgentMotion {
    prev_x: f64,
    prev_y: f64,
    /// Last defined direction as a unit vector (meaningless without `has_dir`).
    dir_x: f64,
    dir_y: f64,
    has_dir: bool,
}

fn presence_bins(cells: usize, side: f64) -> BinSpec {
    BinSpec { bins: cells, lo: 0.0, hi: side }
}

impl HistogramAccumulator {
    /// An accumulator for `n_agents` agents in `arena` recorded at `fps`, with validated settings.
    pub fn new(settings: &MetricsSettings, arena: Arena, fps: f64, n_agents: usize) -> Self {
        let presence_x = BinCounter::new(&presence_bins(settings.presence_x, arena.width));
        let presence_y = BinCounter::new(&presence_bins(settings.presence_y, arena.height));
        let counters = Counters {
            distance: BinCounter::new(&settings.distance),
            speed: BinCounter::new(&settings.speed),
            polarisation: BinCounter::new(&settings.polarisation),
            presence: vec![0; presence_x.len() * presence_y.len()],
            presence_x,
            presence_y,
            turn: TurnCounter::new(&settings.angular_speed, fps),
            wall: BinCounter::new(&settings.wall),
        };
        HistogramAccumulator {
            settings: settings.clone(),
            arena,
            fps,
            counters,
            agents: vec![AgentMotion::default(); n_agents],
            with_dir: 0,
            frames: 0,
        }
    }

    /// Forgets every frame, keeping the bins, to accumulate a new trial.
    pub fn reset(&mut self) {
        let c = &mut self.counters;
        for counter in [&mut c.distance, &mut c.speed, &mut c.polarisation, &mut c.wall] {
            counter.clear();
        }
        clear_slots(&mut c.turn.slots);
        c.presence.fill(0);
        self.agents.fill(AgentMotion::default());
        self.with_dir = 0;
        self.frames = 0;
    }

    /// Frames pushed so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Adds the next frame: the positions of all agents (finite, one per agent).
    ///
    /// # Panics
    /// When `x` or `y` does not hold one value per agent (a bug in the caller).
    pub fn push_frame(&mut self, x: &[f64], y: &[f64]) {
        let n = self.agents.len();
        assert!(x.len() == n && y.len() == n, "push_frame needs {n} x and y values");
        debug_assert!(x.iter().chain(y).all(|v| v.is_finite()), "non-finite position");
        if self.frames > 0 {
            self.with_dir = count_motion(
                &mut self.counters,
                &mut self.agents,
                self.with_dir,
                (self.fps, self.settings.s_min),
                x,
                y,
            );
        } else {
            for (agent, (&xi, &yi)) in self.agents.iter_mut().zip(x.iter().zip(y)) {
                (agent.prev_x, agent.prev_y) = (xi, yi);
            }
        }
        count_positions(&mut self.counters, self.arena, x, y);
        self.frames += 1;
    }

    /// The histograms of the frames pushed so far (unnamed).
    pub fn finish(&self) -> HistogramSet {
        let (s, c) = (&self.settings, &self.counters);
        // The bin counts come from the counters, which take a (never validated) 0 bins as 1.
        let hist = |spec: BinSpec, counts: Vec<u64>| {
            Histogram::from_parts(BinSpec { bins: counts.len(), ..spec }, None, counts)
        };
        let ex = presence_bins(c.presence_x.len(), self.arena.width);
        let ey = presence_bins(c.presence_y.len(), self.arena.height);
        HistogramSet {
            name: String::new(),
            d: hist(s.distance, c.distance.counts()),
            l: hist(s.speed, c.speed.counts()),
            p: hist(s.polarisation, c.polarisation.counts()),
            e: Histogram::from_parts(ex, Some(ey), c.presence.clone()),
            a: hist(s.angular_speed, slot_counts(&c.turn.slots)),
            w: hist(s.wall, c.wall.counts()),
            frames: self.frames,
            agents: self.agents.len(),
        }
    }
}

/// `min(x, W - x, y, H - y)` as [`Arena::wall_distance`], by comparisons: one instruction per
/// minimum, where `f64::min` adds NaN handling that finite positions do not need.
#[inline(always)]
fn wall_distance(arena: Arena, x: f64, y: f64) -> f64 {
    let min = |a: f64, b: f64| if a < b { a } else { b };
    min(min(x, arena.width - x), min(y, arena.height - y))
}

/// Counts the pair distances, wall distances and presence cells of one frame.
///
/// Not inlined: as a function of its own, its `&mut` argument tells the compiler that nothing
/// else changes the counters, so it keeps their constants in registers instead of reloading
/// them after every count; the call is once per frame.
#[inline(never)]
fn count_positions(c: &mut Counters, arena: Arena, x: &[f64], y: &[f64]) {
    let columns = c.presence_x.len();
    for (i, (&xi, &yi)) in x.iter().zip(y).enumerate() {
        for (&xj, &yj) in x[i + 1..].iter().zip(&y[i + 1..]) {
            let (dx, dy) = (xi - xj, yi - yj);
            c.distance.add((dx * dx + dy * dy).sqrt());
        }
        c.wall.add(wall_distance(arena, xi, yi));
        let cell = c.presence_y.bin_of(yi) * columns + c.presence_x.bin_of(xi);
        if let Some(count) = c.presence.get_mut(cell) {
            *count += 1;
        }
    }
}

/// Counts the speed, direction and angular speed of each agent between the previous frame and
/// this one, then the polarisation; returns the new number of agents with a direction. Not
/// inlined, as [`count_positions`].
#[inline(never)]
fn count_motion(
    c: &mut Counters,
    agents: &mut [AgentMotion],
    mut with_dir: usize,
    (fps, s_min): (f64, f64),
    x: &[f64],
    y: &[f64],
) -> usize {
    let (mut sum_x, mut sum_y) = (0.0, 0.0);
    for (agent, (&xi, &yi)) in agents.iter_mut().zip(x.iter().zip(y)) {
        let vx = (xi - agent.prev_x) * fps;
        let vy = (yi - agent.prev_y) * fps;
        (agent.prev_x, agent.prev_y) = (xi, yi);
        let s = (vx * vx + vy * vy).sqrt();
        c.speed.add(s);
        // A zero velocity never defines a direction, even with s_min = 0.
        if s > 0.0 && s >= s_min {
            let inv = 1.0 / s;
            let (ux, uy) = (vx * inv, vy * inv);
            if agent.has_dir {
                c.turn.add((agent.dir_x, agent.dir_y), (ux, uy));
            } else {
                agent.has_dir = true;
                with_dir += 1;
            }
            (agent.dir_x, agent.dir_y) = (ux, uy);
        } else if agent.has_dir {
            // The kept direction: a turn of exactly 0.
            c.turn.add_zero();
        }
        sum_x += agent.dir_x;
        sum_y += agent.dir_y;
    }
    let n = agents.len();
    if with_dir == n && n > 0 {
        let p = (sum_x * sum_x + sum_y * sum_y).sqrt() / n as f64;
        c.polarisation.add(if p < 1.0 { p } else { 1.0 });
    }
    with_dir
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
        set.keyed().map(|(_, h)| h.counts().to_vec())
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
        assert_eq!(set.d.counts(), &[0, 2, 1, 0, 0, 0]);
        // L: two samples of 0.15 m/s (bin [0.1, 0.2)) and two of 0 (agent 1).
        assert_eq!(set.l.counts(), &[2, 2, 0, 0, 0]);
        // P: agent 1 never has a direction.
        assert_eq!(set.p.total(), 0);
        // A: one turn of agent 0, exactly 0 rad/s, on the middle edge -> upper bin.
        assert_eq!(set.a.counts(), &[0, 0, 0, 0, 1, 0, 0, 0]);
        // W: 0.15 m for both agents at every frame.
        assert_eq!(set.w.counts(), &[0, 6, 0, 0, 0]);
        // E: 3 x 2 grid; y = 0.15 -> row 0; agent 0 in column 0, agent 1 in column 2.
        assert_eq!(set.e.counts(), &[3, 0, 3, 0, 0, 0]);
    }

    #[test]
    fn aligned_agents_count_polarisation_in_the_last_bin_and_opposite_in_the_first() {
        let aligned = trial_from(2, 10.0, &[(0.2, 0.2), (0.5, 0.5), (0.21, 0.21), (0.51, 0.51)]);
        let set = histograms(&aligned, &test_settings()).unwrap();
        assert_eq!(set.p.counts(), &[0, 0, 0, 1]);
        let opposite = trial_from(2, 10.0, &[(0.2, 0.2), (0.5, 0.5), (0.21, 0.21), (0.49, 0.49)]);
        let set = histograms(&opposite, &test_settings()).unwrap();
        assert_eq!(set.p.counts(), &[1, 0, 0, 0]);
    }

    #[test]
    fn stationary_agent_keeps_its_direction_so_its_turns_are_zero() {
        // Moves up, stays for two frames, moves up again: three turns of 0.
        let t =
            trial_from(1, 10.0, &[(0.5, 0.5), (0.5, 0.51), (0.5, 0.51), (0.5, 0.51), (0.5, 0.52)]);
        let set = histograms(&t, &test_settings()).unwrap();
        assert_eq!(set.a.counts(), &[0, 0, 0, 0, 3, 0, 0, 0]);
        // N = 1: the polarisation is 1 wherever the agent has a direction (all 4 velocity frames).
        assert_eq!(set.p.counts(), &[0, 0, 0, 4]);
    }

    #[test]
    fn no_direction_before_the_first_move() {
        let t = trial_from(1, 10.0, &[(0.5, 0.5), (0.5, 0.5), (0.5, 0.5), (0.6, 0.5)]);
        let set = histograms(&t, &test_settings()).unwrap();
        assert_eq!(set.p.total(), 1);
        assert_eq!(set.a.total(), 0);
    }

    #[test]
    fn angular_speed_wraps_across_pi() {
        // fps 1: a turn from heading pi - 0.01 to -pi + 0.01 is +0.02 rad/s, bin [0, pi/2).
        let (a, b) = (std::f64::consts::PI - 0.01, -std::f64::consts::PI + 0.01);
        let p1 = (0.5 + 0.1 * a.cos(), 0.5 + 0.1 * a.sin());
        let p2 = (p1.0 + 0.1 * b.cos(), p1.1 + 0.1 * b.sin());
        let t = trial_from(1, 1.0, &[(0.5, 0.5), p1, p2]);
        let set = histograms(&t, &test_settings()).unwrap();
        assert_eq!(set.a.counts(), &[0, 0, 0, 0, 1, 0, 0, 0]);
        let back = trial_from(1, 1.0, &[p2, p1, (0.5, 0.5)]);
        assert_eq!(
            histograms(&back, &test_settings()).unwrap().a.counts(),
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
            assert_eq!(set.a.counts()[bin], 1, "{:?}", set.a.counts());
            assert_eq!(counts_of(&set), plain_counts(&t, &test_settings()));
        }
    }

    #[test]
    fn out_of_range_speeds_count_in_the_last_bin() {
        let t = trial_from(1, 10.0, &[(0.0, 0.5), (1.0, 0.5)]);
        assert_eq!(histograms(&t, &test_settings()).unwrap().l.counts(), &[0, 0, 0, 0, 1]);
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

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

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
            prop_assert_eq!(a.d.counts(), b.d.counts());
            prop_assert_eq!(a.l.counts(), b.l.counts());
            prop_assert_eq!(a.p.counts(), b.p.counts());
            prop_assert_eq!(a.a.counts(), b.a.counts());
        }
    }
}
