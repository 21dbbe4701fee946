//! What a fitted policy says at a state: the action (or class) and its
//! confidence, per learner.

use nalgebra::{DMatrix, DVector};

use super::*;

impl Policy {
    /// An upper estimate of one prediction's work, in the units of
    /// [`Learner::fit_work`] (≈ ns natively): what a lap of predictions
    /// costs is bounded by [`MAX_LAP_WORK`]. GPR's predictive variance is a
    /// triangular solve over its stored points (n²/2 multiply-adds), LWR
    /// weighs every pair, the others are a few small products. Calibrated
    /// natively (1–2 ns a unit on this 2-core machine, loaded).
    pub fn predict_work(&self) -> f64 {
        match self {
            Self::Linear { w, .. } => 4.0 * (w.len() * w.len()) as f64,
            // Per pair: its distance, an exp (~20) and the weighted Gram
            // update ((d + 1)² multiply-adds), ~2 ns each.
            Self::Lwr { states, .. } => {
                let d1 = states.first().map_or(1, |s| s.len() + 1) as f64;
                2.0 * states.len() as f64 * (d1 * d1 + 20.0) + 200.0
            }
            Self::Gmr { gmm, .. } => 20.0 * (gmm.k() * gmm.dim() * gmm.dim()) as f64,
            Self::Gpr { states, .. } => {
                let n = states.len() as f64;
                let d = states.first().map_or(1, Vec::len) as f64;
                0.5 * n * n + 10.0 * n * d
            }
            Self::Mlp { nets, .. } => {
                // A forward pass of each net, allocating its layers.
                let weights: usize = nets.iter().map(Mlp::weight_count).sum();
                10.0 * weights as f64
            }
            Self::Logistic { w } | Self::LinearSvm { w } => 10.0 * w.len() as f64,
        }
    }

    /// The state dimension the policy reads.
    pub fn input_dim(&self) -> usize {
        match self {
            Self::Linear { w, .. } => w.len().saturating_sub(1),
            Self::Lwr { scaler, .. } | Self::Gpr { scaler, .. } | Self::Mlp { scaler, .. } => {
                scaler.mean.len()
            }
            Self::Gmr { gmm, .. } => gmm.dim().saturating_sub(1),
            Self::Logistic { w } | Self::LinearSvm { w } => w.ncols().saturating_sub(1),
        }
    }

    /// Checks a loaded policy's shapes and numbers and rebuilds what is not
    /// saved (the GMR conditional, the GPR Cholesky factor).
    /// The action and the confidence at state `x` (the class for the
    /// classifiers, whose `action` is the class index as a number).
    pub fn predict(&self, x: &[f64]) -> Prediction {
        match self {
            Self::Linear {
                w,
                inverse_gram,
                noise_variance,
            } => {
                let phi = augmented(x);
                let leverage = phi.dot(&(inverse_gram * &phi)).max(0.0);
                let var = noise_variance * (1.0 + leverage);
                let std = var.sqrt();
                Prediction {
                    action: w.dot(&phi),
                    std: Some(std),
                    confidence: (noise_variance.sqrt() / std).clamp(0.0, 1.0),
                    class: None,
                }
            }
            Self::Lwr {
                scaler,
                states,
                actions,
                bandwidth,
            } => {
                let (solved, mass) = lwr_solve(states, &[actions], &scaler.apply(x), *bandwidth);
                let action = solved[0];
                Prediction {
                    action,
                    std: None,
                    confidence: mass / (mass + 1.0),
                    class: None,
                }
            }
            Self::Gmr {
                gmr, reference_std, ..
            } => match gmr.predict(x) {
                Ok(p) => {
                    let std = p.covariance[0].max(0.0).sqrt();
                    Prediction {
                        action: p.mean[0],
                        std: Some(std),
                        confidence: (reference_std / std.max(1e-300)).clamp(0.0, 1.0),
                        class: None,
                    }
                }
                Err(_) => Prediction {
                    action: 0.0,
                    std: None,
                    confidence: 0.0,
                    class: None,
                },
            },
            Self::Gpr {
                scaler,
                states,
                alpha,
                cholesky,
                length_scale,
                signal,
                mean,
                ..
            } => {
                let q = scaler.apply(x);
                let kx = DVector::from_iterator(
                    states.len(),
                    states.iter().map(|s| signal * rbf(s, &q, *length_scale)),
                );
                let action = mean + kx.dot(alpha);
                let v = cholesky
                    .solve_lower_triangular(&kx)
                    .map_or(0.0, |v| v.norm_squared());
                let var = (signal - v).max(0.0);
                Prediction {
                    action,
                    std: Some(var.sqrt()),
                    confidence: (1.0 - var / signal).clamp(0.0, 1.0),
                    class: None,
                }
            }
            Self::Mlp {
                scaler,
                nets,
                target_mean,
                target_sd,
            } => {
                let q = scaler.apply(x);
                let outs: Vec<f64> = nets.iter().map(|n| n.output(&q)).collect();
                let m = outs.iter().sum::<f64>() / outs.len() as f64;
                let spread =
                    (outs.iter().map(|o| (o - m).powi(2)).sum::<f64>() / outs.len() as f64).sqrt();
                Prediction {
                    action: target_mean + target_sd * m,
                    std: Some(target_sd * spread),
                    confidence: (-spread).exp(),
                    class: None,
                }
            }
            Self::Logistic { w } => {
                let phi = augmented(x);
                let scores = w * &phi;
                let top = scores.max();
                let e = scores.map(|s| (s - top).exp());
                let p = &e / e.sum();
                let class = p.argmax().0;
                let k = p.len() as f64;
                let entropy: f64 = -p
                    .iter()
                    .filter(|v| **v > 0.0)
                    .map(|v| v * v.ln())
                    .sum::<f64>();
                Prediction {
                    action: class as f64,
                    std: None,
                    confidence: (1.0 - entropy / k.ln()).clamp(0.0, 1.0),
                    class: Some(class),
                }
            }
            Self::LinearSvm { w } => {
                let scores = w * augmented(x);
                let class = scores.argmax().0;
                let mut sorted: Vec<f64> = scores.iter().copied().collect();
                sorted.sort_by(|a, b| b.total_cmp(a));
                let margin = sorted[0] - sorted.get(1).copied().unwrap_or(f64::NEG_INFINITY);
                Prediction {
                    action: class as f64,
                    std: None,
                    confidence: 1.0 - (-margin.max(0.0)).exp(),
                    class: Some(class),
                }
            }
        }
    }

    /// The class probabilities (logistic) or scores (SVM) at `x`.
    pub fn scores(&self, x: &[f64]) -> Option<Vec<f64>> {
        match self {
            Self::Logistic { w } => {
                let s = w * augmented(x);
                let top = s.max();
                let e = s.map(|v| (v - top).exp());
                Some((&e / e.sum()).iter().copied().collect())
            }
            Self::LinearSvm { w } => Some((w * augmented(x)).iter().copied().collect()),
            _ => None,
        }
    }

    /// The weight matrix of a linear classifier (rows: classes; column 0
    /// the intercept).
    pub fn classifier_weights(&self) -> Option<&DMatrix<f64>> {
        match self {
            Self::Logistic { w } | Self::LinearSvm { w } => Some(w),
            _ => None,
        }
    }
}
