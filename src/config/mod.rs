//! Configuration: `pipeline.toml` deserialised into a raw mirror, merged with a profile and
//! `--set` overrides, then validated once into typed [`Settings`] that the stages receive.
//!
//! The embedded default `pipeline.toml` ([`DEFAULT_CONFIG`]) is merged under the user's file, so
//! every default lives in one place and a user's file only needs the keys it changes.

pub mod load;
pub mod raw;
pub mod settings;
pub mod slurm;

pub use crate::calibrate::{CalibrateSettings, CentroidSettings, MethodName, ReevaluateSettings};
pub use crate::stats::StatsSettings;
pub use load::{DEFAULT_CONFIG, DEFAULT_PROFILE};
pub use settings::{
    ControlSource, EvaluateSettings, FigureSettings, Holdout, MixedSettings, Settings,
};
