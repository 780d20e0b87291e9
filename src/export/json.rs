//! The JSON form: the genome with its layout, the settings it was calibrated with and the input
//! table, enough to re-implement the controller anywhere.

use std::path::{Path, PathBuf};

use super::{input_table, Controller};
use crate::atomic::write_atomic_with;
use crate::error::{Error, Result};
use crate::sim::MlpLayout;

/// The document written to `shoal_controller.json`.
pub(super) fn document(c: &Controller) -> serde_json::Value {
    let s = &c.sim;
    let layout = c.mlp().layout();
    let (inputs, hidden, outputs) = (layout.inputs(), layout.hidden(), MlpLayout::OUTPUTS);
    serde_json::json!({
        "format": "shoal-controller",
        "version": 1,
        "generated_by": format!("shoal {}", env!("CARGO_PKG_VERSION")),
        "source": c.source,
        "model": "docs/model.md section 5: y = tanh(W2 tanh(W1 x + b1) + b2); \
                  v' = clamp(v + y1 dv_max, 0, v_max); \
                  omega' = clamp(omega + y2 domega_max, -omega_max, omega_max); \
                  theta' = wrap(theta + omega' dt); \
                  p' = clamp(p + v' dt (cos theta', sin theta')) into the arena",
        "units": "metres, seconds, radians; speeds in m/s, angular speeds in rad/s; dv_max and \
                  domega_max per step",
        "layout": {
            "inputs": inputs,
            "hidden": hidden,
            "outputs": outputs,
            "genome_length": layout.genome_len(),
            "W1": { "offset": layout.w1_offset(), "shape": [hidden, inputs], "order": "row-major" },
            "b1": { "offset": layout.b1_offset(), "shape": [hidden] },
            "W2": { "offset": layout.w2_offset(), "shape": [outputs, hidden], "order": "row-major" },
            "b2": { "offset": layout.b2_offset(), "shape": [outputs] },
        },
        "settings": {
            "agents": s.agents,
            "arena": { "width": c.sim.arena().width, "height": c.sim.arena().height },
            "fps": c.sim.fps(),
            "dt": 1.0 / c.sim.fps(),
            "v_max": s.v_max,
            "dv_max": s.dv_max,
            "omega_max": s.omega_max,
            "domega_max": s.domega_max,
            "s_min": c.s_min,
            "precision": s.precision,
        },
        "inputs": input_table(s, c.sim.arena()),
        "neighbour_order": "by increasing distance to the focal agent, ties by index",
        "genome": c.genome,
    })
}

/// Writes `dir/shoal_controller.json`.
pub(super) fn write(c: &Controller, dir: &Path) -> Result<PathBuf> {
    let path = dir.join("shoal_controller.json");
    let text = serde_json::to_string_pretty(&document(c))
        .map_err(|e| Error::Other(format!("internal: cannot serialise the controller: {e}")))?;
    write_atomic_with(&path, |w| {
        w.write_all(text.as_bytes())
            .and_then(|_| w.write_all(b"\n"))
            .map_err(|e| Error::io(&path, e))
    })?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::trial::Arena;
    use crate::sim::tests::paper_settings;

    #[test]
    fn offsets_follow_the_genome_layout() {
        let genome: Vec<f64> = (0..232).map(|k| k as f64).collect();
        let arena = Arena { width: 1.0, height: 1.0 };
        let c = Controller::new(genome, paper_settings().check(arena, 15.0).unwrap(), 0.001, "t")
            .unwrap();
        let doc = document(&c);
        let layout = &doc["layout"];
        assert_eq!(layout["b1"]["offset"], 200);
        assert_eq!(layout["W2"]["offset"], 210);
        assert_eq!(layout["b2"]["offset"], 230);
        assert_eq!(doc["genome"][230], 230.0);
        assert_eq!(doc["inputs"].as_array().unwrap().len(), 20);
        assert_eq!(doc["settings"]["agents"], 5);
    }
}
