//! Data in (docs/model.md sections 1, 6 and 9): the trial type, tracker readers, the canonical trial
//! CSV, cleaning and the synthetic Control.

pub mod canonical;
pub mod clean;
pub mod import;
pub mod readers;
pub mod source;
pub mod synth;
pub mod trial;

pub use source::{Format, FormatName, LongColumns, SourceSpec, Units, UnitsName};
pub use trial::{Arena, Trial};
