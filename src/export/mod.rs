//! Robot-ready controllers (`shoal export`): a calibrated genome written as a self-contained C99
//! pair, an ONNX model of its MLP, or a JSON file with everything needed to run it elsewhere.
//!
//! Every form carries the same contract, docs/model.md section 5: the 4N inputs (the [`input_table`]),
//! the MLP `y = tanh(W2 tanh(W1 x + b1) + b2)` of the genome layout `[W1 (K x I, row-major), b1,
//! W2 (2 x K), b2]`, and the motion update with its clamps, in metres, seconds and radians, one
//! step every `1 / fps` seconds. The C code reproduces the f32 engine of the calibration
//! ([`crate::sim::single::single_step`]) to about 1e-6; the tests hold it to 1e-5.

mod c;
mod json;
mod onnx;

use std::path::{Path, PathBuf};

use crate::data::trial::Arena;
use crate::error::{Error, Result};
use crate::sim::{CheckedSim, Mlp, SimSettings};

/// The forms `shoal export --format` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// `shoal_controller.h` and `shoal_controller.c` (C99, no allocation).
    C,
    /// `shoal_controller.onnx` (the MLP: Gemm, Tanh, Gemm, Tanh; opset 13).
    Onnx,
    /// `shoal_controller.json` (genome, layout, settings, input table).
    Json,
}

impl crate::choice::Choice for Format {
    const ALL: &'static [Format] = &[Format::C, Format::Onnx, Format::Json];

    fn word(self) -> &'static str {
        match self {
            Format::C => "c",
            Format::Onnx => "onnx",
            Format::Json => "json",
        }
    }
}

/// A calibrated controller and the settings it was calibrated with.
#[derive(Debug, Clone, PartialEq)]
pub struct Controller {
    /// The genome (docs/model.md section 5 layout).
    pub genome: Vec<f64>,
    /// Agents, hidden units and the motion limits, with the arena the controller was calibrated
    /// in (its inputs are normalised by its size) and the frame rate (one step lasts `1 / fps`
    /// s).
    pub sim: CheckedSim,
    /// Speed below which a direction is undefined (docs/model.md section 2), for the metrics.
    pub s_min: f64,
    /// Where the genome came from, for the generated files' headers.
    pub source: String,
}

impl Controller {
    /// Checks the genome against `sim` (length 4N inputs and K hidden units, finite values; the
    /// settings were checked by [`SimSettings::check`]).
    pub fn new(
        genome: Vec<f64>,
        sim: CheckedSim,
        s_min: f64,
        source: impl Into<String>,
    ) -> Result<Controller> {
        Mlp::new(&genome, sim.layout())?;
        Ok(Controller { genome, sim, s_min, source: source.into() })
    }

    /// The MLP over the genome.
    pub fn mlp(&self) -> Mlp<'_> {
        // Checked in `new`.
        Mlp::new(&self.genome, self.sim.layout()).expect("checked in new")
    }
}

/// One row of the input table of docs/model.md section 5.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct InputRow {
    /// Position in the input vector (from 0).
    pub index: usize,
    /// What it is.
    pub quantity: String,
    /// What it is divided by, in words.
    pub normalised_by: String,
    /// The divisor's value for this controller's settings and arena.
    pub divisor: f64,
}

/// The 4N inputs of docs/model.md section 5 for `sim.agents` agents in `arena`. Neighbour `k` is the
/// k-th nearest (k = 1 nearest), ties by index.
pub fn input_table(sim: &SimSettings, arena: Arena) -> Vec<InputRow> {
    let n = sim.agents;
    let pi = std::f64::consts::PI;
    let mut rows = Vec::with_capacity(4 * n);
    let mut push = |quantity: String, normalised_by: &str, divisor: f64| {
        let index = rows.len();
        rows.push(InputRow { index, quantity, normalised_by: normalised_by.into(), divisor });
    };
    push("own linear speed v_i (m/s)".into(), "v_max", sim.v_max);
    push("own angular speed omega_i (rad/s)".into(), "omega_max", sim.omega_max);
    for k in 1..n {
        push(
            format!("distance to neighbour {k} (m)"),
            "arena diagonal sqrt(W^2 + H^2)",
            arena.diagonal(),
        );
    }
    for k in 1..n {
        push(
            format!("bearing of neighbour {k}: wrap(atan2(y_j - y_i, x_j - x_i) - theta_i) (rad)"),
            "pi",
            pi,
        );
    }
    for k in 1..n {
        push(format!("alignment with neighbour {k}: wrap(theta_j - theta_i) (rad)"), "pi", pi);
    }
    for k in 1..n {
        push(format!("speed difference with neighbour {k}: v_j - v_i (m/s)"), "v_max", sim.v_max);
    }
    push("distance to the nearest wall (m)".into(), "min(W, H) / 2", arena.half_min_side());
    push(
        "direction of the nearest wall: wrap(alpha - theta_i), alpha = pi (left), 0 (right), \
         -pi/2 (bottom), pi/2 (top), first on a tie (rad)"
            .into(),
        "pi",
        pi,
    );
    rows
}

/// Writes `controller` in `format` into `dir` (created if missing), atomically, and returns the
/// files written: `shoal_controller.h` and `.c`, `.onnx`, or `.json`.
pub fn export(controller: &Controller, format: Format, dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    match format {
        Format::C => c::write(controller, dir),
        Format::Onnx => onnx::write(controller, dir).map(|p| vec![p]),
        Format::Json => json::write(controller, dir).map(|p| vec![p]),
    }
}

/// The shortest decimal that reads back as the f32 nearest to `v` (a C float literal's digits).
pub(crate) fn f32_literal(v: f64) -> String {
    let f = v as f32;
    let text = format!("{f:?}");
    if text.contains(['.', 'e', 'E']) || text.contains("inf") || text.contains("NaN") {
        text
    } else {
        format!("{text}.0")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::tests::paper_settings;

    #[test]
    fn input_table_has_4n_rows_in_model_order() {
        let arena = Arena { width: 1.0, height: 0.5 };
        let rows = input_table(&paper_settings(), arena);
        assert_eq!(rows.len(), 20);
        assert_eq!(rows[2].quantity, "distance to neighbour 1 (m)");
        assert_eq!(rows[5].divisor, arena.diagonal());
        assert!(rows[6].quantity.starts_with("bearing of neighbour 1"));
        assert!(rows[14].quantity.starts_with("speed difference with neighbour 1"));
        assert_eq!(rows[18].divisor, 0.25);
        assert!(rows.iter().enumerate().all(|(k, r)| r.index == k));
    }

    #[test]
    fn f32_literals_read_back_exactly() {
        for v in [0.1, -1.0, 1e-7, 123456.789, 0.0, -0.0, 2.0f64.sqrt()] {
            let text = f32_literal(v);
            assert_eq!(text.parse::<f32>().unwrap(), v as f32, "{text}");
            assert!(text.contains(['.', 'e']), "{text}");
        }
    }
}
