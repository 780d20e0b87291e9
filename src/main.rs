//! `shoal`: the command-line layer over the shoal library. It parses arguments, loads the
//! configuration once, calls the library and maps errors to exit codes (2: configuration or
//! usage, 1: data or any other failure).

use clap::{Args, Parser, Subcommand};
use shoal::commands::{self, Global};
use shoal::data::{FormatName, UnitsName};
use shoal::export::Format as ExportFormat;
use shoal::stats::{Alternative, PValueMethod};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "shoal",
    version,
    about = "Calibrate agent-based models of fish collectives against tracking data",
    long_about = "Calibrate MLP controllers of simulated fish groups against tracking data \
(Cazenille, Bredeche & Halloy 2019): ingest and clean tracks, compute behavioural histograms and \
biomimetism scores, calibrate with CVT-MAP-Elites, CMA-ES, NSGA-III and random search, compute \
statistics, figures and a report. Every artefact is cached under derived/.",
    after_help = "Examples:\n  shoal run                      # every stale stage, quick profile\n  \
shoal --profile paper run      # the paper's protocol\n  shoal status                   # what is fresh, what is stale and why\n  \
shoal --set clean.max_gap=10 run --dry-run"
)]
struct Cli {
    /// Configuration file (default: ./pipeline.toml, else the embedded default).
    #[arg(long, global = true, value_name = "PATH")]
    config: Option<PathBuf>,
    /// Profile of pipeline.toml to apply (default: quick).
    #[arg(long, global = true, value_name = "NAME")]
    profile: Option<String>,
    /// Override a configuration key, e.g. `--set clean.max_gap=10` (repeatable).
    #[arg(long = "set", global = true, value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, short = 'j', global = true, value_name = "N")]
    jobs: Option<usize>,
    /// Print errors only.
    #[arg(long, short = 'q', global = true, conflicts_with = "verbose")]
    quiet: bool,
    /// Print more (fresh stages, reasons).
    #[arg(long, short = 'v', global = true)]
    verbose: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run every stale stage in order.
    #[command(
        after_help = "Examples:\n  shoal run\n  shoal run --dry-run\n  shoal run --force metrics"
    )]
    Run(RunArgs),
    /// Show each stage as fresh, stale (with the reason) or never run.
    #[command(after_help = "Example:\n  shoal status")]
    Status,
    /// Stage: generate the synthetic Control into raw/synthetic (docs/model.md section 9).
    #[command(after_help = "Example:\n  shoal synth --force")]
    Synth(StageArgs),
    /// Stage: clean the Control trials into derived/clean (docs/model.md section 6).
    #[command(after_help = "Example:\n  shoal clean")]
    Clean(StageArgs),
    /// Stage: histograms and scores of the Control; or, given trials, print their histograms.
    #[command(
        after_help = "Examples:\n  shoal metrics\n  shoal metrics derived/clean/synthetic-trial-00.csv --json\n  \
shoal metrics fish.csv --arena 0.3,0.3 --fps 60"
    )]
    Metrics(MetricsArgs),
    /// Score trials against the Control reference (or against given control trials).
    #[command(
        after_help = "Examples:\n  shoal score new-trial.csv\n  shoal score robot.csv --control ctrl1.csv ctrl2.csv --json"
    )]
    Score(ScoreArgs),
    /// Convert tracker output into the canonical trial CSV (frame,agent,x,y in metres).
    #[command(
        after_help = "Examples:\n  shoal import 3d_ZebraFish_07.csv --format long-csv --columns frame=frame,id=id,x=3d_x,y=3d_y --units cm --fps 60 --out zf07.csv\n  \
shoal import fish1.csv fish2.csv --format per-fish-csv --units cm --fps 25 --out trial.csv\n  \
shoal import trajectories.h5 --format auto --units px --scale 2000 --out trial.csv"
    )]
    Import(ImportArgs),
    /// Simulate agents driven by a genome and write the trajectory.
    #[command(
        after_help = "Example:\n  shoal simulate --genome derived/calibrate/cma-es/run-0/best.json --seed 7 --frames 1500 --out traj.csv"
    )]
    Simulate(SimulateArgs),
    /// Stage: calibrate every method and run (or one, for a job array).
    #[command(
        after_help = "Examples:\n  shoal calibrate\n  shoal calibrate --method cma-es --run 3"
    )]
    Calibrate(CalibrateArgs),
    /// Stage: re-simulate the best genome of every run on fresh seeds.
    #[command(after_help = "Example:\n  shoal evaluate")]
    Evaluate(StageArgs),
    /// Stage: Mann-Whitney tests between methods and the Control (docs/model.md section 8).
    #[command(after_help = "Example:\n  shoal stats")]
    Stats(StageArgs),
    /// Stage: draw the paper's figures into reports/figures.
    #[command(after_help = "Example:\n  shoal figures")]
    Figures(StageArgs),
    /// Stage: write reports/report.md and report.html; or a batch report for new trials.
    #[command(
        after_help = "Examples:\n  shoal report\n  shoal report --trials raw/new-trials --out reports/batch"
    )]
    Report(ReportArgs),
    /// Mann-Whitney U test between two samples (files of one number a line, or a CSV column).
    #[command(
        after_help = "Examples:\n  shoal compare a.txt b.txt\n  shoal compare runs_a.csv runs_b.csv --column best_s --alternative greater --json"
    )]
    Compare(CompareArgs),
    /// Run the pipeline on a Slurm cluster: submit it as jobs, follow them.
    #[command(
        after_help = "Examples:\n  shoal --profile paper slurm submit --partition short --time 4:00:00\n  \
shoal --profile paper slurm submit --dry-run\n  shoal slurm status"
    )]
    Slurm {
        #[command(subcommand)]
        command: SlurmCommand,
    },
    /// Measure the simulate-and-score evaluation speed.
    #[command(
        after_help = "Examples:\n  shoal bench --evals 128 --frames 27000 --jobs 2\n  shoal bench --component all\n  shoal bench --scaling"
    )]
    Bench(BenchArgs),
    /// Write a calibrated controller for a robot: C99 source, an ONNX model or JSON.
    #[command(
        after_help = "Examples:\n  shoal export --genome derived/calibrate/cma-es/run-0/best.json --format c --out robot/\n  \
shoal export --genome best.json --format onnx --out robot/\n  shoal export --genome best.json --format json --out robot/"
    )]
    Export(ExportArgs),
    /// Stage: robots driven by each method's best controller among recorded fish ([mixed]); or,
    /// given a genome and trials, K robots in place of K fish of those trials, compared.
    #[command(
        after_help = "Examples:\n  shoal mixed --genome best.json --trials derived/clean/synthetic-trial-00.csv --robots 1 --out reports/mixed\n  \
shoal mixed --genome best.json --trials zf07.csv --control zf07.csv --arena 0.3,0.3 --robots 1\n  \
shoal mixed   (the stage)"
    )]
    Mixed(MixedArgs),
}

#[derive(Args)]
struct ExportArgs {
    /// Genome: a JSON array of numbers, or an object with a `genome` array (`best.json`).
    #[arg(long)]
    genome: PathBuf,
    /// c (shoal_controller.h and .c), onnx (shoal_controller.onnx) or json.
    #[arg(long, value_enum)]
    format: ExportFormat,
    /// Output folder.
    #[arg(long, short = 'o', value_name = "DIR")]
    out: PathBuf,
}

#[derive(Args)]
struct MixedArgs {
    /// Genome: a JSON array of numbers, or an object with a `genome` array (`best.json`);
    /// without it, the mixed stage runs (`[mixed]` in pipeline.toml).
    #[arg(long, requires = "trials")]
    genome: Option<PathBuf>,
    /// Recorded trials (canonical CSV or any supported format).
    #[arg(long, num_args = 1.., value_name = "TRIAL", requires = "genome")]
    trials: Vec<PathBuf>,
    /// Robots K per trial (in place of fish 0 .. K-1; each trial needs at least K + 1 fish).
    /// Default 1; the stage reads `mixed.robots` instead.
    #[arg(long, requires = "genome")]
    robots: Option<usize>,
    /// Control trials to build the reference from (default: the pipeline's Control).
    #[arg(long, num_args = 1.., value_name = "FILE", requires = "genome")]
    control: Vec<PathBuf>,
    /// Folder for the tables, figure, mixed trajectories and report.
    #[arg(long, short = 'o', value_name = "DIR", requires = "genome")]
    out: Option<PathBuf>,
    #[command(flatten)]
    input: TrialArgs,
    #[command(flatten)]
    stage: StageArgs,
}

#[derive(Subcommand)]
#[allow(clippy::large_enum_variant)] // parsed once
enum SlurmCommand {
    /// Write sbatch scripts under derived/slurm/<id>/ and submit: the data stages if stale, a
    /// job array with one task per stale calibration, then `shoal run` after it.
    Submit(SlurmSubmitArgs),
    /// Each calibration unit as fresh, pending, running, failed (with its log) or never run.
    Status {
        /// The submission (default: the latest).
        #[arg(long)]
        id: Option<String>,
    },
}

#[derive(Args)]
struct SlurmSubmitArgs {
    /// Print the scripts and the sbatch command lines; submit nothing.
    #[arg(long)]
    dry_run: bool,
    /// Wait for the final job; exit non-zero naming the units that failed and their logs.
    #[arg(long)]
    wait: bool,
    /// Partition (default: slurm.partition).
    #[arg(long)]
    partition: Option<String>,
    /// Account (default: slurm.account).
    #[arg(long)]
    account: Option<String>,
    /// QOS (default: slurm.qos).
    #[arg(long)]
    qos: Option<String>,
    /// Time limit of each job, e.g. 4:00:00 (default: slurm.time).
    #[arg(long)]
    time: Option<String>,
    /// CPUs per task, also shoal's --jobs in each job (default: slurm.cpus_per_task).
    #[arg(long)]
    cpus_per_task: Option<usize>,
    /// Memory per job, e.g. 4G (default: slurm.mem).
    #[arg(long)]
    mem: Option<String>,
    /// At most this many array tasks at once, 0 for no limit (default: slurm.array_parallelism).
    #[arg(long, value_name = "K")]
    array_parallelism: Option<usize>,
    /// Seconds before the time limit at which tasks checkpoint and requeue (default:
    /// slurm.signal_grace_s).
    #[arg(long, value_name = "SECONDS")]
    signal_grace: Option<u32>,
    /// An extra #SBATCH line, e.g. --sbatch=--constraint=avx2 (repeatable).
    #[arg(long, value_name = "LINE")]
    sbatch: Vec<String>,
    /// A shell line run first in every job, e.g. --setup 'module load gcc' (repeatable).
    #[arg(long, value_name = "LINE")]
    setup: Vec<String>,
    /// The shoal binary on the nodes (default: slurm.shoal, else this binary).
    #[arg(long, value_name = "PATH")]
    shoal: Option<PathBuf>,
}

#[derive(Args)]
struct RunArgs {
    /// Print what would run and why; run nothing.
    #[arg(long)]
    dry_run: bool,
    /// Re-run this stage and everything downstream of it (repeatable).
    #[arg(long, value_name = "STAGE")]
    force: Vec<String>,
}

#[derive(Args)]
struct StageArgs {
    /// Re-run the stage even when it is fresh (and what depends on it, at the next `run`).
    #[arg(long)]
    force: bool,
    /// Print what would run and why; run nothing.
    #[arg(long)]
    dry_run: bool,
}

#[derive(Args)]
struct MetricsArgs {
    /// Trial files (canonical CSV or any supported format); none = run the metrics stage.
    trials: Vec<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    input: TrialArgs,
    #[command(flatten)]
    stage: StageArgs,
}

/// How to read trial files given on the command line.
#[derive(Args)]
struct TrialArgs {
    /// Arena size W,H in metres (default: pipeline.toml).
    #[arg(long, value_name = "W,H")]
    arena: Option<String>,
    /// Frame rate (default: pipeline.toml, or the file's own).
    #[arg(long)]
    fps: Option<f64>,
    /// Tracker format of the files (auto: guess from the file); the words of pipeline.toml's
    /// `format`.
    #[arg(long, value_enum, default_value_t = FormatName::Auto)]
    format: FormatName,
    /// Units of the positions (px with --scale; arena is for pipeline.toml sources only).
    #[arg(long, value_enum, default_value_t = UnitsName::M)]
    units: UnitsName,
    /// Pixels per metre, with --units px.
    #[arg(long, value_name = "PX_PER_M")]
    scale: Option<f64>,
    /// Column names of a long CSV: frame=COL,id=COL,x=COL,y=COL.
    #[arg(long)]
    columns: Option<String>,
    /// Position of the arena's lower-left corner in source units: X,Y.
    #[arg(long, value_name = "X,Y")]
    offset: Option<String>,
    /// Flip the y axis (image coordinates).
    #[arg(long)]
    flip_y: bool,
}

impl TrialArgs {
    fn into_input(self) -> commands::TrialInput {
        commands::TrialInput {
            format: self.format,
            units: self.units,
            scale: self.scale,
            fps: self.fps,
            arena: self.arena,
            columns: self.columns,
            offset: self.offset,
            flip_y: self.flip_y,
        }
    }
}

#[derive(Args)]
struct ScoreArgs {
    /// Trials to score (canonical CSV or any supported format).
    #[arg(required = true)]
    trials: Vec<PathBuf>,
    /// Control trials to build the reference from (default: the pipeline's Control).
    #[arg(long, num_args = 1.., value_name = "FILE")]
    control: Vec<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    input: TrialArgs,
}

#[derive(Args)]
struct ImportArgs {
    /// Input files (one per individual for per-individual formats, in order).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    #[command(flatten)]
    input: TrialArgs,
    /// Output canonical CSV.
    #[arg(long, short = 'o')]
    out: PathBuf,
}

#[derive(Args)]
struct SimulateArgs {
    /// Genome: a JSON array of numbers, or an object with a `genome` array.
    #[arg(long)]
    genome: PathBuf,
    /// Initial state JSON {"x": [...], "y": [...], "heading": [...], "speed": [...], "angular_speed": [...]}.
    #[arg(long, conflicts_with = "seed")]
    init: Option<PathBuf>,
    /// Seed of a random initial state.
    #[arg(long)]
    seed: Option<u64>,
    /// Frames to record (default: sim.frames).
    #[arg(long)]
    frames: Option<usize>,
    /// Number of agents (default: sim.agents).
    #[arg(long)]
    agents: Option<usize>,
    /// Output canonical CSV.
    #[arg(long, short = 'o')]
    out: Option<PathBuf>,
}

#[derive(Args)]
struct CalibrateArgs {
    /// Only this method.
    #[arg(long, value_enum)]
    method: Option<shoal::config::MethodName>,
    /// Only this run (seed).
    #[arg(long)]
    run: Option<u64>,
    /// Stop each calibration after this many batches in total, keeping its checkpoint; the next
    /// `shoal calibrate` or `shoal run` resumes it (for job time limits).
    #[arg(long, value_name = "N")]
    stop_after_batches: Option<u64>,
    #[command(flatten)]
    stage: StageArgs,
}

#[derive(Args)]
struct ReportArgs {
    /// A folder of new experimental trials to score against the Control (batch report).
    #[arg(long, value_name = "DIR")]
    trials: Option<PathBuf>,
    /// Groups of the batch trials: a CSV `trial,group` (trial = file stem).
    #[arg(long, value_name = "CSV", requires = "trials")]
    groups: Option<PathBuf>,
    /// Output folder of the batch report.
    #[arg(long, value_name = "DIR", requires = "trials")]
    out: Option<PathBuf>,
    /// Test trials whose fish count differs from the Control's too (they are flagged either way).
    #[arg(long, requires = "trials")]
    allow_group_size: bool,
    /// How to read the batch trial files (as `shoal import`).
    #[command(flatten)]
    input: TrialArgs,
    #[command(flatten)]
    stage: StageArgs,
}

#[derive(Args)]
struct CompareArgs {
    /// First sample.
    a: PathBuf,
    /// Second sample.
    b: PathBuf,
    /// CSV column to read from both files.
    #[arg(long)]
    column: Option<String>,
    /// The alternative hypothesis.
    #[arg(long, value_enum, default_value_t = Alternative::TwoSided)]
    alternative: Alternative,
    /// How the p-value is computed.
    #[arg(long, value_enum, default_value_t = PValueMethod::Auto)]
    method: PValueMethod,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct BenchArgs {
    /// Evaluations.
    #[arg(long, default_value_t = 100)]
    evals: usize,
    /// Frames per evaluation (and of the metrics trial).
    #[arg(long, default_value_t = 27000)]
    frames: usize,
    /// What to time.
    #[arg(long, value_enum, default_value_t = commands::BenchSelection::Evaluation)]
    component: commands::BenchSelection,
    /// Time the evaluations on 1, 2, ... up to the machine's cores, with the efficiency of each.
    #[arg(long)]
    scaling: bool,
    /// Repeats of each measurement; the medians are printed.
    #[arg(long, default_value_t = 3)]
    repeats: usize,
}

fn stage_options(name: &str, a: &StageArgs) -> shoal::pipeline::RunOptions {
    shoal::pipeline::RunOptions {
        targets: vec![name.to_string()],
        force: if a.force { vec![name.to_string()] } else { Vec::new() },
        dry_run: a.dry_run,
        unit_filter: None,
    }
}

fn dispatch(cli: Cli) -> shoal::Result<()> {
    let verbosity = if cli.quiet {
        shoal::pipeline::Verbosity::Quiet
    } else if cli.verbose {
        shoal::pipeline::Verbosity::Verbose
    } else {
        shoal::pipeline::Verbosity::Normal
    };
    let stop_after_batches = match &cli.command {
        Command::Calibrate(a) => a.stop_after_batches,
        _ => None,
    };
    let global = Global {
        config: cli.config,
        profile: cli.profile,
        overrides: cli.set,
        jobs: cli.jobs.unwrap_or(0),
        verbosity,
        stop_after_batches,
    };
    match cli.command {
        Command::Run(a) => commands::run_pipeline(
            &global,
            &shoal::pipeline::RunOptions {
                targets: Vec::new(),
                force: a.force,
                dry_run: a.dry_run,
                unit_filter: None,
            },
        ),
        Command::Status => commands::status(&global),
        Command::Synth(a) => commands::run_pipeline(&global, &stage_options("synth", &a)),
        Command::Clean(a) => commands::run_pipeline(&global, &stage_options("clean", &a)),
        Command::Metrics(a) if a.trials.is_empty() => {
            commands::run_pipeline(&global, &stage_options("metrics", &a.stage))
        }
        Command::Metrics(a) => {
            commands::metrics_of_files(&global, &a.trials, &a.input.into_input(), a.json)
        }
        Command::Score(a) => {
            commands::score_files(&global, &a.trials, &a.control, &a.input.into_input(), a.json)
        }
        Command::Import(a) => {
            let input = a.input.into_input();
            let options = commands::ImportOptions {
                columns: input.columns.clone(),
                offset: input.offset.clone(),
                flip_y: input.flip_y,
                input,
            };
            commands::import(&global, &a.files, &options, &a.out)
        }
        Command::Simulate(a) => commands::simulate(
            &global,
            &commands::SimulateOptions {
                genome: a.genome,
                init: a.init,
                seed: a.seed,
                frames: a.frames,
                agents: a.agents,
                out: a.out,
            },
        ),
        Command::Calibrate(a) => {
            let options = stage_options("calibrate", &a.stage);
            commands::calibrate(&global, a.method, a.run, &options)
        }
        Command::Evaluate(a) => commands::run_pipeline(&global, &stage_options("evaluate", &a)),
        Command::Stats(a) => commands::run_pipeline(&global, &stage_options("stats", &a)),
        Command::Figures(a) => commands::run_pipeline(&global, &stage_options("figures", &a)),
        Command::Report(a) => match a.trials {
            None => commands::run_pipeline(&global, &stage_options("report", &a.stage)),
            Some(dir) => commands::batch_report(
                &global,
                &dir,
                &commands::BatchOptions {
                    groups: a.groups,
                    out: a.out,
                    allow_group_size: a.allow_group_size,
                    input: a.input.into_input(),
                },
            ),
        },
        Command::Compare(a) => {
            commands::compare(&a.a, &a.b, a.column.as_deref(), a.alternative, a.method, a.json)
        }
        Command::Bench(a) => commands::bench(
            &global,
            &commands::BenchOptions {
                evals: a.evals,
                frames: a.frames,
                components: a.component.components(),
                scaling: a.scaling,
                repeats: a.repeats,
            },
        ),
        Command::Slurm { command: SlurmCommand::Status { id } } => {
            shoal::slurm::status(&global, id.as_deref())
        }
        Command::Slurm { command: SlurmCommand::Submit(a) } => shoal::slurm::submit(
            &global,
            &shoal::slurm::SubmitOptions {
                partition: a.partition,
                account: a.account,
                qos: a.qos,
                time: a.time,
                cpus_per_task: a.cpus_per_task,
                mem: a.mem,
                array_parallelism: a.array_parallelism,
                signal_grace_s: a.signal_grace,
                sbatch: a.sbatch,
                setup: a.setup,
                shoal: a.shoal.map(|p| p.display().to_string()),
                dry_run: a.dry_run,
                wait: a.wait,
            },
        )
        .map(|_| ()),
        Command::Export(a) => commands::export_controller(
            &global,
            &commands::ExportOptions { genome: a.genome, format: a.format, out: a.out },
        ),
        Command::Mixed(a) => match a.genome {
            None => commands::run_pipeline(&global, &stage_options("mixed", &a.stage)),
            Some(genome) => commands::mixed_groups(
                &global,
                &commands::MixedOptions {
                    genome,
                    trials: a.trials,
                    robots: a.robots.unwrap_or(1),
                    input: a.input.into_input(),
                    control: a.control,
                    out: a.out,
                },
            ),
        },
    }
}

/// A closed pipe (`shoal status | head`) ends the program quietly, as for other Unix tools,
/// instead of a panic in `println!`.
fn restore_default_sigpipe() {
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to its default before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> ExitCode {
    restore_default_sigpipe();
    let cli = Cli::parse();
    if let Err(e) = shoal::interrupt::install() {
        eprintln!("warning: cannot watch for SIGINT/SIGTERM/SIGUSR1 ({e}); they will stop shoal without a checkpoint");
    }
    match dispatch(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e @ shoal::Error::Interrupted { .. }) => {
            // Not a failure of the work: what was saved, and how to go on.
            eprintln!("{e}");
            ExitCode::from(e.exit_code() as u8)
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
