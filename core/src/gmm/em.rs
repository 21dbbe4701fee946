//! The EM loop over the column layout.

use nalgebra::{DMatrix, DVector};

use super::*;

/// The EM state for one data set: buffers allocated once per fit.
///
/// The work is laid out for the vector units: the data also as columns
/// (`dim × N`), responsibilities component-major (`K × N`), so every inner
/// loop runs over contiguous points — elementwise, or a sum with four
/// independent accumulators ([`dot`]) — and the exps are `fastmath::exp`.
/// The kernels are compiled three times natively, for any x86-64 (SSE2:
/// 2 lanes), AVX2 + FMA (4 lanes) and AVX-512 (8 lanes), the CPU picking at
/// run time (`multiversion`); in the page they use `simd128` when it is
/// built in.
pub(super) struct Em<'a> {
    pub(super) data: &'a [f64],
    pub(super) dim: usize,
    pub(super) n: usize,
    /// The data by dimension: `columns[j·N + i]` is point `i`'s `j`-th.
    pub(super) columns: Vec<f64>,
    pub(super) scratch: Scratch,
    /// The buffers of the one-pass iteration (`(t, x, y)` data).
    fused: super::fused::FusedScratch,
    /// Whether `(t, x, y)` data take the one-pass iteration (the tests
    /// compare it with the two passes).
    pub(super) fuse: bool,
}

/// Per-point and per-dimension buffers of the kernels.
pub(super) struct Scratch {
    /// Per-point log-likelihood of the last E-step (used to re-seed).
    pub(super) point_ll: Vec<f64>,
    /// Per point, the largest `ln πₖ N(xᵢ)` and the inverse sum of the
    /// shifted exps.
    pub(super) point_max: Vec<f64>,
    pub(super) point_sum: Vec<f64>,
    /// `dim × N`: a component's centred columns; `N`: one row.
    pub(super) centred: Vec<f64>,
    pub(super) row: Vec<f64>,
}

impl<'a> Em<'a> {
    pub(super) fn new(data: &'a [f64], dim: usize) -> Self {
        let n = data.len() / dim;
        let mut columns = vec![0.0; dim * n];
        for (i, x) in data.chunks_exact(dim).enumerate() {
            for (j, v) in x.iter().enumerate() {
                columns[j * n + i] = *v;
            }
        }
        Self {
            data,
            dim,
            n,
            columns,
            scratch: Scratch {
                point_ll: vec![0.0; n],
                point_max: vec![0.0; n],
                point_sum: vec![0.0; n],
                centred: vec![0.0; dim * n],
                row: vec![0.0; n],
            },
            fused: Default::default(),
            fuse: true,
        }
    }

    /// Per-point log-likelihood of the last E-step.
    pub(super) fn point_ll(&self) -> &[f64] {
        &self.scratch.point_ll
    }

    /// Responsibilities into `resp` (component-major, `K × N`); returns the
    /// mean log-likelihood.
    pub(super) fn e_step(&mut self, pre: &Precomputed, resp: &mut [f64]) -> f64 {
        e_step_kernel(
            self.dim,
            self.n,
            &self.columns,
            pre,
            resp,
            &mut self.scratch,
        )
    }

    /// One E- and M-step in a single pass for `(t, x, y)` data; `None` for
    /// other dimensions, or when a mean moved too far for its one-pass
    /// scatter (then the two steps run as usual).
    pub(super) fn fused_step(
        &mut self,
        pre: &Precomputed,
        regularization: f64,
    ) -> Option<super::fused::FusedStep> {
        self.fused(pre, regularization, true)
    }

    /// The mean log-likelihood under `pre` (the final E-step), in one pass
    /// for `(t, x, y)` data.
    pub(super) fn log_likelihood(&mut self, pre: &Precomputed, resp: &mut [f64]) -> f64 {
        match self.fused(pre, 0.0, false) {
            Some(step) => step.mean_log_likelihood,
            None => self.e_step(pre, resp),
        }
    }

    fn fused(
        &mut self,
        pre: &Precomputed,
        regularization: f64,
        moments: bool,
    ) -> Option<super::fused::FusedStep> {
        if !self.fuse || self.dim != 3 || self.n == 0 {
            return None;
        }
        super::fused::em_step_3(
            self.n,
            &self.columns,
            pre,
            regularization,
            &mut self.scratch.point_ll,
            &mut self.fused,
            moments,
        )
    }

    /// New components from responsibilities (`K × N`).
    pub(super) fn m_step(&mut self, resp: &[f64], regularization: f64) -> Vec<Component> {
        m_step_kernel(
            self.dim,
            self.n,
            &self.columns,
            resp,
            regularization,
            &mut self.scratch,
        )
    }

    /// Moves components that explain (almost) no point onto the worst-explained
    /// points, with the data's per-dimension variance / K as covariance.
    pub(super) fn reseed_empty(&self, components: &mut [Component], regularization: f64) -> usize {
        let (d, n) = (self.dim, self.n);
        let empty: Vec<usize> = (0..components.len())
            .filter(|&c| components[c].weight * (n as f64) < 1e-8)
            .collect();
        if empty.is_empty() {
            return 0;
        }
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| self.point_ll()[a].total_cmp(&self.point_ll()[b]));
        let mean: Vec<f64> = (0..d)
            .map(|j| (0..n).map(|i| self.data[i * d + j]).sum::<f64>() / n as f64)
            .collect();
        let variance: Vec<f64> = (0..d)
            .map(|j| {
                (0..n)
                    .map(|i| (self.data[i * d + j] - mean[j]).powi(2))
                    .sum::<f64>()
                    / n as f64
            })
            .collect();
        for (slot, &c) in empty.iter().enumerate() {
            let p = order[slot % n];
            components[c] = Component {
                weight: 1.0 / n as f64,
                mean: DVector::from_column_slice(&self.data[p * d..(p + 1) * d]),
                covariance: DMatrix::from_fn(d, d, |a, b| {
                    if a == b {
                        variance[a] / components.len() as f64 + regularization
                    } else {
                        0.0
                    }
                }),
            };
        }
        let total: f64 = components.iter().map(|c| c.weight).sum();
        for c in components.iter_mut() {
            c.weight /= total;
        }
        empty.len()
    }
}
