//! Hidden Markov models with full-covariance Gaussian emissions (Rabiner
//! 1989): forward log-likelihood, Viterbi decoding, state posteriors and
//! Baum-Welch (maximum likelihood, several sequences), left-right or ergodic,
//! initialised by k-means or by equal time slices.
//!
//! Everything runs in log space (as hmmlearn's default `implementation =
//! "log"`): `ln α`, `ln β` and `ln ξ` with log-sum-exp, so 10 000-sample
//! sequences neither underflow nor lose precision. Checked against hmmlearn
//! 0.3.3 `GaussianHMM(covariance_type="full")` on a fixture
//! (`core/scripts/hmm_reference.py`).

use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, Error, Result};
use crate::gmm::{Component, Precomputed};
use crate::trajectory::Rows;

/// Which transitions a model may have.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Topology {
    /// State `i` stays or moves on to `i + 1` (Bakis): a sequence of
    /// phases in a fixed order, as the strokes of a character.
    #[default]
    LeftRight,
    /// Every state can follow every state.
    Ergodic,
}

/// How the emissions start before Baum-Welch.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum HmmInit {
    /// Each sequence cut into `states` equal time slices; state `j` starts
    /// from slice `j` of every sequence (for left-right models of movements).
    #[default]
    UniformTime,
    /// k-means++ clusters of all samples; for a left-right model the
    /// clusters are ordered by their mean position in time.
    KMeans,
}

/// The most states a model may have (the recursions are `T · N²`).
pub const MAX_STATES: usize = 100;

/// Hyper-parameters of a Baum-Welch fit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
pub struct HmmParams {
    pub states: usize,
    pub topology: Topology,
    pub init: HmmInit,
    /// Upper bound on Baum-Welch iterations.
    pub max_iterations: usize,
    /// Stop when the total log-likelihood gains less than this.
    pub tolerance: f64,
    /// Added to every covariance diagonal after each M-step.
    pub regularization: f64,
    /// Seed of the k-means initialisation.
    pub seed: u64,
}

impl HmmParams {
    /// Left-right, equal time slices, 100 iterations, tolerance 1e-4,
    /// regularisation 1e-6.
    pub fn new(states: usize) -> Self {
        Self {
            states,
            topology: Topology::LeftRight,
            init: HmmInit::UniformTime,
            max_iterations: 100,
            tolerance: 1e-4,
            regularization: 1e-6,
            seed: 0,
        }
    }

    pub fn topology(mut self, topology: Topology) -> Self {
        self.topology = topology;
        self
    }

    pub fn init(mut self, init: HmmInit) -> Self {
        self.init = init;
        self
    }

    pub fn max_iterations(mut self, n: usize) -> Self {
        self.max_iterations = n;
        self
    }

    pub fn tolerance(mut self, tolerance: f64) -> Self {
        self.tolerance = tolerance;
        self
    }

    pub fn regularization(mut self, regularization: f64) -> Self {
        self.regularization = regularization;
        self
    }

    pub fn check(&self) -> Result<()> {
        if !(1..=MAX_STATES).contains(&self.states) {
            return Err(Error::out_of_range("states", self.states, 1, MAX_STATES));
        }
        if !(1..=10_000).contains(&self.max_iterations) {
            return Err(Error::out_of_range(
                "max_iterations",
                self.max_iterations,
                1,
                10_000,
            ));
        }
        for (name, v) in [
            ("tolerance", self.tolerance),
            ("regularization", self.regularization),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::below(name, v, 0.0));
            }
        }
        Ok(())
    }

    fn validate(&self) -> Result<()> {
        self.check()
    }

    /// Initialises (see [`HmmInit`]) and runs Baum-Welch on `sequences`.
    pub fn fit(&self, sequences: &[Rows]) -> Result<HmmFit> {
        self.check()?;
        let dim = check_sequences(sequences)?;
        let total: usize = sequences.iter().map(Rows::len).sum();
        if total < self.states {
            return Err(Error::TooManyComponents {
                k: self.states,
                n: total,
            });
        }
        let initial = match self.init {
            HmmInit::UniformTime => self.uniform_time_start(sequences, dim)?,
            HmmInit::KMeans => self.kmeans_start(sequences, dim)?,
        };
        self.fit_from(initial, sequences)
    }

    /// Baum-Welch from a given model (its topology is kept: transitions
    /// that are zero stay zero).
    pub fn fit_from(&self, initial: Hmm, sequences: &[Rows]) -> Result<HmmFit> {
        self.check()?;
        initial.validate()?;
        let dim = check_sequences(sequences)?;
        if dim != initial.dim() {
            return Err(Error::DimensionMismatch {
                expected: initial.dim(),
                got: dim,
            });
        }
        let mut model = initial;
        let mut history = Vec::new();
        let mut converged = false;
        for iteration in 0..self.max_iterations {
            crate::progress::report(iteration as f64 / self.max_iterations as f64)?;
            let (stats, log_likelihood) = model.statistics(sequences)?;
            let gain = history
                .last()
                .map_or(f64::INFINITY, |&last: &f64| log_likelihood - last);
            history.push(log_likelihood);
            if gain < self.tolerance {
                converged = true;
                break;
            }
            model = model.maximise(&stats, self.regularization)?;
        }
        let log_likelihood = model.log_likelihood_all(sequences)?;
        crate::finite::check_finite("the HMM", &model)?;
        Ok(HmmFit {
            model,
            history,
            log_likelihood,
            converged,
        })
    }

    /// Transitions of the topology for an expected stay of `dwell` samples
    /// per state; start in state 0 (left-right) or anywhere (ergodic).
    fn structure(&self, dwell: f64) -> (DVector<f64>, DMatrix<f64>) {
        let n = self.states;
        let stay = if n == 1 {
            1.0
        } else {
            (1.0 - 1.0 / dwell.max(2.0)).clamp(0.5, 0.999)
        };
        let mut a = DMatrix::zeros(n, n);
        let mut start = DVector::zeros(n);
        match self.topology {
            Topology::LeftRight => {
                start[0] = 1.0;
                for i in 0..n {
                    if i + 1 < n {
                        a[(i, i)] = stay;
                        a[(i, i + 1)] = 1.0 - stay;
                    } else {
                        a[(i, i)] = 1.0;
                    }
                }
            }
            Topology::Ergodic => {
                start.fill(1.0 / n as f64);
                for i in 0..n {
                    for j in 0..n {
                        a[(i, j)] = if i == j {
                            stay
                        } else {
                            (1.0 - stay) / (n - 1) as f64
                        };
                    }
                }
            }
        }
        (start, a)
    }

    fn uniform_time_start(&self, sequences: &[Rows], dim: usize) -> Result<Hmm> {
        let n = self.states;
        let mut members: Vec<Vec<f64>> = vec![Vec::new(); n];
        for seq in sequences {
            let len = seq.len();
            for t in 0..len {
                let state = (t * n / len).min(n - 1);
                members[state].extend_from_slice(seq.row(t));
            }
        }
        let mean_len =
            sequences.iter().map(Rows::len).sum::<usize>() as f64 / sequences.len() as f64;
        self.start_from_members(&members, dim, mean_len)
    }

    fn kmeans_start(&self, sequences: &[Rows], dim: usize) -> Result<Hmm> {
        let n = self.states;
        let all: Vec<f64> = sequences.iter().flat_map(|s| s.iter().copied()).collect();
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(self.seed);
        let labels = crate::gmm::kmeans(&all, dim, n, 100, &mut rng);
        // Order the clusters by when their samples occur (relative time).
        let mut when = vec![(0.0, 0usize); n];
        let mut offset = 0;
        for seq in sequences {
            for t in 0..seq.len() {
                let cluster = labels[offset + t];
                when[cluster].0 += t as f64 / seq.len().max(1) as f64;
                when[cluster].1 += 1;
            }
            offset += seq.len();
        }
        let mut order: Vec<usize> = (0..n).collect();
        if self.topology == Topology::LeftRight {
            let mean_time = |c: usize| when[c].0 / when[c].1.max(1) as f64;
            order.sort_by(|&a, &b| mean_time(a).total_cmp(&mean_time(b)));
        }
        let mut rank = vec![0; n];
        for (r, &c) in order.iter().enumerate() {
            rank[c] = r;
        }
        let mut members: Vec<Vec<f64>> = vec![Vec::new(); n];
        for (i, &label) in labels.iter().enumerate() {
            members[rank[label]].extend_from_slice(&all[i * dim..(i + 1) * dim]);
        }
        let mean_len = all.len() as f64 / dim as f64 / sequences.len() as f64;
        self.start_from_members(&members, dim, mean_len)
    }

    /// Emissions from each state's member samples (an empty state borrows
    /// the overall spread), transitions from the topology.
    fn start_from_members(&self, members: &[Vec<f64>], dim: usize, mean_len: f64) -> Result<Hmm> {
        let all: Vec<f64> = members.iter().flatten().copied().collect();
        let (overall_mean, overall_cov) = mean_covariance(&all, dim, self.regularization);
        let mut means = Vec::with_capacity(members.len());
        let mut covariances = Vec::with_capacity(members.len());
        for m in members {
            if m.len() / dim >= 2 {
                let (mean, cov) = mean_covariance(m, dim, self.regularization);
                means.push(mean);
                covariances.push(cov);
            } else {
                means.push(if m.is_empty() {
                    overall_mean.clone()
                } else {
                    DVector::from_column_slice(m)
                });
                covariances.push(overall_cov.clone());
            }
        }
        let (start, transitions) = self.structure(mean_len / self.states as f64);
        Hmm::new(start, transitions, means, covariances)
    }
}

validated_serde!(HmmParams, Hmm);

/// The sample mean and the ML covariance (+ `regularization` on the
/// diagonal, and a floor relative to the data's scale so one repeated point
/// still factors).
fn mean_covariance(data: &[f64], dim: usize, regularization: f64) -> (DVector<f64>, DMatrix<f64>) {
    let n = (data.len() / dim).max(1);
    let mut mean = DVector::zeros(dim);
    for row in data.chunks_exact(dim) {
        for k in 0..dim {
            mean[k] += row[k];
        }
    }
    mean /= n as f64;
    let mut cov = DMatrix::zeros(dim, dim);
    for row in data.chunks_exact(dim) {
        for a in 0..dim {
            for b in 0..dim {
                cov[(a, b)] += (row[a] - mean[a]) * (row[b] - mean[b]);
            }
        }
    }
    cov /= n as f64;
    let scale = mean.amax().max(cov.amax().sqrt()).max(1.0);
    for k in 0..dim {
        cov[(k, k)] += regularization + 1e-9 * scale * scale;
    }
    (mean, cov)
}

/// Every sequence non-empty, finite, of one dimension; returns it.
fn check_sequences(sequences: &[Rows]) -> Result<usize> {
    let first = sequences.first().ok_or(Error::NoDemonstrations)?;
    let dim = first.dim();
    for seq in sequences {
        if seq.dim() != dim {
            return Err(Error::DimensionMismatch {
                expected: dim,
                got: seq.dim(),
            });
        }
        if seq.is_empty() {
            return Err(Error::TooFewSamples { needed: 1, got: 0 });
        }
        ensure_finite("HMM sequence", seq, dim)?;
    }
    Ok(dim)
}

/// A Baum-Welch result.
#[derive(Clone, Debug, PartialEq)]
pub struct HmmFit {
    pub model: Hmm,
    /// Total log-likelihood under the model before each M-step (the first
    /// is the initial model's); never decreases.
    pub history: Vec<f64>,
    /// Total log-likelihood of the returned model.
    pub log_likelihood: f64,
    pub converged: bool,
}

/// A hidden Markov model with full-covariance Gaussian emissions.
/// Deserialising checks it ([`Hmm::validate`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
pub struct Hmm {
    /// `π`, the initial state distribution.
    pub start: DVector<f64>,
    /// `A`, row-stochastic: `A[(i, j)] = P(next = j | now = i)`.
    pub transitions: DMatrix<f64>,
    pub means: Vec<DVector<f64>>,
    pub covariances: Vec<DMatrix<f64>>,
}

/// Sufficient statistics of one E-step over all sequences.
struct Statistics {
    start: DVector<f64>,
    transitions: DMatrix<f64>,
    /// `Σₜ γₜ(j)`, `Σₜ γₜ(j) xₜ`, `Σₜ γₜ(j) xₜ xₜᵀ`.
    occupancy: Vec<f64>,
    first_moment: Vec<DVector<f64>>,
    second_moment: Vec<DMatrix<f64>>,
}

impl Hmm {
    /// A model from its parts; checks shapes, finiteness, that `π` and the
    /// rows of `A` are distributions and that every covariance is symmetric
    /// positive definite.
    pub fn new(
        start: DVector<f64>,
        transitions: DMatrix<f64>,
        means: Vec<DVector<f64>>,
        covariances: Vec<DMatrix<f64>>,
    ) -> Result<Self> {
        let model = Self {
            start,
            transitions,
            means,
            covariances,
        };
        model.validate()?;
        Ok(model)
    }

    pub fn states(&self) -> usize {
        self.start.len()
    }

    pub fn dim(&self) -> usize {
        self.means.first().map_or(0, DVector::len)
    }

    /// The checks of [`Hmm::new`]; run on deserialisation too.
    pub fn validate(&self) -> Result<()> {
        let n = self.start.len();
        if !(1..=MAX_STATES).contains(&n) {
            return Err(Error::out_of_range("start", n, 1, MAX_STATES));
        }
        if self.transitions.shape() != (n, n)
            || self.means.len() != n
            || self.covariances.len() != n
        {
            return Err(Error::DimensionMismatch {
                expected: n,
                got: self
                    .transitions
                    .nrows()
                    .min(self.means.len())
                    .min(self.covariances.len()),
            });
        }
        let is_distribution = |values: &[f64]| {
            values.iter().all(|p| p.is_finite() && *p >= 0.0)
                && (values.iter().sum::<f64>() - 1.0).abs() < 1e-6
        };
        if !is_distribution(self.start.as_slice()) {
            return Err(Error::invalid(
                "start",
                "must be a probability distribution",
            ));
        }
        for i in 0..n {
            let row: Vec<f64> = self.transitions.row(i).iter().copied().collect();
            if !is_distribution(&row) {
                return Err(Error::invalid(
                    "transitions",
                    format!("row {i} must be a probability distribution"),
                ));
            }
        }
        // The emissions are a mixture's components (equal weights): the
        // same shape, finiteness and positive-definiteness checks.
        crate::gmm::Gmm::new(self.components())?;
        Ok(())
    }

    fn components(&self) -> Vec<Component> {
        let n = self.states();
        self.means
            .iter()
            .zip(&self.covariances)
            .map(|(mean, covariance)| Component {
                weight: 1.0 / n as f64,
                mean: mean.clone(),
                covariance: covariance.clone(),
            })
            .collect()
    }

    /// `ln bⱼ(xₜ)` for every sample and state, `(T × N)` row-major.
    fn log_emissions(&self, seq: &Rows) -> Result<Vec<f64>> {
        let (n, dim) = (self.states(), self.dim());
        if seq.dim() != dim {
            return Err(Error::DimensionMismatch {
                expected: dim,
                got: seq.dim(),
            });
        }
        ensure_finite("HMM sequence", seq, dim)?;
        let pre = Precomputed::new(&self.components(), 0.0)?;
        // Precomputed folds in ln(1/N); emissions have no weight.
        let weight = (n as f64).ln();
        let mut diff = vec![0.0; dim];
        let mut out = Vec::with_capacity(seq.len() * n);
        for t in 0..seq.len() {
            let x = seq.row(t);
            for j in 0..n {
                let d2 = crate::gmm::mahalanobis_sq(
                    dim,
                    x,
                    &pre.means[j * dim..(j + 1) * dim],
                    &pre.whitening[j * dim * dim..(j + 1) * dim * dim],
                    &mut diff,
                );
                out.push(pre.log_norm[j] + weight - 0.5 * d2);
            }
        }
        Ok(out)
    }

    fn log_start_transitions(&self) -> (Vec<f64>, Vec<f64>) {
        let n = self.states();
        let start = self.start.iter().map(|p| p.ln()).collect();
        let mut a = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                a.push(self.transitions[(i, j)].ln());
            }
        }
        (start, a)
    }

    /// `ln α` (forward) and `ln β` (backward), `(T × N)` row-major, and
    /// the sequence's log-likelihood.
    fn forward_backward(&self, log_b: &[f64], len: usize) -> (Vec<f64>, Vec<f64>, f64) {
        let n = self.states();
        let (log_pi, log_a) = self.log_start_transitions();
        let mut alpha = vec![f64::NEG_INFINITY; len * n];
        let mut terms = vec![0.0; n];
        for j in 0..n {
            alpha[j] = log_pi[j] + log_b[j];
        }
        for t in 1..len {
            for j in 0..n {
                for i in 0..n {
                    terms[i] = alpha[(t - 1) * n + i] + log_a[i * n + j];
                }
                alpha[t * n + j] = log_sum_exp(&terms) + log_b[t * n + j];
            }
        }
        let log_likelihood = log_sum_exp(&alpha[(len - 1) * n..len * n]);
        let mut beta = vec![0.0; len * n];
        for t in (0..len.saturating_sub(1)).rev() {
            for i in 0..n {
                for j in 0..n {
                    terms[j] = log_a[i * n + j] + log_b[(t + 1) * n + j] + beta[(t + 1) * n + j];
                }
                beta[t * n + i] = log_sum_exp(&terms);
            }
        }
        (alpha, beta, log_likelihood)
    }

    /// `ln p(sequence | model)` by the forward recursion.
    pub fn log_likelihood(&self, seq: &Rows) -> Result<f64> {
        if seq.is_empty() {
            return Err(Error::TooFewSamples { needed: 1, got: 0 });
        }
        let log_b = self.log_emissions(seq)?;
        let (_, _, ll) = self.forward_backward(&log_b, seq.len());
        Ok(ll)
    }

    fn log_likelihood_all(&self, sequences: &[Rows]) -> Result<f64> {
        sequences.iter().map(|s| self.log_likelihood(s)).sum()
    }

    /// `P(state at t = j | sequence)`, `(T × N)`.
    pub fn posteriors(&self, seq: &Rows) -> Result<DMatrix<f64>> {
        if seq.is_empty() {
            return Err(Error::TooFewSamples { needed: 1, got: 0 });
        }
        let n = self.states();
        let log_b = self.log_emissions(seq)?;
        let (alpha, beta, ll) = self.forward_backward(&log_b, seq.len());
        if !ll.is_finite() {
            return Err(Error::numerical(crate::error::NumericalFailure::Impossible));
        }
        Ok(DMatrix::from_fn(seq.len(), n, |t, j| {
            (alpha[t * n + j] + beta[t * n + j] - ll).exp()
        }))
    }

    /// The most likely state sequence and its log-probability
    /// `ln p(sequence, states)` (ties go to the lower state).
    pub fn viterbi(&self, seq: &Rows) -> Result<(Vec<usize>, f64)> {
        if seq.is_empty() {
            return Err(Error::TooFewSamples { needed: 1, got: 0 });
        }
        let n = self.states();
        let len = seq.len();
        let log_b = self.log_emissions(seq)?;
        let (log_pi, log_a) = self.log_start_transitions();
        let mut delta: Vec<f64> = (0..n).map(|j| log_pi[j] + log_b[j]).collect();
        let mut back = vec![0usize; len * n];
        let mut next = vec![0.0; n];
        for t in 1..len {
            for j in 0..n {
                let (best, score) = (0..n).map(|i| (i, delta[i] + log_a[i * n + j])).fold(
                    (0, f64::NEG_INFINITY),
                    |acc, c| if c.1 > acc.1 { c } else { acc },
                );
                back[t * n + j] = best;
                next[j] = score + log_b[t * n + j];
            }
            std::mem::swap(&mut delta, &mut next);
        }
        let (mut state, score) =
            delta
                .iter()
                .copied()
                .enumerate()
                .fold(
                    (0, f64::NEG_INFINITY),
                    |acc, c| if c.1 > acc.1 { c } else { acc },
                );
        if !score.is_finite() {
            return Err(Error::numerical(crate::error::NumericalFailure::Impossible));
        }
        let mut path = vec![0; len];
        for t in (0..len).rev() {
            path[t] = state;
            state = back[t * n + state];
        }
        Ok((path, score))
    }

    /// The E-step over all sequences: expected counts and moments.
    fn statistics(&self, sequences: &[Rows]) -> Result<(Statistics, f64)> {
        let (n, dim) = (self.states(), self.dim());
        let (_, log_a) = self.log_start_transitions();
        let mut stats = Statistics {
            start: DVector::zeros(n),
            transitions: DMatrix::zeros(n, n),
            occupancy: vec![0.0; n],
            first_moment: vec![DVector::zeros(dim); n],
            second_moment: vec![DMatrix::zeros(dim, dim); n],
        };
        let mut total = 0.0;
        for seq in sequences {
            let len = seq.len();
            let log_b = self.log_emissions(seq)?;
            let (alpha, beta, ll) = self.forward_backward(&log_b, len);
            if !ll.is_finite() {
                return Err(Error::numerical(crate::error::NumericalFailure::Impossible));
            }
            total += ll;
            for t in 0..len {
                let x = seq.row(t);
                for j in 0..n {
                    let gamma = (alpha[t * n + j] + beta[t * n + j] - ll).exp();
                    if t == 0 {
                        stats.start[j] += gamma;
                    }
                    stats.occupancy[j] += gamma;
                    // In place, no temporaries: this runs per sample and state.
                    let (first, second) = (&mut stats.first_moment[j], &mut stats.second_moment[j]);
                    for a in 0..dim {
                        let gx = gamma * x[a];
                        first[a] += gx;
                        for b in 0..dim {
                            second[(a, b)] += gx * x[b];
                        }
                    }
                }
                if t + 1 < len {
                    for i in 0..n {
                        for j in 0..n {
                            let log_xi = alpha[t * n + i]
                                + log_a[i * n + j]
                                + log_b[(t + 1) * n + j]
                                + beta[(t + 1) * n + j]
                                - ll;
                            stats.transitions[(i, j)] += log_xi.exp();
                        }
                    }
                }
            }
        }
        Ok((stats, total))
    }

    /// The M-step: maximum-likelihood parameters from the statistics (a
    /// state nobody visited keeps its emission and transitions).
    fn maximise(&self, stats: &Statistics, regularization: f64) -> Result<Self> {
        let (n, dim) = (self.states(), self.dim());
        // Σγ₀ is the sequence count up to rounding; dividing by the sum keeps
        // π a distribution exactly (a certain start stays exactly 1).
        let start = &stats.start / stats.start.sum();
        let mut transitions = self.transitions.clone();
        for i in 0..n {
            let row_sum: f64 = stats.transitions.row(i).sum();
            if row_sum > 0.0 {
                for j in 0..n {
                    transitions[(i, j)] = stats.transitions[(i, j)] / row_sum;
                }
            }
        }
        let mut means = self.means.clone();
        let mut covariances = self.covariances.clone();
        for j in 0..n {
            let occupancy = stats.occupancy[j];
            if occupancy <= 1e-300 {
                continue;
            }
            let mean = &stats.first_moment[j] / occupancy;
            let mut cov = &stats.second_moment[j] / occupancy - &mean * mean.transpose();
            // Symmetrise the rounding; regularise the diagonal.
            cov = (&cov + cov.transpose()) * 0.5;
            for k in 0..dim {
                cov[(k, k)] += regularization;
            }
            means[j] = mean;
            covariances[j] = cov;
        }
        // A covariance that lost definiteness (a state on a single point)
        // gets the jitter `robust_cholesky` would add.
        for cov in &mut covariances {
            if cov.clone().cholesky().is_none() {
                let l = crate::gmm::robust_cholesky(cov, regularization)?;
                *cov = &l * l.transpose();
            }
        }
        Self::new(start, transitions, means, covariances)
    }
}

/// `ln Σ exp(vᵢ)` without overflow (−∞ when every term is −∞).
pub fn log_sum_exp(values: &[f64]) -> f64 {
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if max == f64::NEG_INFINITY {
        return max;
    }
    max + values.iter().map(|v| (v - max).exp()).sum::<f64>().ln()
}
