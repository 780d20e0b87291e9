//! Stage `stats` (docs/model.md section 8): Mann-Whitney U tests between every pair of methods on the
//! best S of their runs, and between the Control and every method (and every pair of methods) on
//! each score of the evaluated bests; medians and quartiles of every group.

use super::StageId;
use crate::atomic::{read_json, write_json};
use crate::config::{MethodName, Settings, StatsSettings};
use crate::error::Result;
use crate::metrics::ScoreName;
use crate::pipeline::artefacts::{
    evaluated_inputs, evaluated_runs, read_best, run_dir, ControlScores, StatsArtefact,
    SummaryKind, SummaryRecord, TestKind, TestRecord, CONTROL,
};
use crate::pipeline::lock::Lock;
use crate::pipeline::table::{ColumnData, Table};
use crate::pipeline::{Context, Project, StageDef, Unit, UnitId};
use crate::stats::{self, Summary};
use serde::Serialize;
use std::path::PathBuf;

/// The stats stage.
pub struct Stats;

/// Sets every test's `p_adjusted`, correcting each family on its own.
pub fn adjust(tests: &mut [TestRecord], correction: stats::Correction) {
    let p: Vec<f64> = tests.iter().map(|t| t.test.p).collect();
    let families: Vec<&str> = tests.iter().map(|t| t.family.as_str()).collect();
    let adjusted = stats::adjust_by_family(&p, &families, correction);
    for (t, a) in tests.iter_mut().zip(adjusted) {
        t.p_adjusted = a;
    }
}

/// The settings the stats stage reads.
#[derive(Serialize)]
pub struct StatsInputs<'s> {
    stats: &'s StatsSettings,
    methods: &'s [MethodName],
    runs: &'s u64,
}

impl StageDef for Stats {
    type Inputs<'s> = StatsInputs<'s>;

    fn id(&self) -> StageId {
        StageId::Stats
    }

    fn about(&self) -> &'static str {
        "Mann-Whitney U tests between methods and the Control; medians and quartiles"
    }

    fn version(&self) -> u32 {
        2
    }

    fn upstream(&self) -> &'static [StageId] {
        &[StageId::Metrics, StageId::Calibrate, StageId::Evaluate]
    }

    fn units(&self, ctx: &Context, _lock: &Lock) -> Result<Vec<(UnitId, Vec<PathBuf>)>> {
        let c = &ctx.settings.calibrate;
        Ok(vec![(UnitId::whole(StageId::Stats), evaluated_inputs(ctx, &c.methods, c.runs))])
    }

    fn inputs<'s>(&self, s: &'s Settings, _id: &UnitId) -> Result<StatsInputs<'s>> {
        Ok(StatsInputs { stats: &s.stats, methods: &s.calibrate.methods, runs: &s.calibrate.runs })
    }

    fn run(
        &self,
        ctx: &Project,
        s: &StatsInputs<'_>,
        _unit: &Unit,
        _lock: &Lock,
    ) -> Result<Vec<PathBuf>> {
        let (alternative, method) = (s.stats.alternative, s.stats.method);
        let (methods, runs) = (s.methods, *s.runs);
        let mut tests = Vec::new();
        let mut summaries = Vec::new();

        // Best S of the runs, per method.
        let mut best_groups = Vec::new();
        for &m in methods {
            let values = (0..runs)
                .map(|seed| Ok(read_best(&run_dir(ctx, m, seed).join("best.json"))?.s))
                .collect::<Result<Vec<f64>>>()?;
            best_groups.push((m.to_string(), values));
        }
        for (group, values) in &best_groups {
            summaries.push(SummaryRecord {
                kind: SummaryKind::BestS,
                score: ScoreName::S,
                group: group.clone(),
                summary: Summary::of(values)?,
            });
        }
        for cmp in stats::compare_groups(&best_groups, alternative, method)? {
            tests.push(TestRecord {
                kind: TestKind::BestS,
                score: ScoreName::S,
                a: cmp.first,
                b: cmp.second,
                family: TestKind::BestS.family(ScoreName::S),
                test: cmp.test,
                p_adjusted: f64::NAN,
            });
        }

        // Every score of the evaluated bests, with the Control first.
        let control: Vec<ControlScores> =
            read_json(&ctx.stage_dir(StageId::Metrics).join("scores.json"))?;
        let evaluated = evaluated_runs(ctx, methods, runs)?;
        for key in ScoreName::S_FIRST {
            let mut groups = vec![(
                CONTROL.to_string(),
                control.iter().map(|c| c.scores.get(key)).collect::<Vec<f64>>(),
            )];
            for (m, runs) in &evaluated {
                groups.push((
                    m.to_string(),
                    runs.iter().flat_map(|r| r.scores.iter().map(|s| s.get(key))).collect(),
                ));
            }
            for (group, values) in &groups {
                summaries.push(SummaryRecord {
                    kind: SummaryKind::Evaluated,
                    score: key,
                    group: group.clone(),
                    summary: Summary::of(values)?,
                });
            }
            for cmp in stats::compare_groups(&groups, alternative, method)? {
                tests.push(TestRecord {
                    kind: TestKind::Evaluated,
                    score: key,
                    a: cmp.first,
                    b: cmp.second,
                    family: TestKind::Evaluated.family(key),
                    test: cmp.test,
                    p_adjusted: f64::NAN,
                });
            }
        }

        // The generalisation gap: per run, S in calibration, re-evaluated on fresh seeds at the
        // end of calibration, on the evaluate stage's fresh seeds, and against the held-out
        // Control trials; summarised over the runs of each method.
        let mut heldout_groups = Vec::new();
        for (m, runs) in &evaluated {
            let mut per_kind: Vec<(SummaryKind, Vec<f64>)> = vec![
                (SummaryKind::CalibrationS, runs.iter().map(|r| r.calibration_s).collect()),
                (SummaryKind::FreshS, runs.iter().map(|r| stats::mean(&r.fresh_s())).collect()),
            ];
            let re: Vec<f64> = runs.iter().filter_map(|r| r.reevaluated_s).collect();
            if re.len() == runs.len() {
                per_kind.push((SummaryKind::ReevaluatedS, re));
            }
            let held: Vec<Vec<f64>> = runs.iter().filter_map(|r| r.heldout_s()).collect();
            if held.len() == runs.len() {
                per_kind
                    .push((SummaryKind::HeldoutS, held.iter().map(|h| stats::mean(h)).collect()));
                heldout_groups.push((m.to_string(), held.concat()));
            }
            for (kind, values) in per_kind {
                summaries.push(SummaryRecord {
                    kind,
                    score: ScoreName::S,
                    group: m.to_string(),
                    summary: Summary::of(&values)?,
                });
            }
        }
        for (group, values) in &heldout_groups {
            summaries.push(SummaryRecord {
                kind: SummaryKind::Heldout,
                score: ScoreName::S,
                group: group.clone(),
                summary: Summary::of(values)?,
            });
        }
        for cmp in stats::compare_groups(&heldout_groups, alternative, method)? {
            tests.push(TestRecord {
                kind: TestKind::Heldout,
                score: ScoreName::S,
                a: cmp.first,
                b: cmp.second,
                family: TestKind::Heldout.family(ScoreName::S),
                test: cmp.test,
                p_adjusted: f64::NAN,
            });
        }
        adjust(&mut tests, s.stats.correction);
        let dir = ctx.stage_dir(StageId::Stats);
        let artefact = StatsArtefact {
            tests,
            summaries,
            alpha: s.stats.alpha,
            correction: s.stats.correction,
        };
        let json = StatsArtefact::path(ctx);
        write_json(&json, &artefact)?;
        let t = &artefact.tests;
        let str_col = |f: fn(&TestRecord) -> String| ColumnData::Str(t.iter().map(f).collect());
        let f64_col = |f: fn(&TestRecord) -> f64| ColumnData::F64(t.iter().map(f).collect());
        let tests_table = Table::new()
            .with("kind", str_col(|r| r.kind.as_str().to_string()))
            .with("score", str_col(|r| r.score.to_string()))
            .with("a", str_col(|r| r.a.clone()))
            .with("b", str_col(|r| r.b.clone()))
            .with("n_a", ColumnData::U64(t.iter().map(|r| r.test.n1 as u64).collect()))
            .with("n_b", ColumnData::U64(t.iter().map(|r| r.test.n2 as u64).collect()))
            .with("U", f64_col(|r| r.test.u))
            .with("p", f64_col(|r| r.test.p))
            .with("family", str_col(|r| r.family.clone()))
            .with("p_adjusted", f64_col(|r| r.p_adjusted))
            .with("method", str_col(|r| r.test.method.as_str().to_string()))
            .with("alternative", str_col(|r| r.test.alternative.as_str().to_string()))
            .with("effect_size", f64_col(|r| r.test.effect_size))
            .with("median_a", f64_col(|r| r.test.median1))
            .with("median_b", f64_col(|r| r.test.median2));
        let m = &artefact.summaries;
        let sum_col =
            |f: fn(&Summary) -> f64| ColumnData::F64(m.iter().map(|r| f(&r.summary)).collect());
        let summary_table = Table::new()
            .with("kind", ColumnData::Str(m.iter().map(|r| r.kind.as_str().to_string()).collect()))
            .with("score", ColumnData::Str(m.iter().map(|r| r.score.to_string()).collect()))
            .with("group", ColumnData::Str(m.iter().map(|r| r.group.clone()).collect()))
            .with("n", ColumnData::U64(m.iter().map(|r| r.summary.n as u64).collect()))
            .with("median", sum_col(|s| s.median))
            .with("q1", sum_col(|s| s.q1))
            .with("q3", sum_col(|s| s.q3))
            .with("min", sum_col(|s| s.min))
            .with("max", sum_col(|s| s.max))
            .with("mean", sum_col(|s| s.mean));
        let mut outputs = vec![json];
        outputs.extend(tests_table.write_csv_and_parquet(&dir, "tests")?);
        outputs.extend(summary_table.write_csv_and_parquet(&dir, "summary")?);
        if ctx.shows_progress() {
            eprintln!(
                "stats: {} tests, {} summaries -> {}",
                artefact.tests.len(),
                m.len(),
                dir.display()
            );
        }
        Ok(outputs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_are_written_in_stats_json_as_in_the_tables() {
        let tests = [TestKind::BestS, TestKind::Evaluated, TestKind::Heldout];
        for kind in tests {
            assert_eq!(serde_json::to_value(kind).unwrap(), kind.as_str());
        }
        use SummaryKind::*;
        for kind in [BestS, Evaluated, Heldout, CalibrationS, ReevaluatedS, FreshS, HeldoutS] {
            assert_eq!(serde_json::to_value(kind).unwrap(), kind.as_str());
        }
    }

    #[test]
    fn families_are_best_s_or_kind_and_score() {
        assert_eq!(TestKind::BestS.family(ScoreName::S), "best_s");
        let d = ScoreName::Similarity(crate::metrics::Metric::D);
        assert_eq!(TestKind::Evaluated.family(d), "evaluated/I_D");
        assert_eq!(TestKind::Heldout.family(ScoreName::S), "heldout/S");
    }
}
