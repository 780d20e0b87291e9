//! The fast engine against a plain reference simulator (docs/model.md section 5).
//!
//! The reference below is written straight from the specification, one agent at a time, in f64
//! with the standard library's `tanh`, `atan2`, `sin` and `cos`, and a real sort of the
//! neighbours. It shares nothing with the engine but the initial state and the types.

use shoal::config::Settings;
use shoal::data::trial::{Arena, Trial};
use shoal::metrics::{histograms, similarity, Histogram, Metric, MetricsSettings};
use shoal::seed::rng_for;
use shoal::sim::{simulate, CheckedSim, InitialState, Precision, SimSettings};

use rand::Rng as _;
use std::f64::consts::{PI, TAU};

const ARENA: Arena = Arena { width: 1.0, height: 1.0 };
const FPS: f64 = 15.0;

/// The docs/model.md defaults (the embedded `paper` profile) with `frames` frames in `precision`.
fn paper_settings(frames: usize, precision: Precision) -> CheckedSim {
    SimSettings { frames, precision, ..paper().sim.into_settings() }.check(ARENA, FPS).unwrap()
}

fn paper() -> Settings {
    let settings = Settings::embedded("paper").expect("the embedded paper profile");
    assert_eq!((settings.arena, settings.fps), (ARENA, FPS), "the tests assume the paper's arena");
    settings
}

// ---------------------------------------------------------------------------------------------
// The reference simulator.

/// `wrap(a)`: `a` mapped to (-pi, pi].
fn wrap(a: f64) -> f64 {
    let r = a.rem_euclid(TAU);
    if r > PI {
        r - TAU
    } else {
        r
    }
}

#[derive(Clone, Copy, Debug)]
struct Agent {
    x: f64,
    y: f64,
    theta: f64,
    v: f64,
    omega: f64,
}

/// The input vector of agent `i` (the table of docs/model.md section 5).
fn reference_inputs(agents: &[Agent], i: usize, s: &SimSettings, arena: Arena) -> Vec<f64> {
    let me = agents[i];
    let mut others: Vec<(f64, usize)> = (0..agents.len())
        .filter(|&j| j != i)
        .map(|j| ((agents[j].x - me.x).hypot(agents[j].y - me.y), j))
        .collect();
    others.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));

    let mut input = vec![me.v / s.v_max, me.omega / s.omega_max];
    for &(d, _) in &others {
        input.push(d / arena.diagonal());
    }
    for &(_, j) in &others {
        let bearing = (agents[j].y - me.y).atan2(agents[j].x - me.x);
        input.push(wrap(bearing - me.theta) / PI);
    }
    for &(_, j) in &others {
        input.push(wrap(agents[j].theta - me.theta) / PI);
    }
    for &(_, j) in &others {
        input.push((agents[j].v - me.v) / s.v_max);
    }
    let walls =
        [(me.x, PI), (arena.width - me.x, 0.0), (me.y, -PI / 2.0), (arena.height - me.y, PI / 2.0)];
    let mut nearest = walls[0];
    for wall in &walls[1..] {
        if wall.0 < nearest.0 {
            nearest = *wall;
        }
    }
    input.push(nearest.0 / (arena.width.min(arena.height) / 2.0));
    input.push(wrap(nearest.1 - me.theta) / PI);
    input
}

/// `tanh(W2 tanh(W1 x + b1) + b2)` with the genome layout `[W1 (K x I), b1, W2 (2 x K), b2]`.
fn reference_mlp(genome: &[f64], x: &[f64], hidden: usize) -> [f64; 2] {
    let inputs = x.len();
    let (w1, rest) = genome.split_at(hidden * inputs);
    let (b1, rest) = rest.split_at(hidden);
    let (w2, b2) = rest.split_at(2 * hidden);
    let h: Vec<f64> = (0..hidden)
        .map(|k| {
            let sum: f64 = (0..inputs).map(|i| w1[k * inputs + i] * x[i]).sum();
            (sum + b1[k]).tanh()
        })
        .collect();
    let out = |o: usize| {
        let sum: f64 = (0..hidden).map(|k| w2[o * hidden + k] * h[k]).sum();
        (sum + b2[o]).tanh()
    };
    [out(0), out(1)]
}

/// The T frames of a simulation, frame-major x and y as in [`Trial`].
fn reference_simulation(
    genome: &[f64],
    init: &InitialState,
    s: &SimSettings,
    arena: Arena,
) -> Trial {
    let dt = 1.0 / FPS;
    let mut agents: Vec<Agent> = (0..s.agents)
        .map(|i| Agent {
            x: init.x[i],
            y: init.y[i],
            theta: wrap(init.heading[i]),
            v: init.speed[i],
            omega: init.angular_speed[i],
        })
        .collect();
    let mut trial = Trial::new("reference", FPS, arena, s.agents);
    let record = |trial: &mut Trial, agents: &[Agent]| {
        let xs: Vec<f64> = agents.iter().map(|a| a.x).collect();
        let ys: Vec<f64> = agents.iter().map(|a| a.y).collect();
        trial.push_frame(&xs, &ys);
    };
    record(&mut trial, &agents);
    for _ in 1..s.frames {
        // Synchronous: every output from the same state, then every agent moves.
        let outputs: Vec<[f64; 2]> = (0..s.agents)
            .map(|i| reference_mlp(genome, &reference_inputs(&agents, i, s, arena), s.hidden))
            .collect();
        for (a, y) in agents.iter_mut().zip(outputs) {
            a.v = (a.v + y[0] * s.dv_max).clamp(0.0, s.v_max);
            a.omega = (a.omega + y[1] * s.domega_max).clamp(-s.omega_max, s.omega_max);
            a.theta = wrap(a.theta + a.omega * dt);
            a.x = (a.x + a.v * dt * a.theta.cos()).clamp(0.0, arena.width);
            a.y = (a.y + a.v * dt * a.theta.sin()).clamp(0.0, arena.height);
        }
        record(&mut trial, &agents);
    }
    trial
}

// ---------------------------------------------------------------------------------------------
// Comparisons.

fn random_genome(s: &SimSettings, k: u64) -> Vec<f64> {
    let mut rng = rng_for("reference-test-genome", &[k]);
    (0..s.genome_len()).map(|_| rng.gen_range(-1.0..=1.0)).collect()
}

/// Largest position difference between two trials of the same shape (m).
fn max_deviation(a: &Trial, b: &Trial) -> f64 {
    assert_eq!((a.n_frames(), a.n_agents), (b.n_frames(), b.n_agents));
    a.x.iter().zip(&b.x).chain(a.y.iter().zip(&b.y)).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max)
}

fn deviations_over(steps: usize, precision: Precision, cases: u64) -> Vec<f64> {
    let s = paper_settings(steps + 1, precision);
    (0..cases)
        .map(|k| {
            let genome = random_genome(&s, k);
            let init = InitialState::random(&s, ARENA, 10_000 + k);
            let fast = simulate(&genome, &init, &s).unwrap();
            max_deviation(&fast, &reference_simulation(&genome, &init, &s, ARENA))
        })
        .collect()
}

#[test]
fn reference_reads_the_specification_like_the_engine_on_a_still_group() {
    // All weights zero: outputs tanh(0) = 0, nobody accelerates, the agents never move.
    let s = paper_settings(10, Precision::F64);
    let init = InitialState::random(&s, ARENA, 1);
    let genome = vec![0.0; s.genome_len()];
    let reference = reference_simulation(&genome, &init, &s, ARENA);
    let fast = simulate(&genome, &init, &s).unwrap();
    assert_eq!(fast, Trial { name: "simulation".into(), ..reference.clone() });
    assert_eq!(reference.frame(9), (init.x.as_slice(), init.y.as_slice()));
}

#[test]
fn f64_engine_is_within_1e6_m_of_the_reference_over_30_steps() {
    let worst = deviations_over(30, Precision::F64, 40).into_iter().fold(0.0, f64::max);
    eprintln!("f64: worst deviation over 30 steps {worst:e} m");
    assert!(worst < 1e-6, "worst deviation {worst:e} m");
}

#[test]
fn f32_engine_is_within_1e4_m_of_the_reference_over_30_steps() {
    let worst = deviations_over(30, Precision::F32, 40).into_iter().fold(0.0, f64::max);
    eprintln!("f32: worst deviation over 30 steps {worst:e} m");
    assert!(worst < 1e-4, "worst deviation {worst:e} m");
}

/// The metrics defaults of docs/model.md section 3.
fn paper_metrics() -> MetricsSettings {
    paper().metrics
}

/// Similarity of two histograms; two empty ones are alike, an empty and a full one are not.
fn histogram_similarity(a: &Histogram, b: &Histogram) -> f64 {
    match (a.frequencies(), b.frequencies()) {
        (Some(fa), Some(fb)) => similarity(&fa, &fb),
        (None, None) => 1.0,
        _ => 0.0,
    }
}

/// Mean over genomes of `(I_D, I_L, I_P, I_E)` between the histograms of `left(k)` and
/// `right(k)` over 2000 steps.
fn mean_similarities(
    s: &SimSettings,
    cases: u64,
    pair: impl Fn(&Vec<f64>, u64) -> (Trial, Trial),
) -> [f64; 4] {
    let metrics = paper_metrics();
    let mut sums = [0.0; 4];
    for k in 0..cases {
        let (left, right) = pair(&random_genome(s, 500 + k), k);
        let (a, b) = (histograms(&left, &metrics).unwrap(), histograms(&right, &metrics).unwrap());
        for (sum, metric) in sums.iter_mut().zip(Metric::FEATURES) {
            *sum += histogram_similarity(&a[metric], &b[metric]);
        }
    }
    sums.map(|sum| sum / cases as f64)
}

#[test]
fn f32_engine_histograms_match_the_reference_over_2000_steps() {
    // Over 2000 steps a chaotic trajectory of the f32 engine departs from the f64 reference (a
    // 1e-7 difference doubles every few steps), so the trajectories are compared as the metrics
    // see them. The honest yardstick is the reference against itself from another initial
    // state of the same genome: the engine must be as close to the reference as the reference
    // is to itself, up to the noise of 12 genomes (0.03 on a mean similarity).
    //
    // Measured (I_D, I_L, I_P, I_E): engine vs reference 0.89 0.95 0.86 0.67; reference vs
    // itself 0.79 0.91 0.71 0.38; a different genome 0.49 0.45 0.56 0.16, so an engine with
    // the wrong dynamics fails; every 7th weight off by 0.05 gives 0.76 0.90 0.70 0.49, at the
    // edge (the 30-step test catches such errors long before).
    let s = paper_settings(2001, Precision::F32);
    let cases = 12;
    let engine_vs_reference = mean_similarities(&s, cases, |genome, k| {
        let init = InitialState::random(&s, ARENA, 20_000 + k);
        let fast = simulate(genome, &init, &s).unwrap();
        (fast, reference_simulation(genome, &init, &s, ARENA))
    });
    let reference_vs_itself = mean_similarities(&s, cases, |genome, k| {
        let init = InitialState::random(&s, ARENA, 20_000 + k);
        let other = InitialState::random(&s, ARENA, 30_000 + k);
        (
            reference_simulation(genome, &other, &s, ARENA),
            reference_simulation(genome, &init, &s, ARENA),
        )
    });
    eprintln!("engine vs reference {engine_vs_reference:.4?}, reference vs itself {reference_vs_itself:.4?}");
    for (key, (engine, itself)) in
        ["D", "L", "P", "E"].iter().zip(engine_vs_reference.iter().zip(&reference_vs_itself))
    {
        assert!(
            *engine >= itself - 0.03,
            "I_{key}: engine vs reference {engine:.4}, reference vs itself {itself:.4}"
        );
    }
}
