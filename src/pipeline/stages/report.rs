//! Stage `report`: `reports/report.md` and a self-contained `reports/report.html` with the
//! protocol, a results table per method, the tests, the figures and the provenance.

use super::StageId;
use crate::calibrate::CvtMapElitesSettings;
use crate::config::{CalibrateSettings, ControlSource, EvaluateSettings, Holdout, StatsSettings};
use crate::config::{MethodName, Settings};
use crate::data::synth::SynthSettings;
use crate::data::Arena;
use crate::error::Result;
use crate::metrics::ScoreName;
use crate::pipeline::artefacts::{
    HeldOutArtefact, MixedArtefact, StatsArtefact, SummaryKind, TestKind, FIGURES, MIXED_TRACKS,
};
use crate::pipeline::lock::Lock;
use crate::pipeline::{Context, Project, StageDef, Unit, UnitId};
use crate::report::{
    self, MethodRow, MixedRow, MixedSection, Protocol, Provenance, ReportData, ReportFigure,
    TestRow,
};
use crate::sim::CheckedSim;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// The report stage.
pub struct Report;

/// Hash of the effective configuration (profile applied).
pub fn config_hash(settings: &Settings) -> String {
    let text = serde_json::to_string(&settings.effective).unwrap_or_default();
    blake3::hash(text.as_bytes()).to_hex()[..16].to_string()
}

/// The mixed stage's section: per method, medians over the recordings and the robots'
/// similarities.
fn mixed_section(ctx: &Project, s: &ReportInputs<'_>) -> Result<MixedSection> {
    let median = |values: Vec<f64>| crate::numeric::median(&values);
    let mut rows = Vec::new();
    let mut quantities = Vec::new();
    let mut recordings = String::new();
    for &m in &s.calibrate.methods {
        let a = MixedArtefact::read(&MixedArtefact::path(ctx, m))?;
        quantities =
            a.distributions.iter().map(|d| format!("{} ({})", d.quantity, d.unit)).collect();
        recordings = a.recordings.clone();
        rows.push(MixedRow {
            method: m.to_string(),
            run: a.run,
            trials: a.trials.len(),
            recording_s: median(a.trials.iter().map(|t| t.recording.s).collect()),
            mixed_s: median(a.trials.iter().map(|t| t.mixed.s).collect()),
            similarities: a.distributions.iter().map(|d| d.similarity).collect(),
        });
    }
    Ok(MixedSection { robots: *s.mixed_robots, recordings, quantities, rows })
}

fn report_data(ctx: &Project, s: &ReportInputs<'_>, lock: &Lock) -> Result<ReportData> {
    let stats = StatsArtefact::read(&StatsArtefact::path(ctx))?;
    let summary = |kind: SummaryKind, score: ScoreName, group: &str| {
        stats
            .summaries
            .iter()
            .find(|r| r.kind == kind && r.score == score && r.group == group)
            .map(|r| r.summary)
    };
    let median = |score: ScoreName, group: &str| {
        summary(SummaryKind::Evaluated, score, group).map(|x| x.median).unwrap_or(f64::NAN)
    };
    let mut results = Vec::new();
    for &m in &s.calibrate.methods {
        let best = summary(SummaryKind::BestS, ScoreName::S, m.as_str());
        results.push(MethodRow {
            method: m.to_string(),
            runs: s.calibrate.runs as usize,
            best_s_median: best.as_ref().map(|b| b.median).unwrap_or(f64::NAN),
            best_s_q1: best.as_ref().map(|b| b.q1).unwrap_or(f64::NAN),
            best_s_q3: best.as_ref().map(|b| b.q3).unwrap_or(f64::NAN),
            medians: ScoreName::SHOWN.iter().map(|&n| (n, median(n, m.as_str()))).collect(),
        });
    }
    let gap = |kind: SummaryKind, group: &str| summary(kind, ScoreName::S, group).map(|x| x.median);
    let generalisation = s
        .calibrate
        .methods
        .iter()
        .filter_map(|m| {
            Some(report::GapRow {
                method: m.to_string(),
                calibration_s: gap(SummaryKind::CalibrationS, m.as_str())?,
                reevaluated_s: gap(SummaryKind::ReevaluatedS, m.as_str()),
                fresh_s: gap(SummaryKind::FreshS, m.as_str())?,
                heldout_s: gap(SummaryKind::HeldoutS, m.as_str()),
            })
        })
        .collect();
    let heldout_control = if s.holdout.enabled() {
        let held = HeldOutArtefact::read(&HeldOutArtefact::path(ctx))?;
        let values: Vec<f64> = held.scores.iter().map(|c| c.scores.s).collect();
        crate::stats::Summary::of(&values).ok().map(|x| x.median)
    } else {
        None
    };
    let tests = stats
        .tests
        .iter()
        .map(|t| TestRow {
            a: t.a.clone(),
            b: t.b.clone(),
            score: match t.kind {
                TestKind::BestS => "best S of the runs".into(),
                TestKind::Heldout => format!("{} (held-out trials)", t.score),
                TestKind::Evaluated => format!("{} (evaluated)", t.score),
            },
            u: t.test.u,
            p: t.test.p,
            family: t.family.clone(),
            p_adjusted: t.p_adjusted,
            effect_size: t.test.effect_size,
            median_a: t.test.median1,
            median_b: t.test.median2,
            method: t.test.method.as_str().to_string(),
        })
        .collect();
    let figures = FIGURES
        .iter()
        .filter(|(stem, _)| *stem != MIXED_TRACKS || *s.mixed_robots > 0)
        .filter(|(stem, _)| ctx.reports().join("figures").join(format!("{stem}.png")).is_file())
        .map(|(stem, caption)| ReportFigure {
            caption: caption.to_string(),
            path: PathBuf::from("figures").join(format!("{stem}.png")),
        })
        .collect();
    let mixed = if *s.mixed_robots > 0 { Some(mixed_section(ctx, s)?) } else { None };
    let (control, data_sources) = report::describe_control(s.control_sources, s.synth);
    let c = &s.calibrate;
    let mut budgets = vec![
        ("evaluations per run".to_string(), c.budget as u64),
        ("genomes per batch".to_string(), c.batch as u64),
        ("frames per simulated trial".to_string(), s.sim.frames as u64),
        ("fresh trials per best genome".to_string(), s.evaluate.repeats as u64),
    ];
    // The budget counts evaluations (genomes); each pools k simulations.
    if c.simulations_per_eval > 1 {
        budgets.insert(1, ("simulations per evaluation".into(), c.simulations_per_eval as u64));
        budgets
            .insert(2, ("simulations per run".into(), (c.budget * c.simulations_per_eval) as u64));
    }
    if c.reevaluate.enabled() {
        budgets.push(("re-evaluations per candidate genome".into(), c.reevaluate.repeats as u64));
        budgets.push((
            "candidates re-evaluated (non-archive methods)".into(),
            c.reevaluate.top as u64,
        ));
    }
    let cvt = MethodName::CVT_MAP_ELITES;
    if let Some(s) = c.settings_as::<CvtMapElitesSettings>(cvt).filter(|_| c.methods.contains(&cvt))
    {
        budgets.push(("CVT-MAP-Elites initial batch".into(), s.map_elites.initial_batch as u64));
        budgets.push(("CVT cells".into(), s.centroids.cells as u64));
    }
    let mut settings = vec![
        (
            "budget counts".to_string(),
            format!(
                "evaluations (genomes); an evaluation pools {} simulation(s) from as many initial \
                 states",
                c.simulations_per_eval
            ),
        ),
        ("arena".to_string(), format!("{} x {} m", s.arena.width, s.arena.height)),
        ("frame rate".into(), format!("{} fps", s.fps)),
        ("agents".into(), s.sim.agents.to_string()),
        (
            "controller".into(),
            format!(
                "MLP {}-{}-2 (tanh), {} weights",
                s.sim.inputs(),
                s.sim.hidden,
                s.sim.genome_len()
            ),
        ),
        ("genome domain".into(), format!("[{}, {}]", c.domain.0, c.domain.1)),
        (
            "statistics".into(),
            format!(
                "Mann-Whitney U, {}, {}, alpha {}",
                s.stats.alternative, s.stats.method, s.stats.alpha
            ),
        ),
        (
            "Control scored".into(),
            if *s.leave_one_out {
                "leave-one-out".into()
            } else {
                "against a reference including itself (optimistic)".into()
            },
        ),
    ];
    if let crate::config::Holdout::Names(names) = &s.holdout {
        settings.push(("held-out Control trials".into(), names.join(", ")));
    } else if let crate::config::Holdout::Count { count, seed } = &s.holdout {
        settings
            .push(("held-out Control trials".into(), format!("{count}, drawn with seed {seed}")));
    }
    let mut stage_times: BTreeMap<String, f64> = BTreeMap::new();
    let mut latest = 0;
    for record in lock.units.values() {
        *stage_times.entry(record.stage.clone()).or_default() += record.seconds;
        latest = latest.max(record.finished_unix);
    }
    let order: Vec<&str> = super::all().iter().map(|st| st.name()).collect();
    let mut stage_times: Vec<(String, f64)> = stage_times.into_iter().collect();
    stage_times.sort_by_key(|(name, _)| order.iter().position(|o| o == name).unwrap_or(usize::MAX));
    Ok(ReportData {
        title: s.report_title.clone(),
        synthetic_control: s
            .control_sources
            .iter()
            .any(|c| c.spec.synthetic)
            .then(|| s.synth.model.kind()),
        protocol: Protocol {
            profile: s.profile.to_string(),
            control,
            data_sources,
            methods: c.methods.iter().map(|m| m.to_string()).collect(),
            budgets,
            seeds: (0..c.runs).collect(),
            settings,
        },
        results,
        generalisation,
        heldout_control,
        mixed,
        tests,
        correction: stats.correction.describe().to_string(),
        figures,
        provenance: Provenance {
            config_hash: s.config_hash.clone(),
            shoal_version: env!("CARGO_PKG_VERSION").to_string(),
            date: report::utc_date(latest),
            stage_times,
        },
    })
}

/// The settings the report stage reads.
#[derive(Serialize)]
pub struct ReportInputs<'s> {
    report_title: &'s String,
    control_sources: &'s [ControlSource],
    leave_one_out: &'s bool,
    holdout: &'s Holdout,
    synth: &'s SynthSettings,
    sim: &'s CheckedSim,
    calibrate: &'s CalibrateSettings,
    evaluate: &'s EvaluateSettings,
    stats: &'s StatsSettings,
    arena: &'s Arena,
    fps: &'s f64,
    mixed_robots: &'s usize,
    /// The profile's name, in the protocol (a profile of the same values is the same report).
    #[serde(skip)]
    profile: &'s str,
    /// The hash of the whole effective configuration, in the provenance: what the report was
    /// made with, not what it reads (a key no stage reads leaves it fresh).
    #[serde(skip)]
    config_hash: String,
}

impl StageDef for Report {
    type Inputs<'s> = ReportInputs<'s>;

    fn id(&self) -> StageId {
        StageId::Report
    }

    fn about(&self) -> &'static str {
        "write reports/report.md and reports/report.html"
    }

    fn version(&self) -> u32 {
        1
    }

    fn upstream(&self) -> &'static [StageId] {
        &[StageId::Stats, StageId::Mixed, StageId::Figures]
    }

    fn units(&self, ctx: &Context, _lock: &Lock) -> Result<Vec<(UnitId, Vec<PathBuf>)>> {
        let mut inputs = vec![StatsArtefact::path(ctx)];
        inputs.extend(
            FIGURES
                .iter()
                .map(|(stem, _)| ctx.reports().join("figures").join(format!("{stem}.png"))),
        );
        inputs.retain(|p| p.is_file() || p.ends_with("stats.json"));
        if ctx.settings.holdout.enabled() {
            inputs.push(HeldOutArtefact::path(ctx));
        }
        if ctx.settings.mixed.enabled() {
            inputs.extend(
                ctx.settings.calibrate.methods.iter().map(|&m| MixedArtefact::path(ctx, m)),
            );
        }
        Ok(vec![(UnitId::whole(StageId::Report), inputs)])
    }

    fn inputs<'s>(&self, s: &'s Settings, _id: &UnitId) -> Result<ReportInputs<'s>> {
        Ok(ReportInputs {
            report_title: &s.report_title,
            control_sources: &s.control,
            leave_one_out: &s.leave_one_out,
            holdout: &s.holdout,
            synth: &s.synth,
            sim: &s.sim,
            calibrate: &s.calibrate,
            evaluate: &s.evaluate,
            stats: &s.stats,
            arena: &s.arena,
            fps: &s.fps,
            mixed_robots: &s.mixed.robots,
            profile: &s.profile,
            config_hash: config_hash(s),
        })
    }

    fn run(
        &self,
        ctx: &Project,
        s: &ReportInputs<'_>,
        _unit: &Unit,
        lock: &Lock,
    ) -> Result<Vec<PathBuf>> {
        let data = report_data(ctx, s, lock)?;
        let dir = ctx.reports();
        let md = dir.join("report.md");
        crate::atomic::write_atomic(&md, report::render_markdown(&data).as_bytes())?;
        let html = dir.join("report.html");
        crate::atomic::write_atomic(&html, report::render_html(&data, &dir)?.as_bytes())?;
        if ctx.shows_progress() {
            let note = if data.synthetic_control.is_some() { " (Control: SYNTHETIC)" } else { "" };
            eprintln!("report: {} and {}{note}", md.display(), html.display());
        }
        Ok(vec![md, html])
    }
}
