//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The shared real tracking data (`../shared/data` beside the repository).
///
/// Returns `None` (after printing why) when the folder is missing on a user's machine, so the
/// caller can skip; under CI (`CI=true`) a missing folder is a test failure.
pub fn shared_data() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if dir.is_dir() {
        return Some(dir);
    }
    if std::env::var("CI").map(|v| v == "true").unwrap_or(false) {
        panic!("CI=true but the shared tracking data is missing at {}", dir.display());
    }
    eprintln!("skipping: shared tracking data not found at {}", dir.display());
    None
}

/// The trial-reading flags of the 3D-ZeF recordings (`3dzef20_cscan/3d_ZebraFish_*.csv`: a long
/// CSV with `frame,id,3d_x,3d_y,...` in centimetres).
pub const ZEF_READ_FLAGS: [&str; 6] =
    ["--format", "long-csv", "--columns", "frame=frame,id=id,x=3d_x,y=3d_y", "--units", "cm"];

/// A temporary project folder in which the `shoal` binary runs.
pub struct Project {
    /// The folder (deleted on drop).
    pub dir: tempfile::TempDir,
}

/// What a `shoal` invocation returned.
pub struct Outcome {
    /// Exit code.
    pub code: i32,
    /// Standard output.
    pub stdout: String,
    /// Standard error.
    pub stderr: String,
}

impl Outcome {
    /// Asserts success and returns self, printing both streams on failure.
    pub fn ok(self) -> Self {
        assert_eq!(
            self.code, 0,
            "shoal failed\nstdout:\n{}\nstderr:\n{}",
            self.stdout, self.stderr
        );
        self
    }

    /// Asserts the exit code, printing both streams on failure.
    pub fn code(self, expected: i32) -> Self {
        assert_eq!(
            self.code, expected,
            "unexpected exit code\nstdout:\n{}\nstderr:\n{}",
            self.stdout, self.stderr
        );
        self
    }

    /// Asserts that stdout or stderr contains every needle.
    pub fn says(self, needles: &[&str]) -> Self {
        let all = format!("{}\n{}", self.stdout, self.stderr);
        for n in needles {
            assert!(all.contains(n), "expected {n:?} in the output:\n{all}");
        }
        self
    }
}

/// A tiny configuration that runs the data stages in a second: 2 short synthetic trials.
pub const TINY_CONFIG: &str = r#"
[synth]
trials = 2
frames = 600

[profiles.quick]
synth.trials = 2
synth.frames = 600
sim.frames = 200
calibrate.runs = 1
calibrate.budget = 240
calibrate.batch = 60
calibrate.map_elites.initial_batch = 120
calibrate.map_elites.kmeans_samples = 2000
calibrate.cma_es.population = 60
calibrate.nsga3.population = 60
evaluate.repeats = 2
"#;

impl Project {
    /// An empty project with `pipeline.toml` holding `config`.
    pub fn with_config(config: &str) -> Project {
        let dir = tempfile::tempdir().expect("temporary folder");
        std::fs::write(dir.path().join("pipeline.toml"), config).expect("write pipeline.toml");
        Project { dir }
    }

    /// A path inside the project.
    pub fn path(&self, rel: &str) -> PathBuf {
        self.dir.path().join(rel)
    }

    /// Runs `shoal ARGS` in the project folder.
    pub fn shoal(&self, args: &[&str]) -> Outcome {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_shoal"))
            .args(args)
            .current_dir(self.dir.path())
            .env_remove("RUST_LOG")
            .output()
            .expect("run shoal");
        Outcome {
            code: out.status.code().unwrap_or(-1),
            stdout: String::from_utf8_lossy(&out.stdout).to_string(),
            stderr: String::from_utf8_lossy(&out.stderr).to_string(),
        }
    }
}

/// The content of an artefact with the report's timings removed: its date and its table of
/// stage wall times come from the clock and the lock's timings, the one part of two runs of
/// the same configuration that differs. Other files are returned unchanged.
pub fn without_timings(rel: &str, bytes: &[u8]) -> Vec<u8> {
    if !(rel.ends_with("report.md") || rel.ends_with("report.html")) {
        return bytes.to_vec();
    }
    let text = String::from_utf8_lossy(bytes);
    let stages = [
        "synth",
        "clean",
        "metrics",
        "calibrate",
        "evaluate",
        "mixed",
        "stats",
        "figures",
        "report",
    ];
    let kept: Vec<&str> = text
        .lines()
        .filter(|line| {
            let bare: String = line.chars().filter(|c| !c.is_ascii_digit() && *c != '.').collect();
            let dated = line.starts_with("| Date |") || line.starts_with("<tr><td>Date</td>");
            let timed = stages.iter().any(|s| {
                bare == format!("| {s} |  |")
                    || bare == format!("<tr><td>{s}</td><td class=\"num\"></td></tr>")
            });
            !dated && !timed
        })
        .collect();
    kept.join("\n").into_bytes()
}

/// Every artefact under `raw/`, `derived/` and `reports/` of a project, with
/// [`without_timings`] applied; the lock, its lock file, leases and Slurm submissions left out.
pub fn artefacts(dir: &std::path::Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    use std::collections::BTreeMap;
    use std::path::Path;
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        let Ok(entries) = std::fs::read_dir(dir) else { return };
        for entry in entries.flatten() {
            let p = entry.path();
            let rel = p.strip_prefix(root).unwrap().to_string_lossy().to_string();
            if p.is_dir() {
                if rel != "derived/leases" && rel != "derived/slurm" {
                    walk(root, &p, out);
                }
            } else if !rel.starts_with("derived/shoal.lock") {
                let bytes = std::fs::read(&p).unwrap();
                out.insert(rel.clone(), without_timings(&rel, &bytes));
            }
        }
    }
    let mut out = BTreeMap::new();
    for top in ["raw", "derived", "reports"] {
        walk(dir, &dir.join(top), &mut out);
    }
    out
}

/// Whether `python3` can import `modules` (comma-separated, as in `import a, b`); panics under
/// `CI=true` when it cannot, else prints why the caller skips. `install` is the command to give.
pub fn python_with(modules: &str, install: &str) -> bool {
    let ok = std::process::Command::new("python3")
        .args(["-c", &format!("import {modules}")])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !ok {
        if std::env::var("CI").as_deref() == Ok("true") {
            panic!("CI=true but python3 with {modules} is missing ({install})");
        }
        eprintln!("skipping: python3 with {modules} not found ({install})");
    }
    ok
}

/// A small deterministic generator (a 64-bit LCG) for tests' random genomes and states.
pub struct Lcg(pub u64);

impl Lcg {
    /// A number uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A number uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}
