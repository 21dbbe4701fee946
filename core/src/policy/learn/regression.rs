//! The regressors' fits: (weighted) least squares, LWR, GPR.

use nalgebra::{DMatrix, DVector};

use crate::error::{Error, Result};

use super::*;

/// Locally weighted regression at the scaled query `q`: a line fitted to
/// every pair weighted by `exp(−½‖s − q‖²/h²)`, for several outputs on
/// the same states at once (the weights and the Gram matrix are shared;
/// the forward model regresses each observation dimension this way).
/// Returns the lines' values at `q` and the weights' total.
pub(crate) fn lwr_solve(
    states: &[Vec<f64>],
    outputs: &[&[f64]],
    q: &[f64],
    bandwidth: f64,
) -> (Vec<f64>, f64) {
    let d = q.len() + 1;
    let m = outputs.len();
    // Flat accumulators, no allocation per pair: the kernel sum runs over
    // every stored pair at every query.
    let mut gram = vec![0.0; d * d];
    let mut rhs = vec![0.0; d * m];
    let mut phi = vec![0.0; d];
    phi[0] = 1.0;
    let mut mass = 0.0;
    // w < 1e-12 ⇔ ½‖s − q‖²/h² > ln 1e12: skip the exp.
    let cutoff = 2.0 * bandwidth * bandwidth * 1e12f64.ln();
    for (i, s) in states.iter().enumerate() {
        let mut d2 = 0.0;
        for (j, (sv, qv)) in s.iter().zip(q).enumerate() {
            let local = sv - qv;
            phi[j + 1] = local;
            d2 += local * local;
        }
        if d2 > cutoff {
            continue;
        }
        let w = (-0.5 * d2 / (bandwidth * bandwidth)).exp();
        mass += w;
        for r in 0..d {
            let wr = w * phi[r];
            for (o, output) in outputs.iter().enumerate() {
                rhs[o * d + r] += wr * output[i];
            }
            for c in r..d {
                gram[r * d + c] += wr * phi[c];
            }
        }
    }
    let mut gram = DMatrix::from_fn(d, d, |r, c| gram[r.min(c) * d + r.max(c)]);
    // Ridge on the slopes: far from data the local line falls back to the
    // weighted mean.
    for i in 1..d {
        gram[(i, i)] += 1e-3;
    }
    gram[(0, 0)] += 1e-9;
    let values = match gram.cholesky() {
        Some(ch) => (0..m)
            .map(|o| ch.solve(&DVector::from_column_slice(&rhs[o * d..(o + 1) * d]))[0])
            .collect(),
        None => vec![0.0; m],
    };
    (values, mass)
}

pub(super) fn linear(data: &PolicyData, weights: &[f64]) -> Result<Policy> {
    let d = data.dim() + 1;
    let mut gram = DMatrix::<f64>::zeros(d, d);
    let mut rhs = DVector::<f64>::zeros(d);
    for ((s, a), w) in data.states.iter().zip(&data.actions).zip(weights) {
        let phi = augmented(s);
        gram += &phi * phi.transpose() * *w;
        rhs += &phi * (*a * w);
    }
    // A tiny ridge keeps a rank-deficient data set solvable.
    let scale = gram.diagonal().max().max(1e-300);
    for i in 0..d {
        gram[(i, i)] += 1e-10 * scale;
    }
    let inverse_gram = gram.clone().try_inverse().ok_or_else(|| {
        Error::numerical(crate::error::NumericalFailure::Singular(
            "the normal equations",
        ))
    })?;
    let w = &inverse_gram * rhs;
    let total: f64 = weights.iter().sum::<f64>().max(1e-300);
    let noise_variance = data
        .states
        .iter()
        .zip(&data.actions)
        .zip(weights)
        .map(|((s, a), wt)| wt * (a - w.dot(&augmented(s))).powi(2))
        .sum::<f64>()
        / total;
    Ok(Policy::Linear {
        w,
        inverse_gram,
        noise_variance: noise_variance.max(1e-12),
    })
}

pub(super) fn rbf(a: &[f64], b: &[f64], length: f64) -> f64 {
    let d2: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    (-0.5 * d2 / (length * length)).exp()
}

pub(super) fn gpr(
    data: &PolicyData,
    length_scale: f64,
    noise: f64,
    max_points: usize,
) -> Result<Policy> {
    if !(length_scale.is_finite() && length_scale > 0.0 && noise.is_finite() && noise > 0.0) {
        return Err(Error::invalid("gpr", "length scale and noise must be > 0"));
    }
    if !(1..=5000).contains(&max_points) {
        return Err(Error::out_of_range("max_points", max_points, 1, 5000));
    }
    let scaler = Scaler::fit(&data.states);
    let n = data.len();
    let step = n.div_ceil(max_points).max(1);
    let picked: Vec<usize> = (0..n).step_by(step).collect();
    let states: Vec<Vec<f64>> = picked
        .iter()
        .map(|&i| scaler.apply(&data.states[i]))
        .collect();
    let y: Vec<f64> = picked.iter().map(|&i| data.actions[i]).collect();
    let m = y.len();
    let mean = y.iter().sum::<f64>() / m as f64;
    let signal = (y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / m as f64).max(1e-12);
    let chol = gpr_kernel_cholesky(&states, length_scale, noise, signal)?;
    let alpha = chol.solve(&DVector::from_iterator(m, y.iter().map(|v| v - mean)));
    Ok(Policy::Gpr {
        scaler,
        states,
        alpha,
        cholesky: chol.l(),
        length_scale,
        noise,
        signal,
        mean,
    })
}

/// The Cholesky factorisation of `σ²(K + noise·I)`, `K` the RBF kernel.
pub(super) fn gpr_kernel_cholesky(
    states: &[Vec<f64>],
    length_scale: f64,
    noise: f64,
    signal: f64,
) -> Result<nalgebra::Cholesky<f64, nalgebra::Dyn>> {
    let m = states.len();
    let k = DMatrix::from_fn(m, m, |i, j| {
        signal * rbf(&states[i], &states[j], length_scale)
            + if i == j { noise * signal } else { 0.0 }
    });
    k.cholesky().ok_or_else(|| {
        Error::numerical(crate::error::NumericalFailure::Singular(
            "the GPR kernel matrix",
        ))
    })
}

pub(super) fn empty_matrix() -> DMatrix<f64> {
    DMatrix::zeros(0, 0)
}
