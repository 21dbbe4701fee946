//! The studio's UI, independent of the platform: the toolbar with the mode
//! switcher (from the mode registry), the mode's views beneath, the keys (views', models' 1…n, undo),
//! the side panel (`controls.rs`), the notices and the view shown. The
//! platform layer (`app.rs`, the headless renderer) owns a [`Studio`],
//! calls [`Studio::ui`] or [`Studio::view_ui`] and serves its requests.

use egui::{Color32, Key, Modifiers};

use crate::models::MODELS;
use crate::session::View;

pub use crate::platform::{FileRequest, Notice};
pub use crate::state::{Studio, UiState};

/// The studio draws on paper-like light backgrounds; its panels match.
fn use_light_theme(ctx: &egui::Context) {
    let visuals = crate::theme::visuals();
    if ctx.global_style().visuals != visuals {
        ctx.set_visuals(visuals);
    }
}

/// The keys that select models, in registry order.
const MODEL_KEYS: [Key; 9] = [
    Key::Num1,
    Key::Num2,
    Key::Num3,
    Key::Num4,
    Key::Num5,
    Key::Num6,
    Key::Num7,
    Key::Num8,
    Key::Num9,
];

/// Seconds of each frame a large session file's reading may take (half a
/// 60 Hz frame: the rest paints).
const READ_BUDGET: f64 = 0.008;

impl Studio {
    /// The whole studio: toolbar, side panel, the selected view.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        use_light_theme(ui.ctx());
        crate::characters::install_font(ui.ctx());
        // A large file's reading takes a share of each frame.
        self.read_some(READ_BUDGET);
        if self.ui.reading.is_some() {
            ui.ctx().request_repaint();
        }
        let revision = self.doc.revision();
        self.shortcuts(ui);
        self.shared_prompt(ui.ctx());
        // Panels over a clear of their own colour draw no fill.
        let bare = self.ui.host_clears_to_panel_fill;
        let panel_fill = |frame: egui::Frame| match bare {
            true => frame.fill(egui::Color32::TRANSPARENT),
            false => frame,
        };
        egui::Panel::top("toolbar")
            .frame(panel_fill(egui::Frame::side_top_panel(ui.style())))
            .show(ui, |ui| self.toolbar(ui));
        egui::Panel::top("views")
            .frame(panel_fill(egui::Frame::side_top_panel(ui.style())))
            .show(ui, |ui| self.views_strip(ui));
        egui::Panel::left("controls")
            .frame(panel_fill(egui::Frame::side_top_panel(ui.style())))
            .resizable(true)
            .default_size(250.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.controls(ui));
            });
        egui::CentralPanel::default_margins()
            .frame(panel_fill(egui::Frame::central_panel(ui.style())))
            .show(ui, |ui| {
                self.intro(ui);
                self.notices(ui);
                let view = self.ui.view.view;
                self.view_ui(ui, view);
            });
        // A gesture (a slider or handle drag) lasts while a button is held.
        if !ui.input(|i| i.pointer.any_down()) {
            self.doc.end_gesture();
        }
        // What changed this frame (a pen-up, an undo) is refitted now, so the
        // status and the next frame never show results of an older document;
        // and the next frame is drawn even without further input.
        if self.doc.revision() != revision {
            self.update_derived();
            ui.ctx().request_repaint();
        }
    }

    /// One view, filling the available space (the headless renderer calls
    /// this directly).
    pub fn view_ui(&mut self, ui: &mut egui::Ui, view: View) {
        crate::characters::install_font(ui.ctx());
        crate::tube_layer::set_available(ui.ctx(), self.ui.tube_layer);
        crate::ellipse_layer::set_available(ui.ctx(), self.ui.ellipse_layer);
        use_light_theme(ui.ctx());
        self.update_derived_for(self.modes.needs(view));
        let empty = self.modes.view(view).and_then(|v| v.empty_state(self));
        let words = |text: &str| {
            egui::Label::new(
                egui::RichText::new(text)
                    .size(16.0)
                    .color(crate::theme::MUTED_TEXT),
            )
            .selectable(false)
            .wrap()
        };
        if let Some(e) = empty.filter(|e| !e.over_content) {
            ui.add(words(e.text));
        }
        let area = ui.available_rect_before_wrap();
        self.with_view(view, |v, studio| v.show(ui, studio));
        // Over the canvas, out of the pen's way while a stroke is drawn.
        if let Some(e) = empty.filter(|e| e.over_content && self.ui.live.is_none()) {
            let width = (area.width() - 40.0).clamp(100.0, 520.0);
            let rect = egui::Rect::from_center_size(area.center(), egui::vec2(width, 80.0));
            ui.put(rect, words(e.text));
        }
    }

    /// Brings the derived results up to date for the view shown (what a
    /// frame does before drawing it).
    pub fn update_derived(&mut self) {
        self.update_derived_for(self.shown_needs());
    }

    fn notices(&mut self, ui: &mut egui::Ui) {
        let red = Color32::from_rgb(200, 30, 30);
        if let Some(n) = self.ui.notice.clone() {
            let color = if n.is_error {
                red
            } else {
                Color32::from_rgb(30, 110, 40)
            };
            // Wrapped: a long message must not widen the canvas.
            ui.horizontal_wrapped(|ui| {
                ui.colored_label(color, &n.text);
                if ui.small_button("x").clicked() {
                    self.ui.notice = None;
                }
            });
        }
        use crate::views::progress_line;
        if let Some((name, reader)) = &self.ui.reading {
            let megabytes = reader.len() as f64 / 1e6;
            let text = format!("reading {name} ({megabytes:.1} MB)");
            progress_line(ui, reader.progress(), text, |_| ());
        }
        if let Some(since) = self.derived.refitting() {
            let shown = match self.derived.fitter.preview_of {
                Some(p) => format!(
                    "a preview fitted on every {} demo ({} of {}) is shown",
                    crate::paint::ordinal(p.every),
                    p.shown,
                    p.of
                ),
                None => "the last fit is shown".to_owned(),
            };
            let text = format!(
                "refitting {} demos in the background: {:.1} s ({shown})",
                self.doc.content().demos.len(),
                crate::platform::clock() - since
            );
            progress_line(ui, self.derived.refit_progress(), text, |_| ());
        }
        if let Some(p) = self.derived.model_fitting(crate::models::ModelId::LpvDs) {
            let text = format!(
                "fitting LPV-DS in the background: {:.1} s",
                crate::platform::clock() - p.started
            );
            progress_line(ui, p.progress, text, |_| ());
        }
        if let Some(e) = &self.derived.fitter.error {
            ui.add(
                egui::Label::new(egui::RichText::new(format!("fit failed: {e}")).color(red)).wrap(),
            );
        }
    }

    fn shortcuts(&mut self, ui: &egui::Ui) {
        // Letters typed into a text field (the native path prompt) are text.
        if ui.ctx().text_edit_focused() {
            return;
        }
        let (undo, redo, next, play, view, model) = ui.input_mut(|i| {
            // Redo first: `consume_key` matches logically, so Ctrl+Z would
            // also take Ctrl+Shift+Z.
            let redo = i.consume_key(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z)
                || i.consume_key(Modifiers::COMMAND, Key::Y);
            let undo = i.consume_key(Modifiers::COMMAND, Key::Z);
            let next = i.consume_key(Modifiers::NONE, Key::N);
            let play = i.consume_key(Modifiers::NONE, Key::Space);
            let view = self
                .modes
                .all_views()
                .into_iter()
                .find(|v| v.key().is_some_and(|k| i.consume_key(Modifiers::NONE, k)))
                .map(|v| v.view());
            let model = MODEL_KEYS
                .iter()
                .take(MODELS.len())
                .position(|k| i.consume_key(Modifiers::NONE, *k));
            (undo, redo, next, play, view, model)
        });
        if let Some(view) = view {
            self.show_view(view);
        }
        if play && self.ui.view.view == View::Arm {
            let duration = self
                .derived
                .arm()
                .and_then(|a| a.run.as_ref().ok())
                .map_or(0.0, lfd_core::arm::WritingRun::duration);
            if let Some(playback) = crate::modes::arm::playback_mut(self) {
                crate::modes::arm::toggle_play(playback, duration);
            }
        }
        if let Some(m) = model {
            self.select_model(MODELS[m].id());
        }
        if redo {
            self.redo();
        } else if undo {
            self.undo();
        }
        if next {
            self.next_demo();
        }
    }

    /// A link brought a session while this browser holds the user's own
    /// work: ask before replacing it.
    fn shared_prompt(&mut self, ctx: &egui::Context) {
        let Some(shared) = &self.ui.pending_share else {
            return;
        };
        let demos = shared.content.demos.len();
        let pairs = shared.content.policies.teacher.len();
        let mut decision = None;
        egui::Window::new("A shared session")
            .collapsible(false)
            .resizable(false)
            .anchor(egui::Align2::CENTER_CENTER, egui::Vec2::ZERO)
            .show(ctx, |ui| {
                ui.label(format!(
                    "The link holds a session ({demos} demos, {pairs} driving pairs). \
                     Open it instead of your own work here? Undo brings your work back."
                ));
                ui.horizontal(|ui| {
                    if ui.button("Open the shared session").clicked() {
                        decision = Some(true);
                    }
                    if ui.button("Keep my work").clicked() {
                        decision = Some(false);
                    }
                });
            });
        match decision {
            Some(true) => {
                if let Some(shared) = self.ui.pending_share.take() {
                    self.accept_shared(&shared);
                }
            }
            Some(false) => self.decline_shared(),
            None => {}
        }
    }

    /// One row at 1280 points, two at 720: the file menu, undo, the mode
    /// switcher and the command bar (every mode answers commands).
    fn toolbar(&mut self, ui: &mut egui::Ui) {
        let edge = ui.max_rect().max.x;
        let mut rects = Vec::new();
        ui.horizontal_wrapped(|ui| {
            rects.push(ui.strong("lfd-studio").rect);
            rects.push(self.file_menu(ui).rect);
            let undo = ui.add_enabled(self.doc.can_undo(), egui::Button::new("Undo"));
            if undo.clicked() {
                self.undo();
            }
            let redo = ui.add_enabled(self.doc.can_redo(), egui::Button::new("Redo"));
            if redo.clicked() {
                self.redo();
            }
            let clear = ui.button("Clear");
            if clear.clicked() {
                self.clear();
            }
            let fit = ui.button("Fit view").on_hover_text("frame the drawing");
            if fit.clicked() {
                self.ui.camera_fitted = false;
            }
            rects.extend([undo.rect, redo.rect, clear.rect, fit.rect]);
            ui.separator();
            let shown = self.mode();
            self.ui.nav.mode_tabs_at.clear();
            for entry in self.modes.entries().to_vec() {
                // The keys are listed only while hovered (not every frame).
                let tab = ui
                    .selectable_label(shown == entry.mode, entry.label)
                    .on_hover_ui(|ui| {
                        let keys: Vec<&str> = entry
                            .views
                            .iter()
                            .filter_map(|v| self.modes.view(*v).and_then(|p| p.key()))
                            .map(|k| k.name())
                            .collect();
                        ui.label(format!("key {}", keys.join(", ")));
                    });
                if tab.clicked() {
                    self.show_mode(entry.mode);
                }
                self.ui.nav.mode_tabs_at.push(tab.rect.center().into());
                rects.push(tab.rect);
            }
            ui.separator();
            rects.extend(self.command_bar(ui));
        });
        self.ui.nav.toolbar_rows = crate::navigation::rows_of(&rects);
        self.ui.nav.clipped = rects.iter().any(|r| r.max.x > edge + 0.5);
    }

    /// The views of the mode shown, beneath the switcher.
    fn views_strip(&mut self, ui: &mut egui::Ui) {
        let edge = ui.max_rect().max.x;
        let mut rects = Vec::new();
        self.ui.nav.view_tabs_at.clear();
        ui.horizontal_wrapped(|ui| {
            for view in self.modes.entry(self.mode()).views {
                let Some(v) = self.modes.view(*view) else {
                    continue;
                };
                let (label, key) = (v.label(), v.key());
                let mut tab = ui.selectable_label(self.ui.view.view == *view, label);
                if let Some(key) = key {
                    tab = tab.on_hover_text(format!("key {}", key.name()));
                }
                if tab.clicked() {
                    self.show_view(*view);
                }
                self.ui
                    .nav
                    .view_tabs_at
                    .push((*view, tab.rect.center().into()));
                rects.push(tab.rect);
            }
        });
        self.ui.nav.views_rows = crate::navigation::rows_of(&rects);
        self.ui.nav.clipped |= rects.iter().any(|r| r.max.x > edge + 0.5);
    }

    /// Open, save, import, export and share, in one menu.
    fn file_menu(&mut self, ui: &mut egui::Ui) -> egui::Response {
        ui.menu_button("File", |ui| {
            for (request, label) in [
                (FileRequest::OpenSession, "Open…"),
                (FileRequest::SaveSession, "Save"),
                (FileRequest::ImportCsv, "Import CSV…"),
                (FileRequest::ExportCsv, "Export CSV"),
                (FileRequest::ExportPng, "Export PNG"),
            ] {
                if ui.button(label).clicked() {
                    self.ui.requests.push(request);
                }
            }
            if ui
                .button("Share link")
                .on_hover_text("the whole session in a link (copied)")
                .clicked()
            {
                self.ui.share_requested = true;
            }
        })
        .response
    }

    /// The mode's first-start line (until dismissed).
    fn intro(&mut self, ui: &mut egui::Ui) {
        let mode = self.mode();
        if !self.ui.nav.shows_intro(mode) {
            return;
        }
        let line = self.modes.entry(mode).intro;
        ui.horizontal_wrapped(|ui| {
            ui.label(egui::RichText::new(line).color(crate::theme::MUTED_TEXT));
            if ui
                .small_button("Got it")
                .on_hover_text("hide this line (remembered)")
                .clicked()
            {
                self.dismiss_intro(mode);
            }
        });
    }

    /// The command language (`write 不`, `teach 木`, …), typed or spoken.
    fn command_bar(&mut self, ui: &mut egui::Ui) -> [egui::Rect; 3] {
        let response = ui.add(
            egui::TextEdit::singleline(&mut self.ui.command_line)
                .hint_text("command: write 不")
                .desired_width(200.0),
        );
        self.ui.command_bar_at = Some(response.rect.center().into());
        let enter = response.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
        let run = ui.button("Run");
        if run.clicked() || enter {
            let line = std::mem::take(&mut self.ui.command_line);
            self.run_command_line(&line);
        }
        let speak = ui
            .button("Speak")
            .on_hover_text("Say a command (Web Speech API, in the browser)");
        self.ui.speak_button_at = Some(speak.rect.center().into());
        if speak.clicked() {
            self.ui.speech_requested = true;
        }
        [response.rect, run.rect, speak.rect]
    }
}
