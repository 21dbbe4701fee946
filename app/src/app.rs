//! The eframe app: a [`Studio`] plus what only a running window has —
//! persistence (browser local storage or the app's storage file, written on
//! every change), files (dialogs natively, upload/download in the browser,
//! drag-and-drop on both) and PNG export of the window.

use std::sync::{Arc, Mutex};

use crate::session::Session;
use crate::studio::{FileRequest, Notice, Studio};

/// The storage key of the autosaved session.
pub const STORAGE_KEY: &str = "lfd-studio-session";

pub struct StudioApp {
    pub studio: Studio,
    /// Natively: a path prompt for a pending file request.
    #[cfg_attr(target_arch = "wasm32", allow(dead_code))]
    prompt: Option<(FileRequest, String)>,
    screenshot: Arc<Mutex<Option<Arc<egui::ColorImage>>>>,
}

impl StudioApp {
    /// The autosaved session if there is a readable one, else the sample
    /// (or an empty session when `first_start_blank`).
    pub fn new(cc: &eframe::CreationContext<'_>) -> Self {
        Self::new_with(cc, false)
    }

    pub fn new_with(cc: &eframe::CreationContext<'_>, first_start_blank: bool) -> Self {
        let fresh = || {
            if first_start_blank {
                Session::default()
            } else {
                Session::sample()
            }
        };
        let stored = cc.storage.and_then(|s| s.get_string(STORAGE_KEY));
        let (session, notice) = match stored.map(|text| Session::from_json(&text)) {
            Some(Ok(session)) => (session, None),
            Some(Err(e)) => (
                fresh(),
                Some(Notice {
                    text: format!(
                        "the autosaved session could not be read ({e}); opened the sample"
                    ),
                    is_error: true,
                }),
            ),
            None => (fresh(), None),
        };
        let mut studio = Studio::new(session);
        studio.notice = notice;
        if let Some(render_state) = &cc.wgpu_render_state {
            crate::scene3d::install(render_state);
            studio.gpu_scene = true;
        }
        Self::with_studio(studio)
    }

    pub fn with_studio(studio: Studio) -> Self {
        Self {
            studio,
            prompt: None,
            screenshot: Arc::new(Mutex::new(None)),
        }
    }

    fn autosave(&mut self, frame: &mut eframe::Frame) {
        if !self.studio.dirty {
            return;
        }
        if let Some(storage) = frame.storage_mut() {
            storage.set_string(STORAGE_KEY, self.studio.session.to_json());
            storage.flush();
        }
        self.studio.dirty = false;
    }

    /// Files dropped on the window (natively; the page uses its file
    /// picker): sessions (.json) or demonstrations (.csv).
    #[cfg(not(target_arch = "wasm32"))]
    fn dropped_files(&mut self, ctx: &egui::Context) {
        let dropped = ctx.input(|i| i.raw.dropped_files.clone());
        for file in dropped {
            let name = file.path().display().to_string();
            match file.bytes() {
                Ok(bytes) => self.open_text(&name, &String::from_utf8_lossy(&bytes)),
                Err(e) => self.error(format!("cannot read {name}: {e}")),
            }
        }
    }

    #[cfg(target_arch = "wasm32")]
    fn dropped_files(&mut self, _ctx: &egui::Context) {}

    /// Opens a file's text: a CSV of demos or a session.
    pub fn open_text(&mut self, name: &str, text: &str) {
        if name.to_lowercase().ends_with(".csv") {
            self.studio.import_csv_text(name, text);
        } else {
            self.studio.open_session_text(name, text);
        }
    }

    fn error(&mut self, text: String) {
        self.studio.notice = Some(Notice {
            text,
            is_error: true,
        });
    }

    fn info(&mut self, text: String) {
        self.studio.notice = Some(Notice {
            text,
            is_error: false,
        });
    }

    fn serve_requests(&mut self, ctx: &egui::Context) {
        for request in std::mem::take(&mut self.studio.requests) {
            match request {
                FileRequest::ExportPng => {
                    let slot = self.screenshot.clone();
                    let repaint = ctx.clone();
                    ctx.request_screenshot(move |image| {
                        if let Ok(mut s) = slot.lock() {
                            *s = Some(image);
                        }
                        repaint.request_repaint();
                    });
                }
                other => self.platform_request(other),
            }
        }
        let shot = self.screenshot.lock().ok().and_then(|mut s| s.take());
        if let Some(image) = shot {
            match encode_png(&image) {
                Ok(bytes) => self.write_file(FileRequest::ExportPng, "lfd-studio.png", &bytes),
                Err(e) => self.error(format!("PNG export failed: {e}")),
            }
        }
    }

    /// The bytes of an export.
    fn export_bytes(&mut self, request: FileRequest) -> Option<Vec<u8>> {
        match request {
            FileRequest::SaveSession => Some(self.studio.session.to_json().into_bytes()),
            FileRequest::ExportCsv => match self.studio.session.export_csv() {
                Ok(text) => Some(text.into_bytes()),
                Err(e) => {
                    self.error(format!("CSV export failed: {e}"));
                    None
                }
            },
            FileRequest::ExportJointsCsv => match self.studio.joints_csv() {
                Ok(text) => Some(text.into_bytes()),
                Err(e) => {
                    self.error(format!("joint CSV export failed: {e}"));
                    None
                }
            },
            _ => None,
        }
    }
}

/// PNG bytes of a screenshot.
pub fn encode_png(image: &egui::ColorImage) -> Result<Vec<u8>, String> {
    let [w, h] = image.size;
    let rgba: Vec<u8> = image.pixels.iter().flat_map(|c| c.to_array()).collect();
    let buffer = image::RgbaImage::from_raw(w as u32, h as u32, rgba).ok_or("bad image size")?;
    let mut bytes = std::io::Cursor::new(Vec::new());
    buffer
        .write_to(&mut bytes, image::ImageFormat::Png)
        .map_err(|e| e.to_string())?;
    Ok(bytes.into_inner())
}

#[cfg(not(target_arch = "wasm32"))]
impl StudioApp {
    fn platform_request(&mut self, request: FileRequest) {
        let default = match request {
            FileRequest::OpenSession | FileRequest::SaveSession => "session.json",
            FileRequest::ImportCsv | FileRequest::ExportCsv => "demos.csv",
            FileRequest::ExportPng => "lfd-studio.png",
            FileRequest::ExportJointsCsv => "joints.csv",
        };
        self.prompt = Some((request, default.to_owned()));
    }

    fn write_file(&mut self, _request: FileRequest, name: &str, bytes: &[u8]) {
        match std::fs::write(name, bytes) {
            Ok(()) => self.info(format!("wrote {name}")),
            Err(e) => self.error(format!("cannot write {name}: {e}")),
        }
    }

    /// The native path prompt (no system dialog dependency needed).
    fn prompt_ui(&mut self, ctx: &egui::Context) {
        let Some((request, mut path)) = self.prompt.take() else {
            return;
        };
        let title = match request {
            FileRequest::OpenSession => "Open session",
            FileRequest::SaveSession => "Save session",
            FileRequest::ImportCsv => "Import CSV",
            FileRequest::ExportCsv => "Export CSV",
            FileRequest::ExportPng => "Export PNG",
            FileRequest::ExportJointsCsv => "Export joints CSV",
        };
        let mut keep = true;
        let mut go = false;
        egui::Window::new(title).collapsible(false).show(ctx, |ui| {
            ui.label("Path (files can also be dropped on the window):");
            let r = ui.text_edit_singleline(&mut path);
            go = r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            ui.horizontal(|ui| {
                go |= ui.button("OK").clicked();
                keep = !ui.button("Cancel").clicked();
            });
        });
        if go {
            match request {
                FileRequest::OpenSession | FileRequest::ImportCsv => {
                    match std::fs::read_to_string(&path) {
                        Ok(text) => {
                            if request == FileRequest::ImportCsv {
                                self.studio.import_csv_text(&path, &text);
                            } else {
                                self.studio.open_session_text(&path, &text);
                            }
                        }
                        Err(e) => self.error(format!("cannot read {path}: {e}")),
                    }
                }
                FileRequest::ExportPng => {}
                _ => {
                    if let Some(bytes) = self.export_bytes(request) {
                        self.write_file(request, &path, &bytes);
                    }
                }
            }
        } else if keep {
            self.prompt = Some((request, path));
        }
    }
}

#[cfg(target_arch = "wasm32")]
impl StudioApp {
    fn platform_request(&mut self, request: FileRequest) {
        match request {
            FileRequest::OpenSession => crate::web::pick_file(".json,application/json"),
            FileRequest::ImportCsv => crate::web::pick_file(".csv,text/csv"),
            FileRequest::SaveSession => {
                if let Some(bytes) = self.export_bytes(request) {
                    self.write_file(request, "session.json", &bytes);
                }
            }
            FileRequest::ExportCsv => {
                if let Some(bytes) = self.export_bytes(request) {
                    self.write_file(request, "demos.csv", &bytes);
                }
            }
            FileRequest::ExportJointsCsv => {
                if let Some(bytes) = self.export_bytes(request) {
                    self.write_file(request, "joints.csv", &bytes);
                }
            }
            FileRequest::ExportPng => {}
        }
    }

    fn write_file(&mut self, request: FileRequest, name: &str, bytes: &[u8]) {
        let mime = match request {
            FileRequest::ExportPng => "image/png",
            FileRequest::ExportCsv | FileRequest::ExportJointsCsv => "text/csv",
            _ => "application/json",
        };
        match crate::web::download(name, mime, bytes) {
            Ok(()) => self.info(format!("downloaded {name}")),
            Err(e) => self.error(format!("download failed: {e}")),
        }
    }

    fn prompt_ui(&mut self, _ctx: &egui::Context) {}
}

impl eframe::App for StudioApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        #[cfg(target_arch = "wasm32")]
        for (name, text) in crate::web::take_opened_files() {
            self.open_text(&name, &text);
        }
        self.studio.ui(ui);
        let ctx = ui.ctx().clone();
        self.dropped_files(&ctx);
        self.serve_requests(&ctx);
        self.prompt_ui(&ctx);
        self.autosave(frame);
        #[cfg(target_arch = "wasm32")]
        crate::web::publish_status(self.studio.status_json());
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        storage.set_string(STORAGE_KEY, self.studio.session.to_json());
    }

    fn persist_egui_memory(&self) -> bool {
        false
    }

    #[cfg(target_arch = "wasm32")]
    fn as_any_mut(&mut self) -> Option<&mut dyn std::any::Any> {
        Some(&mut *self)
    }
}
