//! Benchmark of the histogram accumulator, the simulator's per-frame hot path (docs/model.md
//! sections 2 and 3): all six histograms of 27 000-frame, 5-agent trials with the default bins,
//! 16 trials side by side as the evaluation feeds them, and one stored trial at a time. Prints
//! the medians over repeats, in ms per trial and ns per agent-frame, of the wall-clock time and,
//! on Linux, of the time this thread was on a CPU, which a busy shared machine inflates far less.
//! The same measurement as `shoal bench --component metrics` (`shoal::bench::metrics_bench`).
//!
//! Run with `cargo bench --bench metrics`.

use shoal::bench::{metrics_bench, ComponentTiming};
use shoal::data::trial::Arena;

const FRAMES: usize = 27_000;
const AGENTS: usize = 5;
const FPS: f64 = 15.0;

/// Repeats of each measurement (`SHOAL_BENCH_REPEATS` overrides, e.g. 1 under cachegrind).
fn repeats() -> usize {
    std::env::var("SHOAL_BENCH_REPEATS").ok().and_then(|v| v.parse().ok()).unwrap_or(31)
}

fn report(what: &str, t: ComponentTiming) {
    let per = |ms: f64| ms * 1e6 / (FRAMES * AGENTS) as f64;
    print!("{what}: wall {:.3} ms per trial ({:.2} ns per agent-frame)", t.wall_ms, per(t.wall_ms));
    if let Some(cpu) = t.cpu_ms {
        print!(", on-CPU {cpu:.3} ms ({:.2} ns per agent-frame)", per(cpu));
    }
    println!(", median of {}", t.repeats);
}

fn main() {
    let settings = shoal::config::Settings::embedded("paper")
        .expect("the embedded configuration is valid")
        .metrics;
    let arena = Arena { width: 1.0, height: 1.0 };
    println!("{FRAMES} frames x {AGENTS} agents, default bins");
    let (lanes, single) = metrics_bench(&settings, arena, FPS, AGENTS, FRAMES, repeats());
    report("16 lanes (the evaluation path)", lanes);
    report("one stored trial (histograms)", single);
}
