//! Mixed groups of robots and recorded fish: does a robot driven by a calibrated controller blend
//! into a group of real fish?
//!
//! In a recorded trial of N fish, K fish are removed (the first K by index) and K robots take
//! their place, each starting where its fish was at the first frame, with that fish's heading and
//! speed (clamped to `v_max`) and no angular speed. The robots run the controller of docs/model.md
//! section 5 in the engine that calibrated it; the N - K recorded fish are replayed as they were
//! (an open loop: a recording cannot react). The robots' inputs see the fish and each other.
//!
//! A replayed fish's state at frame t, as the robots' inputs read it, comes from its recorded
//! track by backward differences (the way a simulated agent's speed and heading at frame t are
//! those of its last step): speed `|p(t) - p(t-1)| * fps`, heading the direction of that step,
//! kept from the last step of at least `s_min` (docs/model.md section 2) below it; frame 0 uses the
//! first step, and a fish that never moves has heading 0.
//!
//! [`compare`] then scores the mixed group and the recording against a Control reference, and
//! sets the robots' own distributions (distance to the nearest fish, wall distance, linear speed,
//! angular speed) beside the fish's, with the same Hellinger similarity (docs/model.md section 4).

use crate::data::trial::{Arena, Trial};
use crate::error::{DataError, Error, Result};
use crate::metrics::{self, quantities, BinSpec, Histogram, MetricsSettings, Reference, Scores};
use crate::sim::engine::Engine;
use crate::sim::mlp::{Mlp, MlpLayout};
use crate::sim::real::Real;
use crate::sim::state::InitialState;
use crate::sim::{CheckedSim, Precision, SimSettings};

/// A recorded trial with K fish replaced by robots.
#[derive(Debug, Clone, PartialEq)]
pub struct MixedGroup {
    /// The mixed group: the recording's N agents, the robots in the slots of the fish they
    /// replace, with the recording's name, fps and arena.
    pub trial: Trial,
    /// Agent indices of the robots (0 .. K).
    pub robots: Vec<usize>,
}

/// Checks that a mixed group of `robots` robots fits `recording` and `genome`: the trial as
/// [`check_trial`] says, and a genome with 4N inputs and `settings.hidden` hidden units.
pub fn check(
    genome: &[f64],
    recording: &Trial,
    robots: usize,
    settings: &SimSettings,
) -> Result<()> {
    check_trial(recording, robots)?;
    let n = recording.n_agents;
    let expected = MlpLayout::new(4 * n, settings.hidden).genome_len();
    if genome.len() != expected {
        return Err(Error::Data(DataError::file(
            "genome",
            format!(
                "has {} values, but trial `{}` has {n} agents: 4N = {} inputs and {} hidden \
                 units need {expected} (was it calibrated for another group size?)",
                genome.len(),
                recording.name,
                4 * n,
                settings.hidden
            ),
        )));
    }
    Ok(())
}

/// Checks that `recording` can hold `robots` robots: at least one robot, at least one recorded
/// fish left (N >= K + 1) and at least two frames. Errors name the trial.
pub fn check_trial(recording: &Trial, robots: usize) -> Result<()> {
    let n = recording.n_agents;
    if robots == 0 {
        return Err(Error::Usage("--robots: expected at least 1 robot, got 0".into()));
    }
    if n < robots + 1 {
        return Err(Error::Data(DataError::file(
            &recording.name,
            format!(
                "has {n} fish, fewer than the {} needed for {robots} robot(s) and at least one \
                 recorded fish (K + 1)",
                robots + 1
            ),
        )));
    }
    if recording.n_frames() < 2 {
        return Err(Error::Data(DataError::file(
            &recording.name,
            format!("has {} frame(s); a mixed group needs at least 2", recording.n_frames()),
        )));
    }
    Ok(())
}

/// Replaces the first `robots` fish of `recording` by robots driven by `genome` (see the module
/// documentation), in the precision of `sim`, whose `agents` and `frames` (and the arena and
/// frame rate) are taken from the recording: those settings are checked as a new value
/// ([`SimSettings::check`]). The recording must be complete (no NaN; the clean stage makes it so).
pub fn mixed_group(
    genome: &[f64],
    recording: &Trial,
    robots: usize,
    sim: &CheckedSim,
    s_min: f64,
) -> Result<MixedGroup> {
    check(genome, recording, robots, sim)?;
    if recording.x.iter().chain(&recording.y).any(|v| !v.is_finite()) {
        return Err(Error::Data(DataError::file(
            &recording.name,
            "has missing positions; clean it first (shoal import, or the clean stage)",
        )));
    }
    let n = recording.n_agents;
    let settings =
        SimSettings { agents: n, frames: recording.n_frames(), ..sim.settings().clone() }
            .check(recording.arena, recording.fps)?;
    let mlp = Mlp::new(genome, settings.layout())?;
    let replay = Replay::new(recording, s_min);
    let mut init = InitialState {
        x: Vec::with_capacity(n),
        y: Vec::with_capacity(n),
        heading: Vec::with_capacity(n),
        speed: Vec::with_capacity(n),
        angular_speed: Vec::with_capacity(n),
    };
    for i in 0..n {
        let [x, y, heading, speed, angular_speed] = replay.state(0, i);
        let (x, y) = (x.clamp(0.0, recording.arena.width), y.clamp(0.0, recording.arena.height));
        let robot = i < robots;
        init.x.push(x);
        init.y.push(y);
        init.heading.push(heading);
        init.speed.push(if robot { speed.min(settings.v_max) } else { speed });
        init.angular_speed.push(if robot { 0.0 } else { angular_speed });
    }
    let trial = match settings.precision {
        Precision::F32 => run::<f32>(&mlp, &init, &settings, recording, &replay, robots),
        Precision::F64 => run::<f64>(&mlp, &init, &settings, recording, &replay, robots),
    };
    Ok(MixedGroup { trial, robots: (0..robots).collect() })
}

fn run<R: Real>(
    mlp: &Mlp<'_>,
    init: &InitialState,
    settings: &SimSettings,
    recording: &Trial,
    replay: &Replay,
    robots: usize,
) -> Trial {
    let n = settings.agents;
    let mut engine = Engine::<R, 1>::new(settings, recording.arena, recording.fps);
    engine.load(0, mlp, init);
    let mut trial = Trial::new(recording.name.clone(), recording.fps, recording.arena, n);
    let (mut xs, mut ys) = (vec![0.0; n], vec![0.0; n]);
    engine.positions(0, &mut xs, &mut ys);
    let (rx, ry) = recording.frame(0);
    xs[robots..].copy_from_slice(&rx[robots..]);
    ys[robots..].copy_from_slice(&ry[robots..]);
    trial.push_frame(&xs, &ys);
    for t in 1..settings.frames {
        // Everyone's inputs come from frame t - 1; the fish's own moves are then overwritten by
        // the recording (the engine moves them too, which costs less than a second code path).
        engine.step();
        for i in robots..n {
            engine.set_agent_state(i, 0, replay.state(t, i));
        }
        engine.positions(0, &mut xs, &mut ys);
        // The fish's recorded positions as they are, not as the engine's precision holds them.
        let (rx, ry) = recording.frame(t);
        xs[robots..].copy_from_slice(&rx[robots..]);
        ys[robots..].copy_from_slice(&ry[robots..]);
        trial.push_frame(&xs, &ys);
    }
    trial
}

/// The replayed fish's states `[x, y, heading, speed, angular_speed]`, frame by frame.
struct Replay {
    n: usize,
    states: Vec<[f64; 5]>,
}

impl Replay {
    #[allow(clippy::needless_range_loop)] // `i` indexes the recording, the steps and the headings
    fn new(recording: &Trial, s_min: f64) -> Replay {
        let n = recording.n_agents;
        let frames = recording.n_frames();
        let fps = recording.fps;
        let step = |t: usize, i: usize| {
            let k = t * n + i;
            let dx = recording.x[k + n] - recording.x[k];
            let dy = recording.y[k + n] - recording.y[k];
            (dx * fps, dy * fps)
        };
        // The first direction of each fish, for the frames before it first moves.
        let first_heading: Vec<f64> = (0..n)
            .map(|i| {
                (0..frames - 1)
                    .map(|t| step(t, i))
                    .find(|(vx, vy)| {
                        let s = vx.hypot(*vy);
                        s > 0.0 && s >= s_min
                    })
                    .map(|(vx, vy)| vy.atan2(vx))
                    .unwrap_or(0.0)
            })
            .collect();
        let mut states = Vec::with_capacity(frames * n);
        let mut heading = first_heading;
        for t in 0..frames {
            for i in 0..n {
                // Backward difference; frame 0 takes the first step's.
                let (vx, vy) = step(t.max(1) - 1, i);
                let speed = vx.hypot(vy);
                let previous = heading[i];
                if speed > 0.0 && speed >= s_min {
                    heading[i] = vy.atan2(vx);
                }
                let angular_speed =
                    if t == 0 { 0.0 } else { quantities::wrap(heading[i] - previous) * fps };
                let k = t * n + i;
                states.push([recording.x[k], recording.y[k], heading[i], speed, angular_speed]);
            }
        }
        Replay { n, states }
    }

    fn state(&self, t: usize, i: usize) -> [f64; 5] {
        self.states[t * self.n + i]
    }
}

/// The four distributions of [`Comparison`], in this order.
pub const QUANTITIES: [(&str, &str); 4] = [
    ("distance to the nearest fish", "m"),
    ("distance to the nearest wall", "m"),
    ("linear speed", "m/s"),
    ("angular speed", "rad/s"),
];

/// The robots' distributions beside the fish's, and the scores of both groups.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// Per trial: its name, the recording's scores and the mixed group's scores against the
    /// reference.
    pub scores: Vec<(String, Scores, Scores)>,
    /// Per quantity of [`QUANTITIES`]: the bins, the fish's histogram (every fish of every
    /// recording), the robots' (every robot of every mixed group) and their similarity
    /// `1 - H` (0 when either is empty).
    pub distributions: Vec<Distribution>,
    /// Per quantity and trial, the fish's and the robots' frequencies (for the figure's bands).
    pub per_trial: Vec<Vec<(Vec<f64>, Vec<f64>)>>,
}

/// One quantity's histograms of the fish and the robots.
#[derive(Debug, Clone, PartialEq)]
pub struct Distribution {
    /// Name of the quantity.
    pub quantity: &'static str,
    /// Its unit.
    pub unit: &'static str,
    /// Bins (those of the matching Control histogram: D, W, L, A).
    pub bins: BinSpec,
    /// Every recorded fish.
    pub fish: Histogram,
    /// Every robot.
    pub robots: Histogram,
    /// Hellinger similarity of the two frequency vectors.
    pub similarity: f64,
}

/// Scores each recording and its mixed group against `reference` (built with `metrics`), and
/// the robots' distributions against the fish's. `recordings[k]` and `groups[k]` belong together.
pub fn compare(
    recordings: &[Trial],
    groups: &[MixedGroup],
    reference: &Reference,
    metrics_settings: &MetricsSettings,
) -> Result<Comparison> {
    let bins = [
        metrics_settings.distance,
        metrics_settings.wall,
        metrics_settings.speed,
        metrics_settings.angular_speed,
    ];
    let mut scores = Vec::new();
    let mut fish: Vec<Histogram> = bins.iter().map(|b| Histogram::new(*b)).collect();
    let mut robots: Vec<Histogram> = fish.clone();
    let mut per_trial = vec![Vec::new(); bins.len()];
    for (recording, group) in recordings.iter().zip(groups) {
        let own = metrics::score(&metrics::histograms(recording, metrics_settings)?, reference);
        let mixed =
            metrics::score(&metrics::histograms(&group.trial, metrics_settings)?, reference);
        scores.push((recording.name.clone(), own, mixed));
        let all: Vec<usize> = (0..recording.n_agents).collect();
        let fish_values = agent_quantities(recording, &all, &all, metrics_settings.s_min);
        let is_robot = |i: &usize| group.robots.contains(i);
        let recorded: Vec<usize> = all.iter().copied().filter(|i| !is_robot(i)).collect();
        let robot_values =
            agent_quantities(&group.trial, &group.robots, &recorded, metrics_settings.s_min);
        for q in 0..bins.len() {
            let mut f = Histogram::new(bins[q]);
            let mut r = Histogram::new(bins[q]);
            fish_values[q].iter().for_each(|v| f.add(*v));
            robot_values[q].iter().for_each(|v| r.add(*v));
            fish_values[q].iter().for_each(|v| fish[q].add(*v));
            robot_values[q].iter().for_each(|v| robots[q].add(*v));
            let freq =
                |h: &Histogram| h.frequencies().unwrap_or_else(|| vec![f64::NAN; bins[q].bins]);
            per_trial[q].push((freq(&f), freq(&r)));
        }
    }
    let distributions = QUANTITIES
        .into_iter()
        .zip(bins)
        .zip(fish.into_iter().zip(robots))
        .map(|(((quantity, unit), bins), (fish, robots))| {
            let similarity = match (fish.frequencies(), robots.frequencies()) {
                (Some(f), Some(r)) => metrics::similarity(&f, &r),
                _ => 0.0,
            };
            Distribution { quantity, unit, bins, fish, robots, similarity }
        })
        .collect();
    Ok(Comparison { scores, distributions, per_trial })
}

/// For each agent of `focal`, over all frames: the distance to the nearest agent of `others`
/// (itself excluded), the wall distance, the linear speed and the angular speed (docs/model.md
/// section 2), in the order of [`QUANTITIES`].
fn agent_quantities(trial: &Trial, focal: &[usize], others: &[usize], s_min: f64) -> [Vec<f64>; 4] {
    let n = trial.n_agents;
    let frames = trial.n_frames();
    let mut out: [Vec<f64>; 4] = Default::default();
    for t in 0..frames {
        let (xs, ys) = trial.frame(t);
        for &i in focal {
            let nearest = others
                .iter()
                .filter(|&&j| j != i)
                .map(|&j| (xs[j] - xs[i]).hypot(ys[j] - ys[i]))
                .fold(f64::INFINITY, f64::min);
            if nearest.is_finite() {
                out[0].push(nearest);
            }
            out[1].push(trial.arena.wall_distance(xs[i], ys[i]));
        }
    }
    let speeds = quantities::speeds(trial);
    let angular = quantities::angular_speeds(trial, s_min);
    for (k, s) in speeds.iter().enumerate() {
        if focal.contains(&(k % n)) {
            out[2].push(*s);
        }
    }
    for (k, w) in angular.iter().enumerate() {
        if let Some(w) = w.filter(|_| focal.contains(&(k % n))) {
            out[3].push(w);
        }
    }
    out
}

/// The arena a mixed group runs in must be the one the controller's wall and distance inputs
/// were normalised for; this says so when they differ (the inputs are normalised by each
/// arena's own size, so the controller still runs, but it was not calibrated there).
pub fn arena_note(calibrated: Arena, trial: &Trial) -> Option<String> {
    (calibrated != trial.arena).then(|| {
        format!(
            "trial `{}` is in a {} x {} m arena; the controller was calibrated in {} x {} m \
             (its inputs are normalised by the arena's size)",
            trial.name, trial.arena.width, trial.arena.height, calibrated.width, calibrated.height
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::tests::{checked, paper_settings};

    const SQUARE: Arena = Arena { width: 1.0, height: 1.0 };

    fn genome(settings: &SimSettings) -> Vec<f64> {
        (0..settings.genome_len()).map(|k| ((k * 31 % 89) as f64 / 44.0) - 1.0).collect()
    }

    fn recording(frames: usize) -> Trial {
        // Five fish on circles, each at its own radius and pace.
        let mut trial = Trial::new("circles", 15.0, SQUARE, 5);
        for t in 0..frames {
            let (xs, ys): (Vec<f64>, Vec<f64>) = (0..5)
                .map(|i| {
                    let a = t as f64 * 0.02 * (i + 1) as f64;
                    let r = 0.1 + 0.05 * i as f64;
                    (0.5 + r * a.cos(), 0.5 + r * a.sin())
                })
                .unzip();
            trial.push_frame(&xs, &ys);
        }
        trial
    }

    #[test]
    fn recorded_fish_are_replayed_exactly_and_robots_start_in_place() {
        let settings = checked(paper_settings());
        let rec = recording(60);
        let group = mixed_group(&genome(&settings), &rec, 2, &settings, 0.001).unwrap();
        assert_eq!(group.robots, vec![0, 1]);
        assert_eq!(group.trial.n_frames(), 60);
        for t in 0..60 {
            let (xs, ys) = group.trial.frame(t);
            let (rx, ry) = rec.frame(t);
            for i in 2..5 {
                // f32 round trip of the engine's state.
                assert!((xs[i] - rx[i]).abs() < 1e-6 && (ys[i] - ry[i]).abs() < 1e-6);
            }
        }
        let (xs, _) = group.trial.frame(0);
        assert!((xs[0] - rec.x[0]).abs() < 1e-6);
        // The robots move on their own: somewhere they leave the recorded fish's tracks.
        let (xs, _) = group.trial.frame(59);
        assert!((xs[0] - rec.frame(59).0[0]).abs() > 1e-4);
    }

    #[test]
    fn replayed_states_use_backward_differences() {
        let rec = recording(10);
        let replay = Replay::new(&rec, 0.001);
        let [x, y, heading, speed, _] = replay.state(3, 4);
        let k = 3 * 5 + 4;
        let (dx, dy) = (rec.x[k] - rec.x[k - 5], rec.y[k] - rec.y[k - 5]);
        assert_eq!((x, y), (rec.x[k], rec.y[k]));
        assert!((speed - dx.hypot(dy) * 15.0).abs() < 1e-12);
        assert!((heading - dy.atan2(dx)).abs() < 1e-12);
    }

    #[test]
    fn check_rejects_too_many_robots_and_a_misfit_genome() {
        let settings = paper_settings();
        let rec = recording(5);
        let g = genome(&settings);
        let message = check(&g, &rec, 5, &settings).unwrap_err().to_string();
        assert!(message.contains("has 5 fish") && message.contains("K + 1"), "{message}");
        let message = check(&g, &rec, 0, &settings).unwrap_err().to_string();
        assert!(message.contains("at least 1 robot"), "{message}");
        let message = check(&g[..200], &rec, 1, &settings).unwrap_err().to_string();
        assert!(message.contains("has 200 values") && message.contains("need 232"), "{message}");
    }

    #[test]
    fn a_robot_that_copies_a_fish_would_score_like_it() {
        // The comparison of the recording with itself as the "mixed group": similarity 1.
        let settings = checked(paper_settings());
        let rec = recording(90);
        let metrics_settings = crate::sim::evaluate::tests::paper_metrics();
        let set = metrics::histograms(&rec, &metrics_settings).unwrap();
        let reference = Reference::from_sets(&[set]).unwrap();
        let copy = MixedGroup { trial: rec.clone(), robots: vec![0] };
        let c =
            compare(std::slice::from_ref(&rec), &[copy], &reference, &metrics_settings).unwrap();
        let (_, own, mixed) = &c.scores[0];
        assert_eq!(own, mixed);
        assert!((own.s - 1.0).abs() < 1e-12);
        // The robot is fish 0 and the fish are all five: close but not identical distributions.
        assert!(c.distributions.iter().all(|d| d.similarity > 0.0 && d.similarity <= 1.0));
        let group = mixed_group(&genome(&settings), &rec, 1, &settings, 0.001).unwrap();
        let c = compare(&[rec], &[group], &reference, &metrics_settings).unwrap();
        assert_eq!(c.distributions.len(), 4);
        assert_eq!(c.per_trial[0].len(), 1);
    }
}
