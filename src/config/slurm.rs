//! pipeline.toml `[slurm]`: the settings of `shoal slurm submit`'s jobs, in the configuration
//! with every other table; the [`crate::slurm`] module, above the pipeline, submits them.

use serde::{Deserialize, Serialize};

/// pipeline.toml `[slurm]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SlurmSettings {
    /// `--partition` (empty: the cluster's default).
    pub partition: String,
    /// `--account` (empty: none).
    pub account: String,
    /// `--qos` (empty: none).
    pub qos: String,
    /// `--time` of each job.
    pub time: String,
    /// `--cpus-per-task`, and `--jobs` of shoal in each job.
    pub cpus_per_task: usize,
    /// `--mem` (empty: the partition's default).
    pub mem: String,
    /// At most this many array tasks at once (0: no limit).
    pub array_parallelism: usize,
    /// Seconds before the time limit at which Slurm sends SIGUSR1.
    pub signal_grace_s: u32,
    /// Extra `#SBATCH` lines.
    pub sbatch: Vec<String>,
    /// Shell lines run at the start of every job (`module load ...`).
    pub setup: Vec<String>,
    /// The shoal binary on the nodes (empty: this binary).
    pub shoal: String,
}

impl SlurmSettings {
    /// Checks every setting, with its key in `[slurm]` ([`crate::validate`]): the words that go
    /// into `#SBATCH` lines (one word, one line), the time and memory formats, the CPUs and the
    /// warning signal's lead. `shoal slurm submit` checks its flags by the same rules.
    pub fn validate(&self) -> crate::validate::Checked {
        use crate::validate::{at_least, SettingsError};
        for (key, v) in
            [("partition", &self.partition), ("account", &self.account), ("qos", &self.qos)]
        {
            if v.chars().any(char::is_whitespace) {
                return Err(SettingsError::new(key, format!("expected one word, found \"{v}\"")));
            }
        }
        let t = &self.time;
        if !valid_time(t) {
            return Err(SettingsError::new(
                "time",
                format!(
                    "expected a Slurm time such as \"4:00:00\" or \"1-12:00:00\", found \"{t}\""
                ),
            ));
        }
        let m = &self.mem;
        if !m.is_empty() && !valid_mem(m) {
            return Err(SettingsError::new(
                "mem",
                format!("expected a size such as \"4G\" or \"500M\", found \"{m}\""),
            ));
        }
        at_least("cpus_per_task", self.cpus_per_task, 1)?;
        at_least("signal_grace_s", self.signal_grace_s as usize, 1)?;
        if self.signal_grace_s > 65535 {
            return Err(SettingsError::new(
                "signal_grace_s",
                format!("expected at most 65535, found {}", self.signal_grace_s),
            ));
        }
        for (key, lines) in [("sbatch", &self.sbatch), ("setup", &self.setup)] {
            if lines.iter().any(|l| l.contains(['\n', '\r'])) {
                return Err(SettingsError::new(key, "expected a single line"));
            }
        }
        if self.shoal.contains(['\n', '\r']) {
            return Err(SettingsError::new("shoal", "expected a single line"));
        }
        Ok(())
    }
}

/// Whether `t` is a Slurm time: `M`, `M:S`, `H:M:S`, `D-H`, `D-H:M`, `D-H:M:S`, or `UNLIMITED`.
pub fn valid_time(t: &str) -> bool {
    if t.eq_ignore_ascii_case("unlimited") || t.eq_ignore_ascii_case("infinite") {
        return true;
    }
    let digits = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_ascii_digit());
    let (days, rest) = match t.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, t),
    };
    if days.is_some_and(|d| !digits(d)) {
        return false;
    }
    let parts: Vec<&str> = rest.split(':').collect();
    parts.len() <= 3 && parts.iter().all(|p| digits(p))
}

/// Whether `m` is a Slurm memory size: digits and an optional K, M, G or T.
pub fn valid_mem(m: &str) -> bool {
    let number = m.trim_end_matches(['K', 'M', 'G', 'T', 'k', 'm', 'g', 't']);
    m.len() - number.len() <= 1 && !number.is_empty() && number.chars().all(|c| c.is_ascii_digit())
}
