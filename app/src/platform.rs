//! What only a running app's platform can do, behind one interface the app
//! calls: let the user pick a file, offer a file for saving, report what
//! happened (files opened, messages), publish the status for tests and
//! tooling, and a clock. Natively [`NativePlatform`] (a path prompt, files
//! dropped on the window); in the browser `web::WebPlatform` (file picker,
//! downloads, the JS status hook).

use crate::error::AppError;

/// Something the user asked to do with files.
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

impl FileRequest {
    /// The file name offered by default.
    pub fn default_name(self) -> &'static str {
        match self {
            Self::OpenSession | Self::SaveSession => "session.json",
            Self::ImportCsv | Self::ExportCsv => "demos.csv",
            Self::ExportPng => "lfd-studio.png",
            Self::ExportJointsCsv => "joints.csv",
        }
    }

    pub fn mime(self) -> &'static str {
        match self {
            Self::ExportPng => "image/png",
            Self::ImportCsv | Self::ExportCsv | Self::ExportJointsCsv => "text/csv",
            Self::OpenSession | Self::SaveSession => "application/json",
        }
    }

    pub fn title(self) -> &'static str {
        match self {
            Self::OpenSession => "Open session",
            Self::SaveSession => "Save session",
            Self::ImportCsv => "Import CSV",
            Self::ExportCsv => "Export CSV",
            Self::ExportPng => "Export PNG",
            Self::ExportJointsCsv => "Export joints CSV",
        }
    }
}

/// A message shown above the canvas.
#[derive(Clone, Debug, PartialEq)]
pub struct Notice {
    pub text: String,
    pub is_error: bool,
}

impl Notice {
    pub fn info(text: impl Into<String>) -> Self {
        Self {
            text: text.into(),
            is_error: false,
        }
    }

    pub fn error(text: impl Into<String>) -> Self {
        Self {
            text: text.into(),
            is_error: true,
        }
    }
}

/// What the platform reports back to the app.
#[derive(Clone, Debug, PartialEq)]
pub enum PlatformEvent {
    /// The user opened (or dropped) a file: a session or a CSV of demos.
    Opened {
        name: String,
        text: String,
    },
    Notice(Notice),
}

/// The platform interface `StudioApp` calls.
pub trait Platform {
    /// Lets the user choose a file for `request` (open or import); its text
    /// arrives later as [`PlatformEvent::Opened`].
    fn pick_file(&mut self, request: FileRequest);
    /// Offers `bytes` to the user under `name` (a download, a path prompt).
    fn offer_file(&mut self, request: FileRequest, name: &str, bytes: Vec<u8>);
    /// What happened since the last call.
    fn take_events(&mut self) -> Vec<PlatformEvent>;
    /// The studio's status as JSON, for tests and tooling.
    fn publish_status(&mut self, status_json: String);
    /// Stores the autosave in the platform's own storage and says whether
    /// it was stored (`None`: the platform has none; the app then uses
    /// eframe's storage). The previous autosave is kept beside it.
    fn autosave(&mut self, _key: &str, _text: &str) -> Option<Result<(), AppError>> {
        None
    }
    /// The platform's own UI over the app (the native path prompt), and
    /// input only the platform sees (files dropped on the window).
    fn ui(&mut self, ctx: &egui::Context);
}

/// Seconds from an arbitrary origin: `Instant` natively, `performance.now()`
/// in the browser (where `std::time::Instant` does not exist).
pub fn clock() -> f64 {
    #[cfg(target_arch = "wasm32")]
    {
        web_sys::window()
            .and_then(|w| w.performance())
            .map_or(0.0, |p| p.now() / 1000.0)
    }
    #[cfg(not(target_arch = "wasm32"))]
    {
        use std::sync::OnceLock;
        static START: OnceLock<std::time::Instant> = OnceLock::new();
        START
            .get_or_init(std::time::Instant::now)
            .elapsed()
            .as_secs_f64()
    }
}

/// The desktop: a path prompt for opening and saving (no system dialog
/// dependency), files dropped on the window, the status kept for tests.
#[cfg(not(target_arch = "wasm32"))]
#[derive(Default)]
pub struct NativePlatform {
    prompt: Option<Prompt>,
    events: Vec<PlatformEvent>,
    /// The last published status (what `lfdStatus` is in the page).
    pub status: String,
}

#[cfg(not(target_arch = "wasm32"))]
struct Prompt {
    request: FileRequest,
    path: String,
    /// What to write, for a save.
    bytes: Option<Vec<u8>>,
}

#[cfg(not(target_arch = "wasm32"))]
impl NativePlatform {
    fn open_path(&mut self, path: &str) {
        match std::fs::read(path) {
            Ok(bytes) => self.events.push(PlatformEvent::Opened {
                name: path.to_owned(),
                text: String::from_utf8_lossy(&bytes).into_owned(),
            }),
            Err(e) => self.events.push(PlatformEvent::Notice(Notice::error(
                AppError::io("cannot read", path, e).to_string(),
            ))),
        }
    }

    fn write_path(&mut self, path: &str, bytes: &[u8]) {
        let notice = match std::fs::write(path, bytes) {
            Ok(()) => Notice::info(format!("wrote {path}")),
            Err(e) => Notice::error(AppError::io("cannot write", path, e).to_string()),
        };
        self.events.push(PlatformEvent::Notice(notice));
    }
}

#[cfg(not(target_arch = "wasm32"))]
impl Platform for NativePlatform {
    fn pick_file(&mut self, request: FileRequest) {
        self.prompt = Some(Prompt {
            request,
            path: request.default_name().to_owned(),
            bytes: None,
        });
    }

    fn offer_file(&mut self, request: FileRequest, name: &str, bytes: Vec<u8>) {
        self.prompt = Some(Prompt {
            request,
            path: name.to_owned(),
            bytes: Some(bytes),
        });
    }

    fn take_events(&mut self) -> Vec<PlatformEvent> {
        std::mem::take(&mut self.events)
    }

    fn publish_status(&mut self, status_json: String) {
        self.status = status_json;
    }

    fn ui(&mut self, ctx: &egui::Context) {
        for file in ctx.input(|i| i.raw.dropped_files.clone()) {
            let name = file.path().display().to_string();
            let event = match file.bytes() {
                Ok(bytes) => PlatformEvent::Opened {
                    name,
                    text: String::from_utf8_lossy(&bytes).into_owned(),
                },
                Err(e) => PlatformEvent::Notice(Notice::error(
                    AppError::io("cannot read", &name, e).to_string(),
                )),
            };
            self.events.push(event);
        }
        let Some(mut prompt) = self.prompt.take() else {
            return;
        };
        let mut keep = true;
        let mut go = false;
        egui::Window::new(prompt.request.title())
            .collapsible(false)
            .show(ctx, |ui| {
                ui.label("Path (files can also be dropped on the window):");
                let r = ui.text_edit_singleline(&mut prompt.path);
                go = r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
                ui.horizontal(|ui| {
                    go |= ui.button("OK").clicked();
                    keep = !ui.button("Cancel").clicked();
                });
            });
        if go {
            match &prompt.bytes {
                Some(bytes) => self.write_path(&prompt.path, bytes),
                None => self.open_path(&prompt.path),
            }
        } else if keep {
            self.prompt = Some(prompt);
        }
    }
}
