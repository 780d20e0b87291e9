//! Statistics (MODEL.md section 8): the Mann-Whitney U test and per-method summaries.
