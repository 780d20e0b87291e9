//! The initial state of a simulated trial (docs/model.md section 5, "Initial state and recording").

use rand::{Rng as _, SeedableRng};

use crate::data::trial::Arena;
use crate::error::{DataError, Error, Result};
use crate::seed::Rng;
use crate::sim::SimSettings;

/// Where a validation message says the bad value came from.
const SOURCE: &str = "initial state";

/// State of every agent before the first step, one value per agent in each vector.
#[derive(Debug, Clone, PartialEq)]
pub struct InitialState {
    /// x positions (m).
    pub x: Vec<f64>,
    /// y positions (m).
    pub y: Vec<f64>,
    /// Headings theta (rad); any finite angle, wrapped into (-pi, pi] by the engine.
    pub heading: Vec<f64>,
    /// Linear speeds v in [0, v_max] (m/s).
    pub speed: Vec<f64>,
    /// Angular speeds omega in [-omega_max, omega_max] (rad/s).
    pub angular_speed: Vec<f64>,
}

impl InitialState {
    /// The random initial state of docs/model.md: positions uniform in `[m, W - m] x [m, H - m]`,
    /// headings uniform in (-pi, pi], `v = omega = 0`, drawn from `Rng::seed_from_u64(seed)`.
    ///
    /// Draw order (part of the reproducibility contract): for each agent in index order, x, then
    /// y, then the heading, each from one `f64` uniform in [0, 1); the heading is `pi - 2 pi u`,
    /// which lies in (-pi, pi].
    pub fn random(settings: &SimSettings, arena: Arena, seed: u64) -> InitialState {
        let n = settings.agents;
        let m = settings.margin;
        let mut rng = Rng::seed_from_u64(seed);
        let mut state = InitialState {
            x: Vec::with_capacity(n),
            y: Vec::with_capacity(n),
            heading: Vec::with_capacity(n),
            speed: vec![0.0; n],
            angular_speed: vec![0.0; n],
        };
        for _ in 0..n {
            let u: f64 = rng.gen();
            state.x.push(m + (arena.width - 2.0 * m) * u);
            let u: f64 = rng.gen();
            state.y.push(m + (arena.height - 2.0 * m) * u);
            let u: f64 = rng.gen();
            state.heading.push(std::f64::consts::PI - std::f64::consts::TAU * u);
        }
        state
    }

    /// Number of agents (length of `x`).
    pub fn agents(&self) -> usize {
        self.x.len()
    }

    /// Checks that every vector has one value per agent of `settings`, that every value is
    /// finite, positions lie in the closed arena, speeds in [0, v_max] and angular speeds in
    /// [-omega_max, omega_max].
    pub fn validate(&self, settings: &SimSettings, arena: Arena) -> Result<()> {
        let n = settings.agents;
        let columns = [
            ("x", &self.x),
            ("y", &self.y),
            ("heading", &self.heading),
            ("speed", &self.speed),
            ("angular_speed", &self.angular_speed),
        ];
        for (name, values) in columns {
            if values.len() != n {
                return Err(invalid(
                    name,
                    format!("has {} values, expected one per agent ({n})", values.len()),
                ));
            }
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                return Err(invalid(
                    &format!("agent {i}"),
                    format!("{name} = {} is not a finite number", values[i]),
                ));
            }
        }
        for i in 0..n {
            let (x, y) = (self.x[i], self.y[i]);
            if !arena.contains(x, y) {
                return Err(invalid(
                    &format!("agent {i}"),
                    format!(
                        "position ({x}, {y}) lies outside the arena [0, {}] x [0, {}]",
                        arena.width, arena.height
                    ),
                ));
            }
            let v = self.speed[i];
            if !(0.0..=settings.v_max).contains(&v) {
                return Err(invalid(
                    &format!("agent {i}"),
                    format!("speed {v} is outside [0, v_max = {}]", settings.v_max),
                ));
            }
            let omega = self.angular_speed[i];
            if omega.abs() > settings.omega_max {
                return Err(invalid(
                    &format!("agent {i}"),
                    format!(
                        "angular speed {omega} is outside [-omega_max, omega_max] with \
                         omega_max = {}",
                        settings.omega_max
                    ),
                ));
            }
        }
        Ok(())
    }
}

fn invalid(place: &str, message: String) -> Error {
    Error::Data(DataError::at(SOURCE, place, message))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::tests::paper_settings;

    const ARENA: Arena = Arena { width: 1.0, height: 0.5 };

    #[test]
    fn random_state_respects_margin_and_heading_range() {
        let settings = paper_settings();
        for seed in 0..200 {
            let s = InitialState::random(&settings, ARENA, seed);
            s.validate(&settings, ARENA).unwrap();
            for i in 0..settings.agents {
                assert!((0.05..=0.95).contains(&s.x[i]), "x = {}", s.x[i]);
                assert!((0.05..=0.45).contains(&s.y[i]), "y = {}", s.y[i]);
                let h = s.heading[i];
                assert!(h > -std::f64::consts::PI && h <= std::f64::consts::PI);
                assert_eq!((s.speed[i], s.angular_speed[i]), (0.0, 0.0));
            }
        }
    }

    #[test]
    fn random_state_is_reproducible_and_seed_dependent() {
        let settings = paper_settings();
        let a = InitialState::random(&settings, ARENA, 7);
        assert_eq!(a, InitialState::random(&settings, ARENA, 7));
        assert_ne!(a, InitialState::random(&settings, ARENA, 8));
    }

    #[test]
    fn validate_names_the_wrong_length() {
        let settings = paper_settings();
        let mut s = InitialState::random(&settings, ARENA, 1);
        s.speed.pop();
        let message = s.validate(&settings, ARENA).unwrap_err().to_string();
        assert!(message.contains("speed: has 4 values, expected one per agent (5)"), "{message}");
    }

    #[test]
    fn validate_rejects_positions_outside_the_arena() {
        let settings = paper_settings();
        let mut s = InitialState::random(&settings, ARENA, 1);
        s.y[3] = 0.6;
        let message = s.validate(&settings, ARENA).unwrap_err().to_string();
        assert!(message.contains("agent 3") && message.contains("outside the arena"), "{message}");
    }

    #[test]
    fn validate_rejects_non_finite_and_out_of_range_values() {
        let settings = paper_settings();
        let base = InitialState::random(&settings, ARENA, 1);
        let mut s = base.clone();
        s.heading[2] = f64::NAN;
        assert!(s.validate(&settings, ARENA).unwrap_err().to_string().contains("heading = NaN"));
        let mut s = base.clone();
        s.speed[0] = 0.5;
        assert!(s.validate(&settings, ARENA).unwrap_err().to_string().contains("v_max"));
        let mut s = base;
        s.angular_speed[4] = -6.5;
        assert!(s.validate(&settings, ARENA).unwrap_err().to_string().contains("omega_max"));
    }
}
