//! The linear mixture `f(x) = Σₖ hₖ(x)(Aₖx + bₖ)` SEDS, CLF-DM and
//! LPV-DS share.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, Error, Result};

/// `f(x) = Σₖ hₖ(x)(Aₖx + bₖ)` with `hₖ ∝ πₖ N(x; μₖ, Σₖ)`, in the
/// normalised frame; the form of both SEDS and GMR of `ẋ` on `x`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "LinearMixtureData")]
pub struct LinearMixture {
    pub priors: Vec<f64>,
    pub means: Vec<DVector<f64>>,
    pub covariances: Vec<DMatrix<f64>>,
    pub a: Vec<DMatrix<f64>>,
    pub b: Vec<DVector<f64>>,
    /// `L⁻¹` and `ln πₖ − ½ ln|2πΣₖ|`, for the activations (rebuilt from
    /// the covariances when read).
    #[serde(skip)]
    pub(super) prepared: Vec<(DMatrix<f64>, f64)>,
}

/// The serialised form of a [`LinearMixture`] (the prepared activations
/// are rebuilt and every shape checked when it is read).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LinearMixtureData {
    priors: Vec<f64>,
    means: Vec<DVector<f64>>,
    covariances: Vec<DMatrix<f64>>,
    a: Vec<DMatrix<f64>>,
    b: Vec<DVector<f64>>,
}

impl TryFrom<LinearMixtureData> for LinearMixture {
    type Error = Error;
    fn try_from(m: LinearMixtureData) -> Result<Self> {
        let k = m.priors.len();
        let d = m.means.first().map_or(0, DVector::len);
        let shapes_fit = k > 0
            && d > 0
            && m.means.len() == k
            && m.covariances.len() == k
            && m.a.len() == k
            && m.b.len() == k
            && m.means.iter().chain(&m.b).all(|v| v.len() == d)
            && m.covariances
                .iter()
                .chain(&m.a)
                .all(|c| c.shape() == (d, d));
        if !shapes_fit {
            return Err(Error::invalid("mixture", "components of different shapes"));
        }
        let values: Vec<f64> = m
            .priors
            .iter()
            .chain(m.means.iter().chain(&m.b).flat_map(|v| v.iter()))
            .chain(m.covariances.iter().chain(&m.a).flat_map(|c| c.iter()))
            .copied()
            .collect();
        ensure_finite("DS mixture", &values, 1)?;
        Self::new(m.priors, m.means, m.covariances, m.a, m.b)
    }
}

impl LinearMixture {
    pub(super) fn new(
        priors: Vec<f64>,
        means: Vec<DVector<f64>>,
        covariances: Vec<DMatrix<f64>>,
        a: Vec<DMatrix<f64>>,
        b: Vec<DVector<f64>>,
    ) -> Result<Self> {
        let mut m = Self {
            priors,
            means,
            covariances,
            a,
            b,
            prepared: Vec::new(),
        };
        m.prepare()?;
        Ok(m)
    }

    fn prepare(&mut self) -> Result<()> {
        self.prepared = self
            .covariances
            .iter()
            .zip(&self.priors)
            .map(|(c, &p)| {
                let l = crate::gmm::robust_cholesky(c, 1e-12)?;
                let dim = c.nrows();
                let inv = l
                    .solve_lower_triangular(&DMatrix::identity(dim, dim))
                    .ok_or_else(|| {
                        Error::numerical(crate::error::NumericalFailure::Singular(
                            "a component's covariance",
                        ))
                    })?;
                let log_det: f64 = 2.0 * (0..dim).map(|i| l[(i, i)].ln()).sum::<f64>();
                Ok((
                    inv,
                    p.max(1e-300).ln() - 0.5 * (dim as f64 * crate::gmm::LN_2PI + log_det),
                ))
            })
            .collect::<Result<_>>()?;
        Ok(())
    }

    /// The activations `hₖ(x)` (summing to 1). Written as plain loops
    /// over the stored matrices: the field is evaluated hundreds of
    /// thousands of times per streamline picture, and nalgebra's operators
    /// allocate a vector per term.
    pub(super) fn activations(&self, x: &DVector<f64>) -> Vec<f64> {
        let d = x.len();
        let mut h: Vec<f64> = self
            .prepared
            .iter()
            .zip(&self.means)
            .map(|((inv, norm), mu)| {
                // ‖L⁻¹(x − μ)‖², L⁻¹ stored column-major.
                let inv = inv.as_slice();
                let mut squared = 0.0;
                for row in 0..d {
                    let mut z = 0.0;
                    for col in 0..d {
                        z += inv[col * d + row] * (x[col] - mu[col]);
                    }
                    squared += z * z;
                }
                norm - 0.5 * squared
            })
            .collect();
        let max = h.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut total = 0.0;
        for v in &mut h {
            *v = (*v - max).exp();
            total += *v;
        }
        for v in &mut h {
            *v /= total;
        }
        h
    }

    pub(super) fn velocity(&self, x: &DVector<f64>) -> DVector<f64> {
        let d = x.len();
        let h = self.activations(x);
        let mut f = DVector::zeros(d);
        for ((hk, a), b) in h.iter().zip(&self.a).zip(&self.b) {
            let a = a.as_slice();
            for row in 0..d {
                let mut v = b[row];
                for col in 0..d {
                    v += a[col * d + row] * x[col];
                }
                f[row] += hk * v;
            }
        }
        f
    }
}
