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
//! Three amplitude scalings ([`Scaling`]): the classic `A = g − x₀` per
//! coordinate (the forcing term grows with the movement's amplitude; a demo
//! with start = goal cannot be learned, and one whose start and goal nearly
//! coincide in a coordinate overshoots wildly when the goal moves — fitting
//! reports [`DmpWarning::SmallAmplitude`]); Hoffmann et al. 2009 / Pastor et
//! al. 2009 `τ v̇ = K (g − x) − D v − K (g − x₀) s + K f(s)`, which stays well
//! behaved when `g ≈ x₀` and when the goal moves (the default); and the
//! frame-independent spatial scaling of Koutras & Doulgeri 2020,
//! `τ v̇ = K (g − x) − D v + K S f(s)`, where `S = ‖g − x₀‖/‖g_d − x₀_d‖ · R`
//! and `R` the rotation turning the demonstrated start→goal vector onto the
//! new one: the rollout is the demonstration rotated and scaled onto the new
//! start and goal, so the shape is kept when the goal moves sideways.
//!
//! [`DmpGmr`] is the paper's method (Li et al. 2018): forcing-term targets of
//! several DTW-aligned demos, a GMM on `(t/τ, f)`, and GMR as the forcing
//! function.

#[cfg(not(feature = "portable-kernels"))]
use multiversion::multiversion;
use serde::{Deserialize, Serialize};

use crate::error::{check_basis_count, ensure_finite, Error, Result};
use crate::fastmath;
use crate::gmm::{Gmm, GmmParams};
use crate::movement::{Imitate, MovementModel, Reproduce, Reproduction};
use crate::trajectory::Stroke;

/// How the forcing term is scaled to a new start and goal.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Scaling {
    /// `A = g − x₀` (Ijspeert et al. 2013).
    Classic,
    /// Hoffmann et al. 2009: no `(g − x₀)` factor; safe for `g ≈ x₀`.
    #[default]
    Hoffmann,
    /// Koutras & Doulgeri 2020: the forcing term rotated and scaled with the
    /// start→goal vector (a similarity transform of the demonstration).
    Spatial,
}

impl Scaling {
    pub const ALL: [Self; 3] = [Self::Classic, Self::Hoffmann, Self::Spatial];

    pub fn label(self) -> &'static str {
        match self {
            Self::Classic => "classic (g − x₀)",
            Self::Hoffmann => "Hoffmann 2009",
            Self::Spatial => "spatial (Koutras 2020)",
        }
    }
}

/// Below this share of a coordinate's extent, the classic scaling's
/// amplitude `g − x₀` is called small: moving the goal by 10% of the extent
/// then changes the forcing term by more than 100%.
pub const SMALL_AMPLITUDE_SHARE: f64 = 0.1;

/// Something about a fitted DMP the user should know.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, thiserror::Error)]
pub enum DmpWarning {
    /// Classic scaling on a coordinate whose start and goal nearly coincide:
    /// the forcing term is divided by `g − x₀`, so moving the goal rescales
    /// it by `(g' − x₀')/(g − x₀)` and the rollout overshoots.
    #[error(
        "coordinate {dof} starts and ends {share:.1}% of its extent apart: with the classic \
         (g − x₀) scaling a moved goal magnifies its forcing term; the Hoffmann or spatial \
         scaling keeps it bounded"
    )]
    SmallAmplitude { dof: usize, share: f64 },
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

/// DMP hyper-parameters; checked before fitting and on deserialisation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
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

    fn validate(&self) -> Result<()> {
        self.check()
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
        let per_dim = regress(self, &centers, &widths, &target.phase, &target.values)?;
        for (k, w) in per_dim.iter().enumerate() {
            weights[k * self.n_basis..(k + 1) * self.n_basis].copy_from_slice(w);
        }
        let dmp = Dmp {
            params: self.clone(),
            dim: d,
            centers,
            widths,
            weights,
            tau: target.tau,
            start: target.start,
            goal: target.goal,
            samples: demo.len(),
            warnings: target.warnings,
        };
        crate::finite::check_finite("the DMP", &dmp)?;
        Ok(dmp)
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
    warnings: Vec<DmpWarning>,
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
        let mut warnings = Vec::new();
        for (k, target) in values.iter_mut().enumerate() {
            let amplitude = goal[k] - start[k];
            let extent = (bounds[k].1 - bounds[k].0).max(f64::MIN_POSITIVE);
            if params.scaling == Scaling::Classic
                && amplitude.abs() < SMALL_AMPLITUDE_SHARE * extent
            {
                warnings.push(DmpWarning::SmallAmplitude {
                    dof: k,
                    share: 100.0 * amplitude.abs() / extent,
                });
            }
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
                    Scaling::Spatial => spring / k_gain,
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
            warnings,
        })
    }
}

/// Exponents beyond this give basis values below e^-40 ≈ 4e-18: treated as 0.
const NEGLIGIBLE_EXPONENT: f64 = 40.0;

/// The features the weights multiply, `ψᵢ(sⱼ) sⱼ / Σᵢ ψᵢ(sⱼ)`, of many
/// phases at once, stored basis-major (one contiguous column of phases per
/// basis function), so every pass runs along the phases in the vector lanes
/// (natively compiled for AVX2 + FMA too, picked at run time): a rollout's
/// phases do not depend on its state, so they are all known before it
/// starts. The basis is local (`α_s = ln 100`, 30 basis: 16 of 30 live at a
/// phase), so each column keeps the range of phases where it is not
/// negligible, and a lane group of phases whose exponents are all
/// negligible is zeroed without its exps — the same zeros the mask gives.
struct Features {
    phases: usize,
    /// `values[i * phases + j]`: feature `i` at phase `j`.
    values: Vec<f64>,
    /// Per basis function, the phases outside which its feature is 0.
    ranges: Vec<std::ops::Range<usize>>,
}

impl Features {
    fn column(&self, i: usize) -> &[f64] {
        &self.values[i * self.phases..(i + 1) * self.phases]
    }

    /// `Σᵢ wᵢ · featureᵢ` at every phase.
    fn combine(&self, weights: &[f64]) -> Vec<f64> {
        combine(self, weights)
    }
}

#[cfg_attr(
    not(feature = "portable-kernels"),
    multiversion(targets("x86_64+avx512f+avx512vl+avx512dq+avx2+fma", "x86_64+avx2+fma"))
)]
fn combine(features: &Features, weights: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; features.phases];
    for (i, (range, w)) in features.ranges.iter().zip(weights).enumerate() {
        let column = &features.column(i)[range.clone()];
        for (o, v) in out[range.clone()].iter_mut().zip(column) {
            *o += w * v;
        }
    }
    out
}

#[cfg_attr(
    not(feature = "portable-kernels"),
    multiversion(targets("x86_64+avx512f+avx512vl+avx512dq+avx2+fma", "x86_64+avx2+fma"))
)]
fn features(centers: &[f64], widths: &[f64], phases: &[f64]) -> Features {
    const LANES: usize = 8;
    // Where the code is compiled for FMA, the exps fuse their
    // multiply-adds (a third fewer instructions, within the same bound).
    #[cfg(not(feature = "portable-kernels"))]
    let fused = multiversion::target::target_cfg_f!(target_feature = "fma");
    #[cfg(feature = "portable-kernels")]
    let fused = cfg!(target_feature = "fma");
    let value = |exponent| {
        if fused {
            basis_value::<true>(exponent)
        } else {
            basis_value::<false>(exponent)
        }
    };
    let m = phases.len();
    // The exponents (every element is written, so no zero fill first).
    let mut values: Vec<f64> = Vec::with_capacity(centers.len() * m);
    for (c, h) in centers.iter().zip(widths) {
        values.extend(phases.iter().map(|s| h * (s - c) * (s - c)));
    }
    let mut ranges = Vec::with_capacity(centers.len());
    for column in values.chunks_exact_mut(m.max(1)) {
        let mut live_groups = None;
        let mut groups = column.chunks_exact_mut(LANES);
        for (g, group) in (&mut groups).enumerate() {
            if group.iter().all(|&e| e >= NEGLIGIBLE_EXPONENT) {
                group.fill(0.0);
                continue;
            }
            for o in group.iter_mut() {
                *o = value(*o);
            }
            let (first, _) = live_groups.unwrap_or((g, g));
            live_groups = Some((first, g));
        }
        let tail = groups.into_remainder();
        for o in tail.iter_mut() {
            *o = value(*o);
        }
        // The exact range: scan within the first and last live groups.
        let tail_start = m - m % LANES;
        let from = live_groups.map_or(tail_start, |(first, _)| first * LANES);
        let to = if column[tail_start..].iter().any(|&v| v != 0.0) {
            m
        } else {
            live_groups.map_or(0, |(_, last)| (last + 1) * LANES)
        };
        let lo = (from..to).find(|&j| column[j] != 0.0).unwrap_or(to);
        let hi = (lo..to)
            .rev()
            .find(|&j| column[j] != 0.0)
            .map_or(lo, |j| j + 1);
        ranges.push(lo..hi);
    }
    // No phases: no columns above, but every basis function has its range.
    ranges.resize(centers.len(), 0..0);
    // Normalise by the sum over the basis at each phase (summed in basis
    // order), times the phase.
    let mut sums = vec![0.0; m];
    for (column, range) in values.chunks_exact(m.max(1)).zip(&ranges) {
        for (sum, v) in sums[range.clone()].iter_mut().zip(&column[range.clone()]) {
            *sum += v;
        }
    }
    let scales: Vec<f64> = sums
        .iter()
        .zip(phases)
        .map(|(&sum, &s)| if sum > 1e-300 { s / sum } else { 0.0 })
        .collect();
    for (column, range) in values.chunks_exact_mut(m.max(1)).zip(&ranges) {
        for (v, scale) in column[range.clone()].iter_mut().zip(&scales[range.clone()]) {
            *v *= scale;
        }
    }
    Features {
        phases: m,
        values,
        ranges,
    }
}

/// `exp(−exponent)`, 0 where it is negligible (or NaN).
#[inline(always)]
fn basis_value<const FUSED: bool>(exponent: f64) -> f64 {
    let psi = fastmath::exp_with::<FUSED>(-exponent);
    if exponent < NEGLIGIBLE_EXPONENT {
        psi
    } else {
        0.0
    }
}

/// The normal equations of least squares on `features`: `ΦᵀΦ` (upper
/// triangle, row-major) and `Φᵀf` per target, as dot products of basis
/// columns over the phases where both are live (the same sums in the same
/// order in every compiled version).
#[cfg_attr(
    not(feature = "portable-kernels"),
    multiversion(targets("x86_64+avx512f+avx512vl+avx512dq+avx2+fma", "x86_64+avx2+fma"))
)]
fn normal_equations(features: &Features, targets: &[Vec<f64>]) -> (Vec<f64>, Vec<Vec<f64>>) {
    let n = features.ranges.len();
    let mut gram = vec![0.0; n * n];
    for (a, ra) in features.ranges.iter().enumerate() {
        let ca = features.column(a);
        for (b, rb) in features.ranges.iter().enumerate().skip(a) {
            let both = ra.start.max(rb.start)..ra.end.min(rb.end);
            if both.start < both.end {
                let cb = features.column(b);
                gram[a * n + b] = fastmath::dot(&ca[both.clone()], &cb[both]);
            }
        }
    }
    let rhs = targets
        .iter()
        .map(|target| {
            features
                .ranges
                .iter()
                .enumerate()
                .map(|(a, range)| {
                    fastmath::dot(&features.column(a)[range.clone()], &target[range.clone()])
                })
                .collect()
        })
        .collect();
    (gram, rhs)
}

/// The forcing weights of every dimension (`targets[k]` the forcing term's
/// samples of dimension `k`). Least squares builds the features and their
/// Gram matrix once for all dimensions (it does not depend on them).
fn regress(
    params: &DmpParams,
    centers: &[f64],
    widths: &[f64],
    phase: &[f64],
    targets: &[Vec<f64>],
) -> Result<Vec<Vec<f64>>> {
    let n = centers.len();
    match params.regression {
        Regression::Lwr => Ok(targets
            .iter()
            .map(|target| {
                (0..n)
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
                    .collect()
            })
            .collect()),
        Regression::LeastSquares => {
            let features = features(centers, widths, phase);
            let (gram, rhs) = normal_equations(&features, targets);
            let mut ata = nalgebra::DMatrix::from_fn(n, n, |a, b| gram[a.min(b) * n + a.max(b)]);
            let ridge = 1e-10 * ata.trace().max(1e-300) / n as f64;
            for a in 0..n {
                ata[(a, a)] += ridge;
            }
            let cholesky = ata
                .cholesky()
                .ok_or_else(|| Error::Numerical("DMP least squares is singular".into()))?;
            Ok(rhs
                .into_iter()
                .map(|r| {
                    cholesky
                        .solve(&nalgebra::DVector::from_vec(r))
                        .as_slice()
                        .to_vec()
                })
                .collect())
        }
    }
}

/// A new start, goal and duration for a rollout (`None`: as demonstrated).
///
/// ```
/// use lfd_core::dmp::DmpConfig;
/// let config = DmpConfig::new().goal(vec![1.0, 2.0]).tau(2.0).samples(100);
/// assert_eq!(config.horizon, None); // DEFAULT_HORIZON τ
/// ```
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DmpConfig {
    pub start: Option<Vec<f64>>,
    pub goal: Option<Vec<f64>>,
    /// Duration `τ` in seconds.
    pub tau: Option<f64>,
    /// Output sample step in seconds (default: the demonstration's sample
    /// count over `τ`, so a 200-sample demo rolls out 200 samples per `τ`).
    pub dt: Option<f64>,
    /// Roll out for this many `τ` (default [`DEFAULT_HORIZON`]: the phase has
    /// faded to 10⁻⁶ and the spring has settled on the goal).
    pub horizon: Option<f64>,
    /// Output samples per `τ` when `dt` is not given.
    #[serde(default)]
    pub samples_per_tau: Option<usize>,
}

pub use crate::movement::DEFAULT_HORIZON;

impl DmpConfig {
    /// As demonstrated: same start, goal and duration.
    pub fn new() -> Self {
        Self::default()
    }

    pub fn start(mut self, start: Vec<f64>) -> Self {
        self.start = Some(start);
        self
    }

    pub fn goal(mut self, goal: Vec<f64>) -> Self {
        self.goal = Some(goal);
        self
    }

    pub fn tau(mut self, tau: f64) -> Self {
        self.tau = Some(tau);
        self
    }

    pub fn dt(mut self, dt: f64) -> Self {
        self.dt = Some(dt);
        self
    }

    /// `samples` output samples per `τ` (first and last included).
    pub fn samples(mut self, samples: usize) -> Self {
        self.dt = None;
        self.samples_per_tau = Some(samples);
        self
    }

    pub fn horizon(mut self, horizon: f64) -> Self {
        self.horizon = Some(horizon);
        self
    }
}

/// A learned DMP. Deserialising checks every shape and value
/// ([`Dmp::validate`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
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
    /// Samples of the demonstration (the default rollout resolution).
    #[serde(default = "default_samples")]
    pub samples: usize,
    /// What the user should know about this fit (e.g. a small amplitude
    /// under the classic scaling).
    #[serde(default)]
    pub warnings: Vec<DmpWarning>,
}

fn default_samples() -> usize {
    200
}

impl Dmp {
    /// The forcing term of DOF `k` at phase `s`.
    pub fn forcing(&self, k: usize, s: f64) -> f64 {
        let n = self.params.n_basis;
        features(&self.centers, &self.widths, &[s]).combine(&self.weights[k * n..(k + 1) * n])[0]
    }

    /// Basis activations `ψᵢ(s)` (for plots).
    pub fn activations(&self, s: f64) -> Vec<f64> {
        self.centers
            .iter()
            .zip(&self.widths)
            .map(|(c, h)| (-h * (s - c) * (s - c)).exp())
            .collect()
    }

    /// The model is usable: parameters in range, the basis and weights fit
    /// `n_basis` and `dim`, start and goal have `dim` values, everything is
    /// finite, `τ > 0`. Run on deserialisation and before every rollout
    /// (the fields are public).
    pub fn validate(&self) -> Result<()> {
        self.params.check()?;
        let n = self.params.n_basis;
        if self.weights.len() != self.dim * n || self.centers.len() != n || self.widths.len() != n {
            return Err(Error::ShapeMismatch {
                what: "DMP weights",
                len: self.weights.len(),
                count: n,
                dim: self.dim,
            });
        }
        ensure_finite("DMP basis centres", &self.centers, 1)?;
        ensure_finite("DMP basis widths", &self.widths, 1)?;
        ensure_finite("DMP weights", &self.weights, n)?;
        if self.widths.iter().any(|&h| h <= 0.0) {
            return Err(Error::invalid("widths", "basis widths must be > 0"));
        }
        self.demonstrated().validate()
    }

    /// Integrates the DMP from `config` (defaults: as demonstrated).
    pub fn rollout(&self, config: &DmpConfig) -> Result<Stroke> {
        self.validate()?;
        let n = self.params.n_basis;
        let dim = self.dim;
        let forcing = |phases: &[f64]| {
            let features = features(&self.centers, &self.widths, phases);
            let per_dim: Vec<Vec<f64>> = self
                .weights
                .chunks_exact(n)
                .map(|weights| features.combine(weights))
                .collect();
            let mut f = Vec::with_capacity(phases.len() * dim);
            for j in 0..phases.len() {
                f.extend(per_dim.iter().map(|column| column[j]));
            }
            Ok(f)
        };
        integrate(&self.params, &self.demonstrated(), config, forcing)
    }
}

/// What a DMP was learned from: the defaults of a rollout.
struct Demonstrated<'a> {
    dim: usize,
    start: &'a [f64],
    goal: &'a [f64],
    tau: f64,
    samples: usize,
}

impl Demonstrated<'_> {
    /// Start and goal of `dim` finite values, a finite `τ > 0`, a sample
    /// count a resampling could produce.
    fn validate(&self) -> Result<()> {
        if self.dim == 0 {
            return Err(Error::ZeroDimension);
        }
        for (name, v) in [("start", self.start), ("goal", self.goal)] {
            if v.len() != self.dim {
                return Err(Error::DimensionMismatch {
                    expected: self.dim,
                    got: v.len(),
                });
            }
            ensure_finite(name, v, self.dim)?;
        }
        if !(self.tau.is_finite() && self.tau > 0.0) {
            return Err(Error::invalid(
                "tau",
                format!("the duration must be > 0, got {}", self.tau),
            ));
        }
        if !(2..=crate::trajectory::MAX_RESAMPLE).contains(&self.samples) {
            return Err(Error::invalid(
                "samples",
                format!(
                    "needs 2…{} samples, got {}",
                    crate::trajectory::MAX_RESAMPLE,
                    self.samples
                ),
            ));
        }
        Ok(())
    }
}

/// The spatial scaling matrix `S` (row-major `dim × dim`): the similarity
/// that turns `from` (the demonstrated start→goal vector) onto `to` — the
/// rotation in the plane of the two vectors times the ratio of their
/// lengths. The identity when `from` is (nearly) zero: no direction to turn.
pub fn spatial_scaling(from: &[f64], to: &[f64]) -> Vec<f64> {
    let d = from.len();
    let mut s = vec![0.0; d * d];
    for k in 0..d {
        s[k * d + k] = 1.0;
    }
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let (nf, nt) = (norm(from), norm(to));
    let turnable = nf.is_finite() && nt.is_finite() && nf > 1e-12 * (1.0 + nt);
    if !turnable {
        return s;
    }
    let scale = nt / nf;
    if nt == 0.0 {
        return vec![0.0; d * d];
    }
    let a: Vec<f64> = from.iter().map(|x| x / nf).collect();
    let b: Vec<f64> = to.iter().map(|x| x / nt).collect();
    let cos: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
    if cos < -1.0 + 1e-12 {
        // Opposite: a half turn (−I turns every vector of the plane round).
        return s.iter().map(|v| -v * scale).collect();
    }
    // R = I + W + W² / (1 + cos), W = b aᵀ − a bᵀ (rotation in span{a, b}).
    let w = |r: usize, c: usize| b[r] * a[c] - a[r] * b[c];
    for r in 0..d {
        for c in 0..d {
            let w2: f64 = (0..d).map(|m| w(r, m) * w(m, c)).sum();
            s[r * d + c] = (s[r * d + c] + w(r, c) + w2 / (1.0 + cos)) * scale;
        }
    }
    s
}

/// Checks a rollout configuration and integrates the transformation system
/// with `forcing(s, f)` filling the forcing term of every DOF (semi-implicit
/// Euler with sub-steps).
fn integrate(
    params: &DmpParams,
    demonstrated: &Demonstrated<'_>,
    config: &DmpConfig,
    forcing: impl FnOnce(&[f64]) -> Result<Vec<f64>>,
) -> Result<Stroke> {
    let dim = demonstrated.dim;
    if demonstrated.start.len() != dim || demonstrated.goal.len() != dim {
        return Err(Error::DimensionMismatch {
            expected: dim,
            got: demonstrated.start.len().min(demonstrated.goal.len()),
        });
    }
    let start = config
        .start
        .clone()
        .unwrap_or_else(|| demonstrated.start.to_vec());
    let goal = config
        .goal
        .clone()
        .unwrap_or_else(|| demonstrated.goal.to_vec());
    for (name, v) in [("start", &start), ("goal", &goal)] {
        if v.len() != dim {
            return Err(Error::DimensionMismatch {
                expected: dim,
                got: v.len(),
            });
        }
        ensure_finite(name, v, dim)?;
    }
    let tau = config.tau.unwrap_or(demonstrated.tau);
    if !(tau.is_finite() && tau > 0.0) {
        return Err(Error::invalid(
            "tau",
            format!("the duration must be > 0, got {tau}"),
        ));
    }
    let per_tau = config
        .samples_per_tau
        .unwrap_or(demonstrated.samples)
        .max(2);
    let dt = config.dt.unwrap_or(tau / (per_tau - 1) as f64);
    let horizon = config.horizon.unwrap_or(DEFAULT_HORIZON);
    if !(dt.is_finite() && dt > 0.0 && horizon.is_finite() && horizon > 0.0) {
        return Err(Error::invalid("dt", "dt and horizon must be > 0"));
    }
    let steps = horizon * tau / dt;
    if steps > 1e6 {
        return Err(Error::invalid(
            "horizon",
            format!("{steps:.0} samples is more than a rollout may have (10⁶)"),
        ));
    }
    let steps = (steps.round() as usize).max(1);
    let (k_gain, d_gain) = (params.stiffness(), params.alpha_z);
    // Sub-steps keep h·ω ≤ 0.05 for the spring's natural frequency
    // ω = √K / τ (semi-implicit Euler is then accurate to well under 1%).
    let omega = k_gain.sqrt() / tau;
    let substeps = ((dt * omega / 0.05).ceil() as usize).clamp(1, 1000);
    let h = dt / substeps as f64;
    let spatial = (params.scaling == Scaling::Spatial).then(|| {
        let from: Vec<f64> = (0..dim)
            .map(|k| demonstrated.goal[k] - demonstrated.start[k])
            .collect();
        let to: Vec<f64> = (0..dim).map(|k| goal[k] - start[k]).collect();
        spatial_scaling(&from, &to)
    });
    // The canonical system does not depend on the state: every sub-step's
    // phase first, then the forcing term of all of them in one batch.
    let mut phases = Vec::with_capacity(steps * substeps);
    let mut s = 1.0f64;
    let rate = params.alpha_s / tau * h;
    for _ in 0..steps * substeps {
        phases.push(s);
        s -= rate * s;
    }
    let forcing_rows = forcing(&phases)?;
    if forcing_rows.len() != phases.len() * dim {
        return Err(Error::Numerical(format!(
            "the forcing term gave {} values for {} phases of dimension {dim}",
            forcing_rows.len(),
            phases.len()
        )));
    }
    let mut f = vec![0.0; dim];
    let mut scaled = vec![0.0; dim];
    let mut x = start.clone();
    let mut v = vec![0.0; dim];
    let mut times = Vec::with_capacity(steps + 1);
    let mut positions = Vec::with_capacity((steps + 1) * dim);
    times.push(0.0);
    positions.extend_from_slice(&x);
    let mut rows = forcing_rows.chunks_exact(dim.max(1)).zip(&phases);
    // v' = v + a·accel(x, v), x' = x + a·v' with a = h / τ.
    let a = h / tau;
    let v_from_v = 1.0 - a * d_gain;
    let (x_from_x, x_from_v) = (1.0 - a * a * k_gain, a * v_from_v);
    for step in 0..steps {
        for _ in 0..substeps {
            let Some((row, &s)) = rows.next() else {
                break;
            };
            f.copy_from_slice(row);
            if let Some(m) = &spatial {
                for r in 0..dim {
                    scaled[r] = (0..dim).map(|c| m[r * dim + c] * f[c]).sum();
                }
                f.copy_from_slice(&scaled);
            }
            for k in 0..dim {
                // accel = K (g − x) − D v + forcing = −K x − D v + u.
                let forcing = match params.scaling {
                    Scaling::Classic => (goal[k] - start[k]) * f[k],
                    Scaling::Hoffmann => k_gain * (f[k] - (goal[k] - start[k]) * s),
                    Scaling::Spatial => k_gain * f[k],
                };
                let u = k_gain * goal[k] + forcing;
                // Semi-implicit Euler (velocity first, then the position
                // with the new velocity), with both updates written in terms
                // of the old state so they do not wait on each other.
                let (xk, vk) = (x[k], v[k]);
                x[k] = x_from_x * xk + x_from_v * vk + a * a * u;
                v[k] = v_from_v * vk - a * k_gain * xk + a * u;
            }
        }
        times.push((step + 1) as f64 * dt);
        positions.extend_from_slice(&x);
    }
    ensure_finite("DMP rollout", &positions, dim)?;
    Stroke::new(dim, times, positions)
}

/// One DMP whose forcing function is GMR on a GMM fitted to the forcing
/// targets of several aligned demonstrations (Li et al. 2018).
/// Deserialising checks it ([`DmpGmr::validate`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
pub struct DmpGmr {
    pub params: DmpParams,
    pub dim: usize,
    /// GMM on rows `(t / τ, f₁, …, f_D)`.
    pub gmm: Gmm,
    /// Mean start, goal and the duration of the demonstrations.
    pub tau: f64,
    pub start: Vec<f64>,
    pub goal: Vec<f64>,
    /// Samples per demonstration (the default rollout resolution).
    #[serde(default = "default_samples")]
    pub samples: usize,
    #[serde(default)]
    pub warnings: Vec<DmpWarning>,
}

impl DmpGmr {
    /// Parameters in range, a GMM on `(t/τ, f₁, …, f_D)` (dimension
    /// `dim + 1`; the mixture checks itself), start and goal of `dim` finite
    /// values, `τ > 0`. Run on deserialisation and before every rollout.
    pub fn validate(&self) -> Result<()> {
        self.params.check()?;
        if self.gmm.dim() != self.dim + 1 {
            return Err(Error::DimensionMismatch {
                expected: self.dim + 1,
                got: self.gmm.dim(),
            });
        }
        self.demonstrated().validate()
    }

    /// Fits from DTW-aligned demonstrations (same length and time base).
    pub fn fit(params: &DmpParams, gmm: &GmmParams, demos: &[Stroke]) -> Result<Self> {
        params.check()?;
        let first = demos.first().ok_or(Error::NoDemonstrations)?;
        let d = first.dim();
        let mut rows = Vec::new();
        let mut start = vec![0.0; d];
        let mut goal = vec![0.0; d];
        let mut tau = 0.0;
        let mut warnings = Vec::new();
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
            for w in target.warnings {
                if !warnings.contains(&w) {
                    warnings.push(w);
                }
            }
        }
        let fit = gmm.fit(&rows, d + 1)?;
        let model = Self {
            params: params.clone(),
            dim: d,
            gmm: fit.model,
            tau,
            start,
            goal,
            samples: first.len(),
            warnings,
        };
        crate::finite::check_finite("DMP+GMR", &model)?;
        Ok(model)
    }

    /// Integrates with the GMR forcing function.
    ///
    /// The GMM only saw `t/τ ∈ [0, 1]`; past `τ` GMR would extrapolate the
    /// last component and the forcing term would never fade. As in the DMP
    /// formulation, where `f(s)` carries a factor `s`, the forcing term past
    /// `τ` is its value at `τ` times `s / s(τ)`: continuous at `τ`, and
    /// vanishing with the phase, so the rollout settles on the goal.
    pub fn rollout(&self, config: &DmpConfig) -> Result<Stroke> {
        self.validate()?;
        let outputs: Vec<usize> = (1..=self.dim).collect();
        let gmr = self.gmm.condition(&[0], &outputs)?;
        let alpha_s = self.params.alpha_s;
        let s_end = (-alpha_s).exp();
        let forcing = |phases: &[f64]| {
            // The GMM's input is normalised time: recover it from the phase.
            let times: Vec<f64> = phases
                .iter()
                .map(|s| (-s.max(1e-300).ln() / alpha_s).clamp(0.0, 1.0))
                .collect();
            let p = gmr.predict_many(&times)?;
            let mut f = p.means;
            for (row, s) in f.chunks_exact_mut(self.dim).zip(phases) {
                let fade = (s / s_end).min(1.0);
                row.iter_mut().for_each(|m| *m *= fade);
            }
            Ok(f)
        };
        integrate(&self.params, &self.demonstrated(), config, forcing)
    }
}

// ---------------------------------------------------------------------------
// The movement-model interface (crate::movement)
// ---------------------------------------------------------------------------

/// The movement part of every DMP rollout: `samples` per τ.
fn reproduce_config(config: &Reproduce, tau: f64) -> DmpConfig {
    let tau = tau * config.duration_scale;
    DmpConfig {
        start: config.start.clone(),
        goal: config.goal.clone(),
        tau: Some(tau),
        dt: Some(tau / (config.samples - 1) as f64),
        horizon: Some(config.horizon),
        samples_per_tau: None,
    }
}

fn warning_texts(warnings: &[DmpWarning]) -> Vec<String> {
    warnings.iter().map(ToString::to_string).collect()
}

impl Imitate for DmpParams {
    type Model = Dmp;

    fn imitate(&self, demos: &[Stroke], reference: usize) -> Result<Dmp> {
        let demo = demos.get(reference).ok_or(Error::NoDemonstrations)?;
        self.fit(demo)
    }
}

/// Both DMPs roll out from what they were learned from and reproduce the
/// same way: a rollout of the configured start, goal and duration,
/// `samples` per τ, run on to the horizon.
macro_rules! dmp_movement_model {
    ($model:ty) => {
        impl $model {
            /// What the rollout defaults to.
            fn demonstrated(&self) -> Demonstrated<'_> {
                Demonstrated {
                    dim: self.dim,
                    start: &self.start,
                    goal: &self.goal,
                    tau: self.tau,
                    samples: self.samples,
                }
            }
        }

        impl MovementModel for $model {
            fn as_any(&self) -> &dyn std::any::Any {
                self
            }

            fn dim(&self) -> usize {
                self.dim
            }

            fn start_goal(&self) -> Option<(Vec<f64>, Vec<f64>)> {
                Some((self.start.clone(), self.goal.clone()))
            }

            fn reproduce(&self, config: &Reproduce) -> Result<Reproduction> {
                config.check()?;
                Ok(Reproduction {
                    trajectory: self.rollout(&reproduce_config(config, self.tau))?,
                    movement_samples: config.samples,
                    covariances: None,
                    random: Vec::new(),
                })
            }

            fn warnings(&self) -> Vec<String> {
                warning_texts(&self.warnings)
            }
        }
    };
}

dmp_movement_model!(Dmp);
dmp_movement_model!(DmpGmr);

/// DMP+GMR's hyper-parameters: the DMP and the GMM on its forcing terms.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DmpGmrParams {
    pub dmp: DmpParams,
    pub gmm: GmmParams,
}

impl Imitate for DmpGmrParams {
    type Model = DmpGmr;

    fn imitate(&self, demos: &[Stroke], _reference: usize) -> Result<DmpGmr> {
        DmpGmr::fit(&self.dmp, &self.gmm, demos)
    }
}

validated_serde!(DmpParams, Dmp, DmpGmr);
