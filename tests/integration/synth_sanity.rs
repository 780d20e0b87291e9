//! Sanity of the reference fish model (docs/model.md section 9): its speeds, thigmotaxis and
//! cohesion, each against the same model with the responsible terms switched off.

use shoal::data::synth::{simulate_fish, SynthSettings};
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
}

fn figures(trials: &[Trial]) -> Figures {
    let mut speeds = Vec::new();
    let (mut near_wall, mut positions) = (0usize, 0usize);
    let (mut nearest_sum, mut pair_sum, mut pairs) = (0.0, 0.0, 0usize);
    let (mut polarisation_sum, mut polarised_frames) = (0.0, 0usize);
    for trial in trials {
        let n = trial.n_agents;
        for t in 0..trial.n_frames() {
            let (xs, ys) = trial.frame(t);
            for i in 0..n {
                positions += 1;
                if ARENA.wall_distance(xs[i], ys[i]) < 0.1 {
                    near_wall += 1;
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
    }
}

fn run(settings: &SynthSettings) -> Figures {
    let trials: Vec<Trial> =
        (0..settings.trials).map(|k| simulate_fish(settings, ARENA, FPS, k)).collect();
    figures(&trials)
}

fn settings(trials: usize, frames: usize) -> SynthSettings {
    SynthSettings { trials, frames, ..SynthSettings::default() }
}

fn without_social(mut s: SynthSettings) -> SynthSettings {
    s.model.gamma_att = 0.0;
    s.model.gamma_rep = 0.0;
    s.model.gamma_ali = 0.0;
    s
}

fn without_wall_and_social(s: SynthSettings) -> SynthSettings {
    let mut s = without_social(s);
    s.model.gamma_wall = 0.0;
    s
}

#[test]
fn median_speed_is_near_seven_centimetres_per_second() {
    let f = run(&settings(3, 3000));
    assert!((f.median_speed - 0.07).abs() < 0.2 * 0.07, "{f:?}");
}

#[test]
fn wall_term_keeps_fish_near_the_walls() {
    let with_wall = run(&settings(3, 3000));
    let unbiased = run(&without_wall_and_social(settings(3, 3000)));
    assert!(
        with_wall.near_wall_fraction > 1.2 * unbiased.near_wall_fraction,
        "{with_wall:?} vs {unbiased:?}"
    );
}

#[test]
fn social_terms_bring_fish_together_and_align_them() {
    let social = run(&settings(3, 3000));
    let asocial = run(&without_social(settings(3, 3000)));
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

/// The figures at docs/model.md's reference settings (3 trials of 6000 frames), printed for the
/// report: `cargo test --test synth_sanity -- --ignored --nocapture`.
#[test]
#[ignore = "prints the figures compared with docs/model.md section 9; run on demand"]
fn reference_figures_at_model_md_settings() {
    let full = run(&settings(3, 6000));
    let asocial = run(&without_social(settings(3, 6000)));
    let neither = run(&without_wall_and_social(settings(3, 6000)));
    println!("model:                 {full:?}");
    println!("without social terms:  {asocial:?}");
    println!("without wall + social: {neither:?}");
    assert!(full.near_wall_fraction > neither.near_wall_fraction);
}
