//! Demonstrations and strokes: validated sample sequences and the utilities
//! every model needs (resampling, derivatives, smoothing, time normalisation).
//!
//! A [`Stroke`] is one pen-down → pen-up sequence of samples: a time in
//! seconds, a position in `dim ≥ 1` dimensions and an optional pen pressure.
//! Positions are stored flat, row-major (`N × dim`), so the hot loops of DTW
//! and EM walk contiguous memory without allocating per sample.
//! A [`Demonstration`] is one or more strokes.

mod csv;
mod demonstration;
mod rows;

pub use csv::*;
pub use demonstration::*;
pub use rows::*;

use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, Error, Result};

/// One pen-down → pen-up sequence of samples.
///
/// Invariants (checked by every constructor and on deserialisation): at least
/// one sample, `dim ≥ 1`, all values finite, times non-decreasing, pressure
/// (if any) one value per sample.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(try_from = "StrokeData")]
pub struct Stroke {
    dim: usize,
    times: Vec<f64>,
    positions: Vec<f64>,
    pressure: Option<Vec<f64>>,
}

/// The unchecked serialised form of a [`Stroke`].
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StrokeData {
    dim: usize,
    t: Samples,
    pos: Samples,
    #[serde(default)]
    pressure: Option<Samples>,
}

/// A stroke written as [`StrokeData`], borrowing its samples (no copy): in
/// a text format (the session file) each sample a number, in a binary one
/// (the job worker's `MessagePack`) each array one block of little-endian
/// bytes — a 1 000-demo refit's 300 000 samples are one copy each way
/// instead of 300 000 values written and read one by one.
impl Serialize for Stroke {
    fn serialize<S: serde::Serializer>(
        &self,
        serializer: S,
    ) -> std::result::Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let text = serializer.is_human_readable();
        let fields = if self.pressure.is_some() { 4 } else { 3 };
        let mut out = serializer.serialize_struct("StrokeData", fields)?;
        out.serialize_field("dim", &self.dim)?;
        out.serialize_field("t", &SamplesRef(&self.times, text))?;
        out.serialize_field("pos", &SamplesRef(&self.positions, text))?;
        if let Some(p) = &self.pressure {
            out.serialize_field("pressure", &SamplesRef(p, text))?;
        }
        out.end()
    }
}

/// Samples to write: numbers in a text format, bytes in a binary one.
struct SamplesRef<'a>(&'a [f64], bool);

impl Serialize for SamplesRef<'_> {
    fn serialize<S: serde::Serializer>(
        &self,
        serializer: S,
    ) -> std::result::Result<S::Ok, S::Error> {
        if self.1 {
            serializer.collect_seq(self.0)
        } else {
            let bytes: Vec<u8> = self.0.iter().flat_map(|v| v.to_le_bytes()).collect();
            serializer.serialize_bytes(&bytes)
        }
    }
}

/// Samples read: a sequence of numbers, or [`SamplesRef`]'s bytes.
#[derive(Clone, Debug)]
struct Samples(Vec<f64>);

impl<'de> Deserialize<'de> for Samples {
    fn deserialize<D: serde::Deserializer<'de>>(
        deserializer: D,
    ) -> std::result::Result<Self, D::Error> {
        struct Visit;
        impl<'de> serde::de::Visitor<'de> for Visit {
            type Value = Samples;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a sequence of numbers")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> std::result::Result<Samples, A::Error> {
                let mut out = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(1 << 20));
                while let Some(v) = seq.next_element::<f64>()? {
                    out.push(v);
                }
                Ok(Samples(out))
            }
            fn visit_bytes<E: serde::de::Error>(
                self,
                bytes: &[u8],
            ) -> std::result::Result<Samples, E> {
                if bytes.len() % 8 != 0 {
                    return Err(E::custom(format!(
                        "{} bytes are not whole samples",
                        bytes.len()
                    )));
                }
                Ok(Samples(
                    bytes
                        .chunks_exact(8)
                        .map(|b| {
                            f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]])
                        })
                        .collect(),
                ))
            }
        }
        // Either form, whatever the format says of itself: serde's
        // `flatten` buffers a binary format's bytes and then calls itself
        // human-readable.
        deserializer.deserialize_any(Visit)
    }
}

impl TryFrom<StrokeData> for Stroke {
    type Error = Error;
    fn try_from(data: StrokeData) -> Result<Self> {
        let stroke = Self::new(data.dim, data.t.0, data.pos.0)?;
        match data.pressure {
            Some(p) => stroke.with_pressure(p.0),
            None => Ok(stroke),
        }
    }
}

impl Stroke {
    /// A stroke from `times` (seconds, `N`) and flat row-major `positions`
    /// (`N × dim`).
    pub fn new(dim: usize, times: Vec<f64>, positions: Vec<f64>) -> Result<Self> {
        if dim == 0 {
            return Err(Error::ZeroDimension);
        }
        if times.is_empty() {
            return Err(Error::TooFewSamples { needed: 1, got: 0 });
        }
        // `checked_mul`: a dimension of usize::MAX from a file must not overflow.
        if times.len().checked_mul(dim) != Some(positions.len()) {
            return Err(Error::ShapeMismatch {
                what: "stroke positions",
                len: positions.len(),
                count: times.len(),
                dim,
            });
        }
        ensure_finite("stroke times", &times, 1)?;
        ensure_finite("stroke positions", &positions, dim)?;
        if let Some(i) = times.windows(2).position(|w| w[1] < w[0]) {
            return Err(Error::BadTimes {
                rule: "not decrease",
                index: i + 1,
            });
        }
        Ok(Self {
            dim,
            times,
            positions,
            pressure: None,
        })
    }

    /// A stroke sampled at `dt` seconds from flat positions, starting at t = 0.
    pub fn uniform(dim: usize, dt: f64, positions: Vec<f64>) -> Result<Self> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::not_positive("dt", dt));
        }
        if dim == 0 {
            return Err(Error::ZeroDimension);
        }
        let n = positions.len() / dim;
        let times = (0..n).map(|i| i as f64 * dt).collect();
        Self::new(dim, times, positions)
    }

    /// Attaches one pen-pressure value per sample.
    pub fn with_pressure(mut self, pressure: Vec<f64>) -> Result<Self> {
        if pressure.len() != self.len() {
            return Err(Error::ShapeMismatch {
                what: "stroke pressure",
                len: pressure.len(),
                count: self.len(),
                dim: 1,
            });
        }
        ensure_finite("stroke pressure", &pressure, 1)?;
        self.pressure = Some(pressure);
        Ok(self)
    }

    /// Appends one sample (what the studio does on every pointer move).
    pub fn push(&mut self, t: f64, position: &[f64], pressure: Option<f64>) -> Result<()> {
        if position.len() != self.dim {
            return Err(Error::DimensionMismatch {
                expected: self.dim,
                got: position.len(),
            });
        }
        ensure_finite("new sample", position, self.dim)?;
        if !t.is_finite() {
            return Err(Error::NonFinite {
                what: "new sample time",
                index: self.len(),
            });
        }
        if t < self.end_time() {
            return Err(Error::BadTimes {
                rule: "not decrease",
                index: self.len(),
            });
        }
        if let (Some(p), Some(value)) = (&mut self.pressure, pressure) {
            if !value.is_finite() {
                return Err(Error::NonFinite {
                    what: "new sample pressure",
                    index: self.len(),
                });
            }
            p.push(value);
        } else if let Some(p) = &mut self.pressure {
            // Keep one pressure per sample even when the device stops reporting it.
            let last = p.last().copied().unwrap_or(0.0);
            p.push(last);
        }
        self.times.push(t);
        self.positions.extend_from_slice(position);
        Ok(())
    }

    /// Number of samples (≥ 1).
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Always false: a stroke has at least one sample. Here for clippy's sake.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// Number of coordinates per sample.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Time stamps in seconds, shape `(N,)`.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Flat row-major positions, shape `(N × dim)`.
    pub fn positions(&self) -> &[f64] {
        &self.positions
    }

    /// Pen pressure per sample, if the device gave it.
    pub fn pressure(&self) -> Option<&[f64]> {
        self.pressure.as_deref()
    }

    /// Position of sample `i`, shape `(dim,)`. Panics if `i >= len()` (like
    /// slice indexing; callers iterate over `0..len()`).
    pub fn point(&self, i: usize) -> &[f64] {
        &self.positions[i * self.dim..(i + 1) * self.dim]
    }

    /// Iterates over the positions, one `(dim,)` slice per sample.
    pub fn points(&self) -> std::slice::ChunksExact<'_, f64> {
        self.positions.chunks_exact(self.dim)
    }

    /// Time of the first sample.
    pub fn start_time(&self) -> f64 {
        self.times[0]
    }

    /// Time of the last sample.
    pub fn end_time(&self) -> f64 {
        self.times[self.times.len() - 1]
    }

    /// `end_time − start_time`.
    pub fn duration(&self) -> f64 {
        self.end_time() - self.start_time()
    }

    /// Total Euclidean path length.
    pub fn arc_length(&self) -> f64 {
        cumulative_arc_length(self).last().copied().unwrap_or(0.0)
    }

    /// Bounding box per dimension: `(min, max)` pairs.
    pub fn bounds(&self) -> Vec<(f64, f64)> {
        if self.dim == 2 {
            // The studio's case, with the pairs in registers.
            let (mut x, mut y) = (
                (f64::INFINITY, f64::NEG_INFINITY),
                (f64::INFINITY, f64::NEG_INFINITY),
            );
            for p in self.positions.chunks_exact(2) {
                x.0 = if p[0] < x.0 { p[0] } else { x.0 };
                x.1 = if p[0] > x.1 { p[0] } else { x.1 };
                y.0 = if p[1] < y.0 { p[1] } else { y.0 };
                y.1 = if p[1] > y.1 { p[1] } else { y.1 };
            }
            return vec![x, y];
        }
        let mut b = vec![(f64::INFINITY, f64::NEG_INFINITY); self.dim];
        for p in self.points() {
            for (bound, &v) in b.iter_mut().zip(p) {
                // Compare and select: samples are finite, and `f64::min` is
                // a libm call in wasm (a million samples: 20 ms in the page).
                bound.0 = if v < bound.0 { v } else { bound.0 };
                bound.1 = if v > bound.1 { v } else { bound.1 };
            }
        }
        b
    }

    /// `n` samples uniformly spaced in time, linearly interpolated.
    ///
    /// A stroke whose time stamps are all equal (drawn within one event) is
    /// parametrised by sample index instead, so it still resamples.
    pub fn resample_time(&self, n: usize) -> Result<Self> {
        check_resample(self, n)?;
        let parameter: Vec<f64> = if self.duration() > 0.0 {
            self.times.clone()
        } else {
            (0..self.len()).map(|i| i as f64).collect()
        };
        finite_resampling(resample_by(self, &parameter, n))
    }

    /// Every `step`-th sample from the first (MATLAB's `1:step:end`), the
    /// way LASA evaluations thin their 1000-sample demos.
    pub fn every(&self, step: usize) -> Result<Self> {
        if step == 0 {
            return Err(Error::below("step", step, 1));
        }
        let keep: Vec<usize> = (0..self.len()).step_by(step).collect();
        let times = keep.iter().map(|&i| self.times[i]).collect();
        let positions = keep
            .iter()
            .flat_map(|&i| self.point(i).iter().copied())
            .collect();
        let stroke = Self::new(self.dim, times, positions)?;
        match &self.pressure {
            Some(p) => stroke.with_pressure(keep.iter().map(|&i| p[i]).collect()),
            None => Ok(stroke),
        }
    }

    /// `n` samples uniformly spaced in arc length (time stamps interpolated
    /// along). A stroke that never moves falls back to [`Self::resample_time`].
    pub fn resample_arc_length(&self, n: usize) -> Result<Self> {
        check_resample(self, n)?;
        let arc = cumulative_arc_length(self);
        if arc.last().copied().unwrap_or(0.0) <= 0.0 {
            return self.resample_time(n);
        }
        finite_resampling(resample_by(self, &arc, n))
    }

    /// The same stroke with time shifted and scaled to `[0, 1]`. A stroke of
    /// zero duration gets times spread uniformly by index.
    pub fn normalized_time(&self) -> Self {
        let mut out = self.clone();
        let n = self.len();
        let (t0, duration) = (self.start_time(), self.duration());
        for (i, t) in out.times.iter_mut().enumerate() {
            *t = if duration > 0.0 {
                (*t - t0) / duration
            } else if n > 1 {
                i as f64 / (n - 1) as f64
            } else {
                0.0
            };
        }
        out
    }

    /// Velocity by finite differences, flat `(N × dim)`: second-order central
    /// differences on non-uniform time inside, first-order at the ends (as
    /// `numpy.gradient`). Needs ≥ 2 samples and strictly increasing times.
    pub fn velocity(&self) -> Result<Vec<f64>> {
        gradient(&self.times, &self.positions, self.dim)
    }

    /// Acceleration: the finite-difference gradient of the velocity.
    pub fn acceleration(&self) -> Result<Vec<f64>> {
        let v = self.velocity()?;
        gradient(&self.times, &v, self.dim)
    }

    /// [`Self::velocity`] and [`Self::acceleration`] at once (the
    /// acceleration from this velocity, not a second one).
    pub fn velocity_and_acceleration(&self) -> Result<(Vec<f64>, Vec<f64>)> {
        let velocity = self.velocity()?;
        let acceleration = gradient(&self.times, &velocity, self.dim)?;
        Ok((velocity, acceleration))
    }

    /// Savitzky–Golay smoothing of the positions: a least-squares polynomial of
    /// degree `order` over a `window` (odd) of samples, evaluated at the centre;
    /// the first and last half-windows use the polynomial fitted to the first
    /// and last window (`scipy.signal.savgol_filter(mode="interp")`). Assumes
    /// roughly uniform sampling, as the filter does.
    pub fn smoothed(&self, window: usize, order: usize) -> Result<Self> {
        if window % 2 == 0 || window < 3 {
            return Err(Error::invalid(
                "window",
                format!("must be odd and ≥ 3, got {window}"),
            ));
        }
        if order >= window {
            return Err(Error::invalid(
                "order",
                format!("must be < window ({window}), got {order}"),
            ));
        }
        if self.len() < window {
            return Err(Error::TooFewSamples {
                needed: window,
                got: self.len(),
            });
        }
        let projection = savitzky_golay_projection(window, order)?;
        let (n, d, half) = (self.len(), self.dim, window / 2);
        let mut smoothed = vec![0.0; self.positions.len()];
        for i in 0..n {
            // Which window the sample is fitted in and where in it it sits.
            let (start, row) = if i < half {
                (0, i)
            } else if i + half >= n {
                (n - window, i + window - n)
            } else {
                (i - half, half)
            };
            for k in 0..d {
                let mut acc = 0.0;
                for j in 0..window {
                    acc += projection[(row, j)] * self.positions[(start + j) * d + k];
                }
                smoothed[i * d + k] = acc;
            }
        }
        let mut out = self.clone();
        out.positions = smoothed;
        Ok(out)
    }
}

/// The most samples a resampling may produce (no allocation follows from an
/// unchecked count).
pub const MAX_RESAMPLE: usize = 1_000_000;

fn check_resample(stroke: &Stroke, n: usize) -> Result<()> {
    if !(2..=MAX_RESAMPLE).contains(&n) {
        return Err(Error::out_of_range("resample count", n, 2, MAX_RESAMPLE));
    }
    if stroke.len() < 2 {
        return Err(Error::TooFewSamples {
            needed: 2,
            got: stroke.len(),
        });
    }
    Ok(())
}

/// Interpolating between coordinates near ±`f64::MAX` overflows: such a
/// stroke is an error, never a stroke holding NaN.
fn finite_resampling(stroke: Stroke) -> Result<Stroke> {
    ensure_finite("resampled stroke", &stroke.positions, stroke.dim)?;
    ensure_finite("resampled stroke times", &stroke.times, 1)?;
    Ok(stroke)
}

fn cumulative_arc_length(stroke: &Stroke) -> Vec<f64> {
    let mut arc = Vec::with_capacity(stroke.len());
    let mut total = 0.0;
    arc.push(0.0);
    for i in 1..stroke.len() {
        total += distance(stroke.point(i - 1), stroke.point(i));
        arc.push(total);
    }
    arc
}

/// Euclidean distance of two equally long points.
pub(crate) fn distance(a: &[f64], b: &[f64]) -> f64 {
    squared_distance(a, b).sqrt()
}

pub(crate) fn squared_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// Resamples times, positions and pressure at `n` equal steps of a
/// non-decreasing `parameter` (time or arc length) with positive range.
fn resample_by(stroke: &Stroke, parameter: &[f64], n: usize) -> Stroke {
    let d = stroke.dim;
    let (u0, u1) = (parameter[0], parameter[parameter.len() - 1]);
    let mut times = Vec::with_capacity(n);
    let mut positions = Vec::with_capacity(n * d);
    let mut pressure = stroke.pressure.as_ref().map(|_| Vec::with_capacity(n));
    let mut seg = 0;
    for k in 0..n {
        let u = if k + 1 == n {
            u1
        } else {
            u0 + (u1 - u0) * k as f64 / (n - 1) as f64
        };
        // Advance to the segment [seg, seg+1] that holds u (zero-length
        // segments from duplicate samples are skipped).
        while seg + 2 < parameter.len() && parameter[seg + 1] < u {
            seg += 1;
        }
        let span = parameter[seg + 1] - parameter[seg];
        let w = if span > 0.0 {
            ((u - parameter[seg]) / span).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let lerp = |a: f64, b: f64| a + (b - a) * w;
        times.push(lerp(stroke.times[seg], stroke.times[seg + 1]));
        for j in 0..d {
            positions.push(lerp(
                stroke.positions[seg * d + j],
                stroke.positions[(seg + 1) * d + j],
            ));
        }
        if let (Some(out), Some(p)) = (&mut pressure, &stroke.pressure) {
            out.push(lerp(p[seg], p[seg + 1]));
        }
    }
    Stroke {
        dim: d,
        times,
        positions,
        pressure,
    }
}

/// `numpy.gradient(values, times, axis=0)` for flat `(N × dim)` values.
fn gradient(times: &[f64], values: &[f64], dim: usize) -> Result<Vec<f64>> {
    let n = times.len();
    if n < 2 {
        return Err(Error::TooFewSamples { needed: 2, got: n });
    }
    if let Some(i) = times.windows(2).position(|w| w[1] <= w[0]) {
        return Err(Error::BadTimes {
            rule: "strictly increase for derivatives",
            index: i + 1,
        });
    }
    let mut out = vec![0.0; values.len()];
    for k in 0..dim {
        let f = |i: usize| values[i * dim + k];
        out[k] = (f(1) - f(0)) / (times[1] - times[0]);
        out[(n - 1) * dim + k] = (f(n - 1) - f(n - 2)) / (times[n - 1] - times[n - 2]);
        for i in 1..n - 1 {
            let h1 = times[i] - times[i - 1];
            let h2 = times[i + 1] - times[i];
            out[i * dim + k] = (h1 * h1 * f(i + 1) - h2 * h2 * f(i - 1)
                + (h2 * h2 - h1 * h1) * f(i))
                / (h1 * h2 * (h1 + h2));
        }
    }
    Ok(out)
}

/// The hat matrix `A (AᵀA)⁻¹ Aᵀ` of a degree-`order` polynomial fit over
/// `window` equally spaced samples: row `r` holds the weights that evaluate the
/// fitted polynomial at sample `r` of the window.
fn savitzky_golay_projection(window: usize, order: usize) -> Result<nalgebra::DMatrix<f64>> {
    let half = (window / 2) as f64;
    let vandermonde =
        nalgebra::DMatrix::from_fn(window, order + 1, |r, c| (r as f64 - half).powi(c as i32));
    let normal = vandermonde.transpose() * &vandermonde;
    let inverse = normal
        .cholesky()
        .ok_or_else(|| {
            Error::numerical(crate::error::NumericalFailure::Singular(
                "the Savitzky–Golay normal matrix",
            ))
        })?
        .inverse();
    Ok(&vandermonde * inverse * vandermonde.transpose())
}
