//! The incremental histogram accumulator (MODEL.md sections 2 and 3): the one implementation of
//! the six histograms, fed one frame at a time by the simulator's hot loop and by [`histograms`]
//! for stored trials. It keeps only the previous frame and each agent's last direction, and does
//! not allocate per frame.
//!
//! Directions are kept as unit vectors `v / |v|`, so the polarisation needs no trigonometry, and
//! the angular speed is binned through a pseudo-angle of the turn (see [`TurnBinner`]) rather than
//! an `atan2`; both give the bins of the definitions up to the last ulp.

use serde::{Deserialize, Serialize};

use super::histogram::{Binner, Histogram};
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
/// that a cell rarely holds a bin edge, so the correction loop rarely runs.
const TURN_TABLE_CELLS: usize = 2048;

/// Bins the angular speed `wrap(phi1 - phi0) * fps` of a turn between two direction vectors
/// without `atan2`.
///
/// The turn angle of `(dot, cross)` is ordered like its *pseudo-angle* `1 - r` (cross >= 0) or
/// `r - 1` (cross < 0), `r = dot / (|dot| + |cross|)`, a monotone map of `(-pi, pi]` onto
/// `(-2, 2]`. The angular-speed edges are mapped once through it; a sample is then located by a
/// lookup table and compared against the mapped edges.
#[derive(Debug, Clone)]
struct TurnBinner {
    last: usize,
    /// Pseudo-angles of the edges (only the inner ones are compared).
    edges: Vec<f64>,
    /// Bin of the lower end of each table cell.
    table: Vec<u32>,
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

impl TurnBinner {
    fn new(spec: &BinSpec, fps: f64) -> Self {
        let bins = spec.bins.max(1);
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
        let last = bins - 1;
        let locate = |q: f64| edges[1..bins].iter().take_while(|&&e| q >= e).count();
        let table = (0..TURN_TABLE_CELLS)
            .map(|c| locate(-2.0 + 4.0 * c as f64 / TURN_TABLE_CELLS as f64) as u32)
            .collect();
        let zero = locate(0.0);
        TurnBinner { last, edges, table, zero }
    }

    #[inline(always)]
    fn index(&self, dot: f64, cross: f64) -> usize {
        let q = pseudo_angle(dot, cross);
        let cell =
            (((q + 2.0) * (TURN_TABLE_CELLS as f64 / 4.0)) as usize).min(TURN_TABLE_CELLS - 1);
        let mut k = self.table[cell] as usize;
        while k < self.last && q >= self.edges[k + 1] {
            k += 1;
        }
        while k > 0 && q < self.edges[k] {
            k -= 1;
        }
        k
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
    agents: usize,
    distance: Binner,
    speed: Binner,
    polarisation: Binner,
    presence_x: Binner,
    presence_y: Binner,
    wall: Binner,
    turn: TurnBinner,
    count_d: Vec<u64>,
    count_l: Vec<u64>,
    count_p: Vec<u64>,
    count_e: Vec<u64>,
    count_a: Vec<u64>,
    count_w: Vec<u64>,
    prev_x: Vec<f64>,
    prev_y: Vec<f64>,
    /// Last defined direction of each agent as a unit vector.
    dir_x: Vec<f64>,
    dir_y: Vec<f64>,
    has_dir: Vec<bool>,
    with_dir: usize,
    frames: usize,
}

fn presence_bins(cells: usize, side: f64) -> BinSpec {
    BinSpec { bins: cells, lo: 0.0, hi: side }
}

impl HistogramAccumulator {
    /// An accumulator for `n_agents` agents in `arena` recorded at `fps`, with validated settings.
    pub fn new(settings: &MetricsSettings, arena: Arena, fps: f64, n_agents: usize) -> Self {
        let n = n_agents;
        let presence_x = Binner::new(&presence_bins(settings.presence_x, arena.width));
        let presence_y = Binner::new(&presence_bins(settings.presence_y, arena.height));
        let distance = Binner::new(&settings.distance);
        let speed = Binner::new(&settings.speed);
        let polarisation = Binner::new(&settings.polarisation);
        let wall = Binner::new(&settings.wall);
        let turn = TurnBinner::new(&settings.angular_speed, fps);
        HistogramAccumulator {
            settings: settings.clone(),
            arena,
            fps,
            agents: n,
            count_d: vec![0; distance.len()],
            count_l: vec![0; speed.len()],
            count_p: vec![0; polarisation.len()],
            count_e: vec![0; presence_x.len() * presence_y.len()],
            count_a: vec![0; turn.last + 1],
            count_w: vec![0; wall.len()],
            distance,
            speed,
            polarisation,
            presence_x,
            presence_y,
            wall,
            turn,
            prev_x: vec![0.0; n],
            prev_y: vec![0.0; n],
            dir_x: vec![0.0; n],
            dir_y: vec![0.0; n],
            has_dir: vec![false; n],
            with_dir: 0,
            frames: 0,
        }
    }

    /// Forgets every frame, keeping the bins, to accumulate a new trial.
    pub fn reset(&mut self) {
        for counts in [
            &mut self.count_d,
            &mut self.count_l,
            &mut self.count_p,
            &mut self.count_e,
            &mut self.count_a,
            &mut self.count_w,
        ] {
            counts.fill(0);
        }
        self.has_dir.fill(false);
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
        let n = self.agents;
        assert!(x.len() == n && y.len() == n, "push_frame needs {n} x and y values");
        debug_assert!(x.iter().chain(y).all(|v| v.is_finite()), "non-finite position");
        if self.frames > 0 {
            self.push_velocities(x, y);
        }
        for i in 0..n {
            let (xi, yi) = (x[i], y[i]);
            for j in i + 1..n {
                let (dx, dy) = (xi - x[j], yi - y[j]);
                self.count_d[self.distance.index((dx * dx + dy * dy).sqrt())] += 1;
            }
            self.count_w[self.wall.index(self.arena.wall_distance(xi, yi))] += 1;
            let cell =
                self.presence_y.index(yi) * self.presence_x.len() + self.presence_x.index(xi);
            self.count_e[cell] += 1;
        }
        self.prev_x.copy_from_slice(x);
        self.prev_y.copy_from_slice(y);
        self.frames += 1;
    }

    /// Speed, direction and angular speed of each agent between the previous frame and this one,
    /// then the polarisation.
    #[inline(always)]
    fn push_velocities(&mut self, x: &[f64], y: &[f64]) {
        let n = self.agents;
        let s_min = self.settings.s_min;
        let (mut sum_x, mut sum_y) = (0.0, 0.0);
        for i in 0..n {
            let vx = (x[i] - self.prev_x[i]) * self.fps;
            let vy = (y[i] - self.prev_y[i]) * self.fps;
            let s = (vx * vx + vy * vy).sqrt();
            self.count_l[self.speed.index(s)] += 1;
            // A zero velocity never defines a direction, even with s_min = 0.
            if s > 0.0 && s >= s_min {
                let (ux, uy) = (vx / s, vy / s);
                if self.has_dir[i] {
                    let (px, py) = (self.dir_x[i], self.dir_y[i]);
                    self.count_a[self.turn.index(px * ux + py * uy, px * uy - py * ux)] += 1;
                } else {
                    self.has_dir[i] = true;
                    self.with_dir += 1;
                }
                self.dir_x[i] = ux;
                self.dir_y[i] = uy;
            } else if self.has_dir[i] {
                // The kept direction: a turn of exactly 0.
                self.count_a[self.turn.zero] += 1;
            }
            sum_x += self.dir_x[i];
            sum_y += self.dir_y[i];
        }
        if self.with_dir == n && n > 0 {
            let p = ((sum_x * sum_x + sum_y * sum_y).sqrt() / n as f64).min(1.0);
            self.count_p[self.polarisation.index(p)] += 1;
        }
    }

    /// The histograms of the frames pushed so far (unnamed).
    pub fn finish(&self) -> HistogramSet {
        let s = &self.settings;
        // The bin counts come from the binners, which take a (never validated) 0 bins as 1.
        let hist = |spec: BinSpec, counts: &[u64]| {
            Histogram::from_parts(BinSpec { bins: counts.len(), ..spec }, None, counts.to_vec())
        };
        let ex = presence_bins(self.presence_x.len(), self.arena.width);
        let ey = presence_bins(self.presence_y.len(), self.arena.height);
        let e = Histogram::from_parts(ex, Some(ey), self.count_e.clone());
        HistogramSet {
            name: String::new(),
            d: hist(s.distance, &self.count_d),
            l: hist(s.speed, &self.count_l),
            p: hist(s.polarisation, &self.count_p),
            e,
            a: hist(s.angular_speed, &self.count_a),
            w: hist(s.wall, &self.count_w),
            frames: self.frames,
            agents: self.agents,
        }
    }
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
    if n == 0 || trial.x.len() % n != 0 || trial.x.len() != trial.y.len() {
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
