//! The Representations view: the lecture's comparison of trajectory
//! representations, every cell measured on the current demos by
//! `lfd_core::representation` (what each property means is there).

use egui::{Color32, RichText};
use lfd_core::movement::MovementModel;

use crate::derived::RepresentationCache;
pub use crate::derived::RepresentationRow;
use crate::derived::{ModelNeed, Needs};
use crate::models::MODELS;
use crate::state::Studio;
use crate::views::{View, ViewPanel};

/// The core's measures of `model`.
fn measure(
    model: &dyn MovementModel,
    extent: f64,
) -> lfd_core::Result<lfd_core::representation::Measures> {
    lfd_core::representation::measure(model, extent)
}

/// Measures every fitted model (cached on the fit and the settings).
pub fn rows(studio: &mut Studio) -> &[RepresentationRow] {
    let content = studio.doc.content();
    let key = format!(
        "{} {}",
        studio.derived.fitter.serial,
        serde_json::to_string(&content.models).unwrap_or_default()
    );
    if studio.derived.representations.key != key {
        let extent = content.extent().max(1e-9);
        let rows = MODELS
            .iter()
            .map(|panel| {
                let measured = match studio.derived.model(panel.id()).map(|f| &f.model) {
                    Some(Ok(m)) => measure(m.as_ref(), extent).map_err(|e| e.to_string()),
                    Some(Err(e)) => Err(e.to_string()),
                    None => Err("not fitted".to_owned()),
                };
                let (measures, error) = match measured {
                    Ok(m) => (m, None),
                    Err(e) => {
                        let none = lfd_core::representation::Measures {
                            pushed_starts: 8,
                            ..Default::default()
                        };
                        (none, Some(e))
                    }
                };
                RepresentationRow {
                    model: panel.id(),
                    label: panel.label(),
                    measures,
                    error,
                }
            })
            .collect();
        studio.derived.representations = RepresentationCache { key, rows };
    }
    &studio.derived.representations.rows
}

pub struct RepresentationsView;

impl ViewPanel for RepresentationsView {
    fn view(&self) -> View {
        View::Representations
    }

    fn label(&self) -> &'static str {
        "Representations"
    }

    fn key(&self) -> Option<egui::Key> {
        Some(egui::Key::R)
    }

    fn empty_state(&self, studio: &Studio) -> Option<crate::views::EmptyState> {
        crate::views::no_demos(studio).then_some(crate::views::EmptyState::above("Draw demonstrations (in the Demos or GMR view) to measure each model's representation."))
    }

    fn needs(&self) -> Needs {
        Needs {
            models: ModelNeed::All,
            arm: false,
            characters: false,
        }
    }

    fn show(&mut self, ui: &mut egui::Ui, studio: &mut Studio) {
        ui.heading("Trajectory representations, measured on these demos");
        ui.label(
            "Each cell is a measurement through the model's reproduction, and whether it shows the property. \
             Time dependence: restarted from the middle of its own path, the time it takes to the \
             goal over the time left (above 1.5: a clock drives it) and how far it strays from the rest. Stable attraction: of 8 starts pushed 30 % \
             away, how many begin there and end at the goal. Stochasticity: the mean σ it gives. \
             Spatial coordination: |ρ(x, y)| of its covariance, and y's response to moving only x.",
        );
        ui.add_space(8.0);
        let rows = rows(studio).to_vec();
        egui::ScrollArea::horizontal().show(ui, |ui| representation_grid(ui, &rows));
    }
}

fn representation_grid(ui: &mut egui::Ui, rows: &[RepresentationRow]) {
    {
        let tick = |yes: bool| {
            if yes {
                RichText::new("yes")
                    .color(Color32::from_rgb(20, 130, 40))
                    .strong()
            } else {
                RichText::new("no").color(Color32::from_rgb(170, 40, 40))
            }
        };
        egui::Grid::new("representations")
            .striped(true)
            .spacing([18.0, 8.0])
            .show(ui, |ui| {
                for h in [
                    "model",
                    "time dependence (time ×, path)",
                    "stable attraction",
                    "stochasticity",
                    "spatial coordination (ρ, y/x)",
                ] {
                    ui.label(RichText::new(h).strong());
                }
                ui.end_row();
                for r in rows {
                    ui.label(r.label);
                    if let Some(e) = &r.error {
                        ui.colored_label(Color32::DARK_RED, e);
                        ui.end_row();
                        continue;
                    }
                    ui.horizontal(|ui| {
                        ui.label(tick(r.time_dependent));
                        let ratio = r
                            .restart_time_ratio
                            .map_or("never arrives".to_owned(), |x| format!("{x:.2}×"));
                        ui.label(format!(
                            "{ratio} · {:.1} %",
                            r.restart_deviation.unwrap_or(f64::NAN)
                        ));
                    });
                    ui.horizontal(|ui| {
                        ui.label(tick(r.stable));
                        ui.label(format!("{}/{}", r.attracted, r.pushed_starts));
                    });
                    ui.horizontal(|ui| {
                        ui.label(tick(r.stochastic));
                        ui.label(r.sigma.map_or("none".to_owned(), |s| format!("σ {s:.1} %")));
                    });
                    ui.horizontal(|ui| {
                        ui.label(tick(r.coordinated));
                        let rho = r
                            .correlation
                            .map_or("ρ —".to_owned(), |c| format!("ρ {c:.2}"));
                        let k = r.coupling.map_or("—".to_owned(), |c| format!("{c:.2}"));
                        ui.label(format!("{rho} · {k}"));
                    });
                    ui.end_row();
                }
            });
    }
}
