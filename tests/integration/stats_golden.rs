//! Golden values of the Mann-Whitney U test (docs/model.md section 8), each with its source: by hand,
//! or `scipy.stats.mannwhitneyu` of scipy 1.12.0 (whose `auto` rule docs/model.md adopts), printed
//! with `repr(float(...))`.

use shoal::stats::{compare_groups, mann_whitney, Alternative, PValueMethod, Summary};

const TWO: Alternative = Alternative::TwoSided;
const LESS: Alternative = Alternative::Less;
const GREATER: Alternative = Alternative::Greater;

fn assert_close(actual: f64, expected: f64, relative: f64) {
    assert!(
        (actual - expected).abs() <= relative * expected.abs(),
        "{actual} differs from {expected} by more than {relative} relative"
    );
}

/// Checks `(alternative, method, expected p)` cases of one pair of samples with U = `u`.
///
/// Exact p-values agree with scipy to rounding; asymptotic ones to 1e-9 relative, because
/// statrs's `erfc` (under `Normal::sf`) differs from scipy's `ndtr` by up to ~5e-11 relative.
fn check(first: &[f64], second: &[f64], u: f64, cases: &[(Alternative, PValueMethod, f64)]) {
    for &(alternative, method, expected) in cases {
        let r = mann_whitney(first, second, alternative, method).unwrap();
        assert_eq!(r.u, u, "{alternative} {method}");
        let tolerance = if r.method == PValueMethod::Exact { 1e-12 } else { 1e-9 };
        assert_close(r.p, expected, tolerance);
    }
}

#[test]
fn separated_samples_of_three_give_exact_p_one_tenth() {
    // By hand: U1 = 0, P(U <= 0) = 1 / C(6, 3) = 1/20, two-sided 2/20; scipy agrees
    // (0.1, 0.05, 1.0).
    let (x, y) = ([1.0, 2.0, 3.0], [4.0, 5.0, 6.0]);
    check(&x, &y, 0.0, &[(TWO, PValueMethod::Auto, 0.1), (LESS, PValueMethod::Auto, 0.05)]);
    let r = mann_whitney(&x, &y, GREATER, PValueMethod::Auto).unwrap();
    assert_eq!((r.p, r.method, r.n1, r.n2), (1.0, PValueMethod::Exact, 3, 3));
    assert_eq!((r.effect_size, r.median1, r.median2), (-1.0, 2.0, 5.0));
}

#[test]
fn scipy_documentation_example_exact_and_asymptotic() {
    // The males/females example of scipy's mannwhitneyu documentation. By hand: the males' ranks
    // are 3 + 5 + 7 + 8 + 9 = 32, U1 = 32 - 15 = 17; two-sided exact p = 2 P(U <= 3) = 2 * 7 / 126
    // (U <= 3 in 1 + 1 + 2 + 3 of the C(9, 4) = 126 orderings). p-values: scipy 1.12.0.
    let males = [19.0, 22.0, 16.0, 29.0, 24.0];
    let females = [20.0, 11.0, 17.0, 12.0];
    check(
        &males,
        &females,
        17.0,
        &[
            (TWO, PValueMethod::Auto, 0.1111111111111111),
            (LESS, PValueMethod::Auto, 0.9682539682539684),
            (GREATER, PValueMethod::Auto, 0.05555555555555555),
            (TWO, PValueMethod::Asymptotic, 0.11134688653314041),
            (LESS, PValueMethod::Asymptotic, 0.9669037101389033),
            (GREATER, PValueMethod::Asymptotic, 0.055673443266570206),
        ],
    );
    let r = mann_whitney(&males, &females, TWO, PValueMethod::Auto).unwrap();
    assert_close(r.p, 14.0 / 126.0, 1e-15);
    assert_eq!((r.method, r.effect_size), (PValueMethod::Exact, 2.0 * 17.0 / 20.0 - 1.0));
    assert_eq!((r.median1, r.median2), (22.0, 14.5));
}

#[test]
fn five_against_two_hundred_is_exact_and_matches_scipy() {
    // scipy 1.12.0, mannwhitneyu(x5, range(200)): exact (n1 = 5 <= 8, no ties), U1 = 504.
    let x5 = [3.5, 47.5, 101.5, 150.5, 198.5];
    let y: Vec<f64> = (0..200).map(f64::from).collect();
    check(
        &x5,
        &y,
        504.0,
        &[
            (TWO, PValueMethod::Auto, 0.9793465946818294),
            (LESS, PValueMethod::Auto, 0.5132762964030352),
            (GREATER, PValueMethod::Auto, 0.4896732973409147),
            (TWO, PValueMethod::Asymptotic, 0.9786885269305139),
        ],
    );
    assert_eq!(mann_whitney(&x5, &y, TWO, PValueMethod::Auto).unwrap().method, PValueMethod::Exact);
}

#[test]
fn ties_make_auto_asymptotic_and_exact_rounds_u_down() {
    // scipy 1.12.0, x = [1,2,2,3,3,3], y = [3,4,4,5]. By hand U1 = 1.5: the three 3s of x each
    // tie with the 3 of y (one half each), and nothing of x beats anything of y.
    let x = [1.0, 2.0, 2.0, 3.0, 3.0, 3.0];
    let y = [3.0, 4.0, 4.0, 5.0];
    check(
        &x,
        &y,
        1.5,
        &[
            (TWO, PValueMethod::Auto, 0.026826219079541514),
            (LESS, PValueMethod::Auto, 0.013413109539770757),
            (GREATER, PValueMethod::Auto, 0.9925631736791483),
            (TWO, PValueMethod::Exact, 0.0380952380952381),
            (LESS, PValueMethod::Exact, 0.01904761904761905),
            (GREATER, PValueMethod::Exact, 0.9952380952380951),
        ],
    );
    assert_eq!(
        mann_whitney(&x, &y, TWO, PValueMethod::Auto).unwrap().method,
        PValueMethod::Asymptotic
    );
}

#[test]
fn large_samples_are_asymptotic_by_default_and_exact_on_request() {
    // scipy 1.12.0, x = 0..20, y = 5.5 + (0..25): both samples > 8, so auto is asymptotic.
    let x: Vec<f64> = (0..20).map(f64::from).collect();
    let y: Vec<f64> = (0..25).map(|i| f64::from(i) + 5.5).collect();
    check(
        &x,
        &y,
        105.0,
        &[
            (TWO, PValueMethod::Auto, 0.000964739954959277),
            (LESS, PValueMethod::Auto, 0.0004823699774796385),
            (GREATER, PValueMethod::Auto, 0.9995554498956202),
            (TWO, PValueMethod::Exact, 0.0006615098199180087),
            (LESS, PValueMethod::Exact, 0.00033075490995900436),
            (GREATER, PValueMethod::Exact, 0.9996992162469394),
        ],
    );
    assert_eq!(
        mann_whitney(&x, &y, TWO, PValueMethod::Auto).unwrap().method,
        PValueMethod::Asymptotic
    );
}

#[test]
fn far_tail_p_value_keeps_its_precision() {
    // scipy 1.12.0, mannwhitneyu(range(51), range(100, 151)): U = 0, p = 3.3036815016661564e-18,
    // where 1 - cdf would round to 0.
    let x: Vec<f64> = (0..51).map(f64::from).collect();
    let y: Vec<f64> = (100..151).map(f64::from).collect();
    check(&x, &y, 0.0, &[(TWO, PValueMethod::Auto, 3.3036815016661564e-18)]);
}

#[test]
fn identical_values_give_p_one() {
    // scipy 1.12.0: U = 10, p = 1 for every alternative (sd 0, z = -0.5 / 0 = -inf).
    for alternative in [TWO, LESS, GREATER] {
        let r = mann_whitney(&[2.0; 4], &[2.0; 5], alternative, PValueMethod::Auto).unwrap();
        assert_eq!((r.u, r.p, r.method, r.effect_size), (10.0, 1.0, PValueMethod::Asymptotic, 0.0));
    }
}

#[test]
fn groups_compare_pairwise_with_summaries_beside() {
    // Best S of three methods' runs; U and p by hand as above (separated samples of three).
    let groups = vec![
        ("cvt-me".to_string(), vec![0.81, 0.84, 0.86]),
        ("cmaes".to_string(), vec![0.70, 0.72, 0.75]),
        ("random".to_string(), vec![0.74, 0.71, 0.60]),
    ];
    let comparisons = compare_groups(&groups, TWO, PValueMethod::Auto).unwrap();
    assert_eq!(comparisons.len(), 3);
    assert_eq!((comparisons[0].test.u, comparisons[0].test.effect_size), (9.0, 1.0));
    assert_close(comparisons[0].test.p, 0.1, 1e-15);
    // cmaes vs random: ranks of cmaes among {0.60, 0.70, 0.71, 0.72, 0.74, 0.75} are 2, 4, 6:
    // U1 = 12 - 6 = 6, two-sided exact p = 2 P(U >= 6) = 2 * 7 / 20 (counts 1,1,2,3,3,3,3,2,1,1).
    assert_eq!(comparisons[2].test.u, 6.0);
    assert_close(comparisons[2].test.p, 0.7, 1e-15);
    let summary = Summary::of(&groups[2].1).unwrap();
    assert_eq!((summary.min, summary.median, summary.max), (0.60, 0.71, 0.74));
}

#[test]
fn exact_distribution_stays_accurate_beyond_integer_precision() {
    // scipy 1.12.0, method="exact", x = 0.1 + 1.37 i (50 values), y = 0.71 i (50 values), no
    // ties: C(100, 50) ~ 1e29 orderings, far beyond the 2^53 that f64 counts exactly.
    let x: Vec<f64> = (0..50).map(|i| f64::from(i) * 1.37 + 0.1).collect();
    let y: Vec<f64> = (0..50).map(|i| f64::from(i) * 0.71).collect();
    check(
        &x,
        &y,
        1844.0,
        &[
            (TWO, PValueMethod::Exact, 2.8480254841848038e-05),
            (LESS, PValueMethod::Exact, 0.9999862211563214),
            (GREATER, PValueMethod::Exact, 1.4240127420924019e-05),
        ],
    );
}
