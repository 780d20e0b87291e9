//! The integration tests: one test crate (one binary to link against the library and polars,
//! instead of one per file), each file a module named after what it tests. Run one module with
//! `cargo test --release --test integration cli_config::`.
//!
//! The tests run on parallel threads of one process, so none may change what the process shares:
//! no `std::env::set_var`, no `set_current_dir`, no global rayon pool, no signal handler, no
//! umask; a child process gets its environment, directory and umask through its `Command`, and
//! whatever a test measures of its children it measures of its own child (`wait4`), never of the
//! process's (`RUSAGE_CHILDREN`). Each test writes in a temporary folder of its own.
//!
//! A new test file: `tests/integration/NAME.rs`, plus `mod NAME;` below (`use crate::common;`
//! in it for the shared helpers).
//!
//! One test lives in a crate of its own: `tests/calibrate_toy_method.rs` registers an optimiser
//! in the process-wide method registry, which the other tests of this process would then see.

mod common;

mod architecture;
mod calibrate_cma_es;
mod calibrate_executor;
mod calibrate_map_elites;
mod calibrate_nsga3;
mod cli_bench;
mod cli_concurrency;
mod cli_config;
mod cli_data;
mod cli_hostile;
mod cli_pipeline;
mod data_bad_input;
mod export_c;
mod export_onnx;
mod figures_render;
mod hostile_corpus;
mod metrics_real_data;
mod mixed_cli;
mod mixed_stage;
mod readers_real_data;
mod report_render;
mod sim_numpy;
mod sim_reference;
mod slurm_submit;
mod stats_golden;
mod synth_sanity;
