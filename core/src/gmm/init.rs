//! Initialisation: k-means++ (trials and Lloyd's assignment fused) and
//! time slices.

#[cfg(not(feature = "portable-kernels"))]
use multiversion::multiversion;
use rand::Rng;

/// The label of each point: which of `k` equal slices of the first
/// dimension's range holds it.
pub(super) fn time_slices(data: &[f64], dim: usize, k: usize) -> Vec<usize> {
    let (lo, hi) = data
        .iter()
        .step_by(dim)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), t| {
            (lo.min(*t), hi.max(*t))
        });
    let span = hi - lo;
    data.iter()
        .step_by(dim)
        .map(|t| {
            if span > 0.0 {
                (((t - lo) / span * k as f64) as usize).min(k - 1)
            } else {
                0
            }
        })
        .collect()
}

/// k-means++ seeding (greedy, `2 + ln K` candidates per centre, as
/// scikit-learn) followed by Lloyd iterations; returns a label per point.
pub(crate) fn kmeans(
    data: &[f64],
    dim: usize,
    k: usize,
    max_iterations: usize,
    rng: &mut impl Rng,
) -> Vec<usize> {
    kmeans_skipping(data, dim, k, max_iterations, rng, true).0
}

/// [`kmeans`], with or without Hamerly's bound (without it every point is
/// scanned every iteration: the labels must be the same); also how many
/// blocks of points the bound spared a scan.
pub(super) fn kmeans_skipping(
    data: &[f64],
    dim: usize,
    k: usize,
    max_iterations: usize,
    rng: &mut impl Rng,
    skipping: bool,
) -> (Vec<usize>, usize) {
    // A distance of fixed dimension unrolls; the generic one serves the rest.
    match dim {
        1 => kmeans_with(
            data,
            dim,
            k,
            max_iterations,
            rng,
            squared_distance_fixed::<1>,
            skipping,
        ),
        2 => kmeans_with(
            data,
            dim,
            k,
            max_iterations,
            rng,
            squared_distance_fixed::<2>,
            skipping,
        ),
        3 => kmeans_with(
            data,
            dim,
            k,
            max_iterations,
            rng,
            squared_distance_fixed::<3>,
            skipping,
        ),
        4 => kmeans_with(
            data,
            dim,
            k,
            max_iterations,
            rng,
            squared_distance_fixed::<4>,
            skipping,
        ),
        _ => kmeans_with(
            data,
            dim,
            k,
            max_iterations,
            rng,
            crate::trajectory::squared_distance,
            skipping,
        ),
    }
}

/// `a.min(b)` for values that are never NaN: a compare and select, where
/// `f64::min` is a libm call in wasm.
#[inline(always)]
pub(super) fn least(a: f64, b: f64) -> f64 {
    if b < a {
        b
    } else {
        a
    }
}

#[inline(always)]
pub(super) fn squared_distance_fixed<const D: usize>(a: &[f64], b: &[f64]) -> f64 {
    let (a, b) = (&a[..D], &b[..D]);
    let mut s = 0.0;
    for j in 0..D {
        let d = a[j] - b[j];
        s += d * d;
    }
    s
}

// Not inlined into `kmeans_skipping`: there it made one function of five
// instances, which V8's optimising compiler took 105 ms to compile in the
// page's job worker (traced) for the one instance that runs.
#[inline(never)]
pub(super) fn kmeans_with(
    data: &[f64],
    dim: usize,
    k: usize,
    max_iterations: usize,
    rng: &mut impl Rng,
    sq: impl Fn(&[f64], &[f64]) -> f64 + Copy,
    skipping: bool,
) -> (Vec<usize>, usize) {
    let n = data.len() / dim;
    let point = |i: usize| &data[i * dim..(i + 1) * dim];
    // The distance passes run over columns, all points in the vector lanes
    // (the same sums in the same order as `sq`, so the same labels).
    let mut columns = vec![0.0; dim * n];
    for (i, x) in data.chunks_exact(dim).enumerate() {
        for (j, v) in x.iter().enumerate() {
            columns[j * n + i] = *v;
        }
    }
    let mut centers: Vec<f64> = Vec::with_capacity(k * dim);
    let first = rng.random_range(0..n);
    centers.extend_from_slice(point(first));
    let mut closest = vec![0.0; n];
    squared_distances_to(&columns, n, point(first), &mut closest);
    let mut potential: f64 = closest.iter().sum();
    let trials = 2 + (k as f64).ln() as usize;
    // Each trial's `min(closest, distance to its candidate)`, trial-major.
    let mut reduced = vec![0.0; trials * n];
    let mut candidates = vec![0; trials];
    for _ in 1..k {
        // Sample points with probability ∝ their squared distance to the
        // nearest centre (uniformly when all points coincide). The draws
        // depend on `closest` only, so they all come first, in the order
        // the trials would take them.
        if potential > 0.0 {
            let targets: Vec<f64> = (0..trials)
                .map(|_| rng.random::<f64>() * potential)
                .collect();
            first_exceeding(&closest, &targets, &mut candidates);
        } else {
            for candidate in &mut candidates {
                *candidate = rng.random_range(0..n);
            }
        }
        for (row, &candidate) in reduced.chunks_exact_mut(n).zip(&candidates) {
            squared_distances_to(&columns, n, point(candidate), row);
            for (r, &c) in row.iter_mut().zip(&closest) {
                *r = least(c, *r);
            }
        }
        // The trial leaving the least potential wins (the first on ties).
        let potentials = serial_sums(&reduced, n);
        let mut best = 0;
        for (trial, &p) in potentials.iter().enumerate() {
            if p < potentials[best] {
                best = trial;
            }
        }
        centers.extend_from_slice(point(candidates[best]));
        closest.copy_from_slice(&reduced[best * n..(best + 1) * n]);
        // Σ closest, summed as the next draw's potential would be.
        potential = potentials[best];
    }

    // scikit-learn's stopping rule: total squared centre shift ≤ 1e-4 × the
    // mean per-dimension variance of the data.
    let shift_tolerance = 1e-4 * {
        let mean: Vec<f64> = (0..dim)
            .map(|j| (0..n).map(|i| data[i * dim + j]).sum::<f64>() / n as f64)
            .collect();
        (0..n).map(|i| sq(point(i), &mean)).sum::<f64>() / (n * dim) as f64
    };
    let mut labels = vec![0usize; n];
    let mut bounds = Bounds::new(n, data, skipping);
    let mut sums = vec![0.0; k * dim];
    let mut counts = vec![0usize; k];
    let mut old_center = vec![0.0; dim];
    for iteration in 0..max_iterations.max(1) {
        let changed = assign_nearest(&columns, n, &centers, &mut labels, &mut bounds);
        if !changed && iteration > 0 {
            break;
        }
        cluster_sums(data, dim, &labels, &mut sums, &mut counts);
        let (mut shift, mut largest_move) = (0.0, 0.0);
        for c in 0..k {
            old_center.copy_from_slice(&centers[c * dim..(c + 1) * dim]);
            if counts[c] == 0 {
                // An empty cluster takes the point farthest from its centre.
                let far = (0..n)
                    .max_by(|&a, &b| {
                        let da = sq(point(a), &centers[labels[a] * dim..(labels[a] + 1) * dim]);
                        let db = sq(point(b), &centers[labels[b] * dim..(labels[b] + 1) * dim]);
                        da.total_cmp(&db)
                    })
                    .unwrap_or(0);
                centers[c * dim..(c + 1) * dim].copy_from_slice(point(far));
            } else {
                for j in 0..dim {
                    let new = sums[c * dim + j] / counts[c] as f64;
                    shift += (new - centers[c * dim + j]).powi(2);
                    centers[c * dim + j] = new;
                }
            }
            largest_move = greatest(
                largest_move,
                sq(&old_center, &centers[c * dim..(c + 1) * dim]),
            );
        }
        bounds.centres_moved(largest_move.sqrt());
        if shift <= shift_tolerance {
            // Final assignment to the converged centres.
            assign_nearest(&columns, n, &centers, &mut labels, &mut bounds);
            break;
        }
    }
    (labels, bounds.skipped_blocks)
}

/// For each target, the first index where the running sum of `weights`
/// exceeds it (the last index if none does): one pass for all targets, the
/// running sum added in index order.
pub(super) fn first_exceeding(weights: &[f64], targets: &[f64], found: &mut [usize]) {
    let last = weights.len().saturating_sub(1);
    found.iter_mut().for_each(|f| *f = last);
    let mut pending: Vec<usize> = (0..targets.len()).collect();
    let smallest = |pending: &[usize]| {
        pending
            .iter()
            .map(|&t| targets[t])
            .fold(f64::INFINITY, least)
    };
    let mut next = smallest(&pending);
    let mut acc = 0.0;
    for (i, &w) in weights.iter().enumerate() {
        acc += w;
        if acc <= next {
            continue;
        }
        pending.retain(|&t| {
            let exceeded = acc > targets[t];
            if exceeded {
                found[t] = i;
            }
            !exceeded
        });
        if pending.is_empty() {
            break;
        }
        next = smallest(&pending);
    }
}

/// The sum of each row of `rows` (`n` columns), each in index order from 0:
/// up to eight rows side by side, in independent chains.
pub(super) fn serial_sums(rows: &[f64], n: usize) -> Vec<f64> {
    let mut sums = Vec::with_capacity(rows.len() / n.max(1));
    for block in rows.chunks(8 * n.max(1)) {
        let count = block.len() / n.max(1);
        let mut acc = [0.0; 8];
        for i in 0..n {
            for (a, row) in acc.iter_mut().zip(block.chunks_exact(n)) {
                *a += row[i];
            }
        }
        sums.extend_from_slice(&acc[..count]);
    }
    sums
}

/// Each cluster's point count and coordinate sums (`k × dim`), each sum in
/// point order. Time-ordered data keep a label for long runs, so the running
/// sums stay in registers and reach memory when the label changes.
pub(super) fn cluster_sums(
    data: &[f64],
    dim: usize,
    labels: &[usize],
    sums: &mut [f64],
    counts: &mut [usize],
) {
    match dim {
        1 => cluster_sums_fixed::<1>(data, labels, sums, counts),
        2 => cluster_sums_fixed::<2>(data, labels, sums, counts),
        3 => cluster_sums_fixed::<3>(data, labels, sums, counts),
        4 => cluster_sums_fixed::<4>(data, labels, sums, counts),
        _ => {
            sums.fill(0.0);
            counts.fill(0);
            for (&label, x) in labels.iter().zip(data.chunks_exact(dim)) {
                counts[label] += 1;
                for (s, v) in sums[label * dim..(label + 1) * dim].iter_mut().zip(x) {
                    *s += v;
                }
            }
        }
    }
}

pub(super) fn cluster_sums_fixed<const D: usize>(
    data: &[f64],
    labels: &[usize],
    sums: &mut [f64],
    counts: &mut [usize],
) {
    sums.fill(0.0);
    counts.fill(0);
    let Some(&first) = labels.first() else {
        return;
    };
    let (mut current, mut acc, mut count) = (first, [0.0; D], 0);
    for (&label, x) in labels.iter().zip(data.chunks_exact(D)) {
        if label != current {
            sums[current * D..(current + 1) * D].copy_from_slice(&acc);
            counts[current] += count;
            current = label;
            acc.copy_from_slice(&sums[label * D..(label + 1) * D]);
            count = 0;
        }
        for (a, v) in acc.iter_mut().zip(x) {
            *a += v;
        }
        count += 1;
    }
    sums[current * D..(current + 1) * D].copy_from_slice(&acc);
    counts[current] += count;
}

/// `out[i] = Σⱼ (xᵢⱼ − centreⱼ)²` for every point of `columns` (`dim × n`),
/// summed over `j` in order from 0 as [`squared_distance_fixed`] does.
#[cfg_attr(
    not(feature = "portable-kernels"),
    multiversion(targets("x86_64+avx512f+avx512vl+avx512dq+avx2+fma", "x86_64+avx2+fma"))
)]
pub(super) fn squared_distances_to(columns: &[f64], n: usize, center: &[f64], out: &mut [f64]) {
    let out = &mut out[..n];
    match center.len() {
        1 => squared_distances_fixed::<1>(columns, center, out),
        2 => squared_distances_fixed::<2>(columns, center, out),
        3 => squared_distances_fixed::<3>(columns, center, out),
        4 => squared_distances_fixed::<4>(columns, center, out),
        _ => {
            out.fill(0.0);
            for (j, &c) in center.iter().enumerate() {
                for (o, x) in out.iter_mut().zip(&columns[j * n..(j + 1) * n]) {
                    let d = x - c;
                    *o += d * d;
                }
            }
        }
    }
}

/// [`squared_distances_to`] in one pass for a fixed dimension: the sum
/// starts from 0 and adds the dimensions in order, as the passes do.
#[inline(always)]
pub(super) fn squared_distances_fixed<const D: usize>(
    columns: &[f64],
    center: &[f64],
    out: &mut [f64],
) {
    let n = out.len();
    let cols: [&[f64]; D] = std::array::from_fn(|j| &columns[j * n..][..n]);
    let c: [f64; D] = std::array::from_fn(|j| center[j]);
    for (i, o) in out.iter_mut().enumerate() {
        let mut total = 0.0;
        for j in 0..D {
            let d = cols[j][i] - c[j];
            total += d * d;
        }
        *o = total;
    }
}

/// Hamerly's bound for Lloyd's assignment, in its one-number form: per
/// point, how much nearer its centre is than any other (`gap`, distances
/// at its last scan). When the centres move, no centre moves more than the
/// largest move `δ`, so the gap shrinks by at most `2δ` (the triangle
/// inequality on both sides); a point whose gap outlasts the moves since
/// its scan by [`Bounds::slack`] keeps its centre without a distance
/// computed, and every other point is scanned as Lloyd's does — so the
/// labels are Lloyd's. The moves are summed into one running `drift`, and
/// each point keeps `gap + drift` at its scan: the test is one compare.
pub(super) struct Bounds {
    /// `gap + drift` at each point's last scan (−∞: never scanned).
    threshold: Vec<f64>,
    /// `Σ 2δ` over the centre updates so far.
    drift: f64,
    /// Blocks of points that kept their centres without a scan.
    skipped_blocks: usize,
    /// The bounds' own rounding, with room: a relative 1e-9 of the data's
    /// largest norm `S` (every distance between points and centres — means
    /// of points — is at most `2S`, so is each move). A gap is two
    /// computed distances' difference (error ~6ε·S); the drift gains at
    /// most `4S` per Lloyd iteration, ~1 200 S over the 300 allowed, and
    /// its sums' rounding stays below ~3e-13 S: so a skipped point's own
    /// centre is nearer than any other by more than ~1e-9 S in exact
    /// arithmetic — far beyond the relative 4ε by which the scan's computed
    /// squared distances could swap them.
    slack: f64,
}

impl Bounds {
    /// The bounds of `n` points of `data`; `skipping: false` scans every
    /// point every time.
    pub(super) fn new(n: usize, data: &[f64], skipping: bool) -> Self {
        let dim = data.len() / n.max(1);
        let largest_norm = data
            .chunks_exact(dim.max(1))
            .map(|x| x.iter().map(|v| v * v).sum::<f64>())
            .fold(0.0, greatest)
            .sqrt();
        Self {
            threshold: vec![f64::NEG_INFINITY; n],
            drift: 0.0,
            skipped_blocks: 0,
            // An infinite norm (overflow) never skips.
            slack: if skipping {
                1e-9 * largest_norm
            } else {
                f64::INFINITY
            },
        }
    }

    /// The centres moved, the farthest by `largest_move`.
    fn centres_moved(&mut self, largest_move: f64) {
        self.drift += 2.0 * largest_move;
    }
}

/// `a.max(b)` for values that are never NaN (a compare and select).
#[inline(always)]
fn greatest(a: f64, b: f64) -> f64 {
    if b > a {
        b
    } else {
        a
    }
}

/// [`assign_nearest`] for a fixed dimension `D` (`0`: the columns' own, at
/// run time): blocks of eight points where any may change centre are
/// scanned against every centre in order, their best two distances and
/// labels in registers — each distance summed over the dimensions in order
/// from 0, as [`squared_distance_fixed`] does.
#[inline(always)]
pub(super) fn nearest_fixed<const D: usize>(
    columns: &[f64],
    n: usize,
    centers: &[f64],
    labels: &mut [usize],
    bounds: &mut Bounds,
) -> bool {
    const BLOCK: usize = 8;
    let dim = if D == 0 { columns.len() / n.max(1) } else { D };
    let labels = &mut labels[..n];
    let threshold = &mut bounds.threshold[..n];
    let (drift, bar) = (bounds.drift, bounds.drift + bounds.slack);
    let mut changed = false;
    let mut x = vec![[0.0; BLOCK]; dim];
    for start in (0..n).step_by(BLOCK) {
        let lanes = BLOCK.min(n - start);
        // Whether every point of the block keeps its centre (no early
        // exit, so the test vectorises).
        let mut keep = true;
        for &t in &threshold[start..start + lanes] {
            keep &= t > bar;
        }
        if keep {
            bounds.skipped_blocks += 1;
            continue;
        }
        // The lanes' coordinates (a short last block repeats its last
        // point in lanes that are then not written).
        for (j, x_j) in x.iter_mut().enumerate() {
            let column = &columns[j * n..][..n];
            x_j.fill(column[n - 1]);
            x_j[..lanes].copy_from_slice(&column[start..start + lanes]);
        }
        let mut best = [f64::INFINITY; BLOCK];
        let mut second_best = [f64::INFINITY; BLOCK];
        let mut label = [0.0; BLOCK];
        for (c, center) in centers.chunks_exact(dim.max(1)).enumerate() {
            let c = c as f64;
            let mut d = [0.0; BLOCK];
            if D > 0 {
                for j in 0..D {
                    for l in 0..BLOCK {
                        let t = x[j][l] - center[j];
                        d[l] += t * t;
                    }
                }
            } else {
                for (x_j, center_j) in x.iter().zip(center) {
                    for l in 0..BLOCK {
                        let t = x_j[l] - center_j;
                        d[l] += t * t;
                    }
                }
            }
            for l in 0..BLOCK {
                // The second best is min(second, max(d, best)), as selects
                // (no branch, so the lanes vectorise).
                let closer = d[l] < best[l];
                let farther = if closer { best[l] } else { d[l] };
                second_best[l] = if farther < second_best[l] {
                    farther
                } else {
                    second_best[l]
                };
                best[l] = if closer { d[l] } else { best[l] };
                label[l] = if closer { c } else { label[l] };
            }
        }
        // (With one centre the gap is ∞; with infinite distances NaN,
        // which never passes the test.)
        let scanned: [f64; BLOCK] =
            std::array::from_fn(|l| (second_best[l].sqrt() - best[l].sqrt()) + drift);
        threshold[start..start + lanes].copy_from_slice(&scanned[..lanes]);
        for (old, &new) in labels[start..start + lanes].iter_mut().zip(&label) {
            let new = new as usize;
            changed |= new != *old;
            *old = new;
        }
    }
    changed
}

/// Each point's nearest centre (the first on ties), over columns, where
/// its bounds do not rule a change out; whether any label changed.
#[cfg_attr(
    not(feature = "portable-kernels"),
    multiversion(targets("x86_64+avx512f+avx512vl+avx512dq+avx2+fma", "x86_64+avx2+fma"))
)]
pub(super) fn assign_nearest(
    columns: &[f64],
    n: usize,
    centers: &[f64],
    labels: &mut [usize],
    bounds: &mut Bounds,
) -> bool {
    // The labels ride as f64 in the lanes beside the distances (wasm's
    // 32-bit usize would mix lane widths and not vectorise). From (∞, 0):
    // an infinite distance keeps label 0.
    match columns.len() / n.max(1) {
        1 => nearest_fixed::<1>(columns, n, centers, labels, bounds),
        2 => nearest_fixed::<2>(columns, n, centers, labels, bounds),
        3 => nearest_fixed::<3>(columns, n, centers, labels, bounds),
        4 => nearest_fixed::<4>(columns, n, centers, labels, bounds),
        _ => nearest_fixed::<0>(columns, n, centers, labels, bounds),
    }
}
