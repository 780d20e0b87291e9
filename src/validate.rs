//! Where settings are validated, and the error that says which one is wrong.
//!
//! The rule (linfa's `ParamGuard`): each module's settings type checks its own values, once,
//! in its `validate` ([`crate::metrics::MetricsSettings::validate`],
//! [`crate::data::clean::CleanSettings::validate`], [`crate::stats::StatsSettings::validate`],
//! [`crate::calibrate::CalibrateSettings::validate`],
//! [`crate::config::slurm::SlurmSettings::validate`]). It returns a [`SettingsError`] whose key is
//! relative to the module's table in pipeline.toml. Where the code that uses settings must not
//! check them again, a checked type says they were: CVT-MAP-Elites', CMA-ES's and NSGA-III's
//! settings are checked by [`Validate::check`] into the [`Valid`] that their emitters take (and
//! that [`crate::calibrate::CalibrateSettings`] holds; an emitter's constructor checks only how
//! the settings fit the problem, such as a start point of the genome's length); the simulator's settings, which are only
//! valid in an arena and at a frame rate, are checked by [`crate::sim::SimSettings::check`]
//! into a [`crate::sim::CheckedSim`] (settings, arena and frame rate): the only value the
//! simulator's entry points take ([`crate::sim::simulate`], [`crate::sim::Evaluator::new`], the
//! mixed groups, the bench, [`crate::export::Controller::new`]), so that none of them checks
//! again. The configuration ([`crate::config`]) only turns the file's values into the types
//! (names into enums, whole numbers into counts held to shoal's limits), delegates the rules to
//! those `validate`s and `check`s and adds the file, the line and the full key; it keeps only the
//! checks that span several tables (`mixed.robots < sim.agents`) and the memory estimates. Code
//! downstream (stages, commands, emitters) receives validated settings and trusts them: it does
//! not check the same values again. Code that changes a setting (a command's `--frames`, the
//! bench's frames) makes a new value and checks it through the same `check`.

/// An invalid setting: its key relative to the table of the module that checked it
/// (`bins.D.range` for `[metrics]`), and what was expected and found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key}: {message}")]
pub struct SettingsError {
    /// The key, relative to the module's table.
    pub key: String,
    /// What was expected and found.
    pub message: String,
}

impl SettingsError {
    /// The error at `key`.
    pub fn new(key: impl Into<String>, message: impl Into<String>) -> SettingsError {
        SettingsError { key: key.into(), message: message.into() }
    }

    /// The same error seen from the table around `table` (`range` in `bins.D` is
    /// `bins.D.range`).
    pub fn within(self, table: &str) -> SettingsError {
        let key =
            if self.key.is_empty() { table.to_string() } else { format!("{table}.{}", self.key) };
        SettingsError { key, ..self }
    }
}

impl From<SettingsError> for crate::Error {
    fn from(e: SettingsError) -> Self {
        crate::Error::Usage(e.to_string())
    }
}

/// The result of a check.
pub type Checked = Result<(), SettingsError>;

/// Settings that check themselves ([`Validate::validate`]) and can be checked once into a
/// [`Valid`] for code that takes only checked settings (the emitters: [`crate::calibrate::MapElites`],
/// [`crate::calibrate::Nsga3`]).
pub trait Validate: Sized {
    /// Checks every value, with its key relative to the module's table.
    fn validate(&self) -> Checked;

    /// The settings, checked: the only way to make a [`Valid`] besides deserialising one.
    fn check(self) -> Result<Valid<Self>, SettingsError> {
        self.validate()?;
        Ok(Valid(self))
    }
}

/// Settings that passed their [`Validate::validate`] (made by [`Validate::check`], or by
/// deserialising, which checks): code that takes one trusts it and does not check again. It
/// reads as the settings (`Deref`) and serialises as them.
#[derive(Debug, Clone, PartialEq)]
pub struct Valid<T>(T);

impl<T> Valid<T> {
    /// The settings, to change one and check them again.
    pub fn into_inner(self) -> T {
        self.0
    }
}

impl<T> std::ops::Deref for Valid<T> {
    type Target = T;

    fn deref(&self) -> &T {
        &self.0
    }
}

impl<T: serde::Serialize> serde::Serialize for Valid<T> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        self.0.serialize(serializer)
    }
}

impl<'de, T: Validate + serde::Deserialize<'de>> serde::Deserialize<'de> for Valid<T> {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        T::deserialize(deserializer)?.check().map_err(serde::de::Error::custom)
    }
}

/// `v` must be finite and > 0.
pub fn positive(key: &str, v: f64) -> Checked {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(SettingsError::new(key, format!("expected a positive finite number, found {v}")))
    }
}

/// `v` must be finite and >= 0.
pub fn non_negative(key: &str, v: f64) -> Checked {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(SettingsError::new(key, format!("expected a finite number >= 0, found {v}")))
    }
}

/// `v` must be in [0, 1].
pub fn fraction(key: &str, v: f64) -> Checked {
    if (0.0..=1.0).contains(&v) {
        Ok(())
    } else {
        Err(SettingsError::new(key, format!("expected a number in [0, 1], found {v}")))
    }
}

/// The count `v` must be at least `min`.
pub fn at_least(key: &str, v: usize, min: usize) -> Checked {
    if v >= min {
        Ok(())
    } else {
        Err(SettingsError::new(key, format!("expected a whole number >= {min}, found {v}")))
    }
}

/// `[lo, hi]` must be finite with `lo < hi`.
pub fn range(key: &str, lo: f64, hi: f64) -> Checked {
    if lo.is_finite() && hi.is_finite() && lo < hi {
        Ok(())
    } else {
        Err(SettingsError::new(key, format!("expected [lo, hi] with lo < hi, found [{lo}, {hi}]")))
    }
}

/// A change that makes valid settings invalid, for the validation tests.
#[cfg(test)]
pub(crate) type Spoil<T> = fn(&mut T);

/// Asserts that `validate` accepts `good` and that each spoiled copy of it is refused at its
/// key: the shape of every module's validation test.
#[cfg(test)]
pub(crate) fn assert_spoils_name_their_keys<T: Clone>(
    good: &T,
    validate: fn(&T) -> Checked,
    cases: &[(Spoil<T>, &str)],
) {
    assert_eq!(validate(good), Ok(()));
    for (spoil, key) in cases {
        let mut spoiled = good.clone();
        spoil(&mut spoiled);
        assert_eq!(validate(&spoiled).map_err(|e| e.key), Err(key.to_string()));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks_name_the_key_and_the_value_found() {
        assert_eq!(
            positive("tau", 0.0).unwrap_err().to_string(),
            "tau: expected a positive finite number, found 0"
        );
        assert!(non_negative("x", f64::NAN).is_err() && non_negative("x", 0.0).is_ok());
        assert!(fraction("p", 1.5).is_err() && fraction("p", 1.0).is_ok());
        assert_eq!(
            at_least("bins", 0, 1).unwrap_err().message,
            "expected a whole number >= 1, found 0"
        );
        assert!(range("range", 1.0, 1.0).is_err() && range("range", 0.0, 1.0).is_ok());
        assert_eq!(SettingsError::new("range", "m").within("bins.D").key, "bins.D.range");
    }
}
