//! The simulated agents (MODEL.md section 5): the MLP controller, the batched engine and the
//! evaluation of a genome against the Control reference (sections 2 to 4 and 7).
//!
//! - [`mlp`]: the controller and its genome layout;
//! - [`state`]: the initial state (random from a seed, or given);
//! - `engine`: many simulations advanced together, structure-of-arrays, in f32 or f64;
//! - `real`: the float types of the engine and their vectorisable tanh, atan2, sin and cos;
//! - [`evaluate`]: [`simulate`] (a recorded trajectory) and the [`Evaluator`] (scores of batches
//!   of genomes in parallel, without storing trajectories);
//! - [`bench`]: the throughput measurement behind `shoal bench`;
//! - [`single`]: one step of one group, agent by agent (the reference of `shoal export`);
//! - [`mixed`]: robots driven by a controller among replayed recorded fish (`shoal mixed`).

pub mod bench;
mod engine;
pub mod evaluate;
pub mod mixed;
pub mod mlp;
mod pooled;
mod real;
pub mod single;
pub mod state;

pub use bench::{bench, BenchReport};
pub use evaluate::{simulate, Evaluator};
pub use mlp::Mlp;
pub use state::InitialState;

use crate::data::trial::Arena;
use crate::error::{ConfigError, Error, Result};

/// Floating-point precision of the fast engine.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// Single precision (fast; within 1e-4 m of the f64 reference over 30 steps).
    F32,
    /// Double precision (within 1e-6 m of the reference over 30 steps).
    F64,
}

/// Validated settings of the simulator (pipeline.toml `[sim]`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SimSettings {
    /// Number of agents N (the controller has 4N inputs).
    pub agents: usize,
    /// Hidden tanh units K.
    pub hidden: usize,
    /// Maximum linear speed v_max (m/s).
    pub v_max: f64,
    /// Maximum change of linear speed per step (m/s per step).
    pub dv_max: f64,
    /// Maximum angular speed omega_max (rad/s).
    pub omega_max: f64,
    /// Maximum change of angular speed per step (rad/s per step).
    pub domega_max: f64,
    /// Margin m of the uniform initial positions (m).
    pub margin: f64,
    /// Frames T of a simulated trial (T - 1 steps).
    pub frames: usize,
    /// Precision of the fast engine.
    pub precision: Precision,
}

impl SimSettings {
    /// Number of controller inputs, 4N.
    pub fn inputs(&self) -> usize {
        4 * self.agents
    }

    /// Genome length `K*I + K + 2*K + 2`.
    pub fn genome_len(&self) -> usize {
        Mlp::genome_len(self.inputs(), self.hidden)
    }

    /// Checks what the simulator relies on, together with the arena and frame rate it runs in:
    /// at least one agent and one hidden unit, positive finite limits, a margin that leaves room
    /// in the arena, at least one frame. Errors name the `sim.*` key of pipeline.toml.
    pub fn validate(&self, arena: Arena, fps: f64) -> Result<()> {
        let fail = |key: &str, message: String| {
            Err(Error::Config(ConfigError {
                file: "pipeline.toml".into(),
                key: key.to_string(),
                line: None,
                message,
            }))
        };
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let non_negative = |v: f64| v.is_finite() && v >= 0.0;
        if self.agents == 0 {
            return fail("sim.agents", "must be at least 1".into());
        }
        if self.hidden == 0 {
            return fail("sim.hidden", "must be at least 1".into());
        }
        for (key, value) in [("sim.v_max", self.v_max), ("sim.omega_max", self.omega_max)] {
            if !positive(value) {
                return fail(key, format!("must be a positive number, got {value}"));
            }
        }
        for (key, value) in [("sim.dv_max", self.dv_max), ("sim.domega_max", self.domega_max)] {
            if !non_negative(value) {
                return fail(key, format!("must be a non-negative number, got {value}"));
            }
        }
        if !(positive(arena.width) && positive(arena.height)) {
            return fail(
                "arena",
                format!("must have a positive size, got {} x {}", arena.width, arena.height),
            );
        }
        if !non_negative(self.margin) || 2.0 * self.margin > arena.width.min(arena.height) {
            return fail(
                "sim.margin",
                format!(
                    "must be in [0, min(W, H) / 2 = {}], got {}",
                    arena.half_min_side(),
                    self.margin
                ),
            );
        }
        if self.frames == 0 {
            return fail("sim.frames", "must be at least 1".into());
        }
        if !positive(fps) {
            return fail("fps", format!("must be a positive number, got {fps}"));
        }
        Ok(())
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The settings of the paper (MODEL.md section 5 defaults), with a short trial. Spelled out
    /// because the hand-computed expectations of the tests use these numbers.
    pub(crate) fn paper_settings() -> SimSettings {
        SimSettings {
            agents: 5,
            hidden: 10,
            v_max: 0.4,
            dv_max: 0.04,
            omega_max: 6.0,
            domega_max: 1.5,
            margin: 0.05,
            frames: 300,
            precision: Precision::F32,
        }
    }

    const SQUARE: Arena = Arena { width: 1.0, height: 1.0 };

    #[test]
    fn paper_settings_are_valid_and_the_embedded_paper_profile() {
        paper_settings().validate(SQUARE, 15.0).unwrap();
        let paper = crate::config::Settings::embedded("paper").unwrap();
        assert_eq!(SimSettings { frames: 300, ..paper.sim }, paper_settings());
        assert_eq!((paper.arena, paper.fps), (SQUARE, 15.0));
        assert_eq!(paper.metrics, crate::sim::evaluate::tests::paper_metrics());
    }

    #[test]
    fn validate_names_the_bad_key() {
        type Spoil = fn(&mut SimSettings);
        let cases: [(Spoil, &str); 6] = [
            (|s| s.agents = 0, "sim.agents"),
            (|s| s.hidden = 0, "sim.hidden"),
            (|s| s.v_max = 0.0, "sim.v_max"),
            (|s| s.domega_max = f64::NAN, "sim.domega_max"),
            (|s| s.margin = 0.6, "sim.margin"),
            (|s| s.frames = 0, "sim.frames"),
        ];
        for (spoil, key) in cases {
            let mut settings = paper_settings();
            spoil(&mut settings);
            let message = settings.validate(SQUARE, 15.0).unwrap_err().to_string();
            assert!(message.contains(&format!("key `{key}`")), "{message}");
        }
        let message = paper_settings().validate(SQUARE, 0.0).unwrap_err().to_string();
        assert!(message.contains("key `fps`"), "{message}");
    }
}
