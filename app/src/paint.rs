//! Painting a session on the drawing plane: one function, [`paint_canvas`],
//! used by the window, the web page and the headless renderer alike.

use egui::{Color32, Painter, Pos2, Rect, Shape, Stroke as Pen, Vec2};
use lfd_core::gmm::Gmm;
use lfd_core::gmr::GmrTrajectory;
use lfd_core::movement::Reproduction;
use lfd_core::trajectory::{Demonstration, Stroke};

use crate::derived::Derived;
use crate::ellipse_layer::{Ellipse, OutlinedEllipse};
use crate::models::{HandleId, StudioModel};
use crate::session::{Camera, Content, View, ViewState};
use crate::tube_layer::EllipseFill;

pub use crate::theme::*;

/// Maps world coordinates (the drawing plane, y down) to the screen.
#[derive(Clone, Copy, Debug)]
pub struct Transform {
    pub rect: Rect,
    pub camera: Camera,
}

impl Transform {
    pub fn to_screen(&self, p: [f64; 2]) -> Pos2 {
        let c = self.rect.center();
        Pos2::new(
            c.x + (p[0] as f32 - self.camera.center[0]) * self.camera.zoom,
            c.y + (p[1] as f32 - self.camera.center[1]) * self.camera.zoom,
        )
    }

    /// The world point under screen point `p`, within ±`COORDINATE` (a
    /// pointer far off a zoomed-out canvas must not give a handle, an
    /// attractor or a stroke a position no session may hold).
    pub fn to_world(&self, p: Pos2) -> [f64; 2] {
        let c = self.rect.center();
        [
            crate::limits::clamp_coordinate((p.x - c.x) / self.camera.zoom + self.camera.center[0]),
            crate::limits::clamp_coordinate((p.y - c.y) / self.camera.zoom + self.camera.center[1]),
        ]
        .map(f64::from)
    }
}

/// A camera that shows every demo with a margin (or the default one).
pub fn camera_to_fit<'a>(demos: impl IntoIterator<Item = &'a Demonstration>, size: Vec2) -> Camera {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for demo in demos {
        for s in demo.strokes() {
            for (k, (a, b)) in s.bounds().into_iter().enumerate().take(2) {
                lo[k] = lo[k].min(a);
                hi[k] = hi[k].max(b);
            }
        }
    }
    if !(lo[0].is_finite() && lo[1].is_finite()) {
        return Camera::default();
    }
    let extent = [(hi[0] - lo[0]).max(1.0), (hi[1] - lo[1]).max(1.0)];
    let zoom = (f64::from(size.x) / extent[0]).min(f64::from(size.y) / extent[1]) * 0.8;
    Camera {
        center: [
            crate::limits::clamp_coordinate(((lo[0] + hi[0]) / 2.0) as f32),
            crate::limits::clamp_coordinate(((lo[1] + hi[1]) / 2.0) as f32),
        ],
        zoom: crate::limits::clamp_zoom(zoom),
    }
}

/// Points of the `n_sigma` ellipse of a 2-D Gaussian (covariance row-major).
pub fn ellipse_points(
    mean: [f64; 2],
    cov: [f64; 4],
    n_sigma: f64,
    segments: usize,
) -> Vec<[f64; 2]> {
    let (l1, l2, theta) = principal_axes(cov);
    let (ct, st) = (theta.cos(), theta.sin());
    (0..segments)
        .map(|i| {
            let phi = std::f64::consts::TAU * i as f64 / segments as f64;
            let (u, v) = (
                n_sigma * l1.sqrt() * phi.cos(),
                n_sigma * l2.sqrt() * phi.sin(),
            );
            [mean[0] + ct * u - st * v, mean[1] + st * u + ct * v]
        })
        .collect()
}

/// A 2 × 2 covariance's eigenvalues (larger first, clamped at 0) and the
/// angle of the first's axis.
fn principal_axes(cov: [f64; 4]) -> (f64, f64, f64) {
    let (a, b, c) = (cov[0], 0.5 * (cov[1] + cov[2]), cov[3]);
    let half_trace = 0.5 * (a + c);
    let radius = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    (
        (half_trace + radius).max(0.0),
        (half_trace - radius).max(0.0),
        0.5 * (2.0 * b).atan2(a - c),
    )
}

/// The (x, y) marginal of every component: `(mean, covariance)`.
pub fn plane_marginals(gmm: &Gmm, dims: [usize; 2]) -> Vec<([f64; 2], [f64; 4])> {
    gmm.components()
        .iter()
        .map(|c| {
            let [i, j] = dims;
            (
                [c.mean[i], c.mean[j]],
                [
                    c.covariance[(i, i)],
                    c.covariance[(i, j)],
                    c.covariance[(j, i)],
                    c.covariance[(j, j)],
                ],
            )
        })
        .collect()
}

pub fn polyline(painter: &Painter, t: &Transform, s: &Stroke, pen: Pen) {
    let points: Vec<Pos2> = s.points().map(|p| t.to_screen([p[0], p[1]])).collect();
    if points.len() == 1 {
        painter.circle_filled(points[0], pen.width * 1.5, pen.color);
    } else {
        painter.add(Shape::line(simplified(&points, LINE_TOLERANCE), pen));
    }
}

/// How far (pixels) a drawn line may stray from the points it stands for.
const LINE_TOLERANCE: f32 = 0.25;

/// The points of a screen polyline without those the line passes within
/// `tolerance` of anyway: each kept segment stays that close to every point
/// it replaces. A raw demonstration has several samples per pixel, and each
/// segment is four to six triangles, which a software GPU pays about a
/// microsecond each for. Greedy, with runs of at most 64 points (linear
/// time).
pub fn simplified(points: &[Pos2], tolerance: f32) -> Vec<Pos2> {
    const LONGEST_RUN: usize = 64;
    let Some((&last, _)) = points.split_last() else {
        return Vec::new();
    };
    let mut kept = vec![points[0]];
    let mut anchor = 0;
    let mut end = 1;
    while end + 1 < points.len() {
        let next = end + 1;
        let covered = next - anchor <= LONGEST_RUN
            && points[anchor + 1..next].iter().all(|&p| {
                distance_sq_to_segment(p, points[anchor], points[next]) <= tolerance * tolerance
            });
        if !covered {
            kept.push(points[end]);
            anchor = end;
        }
        end = next;
    }
    if points.len() > 1 {
        kept.push(last);
    }
    kept
}

/// Squared distance from `p` to the segment `a`–`b` (no square root: in
/// wasm `hypot` is a libm call, and this runs for every sample drawn).
fn distance_sq_to_segment(p: Pos2, a: Pos2, b: Pos2) -> f32 {
    let ab = b - a;
    let length_sq = ab.length_sq();
    let along = if length_sq > 0.0 {
        ((p - a).dot(ab) / length_sq).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p.distance_sq(a + along * ab)
}

/// Draws the GMM's 1σ and 2σ ellipses in the drawing plane, and a dot at
/// each mean.
pub fn paint_ellipses(painter: &Painter, t: &Transform, gmm: &Gmm) {
    let mut ellipses = Vec::new();
    for (mean, cov) in plane_marginals(gmm, [1, 2]) {
        for (n_sigma, alpha) in [(2.0, 25), (1.0, 45)] {
            ellipses.push(OutlinedEllipse {
                ellipse: gaussian_ellipse(t, mean, cov, n_sigma),
                fill: Color32::from_rgba_unmultiplied(ELLIPSE.r(), ELLIPSE.g(), ELLIPSE.b(), alpha),
                outline: Pen::new(1.0, ELLIPSE),
            });
        }
        let center = t.to_screen(mean);
        ellipses.push(OutlinedEllipse {
            ellipse: Ellipse {
                center,
                axes: [Vec2::new(MEAN_DOT, 0.0), Vec2::new(0.0, MEAN_DOT)],
            },
            fill: ELLIPSE,
            outline: Pen::NONE,
        });
    }
    if crate::ellipse_layer::paint(painter, &ellipses) {
        return;
    }
    for e in &ellipses {
        if e.outline.width > 0.0 {
            let sides = rim_sides(f64::from(e.ellipse.major()), 48);
            painter.add(Shape::convex_polygon(
                e.ellipse.polygon(sides).collect(),
                e.fill,
                e.outline,
            ));
        } else {
            painter.circle_filled(e.ellipse.center, e.ellipse.major(), e.fill);
        }
    }
}

/// The radius (points) of the dot at a component's mean.
const MEAN_DOT: f32 = 2.5;

/// Draws a mean path and its covariance tube: the 1σ and 2σ ellipse of the
/// covariance at every sample, faint, so they add up to a tube (as pbdlib
/// draws it). Unlike an offset envelope it cannot fold over itself where the
/// path turns sharply. `covariance(i)` is row-major `q × q` (q ≥ 2).
pub fn paint_tube<'a>(
    painter: &Painter,
    t: &Transform,
    n: usize,
    mean: impl Fn(usize) -> [f64; 2],
    covariance: impl Fn(usize) -> &'a [f64],
    q: usize,
    color: Color32,
) {
    if n < 2 || q < 2 {
        return;
    }
    // Faint fills (alpha 7 and 12), stacked ellipses merged
    // ([`tube_runs`]). Where the platform has wgpu they are filled at half
    // resolution, a quad each (`tube_layer`): still 8–20 deep, their pixels
    // were half of a drawing frame there; elsewhere as triangle fans.
    let axes = |i: usize| {
        let c = covariance(i);
        let (major, minor, _) = principal_axes([c[0], c[1], c[q], c[q + 1]]);
        let zoom = f64::from(t.camera.zoom);
        (major.sqrt() * zoom, minor.sqrt() * zoom)
    };
    let runs = tube_runs(n, |i| t.to_screen(mean(i)), |i| axes(i).1 as f32);
    let mut fills = Vec::with_capacity(2 * runs.len());
    for (n_sigma, alpha) in [(2.0, 7u8), (1.0, 12)] {
        for &(i, count) in &runs {
            let c = covariance(i);
            let cov = [c[0], c[1], c[q], c[q + 1]];
            fills.push(EllipseFill {
                ellipse: gaussian_ellipse(t, mean(i), cov, n_sigma),
                alpha: combined_alpha(alpha, count),
            });
        }
    }
    if !crate::tube_layer::paint(painter, &fills, color) {
        painter.add(Shape::mesh(fills_mesh(&fills, color)));
    }
    let line: Vec<Pos2> = (0..n).map(|i| t.to_screen(mean(i))).collect();
    painter.add(Shape::line(
        simplified(&line, LINE_TOLERANCE),
        Pen::new(2.5, MEAN),
    ));
}

/// The `n_sigma` ellipse of a 2-D Gaussian in world coordinates
/// (covariance row-major) on the screen, on its principal axes.
fn gaussian_ellipse(t: &Transform, mean: [f64; 2], cov: [f64; 4], n_sigma: f64) -> Ellipse {
    let (l1, l2, theta) = principal_axes(cov);
    let (ct, st) = (theta.cos(), theta.sin());
    let (a, b) = (n_sigma * l1.sqrt(), n_sigma * l2.sqrt());
    let center = t.to_screen(mean);
    let axis = |dx: f64, dy: f64| t.to_screen([mean[0] + dx, mean[1] + dy]) - center;
    Ellipse {
        center,
        axes: [axis(a * ct, a * st), axis(-b * st, b * ct)],
    }
}

/// Fills as plain triangle fans of `color` (where the tube layer is not
/// available): faint fills' anti-aliased edges would not show, and egui's
/// feathering triples a fill's triangles. A software GPU (`SwiftShader`:
/// WebGL without a GPU) pays about a microsecond per triangle, so the rims
/// have as many sides as keep them within a quarter pixel of the ellipse.
fn fills_mesh(fills: &[EllipseFill], color: Color32) -> egui::Mesh {
    let mut mesh = egui::Mesh::default();
    for fill in fills {
        let premultiplied =
            Color32::from_rgba_unmultiplied(color.r(), color.g(), color.b(), fill.alpha);
        let sides = rim_sides(f64::from(fill.ellipse.major()), 32);
        let first = mesh.vertices.len() as u32;
        for p in fill.ellipse.polygon(sides) {
            mesh.colored_vertex(p, premultiplied);
        }
        for k in 1..sides as u32 - 1 {
            mesh.add_triangle(first, first + k, first + k + 1);
        }
    }
    mesh
}

/// Which samples of a tube get their ellipses drawn, and how many samples
/// each stands for: a run of consecutive samples whose centres (on screen)
/// stay within half the first one's smaller 1σ semi-axis (or a pixel, if
/// that is larger) is drawn once, at its middle sample, as opaque as the run's
/// ellipses together ([`combined_alpha`]). Where the pen slowed down, 200
/// faint ellipses stacked 10–30 deep; each blended pixel costs a software
/// GPU (`SwiftShader`: WebGL without a GPU) the same, and the tube looks the
/// same at a few ellipses deep.
fn tube_runs(
    n: usize,
    centre: impl Fn(usize) -> Pos2,
    minor_semi_axis: impl Fn(usize) -> f32,
) -> Vec<(usize, usize)> {
    let mut runs = Vec::new();
    let mut start = 0;
    while start < n {
        let reach = (0.5 * minor_semi_axis(start)).max(1.0);
        let origin = centre(start);
        let mut end = start + 1;
        while end < n && centre(end).distance(origin) < reach {
            end += 1;
        }
        runs.push((start + (end - start) / 2, end - start));
        start = end;
    }
    runs
}

/// Sides of a polygon within a quarter pixel of a circle of `radius`
/// pixels (its sagitta `r(1 − cos(π/n))`), from 8 to `max`.
fn rim_sides(radius: f64, max: usize) -> usize {
    let max = max.max(8);
    if radius <= f64::from(LINE_TOLERANCE) {
        return 8;
    }
    let half_angle = (1.0 - f64::from(LINE_TOLERANCE) / radius).acos();
    if half_angle <= std::f64::consts::PI / max as f64 {
        return max;
    }
    ((std::f64::consts::PI / half_angle).ceil() as usize).clamp(8, max)
}

/// The opacity of one fill standing for `count` stacked fills of `alpha`:
/// `1 − (1 − a)^count`, in 8 bits.
fn combined_alpha(alpha: u8, count: usize) -> u8 {
    let a = f64::from(alpha) / 255.0;
    let exponent = i32::try_from(count).unwrap_or(i32::MAX);
    (255.0 * (1.0 - (1.0 - a).powi(exponent))).round() as u8
}

/// Draws the GMR mean and its covariance tube.
pub fn paint_regression(painter: &Painter, t: &Transform, regression: &GmrTrajectory) {
    if regression.output_dim < 2 {
        return;
    }
    paint_tube(
        painter,
        t,
        regression.len(),
        |i| [regression.mean(i)[0], regression.mean(i)[1]],
        |i| regression.covariance(i),
        regression.output_dim,
        TUBE,
    );
}

/// Draws a model's reproduction: random samples (grey), the covariance tube
/// when the model has one, the mean.
pub fn paint_reproduction(painter: &Painter, t: &Transform, r: &Reproduction, color: Color32) {
    for s in &r.random {
        polyline(
            painter,
            t,
            s,
            Pen::new(1.0, Color32::from_rgb(120, 120, 140)),
        );
    }
    let mean = &r.trajectory;
    let q = mean.dim();
    match &r.covariances {
        Some(cov) if q >= 2 && cov.len() >= r.movement_samples * q * q => paint_tube(
            painter,
            t,
            r.movement_samples.min(mean.len()),
            |i| [mean.point(i)[0], mean.point(i)[1]],
            |i| &cov[i * q * q..(i + 1) * q * q],
            q,
            color,
        ),
        _ => polyline(painter, t, mean, Pen::new(3.0, color)),
    }
}

/// Draws a draggable handle: start green, goal red, via-points as rings.
pub fn paint_handle(painter: &Painter, at: Pos2, id: HandleId) {
    match id {
        HandleId::Start | HandleId::Goal => {
            let color = if id == HandleId::Start { START } else { GOAL };
            painter.circle(at, HANDLE_RADIUS, color, Pen::new(1.5, Color32::WHITE));
        }
        HandleId::Via(_) => {
            painter.circle_stroke(at, HANDLE_RADIUS, Pen::new(2.5, Color32::BLACK));
            painter.circle_filled(at, 2.5, Color32::BLACK);
        }
    }
}

/// Draws a model's reproduction and its handles (nothing before it is fitted).
pub fn paint_model(
    painter: &Painter,
    t: &Transform,
    content: &Content,
    derived: &Derived,
    panel: &dyn StudioModel,
) {
    let Some(fitted) = derived.model(panel.id()) else {
        return;
    };
    if let Ok(r) = &fitted.reproduction {
        paint_reproduction(painter, t, r, panel.color());
    }
    if let Ok(model) = &fitted.model {
        for h in panel.handles(&content.models, model.as_ref()) {
            paint_handle(painter, t.to_screen(h.position), h.id);
        }
    }
}

/// The model a canvas view shows and edits: the selected one in the Model
/// view, the keyframes in the Keyframes view.
pub fn canvas_model(content: &Content, view: View) -> Option<&'static dyn StudioModel> {
    match view {
        View::Model => Some(crate::models::selected(&content.models)),
        View::Keyframes => Some(crate::models::model(crate::models::ModelId::Keyframes)),
        _ => None,
    }
}

/// Each keyframe's 1σ and 2σ ellipses across the demos.
fn paint_keyframe_spread(
    painter: &Painter,
    t: &Transform,
    derived: &Derived,
    panel: &dyn StudioModel,
) {
    let Some(Ok(Some(k))) = derived
        .model(panel.id())
        .map(|f| f.concrete::<crate::models::StudioKeyframes>())
    else {
        return;
    };
    for (mean, cov) in k.keyframes.means.iter().zip(&k.keyframes.covariances) {
        if mean.len() != 2 || cov.len() != 4 {
            continue;
        }
        for sigma in [1.0, 2.0] {
            let ring: Vec<Pos2> = ellipse_points(
                [mean[0], mean[1]],
                [cov[0], cov[1], cov[2], cov[3]],
                sigma,
                48,
            )
            .into_iter()
            .map(|p| t.to_screen(p))
            .collect();
            painter.add(egui::Shape::closed_line(
                ring,
                egui::Stroke::new(
                    1.0,
                    panel
                        .color()
                        .gamma_multiply(if sigma == 1.0 { 0.9 } else { 0.5 }),
                ),
            ));
        }
    }
}

/// What [`paint_canvas`] draws.
pub struct Canvas<'a> {
    pub content: &'a Content,
    pub view_state: &'a ViewState,
    pub derived: &'a Derived,
    pub view: View,
    /// The stroke being drawn.
    pub live: Option<&'a Stroke>,
    /// Replaces the fitted mixture (the EM step-through's iterate).
    pub gmm_override: Option<&'a Gmm>,
}

/// Paints the drawing plane for a canvas view (Demos, GMM, GMR, Model):
/// background, demos, aligned demos, ellipses, tube, the selected model, and
/// the stroke being drawn — the one painting of a session, shared by the
/// window, the page and the headless renderer.
pub fn paint_canvas(painter: &Painter, transform: &Transform, canvas: &Canvas<'_>) {
    let Canvas {
        content,
        view_state,
        derived,
        view,
        live,
        gmm_override,
    } = *canvas;
    painter.rect_filled(transform.rect, 0.0, BACKGROUND);
    let layers = view_state.layers;
    let output = derived.fitter.output.as_ref();
    let show_raw = layers.raw || view == View::Demos;
    // (Counted once a frame: the samples of every demo.)
    let drawn: Vec<usize> = drawn_demos(&content.demos).collect();
    if show_raw {
        let faded = (view == View::Gmr && layers.regression)
            || matches!(view, View::Model | View::Keyframes);
        for &i in &drawn {
            let mut color = demo_color(i);
            if faded {
                color = color.gamma_multiply(0.45);
            }
            for s in content.demos[i].strokes() {
                polyline(painter, transform, s, Pen::new(2.0, color));
            }
        }
    }
    if view != View::Demos {
        if let Some(out) = output {
            if layers.aligned {
                let aligned = &out.alignment.aligned;
                for i in drawn_strokes(aligned) {
                    polyline(
                        painter,
                        transform,
                        &aligned[i],
                        Pen::new(1.0, demo_color(i).gamma_multiply(0.8)),
                    );
                }
            }
            if layers.ellipses && matches!(view, View::Gmm | View::Gmr) {
                paint_ellipses(painter, transform, gmm_override.unwrap_or(&out.gmm.model));
            }
            if layers.regression && view == View::Gmr {
                paint_regression(painter, transform, &out.regression);
            }
            if let Some(panel) = canvas_model(content, view) {
                paint_model(painter, transform, content, derived, panel);
                if view == View::Keyframes {
                    paint_keyframe_spread(painter, transform, derived, panel);
                }
            }
        }
    }
    if let Some(s) = live {
        polyline(painter, transform, s, Pen::new(2.5, Color32::BLACK));
    }
    let (n, shown) = (content.demos.len(), drawn.len());
    if (show_raw || layers.aligned) && shown < n {
        let every = drawn.get(1).copied().unwrap_or(1);
        painter.text(
            transform.rect.left_bottom() + Vec2::new(8.0, -8.0),
            egui::Align2::LEFT_BOTTOM,
            format!(
                "drawn: every {} demo and the last ({shown} of {n}); all {n} are fitted",
                ordinal(every),
            ),
            egui::FontId::proportional(12.0),
            Color32::DARK_GRAY,
        );
    }
}

/// The most demos a canvas draws one by one, and the most samples: each
/// costs its polyline's triangles and its simplification every frame (a
/// software rasteriser pays ~1 µs a triangle), so a session of 1 000 would
/// not pan at frame rate. Beyond either every m-th is drawn, and the last
/// (the one just drawn or opened last).
pub const MAX_DRAWN_DEMOS: usize = 100;
pub const MAX_DRAWN_SAMPLES: usize = 20_000;

/// The stride of the demos drawn of `n` holding `samples` in all.
fn drawn_every(n: usize, samples: usize) -> usize {
    n.div_ceil(MAX_DRAWN_DEMOS)
        .max(samples.div_ceil(MAX_DRAWN_SAMPLES))
        .max(1)
}

/// The demos of a session drawn (their indices, in order).
pub fn drawn_demos(demos: &[crate::shared::Shared<Demonstration>]) -> impl Iterator<Item = usize> {
    let samples = demos
        .iter()
        .map(|d| d.strokes().iter().map(Stroke::len).sum::<usize>())
        .sum();
    drawn_by(demos.len(), samples)
}

/// The strokes drawn of `strokes` (aligned demos).
pub fn drawn_strokes(strokes: &[Stroke]) -> impl Iterator<Item = usize> {
    drawn_by(strokes.len(), strokes.iter().map(Stroke::len).sum())
}

/// "2nd", "30th": which of the demos a subsample keeps.
pub fn ordinal(n: usize) -> String {
    let suffix = match (n % 10, n % 100) {
        (1, 11) | (2, 12) | (3, 13) => "th",
        (1, _) => "st",
        (2, _) => "nd",
        (3, _) => "rd",
        _ => "th",
    };
    format!("{n}{suffix}")
}

/// The drawn of `n` items holding `samples` in all.
pub fn drawn_by(n: usize, samples: usize) -> impl Iterator<Item = usize> {
    let every = drawn_every(n, samples);
    let last = n.checked_sub(1).filter(|l| l % every != 0);
    (0..n).step_by(every).chain(last)
}

/// The demos drawn of `n` (their indices, in order), by count alone.
pub fn drawn(n: usize) -> impl Iterator<Item = usize> {
    drawn_by(n, 0)
}

/// A speed colour map, `t ∈ [0, 1]`: blue (slow) → green → red (fast),
/// for streamlines.
pub fn speed_colour(t: f32) -> Color32 {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (r, g, b) = if t < 0.5 {
        let s = t * 2.0;
        (0.0, s, 1.0 - s)
    } else {
        let s = (t - 0.5) * 2.0;
        (s, 1.0 - s, 0.0)
    };
    let channel = |v: f32| (40.0 + 200.0 * v) as u8;
    Color32::from_rgb(channel(r), channel(g), channel(b))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One fill of `combined_alpha(a, k)` over a background gives the
    /// colour of `k` stacked fills of `a` (egui blends premultiplied:
    /// `dst · (1 − a) + src · a`), within the one 8-bit step of rounding it.
    #[test]
    fn a_merged_fill_is_as_opaque_as_the_fills_it_stands_for() {
        for alpha in [7u8, 12, 25, 45] {
            for count in 1..=40 {
                let a = f64::from(alpha) / 255.0;
                let (mut stacked, background, ink) = (255.0_f64, 255.0, 60.0);
                for _ in 0..count {
                    stacked = stacked * (1.0 - a) + ink * a;
                }
                let m = f64::from(combined_alpha(alpha, count)) / 255.0;
                let merged = background * (1.0 - m) + ink * m;
                // Rounding m to 1/255 moves the colour by at most
                // (background − ink) / 510.
                let bound = (background - ink) / 510.0 + 1e-9;
                assert!(
                    (merged - stacked).abs() <= bound,
                    "alpha {alpha} × {count}: {merged} vs {stacked}"
                );
            }
        }
        assert_eq!(combined_alpha(7, 1), 7);
    }

    /// The fewest sides whose sagitta `r(1 − cos(π/n))` is within a quarter
    /// pixel, capped at 32 and at least 8.
    #[test]
    fn rims_have_the_fewest_sides_within_a_quarter_pixel() {
        let sagitta = |r: f64, n: usize| r * (1.0 - (std::f64::consts::PI / n as f64).cos());
        for r in [0.1, 0.3, 1.0, 2.5, 5.0, 10.0, 20.0, 40.0, 60.0, 200.0] {
            let n = rim_sides(r, 32);
            assert!((8..=32).contains(&n), "r {r}: {n}");
            if n < 32 {
                assert!(sagitta(r, n) <= 0.25 + 1e-12, "r {r}: {n} sides");
            }
            if n > 8 {
                assert!(sagitta(r, n - 1) > 0.25, "r {r}: {} sides would do", n - 1);
            }
        }
        assert_eq!(rim_sides(1e9, 32), 32);
        assert_eq!(rim_sides(1e9, 48), 48);
    }

    /// Every dropped point lies within the tolerance of the simplified line;
    /// the ends stay; a dense straight line keeps only what its run cap
    /// forces.
    #[test]
    fn simplified_lines_pass_within_the_tolerance_of_every_point() {
        let wavy: Vec<Pos2> = (0..2000)
            .map(|i| {
                let s = i as f32 / 1999.0;
                Pos2::new(600.0 * s, 100.0 * (9.0 * s).sin() + 0.1 * (i % 3) as f32)
            })
            .collect();
        let kept = simplified(&wavy, LINE_TOLERANCE);
        assert_eq!(kept.first(), wavy.first());
        assert_eq!(kept.last(), wavy.last());
        assert!(
            kept.len() < wavy.len() / 4,
            "{} of {}",
            kept.len(),
            wavy.len()
        );
        for p in &wavy {
            let nearest = kept
                .windows(2)
                .map(|w| distance_sq_to_segment(*p, w[0], w[1]).sqrt())
                .fold(f32::INFINITY, f32::min);
            assert!(
                nearest <= LINE_TOLERANCE + 1e-4,
                "{p:?} is {nearest} px off"
            );
        }
        let straight: Vec<Pos2> = (0..640).map(|i| Pos2::new(i as f32, 2.0)).collect();
        // Anchors every 64 points, then the last.
        assert_eq!(
            simplified(&straight, LINE_TOLERANCE).len(),
            639_usize.div_ceil(64) + 1
        );
        assert_eq!(simplified(&straight[..1], LINE_TOLERANCE), straight[..1]);
        assert!(simplified(&[], LINE_TOLERANCE).is_empty());
    }

    /// Runs partition the samples in order; each run's samples lie within
    /// its reach of its first and it is drawn at one of its own samples.
    #[test]
    fn tube_runs_partition_the_samples_within_their_reach() {
        // A pen that slows down to a crawl and speeds up again.
        let n = 300;
        let x = |i: usize| {
            let s = i as f32 / (n - 1) as f32;
            400.0 * (s - 0.5).powi(3) + 50.0 * s
        };
        let centre = |i: usize| Pos2::new(x(i), 0.0);
        let minor = |i: usize| 2.0 + 10.0 * (i as f32 / n as f32);
        let runs = tube_runs(n, centre, minor);
        let mut first = 0;
        for &(drawn, count) in &runs {
            assert!(count >= 1 && (first..first + count).contains(&drawn));
            let reach = (0.5 * minor(first)).max(1.0);
            for i in first..first + count {
                assert!(centre(i).distance(centre(first)) < reach || i == first);
            }
            first += count;
        }
        assert_eq!(first, n);
        // Where the pen crawls, runs merge several samples.
        assert!(runs.len() < n / 2, "{} runs", runs.len());
    }
}
