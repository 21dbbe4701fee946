//! The studio's state in three layers — the [`Document`] (what is saved and
//! undone), the [`Derived`] results (memoised on the document, never saved)
//! and the transient [`UiState`] — and the operations on them that do not
//! draw: adding strokes, undo and redo, opening files, selecting a model.
//! The UI (`studio.rs`, `controls.rs`, the views) calls these, and brings
//! the derived results up to date for the view it shows every frame
//! (`Studio::update_derived`, in `studio.rs`, which knows the views).

use lfd_core::trajectory::{Demonstration, Stroke};

use crate::derived::{Derived, Needs};
use crate::document::Document;
use crate::error::AppError;
use crate::models::HandleId;
use crate::paint::Transform;
use crate::platform::{FileRequest, Notice};
use crate::session::{demos_from_csv, Content, Session, View, ViewState};

/// Playback of the arm view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmPlayback {
    pub playing: bool,
    /// Seconds into the writing; past the end shows the finished page.
    pub time: f64,
}

impl Default for ArmPlayback {
    fn default() -> Self {
        Self {
            playing: false,
            time: f64::INFINITY,
        }
    }
}

/// Transient UI state; `view` is saved with the session (never undone).
pub struct UiState {
    pub view: ViewState,
    /// The stroke being drawn (world coordinates).
    pub live: Option<Stroke>,
    /// In multi-stroke mode: the next stroke joins the last demo.
    pub demo_open: bool,
    pub last_preview: f64,
    pub notice: Option<Notice>,
    /// File requests for the platform.
    pub requests: Vec<FileRequest>,
    /// The DTW fill animation: rows shown, playing.
    pub dtw_revealed: usize,
    pub dtw_playing: bool,
    /// The canvas camera was fitted to the demos.
    pub camera_fitted: bool,
    /// Show per-stage timings over the canvas (off in snapshot images).
    pub show_hud: bool,
    /// The handle being dragged in the model view.
    pub dragging: Option<HandleId>,
    /// The canvas' last world→screen mapping.
    pub last_transform: Option<Transform>,
    pub arm_playback: ArmPlayback,
    /// The platform set up the 3D renderer (`scene3d::install`).
    pub gpu_scene: bool,
    /// The fit's serial when the skipped-demo notice was last given.
    skipped_noted: u64,
}

impl UiState {
    fn new(view: ViewState) -> Self {
        Self {
            view,
            live: None,
            demo_open: false,
            last_preview: f64::NEG_INFINITY,
            notice: None,
            requests: Vec::new(),
            dtw_revealed: usize::MAX,
            dtw_playing: false,
            camera_fitted: false,
            show_hud: true,
            dragging: None,
            last_transform: None,
            arm_playback: ArmPlayback::default(),
            gpu_scene: false,
            skipped_noted: 0,
        }
    }
}

pub struct Studio {
    pub doc: Document,
    pub derived: Derived,
    pub ui: UiState,
}

impl Studio {
    pub fn new(session: Session) -> Self {
        let mut studio = Self {
            doc: Document::new(session.content),
            derived: Derived::default(),
            ui: UiState::new(session.view),
        };
        studio.update_derived_for(Needs::FIT);
        studio
    }

    /// The content (demos and settings).
    pub fn content(&self) -> &Content {
        self.doc.content()
    }

    /// The session as it would be saved.
    pub fn session(&self) -> Session {
        Session {
            content: self.doc.content().clone(),
            view: self.ui.view.clone(),
        }
    }

    /// An undoable change of the content (what the UI's widgets do).
    pub fn edit(&mut self, change: impl FnOnce(&mut Content)) -> bool {
        self.doc.edit(change)
    }

    /// Brings the derived results up to date with the document, computing
    /// what `needs` asks for.
    pub fn update_derived_for(&mut self, needs: Needs) {
        let drawing = self.ui.live.is_some();
        self.derived.update(&self.doc, needs, drawing);
        self.report_skipped();
        let n = self.doc.content().demos.len();
        let (a, b) = self.ui.view.dtw_pair;
        if a >= n || b >= n {
            self.ui.view.dtw_pair = (0, n.saturating_sub(1).min(1));
        }
    }

    fn report_skipped(&mut self) {
        let fitter = &self.derived.fitter;
        if fitter.skipped > 0 && self.ui.skipped_noted != fitter.serial {
            self.ui.skipped_noted = fitter.serial;
            self.ui.notice = Some(Notice::info(format!(
                "{} demo(s) with a single sample are kept but left out of the fit",
                fitter.skipped
            )));
        }
    }

    /// A preview refit with the stroke being drawn (warm-started), and what
    /// the view shows (only that: `needs`).
    pub fn preview(&mut self, live: &Stroke, needs: Needs) {
        self.derived.fitter.preview(self.doc.content(), live);
        self.update_derived_for(needs);
    }

    /// Adds a finished stroke: a new demo, or the open demo's next stroke.
    pub fn add_stroke(&mut self, stroke: Stroke) {
        let join = !self.ui.view.stroke_is_demo && self.ui.demo_open;
        self.doc.edit(|c| {
            if let Some(last) = c.demos.last_mut().filter(|_| join) {
                let mut strokes = last.strokes().to_vec();
                strokes.push(stroke.clone());
                // Same dimension by construction; else it becomes a new demo.
                if let Ok(joined) = Demonstration::new(strokes) {
                    *last = joined;
                    return;
                }
            }
            c.demos.push(Demonstration::single(stroke));
        });
        self.ui.demo_open = !self.ui.view.stroke_is_demo;
    }

    /// Closes the current multi-stroke demo: the next stroke starts a new one.
    pub fn next_demo(&mut self) {
        self.ui.demo_open = false;
    }

    pub fn undo(&mut self) {
        if self.doc.undo() {
            self.ui.demo_open = false;
        }
    }

    pub fn redo(&mut self) {
        self.doc.redo();
    }

    pub fn delete_demo(&mut self, index: usize) {
        self.doc.edit(|c| {
            if index < c.demos.len() {
                c.demos.remove(index);
            }
        });
    }

    pub fn clear(&mut self) {
        self.doc.edit(|c| c.demos.clear());
        self.ui.demo_open = false;
    }

    /// Replaces the content and view with a loaded session (undoable: undo
    /// restores the previous content exactly). A bad file changes nothing
    /// and says why.
    pub fn open_session_text(&mut self, name: &str, text: &str) -> bool {
        match Session::from_json(text) {
            Ok(session) => {
                self.doc.replace(session.content);
                self.ui.view = session.view;
                self.ui.camera_fitted = false;
                self.ui.notice = Some(Notice::info(format!("opened {name}")));
                true
            }
            Err(e) => {
                self.fail(name, "open", &e);
                false
            }
        }
    }

    /// Replaces the demos with those of a CSV file (undoable).
    pub fn import_csv_text(&mut self, name: &str, text: &str) -> bool {
        // The imported demos are held to the same limits as a session's.
        let checked = demos_from_csv(text).and_then(|demos| {
            let mut candidate = self.session();
            candidate.content.demos = demos;
            candidate.check()?;
            Ok(candidate.content.demos)
        });
        match checked {
            Ok(demos) => {
                let n = demos.len();
                self.doc.edit(|c| c.demos = demos);
                self.ui.camera_fitted = false;
                self.ui.notice = Some(Notice::info(format!("imported {n} demos from {name}")));
                true
            }
            Err(e) => {
                self.fail(name, "import", &e);
                false
            }
        }
    }

    fn fail(&mut self, name: &str, verb: &str, e: &AppError) {
        self.ui.notice = Some(Notice::error(format!(
            "could not {verb} {name}: {e}. The current session is unchanged."
        )));
    }

    /// Opens a file's text: a CSV of demos or a session.
    pub fn open_text(&mut self, name: &str, text: &str) {
        if name.to_lowercase().ends_with(".csv") {
            self.import_csv_text(name, text);
        } else {
            self.open_session_text(name, text);
        }
    }

    /// Selects the movement model `id` (from the registry) and shows it.
    pub fn select_model(&mut self, id: &str) {
        if crate::models::model(id).is_some() {
            self.doc.edit(|c| c.models.kind = id.to_owned());
            self.show_view(View::Model);
        }
    }

    pub fn show_view(&mut self, view: View) {
        self.ui.view.view = view;
    }

    /// A click on the model view's canvas (not on a handle): the selected
    /// model decides (the ProMP adds a via-point there).
    pub fn click_model(&mut self, at: [f64; 2]) -> bool {
        let panel = crate::models::selected(&self.doc.content().models);
        let Some(Ok(shown)) = self
            .derived
            .model(panel.id())
            .map(|f| f.reproduction.clone())
        else {
            return false;
        };
        self.doc
            .edit(|c| _ = panel.click(&mut c.models, at, &shown))
    }

    /// Where a world point was drawn on the last frame's canvas.
    pub fn world_to_screen(&self, p: [f64; 2]) -> Option<egui::Pos2> {
        self.ui.last_transform.map(|t| t.to_screen(p))
    }

    /// The arm's joint trajectory as CSV (what a real arm would play back).
    pub fn joints_csv(&self) -> Result<String, AppError> {
        match self.derived.arm().map(|a| &a.run) {
            Some(Ok(run)) => Ok(run.writing.commanded.to_csv()),
            Some(Err(e)) => Err(e.clone()),
            None => Err(AppError::Unavailable(
                "open the arm view of a fitted model first",
            )),
        }
    }
}
