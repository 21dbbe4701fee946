//! Discrete dynamic movement primitives (Ijspeert et al. 2013), several
//! degrees of freedom sharing one canonical system:
//!
//! - canonical system `τ ṡ = −α_s s`, `s(0) = 1`;
//! - transformation system `τ v̇ = K (g − x) − D v + A f(s)`, `τ ẋ = v`,
//!   with `K = α_z β_z`, `D = α_z` (critically damped for `β_z = α_z / 4`);
//! - forcing term `f(s) = Σ ψᵢ(s) wᵢ s / Σ ψᵢ(s)` with Gaussian basis
//!   functions `ψᵢ = exp(−hᵢ (s − cᵢ)²)` whose centres are spaced evenly in
//!   *time* (`cᵢ = exp(−α_s tᵢ)`) and widths `hᵢ = 1 / (cᵢ₊₁ − cᵢ)²`.
//!
//! Two amplitude scalings ([`Scaling`]): the classic `A = g − x₀` (the
//! forcing term grows with the movement's amplitude; a demo with start =
//! goal cannot be learned and a goal moved toward the start shrinks it), and
//! Hoffmann et al. 2009 / Pastor et al. 2009
//! `τ v̇ = K (g − x) − D v − K (g − x₀) s + K f(s)`, which stays well
//! behaved when `g ≈ x₀` and when the goal moves.
//!
//! [`DmpGmr`] is the paper's method (Li et al. 2018): forcing-term targets of
//! several DTW-aligned demos, a GMM on `(t/τ, f)`, and GMR as the forcing
//! function.

use serde::{Deserialize, Serialize};

use crate::error::{check_basis_count, ensure_finite, Error, Result};
use crate::gmm::{Gmm, GmmParams};
use crate::trajectory::Stroke;

/// How the forcing term is scaled to a new start and goal.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Scaling {
    /// `A = g − x₀` (Ijspeert et al. 2013).
    Classic,
    /// Hoffmann et al. 2009: no `(g − x₀)` factor; safe for `g ≈ x₀`.
    #[default]
    Hoffmann,
}

/// How the weights are learned from the forcing-term target.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Regression {
    /// Locally weighted regression, one weight per basis (Ijspeert 2013).
    Lwr,
    /// Global least squares over all basis functions (ridge 1e-10).
    #[default]
    LeastSquares,
}

/// DMP hyper-parameters; checked before fitting.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DmpParams {
    /// Basis functions per degree of freedom.
    pub n_basis: usize,
    /// Spring-damper gain `α_z` (`D = α_z`, `K = α_z β_z`).
    pub alpha_z: f64,
    /// `β_z`; `α_z / 4` is critically damped.
    pub beta_z: f64,
    /// Canonical decay `α_s`: `s(τ) = exp(−α_s)`.
    pub alpha_s: f64,
    pub scaling: Scaling,
    pub regression: Regression,
}

impl Default for DmpParams {
    fn default() -> Self {
        Self::new(30)
    }
}

impl DmpParams {
    /// `α_z = 25`, `β_z = α_z / 4`, `α_s = ln 100` (the phase falls to 1% at
    /// `t = τ`), Hoffmann scaling, least squares.
    pub fn new(n_basis: usize) -> Self {
        Self {
            n_basis,
            alpha_z: 25.0,
            beta_z: 6.25,
            alpha_s: 100f64.ln(),
            scaling: Scaling::Hoffmann,
            regression: Regression::LeastSquares,
        }
    }

    pub fn scaling(mut self, scaling: Scaling) -> Self {
        self.scaling = scaling;
        self
    }

    pub fn regression(mut self, regression: Regression) -> Self {
        self.regression = regression;
        self
    }

    pub fn check(&self) -> Result<()> {
        check_basis_count(self.n_basis)?;
        for (name, v) in [
            ("alpha_z", self.alpha_z),
            ("beta_z", self.beta_z),
            ("alpha_s", self.alpha_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::invalid(
                    name,
                    format!("must be finite and > 0, got {v}"),
                ));
            }
        }
        Ok(())
    }

    fn stiffness(&self) -> f64 {
        self.alpha_z * self.beta_z
    }

    /// Basis centres (evenly spaced in time over `[0, τ]`) and widths.
    fn basis(&self) -> (Vec<f64>, Vec<f64>) {
        let n = self.n_basis;
        let centers: Vec<f64> = (0..n)
            .map(|i| (-self.alpha_s * i as f64 / (n - 1) as f64).exp())
            .collect();
        let mut widths: Vec<f64> = centers
            .windows(2)
            .map(|w| 1.0 / (w[1] - w[0]).powi(2))
            .collect();
        widths.push(*widths.last().unwrap_or(&1.0));
        (centers, widths)
    }

    /// The forcing term a demonstration needs: `(phase per sample,
    /// target per DOF per sample)` — what the weights are fitted to.
    pub fn forcing_target(&self, demo: &Stroke) -> Result<(Vec<f64>, Vec<Vec<f64>>)> {
        self.check()?;
        let target = ForcingTarget::new(self, demo)?;
        Ok((target.phase, target.values))
    }

    /// Learns a DMP from one demonstration (times in seconds, `dim` DOFs).
    pub fn fit(&self, demo: &Stroke) -> Result<Dmp> {
        self.check()?;
        let target = ForcingTarget::new(self, demo)?;
        let (centers, widths) = self.basis();
        let d = demo.dim();
        let mut weights = vec![0.0; d * self.n_basis];
        for k in 0..d {
            let w = regress(self, &centers, &widths, &target.phase, &target.values[k])?;
            weights[k * self.n_basis..(k + 1) * self.n_basis].copy_from_slice(&w);
        }
        Ok(Dmp {
            params: self.clone(),
            dim: d,
            centers,
            widths,
            weights,
            tau: target.tau,
            start: target.start,
            goal: target.goal,
        })
    }
}

/// The forcing term a demonstration needs, per DOF, at each sample.
struct ForcingTarget {
    tau: f64,
    start: Vec<f64>,
    goal: Vec<f64>,
    /// Phase `s(t)` per sample.
    phase: Vec<f64>,
    /// `values[k][t]`: target for DOF `k`.
    values: Vec<Vec<f64>>,
}

impl ForcingTarget {
    fn new(params: &DmpParams, demo: &Stroke) -> Result<Self> {
        if demo.len() < 3 {
            return Err(Error::TooFewSamples {
                needed: 3,
                got: demo.len(),
            });
        }
        let tau = demo.duration();
        if tau.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return Err(Error::invalid("demonstration", "has zero duration"));
        }
        let d = demo.dim();
        let vel = demo.velocity()?;
        let acc = demo.acceleration()?;
        let start = demo.point(0).to_vec();
        let goal = demo.point(demo.len() - 1).to_vec();
        let t0 = demo.start_time();
        let phase: Vec<f64> = demo
            .times()
            .iter()
            .map(|t| (-params.alpha_s * (t - t0) / tau).exp())
            .collect();
        let (k_gain, d_gain) = (params.stiffness(), params.alpha_z);
        let bounds = demo.bounds();
        let mut values = vec![Vec::with_capacity(demo.len()); d];
        for (k, target) in values.iter_mut().enumerate() {
            let amplitude = goal[k] - start[k];
            let extent = (bounds[k].1 - bounds[k].0).max(f64::MIN_POSITIVE);
            if params.scaling == Scaling::Classic && amplitude.abs() < 1e-9 * extent.max(1.0) {
                return Err(Error::invalid(
                    "scaling",
                    format!(
                        "degree of freedom {k} starts where it ends, so the classic (g − x₀) scaling \
                         cannot learn it; use Scaling::Hoffmann"
                    ),
                ));
            }
            for i in 0..demo.len() {
                let (y, yd, ydd) = (demo.point(i)[k], vel[i * d + k], acc[i * d + k]);
                // τ v̇ + D v − K (g − y), with v = τ ẏ.
                let spring = tau * tau * ydd + d_gain * tau * yd - k_gain * (goal[k] - y);
                target.push(match params.scaling {
                    Scaling::Classic => spring / amplitude,
                    Scaling::Hoffmann => (spring + k_gain * amplitude * phase[i]) / k_gain,
                });
            }
        }
        ensure_finite("DMP forcing target", &values.concat(), 1)?;
        Ok(Self {
            tau,
            start,
            goal,
            phase,
            values,
        })
    }
}

/// Exponents beyond this give basis values below e^-40 ≈ 4e-18: treated as 0.
const NEGLIGIBLE_EXPONENT: f64 = 40.0;

/// `ψᵢ(s) s / Σ ψ` for every basis: the features the weights multiply.
/// Returns the range of basis indices that are not negligible (the basis is
/// local, so most exps are skipped).
fn features(centers: &[f64], widths: &[f64], s: f64, out: &mut [f64]) -> std::ops::Range<usize> {
    let mut sum = 0.0;
    let (mut lo, mut hi) = (usize::MAX, 0);
    for (i, ((o, c), h)) in out.iter_mut().zip(centers).zip(widths).enumerate() {
        let exponent = h * (s - c) * (s - c);
        *o = if exponent < NEGLIGIBLE_EXPONENT {
            lo = lo.min(i);
            hi = i + 1;
            (-exponent).exp()
        } else {
            0.0
        };
        sum += *o;
    }
    let scale = if sum > 1e-300 { s / sum } else { 0.0 };
    out.iter_mut().for_each(|o| *o *= scale);
    if lo == usize::MAX {
        0..0
    } else {
        lo..hi
    }
}

fn regress(
    params: &DmpParams,
    centers: &[f64],
    widths: &[f64],
    phase: &[f64],
    target: &[f64],
) -> Result<Vec<f64>> {
    let n = centers.len();
    match params.regression {
        Regression::Lwr => Ok((0..n)
            .map(|i| {
                let (mut num, mut den) = (0.0, 0.0);
                for (s, f) in phase.iter().zip(target) {
                    let psi = (-widths[i] * (s - centers[i]).powi(2)).exp();
                    num += s * psi * f;
                    den += s * s * psi;
                }
                if den > 1e-300 {
                    num / den
                } else {
                    0.0
                }
            })
            .collect()),
        Regression::LeastSquares => {
            let mut ata = nalgebra::DMatrix::<f64>::zeros(n, n);
            let mut atb = nalgebra::DVector::<f64>::zeros(n);
            let mut row = vec![0.0; n];
            for (s, f) in phase.iter().zip(target) {
                let active = features(centers, widths, *s, &mut row);
                for a in active.clone() {
                    atb[a] += row[a] * f;
                    for b in active.clone() {
                        ata[(a, b)] += row[a] * row[b];
                    }
                }
            }
            let ridge = 1e-10 * ata.trace().max(1e-300) / n as f64;
            for a in 0..n {
                ata[(a, a)] += ridge;
            }
            ata.cholesky()
                .map(|c| c.solve(&atb).as_slice().to_vec())
                .ok_or_else(|| Error::Numerical("DMP least squares is singular".into()))
        }
    }
}

/// A new start, goal and duration for a rollout (`None`: as demonstrated).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DmpConfig {
    pub start: Option<Vec<f64>>,
    pub goal: Option<Vec<f64>>,
    /// Duration `τ` in seconds.
    pub tau: Option<f64>,
    /// Output sample step in seconds (default `τ / 200`).
    pub dt: Option<f64>,
    /// Roll out for this many `τ` (default 1; more lets it settle at the goal).
    pub horizon: Option<f64>,
}

/// A learned DMP.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dmp {
    pub params: DmpParams,
    pub dim: usize,
    pub centers: Vec<f64>,
    pub widths: Vec<f64>,
    /// Row-major `(dim × n_basis)`.
    pub weights: Vec<f64>,
    /// Demonstrated duration, start and goal.
    pub tau: f64,
    pub start: Vec<f64>,
    pub goal: Vec<f64>,
}

impl Dmp {
    /// The forcing term of DOF `k` at phase `s`.
    pub fn forcing(&self, k: usize, s: f64) -> f64 {
        let n = self.params.n_basis;
        let mut f = vec![0.0; n];
        let active = features(&self.centers, &self.widths, s, &mut f);
        active.map(|i| f[i] * self.weights[k * n + i]).sum()
    }

    /// Basis activations `ψᵢ(s)` (for plots).
    pub fn activations(&self, s: f64) -> Vec<f64> {
        self.centers
            .iter()
            .zip(&self.widths)
            .map(|(c, h)| (-h * (s - c) * (s - c)).exp())
            .collect()
    }

    /// Integrates the DMP from `config` (defaults: as demonstrated).
    pub fn rollout(&self, config: &DmpConfig) -> Result<Stroke> {
        let n = self.params.n_basis;
        let mut scratch = vec![0.0; n];
        let forcing = |s: f64, f: &mut [f64]| {
            let active = features(&self.centers, &self.widths, s, &mut scratch);
            for (k, fk) in f.iter_mut().enumerate() {
                *fk = active
                    .clone()
                    .map(|i| scratch[i] * self.weights[k * n + i])
                    .sum();
            }
        };
        integrate(
            &self.params,
            self.dim,
            &self.start,
            &self.goal,
            self.tau,
            config,
            forcing,
        )
    }
}

/// Checks a rollout configuration and integrates the transformation system
/// with `forcing(s, f)` filling the forcing term of every DOF (semi-implicit
/// Euler with sub-steps).
fn integrate(
    params: &DmpParams,
    dim: usize,
    demo_start: &[f64],
    demo_goal: &[f64],
    demo_tau: f64,
    config: &DmpConfig,
    mut forcing: impl FnMut(f64, &mut [f64]),
) -> Result<Stroke> {
    let start = config.start.clone().unwrap_or_else(|| demo_start.to_vec());
    let goal = config.goal.clone().unwrap_or_else(|| demo_goal.to_vec());
    for (name, v) in [("start", &start), ("goal", &goal)] {
        if v.len() != dim {
            return Err(Error::DimensionMismatch {
                expected: dim,
                got: v.len(),
            });
        }
        ensure_finite(name, v, dim)?;
    }
    let tau = config.tau.unwrap_or(demo_tau);
    if !(tau.is_finite() && tau > 0.0) {
        return Err(Error::invalid(
            "tau",
            format!("the duration must be > 0, got {tau}"),
        ));
    }
    let dt = config.dt.unwrap_or(tau / 200.0);
    let horizon = config.horizon.unwrap_or(1.0);
    if !(dt.is_finite() && dt > 0.0 && horizon.is_finite() && horizon > 0.0) {
        return Err(Error::invalid("dt", "dt and horizon must be > 0"));
    }
    let steps = ((horizon * tau / dt).round() as usize).clamp(1, 1_000_000);
    let (k_gain, d_gain) = (params.stiffness(), params.alpha_z);
    // Sub-steps keep h·ω ≤ 0.05 for the spring's natural frequency
    // ω = √K / τ (semi-implicit Euler is then accurate to well under 1%).
    let omega = k_gain.sqrt() / tau;
    let substeps = ((dt * omega / 0.05).ceil() as usize).clamp(1, 1000);
    let h = dt / substeps as f64;
    let mut f = vec![0.0; dim];
    let mut x = start.clone();
    let mut v = vec![0.0; dim];
    let mut s = 1.0f64;
    let mut times = Vec::with_capacity(steps + 1);
    let mut positions = Vec::with_capacity((steps + 1) * dim);
    times.push(0.0);
    positions.extend_from_slice(&x);
    for step in 0..steps {
        for _ in 0..substeps {
            forcing(s, &mut f);
            for k in 0..dim {
                let f = f[k];
                let accel = match params.scaling {
                    Scaling::Classic => {
                        k_gain * (goal[k] - x[k]) - d_gain * v[k] + (goal[k] - start[k]) * f
                    }
                    Scaling::Hoffmann => {
                        k_gain * (goal[k] - x[k])
                            - d_gain * v[k]
                            - k_gain * (goal[k] - start[k]) * s
                            + k_gain * f
                    }
                };
                // Semi-implicit Euler: velocity first.
                v[k] += accel / tau * h;
                x[k] += v[k] / tau * h;
            }
            s -= params.alpha_s * s / tau * h;
        }
        times.push((step + 1) as f64 * dt);
        positions.extend_from_slice(&x);
    }
    ensure_finite("DMP rollout", &positions, dim)?;
    Stroke::new(dim, times, positions)
}

/// One DMP whose forcing function is GMR on a GMM fitted to the forcing
/// targets of several aligned demonstrations (Li et al. 2018).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DmpGmr {
    pub params: DmpParams,
    pub dim: usize,
    /// GMM on rows `(t / τ, f₁, …, f_D)`.
    pub gmm: Gmm,
    /// Mean start, goal and the duration of the demonstrations.
    pub tau: f64,
    pub start: Vec<f64>,
    pub goal: Vec<f64>,
}

impl DmpGmr {
    /// Fits from DTW-aligned demonstrations (same length and time base).
    pub fn fit(params: &DmpParams, gmm: &GmmParams, demos: &[Stroke]) -> Result<Self> {
        params.check()?;
        let first = demos.first().ok_or(Error::NoDemonstrations)?;
        let d = first.dim();
        let mut rows = Vec::new();
        let mut start = vec![0.0; d];
        let mut goal = vec![0.0; d];
        let mut tau = 0.0;
        for demo in demos {
            if demo.dim() != d {
                return Err(Error::DimensionMismatch {
                    expected: d,
                    got: demo.dim(),
                });
            }
            let target = ForcingTarget::new(params, demo)?;
            let t0 = demo.start_time();
            for (i, t) in demo.times().iter().enumerate() {
                rows.push((t - t0) / target.tau);
                rows.extend(target.values.iter().map(|v| v[i]));
            }
            for k in 0..d {
                start[k] += target.start[k] / demos.len() as f64;
                goal[k] += target.goal[k] / demos.len() as f64;
            }
            tau += target.tau / demos.len() as f64;
        }
        let fit = gmm.fit(&rows, d + 1)?;
        Ok(Self {
            params: params.clone(),
            dim: d,
            gmm: fit.model,
            tau,
            start,
            goal,
        })
    }

    /// Integrates with the GMR forcing function.
    pub fn rollout(&self, config: &DmpConfig) -> Result<Stroke> {
        let outputs: Vec<usize> = (1..=self.dim).collect();
        let gmr = self.gmm.condition(&[0], &outputs)?;
        let alpha_s = self.params.alpha_s;
        let forcing = |s: f64, f: &mut [f64]| {
            // The GMM's input is normalised time: recover it from the phase.
            let u = (-s.max(1e-300).ln() / alpha_s).clamp(0.0, 1.5);
            if let Ok(p) = gmr.predict_many(&[u]) {
                f.copy_from_slice(&p.means);
            }
        };
        integrate(
            &self.params,
            self.dim,
            &self.start,
            &self.goal,
            self.tau,
            config,
            forcing,
        )
    }
}
