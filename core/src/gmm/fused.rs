//! One EM iteration for `(t, x, y)` data (`D = 3`) in a single pass over
//! the points: per block of [`BLOCK`] points, every component's log
//! density, the log-sum-exp, the responsibilities and their moments, all
//! in the first cache level (the separate E- and M-steps write and re-read
//! `K × N` responsibilities three times). The moments are taken about each
//! component's mean of the E-step, `μ₀`, so one pass gives both:
//! `Σ r(x − μ₀)` and `Σ r(x − μ₀)(x − μ₀)ᵀ`, then `μ = μ₀ + m`,
//! `S = Σ r(x − μ₀)(x − μ₀)ᵀ − count·m mᵀ`. Near `μ₀` this loses nothing;
//! where the mean moved far (relative to the spread) the subtraction would
//! cancel, so such an iteration answers `None` and the caller runs the
//! two-pass steps instead. Where compiled for FMA, its multiply-adds are
//! fused (one rounding each instead of two, and fewer operations in the
//! hot loop: 8 % off a cold fit measured); those fits differ from
//! the unfused ones in the last bits, each held to its own fingerprints.

#[cfg(not(feature = "portable-kernels"))]
use multiversion::multiversion;

use super::*;
use crate::fastmath;

/// Points per block: the E-step's negligible-block size.
const BLOCK: usize = 16;

/// Below e^-40 a responsibility cannot change a sum that holds a 1 (as the
/// two-pass E-step).
const NEGLIGIBLE: f64 = -40.0;

/// Beyond this ratio of the scatter's trace about `μ₀` to its trace about
/// `μ` the subtraction would lose more than ~10⁻¹⁰ of the result (its
/// rounding is `ε ≈ 2.2·10⁻¹⁶` of the former).
const MOVED_TOO_FAR: f64 = 1e6;

/// The ten sums of one component: count, `Σ r d` (3), `Σ r d dᵀ` (6:
/// 00 01 02 11 12 22), four lanes each.
type Sums = [[f64; 4]; 10];

/// The result of a fused iteration: the mean log-likelihood of the E-step
/// and the M-step's components.
pub(super) struct FusedStep {
    pub(super) mean_log_likelihood: f64,
    pub(super) components: Vec<Component>,
}

/// Buffers of the fused iteration, kept across iterations.
#[derive(Default)]
pub(super) struct FusedScratch {
    /// `K × BLOCK` log densities, then exps, of the current block.
    block: Vec<f64>,
    /// Whether component `k` is live in the current block.
    live: Vec<bool>,
    sums: Vec<Sums>,
}

/// One EM iteration on `columns` (`3 × n`, by dimension) from the
/// precomputed components; `point_ll` receives each point's
/// log-likelihood. `None` when a mean moved too far for the one-pass
/// scatter (see the module notes). Without `moments`, the E-step alone:
/// the log-likelihood and no components.
#[cfg_attr(
    not(feature = "portable-kernels"),
    multiversion(targets("x86_64+avx512f+avx512vl+avx512dq+avx2+fma", "x86_64+avx2+fma"))
)]
pub(super) fn em_step_3(
    n: usize,
    columns: &[f64],
    pre: &Precomputed,
    regularization: f64,
    point_ll: &mut [f64],
    s: &mut FusedScratch,
    moments: bool,
) -> Option<FusedStep> {
    let k = pre.log_norm.len();
    s.block.resize(k * BLOCK, 0.0);
    s.live.resize(k, false);
    s.sums.clear();
    s.sums.resize(k, [[0.0; 4]; 10]);
    let (c0, rest) = columns.split_at(n);
    let (c1, c2) = rest.split_at(n);
    let mut total_ll = 0.0;
    // Where the code is compiled for FMA, the multiply-adds are fused.
    #[cfg(not(feature = "portable-kernels"))]
    let fused = multiversion::target::target_cfg_f!(target_feature = "fma");
    #[cfg(feature = "portable-kernels")]
    let fused = cfg!(target_feature = "fma");
    for start in (0..n).step_by(BLOCK) {
        let valid = BLOCK.min(n - start);
        // The points of the block; a short last block repeats its last
        // point in the unused lanes, which are then given no weight.
        let (x0, x1, x2) = (
            load(c0, start, valid),
            load(c1, start, valid),
            load(c2, start, valid),
        );
        let step = if fused {
            block_step::<true>
        } else {
            block_step::<false>
        };
        step(
            (&x0, &x1, &x2),
            valid,
            pre,
            &mut s.block,
            &mut s.live,
            &mut s.sums,
            &mut point_ll[start..start + valid],
            &mut total_ll,
            moments,
        );
    }
    let mean_log_likelihood = total_ll / n as f64;
    if !moments {
        return Some(FusedStep {
            mean_log_likelihood,
            components: Vec::new(),
        });
    }
    let sum4 = |l: [f64; 4]| (l[0] + l[1]) + (l[2] + l[3]);
    let mut components = Vec::with_capacity(k);
    for (c, sums) in s.sums.iter().enumerate() {
        let [count, d0, d1, d2, e00, e01, e02, e11, e12, e22] = sums.map(sum4);
        // As scikit-learn: a tiny floor keeps empty components finite until
        // they are re-seeded.
        let count = count + 10.0 * f64::EPSILON;
        let shift = [d0 / count, d1 / count, d2 / count];
        let moved = count * (shift[0] * shift[0] + shift[1] * shift[1] + shift[2] * shift[2]);
        let about_old = e00 + e11 + e22;
        if (about_old - moved) * MOVED_TOO_FAR < about_old {
            return None;
        }
        let old = &pre.means[c * 3..c * 3 + 3];
        let mean = [old[0] + shift[0], old[1] + shift[1], old[2] + shift[2]];
        let sd = [d0, d1, d2];
        let about = [[e00, e01, e02], [e01, e11, e12], [e02, e12, e22]];
        let scatter: [[f64; 3]; 3] =
            std::array::from_fn(|a| std::array::from_fn(|b| about[a][b] - shift[a] * sd[b]));
        components.push(kernels::component_from_moments(
            count,
            n,
            mean,
            scatter,
            regularization,
        ));
    }
    Some(FusedStep {
        mean_log_likelihood,
        components,
    })
}

/// Whether [`em_step_3`] fuses its multiply-adds on this CPU: chosen as
/// it is (the same compiled versions), so the tests know which results to
/// hold it to.
#[cfg(test)]
#[cfg_attr(
    not(feature = "portable-kernels"),
    multiversion(targets("x86_64+avx512f+avx512vl+avx512dq+avx2+fma", "x86_64+avx2+fma"))
)]
pub(super) fn fuses_multiply_adds() -> bool {
    #[cfg(not(feature = "portable-kernels"))]
    let fused = multiversion::target::target_cfg_f!(target_feature = "fma");
    #[cfg(feature = "portable-kernels")]
    let fused = cfg!(target_feature = "fma");
    fused
}

/// `BLOCK` values of a column from `start`, the last of the `valid` ones
/// repeated beyond them.
#[inline(always)]
fn load(column: &[f64], start: usize, valid: usize) -> [f64; BLOCK] {
    let mut out = [0.0; BLOCK];
    if valid == BLOCK {
        out.copy_from_slice(&column[start..start + BLOCK]);
    } else {
        out[..valid].copy_from_slice(&column[start..start + valid]);
        let last = out[valid - 1];
        out[valid..].fill(last);
    }
    out
}

/// One block: log densities of every component, the shift and the exps
/// (skipping components negligible over the whole block), the
/// normalisation, the point log-likelihoods, and each live component's
/// moments about its mean.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn block_step<const FUSED: bool>(
    (x0, x1, x2): (&[f64; BLOCK], &[f64; BLOCK], &[f64; BLOCK]),
    valid: usize,
    pre: &Precomputed,
    block: &mut [f64],
    live: &mut [bool],
    sums: &mut [Sums],
    point_ll: &mut [f64],
    total_ll: &mut f64,
    moments: bool,
) {
    let madd = |a: f64, b: f64, c: f64| if FUSED { a.mul_add(b, c) } else { a * b + c };
    let mut max = [f64::NEG_INFINITY; BLOCK];
    for (c, out) in block.chunks_exact_mut(BLOCK).enumerate() {
        let m = &pre.means[c * 3..c * 3 + 3];
        let w = &pre.whitening[c * 9..c * 9 + 9];
        let log_norm = pre.log_norm[c];
        let (w00, w10, w11, w20, w21, w22) = (w[0], w[3], w[4], w[6], w[7], w[8]);
        let lp: [f64; BLOCK] = std::array::from_fn(|l| {
            let (d0, d1, d2) = (x0[l] - m[0], x1[l] - m[1], x2[l] - m[2]);
            let z0 = w00 * d0;
            let z1 = madd(w11, d1, w10 * d0);
            let z2 = madd(w22, d2, madd(w21, d1, w20 * d0));
            madd(-0.5, madd(z2, z2, madd(z1, z1, z0 * z0)), log_norm)
        });
        out.copy_from_slice(&lp);
        // A whole new array (a blend), not a store under a condition: a
        // masked store would stall the next component's loads.
        max = std::array::from_fn(|l| if lp[l] > max[l] { lp[l] } else { max[l] });
    }
    let mut sum = [0.0; BLOCK];
    for (out, is_live) in block.chunks_exact_mut(BLOCK).zip(live.iter_mut()) {
        // Without early exit, so the test vectorises.
        let mut any = false;
        for l in 0..BLOCK {
            any |= out[l] - max[l] >= NEGLIGIBLE;
        }
        *is_live = any;
        if !any {
            continue;
        }
        for l in 0..BLOCK {
            let shifted = out[l] - max[l];
            // In [−40, 0] where it counts: no clamp needed.
            let e = if shifted < NEGLIGIBLE {
                0.0
            } else {
                fastmath::exp_in_range_with::<FUSED>(shifted)
            };
            out[l] = e;
            sum[l] += e;
        }
    }
    let mut inverse = [0.0; BLOCK];
    let mut ll = [0.0; BLOCK];
    for l in 0..BLOCK {
        inverse[l] = 1.0 / sum[l];
        // ln(sum) = −ln(1/sum), over all lanes at once (unused lanes repeat
        // a point, so theirs is finite too).
        ll[l] = max[l] - fastmath::ln(inverse[l]);
    }
    // Unused lanes of a short block weigh nothing.
    for v in &mut inverse[valid..] {
        *v = 0.0;
    }
    point_ll.copy_from_slice(&ll[..valid]);
    for v in &ll[..valid] {
        *total_ll += v;
    }
    if !moments {
        return;
    }
    for (c, (e, _)) in block
        .chunks_exact(BLOCK)
        .zip(live.iter())
        .enumerate()
        .filter(|(_, (_, &is_live))| is_live)
    {
        let m = &pre.means[c * 3..c * 3 + 3];
        let acc = &mut sums[c];
        for q in (0..BLOCK).step_by(4) {
            for l in 0..4 {
                let i = q + l;
                let r = e[i] * inverse[i];
                let (d0, d1, d2) = (x0[i] - m[0], x1[i] - m[1], x2[i] - m[2]);
                let (r0, r1, r2) = (r * d0, r * d1, r * d2);
                acc[0][l] += r;
                acc[1][l] += r0;
                acc[2][l] += r1;
                acc[3][l] += r2;
                acc[4][l] = madd(r0, d0, acc[4][l]);
                acc[5][l] = madd(r0, d1, acc[5][l]);
                acc[6][l] = madd(r0, d2, acc[6][l]);
                acc[7][l] = madd(r1, d1, acc[7][l]);
                acc[8][l] = madd(r1, d2, acc[8][l]);
                acc[9][l] = madd(r2, d2, acc[9][l]);
            }
        }
    }
}
