//! The report: Markdown and self-contained HTML of the protocol, results, tests and figures.
