//! The batched engine (docs/model.md section 5, "State and inputs" and "Motion"): `L` independent
//! simulations (lanes) advance in lockstep, each with its own genome and initial state.
//!
//! Every quantity is stored structure-of-arrays as `[R; L]` (one value per lane), so each loop
//! over lanes compiles to SIMD instructions; the lanes never mix, which makes a lane's result
//! independent of which other simulations share its block, of the block size and of the thread
//! that runs it. All scratch memory is allocated once per engine, none per step.
//!
//! One step:
//! 1. pair geometry: distance and both bearings of every pair i < j (one shared `atan2` core);
//! 2. inputs of every agent: each neighbour's rank by (distance, index) decides the slot of its
//!    distance, bearing, alignment and speed difference; then the nearest wall;
//! 3. the MLP of every agent (outputs y1, y2);
//! 4. the motion update of every agent, with the clamps.
//!
//! Inputs of all agents are built (1-3) before any agent moves (4): the update is synchronous.
//!
//! The code relies on LLVM's auto-vectoriser, which is particular: a lane loop vectorises when it
//! reads the engine's arrays and writes a local array (or one array it alone touches). Even a
//! simple `if c { a } else { b }` on values became a per-lane branch or a load through a selected
//! pointer in some loops, so selects go through bit masks ([`real::select`], [`Real::masked`]),
//! and the neighbour order uses ranks and masked picks rather than swaps. Measure after every
//! change here (`perf annotate` of `run_frames_avx512`: scalar `ss` instructions or stack
//! round trips in a lane loop; callgrind instruction counts per agent-step for the AVX2 build):
//! a small rewrite can silently fall back to scalar code.

// Lane loops index several arrays in lockstep by the lane number; that is the form that
// vectorises, and iterator chains would hide it.
#![allow(clippy::needless_range_loop)]

use crate::data::trial::Arena;
use crate::sim::mlp::{Mlp, MlpLayout};
use crate::sim::real::{self, Real};
use crate::sim::state::InitialState;
use crate::sim::SimSettings;
use crate::simd::InstructionSet;

/// Agents of the paper's groups, which get a build of the input construction of their own.
const PAPER_AGENTS: usize = 5;

/// One value per lane.
pub(crate) type Lanes<R, const L: usize> = [R; L];

/// `L` simulations of `N` agents with `K` hidden units, advanced together.
pub(crate) struct Engine<R: Real, const L: usize> {
    agents: usize,
    hidden: usize,
    inputs: usize,
    constants: Constants<R>,
    /// `W1[k][i]` at `i * K + k` (input-major, so a block of hidden units reads one run).
    w1: Vec<Lanes<R, L>>,
    b1: Vec<Lanes<R, L>>,
    /// `W2[o][k]` at `o * K + k`.
    w2: Vec<Lanes<R, L>>,
    b2: Vec<Lanes<R, L>>,
    x: Vec<Lanes<R, L>>,
    y: Vec<Lanes<R, L>>,
    heading: Vec<Lanes<R, L>>,
    speed: Vec<Lanes<R, L>>,
    angular_speed: Vec<Lanes<R, L>>,
    /// Distance between agents i and j at `i * N + j` (symmetric).
    distance: Vec<Lanes<R, L>>,
    /// `wrap(atan2(y_j - y_i, x_j - x_i) - theta_i)` at `i * N + j`.
    bearing: Vec<Lanes<R, L>>,
    /// The input vector of agent i at `i * I ..`.
    input: Vec<Lanes<R, L>>,
    /// Controller outputs of agent i at `2 i` and `2 i + 1`.
    output: Vec<Lanes<R, L>>,
    hidden_units: Vec<Lanes<R, L>>,
    neighbours: Vec<Neighbour<R, L>>,
}

/// Settings turned into lane constants (reciprocals, so the hot loop only multiplies).
#[derive(Clone, Copy)]
struct Constants<R> {
    width: R,
    height: R,
    inv_diagonal: R,
    inv_half_min_side: R,
    inv_v_max: R,
    inv_omega_max: R,
    inv_pi: R,
    v_max: R,
    omega_max: R,
    dv_max: R,
    domega_max: R,
    dt: R,
}

/// One of the N - 1 neighbours of the focal agent (in index order) and its rank by distance.
#[derive(Clone, Copy)]
struct Neighbour<R: Real, const L: usize> {
    distance: Lanes<R, L>,
    bearing: Lanes<R, L>,
    alignment: Lanes<R, L>,
    speed_difference: Lanes<R, L>,
    /// How many neighbours come before this one by (distance, index), as a float.
    rank: Lanes<R, L>,
}

impl<R: Real, const L: usize> Engine<R, L> {
    /// An engine for `settings` (agents, hidden units, motion limits) in `arena` at `fps`; every
    /// lane starts with zero weights and all agents at the origin until [`Engine::load`].
    pub(crate) fn new(settings: &SimSettings, arena: Arena, fps: f64) -> Self {
        let n = settings.agents;
        let layout = settings.layout();
        let (k, inputs) = (layout.hidden(), layout.inputs());
        let zero = || [R::ZERO; L];
        let lanes = |len: usize| vec![zero(); len];
        let c = |v: f64| R::from_f64(v);
        Engine {
            agents: n,
            hidden: k,
            inputs,
            constants: Constants {
                width: c(arena.width),
                height: c(arena.height),
                inv_diagonal: c(1.0 / arena.diagonal()),
                inv_half_min_side: c(1.0 / arena.half_min_side()),
                inv_v_max: c(1.0 / settings.v_max),
                inv_omega_max: c(1.0 / settings.omega_max),
                inv_pi: c(1.0 / std::f64::consts::PI),
                v_max: c(settings.v_max),
                omega_max: c(settings.omega_max),
                dv_max: c(settings.dv_max),
                domega_max: c(settings.domega_max),
                dt: c(1.0 / fps),
            },
            w1: lanes(k * inputs),
            b1: lanes(k),
            w2: lanes(MlpLayout::OUTPUTS * k),
            b2: lanes(MlpLayout::OUTPUTS),
            x: lanes(n),
            y: lanes(n),
            heading: lanes(n),
            speed: lanes(n),
            angular_speed: lanes(n),
            distance: lanes(n * n),
            bearing: lanes(n * n),
            input: lanes(n * inputs),
            output: lanes(2 * n),
            hidden_units: lanes(k),
            neighbours: vec![
                Neighbour {
                    distance: zero(),
                    bearing: zero(),
                    alignment: zero(),
                    speed_difference: zero(),
                    rank: zero(),
                };
                n.saturating_sub(1)
            ],
        }
    }

    /// Puts `mlp` and `init` (already validated for this engine's settings) into `lane`.
    pub(crate) fn load(&mut self, lane: usize, mlp: &Mlp<'_>, init: &InitialState) {
        debug_assert_eq!((mlp.inputs(), mlp.hidden()), (self.inputs, self.hidden));
        debug_assert_eq!(init.agents(), self.agents);
        for k in 0..self.hidden {
            for i in 0..self.inputs {
                self.w1[i * self.hidden + k][lane] = R::from_f64(mlp.w1(k, i));
            }
            self.b1[k][lane] = R::from_f64(mlp.b1(k));
            for o in 0..MlpLayout::OUTPUTS {
                self.w2[o * self.hidden + k][lane] = R::from_f64(mlp.w2(o, k));
            }
        }
        for o in 0..MlpLayout::OUTPUTS {
            self.b2[o][lane] = R::from_f64(mlp.b2(o));
        }
        for i in 0..self.agents {
            self.x[i][lane] = R::from_f64(init.x[i]);
            self.y[i][lane] = R::from_f64(init.y[i]);
            self.heading[i][lane] = R::from_f64(wrap_f64(init.heading[i]));
            self.speed[i][lane] = R::from_f64(init.speed[i]);
            self.angular_speed[i][lane] = R::from_f64(init.angular_speed[i]);
        }
    }

    /// Writes the positions of `lane` into `xs` and `ys` (one value per agent).
    #[inline(always)]
    pub(crate) fn positions(&self, lane: usize, xs: &mut [f64], ys: &mut [f64]) {
        for i in 0..self.agents {
            xs[i] = self.x[i][lane].to_f64();
            ys[i] = self.y[i][lane].to_f64();
        }
    }

    /// Writes the positions of every lane into `xs` and `ys` (one lane array per agent).
    #[inline(always)]
    pub(crate) fn lane_positions(&self, xs: &mut [[f64; L]], ys: &mut [[f64; L]]) {
        for i in 0..self.agents {
            for l in 0..L {
                xs[i][l] = self.x[i][l].to_f64();
                ys[i][l] = self.y[i][l].to_f64();
            }
        }
    }

    /// The input vector of `agent` in `lane` from the last [`Engine::build_inputs`].
    pub(crate) fn input_vector(&self, agent: usize, lane: usize) -> Vec<f64> {
        let row = &self.input[agent * self.inputs..(agent + 1) * self.inputs];
        row.iter().map(|v| v[lane].to_f64()).collect()
    }

    /// The controller outputs `(y1, y2)` of `agent` in `lane` from the last step.
    pub(crate) fn output_of(&self, agent: usize, lane: usize) -> [f64; 2] {
        [self.output[2 * agent][lane].to_f64(), self.output[2 * agent + 1][lane].to_f64()]
    }

    /// The state `[x, y, heading, speed, angular_speed]` of `agent` in `lane`.
    pub(crate) fn agent_state(&self, agent: usize, lane: usize) -> [f64; 5] {
        [
            self.x[agent][lane].to_f64(),
            self.y[agent][lane].to_f64(),
            self.heading[agent][lane].to_f64(),
            self.speed[agent][lane].to_f64(),
            self.angular_speed[agent][lane].to_f64(),
        ]
    }

    /// Overwrites the state `[x, y, heading, speed, angular_speed]` of `agent` in `lane` (a
    /// replayed recorded fish of a mixed group); the heading is wrapped as in [`Engine::load`].
    pub(crate) fn set_agent_state(&mut self, agent: usize, lane: usize, state: [f64; 5]) {
        let [x, y, heading, speed, angular_speed] = state;
        self.x[agent][lane] = R::from_f64(x);
        self.y[agent][lane] = R::from_f64(y);
        self.heading[agent][lane] = R::from_f64(wrap_f64(heading));
        self.speed[agent][lane] = R::from_f64(speed);
        self.angular_speed[agent][lane] = R::from_f64(angular_speed);
    }

    /// One synchronous step of every agent in every lane.
    #[inline(always)]
    pub(crate) fn step(&mut self) {
        self.build_inputs();
        self.run_controllers();
        self.move_agents();
    }

    /// Phases 1 and 2: the input vector of every agent from the current state.
    #[inline(always)]
    pub(crate) fn build_inputs(&mut self) {
        self.pair_geometry();
        // The paper's group (N = 5) gets a build with a constant neighbour count, whose loops
        // over neighbours unroll so that the sorted slots stay in registers (they made a chain
        // of loads and stores through the stack, 17 % of the engine's time in perf).
        let fixed = self.agents == PAPER_AGENTS;
        for i in 0..self.agents {
            if fixed {
                self.agent_inputs::<{ PAPER_AGENTS - 1 }>(i);
            } else {
                self.agent_inputs::<0>(i);
            }
        }
    }

    #[inline(always)]
    fn pair_geometry(&mut self) {
        let n = self.agents;
        for i in 0..n {
            for j in i + 1..n {
                let (xi, yi, xj, yj) = (&self.x[i], &self.y[i], &self.x[j], &self.y[j]);
                let (hi, hj) = (&self.heading[i], &self.heading[j]);
                let mut distance = [R::ZERO; L];
                let mut bearing_ij = [R::ZERO; L];
                let mut bearing_ji = [R::ZERO; L];
                for l in 0..L {
                    let dx = xj[l] - xi[l];
                    let dy = yj[l] - yi[l];
                    distance[l] = dx.mul_add(dx, dy * dy).sqrt();
                    let (forward, backward) = real::atan2_pair(dy, dx);
                    bearing_ij[l] = real::wrap_difference(forward - hi[l]);
                    bearing_ji[l] = real::wrap_difference(backward - hj[l]);
                }
                self.distance[i * n + j] = distance;
                self.distance[j * n + i] = distance;
                self.bearing[i * n + j] = bearing_ij;
                self.bearing[j * n + i] = bearing_ji;
            }
        }
    }

    /// The inputs of agent `i`; `OTHERS` is the number of neighbours when known at compile time
    /// (`N - 1`), 0 otherwise. The results do not depend on it.
    #[inline(always)]
    fn agent_inputs<const OTHERS: usize>(&mut self, i: usize) {
        let n = self.agents;
        let c = self.constants;
        let others = if OTHERS > 0 { OTHERS } else { n - 1 };
        debug_assert_eq!(others, n - 1);
        for m in 0..others {
            let j = if m < i { m } else { m + 1 };
            self.neighbours[m] = Neighbour {
                distance: self.distance[i * n + j],
                bearing: self.bearing[i * n + j],
                alignment: map2(&self.heading[j], &self.heading[i], |hj, hi| {
                    real::wrap_difference(hj - hi)
                }),
                speed_difference: map2(&self.speed[j], &self.speed[i], |vj, vi| vj - vi),
                rank: [R::ZERO; L],
            };
        }
        // The rank of a neighbour is how many others come before it by (distance, index); its
        // inputs then go to that slot. Counting with masked ones and picking with a mask per
        // neighbour (exactly one has each rank, the others give +0 to an OR) vectorises without
        // any shuffle.
        for m in 0..others {
            let mut rank = [R::ZERO; L];
            let own = self.neighbours[m].distance;
            // A lower index comes first at equal distance.
            for lower in &self.neighbours[..m] {
                for l in 0..L {
                    rank[l] = rank[l] + R::ONE.masked(lower.distance[l] <= own[l]);
                }
            }
            for higher in &self.neighbours[m + 1..] {
                for l in 0..L {
                    rank[l] = rank[l] + R::ONE.masked(higher.distance[l] < own[l]);
                }
            }
            self.neighbours[m].rank = rank;
        }

        let base = i * self.inputs;
        let input = &mut self.input[base..base + self.inputs];
        input[0] = map1(&self.speed[i], |v| v * c.inv_v_max);
        input[1] = map1(&self.angular_speed[i], |omega| omega * c.inv_omega_max);
        for slot in 0..others {
            let slot_rank = R::from_f64(slot as f64);
            let mut sorted = [[R::ZERO; L]; 4];
            let neighbours = &self.neighbours[..others];
            let pick = |picked: &mut [R; 4], neighbour: &Neighbour<R, L>, l: usize| {
                let keep = neighbour.rank[l] == slot_rank;
                let fields = [
                    neighbour.distance[l],
                    neighbour.bearing[l],
                    neighbour.alignment[l],
                    neighbour.speed_difference[l],
                ];
                for (p, value) in picked.iter_mut().zip(fields) {
                    *p = p.or_bits(value.masked(keep));
                }
            };
            if OTHERS > 0 {
                // A constant count: the neighbour loop unrolls inside the lane loop, and the
                // picks stay in registers.
                for l in 0..L {
                    let mut picked = [R::ZERO; 4];
                    for neighbour in neighbours {
                        pick(&mut picked, neighbour, l);
                    }
                    for (field, value) in sorted.iter_mut().zip(picked) {
                        field[l] = value;
                    }
                }
            } else {
                // Neighbours outside, so that the lane loop (the one the vectoriser takes) is
                // innermost; the picks go through memory.
                for neighbour in neighbours {
                    for l in 0..L {
                        let mut picked = [sorted[0][l], sorted[1][l], sorted[2][l], sorted[3][l]];
                        pick(&mut picked, neighbour, l);
                        for (field, value) in sorted.iter_mut().zip(picked) {
                            field[l] = value;
                        }
                    }
                }
            }
            let [distance, bearing, alignment, speed_difference] = sorted;
            input[2 + slot] = map1(&distance, |d| d * c.inv_diagonal);
            input[2 + others + slot] = map1(&bearing, |b| b * c.inv_pi);
            input[2 + 2 * others + slot] = map1(&alignment, |a| a * c.inv_pi);
            input[2 + 3 * others + slot] = map1(&speed_difference, |dv| dv * c.inv_v_max);
        }

        let (x, y, heading) = (&self.x[i], &self.y[i], &self.heading[i]);
        let mut wall_distance = [R::ZERO; L];
        let mut wall_direction = [R::ZERO; L];
        for l in 0..L {
            // Nearest wall; on a tie the first of left, right, bottom, top wins (strict <).
            let (nearest, alpha) = (x[l], R::PI);
            let right = c.width - x[l];
            let (nearest, alpha) = pick_nearer(right, R::ZERO, nearest, alpha);
            let (nearest, alpha) = pick_nearer(y[l], -R::HALF_PI, nearest, alpha);
            let (nearest, alpha) = pick_nearer(c.height - y[l], R::HALF_PI, nearest, alpha);
            wall_distance[l] = nearest * c.inv_half_min_side;
            wall_direction[l] = real::wrap_difference(alpha - heading[l]) * c.inv_pi;
        }
        let wall = 2 + 4 * others;
        input[wall] = wall_distance;
        input[wall + 1] = wall_direction;
    }

    /// Phase 3: `y = tanh(W2 tanh(W1 x + b1) + b2)` for every agent, summing in index order.
    #[inline(always)]
    fn run_controllers(&mut self) {
        let hidden = self.hidden;
        for a in 0..self.agents {
            // Blocks of 5 (the paper's K = 10 is two), then 2, then 1.
            let mut k = 0;
            while k + 5 <= hidden {
                self.hidden_block::<5>(a, k);
                k += 5;
            }
            while k + 2 <= hidden {
                self.hidden_block::<2>(a, k);
                k += 2;
            }
            while k < hidden {
                self.hidden_block::<1>(a, k);
                k += 1;
            }
            for o in 0..2 {
                let weights = &self.w2[o * hidden..(o + 1) * hidden];
                let mut sum = self.b2[o];
                for (w, h) in weights.iter().zip(&self.hidden_units) {
                    for l in 0..L {
                        sum[l] = w[l].mul_add(h[l], sum[l]);
                    }
                }
                self.output[2 * a + o] = map1(&sum, R::tanh);
            }
        }
    }

    /// Hidden units `k .. k + B` of agent `a`: `B` sums side by side share each input load and
    /// run as independent dependency chains. Each sum still adds its terms in input order.
    #[inline(always)]
    fn hidden_block<const B: usize>(&mut self, a: usize, k: usize) {
        let (inputs, hidden) = (self.inputs, self.hidden);
        let x = &self.input[a * inputs..(a + 1) * inputs];
        let mut sums = [[R::ZERO; L]; B];
        for (q, sum) in sums.iter_mut().enumerate() {
            *sum = self.b1[k + q];
        }
        for (xi, row) in x.iter().zip(self.w1.chunks_exact(hidden)) {
            // The callers keep k + B <= hidden.
            let weights: &[Lanes<R, L>; B] = row[k..k + B].try_into().expect("k + B <= hidden");
            for (sum, w) in sums.iter_mut().zip(weights) {
                for l in 0..L {
                    sum[l] = w[l].mul_add(xi[l], sum[l]);
                }
            }
        }
        for (q, sum) in sums.iter().enumerate() {
            self.hidden_units[k + q] = map1(sum, R::tanh);
        }
    }

    /// Phase 4: speeds, heading and position of every agent, with the clamps of docs/model.md.
    #[inline(always)]
    fn move_agents(&mut self) {
        let c = self.constants;
        for i in 0..self.agents {
            let (y1, y2) = (&self.output[2 * i], &self.output[2 * i + 1]);
            let speed = &mut self.speed[i];
            let angular_speed = &mut self.angular_speed[i];
            let heading = &mut self.heading[i];
            let (x, y) = (&mut self.x[i], &mut self.y[i]);
            for l in 0..L {
                let v = real::clamp(y1[l].mul_add(c.dv_max, speed[l]), R::ZERO, c.v_max);
                let omega = y2[l].mul_add(c.domega_max, angular_speed[l]);
                let omega = real::clamp(omega, -c.omega_max, c.omega_max);
                let theta = real::wrap(omega.mul_add(c.dt, heading[l]));
                let (sin, cos) = real::sin_cos(theta);
                let travel = v * c.dt;
                x[l] = real::clamp(travel.mul_add(cos, x[l]), R::ZERO, c.width);
                y[l] = real::clamp(travel.mul_add(sin, y[l]), R::ZERO, c.height);
                speed[l] = v;
                angular_speed[l] = omega;
                heading[l] = theta;
            }
        }
    }
}

/// `(distance, alpha)` if `distance < nearest`, else `(nearest, nearest_alpha)`: a wall that
/// only wins when strictly nearer.
#[inline(always)]
fn pick_nearer<R: Real>(distance: R, alpha: R, nearest: R, nearest_alpha: R) -> (R, R) {
    let nearer = distance < nearest;
    (real::select(nearer, distance, nearest), real::select(nearer, alpha, nearest_alpha))
}

/// `[f(a_l)]` over the lanes.
#[inline(always)]
fn map1<R: Real, const L: usize>(a: &Lanes<R, L>, f: impl Fn(R) -> R) -> Lanes<R, L> {
    let mut out = [R::ZERO; L];
    for l in 0..L {
        out[l] = f(a[l]);
    }
    out
}

/// `[f(a_l, b_l)]` over the lanes.
#[inline(always)]
fn map2<R: Real, const L: usize>(
    a: &Lanes<R, L>,
    b: &Lanes<R, L>,
    f: impl Fn(R, R) -> R,
) -> Lanes<R, L> {
    let mut out = [R::ZERO; L];
    for l in 0..L {
        out[l] = f(a[l], b[l]);
    }
    out
}

/// `wrap` for an arbitrary finite f64 angle (a given initial heading).
fn wrap_f64(a: f64) -> f64 {
    let r = a.rem_euclid(std::f64::consts::TAU);
    if r > std::f64::consts::PI {
        r - std::f64::consts::TAU
    } else {
        r
    }
}

/// Records frame 0, then makes `frames - 1` steps recording after each: docs/model.md's T frames.
#[inline(always)]
fn run_frames<R: Real, const L: usize>(
    engine: &mut Engine<R, L>,
    frames: usize,
    record: &mut impl FnMut(&Engine<R, L>),
) {
    if frames == 0 {
        return;
    }
    record(engine);
    for _ in 1..frames {
        engine.step();
        record(engine);
    }
}

/// [`run_frames`] compiled for AVX2 and FMA (8 f32 or 4 f64 per instruction).
///
/// # Safety
/// The CPU must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn run_frames_avx2<R: Real, const L: usize>(
    engine: &mut Engine<R, L>,
    frames: usize,
    record: &mut impl FnMut(&Engine<R, L>),
) {
    run_frames(engine, frames, record)
}

/// [`run_frames`] compiled for AVX-512 (16 f32 or 8 f64 per instruction: one 16-lane f32 block
/// is one register).
///
/// # Safety
/// The CPU must support AVX-512F (which implies FMA).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,fma")]
unsafe fn run_frames_avx512<R: Real, const L: usize>(
    engine: &mut Engine<R, L>,
    frames: usize,
    record: &mut impl FnMut(&Engine<R, L>),
) {
    run_frames(engine, frames, record)
}

/// Runs `frames` frames of every lane, calling `record` on frame 0 and after every step, with
/// the widest instruction set this CPU offers. The instruction set changes speed only: the code
/// uses only correctly rounded operations, its multiply-adds are always fused ([`Real::mul_add`]:
/// an FMA instruction, or a correctly rounded library call on a CPU without one), so every path
/// gives bit-identical results.
pub(crate) fn simulate_frames<R: Real, const L: usize>(
    engine: &mut Engine<R, L>,
    frames: usize,
    record: impl FnMut(&Engine<R, L>),
) {
    simulate_frames_with(InstructionSet::detect(), engine, frames, record)
}

/// [`simulate_frames`] with a given instruction set, which must be available.
fn simulate_frames_with<R: Real, const L: usize>(
    isa: InstructionSet,
    engine: &mut Engine<R, L>,
    frames: usize,
    mut record: impl FnMut(&Engine<R, L>),
) {
    match isa {
        // SAFETY: `isa` comes from `InstructionSet::detect` (or a test that checked it), so the
        // CPU supports AVX2 and FMA.
        #[cfg(target_arch = "x86_64")]
        InstructionSet::Avx2 => unsafe { run_frames_avx2(engine, frames, &mut record) },
        // SAFETY: as above, for AVX-512F.
        #[cfg(target_arch = "x86_64")]
        InstructionSet::Avx512 => unsafe { run_frames_avx512(engine, frames, &mut record) },
        _ => run_frames(engine, frames, &mut record),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::tests::paper_settings;
    use std::f64::consts::{PI, SQRT_2};

    const SQUARE: Arena = Arena { width: 1.0, height: 1.0 };

    fn settings(agents: usize) -> SimSettings {
        SimSettings { agents, ..paper_settings() }
    }

    fn state(x: &[f64], y: &[f64], heading: &[f64], speed: &[f64]) -> InitialState {
        InitialState {
            x: x.to_vec(),
            y: y.to_vec(),
            heading: heading.to_vec(),
            speed: speed.to_vec(),
            angular_speed: vec![0.0; x.len()],
        }
    }

    fn engine_with(
        settings: &SimSettings,
        genome: &[f64],
        init: &InitialState,
        arena: Arena,
    ) -> Engine<f64, 1> {
        let mut engine = Engine::<f64, 1>::new(settings, arena, 15.0);
        let mlp = Mlp::new(genome, settings.layout()).unwrap();
        engine.load(0, &mlp, init);
        engine
    }

    fn assert_close(actual: &[f64], expected: &[f64]) {
        assert_eq!(actual.len(), expected.len());
        for (k, (a, e)) in actual.iter().zip(expected).enumerate() {
            assert!((a - e).abs() < 1e-12, "input {k}: {a} != {e}\n{actual:?}");
        }
    }

    #[test]
    fn input_vector_of_a_hand_placed_group() {
        // Agent 0 at (0.2, 0.3) heading pi/2 at 0.2 m/s; agent 1 at (0.5, 0.7) heading 0, 0.1
        // m/s; agent 2 at (0.2, 0.6) heading pi, still. From agent 0: agent 2 is 0.3 away
        // (straight ahead), agent 1 is 0.5 away (atan2(0.4, 0.3) = 0.9273 to the right of pi/2).
        let settings = settings(3);
        let init =
            state(&[0.2, 0.5, 0.2], &[0.3, 0.7, 0.6], &[PI / 2.0, 0.0, PI], &[0.2, 0.1, 0.0]);
        let mut init = init;
        init.angular_speed = vec![-3.0, 0.0, 1.5];
        let genome = vec![0.0; settings.genome_len()];
        let mut engine = engine_with(&settings, &genome, &init, SQUARE);
        engine.build_inputs();
        let diagonal = 2.0_f64.sqrt();
        let to_1 = 0.4_f64.atan2(0.3);
        assert_close(
            &engine.input_vector(0, 0),
            &[
                0.2 / 0.4,
                -3.0 / 6.0,
                0.3 / diagonal, // agent 2 first (nearer)
                0.5 / diagonal,
                0.0,                    // bearing of agent 2: straight ahead
                (to_1 - PI / 2.0) / PI, // bearing of agent 1
                (PI / 2.0) / PI,        // alignment of agent 2: pi - pi/2
                (-PI / 2.0) / PI,       // alignment of agent 1: 0 - pi/2
                (0.0 - 0.2) / 0.4,      // speed differences
                (0.1 - 0.2) / 0.4,
                0.2 / 0.5,            // left wall at 0.2
                (PI - PI / 2.0) / PI, // the left wall is at pi/2 to the left
            ],
        );
        // Agent 2 at (0.2, 0.6) heading pi: agent 0 is 0.3 below, agent 1 is sqrt(0.1) away.
        let to_0 = -PI / 2.0 - PI; // wraps to pi/2
        let to_1 = 0.1_f64.atan2(0.3) - PI; // in (-pi, pi] already
        assert_close(
            &engine.input_vector(2, 0),
            &[
                0.0,
                1.5 / 6.0,
                0.3 / diagonal,
                0.1_f64.sqrt() / diagonal,
                (to_0 + 2.0 * PI) / PI,
                to_1 / PI,
                (PI / 2.0 - PI) / PI,
                (0.0 - PI + 2.0 * PI) / PI, // wrap(0 - pi) = pi
                0.2 / 0.4,
                0.1 / 0.4,
                0.2 / 0.5,
                0.0, // heading straight at the left wall
            ],
        );
    }

    #[test]
    fn neighbours_at_equal_distance_keep_index_order() {
        // From agent 0 at the centre: agent 1 is 0.375 away (north), agents 2, 3 and 4 all 0.25
        // (south, east, west; exact in binary). The order must be 2, 3, 4, 1; the network would
        // give 2, 4, 3, 1 without the index tie-break.
        let settings = settings(5);
        let init = state(
            &[0.5, 0.5, 0.5, 0.75, 0.25],
            &[0.5, 0.875, 0.25, 0.5, 0.5],
            &[0.0; 5],
            &[0.0, 0.01, 0.02, 0.03, 0.04],
        );
        let genome = vec![0.0; settings.genome_len()];
        let mut engine = engine_with(&settings, &genome, &init, SQUARE);
        engine.build_inputs();
        let input = engine.input_vector(0, 0);
        assert_close(&input[2..6], &[0.25 / SQRT_2, 0.25 / SQRT_2, 0.25 / SQRT_2, 0.375 / SQRT_2]);
        assert_close(&input[6..10], &[-0.5, 0.0, 1.0, 0.5]);
        assert_close(&input[14..18], &[0.02 / 0.4, 0.03 / 0.4, 0.04 / 0.4, 0.01 / 0.4]);
    }

    #[test]
    fn the_paper_group_build_of_the_inputs_equals_the_generic_one() {
        let settings = paper_settings();
        assert_eq!(settings.agents, PAPER_AGENTS);
        let genome = vec![0.0; settings.genome_len()];
        for seed in 0..20 {
            let mut init = InitialState::random(&settings, SQUARE, seed);
            init.speed = (0..5).map(|i| 0.05 * i as f64).collect();
            let mut engine = engine_with(&settings, &genome, &init, SQUARE);
            engine.pair_geometry();
            let mut inputs = |fixed: bool| -> Vec<Vec<f64>> {
                (0..5)
                    .map(|i| {
                        if fixed {
                            engine.agent_inputs::<{ PAPER_AGENTS - 1 }>(i);
                        } else {
                            engine.agent_inputs::<0>(i);
                        }
                        engine.input_vector(i, 0)
                    })
                    .collect()
            };
            assert_eq!(inputs(true), inputs(false), "seed {seed}");
        }
    }

    #[test]
    fn nearest_wall_ties_go_left_right_bottom_top() {
        let settings = settings(1);
        let genome = vec![0.0; settings.genome_len()];
        let wide = Arena { width: 2.0, height: 1.0 };
        // (arena, position, expected alpha); every tie below is exact in binary.
        let cases = [
            (SQUARE, (0.5, 0.5), PI),          // all four tie: left
            (SQUARE, (0.875, 0.125), 0.0),     // right ties bottom: right
            (SQUARE, (0.875, 0.875), 0.0),     // right ties top: right
            (SQUARE, (0.125, 0.875), PI),      // left ties top: left
            (SQUARE, (0.125, 0.125), PI),      // left ties bottom: left
            (wide, (1.0, 0.5), -PI / 2.0),     // bottom ties top: bottom
            (SQUARE, (0.5, 0.875), PI / 2.0),  // top alone
            (SQUARE, (0.5, 0.125), -PI / 2.0), // bottom alone
        ];
        for (arena, (x, y), alpha) in cases {
            let init = state(&[x], &[y], &[0.0], &[0.0]);
            let mut engine = engine_with(&settings, &genome, &init, arena);
            engine.build_inputs();
            let input = engine.input_vector(0, 0);
            let nearest = x.min(arena.width - x).min(y).min(arena.height - y);
            assert_eq!(input[2], nearest / arena.half_min_side());
            assert_eq!(input[3], alpha / PI, "at ({x}, {y})");
        }
    }

    /// Genome of one agent whose outputs are saturated at `tanh(b2)`: all weights zero.
    fn bias_only_genome(settings: &SimSettings, b2: [f64; 2]) -> Vec<f64> {
        let mut genome = vec![0.0; settings.genome_len()];
        let len = genome.len();
        genome[len - 2] = b2[0];
        genome[len - 1] = b2[1];
        genome
    }

    #[test]
    fn speeds_are_clamped_to_their_limits() {
        let settings = settings(1);
        let init = state(&[0.5], &[0.5], &[0.0], &[0.39]);
        let mut engine =
            engine_with(&settings, &bias_only_genome(&settings, [50.0, -50.0]), &init, SQUARE);
        engine.step();
        assert_eq!(engine.speed[0][0], 0.4); // 0.39 + 0.04 clamped to v_max
        assert_eq!(engine.angular_speed[0][0], -1.5);
        for _ in 0..4 {
            engine.step();
        }
        assert_eq!(engine.angular_speed[0][0], -6.0); // -1.5 per step, clamped at -omega_max
        let mut engine =
            engine_with(&settings, &bias_only_genome(&settings, [-50.0, 0.0]), &init, SQUARE);
        engine.step();
        assert_eq!(engine.speed[0][0], 0.39 - 0.04);
        for _ in 0..10 {
            engine.step();
        }
        assert_eq!(engine.speed[0][0], 0.0);
    }

    #[test]
    fn positions_are_clamped_into_the_arena() {
        // Full speed straight at the right wall from 1 cm away: one step travels 0.4/15 m.
        let settings = settings(1);
        let init = state(&[0.99], &[0.5], &[0.0], &[0.4]);
        let mut engine =
            engine_with(&settings, &bias_only_genome(&settings, [1.0, 0.0]), &init, SQUARE);
        engine.step();
        assert_eq!(engine.x[0][0], 1.0);
        assert_eq!(engine.y[0][0], 0.5);
    }

    #[test]
    fn motion_follows_the_update_rule() {
        // y = (tanh 0.5, tanh -0.3): v' = 0.1 + 0.04 y1, omega' = 5 + 1.5 y2 and
        // theta' = wrap(3 + omega' / 15), which crosses pi.
        let settings = settings(1);
        let mut init = state(&[0.4], &[0.6], &[3.0], &[0.1]);
        init.angular_speed = vec![5.0];
        let mut engine =
            engine_with(&settings, &bias_only_genome(&settings, [0.5, -0.3]), &init, SQUARE);
        engine.step();
        let v = 0.1 + 0.5_f64.tanh() * 0.04;
        let omega = 5.0 + (-0.3_f64).tanh() * 1.5;
        let theta = 3.0 + omega * (1.0 / 15.0) - 2.0 * PI;
        assert!((engine.speed[0][0] - v).abs() < 1e-15);
        assert!((engine.angular_speed[0][0] - omega).abs() < 1e-15);
        assert!((engine.heading[0][0] - theta).abs() < 1e-15);
        assert!((engine.x[0][0] - (0.4 + v / 15.0 * theta.cos())).abs() < 1e-15);
        assert!((engine.y[0][0] - (0.6 + v / 15.0 * theta.sin())).abs() < 1e-15);
    }

    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        let settings = paper_settings();
        let genome: Vec<f64> =
            (0..settings.genome_len()).map(|k| ((k * 53 % 97) as f64 / 48.0) - 1.0).collect();
        let mlp = Mlp::new(&genome, MlpLayout::new(20, 10)).unwrap();
        let run = |isa: InstructionSet| {
            let mut f32_engine = Engine::<f32, 16>::new(&settings, SQUARE, 15.0);
            let mut f64_engine = Engine::<f64, 16>::new(&settings, SQUARE, 15.0);
            for lane in 0..16 {
                let init = InitialState::random(&settings, SQUARE, lane as u64);
                f32_engine.load(lane, &mlp, &init);
                f64_engine.load(lane, &mlp, &init);
            }
            let mut trace = Vec::new();
            simulate_frames_with(isa, &mut f32_engine, 300, |e| {
                trace.extend(e.x[2].map(f64::from))
            });
            simulate_frames_with(isa, &mut f64_engine, 300, |e| trace.extend(e.y[4]));
            trace
        };
        let baseline = run(InstructionSet::Baseline);
        for isa in InstructionSet::available() {
            assert!(run(isa) == baseline, "{isa:?} differs from the baseline");
        }
    }

    #[test]
    fn lanes_do_not_interact() {
        // The same simulation in lane 3 of a 4-lane engine and alone in a 1-lane engine.
        let settings = paper_settings();
        let genome: Vec<f64> =
            (0..settings.genome_len()).map(|k| ((k * 37 % 101) as f64 / 50.0) - 1.0).collect();
        let other: Vec<f64> = genome.iter().map(|w| -w * 0.7).collect();
        let init = InitialState::random(&settings, SQUARE, 3);
        let other_init = InitialState::random(&settings, SQUARE, 4);
        let mut alone = Engine::<f32, 1>::new(&settings, SQUARE, 15.0);
        let mut block = Engine::<f32, 4>::new(&settings, SQUARE, 15.0);
        let mlp = Mlp::new(&genome, MlpLayout::new(20, 10)).unwrap();
        let other_mlp = Mlp::new(&other, MlpLayout::new(20, 10)).unwrap();
        alone.load(0, &mlp, &init);
        for lane in 0..3 {
            block.load(lane, &other_mlp, &other_init);
        }
        block.load(3, &mlp, &init);
        let mut expected = Vec::new();
        simulate_frames(&mut alone, 200, |e| expected.push(e.x[4][0]));
        let mut actual = Vec::new();
        simulate_frames(&mut block, 200, |e| actual.push(e.x[4][3]));
        assert_eq!(actual, expected);
        assert_eq!(expected.len(), 200);
    }
}
