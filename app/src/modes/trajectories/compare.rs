//! Every model of the registry on the same demos, side by side, with the
//! shared metrics against the mean of the aligned demos.

use egui::{Color32, Stroke as Pen, Vec2};

use crate::derived::{Derived, ModelNeed, Needs};
use crate::models::MODELS;
use crate::paint::{demo_color, Transform, BACKGROUND};
use crate::session::Content;
use crate::state::Studio;
use crate::views::{View, ViewPanel};

pub struct CompareView;

impl ViewPanel for CompareView {
    fn view(&self) -> View {
        View::Compare
    }

    fn label(&self) -> &'static str {
        "Compare"
    }

    fn empty_state(&self, studio: &Studio) -> Option<crate::views::EmptyState> {
        crate::views::no_demos(studio).then_some(crate::views::EmptyState::above(
            "Draw demonstrations (in the Demos or GMR view) to compare every model on them.",
        ))
    }

    fn needs(&self) -> Needs {
        Needs {
            models: ModelNeed::All,
            arm: false,
            characters: false,
        }
    }

    fn show(&mut self, ui: &mut egui::Ui, studio: &mut Studio) {
        compare_view(ui, studio.doc.content(), &studio.derived);
    }
}

/// Every model on the same demos, side by side, with the metrics table.
fn compare_view(ui: &mut egui::Ui, content: &Content, derived: &Derived) {
    if derived.fitter.output.is_none() {
        return;
    }
    let avail = ui.available_size();
    let cell = Vec2::new(
        (avail.x / 2.0 - 6.0).max(60.0),
        ((avail.y - 130.0) / 2.0).max(60.0),
    );
    for row in MODELS.chunks(2) {
        ui.horizontal(|ui| {
            for &panel in row {
                let (response, painter) = ui.allocate_painter(cell, egui::Sense::hover());
                let t = Transform {
                    rect: response.rect,
                    camera: crate::paint::camera_to_fit(
                        content.demos.iter().map(|d| &**d),
                        response.rect.size(),
                    ),
                };
                painter.rect_filled(response.rect, 0.0, BACKGROUND);
                for i in crate::paint::drawn_demos(&content.demos) {
                    for s in content.demos[i].strokes() {
                        crate::paint::polyline(
                            &painter,
                            &t,
                            s,
                            Pen::new(1.0, demo_color(i).gamma_multiply(0.4)),
                        );
                    }
                }
                crate::paint::paint_model(&painter, &t, content, derived, panel);
                painter.text(
                    response.rect.left_top() + Vec2::new(6.0, 4.0),
                    egui::Align2::LEFT_TOP,
                    panel.label(),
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
        for panel in MODELS {
            ui.label(panel.label());
            let Some(fitted) = derived.model(panel.id()) else {
                ui.end_row();
                continue;
            };
            match &fitted.metrics {
                Ok(m) => {
                    for v in [m.rmse, m.dtw, m.final_error, m.jerk] {
                        ui.label(format!("{v:.3e}"));
                    }
                }
                Err(e) => {
                    ui.label(e.to_string());
                }
            }
            ui.end_row();
        }
    });
}
