//! The DTW view: the accumulated-cost matrix of two demos (log scale) with
//! the warping path and the band, the pair overlaid with matched samples,
//! and "Fill DTW matrix", which reveals the matrix row by row for teaching.

use egui::{Color32, ColorImage, Pos2, Rect, Shape, Stroke as Pen, TextureOptions, Vec2};

use crate::derived::DtwPair;
use crate::paint::{demo_color, Transform, BACKGROUND};
use crate::state::Studio;
use crate::views::{View, ViewPanel};

/// The view and its fill animation: rows of the matrix shown, playing.
pub struct DtwView {
    revealed: usize,
    playing: bool,
}

impl Default for DtwView {
    fn default() -> Self {
        Self {
            revealed: usize::MAX,
            playing: false,
        }
    }
}

impl ViewPanel for DtwView {
    fn view(&self) -> View {
        View::Dtw
    }

    fn label(&self) -> &'static str {
        "DTW"
    }

    fn empty_state(&self, studio: &Studio) -> Option<crate::views::EmptyState> {
        (studio.doc.content().demos.len() < 2).then_some(crate::views::EmptyState::above(
            "Draw two demonstrations (in the Demos or GMR view) to compare them with DTW.",
        ))
    }

    fn show(&mut self, ui: &mut egui::Ui, studio: &mut Studio) {
        let n = studio.doc.content().demos.len();
        if n < 2 {
            return;
        }
        let (mut a, mut b) = studio.ui.view.dtw_pair;
        ui.horizontal(|ui| {
            for (label, value) in [("demo A", &mut a), ("demo B", &mut b)] {
                egui::ComboBox::from_label(label)
                    .selected_text(format!("demo {value}"))
                    .show_ui(ui, |ui| {
                        for i in 0..n {
                            ui.selectable_value(value, i, format!("demo {i}"));
                        }
                    });
            }
        });
        studio.ui.view.dtw_pair = (a, b);
        let resample = studio.doc.content().params.resample;
        if self.playing {
            // Reveal the accumulated-cost matrix a few rows per frame.
            self.revealed = self.revealed.saturating_add(2);
            if self.revealed >= resample {
                self.playing = false;
            }
            ui.ctx().request_repaint();
        }
        let revealed = self.revealed;
        match studio.derived.dtw(&studio.doc, (a, b)) {
            Some(pair) => dtw_view(ui, pair, revealed),
            None => {
                ui.label("These demos cannot be compared (too few samples).");
            }
        }
    }

    fn controls(&mut self, ui: &mut egui::Ui, studio: &mut Studio) {
        let state = self;
        ui.horizontal(|ui| {
            let label = if state.playing {
                "Pause fill"
            } else {
                "Fill DTW matrix"
            };
            if ui.button(label).clicked() {
                if !state.playing && state.revealed >= studio.doc.content().params.resample {
                    state.revealed = 0;
                }
                state.playing = !state.playing;
            }
            if ui.button("Show all").clicked() {
                state.playing = false;
                state.revealed = usize::MAX;
            }
        });
    }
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
fn dtw_view(ui: &mut egui::Ui, cache: &mut DtwPair, revealed: usize) {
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
        let pair = [
            lfd_core::trajectory::Demonstration::single(cache.a.clone()),
            lfd_core::trajectory::Demonstration::single(cache.b.clone()),
        ];
        let t = Transform {
            rect: response.rect,
            camera: crate::paint::camera_to_fit(&pair, response.rect.size()),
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
