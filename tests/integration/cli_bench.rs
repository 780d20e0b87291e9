//! `shoal bench`: one `key=value` line per component, the scaling table, usage errors. (The
//! figures themselves are measured, never asserted: these runs are tiny.)

use crate::common;
use common::Project;

/// The value of `key` in a `key=value ...` line.
fn value_of(line: &str, key: &str) -> Option<f64> {
    line.split_whitespace().find_map(|kv| kv.strip_prefix(&format!("{key}="))?.parse().ok())
}

#[test]
fn each_component_prints_its_key_value_line() {
    let p = Project::with_config("");
    let out =
        p.shoal(&["bench", "--component", "evaluation", "--evals", "3", "--frames", "120"]).ok();
    let line = out.stdout.lines().next().unwrap_or_default();
    assert!(value_of(line, "evaluations_per_second").is_some_and(|v| v > 0.0), "{line}");
    assert!(value_of(line, "agent_steps_per_second").is_some_and(|v| v > 0.0), "{line}");
    assert_eq!(value_of(line, "evals"), Some(3.0), "{line}");
    let out = p.shoal(&["bench", "--component", "metrics", "--frames", "200"]).ok();
    let line = out.stdout.lines().next().unwrap_or_default();
    assert!(value_of(line, "metrics_ms_per_trial").is_some_and(|v| v > 0.0), "{line}");
    assert_eq!(out.stdout.lines().count(), 1, "{}", out.stdout);
}

#[test]
fn scaling_prints_one_line_per_thread_count_starting_at_full_efficiency() {
    let p = Project::with_config("");
    let out =
        p.shoal(&["bench", "--scaling", "--evals", "2", "--frames", "60", "--repeats", "1"]).ok();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let lines: Vec<&str> = out.stdout.lines().collect();
    assert_eq!(lines.len(), cores, "{}", out.stdout);
    for (k, line) in lines.iter().enumerate() {
        assert_eq!(value_of(line, "jobs"), Some((k + 1) as f64), "{line}");
        assert!(value_of(line, "efficiency").is_some_and(|e| e > 0.0), "{line}");
    }
    assert_eq!(value_of(lines[0], "efficiency"), Some(1.0), "{}", lines[0]);
}

#[test]
fn unknown_component_is_a_usage_error() {
    let p = Project::with_config("");
    p.shoal(&["bench", "--component", "engine"])
        .code(2)
        .says(&["'engine'", "possible values: evaluation, metrics, cma-es, all"]);
}

#[test]
fn absurd_frame_counts_are_refused_before_anything_is_allocated() {
    let p = Project::with_config("");
    p.shoal(&["bench", "--component", "metrics", "--frames", "0"])
        .code(2)
        .says(&["--frames: expected at least 1 frame, found 0"]);
    // Far beyond memory: refused at once (the run would otherwise grow without end).
    p.shoal(&["bench", "--component", "evaluation", "--frames", "99999999999"])
        .code(2)
        .says(&["--frames 99999999999 x 5 agents", "above shoal's limit of 10000000"]);
    // Within one trial's limit, but the metrics benchmark holds 16 trials.
    p.shoal(&["bench", "--component", "metrics", "--frames", "200000"])
        .code(2)
        .says(&["x 16 trials of the metrics benchmark is 16000000 positions"]);
}
