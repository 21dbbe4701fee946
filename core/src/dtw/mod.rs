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

mod align;
mod lanes;

pub use align::*;
pub use lanes::*;

use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, Error, Result};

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
        return Err(Error::numerical_at(
            crate::error::NumericalFailure::Overflow("the DTW distance"),
            format!("{distance}"),
        ));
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
