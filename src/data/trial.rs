//! The one trajectory type of shoal (docs/model.md section 1).

use serde::{Deserialize, Serialize};

/// A rectangular arena `[0, width] x [0, height]` in metres, origin at the lower-left corner.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Arena {
    /// Width W in metres.
    pub width: f64,
    /// Height H in metres.
    pub height: f64,
}

impl Arena {
    /// The arena diagonal `sqrt(W^2 + H^2)`.
    pub fn diagonal(&self) -> f64 {
        self.width.hypot(self.height)
    }

    /// Half the smaller side, `min(W, H) / 2`: the largest possible distance to a wall.
    pub fn half_min_side(&self) -> f64 {
        self.width.min(self.height) / 2.0
    }

    /// Distance from `(x, y)` to the nearest wall, `min(x, W - x, y, H - y)`.
    pub fn wall_distance(&self, x: f64, y: f64) -> f64 {
        x.min(self.width - x).min(y).min(self.height - y)
    }

    /// Whether `(x, y)` lies inside the closed arena.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        (0.0..=self.width).contains(&x) && (0.0..=self.height).contains(&y)
    }
}

/// T frames of N agents: positions in metres, frame-major (`x[t * n_agents + i]`).
///
/// A *raw* trial (straight from a reader) may hold NaN for missing detections; a *clean* trial
/// (after the clean stage, or from the simulator) is complete. The metric code refuses NaN.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trial {
    /// A name for messages and artefact files (e.g. `trial-03`).
    pub name: String,
    /// Frames per second.
    pub fps: f64,
    /// The arena the positions live in.
    pub arena: Arena,
    /// Number of agents N.
    pub n_agents: usize,
    /// x coordinates, `n_frames * n_agents` values, frame-major.
    pub x: Vec<f64>,
    /// y coordinates, same layout as `x`.
    pub y: Vec<f64>,
}

impl Trial {
    /// An empty trial of `n_agents` agents, to be filled frame by frame with [`Trial::push_frame`].
    pub fn new(name: impl Into<String>, fps: f64, arena: Arena, n_agents: usize) -> Self {
        Trial { name: name.into(), fps, arena, n_agents, x: Vec::new(), y: Vec::new() }
    }

    /// Number of frames T.
    pub fn n_frames(&self) -> usize {
        self.x.len().checked_div(self.n_agents).unwrap_or(0)
    }

    /// Appends one frame; `xs` and `ys` hold one value per agent.
    pub fn push_frame(&mut self, xs: &[f64], ys: &[f64]) {
        debug_assert_eq!(xs.len(), self.n_agents);
        debug_assert_eq!(ys.len(), self.n_agents);
        self.x.extend_from_slice(xs);
        self.y.extend_from_slice(ys);
    }

    /// Positions of every agent at frame `t`: `(xs, ys)`.
    pub fn frame(&self, t: usize) -> (&[f64], &[f64]) {
        let n = self.n_agents;
        (&self.x[t * n..(t + 1) * n], &self.y[t * n..(t + 1) * n])
    }

    /// Position of agent `i` at frame `t`.
    pub fn position(&self, t: usize, i: usize) -> (f64, f64) {
        let k = t * self.n_agents + i;
        (self.x[k], self.y[k])
    }

    /// Whether any position is NaN or infinite.
    pub fn has_gaps(&self) -> bool {
        self.x.iter().chain(&self.y).any(|v| !v.is_finite())
    }

    /// Frames `start..end` as a new trial named `name`.
    pub fn slice_frames(&self, name: impl Into<String>, start: usize, end: usize) -> Trial {
        let n = self.n_agents;
        Trial {
            name: name.into(),
            fps: self.fps,
            arena: self.arena,
            n_agents: n,
            x: self.x[start * n..end * n].to_vec(),
            y: self.y[start * n..end * n].to_vec(),
        }
    }
}
