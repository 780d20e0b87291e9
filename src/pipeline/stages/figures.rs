//! Stage `figures`: the paper's figures from the artefacts, into `reports/figures/` (PNG, SVG
//! and PDF):
//! trajectories (figure 2A), presence (2B), similarity scores (3), histograms (4), convergence
//! and the CVT-MAP-Elites archive.

use super::StageId;
use crate::atomic::read_json;
use crate::config::MethodName;
use crate::config::{FigureSettings, Settings};
use crate::data::Arena;
use crate::error::{Error, Result};
use crate::figures::{self, FigureFiles};
use crate::metrics::MetricsSettings;
use crate::metrics::{HistogramSet, Metric, ScoreName};
use crate::pipeline::artefacts::{
    clean_trials, eval_dir, evaluated_inputs, evaluated_runs, mixed_dir, read_best,
    read_clean_trial, read_group, run_dir, ControlScores, MixedArtefact, StatsArtefact,
    SummaryKind, TestKind, CONTROL, FIGURES, GROUPS, MIXED_TRACKS,
};
use crate::pipeline::lock::Lock;
use crate::pipeline::table::{ColumnData, Table};
use crate::pipeline::{Context, Project, StageDef, Unit, UnitId};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The figures stage.
pub struct Figures;

/// The stages of the generalisation gap: summary kind of the stats artefact, and label.
pub const GAP_STAGES: [(SummaryKind, &str); 4] = [
    (SummaryKind::CalibrationS, "calibration"),
    (SummaryKind::ReevaluatedS, "re-evaluated"),
    (SummaryKind::FreshS, "fresh seeds"),
    (SummaryKind::HeldoutS, "held-out trials"),
];

/// The run of `method` whose best reached the highest S, re-evaluated where it was
/// (`calibrate.reevaluate`), else in calibration (the lowest seed on ties).
pub fn best_run(ctx: &Project, runs: u64, method: MethodName) -> Result<u64> {
    let mut best = (0, f64::NEG_INFINITY);
    for seed in 0..runs {
        let s = read_best(&run_dir(ctx, method, seed).join("best.json"))?.selection_score();
        if s > best.1 {
            best = (seed, s);
        }
    }
    Ok(best.0)
}

fn column_f64<'a>(table: &'a Table, name: &str, file: &Path) -> Result<&'a [f64]> {
    match table.column(name) {
        Some(ColumnData::F64(v)) => Ok(v),
        _ => Err(Error::Data(crate::DataError::file(file, format!("no float column `{name}`")))),
    }
}

fn column_u64<'a>(table: &'a Table, name: &str, file: &Path) -> Result<&'a [u64]> {
    match table.column(name) {
        Some(ColumnData::U64(v)) => Ok(v),
        _ => Err(Error::Data(crate::DataError::file(file, format!("no integer column `{name}`")))),
    }
}

/// Case labels: the Control says whether it is synthetic.
fn control_label(synthetic: bool) -> String {
    if synthetic {
        format!("{CONTROL} (synthetic)")
    } else {
        CONTROL.to_string()
    }
}

fn mean_frequencies(
    sets: &[&HistogramSet],
    pick: fn(&HistogramSet) -> &crate::metrics::Histogram,
) -> Vec<f64> {
    let freqs: Vec<Vec<f64>> = sets.iter().filter_map(|h| pick(h).frequencies()).collect();
    let len = freqs.first().map(Vec::len).unwrap_or(0);
    let mut mean = vec![0.0; len];
    for f in &freqs {
        for (m, v) in mean.iter_mut().zip(f) {
            *m += v / freqs.len() as f64;
        }
    }
    mean
}

/// The settings the figures stage reads.
#[derive(Serialize)]
pub struct FiguresInputs<'s> {
    figures: &'s FigureSettings,
    metrics: &'s MetricsSettings,
    arena: &'s Arena,
    fps: &'s f64,
    methods: &'s [MethodName],
    runs: &'s u64,
    mixed_robots: &'s usize,
    /// The agents of a simulated trial (figure 1 picks one agent of the trajectories).
    sim_agents: &'s usize,
    /// Whether the Control is the synthetic one (the figures say so).
    synthetic_control: bool,
}

impl StageDef for Figures {
    type Inputs<'s> = FiguresInputs<'s>;

    fn id(&self) -> StageId {
        StageId::Figures
    }

    fn about(&self) -> &'static str {
        "draw the paper's figures into reports/figures (PNG and SVG)"
    }

    fn version(&self) -> u32 {
        2
    }

    fn upstream(&self) -> &'static [StageId] {
        &[
            StageId::Clean,
            StageId::Metrics,
            StageId::Calibrate,
            StageId::Evaluate,
            StageId::Mixed,
            StageId::Stats,
        ]
    }

    fn units(&self, ctx: &Context, lock: &Lock) -> Result<Vec<(UnitId, Vec<PathBuf>)>> {
        let c = &ctx.settings.calibrate;
        let mut inputs = evaluated_inputs(ctx, &c.methods, c.runs);
        inputs.push(StatsArtefact::path(ctx));
        inputs.push(ctx.stage_dir(StageId::Metrics).join("histograms.json"));
        inputs.extend(clean_trials(ctx, lock).into_iter().take(1));
        for &m in &c.methods {
            for seed in 0..c.runs {
                inputs.push(run_dir(ctx, m, seed).join("history.parquet"));
                inputs.push(eval_dir(ctx, m, seed).join("histograms.json"));
                inputs.push(eval_dir(ctx, m, seed).join("trajectories.parquet"));
                if m == MethodName::CVT_MAP_ELITES {
                    inputs.push(run_dir(ctx, m, seed).join("archive.parquet"));
                }
            }
        }
        if ctx.settings.mixed.enabled() {
            for &m in &c.methods {
                inputs.push(MixedArtefact::path(ctx, m));
                inputs.push(mixed_dir(ctx, m).join(format!("{}.parquet", GROUPS)));
            }
        }
        Ok(vec![(UnitId::whole(StageId::Figures), inputs)])
    }

    fn inputs<'s>(&self, s: &'s Settings, _id: &UnitId) -> Result<FiguresInputs<'s>> {
        Ok(FiguresInputs {
            figures: &s.figures,
            metrics: &s.metrics,
            arena: &s.arena,
            fps: &s.fps,
            methods: &s.calibrate.methods,
            runs: &s.calibrate.runs,
            mixed_robots: &s.mixed.robots,
            sim_agents: &s.sim.agents,
            synthetic_control: s.control_is_synthetic(),
        })
    }

    fn run(
        &self,
        ctx: &Project,
        s: &FiguresInputs<'_>,
        _unit: &Unit,
        lock: &Lock,
    ) -> Result<Vec<PathBuf>> {
        let (arena, fps, runs) = (*s.arena, *s.fps, *s.runs);
        let dir = ctx.reports().join("figures");
        let control = control_label(s.synthetic_control);
        let methods = s.methods;
        let mut files: Vec<FigureFiles> = Vec::new();

        // 1. Trajectories.
        let frames = (s.figures.trajectory_seconds * fps).round().max(2.0) as usize;
        let agent = s.figures.trajectory_agent;
        let first_clean = clean_trials(ctx, lock)
            .into_iter()
            .next()
            .ok_or_else(|| Error::Other("figures: no cleaned Control trial".into()))?;
        let trial = read_clean_trial(&first_clean, fps, arena)?;
        let agent_path = |xs: &[f64], ys: &[f64], n: usize, t_max: usize| -> (Vec<f64>, Vec<f64>) {
            let t_max = t_max.min(xs.len() / n);
            (
                (0..t_max).map(|t| xs[t * n + agent.min(n - 1)]).collect(),
                (0..t_max).map(|t| ys[t * n + agent.min(n - 1)]).collect(),
            )
        };
        let (xs, ys) = agent_path(&trial.x, &trial.y, trial.n_agents, frames);
        let mut cases =
            vec![figures::TrajectoryCase { label: format!("{control}: {}", trial.name), xs, ys }];
        for &m in methods {
            let run = best_run(ctx, runs, m)?;
            let path = eval_dir(ctx, m, run).join("trajectories.parquet");
            let table = Table::read_parquet(&path)?;
            let trial_col = column_u64(&table, "trial", &path)?;
            let n = *s.sim_agents;
            let rows = trial_col.iter().take_while(|&&t| t == 0).count();
            let (x, y) = (column_f64(&table, "x", &path)?, column_f64(&table, "y", &path)?);
            let (xs, ys) = agent_path(&x[..rows], &y[..rows], n, frames);
            cases.push(figures::TrajectoryCase { label: format!("{m} (run {run})"), xs, ys });
        }
        files.push(figures::trajectories(
            &dir,
            FIGURES[0].0,
            &figures::TrajectoriesInput {
                title: format!(
                    "Trajectories: {:.0} s of agent {agent}",
                    s.figures.trajectory_seconds
                ),
                arena,
                cases,
            },
        )?);

        // Histograms of the Control and of every method's evaluated trials.
        let control_sets: Vec<HistogramSet> =
            read_json(&ctx.stage_dir(StageId::Metrics).join("histograms.json"))?;
        let mut method_sets: Vec<(MethodName, Vec<HistogramSet>)> = Vec::new();
        for &m in methods {
            let mut sets = Vec::new();
            for seed in 0..runs {
                let v: Vec<HistogramSet> =
                    read_json(&eval_dir(ctx, m, seed).join("histograms.json"))?;
                sets.extend(v);
            }
            method_sets.push((m, sets));
        }
        let all_cases: Vec<(String, Vec<&HistogramSet>)> =
            std::iter::once((control.clone(), control_sets.iter().collect()))
                .chain(method_sets.iter().map(|(m, v)| (m.to_string(), v.iter().collect())))
                .collect();

        // 2. Presence.
        files.push(figures::presence(
            &dir,
            FIGURES[1].0,
            &figures::PresenceInput {
                title: "Presence density".into(),
                arena,
                cells_x: s.metrics.presence_x,
                cells_y: s.metrics.presence_y,
                cases: all_cases
                    .iter()
                    .map(|(label, sets)| figures::PresenceCase {
                        label: label.clone(),
                        frequencies: mean_frequencies(sets, |h| &h[Metric::E]),
                    })
                    .collect(),
            },
        )?);

        // 3. Scores with significance marks against the Control.
        let stats = StatsArtefact::read(&StatsArtefact::path(ctx))?;
        let control_scores: Vec<ControlScores> =
            read_json(&ctx.stage_dir(StageId::Metrics).join("scores.json"))?;
        let evaluated = evaluated_runs(ctx, methods, runs)?;
        let keys = ScoreName::SHOWN;
        let mut score_cases = vec![figures::ScoreCase {
            label: control.clone(),
            values: keys
                .iter()
                .map(|&key| control_scores.iter().map(|c| c.scores.get(key)).collect())
                .collect(),
        }];
        for (m, runs) in &evaluated {
            score_cases.push(figures::ScoreCase {
                label: m.to_string(),
                values: keys
                    .iter()
                    .map(|&key| {
                        runs.iter().flat_map(|r| r.scores.iter().map(|s| s.get(key))).collect()
                    })
                    .collect(),
            });
        }
        // Against the Control, then between methods (as the paper's figure 3).
        let mut marks = Vec::new();
        let label =
            |group: &str| if group == CONTROL { control.clone() } else { group.to_string() };
        let groups: Vec<&str> =
            std::iter::once(CONTROL).chain(evaluated.iter().map(|(m, _)| m.as_str())).collect();
        for (i, a) in groups.iter().enumerate() {
            for b in &groups[i + 1..] {
                for key in keys {
                    if let Some(t) = stats.find(TestKind::Evaluated, key, a, b) {
                        if t.p_adjusted < stats.alpha {
                            marks.push(figures::SignificanceMark {
                                case_a: label(a),
                                case_b: label(b),
                                score: key.to_string(),
                                p: t.p_adjusted,
                            });
                        }
                    }
                }
            }
        }
        files.push(figures::scores(
            &dir,
            FIGURES[2].0,
            &figures::ScoresInput {
                title: "Similarity to the Control".into(),
                scores: keys.iter().map(|k| k.to_string()).collect(),
                cases: score_cases,
                marks,
                band: None,
            },
        )?);

        // 4. Histograms.
        let panel = |quantity: &str, unit: &str, spec: &crate::metrics::BinSpec, metric: Metric| {
            figures::HistogramPanel {
                quantity: quantity.into(),
                unit: unit.into(),
                edges: spec.edges(),
                cases: all_cases
                    .iter()
                    .map(|(label, sets)| figures::HistogramCase {
                        label: label.clone(),
                        trials: sets.iter().filter_map(|h| h[metric].frequencies()).collect(),
                    })
                    .filter(|c| !c.trials.is_empty())
                    .collect(),
            }
        };
        let m = &s.metrics;
        files.push(figures::histograms(
            &dir,
            FIGURES[3].0,
            &figures::HistogramsInput {
                title: "Behavioural metrics".into(),
                spread: figures::Spread::MinMax,
                panels: vec![
                    panel("Inter-individual distance", "m", &m.distance, Metric::D),
                    panel("Linear speed", "m/s", &m.speed, Metric::L),
                    panel("Angular speed", "rad/s", &m.angular_speed, Metric::A),
                    panel("Polarisation", "", &m.polarisation, Metric::P),
                    panel("Distance to the nearest wall", "m", &m.wall, Metric::W),
                ],
            },
        )?);

        // 5. Convergence.
        let mut conv = Vec::new();
        for &method in methods {
            let mut runs = Vec::new();
            for seed in 0..*s.runs {
                let path = run_dir(ctx, method, seed).join("history.parquet");
                let t = Table::read_parquet(&path)?;
                let evals = column_u64(&t, "evaluations", &path)?;
                let best = column_f64(&t, "best_s", &path)?;
                runs.push(
                    evals
                        .iter()
                        .zip(best)
                        .filter(|(_, b)| b.is_finite())
                        .map(|(&e, &b)| (e, b))
                        .collect(),
                );
            }
            conv.push(figures::ConvergenceMethod { label: method.to_string(), runs });
        }
        files.push(figures::convergence(
            &dir,
            FIGURES[4].0,
            &figures::ConvergenceInput { title: "Convergence".into(), methods: conv },
        )?);

        // 6. The archive of the best CVT-MAP-Elites run.
        if methods.contains(&MethodName::CVT_MAP_ELITES) {
            let run = best_run(ctx, runs, MethodName::CVT_MAP_ELITES)?;
            let path = run_dir(ctx, MethodName::CVT_MAP_ELITES, run).join("archive.parquet");
            let t = Table::read_parquet(&path)?;
            let cols = ScoreName::SHOWN
                .iter()
                .map(|c| column_f64(&t, c.name(), &path))
                .collect::<Result<Vec<_>>>()?;
            let elites = (0..t.rows())
                .map(|r| figures::Elite {
                    features: [cols[0][r], cols[1][r], cols[2][r], cols[3][r]],
                    s: cols[4][r],
                })
                .collect();
            files.push(figures::archive(
                &dir,
                FIGURES[5].0,
                &figures::ArchiveInput {
                    title: format!("CVT-MAP-Elites archive (run {run})"),
                    elites,
                },
            )?);
        }
        // 7. The generalisation gap.
        let stage_of = |kind: SummaryKind, group: &str| {
            stats
                .summaries
                .iter()
                .find(|r| r.kind == kind && r.score == ScoreName::S && r.group == group)
        };
        let shown: Vec<(SummaryKind, &str)> = GAP_STAGES
            .iter()
            .copied()
            .filter(|&(kind, _)| methods.iter().any(|m| stage_of(kind, m.as_str()).is_some()))
            .collect();
        files.push(figures::generalisation(
            &dir,
            FIGURES[6].0,
            &figures::GeneralisationInput {
                title: "Generalisation gap".into(),
                stages: shown.iter().map(|(_, label)| label.to_string()).collect(),
                methods: methods
                    .iter()
                    .map(|m| figures::GapMethod {
                        label: m.to_string(),
                        points: shown
                            .iter()
                            .map(|&(kind, _)| {
                                stage_of(kind, m.as_str()).map(|r| figures::GapPoint {
                                    median: r.summary.median,
                                    q1: r.summary.q1,
                                    q3: r.summary.q3,
                                })
                            })
                            .collect(),
                    })
                    .collect(),
            },
        )?);
        // 8. Robots among recorded fish: the first minute of each method's first mixed group.
        if *s.mixed_robots > 0 {
            let frames = (crate::report::mixed::TRACK_SECONDS * fps).round().max(2.0) as usize;
            let mut groups = Vec::new();
            let mut labels = Vec::new();
            for &m in methods {
                let artefact = MixedArtefact::read(&MixedArtefact::path(ctx, m))?;
                let first = artefact.trials.first().ok_or_else(|| {
                    Error::Other(format!("figures: the mixed stage of {m} has no recording"))
                })?;
                let path = mixed_dir(ctx, m).join(format!("{}.parquet", GROUPS));
                groups.push(read_group(&path, 0, frames, &first.trial, arena, fps)?);
                labels.push(format!("{m} (run {}): {}", artefact.run, first.trial));
            }
            files.push(crate::report::mixed::tracks_figure(&dir, MIXED_TRACKS, &groups, |k| {
                labels[k].clone()
            })?);
        }
        if ctx.shows_progress() {
            eprintln!("figures: {} figures (PNG, SVG and PDF) -> {}", files.len(), dir.display());
        }
        Ok(files.into_iter().flat_map(|f| [f.png, f.svg, f.pdf]).collect())
    }
}
