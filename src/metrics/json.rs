//! The JSON form of a trial's histograms, as `shoal metrics` prints it (docs/model.md section 3).

use serde_json::{json, Map, Value};

use super::accumulator::HistogramSet;

/// `{"D": {"edges": [...], "counts": [...], "freq": [...]}, ..., "frames": T, "agents": N}`,
/// keyed D, L, P, E, A, W. `E` is row-major (y rows, then x columns) with
/// `"edges": {"x": [...], "y": [...]}`; `"freq"` is `null` for an empty histogram.
pub fn histograms_json(set: &HistogramSet) -> Value {
    let mut out = Map::new();
    for (key, hist) in set.histograms.iter() {
        out.insert(
            key.letter().to_string(),
            json!({ "edges": hist.edges(), "counts": hist.counts(), "freq": hist.frequencies() }),
        );
    }
    out.insert("frames".into(), json!(set.frames));
    out.insert("agents".into(), json!(set.agents));
    Value::Object(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::trial::{Arena, Trial};
    use crate::metrics::accumulator::tests::test_settings;
    use crate::metrics::histograms;

    #[test]
    fn json_has_every_key_with_edges_counts_and_frequencies() {
        let mut t = Trial::new("t", 10.0, Arena { width: 1.0, height: 1.0 }, 2);
        t.push_frame(&[0.25, 0.75], &[0.15, 0.15]);
        t.push_frame(&[0.265, 0.75], &[0.15, 0.15]);
        let v = histograms_json(&histograms(&t, &test_settings()).unwrap());
        for key in ["D", "L", "P", "E", "A", "W"] {
            assert!(v[key]["counts"].is_array(), "{key}");
        }
        assert_eq!(v["frames"], 2);
        assert_eq!(v["agents"], 2);
        assert_eq!(v["D"]["edges"].as_array().unwrap().len(), 7);
        assert_eq!(v["L"]["freq"], serde_json::json!([0.5, 0.5, 0.0, 0.0, 0.0]));
        // One velocity frame: no turn yet, so A has no frequencies.
        assert!(v["A"]["freq"].is_null());
        assert_eq!(v["E"]["edges"]["x"].as_array().unwrap().len(), 4);
        assert_eq!(v["E"]["edges"]["y"], serde_json::json!([0.0, 0.5, 1.0]));
        assert_eq!(v["E"]["counts"], serde_json::json!([2, 0, 2, 0, 0, 0]));
    }
}
