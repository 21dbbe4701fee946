//! SEDS (Khansari-Zadeh & Billard 2011): a GMR of `ẋ` on `x` stable by
//! construction.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::*;
use crate::error::{Error, Result};
use crate::optim::lbfgs;

/// What SEDS minimises.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum SedsObjective {
    /// The negative log-likelihood of `(x, ẋ)` under the joint GMM.
    #[default]
    Likelihood,
    /// The mean squared velocity error of `f` on the demonstrations.
    Mse,
}

/// SEDS hyper-parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SedsParams {
    pub k: usize,
    pub objective: SedsObjective,
    pub max_iterations: usize,
    /// Stop when an iteration improves the objective by less than this
    /// (relative).
    pub tolerance: f64,
    pub seed: u64,
}

impl SedsParams {
    /// K components, likelihood, 100 L-BFGS iterations, tolerance 1e-7.
    pub fn new(k: usize) -> Self {
        Self {
            k,
            objective: SedsObjective::Likelihood,
            max_iterations: 100,
            tolerance: 1e-7,
            seed: 0,
        }
    }

    pub fn objective(mut self, objective: SedsObjective) -> Self {
        self.objective = objective;
        self
    }

    pub fn check(&self) -> Result<()> {
        if !(1..=50).contains(&self.k) {
            return Err(Error::out_of_range("k", self.k, 1, 50));
        }
        if !(1..=10_000).contains(&self.max_iterations) {
            return Err(Error::out_of_range(
                "max_iterations",
                self.max_iterations,
                1,
                10_000,
            ));
        }
        if !(self.tolerance.is_finite() && self.tolerance >= 0.0) {
            return Err(Error::invalid("tolerance", "must be finite and ≥ 0"));
        }
        Ok(())
    }

    /// Fits SEDS to `data`.
    pub fn fit(&self, data: &DsData) -> Result<SedsFit> {
        self.check()?;
        // EM is a small part of the work; the optimiser is the rest.
        let (x, v, gmm) = crate::progress::stage(0.0, 0.05, || data.joint_gmm(self.k, self.seed))?;
        let d = data.dim;
        let layout = Layout::new(d, self.k);
        let theta0 = layout.initial(&gmm)?;
        let objective = |theta: &DVector<f64>| -> f64 {
            let Ok(params) = layout.decode(theta) else {
                return f64::INFINITY;
            };
            match self.objective {
                SedsObjective::Likelihood => params.negative_log_likelihood(&x, &v),
                SedsObjective::Mse => params.mse(&x, &v),
            }
        };
        let initial_objective = objective(&theta0);
        let (theta, final_objective, iterations) = crate::progress::stage(0.05, 1.0, || {
            lbfgs(&objective, theta0, self.max_iterations, self.tolerance)
        });
        crate::progress::check()?;
        let params = layout.decode(&theta)?;
        let mixture = params.mixture()?;
        let model = Seds {
            frame: DsFrame::of(data),
            mixture,
        };
        crate::finite::check_finite("SEDS", &model)?;
        Ok(SedsFit {
            model,
            initial_objective,
            final_objective,
            iterations,
        })
    }
}

/// Where each component's parameters sit in the optimiser's vector.
struct Layout {
    d: usize,
    k: usize,
}

/// Decoded SEDS parameters (normalised frame).
struct SedsParts {
    priors: Vec<f64>,
    means: Vec<DVector<f64>>,
    sigma_x: Vec<DMatrix<f64>>,
    a: Vec<DMatrix<f64>>,
    /// `CCᵀ`: the velocity noise around `Aₖx̃`.
    noise: Vec<DMatrix<f64>>,
}

/// Added to every position and velocity-noise covariance (normalised
/// frame, where the data's variance is 1): the likelihood cannot collapse a
/// component onto a few samples (the role of EM's `reg_covar`).
const COVARIANCE_FLOOR: f64 = 1e-4;

/// The smallest `−λ(sym(Aₖ))` the parameterisation allows.
const STABILITY_MARGIN: f64 = 1e-6;

fn lower_count(d: usize) -> usize {
    d * (d + 1) / 2
}

/// A lower-triangular matrix from its entries (log-diagonal).
pub(super) fn lower(values: &[f64], d: usize) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(d, d);
    let mut it = values.iter();
    for r in 0..d {
        for c in 0..=r {
            let v = *it.next().unwrap_or(&0.0);
            m[(r, c)] = if r == c { v.exp() } else { v };
        }
    }
    m
}

/// The entries of a lower-triangular Cholesky factor (log-diagonal).
pub(super) fn lower_entries(l: &DMatrix<f64>, out: &mut Vec<f64>) {
    for r in 0..l.nrows() {
        for c in 0..=r {
            out.push(if r == c {
                l[(r, c)].max(1e-150).ln()
            } else {
                l[(r, c)]
            });
        }
    }
}

/// A symmetric matrix made positive definite (eigenvalues ≥ `floor`).
fn positive_part(m: &DMatrix<f64>, floor: f64) -> DMatrix<f64> {
    let sym = (m + m.transpose()) * 0.5;
    let eig = sym.symmetric_eigen();
    let values = eig.eigenvalues.map(|l| l.max(floor));
    &eig.eigenvectors * DMatrix::from_diagonal(&values) * eig.eigenvectors.transpose()
}

impl Layout {
    fn new(d: usize, k: usize) -> Self {
        Self { d, k }
    }

    fn per_component(&self) -> usize {
        let d = self.d;
        1 + d + 3 * lower_count(d) + d * (d - 1) / 2
    }

    /// The unconstrained EM fit projected onto the constraints.
    fn initial(&self, gmm: &crate::gmm::Gmm) -> Result<DVector<f64>> {
        let d = self.d;
        let mut theta = Vec::with_capacity(self.k * self.per_component());
        for c in gmm.components() {
            let sx = c.covariance.view((0, 0), (d, d)).into_owned();
            let svx = c.covariance.view((d, 0), (d, d)).into_owned();
            let sv = c.covariance.view((d, d), (d, d)).into_owned();
            let sx = positive_part(&sx, 1e-9 * sx.trace().abs().max(1e-12));
            let inverse = sx.clone().try_inverse().ok_or_else(|| {
                Error::numerical(crate::error::NumericalFailure::Singular(
                    "a component's position covariance",
                ))
            })?;
            let a0 = &svx * inverse;
            // Project: the symmetric part's eigenvalues ≤ −2·margin.
            let sym = (&a0 + a0.transpose()) * 0.5;
            let skew = (&a0 - a0.transpose()) * 0.5;
            let neg = positive_part(&(-&sym), 2.0 * STABILITY_MARGIN);
            let bbt = &neg - DMatrix::identity(d, d) * STABILITY_MARGIN;
            let b = crate::gmm::robust_cholesky(&bbt, 1e-12)?;
            let a = -&neg + &skew;
            let schur = &sv - &a * &sx * a.transpose();
            let noise = positive_part(&schur, 1e-6 * sv.trace().abs().max(1e-9));
            theta.push(c.weight.max(1e-12).ln());
            theta.extend(c.mean.rows(0, d).iter());
            lower_entries(&crate::gmm::robust_cholesky(&sx, 1e-12)?, &mut theta);
            lower_entries(&b, &mut theta);
            for r in 0..d {
                for col in 0..r {
                    theta.push(skew[(r, col)]);
                }
            }
            lower_entries(&crate::gmm::robust_cholesky(&noise, 1e-12)?, &mut theta);
        }
        Ok(DVector::from_vec(theta))
    }

    fn decode(&self, theta: &DVector<f64>) -> Result<SedsParts> {
        let (d, n) = (self.d, self.per_component());
        if theta.len() != self.k * n || theta.iter().any(|v| !v.is_finite()) {
            return Err(Error::numerical(
                crate::error::NumericalFailure::Degenerate(
                    "the SEDS parameters do not fit the data's dimension",
                ),
            ));
        }
        let lc = lower_count(d);
        let mut parts = SedsParts {
            priors: Vec::with_capacity(self.k),
            means: Vec::with_capacity(self.k),
            sigma_x: Vec::with_capacity(self.k),
            a: Vec::with_capacity(self.k),
            noise: Vec::with_capacity(self.k),
        };
        let logits: Vec<f64> = (0..self.k).map(|k| theta[k * n]).collect();
        let max = logits.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let total: f64 = logits.iter().map(|l| (l - max).exp()).sum();
        for k in 0..self.k {
            let p = &theta.as_slice()[k * n..(k + 1) * n];
            parts.priors.push((logits[k] - max).exp() / total);
            parts.means.push(DVector::from_column_slice(&p[1..1 + d]));
            let lx = lower(&p[1 + d..1 + d + lc], d);
            parts
                .sigma_x
                .push(&lx * lx.transpose() + DMatrix::identity(d, d) * COVARIANCE_FLOOR);
            let b = lower(&p[1 + d + lc..1 + d + 2 * lc], d);
            let mut skew = DMatrix::zeros(d, d);
            let mut at = 1 + d + 2 * lc;
            for r in 0..d {
                for c in 0..r {
                    skew[(r, c)] = p[at];
                    skew[(c, r)] = -p[at];
                    at += 1;
                }
            }
            parts
                .a
                .push(-(&b * b.transpose() + DMatrix::identity(d, d) * STABILITY_MARGIN) + skew);
            let c = lower(&p[at..at + lc], d);
            parts
                .noise
                .push(&c * c.transpose() + DMatrix::identity(d, d) * COVARIANCE_FLOOR);
        }
        Ok(parts)
    }
}

impl SedsParts {
    fn mixture(&self) -> Result<LinearMixture> {
        let d = self.means[0].len();
        LinearMixture::new(
            self.priors.clone(),
            self.means.clone(),
            self.sigma_x.clone(),
            self.a.clone(),
            vec![DVector::zeros(d); self.a.len()],
        )
    }

    /// `−(1/N) Σ ln Σₖ πₖ N(x; μₖ, Σx) N(ẋ; Aₖx̃, CCᵀ)` (the joint GMM factorised).
    fn negative_log_likelihood(&self, x: &[DVector<f64>], v: &[DVector<f64>]) -> f64 {
        let Ok(m) = self.mixture() else {
            return f64::INFINITY;
        };
        let noise: Vec<(DMatrix<f64>, f64)> = match self
            .noise
            .iter()
            .map(|c| {
                let l = c.clone().cholesky()?.l();
                let d = c.nrows();
                let inv = l.solve_lower_triangular(&DMatrix::identity(d, d))?;
                let log_det: f64 = 2.0 * (0..d).map(|i| l[(i, i)].ln()).sum::<f64>();
                Some((inv, -0.5 * (d as f64 * crate::gmm::LN_2PI + log_det)))
            })
            .collect::<Option<Vec<_>>>()
        {
            Some(n) => n,
            None => return f64::INFINITY,
        };
        let mut total = 0.0;
        let mut logs = vec![0.0; self.a.len()];
        for (xi, vi) in x.iter().zip(v) {
            for (k, ((inv, norm), mu)) in m.prepared.iter().zip(&m.means).enumerate() {
                let (ninv, nnorm) = &noise[k];
                let residual = vi - &self.a[k] * xi;
                logs[k] = norm - 0.5 * (inv * (xi - mu)).norm_squared() + nnorm
                    - 0.5 * (ninv * residual).norm_squared();
            }
            total += crate::hmm::log_sum_exp(&logs);
        }
        -total / x.len() as f64
    }

    fn mse(&self, x: &[DVector<f64>], v: &[DVector<f64>]) -> f64 {
        let Ok(m) = self.mixture() else {
            return f64::INFINITY;
        };
        x.iter()
            .zip(v)
            .map(|(xi, vi)| (vi - m.velocity(xi)).norm_squared())
            .sum::<f64>()
            / x.len() as f64
    }
}

/// A SEDS fit: the model and the objective before and after L-BFGS.
#[derive(Clone, Debug, PartialEq)]
pub struct SedsFit {
    pub model: Seds,
    pub initial_objective: f64,
    pub final_objective: f64,
    pub iterations: usize,
}

/// A learned SEDS model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Seds {
    #[serde(flatten)]
    pub frame: DsFrame,
    /// In the normalised frame; `bₖ = 0` there (`= −Aₖx*` in the
    /// original), `Aₖ + Aₖᵀ ≺ 0`.
    pub mixture: LinearMixture,
}

impl Seds {
    /// The largest eigenvalue of each `Aₖ + Aₖᵀ` (all < 0 by construction).
    pub fn stability_eigenvalues(&self) -> Vec<f64> {
        self.mixture
            .a
            .iter()
            .map(|a| {
                (a + a.transpose())
                    .symmetric_eigen()
                    .eigenvalues
                    .iter()
                    .copied()
                    .fold(f64::NEG_INFINITY, f64::max)
            })
            .collect()
    }
}

impl FramedField for Seds {
    fn frame(&self) -> &DsFrame {
        &self.frame
    }

    fn frame_mut(&mut self) -> &mut DsFrame {
        &mut self.frame
    }

    fn normalised_velocity(&self, xn: &DVector<f64>) -> DVector<f64> {
        self.mixture.velocity(xn)
    }
}
