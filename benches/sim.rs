//! Throughput of the evaluation path (docs/model.md sections 5 and 7): the paper evaluation (5
//! agents, scored) with 1 and 2 threads. A plain timing loop, no harness:
//!
//! `cargo bench --bench sim -- [evals] [frames] [f32|f64|both] [jobs]` (defaults: 64 evaluations
//! of 27 000 frames, both precisions, 1 and 2 threads).

use shoal::bench::bench;
use shoal::config::Settings;
use shoal::sim::{Precision, SimSettings};

fn main() {
    let mut args = std::env::args().skip(1).filter(|a| !a.starts_with('-'));
    let evals: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(64);
    let frames: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(27_000);
    let only = args.next().filter(|a| a != "both");
    let jobs: Vec<usize> = match args.next().and_then(|a| a.parse().ok()) {
        Some(jobs) => vec![jobs],
        None => vec![1, 2],
    };
    let paper = Settings::embedded("paper").expect("the embedded paper profile");
    for precision in [Precision::F32, Precision::F64] {
        let name = format!("{precision:?}").to_lowercase();
        if only.as_ref().is_some_and(|o| *o != name) {
            continue;
        }
        let settings = SimSettings { frames, precision, ..paper.sim.settings().clone() }
            .check(paper.arena, paper.fps)
            .expect("the paper's settings");
        for &jobs in &jobs {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs).build().expect("pool");
            let report = pool
                .install(|| bench(&settings, &paper.metrics, evals, frames, None))
                .expect("bench");
            let cpu = report.cpu_seconds.unwrap_or(f64::NAN);
            println!(
                "precision={name} evaluations_per_second={:.1} agent_steps_per_second={:.3e} \
                 frames={} agents={} jobs={} seconds={:.2} cpu_seconds={cpu:.2} \
                 evaluations_per_cpu_second={:.1} agent_steps_per_cpu_second={:.3e}",
                report.evaluations_per_second,
                report.agent_steps_per_second,
                report.frames,
                report.agents,
                report.jobs,
                report.seconds,
                report.evaluations as f64 / cpu,
                report.agent_steps_per_cpu_second().unwrap_or(f64::NAN),
            );
        }
    }
}
