//! The identity of a unit of work: its stage, and the method and run it is of, if any.
//!
//! The text form (`clean`, `mixed/cma-es`, `calibrate/cma-es/run-3`) names the unit in the lock,
//! in leases, in `shoal status` and in Slurm's task list; it is written by [`UnitId`]'s `Display`
//! and read back, once, by its `FromStr` (where the lock file is read). Everything in between
//! compares the typed fields.

use super::stages::StageId;
use super::RunKey;
use crate::config::MethodName;
use crate::error::{Error, Result};
use std::cmp::Ordering;

/// Which unit of work: `<stage>[/<method>[/run-<seed>]]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct UnitId {
    /// The stage.
    pub stage: StageId,
    /// The method, for the units of one method (mixed) or one run (calibrate, evaluate).
    pub method: Option<MethodName>,
    /// The run (its seed), for the units of one run.
    pub run: Option<u64>,
}

impl UnitId {
    /// The one unit of a stage that does not split its work (`clean`, `stats`...).
    pub fn whole(stage: StageId) -> UnitId {
        UnitId { stage, method: None, run: None }
    }

    /// The unit of one method in `stage` (`mixed/<method>`).
    pub fn of_method(stage: StageId, method: MethodName) -> UnitId {
        UnitId { stage, method: Some(method), run: None }
    }

    /// The unit of one run in `stage` (`<stage>/<method>/run-<seed>`).
    pub fn of_run(stage: StageId, run: RunKey) -> UnitId {
        UnitId { stage, method: Some(run.method), run: Some(run.seed) }
    }

    /// The run this unit is of, `None` for a unit of no run (clean, mixed, stats...).
    pub fn run_key(&self) -> Option<RunKey> {
        Some(RunKey { method: self.method?, seed: self.run? })
    }
}

impl std::fmt::Display for UnitId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut text = self.stage.as_str().to_string();
        if let Some(method) = self.method {
            text.push('/');
            text.push_str(method.as_str());
        }
        if let Some(run) = self.run {
            text.push_str(&format!("/run-{run}"));
        }
        // `pad`, so that `{:<28}` aligns the columns of `shoal status` and the run log.
        f.pad(&text)
    }
}

impl std::str::FromStr for UnitId {
    type Err = Error;

    fn from_str(text: &str) -> Result<UnitId> {
        let bad = |why: String| Error::Usage(format!("unknown unit `{text}`: {why}"));
        let mut parts = text.split('/');
        let stage_name = parts.next().unwrap_or_default();
        let stage = super::stages::by_name(stage_name).ok_or_else(|| {
            let names: Vec<&str> = super::stages::all().iter().map(|s| s.name()).collect();
            bad(format!("`{stage_name}` is not a stage; stages: {}", names.join(", ")))
        })?;
        let method = match parts.next() {
            None => None,
            Some(name) => Some(MethodName::parse(name).ok_or_else(|| {
                let names = MethodName::names();
                bad(format!("`{name}` is not a method; methods: {}", names.join(", ")))
            })?),
        };
        let run = match parts.next() {
            None => None,
            Some(part) => Some(
                part.strip_prefix("run-")
                    .and_then(|n| n.parse::<u64>().ok())
                    .filter(|n| part == format!("run-{n}"))
                    .ok_or_else(|| bad(format!("expected `run-<seed>`, found `{part}`")))?,
            ),
        };
        if parts.next().is_some() {
            return Err(bad("expected <stage>[/<method>[/run-<seed>]]".into()));
        }
        Ok(UnitId { stage: stage.id(), method, run })
    }
}

/// Units are ordered by their text, as the lock's keys always were, so that the lock file
/// keeps its order (`run-10` before `run-2`).
impl Ord for UnitId {
    fn cmp(&self, other: &Self) -> Ordering {
        self.to_string().cmp(&other.to_string())
    }
}

impl PartialOrd for UnitId {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl serde::Serialize for UnitId {
    fn serialize<S: serde::Serializer>(
        &self,
        serializer: S,
    ) -> std::result::Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for UnitId {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<UnitId, D::Error> {
        let text = String::deserialize(d)?;
        text.parse().map_err(|e| match e {
            Error::Usage(message) => serde::de::Error::custom(message),
            other => serde::de::Error::custom(other),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_ids_print_and_parse_as_the_lock_names_them() {
        let run = RunKey { method: MethodName::CMA_ES, seed: 3 };
        for (id, text) in [
            (UnitId::whole(StageId::Clean), "clean"),
            (UnitId::of_method(StageId::Mixed, MethodName::NSGA3), "mixed/nsga3"),
            (UnitId::of_run(StageId::Calibrate, run), "calibrate/cma-es/run-3"),
            (UnitId::of_run(StageId::Evaluate, run), "evaluate/cma-es/run-3"),
        ] {
            assert_eq!(id.to_string(), text);
            assert_eq!(text.parse::<UnitId>().unwrap(), id);
        }
        assert_eq!(format!("{:<10}|", UnitId::whole(StageId::Stats)), "stats     |");
        assert_eq!(UnitId::of_run(StageId::Calibrate, run).run_key(), Some(run));
        assert_eq!(UnitId::of_method(StageId::Mixed, MethodName::CMA_ES).run_key(), None);
    }

    #[test]
    fn unknown_unit_ids_are_refused_naming_the_bad_part() {
        for (text, says) in [
            ("calibrat/cma-es/run-1", "not a stage"),
            ("calibrate/cmaes/run-1", "not a method"),
            ("calibrate/cma-es/run-x", "run-<seed>"),
            ("calibrate/cma-es/run-01", "run-<seed>"),
            ("calibrate/cma-es/run-1/more", "expected <stage>"),
        ] {
            let e = text.parse::<UnitId>().unwrap_err().to_string();
            assert!(e.contains(text) && e.contains(says), "{text}: {e}");
        }
    }

    #[test]
    fn a_lock_with_an_unknown_unit_is_refused_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("shoal.lock");
        std::fs::write(&path, r#"{"units": {"calibrat/cma-es/run-1": {}}}"#).unwrap();
        let e = super::super::lock::Lock::read(&path).unwrap_err().to_string();
        assert!(
            e.contains("unknown unit `calibrat/cma-es/run-1`: `calibrat` is not a stage"),
            "{e}"
        );
        assert!(e.contains("delete it to rebuild"), "{e}");
    }

    #[test]
    fn unit_ids_sort_as_their_text() {
        let id = |t: &str| t.parse::<UnitId>().unwrap();
        let mut ids = [id("calibrate/cma-es/run-2"), id("calibrate/cma-es/run-10"), id("clean")];
        ids.sort();
        let texts: Vec<String> = ids.iter().map(|i| i.to_string()).collect();
        assert_eq!(texts, ["calibrate/cma-es/run-10", "calibrate/cma-es/run-2", "clean"]);
    }
}
