//! NSGA-III on DTLZ2 and DTLZ1 with 3 objectives (Deb & Jain 2014's set-up: 12 divisions, 91
//! reference points, population 92): the final population lies near the true front and spreads
//! over the reference directions.

use shoal::calibrate::test_functions::{dtlz1, dtlz2};
use shoal::calibrate::*;

fn run(f: fn(&[f64], usize) -> Vec<f64>, variables: usize, generations: u64) -> Vec<Vec<f64>> {
    // NSGA-III maximises the features: give it the negated DTLZ objectives.
    let problem = FnProblem::new(variables, 3, move |x: &[f64]| {
        let cost = f(x, 3);
        (-cost.iter().sum::<f64>(), cost.iter().map(|c| -c).collect())
    });
    let settings = Nsga3Settings { population: 92, divisions: 12, ..Nsga3Settings::default() };
    let nsga =
        Nsga3::new(settings.check().unwrap(), Bounds::uniform(variables, 0.0, 1.0).unwrap(), 3)
            .unwrap();
    assert_eq!(nsga.reference_points().len(), 91);
    let result =
        Executor::new(&problem, nsga, ExecutorSettings::new(92 * generations, 1)).run().unwrap();
    assert_eq!(result.population.len(), 92);
    result.population.iter().map(|m| m.evaluation.features.iter().map(|v| -v).collect()).collect()
}

/// Number of distinct reference directions (of 91) that have a member nearer than to any other.
fn directions_covered(front: &[Vec<f64>], scale: f64) -> usize {
    let refs = das_dennis(3, 12);
    let mut hit = vec![false; refs.len()];
    for f in front {
        let f: Vec<f64> = f.iter().map(|v| v / scale).collect();
        let nearest = (0..refs.len())
            .min_by(|&a, &b| {
                let d = |w: &Vec<f64>| {
                    let t = f.iter().zip(w).map(|(x, y)| x * y).sum::<f64>()
                        / w.iter().map(|y| y * y).sum::<f64>();
                    f.iter().zip(w).map(|(x, y)| (x - t * y).powi(2)).sum::<f64>()
                };
                d(&refs[a]).total_cmp(&d(&refs[b]))
            })
            .unwrap();
        hit[nearest] = true;
    }
    hit.iter().filter(|h| **h).count()
}

#[test]
fn nsga3_converges_to_and_spreads_over_the_dtlz2_front() {
    let front = run(dtlz2, 12, 250);
    for f in &front {
        let radius = f.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!((radius - 1.0).abs() < 0.02, "{f:?} is {radius} from the origin, front at 1");
    }
    let covered = directions_covered(&front, 1.0);
    assert!(covered >= 80, "only {covered} of 91 reference directions reached");
}

#[test]
fn nsga3_converges_to_and_spreads_over_the_dtlz1_front() {
    let front = run(dtlz1, 7, 400);
    for f in &front {
        let total: f64 = f.iter().sum();
        assert!((total - 0.5).abs() < 0.01, "{f:?} sums to {total}, front at 0.5");
    }
    let covered = directions_covered(&front, 0.5);
    assert!(covered >= 80, "only {covered} of 91 reference directions reached");
}
