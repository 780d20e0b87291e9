//! shoal's engine against an independent implementation of docs/model.md section 5 in numpy
//! (`benches/numpy_engine.py`, also the yardstick of the Performance section): the same
//! trajectories from the same genomes and initial states, f64 to 1e-9 m and f32 to 1e-4 m over
//! 30 steps. numpy comes with the ONNX test's packages (`python3 -m pip install onnxruntime
//! onnx`, as .ci/run does); without it the test skips with a message, except under `CI=true`.

use crate::common;
use common::{Lcg, Project, TINY_CONFIG};

/// `(frame, agent) -> (x, y)` rows of a canonical CSV text.
fn positions(text: &str) -> Vec<(f64, f64)> {
    text.lines()
        .skip(1)
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            (c[2].parse().unwrap(), c[3].parse().unwrap())
        })
        .collect()
}

#[test]
fn the_engine_follows_an_independent_numpy_implementation_over_30_steps() {
    if !common::python_with("numpy", "python3 -m pip install numpy") {
        return;
    }
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/numpy_engine.py");
    let p = Project::with_config(TINY_CONFIG);
    let mut rng = Lcg(7);
    let mut worst = [0.0f64; 2];
    for case in 0..6 {
        let genome: Vec<f64> = (0..232).map(|_| rng.uniform(-1.0, 1.0)).collect();
        // Some agents start at speed, turning, and one on a wall, to reach every branch.
        let mut init = serde_json::json!({
            "x": (0..5).map(|_| rng.uniform(0.05, 0.95)).collect::<Vec<_>>(),
            "y": (0..5).map(|_| rng.uniform(0.05, 0.95)).collect::<Vec<_>>(),
            "heading": (0..5).map(|_| rng.uniform(-3.1, 3.1)).collect::<Vec<_>>(),
            "speed": (0..5).map(|_| rng.uniform(0.0, 0.4)).collect::<Vec<_>>(),
            "angular_speed": (0..5).map(|_| rng.uniform(-6.0, 6.0)).collect::<Vec<_>>(),
        });
        init["x"][0] = serde_json::json!(0.0);
        std::fs::write(p.path("g.json"), serde_json::json!(genome).to_string()).unwrap();
        std::fs::write(p.path("init.json"), init.to_string()).unwrap();
        let reference = std::process::Command::new("python3")
            .args([script, "trajectory"])
            .arg(p.path("g.json"))
            .arg(p.path("init.json"))
            .arg("31")
            .output()
            .expect("run python3");
        assert!(reference.status.success(), "{}", String::from_utf8_lossy(&reference.stderr));
        let reference = positions(&String::from_utf8_lossy(&reference.stdout));
        for (k, precision) in ["f64", "f32"].into_iter().enumerate() {
            let out = format!("{precision}.csv");
            p.shoal(&[
                "--set",
                &format!("sim.precision=\"{precision}\""),
                "simulate",
                "--genome",
                "g.json",
                "--init",
                "init.json",
                "--frames",
                "31",
                "--out",
                &out,
            ])
            .ok();
            let ours = positions(&std::fs::read_to_string(p.path(&out)).unwrap());
            assert_eq!(ours.len(), reference.len(), "case {case} {precision}");
            for ((x, y), (rx, ry)) in ours.iter().zip(&reference) {
                worst[k] = worst[k].max((x - rx).abs()).max((y - ry).abs());
            }
        }
    }
    println!(
        "largest deviation from numpy over 30 steps: f64 {:.2e} m, f32 {:.2e} m",
        worst[0], worst[1]
    );
    assert!(worst[0] < 1e-9, "f64 deviates by {} m", worst[0]);
    assert!(worst[1] < 1e-4, "f32 deviates by {} m", worst[1]);
}
