//! Gaussian mixture regression: condition a [`Gmm`] on a subset of its
//! dimensions (time for a trajectory, position for a dynamical system) and get,
//! per query, the conditional mean and covariance — the tube the studio draws.
//!
//! For component k with blocks `I` (inputs) and `O` (outputs):
//! `mₖ(x) = μ_O + Σ_OI Σ_II⁻¹ (x − μ_I)`, `Cₖ = Σ_OO − Σ_OI Σ_II⁻¹ Σ_IO`,
//! `hₖ(x) ∝ πₖ N(x; μ_I, Σ_II)`; the prediction is the mixture's moments
//! `m = Σ hₖ mₖ`, `C = Σ hₖ (Cₖ + (mₖ − m)(mₖ − m)ᵀ)` (a sum of positive
//! semi-definite terms, so it stays PSD in floating point too).
//!
//! ```
//! use lfd_core::gmm::GmmParams;
//! let rows: Vec<f64> = (0..50).flat_map(|i| { let t = i as f64 / 49.0; [t, 2.0 * t] }).collect();
//! let gmm = GmmParams::new(2).fit(&rows, 2).unwrap().model;
//! let gmr = gmm.condition(&[0], &[1]).unwrap();
//! let p = gmr.predict(&[0.5]).unwrap();
//! assert!((p.mean[0] - 1.0).abs() < 0.05);
//! ```

use nalgebra::{DMatrix, DVector};

use crate::error::{ensure_finite, Error, Result};
use crate::gmm::{mahalanobis_sq, robust_cholesky, whitening_matrix, Gmm};

const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// One component's conditional, flattened for the per-query loop.
#[derive(Clone, Debug, PartialEq)]
struct Conditional {
    log_norm_in: f64,
    mean_in: Vec<f64>,
    /// `L⁻¹` of the lower Cholesky factor of `Σ_II`, row-major.
    whitening_in: Vec<f64>,
    mean_out: Vec<f64>,
    /// `Σ_OI Σ_II⁻¹`, row-major `(q × p)`.
    regression: Vec<f64>,
    /// `Σ_OO − Σ_OI Σ_II⁻¹ Σ_IO`, row-major `(q × q)`.
    covariance: Vec<f64>,
}

/// A GMM conditioned on its input dimensions (the default conditions
/// nothing and predicts an error).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Gmr {
    inputs: Vec<usize>,
    outputs: Vec<usize>,
    components: Vec<Conditional>,
}

/// One conditional Gaussian: mean `(q,)` and covariance `(q, q)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Prediction {
    pub mean: DVector<f64>,
    pub covariance: DMatrix<f64>,
}

/// Predictions for many queries, flat: `means` is `(Q × q)` and
/// `covariances` `(Q × q × q)`, both row-major.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GmrTrajectory {
    pub output_dim: usize,
    pub means: Vec<f64>,
    pub covariances: Vec<f64>,
}

impl GmrTrajectory {
    /// Number of predictions.
    pub fn len(&self) -> usize {
        self.means.len() / self.output_dim.max(1)
    }

    /// True when there are no predictions.
    pub fn is_empty(&self) -> bool {
        self.means.is_empty()
    }

    /// Mean of prediction `i`, shape `(q,)`.
    pub fn mean(&self, i: usize) -> &[f64] {
        &self.means[i * self.output_dim..(i + 1) * self.output_dim]
    }

    /// Covariance of prediction `i`, row-major `(q × q)`.
    pub fn covariance(&self, i: usize) -> &[f64] {
        let q2 = self.output_dim * self.output_dim;
        &self.covariances[i * q2..(i + 1) * q2]
    }
}

impl Gmm {
    /// Conditions on `inputs`, predicting `outputs` (disjoint, non-empty
    /// dimension indices).
    pub fn condition(&self, inputs: &[usize], outputs: &[usize]) -> Result<Gmr> {
        let dim = self.dim();
        let check = |name: &'static str, dims: &[usize]| -> Result<()> {
            if dims.is_empty() {
                return Err(Error::invalid(name, "must name at least one dimension"));
            }
            if let Some(&bad) = dims.iter().find(|&&d| d >= dim) {
                return Err(Error::invalid(name, format!("dimension {bad} ≥ {dim}")));
            }
            Ok(())
        };
        check("inputs", inputs)?;
        check("outputs", outputs)?;
        if inputs.iter().any(|i| outputs.contains(i)) {
            return Err(Error::invalid("outputs", "must not overlap the inputs"));
        }
        let (p, q) = (inputs.len(), outputs.len());
        let mut components = Vec::with_capacity(self.k());
        for c in self.components() {
            let block = |rows: &[usize], cols: &[usize]| {
                DMatrix::from_fn(rows.len(), cols.len(), |r, s| {
                    c.covariance[(rows[r], cols[s])]
                })
            };
            let sigma_ii = block(inputs, inputs);
            let sigma_oi = block(outputs, inputs);
            let sigma_oo = block(outputs, outputs);
            let l = robust_cholesky(&sigma_ii, 0.0)?;
            let chol = nalgebra::Cholesky::pack_dirty(l.clone());
            // Σ_OI Σ_II⁻¹ = (Σ_II⁻¹ Σ_IO)ᵀ.
            let regression = chol.solve(&sigma_oi.transpose()).transpose();
            let mut covariance = &sigma_oo - &regression * sigma_oi.transpose();
            covariance = (&covariance + covariance.transpose()) * 0.5;
            let log_det: f64 = 2.0 * (0..p).map(|i| l[(i, i)].ln()).sum::<f64>();
            components.push(Conditional {
                log_norm_in: c.weight.ln() - 0.5 * (p as f64 * LN_2PI + log_det),
                mean_in: inputs.iter().map(|&i| c.mean[i]).collect(),
                whitening_in: whitening_matrix(&l)?,
                mean_out: outputs.iter().map(|&o| c.mean[o]).collect(),
                regression: row_major(&regression),
                covariance: row_major(&covariance),
            });
        }
        debug_assert!(components.iter().all(|c| c.covariance.len() == q * q));
        Ok(Gmr {
            inputs: inputs.to_vec(),
            outputs: outputs.to_vec(),
            components,
        })
    }
}

fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    let mut out = Vec::with_capacity(m.len());
    for r in 0..m.nrows() {
        for c in 0..m.ncols() {
            out.push(m[(r, c)]);
        }
    }
    out
}

/// Buffers reused across queries.
struct Scratch {
    z: Vec<f64>,
    log_h: Vec<f64>,
    /// Per-component conditional means, `(K × q)`.
    means: Vec<f64>,
}

impl Gmr {
    /// Input dimension indices.
    pub fn inputs(&self) -> &[usize] {
        &self.inputs
    }

    /// Output dimension indices.
    pub fn outputs(&self) -> &[usize] {
        &self.outputs
    }

    fn scratch(&self) -> Scratch {
        Scratch {
            z: vec![0.0; self.inputs.len()],
            log_h: vec![0.0; self.components.len()],
            means: vec![0.0; self.components.len() * self.outputs.len()],
        }
    }

    /// The conditional distribution of the outputs given one input `(p,)`.
    pub fn predict(&self, x: &[f64]) -> Result<Prediction> {
        let out = self.predict_many(x)?;
        let q = self.outputs.len();
        Ok(Prediction {
            mean: DVector::from_column_slice(&out.means),
            covariance: DMatrix::from_row_slice(q, q, &out.covariances),
        })
    }

    /// Predictions for flat row-major queries `(Q × p)`.
    pub fn predict_many(&self, queries: &[f64]) -> Result<GmrTrajectory> {
        let (p, q) = (self.inputs.len(), self.outputs.len());
        if queries.len() % p != 0 {
            return Err(Error::ShapeMismatch {
                what: "GMR queries",
                len: queries.len(),
                count: queries.len() / p,
                dim: p,
            });
        }
        ensure_finite("GMR queries", queries, p)?;
        let count = queries.len() / p;
        let mut out = GmrTrajectory {
            output_dim: q,
            means: vec![0.0; count * q],
            covariances: vec![0.0; count * q * q],
        };
        if p == 1 && (1..=3).contains(&q) {
            // One input (time, the studio's case): blocks of queries side
            // by side, the same sums per query in the same order.
            predict_time_blocks(&self.components, q, queries, &mut out);
        } else {
            self.predict_each(p, q, queries, &mut out);
        }
        // Far outside the data (t = 1e300) or with huge covariances the
        // arithmetic overflows: say so instead of returning NaN.
        if let Err(e) = ensure_finite("GMR mean", &out.means, q)
            .and_then(|()| ensure_finite("GMR covariance", &out.covariances, q * q))
        {
            return Err(Error::numerical_at(
                crate::error::NumericalFailure::NonFinite,
                format!("GMR ({e}); the query or the mixture is out of range"),
            ));
        }
        Ok(out)
    }

    /// [`Self::predict_many`] one query at a time (any input dimension).
    fn predict_each(&self, p: usize, q: usize, queries: &[f64], out: &mut GmrTrajectory) {
        let mut scratch = self.scratch();
        for (i, x) in queries.chunks_exact(p).enumerate() {
            let (mean, cov) = (
                &mut out.means[i * q..(i + 1) * q],
                &mut out.covariances[i * q * q..(i + 1) * q * q],
            );
            // Literal sizes for the common cases let the loops unroll.
            match (p, q) {
                (1, 1) => self.predict_into(1, 1, x, &mut scratch, mean, cov),
                (1, 2) => self.predict_into(1, 2, x, &mut scratch, mean, cov),
                (1, 3) => self.predict_into(1, 3, x, &mut scratch, mean, cov),
                (2, 2) => self.predict_into(2, 2, x, &mut scratch, mean, cov),
                _ => self.predict_into(p, q, x, &mut scratch, mean, cov),
            }
        }
    }

    #[inline(always)]
    fn predict_into(
        &self,
        p: usize,
        q: usize,
        x: &[f64],
        s: &mut Scratch,
        mean: &mut [f64],
        cov: &mut [f64],
    ) {
        // Responsibilities hₖ(x) by log-sum-exp: a query far from every
        // component still gets weights that sum to 1.
        let mut max = f64::NEG_INFINITY;
        for (c, comp) in self.components.iter().enumerate() {
            let m = mahalanobis_sq(p, x, &comp.mean_in, &comp.whitening_in, &mut s.z);
            let lh = comp.log_norm_in - 0.5 * m;
            s.log_h[c] = lh;
            // Compare and select (finite values; `f64::max` is a libm call
            // in wasm).
            max = if lh > max { lh } else { max };
        }
        let mut sum = 0.0;
        for lh in &mut s.log_h {
            // `fastmath::exp` (one ulp; `f64::exp` is a software routine in
            // wasm); below e^-708 it gives 0 where a subnormal would be
            // negligible beside the largest term, 1.
            *lh = crate::fastmath::exp(*lh - max);
            sum += *lh;
        }
        mean.iter_mut().for_each(|v| *v = 0.0);
        for (c, comp) in self.components.iter().enumerate() {
            let h = s.log_h[c] / sum;
            s.log_h[c] = h;
            let mc = &mut s.means[c * q..(c + 1) * q];
            for o in 0..q {
                let mut v = comp.mean_out[o];
                for j in 0..p {
                    v += comp.regression[o * p + j] * (x[j] - comp.mean_in[j]);
                }
                mc[o] = v;
                mean[o] += h * v;
            }
        }
        cov.iter_mut().for_each(|v| *v = 0.0);
        for (c, comp) in self.components.iter().enumerate() {
            let h = s.log_h[c];
            let mc = &s.means[c * q..(c + 1) * q];
            for a in 0..q {
                let da = mc[a] - mean[a];
                for b in 0..q {
                    cov[a * q + b] += h * (comp.covariance[a * q + b] + da * (mc[b] - mean[b]));
                }
            }
        }
    }
}

/// Queries a block handles side by side (in the vector lanes).
const BLOCK: usize = 32;

/// GMR on one input for every query, in blocks of [`BLOCK`]: each pass
/// runs over a component's queries in the vector lanes (the responsibility
/// exps batched) — per query the very sums of [`Gmr::predict_into`], in
/// its order, so the answer is the same bit for bit (tested).
#[cfg_attr(
    not(feature = "portable-kernels"),
    multiversion::multiversion(targets(
        "x86_64+avx512f+avx512vl+avx512dq+avx2+fma",
        "x86_64+avx2+fma"
    ))
)]
fn predict_time_blocks(
    components: &[Conditional],
    q: usize,
    queries: &[f64],
    out: &mut GmrTrajectory,
) {
    match q {
        1 => time_blocks::<1>(components, queries, out),
        2 => time_blocks::<2>(components, queries, out),
        _ => time_blocks::<3>(components, queries, out),
    }
}

#[inline(always)]
fn time_blocks<const Q: usize>(
    components: &[Conditional],
    queries: &[f64],
    out: &mut GmrTrajectory,
) {
    let k = components.len();
    // Per component and query: the log density, then the responsibility.
    let mut h = vec![0.0; k * BLOCK];
    // Per component, output and query: the component's conditional mean.
    let mut mc = vec![0.0; k * Q * BLOCK];
    for (block, xs) in queries.chunks(BLOCK).enumerate() {
        let b = xs.len();
        let mut max = [f64::NEG_INFINITY; BLOCK];
        for (c, comp) in components.iter().enumerate() {
            let (mu, w, ln) = (comp.mean_in[0], comp.whitening_in[0], comp.log_norm_in);
            let hc = &mut h[c * BLOCK..c * BLOCK + b];
            for ((lh, x), m) in hc.iter_mut().zip(xs).zip(&mut max) {
                let z = w * (x - mu);
                *lh = ln - 0.5 * (z * z);
                // Compare and select (`f64::max` is a libm call in wasm).
                *m = if *lh > *m { *lh } else { *m };
            }
        }
        let mut sum = [0.0; BLOCK];
        for c in 0..k {
            let hc = &mut h[c * BLOCK..c * BLOCK + b];
            for ((lh, m), total) in hc.iter_mut().zip(&max).zip(&mut sum) {
                *lh = crate::fastmath::exp(*lh - m);
                *total += *lh;
            }
        }
        let mut mean = [[0.0; BLOCK]; Q];
        for (c, comp) in components.iter().enumerate() {
            let mu = comp.mean_in[0];
            let hc = &mut h[c * BLOCK..c * BLOCK + b];
            for (e, total) in hc.iter_mut().zip(&sum) {
                *e /= total;
            }
            for o in 0..Q {
                let (base, slope) = (comp.mean_out[o], comp.regression[o]);
                let mco = &mut mc[(c * Q + o) * BLOCK..(c * Q + o) * BLOCK + b];
                for (((v, x), hi), m) in mco.iter_mut().zip(xs).zip(hc.iter()).zip(&mut mean[o]) {
                    *v = base + slope * (x - mu);
                    *m += hi * *v;
                }
            }
        }
        let mut cov = [[[0.0; BLOCK]; Q]; Q];
        for (c, comp) in components.iter().enumerate() {
            let hc = &h[c * BLOCK..c * BLOCK + b];
            for a in 0..Q {
                let mca = &mc[(c * Q + a) * BLOCK..(c * Q + a) * BLOCK + b];
                for bb in 0..Q {
                    let mcb = &mc[(c * Q + bb) * BLOCK..(c * Q + bb) * BLOCK + b];
                    let sigma = comp.covariance[a * Q + bb];
                    let row = &mut cov[a][bb];
                    for i in 0..b {
                        let da = mca[i] - mean[a][i];
                        row[i] += hc[i] * (sigma + da * (mcb[i] - mean[bb][i]));
                    }
                }
            }
        }
        let first = block * BLOCK;
        for i in 0..b {
            for o in 0..Q {
                out.means[(first + i) * Q + o] = mean[o][i];
                for bb in 0..Q {
                    out.covariances[(first + i) * Q * Q + o * Q + bb] = cov[o][bb][i];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gmm::Component;

    /// Pseudo-random numbers in [0, 1) (a fixed LCG: the test's data are
    /// the same on every machine).
    fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    /// The blocked path is the one-query-at-a-time path bit for bit: K 1…9
    /// components in 1 + 1…3 dimensions, queries inside, between and far
    /// outside the components (where every responsibility but one
    /// underflows), counts that leave a partial block.
    #[test]
    fn blocked_time_regression_is_the_per_query_one_bit_for_bit() {
        let mut state = 42;
        for k in 1..=9 {
            for q in 1..=3 {
                let d = q + 1;
                let components: Vec<Component> = (0..k)
                    .map(|c| {
                        let a = DMatrix::from_fn(d, d, |_, _| lcg(&mut state) - 0.5);
                        let covariance =
                            &a * a.transpose() + DMatrix::identity(d, d) * (0.01 + lcg(&mut state));
                        let mut mean = DVector::from_fn(d, |_, _| 10.0 * lcg(&mut state) - 5.0);
                        mean[0] = c as f64;
                        Component {
                            weight: 1.0 / k as f64,
                            mean,
                            covariance,
                        }
                    })
                    .collect();
                let gmr = Gmm::new(components)
                    .unwrap()
                    .condition(&[0], &(1..d).collect::<Vec<_>>())
                    .unwrap();
                let mut queries: Vec<f64> = (0..77).map(|i| -2.0 + i as f64 * 0.17).collect();
                queries.extend([-400.0, 1e3, 0.5]);
                let blocked = gmr.predict_many(&queries).unwrap();
                let mut each = GmrTrajectory {
                    output_dim: q,
                    means: vec![0.0; queries.len() * q],
                    covariances: vec![0.0; queries.len() * q * q],
                };
                gmr.predict_each(1, q, &queries, &mut each);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&blocked.means), bits(&each.means), "K {k}, q {q}");
                assert_eq!(
                    bits(&blocked.covariances),
                    bits(&each.covariances),
                    "K {k}, q {q}"
                );
            }
        }
    }
}
