//! Configuration: `pipeline.toml` deserialised into a raw mirror, merged with a profile and
//! `--set` overrides, then validated once into typed [`Settings`] that the stages receive.
//!
//! The embedded default `pipeline.toml` ([`DEFAULT_CONFIG`]) is merged under the user's file, so
//! every default lives in one place and a user's file only needs the keys it changes.

pub mod load;
pub mod raw;
pub mod settings;

pub use load::{DEFAULT_CONFIG, DEFAULT_PROFILE};
pub use settings::{
    CalibrateSettings, CentroidSettings, ControlSource, EvaluateSettings, FigureSettings, Holdout,
    MethodName, ReevaluateSettings, Settings, StatsSettings,
};
