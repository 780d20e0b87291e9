//! Scores (docs/model.md section 4): Hellinger distance, similarity, the Control reference and the
//! biomimetism score.

use std::fmt;
use std::ops::Index;

use serde::de::{self, MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::accumulator::HistogramSet;
use super::histogram::Histogram;
use super::metric::{Metric, PerMetric, ScoreName};
use crate::error::{DataError, Error, Result};

/// Hellinger distance `sqrt(sum_k (sqrt(x_k) - sqrt(y_k))^2) / sqrt(2)` between two frequency
/// vectors of the same bins, clamped into `[0, 1]` against rounding.
///
/// Both vectors must have the same length (a caller's bug otherwise; in release builds the
/// longer one is cut).
pub fn hellinger(x: &[f64], y: &[f64]) -> f64 {
    debug_assert_eq!(x.len(), y.len(), "hellinger needs vectors of the same bins");
    let sum: f64 = x.iter().zip(y).map(|(a, b)| (a.sqrt() - b.sqrt()).powi(2)).sum();
    (sum.sqrt() / std::f64::consts::SQRT_2).clamp(0.0, 1.0)
}

/// Similarity `I(X, Y) = 1 - H(X, Y)`, in `[0, 1]`.
pub fn similarity(x: &[f64], y: &[f64]) -> f64 {
    1.0 - hellinger(x, y)
}

/// The Control reference: for each histogram key, the mean of the control trials' frequency
/// vectors, each trial weighted equally.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reference {
    /// Mean frequencies of each metric's histogram (`E` row-major, y rows then x columns).
    #[serde(flatten)]
    pub frequencies: PerMetric<Vec<f64>>,
    /// Number of control trials averaged.
    pub trials: usize,
}

/// A name for messages: the set's own, or its position among the controls.
fn display_name(set: &HistogramSet, index: usize) -> String {
    if set.name.is_empty() {
        format!("control trial #{index}")
    } else {
        set.name.clone()
    }
}

impl Reference {
    /// The mean of the control trials' frequencies.
    ///
    /// Errors when there is no control trial, when a control trial has an empty histogram
    /// (naming the trial and the key), or when the trials' bins differ.
    pub fn from_sets(sets: &[HistogramSet]) -> Result<Reference> {
        Self::from_indexed(sets.iter().enumerate())
    }

    /// The mean over `(index among the controls, set)` pairs, the index naming unnamed sets.
    fn from_indexed<'a>(
        sets: impl IntoIterator<Item = (usize, &'a HistogramSet)>,
    ) -> Result<Reference> {
        let mut sets = sets.into_iter().peekable();
        let first = sets
            .peek()
            .ok_or_else(|| Error::Other("no control trial to build the reference from".into()))?;
        let zeros = |h: &Histogram| vec![0.0; h.counts().len()];
        let mut sums: PerMetric<Vec<f64>> = first.1.histograms.each_ref().map(|_, h| zeros(h));
        let mut trials = 0usize;
        for (index, set) in sets {
            trials += 1;
            let name = display_name(set, index);
            for ((key, hist), (_, sum)) in set.histograms.iter().zip(sums.iter_mut()) {
                if hist.counts().len() != sum.len() {
                    return Err(DataError::at(
                        &name,
                        format!("histogram {key}"),
                        format!(
                            "has {} bins where the first control trial has {}",
                            hist.counts().len(),
                            sum.len()
                        ),
                    )
                    .into());
                }
                let freq = hist.frequencies().ok_or_else(|| {
                    DataError::at(
                        &name,
                        format!("histogram {key}"),
                        "is empty (no sample): a control trial needs at least one frame of \
                         every quantity, e.g. one frame where all agents move",
                    )
                })?;
                for (s, f) in sum.iter_mut().zip(freq) {
                    *s += f;
                }
            }
        }
        let count = trials as f64;
        let frequencies = sums.map(|_, v| v.into_iter().map(|s| s / count).collect());
        Ok(Reference { frequencies, trials })
    }
}

/// The similarity scores of one trial against the reference, and its biomimetism score.
///
/// Serialised as one object keyed by [`ScoreName::key`]: `{"d": .., ..., "w": .., "s": ..}`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scores {
    /// `I_X` of every metric (`I_A` and `I_W` informative, not in `s`).
    pub similarity: PerMetric<f64>,
    /// Biomimetism score `S = (I_D * I_L * I_P * I_E)^(1/4)`.
    pub s: f64,
}

impl Scores {
    /// Every score 0: a genome that could not be simulated.
    pub const ZERO: Scores = Scores { similarity: PerMetric::new([0.0; 6]), s: 0.0 };

    /// The scores of these similarities, with `S` computed from the four features.
    pub fn from_similarities(similarity: PerMetric<f64>) -> Scores {
        Scores { similarity, s: biomimetism_score(similarity.features()) }
    }

    /// The calibration features `(I_D, I_L, I_P, I_E)`.
    pub fn features(&self) -> [f64; 4] {
        self.similarity.features()
    }

    /// The score called `name`.
    pub fn get(&self, name: ScoreName) -> f64 {
        match name {
            ScoreName::Similarity(metric) => self.similarity[metric],
            ScoreName::S => self.s,
        }
    }

    /// Every score with its name, in column order ([`ScoreName::ALL`]).
    pub fn iter(&self) -> impl Iterator<Item = (ScoreName, f64)> + '_ {
        ScoreName::ALL.into_iter().map(|name| (name, self.get(name)))
    }

    /// The scores keyed by their names (`I_D` ... `S`), as the command line prints them.
    pub fn by_name(&self) -> serde_json::Map<String, serde_json::Value> {
        self.iter().map(|(name, v)| (name.name().to_string(), v.into())).collect()
    }
}

impl Index<Metric> for Scores {
    type Output = f64;

    fn index(&self, metric: Metric) -> &f64 {
        &self.similarity[metric]
    }
}

impl Serialize for Scores {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(ScoreName::ALL.len()))?;
        for (name, value) in self.iter() {
            map.serialize_entry(name.key(), &value)?;
        }
        map.end()
    }
}

impl<'de> Deserialize<'de> for Scores {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct ScoresVisitor;

        impl<'de> Visitor<'de> for ScoresVisitor {
            type Value = Scores;

            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an object with the keys d, l, p, e, a, w, s")
            }

            fn visit_map<A: MapAccess<'de>>(
                self,
                mut map: A,
            ) -> std::result::Result<Scores, A::Error> {
                let mut values = [None::<f64>; 7];
                while let Some(key) = map.next_key::<String>()? {
                    let position = ScoreName::ALL.iter().position(|n| n.key() == key);
                    let slot = position.map(|k| &mut values[k]).ok_or_else(|| {
                        let keys: Vec<&str> = ScoreName::ALL.iter().map(|n| n.key()).collect();
                        de::Error::custom(format!(
                            "unknown field `{key}`, expected one of {}",
                            keys.join(", ")
                        ))
                    })?;
                    if slot.replace(map.next_value()?).is_some() {
                        return Err(de::Error::custom(format!("duplicate field `{key}`")));
                    }
                }
                let mut scores = Scores::ZERO;
                for (name, value) in ScoreName::ALL.into_iter().zip(values) {
                    let value = value.ok_or_else(|| de::Error::missing_field(name.key()))?;
                    match name {
                        ScoreName::Similarity(metric) => scores.similarity[metric] = value,
                        ScoreName::S => scores.s = value,
                    }
                }
                Ok(scores)
            }
        }

        d.deserialize_map(ScoresVisitor)
    }
}

/// Biomimetism score, the geometric mean of the four feature scores.
pub fn biomimetism_score(features: [f64; 4]) -> f64 {
    features.iter().product::<f64>().powf(0.25)
}

/// Similarity of a histogram to the reference frequencies; 0 for an empty histogram (a
/// simulation that never produced that quantity).
fn histogram_similarity(hist: &Histogram, reference: &[f64]) -> f64 {
    let total = hist.total();
    if total == 0 {
        return 0.0;
    }
    let total = total as f64;
    debug_assert_eq!(hist.counts().len(), reference.len(), "bins differ from the reference");
    let sum: f64 = hist
        .counts()
        .iter()
        .zip(reference)
        .map(|(&c, r)| ((c as f64 / total).sqrt() - r.sqrt()).powi(2))
        .sum();
    1.0 - (sum.sqrt() / std::f64::consts::SQRT_2).clamp(0.0, 1.0)
}

/// The scores of a trial's histograms against the reference; an empty histogram gives that
/// score 0 (and so `S = 0` when it is one of D, L, P, E).
///
/// The set and the reference must come from the same [`MetricsSettings`](super::MetricsSettings)
/// (same bins).
pub fn score(set: &HistogramSet, reference: &Reference) -> Scores {
    Scores::from_similarities(PerMetric::from_fn(|m| {
        histogram_similarity(&set.histograms[m], &reference.frequencies[m])
    }))
}

/// Scores of each control trial against the reference of all of them, or with `leave_one_out`
/// against the reference of the others (which needs at least two trials).
pub fn score_controls(sets: &[HistogramSet], leave_one_out: bool) -> Result<Vec<Scores>> {
    if !leave_one_out {
        let reference = Reference::from_sets(sets)?;
        return Ok(sets.iter().map(|set| score(set, &reference)).collect());
    }
    if sets.len() < 2 {
        return Err(Error::Usage(format!(
            "leave_one_out scoring needs at least 2 control trials, got {}",
            sets.len()
        )));
    }
    // Check every trial (and name the faulty one) before building the partial references.
    Reference::from_sets(sets)?;
    (0..sets.len())
        .map(|k| {
            let others = sets.iter().enumerate().filter(|(j, _)| *j != k);
            Ok(score(&sets[k], &Reference::from_indexed(others)?))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::accumulator::tests::{random_trial, random_trial_sized, test_settings};
    use crate::metrics::{histograms, BinSpec};
    use proptest::prelude::*;

    /// A set whose six histograms all hold `counts` (E as one row).
    fn set_with(name: &str, counts: &[u64]) -> HistogramSet {
        let spec = BinSpec { bins: counts.len(), lo: 0.0, hi: 1.0 };
        let one_d = Histogram::with_counts(spec, None, counts.to_vec()).unwrap();
        let row = BinSpec { bins: 1, lo: 0.0, hi: 1.0 };
        let e = Histogram::with_counts(spec, Some(row), counts.to_vec()).unwrap();
        let mut histograms = PerMetric::from_fn(|_| one_d.clone());
        histograms[Metric::E] = e;
        HistogramSet { name: name.into(), histograms, frames: 10, agents: 2 }
    }

    fn frequency_vector() -> impl Strategy<Value = Vec<f64>> {
        prop::collection::vec(0u32..5, 1..12).prop_filter_map("empty", |c| {
            let total: u32 = c.iter().sum();
            (total > 0).then(|| c.iter().map(|&v| v as f64 / total as f64).collect())
        })
    }

    #[test]
    fn hellinger_is_zero_for_identical() {
        assert_eq!(hellinger(&[0.25, 0.75], &[0.25, 0.75]), 0.0);
        assert_eq!(similarity(&[0.25, 0.75], &[0.25, 0.75]), 1.0);
    }

    #[test]
    fn hellinger_of_a_point_mass_against_uniform_halves() {
        // sum = (1 - sqrt(1/2))^2 + 1/2 = 2 - sqrt(2), so H = sqrt(1 - 1/sqrt(2)).
        let h = hellinger(&[1.0, 0.0], &[0.5, 0.5]);
        assert!((h - (1.0 - std::f64::consts::FRAC_1_SQRT_2).sqrt()).abs() < 1e-15, "{h}");
    }

    #[test]
    fn hellinger_is_one_for_disjoint_supports() {
        assert_eq!(hellinger(&[0.5, 0.5, 0.0], &[0.0, 0.0, 1.0]), 1.0);
    }

    #[test]
    fn reference_is_the_mean_of_frequencies_each_trial_weighted_equally() {
        // 1 sample and 3 samples: equal weights despite the different totals.
        let r = Reference::from_sets(&[set_with("a", &[1, 0]), set_with("b", &[0, 3])]).unwrap();
        assert_eq!(r.frequencies[Metric::D], vec![0.5, 0.5]);
        assert_eq!(r.frequencies[Metric::E], vec![0.5, 0.5]);
        assert_eq!(r.trials, 2);
    }

    #[test]
    fn empty_control_histogram_is_an_error_naming_the_trial_and_key() {
        let mut empty = set_with("trial-03", &[1, 1]);
        empty.histograms[Metric::P] = Histogram::new(BinSpec { bins: 2, lo: 0.0, hi: 1.0 });
        let err = Reference::from_sets(&[set_with("trial-01", &[1, 0]), empty]).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("trial-03") && msg.contains("histogram P") && msg.contains("empty"),
            "{msg}"
        );
        assert!(Reference::from_sets(&[]).is_err());
    }

    #[test]
    fn control_trials_with_different_bins_are_an_error() {
        let err = Reference::from_sets(&[set_with("a", &[1, 0]), set_with("b", &[1, 0, 1])]);
        assert!(err.unwrap_err().to_string().contains("3 bins"));
    }

    #[test]
    fn empty_histogram_scores_zero_and_makes_s_zero() {
        let reference = Reference::from_sets(&[set_with("c", &[1, 1])]).unwrap();
        let mut sim = set_with("", &[1, 1]);
        sim.histograms[Metric::P] = Histogram::new(BinSpec { bins: 2, lo: 0.0, hi: 1.0 });
        let s = score(&sim, &reference);
        assert_eq!((s[Metric::P], s[Metric::D], s.s), (0.0, 1.0, 0.0));
        // An empty informative histogram does not touch S.
        let mut sim = set_with("", &[1, 1]);
        sim.histograms[Metric::A] = Histogram::new(BinSpec { bins: 2, lo: 0.0, hi: 1.0 });
        let s = score(&sim, &reference);
        assert_eq!((s[Metric::A], s.s), (0.0, 1.0));
    }

    #[test]
    fn biomimetism_score_is_the_geometric_mean_of_the_four_features() {
        let s = biomimetism_score([1.0, 0.5, 0.5, 1.0]);
        assert!((s - 0.5f64.sqrt()).abs() < 1e-15);
        let scores = Scores::from_similarities(PerMetric::new([1.0, 0.5, 0.5, 1.0, 0.1, 0.2]));
        assert_eq!(scores.features(), [1.0, 0.5, 0.5, 1.0]);
        assert_eq!(scores.s, s);
    }

    #[test]
    fn scores_serialise_as_one_object_with_s_last_and_read_back() {
        let scores = Scores::from_similarities(PerMetric::new([1.0, 0.5, 0.5, 1.0, 0.25, 0.0]));
        let json = serde_json::to_string(&scores).unwrap();
        assert_eq!(
            json,
            format!(r#"{{"d":1.0,"l":0.5,"p":0.5,"e":1.0,"a":0.25,"w":0.0,"s":{:?}}}"#, scores.s)
        );
        assert_eq!(serde_json::from_str::<Scores>(&json).unwrap(), scores);
        let missing = serde_json::from_str::<Scores>(r#"{"d":1,"l":1,"p":1,"e":1,"a":1,"w":1}"#);
        assert!(missing.unwrap_err().to_string().contains("missing field `s`"));
    }

    #[test]
    fn leave_one_out_scores_each_control_against_the_others() {
        let sets = [set_with("a", &[1, 0]), set_with("b", &[0, 1]), set_with("c", &[0, 1])];
        let all = score_controls(&sets, false).unwrap();
        let loo = score_controls(&sets, true).unwrap();
        // Leaving a out, the reference is [0, 1]: disjoint from a.
        assert_eq!(loo[0][Metric::D], 0.0);
        // Leaving b out, the reference is [0.5, 0.5].
        let expected = 1.0 - hellinger(&[0.0, 1.0], &[0.5, 0.5]);
        assert!((loo[1][Metric::D] - expected).abs() < 1e-15);
        // Against all three, [1/3, 2/3]: optimistic, so higher than leave-one-out.
        assert!(all.iter().zip(&loo).all(|(a, l)| a.s > l.s));
    }

    #[test]
    fn leave_one_out_with_one_trial_is_an_error() {
        assert!(score_controls(&[set_with("a", &[1, 0])], true).is_err());
        assert_eq!(score_controls(&[set_with("a", &[1, 0])], false).unwrap()[0].s, 1.0);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn hellinger_is_zero_on_itself_symmetric_and_in_unit_range(
            x in frequency_vector(), seed in prop::collection::vec(0u32..5, 12)
        ) {
            let mut y: Vec<f64> = seed[..x.len()].iter().map(|&v| v as f64 + 0.5).collect();
            let total: f64 = y.iter().sum();
            y.iter_mut().for_each(|v| *v /= total);
            prop_assert_eq!(hellinger(&x, &x), 0.0);
            prop_assert_eq!(hellinger(&x, &y), hellinger(&y, &x));
            let h = hellinger(&x, &y);
            prop_assert!((0.0..=1.0).contains(&h));
            prop_assert!((0.0..=1.0).contains(&similarity(&x, &y)));
        }

        #[test]
        fn hellinger_is_one_for_any_disjoint_supports(x in frequency_vector(), y in frequency_vector()) {
            // Put x in the first bins and y after them.
            let mut a = x.clone();
            a.extend(std::iter::repeat_n(0.0, y.len()));
            let mut b = vec![0.0; x.len()];
            b.extend(&y);
            prop_assert!((hellinger(&a, &b) - 1.0).abs() < 1e-12);
        }

        #[test]
        fn scores_lie_in_unit_range(a in random_trial(), b in random_trial()) {
            let s = test_settings();
            let (a, b) = (histograms(&a, &s).unwrap(), histograms(&b, &s).unwrap());
            if let Ok(reference) = Reference::from_sets(&[a]) {
                let sc = score(&b, &reference);
                for (_, v) in sc.iter() {
                    prop_assert!((0.0..=1.0).contains(&v));
                }
            }
        }

        #[test]
        fn reference_of_one_trial_scores_that_trial_one(trial in random_trial_sized(2..5, 4..25)) {
            let set = histograms(&trial, &test_settings()).unwrap();
            prop_assume!(set.histograms.values().all(|h| !h.is_empty()));
            let reference = Reference::from_sets(std::slice::from_ref(&set)).unwrap();
            let sc = score(&set, &reference);
            prop_assert_eq!(sc.s, 1.0);
            prop_assert_eq!(sc.features(), [1.0; 4]);
        }
    }
}
