//! # shoal
//!
//! Calibrates agent-based models of fish collectives against tracking data, after Cazenille,
//! Bredeche & Halloy (2019). Data flows one way through the modules:
//!
//! `data -> metrics -> sim -> calibrate -> stats -> figures -> report`,
//!
//! with [`export`] (a calibrated controller as C, ONNX or JSON for a robot) beside them,
//! and [`pipeline`] wires them into cached stages driven by [`config`]. The binary `shoal` is a
//! thin command-line layer over this library.

pub mod atomic;
pub mod error;
pub mod interrupt;
pub mod numeric;
pub mod seed;
pub mod validate;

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

pub use error::{ConfigError, DataError, Error, Result};
