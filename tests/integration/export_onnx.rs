//! `shoal export --format onnx`: an independent runtime (Python's onnxruntime, with
//! onnx.checker) loads the model and reproduces the Rust engine's MLP outputs on the inputs of
//! 1 000 random states.
//!
//! The runtime comes from PyPI (`python3 -m pip install onnxruntime onnx`, as .ci/run does).
//! Without it the test skips with a message, except under `CI=true`, where it fails.

use crate::common;
use common::{Lcg, Project};

use shoal::sim::single::single_step;
use shoal::sim::InitialState;

const CHECK: &str = r#"
import sys
import numpy as np
import onnx
import onnxruntime as ort

model = onnx.load(sys.argv[1])
onnx.checker.check_model(model, full_check=True)
ops = [n.op_type for n in model.graph.node]
assert ops == ["Gemm", "Tanh", "Gemm", "Tanh"], ops
assert model.opset_import[0].version >= 13
meta = {p.key: p.value for p in model.metadata_props}
for key in ("input_layout", "normalisations", "motion_clamps"):
    assert key in meta, key
session = ort.InferenceSession(sys.argv[1], providers=["CPUExecutionProvider"])
(inp,) = session.get_inputs()
(out,) = session.get_outputs()
assert inp.name == "inputs" and out.name == "y", (inp.name, out.name)
assert inp.shape[1] == 20 and out.shape[1] == 2, (inp.shape, out.shape)
x = np.loadtxt(sys.argv[2], dtype=np.float32, ndmin=2)
(y,) = session.run(None, {"inputs": x})
np.savetxt(sys.argv[3], y.astype(np.float64), fmt="%.9g")
print("onnxruntime", ort.__version__, "onnx", onnx.__version__, "rows", len(y))
"#;

/// Whether python3 with onnxruntime and onnx is available; panics under CI when it is not.
fn runtime_available() -> bool {
    common::python_with("onnxruntime, onnx, numpy", "python3 -m pip install onnxruntime onnx")
}

#[test]
fn onnx_export_passes_onnxruntime_on_the_inputs_of_1000_states() {
    if !runtime_available() {
        return;
    }
    let p = Project::with_config("");
    let mut rng = Lcg(17);
    let genome: Vec<f64> = (0..232).map(|_| rng.uniform(-1.0, 1.0)).collect();
    std::fs::write(p.path("best.json"), serde_json::json!({ "genome": genome }).to_string())
        .unwrap();
    p.shoal(&["export", "--genome", "best.json", "--format", "onnx", "--out", "robot"])
        .ok()
        .says(&["shoal_controller.onnx"]);

    let settings =
        shoal::config::Settings::load(Some(&p.path("pipeline.toml")), None, &[]).unwrap();
    let arena = settings.arena;
    let (mut rows, mut expected) = (String::new(), Vec::new());
    for _ in 0..1000 {
        let mut s = InitialState {
            x: vec![],
            y: vec![],
            heading: vec![],
            speed: vec![],
            angular_speed: vec![],
        };
        for _ in 0..5 {
            s.x.push(rng.uniform(0.0, arena.width));
            s.y.push(rng.uniform(0.0, arena.height));
            s.heading.push(rng.uniform(-std::f64::consts::PI, std::f64::consts::PI));
            s.speed.push(rng.uniform(0.0, 0.4));
            s.angular_speed.push(rng.uniform(-6.0, 6.0));
        }
        // Agent 0 of each state: its inputs exactly as the f32 engine built them.
        let step = single_step(&genome, &s, &settings.sim, arena, settings.fps).unwrap().remove(0);
        let cells: Vec<String> = step.inputs.iter().map(|v| format!("{:?}", *v as f32)).collect();
        rows.push_str(&cells.join(" "));
        rows.push('\n');
        expected.push(step.outputs);
    }
    std::fs::write(p.path("inputs.txt"), rows).unwrap();
    std::fs::write(p.path("check.py"), CHECK).unwrap();
    let run = std::process::Command::new("python3")
        .args(["check.py", "robot/shoal_controller.onnx", "inputs.txt", "outputs.txt"])
        .current_dir(p.dir.path())
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "the ONNX check failed:\n{}{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
    let text = std::fs::read_to_string(p.path("outputs.txt")).unwrap();
    let actual: Vec<Vec<f64>> =
        text.lines().map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect()).collect();
    assert_eq!(actual.len(), 1000);
    let mut deviation: f64 = 0.0;
    for (a, e) in actual.iter().zip(&expected) {
        deviation = deviation.max((a[0] - e[0]).abs()).max((a[1] - e[1]).abs());
    }
    eprintln!(
        "{}largest deviation of onnxruntime from the Rust engine over 1000 inputs: {deviation:.2e}",
        String::from_utf8_lossy(&run.stdout)
    );
    assert!(deviation < 1e-5, "outputs deviate by {deviation:e}");
}
