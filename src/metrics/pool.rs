//! Pooling the histograms of several trials of one genome (`calibrate.simulations_per_eval`).

use super::accumulator::HistogramSet;
use super::histogram::Histogram;
use crate::error::{Error, Result};

impl HistogramSet {
    /// The histograms of `sets` pooled: counts summed bin by bin, frames summed, named after the
    /// first set. Pooling trials of equal length weights them equally, as the Control reference
    /// weights its trials; it is the histogram of one longer trial cut into independent parts.
    ///
    /// Errors when `sets` is empty or their bins or agent counts differ.
    pub fn pooled(sets: &[HistogramSet]) -> Result<HistogramSet> {
        let first = sets.first().ok_or_else(|| Error::Other("no histograms to pool".into()))?;
        let mut pooled = first.clone();
        for set in &sets[1..] {
            if set.agents != first.agents {
                return Err(Error::Other(format!(
                    "cannot pool histograms of {} and {} agents",
                    first.agents, set.agents
                )));
            }
            for (key, sum) in pooled.histograms.iter_mut() {
                let add = &set[key];
                if sum.x_bins() != add.x_bins() || sum.y_bins() != add.y_bins() {
                    return Err(Error::Other(format!(
                        "cannot pool histograms of {key} with different bins"
                    )));
                }
                let counts = sum.counts().iter().zip(add.counts()).map(|(a, b)| a + b).collect();
                *sum = Histogram::from_parts(*sum.x_bins(), sum.y_bins().copied(), counts);
            }
            pooled.frames += set.frames;
        }
        Ok(pooled)
    }
}

#[cfg(test)]
mod tests {
    use crate::data::trial::{Arena, Trial};
    use crate::metrics::{histograms, HistogramSet};

    fn trial(offset: f64) -> Trial {
        let arena = Arena { width: 1.0, height: 1.0 };
        let mut t = Trial::new("t", 15.0, arena, 2);
        for k in 0..30 {
            let x = 0.2 + offset + 0.01 * k as f64;
            t.push_frame(&[x, 0.5], &[0.3, 0.4 + 0.005 * k as f64]);
        }
        t
    }

    #[test]
    fn pooled_counts_are_the_sums_of_the_parts() {
        let settings = crate::metrics::accumulator::tests::test_settings();
        let a = histograms(&trial(0.0), &settings).unwrap();
        let b = histograms(&trial(0.3), &settings).unwrap();
        let pooled = HistogramSet::pooled(&[a.clone(), b.clone()]).unwrap();
        for (key, p) in pooled.histograms.iter() {
            let (x, y) = (&a[key], &b[key]);
            let sum: Vec<u64> = x.counts().iter().zip(y.counts()).map(|(u, v)| u + v).collect();
            assert_eq!(p.counts(), sum.as_slice());
        }
        assert_eq!(pooled.frames, a.frames + b.frames);
        assert_eq!(HistogramSet::pooled(std::slice::from_ref(&a)).unwrap(), a);
        assert!(HistogramSet::pooled(&[]).is_err());
    }
}
