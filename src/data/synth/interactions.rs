//! The terms both model kinds share (docs/model.md section 9.1): the wall, attraction with
//! repulsion, and alignment turning rates, the mirroring walls, and the uniform initial state.

use std::f64::consts::PI;

use rand::Rng as _;

use crate::data::trial::Arena;
use crate::seed::Rng;

/// What a trial is made of, whatever the model: its agents, frames, arena and frame rate, and the
/// margin between the walls and the initial positions.
#[derive(Debug, Clone, Copy)]
pub(super) struct TrialShape {
    pub agents: usize,
    pub frames: usize,
    pub arena: Arena,
    pub fps: f64,
    /// Initial positions are uniform in `[margin, W - margin] x [margin, H - margin]` (m).
    pub margin: f64,
}

/// The strengths and ranges of the terms of section 9.1, for one group.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Interactions {
    pub gamma_wall: f64,
    pub wall_length: f64,
    pub gamma_att: f64,
    pub d_sat: f64,
    pub r_att: f64,
    pub gamma_rep: f64,
    pub d_rep: f64,
    pub gamma_ali: f64,
    pub r_ali: f64,
    /// Half the field of view of the attraction (radians).
    pub half_field_of_view: f64,
}

/// Positions and headings of all agents, one vector per coordinate.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Poses {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub heading: Vec<f64>,
}

impl Poses {
    /// `n` agents uniform in the arena less `margin` on each side, headings uniform in
    /// (-pi, pi]: x, y and heading drawn for each agent in turn.
    pub fn uniform(n: usize, arena: Arena, margin: f64, rng: &mut Rng) -> Poses {
        let mut poses = Poses {
            x: Vec::with_capacity(n),
            y: Vec::with_capacity(n),
            heading: Vec::with_capacity(n),
        };
        for _ in 0..n {
            poses.x.push(margin + (arena.width - 2.0 * margin) * rng.gen::<f64>());
            poses.y.push(margin + (arena.height - 2.0 * margin) * rng.gen::<f64>());
            // PI - [0, 2 PI) lies in (-PI, PI], the range of wrap.
            poses.heading.push(PI - 2.0 * PI * rng.gen::<f64>());
        }
        poses
    }
}

impl Interactions {
    /// `T_wall = -gamma_w sign(psi_w) exp(-d_w / l_w) cos(psi_w)` for the nearest wall of the
    /// agent at (x, y) with `heading`.
    pub fn wall_turning(&self, arena: Arena, x: f64, y: f64, heading: f64) -> f64 {
        let (distance, direction) = nearest_wall(arena, x, y);
        let psi = wrap(direction - heading);
        // sign(0) = 0: heading straight at the wall, neither side is preferred (f64::signum
        // would say +1 and always turn right).
        let sign = if psi > 0.0 {
            1.0
        } else if psi < 0.0 {
            -1.0
        } else {
            0.0
        };
        -self.gamma_wall * sign * (-distance / self.wall_length).exp() * psi.cos()
    }

    /// `T_att + T_ali` of agent `i`: the mean attraction (or repulsion, closer than d_rep) over
    /// the neighbours within r_att and the field of view, plus the mean alignment over those
    /// within r_ali.
    pub fn social_turning(&self, poses: &Poses, i: usize) -> f64 {
        let (xi, yi, theta) = (poses.x[i], poses.y[i], poses.heading[i]);
        let (mut attraction, mut attracting) = (0.0, 0usize);
        let (mut alignment, mut aligning) = (0.0, 0usize);
        for j in (0..poses.x.len()).filter(|&j| j != i) {
            let (dx, dy) = (poses.x[j] - xi, poses.y[j] - yi);
            let distance = dx.hypot(dy);
            let psi = wrap(dy.atan2(dx) - theta);
            if distance <= self.r_att && psi.abs() <= self.half_field_of_view {
                attracting += 1;
                attraction += if distance < self.d_rep {
                    -self.gamma_rep * psi.sin()
                } else {
                    self.gamma_att * psi.sin() * distance.min(self.d_sat) / self.d_sat
                };
            }
            if distance <= self.r_ali {
                aligning += 1;
                alignment += (poses.heading[j] - theta).sin();
            }
        }
        let mut turning = 0.0;
        if attracting > 0 {
            turning += attraction / attracting as f64;
        }
        if aligning > 0 {
            turning += self.gamma_ali * alignment / aligning as f64;
        }
        turning
    }
}

/// The walls of section 9.1: a step to (x, y) through a wall is mirrored back inside and the
/// heading reflected off that wall; only a step longer than the arena could still be outside
/// after mirroring, and is clamped. Returns the position and heading after the step.
pub(super) fn mirror(arena: Arena, mut x: f64, mut y: f64, mut heading: f64) -> (f64, f64, f64) {
    let (w, h) = (arena.width, arena.height);
    if x < 0.0 || x > w {
        x = if x < 0.0 { -x } else { 2.0 * w - x };
        heading = wrap(PI - heading);
    }
    if y < 0.0 || y > h {
        y = if y < 0.0 { -y } else { 2.0 * h - y };
        heading = wrap(-heading);
    }
    (x.clamp(0.0, w), y.clamp(0.0, h), heading)
}

/// Distance to the nearest wall and that wall's direction (docs/model.md section 5): pi (left),
/// 0 (right), -pi/2 (bottom) or pi/2 (top), the first in that order on a tie.
pub(super) fn nearest_wall(arena: Arena, x: f64, y: f64) -> (f64, f64) {
    let walls = [(x, PI), (arena.width - x, 0.0), (y, -PI / 2.0), (arena.height - y, PI / 2.0)];
    walls
        .into_iter()
        .fold(walls[0], |nearest, wall| if wall.0 < nearest.0 { wall } else { nearest })
}

/// Maps an angle to (-pi, pi].
pub(super) fn wrap(angle: f64) -> f64 {
    let turned = angle.rem_euclid(2.0 * PI);
    if turned > PI {
        turned - 2.0 * PI
    } else {
        turned
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ARENA: Arena = Arena { width: 1.0, height: 1.0 };

    fn interactions() -> Interactions {
        Interactions {
            gamma_wall: 4.0,
            wall_length: 0.1,
            gamma_att: 2.0,
            d_sat: 0.2,
            r_att: 0.3,
            gamma_rep: 4.0,
            d_rep: 0.03,
            gamma_ali: 2.0,
            r_ali: 0.2,
            half_field_of_view: 135f64.to_radians(),
        }
    }

    fn poses(points: &[(f64, f64, f64)]) -> Poses {
        Poses {
            x: points.iter().map(|p| p.0).collect(),
            y: points.iter().map(|p| p.1).collect(),
            heading: points.iter().map(|p| p.2).collect(),
        }
    }

    #[test]
    fn wrap_maps_into_half_open_interval() {
        assert_eq!(wrap(PI), PI);
        assert_eq!(wrap(-PI), PI);
        assert!((wrap(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-15);
        assert!((wrap(-5.0 * PI / 2.0) + PI / 2.0).abs() < 1e-15);
        assert_eq!(wrap(0.25), 0.25);
    }

    #[test]
    fn nearest_wall_prefers_left_right_bottom_top_on_ties() {
        assert_eq!(nearest_wall(ARENA, 0.5, 0.5), (0.5, PI));
        assert_eq!(nearest_wall(ARENA, 0.9, 0.5), (0.09999999999999998, 0.0));
        assert_eq!(nearest_wall(ARENA, 0.5, 0.2), (0.2, -PI / 2.0));
        assert_eq!(nearest_wall(ARENA, 0.5, 0.75), (0.25, PI / 2.0));
    }

    #[test]
    fn fish_heading_towards_a_wall_turns_away_from_it() {
        // At (0.1, 0.5), heading pi - 0.5 (up and to the left): the left wall is at
        // psi_w = +0.5, so T_wall = -4 * exp(-0.1 / 0.1) * cos(0.5) (a right turn).
        let t = interactions().wall_turning(ARENA, 0.1, 0.5, PI - 0.5);
        assert!((t - (-4.0 * (-1.0f64).exp() * 0.5f64.cos())).abs() < 1e-12, "{t}");
        // Heading away (psi_w = pi - 0.5 > pi / 2): turns back towards the wall, to the left.
        let t = interactions().wall_turning(ARENA, 0.1, 0.5, 0.5);
        assert!((t - (-4.0 * (-1.0f64).exp() * (PI - 0.5).cos())).abs() < 1e-12, "{t}");
        assert!(t > 0.0);
        // Straight at the wall: the term is symmetric, no turn.
        assert_eq!(interactions().wall_turning(ARENA, 0.1, 0.5, PI), 0.0);
    }

    #[test]
    fn neighbour_ahead_left_attracts_and_aligns_by_hand() {
        // Focal at (0.5, 0.5) heading 0; neighbour at distance 0.1 at 30 degrees, heading 0.5.
        let angle = PI / 6.0;
        let p = poses(&[(0.5, 0.5, 0.0), (0.5 + 0.1 * angle.cos(), 0.5 + 0.1 * angle.sin(), 0.5)]);
        let expected = 2.0 * angle.sin() * 0.1 / 0.2 + 2.0 * 0.5f64.sin();
        let t = interactions().social_turning(&p, 0);
        assert!((t - expected).abs() < 1e-12, "{t} vs {expected}");
    }

    #[test]
    fn close_neighbour_repels_and_one_behind_is_unseen() {
        // Neighbour 0.02 m away (< d_rep) at 90 degrees left, same heading: repulsion only.
        let p = poses(&[(0.5, 0.5, 0.0), (0.5, 0.52, 0.0)]);
        assert!((interactions().social_turning(&p, 0) - (-4.0)).abs() < 1e-12);
        // Neighbour 0.1 m straight behind (|psi| = 180 > 135 degrees), heading 1: alignment only.
        let p = poses(&[(0.5, 0.5, 0.0), (0.4, 0.5, 1.0)]);
        assert!((interactions().social_turning(&p, 0) - 2.0 * 1.0f64.sin()).abs() < 1e-12);
        // Beyond r_att = 0.3 m: nothing.
        let p = poses(&[(0.2, 0.5, 0.0), (0.6, 0.5, 1.0)]);
        assert_eq!(interactions().social_turning(&p, 0), 0.0);
    }

    #[test]
    fn mirror_reflects_position_and_heading_off_each_wall() {
        assert_eq!(mirror(ARENA, 0.5, 0.5, 0.3), (0.5, 0.5, 0.3));
        let (x, y, h) = mirror(ARENA, 1.01, 0.5, 0.0);
        assert!((x - 0.99).abs() < 1e-12 && y == 0.5 && h == PI);
        let (x, y, h) = mirror(ARENA, 0.5, -0.02, -PI / 2.0);
        assert!(x == 0.5 && (y - 0.02).abs() < 1e-12 && (h - PI / 2.0).abs() < 1e-15);
        // A step longer than the arena is clamped after mirroring.
        let (x, _, _) = mirror(ARENA, 3.5, 0.5, 0.0);
        assert_eq!(x, 0.0);
    }
}
