//! Benchmark of the histogram accumulator, the simulator's per-frame hot path (MODEL.md
//! sections 2 and 3): all six histograms of a 27 000-frame, 5-agent trial with the default bins.
//! Prints the median over repeats, in ms per trial and ns per agent-frame, of the wall-clock time
//! and, on Linux, of the time this thread was on a CPU (`/proc/thread-self/schedstat`), which a
//! busy shared machine inflates far less.
//!
//! Run with `cargo bench --bench metrics`.

use std::f64::consts::PI;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use shoal::data::trial::{Arena, Trial};
use shoal::metrics::{histograms, HistogramAccumulator, MetricsSettings};

const FRAMES: usize = 27_000;
const AGENTS: usize = 5;
const FPS: f64 = 15.0;
/// Repeats of each measurement (`SHOAL_BENCH_REPEATS` overrides, e.g. 1 under cachegrind).
fn repeats() -> usize {
    std::env::var("SHOAL_BENCH_REPEATS").ok().and_then(|v| v.parse().ok()).unwrap_or(31)
}

/// The defaults of MODEL.md section 3 for a 1 m square arena (the embedded pipeline.toml).
fn default_settings() -> MetricsSettings {
    shoal::config::Settings::embedded("paper").expect("the embedded configuration is valid").metrics
}

/// A persistent random walk bouncing inside the arena, with 5 % of still frames.
fn random_walk(arena: Arena) -> Trial {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(7);
    let mut trial = Trial::new("bench", FPS, arena, AGENTS);
    let mut x: Vec<f64> = (0..AGENTS).map(|_| rng.gen_range(0.1..0.9)).collect();
    let mut y: Vec<f64> = (0..AGENTS).map(|_| rng.gen_range(0.1..0.9)).collect();
    let mut heading: Vec<f64> = (0..AGENTS).map(|_| rng.gen_range(-PI..PI)).collect();
    for _ in 0..FRAMES {
        trial.push_frame(&x, &y);
        for i in 0..AGENTS {
            heading[i] += rng.gen_range(-0.3..0.3);
            if rng.gen_bool(0.05) {
                continue;
            }
            let step = rng.gen_range(0.0..0.2) / FPS;
            x[i] = (x[i] + step * heading[i].cos()).clamp(0.0, arena.width);
            y[i] = (y[i] + step * heading[i].sin()).clamp(0.0, arena.height);
        }
    }
    trial
}

/// Nanoseconds this thread has spent on a CPU, where the kernel reports it.
fn cpu_time_ns() -> Option<u64> {
    let stat = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    stat.split_whitespace().next()?.parse().ok()
}

/// Median wall and on-CPU seconds, and the fastest on-CPU run (the least disturbed by other
/// processes), of `repeats` runs of `run`.
fn time(repeats: usize, mut run: impl FnMut()) -> (f64, Option<(f64, f64)>) {
    let (mut wall, mut cpu) = (Vec::new(), Vec::new());
    for _ in 0..repeats {
        let (start, cpu_start) = (Instant::now(), cpu_time_ns());
        run();
        wall.push(start.elapsed().as_secs_f64());
        if let (Some(a), Some(b)) = (cpu_start, cpu_time_ns()) {
            cpu.push((b - a) as f64 * 1e-9);
        }
    }
    let fastest = cpu.iter().copied().fold(f64::INFINITY, f64::min);
    (median(wall), (cpu.len() == repeats && repeats > 0).then(|| (median(cpu), fastest)))
}

fn report(what: &str, (wall, cpu): (f64, Option<(f64, f64)>)) {
    let per = |t: f64| t * 1e9 / (FRAMES * AGENTS) as f64;
    print!("{what}: wall {:.3} ms per trial ({:.2} ns per agent-frame)", wall * 1e3, per(wall));
    if let Some((cpu, fastest)) = cpu {
        print!(
            ", on-CPU {:.3} ms ({:.2} ns per agent-frame; fastest {:.2})",
            cpu * 1e3,
            per(cpu),
            per(fastest)
        );
    }
    println!(", median of {}", repeats());
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

fn main() {
    let arena = Arena { width: 1.0, height: 1.0 };
    let settings = default_settings();
    let trial = random_walk(arena);
    let mut acc = HistogramAccumulator::new(&settings, arena, FPS, AGENTS);
    let mut checksum = 0u64;
    println!("{FRAMES} frames x {AGENTS} agents, default bins");
    report(
        "accumulator push_frame + finish",
        time(repeats(), || {
            acc.reset();
            for t in 0..FRAMES {
                let (x, y) = trial.frame(t);
                acc.push_frame(x, y);
            }
            checksum = checksum.wrapping_add(std::hint::black_box(acc.finish()).p.total());
        }),
    );
    report(
        "histograms(trial)",
        time(repeats(), || {
            std::hint::black_box(histograms(&trial, &settings).map(|s| s.frames).unwrap_or(0));
        }),
    );
    println!("(checksum {checksum})");
}
