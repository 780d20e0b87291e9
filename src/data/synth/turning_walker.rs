//! The persistent turning walker (docs/model.md section 9.3), the Control's model before
//! burst-and-coast became the default, kept bit for bit for reproducibility
//! (`synth.model.kind = "turning-walker"`).

use rand::Rng as _;
use rand_distr::StandardNormal;

use super::interactions::{mirror, wrap, Interactions, Poses, TrialShape};
use crate::data::trial::{Arena, Trial};
use crate::seed::Rng;

/// Parameters of the persistent turning walker (`[synth.model.turning-walker]`, defaults of
/// docs/model.md section 9.3). Also the `group_parameters` of its trials' `attributes.json`,
/// field for field.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TurningWalkerParams {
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

impl Default for TurningWalkerParams {
    /// The defaults of docs/model.md section 9.3.
    fn default() -> Self {
        TurningWalkerParams {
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

impl TurningWalkerParams {
    /// One group's parameters: the median speed and each of the four gammas multiplied by its
    /// own factor uniform in `[1 - v, 1 + v]`, drawn in that order.
    ///
    /// "mu scaled" is read as the median speed `exp(mu)` scaled (mu shifted by `ln(factor)`):
    /// scaling `mu = ln(0.07)` itself by 0.8 .. 1.2 would move the median speed to
    /// 0.04 .. 0.12 m/s, far more than the intended +-20 %.
    pub fn draw_group(&self, rng: &mut Rng) -> TurningWalkerParams {
        let v = self.group_variation;
        let mut factor = || 1.0 + v * (2.0 * rng.gen::<f64>() - 1.0);
        TurningWalkerParams {
            median_speed: self.median_speed * factor(),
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

/// Simulates one trial of `agents` turning walkers of `group` for `frames` frames, drawing
/// from `rng` (after the group factors): x, y and heading of each agent, then at each step the
/// speed and heading noises of each agent in turn.
///
/// Frame 0 holds the initial positions (log-speed at mu) and frame k the positions after k
/// Euler-Maruyama steps of dt = 1 / fps, every agent moving from the state of all agents at the
/// step's start. The new log-speed sets the step's speed, as the new heading sets its direction.
pub(super) fn simulate(
    group: &TurningWalkerParams,
    shape: TrialShape,
    rng: &mut Rng,
    trial: &mut Trial,
) {
    let TrialShape { agents, frames, arena, fps, margin } = shape;
    let mut state = State {
        poses: Poses::uniform(agents, arena, margin, rng),
        log_speed: vec![group.median_speed.ln(); agents],
    };
    if frames == 0 {
        return;
    }
    trial.push_frame(&state.poses.x, &state.poses.y);
    let model = TurningWalker::new(group, arena, 1.0 / fps);
    for _ in 1..frames {
        state = model.step(&state, rng);
        trial.push_frame(&state.poses.x, &state.poses.y);
    }
}

/// Poses and log-speeds of all agents.
#[derive(Debug, Clone)]
struct State {
    poses: Poses,
    log_speed: Vec<f64>,
}

/// One group's model, ready to step.
struct TurningWalker {
    terms: Interactions,
    arena: Arena,
    dt: f64,
    tau: f64,
    mu: f64,
    speed_noise: f64,
    heading_noise: f64,
}

impl TurningWalker {
    fn new(group: &TurningWalkerParams, arena: Arena, dt: f64) -> Self {
        TurningWalker {
            terms: group.interactions(),
            arena,
            dt,
            tau: group.tau,
            mu: group.median_speed.ln(),
            speed_noise: group.sigma_log_speed * (2.0 * dt / group.tau).sqrt(),
            heading_noise: group.sigma_heading * dt.sqrt(),
        }
    }

    fn step(&self, state: &State, rng: &mut Rng) -> State {
        let p = &state.poses;
        let mut next = state.clone();
        for i in 0..p.x.len() {
            let speed_xi: f64 = rng.sample(StandardNormal);
            let heading_xi: f64 = rng.sample(StandardNormal);
            let l = state.log_speed[i];
            let log_speed = l + (self.mu - l) * self.dt / self.tau + self.speed_noise * speed_xi;
            let turning = self.terms.wall_turning(self.arena, p.x[i], p.y[i], p.heading[i])
                + self.terms.social_turning(p, i);
            let heading = wrap(p.heading[i] + turning * self.dt + self.heading_noise * heading_xi);
            let step = log_speed.exp() * self.dt;
            let (x, y, heading) = mirror(
                self.arena,
                p.x[i] + step * heading.cos(),
                p.y[i] + step * heading.sin(),
                heading,
            );
            next.poses.x[i] = x;
            next.poses.y[i] = y;
            next.poses.heading[i] = heading;
            next.log_speed[i] = log_speed;
        }
        next
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seed::rng_for;
    use std::f64::consts::PI;

    const ARENA: Arena = Arena { width: 1.0, height: 1.0 };

    #[test]
    fn step_through_a_wall_is_mirrored_with_heading_reflected() {
        // Without noise or turning, a fish 1 mm from the right wall heading right at 0.07 m/s
        // would step to x = 0.999 + 0.07 / 15 > 1: mirrored to 2 - that, heading pi.
        let group = TurningWalkerParams {
            sigma_log_speed: 0.0,
            sigma_heading: 0.0,
            gamma_wall: 0.0,
            ..TurningWalkerParams::default()
        };
        let model = TurningWalker::new(&group, ARENA, 1.0 / 15.0);
        let mut rng = rng_for("test", &[]);
        let state = State {
            poses: Poses { x: vec![0.999], y: vec![0.5], heading: vec![0.0] },
            log_speed: vec![0.07f64.ln()],
        };
        let next = model.step(&state, &mut rng);
        assert!((next.poses.x[0] - (2.0 - (0.999 + 0.07 / 15.0))).abs() < 1e-12);
        assert_eq!(next.poses.heading[0], PI);
        assert_eq!(next.poses.y[0], 0.5);
    }

    #[test]
    fn group_factors_stay_within_the_variation() {
        let model = TurningWalkerParams::default();
        for seed in 0..20 {
            let g = model.draw_group(&mut rng_for("test", &[seed]));
            for (value, base) in [(g.median_speed, 0.07), (g.gamma_wall, 4.0), (g.gamma_ali, 2.0)] {
                assert!((0.8 * base..=1.2 * base).contains(&value), "{value} vs {base}");
            }
            assert_eq!(g.d_sat, 0.2);
        }
    }
}
