//! The simulated agents (docs/model.md section 5): the MLP controller, the batched engine and the
//! evaluation of a genome against the Control reference (sections 2 to 4 and 7).
//!
//! - [`mlp`]: the controller and its genome layout;
//! - [`state`]: the initial state (random from a seed, or given);
//! - `engine`: many simulations advanced together, structure-of-arrays, in f32 or f64;
//! - `real`: the float types of the engine and their vectorisable tanh, atan2, sin and cos;
//! - [`evaluate`]: [`simulate`] (a recorded trajectory) and the [`Evaluator`] (scores of batches
//!   of genomes in parallel, without storing trajectories);
//! - [`single`]: one step of one group, agent by agent (the reference of `shoal export`);
//! - [`mixed`]: robots driven by a controller among replayed recorded fish (`shoal mixed`).

mod engine;
pub mod evaluate;
pub mod mixed;
pub mod mlp;
mod pooled;
mod real;
pub mod single;
pub mod state;

pub use evaluate::{simulate, Evaluator};
pub use mlp::{Mlp, MlpLayout};
pub use state::InitialState;

use crate::data::trial::Arena;

/// Floating-point precision of the fast engine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// Single precision (fast; within 1e-4 m of the f64 reference over 30 steps).
    F32,
    /// Double precision (within 1e-6 m of the reference over 30 steps).
    F64,
}

/// The words of pipeline.toml's `sim.precision`.
impl crate::choice::Choice for Precision {
    const ALL: &'static [Precision] = &[Precision::F32, Precision::F64];

    fn word(self) -> &'static str {
        match self {
            Precision::F32 => "f32",
            Precision::F64 => "f64",
        }
    }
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

    /// The genome layout of the controller: 4N inputs, K hidden units.
    pub fn layout(&self) -> MlpLayout {
        MlpLayout::new(self.inputs(), self.hidden)
    }

    /// Genome length `K*I + K + 2*K + 2` ([`MlpLayout::genome_len`]).
    pub fn genome_len(&self) -> usize {
        self.layout().genome_len()
    }

    /// Checks the settings against the arena and frame rate the simulator runs in, and gives the
    /// [`CheckedSim`] that the simulator's entry points take: the one place these rules live
    /// (the configuration delegates to it and adds the file, line and key; code that changes a
    /// setting, as the bench does with `frames`, checks the new value here).
    pub fn check(
        self,
        arena: Arena,
        fps: f64,
    ) -> std::result::Result<CheckedSim, SimSettingsError> {
        self.validate(arena, fps)?;
        Ok(CheckedSim { settings: self, arena, fps })
    }

    /// The rules [`SimSettings::check`] applies: at least 2 agents (the metrics need a pair)
    /// and one hidden unit, positive finite limits and frame rate, a margin in
    /// `[0, min(W, H) / 2)`, at least one frame.
    fn validate(&self, arena: Arena, fps: f64) -> std::result::Result<(), SimSettingsError> {
        let fail = |key: &'static str, message: String| Err(SimSettingsError { key, message });
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if self.agents < 2 {
            return fail(
                "sim.agents",
                format!("expected at least 2 agents, found {}", self.agents),
            );
        }
        if self.hidden == 0 {
            return fail("sim.hidden", "expected at least 1 hidden unit, found 0".into());
        }
        for (key, value) in [
            ("sim.v_max", self.v_max),
            ("sim.dv_max", self.dv_max),
            ("sim.omega_max", self.omega_max),
            ("sim.domega_max", self.domega_max),
        ] {
            if !positive(value) {
                return fail(key, format!("expected a positive finite number, found {value}"));
            }
        }
        if !(positive(arena.width) && positive(arena.height)) {
            return fail(
                "arena",
                format!("expected a positive size, found {} x {}", arena.width, arena.height),
            );
        }
        if !(self.margin.is_finite() && self.margin >= 0.0) {
            return fail("sim.margin", format!("expected a number >= 0, found {}", self.margin));
        }
        if 2.0 * self.margin >= arena.width.min(arena.height) {
            return fail("sim.margin", "expected a margin smaller than half the arena".into());
        }
        if self.frames == 0 {
            return fail("sim.frames", "expected at least 1 frame, found 0".into());
        }
        if !positive(fps) {
            return fail("arena.fps", format!("expected a positive finite number, found {fps}"));
        }
        Ok(())
    }
}

/// Simulator settings checked against the arena and frame rate they run in: only
/// [`SimSettings::check`] makes one, and the simulator's entry points ([`simulate`],
/// [`Evaluator::new`], [`mixed::mixed_group`], [`crate::bench::EvaluationBench::new`],
/// [`crate::export::Controller::new`]) take one and do not check again. It reads as its
/// [`SimSettings`] (`Deref`) and serialises as them, so fingerprints, locks and checkpoints do not
/// see the wrapper.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckedSim {
    settings: SimSettings,
    arena: Arena,
    fps: f64,
}

impl CheckedSim {
    /// The settings.
    pub fn settings(&self) -> &SimSettings {
        &self.settings
    }

    /// The arena they were checked against.
    pub fn arena(&self) -> Arena {
        self.arena
    }

    /// The frame rate they were checked against.
    pub fn fps(&self) -> f64 {
        self.fps
    }

    /// The settings, to change one and check them again ([`SimSettings::check`]).
    pub fn into_settings(self) -> SimSettings {
        self.settings
    }
}

impl std::ops::Deref for CheckedSim {
    type Target = SimSettings;

    fn deref(&self) -> &SimSettings {
        &self.settings
    }
}

impl serde::Serialize for CheckedSim {
    fn serialize<S: serde::Serializer>(
        &self,
        serializer: S,
    ) -> std::result::Result<S::Ok, S::Error> {
        self.settings.serialize(serializer)
    }
}

/// Invalid simulator settings: the setting (its key in pipeline.toml) and what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key}: {message}")]
pub struct SimSettingsError {
    /// The setting, e.g. `sim.agents`.
    pub key: &'static str,
    /// What was expected and found.
    pub message: String,
}

impl From<SimSettingsError> for crate::Error {
    fn from(e: SimSettingsError) -> Self {
        crate::Error::Usage(format!("simulator settings: {e}"))
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The settings of the paper (docs/model.md section 5 defaults), with a short trial. Spelled out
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

    /// `settings` checked in the unit square at 15 fps (the arena of the tests).
    pub(crate) fn checked(settings: SimSettings) -> CheckedSim {
        settings.check(SQUARE, 15.0).unwrap()
    }

    #[test]
    fn paper_settings_are_valid_and_the_embedded_paper_profile() {
        let sim = checked(paper_settings());
        assert_eq!((sim.settings(), sim.arena(), sim.fps()), (&paper_settings(), SQUARE, 15.0));
        let paper = crate::config::Settings::embedded("paper").unwrap();
        assert_eq!(SimSettings { frames: 300, ..paper.sim.into_settings() }, paper_settings());
        assert_eq!((paper.arena, paper.fps), (SQUARE, 15.0));
        assert_eq!(paper.metrics, crate::sim::evaluate::tests::paper_metrics());
    }

    #[test]
    fn check_refuses_bad_settings_naming_the_key() {
        type Spoil = fn(&mut SimSettings);
        let cases: [(Spoil, &str); 8] = [
            (|s| s.agents = 1, "sim.agents"),
            (|s| s.hidden = 0, "sim.hidden"),
            (|s| s.v_max = 0.0, "sim.v_max"),
            (|s| s.dv_max = 0.0, "sim.dv_max"),
            (|s| s.domega_max = f64::NAN, "sim.domega_max"),
            (|s| s.margin = 0.5, "sim.margin"),
            (|s| s.margin = -0.1, "sim.margin"),
            (|s| s.frames = 0, "sim.frames"),
        ];
        for (spoil, key) in cases {
            let mut settings = paper_settings();
            spoil(&mut settings);
            assert_eq!(settings.check(SQUARE, 15.0).unwrap_err().key, key);
        }
        assert_eq!(paper_settings().check(SQUARE, 0.0).unwrap_err().key, "arena.fps");
        let err = paper_settings().check(Arena { width: 0.0, height: 1.0 }, 15.0).unwrap_err();
        assert_eq!(err.to_string(), "arena: expected a positive size, found 0 x 1");
    }

    #[test]
    fn checked_settings_serialise_as_the_settings() {
        let sim = checked(paper_settings());
        assert_eq!(
            serde_json::to_string(&sim).unwrap(),
            serde_json::to_string(&paper_settings()).unwrap()
        );
    }

    #[test]
    fn the_configuration_refuses_what_check_refuses_with_file_and_key() {
        for (set, key) in [("sim.agents=1", "sim.agents"), ("sim.dv_max=0.0", "sim.dv_max")] {
            let err = crate::config::Settings::load(None, None, &[set.to_string()]).unwrap_err();
            let message = err.to_string();
            assert!(message.contains(key) && message.contains("--set"), "{message}");
        }
    }
}
