//! The simulated agents (MODEL.md section 5): arena geometry, the MLP controller, the batched
//! engine and the evaluation of a genome.

/// Floating-point precision of the fast engine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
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
        let (i, k) = (self.inputs(), self.hidden);
        k * i + k + 2 * k + 2
    }
}
