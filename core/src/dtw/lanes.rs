//! One reference against many: several alignments per vector (lanes).

#[cfg(not(feature = "portable-kernels"))]
use multiversion::multiversion;

use crate::error::{Error, Result};
use crate::trajectory::Stroke;

use super::*;

/// At most how many alignments [`dtw_to_many`] runs side by side in one DP:
/// two AVX2 vectors (four wasm `f64x2`), so that each cell's add → min chain
/// in one vector overlaps the other's instead of waiting on it. Smaller
/// groups take the smallest even lane count that holds them, since every lane
/// pays a square root per cell, the DP's throughput bound.
pub(super) const LANES: usize = 8;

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
pub(super) struct LaneInput<'a> {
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
pub(super) fn fill_lanes<const N: usize>(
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
