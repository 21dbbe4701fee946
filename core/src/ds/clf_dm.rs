//! CLF-DM: GMR + a learned quadratic control Lyapunov function
//! (Khansari-Zadeh & Billard 2014).

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::lpv_ds::learn_quadratic_lyapunov;
use super::seds::lower;
use super::*;
use crate::error::{Error, Result};

/// CLF-DM hyper-parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClfDmParams {
    pub k: usize,
    /// The decay rate γ (`V̇ ≤ −γV`) as a share of the demos' typical
    /// `‖ẋ‖/‖x − x*‖`.
    pub decay_fraction: f64,
    pub seed: u64,
}

impl ClfDmParams {
    pub fn new(k: usize) -> Self {
        Self {
            k,
            decay_fraction: 0.1,
            seed: 0,
        }
    }

    pub fn fit(&self, data: &DsData) -> Result<ClfDm> {
        if !(1..=50).contains(&self.k) {
            return Err(Error::out_of_range("k", self.k, 1, 50));
        }
        if !(self.decay_fraction.is_finite() && self.decay_fraction > 0.0) {
            return Err(Error::not_positive("decay_fraction", self.decay_fraction));
        }
        let (x, v, gmm) = data.joint_gmm(self.k, self.seed)?;
        let d = data.dim;
        // GMR of ẋ on x as Σ hₖ (Aₖx + bₖ).
        let (mut priors, mut means, mut covs, mut a, mut b) =
            (vec![], vec![], vec![], vec![], vec![]);
        for c in gmm.components() {
            let sx = c.covariance.view((0, 0), (d, d)).into_owned();
            let svx = c.covariance.view((d, 0), (d, d)).into_owned();
            let mx = c.mean.rows(0, d).into_owned();
            let mv = c.mean.rows(d, d).into_owned();
            let inverse = sx.clone().try_inverse().ok_or_else(|| {
                Error::numerical(crate::error::NumericalFailure::Singular(
                    "a component's position covariance",
                ))
            })?;
            let ak = &svx * inverse;
            b.push(&mv - &ak * &mx);
            a.push(ak);
            priors.push(c.weight);
            means.push(mx);
            covs.push(sx);
        }
        let gmr = LinearMixture::new(priors, means, covs, a, b)?;
        let p = learn_quadratic_lyapunov(&x, &v);
        // γ: a share of the demos' typical ‖ẋ‖ / ‖x̃‖ (normalised frame).
        let mut rates: Vec<f64> = x
            .iter()
            .zip(&v)
            .filter(|(xi, _)| xi.norm() > 1e-9)
            .map(|(xi, vi)| vi.norm() / xi.norm())
            .collect();
        rates.sort_by(f64::total_cmp);
        let median = rates.get(rates.len() / 2).copied().unwrap_or(1.0);
        let gamma = self.decay_fraction * median;
        // The GMR's velocity at x* (removed near it, so x* is an equilibrium).
        let at_attractor = gmr.velocity(&DVector::zeros(d));
        let model = ClfDm {
            frame: DsFrame::of(data),
            gmr,
            p,
            gamma,
            at_attractor,
        };
        crate::finite::check_finite("CLF-DM", &model)?;
        Ok(model)
    }
}

/// `P = LLᵀ` scaled to trace `d`.
pub(super) fn clf_matrix(theta: &[f64], d: usize) -> DMatrix<f64> {
    let l = lower(theta, d);
    let p = &l * l.transpose();
    let trace = p.trace().max(f64::MIN_POSITIVE);
    p * (d as f64 / trace)
}

/// A learned CLF-DM model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClfDm {
    #[serde(flatten)]
    pub frame: DsFrame,
    /// The unconstrained GMR (normalised frame).
    pub gmr: LinearMixture,
    /// The Lyapunov function `V(x̃) = x̃ᵀPx̃` and the guaranteed decay rate.
    pub p: DMatrix<f64>,
    pub gamma: f64,
    pub at_attractor: DVector<f64>,
}

impl ClfDm {
    /// `V` at `x` (normalised frame): for level sets.
    pub fn lyapunov(&self, x: &[f64]) -> f64 {
        let xn = self.frame.normalise(x);
        xn.dot(&(&self.p * &xn))
    }

    /// The field in the normalised frame, corrected so `V̇ ≤ −γV`.
    fn corrected(&self, xn: &DVector<f64>) -> DVector<f64> {
        // The GMR minus its value at x*, faded out over one unit (the
        // demos' spread): f̂(x*) = 0.
        let fade = (-xn.norm_squared()).exp();
        let mut f = self.gmr.velocity(xn) - &self.at_attractor * fade;
        let g = (&self.p * xn) * 2.0;
        let v = xn.dot(&(&self.p * xn));
        let excess = g.dot(&f) + self.gamma * v;
        let gg = g.norm_squared();
        if excess > 0.0 && gg > 0.0 {
            f -= &g * (excess / gg);
        }
        f
    }

    /// `V̇ + γV` at `x` (≤ 0 everywhere: the guarantee, for tests).
    pub fn decay_margin(&self, x: &[f64]) -> f64 {
        let xn = self.frame.normalise(x);
        let f = self.corrected(&xn);
        let g = (&self.p * &xn) * 2.0;
        g.dot(&f) + self.gamma * xn.dot(&(&self.p * &xn))
    }
}

impl FramedField for ClfDm {
    fn frame(&self) -> &DsFrame {
        &self.frame
    }

    fn frame_mut(&mut self) -> &mut DsFrame {
        &mut self.frame
    }

    fn normalised_velocity(&self, xn: &DVector<f64>) -> DVector<f64> {
        self.corrected(xn)
    }
}
