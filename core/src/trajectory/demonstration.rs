//! A demonstration: one or more strokes (pen lifts between them).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

use super::*;

/// One demonstration: one or more strokes, in the order they were drawn.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "DemonstrationData")]
pub struct Demonstration {
    strokes: Vec<Stroke>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct DemonstrationData {
    strokes: Vec<Stroke>,
}

impl TryFrom<DemonstrationData> for Demonstration {
    type Error = Error;
    fn try_from(data: DemonstrationData) -> Result<Self> {
        Self::new(data.strokes)
    }
}

impl Demonstration {
    /// A demonstration of strokes that all share one dimension.
    pub fn new(strokes: Vec<Stroke>) -> Result<Self> {
        let Some(first) = strokes.first() else {
            return Err(Error::invalid(
                "strokes",
                "a demonstration needs at least one stroke",
            ));
        };
        let dim = first.dim();
        if let Some(bad) = strokes.iter().find(|s| s.dim() != dim) {
            return Err(Error::DimensionMismatch {
                expected: dim,
                got: bad.dim(),
            });
        }
        Ok(Self { strokes })
    }

    /// A one-stroke demonstration.
    pub fn single(stroke: Stroke) -> Self {
        Self {
            strokes: vec![stroke],
        }
    }

    /// The strokes, in drawing order.
    pub fn strokes(&self) -> &[Stroke] {
        &self.strokes
    }

    /// Number of coordinates per sample.
    pub fn dim(&self) -> usize {
        self.strokes[0].dim()
    }

    /// All strokes joined into one (pen-up gaps become straight segments),
    /// which is what time-based models fit. Later strokes that start before
    /// the previous one ended are shifted forward in time.
    pub fn concatenated(&self) -> Stroke {
        let mut joined = self.strokes[0].clone();
        for s in &self.strokes[1..] {
            let shift = (joined.end_time() - s.start_time()).max(0.0);
            joined.times.extend(s.times.iter().map(|t| t + shift));
            joined.positions.extend_from_slice(&s.positions);
            joined.pressure = match (joined.pressure.take(), &s.pressure) {
                (Some(mut a), Some(b)) => {
                    a.extend_from_slice(b);
                    Some(a)
                }
                _ => None,
            };
        }
        joined
    }
}
