//! Sanity of the reference fish models (docs/model.md section 9): their speeds, thigmotaxis and
//! cohesion, each against the same model with the responsible terms switched off; the figures
//! that section 9.2 states for burst-and-coast; and the turning walker of section 9.3 kept byte
//! for byte.

use crate::common;

use shoal::data::synth::{simulate_fish, FishModel, SynthSettings, TurningWalkerParams};
use shoal::data::{Arena, Trial};

const ARENA: Arena = Arena { width: 1.0, height: 1.0 };
const FPS: f64 = 15.0;

/// Figures of a set of trials, computed as docs/model.md section 2 defines the quantities.
#[derive(Debug)]
struct Figures {
    median_speed: f64,
    near_wall_fraction: f64,
    mean_nearest_neighbour: f64,
    mean_inter_individual: f64,
    mean_polarisation: f64,
    /// Share of the positions in the quadrant of the corner (0, 0).
    refuge_quadrant_fraction: f64,
    /// Share of the positions within 0.25 m of the corner (0, 0).
    refuge_corner_fraction: f64,
    /// Share of the frames (after an agent's first speed) where its speed rises.
    speed_rise_fraction: f64,
}

fn figures(trials: &[Trial]) -> Figures {
    let mut speeds = Vec::new();
    let (mut near_wall, mut positions) = (0usize, 0usize);
    let (mut nearest_sum, mut pair_sum, mut pairs) = (0.0, 0.0, 0usize);
    let (mut polarisation_sum, mut polarised_frames) = (0.0, 0usize);
    let (mut quadrant, mut corner, mut rises, mut speed_pairs) = (0usize, 0usize, 0usize, 0usize);
    for trial in trials {
        let n = trial.n_agents;
        let mut previous_speed = vec![f64::NAN; n];
        for t in 0..trial.n_frames() {
            let (xs, ys) = trial.frame(t);
            for i in 0..n {
                positions += 1;
                if ARENA.wall_distance(xs[i], ys[i]) < 0.1 {
                    near_wall += 1;
                }
                if xs[i] < 0.5 * ARENA.width && ys[i] < 0.5 * ARENA.height {
                    quadrant += 1;
                }
                if xs[i].hypot(ys[i]) < 0.25 {
                    corner += 1;
                }
                let mut nearest = f64::INFINITY;
                for j in (0..n).filter(|&j| j != i) {
                    let d = (xs[i] - xs[j]).hypot(ys[i] - ys[j]);
                    nearest = nearest.min(d);
                    if j > i {
                        pair_sum += d;
                        pairs += 1;
                    }
                }
                nearest_sum += nearest;
            }
            if t + 1 < trial.n_frames() {
                let (next_xs, next_ys) = trial.frame(t + 1);
                let (mut sum_cos, mut sum_sin, mut all_move) = (0.0, 0.0, true);
                for i in 0..n {
                    let (vx, vy) = ((next_xs[i] - xs[i]) * FPS, (next_ys[i] - ys[i]) * FPS);
                    let speed = vx.hypot(vy);
                    speeds.push(speed);
                    if !previous_speed[i].is_nan() {
                        speed_pairs += 1;
                        rises += usize::from(speed > previous_speed[i]);
                    }
                    previous_speed[i] = speed;
                    all_move &= speed >= 0.001;
                    sum_cos += vx / speed;
                    sum_sin += vy / speed;
                }
                if all_move {
                    polarisation_sum += sum_cos.hypot(sum_sin) / n as f64;
                    polarised_frames += 1;
                }
            }
        }
    }
    speeds.sort_by(f64::total_cmp);
    Figures {
        median_speed: speeds[speeds.len() / 2],
        near_wall_fraction: near_wall as f64 / positions as f64,
        mean_nearest_neighbour: nearest_sum / positions as f64,
        mean_inter_individual: pair_sum / pairs as f64,
        mean_polarisation: polarisation_sum / polarised_frames as f64,
        refuge_quadrant_fraction: quadrant as f64 / positions as f64,
        refuge_corner_fraction: corner as f64 / positions as f64,
        speed_rise_fraction: rises as f64 / speed_pairs as f64,
    }
}

fn run(settings: &SynthSettings) -> Figures {
    let trials: Vec<Trial> =
        (0..settings.trials).map(|k| simulate_fish(settings, ARENA, FPS, k)).collect();
    figures(&trials)
}

/// The figures of each trial on its own.
fn per_trial(settings: &SynthSettings) -> Vec<Figures> {
    (0..settings.trials).map(|k| figures(&[simulate_fish(settings, ARENA, FPS, k)])).collect()
}

fn turning_walker(trials: usize, frames: usize) -> SynthSettings {
    let model = FishModel::TurningWalker(TurningWalkerParams::default());
    SynthSettings { trials, frames, model, ..SynthSettings::default() }
}

fn burst_and_coast(trials: usize, frames: usize) -> SynthSettings {
    SynthSettings { trials, frames, ..SynthSettings::default() }
}

/// The same settings with the gammas changed by `f(gamma_wall, gamma_att, gamma_rep, gamma_ali)`.
fn with_gammas(
    mut s: SynthSettings,
    f: fn(&mut f64, &mut f64, &mut f64, &mut f64),
) -> SynthSettings {
    match &mut s.model {
        FishModel::TurningWalker(p) => {
            f(&mut p.gamma_wall, &mut p.gamma_att, &mut p.gamma_rep, &mut p.gamma_ali)
        }
        FishModel::BurstAndCoast(p) => {
            f(&mut p.gamma_wall, &mut p.gamma_att, &mut p.gamma_rep, &mut p.gamma_ali)
        }
    }
    s
}

fn without_social(s: SynthSettings) -> SynthSettings {
    with_gammas(s, |_, a, r, al| (*a, *r, *al) = (0.0, 0.0, 0.0))
}

fn without_wall_and_social(s: SynthSettings) -> SynthSettings {
    with_gammas(without_social(s), |w, _, _, _| *w = 0.0)
}

#[test]
fn turning_walker_median_speed_is_near_seven_centimetres_per_second() {
    let f = run(&turning_walker(3, 3000));
    assert!((f.median_speed - 0.07).abs() < 0.2 * 0.07, "{f:?}");
}

/// Burst-and-coast without its refuge: kicks the same everywhere.
fn without_refuge(mut s: SynthSettings) -> SynthSettings {
    if let FishModel::BurstAndCoast(p) = &mut s.model {
        (p.refuge_wait, p.refuge_speed) = (1.0, 1.0);
    }
    s
}

/// The turning walker's wall term makes it follow the walls. (Burst-and-coast's does not: its
/// kicks turn it by 0.6 rad on average, so without the refuge it spends 37 % of the time within
/// 0.1 m of a wall, with or without the wall term, against 36 % for a uniform presence; its
/// time near the walls, 54 % in section 9.2, is the refuge corner's.)
#[test]
fn wall_term_keeps_the_turning_walker_near_the_walls() {
    let with_wall = run(&turning_walker(3, 3000));
    let unbiased = run(&without_wall_and_social(turning_walker(3, 3000)));
    assert!(
        with_wall.near_wall_fraction > 1.2 * unbiased.near_wall_fraction,
        "{with_wall:?} vs {unbiased:?}"
    );
}

#[test]
fn the_refuge_keeps_burst_and_coast_fish_in_its_corner_and_near_the_walls() {
    let refuge = run(&burst_and_coast(3, 3000));
    let none = run(&without_refuge(burst_and_coast(3, 3000)));
    assert!(
        refuge.refuge_corner_fraction > 2.0 * none.refuge_corner_fraction
            && refuge.near_wall_fraction > none.near_wall_fraction + 0.1,
        "{refuge:?} vs {none:?}"
    );
}

#[test]
fn social_terms_bring_fish_together_and_align_them() {
    for settings in [turning_walker(3, 3000), burst_and_coast(3, 3000)] {
        let social = run(&settings);
        let asocial = run(&without_social(settings));
        assert!(
            social.mean_nearest_neighbour < 0.8 * asocial.mean_nearest_neighbour,
            "{social:?} vs {asocial:?}"
        );
        assert!(social.mean_polarisation > asocial.mean_polarisation, "{social:?} vs {asocial:?}");
        assert!(
            social.mean_inter_individual < asocial.mean_inter_individual,
            "{social:?} vs {asocial:?}"
        );
    }
}

/// One figure of section 9.2: the mean over the trials of its value per trial, against the mean
/// that section 9.2 states for its independent implementation (and the range over its trials,
/// where it gives one).
///
/// The tolerance is derived from the trials themselves: the stated mean must lie within 3
/// standard errors (the trials' standard deviation over sqrt(trials)) of ours, since both are
/// means of independent groups drawn from the same model with other random numbers. Groups
/// differ a lot (near-wall time 0.44 to 0.76 over 24 trials, refuge corner 0.19 to 0.65), so 8
/// trials, as section 9.2 used, leave a standard error of 3 to 4 points on those and a test at 3
/// of them could not tell a model 10 points off; 24 trials of 9 000 frames (seeds 0 .. 23)
/// halve it. Our mean must also lie in the stated range over trials.
fn check_figure(name: &str, ours: &[f64], stated: f64, range: Option<(f64, f64)>) -> String {
    let n = ours.len() as f64;
    let mean = ours.iter().sum::<f64>() / n;
    let sd = (ours.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let tolerance = 3.0 * sd / n.sqrt();
    let mut failures = String::new();
    if (mean - stated).abs() > tolerance {
        failures += &format!("{name}: mean {mean:.4} is {stated} +- {tolerance:.4}? no\n");
    }
    if let Some((lo, hi)) = range {
        if !(lo..=hi).contains(&mean) {
            failures += &format!("{name}: mean {mean:.4} outside the stated range {lo} .. {hi}\n");
        }
    }
    failures
}

#[test]
fn burst_and_coast_gives_the_figures_of_section_9_2() {
    let mut settings = burst_and_coast(24, 9000);
    settings.drop_fraction = 0.0;
    settings.noise_sd = 0.0;
    let trials = per_trial(&settings);
    let of = |f: fn(&Figures) -> f64| trials.iter().map(f).collect::<Vec<f64>>();
    let failures = [
        check_figure("median speed", &of(|f| f.median_speed), 0.052, Some((0.021, 0.078))),
        check_figure("near a wall", &of(|f| f.near_wall_fraction), 0.54, Some((0.46, 0.62))),
        check_figure(
            "refuge quadrant",
            &of(|f| f.refuge_quadrant_fraction),
            0.53,
            Some((0.32, 0.77)),
        ),
        check_figure("refuge corner", &of(|f| f.refuge_corner_fraction), 0.39, Some((0.24, 0.64))),
        check_figure("nearest neighbour", &of(|f| f.mean_nearest_neighbour), 0.16, None),
        check_figure("polarisation", &of(|f| f.mean_polarisation), 0.46, None),
        check_figure("speed rises", &of(|f| f.speed_rise_fraction), 0.10, Some((0.07, 0.12))),
    ]
    .concat();
    assert!(failures.is_empty(), "{failures}{trials:#?}");
    // The refuge is what a uniform presence does not give: 25 % and 5 %.
    let all = run(&settings);
    assert!(all.refuge_quadrant_fraction > 0.4 && all.refuge_corner_fraction > 0.25, "{all:?}");
    // And the kicks are what the turning walker does not have: its speed rises on half the frames.
    let walker = run(&turning_walker(3, 3000));
    assert!((walker.speed_rise_fraction - 0.5).abs() < 0.03, "{walker:?}");
}

/// 64-bit FNV-1a of `bytes`, to compare files with a golden value.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes
        .iter()
        .fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3))
}

/// The raw files of the turning walker, byte for byte as before burst-and-coast existed: their
/// FNV-1a hashes and sizes from the release binary of the commit before (fc09efc), run with
/// `--set synth.trials=2 --set synth.frames=300 synth`.
#[test]
fn turning_walker_raw_files_are_unchanged() {
    let p = common::Project::with_config("");
    let sets = ["synth.model.kind=turning-walker", "synth.trials=2", "synth.frames=300"];
    let mut args: Vec<&str> = sets.iter().flat_map(|s| ["--set", s]).collect();
    args.push("synth");
    p.shoal(&args).ok();
    for (file, hash, size) in [
        ("trial-00/attributes.json", 0xd23c_894c_9291_ce4b, 688),
        ("trial-00/trajectories.csv", 0x45e6_e4f9_5119_e3ee, 25905),
        ("trial-01/attributes.json", 0xdd01_faec_297d_8671, 690),
        ("trial-01/trajectories.csv", 0xbb36_5ad6_121e_8eee, 24543),
    ] {
        let bytes = std::fs::read(p.path("raw/synthetic").join(file)).unwrap();
        assert_eq!((fnv1a(&bytes), bytes.len()), (hash, size), "{file}");
    }
}

/// The figures of both kinds at docs/model.md's settings, printed for the report:
/// `cargo test --release --test integration synth_sanity -- --ignored --nocapture`.
#[test]
#[ignore = "prints the figures compared with docs/model.md section 9; run on demand"]
fn reference_figures_at_model_md_settings() {
    let mut paper = burst_and_coast(8, 9000);
    (paper.drop_fraction, paper.noise_sd) = (0.0, 0.0);
    println!("burst-and-coast, 8 x 9000:  {:?}", run(&paper));
    let full = run(&turning_walker(3, 6000));
    let asocial = run(&without_social(turning_walker(3, 6000)));
    let neither = run(&without_wall_and_social(turning_walker(3, 6000)));
    println!("turning walker:        {full:?}");
    println!("without social terms:  {asocial:?}");
    println!("without wall + social: {neither:?}");
    assert!(full.near_wall_fraction > neither.near_wall_fraction);
}
