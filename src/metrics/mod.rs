//! Behavioural metrics (docs/model.md sections 2 to 4): per-frame quantities, histograms and the
//! similarity scores that make up the biomimetism score.
//!
//! - [`quantities`]: the per-frame quantities of section 2, computed plainly (figures, tests);
//! - [`histogram`]: the one histogram type and its bins (section 3);
//! - [`metric`]: the score vocabulary, [`Metric`] D, L, P, E, A, W, [`PerMetric`] and the
//!   score names;
//! - [`accumulator`]: the one implementation of a trial's six histograms, incremental so that the
//!   simulator feeds it frame by frame without storing a trajectory;
//! - [`score`](mod@score): Hellinger distance, similarity, the Control reference and `S` (section 4);
//! - [`json`]: the histograms as `shoal metrics` prints them.

pub mod accumulator;
pub mod histogram;
pub mod json;
pub mod metric;
mod pool;
pub mod quantities;
pub mod score;

pub use accumulator::{histograms, HistogramAccumulator, HistogramSet};
pub use histogram::{Edges, Histogram};
pub use json::histograms_json;
pub use metric::{Metric, PerMetric, ScoreName};
pub use score::{
    biomimetism_score, hellinger, score, score_controls, similarity, Reference, Scores,
};

/// Bins of one histogram: `bins` equal bins over `[lo, hi]`; values outside go to the edge bins.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BinSpec {
    /// Number of bins (at least 1).
    pub bins: usize,
    /// Lower edge of the first bin.
    pub lo: f64,
    /// Upper edge of the last bin (`hi > lo`).
    pub hi: f64,
}

/// Validated settings of the metrics (pipeline.toml `[metrics]`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MetricsSettings {
    /// Speed below which an agent keeps its last direction (m/s), `s_min`.
    pub s_min: f64,
    /// `D`: inter-individual distance (m).
    pub distance: BinSpec,
    /// `L`: linear speed (m/s).
    pub speed: BinSpec,
    /// `P`: polarisation.
    pub polarisation: BinSpec,
    /// `E`: presence grid, cells along x (Gx).
    pub presence_x: usize,
    /// `E`: presence grid, cells along y (Gy).
    pub presence_y: usize,
    /// `A`: angular speed (rad/s), informative.
    pub angular_speed: BinSpec,
    /// `W`: distance to the nearest wall (m), informative.
    pub wall: BinSpec,
    /// Score each control trial against the mean of the other control trials.
    pub leave_one_out: bool,
}

impl BinSpec {
    /// Checks the bins (at least 1) and the range (finite, `lo < hi`); keys `bins` and `range`.
    pub fn validate(&self) -> crate::validate::Checked {
        crate::validate::at_least("bins", self.bins, 1)?;
        crate::validate::range("range", self.lo, self.hi)
    }
}

impl MetricsSettings {
    /// Checks every setting, with its key in `[metrics]` (`s_min`, `bins.D.range`...): the
    /// one place these rules live ([`crate::validate`]).
    pub fn validate(&self) -> crate::validate::Checked {
        crate::validate::non_negative("s_min", self.s_min)?;
        let bins = |key: &str, spec: &BinSpec| spec.validate().map_err(|e| e.within(key));
        bins("bins.D", &self.distance)?;
        bins("bins.L", &self.speed)?;
        bins("bins.P", &self.polarisation)?;
        for cells in [self.presence_x, self.presence_y] {
            crate::validate::at_least("bins.E.bins", cells, 1)?;
        }
        bins("bins.A", &self.angular_speed)?;
        bins("bins.W", &self.wall)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validate_names_the_key_in_the_metrics_table() {
        let good = crate::config::Settings::embedded("paper").unwrap().metrics;
        let cases: [(crate::validate::Spoil<MetricsSettings>, &str); 5] = [
            (|m| m.s_min = -1.0, "s_min"),
            (|m| m.distance.bins = 0, "bins.D.bins"),
            (|m| m.speed.hi = m.speed.lo, "bins.L.range"),
            (|m| m.presence_y = 0, "bins.E.bins"),
            (|m| m.wall.lo = f64::NAN, "bins.W.range"),
        ];
        crate::validate::assert_spoils_name_their_keys(&good, MetricsSettings::validate, &cases);
    }
}
