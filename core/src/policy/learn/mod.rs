//! Policies `u = π(x)` learned from state–action pairs with the lecture's
//! losses and regressors, each reporting a confidence for
//! confidence-based autonomy (higher = surer, in `[0, 1]`):
//!
//! | learner | loss | confidence |
//! |---|---|---|
//! | least squares | quadratic (ridge 1e-6) | `σ_noise / σ_pred` of the Bayesian linear model |
//! | weighted least squares | weighted quadratic | as least squares |
//! | l1 | absolute (IRLS, 50 iterations) | as least squares |
//! | LWR | locally weighted quadratic (Gaussian kernel) | `n/(n + 1)`, `n = Σ wᵢ` the kernel mass (effective sample count) |
//! | GMR | GMM likelihood on `(x, u)`, conditioned on `x` | `σ_ref / σ_pred`, `σ_ref` the median predictive σ on the training states |
//! | GPR | Gaussian likelihood, RBF kernel | `1 − σ²_pred / σ²_prior` |
//! | MLP | quadratic (Adam), an ensemble of 5 | `exp(−spread / σ_u)`, the ensemble's spread over the targets' σ |
//! | logistic | log loss (multinomial, L2 `1/(2C)‖W‖²`) | `1 − H(p)/ln K` |
//! | linear SVM | hinge (one-vs-rest, L2 ½‖w‖², dual coordinate descent) | `1 − exp(−margin)`, margin = best − second score |
//!
//! Regressors predict the turn rate; classifiers one of
//! [`super::vehicle::DISCRETE_ACTIONS`] (as an index, and its turn rate
//! scaled by the vehicle's limit by the caller).

mod classify;
mod mlp;
mod predict;
mod regression;
mod restore;

use classify::{linear_svm, logistic};
use mlp::full_batch;
pub use mlp::Mlp;
pub(crate) use regression::lwr_solve;
use regression::{empty_matrix, gpr, linear, rbf};

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::gmm::GmmParams;

/// The learners, with their hyper-parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Learner {
    LeastSquares,
    /// Sample weights: the pairs' own (`PolicyData::weights`).
    WeightedLeastSquares,
    L1,
    /// Kernel bandwidth in standardised input units.
    Lwr {
        bandwidth: f64,
    },
    Gmr {
        k: usize,
    },
    /// RBF length scale (standardised units), noise as a share of the
    /// targets' variance, at most `max_points` pairs (evenly spaced).
    Gpr {
        length_scale: f64,
        noise: f64,
        max_points: usize,
    },
    /// Hidden layer widths (tanh), epochs (passes over the data) of
    /// mini-batch Adam, learning rate, pairs per batch (≥ the data: full
    /// batch; files from before batches existed load as full batch).
    Mlp {
        hidden: Vec<usize>,
        epochs: usize,
        rate: f64,
        #[serde(default = "full_batch")]
        batch: usize,
    },
    /// Inverse regularisation strength (scikit-learn's `C`).
    Logistic {
        c: f64,
    },
    LinearSvm {
        c: f64,
    },
}

impl Learner {
    pub fn label(&self) -> &'static str {
        match self {
            Self::LeastSquares => "least squares",
            Self::WeightedLeastSquares => "weighted least squares",
            Self::L1 => "l1 (IRLS)",
            Self::Lwr { .. } => "LWR",
            Self::Gmr { .. } => "GMR",
            Self::Gpr { .. } => "GPR",
            Self::Mlp { .. } => "MLP",
            Self::Logistic { .. } => "logistic (log loss)",
            Self::LinearSvm { .. } => "linear SVM (hinge)",
        }
    }

    /// Every learner with the studio's defaults.
    pub fn all() -> Vec<Learner> {
        vec![
            Self::LeastSquares,
            Self::WeightedLeastSquares,
            Self::L1,
            Self::Lwr { bandwidth: 0.5 },
            Self::Gmr { k: 4 },
            Self::Gpr {
                length_scale: 1.0,
                noise: 0.01,
                max_points: 500,
            },
            Self::Mlp {
                hidden: vec![16],
                epochs: 20,
                rate: 0.02,
                batch: 128,
            },
            Self::Logistic { c: 1.0 },
            Self::LinearSvm { c: 1.0 },
        ]
    }

    pub fn is_classifier(&self) -> bool {
        matches!(self, Self::Logistic { .. } | Self::LinearSvm { .. })
    }
}

/// State–action pairs. `labels` are the discrete actions' indices (for the
/// classifiers); `weights` the pairs' weights (weighted least squares).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolicyData {
    pub states: Vec<Vec<f64>>,
    pub actions: Vec<f64>,
    #[serde(default)]
    pub weights: Option<Vec<f64>>,
}

/// The most pairs a data set may hold.
pub const MAX_PAIRS: usize = 200_000;

impl PolicyData {
    pub fn new(states: Vec<Vec<f64>>, actions: Vec<f64>) -> Result<Self> {
        let data = Self {
            states,
            actions,
            weights: None,
        };
        data.check()?;
        Ok(data)
    }

    pub fn len(&self) -> usize {
        self.actions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    pub fn dim(&self) -> usize {
        self.states.first().map_or(0, Vec::len)
    }

    pub fn push(&mut self, state: Vec<f64>, action: f64) {
        self.states.push(state);
        self.actions.push(action);
        if let Some(w) = &mut self.weights {
            w.push(1.0);
        }
    }

    pub fn extend(&mut self, other: &PolicyData) {
        for (s, a) in other.states.iter().zip(&other.actions) {
            self.push(s.clone(), *a);
        }
    }

    /// Non-empty, one dimension, finite, matching lengths.
    pub fn check(&self) -> Result<()> {
        if self.actions.is_empty() {
            return Err(Error::invalid("policy data", "no state–action pairs"));
        }
        if self.states.len() != self.actions.len() {
            return Err(Error::invalid(
                "policy data",
                format!(
                    "{} states but {} actions",
                    self.states.len(),
                    self.actions.len()
                ),
            ));
        }
        if self.len() > MAX_PAIRS {
            return Err(Error::invalid(
                "policy data",
                format!("at most {MAX_PAIRS} pairs"),
            ));
        }
        let d = self.dim();
        if d == 0 {
            return Err(Error::ZeroDimension);
        }
        if let Some(i) = self.states.iter().position(|s| s.len() != d) {
            return Err(Error::DimensionMismatch {
                expected: d,
                got: self.states[i].len(),
            });
        }
        if let Some(i) = self
            .states
            .iter()
            .zip(&self.actions)
            .position(|(s, a)| !a.is_finite() || s.iter().any(|v| !v.is_finite()))
        {
            return Err(Error::invalid(
                "policy data",
                format!("pair {i} is not finite"),
            ));
        }
        if let Some(w) = &self.weights {
            if w.len() != self.len() || w.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
                return Err(Error::invalid("weights", "one finite weight ≥ 0 per pair"));
            }
        }
        Ok(())
    }
}

/// A prediction: the action, its standard deviation where the learner has
/// one, and the confidence (see the module table).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prediction {
    pub action: f64,
    pub std: Option<f64>,
    pub confidence: f64,
    /// The class index (classifiers).
    pub class: Option<usize>,
}

/// Input standardisation (mean, sd per dimension).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scaler {
    mean: Vec<f64>,
    sd: Vec<f64>,
}

impl Scaler {
    pub(crate) fn fit(states: &[Vec<f64>]) -> Self {
        let d = states.first().map_or(0, Vec::len);
        let n = states.len().max(1) as f64;
        let mean: Vec<f64> = (0..d)
            .map(|k| states.iter().map(|s| s[k]).sum::<f64>() / n)
            .collect();
        let sd = (0..d)
            .map(|k| {
                let v = states.iter().map(|s| (s[k] - mean[k]).powi(2)).sum::<f64>() / n;
                if v.sqrt() > 1e-12 {
                    v.sqrt()
                } else {
                    1.0
                }
            })
            .collect();
        Self { mean, sd }
    }

    pub(crate) fn apply(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(self.mean.iter().zip(&self.sd))
            .map(|(v, (m, s))| (v - m) / s)
            .collect()
    }
}

/// A fitted policy. Saved with serde: what a fit derives from the saved
/// parts (the GMR conditional, the GPR kernel's Cholesky factor) is not
/// written but rebuilt on load, and a loaded policy is checked shape by
/// shape ([`Policy::restore`]), so a malformed file is an error, never a
/// panic in `predict`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(
    remote = "Self",
    tag = "kind",
    rename_all = "snake_case",
    deny_unknown_fields
)]
pub enum Policy {
    /// `u = wᵀ[1, x]` with the Bayesian linear model's `(ΦᵀWΦ)⁻¹` and noise.
    Linear {
        w: DVector<f64>,
        inverse_gram: DMatrix<f64>,
        noise_variance: f64,
    },
    Lwr {
        scaler: Scaler,
        states: Vec<Vec<f64>>,
        actions: Vec<f64>,
        bandwidth: f64,
    },
    Gmr {
        /// The joint GMM on `(x, u)`, its last dimension the action.
        gmm: crate::gmm::Gmm,
        /// `gmm` conditioned on the state (rebuilt on load).
        #[serde(skip)]
        gmr: crate::gmr::Gmr,
        reference_std: f64,
    },
    Gpr {
        scaler: Scaler,
        states: Vec<Vec<f64>>,
        alpha: DVector<f64>,
        /// Lower Cholesky factor of the kernel matrix (rebuilt on load).
        #[serde(skip, default = "empty_matrix")]
        cholesky: DMatrix<f64>,
        length_scale: f64,
        /// Noise as a share of the signal variance.
        noise: f64,
        signal: f64,
        mean: f64,
    },
    Mlp {
        scaler: Scaler,
        nets: Vec<Mlp>,
        target_mean: f64,
        target_sd: f64,
    },
    /// Class scores `W [1, x]` (rows: classes).
    Logistic {
        w: DMatrix<f64>,
    },
    LinearSvm {
        w: DMatrix<f64>,
    },
}

fn augmented(x: &[f64]) -> DVector<f64> {
    DVector::from_iterator(x.len() + 1, std::iter::once(1.0).chain(x.iter().copied()))
}

/// The most work one fit may take, in the units of [`Learner::fit_work`]
/// (about a nanosecond each natively): half a second at worst. A fit
/// beyond it is refused with what to lower, so no learner's loop on user
/// data runs for long (the studio fits on every DAgger and CBA step).
pub const MAX_FIT_WORK: f64 = 5e8;

/// Dual coordinate descent's most passes over the data (liblinear's
/// default `max_iter`).
pub const SVM_PASSES: usize = 1000;

/// EM iterations of the GMR learner's mixture (the GMM's default).
const GMR_ITERATIONS: f64 = 100.0;

/// Newton iterations of logistic regression at most.
const LOGISTIC_ITERATIONS: usize = 100;

impl Learner {
    /// An upper estimate of the work of fitting on `data`, what
    /// [`MAX_FIT_WORK`] bounds: each learner's worst-case loop count times
    /// the operations of its body, times the nanoseconds such an operation
    /// took natively where that is not ~1 (measured on 5 000 pairs of the
    /// sample road: `lfd-studio bench-policy` prints `bc_fit_ns_per_work`,
    /// which is ≤ 1 for the loops that stop early).
    pub fn fit_work(&self, data: &PolicyData) -> f64 {
        let n = data.len() as f64;
        let d1 = (data.dim() + 1) as f64;
        // Classes of a classifier: the largest label + 1 (2 when unreadable:
        // the fit refuses those anyway).
        let classes = || {
            data.actions
                .iter()
                .filter(|a| a.is_finite() && **a >= 0.0 && **a < 64.0)
                .fold(1.0_f64, |k, a| k.max(a.floor() + 1.0))
                .max(2.0)
        };
        match self {
            // The normal equations: an outer product a pair (allocated: 8 ns
            // an operation).
            Self::LeastSquares | Self::WeightedLeastSquares => 8.0 * n * d1 * d1,
            Self::L1 => 12.5 * (IRLS_ITERATIONS + 1) as f64 * n * d1 * d1,
            // A scaled copy of every state (allocated: 100 ns a number).
            Self::Lwr { .. } => 100.0 * n * d1,
            Self::Gmr { k } => GMR_ITERATIONS * n * *k as f64 * d1 * d1,
            // The kernel matrix's Cholesky factorisation (4 operations a ns).
            Self::Gpr { max_points, .. } => {
                let m = n.min(*max_points as f64);
                0.25 * (m * m * m / 3.0 + m * m * d1)
            }
            Self::Mlp { hidden, epochs, .. } => {
                let mut widths = vec![data.dim()];
                widths.extend(hidden);
                widths.push(1);
                let weights: f64 = widths.windows(2).map(|w| (w[0] * w[1] + w[1]) as f64).sum();
                // Forward, backward and the Adam update: ~3 passes a weight
                // (2 ns each).
                2.0 * ENSEMBLE as f64 * *epochs as f64 * n * weights * 3.0
            }
            Self::Logistic { .. } => {
                let p = classes() * d1;
                LOGISTIC_ITERATIONS as f64 * n * p * p
            }
            Self::LinearSvm { .. } => 2.0 * SVM_PASSES as f64 * classes() * n * d1,
        }
    }

    /// Fits on `data` (classifiers read the actions as class indices). A
    /// fit whose work estimate exceeds [`MAX_FIT_WORK`] is refused, and a
    /// fit that produced a non-finite parameter is an error.
    pub fn fit(&self, data: &PolicyData, seed: u64) -> Result<Policy> {
        data.check()?;
        let work = self.fit_work(data);
        if work > MAX_FIT_WORK {
            return Err(Error::invalid(
                "learner",
                format!(
                    "{} on {} pairs is ~{work:.1e} operations, more than a fit may take ({MAX_FIT_WORK:.0e}): {}",
                    self.label(),
                    data.len(),
                    self.what_to_lower()
                ),
            ));
        }
        let policy = self.fit_unchecked(data, seed)?;
        crate::finite::check_finite("the policy", &policy)?;
        Ok(policy)
    }

    /// What makes this learner's fit cheaper.
    pub(crate) fn what_to_lower(&self) -> &'static str {
        match self {
            Self::Gmr { .. } => "lower K or clear labelled pairs",
            Self::Gpr { .. } => "lower max_points",
            Self::Mlp { .. } => "lower the epochs or the hidden widths",
            _ => "clear labelled pairs",
        }
    }

    fn fit_unchecked(&self, data: &PolicyData, seed: u64) -> Result<Policy> {
        let n = data.len();
        match self {
            Self::LeastSquares => linear(data, &vec![1.0; n]),
            Self::WeightedLeastSquares => {
                let w = data.weights.clone().unwrap_or_else(|| vec![1.0; n]);
                linear(data, &w)
            }
            Self::L1 => {
                // IRLS: weights 1/max(|rᵢ|, δ) make the weighted quadratic
                // loss match Σ|rᵢ| at the current residuals.
                let mut weights = vec![1.0; n];
                let mut policy = linear(data, &weights)?;
                for iteration in 0..IRLS_ITERATIONS {
                    crate::progress::report(iteration as f64 / IRLS_ITERATIONS as f64)?;
                    let residuals: Vec<f64> = data
                        .states
                        .iter()
                        .zip(&data.actions)
                        .map(|(s, a)| a - policy.predict(s).action)
                        .collect();
                    let scale = residuals.iter().map(|r| r.abs()).fold(0.0, f64::max);
                    let delta = (1e-6 * scale).max(1e-12);
                    weights = residuals.iter().map(|r| 1.0 / r.abs().max(delta)).collect();
                    policy = linear(data, &weights)?;
                }
                Ok(policy)
            }
            Self::Lwr { bandwidth } => {
                if !(bandwidth.is_finite() && *bandwidth > 0.0) {
                    return Err(Error::not_positive("bandwidth", *bandwidth));
                }
                let scaler = Scaler::fit(&data.states);
                Ok(Policy::Lwr {
                    states: data.states.iter().map(|s| scaler.apply(s)).collect(),
                    scaler,
                    actions: data.actions.clone(),
                    bandwidth: *bandwidth,
                })
            }
            Self::Gmr { k } => {
                let d = data.dim();
                let rows: Vec<f64> = data
                    .states
                    .iter()
                    .zip(&data.actions)
                    .flat_map(|(s, a)| {
                        s.iter()
                            .copied()
                            .chain(std::iter::once(*a))
                            .collect::<Vec<_>>()
                    })
                    .collect();
                let mut params = GmmParams::new(*k);
                params.seed = seed;
                params.regularization = 1e-6;
                let gmm = params.fit(&rows, d + 1)?.model;
                let gmr = gmm.condition(&(0..d).collect::<Vec<_>>(), &[d])?;
                // The median over at most 500 evenly spaced states: a
                // median, and the fit stays cheap inside DAgger's loop.
                let stride = data.len().div_ceil(500).max(1);
                let mut stds: Vec<f64> = data
                    .states
                    .iter()
                    .step_by(stride)
                    .map(|s| gmr.predict(s).map(|p| p.covariance[0].max(0.0).sqrt()))
                    .collect::<Result<_>>()?;
                stds.sort_by(f64::total_cmp);
                let reference_std = stds[stds.len() / 2].max(1e-12);
                Ok(Policy::Gmr {
                    gmm,
                    gmr,
                    reference_std,
                })
            }
            Self::Gpr {
                length_scale,
                noise,
                max_points,
            } => gpr(data, *length_scale, *noise, *max_points),
            Self::Mlp {
                hidden,
                epochs,
                rate,
                batch,
            } => {
                if hidden.is_empty()
                    || hidden.len() > 2
                    || hidden.iter().any(|&h| !(1..=256).contains(&h))
                {
                    return Err(Error::invalid("hidden", "one or two layers of 1…256 units"));
                }
                if !((1..=100_000).contains(epochs) && rate.is_finite() && *rate > 0.0) {
                    return Err(Error::invalid("mlp", "epochs 1…100000, rate > 0"));
                }
                if *batch == 0 {
                    return Err(Error::invalid("batch", "at least one pair per batch"));
                }
                let scaler = Scaler::fit(&data.states);
                let x: Vec<Vec<f64>> = data.states.iter().map(|s| scaler.apply(s)).collect();
                let mean = data.actions.iter().sum::<f64>() / n as f64;
                let sd = (data.actions.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / n as f64)
                    .sqrt()
                    .max(1e-12);
                let y: Vec<f64> = data.actions.iter().map(|a| (a - mean) / sd).collect();
                let nets = (0..ENSEMBLE)
                    .map(|m| {
                        let mut layers = vec![data.dim()];
                        layers.extend(hidden);
                        layers.push(1);
                        let net_seed = seed.wrapping_add(m as u64);
                        let mut net = Mlp::new(&layers, net_seed);
                        let share = |m: usize| m as f64 / ENSEMBLE as f64;
                        crate::progress::stage(share(m), share(m + 1), || {
                            net.train(&x, &y, *epochs, *rate, *batch, net_seed);
                        });
                        // (Training stops early when cancelled.)
                        crate::progress::check().map(|()| net)
                    })
                    .collect::<Result<_>>()?;
                Ok(Policy::Mlp {
                    scaler,
                    nets,
                    target_mean: mean,
                    target_sd: sd,
                })
            }
            Self::Logistic { c } => logistic(data, *c),
            Self::LinearSvm { c } => linear_svm(data, *c),
        }
    }
}

/// The most work a lap's predictions may take (½ s: a lap is one press of
/// a button): `lap steps × Policy::predict_work`, checked when a driver
/// is fitted for a task ([`crate::policy::Driver::new`]).
pub const MAX_LAP_WORK: f64 = 5e8;

/// Members of the MLP ensemble.
pub const ENSEMBLE: usize = 5;

/// Reweighting rounds of the l1 learner.
const IRLS_ITERATIONS: usize = 50;

impl Serialize for Policy {
    fn serialize<S: serde::Serializer>(
        &self,
        serializer: S,
    ) -> std::result::Result<S::Ok, S::Error> {
        Policy::serialize(self, serializer)
    }
}

impl<'de> Deserialize<'de> for Policy {
    fn deserialize<D: serde::Deserializer<'de>>(
        deserializer: D,
    ) -> std::result::Result<Self, D::Error> {
        let mut policy = Policy::deserialize(deserializer)?;
        policy.restore().map_err(serde::de::Error::custom)?;
        Ok(policy)
    }
}

/// The lecture's losses, for a residual `r = y − f(x)` (regression) or a
/// margin `m = y f(x)` / class probabilities (classification).
pub mod losses {
    pub fn quadratic(r: f64) -> f64 {
        r * r
    }
    pub fn weighted_quadratic(r: f64, w: f64) -> f64 {
        w * r * r
    }
    pub fn absolute(r: f64) -> f64 {
        r.abs()
    }
    /// `max(0, 1 − m)` for a margin `m = y·f(x)`, `y ∈ {−1, 1}`.
    pub fn hinge(m: f64) -> f64 {
        (1.0 - m).max(0.0)
    }
    /// `−ln p_y`.
    pub fn log_loss(probabilities: &[f64], y: usize) -> f64 {
        -probabilities
            .get(y)
            .copied()
            .unwrap_or(0.0)
            .max(1e-300)
            .ln()
    }
}
