//! Dynamic time warping (Li et al. 2018, Eq. 4–5): dependent multi-dimensional
//! DTW with a Sakoe–Chiba band, alignment of demonstrations onto a reference's
//! time base, medoid selection and DTW barycentre averaging (Petitjean 2011).
//!
//! ```
//! use lfd_core::dtw::{dtw, DtwParams};
//! let a = [0.0, 1.0, 2.0, 3.0];
//! let b = [0.0, 0.0, 1.0, 2.0, 3.0];
//! let r = dtw(&a, &b, 1, &DtwParams::default()).unwrap();
//! assert_eq!(r.distance, 0.0);
//! ```

#[cfg(not(feature = "portable-kernels"))]
use multiversion::multiversion;
use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, Error, Result};

use crate::trajectory::Stroke;

/// How local costs are accumulated along the warping path.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum DtwCost {
    /// Σ ‖aᵢ − bⱼ‖ (Li et al. 2018, Eq. 4–5): the default.
    #[default]
    Sum,
    /// √(Σ ‖aᵢ − bⱼ‖²), the value `dtaidistance` and `tslearn` report.
    SqrtOfSquares,
}

/// DTW options.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DtwParams {
    /// Sakoe–Chiba band radius in samples: cell `(i, j)` is allowed when
    /// `|i − j| ≤ band`. `None` is unconstrained. A radius below `|N − M|`
    /// cannot reach the end corner, so it is widened to `|N − M|` and the
    /// result carries a [`DtwWarning::BandWidened`].
    pub band: Option<usize>,
    /// Accumulation rule.
    pub cost: DtwCost,
    /// Also return the accumulated-cost matrix (the studio draws it).
    pub keep_matrix: bool,
}

impl DtwParams {
    /// Unconstrained DTW with the sum cost.
    pub fn new() -> Self {
        Self::default()
    }

    /// With a Sakoe–Chiba band of radius `radius` samples.
    pub fn band(mut self, radius: usize) -> Self {
        self.band = Some(radius);
        self
    }

    /// With the given accumulation rule.
    pub fn cost(mut self, cost: DtwCost) -> Self {
        self.cost = cost;
        self
    }

    /// Keep the accumulated-cost matrix in the result.
    pub fn keep_matrix(mut self, keep: bool) -> Self {
        self.keep_matrix = keep;
        self
    }
}

/// Something DTW did differently from what was asked, and says so.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum DtwWarning {
    /// The band radius was too small to reach the end and was widened.
    BandWidened { requested: usize, used: usize },
}

impl std::fmt::Display for DtwWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::BandWidened { requested, used } => write!(
                f,
                "DTW band radius {requested} cannot reach the end of sequences whose lengths differ by {used}; widened to {used}"
            ),
        }
    }
}

/// Accumulated costs `D(i, j)`, row-major `rows × cols`; `+∞` outside the band.
#[derive(Clone, Debug, PartialEq)]
pub struct CostMatrix {
    pub rows: usize,
    pub cols: usize,
    pub values: Vec<f64>,
}

impl CostMatrix {
    /// `D(i, j)`.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.values[i * self.cols + j]
    }
}

/// The result of one DTW.
#[derive(Clone, Debug, PartialEq)]
pub struct DtwResult {
    /// The DTW distance under the chosen [`DtwCost`].
    pub distance: f64,
    /// Matched index pairs from `(0, 0)` to `(N−1, M−1)`, monotone and
    /// continuous.
    pub path: Vec<(usize, usize)>,
    /// The band radius actually used (`None`: unconstrained).
    pub band: Option<usize>,
    /// Set when the request was adjusted.
    pub warning: Option<DtwWarning>,
    /// The accumulated-cost matrix, when asked for.
    pub matrix: Option<CostMatrix>,
}

/// `a.min(b)` without NaN handling (costs are never NaN): one instruction on
/// the DP's critical path instead of four.
#[inline(always)]
fn min(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// Per row of an `n × m` grid: first column, last column (inclusive) and the
/// row's offset into contiguous storage; and the number of cells in all.
fn band_rows(n: usize, m: usize, band: Option<usize>) -> (Vec<(usize, usize, usize)>, usize) {
    let mut rows = Vec::with_capacity(n);
    let mut offset = 0;
    for i in 0..n {
        let (lo, hi) = match band {
            Some(r) => (i.saturating_sub(r), (i + r).min(m - 1)),
            None => (0, m - 1),
        };
        rows.push((lo, hi, offset));
        offset += hi - lo + 1;
    }
    (rows, offset)
}

/// What the DP accumulates: one cost, or one cost per lane of
/// [`dtw_to_many`]'s side-by-side alignments.
trait Accumulated: Copy {
    const INFINITY: Self;
    const ZERO: Self;
    fn plus(self, other: Self) -> Self;
    fn least(self, other: Self) -> Self;
}

impl Accumulated for f64 {
    const INFINITY: Self = f64::INFINITY;
    const ZERO: Self = 0.0;
    #[inline(always)]
    fn plus(self, other: Self) -> Self {
        self + other
    }
    #[inline(always)]
    fn least(self, other: Self) -> Self {
        min(self, other)
    }
}

impl<const N: usize> Accumulated for [f64; N] {
    const INFINITY: Self = [f64::INFINITY; N];
    const ZERO: Self = [0.0; N];
    #[inline(always)]
    fn plus(self, other: Self) -> Self {
        std::array::from_fn(|l| self[l] + other[l])
    }
    #[inline(always)]
    fn least(self, other: Self) -> Self {
        std::array::from_fn(|l| min(self[l], other[l]))
    }
}

/// Fills a banded grid laid out by [`band_rows`], appending row by row to
/// `acc`: `D(i,j) = c(i,j) + min(D(i−1,j−1), D(i−1,j), D(i,j−1))`.
///
/// `local_row(i, lo, hi, row)` first writes the row's local costs into the
/// row itself (where they vectorise), which the recursion then accumulates in
/// place. Band rows only move right by at most one column per row, so inside
/// a row only the first cell can miss its diagonal and only the last its
/// upper neighbour: the loop between them needs no bounds tests.
#[inline(always)]
fn fill_rows<V: Accumulated>(
    rows: &[(usize, usize, usize)],
    acc: &mut Vec<V>,
    local_row: impl Fn(usize, usize, usize, &mut [V]),
) {
    acc.clear();
    for i in 0..rows.len() {
        let (lo, hi, off) = rows[i];
        acc.resize(off + hi - lo + 1, V::ZERO);
        let (before, row) = acc.split_at_mut(off);
        local_row(i, lo, hi, row);
        if i == 0 {
            let mut left = V::ZERO;
            for cell in row.iter_mut() {
                left = left.plus(*cell);
                *cell = left;
            }
            continue;
        }
        let (plo, phi, poff) = rows[i - 1];
        let prev = &before[poff..=poff + phi - plo];
        // First cell: up is prev[lo − plo]; the diagonal exists when lo > plo.
        let up = if lo <= phi {
            prev[lo - plo]
        } else {
            V::INFINITY
        };
        let diag = if lo > plo {
            prev[lo - 1 - plo]
        } else {
            V::INFINITY
        };
        let mut left = row[0].plus(up.least(diag));
        row[0] = left;
        // Cells with both neighbours in the previous row.
        let inner_end = hi.min(phi);
        for j in lo + 1..=inner_end {
            let up = prev[j - plo];
            let diag = prev[j - 1 - plo];
            left = row[j - lo].plus(up.least(diag).least(left));
            row[j - lo] = left;
        }
        // A last cell beyond the previous row has only diagonal and left.
        if hi > phi && hi > lo {
            let diag = prev[hi - 1 - plo];
            row[hi - lo] = row[hi - lo].plus(diag.least(left));
        }
    }
}

/// The cells of each row inside the band, stored contiguously.
struct BandedGrid {
    cols: usize,
    /// Per row: first column, last column (inclusive), offset into `acc`.
    rows: Vec<(usize, usize, usize)>,
    acc: Vec<f64>,
}

impl BandedGrid {
    fn new(n: usize, m: usize, band: Option<usize>) -> Self {
        let (rows, cells) = band_rows(n, m, band);
        Self {
            cols: m,
            rows,
            acc: Vec::with_capacity(cells),
        }
    }

    #[inline]
    fn get(&self, i: usize, j: usize) -> f64 {
        let (lo, hi, off) = self.rows[i];
        if j < lo || j > hi {
            f64::INFINITY
        } else {
            self.acc[off + j - lo]
        }
    }

    /// Fills the grid with local costs from `local_row` (see [`fill_rows`]).
    fn fill(&mut self, local_row: impl Fn(usize, usize, usize, &mut [f64])) {
        fill_rows(&self.rows, &mut self.acc, local_row);
    }

    fn path(&self) -> Vec<(usize, usize)> {
        backtrack(self.rows.len(), self.cols, |i, j| self.get(i, j))
    }

    fn to_matrix(&self) -> CostMatrix {
        let (n, m) = (self.rows.len(), self.cols);
        let mut values = vec![f64::INFINITY; n * m];
        for (i, &(lo, hi, off)) in self.rows.iter().enumerate() {
            values[i * m + lo..=i * m + hi].copy_from_slice(&self.acc[off..=off + hi - lo]);
        }
        CostMatrix {
            rows: n,
            cols: m,
            values,
        }
    }
}

/// The warping path from `(n−1, m−1)` back to `(0, 0)` through the cheapest
/// predecessor (diagonal first on ties, then up), returned in forward order.
fn backtrack(n: usize, m: usize, get: impl Fn(usize, usize) -> f64) -> Vec<(usize, usize)> {
    let (mut i, mut j) = (n - 1, m - 1);
    let mut path = Vec::with_capacity(n + m);
    path.push((i, j));
    while i > 0 || j > 0 {
        (i, j) = if i == 0 {
            (0, j - 1)
        } else if j == 0 {
            (i - 1, 0)
        } else {
            let diag = get(i - 1, j - 1);
            let up = get(i - 1, j);
            let left = get(i, j - 1);
            if diag <= up && diag <= left {
                (i - 1, j - 1)
            } else if up <= left {
                (i - 1, j)
            } else {
                (i, j - 1)
            }
        };
        path.push((i, j));
    }
    path.reverse();
    path
}

fn check_sequence(what: &'static str, values: &[f64], dim: usize) -> Result<usize> {
    if dim == 0 {
        return Err(Error::ZeroDimension);
    }
    if values.is_empty() {
        return Err(Error::TooFewSamples { needed: 1, got: 0 });
    }
    if values.len() % dim != 0 {
        return Err(Error::ShapeMismatch {
            what,
            len: values.len(),
            count: values.len() / dim,
            dim,
        });
    }
    ensure_finite(what, values, dim)?;
    Ok(values.len() / dim)
}

/// Fills a grid for two flat sequences with a local cost specialised for the
/// common dimensions (so the inner loop is unrolled).
fn fill_grid(grid: &mut BandedGrid, a: &[f64], b: &[f64], dim: usize, cost: DtwCost) {
    macro_rules! fill_with {
        ($d:expr) => {{
            let d = $d;
            // Squared distances of a[i] to b[lo..=hi], into `row`.
            let squares = |i: usize, lo: usize, hi: usize, row: &mut [f64]| {
                let pa = &a[i * d..i * d + d];
                let pbs = b[lo * d..(hi + 1) * d].chunks_exact(d);
                for (cell, pb) in row.iter_mut().zip(pbs) {
                    let mut s = 0.0;
                    for k in 0..d {
                        let diff = pa[k] - pb[k];
                        s += diff * diff;
                    }
                    *cell = s;
                }
            };
            match cost {
                DtwCost::Sum => grid.fill(|i, lo, hi, row| {
                    squares(i, lo, hi, row);
                    row.iter_mut().for_each(|c| *c = c.sqrt());
                }),
                DtwCost::SqrtOfSquares => grid.fill(squares),
            }
        }};
    }
    match dim {
        1 => fill_with!(1),
        2 => fill_with!(2),
        3 => fill_with!(3),
        _ => fill_with!(dim),
    }
}

/// The band DTW runs with for lengths `n` and `m`, and the warning when the
/// requested one had to be widened to reach the end.
fn resolve_band(
    n: usize,
    m: usize,
    requested: Option<usize>,
) -> (Option<usize>, Option<DtwWarning>) {
    let gap = n.abs_diff(m);
    match requested {
        Some(r) if r < gap => (
            Some(gap),
            Some(DtwWarning::BandWidened {
                requested: r,
                used: gap,
            }),
        ),
        // A band as wide as the longer sequence constrains nothing.
        Some(r) if r >= n.max(m) => (None, None),
        other => (other, None),
    }
}

/// The DTW distance from the accumulated cost of the last cell.
fn distance_of(total: f64, cost: DtwCost) -> Result<f64> {
    let distance = match cost {
        DtwCost::Sum => total,
        DtwCost::SqrtOfSquares => total.sqrt(),
    };
    if !distance.is_finite() {
        return Err(Error::Numerical(format!(
            "DTW distance overflowed ({distance}); coordinates are too large"
        )));
    }
    Ok(distance)
}

/// DTW between two flat row-major sequences of `dim`-dimensional points
/// (lengths `N` and `M` may differ).
pub fn dtw(a: &[f64], b: &[f64], dim: usize, params: &DtwParams) -> Result<DtwResult> {
    let n = check_sequence("first DTW sequence", a, dim)?;
    let m = check_sequence("second DTW sequence", b, dim)?;
    let (band, warning) = resolve_band(n, m, params.band);
    let mut grid = BandedGrid::new(n, m, band);
    fill_grid(&mut grid, a, b, dim, params.cost);
    Ok(DtwResult {
        distance: distance_of(grid.get(n - 1, m - 1), params.cost)?,
        path: grid.path(),
        band,
        warning,
        matrix: params.keep_matrix.then(|| grid.to_matrix()),
    })
}

/// At most how many alignments [`dtw_to_many`] runs side by side in one DP:
/// two AVX2 vectors (four wasm `f64x2`), so that each cell's add → min chain
/// in one vector overlaps the other's instead of waiting on it. Smaller
/// groups take the smallest even lane count that holds them, since every lane
/// pays a square root per cell, the DP's throughput bound.
const LANES: usize = 8;

/// DTW of `a` against each of `others`, the same results as [`dtw_strokes`]
/// one by one, bit for bit. Sequences of equal length (every demo after
/// resampling) share one band layout, so up to [`LANES`] of them fill one
/// grid of lane vectors together: the DP's latency chain, which bounds a
/// single DTW, is paid once for all of them.
pub fn dtw_to_many(a: &Stroke, others: &[&Stroke], params: &DtwParams) -> Result<Vec<DtwResult>> {
    let dim = a.dim();
    if let Some(bad) = others.iter().find(|b| b.dim() != dim) {
        return Err(Error::DimensionMismatch {
            expected: dim,
            got: bad.dim(),
        });
    }
    let n = check_sequence("first DTW sequence", a.positions(), dim)?;
    for b in others {
        check_sequence("second DTW sequence", b.positions(), dim)?;
    }
    let mut results: Vec<Option<DtwResult>> = vec![None; others.len()];
    // Group by length, in the order of first appearance.
    let mut pending: Vec<usize> = (0..others.len()).collect();
    while let Some(&first) = pending.first() {
        let m = others[first].len();
        let (group, rest): (Vec<usize>, Vec<usize>) =
            pending.iter().partition(|&&i| others[i].len() == m);
        pending = rest;
        for chunk in group.chunks(LANES) {
            if chunk.len() == 1 || params.keep_matrix {
                for &i in chunk {
                    results[i] = Some(dtw_strokes(a, others[i], params)?);
                }
                continue;
            }
            let (band, warning) = resolve_band(n, m, params.band);
            let input = LaneInput {
                a: a.positions(),
                others,
                chunk,
                rows: band_rows(n, m, band).0,
                dim,
                cost: params.cost,
            };
            let totals_and_paths = match chunk.len() {
                2 => input.run::<2>(),
                3 | 4 => input.run::<4>(),
                5 | 6 => input.run::<6>(),
                _ => input.run::<LANES>(),
            };
            for (&i, (total, path)) in chunk.iter().zip(totals_and_paths) {
                results[i] = Some(DtwResult {
                    distance: distance_of(total, params.cost)?,
                    path,
                    band,
                    warning,
                    matrix: None,
                });
            }
        }
    }
    Ok(results.into_iter().flatten().collect())
}

/// One group of equal-length sequences for the lane DP.
struct LaneInput<'a> {
    a: &'a [f64],
    others: &'a [&'a Stroke],
    /// Indices into `others`, at most the lane count.
    chunk: &'a [usize],
    rows: Vec<(usize, usize, usize)>,
    dim: usize,
    cost: DtwCost,
}

impl LaneInput<'_> {
    /// The accumulated cost of the last cell and the path, per member.
    fn run<const N: usize>(&self) -> Vec<(f64, Vec<(usize, usize)>)> {
        let (rows, dim) = (&self.rows, self.dim);
        let m = self.others[self.chunk[0]].len();
        // Lane-interleaved samples; lanes past the chunk repeat its first.
        let b: Vec<[f64; N]> = (0..m * dim)
            .map(|c| {
                std::array::from_fn(|l| {
                    let member = self.chunk.get(l).copied().unwrap_or(self.chunk[0]);
                    self.others[member].positions()[c]
                })
            })
            .collect();
        let mut acc = Vec::with_capacity(rows.iter().map(|r| r.1 - r.0 + 1).sum());
        fill_lanes::<N>(rows, &mut acc, self.a, &b, dim, self.cost);
        let get = |i: usize, j: usize, l: usize| {
            let (lo, hi, off) = rows[i];
            if j < lo || j > hi {
                f64::INFINITY
            } else {
                acc[off + j - lo][l]
            }
        };
        let n = rows.len();
        (0..self.chunk.len())
            .map(|l| (get(n - 1, m - 1, l), backtrack(n, m, |r, c| get(r, c, l))))
            .collect()
    }
}

/// The lane DP of [`dtw_to_many`]: `a` against `N` sequences stored
/// lane-interleaved in `b` (`b[j·dim + k][l]` is coordinate `k` of sample `j`
/// of sequence `l`), the local cost computed per lane exactly as
/// [`fill_grid`] does.
#[cfg_attr(
    not(feature = "portable-kernels"),
    multiversion(targets("x86_64+avx512f+avx512vl+avx512dq+avx2+fma", "x86_64+avx2+fma"))
)]
fn fill_lanes<const N: usize>(
    rows: &[(usize, usize, usize)],
    acc: &mut Vec<[f64; N]>,
    a: &[f64],
    b: &[[f64; N]],
    dim: usize,
    cost: DtwCost,
) {
    macro_rules! fill_with {
        ($d:expr) => {{
            let d = $d;
            let local_row = |i: usize, lo: usize, hi: usize, row: &mut [[f64; N]]| {
                let pa = &a[i * d..i * d + d];
                let pbs = b[lo * d..(hi + 1) * d].chunks_exact(d);
                for (cell, pb) in row.iter_mut().zip(pbs) {
                    let mut s = [0.0; N];
                    for k in 0..d {
                        for l in 0..N {
                            let diff = pa[k] - pb[k][l];
                            s[l] += diff * diff;
                        }
                    }
                    if cost == DtwCost::Sum {
                        s.iter_mut().for_each(|c| *c = c.sqrt());
                    }
                    *cell = s;
                }
            };
            fill_rows(rows, acc, local_row);
        }};
    }
    match dim {
        1 => fill_with!(1),
        2 => fill_with!(2),
        3 => fill_with!(3),
        _ => fill_with!(dim),
    }
}

/// DTW between two strokes' positions.
pub fn dtw_strokes(a: &Stroke, b: &Stroke, params: &DtwParams) -> Result<DtwResult> {
    if a.dim() != b.dim() {
        return Err(Error::DimensionMismatch {
            expected: a.dim(),
            got: b.dim(),
        });
    }
    dtw(a.positions(), b.positions(), a.dim(), params)
}

/// Which demonstration the others are aligned to.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Reference {
    /// The first demonstration, as in Li et al. 2018.
    #[default]
    First,
    /// The demonstration with the smallest summed DTW distance to the others.
    Medoid,
    /// A given demonstration.
    Index(usize),
}

/// Demonstrations warped onto one reference's time base.
#[derive(Clone, Debug, PartialEq)]
pub struct Alignment {
    /// Index of the reference demonstration.
    pub reference: usize,
    /// One stroke per input, each with the reference's length and time stamps.
    pub aligned: Vec<Stroke>,
    /// DTW distance of each input to the reference (0 for the reference).
    pub distances: Vec<f64>,
    /// Warping paths (input index → reference index pairs as `(ref, demo)`).
    pub paths: Vec<Vec<(usize, usize)>>,
    /// Adjustments DTW made, with the demo they concern.
    pub warnings: Vec<(usize, DtwWarning)>,
}

fn check_demos(demos: &[Stroke]) -> Result<usize> {
    let first = demos.first().ok_or(Error::NoDemonstrations)?;
    if let Some(bad) = demos.iter().find(|d| d.dim() != first.dim()) {
        return Err(Error::DimensionMismatch {
            expected: first.dim(),
            got: bad.dim(),
        });
    }
    Ok(first.dim())
}

/// Index of the medoid: the demonstration with the least summed DTW distance
/// to all others.
pub fn medoid(demos: &[Stroke], params: &DtwParams) -> Result<usize> {
    check_demos(demos)?;
    let params = DtwParams {
        keep_matrix: false,
        ..*params
    };
    let n = demos.len();
    let mut sums = vec![0.0; n];
    for i in 0..n {
        let later: Vec<&Stroke> = demos[i + 1..].iter().collect();
        for (j, result) in (i + 1..).zip(dtw_to_many(&demos[i], &later, &params)?) {
            sums[i] += result.distance;
            sums[j] += result.distance;
        }
    }
    Ok(sums
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map_or(0, |(i, _)| i))
}

/// Aligns every demonstration to the reference: each reference sample gets
/// the mean of the demo samples DTW matched to it, so all aligned demos share
/// the reference's length and time stamps.
pub fn align(demos: &[Stroke], reference: Reference, params: &DtwParams) -> Result<Alignment> {
    let dim = check_demos(demos)?;
    let params = DtwParams {
        keep_matrix: false,
        ..*params
    };
    let r = match reference {
        Reference::First => 0,
        Reference::Medoid => medoid(demos, &params)?,
        Reference::Index(i) if i < demos.len() => i,
        Reference::Index(i) => {
            return Err(Error::invalid(
                "reference",
                format!("demo {i} does not exist ({} demos)", demos.len()),
            ))
        }
    };
    let reference_stroke = &demos[r];
    let n = reference_stroke.len();
    let mut out = Alignment {
        reference: r,
        aligned: Vec::with_capacity(demos.len()),
        distances: Vec::with_capacity(demos.len()),
        paths: Vec::with_capacity(demos.len()),
        warnings: Vec::new(),
    };
    let mut sums = vec![0.0; n * dim];
    let mut counts = vec![0u32; n];
    let others: Vec<&Stroke> = demos
        .iter()
        .enumerate()
        .filter_map(|(d, demo)| (d != r).then_some(demo))
        .collect();
    let mut results = dtw_to_many(reference_stroke, &others, &params)?;
    for (d, demo) in demos.iter().enumerate() {
        if d == r {
            // The reference aligns to itself along the diagonal.
            out.aligned.push(reference_stroke.clone());
            out.distances.push(0.0);
            out.paths.push((0..n).map(|i| (i, i)).collect());
            continue;
        }
        // `others` skips the reference.
        let result = &mut results[d - usize::from(d > r)];
        if let Some(w) = result.warning {
            out.warnings.push((d, w));
        }
        sums.iter_mut().for_each(|s| *s = 0.0);
        counts.iter_mut().for_each(|c| *c = 0);
        for &(i, j) in &result.path {
            counts[i] += 1;
            for (s, v) in sums[i * dim..(i + 1) * dim].iter_mut().zip(demo.point(j)) {
                *s += v;
            }
        }
        let positions = sums
            .chunks_exact(dim)
            .zip(&counts)
            .flat_map(|(s, &c)| s.iter().map(move |v| v / f64::from(c)))
            .collect();
        out.aligned.push(Stroke::new(
            dim,
            reference_stroke.times().to_vec(),
            positions,
        )?);
        out.distances.push(result.distance);
        out.paths.push(std::mem::take(&mut result.path));
    }
    Ok(out)
}

/// DTW barycentre averaging (Petitjean et al. 2011): starting from `initial`
/// (the medoid when `None`), repeatedly replaces each sample of the average
/// by the mean of the demo samples DTW associates with it. Stops after
/// `max_iterations` or when no sample moves by more than `tolerance`.
pub fn barycenter(
    demos: &[Stroke],
    initial: Option<usize>,
    max_iterations: usize,
    tolerance: f64,
    params: &DtwParams,
) -> Result<Stroke> {
    let dim = check_demos(demos)?;
    if !(tolerance.is_finite() && tolerance >= 0.0) {
        return Err(Error::invalid(
            "tolerance",
            format!("must be ≥ 0, got {tolerance}"),
        ));
    }
    let params = DtwParams {
        keep_matrix: false,
        ..*params
    };
    let start = match initial {
        Some(i) if i < demos.len() => i,
        Some(i) => {
            return Err(Error::invalid(
                "initial",
                format!("demo {i} does not exist ({} demos)", demos.len()),
            ))
        }
        None => medoid(demos, &params)?,
    };
    let mut average = demos[start].clone();
    let n = average.len();
    let mut sums = vec![0.0; n * dim];
    let mut counts = vec![0u32; n];
    for _ in 0..max_iterations {
        sums.iter_mut().for_each(|s| *s = 0.0);
        counts.iter_mut().for_each(|c| *c = 0);
        let all: Vec<&Stroke> = demos.iter().collect();
        for (demo, result) in demos.iter().zip(dtw_to_many(&average, &all, &params)?) {
            for (i, j) in result.path {
                counts[i] += 1;
                for (s, v) in sums[i * dim..(i + 1) * dim].iter_mut().zip(demo.point(j)) {
                    *s += v;
                }
            }
        }
        let mut moved: f64 = 0.0;
        let mut positions = Vec::with_capacity(n * dim);
        for (i, (s, &c)) in sums.chunks_exact(dim).zip(&counts).enumerate() {
            for (k, v) in s.iter().enumerate() {
                let new = v / f64::from(c);
                moved = moved.max((new - average.point(i)[k]).abs());
                positions.push(new);
            }
        }
        average = Stroke::new(dim, average.times().to_vec(), positions)?;
        if moved <= tolerance {
            break;
        }
    }
    Ok(average)
}
