//! The plot views: x(t), y(t) with GMM ellipses (Li et al. 2018, Fig. 4), the
//! DTW accumulated-cost matrix with path and band, and EM's log-likelihood.

use egui::{
    Color32, ColorImage, Pos2, Rect, Shape, Stroke as Pen, TextureHandle, TextureOptions, Vec2,
};
use egui_plot::{FilledArea, Line, Plot, PlotPoints, Polygon, VLine};
use lfd_core::dtw::{dtw_strokes, DtwParams, DtwResult};
use lfd_core::trajectory::Stroke;

use crate::fit::Fitter;
use crate::paint::{
    demo_color, ellipse_points, plane_marginals, Transform, BACKGROUND, ELLIPSE, MEAN,
};
use crate::session::Session;

/// x(t) and y(t) of the aligned demos, the GMM's (t, x) and (t, y) ellipses
/// and the GMR mean ± 2σ.
pub fn time_plots(ui: &mut egui::Ui, fitter: &Fitter) {
    let Some(out) = fitter.output.as_ref() else {
        ui.label("Draw at least one demonstration to see the time plots.");
        return;
    };
    let height = (ui.available_height() / 2.0 - 8.0).max(80.0);
    for (axis, name) in [(1usize, "x"), (2, "y")] {
        ui.label(format!(
            "{name}(t): aligned demos, GMM ellipses in (t, {name}), GMR mean ± 2σ"
        ));
        Plot::new(format!("time_{name}"))
            .height(height)
            .allow_scroll(false)
            .x_axis_label("t [s]")
            .y_axis_label(name)
            .show(ui, |plot| {
                let times = &out.query_times;
                let (mut lo, mut hi, mut mid) = (Vec::new(), Vec::new(), Vec::new());
                for (i, t) in times.iter().enumerate() {
                    let m = out.regression.mean(i)[axis - 1];
                    let q = out.regression.output_dim;
                    let var = out.regression.covariance(i)[(axis - 1) * q + axis - 1];
                    let sd = var.max(0.0).sqrt();
                    lo.push(m - 2.0 * sd);
                    hi.push(m + 2.0 * sd);
                    mid.push([*t, m]);
                }
                plot.add(
                    FilledArea::new("GMR ± 2σ", times, &lo, &hi)
                        .fill_color(Color32::from_rgba_unmultiplied(70, 110, 220, 60)),
                );
                for (d, s) in out.alignment.aligned.iter().enumerate() {
                    let pts: Vec<[f64; 2]> = s
                        .times()
                        .iter()
                        .zip(s.points())
                        .map(|(t, p)| [*t, p[axis - 1]])
                        .collect();
                    plot.line(
                        Line::new(format!("demo {d}"), PlotPoints::from(pts))
                            .color(demo_color(d))
                            .width(1.0),
                    );
                }
                for (k, (mean, cov)) in plane_marginals(&out.gmm.model, [0, axis])
                    .into_iter()
                    .enumerate()
                {
                    let pts = ellipse_points(mean, cov, 1.0, 48);
                    plot.polygon(
                        Polygon::new(format!("component {k}"), PlotPoints::from(pts))
                            .fill_color(Color32::from_rgba_unmultiplied(230, 120, 20, 50))
                            .stroke(Pen::new(1.0, ELLIPSE)),
                    );
                }
                plot.line(
                    Line::new("GMR mean", PlotPoints::from(mid))
                        .color(MEAN)
                        .width(2.0),
                );
            });
    }
}

/// The DTW of two demos, computed on demand and cached until the input changes.
pub struct DtwCache {
    key: (usize, usize, usize, usize, u64),
    pub a: Stroke,
    pub b: Stroke,
    pub result: DtwResult,
    texture: Option<(usize, TextureHandle)>,
}

/// The cache for `pair` (indices into the session's demos), recomputed when
/// the demos, the pair, the band or the resample count changed.
pub fn dtw_for<'a>(
    cache: &'a mut Option<DtwCache>,
    session: &Session,
    generation: u64,
    pair: (usize, usize),
) -> Option<&'a mut DtwCache> {
    let demos = session.demo_strokes();
    let (i, j) = pair;
    let (a, b) = (demos.get(i)?, demos.get(j)?);
    let key = (
        i,
        j,
        session.params.band,
        session.params.resample,
        generation,
    );
    if cache.as_ref().is_none_or(|c| c.key != key) {
        let n = session.params.resample;
        let a = a.resample_time(n).ok()?;
        let b = b.resample_time(n).ok()?;
        let params = DtwParams::new().band(session.params.band).keep_matrix(true);
        let result = dtw_strokes(&a, &b, &params).ok()?;
        *cache = Some(DtwCache {
            key,
            a,
            b,
            result,
            texture: None,
        });
    }
    cache.as_mut()
}

/// A perceptually ordered dark-blue → yellow colour map.
fn heat(v: f64) -> Color32 {
    let stops = [
        (68, 1, 84),
        (59, 82, 139),
        (33, 145, 140),
        (94, 201, 98),
        (253, 231, 37),
    ];
    let x = v.clamp(0.0, 1.0) * (stops.len() - 1) as f64;
    let i = (x.floor() as usize).min(stops.len() - 2);
    let f = x - i as f64;
    let lerp = |a: u8, b: u8| (f64::from(a) + (f64::from(b) - f64::from(a)) * f) as u8;
    let (a, b) = (stops[i], stops[i + 1]);
    Color32::from_rgb(lerp(a.0, b.0), lerp(a.1, b.1), lerp(a.2, b.2))
}

/// Heatmap of the accumulated cost (log scale), rows revealed up to
/// `revealed` (the teaching animation), path and band on top; the aligned
/// pair overlaid beside it.
pub fn dtw_view(ui: &mut egui::Ui, cache: &mut DtwCache, revealed: usize) {
    let Some(matrix) = cache.result.matrix.as_ref() else {
        return;
    };
    let (rows, cols) = (matrix.rows, matrix.cols);
    let revealed = revealed.min(rows);
    if cache.texture.as_ref().is_none_or(|(r, _)| *r != revealed) {
        let finite = matrix.values.iter().copied().filter(|v| v.is_finite());
        let max = finite.fold(0.0f64, f64::max).max(1e-12);
        let mut image = ColorImage::new([cols, rows], vec![Color32::from_gray(225); rows * cols]);
        for i in 0..revealed {
            for j in 0..cols {
                let v = matrix.get(i, j);
                if v.is_finite() {
                    image.pixels[i * cols + j] = heat((1.0 + v).ln() / (1.0 + max).ln());
                }
            }
        }
        let texture = ui
            .ctx()
            .load_texture("dtw-matrix", image, TextureOptions::NEAREST);
        cache.texture = Some((revealed, texture));
    }
    ui.label(format!(
        "DTW distance {:.1}, band radius {}{}",
        cache.result.distance,
        cache
            .result
            .band
            .map_or("none".to_owned(), |b| b.to_string()),
        cache
            .result
            .warning
            .map(|w| format!(" — {w}"))
            .unwrap_or_default()
    ));
    let avail = ui.available_size();
    // Two squares side by side.
    let side = (avail.x / 2.0 - 8.0).min(avail.y - 10.0).max(60.0);
    ui.horizontal(|ui| {
        let (response, painter) = ui.allocate_painter(Vec2::splat(side), egui::Sense::hover());
        let rect = response.rect;
        if let Some((_, texture)) = &cache.texture {
            painter.image(
                texture.id(),
                rect,
                Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)),
                Color32::WHITE,
            );
        }
        let cell = |i: usize, j: usize| {
            Pos2::new(
                rect.left() + (j as f32 + 0.5) / cols as f32 * rect.width(),
                rect.top() + (i as f32 + 0.5) / rows as f32 * rect.height(),
            )
        };
        let path: Vec<Pos2> = cache
            .result
            .path
            .iter()
            .filter(|(i, _)| *i < revealed)
            .map(|&(i, j)| cell(i, j))
            .collect();
        painter.add(Shape::line(path, Pen::new(2.0, Color32::WHITE)));
        if let Some(r) = cache.result.band {
            for sign in [-1.0f32, 1.0] {
                let r = r as f32 * sign;
                let a = cell(0, 0) + Vec2::new(r * rect.width() / cols as f32, 0.0);
                let b = cell(rows - 1, rows - 1) + Vec2::new(r * rect.width() / cols as f32, 0.0);
                painter.line_segment([a, b], Pen::new(1.0, Color32::from_rgb(255, 80, 80)));
            }
        }
        painter.rect_stroke(
            rect,
            0.0,
            Pen::new(1.0, Color32::GRAY),
            egui::StrokeKind::Inside,
        );

        // The pair overlaid, matched samples joined.
        let (response, painter) = ui.allocate_painter(Vec2::splat(side), egui::Sense::hover());
        let session_like = Session {
            demos: vec![
                lfd_core::trajectory::Demonstration::single(cache.a.clone()),
                lfd_core::trajectory::Demonstration::single(cache.b.clone()),
            ],
            ..Session::default()
        };
        let t = Transform {
            rect: response.rect,
            camera: crate::paint::camera_to_fit(&session_like, response.rect.size()),
        };
        painter.rect_filled(response.rect, 0.0, BACKGROUND);
        for (step, &(i, j)) in cache.result.path.iter().enumerate() {
            if step % 4 == 0 {
                let (p, q) = (cache.a.point(i), cache.b.point(j));
                painter.line_segment(
                    [t.to_screen([p[0], p[1]]), t.to_screen([q[0], q[1]])],
                    Pen::new(0.5, Color32::from_gray(150)),
                );
            }
        }
        for (k, s) in [&cache.a, &cache.b].into_iter().enumerate() {
            let pts: Vec<Pos2> = s.points().map(|p| t.to_screen([p[0], p[1]])).collect();
            painter.add(Shape::line(pts, Pen::new(2.0, demo_color(k))));
        }
    });
}

/// Mean log-likelihood per EM iteration with the shown iteration marked.
pub fn em_plot(ui: &mut egui::Ui, history: &[f64], current: usize) {
    Plot::new("em_log_likelihood")
        .height(120.0)
        .allow_scroll(false)
        .x_axis_label("EM iteration")
        .y_axis_label("mean log-likelihood")
        .show(ui, |plot| {
            let pts: Vec<[f64; 2]> = history
                .iter()
                .enumerate()
                .map(|(i, v)| [(i + 1) as f64, *v])
                .collect();
            plot.line(Line::new("log-likelihood", PlotPoints::from(pts)).color(MEAN));
            plot.vline(VLine::new("shown", current as f64).color(ELLIPSE));
        });
}

/// DMP internals for the reference demo: the forcing term it needs vs the
/// learned one (per degree of freedom), the basis activations and the
/// canonical phase, all over normalised time.
pub fn dmp_plots(ui: &mut egui::Ui, fitter: &Fitter) {
    let (Some(out), Some(models)) = (fitter.output.as_ref(), fitter.models.as_ref()) else {
        ui.label("Draw a demonstration to see the DMP's forcing term.");
        return;
    };
    let dmp = match &models.dmp {
        Ok(d) => d,
        Err(e) => {
            ui.colored_label(Color32::from_rgb(200, 30, 30), format!("DMP: {e}"));
            return;
        }
    };
    let reference = &out.alignment.aligned[out.alignment.reference];
    let Ok((phase, targets)) = dmp.params.forcing_target(reference) else {
        return;
    };
    let alpha = dmp.params.alpha_s;
    let u_of = |s: f64| -s.max(1e-300).ln() / alpha;
    let height = (ui.available_height() / 3.0 - 12.0).max(70.0);
    ui.label(
        "Forcing term: target from the reference demo (thin) and learned (thick), per coordinate",
    );
    Plot::new("dmp_forcing")
        .height(height)
        .allow_scroll(false)
        .x_axis_label("t / τ")
        .show(ui, |plot| {
            for (k, target) in targets.iter().enumerate() {
                let color = demo_color(k);
                let pts: Vec<[f64; 2]> = phase
                    .iter()
                    .zip(target)
                    .map(|(s, f)| [u_of(*s), *f])
                    .collect();
                plot.line(
                    Line::new(
                        format!("target {}", ["x", "y"][k.min(1)]),
                        PlotPoints::from(pts),
                    )
                    .color(color)
                    .width(1.0),
                );
                let learned: Vec<[f64; 2]> = phase
                    .iter()
                    .map(|s| [u_of(*s), dmp.forcing(k, *s)])
                    .collect();
                plot.line(
                    Line::new(
                        format!("learned {}", ["x", "y"][k.min(1)]),
                        PlotPoints::from(learned),
                    )
                    .color(color)
                    .width(2.5),
                );
            }
        });
    ui.label(format!(
        "Basis activations psi_i ({} basis functions, centres evenly spaced in time)",
        dmp.params.n_basis
    ));
    Plot::new("dmp_basis")
        .height(height)
        .allow_scroll(false)
        .x_axis_label("t / τ")
        .show(ui, |plot| {
            let us: Vec<f64> = (0..200).map(|i| f64::from(i) / 199.0).collect();
            for i in 0..dmp.params.n_basis {
                let pts: Vec<[f64; 2]> = us
                    .iter()
                    .map(|u| [*u, dmp.activations((-alpha * u).exp())[i]])
                    .collect();
                plot.line(
                    Line::new(format!("psi {i}"), PlotPoints::from(pts))
                        .color(demo_color(i))
                        .width(1.0),
                );
            }
        });
    ui.label(format!(
        "Canonical phase s(t) = exp(-α t / τ), α = {alpha:.2}"
    ));
    Plot::new("dmp_phase")
        .height(height)
        .allow_scroll(false)
        .x_axis_label("t / τ")
        .show(ui, |plot| {
            let pts: Vec<[f64; 2]> = (0..100)
                .map(|i| {
                    let u = f64::from(i) / 99.0;
                    [u, (-alpha * u).exp()]
                })
                .collect();
            plot.line(Line::new("s", PlotPoints::from(pts)).color(MEAN).width(2.0));
        });
}

/// Every model on the same demos, side by side, with the metrics table.
pub fn compare_view(ui: &mut egui::Ui, session: &Session, fitter: &Fitter) {
    let Some(models) = fitter.models.as_ref() else {
        ui.label("Draw demonstrations to compare the models.");
        return;
    };
    let avail = ui.available_size();
    let cell = Vec2::new(
        (avail.x / 2.0 - 6.0).max(60.0),
        ((avail.y - 130.0) / 2.0).max(60.0),
    );
    let kinds = crate::session::ModelKind::ALL;
    for row in kinds.chunks(2) {
        ui.horizontal(|ui| {
            for &kind in row {
                let (response, painter) = ui.allocate_painter(cell, egui::Sense::hover());
                let t = Transform {
                    rect: response.rect,
                    camera: crate::paint::camera_to_fit(session, response.rect.size()),
                };
                painter.rect_filled(response.rect, 0.0, BACKGROUND);
                for (i, demo) in session.demos.iter().enumerate() {
                    for s in demo.strokes() {
                        crate::paint::polyline(
                            &painter,
                            &t,
                            s,
                            Pen::new(1.0, demo_color(i).gamma_multiply(0.4)),
                        );
                    }
                }
                crate::paint::paint_model(&painter, &t, session, fitter, kind);
                painter.text(
                    response.rect.left_top() + Vec2::new(6.0, 4.0),
                    egui::Align2::LEFT_TOP,
                    kind.label(),
                    egui::FontId::proportional(14.0),
                    Color32::from_gray(40),
                );
            }
        });
    }
    ui.add_space(4.0);
    ui.label("Against the mean of the DTW-aligned demos:");
    egui::Grid::new("metrics").striped(true).show(ui, |ui| {
        for h in ["model", "RMSE", "DTW", "final error", "mean sq. jerk"] {
            ui.strong(h);
        }
        ui.end_row();
        for (kind, m) in &models.metrics {
            ui.label(kind.label());
            match m {
                Ok(m) => {
                    for v in [m.rmse, m.dtw, m.final_error, m.jerk] {
                        ui.label(format!("{v:.3e}"));
                    }
                }
                Err(e) => {
                    ui.label(e);
                }
            }
            ui.end_row();
        }
    });
}
