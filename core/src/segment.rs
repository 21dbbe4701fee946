//! Segmenting a recording into strokes, three ways so every kind of input
//! works and they can be compared:
//!
//! - **pen state**: where the input knows when the pen touched (a tablet's
//!   pen lifts, the arm's pen-tip height over the page), strokes are the
//!   runs of contact ([`by_contact`]);
//! - **speed and curvature** ([`by_speed`]): a continuous recording (the
//!   arm's kinesthetic data, strokes joined into one) is cut where the pen
//!   stops — speed minima under a fraction of the peak — and at sharp
//!   corners, giving the movement segments between stops;
//! - **HMM** ([`by_hmm`]): Viterbi over a left-right model built from the
//!   known stroke sequence (each stroke's own HMM, with a travel state
//!   between strokes), so the strokes are found by what they look like.
//!
//! Segments are half-open sample ranges of the recording.

use std::ops::Range;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::hmm::Hmm;
use crate::trajectory::{Rows, Stroke};

/// The samples where `in_contact` holds, as maximal runs of at least
/// `min_samples` samples (shorter touches are noise).
pub fn by_contact(
    recording: &Stroke,
    in_contact: impl Fn(&[f64]) -> bool,
    min_samples: usize,
) -> Vec<Range<usize>> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, p) in recording.points().enumerate() {
        match (in_contact(p), start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                if i - s >= min_samples.max(1) {
                    out.push(s..i);
                }
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        if recording.len() - s >= min_samples.max(1) {
            out.push(s..recording.len());
        }
    }
    out
}

/// Parameters of [`by_speed`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpeedSegmentation {
    /// Savitzky–Golay window (odd samples) for the positions before the
    /// speed is taken.
    pub smoothing_window: usize,
    /// The pen counts as stopped below this fraction of the peak speed.
    pub stop_fraction: f64,
    /// A turn sharper than this (radians, over `corner_span` samples either
    /// side) also cuts, even without a stop.
    pub corner_angle: f64,
    pub corner_span: usize,
    /// Segments shorter than this are merged into their neighbour.
    pub min_samples: usize,
}

impl Default for SpeedSegmentation {
    /// A 9-sample window, stops under 10 % of the peak speed, corners over
    /// 100° across ±4 samples, segments of at least 5 samples.
    fn default() -> Self {
        Self {
            smoothing_window: 9,
            stop_fraction: 0.1,
            corner_angle: 100f64.to_radians(),
            corner_span: 4,
            min_samples: 5,
        }
    }
}

impl SpeedSegmentation {
    pub fn check(&self) -> Result<()> {
        if !(self.stop_fraction.is_finite() && (0.0..1.0).contains(&self.stop_fraction)) {
            return Err(Error::invalid("stop_fraction", "must be in [0, 1)"));
        }
        if !(self.corner_angle.is_finite() && self.corner_angle > 0.0) {
            return Err(Error::not_positive("corner_angle", self.corner_angle));
        }
        if self.smoothing_window > 1001 || self.corner_span > 1000 || self.min_samples > 100_000 {
            return Err(Error::invalid(
                "smoothing_window",
                "window, span and minimum length must be below 1000 samples",
            ));
        }
        Ok(())
    }
}

/// The movement segments of a continuous recording: runs of samples where
/// the pen moves (speed ≥ `stop_fraction` × peak), widened to the speed
/// minima on either side, further cut at corners sharper than
/// `corner_angle`.
pub fn by_speed(recording: &Stroke, params: &SpeedSegmentation) -> Result<Vec<Range<usize>>> {
    params.check()?;
    let n = recording.len();
    if n < 3 {
        return Err(Error::TooFewSamples { needed: 3, got: n });
    }
    let window = params
        .smoothing_window
        .min(if n % 2 == 1 { n } else { n - 1 });
    let smooth = if window >= 5 {
        recording.smoothed(window, 2)?
    } else {
        recording.clone()
    };
    let speed = speeds(&smooth)?;
    let peak = speed.iter().copied().fold(0.0, f64::max);
    // A pen that does not move (up to the smoothing's rounding) has no
    // movement segments.
    let scale = recording
        .positions()
        .iter()
        .fold(1.0, |m: f64, v| m.max(v.abs()));
    if peak <= 1e-9 * scale / recording.duration().max(f64::MIN_POSITIVE) {
        return Ok(Vec::new());
    }
    let moving: Vec<bool> = speed
        .iter()
        .map(|&v| v >= params.stop_fraction * peak)
        .collect();
    let mut segments = Vec::new();
    let mut start = None;
    for i in 0..=n {
        let m = i < n && moving[i];
        match (m, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                segments.push(s..i);
                start = None;
            }
            _ => {}
        }
    }
    // Each run reaches out to the speed minima on either side: a stroke
    // starts where the pen began to speed up, not where it crossed the
    // threshold (neighbouring segments then meet at the minimum).
    let mut previous_end = 0;
    for seg in &mut segments {
        while seg.start > previous_end && speed[seg.start - 1] <= speed[seg.start] {
            seg.start -= 1;
        }
        while seg.end < n && speed[seg.end] <= speed[seg.end - 1] {
            seg.end += 1;
        }
        previous_end = seg.end;
    }
    // Corners inside a moving run.
    let dim = recording.dim();
    let span = params.corner_span.max(1);
    let mut cut = Vec::new();
    for seg in segments {
        let mut from = seg.start;
        let mut best_turn: Option<(usize, f64)> = None;
        for i in (seg.start + span)..seg.end.saturating_sub(span) {
            let turn = turning_angle(
                smooth.point(i - span),
                smooth.point(i),
                smooth.point(i + span),
                dim,
            );
            if turn > params.corner_angle {
                // The sharpest sample of a run of sharp ones.
                if best_turn.is_none_or(|(_, t)| turn > t) {
                    best_turn = Some((i, turn));
                }
            } else if let Some((corner, _)) = best_turn.take() {
                cut.push(from..corner);
                from = corner;
            }
        }
        if let Some((corner, _)) = best_turn {
            cut.push(from..corner);
            from = corner;
        }
        cut.push(from..seg.end);
    }
    // Merge slivers into their neighbour.
    let mut merged: Vec<Range<usize>> = Vec::new();
    for seg in cut {
        if seg.len() < params.min_samples {
            if let Some(last) = merged.last_mut() {
                if last.end == seg.start {
                    last.end = seg.end;
                }
            }
            continue;
        }
        merged.push(seg);
    }
    Ok(merged)
}

fn speeds(stroke: &Stroke) -> Result<Vec<f64>> {
    let dim = stroke.dim();
    let v = stroke.velocity()?;
    Ok(v.chunks_exact(dim)
        .map(|c| c.iter().map(|x| x * x).sum::<f64>().sqrt())
        .collect())
}

/// The angle between `b − a` and `c − b` (0: straight on, π: reversal).
fn turning_angle(a: &[f64], b: &[f64], c: &[f64], dim: usize) -> f64 {
    let (mut dot, mut na, mut nb) = (0.0, 0.0, 0.0);
    for k in 0..dim {
        let u = b[k] - a[k];
        let w = c[k] - b[k];
        dot += u * w;
        na += u * u;
        nb += w * w;
    }
    if na == 0.0 || nb == 0.0 {
        return 0.0;
    }
    (dot / (na.sqrt() * nb.sqrt())).clamp(-1.0, 1.0).acos()
}

/// The features the stroke HMMs see: the unit tangent of the smoothed path
/// at every sample (translation- and scale-free, so a stroke is recognised
/// wherever and however large it is drawn; a standing pen gets the tangent
/// of its neighbours).
pub fn tangent_features(stroke: &Stroke) -> Result<Rows> {
    let n = stroke.len();
    if n < 2 {
        return Err(Error::TooFewSamples { needed: 2, got: n });
    }
    let dim = stroke.dim();
    let window = 7.min(if n % 2 == 1 { n } else { n - 1 });
    let smooth = if window >= 5 && n >= 5 {
        stroke.smoothed(window, 2)?
    } else {
        stroke.clone()
    };
    // Differences over the path (not time): a tangent even where the pen
    // is slow.
    let mut out = vec![0.0; n * dim];
    let mut last = vec![0.0; dim];
    last[0] = 1.0;
    let mut known = vec![false; n];
    for i in 0..n {
        let (a, b) = (
            smooth.point(i.saturating_sub(1)),
            smooth.point((i + 1).min(n - 1)),
        );
        let d: Vec<f64> = (0..dim).map(|k| b[k] - a[k]).collect();
        let norm = d.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm > 1e-12 * (1.0 + a.iter().map(|x| x.abs()).fold(0.0, f64::max)) {
            for k in 0..dim {
                out[i * dim + k] = d[k] / norm;
            }
            known[i] = true;
        }
    }
    // Fill standstills from the nearest known tangent (forward, then back).
    let first_known = known.iter().position(|&k| k);
    if let Some(f) = first_known {
        last.copy_from_slice(&out[f * dim..(f + 1) * dim]);
    }
    for i in 0..n {
        if known[i] {
            last.copy_from_slice(&out[i * dim..(i + 1) * dim]);
        } else {
            out[i * dim..(i + 1) * dim].copy_from_slice(&last);
        }
    }
    Rows::new(out, dim)
}

/// Segments a continuous recording of a known stroke sequence by Viterbi:
/// the strokes' HMMs (on [`tangent_features`]) are chained left to right
/// with one travel state between consecutive strokes (a broad Gaussian: the
/// pen moves between strokes in any direction); returns the sample range
/// of every stroke, in order.
pub fn by_hmm(recording: &Stroke, strokes: &[&Hmm]) -> Result<Vec<Range<usize>>> {
    let Some(first) = strokes.first() else {
        return Err(Error::NoDemonstrations);
    };
    let features = tangent_features(recording)?;
    let dim = features.dim();
    if strokes.iter().any(|h| h.dim() != dim) {
        return Err(Error::DimensionMismatch {
            expected: dim,
            got: first.dim(),
        });
    }
    // Blocks: stroke 0, travel, stroke 1, travel, …; `owner[s]` says which
    // stroke (or None: travel) a state belongs to.
    let total_states: usize = strokes.iter().map(|h| h.states()).sum::<usize>() + strokes.len() - 1;
    if total_states > crate::hmm::MAX_STATES {
        return Err(Error::invalid(
            "strokes",
            format!(
                "{total_states} states in the chained model, at most {}",
                crate::hmm::MAX_STATES
            ),
        ));
    }
    let mut owner = Vec::with_capacity(total_states);
    let mut means = Vec::with_capacity(total_states);
    let mut covariances = Vec::with_capacity(total_states);
    let mut a = DMatrix::zeros(total_states, total_states);
    // Expected samples per state: the recording shared evenly.
    let dwell = (recording.len() as f64 / total_states as f64).max(2.0);
    let leave = 1.0 / dwell;
    for (k, h) in strokes.iter().enumerate() {
        let offset = owner.len();
        for s in 0..h.states() {
            owner.push(Some(k));
            means.push(h.means[s].clone());
            covariances.push(h.covariances[s].clone());
            for t in 0..h.states() {
                a[(offset + s, offset + t)] = h.transitions[(s, t)];
            }
        }
        // The last state of a stroke leaves to the travel state (if any).
        let last = offset + h.states() - 1;
        if k + 1 < strokes.len() {
            a[(last, last)] = 1.0 - leave;
            a[(last, last + 1)] = leave;
            owner.push(None);
            means.push(DVector::zeros(dim));
            covariances.push(DMatrix::identity(dim, dim));
            let travel = last + 1;
            a[(travel, travel)] = 1.0 - leave;
            a[(travel, travel + 1)] = leave;
        } else {
            a[(last, last)] = 1.0;
        }
    }
    let mut start = DVector::zeros(total_states);
    start[0] = 1.0;
    let chained = Hmm::new(start, a, means, covariances)?;
    let (path, _) = chained.viterbi(&features)?;
    let mut ranges: Vec<Option<Range<usize>>> = vec![None; strokes.len()];
    for (t, &state) in path.iter().enumerate() {
        if let Some(k) = owner[state] {
            let r = ranges[k].get_or_insert(t..t + 1);
            r.end = t + 1;
        }
    }
    ranges
        .into_iter()
        .enumerate()
        .map(|(k, r)| {
            r.ok_or_else(|| {
                Error::invalid(
                    "strokes",
                    format!("stroke {k} was not found in the recording"),
                )
            })
        })
        .collect()
}

/// The samples `range` of `recording` as a stroke of its own.
pub fn cut(recording: &Stroke, range: Range<usize>) -> Result<Stroke> {
    if range.start >= range.end || range.end > recording.len() {
        return Err(Error::invalid(
            "range",
            format!("{range:?} is not inside 0..{}", recording.len()),
        ));
    }
    let dim = recording.dim();
    Stroke::new(
        dim,
        recording.times()[range.clone()].to_vec(),
        recording.positions()[range.start * dim..range.end * dim].to_vec(),
    )
}
