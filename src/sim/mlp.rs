//! The controller of a simulated agent (MODEL.md section 5, "Controller"): a multilayer
//! perceptron `y = tanh(W2 tanh(W1 x + b1) + b2)` read straight from a genome slice.
//!
//! This scalar f64 form documents the genome layout and serves single evaluations; the batched
//! engine (`engine.rs`) reads the same weights through [`Mlp::w1`] and friends.

use crate::error::{DataError, Error, Result};

/// An MLP with `inputs` inputs, `hidden` tanh units and 2 tanh outputs over a genome laid out as
/// `[W1 row-major (K x I), b1 (K), W2 row-major (2 x K), b2 (2)]`.
#[derive(Debug, Clone, Copy)]
pub struct Mlp<'a> {
    genome: &'a [f64],
    inputs: usize,
    hidden: usize,
}

impl<'a> Mlp<'a> {
    /// Number of genome values of an MLP with `inputs` inputs and `hidden` units:
    /// `K * I + K + 2 * K + 2`.
    pub fn genome_len(inputs: usize, hidden: usize) -> usize {
        hidden * inputs + hidden + 2 * hidden + 2
    }

    /// Wraps `genome`, checking its length and that every weight is finite.
    pub fn new(genome: &'a [f64], inputs: usize, hidden: usize) -> Result<Mlp<'a>> {
        let expected = Mlp::genome_len(inputs, hidden);
        if genome.len() != expected {
            return Err(Error::Data(DataError::file(
                "genome",
                format!(
                    "has {} values, expected {expected} for {inputs} inputs and {hidden} hidden \
                     units",
                    genome.len()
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
        Ok(Mlp { genome, inputs, hidden })
    }

    /// Number of inputs I.
    pub fn inputs(&self) -> usize {
        self.inputs
    }

    /// Number of hidden units K.
    pub fn hidden(&self) -> usize {
        self.hidden
    }

    /// Weight from input `i` to hidden unit `k`.
    pub fn w1(&self, k: usize, i: usize) -> f64 {
        self.genome[k * self.inputs + i]
    }

    /// Bias of hidden unit `k`.
    pub fn b1(&self, k: usize) -> f64 {
        self.genome[self.hidden * self.inputs + k]
    }

    /// Weight from hidden unit `k` to output `o` (0 or 1).
    pub fn w2(&self, o: usize, k: usize) -> f64 {
        self.genome[self.hidden * (self.inputs + 1) + o * self.hidden + k]
    }

    /// Bias of output `o` (0 or 1).
    pub fn b2(&self, o: usize) -> f64 {
        self.genome[self.hidden * (self.inputs + 3) + o]
    }

    /// The two outputs for input vector `x` (length I), summing in index order with std's tanh.
    pub fn forward(&self, x: &[f64]) -> [f64; 2] {
        debug_assert_eq!(x.len(), self.inputs);
        let mut y = [self.b2(0), self.b2(1)];
        for k in 0..self.hidden {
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
        assert_eq!(Mlp::genome_len(20, 10), 232);
        let settings = crate::sim::tests::paper_settings();
        assert_eq!(settings.genome_len(), 232);
        assert_eq!(settings.inputs(), 20);
    }

    #[test]
    fn accessors_follow_the_genome_layout() {
        // I = 2, K = 2: W1 = [0 1; 2 3], b1 = [4 5], W2 = [6 7; 8 9], b2 = [10 11].
        let genome: Vec<f64> = (0..12).map(f64::from).collect();
        let mlp = Mlp::new(&genome, 2, 2).unwrap();
        assert_eq!((mlp.w1(0, 1), mlp.w1(1, 0), mlp.w1(1, 1)), (1.0, 2.0, 3.0));
        assert_eq!((mlp.b1(0), mlp.b1(1)), (4.0, 5.0));
        assert_eq!((mlp.w2(0, 0), mlp.w2(0, 1), mlp.w2(1, 0), mlp.w2(1, 1)), (6.0, 7.0, 8.0, 9.0));
        assert_eq!((mlp.b2(0), mlp.b2(1)), (10.0, 11.0));
    }

    #[test]
    fn forward_computes_the_two_layers() {
        // I = 1, K = 1: h = tanh(0.5 x - 0.25), y = tanh([2 h + 0.1, -h]).
        let genome = [0.5, -0.25, 2.0, -1.0, 0.1, 0.0];
        let mlp = Mlp::new(&genome, 1, 1).unwrap();
        let h = (0.5_f64 * 0.8 - 0.25).tanh();
        assert_eq!(mlp.forward(&[0.8]), [(2.0 * h + 0.1).tanh(), (-h).tanh()]);
    }

    #[test]
    fn new_rejects_wrong_length_and_non_finite_weights() {
        let message = Mlp::new(&[0.0; 231], 20, 10).unwrap_err().to_string();
        assert!(message.contains("has 231 values, expected 232"), "{message}");
        let mut genome = [0.0; 6];
        genome[3] = f64::INFINITY;
        let message = Mlp::new(&genome, 1, 1).unwrap_err().to_string();
        assert!(message.contains("value 3"), "{message}");
    }
}
