//! Statistics (docs/model.md section 8): the Mann-Whitney U test between the results of two methods,
//! per-sample summaries, reading a sample from a file (`shoal compare`) and the pairwise
//! comparison of groups that the stats stage reports.

mod compare;
mod correction;
mod mann_whitney;
mod sample;
mod summary;

pub use compare::{compare_groups, compare_groups_by_score, Comparison};
pub use correction::{adjust_by_family, Correction};
pub use mann_whitney::{mann_whitney, Alternative, MannWhitney, PValueMethod};
pub use sample::read_sample;
pub use summary::Summary;

/// Statistics settings (pipeline.toml `[stats]`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StatsSettings {
    /// The alternative hypothesis of every test.
    pub alternative: Alternative,
    /// How p-values are computed.
    pub method: PValueMethod,
    /// Significance level of the marks.
    pub alpha: f64,
    /// Correction for multiple comparisons within each family of tests.
    pub correction: Correction,
}

impl StatsSettings {
    /// Checks the level, with its key in `[stats]` ([`crate::validate`]); the enums are valid
    /// by their type.
    pub fn validate(&self) -> crate::validate::Checked {
        if self.alpha > 0.0 && self.alpha < 1.0 {
            Ok(())
        } else {
            Err(crate::validate::SettingsError::new("alpha", "expected a level in (0, 1)"))
        }
    }
}

/// Mean of a sample (NaN when empty).
pub fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

use crate::{DataError, Error, Result};

/// Refuses an empty sample or one holding NaN (which has no rank); `label` names the sample in
/// the error ("first sample", a method's name...).
fn check_sample(sample: &[f64], label: &str) -> Result<()> {
    if sample.is_empty() {
        return Err(Error::Data(DataError::file(
            label,
            "the sample is empty; expected at least one value",
        )));
    }
    if let Some(index) = sample.iter().position(|v| v.is_nan()) {
        return Err(Error::Data(DataError::at(
            label,
            format!("value {}", index + 1),
            "NaN has no rank; expected a number",
        )));
    }
    Ok(())
}
