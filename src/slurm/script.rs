//! The sbatch scripts of a submission: the upstream job, the calibration array and the final
//! `shoal run`.

use super::SlurmSettings;
use std::fmt::Write as _;
use std::path::Path;

/// Quotes `s` for a POSIX shell (unchanged when it needs no quoting).
pub fn sh_quote(s: &str) -> String {
    let plain =
        !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || "_./=:,+-@%".contains(c));
    if plain {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// Which job a script is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Brings synth, clean and metrics up to date.
    Upstream,
    /// One task per stale calibration unit.
    Array,
    /// `shoal run`: evaluate, stats, figures and report.
    Final,
}

impl Kind {
    /// File stem of the script, and job name suffix.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Upstream => "upstream",
            Kind::Array => "calibrate",
            Kind::Final => "final",
        }
    }
}

/// One task of the array.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Task {
    /// Index in the array.
    pub index: usize,
    /// Method.
    pub method: String,
    /// Run seed.
    pub run: u64,
    /// Unit id in the lock (`calibrate/cma-es/run-3`).
    pub unit: crate::pipeline::UnitId,
}

impl Task {
    /// The task's log and result file stem: the unit id with `-` for `/`.
    pub fn stem(&self) -> String {
        self.unit.to_string().replace('/', "-")
    }
}

/// What every script needs.
pub struct ScriptInputs<'a> {
    /// Slurm settings (after flags).
    pub slurm: &'a SlurmSettings,
    /// The submission's folder (absolute).
    pub dir: &'a Path,
    /// Folder the jobs run in (absolute): where `submit` ran.
    pub workdir: &'a Path,
    /// The shoal binary on the nodes.
    pub shoal: &'a str,
    /// Global options given to submit (`--config`, `--profile`, `--set`), passed unchanged.
    pub globals: &'a [String],
}

/// The exit code of shoal stopped by Slurm's warning signal (SIGUSR1).
fn usr1_code() -> i32 {
    crate::interrupt::Signal::User1.exit_code()
}

/// The script of `kind`; `tasks` only for the array.
pub fn render(kind: Kind, inputs: &ScriptInputs, tasks: &[Task]) -> String {
    let s = inputs.slurm;
    let dir = inputs.dir.display().to_string();
    let mut out = String::from("#!/bin/bash\n");
    let mut sbatch = |line: String| {
        let _ = writeln!(out, "#SBATCH {line}");
    };
    sbatch(format!("--job-name=shoal-{}", kind.name()));
    sbatch(format!("--chdir={}", sh_quote(&inputs.workdir.display().to_string())));
    let pattern = if kind == Kind::Array { "slurm-%A_%a.out" } else { "slurm-%j.out" };
    sbatch(format!("--output={}", sh_quote(&format!("{dir}/logs/{}-{pattern}", kind.name()))));
    sbatch("--open-mode=append".into());
    sbatch("--nodes=1".into());
    sbatch("--ntasks=1".into());
    sbatch(format!("--cpus-per-task={}", s.cpus_per_task));
    sbatch(format!("--time={}", s.time));
    if !s.mem.is_empty() {
        sbatch(format!("--mem={}", s.mem));
    }
    for (flag, value) in [("partition", &s.partition), ("account", &s.account), ("qos", &s.qos)] {
        if !value.is_empty() {
            sbatch(format!("--{flag}={value}"));
        }
    }
    if kind == Kind::Array {
        let last = tasks.len().saturating_sub(1);
        let limit = if s.array_parallelism > 0 {
            format!("%{}", s.array_parallelism)
        } else {
            String::new()
        };
        sbatch(format!("--array=0-{last}{limit}"));
        sbatch("--requeue".into());
        sbatch(format!("--signal=B:USR1@{}", s.signal_grace_s));
    }
    for line in &s.sbatch {
        let line = line.trim();
        sbatch(line.strip_prefix("#SBATCH").map(str::trim).unwrap_or(line).to_string());
    }
    out.push_str("set -u\n\n");
    match kind {
        Kind::Array => {
            out.push_str(
                "# One calibration unit per array task.\ncase \"${SLURM_ARRAY_TASK_ID:-}\" in\n",
            );
            for t in tasks {
                let _ = writeln!(
                    out,
                    "  {}) method={}; run={}; name={} ;;",
                    t.index,
                    sh_quote(&t.method),
                    t.run,
                    sh_quote(&t.stem())
                );
            }
            out.push_str(
                "  *) echo \"shoal: no calibration unit for array task ${SLURM_ARRAY_TASK_ID:-?}\" >&2; exit 2 ;;\nesac\n",
            );
        }
        _ => {
            let _ = writeln!(out, "name={}", kind.name());
        }
    }
    let _ = writeln!(out, "dir={}", sh_quote(&dir));
    out.push_str(
        "log=\"$dir/logs/$name.log\"\nmkdir -p \"$dir/logs\" \"$dir/results\"\nexec >>\"$log\" 2>&1\n",
    );
    out.push_str(
        "echo \"== $(date -u +%Y-%m-%dT%H:%M:%SZ) $name: job ${SLURM_JOB_ID:-?} on $(hostname), restart ${SLURM_RESTART_COUNT:-0}\"\n",
    );
    for line in &s.setup {
        let _ = writeln!(out, "{line}");
    }
    let mut command = vec![sh_quote(inputs.shoal)];
    command.extend(inputs.globals.iter().map(|g| sh_quote(g)));
    match kind {
        Kind::Upstream => command.push("metrics".into()),
        Kind::Array => command.extend(
            ["calibrate", "--method", "\"$method\"", "--run", "\"$run\""].map(String::from),
        ),
        Kind::Final => command.push("run".into()),
    }
    command.push("--jobs".into());
    command.push("\"${SLURM_CPUS_PER_TASK:-1}\"".into());
    let _ = write!(
        out,
        r#"
# shoal runs in the background so that this shell can pass on Slurm's warning (SIGUSR1, sent
# to this shell only by --signal=B:...); SIGTERM reaches shoal directly from Slurm.
{command} &
pid=$!
trap 'signalled=1; kill -USR1 "$pid" 2>/dev/null' USR1
trap 'signalled=1' TERM INT
rc=127
while :; do
  signalled=0
  wait "$pid"; status=$?
  [ "$status" = 127 ] && break
  rc=$status
  [ "$signalled" = 1 ] || break
done
"#,
        command = command.join(" ")
    );
    if kind == Kind::Array {
        let _ = write!(
            out,
            r#"if [ "$rc" = {usr1} ] && [ -n "${{SLURM_JOB_ID:-}}" ]; then
  echo "== time limit near: checkpoint written; requeueing job $SLURM_JOB_ID to resume it"
  if scontrol requeue "$SLURM_JOB_ID"; then
    exit 0
  fi
  echo "== scontrol requeue failed: run shoal slurm submit again to resume from the checkpoint"
fi
"#,
            usr1 = usr1_code()
        );
    }
    out.push_str(
        "echo \"$rc\" > \"$dir/results/$name.exit\"\necho \"== exit $rc\"\nexit \"$rc\"\n",
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> SlurmSettings {
        SlurmSettings {
            partition: "short".into(),
            account: String::new(),
            qos: String::new(),
            time: "1:00:00".into(),
            cpus_per_task: 4,
            mem: "2G".into(),
            array_parallelism: 5,
            signal_grace_s: 120,
            sbatch: vec!["--constraint=avx2".into()],
            setup: vec!["module load gcc".into()],
            shoal: String::new(),
        }
    }

    #[test]
    fn quoting_leaves_plain_words_and_protects_the_rest() {
        assert_eq!(sh_quote("calibrate.runs=3"), "calibrate.runs=3");
        assert_eq!(sh_quote("a b"), "'a b'");
        assert_eq!(sh_quote("it's"), "'it'\\''s'");
        assert_eq!(sh_quote(""), "''");
    }

    #[test]
    fn the_array_script_maps_each_task_to_its_unit_and_requeues_on_the_warning() {
        let s = settings();
        let globals = vec!["--profile".to_string(), "paper".to_string()];
        let inputs = ScriptInputs {
            slurm: &s,
            dir: Path::new("/p/derived/slurm/x"),
            workdir: Path::new("/p"),
            shoal: "/opt/shoal",
            globals: &globals,
        };
        let tasks: Vec<Task> = (0..3)
            .map(|i| Task {
                index: i,
                method: "cma-es".into(),
                run: i as u64,
                unit: format!("calibrate/cma-es/run-{i}").parse().unwrap(),
            })
            .collect();
        let text = render(Kind::Array, &inputs, &tasks);
        for needle in [
            "#SBATCH --array=0-2%5",
            "#SBATCH --signal=B:USR1@120",
            "#SBATCH --requeue",
            "#SBATCH --partition=short",
            "#SBATCH --constraint=avx2",
            "  2) method=cma-es; run=2; name=calibrate-cma-es-run-2 ;;",
            "/opt/shoal --profile paper calibrate --method \"$method\" --run \"$run\" --jobs",
            "scontrol requeue",
            "module load gcc",
        ] {
            assert!(text.contains(needle), "{needle:?} missing from\n{text}");
        }
        assert!(!text.contains("--account"));
        let fin = render(Kind::Final, &inputs, &[]);
        assert!(fin.contains("/opt/shoal --profile paper run --jobs"));
        assert!(!fin.contains("--array") && !fin.contains("scontrol requeue"));
    }
}
