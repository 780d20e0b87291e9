//! The reports, in Markdown and in self-contained HTML (inline CSS, figures embedded): the
//! calibration experiment's report (protocol, results, tests, figures, provenance; MODEL.md
//! sections 7 and 8) and the batch report of new trials scored against the Control (section 4).
//! Both say first, when it is so, that the Control is synthetic (section 9).
//!
//! Each report is built once as a sequence of blocks and then written in either format, so the
//! two always agree; every user string is escaped for the format it is written in.

mod batch;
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
