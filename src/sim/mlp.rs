//! The controller of a simulated agent (docs/model.md section 5, "Controller"): a multilayer
//! perceptron `y = tanh(W2 tanh(W1 x + b1) + b2)` read straight from a genome slice.
//!
//! [`MlpLayout`] is the genome layout; this scalar f64 form serves single evaluations, and the
//! batched engine (`engine.rs`) reads the same weights through [`Mlp::w1`] and friends.

use crate::error::{DataError, Error, Result};

/// Where each weight of an MLP with `inputs` inputs (I), `hidden` tanh units (K) and
/// [`MlpLayout::OUTPUTS`] tanh outputs lies in its genome:
/// `[W1 row-major (K x I), b1 (K), W2 row-major (2 x K), b2 (2)]`, `K * I + K + 2 * K + 2`
/// numbers. The one definition of the layout: the engine, the exporters and the genome lengths
/// of the calibration and its checkpoints all take their offsets and sizes from it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MlpLayout {
    inputs: usize,
    hidden: usize,
}

impl MlpLayout {
    /// Number of outputs: the changes of linear and of angular speed.
    pub const OUTPUTS: usize = 2;

    /// The layout of an MLP with `inputs` inputs and `hidden` hidden units.
    pub const fn new(inputs: usize, hidden: usize) -> MlpLayout {
        MlpLayout { inputs, hidden }
    }

    /// Number of inputs I.
    pub const fn inputs(&self) -> usize {
        self.inputs
    }

    /// Number of hidden units K.
    pub const fn hidden(&self) -> usize {
        self.hidden
    }

    /// Offset of W1 (K x I, row-major: row k holds hidden unit k's input weights).
    pub const fn w1_offset(&self) -> usize {
        0
    }

    /// Offset of b1 (K).
    pub const fn b1_offset(&self) -> usize {
        self.w1_offset() + self.hidden * self.inputs
    }

    /// Offset of W2 (2 x K, row-major: row o holds output o's weights).
    pub const fn w2_offset(&self) -> usize {
        self.b1_offset() + self.hidden
    }

    /// Offset of b2 (2).
    pub const fn b2_offset(&self) -> usize {
        self.w2_offset() + MlpLayout::OUTPUTS * self.hidden
    }

    /// Number of genome values, `K * I + K + 2 * K + 2`.
    pub const fn genome_len(&self) -> usize {
        self.b2_offset() + MlpLayout::OUTPUTS
    }

    /// Index of the weight from input `i` to hidden unit `k`.
    pub const fn w1(&self, k: usize, i: usize) -> usize {
        self.w1_offset() + k * self.inputs + i
    }

    /// Index of the bias of hidden unit `k`.
    pub const fn b1(&self, k: usize) -> usize {
        self.b1_offset() + k
    }

    /// Index of the weight from hidden unit `k` to output `o`.
    pub const fn w2(&self, o: usize, k: usize) -> usize {
        self.w2_offset() + o * self.hidden + k
    }

    /// Index of the bias of output `o`.
    pub const fn b2(&self, o: usize) -> usize {
        self.b2_offset() + o
    }
}

/// An MLP with `inputs` inputs, `hidden` tanh units and 2 tanh outputs read from a genome laid
/// out as [`MlpLayout`] says.
#[derive(Debug, Clone, Copy)]
pub struct Mlp<'a> {
    genome: &'a [f64],
    layout: MlpLayout,
}

impl<'a> Mlp<'a> {
    /// Wraps `genome`, checking its length against `layout` and that every weight is finite.
    pub fn new(genome: &'a [f64], layout: MlpLayout) -> Result<Mlp<'a>> {
        let expected = layout.genome_len();
        if genome.len() != expected {
            return Err(Error::Data(DataError::file(
                "genome",
                format!(
                    "has {} values, expected {expected} for {} inputs and {} hidden units",
                    genome.len(),
                    layout.inputs(),
                    layout.hidden()
                ),
            )));
        }
        if let Some(k) = genome.iter().position(|w| !w.is_finite()) {
            return Err(Error::Data(DataError::at(
                "genome",
                format!("value {k}"),
                format!("{} is not a finite number", genome[k]),
            )));
        }
        Ok(Mlp { genome, layout })
    }

    /// The genome's layout.
    pub fn layout(&self) -> MlpLayout {
        self.layout
    }

    /// Number of inputs I.
    pub fn inputs(&self) -> usize {
        self.layout.inputs()
    }

    /// Number of hidden units K.
    pub fn hidden(&self) -> usize {
        self.layout.hidden()
    }

    /// Weight from input `i` to hidden unit `k`.
    pub fn w1(&self, k: usize, i: usize) -> f64 {
        self.genome[self.layout.w1(k, i)]
    }

    /// Bias of hidden unit `k`.
    pub fn b1(&self, k: usize) -> f64 {
        self.genome[self.layout.b1(k)]
    }

    /// Weight from hidden unit `k` to output `o` (0 or 1).
    pub fn w2(&self, o: usize, k: usize) -> f64 {
        self.genome[self.layout.w2(o, k)]
    }

    /// Bias of output `o` (0 or 1).
    pub fn b2(&self, o: usize) -> f64 {
        self.genome[self.layout.b2(o)]
    }

    /// The two outputs for input vector `x` (length I), summing in index order with std's tanh.
    pub fn forward(&self, x: &[f64]) -> [f64; 2] {
        debug_assert_eq!(x.len(), self.inputs());
        let mut y = [self.b2(0), self.b2(1)];
        for k in 0..self.hidden() {
            let mut sum = self.b1(k);
            for (i, xi) in x.iter().enumerate() {
                sum += self.w1(k, i) * xi;
            }
            let h = sum.tanh();
            y[0] += self.w2(0, k) * h;
            y[1] += self.w2(1, k) * h;
        }
        [y[0].tanh(), y[1].tanh()]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn genome_length_is_232_for_the_paper_network() {
        assert_eq!(MlpLayout::new(20, 10).genome_len(), 232);
        let settings = crate::sim::tests::paper_settings();
        assert_eq!(settings.genome_len(), 232);
        assert_eq!(settings.inputs(), 20);
    }

    #[test]
    fn accessors_follow_the_genome_layout() {
        // I = 2, K = 2: W1 = [0 1; 2 3], b1 = [4 5], W2 = [6 7; 8 9], b2 = [10 11].
        let genome: Vec<f64> = (0..12).map(f64::from).collect();
        let mlp = Mlp::new(&genome, MlpLayout::new(2, 2)).unwrap();
        assert_eq!((mlp.w1(0, 1), mlp.w1(1, 0), mlp.w1(1, 1)), (1.0, 2.0, 3.0));
        assert_eq!((mlp.b1(0), mlp.b1(1)), (4.0, 5.0));
        assert_eq!((mlp.w2(0, 0), mlp.w2(0, 1), mlp.w2(1, 0), mlp.w2(1, 1)), (6.0, 7.0, 8.0, 9.0));
        assert_eq!((mlp.b2(0), mlp.b2(1)), (10.0, 11.0));
    }

    #[test]
    fn forward_computes_the_two_layers() {
        // I = 1, K = 1: h = tanh(0.5 x - 0.25), y = tanh([2 h + 0.1, -h]).
        let genome = [0.5, -0.25, 2.0, -1.0, 0.1, 0.0];
        let mlp = Mlp::new(&genome, MlpLayout::new(1, 1)).unwrap();
        let h = (0.5_f64 * 0.8 - 0.25).tanh();
        assert_eq!(mlp.forward(&[0.8]), [(2.0 * h + 0.1).tanh(), (-h).tanh()]);
    }

    #[test]
    fn new_rejects_wrong_length_and_non_finite_weights() {
        let message = Mlp::new(&[0.0; 231], MlpLayout::new(20, 10)).unwrap_err().to_string();
        assert!(message.contains("has 231 values, expected 232"), "{message}");
        let mut genome = [0.0; 6];
        genome[3] = f64::INFINITY;
        let message = Mlp::new(&genome, MlpLayout::new(1, 1)).unwrap_err().to_string();
        assert!(message.contains("value 3"), "{message}");
    }
}
