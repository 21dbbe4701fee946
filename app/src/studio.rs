//! The studio's state and UI, independent of the platform: drawing,
//! undo/redo, parameters, the views, the teaching tools. The platform layer
//! (`app.rs`, `web.rs`, the headless renderer) owns a [`Studio`], calls
//! [`Studio::ui`] or [`Studio::view_ui`], and serves its [`FileRequest`]s.

use egui::{Color32, Event, Key, PointerButton, Sense, Vec2};
use lfd_core::dtw::Reference;
use lfd_core::gmm::{GmmFit, GmmParams};
use lfd_core::trajectory::{time_position_rows, Demonstration, Stroke};

use crate::arm_view::{
    arm_view, ensure_arm, ilc_panel, joint_plots, toggle_play, ArmCache, ArmPlayback,
};
use crate::fit::{clock, FitKind, Fitter};
use crate::paint::{camera_to_fit, paint_canvas, Transform};
use crate::plots::{compare_view, dmp_plots, dtw_for, dtw_view, em_plot, time_plots, DtwCache};
use crate::session::{ModelKind, Session, ViaPointSetting, View};

/// Something the platform must do with files.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileRequest {
    OpenSession,
    SaveSession,
    ImportCsv,
    ExportCsv,
    ExportPng,
    /// The arm's joint trajectory (time + 7 angles) as CSV.
    ExportJointsCsv,
}

/// A message shown above the canvas.
#[derive(Clone, Debug, PartialEq)]
pub struct Notice {
    pub text: String,
    pub is_error: bool,
}

/// EM replayed iteration by iteration on the current aligned demos.
pub struct EmTeach {
    pub fit: GmmFit,
    pub shown: usize,
}

/// The studio draws on paper-like light backgrounds; its panels match.
fn use_light_theme(ctx: &egui::Context) {
    if ctx.global_style().visuals.dark_mode {
        ctx.set_visuals(egui::Visuals::light());
    }
}

/// Minimum time between preview refits while the pen moves.
const PREVIEW_INTERVAL_S: f64 = 0.05;

pub struct Studio {
    pub session: Session,
    pub fitter: Fitter,
    undo: Vec<Vec<Demonstration>>,
    redo: Vec<Vec<Demonstration>>,
    /// The stroke being drawn (world coordinates).
    live: Option<Stroke>,
    /// In multi-stroke mode: the next stroke joins the last demo.
    demo_open: bool,
    last_preview: f64,
    /// Bumped on every change of the demos (caches key on it).
    pub generation: u64,
    /// The session changed since it was last stored.
    pub dirty: bool,
    pub notice: Option<Notice>,
    pub requests: Vec<FileRequest>,
    dtw_cache: Option<DtwCache>,
    dtw_revealed: usize,
    dtw_playing: bool,
    pub teach: Option<EmTeach>,
    camera_fitted: bool,
    /// Show per-stage timings over the canvas (off in snapshot images).
    pub show_hud: bool,
    /// The handle being dragged in the model view.
    dragging: Option<Handle>,
    /// The canvas' last world→screen mapping (for the status of tests).
    last_transform: Option<Transform>,
    /// The arm writing the selected model (computed for the arm views).
    arm: Option<ArmCache>,
    pub arm_playback: ArmPlayback,
    /// The platform set up the 3D renderer (`scene3d::install`).
    pub gpu_scene: bool,
}

/// Something on the canvas the user can drag.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Handle {
    DmpStart,
    DmpGoal,
    Via(usize),
}

impl Studio {
    pub fn new(session: Session) -> Self {
        let mut studio = Self {
            session,
            fitter: Fitter::default(),
            undo: Vec::new(),
            redo: Vec::new(),
            live: None,
            demo_open: false,
            last_preview: f64::NEG_INFINITY,
            generation: 0,
            dirty: false,
            notice: None,
            requests: Vec::new(),
            dtw_cache: None,
            dtw_revealed: usize::MAX,
            dtw_playing: false,
            teach: None,
            camera_fitted: false,
            show_hud: true,
            dragging: None,
            last_transform: None,
            arm: None,
            arm_playback: ArmPlayback::default(),
            gpu_scene: false,
        };
        studio.refit();
        studio
    }

    /// Full refit of the session (pen-up, parameter change, load).
    pub fn refit(&mut self) {
        self.fitter.refit(&self.session, None, FitKind::Full);
        self.teach = None;
        self.report_skipped();
    }

    fn report_skipped(&mut self) {
        if self.fitter.skipped > 0 {
            self.notice = Some(Notice {
                text: format!(
                    "{} demo(s) with a single sample are kept but left out of the fit",
                    self.fitter.skipped
                ),
                is_error: false,
            });
        }
    }

    /// Records the demos for undo, then changes them.
    fn edit_demos(&mut self, change: impl FnOnce(&mut Vec<Demonstration>)) {
        self.undo.push(self.session.demos.clone());
        self.redo.clear();
        change(&mut self.session.demos);
        self.demos_changed();
    }

    fn demos_changed(&mut self) {
        self.generation += 1;
        self.dirty = true;
        let n = self.session.demos.len();
        let (a, b) = self.session.view.dtw_pair;
        if a >= n || b >= n {
            self.session.view.dtw_pair = (0, n.saturating_sub(1).min(1));
        }
        self.refit();
    }

    /// Adds a finished stroke: a new demo, or the open demo's next stroke.
    pub fn add_stroke(&mut self, stroke: Stroke) {
        let join =
            !self.session.view.stroke_is_demo && self.demo_open && !self.session.demos.is_empty();
        self.edit_demos(|demos| {
            if join {
                if let Some(last) = demos.pop() {
                    let mut strokes = last.strokes().to_vec();
                    strokes.push(stroke);
                    // Same dimension by construction; fall back to a new demo.
                    match Demonstration::new(strokes) {
                        Ok(d) => demos.push(d),
                        Err(_) => demos.push(last),
                    }
                }
            } else {
                demos.push(Demonstration::single(stroke));
            }
        });
        self.demo_open = !self.session.view.stroke_is_demo;
    }

    /// Closes the current multi-stroke demo: the next stroke starts a new one.
    pub fn next_demo(&mut self) {
        self.demo_open = false;
    }

    pub fn undo(&mut self) {
        if let Some(previous) = self.undo.pop() {
            self.redo
                .push(std::mem::replace(&mut self.session.demos, previous));
            self.demo_open = false;
            self.demos_changed();
        }
    }

    pub fn redo(&mut self) {
        if let Some(next) = self.redo.pop() {
            self.undo
                .push(std::mem::replace(&mut self.session.demos, next));
            self.demos_changed();
        }
    }

    pub fn delete_demo(&mut self, index: usize) {
        if index < self.session.demos.len() {
            self.edit_demos(|d| {
                d.remove(index);
            });
        }
    }

    pub fn clear(&mut self) {
        if !self.session.demos.is_empty() {
            self.edit_demos(Vec::clear);
            self.demo_open = false;
        }
    }

    /// Replaces the session with a loaded one; a bad file leaves everything as
    /// it was and says why.
    pub fn open_session_text(&mut self, name: &str, text: &str) -> bool {
        match Session::from_json(text) {
            Ok(session) => {
                self.undo.push(self.session.demos.clone());
                self.session = session;
                self.camera_fitted = false;
                self.notice = Some(Notice {
                    text: format!("opened {name}"),
                    is_error: false,
                });
                self.demos_changed();
                true
            }
            Err(e) => {
                self.notice = Some(Notice {
                    text: format!("could not open {name}: {e}. The current session is unchanged."),
                    is_error: true,
                });
                false
            }
        }
    }

    /// Replaces the demos with those of a CSV file (undoable).
    pub fn import_csv_text(&mut self, name: &str, text: &str) -> bool {
        let mut candidate = self.session.clone();
        match candidate.import_csv(text) {
            Ok(n) => {
                self.edit_demos(|d| *d = candidate.demos);
                self.camera_fitted = false;
                self.notice = Some(Notice {
                    text: format!("imported {n} demos from {name}"),
                    is_error: false,
                });
                true
            }
            Err(e) => {
                self.notice = Some(Notice {
                    text: format!(
                        "could not import {name}: {e}. The current session is unchanged."
                    ),
                    is_error: true,
                });
                false
            }
        }
    }

    /// A small JSON status for tests and tooling.
    pub fn status_json(&self) -> String {
        let out = self.fitter.output.as_ref();
        let timings = self.fitter.timings();
        let kind = self.session.models.kind;
        let models = self.fitter.models.as_ref();
        let handles = models.and_then(|m| m.dmp_handles(&self.session, kind));
        let screen = |p: [f64; 2]| {
            self.last_transform.map(|t| {
                let s = t.to_screen(p);
                [s.x, s.y]
            })
        };
        let rollout_end = models
            .and_then(|m| m.reproduction(kind))
            .map(|r| r.point(r.len() - 1).to_vec());
        serde_json::json!({
            "demos": self.session.demos.len(),
            "strokes": self.session.demos.iter().map(|d| d.strokes().len()).sum::<usize>(),
            "drawing": self.live.is_some(),
            "fitted": out.is_some(),
            "k": out.map(|o| o.gmm.model.k()),
            "em_iterations": out.map(|o| o.gmm.iterations),
            "log_likelihood": out.map(|o| o.gmm.log_likelihood),
            "fit_ms": self.fitter.last_seconds * 1e3,
            "stages_ms": timings.map(|t| serde_json::json!({
                "resample": t.resample * 1e3, "dtw_align": t.dtw_align * 1e3,
                "gmm_em": t.gmm_em * 1e3, "gmr": t.gmr * 1e3, "total": t.total() * 1e3,
            })),
            "fits": self.fitter.fits,
            "fit_error": self.fitter.error,
            "notice": self.notice.as_ref().map(|n| &n.text),
            "notice_is_error": self.notice.as_ref().is_some_and(|n| n.is_error),
            "view": self.session.view.view.name(),
            "generation": self.generation,
            "model": self.session.models.kind.label(),
            "dmp_goal": handles.map(|h| h.1),
            "dmp_goal_screen": handles.and_then(|h| screen(h.1)),
            "dmp_start_screen": handles.and_then(|h| screen(h.0)),
            "rollout_end": rollout_end,
            "via_points": self.session.models.via_points.len(),
            "arm": self.arm_status(),
        })
        .to_string()
    }

    fn arm_status(&self) -> serde_json::Value {
        let Some(cache) = &self.arm else {
            return serde_json::Value::Null;
        };
        match &cache.run {
            Ok(run) => {
                let shown = run.shown_trial(&self.session.arm);
                let time = self.arm_playback.time.min(run.duration());
                let ink = run.ink(shown, time);
                serde_json::json!({
                    "time": time,
                    "duration": run.duration(),
                    "playing": self.arm_playback.playing,
                    "trial": shown + 1,
                    "trials": run.trials.len(),
                    "rmse_first": run.trials.first().map(|t| t.rmse),
                    "rmse_last": run.trials.last().map(|t| t.rmse),
                    "tip_rmse_mm": run.tip_rmse.iter().map(|r| r * 1e3).collect::<Vec<_>>(),
                    "ik_max_error_mm": run.writing.max_tip_error() * 1e3,
                    "ink_runs": ink.len(),
                    "ink_points": ink.iter().map(Vec::len).sum::<usize>(),
                    "compute_ms": run.seconds * 1e3,
                    "gpu": self.gpu_scene,
                })
            }
            Err(e) => serde_json::json!({ "error": e }),
        }
    }

    /// The arm's joint trajectory as CSV (what a real arm would play back).
    pub fn joints_csv(&self) -> Result<String, String> {
        match self.arm.as_ref().map(|c| &c.run) {
            Some(Ok(run)) => Ok(run.writing.commanded.to_csv()),
            Some(Err(e)) => Err(e.clone()),
            None => Err("open the arm view of a fitted model first".into()),
        }
    }

    // ---------------------------------------------------------------- UI

    /// The whole studio: toolbar, side panel, the selected view.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        use_light_theme(ui.ctx());
        self.shortcuts(ui);
        egui::Panel::top("toolbar").show(ui, |ui| self.toolbar(ui));
        egui::Panel::left("controls")
            .resizable(true)
            .default_size(250.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.controls(ui));
            });
        egui::CentralPanel::default_margins().show(ui, |ui| {
            if let Some(n) = self.notice.clone() {
                let color = if n.is_error {
                    Color32::from_rgb(200, 30, 30)
                } else {
                    Color32::from_rgb(30, 110, 40)
                };
                // Wrapped: a long message must not widen the canvas.
                ui.horizontal_wrapped(|ui| {
                    ui.colored_label(color, &n.text);
                    if ui.small_button("x").clicked() {
                        self.notice = None;
                    }
                });
            }
            if let Some(e) = &self.fitter.error {
                ui.add(
                    egui::Label::new(
                        egui::RichText::new(format!("fit failed: {e}"))
                            .color(Color32::from_rgb(200, 30, 30)),
                    )
                    .wrap(),
                );
            }
            let view = self.session.view.view;
            self.view_ui(ui, view);
        });
    }

    fn shortcuts(&mut self, ui: &egui::Ui) {
        // Letters typed into a text field (the native path prompt) are text.
        if ui.ctx().text_edit_focused() {
            return;
        }
        let (undo, redo, next, model, arm, joints, play) = ui.input_mut(|i| {
            let undo = i.consume_key(egui::Modifiers::COMMAND, Key::Z);
            let redo = i.consume_key(egui::Modifiers::COMMAND | egui::Modifiers::SHIFT, Key::Z)
                || i.consume_key(egui::Modifiers::COMMAND, Key::Y);
            let next = i.consume_key(egui::Modifiers::NONE, Key::N);
            let arm = i.consume_key(egui::Modifiers::NONE, Key::A);
            let joints = i.consume_key(egui::Modifiers::NONE, Key::J);
            let play = i.consume_key(egui::Modifiers::NONE, Key::Space);
            let model = [Key::Num1, Key::Num2, Key::Num3, Key::Num4]
                .iter()
                .position(|k| i.consume_key(egui::Modifiers::NONE, *k));
            (undo, redo, next, model, arm, joints, play)
        });
        if arm || joints {
            self.session.view.view = if arm { View::Arm } else { View::Joints };
            self.dirty = true;
        }
        if play && self.session.view.view == View::Arm {
            let duration = self.arm_duration();
            toggle_play(&mut self.arm_playback, duration);
        }
        if let Some(m) = model {
            self.select_model(ModelKind::ALL[m]);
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

    fn toolbar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            ui.strong("lfd-studio");
            ui.separator();
            for (label, request) in [
                ("Open…", FileRequest::OpenSession),
                ("Save", FileRequest::SaveSession),
                ("Import CSV…", FileRequest::ImportCsv),
                ("Export CSV", FileRequest::ExportCsv),
                ("Export PNG", FileRequest::ExportPng),
            ] {
                if ui.button(label).clicked() {
                    self.requests.push(request);
                }
            }
            ui.separator();
            if ui
                .add_enabled(!self.undo.is_empty(), egui::Button::new("Undo"))
                .clicked()
            {
                self.undo();
            }
            if ui
                .add_enabled(!self.redo.is_empty(), egui::Button::new("Redo"))
                .clicked()
            {
                self.redo();
            }
            if ui.button("Clear").clicked() {
                self.clear();
            }
            if ui.button("Fit view").clicked() {
                self.camera_fitted = false;
            }
            ui.separator();
            for v in View::ALL {
                if ui
                    .selectable_label(self.session.view.view == v, v.label())
                    .clicked()
                {
                    self.session.view.view = v;
                    self.dirty = true;
                }
            }
        });
    }

    fn controls(&mut self, ui: &mut egui::Ui) {
        let before = self.session.params.clone();
        let p = &mut self.session.params;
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
        if self.session.params != before {
            self.dirty = true;
            self.refit();
        }
        if !self.fitter.bic_scores.is_empty() {
            let best = self.fitter.model().map_or(0, |m| m.k());
            ui.label(format!("BIC chose K = {best}"));
        }

        ui.separator();
        self.model_controls(ui);

        if matches!(self.session.view.view, View::Arm | View::Joints) {
            ui.separator();
            let run = self.arm.as_ref().and_then(|c| c.run.as_ref().ok());
            if ilc_panel(ui, run, &mut self.session.arm) {
                self.dirty = true;
            }
            if ui.button("Export joints CSV").clicked() {
                self.requests.push(FileRequest::ExportJointsCsv);
            }
            ui.label("Drag orbits · scroll zooms · double-click resets · Space plays");
        }

        ui.separator();
        ui.heading("Layers");
        let layers = &mut self.session.view.layers;
        let before = *layers;
        ui.checkbox(&mut layers.raw, "raw demos");
        ui.checkbox(&mut layers.aligned, "DTW-aligned demos");
        ui.checkbox(&mut layers.ellipses, "GMM ellipses (1σ, 2σ)");
        ui.checkbox(&mut layers.regression, "GMR mean and tube");
        if *layers != before {
            self.dirty = true;
        }

        ui.separator();
        ui.heading("Drawing");
        let mut per_stroke = self.session.view.stroke_is_demo;
        ui.radio_value(&mut per_stroke, true, "each stroke is a new demo");
        ui.radio_value(&mut per_stroke, false, "multi-stroke demos");
        if per_stroke != self.session.view.stroke_is_demo {
            self.session.view.stroke_is_demo = per_stroke;
            self.demo_open = false;
            self.dirty = true;
        }
        if !per_stroke && ui.button("Next demo (N)").clicked() {
            self.next_demo();
        }
        ui.label("Left-drag draws · right/middle-drag pans · scroll zooms");

        ui.separator();
        ui.heading(format!("Demos ({})", self.session.demos.len()));
        let mut delete = None;
        for (i, demo) in self.session.demos.iter().enumerate() {
            ui.horizontal(|ui| {
                let (swatch, _) = ui.allocate_exact_size(egui::Vec2::splat(10.0), Sense::hover());
                ui.painter()
                    .rect_filled(swatch, 2.0, crate::paint::demo_color(i));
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
        if let Some(i) = delete {
            self.delete_demo(i);
        }

        ui.separator();
        self.teach_controls(ui);
    }

    fn teach_controls(&mut self, ui: &mut egui::Ui) {
        ui.heading("Teach");
        if ui.button("Step through EM").clicked() {
            self.start_em_teach();
        }
        if let Some(teach) = &mut self.teach {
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
            if ui.button("Done").clicked() {
                self.teach = None;
            }
        }
        if self.session.view.view == View::Dtw {
            ui.horizontal(|ui| {
                if ui
                    .button(if self.dtw_playing {
                        "Pause fill"
                    } else {
                        "Fill DTW matrix"
                    })
                    .clicked()
                {
                    if !self.dtw_playing && self.dtw_revealed >= self.session.params.resample {
                        self.dtw_revealed = 0;
                    }
                    self.dtw_playing = !self.dtw_playing;
                }
                if ui.button("Show all").clicked() {
                    self.dtw_playing = false;
                    self.dtw_revealed = usize::MAX;
                }
            });
        }
    }

    /// Runs EM again on the current aligned demos, keeping every iterate.
    pub fn start_em_teach(&mut self) {
        let Some(out) = &self.fitter.output else {
            return;
        };
        let Ok(rows) = time_position_rows(&out.alignment.aligned) else {
            return;
        };
        let p = &self.session.params;
        let params = GmmParams::new(out.gmm.model.k())
            .regularization(p.regularization)
            .seed(p.seed)
            .record_snapshots(true);
        match params.fit(&rows, 3) {
            Ok(fit) => self.teach = Some(EmTeach { fit, shown: 0 }),
            Err(e) => {
                self.notice = Some(Notice {
                    text: format!("EM step-through failed: {e}"),
                    is_error: true,
                });
            }
        }
    }

    /// One view, filling the available space (the headless renderer calls
    /// this directly).
    pub fn view_ui(&mut self, ui: &mut egui::Ui, view: View) {
        use_light_theme(ui.ctx());
        self.fitter.ensure_models(&self.session, view);
        match view {
            View::Demos | View::Gmm | View::Gmr | View::Model => self.canvas(ui, view),
            View::Time => time_plots(ui, &self.fitter),
            View::Dmp => dmp_plots(ui, &self.fitter),
            View::Compare => compare_view(ui, &self.session, &self.fitter),
            View::Dtw => self.dtw_ui(ui),
            View::Arm | View::Joints => self.arm_ui(ui, view),
        }
    }

    /// Seconds the arm takes to write the current model (0 without one).
    fn arm_duration(&self) -> f64 {
        match self.arm.as_ref().map(|c| &c.run) {
            Some(Ok(run)) => run.duration(),
            _ => 0.0,
        }
    }

    fn arm_ui(&mut self, ui: &mut egui::Ui, view: View) {
        ensure_arm(&mut self.arm, &self.session, &self.fitter, self.generation);
        match self.arm.as_ref().map(|c| &c.run) {
            None => {
                ui.label("Draw demonstrations: the arm writes the selected model.");
            }
            Some(Err(e)) => {
                ui.colored_label(
                    Color32::from_rgb(200, 30, 30),
                    format!("the arm cannot write this: {e}"),
                );
            }
            Some(Ok(run)) => {
                if view == View::Arm {
                    let gpu = self.gpu_scene;
                    if arm_view(ui, run, &mut self.session.arm, &mut self.arm_playback, gpu) {
                        self.dirty = true;
                    }
                } else {
                    joint_plots(ui, run, &self.session.arm);
                }
            }
        }
    }

    fn dtw_ui(&mut self, ui: &mut egui::Ui) {
        let n = self.session.demos.len();
        if n < 2 {
            ui.label("Draw two demonstrations to compare them with DTW.");
            return;
        }
        let (mut a, mut b) = self.session.view.dtw_pair;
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
        if (a, b) != self.session.view.dtw_pair {
            self.session.view.dtw_pair = (a, b);
            self.dirty = true;
        }
        if self.dtw_playing {
            // Reveal the accumulated-cost matrix a few rows per frame.
            self.dtw_revealed = self.dtw_revealed.saturating_add(2);
            if self.dtw_revealed >= self.session.params.resample {
                self.dtw_playing = false;
            }
            ui.ctx().request_repaint();
        }
        let revealed = self.dtw_revealed;
        match dtw_for(&mut self.dtw_cache, &self.session, self.generation, (a, b)) {
            Some(cache) => dtw_view(ui, cache, revealed),
            None => {
                ui.label("These demos cannot be compared (too few samples).");
            }
        }
    }

    fn canvas(&mut self, ui: &mut egui::Ui, view: View) {
        let size = ui.available_size().max(Vec2::splat(50.0));
        let (response, painter) = ui.allocate_painter(size, Sense::click_and_drag());
        let rect = response.rect;
        if !self.camera_fitted {
            if !self.session.demos.is_empty() {
                self.session.view.camera = camera_to_fit(&self.session, rect.size());
            }
            self.camera_fitted = true;
        }
        let transform = Transform {
            rect,
            camera: self.session.view.camera,
        };
        self.handle_pointer(ui, &response, &transform);
        let transform = Transform {
            rect,
            camera: self.session.view.camera,
        };
        self.last_transform = Some(transform);
        let shown_model = self
            .teach
            .as_ref()
            .and_then(|t| t.fit.snapshots.get(t.shown));
        paint_canvas(
            &painter,
            &transform,
            &self.session,
            &self.fitter,
            view,
            self.live.as_ref(),
            shown_model,
        );
        if self.show_hud {
            self.hud(&painter, rect);
        }
        if self.session.demos.is_empty() && self.live.is_none() {
            painter.text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "Draw a demonstration here",
                egui::FontId::proportional(18.0),
                Color32::GRAY,
            );
        }
    }

    fn hud(&self, painter: &egui::Painter, rect: egui::Rect) {
        let Some(t) = self.fitter.timings() else {
            return;
        };
        let out = self.fitter.output.as_ref();
        let text = format!(
            "DTW {:.2} · EM {:.2} ({} it, K={}) · GMR {:.2} · total {:.2} ms{}",
            t.dtw_align * 1e3,
            t.gmm_em * 1e3,
            out.map_or(0, |o| o.gmm.iterations),
            out.map_or(0, |o| o.gmm.model.k()),
            t.gmr * 1e3,
            t.total() * 1e3,
            if self.fitter.kind == Some(FitKind::Preview) {
                " (live)"
            } else {
                ""
            },
        );
        let pos = rect.right_top() + Vec2::new(-8.0, 8.0);
        let galley =
            painter.layout_no_wrap(text, egui::FontId::monospace(11.0), Color32::from_gray(60));
        let bg = egui::Rect::from_min_size(pos - Vec2::new(galley.size().x, 0.0), galley.size())
            .expand(3.0);
        painter.rect_filled(bg, 3.0, Color32::from_rgba_unmultiplied(255, 255, 255, 200));
        painter.galley(bg.min + Vec2::splat(3.0), galley, Color32::from_gray(60));
    }

    /// Where a world point was drawn on the last frame's canvas.
    pub fn world_to_screen(&self, p: [f64; 2]) -> Option<egui::Pos2> {
        self.last_transform.map(|t| t.to_screen(p))
    }

    /// Selects the movement model and shows it.
    pub fn select_model(&mut self, kind: ModelKind) {
        self.session.models.kind = kind;
        self.session.view.view = View::Model;
        self.dirty = true;
    }

    /// Re-runs the models' reproductions after a handle moved.
    fn handles_changed(&mut self) {
        if let Some(models) = &mut self.fitter.models {
            models.reproduce(&self.session);
        }
        self.dirty = true;
    }

    fn handle_at(&self, transform: &Transform, pos: egui::Pos2) -> Option<Handle> {
        let near =
            |p: [f64; 2]| transform.to_screen(p).distance(pos) <= crate::paint::HANDLE_RADIUS + 4.0;
        let kind = self.session.models.kind;
        if let Some((start, goal)) = self
            .fitter
            .models
            .as_ref()
            .and_then(|m| m.dmp_handles(&self.session, kind))
        {
            if near(goal) {
                return Some(Handle::DmpGoal);
            }
            if near(start) {
                return Some(Handle::DmpStart);
            }
        }
        if kind == ModelKind::ProMp {
            return self
                .session
                .models
                .via_points
                .iter()
                .position(|v| near(v.position))
                .map(Handle::Via);
        }
        None
    }

    /// Dragging DMP start/goal, adding/moving/removing ProMP via-points.
    /// Returns true when the pointer was used here (so it does not draw).
    fn model_handles(
        &mut self,
        ui: &egui::Ui,
        response: &egui::Response,
        transform: &Transform,
    ) -> bool {
        let press = ui.input(|i| i.pointer.press_origin());
        if response.drag_started_by(PointerButton::Primary) {
            self.dragging = press.and_then(|p| self.handle_at(transform, p));
        }
        if let Some(handle) = self.dragging {
            if let Some(p) = response.interact_pointer_pos() {
                let w = transform.to_world(p);
                match handle {
                    Handle::DmpStart => self.session.models.dmp_start = Some(w),
                    Handle::DmpGoal => self.session.models.dmp_goal = Some(w),
                    Handle::Via(i) => {
                        if let Some(v) = self.session.models.via_points.get_mut(i) {
                            v.position = w;
                        }
                    }
                }
                self.handles_changed();
            }
            if response.drag_stopped() {
                self.dragging = None;
            }
            return true;
        }
        if self.session.models.kind != ModelKind::ProMp {
            return false;
        }
        let pointer = response.interact_pointer_pos();
        if response.secondary_clicked() {
            if let Some(Handle::Via(i)) = pointer.and_then(|p| self.handle_at(transform, p)) {
                self.session.models.via_points.remove(i);
                self.handles_changed();
                return true;
            }
        }
        if response.clicked() {
            if let Some(p) = pointer {
                self.add_via_point(transform.to_world(p));
                return true;
            }
        }
        false
    }

    /// A ProMP via-point at `position`, its phase taken from the nearest
    /// point of the current mean.
    pub fn add_via_point(&mut self, position: [f64; 2]) {
        let phase = self
            .fitter
            .models
            .as_ref()
            .and_then(|m| m.promp_trajectory.as_ref().ok())
            .map(|t| {
                let n = t.mean.len();
                let nearest = (0..n)
                    .min_by(|&a, &b| {
                        let d = |i: usize| {
                            let q = t.mean.point(i);
                            (q[0] - position[0]).powi(2) + (q[1] - position[1]).powi(2)
                        };
                        d(a).total_cmp(&d(b))
                    })
                    .unwrap_or(0);
                nearest as f64 / (n - 1).max(1) as f64
            });
        if let Some(phase) = phase {
            self.session
                .models
                .via_points
                .push(ViaPointSetting { phase, position });
            self.handles_changed();
        }
    }

    fn model_controls(&mut self, ui: &mut egui::Ui) {
        ui.heading("Model");
        let before = self.session.models.clone();
        let mut kind = self.session.models.kind;
        ui.horizontal_wrapped(|ui| {
            for (i, k) in ModelKind::ALL.into_iter().enumerate() {
                if ui
                    .selectable_label(kind == k, k.label())
                    .on_hover_text(format!("key {}", i + 1))
                    .clicked()
                {
                    kind = k;
                }
            }
        });
        if kind != self.session.models.kind {
            self.select_model(kind);
        }
        let m = &mut self.session.models;
        ui.add(
            egui::Slider::new(&mut m.duration_scale, 0.25..=4.0)
                .logarithmic(true)
                .text("duration ×"),
        );
        match m.kind {
            ModelKind::Dmp | ModelKind::DmpGmr => {
                ui.add(egui::Slider::new(&mut m.dmp_basis, 5..=80).text("DMP basis"));
                ui.label("Drag the green start and red goal handles.");
                if ui.button("Reset start and goal").clicked() {
                    m.dmp_start = None;
                    m.dmp_goal = None;
                }
            }
            ModelKind::ProMp => {
                ui.add(egui::Slider::new(&mut m.promp_basis, 5..=60).text("ProMP basis"));
                ui.add(
                    egui::Slider::new(&mut m.via_noise, 1e-4..=100.0)
                        .logarithmic(true)
                        .text("via-point noise"),
                );
                ui.horizontal(|ui| {
                    ui.add(egui::Slider::new(&mut m.samples, 0..=20).text("samples"));
                    if ui.button("New samples").clicked() {
                        m.samples = m.samples.max(5);
                        m.sample_seed += 1;
                    }
                });
                ui.label("Click to add a via-point, drag to move, right-click to remove.");
                let mut remove = None;
                for (i, v) in m.via_points.iter().enumerate() {
                    ui.horizontal(|ui| {
                        ui.label(format!(
                            "via {i}: phase {:.2} at ({:.0}, {:.0})",
                            v.phase, v.position[0], v.position[1]
                        ));
                        if ui.small_button("x").clicked() {
                            remove = Some(i);
                        }
                    });
                }
                if let Some(i) = remove {
                    m.via_points.remove(i);
                }
            }
            ModelKind::Gmr => {}
        }
        let changed = self.session.models != before;
        let refit = changed
            && (self.session.models.dmp_basis != before.dmp_basis
                || self.session.models.promp_basis != before.promp_basis);
        if refit {
            self.refit();
            self.dirty = true;
        } else if changed {
            self.handles_changed();
        }
    }

    fn handle_pointer(&mut self, ui: &egui::Ui, response: &egui::Response, transform: &Transform) {
        // Zoom about the pointer.
        if response.hovered() {
            let (scroll, zoom_delta, hover) = ui.input(|i| {
                (
                    i.smooth_scroll_delta.y,
                    i.zoom_delta(),
                    i.pointer.hover_pos(),
                )
            });
            let factor = zoom_delta * (scroll / 400.0).exp();
            if (factor - 1.0).abs() > 1e-4 {
                if let Some(p) = hover {
                    let anchor = transform.to_world(p);
                    let cam = &mut self.session.view.camera;
                    cam.zoom = (cam.zoom * factor).clamp(1e-4, 1e4);
                    // Keep the world point under the pointer in place.
                    let c = transform.rect.center();
                    cam.center[0] = anchor[0] as f32 - (p.x - c.x) / cam.zoom;
                    cam.center[1] = anchor[1] as f32 - (p.y - c.y) / cam.zoom;
                    self.dirty = true;
                }
            }
        }
        // Pan with the secondary or middle button.
        if response.dragged_by(PointerButton::Secondary)
            || response.dragged_by(PointerButton::Middle)
        {
            let d = response.drag_delta();
            let cam = &mut self.session.view.camera;
            cam.center[0] -= d.x / cam.zoom;
            cam.center[1] -= d.y / cam.zoom;
            self.dirty = true;
        }
        if self.session.view.view == View::Model && self.model_handles(ui, response, transform) {
            return;
        }
        // Draw with the primary button (mouse, pen or touch).
        let now = ui.input(|i| i.time);
        if response.drag_started_by(PointerButton::Primary) {
            let origin = ui
                .input(|i| i.pointer.press_origin())
                .or(response.interact_pointer_pos());
            if let Some(p) = origin {
                let w = transform.to_world(p);
                // Pen pressure when the device reports it (touch/pen force).
                let force = ui.input(|i| {
                    i.events.iter().find_map(|e| match e {
                        Event::Touch { force, .. } => *force,
                        _ => None,
                    })
                });
                self.live = Stroke::new(2, vec![now], vec![w[0], w[1]])
                    .ok()
                    .map(|s| match force {
                        Some(f) => s.clone().with_pressure(vec![f64::from(f)]).unwrap_or(s),
                        None => s,
                    });
            }
        }
        if let Some(live) = &mut self.live {
            let (moves, force) = ui.input(|i| {
                let moves: Vec<egui::Pos2> = i
                    .events
                    .iter()
                    .filter_map(|e| match e {
                        Event::PointerMoved(p) => Some(*p),
                        _ => None,
                    })
                    .collect();
                let force = i.events.iter().rev().find_map(|e| match e {
                    Event::Touch { force, .. } => *force,
                    _ => None,
                });
                (moves, force)
            });
            // Several moves in one frame share its time stamp: spread them
            // between the last sample and now so time keeps increasing.
            let last_t = live.end_time();
            let count = moves.len();
            for (k, p) in moves.into_iter().enumerate() {
                let t = last_t + (now - last_t).max(0.0) * (k + 1) as f64 / count as f64;
                let w = transform.to_world(p);
                // A refused sample (NaN from a broken device) is dropped, the
                // stroke kept.
                let _ = live.push(t, &w, force.map(f64::from));
            }
            if clock() - self.last_preview >= PREVIEW_INTERVAL_S && live.len() >= 2 {
                self.last_preview = clock();
                self.fitter
                    .refit(&self.session, Some(live), FitKind::Preview);
            }
            ui.ctx().request_repaint();
        }
        if response.drag_stopped_by(PointerButton::Primary) {
            if let Some(stroke) = self.live.take() {
                self.add_stroke(stroke);
            }
        }
    }
}
