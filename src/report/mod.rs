//! The reports, in Markdown and in self-contained HTML (inline CSS, figures embedded): the
//! calibration experiment's report (protocol, results, tests, figures, provenance; docs/model.md
//! sections 7 and 8) and the batch report of new trials scored against the Control (section 4).
//! Both say first, when it is so, that the Control is synthetic (section 9).
//!
//! Each report is built once as a sequence of blocks and then written in either format, so the
//! two always agree; every user string is escaped for the format it is written in.

pub mod batch;
mod document;
mod experiment;
mod html;
mod markdown;
pub mod mixed;

use std::path::Path;

pub use batch::{batch_scores_figure, groups, BatchReportData, TrialRow, CONTROL_GROUP, UNGROUPED};
pub use experiment::{
    adjust_rows, GapRow, MethodRow, MixedRow, MixedSection, Protocol, Provenance, ReportData,
    ReportFigure, TestRow,
};

use crate::Result;

/// Calendar date and time (UTC) of a Unix time, `YYYY-MM-DD HH:MM UTC`.
pub fn utc_date(unix: u64) -> String {
    let days = (unix / 86_400) as i64;
    let secs = unix % 86_400;
    // Howard Hinnant's civil-from-days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02} {:02}:{:02} UTC", secs / 3600, (secs % 3600) / 60)
}

/// A description of the Control for the protocol.
pub fn describe_control(
    control: &[crate::config::ControlSource],
    synth: &crate::data::synth::SynthSettings,
) -> (String, Vec<String>) {
    let sources = control
        .iter()
        .map(|c| {
            format!(
                "{}: {} files {:?}{}",
                c.spec.name,
                c.spec.format.name(),
                c.patterns,
                if c.spec.synthetic { " (synthetic)" } else { "" }
            )
        })
        .collect();
    let text = if control.iter().any(|c| c.spec.synthetic) {
        format!(
            "SYNTHETIC: {} trials of {} agents x {} frames from the reference fish model {} of \
             docs/model.md section {} (no public recording of 10 groups of 5 zebrafish in a 1 m tank exists)",
            synth.trials,
            synth.agents,
            synth.frames,
            crate::choice::Choice::word(synth.model.kind()),
            synth.model.kind().section()
        )
    } else {
        "tracking data (see the data sources)".to_string()
    };
    (text, sources)
}

/// The experiment report in Markdown; figures are linked by their relative paths.
pub fn render_markdown(data: &ReportData) -> String {
    markdown::write(&experiment::document(data))
}

/// The experiment report as one self-contained HTML page. Figure paths are relative to
/// `base_dir` (the report's folder) and each figure is read and embedded; a missing figure is an
/// error naming its file.
pub fn render_html(data: &ReportData, base_dir: &Path) -> Result<String> {
    html::write(&experiment::document(data), base_dir)
}

/// The batch report in Markdown; figures are linked by their relative paths.
pub fn render_batch_markdown(data: &BatchReportData) -> String {
    markdown::write(&batch::document(data))
}

/// The batch report as one self-contained HTML page, figures read from `base_dir` and embedded.
pub fn render_batch_html(data: &BatchReportData, base_dir: &Path) -> Result<String> {
    html::write(&batch::document(data), base_dir)
}
