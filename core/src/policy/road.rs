//! A road: a centre line (open or closed) with a width, resampled to equal
//! arc-length spacing; projection of a point onto it (arc length, lateral
//! offset, the road's heading) and its curvature.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// A road the vehicle drives along. Positions in metres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RoadData", into = "RoadData")]
pub struct Road {
    /// The centre line as drawn (kept for saving).
    drawn: Vec<[f64; 2]>,
    pub width: f64,
    pub closed: bool,
    /// Equally spaced centre-line points and their arc lengths.
    points: Vec<[f64; 2]>,
    arc: Vec<f64>,
    spacing: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RoadData {
    centre: Vec<[f64; 2]>,
    width: f64,
    closed: bool,
}

impl TryFrom<RoadData> for Road {
    type Error = Error;
    fn try_from(d: RoadData) -> Result<Self> {
        Road::new(&d.centre, d.width, d.closed)
    }
}

impl From<Road> for RoadData {
    fn from(r: Road) -> Self {
        Self {
            centre: r.drawn,
            width: r.width,
            closed: r.closed,
        }
    }
}

/// Where a point lies relative to the road.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    /// Arc length of the nearest centre-line point.
    pub s: f64,
    /// Signed distance from the centre line (positive: left of the road's
    /// direction).
    pub lateral: f64,
    /// The road's heading at `s` (radians).
    pub heading: f64,
}

/// Every how many centre-line points the projection's coarse pass looks.
pub const COARSE: usize = 8;

/// The most centre-line points after resampling.
pub const MAX_ROAD_POINTS: usize = 4000;

/// The longest road (m): a lap at the default 0.25 m a step is at most
/// 4 000 steps, so a drive, a roll-out, a DAgger iteration and a CBA lap
/// are bounded by it (the sample track is 173 m; the road canvas shows
/// about 100 m).
pub const MAX_ROAD_LENGTH: f64 = 1000.0;

/// The widest road (m): wider than the canvas shows, the vehicle cannot
/// leave it.
pub const MAX_ROAD_WIDTH: f64 = 100.0;

/// The most points a drawn centre line may have (a drag records one a
/// frame: 10 000 is minutes of drawing).
pub const MAX_DRAWN_POINTS: usize = 10_000;

impl Road {
    /// Validates and resamples: at least two distinct finite points, a
    /// width above 0, a centre line that does not cross itself.
    pub fn new(centre: &[[f64; 2]], width: f64, closed: bool) -> Result<Self> {
        if centre.iter().flatten().any(|v| !v.is_finite()) {
            return Err(Error::invalid("road", "a centre-line point is not finite"));
        }
        if centre.len() > MAX_DRAWN_POINTS {
            return Err(Error::invalid(
                "road",
                format!(
                    "{} centre-line points; a road may have at most {MAX_DRAWN_POINTS}",
                    centre.len()
                ),
            ));
        }
        if !(width.is_finite() && width > 0.0 && width <= MAX_ROAD_WIDTH) {
            return Err(Error::invalid(
                "road",
                format!("width must be in (0, {MAX_ROAD_WIDTH}] m, got {width}"),
            ));
        }
        // Duplicates (a pen resting) carry no direction.
        let mut drawn: Vec<[f64; 2]> = Vec::with_capacity(centre.len());
        for p in centre {
            if drawn
                .last()
                .is_none_or(|q: &[f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]) > 1e-9)
            {
                drawn.push(*p);
            }
        }
        if drawn.len() < 2 {
            return Err(Error::TooFewSamples {
                needed: 2,
                got: drawn.len(),
            });
        }
        let mut path = drawn.clone();
        if closed {
            path.push(drawn[0]);
        }
        let mut cumulative = vec![0.0];
        for w in path.windows(2) {
            let l = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
            cumulative.push(cumulative.last().copied().unwrap_or(0.0) + l);
        }
        let length = cumulative.last().copied().unwrap_or(0.0);
        if !(length.is_finite() && length > 0.0) {
            return Err(Error::invalid("road", "the centre line has no length"));
        }
        if length > MAX_ROAD_LENGTH {
            return Err(Error::invalid(
                "road",
                format!("the centre line is {length:.4e} m long; a road may be at most {MAX_ROAD_LENGTH} m"),
            ));
        }
        // Spacing: a tenth of the width, at most MAX_ROAD_POINTS points.
        let count = ((length / (0.1 * width)).ceil() as usize).clamp(8, MAX_ROAD_POINTS);
        let spacing = length / count as f64;
        let samples = if closed { count } else { count + 1 };
        let mut points = Vec::with_capacity(samples);
        let mut segment = 0;
        for i in 0..samples {
            let s = (i as f64 * spacing).min(length);
            while segment + 2 < cumulative.len() && cumulative[segment + 1] < s {
                segment += 1;
            }
            let (a, b) = (path[segment], path[segment + 1]);
            let span = cumulative[segment + 1] - cumulative[segment];
            let t = if span > 0.0 {
                ((s - cumulative[segment]) / span).clamp(0.0, 1.0)
            } else {
                0.0
            };
            points.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
        }
        let arc = (0..points.len()).map(|i| i as f64 * spacing).collect();
        let road = Self {
            drawn,
            width,
            closed,
            points,
            arc,
            spacing,
        };
        road.check_crossings()?;
        Ok(road)
    }

    /// A closed sample track: a rounded rectangle 60 m × 30 m with a chicane
    /// on one straight, 4 m wide.
    pub fn sample() -> Self {
        let mut centre = Vec::new();
        let (half_w, half_h, r) = (30.0, 15.0, 9.0);
        let corners = [
            (half_w - r, half_h - r, 0.0),
            (-(half_w - r), half_h - r, 0.5),
            (-(half_w - r), -(half_h - r), 1.0),
            (half_w - r, -(half_h - r), 1.5),
        ];
        for (cx, cy, start) in corners {
            for k in 0..=12 {
                let a = std::f64::consts::PI * (start + 0.5 * k as f64 / 12.0);
                centre.push([cx + r * a.cos(), cy + r * a.sin()]);
            }
            if start == 1.5 {
                // The chicane on the right-hand straight (x = +30, going up).
                for k in 1..12 {
                    let y = -(half_h - r) + 2.0 * (half_h - r) * k as f64 / 12.0;
                    let bump = 2.5 * (std::f64::consts::PI * k as f64 / 12.0).sin().powi(2);
                    centre.push([half_w - bump, y]);
                }
            }
        }
        // The generator above is fixed and valid.
        Self::new(&centre, 4.0, true).unwrap_or_else(|_| Self::straight(60.0, 4.0))
    }

    /// A straight road along +x from the origin.
    pub fn straight(length: f64, width: f64) -> Self {
        Self {
            drawn: vec![[0.0, 0.0], [length, 0.0]],
            width,
            closed: false,
            points: (0..=100)
                .map(|i| [length * i as f64 / 100.0, 0.0])
                .collect(),
            arc: (0..=100).map(|i| length * i as f64 / 100.0).collect(),
            spacing: length / 100.0,
        }
    }

    pub fn drawn(&self) -> &[[f64; 2]] {
        &self.drawn
    }

    pub fn points(&self) -> &[[f64; 2]] {
        &self.points
    }

    pub fn length(&self) -> f64 {
        if self.closed {
            self.points.len() as f64 * self.spacing
        } else {
            self.arc.last().copied().unwrap_or(0.0)
        }
    }

    fn segment_count(&self) -> usize {
        if self.closed {
            self.points.len()
        } else {
            self.points.len() - 1
        }
    }

    fn segment(&self, i: usize) -> ([f64; 2], [f64; 2]) {
        let n = self.points.len();
        (self.points[i % n], self.points[(i + 1) % n])
    }

    fn check_crossings(&self) -> Result<()> {
        let m = self.segment_count();
        // Coarse segments (every 4th point) keep this quadratic check fast.
        let step = 4.min(m.max(1));
        let coarse: Vec<(usize, [f64; 2], [f64; 2])> = (0..m)
            .step_by(step)
            .map(|i| {
                let (a, _) = self.segment(i);
                let (_, b) = self.segment((i + step - 1).min(m - 1));
                (i, a, b)
            })
            .collect();
        let cross = |a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]| {
            let orient = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
                (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
            };
            let (o1, o2) = (orient(a, b, c), orient(a, b, d));
            let (o3, o4) = (orient(c, d, a), orient(c, d, b));
            o1 * o2 < 0.0 && o3 * o4 < 0.0
        };
        let k = coarse.len();
        for i in 0..k {
            for j in i + 2..k {
                if self.closed && i == 0 && j == k - 1 {
                    continue;
                }
                let (_, a, b) = coarse[i];
                let (_, c, d) = coarse[j];
                if cross(a, b, c, d) {
                    return Err(Error::invalid(
                        "road",
                        format!(
                            "the centre line crosses itself (near ({:.1}, {:.1}))",
                            a[0], a[1]
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The nearest centre-line point: arc length, signed lateral offset,
    /// the road's heading there. Exact, coarse to fine: the distances to
    /// every [`COARSE`]-th point bound where the nearest segment can be (it
    /// lies within `COARSE/2` segments of a coarse point whose distance is
    /// at most the nearest one's plus `COARSE/2` spacings), and only the
    /// segments around those coarse points are measured.
    pub fn project(&self, p: [f64; 2]) -> Projection {
        let m = self.segment_count();
        let n = self.points.len();
        let coarse: Vec<(usize, f64)> = (0..n)
            .step_by(COARSE)
            .map(|i| {
                let q = self.points[i];
                (i, (p[0] - q[0]).hypot(p[1] - q[1]))
            })
            .collect();
        let nearest = coarse.iter().map(|c| c.1).fold(f64::INFINITY, f64::min);
        let reach = nearest + COARSE as f64 * self.spacing;
        let mut best = (f64::INFINITY, 0.0, 0.0, 0.0);
        let mut measure = |i: usize| {
            let (a, b) = self.segment(i);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let l2 = dx * dx + dy * dy;
            let t = if l2 > 0.0 {
                (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (qx, qy) = (a[0] + t * dx, a[1] + t * dy);
            let d2 = (p[0] - qx).powi(2) + (p[1] - qy).powi(2);
            if d2 < best.0 {
                let heading = dy.atan2(dx);
                // Left of the direction of travel is positive.
                let side = dx * (p[1] - a[1]) - dy * (p[0] - a[0]);
                best = (
                    d2,
                    self.arc[i] + t * l2.sqrt(),
                    d2.sqrt() * side.signum(),
                    heading,
                );
            }
        };
        // The candidate segments in index order, each once: ties resolve to
        // the lowest index, as a full scan would.
        let mut candidates = Vec::new();
        for &(c, d) in &coarse {
            if d > reach {
                continue;
            }
            // One segment beyond the proof's reach: both segments of a vertex
            // (a tie) are candidates.
            let span = COARSE as isize + 1;
            for offset in -span..=span {
                let i = c as isize + offset;
                if self.closed {
                    candidates.push(i.rem_euclid(m as isize) as usize);
                } else if i >= 0 && (i as usize) < m {
                    candidates.push(i as usize);
                }
            }
        }
        candidates.sort_unstable();
        candidates.dedup();
        for i in candidates {
            measure(i);
        }
        Projection {
            s: best.1,
            lateral: best.2,
            heading: best.3,
        }
    }

    /// The centre-line point at arc length `s` (wrapped on a closed road,
    /// clamped on an open one).
    pub fn point_at(&self, s: f64) -> [f64; 2] {
        let s = self.wrap(s);
        let i = ((s / self.spacing).floor() as usize).min(self.segment_count() - 1);
        let (a, b) = self.segment(i);
        let t = ((s - i as f64 * self.spacing) / self.spacing).clamp(0.0, 1.0);
        [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
    }

    fn wrap(&self, s: f64) -> f64 {
        let length = self.length();
        if self.closed {
            s.rem_euclid(length)
        } else {
            s.clamp(0.0, length)
        }
    }

    /// The road's heading at `s`.
    pub fn heading_at(&self, s: f64) -> f64 {
        let a = self.point_at(s - 0.5 * self.spacing);
        let b = self.point_at(s + 0.5 * self.spacing);
        (b[1] - a[1]).atan2(b[0] - a[0])
    }

    /// Signed curvature at `s` (1/m, positive turning left): the heading's
    /// change over a window of half the road's width, so a hand-drawn
    /// centre line reads smoothly.
    pub fn curvature_at(&self, s: f64) -> f64 {
        let h = (0.5 * self.width).max(2.0 * self.spacing);
        let change = wrap_angle(self.heading_at(s + h) - self.heading_at(s - h));
        change / (2.0 * h)
    }
}

/// An angle in `(−π, π]`.
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let r = (a + std::f64::consts::PI).rem_euclid(two_pi) - std::f64::consts::PI;
    if r <= -std::f64::consts::PI {
        r + two_pi
    } else {
        r
    }
}
