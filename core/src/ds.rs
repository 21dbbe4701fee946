//! Stable dynamical systems learned from demonstrations that end at one
//! point: `ẋ = f(x)`, time-invariant, every start attracted to `x*`.
//!
//! - [`Seds`] (Khansari-Zadeh & Billard 2011): GMR of `ẋ` on `x` from a GMM on
//!   `(x, ẋ)`, `f(x) = Σₖ hₖ(x)(Aₖx + bₖ)`, with the stability conditions
//!   `Aₖ + Aₖᵀ ≺ 0`, `bₖ = −Aₖx*` **enforced by the parameterisation**:
//!   `Aₖ = −(BₖBₖᵀ + εI) + (Sₖ − Sₖᵀ)`, and the joint covariance built as
//!   `Σẋx = AₖΣx`, `Σẋ = AₖΣxAₖᵀ + CₖCₖᵀ`, so every parameter vector is a valid
//!   GMM and a stable DS. Objective: the joint log-likelihood or the velocity
//!   MSE (the paper's two), minimised by L-BFGS from the unconstrained EM fit
//!   projected onto the constraints. (argmin's L-BFGS does not build for
//!   wasm32 here — its `rand` → `getrandom` needs a target cfg flag — so a
//!   small L-BFGS on nalgebra is in [`lbfgs`].)
//! - [`ClfDm`] (Khansari-Zadeh & Billard 2014, with a learned quadratic
//!   control Lyapunov function `V = x̃ᵀPx̃`, `x̃ = x − x*`): the accurate,
//!   unconstrained GMR, vanishing at `x*`, corrected only where it would not
//!   decrease `V` fast enough: `f = f̂ + u`, `u = −((∇Vᵀf̂ + γV)/‖∇V‖²)∇V`
//!   when `∇Vᵀf̂ + γV > 0`. **Guarantee**: `V̇ = ∇Vᵀf ≤ −γV` everywhere, so
//!   `V(t) ≤ V(0)e^{−γt}`: global exponential stability of `x*`. `P` is
//!   learned to make the demonstrations violate `V̇ < 0` as little as
//!   possible (which keeps the correction small).
//!
//! Both work in a normalised frame (`x*` at the origin, positions and
//! velocities divided by their spreads) and integrate with RK4 at a stated
//! step ([`Rollout`]).

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, Error, Result};
use crate::gmm::GmmParams;
use crate::trajectory::Stroke;

/// A time-invariant dynamical system with an attractor.
pub trait DynamicalSystem {
    fn dim(&self) -> usize;
    fn attractor(&self) -> &[f64];
    /// `ẋ` at `x` (in the demonstrations' units).
    fn velocity(&self, x: &[f64]) -> Vec<f64>;
}

/// Demonstrations prepared for a DS: positions and velocities (every
/// `subsample`-th sample), the common end point, the frame's scales.
#[derive(Clone, Debug, PartialEq)]
pub struct DsData {
    pub dim: usize,
    pub positions: Vec<DVector<f64>>,
    pub velocities: Vec<DVector<f64>>,
    pub attractor: DVector<f64>,
    /// How far the demos' ends lie from their mean (the largest), and the
    /// demos' extent (largest bounding-box side).
    pub end_spread: f64,
    pub extent: f64,
    pub demos: Vec<Stroke>,
    /// The demos' mean start and mean duration (what a reproduction starts
    /// from and takes).
    pub start: DVector<f64>,
    pub duration: f64,
    position_scale: f64,
    velocity_scale: f64,
}

/// Demos' ends may spread this much (share of their extent) and still
/// count as one attractor.
pub const END_TOLERANCE: f64 = 0.05;

impl DsData {
    pub fn new(demos: &[Stroke], subsample: usize) -> Result<Self> {
        let first = demos.first().ok_or(Error::NoDemonstrations)?;
        let dim = first.dim();
        let mut ends = DVector::zeros(dim);
        let (mut lo, mut hi) = (vec![f64::INFINITY; dim], vec![f64::NEG_INFINITY; dim]);
        for (i, d) in demos.iter().enumerate() {
            if d.dim() != dim {
                return Err(Error::DimensionMismatch {
                    expected: dim,
                    got: d.dim(),
                });
            }
            if d.len() < 3 {
                return Err(Error::invalid(
                    "demos",
                    format!(
                        "demo {} has {} samples; a DS needs at least 3 (for velocities)",
                        i + 1,
                        d.len()
                    ),
                ));
            }
            ensure_finite("DS demo", d.positions(), dim)?;
            ends += DVector::from_column_slice(d.point(d.len() - 1));
            for (k, (a, b)) in d.bounds().into_iter().enumerate() {
                lo[k] = lo[k].min(a);
                hi[k] = hi[k].max(b);
            }
        }
        let attractor = ends / demos.len() as f64;
        let extent = (0..dim).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
        if !(extent.is_finite() && extent > 0.0) {
            return Err(Error::invalid("demos", "the demos do not move"));
        }
        let end_spread = demos
            .iter()
            .map(|d| (DVector::from_column_slice(d.point(d.len() - 1)) - &attractor).norm())
            .fold(0.0, f64::max);
        if end_spread > END_TOLERANCE * extent {
            return Err(Error::invalid(
                "demos",
                format!(
                    "the demos do not end at a common point: their ends lie up to {end_spread:.3} \
                     from their mean ({:.1} % of the demos' extent, at most {:.0} %)",
                    100.0 * end_spread / extent,
                    100.0 * END_TOLERANCE
                ),
            ));
        }
        let mut positions = Vec::new();
        let mut velocities = Vec::new();
        for d in demos {
            let v = d.velocity()?;
            for i in (0..d.len()).step_by(subsample.max(1)) {
                positions.push(DVector::from_column_slice(d.point(i)));
                velocities.push(DVector::from_column_slice(&v[i * dim..(i + 1) * dim]));
            }
        }
        ensure_finite(
            "DS velocities",
            &velocities
                .iter()
                .flat_map(|v| v.iter().copied())
                .collect::<Vec<_>>(),
            dim,
        )?;
        let n = positions.len() as f64;
        let position_scale = (positions
            .iter()
            .map(|p| (p - &attractor).norm_squared())
            .sum::<f64>()
            / n)
            .sqrt()
            .max(f64::MIN_POSITIVE);
        let velocity_scale = (velocities.iter().map(|v| v.norm_squared()).sum::<f64>() / n)
            .sqrt()
            .max(f64::MIN_POSITIVE);
        let start = demos
            .iter()
            .map(|d| DVector::from_column_slice(d.point(0)))
            .fold(DVector::zeros(dim), |a, b| a + b)
            / demos.len() as f64;
        let duration = demos.iter().map(Stroke::duration).sum::<f64>() / demos.len() as f64;
        Ok(Self {
            dim,
            positions,
            velocities,
            attractor,
            end_spread,
            extent,
            start,
            duration,
            demos: demos.to_vec(),
            position_scale,
            velocity_scale,
        })
    }

    /// The normalised positions and velocities and the unconstrained EM
    /// fit of a `k`-component GMM on `(x, ẋ)` — where both models start.
    #[allow(clippy::type_complexity)]
    fn joint_gmm(
        &self,
        k: usize,
        seed: u64,
    ) -> Result<(Vec<DVector<f64>>, Vec<DVector<f64>>, crate::gmm::Gmm)> {
        let (x, v) = self.normalised();
        if x.len() < k {
            return Err(Error::TooManyComponents { k, n: x.len() });
        }
        let rows: Vec<f64> = x
            .iter()
            .zip(&v)
            .flat_map(|(p, q)| p.iter().chain(q.iter()).copied().collect::<Vec<_>>())
            .collect();
        let mut params = GmmParams::new(k);
        params.seed = seed;
        let gmm = params.fit(&rows, 2 * self.dim)?.model;
        Ok((x, v, gmm))
    }

    /// `(x − x*)/s_x` and `ẋ/s_v`, the frame the models are fitted in.
    fn normalised(&self) -> (Vec<DVector<f64>>, Vec<DVector<f64>>) {
        (
            self.positions
                .iter()
                .map(|p| (p - &self.attractor) / self.position_scale)
                .collect(),
            self.velocities
                .iter()
                .map(|v| v / self.velocity_scale)
                .collect(),
        )
    }
}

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
    prepared: Vec<(DMatrix<f64>, f64)>,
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
    fn new(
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
                    .ok_or_else(|| Error::Numerical("singular covariance".into()))?;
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
    fn activations(&self, x: &DVector<f64>) -> Vec<f64> {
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

    fn velocity(&self, x: &DVector<f64>) -> DVector<f64> {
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

// ---------------------------------------------------------------------------
// L-BFGS (two-loop recursion, Armijo backtracking)
// ---------------------------------------------------------------------------

/// Minimises `f` from `x0` with forward-difference gradients; returns the
/// minimiser, its value, and the iterations taken. Every accepted step
/// decreases `f` (Armijo), so the result is never worse than `x0`.
pub fn lbfgs(
    f: &dyn Fn(&DVector<f64>) -> f64,
    x0: DVector<f64>,
    max_iterations: usize,
    tolerance: f64,
) -> (DVector<f64>, f64, usize) {
    let gradient = |x: &DVector<f64>, fx: f64| {
        let mut g = DVector::zeros(x.len());
        let mut probe = x.clone();
        for i in 0..x.len() {
            let h = 1e-6 * x[i].abs().max(1.0);
            probe[i] = x[i] + h;
            g[i] = (f(&probe) - fx) / h;
            probe[i] = x[i];
        }
        g
    };
    let memory = 8;
    let mut x = x0;
    let mut fx = f(&x);
    if !fx.is_finite() {
        return (x, fx, 0);
    }
    let mut g = gradient(&x, fx);
    let mut history: Vec<(DVector<f64>, DVector<f64>, f64)> = Vec::new();
    for iteration in 0..max_iterations {
        // Two-loop recursion: d = −H g.
        let mut q = g.clone();
        let mut alphas = Vec::with_capacity(history.len());
        for (s, y, rho) in history.iter().rev() {
            let alpha = rho * s.dot(&q);
            q -= y * alpha;
            alphas.push(alpha);
        }
        if let Some((s, y, _)) = history.last() {
            q *= s.dot(y) / y.dot(y);
        }
        for ((s, y, rho), alpha) in history.iter().zip(alphas.iter().rev()) {
            let beta = rho * y.dot(&q);
            q += s * (alpha - beta);
        }
        let mut direction = -q;
        if direction.dot(&g) >= 0.0 {
            direction = -g.clone(); // not a descent direction: steepest descent
            history.clear();
        }
        let slope = direction.dot(&g);
        let mut step = 1.0;
        let mut accepted = None;
        for _ in 0..40 {
            let candidate = &x + &direction * step;
            let fc = f(&candidate);
            if fc.is_finite() && fc <= fx + 1e-4 * step * slope {
                accepted = Some((candidate, fc));
                break;
            }
            step *= 0.5;
        }
        let Some((next, f_next)) = accepted else {
            return (x, fx, iteration);
        };
        let g_next = gradient(&next, f_next);
        let s = &next - &x;
        let y = &g_next - &g;
        let sy = s.dot(&y);
        if sy > 1e-12 {
            history.push((s, y, 1.0 / sy));
            if history.len() > memory {
                history.remove(0);
            }
        }
        let improvement = fx - f_next;
        x = next;
        fx = f_next;
        g = g_next;
        if improvement <= tolerance * fx.abs().max(1e-12) || g.amax() < 1e-10 {
            return (x, fx, iteration + 1);
        }
    }
    (x, fx, max_iterations)
}

// ---------------------------------------------------------------------------
// SEDS
// ---------------------------------------------------------------------------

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
            return Err(Error::invalid(
                "k",
                format!("needs 1…50 components, got {}", self.k),
            ));
        }
        if !(1..=10_000).contains(&self.max_iterations) {
            return Err(Error::invalid("max_iterations", "must be 1…10 000"));
        }
        if !(self.tolerance.is_finite() && self.tolerance >= 0.0) {
            return Err(Error::invalid("tolerance", "must be finite and ≥ 0"));
        }
        Ok(())
    }

    /// Fits SEDS to `data`.
    pub fn fit(&self, data: &DsData) -> Result<SedsFit> {
        self.check()?;
        let (x, v, gmm) = data.joint_gmm(self.k, self.seed)?;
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
        let (theta, final_objective, iterations) =
            lbfgs(&objective, theta0, self.max_iterations, self.tolerance);
        let params = layout.decode(&theta)?;
        let mixture = params.mixture()?;
        let model = Seds {
            dim: d,
            attractor: data.attractor.iter().copied().collect(),
            start: data.start.iter().copied().collect(),
            duration: data.duration,
            position_scale: data.position_scale,
            velocity_scale: data.velocity_scale,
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
fn lower(values: &[f64], d: usize) -> DMatrix<f64> {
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
fn lower_entries(l: &DMatrix<f64>, out: &mut Vec<f64>) {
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
                Error::Numerical("a component's position covariance is singular".into())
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
            return Err(Error::Numerical("bad SEDS parameters".into()));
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
    pub dim: usize,
    pub attractor: Vec<f64>,
    /// The demos' mean start and duration.
    pub start: Vec<f64>,
    pub duration: f64,
    pub position_scale: f64,
    pub velocity_scale: f64,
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

    /// The same field with its attractor at `goal` (the field translates).
    pub fn moved_to(&self, goal: &[f64]) -> Result<Self> {
        check_point(goal, self.dim)?;
        Ok(Self {
            attractor: goal.to_vec(),
            ..self.clone()
        })
    }
}

/// `(x − x*)/s`: a point in a model's normalised frame.
fn normalise(x: &[f64], attractor: &[f64], scale: f64) -> DVector<f64> {
    DVector::from_iterator(
        attractor.len(),
        x.iter().zip(attractor).map(|(a, b)| (a - b) / scale),
    )
}

fn check_point(x: &[f64], dim: usize) -> Result<()> {
    if x.len() != dim {
        return Err(Error::DimensionMismatch {
            expected: dim,
            got: x.len(),
        });
    }
    ensure_finite("DS point", x, dim)
}

impl DynamicalSystem for Seds {
    fn dim(&self) -> usize {
        self.dim
    }

    fn attractor(&self) -> &[f64] {
        &self.attractor
    }

    fn velocity(&self, x: &[f64]) -> Vec<f64> {
        let xn = DVector::from_iterator(
            self.dim,
            x.iter()
                .zip(&self.attractor)
                .map(|(a, b)| (a - b) / self.position_scale),
        );
        (self.mixture.velocity(&xn) * self.velocity_scale)
            .iter()
            .copied()
            .collect()
    }
}

// ---------------------------------------------------------------------------
// CLF-DM: GMR + a learned quadratic control Lyapunov function
// ---------------------------------------------------------------------------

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
            return Err(Error::invalid(
                "k",
                format!("needs 1…50 components, got {}", self.k),
            ));
        }
        if !(self.decay_fraction.is_finite() && self.decay_fraction > 0.0) {
            return Err(Error::invalid("decay_fraction", "must be > 0"));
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
                Error::Numerical("a component's position covariance is singular".into())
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
            dim: d,
            attractor: data.attractor.iter().copied().collect(),
            start: data.start.iter().copied().collect(),
            duration: data.duration,
            position_scale: data.position_scale,
            velocity_scale: data.velocity_scale,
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
fn clf_matrix(theta: &[f64], d: usize) -> DMatrix<f64> {
    let l = lower(theta, d);
    let p = &l * l.transpose();
    let trace = p.trace().max(f64::MIN_POSITIVE);
    p * (d as f64 / trace)
}

/// A learned CLF-DM model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClfDm {
    pub dim: usize,
    pub attractor: Vec<f64>,
    /// The demos' mean start and duration.
    pub start: Vec<f64>,
    pub duration: f64,
    pub position_scale: f64,
    pub velocity_scale: f64,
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
        let xn = self.normalise(x);
        xn.dot(&(&self.p * &xn))
    }

    fn normalise(&self, x: &[f64]) -> DVector<f64> {
        normalise(x, &self.attractor, self.position_scale)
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
        let xn = self.normalise(x);
        let f = self.corrected(&xn);
        let g = (&self.p * &xn) * 2.0;
        g.dot(&f) + self.gamma * xn.dot(&(&self.p * &xn))
    }

    pub fn moved_to(&self, goal: &[f64]) -> Result<Self> {
        check_point(goal, self.dim)?;
        Ok(Self {
            attractor: goal.to_vec(),
            ..self.clone()
        })
    }
}

impl DynamicalSystem for ClfDm {
    fn dim(&self) -> usize {
        self.dim
    }

    fn attractor(&self) -> &[f64] {
        &self.attractor
    }

    fn velocity(&self, x: &[f64]) -> Vec<f64> {
        let xn = self.normalise(x);
        (self.corrected(&xn) * self.velocity_scale)
            .iter()
            .copied()
            .collect()
    }
}

// ---------------------------------------------------------------------------
// LPV-DS with a P-QLF (Figueroa & Billard 2018)
// ---------------------------------------------------------------------------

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
            return Err(Error::invalid(
                "max_k",
                format!("needs 1…50 components, got {}", self.max_k),
            ));
        }
        if !(self.margin.is_finite() && self.margin > 0.0 && self.margin < 1.0) {
            return Err(Error::invalid("margin", "must lie in (0, 1)"));
        }
        if !(1..=100_000).contains(&self.iterations) {
            return Err(Error::invalid("iterations", "must be 1…100000"));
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
        let gmm = crate::gmm::select_k_by_bic(&gmm_params, &rows, width)?
            .fit
            .model
            .marginal(&(0..d).collect::<Vec<_>>())?;
        let k = gmm.k();
        let p = learn_quadratic_lyapunov(&x, &v);
        let p_inverse = p
            .clone()
            .try_inverse()
            .ok_or_else(|| Error::Numerical("the Lyapunov matrix is singular".into()))?;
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
            return Err(Error::Numerical(
                "the demos' velocities give no least-squares problem".into(),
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
        for _ in 0..self.iterations {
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
            dim: d,
            attractor: data.attractor.iter().copied().collect(),
            start: data.start.iter().copied().collect(),
            duration: data.duration,
            position_scale: data.position_scale,
            velocity_scale: data.velocity_scale,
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
fn learn_quadratic_lyapunov(x: &[DVector<f64>], v: &[DVector<f64>]) -> DMatrix<f64> {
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
    pub dim: usize,
    pub attractor: Vec<f64>,
    pub start: Vec<f64>,
    pub duration: f64,
    pub position_scale: f64,
    pub velocity_scale: f64,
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
        let xn = self.normalise(x);
        xn.dot(&(&self.p * &xn))
    }

    /// `V̇` at `x` (normalised frame; < 0 away from x*).
    pub fn lyapunov_rate(&self, x: &[f64]) -> f64 {
        let xn = self.normalise(x);
        let f = self.mixture.velocity(&xn);
        2.0 * (&self.p * &xn).dot(&f)
    }

    fn normalise(&self, x: &[f64]) -> DVector<f64> {
        normalise(x, &self.attractor, self.position_scale)
    }

    pub fn moved_to(&self, goal: &[f64]) -> Result<Self> {
        check_point(goal, self.dim)?;
        Ok(Self {
            attractor: goal.to_vec(),
            ..self.clone()
        })
    }

    /// Shapes, finiteness, P ≻ 0 and every `AₖᵀP + PAₖ ≺ 0`: a file that
    /// breaks the guarantee is refused.
    pub fn validate(&self) -> Result<()> {
        let d = self.dim;
        if d == 0
            || self.attractor.len() != d
            || self.start.len() != d
            || self.p.shape() != (d, d)
            || self.mixture.means.first().map_or(0, DVector::len) != d
        {
            return Err(Error::invalid("LPV-DS", "parts of different dimensions"));
        }
        let scalars = [
            self.duration,
            self.position_scale,
            self.velocity_scale,
            self.objective,
            self.initial_objective,
        ];
        ensure_finite("LPV-DS", &scalars, 1)?;
        ensure_finite("LPV-DS", &self.attractor, 1)?;
        ensure_finite("LPV-DS", &self.start, 1)?;
        ensure_finite("LPV-DS", self.p.as_slice(), 1)?;
        if !(self.position_scale > 0.0 && self.velocity_scale > 0.0 && self.duration >= 0.0) {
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

impl DynamicalSystem for LpvDs {
    fn dim(&self) -> usize {
        self.dim
    }

    fn attractor(&self) -> &[f64] {
        &self.attractor
    }

    fn velocity(&self, x: &[f64]) -> Vec<f64> {
        let xn = self.normalise(x);
        (self.mixture.velocity(&xn) * self.velocity_scale)
            .iter()
            .copied()
            .collect()
    }
}

// ---------------------------------------------------------------------------
// Streamlines (for drawing a 2-D field)
// ---------------------------------------------------------------------------

/// One streamline of a 2-D field: points along it and the field's speed at
/// each.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Streamline {
    pub points: Vec<[f64; 2]>,
    pub speeds: Vec<f64>,
}

/// Level sets `V = c` of a quadratic Lyapunov function `V(x) = (x − a)ᵀ
/// M (x − a)` in 2-D (`M` symmetric positive definite: LPV-DS's `P`,
/// SEDS's identity), as closed polylines of `points + 1` vertices: `levels`
/// values `cᵢ = top · (i/levels)²`, `top` the largest `V` on `reach`
/// (none when that is not positive). Each vertex is `a + Σₖ √(c/λₖ) uₖ
/// vₖ` over `M`'s eigenpairs `(λₖ, vₖ)`, `u` on the unit circle, so `V`
/// equals `c` on it.
pub fn quadratic_level_sets(
    m: &DMatrix<f64>,
    attractor: [f64; 2],
    reach: &[[f64; 2]],
    levels: usize,
    points: usize,
) -> Vec<Vec<[f64; 2]>> {
    if m.shape() != (2, 2) || points == 0 {
        return Vec::new();
    }
    let value = |p: &[f64; 2]| {
        let d = DVector::from_vec(vec![p[0] - attractor[0], p[1] - attractor[1]]);
        d.dot(&(m * &d))
    };
    let top = reach.iter().map(value).fold(0.0, f64::max);
    if !(top.is_finite() && top > 0.0) {
        return Vec::new();
    }
    let eigen = m.clone().symmetric_eigen();
    (1..=levels)
        .map(|i| {
            let c = top * (i as f64 / levels as f64).powi(2);
            (0..=points)
                .map(|j| {
                    let theta = std::f64::consts::TAU * j as f64 / points as f64;
                    let u = [theta.cos(), theta.sin()];
                    let mut p = attractor;
                    for k in 0..2 {
                        let radius = (c / eigen.eigenvalues[k].max(1e-300)).sqrt();
                        for r in 0..2 {
                            p[r] += eigen.eigenvectors[(r, k)] * radius * u[k];
                        }
                    }
                    p
                })
                .collect()
        })
        .collect()
}

/// Streamlines of a 2-D field from a `grid × grid` lattice of seeds over
/// the box `lo…hi`: each followed downstream in steps of 1/300 of the box's
/// larger side (midpoint rule on the unit direction — the path, not the
/// timing, is what is drawn) until it leaves the box, reaches the
/// attractor (within one step), takes `max_steps`, or comes within half a
/// seed spacing of a line traced before it. That last rule is Jobard &
/// Lefer's (1997) for evenly spaced streamlines: in a field that converges
/// to one point every line would otherwise retrace its neighbours' path
/// to the attractor, and the picture would cost `grid²` full lines. A
/// seed already that close to a line starts none.
pub fn streamlines(
    ds: &dyn DynamicalSystem,
    lo: [f64; 2],
    hi: [f64; 2],
    grid: usize,
    max_steps: usize,
) -> Result<Vec<Streamline>> {
    if ds.dim() != 2 {
        return Err(Error::DimensionMismatch {
            expected: 2,
            got: ds.dim(),
        });
    }
    let size = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    if !(size.is_finite() && size > 0.0) || grid == 0 || grid > 200 {
        return Err(Error::invalid(
            "streamlines",
            "needs a box of positive finite size and 1…200 seeds a side",
        ));
    }
    let step = size / 300.0;
    let attractor = [ds.attractor()[0], ds.attractor()[1]];
    let direction = |p: [f64; 2]| -> Option<([f64; 2], f64)> {
        let v = ds.velocity(&p);
        let speed = v[0].hypot(v[1]);
        (speed.is_finite() && speed > 0.0).then(|| ([v[0] / speed, v[1] / speed], speed))
    };
    let inside = |p: [f64; 2]| p[0] >= lo[0] && p[0] <= hi[0] && p[1] >= lo[1] && p[1] <= hi[1];
    let mut taken = Occupancy::new(lo, hi, 0.5 * size / grid as f64);
    let mut lines = Vec::with_capacity(grid * grid);
    for i in 0..grid {
        for j in 0..grid {
            let mut p = [
                lo[0] + (hi[0] - lo[0]) * (i as f64 + 0.5) / grid as f64,
                lo[1] + (hi[1] - lo[1]) * (j as f64 + 0.5) / grid as f64,
            ];
            let id = lines.len() + 1;
            if taken.near_other(p, id) {
                continue;
            }
            let mut line = Streamline::default();
            for _ in 0..max_steps {
                let Some((d, speed)) = direction(p) else {
                    break;
                };
                line.points.push(p);
                line.speeds.push(speed);
                taken.mark(p, id);
                let mid = [p[0] + 0.5 * step * d[0], p[1] + 0.5 * step * d[1]];
                let Some((dm, _)) = direction(mid) else {
                    break;
                };
                p = [p[0] + step * dm[0], p[1] + step * dm[1]];
                if !inside(p) || (p[0] - attractor[0]).hypot(p[1] - attractor[1]) < step {
                    break;
                }
                if taken.near_other(p, id) {
                    // Joined to the line it met, so the two read as one.
                    line.points.push(p);
                    line.speeds.push(speed);
                    break;
                }
            }
            match line.points.as_slice() {
                // A lone point is not drawn, so it keeps no one apart.
                [only] => taken.unmark_last(*only),
                [] => {}
                _ => lines.push(line),
            }
        }
    }
    Ok(lines)
}

/// The points of the streamlines traced so far, bucketed in a grid of
/// cells one separation wide, for [`streamlines`]' separation test.
struct Occupancy {
    lo: [f64; 2],
    cell: f64,
    /// Cells a side in x and y.
    cols: usize,
    rows: usize,
    /// The separation: points closer than this to another line's point
    /// count as near.
    separation: f64,
    /// Each cell's points (their line), to test the distance exactly.
    points: Vec<Vec<([f64; 2], usize)>>,
}

impl Occupancy {
    fn new(lo: [f64; 2], hi: [f64; 2], separation: f64) -> Self {
        let cell = separation;
        let cols = (((hi[0] - lo[0]) / cell).ceil() as usize).clamp(1, 4096);
        let rows = (((hi[1] - lo[1]) / cell).ceil() as usize).clamp(1, 4096);
        Self {
            lo,
            cell,
            cols,
            rows,
            separation,
            points: vec![Vec::new(); cols * rows],
        }
    }

    fn cell_of(&self, p: [f64; 2]) -> (usize, usize) {
        let c = ((p[0] - self.lo[0]) / self.cell).floor().max(0.0) as usize;
        let r = ((p[1] - self.lo[1]) / self.cell).floor().max(0.0) as usize;
        (c.min(self.cols - 1), r.min(self.rows - 1))
    }

    fn mark(&mut self, p: [f64; 2], line: usize) {
        let (c, r) = self.cell_of(p);
        self.points[r * self.cols + c].push((p, line));
    }

    /// Takes back the last point marked at `p`.
    fn unmark_last(&mut self, p: [f64; 2]) {
        let (c, r) = self.cell_of(p);
        self.points[r * self.cols + c].pop();
    }

    /// Whether a point of another line than `line` lies within the
    /// separation of `p` (the cells around `p`'s, as the cells are one
    /// separation wide).
    fn near_other(&self, p: [f64; 2], line: usize) -> bool {
        let (c, r) = self.cell_of(p);
        for rr in r.saturating_sub(1)..=(r + 1).min(self.rows - 1) {
            for cc in c.saturating_sub(1)..=(c + 1).min(self.cols - 1) {
                let close = self.points[rr * self.cols + cc].iter().any(|(q, other)| {
                    *other != line && (q[0] - p[0]).hypot(q[1] - p[1]) < self.separation
                });
                if close {
                    return true;
                }
            }
        }
        false
    }
}

// ---------------------------------------------------------------------------
// Rollouts
// ---------------------------------------------------------------------------

/// How a DS is integrated: classic RK4, one output sample every `dt`
/// seconds (with adaptive sub-steps, by step doubling, where the field is
/// stiff), until within `stop_distance` of the attractor or `max_steps`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rollout {
    pub dt: f64,
    pub max_steps: usize,
    /// Stop within this distance of the attractor…
    pub stop_distance: f64,
    /// …or once the field's speed falls to this (0: never; ds-opt stops
    /// its LASA rollouts at 0.1 mm/s).
    pub stop_speed: f64,
}

/// The most steps a rollout may take.
pub const MAX_ROLLOUT_STEPS: usize = 200_000;

/// RK4 evaluations a rollout may spend per output step on average: the
/// adaptive sub-steps (up to 4096 each) of a field stiff everywhere would
/// otherwise cost `4096 × 3` evaluations a step; past this the rollout is
/// an error ("too stiff"), not a frozen page.
pub const RK4_PER_STEP: usize = 64;

impl Rollout {
    /// Integrates from `start`; `perturb(step, x)` may move the state (a
    /// push mid-rollout).
    pub fn run(
        &self,
        ds: &dyn DynamicalSystem,
        start: &[f64],
        mut perturb: impl FnMut(usize, &mut Vec<f64>),
    ) -> Result<Stroke> {
        let d = ds.dim();
        check_point(start, d)?;
        if !(self.dt.is_finite() && self.dt > 0.0) || self.max_steps > MAX_ROLLOUT_STEPS {
            return Err(Error::invalid(
                "rollout",
                format!("dt must be > 0 and at most {MAX_ROLLOUT_STEPS} steps"),
            ));
        }
        let attractor = ds.attractor().to_vec();
        let mut x = start.to_vec();
        let mut times = vec![0.0];
        let mut positions = x.clone();
        let rk4 = |x: &[f64], h: f64| -> Vec<f64> {
            let add = |x: &[f64], k: &[f64], h: f64| -> Vec<f64> {
                x.iter().zip(k).map(|(a, b)| a + h * b).collect()
            };
            let k1 = ds.velocity(x);
            let k2 = ds.velocity(&add(x, &k1, h / 2.0));
            let k3 = ds.velocity(&add(x, &k2, h / 2.0));
            let k4 = ds.velocity(&add(x, &k3, h));
            (0..d)
                .map(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
                .collect()
        };
        // Sub-steps per output step, adapted by step doubling: one step of
        // h against two of h/2 agree to 1e-6 of the distance to the
        // attractor (a stiff field is integrated finely, not blown up).
        let mut substeps: usize = 1;
        let budget = RK4_PER_STEP * self.max_steps.max(1);
        let mut spent = 0usize;
        // The error is judged against the distance still to go, but never
        // finer than a millionth of where the rollout started.
        let floor = x
            .iter()
            .zip(&attractor)
            .map(|(a, b)| (a - b).abs())
            .fold(self.stop_distance, f64::max)
            * 1e-6;
        for step in 1..=self.max_steps {
            loop {
                spent += 2 + substeps;
                if spent > budget {
                    return Err(Error::Numerical(format!(
                        "the field is too stiff to integrate: {budget} RK4 steps were not enough for {step} of {} steps",
                        self.max_steps
                    )));
                }
                let h = self.dt / substeps as f64;
                let whole = rk4(&x, h);
                let halves = rk4(&rk4(&x, h / 2.0), h / 2.0);
                let scale = x
                    .iter()
                    .zip(&attractor)
                    .map(|(a, b)| (a - b).abs())
                    .fold(floor.max(1e-300), f64::max);
                let error = whole
                    .iter()
                    .zip(&halves)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                if error <= 1e-6 * scale || substeps >= 4096 {
                    x = halves;
                    for _ in 1..substeps {
                        x = rk4(&x, h);
                    }
                    if error < 1e-9 * scale && substeps > 1 {
                        substeps /= 2;
                    }
                    break;
                }
                substeps *= 2;
            }
            perturb(step, &mut x);
            if x.iter().any(|v| !v.is_finite()) {
                return Err(Error::Numerical("the rollout diverged".into()));
            }
            times.push(step as f64 * self.dt);
            positions.extend_from_slice(&x);
            let distance: f64 = x
                .iter()
                .zip(&attractor)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt();
            if distance <= self.stop_distance
                || (self.stop_speed > 0.0
                    && ds.velocity(&x).iter().map(|v| v * v).sum::<f64>().sqrt() <= self.stop_speed)
            {
                break;
            }
        }
        Stroke::new(d, times, positions)
    }
}

// ---------------------------------------------------------------------------
// The movement-model interface (crate::movement)
// ---------------------------------------------------------------------------

/// A DS reproduction: from the start (the demos' mean, or the one asked
/// for) towards the attractor (moved to the goal asked for), `samples`
/// samples over the demos' mean duration × `duration_scale`, then on for up
/// to `horizon` durations until it settles.
fn reproduce_ds(
    ds: &dyn DynamicalSystem,
    start: &[f64],
    duration: f64,
    config: &crate::movement::Reproduce,
) -> Result<crate::movement::Reproduction> {
    config.check()?;
    let start = config.start.clone().unwrap_or_else(|| start.to_vec());
    let dt = duration / (config.samples - 1) as f64;
    let steps = ((config.samples - 1) as f64 * config.horizon.max(1.0)).ceil() as usize;
    let rollout = Rollout {
        dt,
        max_steps: steps.min(MAX_ROLLOUT_STEPS),
        stop_distance: 0.0,
        stop_speed: 0.0,
    }
    .run(ds, &start, |_, _| {})?;
    // The field has no clock: a slower reproduction is the same path with
    // stretched time.
    let times = rollout
        .times()
        .iter()
        .map(|t| t * config.duration_scale)
        .collect();
    let trajectory = Stroke::new(ds.dim(), times, rollout.positions().to_vec())?;
    Ok(crate::movement::Reproduction {
        movement_samples: config.samples.min(trajectory.len()),
        trajectory,
        covariances: None,
        random: Vec::new(),
    })
}

macro_rules! ds_movement_model {
    ($model:ty, $params:ty) => {
        impl crate::movement::Imitate for $params {
            type Model = $model;

            /// From the aligned demos (every second sample).
            fn imitate(&self, demos: &[Stroke], _reference: usize) -> Result<$model> {
                let data = DsData::new(demos, 2)?;
                Ok(self.fit(&data)?.into())
            }
        }

        impl crate::movement::MovementModel for $model {
            fn as_any(&self) -> &dyn std::any::Any {
                self
            }

            fn dim(&self) -> usize {
                self.dim
            }

            fn start_goal(&self) -> Option<(Vec<f64>, Vec<f64>)> {
                Some((self.start.clone(), self.attractor.clone()))
            }

            fn reproduce(
                &self,
                config: &crate::movement::Reproduce,
            ) -> Result<crate::movement::Reproduction> {
                let moved;
                let ds: &$model = match &config.goal {
                    Some(goal) => {
                        moved = self.moved_to(goal)?;
                        &moved
                    }
                    None => self,
                };
                reproduce_ds(ds, &self.start, self.duration, config)
            }
        }
    };
}

impl From<SedsFit> for Seds {
    fn from(fit: SedsFit) -> Self {
        fit.model
    }
}

ds_movement_model!(Seds, SedsParams);
ds_movement_model!(ClfDm, ClfDmParams);
ds_movement_model!(LpvDs, LpvDsParams);
