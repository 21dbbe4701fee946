//! LPV-DS with a P-QLF (Figueroa & Billard 2018).

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::clf_dm::clf_matrix;
use super::seds::lower_entries;
use super::*;
use crate::error::{ensure_finite, Error, Result};
use crate::optim::lbfgs;

/// LPV-DS hyper-parameters: `f(x) = Σₖ γₖ(x) Aₖ(x − x*)` with `γₖ` the
/// posterior of a GMM on positions (K by BIC up to `max_k`, as ds-opt's
/// "GMM-EM model selection") and the `Aₖ` fitted to the velocities by
/// least squares under `AₖᵀP + PAₖ ⪯ −2εI` for a learned `V = x̃ᵀPx̃` (the
/// P-QLF, ds-opt's option O3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LpvDsParams {
    /// The most components BIC may choose.
    pub max_k: usize,
    /// The stability margin ε as a share of `λmin(P)` per unit of the
    /// normalised frame's time (`V̇ ≤ −2ε‖x̃‖²`): the field's speed is at
    /// least `ε‖x̃‖/λmax(P)` there, so no rollout stalls on the way.
    pub margin: f64,
    /// Iterations of the accelerated projected gradient (the problem is
    /// convex: more only polish the optimum).
    pub iterations: usize,
    /// Weight of the unit velocity direction beside the normalised
    /// position in the clustering (0: positions only, as ds-opt's EM-GMM).
    pub direction_weight: f64,
    pub seed: u64,
}

impl Default for LpvDsParams {
    /// Up to 30 components (on LASA, ds-opt's protocol: velocity RMSE 3.39
    /// at 30 against 3.90 at ds-opt's 15), margin 0.05 (below it, rollouts
    /// crawl to a halt short of x* on 3 of the 26 shapes).
    fn default() -> Self {
        Self::new(30)
    }
}

impl LpvDsParams {
    /// BIC up to `max_k`, margin 0.05, direction weight 1, 3000
    /// iterations, seed 0.
    pub fn new(max_k: usize) -> Self {
        Self {
            max_k,
            margin: 0.05,
            iterations: 3000,
            direction_weight: 1.0,
            seed: 0,
        }
    }

    pub fn check(&self) -> Result<()> {
        if !(1..=50).contains(&self.max_k) {
            return Err(Error::out_of_range("max_k", self.max_k, 1, 50));
        }
        if !(self.margin.is_finite() && self.margin > 0.0 && self.margin < 1.0) {
            return Err(Error::invalid("margin", "must lie in (0, 1)"));
        }
        if !(1..=100_000).contains(&self.iterations) {
            return Err(Error::out_of_range(
                "iterations",
                self.iterations,
                1,
                100_000,
            ));
        }
        Ok(())
    }

    pub fn fit(&self, data: &DsData) -> Result<LpvDs> {
        self.check()?;
        let (x, v) = data.normalised();
        let d = data.dim;
        // Clustered on position and (weighted) direction of motion, so a
        // component never mixes opposite directions (the aim of ds-opt's
        // physically-consistent GMM); the mixing uses the position marginal.
        let w = self.direction_weight;
        let width = if w > 0.0 { 2 * d } else { d };
        let rows: Vec<f64> = x
            .iter()
            .zip(&v)
            .flat_map(|(p, q)| {
                let norm = q.norm().max(1e-12);
                let mut row: Vec<f64> = p.iter().copied().collect();
                if w > 0.0 {
                    row.extend(q.iter().map(|c| w * c / norm));
                }
                row
            })
            .collect();
        let mut gmm_params = GmmParams::new(self.max_k.min(x.len()));
        gmm_params.seed = self.seed;
        // Shares of the work, as measured on the LASA shapes.
        let gmm = crate::progress::stage(0.0, 0.6, || {
            crate::gmm::select_k_by_bic(&gmm_params, &rows, width)
        })?
        .fit
        .model
        .marginal(&(0..d).collect::<Vec<_>>())?;
        let k = gmm.k();
        let p = crate::progress::stage(0.6, 0.7, || learn_quadratic_lyapunov(&x, &v));
        crate::progress::check()?;
        let p_inverse = p.clone().try_inverse().ok_or_else(|| {
            Error::numerical(crate::error::NumericalFailure::Singular(
                "the Lyapunov matrix",
            ))
        })?;
        let zeros = vec![DMatrix::zeros(d, d); k];
        let mixing = LinearMixture::new(
            gmm.components().iter().map(|c| c.weight).collect(),
            gmm.components().iter().map(|c| c.mean.clone()).collect(),
            gmm.components()
                .iter()
                .map(|c| c.covariance.clone())
                .collect(),
            zeros,
            vec![DVector::zeros(d); k],
        )?;
        // The prediction is linear in the Mₖ = PAₖ: f(xᵢ) = Φᵢ m with
        // Φᵢ[r, (k, a, b)] = γᵢₖ (P⁻¹)ᵣₐ x̃ᵢ_b. Least squares ‖Φm − ẋ‖² is
        // the quadratic mᵀHm − 2gᵀm + c with H = ΣΦᵢᵀΦᵢ, g = ΣΦᵢᵀẋᵢ.
        let unknowns = k * d * d;
        let mut h = DMatrix::<f64>::zeros(unknowns, unknowns);
        let mut g = DVector::<f64>::zeros(unknowns);
        let mut phi = DMatrix::<f64>::zeros(d, unknowns);
        for (xi, vi) in x.iter().zip(&v) {
            let gamma = mixing.activations(xi);
            for (kk, gk) in gamma.iter().enumerate() {
                for a in 0..d {
                    for b in 0..d {
                        let column = (kk * d + a) * d + b;
                        for r in 0..d {
                            phi[(r, column)] = gk * p_inverse[(r, a)] * xi[b];
                        }
                    }
                }
            }
            h.gemm_tr(1.0, &phi, &phi, 1.0);
            g.gemv_tr(1.0, &phi, vi, 1.0);
        }
        let n = x.len() as f64;
        h /= n;
        g /= n;
        // (An eigen-decomposition of a non-finite matrix need not end.)
        ensure_finite("LPV-DS normal equations", h.as_slice(), 1)?;
        ensure_finite("LPV-DS normal equations", g.as_slice(), 1)?;
        ensure_finite("LPV-DS Lyapunov matrix", p.as_slice(), 1)?;
        // ε: the margin times λmin(P) (normalised frame, unit time scale).
        let lambda_min = p.clone().symmetric_eigen().eigenvalues.min();
        let epsilon = self.margin * lambda_min;
        // Accelerated projected gradient (FISTA) on the convex problem; the
        // step is 1/L with L = 2λmax(H), the gradient's Lipschitz constant.
        let lipschitz = 2.0 * h.clone().symmetric_eigen().eigenvalues.max();
        if !(lipschitz.is_finite() && lipschitz > 0.0) {
            return Err(Error::numerical(
                crate::error::NumericalFailure::Degenerate(
                    "the demos' velocities give no least-squares problem",
                ),
            ));
        }
        let project = |m: &DVector<f64>| -> DVector<f64> {
            let mut out = m.clone();
            for kk in 0..k {
                let block = DMatrix::from_fn(d, d, |a, b| m[(kk * d + a) * d + b]);
                let projected = project_negative_definite(&block, epsilon);
                for a in 0..d {
                    for b in 0..d {
                        out[(kk * d + a) * d + b] = projected[(a, b)];
                    }
                }
            }
            out
        };
        let objective = |m: &DVector<f64>| m.dot(&(&h * m)) - 2.0 * g.dot(m);
        // Start from −P (every Aₖ = −I: stable, the plain contraction).
        let mut m = project(&DVector::from_fn(unknowns, |i, _| {
            let (a, b) = ((i / d) % d, i % d);
            -p[(a, b)]
        }));
        let initial_objective = objective(&m);
        // Monotone FISTA (Beck & Teboulle 2009): an iterate is kept only if
        // it does not raise the objective, so the result is never worse
        // than the start, with FISTA's O(1/k²) rate.
        let (mut y, mut t) = (m.clone(), 1.0_f64);
        let mut value = initial_objective;
        for iteration in 0..self.iterations {
            crate::progress::stage(0.7, 1.0, || {
                crate::progress::report(iteration as f64 / self.iterations as f64)
            })?;
            let gradient = (&h * &y - &g) * 2.0;
            let z = project(&(&y - gradient / lipschitz));
            let z_value = objective(&z);
            let t_next = (1.0 + (1.0 + 4.0 * t * t).sqrt()) / 2.0;
            let next = if z_value <= value {
                value = z_value;
                z.clone()
            } else {
                m.clone()
            };
            y = &next + (&z - &next) * (t / t_next) + (&next - &m) * ((t - 1.0) / t_next);
            m = next;
            t = t_next;
        }
        let a: Vec<DMatrix<f64>> = (0..k)
            .map(|kk| &p_inverse * DMatrix::from_fn(d, d, |a, b| m[(kk * d + a) * d + b]))
            .collect();
        let mixture = LinearMixture { a, ..mixing };
        let model = LpvDs {
            frame: DsFrame::of(data),
            mixture,
            p,
            objective: objective(&m),
            initial_objective,
        };
        model.validate()?;
        crate::finite::check_finite("LPV-DS", &model)?;
        Ok(model)
    }
}

/// The nearest matrix (Frobenius) whose symmetric part is `⪯ −εI`: the
/// skew part is kept, the symmetric part's eigenvalues clipped to `−ε`.
fn project_negative_definite(m: &DMatrix<f64>, epsilon: f64) -> DMatrix<f64> {
    let symmetric = (m + m.transpose()) * 0.5;
    let skew = (m - m.transpose()) * 0.5;
    let eigen = symmetric.symmetric_eigen();
    let clipped = eigen.eigenvalues.map(|l| l.min(-epsilon));
    let q = &eigen.eigenvectors;
    q * DMatrix::from_diagonal(&clipped) * q.transpose() + skew
}

/// `P = LLᵀ` (trace d) minimising the demos' violations of `V̇ < 0` for
/// `V = x̃ᵀPx̃`: the mean of `max(0, cos∠(Px̃, ẋ))²` (the quadratic case
/// of Khansari-Zadeh & Billard 2014's WSAQF learning), by L-BFGS from `I`.
pub(super) fn learn_quadratic_lyapunov(x: &[DVector<f64>], v: &[DVector<f64>]) -> DMatrix<f64> {
    let d = x.first().map_or(1, DVector::len);
    let violations = |theta: &DVector<f64>| -> f64 {
        let p = clf_matrix(theta.as_slice(), d);
        x.iter()
            .zip(v)
            .map(|(xi, vi)| {
                let g = &p * xi;
                let denominator = g.norm() * vi.norm();
                if denominator <= 1e-12 {
                    return 0.0;
                }
                (g.dot(vi) / denominator).max(0.0).powi(2)
            })
            .sum::<f64>()
            / x.len().max(1) as f64
    };
    let mut theta0 = Vec::new();
    lower_entries(&DMatrix::identity(d, d), &mut theta0);
    let (theta, _, _) = lbfgs(&violations, DVector::from_vec(theta0), 100, 1e-9);
    clf_matrix(theta.as_slice(), d)
}

/// A learned LPV-DS: `f(x) = Σₖ γₖ(x) Aₖ(x − x*)`, globally asymptotically
/// stable at x* with `V = x̃ᵀPx̃`: `V̇ = Σₖ γₖ x̃ᵀ(AₖᵀP + PAₖ)x̃ ≤ −2ε‖x̃‖²`
/// (normalised frame).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self")]
pub struct LpvDs {
    #[serde(flatten)]
    pub frame: DsFrame,
    /// The mixing GMM (positions) and the `Aₖ` (`bₖ = 0` in the frame
    /// centred on x*).
    pub mixture: LinearMixture,
    pub p: DMatrix<f64>,
    /// The mean squared velocity error the fit reached (normalised
    /// frame, up to a constant) and where it started.
    pub objective: f64,
    pub initial_objective: f64,
}

impl LpvDs {
    /// The largest eigenvalue of each `AₖᵀP + PAₖ` (all < 0: the
    /// stability condition).
    pub fn stability_eigenvalues(&self) -> Vec<f64> {
        self.mixture
            .a
            .iter()
            .map(|a| {
                let m = &self.p * a;
                (&m + m.transpose()).symmetric_eigen().eigenvalues.max()
            })
            .collect()
    }

    /// `V` at `x` (normalised frame): for level sets.
    pub fn lyapunov(&self, x: &[f64]) -> f64 {
        let xn = self.frame.normalise(x);
        xn.dot(&(&self.p * &xn))
    }

    /// `V̇` at `x` (normalised frame; < 0 away from x*).
    pub fn lyapunov_rate(&self, x: &[f64]) -> f64 {
        let xn = self.frame.normalise(x);
        let f = self.mixture.velocity(&xn);
        2.0 * (&self.p * &xn).dot(&f)
    }

    /// Shapes, finiteness, P ≻ 0 and every `AₖᵀP + PAₖ ≺ 0`: a file that
    /// breaks the guarantee is refused.
    pub fn validate(&self) -> Result<()> {
        let d = self.frame.dim;
        if d == 0
            || self.frame.attractor.len() != d
            || self.frame.start.len() != d
            || self.p.shape() != (d, d)
            || self.mixture.means.first().map_or(0, DVector::len) != d
        {
            return Err(Error::invalid("LPV-DS", "parts of different dimensions"));
        }
        let scalars = [
            self.frame.duration,
            self.frame.position_scale,
            self.frame.velocity_scale,
            self.objective,
            self.initial_objective,
        ];
        ensure_finite("LPV-DS", &scalars, 1)?;
        ensure_finite("LPV-DS", &self.frame.attractor, 1)?;
        ensure_finite("LPV-DS", &self.frame.start, 1)?;
        ensure_finite("LPV-DS", self.p.as_slice(), 1)?;
        if !(self.frame.position_scale > 0.0
            && self.frame.velocity_scale > 0.0
            && self.frame.duration >= 0.0)
        {
            return Err(Error::invalid("LPV-DS", "scales must be > 0"));
        }
        if (&self.p - self.p.transpose()).amax() > 1e-9 * self.p.amax()
            || self.p.clone().symmetric_eigen().eigenvalues.min() <= 0.0
        {
            return Err(Error::invalid(
                "LPV-DS",
                "P must be symmetric positive definite",
            ));
        }
        if let Some(worst) = self
            .stability_eigenvalues()
            .into_iter()
            .find(|l| l.is_nan() || *l >= 0.0)
        {
            return Err(Error::invalid(
                "LPV-DS",
                format!("a component breaks AᵀP + PA ≺ 0 (eigenvalue {worst:e})"),
            ));
        }
        Ok(())
    }
}

validated_serde!(LpvDs);

impl FramedField for LpvDs {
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
