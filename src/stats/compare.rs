//! Pairwise comparison of groups (the runs of each method, docs/model.md section 8).

use serde::{Deserialize, Serialize};

use super::check_sample;
use super::mann_whitney::{mann_whitney, Alternative, MannWhitney, PValueMethod};
use crate::metrics::{ScoreName, Scores};
use crate::Result;

/// The Mann-Whitney test of one group (`first`) against another (`second`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Name of the first group (its U is reported).
    pub first: String,
    /// Name of the second group.
    pub second: String,
    /// The test of `first` against `second`.
    pub test: MannWhitney,
}

/// Tests every pair of groups `a` before `b` in the given order (`(0, 1), (0, 2), ..., (1, 2)...`),
/// `a` as the first sample. The p-values are not corrected here: [`super::Correction`] adjusts
/// them per family afterwards. An empty group or one holding NaN is an error naming the group.
pub fn compare_groups(
    groups: &[(String, Vec<f64>)],
    alternative: Alternative,
    method: PValueMethod,
) -> Result<Vec<Comparison>> {
    for (name, values) in groups {
        check_sample(values, name)?;
    }
    let mut comparisons = Vec::with_capacity(groups.len() * groups.len().saturating_sub(1) / 2);
    for (a, (first, first_values)) in groups.iter().enumerate() {
        for (second, second_values) in &groups[a + 1..] {
            comparisons.push(Comparison {
                first: first.clone(),
                second: second.clone(),
                test: mann_whitney(first_values, second_values, alternative, method)?,
            });
        }
    }
    Ok(comparisons)
}

/// For every score of [`ScoreName::ALL`], in that order, the tests of [`compare_groups`] between
/// the groups' values of that score: each score a family of its own for the correction.
pub fn compare_groups_by_score(
    groups: &[(String, Vec<Scores>)],
    alternative: Alternative,
    method: PValueMethod,
) -> Result<Vec<(ScoreName, Comparison)>> {
    let mut out = Vec::new();
    for name in ScoreName::ALL {
        let values: Vec<(String, Vec<f64>)> = groups
            .iter()
            .map(|(g, members)| (g.clone(), members.iter().map(|s| s.get(name)).collect()))
            .collect();
        out.extend(compare_groups(&values, alternative, method)?.into_iter().map(|c| (name, c)));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn group(name: &str, values: &[f64]) -> (String, Vec<f64>) {
        (name.to_string(), values.to_vec())
    }

    #[test]
    fn every_pair_in_order_with_the_first_as_first_sample() {
        let groups = [
            group("cvt", &[4.0, 5.0, 6.0]),
            group("cmaes", &[1.0, 2.0, 3.0]),
            group("random", &[7.0, 8.0, 9.0]),
        ];
        let result = compare_groups(&groups, Alternative::TwoSided, PValueMethod::Auto).unwrap();
        let pairs: Vec<(&str, &str)> =
            result.iter().map(|c| (c.first.as_str(), c.second.as_str())).collect();
        assert_eq!(pairs, [("cvt", "cmaes"), ("cvt", "random"), ("cmaes", "random")]);
        // cvt beats all of cmaes: U = 9 = n1 n2; loses to all of random: U = 0.
        let us: Vec<f64> = result.iter().map(|c| c.test.u).collect();
        assert_eq!(us, [9.0, 0.0, 0.0]);
        assert!((result[0].test.p - 0.1).abs() < 1e-15);
    }

    #[test]
    fn fewer_than_two_groups_give_no_comparison() {
        let one = [group("cvt", &[1.0])];
        assert!(compare_groups(&one, Alternative::TwoSided, PValueMethod::Auto)
            .unwrap()
            .is_empty());
    }

    #[test]
    fn an_empty_group_is_an_error_naming_it() {
        let groups = [group("cvt", &[1.0]), group("nsga3", &[])];
        let err = compare_groups(&groups, Alternative::TwoSided, PValueMethod::Auto).unwrap_err();
        assert!(err.to_string().contains("nsga3"), "{err}");
    }
}
