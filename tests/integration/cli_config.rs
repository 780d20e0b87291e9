//! The configuration: unknown keys, wrong types, out-of-range values and overrides each give
//! exit code 2 and one message naming the file, the key and the line.

use crate::common;
use common::Project;

#[test]
fn unknown_key_names_file_key_and_line() {
    let p = Project::with_config("[clean]\nmax_gap = 15\nmax_gapp = 3\n");
    p.shoal(&["status"]).code(2).says(&["pipeline.toml:3", "clean.max_gapp", "unknown field"]);
}

#[test]
fn wrong_type_names_the_key() {
    let p = Project::with_config("[arena]\nfps = \"fast\"\n");
    p.shoal(&["status"]).code(2).says(&["pipeline.toml:2", "arena.fps", "invalid type"]);
}

#[test]
fn zero_bins_is_out_of_range() {
    let p = Project::with_config("[metrics.bins]\nD = { bins = 0, range = [0.0, 1.5] }\n");
    p.shoal(&["status"]).code(2).says(&["pipeline.toml:2", "metrics.bins.D.bins", ">= 1"]);
}

#[test]
fn inverted_range_is_rejected() {
    let p = Project::with_config("\n[metrics.bins]\nL = { bins = 3, range = [1.0, 0.5] }\n");
    p.shoal(&["status"]).code(2).says(&["pipeline.toml:3", "metrics.bins.L.range", "lo < hi"]);
}

#[test]
fn non_positive_fps_is_rejected() {
    let p = Project::with_config("[arena]\nfps = 0.0\n");
    p.shoal(&["status"]).code(2).says(&["arena.fps", "positive"]);
}

#[test]
fn budget_smaller_than_a_batch_is_rejected() {
    let p = Project::with_config("[calibrate]\nbudget = 10\nbatch = 120\n");
    // The quick profile sets its own budget: the error must come from the profile's merge.
    p.shoal(&["--profile", "paper", "status"])
        .code(2)
        .says(&["calibrate.budget", "at least one batch"]);
}

#[test]
fn error_in_a_profile_points_at_the_profile_line() {
    let p = Project::with_config("[profiles.quick]\nsynth.frames = 1\n");
    p.shoal(&["status"]).code(2).says(&["pipeline.toml:2", "synth.frames", ">= 2"]);
}

#[test]
fn set_override_errors_name_the_command_line() {
    let p = Project::with_config("");
    p.shoal(&["--set", "clean.max_gap=-1", "status"]).code(2).says(&["--set", "clean.max_gap"]);
    p.shoal(&["--set", "clean.nope=1", "status"]).code(2).says(&["--set", "clean.nope"]);
}

#[test]
fn unknown_profile_lists_the_known_ones() {
    let p = Project::with_config("");
    p.shoal(&["--profile", "fast", "status"]).code(2).says(&["unknown profile", "quick", "paper"]);
}

#[test]
fn invalid_toml_names_the_line() {
    let p = Project::with_config("[arena]\nwidth = = 1\n");
    p.shoal(&["status"]).code(2).says(&["pipeline.toml:2", "not valid TOML"]);
}

#[test]
fn unknown_source_format_is_rejected() {
    let p = Project::with_config(
        "[[control.sources]]\nname = \"lab\"\nformat = \"excel\"\nfiles = [\"a.csv\"]\nunits = \"m\"\n",
    );
    p.shoal(&["status"]).code(2).says(&[
        "pipeline.toml:3",
        "control.sources[0].format",
        "excel",
        "\"long-csv\", \"idtracker-csv\"",
    ]);
}

#[test]
fn the_synth_stage_refuses_a_refuge_outside_the_arena_or_without_radius() {
    let p = Project::with_config("[synth.model.burst-and-coast]\nrefuge = [1.2, 0.0]\n");
    p.shoal(&["synth"]).code(2).says(&[
        "pipeline.toml:2",
        "synth.model.burst-and-coast.refuge",
        "a point of the arena",
    ]);
    assert!(!p.path("raw/synthetic").exists());
    let p = Project::with_config("");
    p.shoal(&["--set", "synth.model.burst-and-coast.r_refuge=0", "synth"]).code(2).says(&[
        "--set",
        "synth.model.burst-and-coast.r_refuge",
        "(0, ",
    ]);
    // A key of the kind not in use is refused by name, not ignored.
    p.shoal(&["--set", "synth.model.turning-walker.median_speed=0.05", "synth"]).code(2).says(&[
        "synth.model.turning-walker.median_speed",
        "synth.model.kind = \"burst-and-coast\"",
    ]);
}
