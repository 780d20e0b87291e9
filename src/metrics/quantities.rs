//! Per-frame quantities of a trial (docs/model.md section 2), computed plainly from the definitions.
//!
//! These serve figures, one-off analyses and the tests, where they are the oracle that the fast
//! [`HistogramAccumulator`](super::HistogramAccumulator) must match. Every function expects a
//! complete trial (no NaN); [`histograms`](super::histograms) is the checked entry point.
//!
//! Layouts are frame-major like [`Trial`]: `values[t * n_agents + i]`.

use std::f64::consts::PI;

use crate::data::trial::Trial;

/// Maps an angle to `(-pi, pi]`.
pub fn wrap(angle: f64) -> f64 {
    let a = (angle + PI).rem_euclid(2.0 * PI) - PI;
    if a <= -PI {
        a + 2.0 * PI
    } else {
        a
    }
}

/// Forward-difference velocities `(p(t+1) - p(t)) * fps` for t = 0 .. T-2: `(vx, vy)`.
pub fn velocities(trial: &Trial) -> (Vec<f64>, Vec<f64>) {
    let n = trial.n_agents;
    let steps = trial.n_frames().saturating_sub(1);
    let mut vx = Vec::with_capacity(steps * n);
    let mut vy = Vec::with_capacity(steps * n);
    for k in 0..steps * n {
        vx.push((trial.x[k + n] - trial.x[k]) * trial.fps);
        vy.push((trial.y[k + n] - trial.y[k]) * trial.fps);
    }
    (vx, vy)
}

/// Linear speeds `s_i(t) = |v_i(t)|`, t = 0 .. T-2.
pub fn speeds(trial: &Trial) -> Vec<f64> {
    let (vx, vy) = velocities(trial);
    vx.iter().zip(&vy).map(|(x, y)| x.hypot(*y)).collect()
}

/// Directions `phi_i(t)`, t = 0 .. T-2: `atan2(v_y, v_x)` where `s_i(t) >= s_min`; below it the
/// agent keeps its last direction, and before its first defined direction it has none.
///
/// A zero velocity never defines a direction, even with `s_min = 0` (it has none to give).
pub fn directions(trial: &Trial, s_min: f64) -> Vec<Option<f64>> {
    let n = trial.n_agents;
    let (vx, vy) = velocities(trial);
    let mut last: Vec<Option<f64>> = vec![None; n];
    let mut out = Vec::with_capacity(vx.len());
    for (k, (x, y)) in vx.iter().zip(&vy).enumerate() {
        let i = k % n;
        let s = x.hypot(*y);
        if s > 0.0 && s >= s_min {
            last[i] = Some(y.atan2(*x));
        }
        out.push(last[i]);
    }
    out
}

/// Angular speeds `omega_i(t) = wrap(phi_i(t+1) - phi_i(t)) * fps`, t = 0 .. T-3, where both
/// directions are defined.
pub fn angular_speeds(trial: &Trial, s_min: f64) -> Vec<Option<f64>> {
    let n = trial.n_agents;
    let phi = directions(trial, s_min);
    (0..phi.len().saturating_sub(n))
        .map(|k| match (phi[k], phi[k + n]) {
            (Some(a), Some(b)) => Some(wrap(b - a) * trial.fps),
            _ => None,
        })
        .collect()
}

/// Polarisation `P(t) = |sum_i (cos phi_i, sin phi_i)| / N`, t = 0 .. T-2, for frames where all
/// N agents have a direction; clamped into `[0, 1]` against rounding.
pub fn polarisations(trial: &Trial, s_min: f64) -> Vec<Option<f64>> {
    let n = trial.n_agents;
    let phi = directions(trial, s_min);
    phi.chunks(n.max(1))
        .map(|frame| {
            let mut sum = (0.0, 0.0);
            for p in frame {
                let p = (*p)?;
                sum = (sum.0 + p.cos(), sum.1 + p.sin());
            }
            Some((sum.0.hypot(sum.1) / n as f64).min(1.0))
        })
        .collect()
}

/// Inter-individual distances `d_ij(t)` for every pair i < j (in the order (0,1), (0,2) ...
/// (1,2) ...), t = 0 .. T-1: `values[t * pairs + pair]`.
pub fn pair_distances(trial: &Trial) -> Vec<f64> {
    let n = trial.n_agents;
    let mut out = Vec::with_capacity(trial.n_frames() * n * n.saturating_sub(1) / 2);
    for t in 0..trial.n_frames() {
        for i in 0..n {
            for j in i + 1..n {
                let (xi, yi) = trial.position(t, i);
                let (xj, yj) = trial.position(t, j);
                out.push((xi - xj).hypot(yi - yj));
            }
        }
    }
    out
}

/// Distances to the nearest wall `w_i(t) = min(x, W - x, y, H - y)`, t = 0 .. T-1.
pub fn wall_distances(trial: &Trial) -> Vec<f64> {
    trial.x.iter().zip(&trial.y).map(|(x, y)| trial.arena.wall_distance(*x, *y)).collect()
}

/// Presence cells in a grid of `gx x gy` equal cells over the arena, t = 0 .. T-1, as the
/// row-major index `iy * gx + ix`; positions on or outside the border go to the edge cells.
pub fn presence_cells(trial: &Trial, gx: usize, gy: usize) -> Vec<usize> {
    // The plain rule of BinSpec::bin_of, with the edges computed once.
    let inner_edges = |cells: usize, side: f64| {
        let edges = super::BinSpec { bins: cells, lo: 0.0, hi: side }.edges();
        edges[1..edges.len() - 1].to_vec()
    };
    let bin = |inner: &[f64], v: f64| inner.iter().take_while(|&&e| v >= e).count();
    let (ex, ey) = (inner_edges(gx, trial.arena.width), inner_edges(gy, trial.arena.height));
    trial.x.iter().zip(&trial.y).map(|(x, y)| bin(&ey, *y) * gx + bin(&ex, *x)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::trial::Arena;

    fn trial(n: usize, frames: &[&[(f64, f64)]]) -> Trial {
        let mut t = Trial::new("test", 10.0, Arena { width: 1.0, height: 1.0 }, n);
        for f in frames {
            let xs: Vec<f64> = f.iter().map(|p| p.0).collect();
            let ys: Vec<f64> = f.iter().map(|p| p.1).collect();
            t.push_frame(&xs, &ys);
        }
        t
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn wrap_maps_into_minus_pi_exclusive_to_pi_inclusive() {
        assert!(close(wrap(3.0 * PI / 2.0), -PI / 2.0));
        assert!(close(wrap(-3.0 * PI / 2.0), PI / 2.0));
        assert_eq!(wrap(-PI), PI);
        assert_eq!(wrap(PI), PI);
        assert_eq!(wrap(0.0), 0.0);
    }

    #[test]
    fn two_agents_on_a_known_path_have_known_speeds_and_directions() {
        // Agent 0 moves 0.01 m right per frame, agent 1 0.02 m up; fps 10.
        let t = trial(
            2,
            &[&[(0.1, 0.1), (0.5, 0.5)], &[(0.11, 0.1), (0.5, 0.52)], &[(0.12, 0.1), (0.5, 0.54)]],
        );
        let s = speeds(&t);
        assert_eq!(s.len(), 4);
        for (got, want) in s.iter().zip([0.1, 0.2, 0.1, 0.2]) {
            assert!(close(*got, want), "{got} vs {want}");
        }
        let phi = directions(&t, 0.001);
        assert!(close(phi[0].unwrap(), 0.0) && close(phi[1].unwrap(), PI / 2.0));
        let omega = angular_speeds(&t, 0.001);
        assert_eq!(omega.len(), 2);
        assert!(omega.iter().all(|w| close(w.unwrap(), 0.0)));
    }

    #[test]
    fn pair_at_a_known_distance() {
        let t = trial(3, &[&[(0.1, 0.1), (0.4, 0.5), (0.1, 0.2)]]);
        let d = pair_distances(&t);
        assert_eq!(d.len(), 3);
        assert!(close(d[0], 0.5) && close(d[1], 0.1) && close(d[2], 0.3f64.hypot(0.3)));
    }

    #[test]
    fn aligned_agents_have_polarisation_one_and_opposite_ones_zero() {
        let aligned = trial(
            3,
            &[&[(0.1, 0.1), (0.5, 0.2), (0.3, 0.9)], &[(0.11, 0.11), (0.51, 0.21), (0.31, 0.91)]],
        );
        assert!(close(polarisations(&aligned, 0.001)[0].unwrap(), 1.0));
        let opposite = trial(2, &[&[(0.5, 0.5), (0.2, 0.2)], &[(0.51, 0.5), (0.19, 0.2)]]);
        assert!(close(polarisations(&opposite, 0.001)[0].unwrap(), 0.0));
    }

    #[test]
    fn stationary_agent_keeps_its_last_direction_and_has_none_before_the_first() {
        // Agent 0: still, then moves up, then still. fps 10, s_min 0.001 m/s = 1e-4 m/frame.
        let t = trial(
            1,
            &[&[(0.5, 0.5)], &[(0.5, 0.5)], &[(0.5, 0.51)], &[(0.5, 0.51)], &[(0.5, 0.51)]],
        );
        let phi = directions(&t, 0.001);
        assert_eq!(phi.len(), 4);
        assert_eq!(phi[0], None);
        assert!(close(phi[1].unwrap(), PI / 2.0));
        assert_eq!(phi[2], phi[1]);
        assert_eq!(phi[3], phi[1]);
        // Polarisation needs all agents' directions; omega needs both frames'.
        assert_eq!(polarisations(&t, 0.001)[0], None);
        assert_eq!(angular_speeds(&t, 0.001), vec![None, Some(0.0), Some(0.0)]);
    }

    #[test]
    fn a_move_below_s_min_does_not_define_a_direction() {
        // 5e-5 m/frame at fps 10 is 5e-4 m/s < s_min = 1e-3.
        let t = trial(1, &[&[(0.5, 0.5)], &[(0.50005, 0.5)]]);
        assert_eq!(directions(&t, 0.001), vec![None]);
        assert_eq!(directions(&t, 0.0001).len(), 1);
        assert!(directions(&t, 0.0001)[0].is_some());
    }

    #[test]
    fn angular_speed_wraps_across_pi() {
        // Heading from just below +pi (left, slightly up) to just above -pi (left, slightly
        // down): a small counter-clockwise turn through pi, not almost a full clockwise turn.
        let t = trial(1, &[&[(0.5, 0.5)], &[(0.4, 0.501)], &[(0.3, 0.5)]]);
        let omega = angular_speeds(&t, 0.001)[0].unwrap();
        let expected = wrap((-0.001f64).atan2(-0.1) - 0.001f64.atan2(-0.1)) * 10.0;
        assert!(close(omega, expected));
        assert!(omega > 0.0 && omega < 0.5, "{omega}");
    }

    #[test]
    fn wall_distances_and_presence_cells() {
        let t = trial(2, &[&[(0.1, 0.3), (1.0, 0.95)]]);
        let w = wall_distances(&t);
        assert!(close(w[0], 0.1) && close(w[1], 0.0));
        // 4 x 2 grid: (0.1, 0.3) -> column 0, row 0; (1.0, 0.95) -> column 3, row 1.
        assert_eq!(presence_cells(&t, 4, 2), vec![0, 7]);
    }
}
