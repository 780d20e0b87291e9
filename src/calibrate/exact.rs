//! Bit-exact serde encoding of `f64` for checkpoints and run records.
//!
//! serde_json's default float parser may be off by one unit in the last place, and it writes NaN
//! and infinities as `null`, which it cannot read back. A resumed run must continue from exactly
//! the state it stopped in, so every float of a checkpointed type is written as a decimal string
//! (Rust's shortest round-trip form, or `NaN`, `inf`, `-inf`) and read with `str::parse`, which
//! rounds correctly. Plain JSON numbers are accepted too, for hand-written files.

use serde::de::{self, SeqAccess, Visitor};
use serde::ser::SerializeSeq;
use serde::{Deserializer, Serializer};
use std::fmt;

struct FloatVisitor;

impl<'de> Visitor<'de> for FloatVisitor {
    type Value = f64;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a float written as a decimal string (or NaN, inf, -inf) or a number")
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<f64, E> {
        v.parse::<f64>().map_err(|_| E::custom(format!("`{v}` is not a float")))
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<f64, E> {
        Ok(v)
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<f64, E> {
        Ok(v as f64)
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<f64, E> {
        Ok(v as f64)
    }
}

struct ExactFloat(f64);

impl serde::Serialize for ExactFloat {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(&format_args!("{:?}", self.0))
    }
}

impl<'de> serde::Deserialize<'de> for ExactFloat {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(FloatVisitor).map(ExactFloat)
    }
}

/// One `f64` (`#[serde(with = "exact::float")]`).
pub mod float {
    use super::*;

    /// Writes the float as its shortest round-trip decimal string.
    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        serde::Serialize::serialize(&ExactFloat(*x), s)
    }

    /// Reads a float written by [`serialize`] (or a plain number).
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        d.deserialize_any(FloatVisitor)
    }
}

/// A `Vec<f64>` (`#[serde(with = "exact::floats")]`).
pub mod floats {
    use super::*;

    /// Writes every float as its shortest round-trip decimal string.
    pub fn serialize<S: Serializer>(xs: &[f64], s: S) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(xs.len()))?;
        for x in xs {
            seq.serialize_element(&ExactFloat(*x))?;
        }
        seq.end()
    }

    struct FloatsVisitor;

    impl<'de> Visitor<'de> for FloatsVisitor {
        type Value = Vec<f64>;

        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("a list of floats")
        }

        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<f64>, A::Error> {
            let mut out = Vec::with_capacity(seq.size_hint().unwrap_or(0));
            while let Some(ExactFloat(x)) = seq.next_element()? {
                out.push(x);
            }
            Ok(out)
        }
    }

    /// Reads a list written by [`serialize`].
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        d.deserialize_seq(FloatsVisitor)
    }
}

/// A row of floats written as [`floats`] writes it.
struct Row<'a>(&'a [f64]);

impl serde::Serialize for Row<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        floats::serialize(self.0, s)
    }
}

/// A row of floats read as [`floats`] reads it.
struct OwnedRow(Vec<f64>);

impl<'de> serde::Deserialize<'de> for OwnedRow {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        floats::deserialize(d).map(OwnedRow)
    }
}

/// A `Vec<Vec<f64>>` (`#[serde(with = "exact::float_rows")]`).
pub mod float_rows {
    use super::*;

    /// Writes every row as a list of decimal strings.
    pub fn serialize<S: Serializer>(rows: &[Vec<f64>], s: S) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(rows.len()))?;
        for row in rows {
            seq.serialize_element(&Row(row))?;
        }
        seq.end()
    }

    /// Reads rows written by [`serialize`].
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Vec<f64>>, D::Error> {
        let rows: Vec<OwnedRow> = serde::Deserialize::deserialize(d)?;
        Ok(rows.into_iter().map(|r| r.0).collect())
    }
}

/// An `Option<f64>` (`#[serde(with = "exact::optional_float")]`).
pub mod optional_float {
    use super::*;

    /// Writes `None` as null and a float as its decimal string.
    pub fn serialize<S: Serializer>(x: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
        match x {
            Some(v) => s.serialize_some(&ExactFloat(*v)),
            None => s.serialize_none(),
        }
    }

    /// Reads what [`serialize`] wrote.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
        let v: Option<ExactFloat> = serde::Deserialize::deserialize(d)?;
        Ok(v.map(|e| e.0))
    }
}

/// The scores of an evaluation, `Option<Scores>` (`#[serde(with = "exact::scores")]`): `null`, or
/// the seven scores in [`ScoreName::ALL`] order as decimal strings.
pub mod scores {
    use super::*;
    use crate::metrics::{ScoreName, Scores};

    /// Writes `null` or the seven scores.
    pub fn serialize<S: Serializer>(scores: &Option<Scores>, s: S) -> Result<S::Ok, S::Error> {
        let values: Option<Vec<f64>> =
            scores.map(|sc| ScoreName::ALL.iter().map(|&n| sc.get(n)).collect());
        match values {
            None => s.serialize_none(),
            Some(v) => s.serialize_some(&Row(&v)),
        }
    }

    /// Reads what [`serialize`] wrote.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Scores>, D::Error> {
        let row: Option<OwnedRow> = serde::Deserialize::deserialize(d)?;
        row.map(|OwnedRow(v)| {
            if v.len() != ScoreName::ALL.len() {
                return Err(de::Error::invalid_length(v.len(), &"the seven scores"));
            }
            let mut scores = Scores::ZERO;
            scores.similarity = crate::metrics::PerMetric::from_fn(|m| v[m.index()]);
            scores.s = v[ScoreName::ALL.len() - 1];
            Ok(scores)
        })
        .transpose()
    }
}

#[cfg(test)]
mod tests {
    use serde::{Deserialize, Serialize};

    #[derive(Serialize, Deserialize, PartialEq, Debug)]
    struct Sample {
        #[serde(with = "super::float")]
        one: f64,
        #[serde(with = "super::floats")]
        many: Vec<f64>,
        #[serde(with = "super::float_rows")]
        rows: Vec<Vec<f64>>,
        #[serde(with = "super::optional_float")]
        maybe: Option<f64>,
    }

    #[test]
    fn exact_floats_round_trip_bit_for_bit_through_json() {
        let awkward = [0.1 + 0.2, 1.0 / 3.0, 5e-324, f64::MAX, -2.2250738585072014e-308, 1e23];
        let sample = Sample {
            one: 0.7000000000000001,
            many: awkward.to_vec(),
            rows: vec![awkward.to_vec(), vec![]],
            maybe: Some(std::f64::consts::PI),
        };
        let text = serde_json::to_string(&sample).unwrap();
        let back: Sample = serde_json::from_str(&text).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back.many), bits(&sample.many));
        assert_eq!(back, sample);
    }

    #[test]
    fn exact_floats_keep_nan_and_infinities() {
        let sample = Sample {
            one: f64::NAN,
            many: vec![f64::INFINITY, f64::NEG_INFINITY],
            rows: vec![],
            maybe: None,
        };
        let back: Sample = serde_json::from_str(&serde_json::to_string(&sample).unwrap()).unwrap();
        assert!(back.one.is_nan());
        assert_eq!(back.many, vec![f64::INFINITY, f64::NEG_INFINITY]);
        assert_eq!(back.maybe, None);
    }

    #[test]
    fn exact_floats_accept_plain_numbers() {
        let text = r#"{"one": 2, "many": [0.5, "1.5"], "rows": [[1]], "maybe": 3.0}"#;
        let back: Sample = serde_json::from_str(text).unwrap();
        assert_eq!(back.one, 2.0);
        assert_eq!(back.many, vec![0.5, 1.5]);
        assert_eq!(back.rows, vec![vec![1.0]]);
        assert_eq!(back.maybe, Some(3.0));
    }

    #[test]
    fn exact_scores_round_trip_bit_for_bit_and_keep_none() {
        use crate::metrics::{PerMetric, Scores};

        #[derive(Serialize, Deserialize, PartialEq, Debug)]
        struct WithScores {
            #[serde(with = "super::scores")]
            scores: Option<Scores>,
        }
        let similarity = PerMetric::new([0.1 + 0.2, 1.0 / 3.0, 0.5, 1.0, f64::NAN, 0.0]);
        let some = WithScores { scores: Some(Scores::from_similarities(similarity)) };
        let back: WithScores =
            serde_json::from_str(&serde_json::to_string(&some).unwrap()).unwrap();
        let (a, b) = (back.scores.unwrap(), some.scores.unwrap());
        let bits = |s: &Scores| s.iter().map(|(_, v)| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a), bits(&b));
        let none = WithScores { scores: None };
        let back: WithScores =
            serde_json::from_str(&serde_json::to_string(&none).unwrap()).unwrap();
        assert_eq!(back, none);
    }
}
