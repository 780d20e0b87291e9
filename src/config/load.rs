//! Reading `pipeline.toml`: the embedded default under the user's file, then the profile, then
//! `--set` overrides; every error is located (file, key path, line).

use super::raw::RawConfig;
use crate::error::ConfigError;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The default `pipeline.toml`, embedded in the binary: the single source of every default.
pub const DEFAULT_CONFIG: &str = include_str!("../../pipeline.toml");

/// The profile used when none is named.
pub const DEFAULT_PROFILE: &str = "quick";

/// The configuration after merging, before validation, with what is needed to locate errors.
#[derive(Debug, Clone)]
pub struct MergedConfig {
    /// The deserialised raw configuration.
    pub raw: RawConfig,
    /// The merged table (without `profiles`), for fingerprints of the keys a stage reads.
    pub effective: toml::Table,
    /// The profile in effect.
    pub profile: String,
    /// The user's file, `None` when the embedded default is used.
    pub file: Option<PathBuf>,
    /// The user's file under the embedded default, without profile or `--set`: every value of
    /// the file is validated from it, also those the profile replaces. `None` without a file.
    pub file_only: Option<Box<MergedConfig>>,
    /// The values of the user's file that the profile in effect replaces.
    pub profile_overrides: Vec<ProfileOverride>,
    locator: Locator,
}

/// A value of the user's file that the active profile replaces (printed by `run` and `status`,
/// since the user who edited it would otherwise never know).
#[derive(Debug, Clone, PartialEq)]
pub struct ProfileOverride {
    /// Dotted key (`calibrate.budget`).
    pub key: String,
    /// The value in the file.
    pub file_value: toml::Value,
    /// The value of the profile.
    pub profile_value: toml::Value,
    /// The profile.
    pub profile: String,
    /// The other profiles that leave this key alone.
    pub other_profiles: Vec<String>,
}

impl std::fmt::Display for ProfileOverride {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} = {} is overridden by profile {} ({}); ",
            self.key, self.file_value, self.profile, self.profile_value
        )?;
        for p in &self.other_profiles {
            write!(f, "use --profile {p} or ")?;
        }
        write!(f, "edit [profiles.{}]", self.profile)
    }
}

/// Every leaf of a table as a dotted key (arrays are leaves).
fn leaves(table: &toml::Table, prefix: &str, out: &mut Vec<(String, toml::Value)>) {
    for (k, v) in table {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            toml::Value::Table(t) => leaves(t, &key, out),
            other => out.push((key, other.clone())),
        }
    }
}

fn get_dotted<'t>(table: &'t toml::Table, key: &str) -> Option<&'t toml::Value> {
    let mut parts = key.split('.');
    let mut current = table.get(parts.next()?)?;
    for part in parts {
        current = current.as_table()?.get(part)?;
    }
    Some(current)
}

impl MergedConfig {
    /// A configuration error at `key` (a dotted path such as `clean.max_gap` or
    /// `control.sources[0].units`), located in the file where the value came from.
    pub fn error(&self, key: &str, message: impl Into<String>) -> ConfigError {
        self.locator.error(key, message.into())
    }

    /// Whether the user's file itself (outside profiles) sets `key` (for
    /// [`MergedConfig::file_only`]; `control.sources[2].name` counts as `control.sources`).
    pub fn file_sets(&self, key: &str) -> bool {
        let key = key.split('[').next().unwrap_or(key);
        self.locator.file_keys.as_ref().is_some_and(|t| get_dotted(t, key).is_some())
    }
}

/// Where values came from, to name the file and line of a key.
#[derive(Debug, Clone)]
struct Locator {
    file: PathBuf,
    text: Option<String>,
    profile: String,
    overridden: BTreeSet<String>,
    /// The user's file alone (without profiles), where it is known.
    file_keys: Option<toml::Table>,
}

impl Locator {
    fn error(&self, key: &str, message: String) -> ConfigError {
        if self.overridden.iter().any(|o| key == o || key.starts_with(&format!("{o}."))) {
            return ConfigError {
                file: PathBuf::from("--set"),
                key: key.to_string(),
                line: None,
                message,
            };
        }
        let line = self.text.as_deref().and_then(|text| {
            let profile_key = format!("profiles.{}.{key}", self.profile);
            locate_line(text, &profile_key).or_else(|| locate_line(text, key))
        });
        ConfigError { file: self.file.clone(), key: key.to_string(), line, message }
    }
}

/// Splits `a.b[2].c` into `["a", "b", "[2]", "c"]`.
fn split_key(key: &str) -> Vec<String> {
    let mut parts = Vec::new();
    for dotted in key.split('.') {
        let mut rest = dotted;
        while let Some(open) = rest.find('[') {
            if open > 0 {
                parts.push(rest[..open].to_string());
            }
            let close = rest[open..].find(']').map(|c| open + c + 1).unwrap_or(rest.len());
            parts.push(rest[open..close].to_string());
            rest = &rest[close..];
        }
        if !rest.is_empty() {
            parts.push(rest.to_string());
        }
    }
    parts
}

/// 1-based line of the deepest existing part of `key` in a TOML text.
fn locate_line(text: &str, key: &str) -> Option<u64> {
    enum Node<'a> {
        Table(&'a dyn toml_edit::TableLike),
        Array(&'a toml_edit::ArrayOfTables),
        Leaf,
    }
    fn node(item: &toml_edit::Item) -> Node<'_> {
        match item {
            toml_edit::Item::ArrayOfTables(a) => Node::Array(a),
            _ => item.as_table_like().map(Node::Table).unwrap_or(Node::Leaf),
        }
    }
    let doc = toml_edit::ImDocument::parse(text.to_string()).ok()?;
    let mut current = Node::Table(doc.as_table());
    let mut span = None;
    for part in split_key(key) {
        let index = part.strip_prefix('[').and_then(|p| p.strip_suffix(']'));
        current = match (current, index) {
            (Node::Array(a), Some(i)) => {
                let Some(t) = i.parse().ok().and_then(|i: usize| a.get(i)) else { break };
                span = t.span().or(span);
                Node::Table(t)
            }
            (Node::Table(t), None) => {
                let Some((k, v)) = t.get_key_value(&part) else { break };
                span = k.span().or_else(|| v.span()).or(span);
                node(v)
            }
            _ => break,
        };
    }
    span.map(|s| line_of(text, s.start))
}

fn line_of(text: &str, offset: usize) -> u64 {
    text[..offset.min(text.len())].bytes().filter(|&b| b == b'\n').count() as u64 + 1
}

/// Merges `over` into `base`: tables merge key by key, anything else is replaced.
pub fn deep_merge(base: &mut toml::Table, over: &toml::Table) {
    for (k, v) in over {
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => deep_merge(b, o),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

fn parse_table(text: &str, file: &Path) -> Result<toml::Table, ConfigError> {
    text.parse::<toml::Table>().map_err(|e| {
        let line = e.span().map(|s| line_of(text, s.start));
        ConfigError {
            file: file.to_path_buf(),
            key: String::new(),
            line,
            message: format!("not valid TOML: {}", e.message()),
        }
    })
}

/// Sets `key` (dotted) to `value` in `table`, creating tables on the way.
fn set_key(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    let mut current = table;
    for part in &parts[..parts.len() - 1] {
        let entry = current
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        current = match entry {
            toml::Value::Table(t) => t,
            _ => return Err(format!("`{part}` is not a table, so `{key}` cannot be set")),
        };
    }
    current.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}

/// Parses one `--set key.path=value` override; the value is TOML (`10`, `true`, `"x"`,
/// `[1, 2]`), and a bare word is taken as a string.
pub fn parse_override(spec: &str) -> Result<(String, toml::Value), ConfigError> {
    let err = |message: String| ConfigError {
        file: PathBuf::from("--set"),
        key: spec.split('=').next().unwrap_or("").trim().to_string(),
        line: None,
        message,
    };
    let (key, value) =
        spec.split_once('=').ok_or_else(|| err("expected KEY.PATH=VALUE".to_string()))?;
    let key = key.trim();
    if key.is_empty() || key.split('.').any(|p| p.is_empty()) {
        return Err(err("expected a dotted key path before `=`".to_string()));
    }
    let value = value.trim();
    let parsed = format!("v = {value}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(value.to_string()));
    Ok((key.to_string(), parsed))
}

/// Loads and merges the configuration.
///
/// `path`: the user's file; `None` means `./pipeline.toml` when it exists, else the embedded
/// default. `profile`: `None` means [`DEFAULT_PROFILE`].
pub fn load_merged(
    path: Option<&Path>,
    profile: Option<&str>,
    overrides: &[String],
) -> Result<MergedConfig, ConfigError> {
    let (file, text) = match path {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| ConfigError {
                file: p.to_path_buf(),
                key: String::new(),
                line: None,
                message: format!("cannot read the configuration file: {e}"),
            })?;
            (Some(p.to_path_buf()), Some(text))
        }
        None => {
            let p = PathBuf::from("pipeline.toml");
            match std::fs::read_to_string(&p) {
                Ok(text) => (Some(p), Some(text)),
                Err(_) => (None, None),
            }
        }
    };
    merge(file, text, profile, overrides)
}

/// The embedded default configuration alone (whatever is in the current directory), with a
/// profile: the defaults of docs/model.md as tests, benchmarks and examples use them.
pub fn load_embedded(profile: &str) -> Result<MergedConfig, ConfigError> {
    merge(None, None, Some(profile), &[])
}

fn merge(
    file: Option<PathBuf>,
    text: Option<String>,
    profile: Option<&str>,
    overrides: &[String],
) -> Result<MergedConfig, ConfigError> {
    let embedded = PathBuf::from("<embedded pipeline.toml>");
    let mut merged = parse_table(DEFAULT_CONFIG, &embedded)?;
    let locator_file = file.clone().unwrap_or_else(|| embedded.clone());
    let mut user_table = None;
    if let (Some(f), Some(t)) = (&file, &text) {
        let user = parse_table(t, f)?;
        // Arrays of tables (the sources) are replaced as a whole by deep_merge.
        deep_merge(&mut merged, &user);
        user_table = Some(user);
    }
    // The file's own values, validated without any profile (see `MergedConfig::file_only`).
    let file_only = match &user_table {
        Some(user) => {
            Some(Box::new(merge_without_profile(&merged, user, &locator_file, text.clone())?))
        }
        None => None,
    };
    let profile = profile.unwrap_or(DEFAULT_PROFILE).to_string();
    let mut locator = Locator {
        file: locator_file,
        text: text.clone().or_else(|| Some(DEFAULT_CONFIG.to_string())),
        profile: profile.clone(),
        overridden: BTreeSet::new(),
        file_keys: None,
    };
    let profiles = match merged.get("profiles") {
        Some(toml::Value::Table(t)) => t.clone(),
        Some(_) => return Err(locator.error("profiles", "expected a table of profiles".into())),
        None => toml::Table::new(),
    };
    match profiles.get(&profile) {
        Some(toml::Value::Table(p)) => {
            let mut p = p.clone();
            if p.contains_key("profiles") {
                return Err(locator.error(
                    &format!("profiles.{profile}.profiles"),
                    "a profile cannot define profiles".into(),
                ));
            }
            deep_merge(&mut merged, &std::mem::take(&mut p));
        }
        Some(_) => {
            return Err(locator.error(&format!("profiles.{profile}"), "expected a table".into()))
        }
        None => {
            let known: Vec<&String> = profiles.keys().collect();
            return Err(ConfigError {
                file: PathBuf::from("--profile"),
                key: format!("profiles.{profile}"),
                line: None,
                message: format!("unknown profile `{profile}`; known profiles: {known:?}"),
            });
        }
    }
    for spec in overrides {
        let (key, value) = parse_override(spec)?;
        set_key(&mut merged, &key, value).map_err(|m| ConfigError {
            file: PathBuf::from("--set"),
            key: key.clone(),
            line: None,
            message: m,
        })?;
        locator.overridden.insert(key);
    }
    let raw = deserialize_raw(&merged, &locator)?;
    let profile_overrides = match (&user_table, profiles.get(&profile)) {
        (Some(user), Some(toml::Value::Table(active))) => {
            let mut file_values = Vec::new();
            let mut user = user.clone();
            user.remove("profiles");
            leaves(&user, "", &mut file_values);
            file_values
                .into_iter()
                .filter_map(|(key, file_value)| {
                    let profile_value = get_dotted(active, &key)?.clone();
                    (profile_value != file_value).then(|| ProfileOverride {
                        other_profiles: profiles
                            .iter()
                            .filter(|(name, p)| {
                                **name != profile
                                    && p.as_table().is_some_and(|t| get_dotted(t, &key).is_none())
                            })
                            .map(|(name, _)| name.clone())
                            .collect(),
                        key,
                        file_value,
                        profile_value,
                        profile: profile.clone(),
                    })
                })
                .collect()
        }
        _ => Vec::new(),
    };
    let mut effective = merged;
    effective.remove("profiles");
    Ok(MergedConfig { raw, effective, profile, file, file_only, profile_overrides, locator })
}

/// The merged embedded default and user file as they are, without a profile: the
/// configuration that [`MergedConfig::file_only`] validates.
fn merge_without_profile(
    merged: &toml::Table,
    user: &toml::Table,
    file: &Path,
    text: Option<String>,
) -> Result<MergedConfig, ConfigError> {
    let mut user = user.clone();
    user.remove("profiles");
    let locator = Locator {
        file: file.to_path_buf(),
        text,
        // No profile table is named like this, so lines are looked up at the top level.
        profile: "\u{0}".into(),
        overridden: BTreeSet::new(),
        file_keys: Some(user),
    };
    let mut table = merged.clone();
    table.remove("profiles");
    let raw = deserialize_raw(&table, &locator)?;
    Ok(MergedConfig {
        raw,
        effective: table,
        profile: String::new(),
        file: Some(file.to_path_buf()),
        file_only: None,
        profile_overrides: Vec::new(),
        locator,
    })
}

/// The raw configuration of a merged table, errors located by `locator`.
fn deserialize_raw(table: &toml::Table, locator: &Locator) -> Result<RawConfig, ConfigError> {
    let raw: RawConfig = serde_path_to_error::deserialize(toml::Value::Table(table.clone()))
        .map_err(|e| {
            let key = e.path().to_string();
            let message = describe_serde_error(&e.inner().to_string());
            locator.error(if key == "." { "" } else { &key }, message)
        })?;
    // The methods' tables are the registry's: one that no method owns is refused here, as
    // serde refuses an unknown key.
    if let Some((key, message)) = raw.calibrate.unknown_table() {
        return Err(locator.error(&format!("calibrate.{key}"), describe_serde_error(&message)));
    }
    Ok(raw)
}

/// Turns a serde message into one that says what was expected.
pub(super) fn describe_serde_error(message: &str) -> String {
    if message.starts_with("unknown field") {
        format!("{message} (unknown key: check its spelling against pipeline.toml)")
    } else {
        message.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_key_handles_indices() {
        assert_eq!(split_key("a.b[2].c"), vec!["a", "b", "[2]", "c"]);
    }

    #[test]
    fn locate_line_finds_nested_and_dotted_keys() {
        let text = "[a]\nx = 1\n\n[b.c]\ny = 2\n[p.q]\nb.c.z = 3\n";
        assert_eq!(locate_line(text, "a.x"), Some(2));
        assert_eq!(locate_line(text, "b.c.y"), Some(5));
        assert_eq!(locate_line(text, "p.q.b.c.z"), Some(7));
    }

    #[test]
    fn locate_line_walks_arrays_of_tables() {
        let text = "[[s]]\nn = 1\n[[s]]\nn = 2\nm = 3\n";
        assert_eq!(locate_line(text, "s[1].m"), Some(5));
    }

    #[test]
    fn parse_override_reads_toml_values_and_bare_words() {
        assert_eq!(parse_override("a.b=3").unwrap().1, toml::Value::Integer(3));
        assert_eq!(parse_override("a=f32").unwrap().1, toml::Value::String("f32".into()));
        assert!(parse_override("novalue").is_err());
    }
}
