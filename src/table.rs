//! Tabular artefacts: a small column-oriented table written as Parquet (through polars) and CSV.
//! Every table artefact of the pipeline and of the reports goes through here, so the Parquet
//! dependency is in one place.

use crate::atomic::write_atomic_with;
use crate::error::{Error, Result};
use crate::metrics::{ScoreName, Scores};
use polars::prelude::*;
use std::path::Path;

/// One column of a [`Table`].
#[derive(Debug, Clone, PartialEq)]
pub enum ColumnData {
    /// 64-bit floats.
    F64(Vec<f64>),
    /// Unsigned integers.
    U64(Vec<u64>),
    /// Strings.
    Str(Vec<String>),
}

impl ColumnData {
    fn len(&self) -> usize {
        match self {
            ColumnData::F64(v) => v.len(),
            ColumnData::U64(v) => v.len(),
            ColumnData::Str(v) => v.len(),
        }
    }

    fn cell(&self, row: usize) -> String {
        match self {
            ColumnData::F64(v) if v[row].is_nan() => String::new(),
            ColumnData::F64(v) => format!("{}", v[row]),
            ColumnData::U64(v) => v[row].to_string(),
            ColumnData::Str(v) => v[row].clone(),
        }
    }
}

/// A table of named, equally long columns.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    columns: Vec<(String, ColumnData)>,
}

impl Table {
    /// An empty table.
    pub fn new() -> Self {
        Table::default()
    }

    /// Adds a column (builder style). All columns must have the same length.
    pub fn with(mut self, name: &str, data: ColumnData) -> Self {
        self.columns.push((name.to_string(), data));
        self
    }

    /// Adds one column per score, `I_D` ... `I_W`, `S` (builder style), row `k` from `scores[k]`.
    pub fn with_scores(mut self, scores: &[Scores]) -> Self {
        for name in ScoreName::ALL {
            let values = scores.iter().map(|s| s.get(name)).collect();
            self = self.with(name.name(), ColumnData::F64(values));
        }
        self
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.columns.first().map(|(_, c)| c.len()).unwrap_or(0)
    }

    /// The column named `name`.
    pub fn column(&self, name: &str) -> Option<&ColumnData> {
        self.columns.iter().find(|(n, _)| n == name).map(|(_, c)| c)
    }

    fn check(&self) -> Result<()> {
        let n = self.rows();
        match self.columns.iter().find(|(_, c)| c.len() != n) {
            Some((name, c)) => Err(Error::Other(format!(
                "internal: column `{name}` has {} rows, expected {n}",
                c.len()
            ))),
            None => Ok(()),
        }
    }

    fn to_frame(&self) -> Result<DataFrame> {
        self.check()?;
        let cols: Vec<Column> = self
            .columns
            .iter()
            .map(|(name, data)| {
                let name = PlSmallStr::from(name.as_str());
                match data {
                    ColumnData::F64(v) => Column::new(name, v.as_slice()),
                    ColumnData::U64(v) => Column::new(name, v.as_slice()),
                    ColumnData::Str(v) => Column::new(name, v.as_slice()),
                }
            })
            .collect();
        DataFrame::new(self.rows(), cols).map_err(|e| Error::Other(format!("table: {e}")))
    }

    /// Writes the table as Parquet (zstd), atomically.
    pub fn write_parquet(&self, path: &Path) -> Result<()> {
        let mut frame = self.to_frame()?;
        write_atomic_with(path, |w| {
            ParquetWriter::new(w)
                .with_compression(ParquetCompression::Zstd(None))
                .finish(&mut frame)
                .map(|_| ())
                .map_err(|e| Error::Other(format!("{}: cannot write Parquet: {e}", path.display())))
        })
    }

    /// Writes the table as CSV with a header, atomically (NaN as an empty cell).
    pub fn write_csv(&self, path: &Path) -> Result<()> {
        self.check()?;
        write_atomic_with(path, |w| {
            let mut out = csv::Writer::from_writer(w);
            let wrap = |e: csv::Error| Error::Other(format!("{}: {e}", path.display()));
            out.write_record(self.columns.iter().map(|(n, _)| n.as_str())).map_err(wrap)?;
            for row in 0..self.rows() {
                out.write_record(self.columns.iter().map(|(_, c)| c.cell(row))).map_err(wrap)?;
            }
            out.flush().map_err(|e| Error::io(path, e))
        })
    }

    /// Writes `dir/<stem>.csv` and `dir/<stem>.parquet`, the two forms of every table artefact,
    /// and returns their paths.
    pub fn write_csv_and_parquet(&self, dir: &Path, stem: &str) -> Result<[std::path::PathBuf; 2]> {
        let (csv, parquet) = (dir.join(format!("{stem}.csv")), dir.join(format!("{stem}.parquet")));
        self.write_csv(&csv)?;
        self.write_parquet(&parquet)?;
        Ok([csv, parquet])
    }

    /// Reads a Parquet file written by [`Table::write_parquet`] (f64, u64 and string columns).
    pub fn read_parquet(path: &Path) -> Result<Table> {
        let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        let bad = |e: PolarsError| {
            Error::Data(crate::DataError::file(path, format!("not a readable Parquet table: {e}")))
        };
        let frame = ParquetReader::new(file).finish().map_err(bad)?;
        let mut table = Table::new();
        for col in frame.columns() {
            let name = col.name().to_string();
            let series = col.as_materialized_series();
            let data = match series.dtype() {
                DataType::Float64 => ColumnData::F64(
                    series.f64().map_err(bad)?.iter().map(|v| v.unwrap_or(f64::NAN)).collect(),
                ),
                DataType::UInt64 => ColumnData::U64(
                    series.u64().map_err(bad)?.iter().map(|v| v.unwrap_or(0)).collect(),
                ),
                DataType::String => ColumnData::Str(
                    series
                        .str()
                        .map_err(bad)?
                        .iter()
                        .map(|v| v.unwrap_or("").to_string())
                        .collect(),
                ),
                other => {
                    return Err(Error::Data(crate::DataError::at(
                        path,
                        format!("column `{name}`"),
                        format!("unsupported column type {other}"),
                    )))
                }
            };
            table.columns.push((name, data));
        }
        Ok(table)
    }
}

/// A table of scores, one row per trial: `trial, I_D, I_L, I_P, I_E, I_A, I_W, S`.
pub fn scores_table(names: &[String], scores: &[Scores]) -> Table {
    Table::new().with("trial", ColumnData::Str(names.to_vec())).with_scores(scores)
}

/// The canonical trial layout `frame, agent, x, y` as a table (one row per frame and agent).
pub fn trial_table(trial: &crate::data::Trial) -> Table {
    let n = trial.n_agents;
    let rows = trial.x.len();
    Table::new()
        .with("frame", ColumnData::U64((0..rows).map(|k| (k / n.max(1)) as u64).collect()))
        .with("agent", ColumnData::U64((0..rows).map(|k| (k % n.max(1)) as u64).collect()))
        .with("x", ColumnData::F64(trial.x.clone()))
        .with("y", ColumnData::F64(trial.y.clone()))
}

/// Several trials as one table: `trial` (each trial's index in the list), then the columns of
/// [`trial_table`] (`frame, agent, x, y`).
pub fn trials_table<'a>(trials: impl IntoIterator<Item = &'a crate::data::Trial>) -> Table {
    let (mut index, mut frame, mut agent) = (Vec::new(), Vec::new(), Vec::new());
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    for (r, trial) in trials.into_iter().enumerate() {
        let n = trial.n_agents.max(1);
        for k in 0..trial.x.len() {
            index.push(r as u64);
            frame.push((k / n) as u64);
            agent.push((k % n) as u64);
        }
        xs.extend_from_slice(&trial.x);
        ys.extend_from_slice(&trial.y);
    }
    Table::new()
        .with("trial", ColumnData::U64(index))
        .with("frame", ColumnData::U64(frame))
        .with("agent", ColumnData::U64(agent))
        .with("x", ColumnData::F64(xs))
        .with("y", ColumnData::F64(ys))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parquet_round_trips_every_column_type() {
        let dir = tempfile::tempdir().unwrap();
        let t = Table::new()
            .with("a", ColumnData::F64(vec![1.5, f64::NAN]))
            .with("b", ColumnData::U64(vec![3, 4]))
            .with("c", ColumnData::Str(vec!["x".into(), "y".into()]));
        let p = dir.path().join("t.parquet");
        t.write_parquet(&p).unwrap();
        let back = Table::read_parquet(&p).unwrap();
        assert_eq!(back.rows(), 2);
        assert_eq!(back.column("b"), Some(&ColumnData::U64(vec![3, 4])));
        assert_eq!(back.column("c"), t.column("c"));
        let ColumnData::F64(a) = back.column("a").unwrap() else { panic!("type") };
        assert_eq!(a[0], 1.5);
        assert!(a[1].is_nan());
    }

    #[test]
    fn csv_writes_header_and_empty_cells_for_nan() {
        let dir = tempfile::tempdir().unwrap();
        let t = Table::new()
            .with("a", ColumnData::F64(vec![0.25, f64::NAN]))
            .with("b", ColumnData::U64(vec![1, 2]));
        let p = dir.path().join("t.csv");
        t.write_csv(&p).unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "a,b\n0.25,1\n,2\n");
    }
}
