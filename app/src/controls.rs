//! The side panel: fit parameters, the model selector with the selected
//! model's own settings (from its panel in the registry), the shown view's
//! section, layers, drawing mode, the demos, the EM step-through. Every
//! change of the content goes through the document (one undo step per
//! gesture).

use egui::{Color32, Sense};
use lfd_core::dtw::Reference;
use lfd_core::gmm::GmmInit;
use lfd_core::trajectory::Stroke;

use crate::models::MODELS;
use crate::modes::trajectories::em_plot;
use crate::studio::{Notice, Studio};

impl Studio {
    /// The shown mode's sections (a policy learner has no use for the
    /// GMM's K), its view's own among them.
    pub(crate) fn controls(&mut self, ui: &mut egui::Ui) {
        let sections = self.modes.entry(self.mode()).sections;
        if sections.fit {
            self.fit_controls(ui);
            ui.separator();
        }
        if sections.model {
            self.model_controls(ui);
            ui.separator();
        }
        let view = self.ui.view.view;
        self.with_view(view, |v, studio| v.controls(ui, studio));
        if sections.layers {
            self.layer_controls(ui);
            ui.separator();
        }
        if sections.demos {
            self.demo_list(ui);
            ui.separator();
        }
        if sections.em {
            self.teach_controls(ui);
        }
    }

    fn fit_controls(&mut self, ui: &mut egui::Ui) {
        let mut p = self.doc.content().params.clone();
        ui.heading("Fit");
        ui.add_enabled(
            !p.choose_k_by_bic,
            egui::Slider::new(&mut p.k, 1..=15).text("K components"),
        );
        ui.checkbox(&mut p.choose_k_by_bic, "choose K by BIC");
        if p.choose_k_by_bic {
            ui.add(egui::Slider::new(&mut p.max_k, 2..=15).text("max K"));
        }
        ui.add(egui::Slider::new(&mut p.band, 0..=100).text("DTW band radius"));
        ui.add(egui::Slider::new(&mut p.resample, 10..=400).text("resample to N"));
        ui.add(
            egui::Slider::new(&mut p.regularization, 1e-6..=100.0)
                .logarithmic(true)
                .text("regularisation"),
        );
        egui::ComboBox::from_label("EM start")
            .selected_text(match p.em_start {
                GmmInit::KMeans => "k-means++",
                GmmInit::TimeSlices => "time slices",
            })
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut p.em_start, GmmInit::KMeans, "k-means++");
                ui.selectable_value(&mut p.em_start, GmmInit::TimeSlices, "time slices");
            });
        egui::ComboBox::from_label("reference demo")
            .selected_text(match p.reference {
                Reference::First => "first".to_owned(),
                Reference::Medoid => "medoid".to_owned(),
                Reference::Index(i) => format!("demo {i}"),
            })
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut p.reference, Reference::First, "first");
                ui.selectable_value(&mut p.reference, Reference::Medoid, "medoid");
            });
        if p != self.doc.content().params {
            self.doc.edit_gesture("fit parameters", |c| c.params = p);
            self.update_derived();
        }
        if let Some(bic) = &self.derived.fitter.bic {
            ui.label(format!("BIC chose K = {}", bic.best_k));
            if bic.at_upper_bound {
                ui.colored_label(
                    Color32::from_rgb(170, 90, 0),
                    "BIC was still falling at max K: the cap chose K, not the criterion. \
                     Raise max K or set K by hand.",
                );
            }
        }
    }

    fn model_controls(&mut self, ui: &mut egui::Ui) {
        ui.heading("Model");
        let mut settings = self.doc.content().models.clone();
        let selected = crate::models::selected(&settings);
        let mut chosen = selected.id();
        ui.horizontal_wrapped(|ui| {
            for (i, m) in MODELS.iter().enumerate() {
                if ui
                    .selectable_label(chosen == m.id(), m.label())
                    .on_hover_text(format!("key {}", i + 1))
                    .clicked()
                {
                    chosen = m.id();
                }
            }
        });
        if chosen != selected.id() {
            self.select_model(chosen);
            return;
        }
        ui.add(
            egui::Slider::new(&mut settings.duration_scale, 0.25..=4.0)
                .logarithmic(true)
                .text("duration ×"),
        );
        selected.settings_ui(ui, &mut settings);
        ui.label(selected.hint());
        if settings != self.doc.content().models {
            self.doc
                .edit_gesture("model settings", |c| c.models = settings);
            self.update_derived();
        }
        let warnings = self
            .derived
            .model(selected.id())
            .and_then(|f| f.model.as_ref().ok())
            .map(|m| m.warnings())
            .unwrap_or_default();
        for w in warnings {
            ui.add(
                egui::Label::new(
                    egui::RichText::new(w.to_string()).color(Color32::from_rgb(170, 90, 0)),
                )
                .wrap(),
            );
        }
    }

    fn layer_controls(&mut self, ui: &mut egui::Ui) {
        ui.heading("Layers");
        let layers = &mut self.ui.view.layers;
        ui.checkbox(&mut layers.raw, "raw demos");
        ui.checkbox(&mut layers.aligned, "DTW-aligned demos");
        ui.checkbox(&mut layers.ellipses, "GMM ellipses (1σ, 2σ)");
        ui.checkbox(&mut layers.regression, "GMR mean and tube");

        ui.separator();
        ui.heading("Drawing");
        let mut per_stroke = self.ui.view.stroke_is_demo;
        ui.radio_value(&mut per_stroke, true, "each stroke is a new demo");
        ui.radio_value(&mut per_stroke, false, "multi-stroke demos");
        if per_stroke != self.ui.view.stroke_is_demo {
            self.ui.view.stroke_is_demo = per_stroke;
            self.ui.demo_open = false;
        }
        if !per_stroke && ui.button("Next demo (N)").clicked() {
            self.next_demo();
        }
        ui.label("Left-drag draws · right/middle-drag pans · scroll zooms");
    }

    fn demo_list(&mut self, ui: &mut egui::Ui) {
        let demos = &self.doc.content().demos;
        ui.heading(format!("Demos ({})", demos.len()));
        /// Up to this many demos are listed in full; more scroll in a box.
        const LISTED_DEMOS: usize = 20;
        let mut delete = None;
        let mut rows = |ui: &mut egui::Ui, shown: std::ops::Range<usize>| {
            for (i, demo) in demos.iter().enumerate().skip(shown.start).take(shown.len()) {
                ui.horizontal(|ui| {
                    let (swatch, _) =
                        ui.allocate_exact_size(egui::Vec2::splat(10.0), Sense::hover());
                    ui.painter()
                        .rect_filled(swatch, 2.0, crate::theme::demo_color(i));
                    let samples: usize = demo.strokes().iter().map(Stroke::len).sum();
                    ui.label(format!(
                        "demo {i}: {} stroke(s), {samples} samples",
                        demo.strokes().len()
                    ));
                    if ui
                        .small_button("x")
                        .on_hover_text("delete this demo")
                        .clicked()
                    {
                        delete = Some(i);
                    }
                });
            }
        };
        if demos.len() <= LISTED_DEMOS {
            rows(ui, 0..demos.len());
        } else {
            // Only the rows in sight are laid out (a session may hold 1 000).
            let row_height = ui.spacing().interact_size.y;
            egui::ScrollArea::vertical()
                .id_salt("demo list")
                .max_height(LISTED_DEMOS as f32 * row_height)
                .show_rows(ui, row_height, demos.len(), rows);
        }
        if let Some(i) = delete {
            self.delete_demo(i);
        }
        #[cfg(not(target_arch = "wasm32"))]
        self.lasa_loader(ui);
    }

    /// Natively, when the LASA files were fetched: load a shape's demos.
    #[cfg(not(target_arch = "wasm32"))]
    fn lasa_loader(&mut self, ui: &mut egui::Ui) {
        let dir = lfd_core::lasa::default_dir();
        if !dir.join("Angle.mat").exists() {
            return;
        }
        let mut chosen = None;
        egui::ComboBox::from_label("LASA shape as demos")
            .selected_text("load…")
            .show_ui(ui, |ui| {
                for name in lfd_core::lasa::SHAPE_NAMES {
                    if ui.selectable_label(false, name).clicked() {
                        chosen = Some(name);
                    }
                }
            });
        if let Some(name) = chosen {
            self.load_lasa(&dir, name);
        }
    }

    fn teach_controls(&mut self, ui: &mut egui::Ui) {
        ui.heading("Teach");
        if ui.button("Step through EM").clicked() {
            self.start_em_teach();
        }
        let mut done = false;
        if let Some(teach) = self.derived.teach_mut() {
            let last = teach.fit.snapshots.len().saturating_sub(1);
            ui.horizontal(|ui| {
                if ui.button("<").clicked() {
                    teach.shown = teach.shown.saturating_sub(1);
                }
                ui.add(egui::Slider::new(&mut teach.shown, 0..=last).text("iteration"));
                if ui.button(">").clicked() {
                    teach.shown = (teach.shown + 1).min(last);
                }
            });
            em_plot(ui, &teach.fit.history, teach.shown);
            done = ui.button("Done").clicked();
        }
        if done {
            self.derived.stop_em_teach();
        }
    }

    /// Replays EM on the current aligned demos, keeping every iterate.
    pub fn start_em_teach(&mut self) {
        if let Err(e) = self.derived.start_em_teach(self.doc.content()) {
            self.ui.notice = Some(Notice::error(format!("EM step-through failed: {e}")));
        }
    }
}
