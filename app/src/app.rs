//! The eframe app: a [`Studio`] plus what only a running window has —
//! persistence (the browser's local storage or the app's storage file,
//! written whenever the session changed), files through the [`Platform`]
//! interface (native path prompt or browser picker and downloads), PNG
//! export of the window and the status hook.

use std::sync::{Arc, Mutex};

use crate::error::AppError;
use crate::platform::{FileRequest, Notice, Platform, PlatformEvent};
use crate::session::{Session, ViewState};
use crate::studio::Studio;

/// The storage key of the autosaved session.
pub const STORAGE_KEY: &str = "lfd-studio-session";

pub struct StudioApp {
    pub studio: Studio,
    platform: Box<dyn Platform>,
    screenshot: Arc<Mutex<Option<Arc<egui::ColorImage>>>>,
    /// What the last autosave held: the document's revision and the view.
    autosaved: Option<(u64, ViewState)>,
}

impl StudioApp {
    /// The autosaved session if there is a readable one, else the sample
    /// (or an empty session when `first_start_blank`).
    pub fn new(
        cc: &eframe::CreationContext<'_>,
        platform: Box<dyn Platform>,
        first_start_blank: bool,
    ) -> Self {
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
                Some(Notice::error(format!(
                    "the autosaved session could not be read ({e}); opened the sample"
                ))),
            ),
            None => (fresh(), None),
        };
        let mut studio = Studio::new(session);
        studio.ui.notice = notice;
        if let Some(render_state) = &cc.wgpu_render_state {
            crate::scene3d::install(render_state);
            studio.ui.gpu_scene = true;
        }
        Self::with_studio(studio, platform)
    }

    pub fn with_studio(studio: Studio, platform: Box<dyn Platform>) -> Self {
        let autosaved = Some((studio.doc.revision(), studio.ui.view.clone()));
        Self {
            studio,
            platform,
            screenshot: Arc::new(Mutex::new(None)),
            autosaved,
        }
    }

    fn autosave(&mut self, frame: &mut eframe::Frame) {
        let now = (self.studio.doc.revision(), self.studio.ui.view.clone());
        if self.autosaved.as_ref() == Some(&now) {
            return;
        }
        if let Some(storage) = frame.storage_mut() {
            storage.set_string(STORAGE_KEY, self.studio.session().to_json());
            storage.flush();
        }
        self.autosaved = Some(now);
    }

    fn serve_requests(&mut self, ctx: &egui::Context) {
        for request in std::mem::take(&mut self.studio.ui.requests) {
            match request {
                FileRequest::OpenSession | FileRequest::ImportCsv => {
                    self.platform.pick_file(request);
                }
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
                _ => match self.export_bytes(request) {
                    Ok(bytes) => {
                        if request == FileRequest::SaveSession {
                            self.studio.doc.mark_saved();
                        }
                        self.platform
                            .offer_file(request, request.default_name(), bytes);
                    }
                    Err(e) => self.studio.ui.notice = Some(Notice::error(e.to_string())),
                },
            }
        }
        let shot = self.screenshot.lock().ok().and_then(|mut s| s.take());
        if let Some(image) = shot {
            match encode_png(&image) {
                Ok(bytes) => {
                    let request = FileRequest::ExportPng;
                    self.platform
                        .offer_file(request, request.default_name(), bytes);
                }
                Err(e) => self.studio.ui.notice = Some(Notice::error(e.to_string())),
            }
        }
    }

    /// The bytes of an export.
    fn export_bytes(&self, request: FileRequest) -> Result<Vec<u8>, AppError> {
        Ok(match request {
            FileRequest::ExportCsv => self.studio.content().export_csv()?.into_bytes(),
            FileRequest::ExportJointsCsv => self.studio.joints_csv()?.into_bytes(),
            _ => self.studio.session().to_json().into_bytes(),
        })
    }

    fn platform_events(&mut self) {
        for event in self.platform.take_events() {
            match event {
                PlatformEvent::Opened { name, text } => self.studio.open_text(&name, &text),
                PlatformEvent::Notice(notice) => self.studio.ui.notice = Some(notice),
            }
        }
    }
}

/// PNG bytes of a screenshot.
pub fn encode_png(image: &egui::ColorImage) -> Result<Vec<u8>, AppError> {
    let png_error = |e: &dyn std::fmt::Display| AppError::io("cannot encode", "the PNG", e);
    let [w, h] = image.size;
    let rgba: Vec<u8> = image.pixels.iter().flat_map(|c| c.to_array()).collect();
    let buffer = image::RgbaImage::from_raw(w as u32, h as u32, rgba)
        .ok_or_else(|| png_error(&"the image size does not match its pixels"))?;
    let mut bytes = std::io::Cursor::new(Vec::new());
    buffer
        .write_to(&mut bytes, image::ImageFormat::Png)
        .map_err(|e| png_error(&e))?;
    Ok(bytes.into_inner())
}

impl eframe::App for StudioApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        self.platform_events();
        self.studio.ui(ui);
        let ctx = ui.ctx().clone();
        self.platform.ui(&ctx);
        self.serve_requests(&ctx);
        self.autosave(frame);
        self.platform.publish_status(self.studio.status().to_json());
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        storage.set_string(STORAGE_KEY, self.studio.session().to_json());
    }

    fn persist_egui_memory(&self) -> bool {
        false
    }

    #[cfg(target_arch = "wasm32")]
    fn as_any_mut(&mut self) -> Option<&mut dyn std::any::Any> {
        Some(&mut *self)
    }
}
