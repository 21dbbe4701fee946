//! Aligning a set of demonstrations: the reference (given or the medoid), the warped demos, DBA barycentres.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

use crate::trajectory::Stroke;

use super::*;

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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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

pub(super) fn check_demos(demos: &[Stroke]) -> Result<usize> {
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
        return Err(Error::below("tolerance", tolerance, 0.0));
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
