//! Burst-and-coast swimming with a refuge corner (docs/model.md section 9.2), the default model
//! of the synthetic Control (`synth.model.kind = "burst-and-coast"`).
//!
//! Each agent keeps a speed and a time to its next kick. At a kick it draws the interval to the
//! next one, turns by the social terms integrated over that interval plus noise, and takes a new
//! speed; between kicks it coasts, its speed decaying with time constant tau_c while the wall
//! steers it continuously. In the refuge (a disc around one corner) kicks are rarer and weaker,
//! so the fish linger there.

use std::f64::consts::PI;

use rand::Rng as _;
use rand_distr::StandardNormal;

use super::interactions::{mirror, wrap, Interactions, Poses, TrialShape};
use crate::data::trial::{Arena, Trial};
use crate::seed::Rng;

/// Parameters of burst-and-coast swimming (`[synth.model.burst-and-coast]`, defaults of
/// docs/model.md section 9.2). Also the `group_parameters` of its trials' `attributes.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BurstAndCoastParams {
    /// Median interval between kicks, kick_s (s).
    pub kick_s: f64,
    /// Standard deviation of the log-interval, kick_sd.
    pub kick_sd: f64,
    /// Median speed at a kick, v_kick (m/s).
    pub v_kick: f64,
    /// Standard deviation of the log-speed at a kick, v_sd.
    pub v_sd: f64,
    /// Time constant of the speed's decay while coasting, tau_c (s).
    pub tau_c: f64,
    /// Heading noise while coasting, sigma_coast (rad/sqrt(s)).
    pub sigma_coast: f64,
    /// Heading noise of a kick, sigma_theta (rad/sqrt(s) of the interval).
    pub sigma_heading: f64,
    /// The refuge's centre R, a corner of the arena by default (m).
    pub refuge: [f64; 2],
    /// Radius of the refuge, r_refuge (m).
    pub r_refuge: f64,
    /// Factor of the kick interval in the refuge, refuge_wait.
    pub refuge_wait: f64,
    /// Factor of the kick speed in the refuge, refuge_speed.
    pub refuge_speed: f64,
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
    /// Half field of view for attraction (degrees).
    pub field_of_view_deg: f64,
    /// Each trial scales kick_s, v_kick and every gamma by a factor uniform in [1 - v, 1 + v].
    pub group_variation: f64,
}

impl Default for BurstAndCoastParams {
    /// The defaults of docs/model.md section 9.2.
    fn default() -> Self {
        BurstAndCoastParams {
            kick_s: 0.4,
            kick_sd: 0.4,
            v_kick: 0.2,
            v_sd: 0.35,
            tau_c: 0.35,
            sigma_coast: 0.15,
            sigma_heading: 1.0,
            refuge: [0.0, 0.0],
            r_refuge: 0.25,
            refuge_wait: 3.0,
            refuge_speed: 0.4,
            gamma_wall: 4.0,
            wall_length: 0.1,
            gamma_att: 4.0,
            d_sat: 0.2,
            r_att: 0.4,
            gamma_rep: 4.0,
            d_rep: 0.03,
            gamma_ali: 3.0,
            r_ali: 0.2,
            field_of_view_deg: 135.0,
            group_variation: 0.2,
        }
    }
}

impl BurstAndCoastParams {
    /// One group's parameters: each parameter marked (g) in section 9.2 multiplied by its own
    /// factor uniform in `[1 - v, 1 + v]`, drawn in the order kick_s, v_kick, gamma_w, gamma_a,
    /// gamma_r, gamma_al.
    pub fn draw_group(&self, rng: &mut Rng) -> BurstAndCoastParams {
        let v = self.group_variation;
        let mut factor = || 1.0 + v * (2.0 * rng.gen::<f64>() - 1.0);
        BurstAndCoastParams {
            kick_s: self.kick_s * factor(),
            v_kick: self.v_kick * factor(),
            gamma_wall: self.gamma_wall * factor(),
            gamma_att: self.gamma_att * factor(),
            gamma_rep: self.gamma_rep * factor(),
            gamma_ali: self.gamma_ali * factor(),
            ..self.clone()
        }
    }

    fn interactions(&self) -> Interactions {
        Interactions {
            gamma_wall: self.gamma_wall,
            wall_length: self.wall_length,
            gamma_att: self.gamma_att,
            d_sat: self.d_sat,
            r_att: self.r_att,
            gamma_rep: self.gamma_rep,
            d_rep: self.d_rep,
            gamma_ali: self.gamma_ali,
            r_ali: self.r_ali,
            half_field_of_view: self.field_of_view_deg.to_radians(),
        }
    }
}

/// Simulates one trial of `agents` burst-and-coast swimmers of `group` for `frames` frames,
/// drawing from `rng` (after the group factors).
///
/// Initial state: for each agent in turn x, y and heading (uniform, as in section 5), then for
/// each agent its time to the first kick, uniform in `[0, kick_s)`; every speed starts at v_kick.
/// Frame 0 holds the initial positions, frame k those after k steps of dt = 1 / fps.
///
/// Every step draws 4 N standard normals, whoever kicks: N for the intervals, N for the kick
/// headings, N for the kick speeds (agent order each time), then N for the coast. Section 9.2
/// says this of a "kicking step"; drawing them at every step, kick or no kick, is what keeps the
/// stream from depending on who kicks, which is the rule's stated purpose.
pub(super) fn simulate(
    group: &BurstAndCoastParams,
    shape: TrialShape,
    rng: &mut Rng,
    trial: &mut Trial,
) {
    let TrialShape { agents, frames, arena, fps, margin } = shape;
    let poses = Poses::uniform(agents, arena, margin, rng);
    let to_kick = (0..agents).map(|_| group.kick_s * rng.gen::<f64>()).collect();
    let mut state = State { poses, speed: vec![group.v_kick; agents], to_kick };
    if frames == 0 {
        return;
    }
    trial.push_frame(&state.poses.x, &state.poses.y);
    let mut model = BurstAndCoast::new(group, agents, arena, 1.0 / fps);
    for _ in 1..frames {
        model.step(&mut state, rng);
        trial.push_frame(&state.poses.x, &state.poses.y);
    }
}

/// Poses, speeds and times to the next kick of all agents.
#[derive(Debug, Clone, PartialEq)]
struct State {
    poses: Poses,
    speed: Vec<f64>,
    to_kick: Vec<f64>,
}

/// One group's model, ready to step, with its scratch buffers (no allocation per step).
struct BurstAndCoast {
    group: BurstAndCoastParams,
    terms: Interactions,
    arena: Arena,
    dt: f64,
    /// `exp(-dt / tau_c)`, the speed kept after one step of coasting.
    decay: f64,
    /// `sigma_coast * sqrt(dt)`.
    coast_noise: f64,
    /// The step's normals, 4 N: intervals, kick headings, kick speeds, coast.
    xi: Vec<f64>,
    /// Heading of each agent after its kick (or unchanged), before coasting.
    kicked: Vec<f64>,
}

impl BurstAndCoast {
    fn new(group: &BurstAndCoastParams, agents: usize, arena: Arena, dt: f64) -> Self {
        BurstAndCoast {
            group: group.clone(),
            terms: group.interactions(),
            arena,
            dt,
            decay: (-dt / group.tau_c).exp(),
            coast_noise: group.sigma_coast * dt.sqrt(),
            xi: vec![0.0; 4 * agents],
            kicked: vec![0.0; agents],
        }
    }

    fn in_refuge(&self, x: f64, y: f64) -> bool {
        let [rx, ry] = self.group.refuge;
        (x - rx).hypot(y - ry) < self.group.r_refuge
    }

    /// One step of every agent: the kicks (from the state at the step's start, all agents at
    /// once), then the coast of every agent.
    fn step(&mut self, state: &mut State, rng: &mut Rng) {
        let g = &self.group;
        let n = state.speed.len();
        for xi in self.xi.iter_mut() {
            *xi = rng.sample(StandardNormal);
        }
        let (intervals, rest) = self.xi.split_at(n);
        let (headings, rest) = rest.split_at(n);
        let (speeds, coast) = rest.split_at(n);
        for i in 0..n {
            let p = &state.poses;
            self.kicked[i] = p.heading[i];
            state.to_kick[i] -= self.dt;
            if state.to_kick[i] > 0.0 {
                continue;
            }
            let (wait, speed) = if self.in_refuge(p.x[i], p.y[i]) {
                (g.refuge_wait, g.refuge_speed)
            } else {
                (1.0, 1.0)
            };
            let interval = g.kick_s * (g.kick_sd * intervals[i]).exp() * wait;
            let social = (self.terms.social_turning(p, i) * interval).clamp(-PI, PI);
            self.kicked[i] =
                wrap(p.heading[i] + social + g.sigma_heading * interval.sqrt() * headings[i]);
            state.speed[i] = g.v_kick * (g.v_sd * speeds[i]).exp() * speed;
            state.to_kick[i] = interval;
        }
        let p = &mut state.poses;
        for (i, &coast_xi) in coast.iter().enumerate() {
            // The wall steers from the position at the step's start and the heading after the
            // kick; every agent's position is still the start's until the loop moves it.
            let wall = self.terms.wall_turning(self.arena, p.x[i], p.y[i], self.kicked[i]);
            let heading = wrap(self.kicked[i] + wall * self.dt + self.coast_noise * coast_xi);
            let v = state.speed[i] * self.decay;
            state.speed[i] = v;
            let (x, y, heading) = mirror(
                self.arena,
                p.x[i] + v * self.dt * heading.cos(),
                p.y[i] + v * self.dt * heading.sin(),
                heading,
            );
            p.x[i] = x;
            p.y[i] = y;
            p.heading[i] = heading;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seed::rng_for;

    const ARENA: Arena = Arena { width: 1.0, height: 1.0 };
    const DT: f64 = 1.0 / 15.0;

    /// No noise, no social or wall term: kicks of exactly kick_s and v_kick (times the refuge's
    /// factors), straight lines in between.
    fn deterministic() -> BurstAndCoastParams {
        BurstAndCoastParams {
            kick_sd: 0.0,
            v_sd: 0.0,
            sigma_coast: 0.0,
            sigma_heading: 0.0,
            gamma_wall: 0.0,
            gamma_att: 0.0,
            gamma_rep: 0.0,
            gamma_ali: 0.0,
            ..BurstAndCoastParams::default()
        }
    }

    fn one_agent(x: f64, y: f64, to_kick: f64) -> State {
        State {
            poses: Poses { x: vec![x], y: vec![y], heading: vec![0.0] },
            speed: vec![0.05],
            to_kick: vec![to_kick],
        }
    }

    #[test]
    fn an_agent_coasts_with_decaying_speed_until_its_kick_is_due() {
        let group = deterministic();
        let mut model = BurstAndCoast::new(&group, 1, ARENA, DT);
        let mut rng = rng_for("test", &[]);
        // 0.1 s to the kick: the first step coasts (0.1 - dt > 0), the second kicks.
        let mut state = one_agent(0.5, 0.5, 0.1);
        model.step(&mut state, &mut rng);
        let decay = (-DT / 0.35f64).exp();
        assert!((state.speed[0] - 0.05 * decay).abs() < 1e-15);
        assert!((state.poses.x[0] - (0.5 + 0.05 * decay * DT)).abs() < 1e-15);
        assert!((state.to_kick[0] - (0.1 - DT)).abs() < 1e-15);
        let x = state.poses.x[0];
        model.step(&mut state, &mut rng);
        // The kick: interval kick_s, speed v_kick, then one step of coasting at that speed.
        assert_eq!(state.to_kick[0], 0.4);
        assert!((state.speed[0] - 0.2 * decay).abs() < 1e-15);
        assert!((state.poses.x[0] - (x + 0.2 * decay * DT)).abs() < 1e-15);
        assert_eq!((state.poses.y[0], state.poses.heading[0]), (0.5, 0.0));
    }

    #[test]
    fn kicks_in_the_refuge_are_rarer_and_weaker() {
        let group = deterministic();
        let mut model = BurstAndCoast::new(&group, 1, ARENA, DT);
        let mut rng = rng_for("test", &[]);
        // 0.2 m from the corner (0, 0): inside r_refuge = 0.25.
        let mut state = one_agent(0.2 / 2f64.sqrt(), 0.2 / 2f64.sqrt(), 0.0);
        model.step(&mut state, &mut rng);
        assert!((state.to_kick[0] - 0.4 * 3.0).abs() < 1e-15);
        assert!((state.speed[0] - 0.2 * 0.4 * (-DT / 0.35f64).exp()).abs() < 1e-15);
        // 0.3 m from it: outside.
        let mut state = one_agent(0.3, 0.0 + 1e-9, 0.0);
        model.step(&mut state, &mut rng);
        assert_eq!(state.to_kick[0], 0.4);
    }

    #[test]
    fn the_social_turn_of_a_kick_is_integrated_over_the_interval_and_clamped() {
        // A neighbour 0.1 m ahead-left at 30 degrees: T_att = 4 sin(30) 0.1 / 0.2 = 1 rad/s, so a
        // kick of interval 0.4 s turns by 0.4 rad; with kick_s = 10 s it would be 10 rad,
        // clamped to pi.
        for (kick_s, turn) in [(0.4, 0.4), (10.0, PI)] {
            let group = BurstAndCoastParams { kick_s, gamma_att: 4.0, ..deterministic() };
            let mut model = BurstAndCoast::new(&group, 2, ARENA, DT);
            let angle = PI / 6.0;
            let mut state = State {
                poses: Poses {
                    x: vec![0.5, 0.5 + 0.1 * angle.cos()],
                    y: vec![0.5, 0.5 + 0.1 * angle.sin()],
                    heading: vec![0.0, 0.0],
                },
                speed: vec![0.0, 0.0],
                to_kick: vec![0.0, 5.0],
            };
            model.step(&mut state, &mut rng_for("test", &[]));
            assert!((state.poses.heading[0] - wrap(turn)).abs() < 1e-12, "{kick_s}");
            // The neighbour did not kick: it coasts on, unturned.
            assert_eq!(state.poses.heading[1], 0.0);
        }
    }

    #[test]
    fn the_random_stream_does_not_depend_on_who_kicks() {
        // Two groups that kick at different moments (their intervals differ) draw the same
        // numbers: after as many steps, their generators are in the same state.
        let run = |kick_s: f64| {
            let group = BurstAndCoastParams { kick_s, ..BurstAndCoastParams::default() };
            let mut rng = rng_for("test", &[7]);
            let mut trial = Trial::new("t", 15.0, ARENA, 5);
            let shape =
                TrialShape { agents: 5, frames: 300, arena: ARENA, fps: 15.0, margin: 0.05 };
            simulate(&group, shape, &mut rng, &mut trial);
            (rng.gen::<u64>(), trial)
        };
        let ((a, trial_a), (b, trial_b)) = (run(0.4), run(1.3));
        assert_eq!(a, b);
        assert_ne!(trial_a.x, trial_b.x);
    }

    #[test]
    fn group_factors_scale_the_marked_parameters_only() {
        let model = BurstAndCoastParams::default();
        for seed in 0..20 {
            let g = model.draw_group(&mut rng_for("test", &[seed]));
            for (value, base) in [
                (g.kick_s, 0.4),
                (g.v_kick, 0.2),
                (g.gamma_wall, 4.0),
                (g.gamma_att, 4.0),
                (g.gamma_rep, 4.0),
                (g.gamma_ali, 3.0),
            ] {
                assert!((0.8 * base..=1.2 * base).contains(&value), "{value} vs {base}");
            }
            assert_eq!((g.kick_sd, g.tau_c, g.r_refuge, g.refuge), (0.4, 0.35, 0.25, [0.0, 0.0]));
        }
    }
}
