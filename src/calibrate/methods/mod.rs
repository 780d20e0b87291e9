//! The registry of calibration methods (docs/model.md section 7): each method is one file here, a
//! [`Method`] that owns its name, its table of pipeline.toml (`[calibrate.<table>]`, a serde type
//! with `deny_unknown_fields`), the check of that table into its settings, what of them a run's
//! fingerprint holds, and how a run builds and drives its emitter.
//!
//! Adding an optimiser is one new file (its emitter and its [`Method`]) and one line of
//! [`BUILTIN`]; a program or a test may also [`register`] a method of its own at run time. The
//! configuration, the calibrate stage, `--method`, unit ids and the artefact paths all go
//! through [`MethodName`], a handle on the registered method.

mod cma_es;
mod cvt_map_elites;
mod nsga3;
mod random;

pub use cma_es::CmaEsMethodSettings;
pub use cvt_map_elites::CvtMapElitesSettings;
pub use nsga3::Nsga3MethodSettings;

use super::archive::{Centroids, CvtArchive};
use super::executor::{Executor, ExecutorSettings, Observer, RunResult};
use super::problem::Problem;
use super::settings::CentroidSettings;
use super::{Emitter, Member};
use crate::seed::Rng;
use crate::validate::{Checked, SettingsError};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::any::Any;
use std::path::Path;
use std::sync::{Arc, RwLock};

/// The methods shoal ships, in the order of `calibrate.methods`' default and of the report.
/// Adding one is a line here.
pub static BUILTIN: &[&dyn Method] = &[
    &cvt_map_elites::CvtMapElites,
    &cma_es::CmaEsMethod,
    &nsga3::Nsga3Method,
    &random::RandomMethod,
];

/// Methods registered at run time ([`register`]), after [`BUILTIN`].
static REGISTERED: RwLock<Vec<&'static dyn Method>> = RwLock::new(Vec::new());

/// A calibration method: its name, its settings and its runs.
pub trait Method: Sync + 'static {
    /// The name in `calibrate.methods`, on the command line (`--method`), in unit ids and in
    /// artefact paths (`derived/calibrate/<name>/run-<seed>`).
    fn name(&self) -> &'static str;

    /// Its table under `[calibrate]` (`cma_es` for `[calibrate.cma_es]`), if it has settings.
    fn table(&self) -> Option<&'static str> {
        None
    }

    /// Checks its table (`None` when the configuration has none) into its settings, which are
    /// checked whether or not `calibrate.methods` lists the method. Error keys are relative to
    /// `[calibrate]` (`cma_es.sigma0`, or `domain`).
    fn check(
        &self,
        table: Option<&toml::Value>,
        run: &RunShape<'_>,
    ) -> Result<MethodSettings, SettingsError>;

    /// The rules across its settings and the run's (`budget`...), checked after the run's own
    /// ([`crate::calibrate::CalibrateSettings::validate`]); keys relative to `[calibrate]`.
    fn validate_run(&self, _settings: &MethodSettings, _run: &RunShape<'_>) -> Checked {
        Ok(())
    }

    /// An estimate of the largest memory its runs take, checked up front; `listed` says whether
    /// `calibrate.methods` lists the method.
    fn memory(
        &self,
        _settings: &MethodSettings,
        _genome_len: usize,
        _listed: bool,
    ) -> Option<MemoryEstimate> {
        None
    }

    /// Runs one calibration: builds the emitter (and the archive, if the method keeps one) from
    /// `settings`, or resumes it from the job's checkpoint, and drives it ([`Job::run`]).
    fn run(&self, settings: &MethodSettings, job: Job<'_>) -> crate::Result<RunResult>;
}

/// A memory estimate of a method ([`Method::memory`]).
#[derive(Debug, Clone, PartialEq)]
pub struct MemoryEstimate {
    /// The full key that the refusal names (`sim.hidden`, `calibrate.nsga3.divisions`).
    pub key: &'static str,
    /// Bytes.
    pub bytes: u64,
    /// What would take them.
    pub what: String,
    /// Whether it is checked after the estimate of a batch of genomes (the order of the
    /// refusals when several estimates are too large).
    pub after_batch: bool,
}

/// What a method's check may read of the run beside its own table.
pub struct RunShape<'a> {
    /// Evaluations per run.
    pub budget: usize,
    /// Genomes per batch.
    pub batch: usize,
    /// Genome domain `[lo, hi]` (not yet checked to be a range).
    pub domain: (f64, f64),
    /// Weights per genome.
    pub genome_len: usize,
    /// A whole number at `key` (relative to `[calibrate]`), held to shoal's limit for that key.
    pub whole: &'a dyn Fn(&str, i64) -> Result<usize, SettingsError>,
}

/// Reads a method's table into its raw type, with serde's message and the key of the value it
/// names relative to `[calibrate]`; an absent table reads as an empty one (the type's defaults).
pub fn parse_table<T: DeserializeOwned>(
    table: &str,
    value: Option<&toml::Value>,
) -> Result<T, SettingsError> {
    let value = value.cloned().unwrap_or_else(|| toml::Value::Table(toml::Table::new()));
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        let key = if path == "." { table.to_string() } else { format!("{table}.{path}") };
        SettingsError::new(key, e.inner().to_string())
    })
}

/// A method's checked settings, of its own type, with their serialisation: the part of a run's
/// fingerprint (the calibrate parameters) that is the method's own.
#[derive(Clone)]
pub struct MethodSettings {
    value: Arc<dyn Any + Send + Sync>,
    fingerprint: serde_json::Map<String, serde_json::Value>,
}

impl MethodSettings {
    /// Wraps `value`, which must serialise as a struct (its fields become keys of the run's
    /// `calibrate` parameters).
    pub fn new<T: Any + Send + Sync + Serialize>(value: T) -> MethodSettings {
        let fingerprint = match serde_json::to_value(&value) {
            Ok(serde_json::Value::Object(map)) => map,
            Ok(other) => std::iter::once(("settings".to_string(), other)).collect(),
            Err(e) => std::iter::once((
                "settings".to_string(),
                serde_json::Value::String(format!("not serialisable: {e}")),
            ))
            .collect(),
        };
        MethodSettings { value: Arc::new(value), fingerprint }
    }

    /// The settings as their own type.
    pub fn get<T: Any>(&self) -> Option<&T> {
        self.value.downcast_ref()
    }

    /// The settings as their own type, or an error naming the method (a method's `run` given
    /// settings of another type).
    pub fn expect<T: Any>(&self, method: &str) -> crate::Result<&T> {
        self.get().ok_or_else(|| {
            crate::Error::Other(format!("method {method}: settings of another method"))
        })
    }

    /// Their serialisation, for the run's fingerprint.
    pub fn fingerprint(&self) -> &serde_json::Map<String, serde_json::Value> {
        &self.fingerprint
    }
}

impl std::fmt::Debug for MethodSettings {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.fingerprint.fmt(f)
    }
}

impl PartialEq for MethodSettings {
    fn eq(&self, other: &Self) -> bool {
        self.fingerprint == other.fingerprint
    }
}

impl Serialize for MethodSettings {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        self.fingerprint.serialize(serializer)
    }
}

/// One calibration run as the pipeline sets it up: what every method's [`Method::run`] hands
/// to the executor, whatever its emitter.
pub struct Job<'a> {
    /// The problem (the simulator scored against the reference).
    pub problem: &'a dyn Problem,
    /// Genome domain `[lo, hi]` for every weight.
    pub domain: (f64, f64),
    /// Genomes per batch.
    pub batch: usize,
    /// The executor's budget, seed, checkpoint and stop rules.
    pub executor: ExecutorSettings,
    /// The checkpoint to resume from, when the run resumes.
    pub resume: Option<&'a Path>,
    /// Called after every batch.
    pub observer: Option<Observer<'a>>,
    /// The centroids of a CVT (computed once and kept by the pipeline).
    pub centroids: &'a dyn Fn(&CentroidSettings) -> crate::Result<Centroids>,
}

impl Job<'_> {
    /// The genome domain as bounds.
    pub fn bounds(&self) -> crate::Result<super::Bounds> {
        super::Bounds::uniform(self.problem.dimension(), self.domain.0, self.domain.1)
    }

    /// Runs `emitter` (made only for a new run) under the executor, with `archive` (a new
    /// run's, if the method keeps one), or resumes the checkpoint. `tag` names the emitter in
    /// the checkpoint (`{"<tag>": <emitter state>}`).
    pub fn run<E: Emitter + Serialize + DeserializeOwned>(
        self,
        tag: &'static str,
        emitter: impl FnOnce() -> crate::Result<E>,
        archive: impl FnOnce() -> crate::Result<Option<CvtArchive>>,
    ) -> crate::Result<RunResult> {
        let executor = match self.resume {
            Some(path) => Executor::<_, Tagged<E>>::resume(self.problem, path, self.executor)?,
            None => {
                let tagged = Tagged { tag: tag.to_string(), emitter: emitter()? };
                let e = Executor::new(self.problem, tagged, self.executor);
                match archive()? {
                    Some(archive) => e.with_archive(archive)?,
                    None => e,
                }
            }
        };
        let mut executor = match self.observer {
            Some(observer) => executor.on_progress(observer),
            None => executor,
        };
        executor.run()
    }
}

/// An emitter under its tag in checkpoints, `{"<tag>": <state>}` (the form the checkpoints of
/// every version have).
#[derive(Debug, Clone, PartialEq)]
pub struct Tagged<E> {
    /// The tag.
    pub tag: String,
    /// The emitter.
    pub emitter: E,
}

impl<E: Serialize> Serialize for Tagged<E> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = serializer.serialize_map(Some(1))?;
        map.serialize_entry(&self.tag, &self.emitter)?;
        map.end()
    }
}

impl<'de, E: Deserialize<'de>> Deserialize<'de> for Tagged<E> {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct One<E>(std::marker::PhantomData<E>);
        impl<'de, E: Deserialize<'de>> serde::de::Visitor<'de> for One<E> {
            type Value = Tagged<E>;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("an emitter under its tag")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> Result<Self::Value, A::Error> {
                let Some((tag, emitter)) = map.next_entry::<String, E>()? else {
                    return Err(serde::de::Error::invalid_length(0, &self));
                };
                if map.next_key::<serde::de::IgnoredAny>()?.is_some() {
                    return Err(serde::de::Error::invalid_length(2, &self));
                }
                Ok(Tagged { tag, emitter })
            }
        }
        deserializer.deserialize_map(One(std::marker::PhantomData))
    }
}

impl<E: Emitter> Emitter for Tagged<E> {
    fn ask(&mut self, archive: Option<&CvtArchive>, rng: &mut Rng) -> crate::Result<Vec<Vec<f64>>> {
        self.emitter.ask(archive, rng)
    }

    fn tell(
        &mut self,
        genomes: &[Vec<f64>],
        evaluations: &[super::Evaluation],
        first_index: u64,
        rng: &mut Rng,
    ) {
        self.emitter.tell(genomes, evaluations, first_index, rng)
    }

    fn needs_archive(&self) -> bool {
        self.emitter.needs_archive()
    }

    fn population(&self) -> Vec<Member> {
        self.emitter.population()
    }

    fn log(&self) -> Vec<(String, f64)> {
        self.emitter.log()
    }
}

/// Registers `method` after the built-in ones and those registered before, so that the
/// configuration, `--method` and the pipeline know it. Errors when its name or its table is
/// taken.
pub fn register(method: &'static dyn Method) -> crate::Result<MethodName> {
    let mut registered = REGISTERED.write().unwrap_or_else(|e| e.into_inner());
    let taken = BUILTIN.iter().chain(registered.iter()).find(|m| {
        m.name() == method.name() || (m.table().is_some() && m.table() == method.table())
    });
    if let Some(m) = taken {
        if std::ptr::addr_eq(*m as *const dyn Method, method as *const dyn Method) {
            return Ok(MethodName(method));
        }
        return Err(crate::Error::Usage(format!(
            "method `{}` (table {:?}): its name or table is method `{}`'s",
            method.name(),
            method.table(),
            m.name()
        )));
    }
    registered.push(method);
    Ok(MethodName(method))
}

/// A calibration method: a handle on a registered [`Method`], compared by name and ordered as
/// registered.
#[derive(Clone, Copy)]
pub struct MethodName(&'static dyn Method);

impl MethodName {
    /// CVT-MAP-Elites (quality diversity).
    pub const CVT_MAP_ELITES: MethodName = MethodName(&cvt_map_elites::CvtMapElites);
    /// CMA-ES with IPOP restarts.
    pub const CMA_ES: MethodName = MethodName(&cma_es::CmaEsMethod);
    /// NSGA-III on the four similarity scores.
    pub const NSGA3: MethodName = MethodName(&nsga3::Nsga3Method);
    /// Uniform random search (the floor).
    pub const RANDOM: MethodName = MethodName(&random::RandomMethod);

    /// The built-in methods, in the order of the report.
    pub const BUILTIN: [MethodName; 4] =
        [MethodName::CVT_MAP_ELITES, MethodName::CMA_ES, MethodName::NSGA3, MethodName::RANDOM];

    /// Every registered method: the built-in ones, then those of [`register`].
    pub fn all() -> Vec<MethodName> {
        let registered = REGISTERED.read().unwrap_or_else(|e| e.into_inner());
        BUILTIN.iter().chain(registered.iter()).map(|&m| MethodName(m)).collect()
    }

    /// The name used in pipeline.toml, on the command line and in artefact paths.
    pub fn as_str(&self) -> &'static str {
        self.0.name()
    }

    /// The method.
    pub fn method(&self) -> &'static dyn Method {
        self.0
    }

    /// Parses a method name among the registered methods.
    pub fn parse(name: &str) -> Option<MethodName> {
        MethodName::all().into_iter().find(|m| m.as_str() == name)
    }

    /// The names of every registered method (for messages).
    pub fn names() -> Vec<&'static str> {
        MethodName::all().iter().map(|m| m.as_str()).collect()
    }

    fn position(&self) -> usize {
        MethodName::all().iter().position(|m| m == self).unwrap_or(usize::MAX)
    }
}

impl PartialEq for MethodName {
    fn eq(&self, other: &Self) -> bool {
        self.as_str() == other.as_str()
    }
}

impl Eq for MethodName {}

impl std::hash::Hash for MethodName {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        self.as_str().hash(state)
    }
}

impl PartialOrd for MethodName {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for MethodName {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        (self.position(), self.as_str()).cmp(&(other.position(), other.as_str()))
    }
}

impl std::fmt::Debug for MethodName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "MethodName({:?})", self.as_str())
    }
}

impl std::fmt::Display for MethodName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl Serialize for MethodName {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.as_str())
    }
}

impl<'de> Deserialize<'de> for MethodName {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let name = String::deserialize(deserializer)?;
        MethodName::parse(&name).ok_or_else(|| {
            serde::de::Error::custom(format!(
                "unknown variant `{name}`, {}",
                expected_one_of(&MethodName::names())
            ))
        })
    }
}

/// serde's list of what was expected (`expected one of `a`, `b``), for messages that read as
/// serde's own.
pub fn expected_one_of(names: &[&str]) -> String {
    let quoted: Vec<String> = names.iter().map(|n| format!("`{n}`")).collect();
    match quoted.as_slice() {
        [] => "there are no variants".to_string(),
        [one] => format!("expected {one}"),
        [a, b] => format!("expected {a} or {b}"),
        many => format!("expected one of {}", many.join(", ")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn method_names_round_trip() {
        for m in MethodName::all() {
            assert_eq!(MethodName::parse(m.as_str()), Some(m));
            let json = serde_json::to_string(&m).unwrap();
            assert_eq!(serde_json::from_str::<MethodName>(&json).unwrap(), m);
        }
    }

    #[test]
    fn builtin_methods_keep_their_order_and_names() {
        let names: Vec<&str> = MethodName::BUILTIN.iter().map(|m| m.as_str()).collect();
        assert_eq!(names, ["cvt-map-elites", "cma-es", "nsga3", "random"]);
        assert!(MethodName::CVT_MAP_ELITES < MethodName::RANDOM);
        let e = serde_json::from_str::<MethodName>("\"cmaes\"").unwrap_err();
        assert!(e
            .to_string()
            .starts_with("unknown variant `cmaes`, expected one of `cvt-map-elites`"));
    }

    #[test]
    fn a_tagged_emitter_serialises_as_the_externally_tagged_enum_did() {
        #[derive(Serialize, Deserialize, PartialEq, Debug)]
        struct E {
            x: u32,
        }
        let t = Tagged { tag: "cma_es".into(), emitter: E { x: 3 } };
        let text = serde_json::to_string_pretty(&t).unwrap();
        assert_eq!(text, "{\n  \"cma_es\": {\n    \"x\": 3\n  }\n}");
        assert_eq!(serde_json::from_str::<Tagged<E>>(&text).unwrap(), t);
    }
}
