//! Pictures of a 2-D field: streamlines and a quadratic Lyapunov
//! function's level sets.

use nalgebra::{DMatrix, DVector};

use super::*;
use crate::error::{Error, Result};

/// One streamline of a 2-D field: points along it and the field's speed at
/// each.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Streamline {
    pub points: Vec<[f64; 2]>,
    pub speeds: Vec<f64>,
}

/// Level sets `V = c` of a quadratic Lyapunov function `V(x) = (x − a)ᵀ
/// M (x − a)` in 2-D (`M` symmetric positive definite: LPV-DS's `P`,
/// SEDS's identity), as closed polylines of `points + 1` vertices: `levels`
/// values `cᵢ = top · (i/levels)²`, `top` the largest `V` on `reach`
/// (none when that is not positive). Each vertex is `a + Σₖ √(c/λₖ) uₖ
/// vₖ` over `M`'s eigenpairs `(λₖ, vₖ)`, `u` on the unit circle, so `V`
/// equals `c` on it.
pub fn quadratic_level_sets(
    m: &DMatrix<f64>,
    attractor: [f64; 2],
    reach: &[[f64; 2]],
    levels: usize,
    points: usize,
) -> Vec<Vec<[f64; 2]>> {
    if m.shape() != (2, 2) || points == 0 {
        return Vec::new();
    }
    let value = |p: &[f64; 2]| {
        let d = DVector::from_vec(vec![p[0] - attractor[0], p[1] - attractor[1]]);
        d.dot(&(m * &d))
    };
    let top = reach.iter().map(value).fold(0.0, f64::max);
    if !(top.is_finite() && top > 0.0) {
        return Vec::new();
    }
    let eigen = m.clone().symmetric_eigen();
    (1..=levels)
        .map(|i| {
            let c = top * (i as f64 / levels as f64).powi(2);
            (0..=points)
                .map(|j| {
                    let theta = std::f64::consts::TAU * j as f64 / points as f64;
                    let u = [theta.cos(), theta.sin()];
                    let mut p = attractor;
                    for k in 0..2 {
                        let radius = (c / eigen.eigenvalues[k].max(1e-300)).sqrt();
                        for r in 0..2 {
                            p[r] += eigen.eigenvectors[(r, k)] * radius * u[k];
                        }
                    }
                    p
                })
                .collect()
        })
        .collect()
}

/// Streamlines of a 2-D field from a `grid × grid` lattice of seeds over
/// the box `lo…hi`: each followed downstream in steps of 1/300 of the box's
/// larger side (midpoint rule on the unit direction — the path, not the
/// timing, is what is drawn) until it leaves the box, reaches the
/// attractor (within one step), takes `max_steps`, or comes within half a
/// seed spacing of a line traced before it. That last rule is Jobard &
/// Lefer's (1997) for evenly spaced streamlines: in a field that converges
/// to one point every line would otherwise retrace its neighbours' path
/// to the attractor, and the picture would cost `grid²` full lines. A
/// seed already that close to a line starts none.
pub fn streamlines(
    ds: &dyn DynamicalSystem,
    lo: [f64; 2],
    hi: [f64; 2],
    grid: usize,
    max_steps: usize,
) -> Result<Vec<Streamline>> {
    if ds.dim() != 2 {
        return Err(Error::DimensionMismatch {
            expected: 2,
            got: ds.dim(),
        });
    }
    let size = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    if !(size.is_finite() && size > 0.0) || grid == 0 || grid > 200 {
        return Err(Error::invalid(
            "streamlines",
            "needs a box of positive finite size and 1…200 seeds a side",
        ));
    }
    let step = size / 300.0;
    let attractor = [ds.attractor()[0], ds.attractor()[1]];
    let direction = |p: [f64; 2]| -> Option<([f64; 2], f64)> {
        let v = ds.velocity(&p);
        let speed = v[0].hypot(v[1]);
        (speed.is_finite() && speed > 0.0).then(|| ([v[0] / speed, v[1] / speed], speed))
    };
    let inside = |p: [f64; 2]| p[0] >= lo[0] && p[0] <= hi[0] && p[1] >= lo[1] && p[1] <= hi[1];
    let mut taken = Occupancy::new(lo, hi, 0.5 * size / grid as f64);
    let mut lines = Vec::with_capacity(grid * grid);
    for i in 0..grid {
        for j in 0..grid {
            let mut p = [
                lo[0] + (hi[0] - lo[0]) * (i as f64 + 0.5) / grid as f64,
                lo[1] + (hi[1] - lo[1]) * (j as f64 + 0.5) / grid as f64,
            ];
            let id = lines.len() + 1;
            if taken.near_other(p, id) {
                continue;
            }
            let mut line = Streamline::default();
            for _ in 0..max_steps {
                let Some((d, speed)) = direction(p) else {
                    break;
                };
                line.points.push(p);
                line.speeds.push(speed);
                taken.mark(p, id);
                let mid = [p[0] + 0.5 * step * d[0], p[1] + 0.5 * step * d[1]];
                let Some((dm, _)) = direction(mid) else {
                    break;
                };
                p = [p[0] + step * dm[0], p[1] + step * dm[1]];
                if !inside(p) || (p[0] - attractor[0]).hypot(p[1] - attractor[1]) < step {
                    break;
                }
                if taken.near_other(p, id) {
                    // Joined to the line it met, so the two read as one.
                    line.points.push(p);
                    line.speeds.push(speed);
                    break;
                }
            }
            match line.points.as_slice() {
                // A lone point is not drawn, so it keeps no one apart.
                [only] => taken.unmark_last(*only),
                [] => {}
                _ => lines.push(line),
            }
        }
    }
    Ok(lines)
}

/// The points of the streamlines traced so far, bucketed in a grid of
/// cells one separation wide, for [`streamlines`]' separation test.
struct Occupancy {
    lo: [f64; 2],
    cell: f64,
    /// Cells a side in x and y.
    cols: usize,
    rows: usize,
    /// The separation: points closer than this to another line's point
    /// count as near.
    separation: f64,
    /// Each cell's points (their line), to test the distance exactly.
    points: Vec<Vec<([f64; 2], usize)>>,
}

impl Occupancy {
    fn new(lo: [f64; 2], hi: [f64; 2], separation: f64) -> Self {
        let cell = separation;
        let cols = (((hi[0] - lo[0]) / cell).ceil() as usize).clamp(1, 4096);
        let rows = (((hi[1] - lo[1]) / cell).ceil() as usize).clamp(1, 4096);
        Self {
            lo,
            cell,
            cols,
            rows,
            separation,
            points: vec![Vec::new(); cols * rows],
        }
    }

    fn cell_of(&self, p: [f64; 2]) -> (usize, usize) {
        let c = ((p[0] - self.lo[0]) / self.cell).floor().max(0.0) as usize;
        let r = ((p[1] - self.lo[1]) / self.cell).floor().max(0.0) as usize;
        (c.min(self.cols - 1), r.min(self.rows - 1))
    }

    fn mark(&mut self, p: [f64; 2], line: usize) {
        let (c, r) = self.cell_of(p);
        self.points[r * self.cols + c].push((p, line));
    }

    /// Takes back the last point marked at `p`.
    fn unmark_last(&mut self, p: [f64; 2]) {
        let (c, r) = self.cell_of(p);
        self.points[r * self.cols + c].pop();
    }

    /// Whether a point of another line than `line` lies within the
    /// separation of `p` (the cells around `p`'s, as the cells are one
    /// separation wide).
    fn near_other(&self, p: [f64; 2], line: usize) -> bool {
        let (c, r) = self.cell_of(p);
        for rr in r.saturating_sub(1)..=(r + 1).min(self.rows - 1) {
            for cc in c.saturating_sub(1)..=(c + 1).min(self.cols - 1) {
                let close = self.points[rr * self.cols + cc].iter().any(|(q, other)| {
                    *other != line && (q[0] - p[0]).hypot(q[1] - p[1]) < self.separation
                });
                if close {
                    return true;
                }
            }
        }
        false
    }
}
