//! Characters from strokes (Li et al. 2018): a taught character's strokes
//! are matched across its demonstrations, each learned as one primitive
//! (DTW-aligned demos → DMP whose forcing term is GMR, a GMM/GMR on time,
//! an HMM on the tangent); new characters are composed from the primitives
//! on a layout's strokes (words → motion), and drawn strokes and characters
//! are recognised against the library and the layouts (motion → words).
//!
//! Coordinates: a [`Layout`] lives in a unit box, x right, y down (as the
//! canvas); hanzi-writer-data's 1024-unit, y-up medians are converted on
//! reading. A library's [`Placement`] maps the unit box onto the canvas
//! where the teacher wrote.

use std::ops::Range;

use serde::{Deserialize, Serialize};

use crate::dmp::{DmpConfig, DmpGmr, DmpParams, Scaling};
use crate::dtw::{align, dtw, DtwParams, Reference};
use crate::error::{Error, Result};
use crate::gmm::GmmParams;
use crate::hmm::{Hmm, HmmParams};
use crate::movement::{Imitate, TimeGmr, TimeGmrParams};
use crate::segment::tangent_features;
use crate::trajectory::{Demonstration, Stroke};

/// Samples of a normalised stroke shape.
pub const SHAPE_SAMPLES: usize = 32;

/// A character's strokes in writing order, each a polyline in the unit box
/// (x right, y down).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Layout {
    pub character: String,
    pub strokes: Vec<Vec<[f64; 2]>>,
}

impl Layout {
    /// From hanzi-writer-data's medians (1024 units, y up, drawn at
    /// `y' = 900 − y`).
    pub fn from_medians(character: &str, medians: &[Vec<[f64; 2]>]) -> Result<Self> {
        if medians.is_empty() {
            return Err(Error::invalid(
                "medians",
                format!("{character} has no strokes"),
            ));
        }
        let strokes = medians
            .iter()
            .map(|m| {
                if m.len() < 2 || m.iter().flatten().any(|v| !v.is_finite()) {
                    return Err(Error::invalid(
                        "medians",
                        format!("{character}: a stroke needs two finite points"),
                    ));
                }
                Ok(m.iter()
                    .map(|[x, y]| [x / 1024.0, (900.0 - y) / 1024.0])
                    .collect())
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            character: character.to_owned(),
            strokes,
        })
    }

    /// Stroke `k` as a 2-D stroke at unit speed (times = arc length).
    pub fn stroke(&self, k: usize) -> Result<Stroke> {
        let points = self.strokes.get(k).ok_or_else(|| {
            Error::invalid("stroke", format!("{} has no stroke {k}", self.character))
        })?;
        polyline_stroke(points)
    }
}

/// A polyline as a stroke at unit speed (repeated points dropped).
fn polyline_stroke(points: &[[f64; 2]]) -> Result<Stroke> {
    let mut times = Vec::with_capacity(points.len());
    let mut positions = Vec::with_capacity(points.len() * 2);
    let mut t = 0.0;
    for (i, p) in points.iter().enumerate() {
        if i > 0 {
            let q = points[i - 1];
            let step = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
            if step == 0.0 {
                continue;
            }
            t += step;
        }
        times.push(t);
        positions.extend_from_slice(p);
    }
    if times.len() < 2 {
        return Err(Error::TooFewSamples {
            needed: 2,
            got: times.len(),
        });
    }
    Stroke::new(2, times, positions)
}

/// The layouts of a file written by `assets/layouts/fetch.sh`:
/// `{"characters": {"木": [[[x, y], …], …], …}}`.
pub fn layouts_from_json(text: &str) -> Result<Vec<Layout>> {
    #[derive(Deserialize)]
    struct File {
        characters: std::collections::BTreeMap<String, Vec<Vec<[f64; 2]>>>,
    }
    let file: File =
        serde_json::from_str(text).map_err(|e| Error::Dataset(format!("layouts: {e}")))?;
    file.characters
        .iter()
        .map(|(c, medians)| Layout::from_medians(c, medians))
        .collect()
}

/// A stroke's shape without its place and size: resampled by arc length to
/// [`SHAPE_SAMPLES`] points, started at the origin, scaled so its longer
/// bounding-box side is 1 (orientation kept: 横 and 竖 differ).
pub fn shape(stroke: &Stroke) -> Result<Vec<f64>> {
    if stroke.dim() != 2 {
        return Err(Error::DimensionMismatch {
            expected: 2,
            got: stroke.dim(),
        });
    }
    if stroke.arc_length() <= 0.0 {
        return Err(Error::invalid(
            "stroke",
            "a stroke that does not move has no shape",
        ));
    }
    let r = stroke.resample_arc_length(SHAPE_SAMPLES)?;
    let bounds = r.bounds();
    let size = bounds
        .iter()
        .map(|(lo, hi)| hi - lo)
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    let origin = r.point(0).to_vec();
    Ok(r.points()
        .flat_map(|p| [(p[0] - origin[0]) / size, (p[1] - origin[1]) / size])
        .collect())
}

/// How far the pen turns at the end of a stroke (radians): the angle
/// between the stroke's chord and its direction over the last 15 % of its
/// length. A hook or a fold (竖钩 in 小 and 丁, 横折 in 古) turns ≥ 90°;
/// no plain stroke of the shipped layouts turns more than 50°.
pub fn end_turn(stroke: &Stroke) -> Result<f64> {
    let r = stroke.resample_arc_length(SHAPE_SAMPLES)?;
    let n = r.len();
    let direction = |a: &[f64], b: &[f64]| (b[1] - a[1]).atan2(b[0] - a[0]);
    let chord = direction(r.point(0), r.point(n - 1));
    let tail = direction(r.point((0.85 * (n - 1) as f64) as usize), r.point(n - 1));
    let d = (tail - chord + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
        - std::f64::consts::PI;
    Ok(d.abs())
}

/// The largest difference of [`end_turn`]s a match allows: between the
/// plain strokes' (≤ 50°) and the hooks' (≥ 90°).
pub const MAX_END_TURN_DIFFERENCE: f64 = std::f64::consts::PI / 3.0;

/// Mean distance between matched points of two point sequences along
/// their DTW path (the DTW sum divided by the path length: a distance in
/// the points' own units, independent of the sample count).
pub fn mean_dtw_distance(a: &[f64], b: &[f64]) -> Result<f64> {
    let result = dtw(a, b, 2, &DtwParams::new())?;
    Ok(result.distance / result.path.len().max(1) as f64)
}

/// [`mean_dtw_distance`] between two strokes' [`shape`]s.
pub fn shape_distance(a: &Stroke, b: &Stroke) -> Result<f64> {
    mean_dtw_distance(&shape(a)?, &shape(b)?)
}

/// How the library's primitives are learned.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LibraryParams {
    /// The DMP of every primitive (its forcing term is GMR).
    pub dmp: DmpParams,
    /// The GMM of the forcing term and of the time GMR.
    pub gmm: GmmParams,
    pub hmm: HmmParams,
    /// Samples per demonstration stroke after resampling in time.
    pub resample: usize,
    /// A demo's stroke whose shape is further than this from the reference
    /// stroke is not the same stroke (an error names it).
    pub match_threshold: f64,
}

impl Default for LibraryParams {
    /// Li et al. 2018's DMP (τ = 1 as demonstrated, K = 20, α = 8: `α_z β_z
    /// = 20` critically damped, `α_s = 8`) with spatial scaling, 20 basis
    /// functions; a 4-component GMM; a 4-state left-right HMM (tolerance
    /// 1e-2, as hmmlearn); 100 samples.
    fn default() -> Self {
        let alpha_z = 2.0 * 20f64.sqrt();
        Self {
            dmp: DmpParams {
                n_basis: 20,
                alpha_z,
                beta_z: 20.0 / alpha_z,
                alpha_s: 8.0,
                scaling: Scaling::Spatial,
                regression: crate::dmp::Regression::LeastSquares,
            },
            gmm: GmmParams::new(4),
            // hmmlearn's default tolerance (1e-2 on the total log-likelihood).
            hmm: HmmParams::new(4).tolerance(1e-2),
            resample: 100,
            match_threshold: 0.25,
        }
    }
}

/// One learned stroke.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Primitive {
    /// A name (data, renamable): 横, 竖, 撇, 捺, …
    pub name: String,
    /// The demos' strokes, DTW-aligned to the first.
    pub aligned: Vec<Stroke>,
    pub dmp: DmpGmr,
    pub gmr: TimeGmr,
    /// On the strokes' [`tangent_features`].
    pub hmm: Hmm,
    /// The shape of the aligned mean (what layout strokes are matched to)
    /// and its [`end_turn`].
    pub shape: Vec<f64>,
    pub end_turn: f64,
    /// Mean arc length of the demos (canvas units) and duration (s).
    pub length: f64,
    pub duration: f64,
}

/// Where a unit-box layout lands on the canvas: `p ↦ origin + scale · p`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Placement {
    pub origin: [f64; 2],
    pub scale: f64,
}

impl Placement {
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        [
            self.origin[0] + self.scale * p[0],
            self.origin[1] + self.scale * p[1],
        ]
    }

    pub fn invert(&self, p: [f64; 2]) -> [f64; 2] {
        [
            (p[0] - self.origin[0]) / self.scale,
            (p[1] - self.origin[1]) / self.scale,
        ]
    }

    /// Shifted right by `boxes` character widths (the next character).
    pub fn shifted(&self, boxes: f64) -> Self {
        Self {
            origin: [self.origin[0] + boxes * self.scale, self.origin[1]],
            scale: self.scale,
        }
    }
}

/// The learned strokes of a taught character.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StrokeLibrary {
    pub taught: String,
    pub primitives: Vec<Primitive>,
    /// The taught character's layout onto the demos (least squares).
    pub placement: Placement,
    pub params: LibraryParams,
}

/// The default name of a stroke by its direction, start → end (y down):
/// 横 across, 捺 down-right, 竖 down, 撇 down-left, 提 rising.
pub fn stroke_kind(stroke: &Stroke) -> &'static str {
    let (a, b) = (stroke.point(0), stroke.point(stroke.len() - 1));
    let angle = (b[1] - a[1]).atan2(b[0] - a[0]).to_degrees(); // 0 right, 90 down
    if (-30.0..=30.0).contains(&angle) {
        "横"
    } else if (30.0..75.0).contains(&angle) {
        "捺"
    } else if (75.0..=105.0).contains(&angle) {
        "竖"
    } else if angle > 105.0 {
        "撇"
    } else {
        "提"
    }
}

/// The strokes of `demos` (each a demonstration of one character with
/// `expected` strokes) grouped by stroke: `result[k][d]` is stroke `k` of
/// demo `d`. Strokes correspond by order; each is checked against the
/// reference (the layout's stroke `k` if given, else demo 0's) by shape,
/// so a missing, extra or swapped stroke is an error naming the demo and
/// the stroke, never silently mixed in.
pub fn match_strokes(
    demos: &[Demonstration],
    expected: usize,
    layout: Option<&Layout>,
    threshold: f64,
) -> Result<Vec<Vec<Stroke>>> {
    if demos.is_empty() {
        return Err(Error::NoDemonstrations);
    }
    for (d, demo) in demos.iter().enumerate() {
        let got = demo.strokes().len();
        if got != expected {
            let what = if got < expected {
                "is missing"
            } else {
                "has extra"
            };
            return Err(Error::invalid(
                "strokes",
                format!(
                    "demo {} {what} strokes: it has {got}, the character has {expected}{}",
                    d + 1,
                    if got < expected {
                        format!(" (stroke {} onwards not drawn)", got + 1)
                    } else {
                        format!(" (stroke {} is one too many)", expected + 1)
                    }
                ),
            ));
        }
    }
    let references: Vec<Stroke> = match layout {
        Some(l) => (0..expected).map(|k| l.stroke(k)).collect::<Result<_>>()?,
        None => demos[0].strokes().to_vec(),
    };
    let mut groups = vec![Vec::with_capacity(demos.len()); expected];
    for (d, demo) in demos.iter().enumerate() {
        for (k, stroke) in demo.strokes().iter().enumerate() {
            let distance = shape_distance(stroke, &references[k]).map_err(|e| {
                Error::invalid("strokes", format!("demo {} stroke {}: {e}", d + 1, k + 1))
            })?;
            if distance > threshold {
                // Name the stroke it does look like, if any.
                let closest = references
                    .iter()
                    .enumerate()
                    .filter_map(|(j, r)| shape_distance(stroke, r).ok().map(|dist| (j, dist)))
                    .min_by(|a, b| a.1.total_cmp(&b.1));
                let hint = match closest {
                    Some((j, dist)) if j != k && dist <= threshold => {
                        format!("; it looks like stroke {} (out of order?)", j + 1)
                    }
                    _ => String::new(),
                };
                return Err(Error::invalid(
                    "strokes",
                    format!(
                        "demo {} stroke {} does not match stroke {} of the character \
                         (shape distance {distance:.2} > {threshold}){hint}",
                        d + 1,
                        k + 1,
                        k + 1
                    ),
                ));
            }
            groups[k].push(stroke.clone());
        }
    }
    Ok(groups)
}

impl LibraryParams {
    /// Learns one primitive per stroke of `layout` from `demos` (each one
    /// demonstration of the character), named by `names` (default: by
    /// direction).
    pub fn teach(
        &self,
        layout: &Layout,
        demos: &[Demonstration],
        names: &[String],
    ) -> Result<StrokeLibrary> {
        self.dmp.check()?;
        self.gmm.check()?;
        self.hmm.check()?;
        if !(4..=crate::trajectory::MAX_RESAMPLE).contains(&self.resample) {
            return Err(Error::invalid("resample", "needs at least 4 samples"));
        }
        let groups = match_strokes(
            demos,
            layout.strokes.len(),
            Some(layout),
            self.match_threshold,
        )?;
        let mut primitives = Vec::with_capacity(groups.len());
        for (k, group) in groups.iter().enumerate() {
            let name = names
                .get(k)
                .cloned()
                .unwrap_or_else(|| stroke_kind(&group[0]).to_owned());
            primitives.push(self.learn(&name, group).map_err(|e| {
                Error::invalid("strokes", format!("stroke {} ({name}): {e}", k + 1))
            })?);
        }
        let placement = fit_placement(layout, &primitives)?;
        let library = StrokeLibrary {
            taught: layout.character.clone(),
            primitives,
            placement,
            params: self.clone(),
        };
        crate::finite::check_finite("the stroke library", &library)?;
        Ok(library)
    }

    /// One primitive from the demos of one stroke.
    pub fn learn(&self, name: &str, strokes: &[Stroke]) -> Result<Primitive> {
        let resampled = strokes
            .iter()
            .map(|s| s.resample_time(self.resample))
            .collect::<Result<Vec<_>>>()?;
        let alignment = align(
            &resampled,
            Reference::First,
            &DtwParams::new().band(self.resample / 5),
        )?;
        let aligned = alignment.aligned;
        let dmp = DmpGmr::fit(&self.dmp, &self.gmm, &aligned)?;
        let gmr = TimeGmrParams {
            gmm: self.gmm.clone(),
        }
        .imitate(&aligned, 0)?;
        let features = resampled
            .iter()
            .map(tangent_features)
            .collect::<Result<Vec<_>>>()?;
        let hmm = self.hmm.fit(&features)?.model;
        let mean = mean_stroke(&aligned)?;
        let n = strokes.len() as f64;
        Ok(Primitive {
            name: name.to_owned(),
            shape: shape(&mean)?,
            end_turn: end_turn(&mean)?,
            length: strokes.iter().map(Stroke::arc_length).sum::<f64>() / n,
            duration: strokes.iter().map(Stroke::duration).sum::<f64>() / n,
            aligned,
            dmp,
            gmr,
            hmm,
        })
    }
}

/// The sample-wise mean of aligned strokes (same length and times).
fn mean_stroke(aligned: &[Stroke]) -> Result<Stroke> {
    let first = aligned.first().ok_or(Error::NoDemonstrations)?;
    let mut positions = vec![0.0; first.positions().len()];
    for s in aligned {
        for (m, v) in positions.iter_mut().zip(s.positions()) {
            *m += v / aligned.len() as f64;
        }
    }
    Stroke::new(first.dim(), first.times().to_vec(), positions)
}

/// Least-squares `origin + scale · p` from the layout's strokes onto the
/// primitives' mean strokes (both resampled by arc length, matched point
/// by point).
fn fit_placement(layout: &Layout, primitives: &[Primitive]) -> Result<Placement> {
    let mut pairs = Vec::new();
    for (k, p) in primitives.iter().enumerate() {
        let from = layout.stroke(k)?.resample_arc_length(SHAPE_SAMPLES)?;
        let to = mean_stroke(&p.aligned)?.resample_arc_length(SHAPE_SAMPLES)?;
        for (a, b) in from.points().zip(to.points()) {
            pairs.push(([a[0], a[1]], [b[0], b[1]]));
        }
    }
    let n = pairs.len() as f64;
    let (mut ax, mut ay, mut bx, mut by) = (0.0, 0.0, 0.0, 0.0);
    for (a, b) in &pairs {
        ax += a[0] / n;
        ay += a[1] / n;
        bx += b[0] / n;
        by += b[1] / n;
    }
    let cov: f64 = pairs
        .iter()
        .map(|(a, b)| (a[0] - ax) * (b[0] - bx) + (a[1] - ay) * (b[1] - by))
        .sum();
    let var: f64 = pairs
        .iter()
        .map(|(a, _)| (a[0] - ax).powi(2) + (a[1] - ay).powi(2))
        .sum();
    let scale = cov / var;
    if !(scale.is_finite() && scale > 0.0) {
        return Err(Error::Numerical(
            "the demos do not resemble the character's layout (no positive scale fits)".into(),
        ));
    }
    Ok(Placement {
        origin: [bx - scale * ax, by - scale * ay],
        scale,
    })
}

/// One stroke of a composed character.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ComposedStroke {
    /// The layout stroke it writes and the primitive that writes it.
    pub layout_stroke: usize,
    pub primitive: String,
    /// Shape distance of the layout stroke to that primitive.
    pub match_distance: f64,
    /// The DMP's rollout on the canvas.
    pub stroke: Stroke,
    /// Mean DTW distance of the rollout to the layout stroke, in units of
    /// the character box.
    pub layout_distance: f64,
}

/// A layout stroke no primitive matches.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MissingStroke {
    pub layout_stroke: usize,
    pub closest: String,
    pub distance: f64,
}

/// A character written from the library, or what the library lacks for it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Composition {
    pub character: String,
    pub placement: Placement,
    pub strokes: Vec<ComposedStroke>,
    pub missing: Vec<MissingStroke>,
}

impl Composition {
    pub fn is_complete(&self) -> bool {
        self.missing.is_empty()
    }

    /// The strokes as one demonstration (pen lifts between them).
    pub fn demonstration(&self) -> Result<Demonstration> {
        Demonstration::new(self.strokes.iter().map(|s| s.stroke.clone()).collect())
    }
}

impl StrokeLibrary {
    pub fn primitive(&self, name: &str) -> Option<&Primitive> {
        self.primitives.iter().find(|p| p.name == name)
    }

    /// Renames a primitive (names are data).
    pub fn rename(&mut self, from: &str, to: &str) -> Result<()> {
        if self.primitive(to).is_some() {
            return Err(Error::invalid(
                "name",
                format!("a primitive is already called {to}"),
            ));
        }
        let p = self
            .primitives
            .iter_mut()
            .find(|p| p.name == from)
            .ok_or_else(|| Error::invalid("name", format!("no primitive is called {from}")))?;
        p.name = to.to_owned();
        Ok(())
    }

    /// The primitive whose shape is nearest a layout stroke's, how near,
    /// and whether it matches: within the match threshold and turning at
    /// the end like it (a hook is not a plain stroke).
    pub fn nearest(&self, stroke: &Stroke) -> Result<(&Primitive, f64, bool)> {
        let target = shape(stroke)?;
        let turn = end_turn(stroke)?;
        let mut best: Option<(&Primitive, f64)> = None;
        for p in &self.primitives {
            let d = mean_dtw_distance(&target, &p.shape)?;
            if best.is_none_or(|(_, b)| d < b) {
                best = Some((p, d));
            }
        }
        let (p, d) = best.ok_or(Error::NoDemonstrations)?;
        let matches = d <= self.params.match_threshold
            && (turn - p.end_turn).abs() <= MAX_END_TURN_DIFFERENCE;
        Ok((p, d, matches))
    }

    /// Writes `layout` from the primitives at `placement`: each layout stroke
    /// is matched to the nearest primitive by shape (within the match
    /// threshold), which its DMP generalises to the stroke's start, goal
    /// and duration (the demos' speed); strokes nothing matches are listed
    /// in `missing` with the closest primitive.
    pub fn compose(
        &self,
        layout: &Layout,
        placement: Placement,
        samples: usize,
    ) -> Result<Composition> {
        let mut strokes = Vec::new();
        let mut missing = Vec::new();
        for k in 0..layout.strokes.len() {
            let target = layout.stroke(k)?;
            let (primitive, distance, matches) = self.nearest(&target)?;
            if !matches {
                missing.push(MissingStroke {
                    layout_stroke: k,
                    closest: primitive.name.clone(),
                    distance,
                });
                continue;
            }
            let points = &layout.strokes[k];
            let start = placement.apply(points[0]);
            let goal = placement.apply(points[points.len() - 1]);
            // The demos' speed along the path: duration in proportion to length.
            let length = target.arc_length() * placement.scale;
            let tau = (primitive.duration * length / primitive.length.max(f64::MIN_POSITIVE))
                .clamp(0.05, 60.0);
            let rollout = primitive.dmp.rollout(
                &DmpConfig::new()
                    .start(start.to_vec())
                    .goal(goal.to_vec())
                    .tau(tau)
                    .samples(samples)
                    .horizon(1.0),
            )?;
            let in_box: Vec<f64> = rollout
                .points()
                .flat_map(|p| placement.invert([p[0], p[1]]))
                .collect();
            let layout_points = target.resample_arc_length(SHAPE_SAMPLES)?;
            let layout_distance = mean_dtw_distance(&in_box, layout_points.positions())?;
            strokes.push(ComposedStroke {
                layout_stroke: k,
                primitive: primitive.name.clone(),
                match_distance: distance,
                stroke: rollout,
                layout_distance,
            });
        }
        Ok(Composition {
            character: layout.character.clone(),
            placement,
            strokes,
            missing,
        })
    }

    /// Which primitive a drawn stroke is: every primitive with its HMM
    /// log-likelihood per sample and its shape (DTW) distance, best HMM
    /// score first.
    pub fn classify(&self, stroke: &Stroke) -> Result<Vec<StrokeCandidate>> {
        let resampled = stroke.resample_time(self.params.resample)?;
        let features = tangent_features(&resampled)?;
        let target = shape(stroke)?;
        let mut out = self
            .primitives
            .iter()
            .map(|p| {
                Ok(StrokeCandidate {
                    name: p.name.clone(),
                    hmm_log_likelihood: p.hmm.log_likelihood(&features)? / features.len() as f64,
                    shape_distance: mean_dtw_distance(&target, &p.shape)?,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        out.sort_by(|a, b| b.hmm_log_likelihood.total_cmp(&a.hmm_log_likelihood));
        Ok(out)
    }

    /// The layouts among `layouts` this library can write completely.
    pub fn writable<'a>(&self, layouts: &'a [Layout]) -> Vec<&'a Layout> {
        layouts
            .iter()
            .filter(|l| {
                (0..l.strokes.len()).all(|k| {
                    l.stroke(k)
                        .and_then(|s| self.nearest(&s))
                        .is_ok_and(|(_, _, matches)| matches)
                })
            })
            .collect()
    }

    /// Which character a drawn one is: the stroke sequence (each stroke
    /// classified) and the strokes' placement in the character's box,
    /// compared with every writable layout of the same stroke count by the
    /// mean DTW distance of each stroke to the layout's in box units;
    /// nearest first.
    pub fn recognise(
        &self,
        drawn: &Demonstration,
        layouts: &[Layout],
    ) -> Result<Vec<CharacterCandidate>> {
        let strokes = drawn.strokes();
        let drawn_box = normalise_character(strokes.iter().map(|s| s.positions()))?;
        let sequence: Vec<String> = strokes
            .iter()
            .map(|s| {
                self.classify(s)
                    .map(|c| c.first().map(|c| c.name.clone()).unwrap_or_default())
            })
            .collect::<Result<_>>()?;
        let mut out = Vec::new();
        for layout in self.writable(layouts) {
            if layout.strokes.len() != strokes.len() {
                continue;
            }
            let layout_strokes = (0..layout.strokes.len())
                .map(|k| {
                    layout
                        .stroke(k)
                        .and_then(|s| s.resample_arc_length(SHAPE_SAMPLES))
                })
                .collect::<Result<Vec<_>>>()?;
            let layout_box = normalise_character(layout_strokes.iter().map(|s| s.positions()))?;
            let mut total = 0.0;
            for (a, b) in drawn_box.iter().zip(&layout_box) {
                total += mean_dtw_distance(a, b)?;
            }
            out.push(CharacterCandidate {
                character: layout.character.clone(),
                distance: total / strokes.len() as f64,
                stroke_sequence: sequence.clone(),
            });
        }
        out.sort_by(|a, b| a.distance.total_cmp(&b.distance));
        Ok(out)
    }
}

/// The strokes' points moved and scaled together so the character's
/// bounding box is centred at the origin with its longer side 1.
fn normalise_character<'a>(
    strokes: impl Iterator<Item = &'a [f64]> + Clone,
) -> Result<Vec<Vec<f64>>> {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for s in strokes.clone() {
        for p in s.chunks_exact(2) {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    }
    let size = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    if !(size.is_finite() && size > 0.0) {
        return Err(Error::invalid("strokes", "the character has no extent"));
    }
    let centre = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
    Ok(strokes
        .map(|s| {
            s.chunks_exact(2)
                .flat_map(|p| [(p[0] - centre[0]) / size, (p[1] - centre[1]) / size])
                .collect()
        })
        .collect())
}

/// A primitive a drawn stroke may be.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StrokeCandidate {
    pub name: String,
    /// HMM log-likelihood per sample of the stroke's tangents.
    pub hmm_log_likelihood: f64,
    pub shape_distance: f64,
}

/// A character a drawn one may be.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CharacterCandidate {
    pub character: String,
    /// Mean DTW distance per stroke in character-box units.
    pub distance: f64,
    /// The drawn strokes as the library classified them.
    pub stroke_sequence: Vec<String>,
}

/// The index range of each stroke when `strokes` are laid end to end.
pub fn stroke_ranges(strokes: &[Stroke]) -> Vec<Range<usize>> {
    let mut at = 0;
    strokes
        .iter()
        .map(|s| {
            let r = at..at + s.len();
            at = r.end;
            r
        })
        .collect()
}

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
fn chaikin(points: &[[f64; 2]], rounds: usize) -> Vec<[f64; 2]> {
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
fn point_at(path: &Stroke, s: f64) -> [f64; 2] {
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
