//! # shoal
//!
//! Calibrates agent-based models of fish collectives against tracking data, after Cazenille,
//! Bredeche & Halloy (2019). The modules form layers (`ARCHITECTURE.md`, checked by
//! `tests/integration/architecture.rs`): each uses only its own layer and those below, without cycles.
//!
//! | layer | modules |
//! |---|---|
//! | 0 | [`interrupt`], [`choice`], [`simd`], [`seed`], [`validate`], [`error`], [`atomic`], [`parallel`] |
//! | 1 | [`data`] |
//! | 2 | [`metrics`] |
//! | 3 | [`sim`] |
//! | 4 | [`calibrate`], [`stats`] |
//! | 5 | [`bench`], [`export`], [`figures`], [`table`] |
//! | 6 | [`config`] |
//! | 7 | [`report`] |
//! | 8 | [`pipeline`] |
//! | 9 | [`slurm`] |
//! | 10 | [`commands`] |
//!
//! Data flows up: trials (`data`) become histograms and scores (`metrics`), simulated groups
//! are scored the same way (`sim`), optimisers search the controllers (`calibrate`) and the tests
//! compare them (`stats`); figures, reports, exported controllers and tables turn results into
//! files. [`config`] gathers every module's settings, [`pipeline`] wires the steps into cached
//! stages, and [`slurm`] and [`commands`] drive it. The binary `shoal` is a thin command-line
//! layer over this library (clap is used only there and in [`commands`]).

pub mod atomic;
pub mod choice;
pub mod error;
pub mod interrupt;
pub mod numeric;
pub mod seed;
pub mod simd;
pub mod validate;

pub mod bench;
pub mod calibrate;
pub mod commands;
pub mod config;
pub mod data;
pub mod export;
pub mod figures;
pub mod metrics;
pub mod parallel;
pub mod pipeline;
pub mod report;
pub mod sim;
pub mod slurm;
pub mod stats;
pub mod table;

pub use error::{ConfigError, DataError, Error, Result};
