//! The reference fish model that generates the embedded default Control (docs/model.md section 9):
//! a persistent turning walker with wall, attraction, repulsion and alignment terms, and the
//! writer that stores its trials in a tracker's raw format so that they go through the clean
//! stage like real data.

use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use rand::Rng as _;
use rand_distr::StandardNormal;
use rayon::prelude::*;

use crate::data::trial::{Arena, Trial};
use crate::seed::{rng_for, Rng};
use crate::{Error, Result};

/// Parameters of the persistent turning walker (defaults of docs/model.md section 9).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FishModelParams {
    /// Median speed exp(mu) (m/s).
    pub median_speed: f64,
    /// Standard deviation of the log-speed, sigma_l.
    pub sigma_log_speed: f64,
    /// Relaxation time of the log-speed, tau (s).
    pub tau: f64,
    /// Wall turning strength gamma_w (rad/s).
    pub gamma_wall: f64,
    /// Wall interaction length l_w (m).
    pub wall_length: f64,
    /// Attraction strength gamma_a (rad/s).
    pub gamma_att: f64,
    /// Attraction saturation distance d_sat (m).
    pub d_sat: f64,
    /// Attraction range r_att (m).
    pub r_att: f64,
    /// Repulsion strength gamma_r (rad/s).
    pub gamma_rep: f64,
    /// Repulsion distance d_rep (m).
    pub d_rep: f64,
    /// Alignment strength gamma_al (rad/s).
    pub gamma_ali: f64,
    /// Alignment range r_ali (m).
    pub r_ali: f64,
    /// Heading noise sigma_theta (rad/sqrt(s)).
    pub sigma_heading: f64,
    /// Half field of view for attraction (degrees).
    pub field_of_view_deg: f64,
    /// Each trial scales every gamma and mu by a factor uniform in [1 - v, 1 + v].
    pub group_variation: f64,
}

/// Validated settings of the synth stage (pipeline.toml `[synth]`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SynthSettings {
    /// Number of trials; trial k (0-based) is generated from `seed` and k.
    pub trials: usize,
    /// Agents per trial.
    pub agents: usize,
    /// Frames per trial.
    pub frames: usize,
    /// Seed of the synthetic Control: trial k draws from `rng_for("synth", [seed, k])`.
    pub seed: u64,
    /// Fraction of detections dropped in the written raw file.
    pub drop_fraction: f64,
    /// Standard deviation of the position noise added to the written raw file (m).
    pub noise_sd: f64,
    /// Scale of the written raw file (px per metre).
    pub px_per_m: f64,
    /// The model's parameters.
    pub model: FishModelParams,
}

impl Default for FishModelParams {
    /// The defaults of docs/model.md section 9.
    fn default() -> Self {
        FishModelParams {
            median_speed: 0.07,
            sigma_log_speed: 0.5,
            tau: 1.0,
            gamma_wall: 4.0,
            wall_length: 0.1,
            gamma_att: 2.0,
            d_sat: 0.2,
            r_att: 0.3,
            gamma_rep: 4.0,
            d_rep: 0.03,
            gamma_ali: 2.0,
            r_ali: 0.2,
            sigma_heading: 1.0,
            field_of_view_deg: 135.0,
            group_variation: 0.2,
        }
    }
}

impl Default for SynthSettings {
    /// The defaults of docs/model.md section 9 (10 trials of 5 agents, 27 000 frames, 0.5 % dropped
    /// detections, 2 mm noise) and pipeline.toml's 500 px/m.
    fn default() -> Self {
        SynthSettings {
            trials: 10,
            agents: 5,
            frames: 27_000,
            seed: 0,
            drop_fraction: 0.005,
            noise_sd: 0.002,
            px_per_m: 500.0,
            model: FishModelParams::default(),
        }
    }
}

/// Name of trial `trial_index` of the synthetic Control, also the folder of its raw files.
pub fn trial_name(trial_index: usize) -> String {
    format!("trial-{trial_index:02}")
}

/// The group parameters of trial `trial_index`: `settings.model` with the median speed and each
/// of the four gammas multiplied by its own factor uniform in `[1 - v, 1 + v]`.
///
/// "mu scaled" is read as the median speed `exp(mu)` scaled (mu shifted by `ln(factor)`):
/// scaling `mu = ln(0.07)` itself by 0.8 .. 1.2 would move the median speed to 0.04 .. 0.12 m/s,
/// far more than the intended +-20 %. The factors are the first five draws of the trial's
/// generator, in the order median speed, gamma_w, gamma_a, gamma_r, gamma_al.
pub fn group_parameters(settings: &SynthSettings, trial_index: usize) -> FishModelParams {
    draw_group_parameters(&settings.model, &mut trial_rng(settings, trial_index))
}

fn trial_rng(settings: &SynthSettings, trial_index: usize) -> Rng {
    rng_for("synth", &[settings.seed, trial_index as u64])
}

fn draw_group_parameters(model: &FishModelParams, rng: &mut Rng) -> FishModelParams {
    let v = model.group_variation;
    let mut factor = || 1.0 + v * (2.0 * rng.gen::<f64>() - 1.0);
    FishModelParams {
        median_speed: model.median_speed * factor(),
        gamma_wall: model.gamma_wall * factor(),
        gamma_att: model.gamma_att * factor(),
        gamma_rep: model.gamma_rep * factor(),
        gamma_ali: model.gamma_ali * factor(),
        ..model.clone()
    }
}

/// Simulates trial `trial_index` of the reference fish model (docs/model.md section 9): `settings.agents`
/// persistent turning walkers for `settings.frames` frames at `fps` in `arena`.
///
/// Frame 0 holds the initial positions (uniform in the arena less a 0.05 m margin, with uniform
/// headings and log-speed at mu) and frame k the positions after k Euler-Maruyama steps of
/// dt = 1 / fps, every agent moving from the state of all agents at the step's start. The new
/// log-speed sets the step's speed, as the new heading sets its direction. Everything is drawn
/// from `rng_for("synth", [settings.seed, trial_index])`: the group factors
/// ([`group_parameters`]), then x, y and heading of each agent, then at each step the speed and
/// heading noises of each agent.
pub fn simulate_fish(
    settings: &SynthSettings,
    arena: Arena,
    fps: f64,
    trial_index: usize,
) -> Trial {
    let mut rng = trial_rng(settings, trial_index);
    let group = draw_group_parameters(&settings.model, &mut rng);
    let n = settings.agents;
    let mut state = FishState::uniform(n, arena, group.median_speed.ln(), &mut rng);
    let mut trial = Trial::new(trial_name(trial_index), fps, arena, n);
    trial.x.reserve(settings.frames * n);
    trial.y.reserve(settings.frames * n);
    if settings.frames == 0 {
        return trial;
    }
    trial.push_frame(&state.x, &state.y);
    let model = TurningWalker::new(&group, arena, 1.0 / fps);
    for _ in 1..settings.frames {
        state = model.step(&state, &mut rng);
        trial.push_frame(&state.x, &state.y);
    }
    trial
}

/// Margin between the arena's walls and the initial positions (m), as for simulated agents
/// (docs/model.md section 5).
const INITIAL_MARGIN: f64 = 0.05;

/// Positions, headings and log-speeds of all agents.
#[derive(Debug, Clone)]
struct FishState {
    x: Vec<f64>,
    y: Vec<f64>,
    heading: Vec<f64>,
    log_speed: Vec<f64>,
}

impl FishState {
    fn uniform(n: usize, arena: Arena, log_speed: f64, rng: &mut Rng) -> FishState {
        let mut state = FishState {
            x: Vec::with_capacity(n),
            y: Vec::with_capacity(n),
            heading: Vec::with_capacity(n),
            log_speed: vec![log_speed; n],
        };
        for _ in 0..n {
            state.x.push(INITIAL_MARGIN + (arena.width - 2.0 * INITIAL_MARGIN) * rng.gen::<f64>());
            state.y.push(INITIAL_MARGIN + (arena.height - 2.0 * INITIAL_MARGIN) * rng.gen::<f64>());
            // PI - [0, 2 PI) lies in (-PI, PI], the range of wrap.
            state.heading.push(PI - 2.0 * PI * rng.gen::<f64>());
        }
        state
    }
}

/// One trial's model, ready to step.
struct TurningWalker {
    group: FishModelParams,
    arena: Arena,
    dt: f64,
    mu: f64,
    half_field_of_view: f64,
    speed_noise: f64,
    heading_noise: f64,
}

impl TurningWalker {
    fn new(group: &FishModelParams, arena: Arena, dt: f64) -> Self {
        TurningWalker {
            group: group.clone(),
            arena,
            dt,
            mu: group.median_speed.ln(),
            half_field_of_view: group.field_of_view_deg.to_radians(),
            speed_noise: group.sigma_log_speed * (2.0 * dt / group.tau).sqrt(),
            heading_noise: group.sigma_heading * dt.sqrt(),
        }
    }

    fn step(&self, state: &FishState, rng: &mut Rng) -> FishState {
        let g = &self.group;
        let n = state.x.len();
        let mut next = state.clone();
        for i in 0..n {
            let speed_xi: f64 = rng.sample(StandardNormal);
            let heading_xi: f64 = rng.sample(StandardNormal);
            let l = state.log_speed[i];
            let log_speed = l + (self.mu - l) * self.dt / g.tau + self.speed_noise * speed_xi;
            let turning = self.wall_turning(state, i) + self.social_turning(state, i);
            let mut heading =
                wrap(state.heading[i] + turning * self.dt + self.heading_noise * heading_xi);
            let step = log_speed.exp() * self.dt;
            let mut x = state.x[i] + step * heading.cos();
            let mut y = state.y[i] + step * heading.sin();
            // Mirror a step through a wall back inside and reflect the heading off that wall.
            let (w, h) = (self.arena.width, self.arena.height);
            if x < 0.0 || x > w {
                x = if x < 0.0 { -x } else { 2.0 * w - x };
                heading = wrap(PI - heading);
            }
            if y < 0.0 || y > h {
                y = if y < 0.0 { -y } else { 2.0 * h - y };
                heading = wrap(-heading);
            }
            // Only a step longer than the arena could still be outside after mirroring.
            next.x[i] = x.clamp(0.0, w);
            next.y[i] = y.clamp(0.0, h);
            next.heading[i] = heading;
            next.log_speed[i] = log_speed;
        }
        next
    }

    /// `T_wall = -gamma_w sign(psi_w) exp(-d_w / l_w) cos(psi_w)` for the nearest wall.
    fn wall_turning(&self, state: &FishState, i: usize) -> f64 {
        let (distance, direction) = nearest_wall(self.arena, state.x[i], state.y[i]);
        let psi = wrap(direction - state.heading[i]);
        // sign(0) = 0: heading straight at the wall, neither side is preferred (f64::signum
        // would say +1 and always turn right).
        let sign = if psi > 0.0 {
            1.0
        } else if psi < 0.0 {
            -1.0
        } else {
            0.0
        };
        -self.group.gamma_wall * sign * (-distance / self.group.wall_length).exp() * psi.cos()
    }

    /// `T_att + T_ali`: the mean attraction (or repulsion, closer than d_rep) over the neighbours
    /// within r_att and the field of view, plus the mean alignment over those within r_ali.
    fn social_turning(&self, state: &FishState, i: usize) -> f64 {
        let g = &self.group;
        let (xi, yi, theta) = (state.x[i], state.y[i], state.heading[i]);
        let (mut attraction, mut attracting) = (0.0, 0usize);
        let (mut alignment, mut aligning) = (0.0, 0usize);
        for j in (0..state.x.len()).filter(|&j| j != i) {
            let (dx, dy) = (state.x[j] - xi, state.y[j] - yi);
            let distance = dx.hypot(dy);
            let psi = wrap(dy.atan2(dx) - theta);
            if distance <= g.r_att && psi.abs() <= self.half_field_of_view {
                attracting += 1;
                attraction += if distance < g.d_rep {
                    -g.gamma_rep * psi.sin()
                } else {
                    g.gamma_att * psi.sin() * distance.min(g.d_sat) / g.d_sat
                };
            }
            if distance <= g.r_ali {
                aligning += 1;
                alignment += (state.heading[j] - theta).sin();
            }
        }
        let mut turning = 0.0;
        if attracting > 0 {
            turning += attraction / attracting as f64;
        }
        if aligning > 0 {
            turning += g.gamma_ali * alignment / aligning as f64;
        }
        turning
    }
}

/// Distance to the nearest wall and that wall's direction (docs/model.md section 5): pi (left),
/// 0 (right), -pi/2 (bottom) or pi/2 (top), the first in that order on a tie.
fn nearest_wall(arena: Arena, x: f64, y: f64) -> (f64, f64) {
    let walls = [(x, PI), (arena.width - x, 0.0), (y, -PI / 2.0), (arena.height - y, PI / 2.0)];
    walls
        .into_iter()
        .fold(walls[0], |nearest, wall| if wall.0 < nearest.0 { wall } else { nearest })
}

/// Maps an angle to (-pi, pi].
fn wrap(angle: f64) -> f64 {
    let turned = angle.rem_euclid(2.0 * PI);
    if turned > PI {
        turned - 2.0 * PI
    } else {
        turned
    }
}

/// Label of the generator in `attributes.json`.
const GENERATOR: &str = "shoal reference fish model (docs/model.md section 9)";

/// Writes `trial` (trial `trial_index` of the synthetic Control) as a tracker would, into `dir`
/// (created if missing): an idtracker.ai-style wide `trajectories.csv`
/// (`time,x1,y1,...,xN,yN`, time = frame / fps, positions in pixels at `settings.px_per_m`, no
/// flip, 3 decimals) and `attributes.json` (fps, scale, arena size in pixels, seed, marked
/// synthetic).
///
/// Each agent-frame is dropped (both coordinates `nan`) with probability
/// `settings.drop_fraction`; the others get independent Gaussian noise of `settings.noise_sd`
/// metres on each coordinate. Drops and noise come from their own stream,
/// `rng_for("synth-raw", [seed, trial_index])`, so they do not change the trajectories. Each file
/// is written to a temporary file in `dir` and renamed, so a reader never sees half a file.
pub fn write_raw(
    trial: &Trial,
    dir: &Path,
    settings: &SynthSettings,
    trial_index: usize,
) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let scale = settings.px_per_m;
    let mut rng = rng_for("synth-raw", &[settings.seed, trial_index as u64]);
    let mut table = String::with_capacity(trial.n_frames() * (8 + 20 * trial.n_agents));
    table.push_str("time");
    for agent in 1..=trial.n_agents {
        // Writing to a String cannot fail.
        let _ = write!(table, ",x{agent},y{agent}");
    }
    table.push('\n');
    for t in 0..trial.n_frames() {
        let _ = write!(table, "{:.3}", t as f64 / trial.fps);
        let (xs, ys) = trial.frame(t);
        for (&x, &y) in xs.iter().zip(ys) {
            // Every agent-frame draws the same three numbers, dropped or not, so one drop does
            // not shift the noise of all later detections.
            let dropped = rng.gen::<f64>() < settings.drop_fraction;
            let noise_x: f64 = rng.sample(StandardNormal);
            let noise_y: f64 = rng.sample(StandardNormal);
            if dropped {
                table.push_str(",nan,nan");
            } else {
                let px = (x + settings.noise_sd * noise_x) * scale;
                let py = (y + settings.noise_sd * noise_y) * scale;
                let _ = write!(table, ",{px:.3},{py:.3}");
            }
        }
        table.push('\n');
    }
    crate::atomic::write_atomic(&dir.join("trajectories.csv"), table.as_bytes())?;

    let attributes = serde_json::json!({
        "frames_per_second": trial.fps,
        "synthetic": true,
        "generator": GENERATOR,
        "seed": settings.seed,
        "trial_index": trial_index,
        "agents": trial.n_agents,
        "frames": trial.n_frames(),
        "px_per_m": scale,
        "width": trial.arena.width * scale,
        "height": trial.arena.height * scale,
        "group_parameters": group_parameters(settings, trial_index),
    });
    let json = serde_json::to_string_pretty(&attributes)
        .map_err(|e| Error::Other(format!("cannot serialise attributes.json: {e}")))?;
    crate::atomic::write_atomic(&dir.join("attributes.json"), json.as_bytes())
}

/// Simulates and writes every trial of the synthetic Control into `out_dir/trial-XX/` (trials in
/// parallel; each is deterministic from its own seeds, so the thread count does not matter) and
/// returns the folders in trial order.
pub fn generate_control(
    settings: &SynthSettings,
    arena: Arena,
    fps: f64,
    out_dir: &Path,
) -> Result<Vec<PathBuf>> {
    (0..settings.trials)
        .into_par_iter()
        .map(|trial_index| {
            let dir = out_dir.join(trial_name(trial_index));
            let trial = simulate_fish(settings, arena, fps, trial_index);
            write_raw(&trial, &dir, settings, trial_index)?;
            Ok(dir)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const ARENA: Arena = Arena { width: 1.0, height: 1.0 };

    fn small_settings(agents: usize, frames: usize) -> SynthSettings {
        SynthSettings { agents, frames, ..SynthSettings::default() }
    }

    fn state(points: &[(f64, f64, f64)]) -> FishState {
        FishState {
            x: points.iter().map(|p| p.0).collect(),
            y: points.iter().map(|p| p.1).collect(),
            heading: points.iter().map(|p| p.2).collect(),
            log_speed: vec![0.07f64.ln(); points.len()],
        }
    }

    fn walker() -> TurningWalker {
        TurningWalker::new(&FishModelParams::default(), ARENA, 1.0 / 15.0)
    }

    #[test]
    fn wrap_maps_into_half_open_interval() {
        assert_eq!(wrap(PI), PI);
        assert_eq!(wrap(-PI), PI);
        assert!((wrap(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-15);
        assert!((wrap(-5.0 * PI / 2.0) + PI / 2.0).abs() < 1e-15);
        assert_eq!(wrap(0.25), 0.25);
    }

    #[test]
    fn nearest_wall_prefers_left_right_bottom_top_on_ties() {
        assert_eq!(nearest_wall(ARENA, 0.5, 0.5), (0.5, PI));
        assert_eq!(nearest_wall(ARENA, 0.9, 0.5), (0.09999999999999998, 0.0));
        assert_eq!(nearest_wall(ARENA, 0.5, 0.2), (0.2, -PI / 2.0));
        assert_eq!(nearest_wall(ARENA, 0.5, 0.75), (0.25, PI / 2.0));
    }

    #[test]
    fn fish_heading_towards_a_wall_turns_away_from_it() {
        // At (0.1, 0.5), heading pi - 0.5 (up and to the left): the left wall is at
        // psi_w = +0.5, so T_wall = -4 * exp(-0.1 / 0.1) * cos(0.5) (a right turn).
        let t = walker().wall_turning(&state(&[(0.1, 0.5, PI - 0.5)]), 0);
        assert!((t - (-4.0 * (-1.0f64).exp() * 0.5f64.cos())).abs() < 1e-12, "{t}");
        // Heading away (psi_w = pi - 0.5 > pi / 2): turns back towards the wall, to the left.
        let t = walker().wall_turning(&state(&[(0.1, 0.5, 0.5)]), 0);
        assert!((t - (-4.0 * (-1.0f64).exp() * (PI - 0.5).cos())).abs() < 1e-12, "{t}");
        assert!(t > 0.0);
        // Straight at the wall: the term is symmetric, no turn.
        assert_eq!(walker().wall_turning(&state(&[(0.1, 0.5, PI)]), 0), 0.0);
    }

    #[test]
    fn neighbour_ahead_left_attracts_and_aligns_by_hand() {
        // Focal at (0.5, 0.5) heading 0; neighbour at distance 0.1 at 30 degrees, heading 0.5.
        let angle = PI / 6.0;
        let s = state(&[(0.5, 0.5, 0.0), (0.5 + 0.1 * angle.cos(), 0.5 + 0.1 * angle.sin(), 0.5)]);
        let expected = 2.0 * angle.sin() * 0.1 / 0.2 + 2.0 * 0.5f64.sin();
        let t = walker().social_turning(&s, 0);
        assert!((t - expected).abs() < 1e-12, "{t} vs {expected}");
    }

    #[test]
    fn close_neighbour_repels_and_one_behind_is_unseen() {
        // Neighbour 0.02 m away (< d_rep) at 90 degrees left, same heading: repulsion only.
        let s = state(&[(0.5, 0.5, 0.0), (0.5, 0.52, 0.0)]);
        assert!((walker().social_turning(&s, 0) - (-4.0)).abs() < 1e-12);
        // Neighbour 0.1 m straight behind (|psi| = 180 > 135 degrees), heading 1: alignment only.
        let s = state(&[(0.5, 0.5, 0.0), (0.4, 0.5, 1.0)]);
        assert!((walker().social_turning(&s, 0) - 2.0 * 1.0f64.sin()).abs() < 1e-12);
        // Beyond r_att = 0.3 m: nothing.
        let s = state(&[(0.2, 0.5, 0.0), (0.6, 0.5, 1.0)]);
        assert_eq!(walker().social_turning(&s, 0), 0.0);
    }

    #[test]
    fn step_through_a_wall_is_mirrored_with_heading_reflected() {
        // Without noise or turning, a fish 1 mm from the right wall heading right at 0.07 m/s
        // would step to x = 0.999 + 0.07 / 15 > 1: mirrored to 2 - that, heading pi.
        let group = FishModelParams {
            sigma_log_speed: 0.0,
            sigma_heading: 0.0,
            gamma_wall: 0.0,
            ..FishModelParams::default()
        };
        let model = TurningWalker::new(&group, ARENA, 1.0 / 15.0);
        let mut rng = rng_for("test", &[]);
        let next = model.step(&state(&[(0.999, 0.5, 0.0)]), &mut rng);
        assert!((next.x[0] - (2.0 - (0.999 + 0.07 / 15.0))).abs() < 1e-12, "{}", next.x[0]);
        assert_eq!(next.heading[0], PI);
        assert_eq!(next.y[0], 0.5);
    }

    #[test]
    fn no_group_variation_keeps_the_model_parameters() {
        let mut settings = small_settings(5, 10);
        settings.model.group_variation = 0.0;
        assert_eq!(group_parameters(&settings, 3), settings.model);
    }

    #[test]
    fn group_factors_stay_within_the_variation() {
        let settings = small_settings(5, 10);
        for trial in 0..20 {
            let g = group_parameters(&settings, trial);
            for (value, base) in [(g.median_speed, 0.07), (g.gamma_wall, 4.0), (g.gamma_ali, 2.0)] {
                assert!((0.8 * base..=1.2 * base).contains(&value), "{value} vs {base}");
            }
            assert_eq!(g.d_sat, 0.2);
        }
        assert_ne!(group_parameters(&settings, 0), group_parameters(&settings, 1));
    }

    #[test]
    fn simulation_is_reproducible_and_stays_inside_the_arena() {
        let settings = small_settings(5, 400);
        let a = simulate_fish(&settings, ARENA, 15.0, 2);
        assert_eq!(a, simulate_fish(&settings, ARENA, 15.0, 2));
        assert_ne!(a.x, simulate_fish(&settings, ARENA, 15.0, 3).x);
        assert_eq!((a.n_frames(), a.n_agents, a.name.as_str()), (400, 5, "trial-02"));
        assert!(!a.has_gaps());
        assert!(a.x.iter().zip(&a.y).all(|(&x, &y)| ARENA.contains(x, y)));
        let (xs, ys) = a.frame(0);
        assert!(xs.iter().chain(ys).all(|&v| (0.05..=0.95).contains(&v)));
    }

    #[test]
    fn zero_frames_give_an_empty_trial() {
        let trial = simulate_fish(&small_settings(5, 0), ARENA, 15.0, 0);
        assert_eq!(trial.n_frames(), 0);
    }

    fn sample_trial() -> Trial {
        let mut trial = Trial::new("trial-00", 10.0, ARENA, 2);
        trial.push_frame(&[0.1, 0.25], &[0.5, 0.75]);
        trial.push_frame(&[0.2, 0.125], &[0.625, 1.0]);
        trial
    }

    #[test]
    fn raw_file_without_noise_is_the_trial_in_pixels() {
        let dir = tempfile::tempdir().unwrap();
        let settings =
            SynthSettings { drop_fraction: 0.0, noise_sd: 0.0, ..SynthSettings::default() };
        write_raw(&sample_trial(), dir.path(), &settings, 0).unwrap();
        let csv = std::fs::read_to_string(dir.path().join("trajectories.csv")).unwrap();
        assert_eq!(
            csv,
            "time,x1,y1,x2,y2\n0.000,50.000,250.000,125.000,375.000\n\
             0.100,100.000,312.500,62.500,500.000\n"
        );
        let text = std::fs::read_to_string(dir.path().join("attributes.json")).unwrap();
        let json: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(json["frames_per_second"], 10.0);
        assert_eq!(json["synthetic"], true);
        assert_eq!(json["agents"], 2);
        assert_eq!((json["width"].as_f64(), json["height"].as_f64()), (Some(500.0), Some(500.0)));
        assert_eq!(json["px_per_m"], 500.0);
        assert_eq!(json["seed"], 0);
        assert!(json["generator"].as_str().unwrap().contains("docs/model.md section 9"));
        // Nothing but the two files (the temporary files were renamed).
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    }

    #[test]
    fn dropped_detections_are_nan_and_noise_is_reproducible() {
        let dir = tempfile::tempdir().unwrap();
        let all_dropped = SynthSettings { drop_fraction: 1.0, ..SynthSettings::default() };
        write_raw(&sample_trial(), dir.path(), &all_dropped, 0).unwrap();
        let csv = std::fs::read_to_string(dir.path().join("trajectories.csv")).unwrap();
        assert!(csv.ends_with("0.100,nan,nan,nan,nan\n"), "{csv}");

        let noisy = SynthSettings { drop_fraction: 0.0, ..SynthSettings::default() };
        let read = |index| {
            write_raw(&sample_trial(), dir.path(), &noisy, index).unwrap();
            std::fs::read_to_string(dir.path().join("trajectories.csv")).unwrap()
        };
        let (first, again, other) = (read(0), read(0), read(1));
        assert_eq!(first, again);
        assert_ne!(first, other);
        // 2 mm of noise is 1 px at 500 px/m: the first x (50 px) moves, but by a few px at most.
        let x1: f64 = first.lines().nth(1).unwrap().split(',').nth(1).unwrap().parse().unwrap();
        assert!(x1 != 50.0 && (x1 - 50.0).abs() < 6.0, "{x1}");
    }

    #[test]
    fn control_is_written_one_folder_per_trial() {
        let dir = tempfile::tempdir().unwrap();
        let settings = SynthSettings { trials: 2, frames: 20, ..SynthSettings::default() };
        let folders = generate_control(&settings, ARENA, 15.0, dir.path()).unwrap();
        assert_eq!(folders, [dir.path().join("trial-00"), dir.path().join("trial-01")]);
        let csv = std::fs::read_to_string(folders[1].join("trajectories.csv")).unwrap();
        assert_eq!(csv.lines().count(), 21);
    }
}
