//! The classifiers' fits: multinomial logistic regression and the
//! one-vs-rest linear SVM (dual coordinate descent).

use nalgebra::{DMatrix, DVector};

use crate::error::{Error, Result};

use super::*;

/// The class of each pair: its action as an index of the discrete actions.
pub(super) fn classes(data: &PolicyData) -> Result<(Vec<usize>, usize)> {
    let labels: Vec<usize> = data
        .actions
        .iter()
        .map(|a| {
            if *a >= 0.0 && a.fract() == 0.0 && *a < 64.0 {
                Ok(*a as usize)
            } else {
                Err(Error::invalid(
                    "labels",
                    format!("a classifier needs class indices 0, 1, …; got {a}"),
                ))
            }
        })
        .collect::<Result<_>>()?;
    let k = labels.iter().copied().max().unwrap_or(0) + 1;
    if k < 2 {
        return Err(Error::invalid(
            "labels",
            "a classifier needs two classes or more",
        ));
    }
    Ok((labels, k))
}

/// Multinomial logistic regression, scikit-learn's objective:
/// `Σᵢ −ln softmax(W[1, xᵢ])_{yᵢ} + ‖W_x‖² / (2C)` (the intercepts not
/// penalised), by Newton's method on the (convex) objective.
pub(super) fn logistic(data: &PolicyData, c: f64) -> Result<Policy> {
    if !(c.is_finite() && c > 0.0) {
        return Err(Error::not_positive("C", c));
    }
    let (labels, k) = classes(data)?;
    let d = data.dim() + 1;
    let p = k * d;
    let phis: Vec<DVector<f64>> = data.states.iter().map(|s| augmented(s)).collect();
    let mut w = DVector::<f64>::zeros(p);
    let softmax = |w: &DVector<f64>, phi: &DVector<f64>| -> Vec<f64> {
        let scores: Vec<f64> = (0..k).map(|c| w.rows(c * d, d).dot(phi)).collect();
        let top = scores.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let e: Vec<f64> = scores.iter().map(|s| (s - top).exp()).collect();
        let total: f64 = e.iter().sum();
        e.into_iter().map(|v| v / total).collect()
    };
    let objective = |w: &DVector<f64>| -> f64 {
        let mut f = 0.0;
        for (phi, &y) in phis.iter().zip(&labels) {
            f -= softmax(w, phi)[y].max(1e-300).ln();
        }
        for cl in 0..k {
            for j in 1..d {
                f += w[cl * d + j].powi(2) / (2.0 * c);
            }
        }
        f
    };
    for iteration in 0..LOGISTIC_ITERATIONS {
        crate::progress::report(iteration as f64 / LOGISTIC_ITERATIONS as f64)?;
        let mut grad = DVector::<f64>::zeros(p);
        let mut hess = DMatrix::<f64>::zeros(p, p);
        for (phi, &y) in phis.iter().zip(&labels) {
            let pr = softmax(&w, phi);
            for a in 0..k {
                let r = pr[a] - if a == y { 1.0 } else { 0.0 };
                for j in 0..d {
                    grad[a * d + j] += r * phi[j];
                }
                for b in 0..k {
                    let h = pr[a] * (if a == b { 1.0 } else { 0.0 } - pr[b]);
                    for i in 0..d {
                        for j in 0..d {
                            hess[(a * d + i, b * d + j)] += h * phi[i] * phi[j];
                        }
                    }
                }
            }
        }
        for cl in 0..k {
            for j in 1..d {
                grad[cl * d + j] += w[cl * d + j] / c;
                hess[(cl * d + j, cl * d + j)] += 1.0 / c;
            }
        }
        // The softmax is invariant to adding one vector to every class's
        // intercept: a small ridge makes the Newton system definite.
        for i in 0..p {
            hess[(i, i)] += 1e-9;
        }
        let Some(step) = hess.clone().cholesky().map(|ch| ch.solve(&grad)) else {
            return Err(Error::numerical(crate::error::NumericalFailure::Singular(
                "logistic regression's Hessian",
            )));
        };
        // Backtracking on the objective (Newton can overshoot far away).
        let f0 = objective(&w);
        let mut t = 1.0;
        let mut next = &w - &step * t;
        while objective(&next) > f0 - 1e-4 * t * grad.dot(&step) && t > 1e-10 {
            t *= 0.5;
            next = &w - &step * t;
        }
        if t <= 1e-10 {
            // No step lowers the objective: at the optimum to rounding.
            break;
        }
        w = next;
        // The gradient is a sum over the pairs: its rounding grows with n.
        if grad.amax() < 1e-10 * (phis.len() as f64).max(1.0) {
            break;
        }
    }
    // Centre the intercepts (the model is unchanged; matches scikit-learn's
    // symmetric parameterisation).
    let mean_intercept = (0..k).map(|cl| w[cl * d]).sum::<f64>() / k as f64;
    for cl in 0..k {
        w[cl * d] -= mean_intercept;
    }
    Ok(Policy::Logistic {
        w: DMatrix::from_fn(k, d, |cl, j| w[cl * d + j]),
    })
}

/// One-vs-rest linear SVMs with the hinge loss, liblinear's objective:
/// `½‖w‖² + C Σᵢ max(0, 1 − yᵢ wᵀ[1, xᵢ])` (the bias is the weight of a
/// constant feature, so it is penalised too), by dual coordinate descent
/// (Hsieh et al. 2008) until the projected gradient's spread is below
/// 1e-9 or no dual variable moves (at most [`SVM_PASSES`] passes, as
/// liblinear: the weights after them are kept, as liblinear keeps them).
pub(super) fn linear_svm(data: &PolicyData, c: f64) -> Result<Policy> {
    if !(c.is_finite() && c > 0.0) {
        return Err(Error::not_positive("C", c));
    }
    let (labels, k) = classes(data)?;
    let d = data.dim() + 1;
    let phis: Vec<DVector<f64>> = data.states.iter().map(|s| augmented(s)).collect();
    let norms: Vec<f64> = phis.iter().map(|p| p.norm_squared()).collect();
    let mut w = DMatrix::<f64>::zeros(k, d);
    for cl in 0..k {
        let y: Vec<f64> = labels
            .iter()
            .map(|&l| if l == cl { 1.0 } else { -1.0 })
            .collect();
        let mut alpha = vec![0.0; phis.len()];
        let mut wc = DVector::<f64>::zeros(d);
        for pass in 0..SVM_PASSES {
            // (Passes end early at convergence: the cap is the scale.)
            crate::progress::report((cl as f64 + pass as f64 / SVM_PASSES as f64) / k as f64)?;
            let mut largest_change: f64 = 0.0;
            let (mut pg_max, mut pg_min) = (f64::NEG_INFINITY, f64::INFINITY);
            for i in 0..phis.len() {
                if norms[i] <= 0.0 {
                    continue;
                }
                let g = y[i] * wc.dot(&phis[i]) - 1.0;
                // The projected gradient: zero where the box holds alpha.
                let pg = if alpha[i] <= 0.0 {
                    g.min(0.0)
                } else if alpha[i] >= c {
                    g.max(0.0)
                } else {
                    g
                };
                pg_max = pg_max.max(pg);
                pg_min = pg_min.min(pg);
                let new = (alpha[i] - g / norms[i]).clamp(0.0, c);
                let delta = new - alpha[i];
                if delta != 0.0 {
                    wc += &phis[i] * (delta * y[i]);
                    alpha[i] = new;
                    largest_change = largest_change.max(delta.abs());
                }
            }
            if largest_change < 1e-12 || pg_max - pg_min < 1e-9 {
                break;
            }
        }
        for j in 0..d {
            w[(cl, j)] = wc[j];
        }
    }
    Ok(Policy::LinearSvm { w })
}
