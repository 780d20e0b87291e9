//! The pipeline: stages, their fingerprints, the content-addressed cache under `derived/`
//! (`derived/shoal.lock`), atomic writes, status and dry runs.
