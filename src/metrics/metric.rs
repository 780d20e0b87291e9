//! The score vocabulary (docs/model.md sections 2 to 4), in one place: the six behavioural metrics
//! [`Metric`] (D, L, P, E, A, W), a value per metric [`PerMetric`], and the names of the seven
//! scores [`ScoreName`] (`I_D` ... `I_W` and `S`). Every histogram key, JSON key and column
//! name of a score comes from here, so that no module spells them out again.

use std::fmt;
use std::ops::{Index, IndexMut};
use std::str::FromStr;

use serde::de::{self, MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// One behavioural metric of docs/model.md section 2, with its histogram (section 3) and its
/// similarity score `I_X` (section 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Metric {
    /// Inter-individual distance.
    D,
    /// Linear speed.
    L,
    /// Polarisation.
    P,
    /// Presence (the occupancy grid).
    E,
    /// Angular speed (informative, not in `S`).
    A,
    /// Distance to the nearest wall (informative, not in `S`).
    W,
}

impl Metric {
    /// The number of metrics: the length of [`Metric::ALL`], the one place it is written.
    pub const COUNT: usize = 6;

    /// Every metric, in the order of docs/model.md (and of every table and JSON object).
    pub const ALL: [Metric; Metric::COUNT] =
        [Metric::D, Metric::L, Metric::P, Metric::E, Metric::A, Metric::W];

    /// The four calibration features, whose similarities make up `S`.
    pub const FEATURES: [Metric; 4] = [Metric::D, Metric::L, Metric::P, Metric::E];

    /// Position in [`Metric::ALL`].
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The histogram key: `D`, `L`, ...
    pub const fn letter(self) -> &'static str {
        NAMES[self.index()].0
    }

    /// The JSON key of this metric's entry in a [`PerMetric`]: `d`, `l`, ...
    pub const fn key(self) -> &'static str {
        NAMES[self.index()].1
    }

    /// The name of its similarity score, as column and test label: `I_D`, `I_L`, ...
    pub const fn score_name(self) -> &'static str {
        NAMES[self.index()].2
    }

    /// The metric of a JSON key ([`Metric::key`]).
    pub fn from_key(key: &str) -> Option<Metric> {
        Metric::ALL.into_iter().find(|m| m.key() == key)
    }
}

impl fmt::Display for Metric {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.letter())
    }
}

/// Each metric's histogram key, JSON key and score name, in [`Metric::ALL`] order.
const NAMES: [(&str, &str, &str); Metric::COUNT] = [
    ("D", "d", "I_D"),
    ("L", "l", "I_L"),
    ("P", "p", "I_P"),
    ("E", "e", "I_E"),
    ("A", "a", "I_A"),
    ("W", "w", "I_W"),
];

/// One value per [`Metric`], stored as an array in [`Metric::ALL`] order.
///
/// Serialised as a JSON object keyed by [`Metric::key`] (`{"d": .., "l": .., ...}`); reading
/// needs every key exactly once.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct PerMetric<T>([T; Metric::COUNT]);

impl<T> PerMetric<T> {
    /// The values in [`Metric::ALL`] order.
    pub const fn new(values: [T; Metric::COUNT]) -> Self {
        PerMetric(values)
    }

    /// The value `f(m)` for every metric `m`.
    pub fn from_fn(mut f: impl FnMut(Metric) -> T) -> Self {
        PerMetric(Metric::ALL.map(&mut f))
    }

    /// Each value transformed by `f(metric, value)`.
    pub fn map<U>(self, mut f: impl FnMut(Metric, T) -> U) -> PerMetric<U> {
        let mut metrics = Metric::ALL.into_iter();
        PerMetric(self.0.map(|v| f(metrics.next().expect("six metrics"), v)))
    }

    /// The values by reference.
    pub fn each_ref(&self) -> PerMetric<&T> {
        PerMetric(self.0.each_ref())
    }

    /// The metrics with their values, in [`Metric::ALL`] order.
    pub fn iter(&self) -> impl Iterator<Item = (Metric, &T)> {
        Metric::ALL.into_iter().zip(&self.0)
    }

    /// The metrics with their values, mutably.
    pub fn iter_mut(&mut self) -> impl Iterator<Item = (Metric, &mut T)> {
        Metric::ALL.into_iter().zip(&mut self.0)
    }

    /// The values, in [`Metric::ALL`] order.
    pub fn values(&self) -> impl Iterator<Item = &T> {
        self.0.iter()
    }

    /// The values as an array, in [`Metric::ALL`] order.
    pub fn into_array(self) -> [T; Metric::COUNT] {
        self.0
    }
}

impl<T: Copy> PerMetric<T> {
    /// `value` for every metric.
    pub const fn splat(value: T) -> Self {
        PerMetric([value; Metric::COUNT])
    }

    /// The values of the four calibration features ([`Metric::FEATURES`]).
    pub fn features(&self) -> [T; 4] {
        Metric::FEATURES.map(|m| self[m])
    }
}

impl<T> Index<Metric> for PerMetric<T> {
    type Output = T;

    fn index(&self, metric: Metric) -> &T {
        &self.0[metric.index()]
    }
}

impl<T> IndexMut<Metric> for PerMetric<T> {
    fn index_mut(&mut self, metric: Metric) -> &mut T {
        &mut self.0[metric.index()]
    }
}

impl<T: Serialize> Serialize for PerMetric<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(Metric::COUNT))?;
        for (metric, value) in self.iter() {
            map.serialize_entry(metric.key(), value)?;
        }
        map.end()
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for PerMetric<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct PerMetricVisitor<T>(std::marker::PhantomData<T>);

        impl<'de, T: Deserialize<'de>> Visitor<'de> for PerMetricVisitor<T> {
            type Value = PerMetric<T>;

            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an object with the keys d, l, p, e, a, w")
            }

            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut values: [Option<T>; Metric::COUNT] = Default::default();
                while let Some(key) = map.next_key::<String>()? {
                    let metric = Metric::from_key(&key).ok_or_else(|| {
                        let keys: Vec<&str> = Metric::ALL.iter().map(|m| m.key()).collect();
                        de::Error::custom(format!(
                            "unknown field `{key}`, expected one of {}",
                            keys.join(", ")
                        ))
                    })?;
                    let slot = &mut values[metric.index()];
                    if slot.is_some() {
                        return Err(de::Error::duplicate_field(metric.key()));
                    }
                    *slot = Some(map.next_value()?);
                }
                let mut metrics = Metric::ALL.into_iter();
                let values = values.map(|v| (metrics.next().expect("six metrics"), v));
                if let Some((missing, _)) = values.iter().find(|(_, v)| v.is_none()) {
                    return Err(de::Error::missing_field(missing.key()));
                }
                Ok(PerMetric(values.map(|(_, v)| v.expect("checked above"))))
            }
        }

        d.deserialize_map(PerMetricVisitor(std::marker::PhantomData))
    }
}

/// The name of one of the seven scores of a trial: a metric's similarity `I_X` or the
/// biomimetism score `S`. Serialised as its name (`"I_D"`, `"S"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ScoreName {
    /// The similarity `I_X` of one metric.
    Similarity(Metric),
    /// The biomimetism score `S`.
    S,
}

impl ScoreName {
    /// Every score in column order: `I_D, I_L, I_P, I_E, I_A, I_W, S`.
    pub const ALL: [ScoreName; 7] = [
        ScoreName::Similarity(Metric::D),
        ScoreName::Similarity(Metric::L),
        ScoreName::Similarity(Metric::P),
        ScoreName::Similarity(Metric::E),
        ScoreName::Similarity(Metric::A),
        ScoreName::Similarity(Metric::W),
        ScoreName::S,
    ];

    /// `S` and the four features' similarities, the scores the figures show.
    pub const SHOWN: [ScoreName; 5] = {
        let all = ScoreName::ALL;
        [all[0], all[1], all[2], all[3], all[6]]
    };

    /// Every score in report order, `S` first: `S, I_D, ..., I_W`.
    pub const S_FIRST: [ScoreName; 7] = {
        let all = ScoreName::ALL;
        [all[6], all[0], all[1], all[2], all[3], all[4], all[5]]
    };

    /// The column name and label: `I_D` ... `I_W`, `S`.
    pub const fn name(self) -> &'static str {
        match self {
            ScoreName::Similarity(m) => m.score_name(),
            ScoreName::S => "S",
        }
    }

    /// The JSON key of this score in a [`Scores`](super::Scores) object: `d` ... `w`, `s`.
    pub const fn key(self) -> &'static str {
        match self {
            ScoreName::Similarity(m) => m.key(),
            ScoreName::S => "s",
        }
    }
}

impl fmt::Display for ScoreName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ScoreName {
    type Err = crate::Error;

    fn from_str(s: &str) -> crate::Result<ScoreName> {
        ScoreName::ALL.into_iter().find(|n| n.name() == s).ok_or_else(|| {
            let names: Vec<&str> = ScoreName::ALL.iter().map(|n| n.name()).collect();
            crate::Error::Usage(format!("unknown score `{s}` (one of {})", names.join(", ")))
        })
    }
}

impl Serialize for ScoreName {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for ScoreName {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        name.parse().map_err(de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn per_metric_serialises_as_an_object_keyed_in_model_order() {
        let values = PerMetric::new([1.0, 2.0, 3.0, 4.0, 5.0, 6.5]);
        let json = serde_json::to_string(&values).unwrap();
        assert_eq!(json, r#"{"d":1.0,"l":2.0,"p":3.0,"e":4.0,"a":5.0,"w":6.5}"#);
        let back: PerMetric<f64> =
            serde_json::from_str(r#"{"w":6.5,"a":5,"e":4,"p":3,"l":2,"d":1}"#).unwrap();
        assert_eq!(back, values);
    }

    #[test]
    fn per_metric_refuses_a_missing_unknown_or_repeated_key() {
        let missing = serde_json::from_str::<PerMetric<f64>>(r#"{"d":1,"l":2,"p":3,"e":4,"a":5}"#);
        assert!(missing.unwrap_err().to_string().contains("missing field `w`"));
        let unknown = r#"{"d":1,"l":2,"p":3,"e":4,"a":5,"w":6,"x":7}"#;
        assert!(serde_json::from_str::<PerMetric<f64>>(unknown).is_err());
        let repeated = r#"{"d":1,"d":1,"l":2,"p":3,"e":4,"a":5,"w":6}"#;
        assert!(serde_json::from_str::<PerMetric<f64>>(repeated).is_err());
    }

    #[test]
    fn per_metric_indexes_and_iterates_in_model_order() {
        let mut values = PerMetric::from_fn(|m| m.index());
        values[Metric::W] = 10;
        assert_eq!(values[Metric::P], 2);
        assert_eq!(values.features(), [0, 1, 2, 3]);
        let letters: String = values.iter().map(|(m, _)| m.letter()).collect();
        assert_eq!(letters, "DLPEAW");
        assert_eq!(values.values().copied().collect::<Vec<_>>(), [0, 1, 2, 3, 4, 10]);
    }

    #[test]
    fn score_names_round_trip_through_their_names_and_keys() {
        for name in ScoreName::ALL {
            assert_eq!(name.name().parse::<ScoreName>().unwrap(), name);
            assert_eq!(ScoreName::ALL.iter().filter(|n| n.key() == name.key()).count(), 1);
        }
        assert_eq!(serde_json::to_string(&ScoreName::Similarity(Metric::E)).unwrap(), "\"I_E\"");
        assert!("I_X".parse::<ScoreName>().is_err());
        let names =
            |list: &[ScoreName]| list.iter().map(|n| n.name()).collect::<Vec<_>>().join(" ");
        assert_eq!(names(&ScoreName::SHOWN), "I_D I_L I_P I_E S");
        assert_eq!(names(&ScoreName::S_FIRST), "S I_D I_L I_P I_E I_A I_W");
    }
}
