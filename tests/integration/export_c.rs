//! `shoal export --format c`: the generated C99 pair compiles warning-free with the system's C
//! compiler and reproduces the Rust engine (inputs, outputs, next state) on 1 000 random states.

use crate::common;
use common::{Lcg, Project};

use shoal::data::Arena;
use shoal::sim::single::single_step;
use shoal::sim::InitialState;

/// A small deterministic generator (the tests need no statistical quality, only variety).
/// A genome of `len` weights in [-1, 1], as `best.json` would hold it.
pub fn write_genome(p: &Project, name: &str, len: usize, seed: u64) -> Vec<f64> {
    let mut rng = Lcg(seed);
    let genome: Vec<f64> = (0..len).map(|_| rng.uniform(-1.0, 1.0)).collect();
    let doc = serde_json::json!({ "genome": genome, "S": 0.5 });
    std::fs::write(p.path(name), doc.to_string()).unwrap();
    genome
}

/// 1 000 random states of `n` agents in `arena`, every value already an f32 (so that C reads
/// exactly what Rust simulates): positions anywhere in the arena, headings in (-pi, pi),
/// speeds and angular speeds anywhere in their ranges.
fn random_states(n: usize, arena: Arena, seed: u64) -> Vec<InitialState> {
    let mut rng = Lcg(seed);
    let mut f = |lo: f64, hi: f64| rng.uniform(lo, hi) as f32 as f64;
    (0..1000)
        .map(|_| {
            let mut s = InitialState {
                x: vec![],
                y: vec![],
                heading: vec![],
                speed: vec![],
                angular_speed: vec![],
            };
            for _ in 0..n {
                s.x.push(f(0.0, arena.width));
                s.y.push(f(0.0, arena.height));
                s.heading.push(f(-std::f64::consts::PI, std::f64::consts::PI));
                s.speed.push(f(0.0, 0.4));
                s.angular_speed.push(f(-6.0, 6.0));
            }
            s
        })
        .collect()
}

const HARNESS: &str = r#"
#include <stdio.h>
#include "shoal_controller.h"

/* Reads states (N agents of x y heading speed angular_speed a line) from stdin; prints, for
   each agent, its inputs, outputs and next state. */
int main(void) {
    shoal_agent group[SHOAL_AGENTS], others[SHOAL_AGENTS], next;
    float in[SHOAL_INPUTS], out[2];
    int i, j, m, k;
    for (;;) {
        for (i = 0; i < SHOAL_AGENTS; ++i) {
            shoal_agent *a = &group[i];
            if (scanf("%f %f %f %f %f", &a->x, &a->y, &a->heading, &a->speed,
                      &a->angular_speed) != 5) return 0;
        }
        for (i = 0; i < SHOAL_AGENTS; ++i) {
            for (j = 0, m = 0; j < SHOAL_AGENTS; ++j) if (j != i) others[m++] = group[j];
            shoal_inputs(&group[i], others, SHOAL_ARENA_WIDTH, SHOAL_ARENA_HEIGHT, in);
            shoal_mlp(in, out);
            next = group[i];
            shoal_step(&next, out, SHOAL_ARENA_WIDTH, SHOAL_ARENA_HEIGHT);
            for (k = 0; k < SHOAL_INPUTS; ++k) printf("%.9g ", in[k]);
            printf("%.9g %.9g %.9g %.9g %.9g %.9g %.9g\n", out[0], out[1], next.x, next.y,
                   next.heading, next.speed, next.angular_speed);
        }
    }
}
"#;

/// The system C compiler, or `None` (after saying why) where there is none and CI is off.
fn c_compiler() -> Option<String> {
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    match std::process::Command::new(&cc).arg("--version").output() {
        Ok(out) if out.status.success() => Some(cc),
        _ if std::env::var("CI").as_deref() == Ok("true") => {
            panic!("CI=true but no C compiler `{cc}` runs")
        }
        _ => {
            eprintln!("skipping: no C compiler `{cc}` found");
            None
        }
    }
}

/// Difference of two angles across the +-pi cut.
fn angle_difference(a: f64, b: f64) -> f64 {
    let d = (a - b).abs() % std::f64::consts::TAU;
    d.min(std::f64::consts::TAU - d)
}

#[test]
fn c_export_compiles_warning_free_and_matches_the_engine_on_1000_states() {
    let Some(cc) = c_compiler() else { return };
    // A non-square arena, so that width and height cannot be swapped unnoticed.
    let p = Project::with_config("[arena]\nwidth = 1.2\nheight = 0.8\n");
    let genome = write_genome(&p, "best.json", 232, 11);
    p.shoal(&["export", "--genome", "best.json", "--format", "c", "--out", "robot"])
        .ok()
        .says(&["shoal_controller.h", "shoal_controller.c"]);
    let header = std::fs::read_to_string(p.path("robot/shoal_controller.h")).unwrap();
    for needle in ["#define SHOAL_INPUTS 20", "#define SHOAL_HIDDEN 10", "SHOAL_DT", "metres"] {
        assert!(header.contains(needle), "{needle} missing from the header");
    }
    let source = std::fs::read_to_string(p.path("robot/shoal_controller.c")).unwrap();
    assert!(source.contains("static const float shoal_w1[SHOAL_HIDDEN][SHOAL_INPUTS]"));
    assert!(!source.contains("malloc"), "the controller must not allocate");

    std::fs::write(p.path("robot/harness.c"), HARNESS).unwrap();
    let compile = std::process::Command::new(&cc)
        .args(["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-o", "harness"])
        .args(["harness.c", "shoal_controller.c", "-lm"])
        .current_dir(p.path("robot"))
        .output()
        .unwrap();
    assert!(
        compile.status.success(),
        "cc failed:\n{}{}",
        String::from_utf8_lossy(&compile.stdout),
        String::from_utf8_lossy(&compile.stderr)
    );

    let settings =
        shoal::config::Settings::load(Some(&p.path("pipeline.toml")), None, &[]).unwrap();
    let arena = settings.arena;
    let states = random_states(5, arena, 3);
    let mut stdin = String::new();
    for s in &states {
        for i in 0..5 {
            let v = [s.x[i], s.y[i], s.heading[i], s.speed[i], s.angular_speed[i]];
            let line: Vec<String> = v.iter().map(|v| format!("{:?}", *v as f32)).collect();
            stdin.push_str(&line.join(" "));
            stdin.push('\n');
        }
    }
    std::fs::write(p.path("robot/states.txt"), stdin).unwrap();
    let run = std::process::Command::new("sh")
        .args(["-c", "./harness < states.txt"])
        .current_dir(p.path("robot"))
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let text = String::from_utf8(run.stdout).unwrap();
    let mut lines = text.lines();

    let (mut inputs, mut outputs, mut positions, mut motion) = (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
    for s in &states {
        let steps = single_step(&genome, s, &settings.sim, arena, settings.fps).unwrap();
        for step in &steps {
            let c: Vec<f64> = lines
                .next()
                .expect("a line per agent")
                .split_whitespace()
                .map(|v| v.parse().unwrap())
                .collect();
            assert_eq!(c.len(), 20 + 2 + 5);
            for (a, b) in c[..20].iter().zip(&step.inputs) {
                inputs = inputs.max((a - b).abs());
            }
            for (a, b) in c[20..22].iter().zip(&step.outputs) {
                outputs = outputs.max((a - b).abs());
            }
            positions = positions.max((c[22] - step.next.x).abs()).max((c[23] - step.next.y).abs());
            motion = motion
                .max(angle_difference(c[24], step.next.heading))
                .max((c[25] - step.next.speed).abs())
                .max((c[26] - step.next.angular_speed).abs());
        }
    }
    assert!(lines.next().is_none(), "the harness printed more lines than agents");
    eprintln!(
        "largest deviation of C from the Rust engine over 1000 states x 5 agents: inputs {inputs:.2e}, \
         outputs {outputs:.2e}, next positions {positions:.2e} m, heading/speeds {motion:.2e}"
    );
    for (what, deviation) in
        [("inputs", inputs), ("outputs", outputs), ("positions", positions), ("motion", motion)]
    {
        assert!(deviation < 1e-5, "{what} deviate by {deviation:e}");
    }
}

#[test]
fn export_rejects_a_genome_that_does_not_fit_the_agents() {
    let p = Project::with_config("");
    write_genome(&p, "short.json", 231, 1);
    p.shoal(&["export", "--genome", "short.json", "--format", "c", "--out", "robot"])
        .code(1)
        .says(&["short.json", "231 numbers", "232"]);
    write_genome(&p, "g.json", 232, 1);
    p.shoal(&["export", "--genome", "g.json", "--format", "rust", "--out", "robot"])
        .code(2)
        .says(&["--format", "possible values: c, onnx, json"]);
    // Six agents need 4 * 6 = 24 inputs: 24 * 10 + 10 + 20 + 2 = 272 weights.
    p.shoal(&[
        "--set",
        "sim.agents=6",
        "export",
        "--genome",
        "g.json",
        "--format",
        "json",
        "--out",
        "r",
    ])
    .code(1)
    .says(&["232 numbers", "272"]);
}

#[test]
fn json_export_holds_the_genome_layout_settings_and_inputs() {
    let p = Project::with_config("");
    let genome = write_genome(&p, "g.json", 232, 5);
    p.shoal(&["export", "--genome", "g.json", "--format", "json", "--out", "robot"]).ok();
    let text = std::fs::read_to_string(p.path("robot/shoal_controller.json")).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    let back: Vec<f64> =
        doc["genome"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(back, genome);
    assert_eq!(doc["layout"]["W1"]["shape"], serde_json::json!([10, 20]));
    assert_eq!(doc["layout"]["b2"]["offset"], 230);
    let s = &doc["settings"];
    assert_eq!((s["agents"].as_u64(), s["fps"].as_f64()), (Some(5), Some(15.0)));
    assert_eq!(s["v_max"].as_f64(), Some(0.4));
    assert!(s["s_min"].as_f64().is_some() && s["arena"]["width"].as_f64().is_some());
    assert_eq!(doc["inputs"].as_array().unwrap().len(), 20);
}
