//! Flat row-major sample buffers for the fits, e.g. (t, x, y) rows.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

use super::*;

/// A data set of `len()` rows of `dim()` values each, flat and row-major:
/// what a GMM is fitted on. Dereferences to the flat slice.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rows {
    values: Vec<f64>,
    dim: usize,
}

impl Rows {
    /// Checks that `values` holds whole rows of `dim` values.
    pub fn new(values: Vec<f64>, dim: usize) -> Result<Self> {
        if dim == 0 {
            return Err(Error::ZeroDimension);
        }
        if values.len() % dim != 0 {
            return Err(Error::ShapeMismatch {
                what: "rows",
                len: values.len(),
                count: values.len() / dim,
                dim,
            });
        }
        Ok(Self { values, dim })
    }

    /// Values per row.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.values.len() / self.dim
    }

    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Row `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        &self.values[i * self.dim..(i + 1) * self.dim]
    }

    pub fn into_values(self) -> Vec<f64> {
        self.values
    }
}

impl std::ops::Deref for Rows {
    type Target = [f64];

    fn deref(&self) -> &[f64] {
        &self.values
    }
}

/// Stacks strokes into one data set of rows `(t, x, y, …)` (`1 + dim`
/// values each): the space-time points a GMM is fitted on.
pub fn time_position_rows(strokes: &[Stroke]) -> Result<Rows> {
    let first = strokes.first().ok_or(Error::NoDemonstrations)?;
    let dim = first.dim();
    let total: usize = strokes.iter().map(Stroke::len).sum();
    let mut rows = Vec::with_capacity(total * (dim + 1));
    for s in strokes {
        if s.dim() != dim {
            return Err(Error::DimensionMismatch {
                expected: dim,
                got: s.dim(),
            });
        }
        for (t, p) in s.times().iter().zip(s.points()) {
            rows.push(*t);
            rows.extend_from_slice(p);
        }
    }
    Rows::new(rows, dim + 1)
}
