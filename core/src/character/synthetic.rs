//! Synthetic demonstrations: a layout written by a varied hand.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::trajectory::{Demonstration, Stroke};

use super::*;

/// How much synthetic demonstrations vary (fractions of the character box,
/// radians, relative speeds), see [`synthetic_demos`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HandVariation {
    pub scale: f64,
    pub offset: f64,
    pub shear: f64,
    pub rotation: f64,
    pub endpoint: f64,
    pub bend: f64,
    pub tremor: f64,
    /// Writing speed in boxes per second, and its relative spread.
    pub speed: f64,
    pub speed_spread: f64,
    pub sample_rate: f64,
}

impl Default for HandVariation {
    /// A steady hand: ±6 % size, ±4 % place, ±0.06 slant, ±3°, ±2.5 %
    /// stroke ends, ±2 % bend, 0.3 % tremor, 1.4 boxes/s ± 25 %, 60 Hz.
    fn default() -> Self {
        Self {
            scale: 0.06,
            offset: 0.04,
            shear: 0.06,
            rotation: 3f64.to_radians(),
            endpoint: 0.025,
            bend: 0.02,
            tremor: 0.003,
            speed: 1.4,
            speed_spread: 0.25,
            sample_rate: 60.0,
        }
    }
}

/// `count` synthetic demonstrations of `layout` written into `placement` —
/// made by this project to stand in for a person (documented as such
/// wherever they are used): the layout's medians smoothed (Chaikin corner
/// cutting), then per demo a random size, place, slant and rotation, per
/// stroke moved ends and a bend, a minimum-jerk speed profile with its own
/// warp and speed, pen-up pauses of 0.15–0.35 s, tremor, sampled like a
/// pointer. Same seed, same demos.
pub fn synthetic_demos(
    layout: &Layout,
    count: usize,
    seed: u64,
    placement: Placement,
    hand: &HandVariation,
) -> Result<Vec<Demonstration>> {
    use rand::{Rng, SeedableRng};
    if count > 1000 {
        return Err(Error::invalid("count", "at most 1000 demonstrations"));
    }
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let mut sym = move |spread: f64| rng.random_range(-1.0..=1.0) * spread;
    let mut demos = Vec::with_capacity(count);
    for _ in 0..count {
        let scale = 1.0 + sym(hand.scale);
        let (ox, oy) = (sym(hand.offset), sym(hand.offset));
        let shear = sym(hand.shear);
        let (sin, cos) = sym(hand.rotation).sin_cos();
        let transform = |p: [f64; 2]| {
            let (x, y) = (p[0] - 0.5, p[1] - 0.5);
            let x = x + shear * y;
            let (x, y) = (cos * x - sin * y, sin * x + cos * y);
            [0.5 + scale * x + ox, 0.5 + scale * y + oy]
        };
        let mut strokes = Vec::with_capacity(layout.strokes.len());
        let mut t = 0.0;
        for median in &layout.strokes {
            let mut points = median.clone();
            let last = points.len() - 1;
            for (i, p) in [(0, sym(hand.endpoint)), (last, sym(hand.endpoint))] {
                points[i][0] += p;
                points[i][1] += sym(hand.endpoint);
            }
            let smooth = chaikin(&points, 3);
            let path = polyline_stroke(&smooth)?;
            let length = path.arc_length();
            let speed = hand.speed * (1.0 + sym(hand.speed_spread));
            let duration = (length / speed).max(0.08);
            let samples = ((duration * hand.sample_rate) as usize).max(4);
            let warp = 1.0 + sym(0.25);
            let bend = sym(hand.bend);
            let (a, b) = (smooth[0], smooth[smooth.len() - 1]);
            let chord = [b[0] - a[0], b[1] - a[1]];
            let chord_len = (chord[0].hypot(chord[1])).max(1e-9);
            let normal = [-chord[1] / chord_len, chord[0] / chord_len];
            let mut times = Vec::with_capacity(samples);
            let mut positions = Vec::with_capacity(samples * 2);
            for i in 0..samples {
                let u = i as f64 / (samples - 1) as f64;
                let v = u.powf(warp);
                let s = 10.0 * v.powi(3) - 15.0 * v.powi(4) + 6.0 * v.powi(5);
                let p = point_at(&path, s * length);
                let bump = bend * (std::f64::consts::PI * s).sin();
                let q = transform([p[0] + bump * normal[0], p[1] + bump * normal[1]]);
                let w = placement.apply([q[0] + sym(hand.tremor), q[1] + sym(hand.tremor)]);
                times.push(t + u * duration);
                positions.extend_from_slice(&w);
            }
            t += duration + 0.15 + (sym(0.1) + 0.1);
            strokes.push(Stroke::new(2, times, positions)?);
        }
        demos.push(Demonstration::new(strokes)?);
    }
    Ok(demos)
}

/// Chaikin's corner cutting, `rounds` times (ends kept).
pub(super) fn chaikin(points: &[[f64; 2]], rounds: usize) -> Vec<[f64; 2]> {
    let mut current = points.to_vec();
    for _ in 0..rounds {
        if current.len() < 3 {
            break;
        }
        let mut next = vec![current[0]];
        for w in current.windows(2) {
            let (a, b) = (w[0], w[1]);
            next.push([0.75 * a[0] + 0.25 * b[0], 0.75 * a[1] + 0.25 * b[1]]);
            next.push([0.25 * a[0] + 0.75 * b[0], 0.25 * a[1] + 0.75 * b[1]]);
        }
        next.push(current[current.len() - 1]);
        current = next;
    }
    current
}

/// The point at arc length `s` along a unit-speed stroke (times = length).
pub(super) fn point_at(path: &Stroke, s: f64) -> [f64; 2] {
    let times = path.times();
    let i = times.partition_point(|&t| t < s).clamp(1, times.len() - 1);
    let (t0, t1) = (times[i - 1], times[i]);
    let w = if t1 > t0 {
        ((s - t0) / (t1 - t0)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (a, b) = (path.point(i - 1), path.point(i));
    [a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1])]
}
