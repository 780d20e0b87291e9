//! `shoal run`, `shoal status` and the per-stage subcommands.

use super::Global;
use crate::pipeline::{self, stages, RunOptions, UnitState, Verbosity};
use crate::Result;

/// Runs the stale stages (all, or the targets of `options` and their upstream).
pub fn run_pipeline(global: &Global, options: &RunOptions) -> Result<()> {
    let settings = global.settings()?;
    run_with(global, &settings, options)
}

/// `shoal calibrate [--method M] [--run R]`: the calibrations selected by their method and run
/// (both checked against `calibrate.methods` and `calibrate.runs`), and their upstream stages.
pub fn calibrate(
    global: &Global,
    method: Option<crate::config::MethodName>,
    run: Option<u64>,
    options: &RunOptions,
) -> Result<()> {
    let settings = global.settings()?;
    let mut options = options.clone();
    if method.is_some() || run.is_some() {
        options.unit_filter = Some(pipeline::UnitFilter::parse(&settings, method, run)?);
    }
    run_with(global, &settings, &options)
}

fn run_with(
    global: &Global,
    settings: &crate::config::Settings,
    options: &RunOptions,
) -> Result<()> {
    let ctx = global.context(settings);
    let all = stages::all();
    if global.verbosity != Verbosity::Quiet {
        for o in &settings.profile_overrides {
            eprintln!("note: {o}");
        }
    }
    let summary = pipeline::run(&ctx, &all, options)?;
    if global.verbosity == Verbosity::Quiet {
        return Ok(());
    }
    if options.dry_run {
        if summary.would_run.is_empty() {
            println!("nothing to run: every stage is fresh");
        }
        for (id, reasons) in &summary.would_run {
            println!("would run {id:<28} {}", reasons.join("; "));
        }
        let ids: Vec<pipeline::UnitId> = summary.would_run.iter().map(|(id, _)| *id).collect();
        if ids.iter().any(|id| pipeline::estimate::agent_steps(settings, id).is_some()) {
            let rate = crate::parallel::install(global.jobs, || {
                pipeline::estimate::measure_rate(settings)
            })?;
            for (stage, seconds) in pipeline::estimate::stage_seconds(settings, &ids, rate) {
                println!(
                    "estimated {stage:<18} {} (at {rate:.3e} agent steps/s, measured now)",
                    pipeline::estimate::human_duration(seconds)
                );
            }
        }
        return Ok(());
    }
    if summary.ran.is_empty() {
        println!("nothing to run: every stage is fresh (profile {})", settings.profile);
    } else {
        let total: f64 = summary.ran.iter().map(|(_, s)| s).sum();
        println!(
            "ran {} unit(s) in {total:.1} s (profile {}); outputs in:",
            summary.ran.len(),
            settings.profile
        );
        // One line per top folder (`raw/synthetic`, `derived/clean`, `reports/figures`).
        let tops: std::collections::BTreeSet<String> = summary
            .outputs
            .iter()
            .map(|dir| {
                let rel = pipeline::stage::display_path(&ctx, dir);
                rel.split('/').take(2).collect::<Vec<_>>().join("/")
            })
            .collect();
        for top in tops {
            println!("  {}", ctx.root.join(top).display());
        }
    }
    Ok(())
}

/// Prints every stage (unit) as fresh, stale with its reasons, or never run.
pub fn status(global: &Global) -> Result<()> {
    let settings = global.settings()?;
    let ctx = global.context(&settings);
    let all = stages::all();
    println!(
        "profile {}; lock {}",
        settings.profile,
        pipeline::stage::display_path(&ctx, &ctx.lock_path())
    );
    for o in &settings.profile_overrides {
        println!("note: {o}");
    }
    for (id, state) in pipeline::status(&ctx, &all)? {
        if state != UnitState::Fresh {
            if let Some(holder) = pipeline::lease::holder(&ctx.lock_path(), &id) {
                println!("{id:<28} running in {holder}");
                continue;
            }
        }
        match state {
            UnitState::Fresh => println!("{id:<28} fresh"),
            UnitState::NeverRun => println!("{id:<28} never run"),
            UnitState::Stale(reasons) => println!("{id:<28} stale: {}", reasons.join("; ")),
        }
    }
    Ok(())
}
