//! One step of one group in the f32 engine, agent by agent: the reference that an exported
//! controller (`shoal export`, [`crate::export`]) must reproduce on a robot.
//!
//! This runs the very code of the calibration (a one-lane [`Engine`](super::engine::Engine) in
//! f32, its own tanh, atan2, sin and cos), so a port that agrees with [`single_step`] agrees with
//! what was calibrated.

use crate::data::trial::Arena;
use crate::error::Result;
use crate::sim::engine::Engine;
use crate::sim::mlp::Mlp;
use crate::sim::state::InitialState;
use crate::sim::SimSettings;

/// The state of one agent: position (m), heading (rad), linear speed (m/s), angular speed (rad/s).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AgentState {
    /// x (m).
    pub x: f64,
    /// y (m).
    pub y: f64,
    /// Heading theta (rad), in (-pi, pi].
    pub heading: f64,
    /// Linear speed v (m/s).
    pub speed: f64,
    /// Angular speed omega (rad/s).
    pub angular_speed: f64,
}

impl AgentState {
    pub(crate) fn from_array([x, y, heading, speed, angular_speed]: [f64; 5]) -> Self {
        AgentState { x, y, heading, speed, angular_speed }
    }
}

/// What one agent computed in one step.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentStep {
    /// The 4N inputs of docs/model.md section 5, normalised, in table order.
    pub inputs: Vec<f64>,
    /// The controller outputs `(y1, y2)`, in [-1, 1].
    pub outputs: [f64; 2],
    /// The state after the motion update (speeds, heading and position clamped).
    pub next: AgentState,
}

/// One synchronous step of the group `state` driven by `genome` in the f32 engine: every
/// agent's inputs, outputs and next state, in agent order. The genome must fit `settings`
/// (4N inputs, K hidden units) and the state must be valid for them (see
/// [`InitialState::validate`]).
pub fn single_step(
    genome: &[f64],
    state: &InitialState,
    settings: &SimSettings,
    arena: Arena,
    fps: f64,
) -> Result<Vec<AgentStep>> {
    let mlp = Mlp::new(genome, settings.layout())?;
    state.validate(settings, arena)?;
    let mut engine = Engine::<f32, 1>::new(settings, arena, fps);
    engine.load(0, &mlp, state);
    engine.step();
    Ok((0..settings.agents)
        .map(|i| AgentStep {
            inputs: engine.input_vector(i, 0),
            outputs: engine.output_of(i, 0),
            next: AgentState::from_array(engine.agent_state(i, 0)),
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::tests::paper_settings;

    const SQUARE: Arena = Arena { width: 1.0, height: 1.0 };

    #[test]
    fn single_step_matches_the_simulated_trajectory() {
        let settings = paper_settings();
        let genome: Vec<f64> =
            (0..settings.genome_len()).map(|k| ((k * 29 % 83) as f64 / 41.0) - 1.0).collect();
        let init = InitialState::random(&settings, SQUARE, 5);
        let steps = single_step(&genome, &init, &settings, SQUARE, 15.0).unwrap();
        let two_frames = SimSettings { frames: 2, ..settings.clone() }.check(SQUARE, 15.0).unwrap();
        let trial = crate::sim::simulate(&genome, &init, &two_frames).unwrap();
        let (xs, ys) = trial.frame(1);
        for (i, step) in steps.iter().enumerate() {
            assert_eq!(step.inputs.len(), 20);
            assert_eq!((step.next.x, step.next.y), (xs[i], ys[i]));
            assert!(step.outputs.iter().all(|y| y.abs() <= 1.0));
        }
    }

    #[test]
    fn single_step_rejects_a_genome_of_the_wrong_length() {
        let settings = paper_settings();
        let init = InitialState::random(&settings, SQUARE, 5);
        let message =
            single_step(&[0.0; 10], &init, &settings, SQUARE, 15.0).unwrap_err().to_string();
        assert!(message.contains("expected 232"), "{message}");
    }
}
