//! The E- and M-step kernels: log densities and moments over contiguous
//! columns, fixed-dimension versions, compiled per instruction set.

#[cfg(not(feature = "portable-kernels"))]
use multiversion::multiversion;
use nalgebra::{DMatrix, DVector};

use crate::fastmath;

use super::*;
use crate::fastmath::dot;

/// [`log_densities_fixed`] for any dimension, in passes over the points.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn log_densities_any(
    d: usize,
    n: usize,
    columns: &[f64],
    mean: &[f64],
    whitening: &[f64],
    log_norm: f64,
    out: &mut [f64],
    s: &mut Scratch,
) {
    for j in 0..d {
        let column = &columns[j * n..(j + 1) * n];
        for (o, x) in s.centred[j * n..(j + 1) * n].iter_mut().zip(column) {
            *o = x - mean[j];
        }
    }
    out.fill(0.0);
    for r in 0..d {
        s.row.fill(0.0);
        for col in 0..=r {
            let w = whitening[r * d + col];
            for (z, x) in s.row.iter_mut().zip(&s.centred[col * n..(col + 1) * n]) {
                *z += w * x;
            }
        }
        for (o, z) in out.iter_mut().zip(&s.row) {
            *o += z * z;
        }
    }
    for o in out.iter_mut() {
        *o = log_norm - 0.5 * *o;
    }
}

/// `ln πₖ N(xᵢ)` of one component for every point in one pass: the mean and
/// the whitening matrix in registers, points in the vector lanes.
#[inline(always)]
pub(super) fn log_densities_fixed<const D: usize>(
    columns: &[f64],
    n: usize,
    mean: &[f64],
    whitening: &[f64],
    log_norm: f64,
    out: &mut [f64],
) {
    // Re-sliced to exactly `n`: the bounds checks leave the loop.
    let cols: [&[f64]; D] = std::array::from_fn(|j| &columns[j * n..][..n]);
    let mu: [f64; D] = std::array::from_fn(|j| mean[j]);
    let w: [[f64; D]; D] = std::array::from_fn(|r| std::array::from_fn(|c| whitening[r * D + c]));
    let out = &mut out[..n];
    for i in 0..n {
        let mut diff = [0.0; D];
        for j in 0..D {
            diff[j] = cols[j][i] - mu[j];
        }
        let mut total = 0.0;
        for r in 0..D {
            let mut z = 0.0;
            for c in 0..=r {
                z += w[r][c] * diff[c];
            }
            total += z * z;
        }
        out[i] = log_norm - 0.5 * total;
    }
}

/// [`log_densities_fixed`] for `D = 3` (the studio's `(t, x, y)`) as one
/// zipped iteration, which the loop vectoriser takes, updating each point's
/// running maximum `max` in the same pass.
#[inline(always)]
pub(super) fn log_densities_3(
    columns: &[f64],
    n: usize,
    mean: &[f64],
    whitening: &[f64],
    log_norm: f64,
    out: &mut [f64],
    max: &mut [f64],
) {
    let (c0, rest) = columns.split_at(n);
    let (c1, c2) = rest.split_at(n);
    let [m0, m1, m2] = [mean[0], mean[1], mean[2]];
    let (w00, w10, w11) = (whitening[0], whitening[3], whitening[4]);
    let (w20, w21, w22) = (whitening[6], whitening[7], whitening[8]);
    let points = out
        .iter_mut()
        .zip(&mut max[..n])
        .zip(c0)
        .zip(c1)
        .zip(&c2[..n]);
    for ((((o, m), x0), x1), x2) in points {
        let (d0, d1, d2) = (x0 - m0, x1 - m1, x2 - m2);
        let z0 = w00 * d0;
        let z1 = w10 * d0 + w11 * d1;
        let z2 = w20 * d0 + w21 * d1 + w22 * d2;
        let lp = log_norm - 0.5 * (z0 * z0 + z1 * z1 + z2 * z2);
        *o = lp;
        *m = if lp > *m { lp } else { *m };
    }
}

/// A component's weight sum, mean and (unnormalised) scatter from its
/// responsibilities `r` in two fused passes (means first), four points per
/// step in independent sums so the passes vectorise.
#[inline(always)]
pub(super) fn moments_fixed<const D: usize>(
    columns: &[f64],
    n: usize,
    r: &[f64],
) -> (f64, [f64; D], [[f64; D]; D]) {
    let cols: [&[f64]; D] = std::array::from_fn(|j| &columns[j * n..][..n]);
    let r = &r[..n];
    let chunks = n / 4;
    let mut weight = [0.0; 4];
    let mut first = [[0.0; 4]; D];
    for chunk in 0..chunks {
        for l in 0..4 {
            let i = 4 * chunk + l;
            weight[l] += r[i];
            for j in 0..D {
                first[j][l] += r[i] * cols[j][i];
            }
        }
    }
    let mut count = (weight[0] + weight[1]) + (weight[2] + weight[3]);
    let mut sums: [f64; D] =
        std::array::from_fn(|j| (first[j][0] + first[j][1]) + (first[j][2] + first[j][3]));
    for i in 4 * chunks..n {
        count += r[i];
        for j in 0..D {
            sums[j] += r[i] * cols[j][i];
        }
    }
    // As scikit-learn: a tiny floor keeps empty components finite until
    // they are re-seeded.
    count += 10.0 * f64::EPSILON;
    let mean: [f64; D] = std::array::from_fn(|j| sums[j] / count);
    let mut second = [[[0.0; 4]; D]; D];
    for chunk in 0..chunks {
        for l in 0..4 {
            let i = 4 * chunk + l;
            let mut diff = [0.0; D];
            for j in 0..D {
                diff[j] = cols[j][i] - mean[j];
            }
            for a in 0..D {
                let ra = r[i] * diff[a];
                for b in a..D {
                    second[a][b][l] += ra * diff[b];
                }
            }
        }
    }
    let mut scatter = [[0.0; D]; D];
    for a in 0..D {
        for b in a..D {
            let lanes = second[a][b];
            scatter[a][b] = (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]);
        }
    }
    for i in 4 * chunks..n {
        for a in 0..D {
            let ra = r[i] * (cols[a][i] - mean[a]);
            for b in a..D {
                scatter[a][b] += ra * (cols[b][i] - mean[b]);
            }
        }
    }
    (count, mean, scatter)
}

/// [`moments_fixed`] for `D = 3`: four points a step in named four-lane
/// sums (which stay in vector registers), over the runs of 16-point blocks
/// whose responsibilities are not all exactly 0 (the E-step zeroes its
/// negligible blocks whole; zero products change no sum, bit for bit).
#[inline(always)]
pub(super) fn moments_3(columns: &[f64], n: usize, r: &[f64]) -> (f64, [f64; 3], [[f64; 3]; 3]) {
    type Lanes = [f64; 4];
    // One bounds check per quad (the slice's), not four.
    #[inline(always)]
    fn quad(v: &[f64], i: usize) -> Lanes {
        let mut q = [0.0; 4];
        q.copy_from_slice(&v[i..i + 4]);
        q
    }
    #[inline(always)]
    fn add_product(acc: &mut Lanes, a: Lanes, b: Lanes) {
        for l in 0..4 {
            acc[l] += a[l] * b[l];
        }
    }
    let sum4 = |l: Lanes| (l[0] + l[1]) + (l[2] + l[3]);
    let (c0, rest) = columns.split_at(n);
    let (c1, c2) = rest.split_at(n);
    let (c0, c1, c2, r) = (&c0[..n], &c1[..n], &c2[..n], &r[..n]);
    let body = n - n % 4;
    // Blocks of 16 points (the E-step's, which it zeroes whole) with a
    // responsibility above 0, tested once per block without early exit so
    // the test vectorises. A zero quad inside a live block adds ±0 products
    // to sums that start at +0, which changes no sum, bit for bit.
    const BLOCK: usize = 16;
    let tail = body / BLOCK * BLOCK;
    // Runs of consecutive live blocks, then the last part block.
    let mut runs: Vec<(usize, usize)> = Vec::new();
    for start in (0..tail).step_by(BLOCK) {
        let mut live = false;
        for &w in &r[start..start + BLOCK] {
            live |= w != 0.0;
        }
        match runs.last_mut() {
            Some((_, end)) if live && *end == start => *end += BLOCK,
            _ if live => runs.push((start, start + BLOCK)),
            _ => {}
        }
    }
    match runs.last_mut() {
        Some((_, end)) if *end == tail => *end = body,
        _ => runs.push((tail, body)),
    }
    let (mut count, mut s0, mut s1, mut s2) = ([0.0; 4], [0.0; 4], [0.0; 4], [0.0; 4]);
    for &(start, end) in &runs {
        for i in (start..end).step_by(4) {
            let w = quad(r, i);
            for l in 0..4 {
                count[l] += w[l];
            }
            add_product(&mut s0, w, quad(c0, i));
            add_product(&mut s1, w, quad(c1, i));
            add_product(&mut s2, w, quad(c2, i));
        }
    }
    let mut sums = [sum4(count), sum4(s0), sum4(s1), sum4(s2)];
    for i in body..n {
        sums[0] += r[i];
        sums[1] += r[i] * c0[i];
        sums[2] += r[i] * c1[i];
        sums[3] += r[i] * c2[i];
    }
    // As scikit-learn: a tiny floor keeps empty components finite until
    // they are re-seeded.
    let count = sums[0] + 10.0 * f64::EPSILON;
    let mean = [sums[1] / count, sums[2] / count, sums[3] / count];
    // The six distinct entries of the scatter: 00 01 02 11 12 22, each its
    // own four-lane sum (named, so they stay in registers).
    let (mut e00, mut e01, mut e02) = ([0.0; 4], [0.0; 4], [0.0; 4]);
    let (mut e11, mut e12, mut e22) = ([0.0; 4], [0.0; 4], [0.0; 4]);
    for &(start, end) in &runs {
        for i in (start..end).step_by(4) {
            let w = quad(r, i);
            let (x0, x1, x2) = (quad(c0, i), quad(c1, i), quad(c2, i));
            let d0: Lanes = std::array::from_fn(|l| x0[l] - mean[0]);
            let d1: Lanes = std::array::from_fn(|l| x1[l] - mean[1]);
            let d2: Lanes = std::array::from_fn(|l| x2[l] - mean[2]);
            let w0: Lanes = std::array::from_fn(|l| w[l] * d0[l]);
            let w1: Lanes = std::array::from_fn(|l| w[l] * d1[l]);
            let w2: Lanes = std::array::from_fn(|l| w[l] * d2[l]);
            add_product(&mut e00, w0, d0);
            add_product(&mut e01, w0, d1);
            add_product(&mut e02, w0, d2);
            add_product(&mut e11, w1, d1);
            add_product(&mut e12, w1, d2);
            add_product(&mut e22, w2, d2);
        }
    }
    let mut e = [e00, e01, e02, e11, e12, e22].map(sum4);
    for i in body..n {
        let (d0, d1, d2) = (c0[i] - mean[0], c1[i] - mean[1], c2[i] - mean[2]);
        let (w0, w1) = (r[i] * d0, r[i] * d1);
        e[0] += w0 * d0;
        e[1] += w0 * d1;
        e[2] += w0 * d2;
        e[3] += w1 * d1;
        e[4] += w1 * d2;
        e[5] += r[i] * d2 * d2;
    }
    let scatter = [[e[0], e[1], e[2]], [e[1], e[3], e[4]], [e[2], e[4], e[5]]];
    (count, mean, scatter)
}

/// A component from its moments.
pub(super) fn component_from_moments<const D: usize>(
    count: f64,
    n: usize,
    mean: [f64; D],
    scatter: [[f64; D]; D],
    regularization: f64,
) -> Component {
    Component {
        weight: count / n as f64,
        mean: DVector::from_column_slice(&mean),
        covariance: DMatrix::from_fn(D, D, |a, b| {
            scatter[a.min(b)][a.max(b)] / count + if a == b { regularization } else { 0.0 }
        }),
    }
}

/// The E-step: `ln πₖ N(xᵢ) = log_normₖ − ½‖L⁻¹(xᵢ − μₖ)‖²` a component at
/// a time (`z_r = Σ_{c ≤ r} W[r][c](x_c − μ_c)` over all points at once),
/// then log-sum-exp per point: the shift (never all-zero responsibilities,
/// even far from every component), the exps and their sums, the
/// normalisation. Returns the mean log-likelihood.
#[cfg_attr(
    not(feature = "portable-kernels"),
    multiversion(targets("x86_64+avx512f+avx512vl+avx512dq+avx2+fma", "x86_64+avx2+fma"))
)]
pub(super) fn e_step_kernel(
    d: usize,
    n: usize,
    columns: &[f64],
    pre: &Precomputed,
    resp: &mut [f64],
    s: &mut Scratch,
) -> f64 {
    // Each point's largest `ln πₖ N(xᵢ)`, over the components in order (a
    // compare and select — the values are finite; `f64::max` is a libm call
    // in wasm, which handles NaN).
    s.point_max.fill(f64::NEG_INFINITY);
    for (c, out) in resp.chunks_exact_mut(n).enumerate() {
        let mean = &pre.means[c * d..(c + 1) * d];
        let whitening = &pre.whitening[c * d * d..(c + 1) * d * d];
        let log_norm = pre.log_norm[c];
        // One fused pass per component where the dimension is a literal;
        // for (t, x, y) it takes the maximum in the same pass.
        match d {
            1 => log_densities_fixed::<1>(columns, n, mean, whitening, log_norm, out),
            2 => log_densities_fixed::<2>(columns, n, mean, whitening, log_norm, out),
            3 => {
                log_densities_3(columns, n, mean, whitening, log_norm, out, &mut s.point_max);
                continue;
            }
            4 => log_densities_fixed::<4>(columns, n, mean, whitening, log_norm, out),
            _ => log_densities_any(d, n, columns, mean, whitening, log_norm, out, s),
        }
        for (m, lp) in s.point_max.iter_mut().zip(out.iter()) {
            *m = if *lp > *m { *lp } else { *m };
        }
    }
    let max = &mut s.point_max;
    let sum = &mut s.point_sum;
    sum.fill(0.0);
    // Below e^-40 ≈ 4e-18 a responsibility cannot change a sum that holds a
    // 1: exactly 0. Components are local (in time, for trajectories), so
    // whole runs of neighbouring points are negligible for one: a block that
    // is all below skips its exps (the same zeros, bit for bit); the others
    // run the plain elementwise loop, which vectorises.
    const BLOCK: usize = 16;
    for row in resp.chunks_exact_mut(n) {
        let blocks = row
            .chunks_mut(BLOCK)
            .zip(max.chunks(BLOCK))
            .zip(sum.chunks_mut(BLOCK));
        for ((v, m), total) in blocks {
            // Without early exit, so the test vectorises.
            let mut live = false;
            for (v, m) in v.iter().zip(m) {
                live |= v - m >= -40.0;
            }
            if !live {
                v.fill(0.0);
                continue;
            }
            for ((v, m), total) in v.iter_mut().zip(m).zip(total.iter_mut()) {
                let shifted = *v - m;
                let e = if shifted < -40.0 {
                    0.0
                } else {
                    fastmath::exp(shifted)
                };
                *v = e;
                *total += e;
            }
        }
    }
    for total in sum.iter_mut() {
        *total = 1.0 / *total;
    }
    for row in resp.chunks_exact_mut(n) {
        for (v, inverse) in row.iter_mut().zip(sum.iter()) {
            *v *= inverse;
        }
    }
    for ((ll, m), inverse) in s.point_ll.iter_mut().zip(max.iter()).zip(sum.iter()) {
        // ln(sum) = −ln(1/sum).
        *ll = m - fastmath::ln(*inverse);
    }
    // The sum apart from the loop above, which then vectorises.
    let ones = [1.0; 4];
    let total: f64 = s.point_ll.chunks(4).map(|c| dot(c, &ones[..c.len()])).sum();
    total / n as f64
}

/// The M-step: weights, means, covariances from `K × N` responsibilities
/// (two passes, means first: a one-pass Σx² − μ² suffers cancellation at
/// large coordinates).
#[cfg_attr(
    not(feature = "portable-kernels"),
    multiversion(targets("x86_64+avx512f+avx512vl+avx512dq+avx2+fma", "x86_64+avx2+fma"))
)]
pub(super) fn m_step_kernel(
    d: usize,
    n: usize,
    columns: &[f64],
    resp: &[f64],
    regularization: f64,
    s: &mut Scratch,
) -> Vec<Component> {
    let mut components = Vec::with_capacity(resp.len() / n.max(1));
    for r in resp.chunks_exact(n) {
        // One component from the moments of a fixed-dimension kernel.
        macro_rules! push_from {
            ($moments:expr) => {{
                let (count, mean, scatter) = $moments;
                components.push(component_from_moments(
                    count,
                    n,
                    mean,
                    scatter,
                    regularization,
                ));
                continue;
            }};
        }
        match d {
            1 => push_from!(moments_fixed::<1>(columns, n, r)),
            2 => push_from!(moments_fixed::<2>(columns, n, r)),
            3 => push_from!(moments_3(columns, n, r)),
            4 => push_from!(moments_fixed::<4>(columns, n, r)),
            _ => {}
        }
        // As scikit-learn: a tiny floor keeps empty components finite
        // until they are re-seeded.
        let count = r.iter().sum::<f64>() + 10.0 * f64::EPSILON;
        let mean: Vec<f64> = (0..d)
            .map(|j| dot(r, &columns[j * n..(j + 1) * n]) / count)
            .collect();
        for j in 0..d {
            let column = &columns[j * n..(j + 1) * n];
            for (o, x) in s.centred[j * n..(j + 1) * n].iter_mut().zip(column) {
                *o = x - mean[j];
            }
        }
        let mut covariance = DMatrix::zeros(d, d);
        for a in 0..d {
            let ca = &s.centred[a * n..(a + 1) * n];
            for (o, (x, w)) in s.row.iter_mut().zip(ca.iter().zip(r)) {
                *o = w * x;
            }
            for b in a..d {
                let v = dot(&s.row, &s.centred[b * n..(b + 1) * n]) / count;
                covariance[(a, b)] = v;
                covariance[(b, a)] = v;
            }
            covariance[(a, a)] += regularization;
        }
        components.push(Component {
            weight: count / n as f64,
            mean: DVector::from_vec(mean),
            covariance,
        });
    }
    components
}
