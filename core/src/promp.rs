//! Probabilistic movement primitives (Paraschos et al. 2013): each
//! demonstration is a weight vector `w` of normalised Gaussian basis functions
//! over the phase `z ∈ [0, 1]` (`y(z) = Ψ(z)ᵀ w`, one block per degree of
//! freedom), learned by ridge regression; the demonstrations define
//! `w ~ N(μ_w, Σ_w)`. The trajectory distribution follows in closed form,
//! conditioning on via-points is exact Gaussian conditioning, and time is
//! scaled through the phase (`z = t / T`).

use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::error::{check_basis_count, ensure_finite, Error, Result};
use crate::movement::{Imitate, MovementModel, ReproduceConfig, Reproduction};
use crate::trajectory::Stroke;

/// ProMP hyper-parameters (checked on deserialisation).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
pub struct ProMpParams {
    /// Basis functions per degree of freedom.
    pub n_basis: usize,
    /// Basis width as a multiple of the centre spacing.
    pub width: f64,
    /// Ridge factor of the per-demo weight regression.
    pub ridge: f64,
    /// Added to the diagonal of `Σ_w` (one demo has no spread of its own).
    pub regularization: f64,
}

impl Default for ProMpParams {
    fn default() -> Self {
        Self::new(20)
    }
}

impl ProMpParams {
    pub fn new(n_basis: usize) -> Self {
        Self {
            n_basis,
            width: 1.0,
            ridge: 1e-8,
            regularization: 1e-6,
        }
    }

    pub fn check(&self) -> Result<()> {
        check_basis_count(self.n_basis)?;
        for (name, v) in [
            ("width", self.width),
            ("ridge", self.ridge),
            ("regularization", self.regularization),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::below(name, v, 0.0));
            }
        }
        if self.width <= 0.0 {
            return Err(Error::not_positive("width", self.width));
        }
        Ok(())
    }

    fn validate(&self) -> Result<()> {
        self.check()
    }

    /// Per-demo weights by ridge regression, then their mean and covariance.
    pub fn fit(&self, demos: &[Stroke]) -> Result<ProMp> {
        self.check()?;
        let first = demos.first().ok_or(Error::NoDemonstrations)?;
        let d = first.dim();
        let n = self.n_basis;
        let basis = Basis::new(n, self.width);
        let mut weights = Vec::with_capacity(demos.len());
        let mut duration = 0.0;
        for demo in demos {
            if demo.dim() != d {
                return Err(Error::DimensionMismatch {
                    expected: d,
                    got: demo.dim(),
                });
            }
            if demo.len() < 2 {
                return Err(Error::TooFewSamples {
                    needed: 2,
                    got: demo.len(),
                });
            }
            // Normal equations accumulated sample by sample: (ΦᵀΦ + λI) w = Φᵀ y.
            let z = demo.normalized_time();
            let mut normal = DMatrix::<f64>::zeros(n, n);
            let mut rhs = DMatrix::<f64>::zeros(n, d);
            let mut row = vec![0.0; n];
            for (zr, y) in z.times().iter().zip(demo.points()) {
                basis.values(*zr, &mut row);
                for a in 0..n {
                    for b in a..n {
                        normal[(a, b)] += row[a] * row[b];
                    }
                    for k in 0..d {
                        rhs[(a, k)] += row[a] * y[k];
                    }
                }
            }
            for a in 0..n {
                for b in 0..a {
                    normal[(a, b)] = normal[(b, a)];
                }
                normal[(a, a)] += self.ridge.max(1e-12);
            }
            let chol = normal.cholesky().ok_or_else(|| {
                Error::numerical(crate::error::NumericalFailure::Singular(
                    "the ProMP regression",
                ))
            })?;
            let solution = chol.solve(&rhs);
            let mut w = DVector::zeros(d * n);
            for k in 0..d {
                w.rows_mut(k * n, n).copy_from(&solution.column(k));
            }
            weights.push(w);
            duration += demo.duration() / demos.len() as f64;
        }
        let m = weights.len() as f64;
        let mean = weights.iter().fold(DVector::zeros(d * n), |acc, w| acc + w) / m;
        let mut cov = DMatrix::zeros(d * n, d * n);
        for w in &weights {
            let diff = w - &mean;
            cov += &diff * diff.transpose();
        }
        if weights.len() > 1 {
            cov /= m - 1.0;
        }
        for i in 0..d * n {
            cov[(i, i)] += self.regularization;
        }
        let promp = ProMp {
            params: self.clone(),
            dim: d,
            duration: if duration > 0.0 { duration } else { 1.0 },
            mean,
            covariance: cov,
            demo_weights: weights,
        };
        crate::finite::check_finite("the ProMP", &promp)?;
        Ok(promp)
    }
}

/// Normalised Gaussian basis over `z ∈ [0, 1]`, centres evenly spaced.
struct Basis {
    centers: Vec<f64>,
    h: f64,
}

impl Basis {
    fn new(n: usize, width: f64) -> Self {
        let spacing = 1.0 / (n - 1) as f64;
        Self {
            centers: (0..n).map(|i| i as f64 * spacing).collect(),
            h: (width * spacing).powi(2),
        }
    }

    /// `φ_c(z)` for every basis, normalised so that `Σ_c φ_c(z) = 1`.
    fn values(&self, z: f64, out: &mut [f64]) {
        let mut sum = 0.0;
        for (o, c) in out.iter_mut().zip(&self.centers) {
            *o = (-(z - c).powi(2) / (2.0 * self.h)).exp();
            sum += *o;
        }
        out.iter_mut().for_each(|o| *o /= sum);
    }

    /// `dφ_c/dz` for every basis.
    fn derivatives(&self, z: f64, out: &mut [f64]) {
        let b: Vec<f64> = self
            .centers
            .iter()
            .map(|c| (-(z - c).powi(2) / (2.0 * self.h)).exp())
            .collect();
        let db: Vec<f64> = b
            .iter()
            .zip(&self.centers)
            .map(|(bi, ci)| -bi * (z - ci) / self.h)
            .collect();
        let (s, ds): (f64, f64) = (b.iter().sum(), db.iter().sum());
        for (c, o) in out.iter_mut().enumerate() {
            *o = (db[c] * s - b[c] * ds) / (s * s);
        }
    }
}

// Defined with the movement interface (whose `ReproduceConfig` carries them),
// so that `movement` depends on no model.
pub use crate::movement::{ViaPoint, MAX_DRAWS};

/// A learned (or conditioned) ProMP. Deserialising checks it
/// ([`ProMp::validate`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
pub struct ProMp {
    pub params: ProMpParams,
    pub dim: usize,
    /// Mean duration of the demonstrations, seconds.
    pub duration: f64,
    /// `μ_w`, `(dim · n_basis,)`.
    pub mean: DVector<f64>,
    /// `Σ_w`.
    pub covariance: DMatrix<f64>,
    /// The per-demo weights the distribution was estimated from.
    pub demo_weights: Vec<DVector<f64>>,
}

/// Mean and per-sample covariance of the trajectory distribution.
#[derive(Clone, Debug, PartialEq)]
pub struct ProMpTrajectory {
    /// The mean as a stroke (times in seconds for the chosen duration).
    pub mean: Stroke,
    /// Row-major `(dim × dim)` covariance per sample.
    pub covariances: Vec<f64>,
}

impl ProMp {
    /// Parameters in range, `μ_w` and `Σ_w` (and every demo's weights) of
    /// `dim · n_basis`, all finite, `Σ_w` symmetric, a duration > 0.
    pub fn validate(&self) -> Result<()> {
        self.params.check()?;
        self.check_shape()?;
        self.check_duration(None)?;
        let n = self.mean.len();
        ensure_finite("ProMP mean weights", self.mean.as_slice(), n)?;
        ensure_finite("ProMP weight covariance", self.covariance.as_slice(), n)?;
        let asymmetry = (&self.covariance - self.covariance.transpose()).amax();
        if asymmetry > 1e-9 * self.covariance.amax().max(1.0) {
            return Err(Error::invalid(
                "covariance",
                "the weight covariance must be symmetric",
            ));
        }
        for (i, w) in self.demo_weights.iter().enumerate() {
            if w.len() != n {
                return Err(Error::ShapeMismatch {
                    what: "ProMP demo weights",
                    len: w.len(),
                    count: self.params.n_basis,
                    dim: self.dim,
                });
            }
            ensure_finite("ProMP demo weights", w.as_slice(), n).map_err(|_| {
                Error::invalid("demo_weights", format!("demo {i} has a non-finite weight"))
            })?;
        }
        Ok(())
    }

    fn basis(&self) -> Basis {
        Basis::new(self.params.n_basis, self.params.width)
    }

    /// `Ψ(z)`: `(dim · n_basis) × dim`, block diagonal.
    fn psi(&self, z: f64, derivative: bool) -> DMatrix<f64> {
        let (n, d) = (self.params.n_basis, self.dim);
        let basis = self.basis();
        let mut row = vec![0.0; n];
        if derivative {
            basis.derivatives(z, &mut row);
        } else {
            basis.values(z, &mut row);
        }
        let mut psi = DMatrix::zeros(d * n, d);
        for (c, v) in row.iter().enumerate() {
            for k in 0..d {
                psi[(k * n + c, k)] = *v;
            }
        }
        psi
    }

    /// Mean and covariance at `samples` phases evenly over `[0, 1]`, with
    /// times for a movement of `duration` seconds (`None`: the demos').
    pub fn trajectory(&self, samples: usize, duration: Option<f64>) -> Result<ProMpTrajectory> {
        if !(2..=crate::trajectory::MAX_RESAMPLE).contains(&samples) {
            return Err(Error::out_of_range(
                "samples",
                samples,
                2,
                crate::trajectory::MAX_RESAMPLE,
            ));
        }
        let phases: Vec<f64> = (0..samples)
            .map(|i| i as f64 / (samples - 1) as f64)
            .collect();
        self.trajectory_at(&phases, duration)
    }

    /// Mean and covariance at the given phases (each in `[0, 1]`, strictly
    /// increasing), with times `phase · duration` (`None`: the demos').
    pub fn trajectory_at(&self, phases: &[f64], duration: Option<f64>) -> Result<ProMpTrajectory> {
        let duration = self.check_duration(duration)?;
        self.check_shape()?;
        if let Some(i) = phases
            .iter()
            .position(|z| !(z.is_finite() && (0.0..=1.0).contains(z)))
        {
            return Err(Error::invalid(
                "phases",
                format!("phase {i} is {}, not in [0, 1]", phases[i]),
            ));
        }
        let d = self.dim;
        let mut times = Vec::with_capacity(phases.len());
        let mut positions = Vec::with_capacity(phases.len() * d);
        let mut covariances = Vec::with_capacity(phases.len() * d * d);
        for &z in phases {
            let psi = self.psi(z, false);
            let m = psi.transpose() * &self.mean;
            let c = psi.transpose() * &self.covariance * &psi;
            times.push(z * duration);
            positions.extend(m.iter());
            for r in 0..d {
                for col in 0..d {
                    covariances.push(c[(r, col)]);
                }
            }
        }
        Ok(ProMpTrajectory {
            mean: Stroke::new(d, times, positions)?,
            covariances,
        })
    }

    /// The weight distribution fits the declared dimension and basis count
    /// (a deserialised model is not trusted blindly).
    fn check_shape(&self) -> Result<()> {
        let n = self.dim * self.params.n_basis;
        if self.dim == 0 {
            return Err(Error::ZeroDimension);
        }
        if self.mean.len() != n || self.covariance.nrows() != n || self.covariance.ncols() != n {
            return Err(Error::ShapeMismatch {
                what: "ProMP weights",
                len: self.mean.len(),
                count: self.params.n_basis,
                dim: self.dim,
            });
        }
        Ok(())
    }

    fn check_duration(&self, duration: Option<f64>) -> Result<f64> {
        let duration = duration.unwrap_or(self.duration);
        if !(duration.is_finite() && duration > 0.0) {
            return Err(Error::not_positive("duration", duration));
        }
        Ok(duration)
    }

    /// The ProMP conditioned on via-points (exact Gaussian conditioning, one
    /// via-point after the other): `μ ← μ + L (y* − Ψᵀ μ)`, `Σ ← Σ − L Ψᵀ Σ`,
    /// `L = Σ Ψ (Σ* + Ψᵀ Σ Ψ)⁻¹`. Velocities are per second for a movement of
    /// the ProMP's duration.
    pub fn condition(&self, via_points: &[ViaPoint]) -> Result<Self> {
        let mut out = self.clone();
        let d = self.dim;
        for via in via_points {
            if !(via.phase.is_finite() && (0.0..=1.0).contains(&via.phase)) {
                return Err(Error::out_of_range("phase", via.phase, 0.0, 1.0));
            }
            if !(via.noise.is_finite() && via.noise >= 0.0) {
                return Err(Error::below("noise", via.noise, 0.0));
            }
            if via.position.len() != d {
                return Err(Error::DimensionMismatch {
                    expected: d,
                    got: via.position.len(),
                });
            }
            ensure_finite("via-point", &via.position, d)?;
            let mut blocks = vec![(
                self.psi(via.phase, false),
                DVector::from_column_slice(&via.position),
            )];
            if let Some(v) = &via.velocity {
                if v.len() != d {
                    return Err(Error::DimensionMismatch {
                        expected: d,
                        got: v.len(),
                    });
                }
                ensure_finite("via-point velocity", v, d)?;
                // dy/dt = dΨ/dz · dz/dt, dz/dt = 1 / duration.
                let psi_dot = self.psi(via.phase, true) / self.duration;
                blocks.push((psi_dot, DVector::from_column_slice(v)));
            }
            for (psi, target) in blocks {
                let noise = via.noise.max(1e-12);
                let s = &out.covariance * &psi;
                let innovation = psi.transpose() * &s + DMatrix::identity(d, d) * noise;
                let inv = innovation
                    .cholesky()
                    .ok_or_else(|| {
                        Error::numerical(crate::error::NumericalFailure::Singular(
                            "the via-point covariance",
                        ))
                    })?
                    .inverse();
                let gain = &s * inv;
                out.mean = &out.mean + &gain * (target - psi.transpose() * &out.mean);
                out.covariance = &out.covariance - &gain * s.transpose();
                out.covariance = (&out.covariance + out.covariance.transpose()) * 0.5;
            }
        }
        Ok(out)
    }

    /// `count` weight vectors drawn from `N(μ_w, Σ_w)` (seeded), each
    /// evaluated at `samples` phases as a stroke of `duration` seconds.
    pub fn sample(
        &self,
        count: usize,
        samples: usize,
        duration: Option<f64>,
        seed: u64,
    ) -> Result<Vec<Stroke>> {
        let duration = self.check_duration(duration)?;
        self.check_shape()?;
        if !(2..=crate::trajectory::MAX_RESAMPLE).contains(&samples) {
            return Err(Error::out_of_range(
                "samples",
                samples,
                2,
                crate::trajectory::MAX_RESAMPLE,
            ));
        }
        if count > MAX_DRAWS {
            return Err(Error::invalid(
                "count",
                format!("at most {MAX_DRAWS} trajectories are drawn at once, asked {count}"),
            ));
        }
        let l = crate::gmm::robust_cholesky(&self.covariance, self.params.regularization)?;
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
        let psis: Vec<DMatrix<f64>> = (0..samples)
            .map(|i| self.psi(i as f64 / (samples - 1) as f64, false))
            .collect();
        (0..count)
            .map(|_| {
                let z = DVector::from_iterator(
                    self.mean.len(),
                    (0..self.mean.len()).map(|_| StandardNormal.sample(&mut rng)),
                );
                let w = &self.mean + &l * z;
                let mut positions = Vec::with_capacity(samples * self.dim);
                for psi in &psis {
                    positions.extend((psi.transpose() * &w).iter());
                }
                let times = (0..samples)
                    .map(|i| duration * i as f64 / (samples - 1) as f64)
                    .collect();
                Stroke::new(self.dim, times, positions)
            })
            .collect()
    }

    /// Draws raw weight vectors (for checking the sampler's covariance).
    pub fn sample_weights(&self, count: usize, seed: u64) -> Result<Vec<DVector<f64>>> {
        let l = crate::gmm::robust_cholesky(&self.covariance, self.params.regularization)?;
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
        Ok((0..count)
            .map(|_| {
                let z = DVector::from_iterator(
                    self.mean.len(),
                    (0..self.mean.len()).map(|_| StandardNormal.sample(&mut rng)),
                );
                &self.mean + &l * z
            })
            .collect())
    }
}

// ---------------------------------------------------------------------------
// The movement-model interface (crate::movement)
// ---------------------------------------------------------------------------

impl Imitate for ProMpParams {
    type Model = ProMp;

    fn imitate(&self, demos: &[Stroke], _reference: usize) -> Result<ProMp> {
        self.fit(demos)
    }
}

impl MovementModel for ProMp {
    fn as_any(&self) -> &dyn std::any::Any {
        self
    }

    fn dim(&self) -> usize {
        self.dim
    }

    fn start_goal(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        None
    }

    fn reproduce_fields(&self) -> crate::movement::ReproduceFields {
        crate::movement::ReproduceFields::DISTRIBUTION
    }

    fn reproduce(&self, config: &ReproduceConfig) -> Result<Reproduction> {
        config.check()?;
        let conditioned = self.condition(&config.via_points)?;
        let duration = Some(self.duration * config.duration_scale);
        let trajectory = conditioned.trajectory(config.samples, duration)?;
        let random = if config.random_samples > 0 {
            conditioned.sample(config.random_samples, config.samples, duration, config.seed)?
        } else {
            Vec::new()
        };
        Ok(Reproduction {
            trajectory: trajectory.mean,
            movement_samples: config.samples,
            covariances: Some(trajectory.covariances),
            random,
        })
    }
}

validated_serde!(ProMpParams, ProMp);
