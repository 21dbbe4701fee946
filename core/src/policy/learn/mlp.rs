//! The multilayer perceptron (tanh, Adam) the MLP ensemble trains.

use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

/// A small MLP: tanh hidden layers, a linear output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mlp {
    pub weights: Vec<DMatrix<f64>>,
    pub biases: Vec<DVector<f64>>,
}

impl Mlp {
    /// Its weights and biases, counted.
    pub fn weight_count(&self) -> usize {
        self.weights.iter().map(DMatrix::len).sum::<usize>()
            + self.biases.iter().map(DVector::len).sum::<usize>()
    }

    /// Glorot-uniform weights, zero biases, for `layers` widths.
    pub fn new(layers: &[usize], seed: u64) -> Self {
        let mut rng = Pcg64::seed_from_u64(seed);
        let mut weights = Vec::new();
        let mut biases = Vec::new();
        for w in layers.windows(2) {
            let limit = (6.0 / (w[0] + w[1]) as f64).sqrt();
            weights.push(DMatrix::from_fn(w[1], w[0], |_, _| {
                rng.random_range(-limit..limit)
            }));
            biases.push(DVector::zeros(w[1]));
        }
        Self { weights, biases }
    }

    /// The output and every layer's activation (for back-propagation).
    fn forward(&self, x: &DVector<f64>) -> Vec<DVector<f64>> {
        let mut a = vec![x.clone()];
        let last = self.weights.len() - 1;
        for (l, (w, b)) in self.weights.iter().zip(&self.biases).enumerate() {
            let z = w * a.last().unwrap_or(x) + b;
            a.push(if l == last { z } else { z.map(f64::tanh) });
        }
        a
    }

    pub fn output(&self, x: &[f64]) -> f64 {
        let a = self.forward(&DVector::from_column_slice(x));
        a.last().map_or(0.0, |v| v[0])
    }

    /// The mean squared error `½ mean (f(x) − y)²` and its gradient
    /// (weights then biases, layer by layer).
    pub fn loss_and_gradient(
        &self,
        x: &[Vec<f64>],
        y: &[f64],
    ) -> (f64, Vec<DMatrix<f64>>, Vec<DVector<f64>>) {
        let mut gw: Vec<DMatrix<f64>> = self
            .weights
            .iter()
            .map(|w| DMatrix::zeros(w.nrows(), w.ncols()))
            .collect();
        let mut gb: Vec<DVector<f64>> = self
            .biases
            .iter()
            .map(|b| DVector::zeros(b.len()))
            .collect();
        let n = x.len().max(1) as f64;
        let mut loss = 0.0;
        let last = self.weights.len() - 1;
        for (xi, yi) in x.iter().zip(y) {
            let a = self.forward(&DVector::from_column_slice(xi));
            let out = a[last + 1][0];
            let e = out - yi;
            loss += 0.5 * e * e / n;
            let mut delta = DVector::from_element(1, e / n);
            for l in (0..=last).rev() {
                gw[l] += &delta * a[l].transpose();
                gb[l] += &delta;
                if l > 0 {
                    let back = self.weights[l].transpose() * &delta;
                    delta = back.component_mul(&a[l].map(|v| 1.0 - v * v));
                }
            }
        }
        (loss, gw, gb)
    }

    /// The loss and gradient of [`Self::loss_and_gradient`], computed on
    /// the whole batch at once with matrix products (what training uses).
    pub fn batch_loss_and_gradient(
        &self,
        x: &DMatrix<f64>,
        y: &DVector<f64>,
    ) -> (f64, Vec<DMatrix<f64>>, Vec<DVector<f64>>) {
        let n = x.nrows().max(1) as f64;
        let last = self.weights.len() - 1;
        // Activations, one row per sample.
        let mut a = vec![x.clone()];
        for (l, (w, b)) in self.weights.iter().zip(&self.biases).enumerate() {
            let mut z = a[l].clone() * w.transpose();
            for mut row in z.row_iter_mut() {
                row += b.transpose();
            }
            a.push(if l == last { z } else { z.map(f64::tanh) });
        }
        let out = a[last + 1].column(0).into_owned();
        let e = out - y;
        let loss = 0.5 * e.norm_squared() / n;
        let mut gw = Vec::with_capacity(self.weights.len());
        let mut gb = Vec::with_capacity(self.weights.len());
        let mut delta = DMatrix::from_column_slice(e.len(), 1, (e / n).as_slice());
        for l in (0..=last).rev() {
            gw.push(delta.transpose() * &a[l]);
            gb.push(DVector::from_iterator(
                delta.ncols(),
                delta.column_iter().map(|c| c.sum()),
            ));
            if l > 0 {
                let back = &delta * &self.weights[l];
                delta = back.component_mul(&a[l].map(|v| 1.0 - v * v));
            }
        }
        gw.reverse();
        gb.reverse();
        (loss, gw, gb)
    }

    /// Mini-batch Adam (β₁ 0.9, β₂ 0.999): each epoch visits the pairs in
    /// a fresh seeded order, `batch` at a time (one step per batch; a
    /// batch ≥ the data is full-batch Adam, one step per epoch).
    pub fn train(
        &mut self,
        x: &[Vec<f64>],
        y: &[f64],
        epochs: usize,
        rate: f64,
        batch: usize,
        seed: u64,
    ) {
        let (b1, b2, eps) = (0.9, 0.999, 1e-8);
        let n = x.len();
        let d = x.first().map_or(0, Vec::len);
        let batch = batch.clamp(1, n.max(1));
        let mut rng = Pcg64::seed_from_u64(seed ^ 0x5eed_ba7c);
        let mut order: Vec<usize> = (0..n).collect();
        let mut mw: Vec<DMatrix<f64>> = self.weights.iter().map(|w| w * 0.0).collect();
        let mut vw = mw.clone();
        let mut mb: Vec<DVector<f64>> = self.biases.iter().map(|b| b * 0.0).collect();
        let mut vb = mb.clone();
        let mut t = 0usize;
        let full = (batch >= n).then(|| {
            (
                DMatrix::from_fn(n, d, |i, j| x[i][j]),
                DVector::from_column_slice(y),
            )
        });
        for epoch in 0..epochs {
            if crate::progress::report(epoch as f64 / epochs as f64).is_err() {
                return;
            }
            if full.is_none() {
                // Fisher–Yates with the seeded generator.
                for i in (1..n).rev() {
                    order.swap(i, rng.random_range(0..=i));
                }
            }
            for chunk in order.chunks(batch) {
                let owned;
                let (xm, ym) = match &full {
                    Some((xm, ym)) => (xm, ym),
                    None => {
                        owned = (
                            DMatrix::from_fn(chunk.len(), d, |i, j| x[chunk[i]][j]),
                            DVector::from_iterator(chunk.len(), chunk.iter().map(|&i| y[i])),
                        );
                        (&owned.0, &owned.1)
                    }
                };
                let (_, gw, gb) = self.batch_loss_and_gradient(xm, ym);
                t += 1;
                let (c1, c2) = (1.0 - b1_pow(b1, t), 1.0 - b1_pow(b2, t));
                for l in 0..self.weights.len() {
                    mw[l] = &mw[l] * b1 + &gw[l] * (1.0 - b1);
                    vw[l] = &vw[l] * b2 + gw[l].map(|g| g * g) * (1.0 - b2);
                    mb[l] = &mb[l] * b1 + &gb[l] * (1.0 - b1);
                    vb[l] = &vb[l] * b2 + gb[l].map(|g| g * g) * (1.0 - b2);
                    let step_w =
                        mw[l].zip_map(&vw[l], |m, v| rate * (m / c1) / ((v / c2).sqrt() + eps));
                    let step_b =
                        mb[l].zip_map(&vb[l], |m, v| rate * (m / c1) / ((v / c2).sqrt() + eps));
                    self.weights[l] -= step_w;
                    self.biases[l] -= step_b;
                }
            }
        }
    }
}

pub(super) fn full_batch() -> usize {
    usize::MAX
}

pub(super) fn b1_pow(b: f64, t: usize) -> f64 {
    b.powi(t.min(i32::MAX as usize) as i32)
}
