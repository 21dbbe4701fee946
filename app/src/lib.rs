//! `lfd-studio`: the egui/eframe front end of lfd-studio. The only crate that
//! knows egui; every algorithm comes from `lfd-core`.
//!
//! - [`session`]: the versioned session format (demos, parameters, view).
//! - [`fit`]: the refit loop (preview while drawing, full on pen-up).
//! - [`models`]: DMP, DMP+GMR and ProMP on the same aligned demos.
//! - [`paint`]: painting a session on the drawing plane — shared by the
//!   window, the web page and the headless renderer.
//! - [`plots`]: time plots, the DTW matrix, EM's log-likelihood.
//! - [`arm_view`]: the arm writing the model: 3D view, joint plots, ILC.
//! - [`scene3d`]: the wgpu paint-callback renderer of the 3D view.
//! - [`studio`]: the platform-independent UI state and widgets.
//! - [`app`]: the eframe app (persistence, files, PNG export).
//! - `render` (native): headless offscreen rendering with wgpu.
//! - `web` (wasm32): the browser entry and its JS hooks.

pub mod app;
pub mod arm_view;
pub mod fit;
pub mod models;
pub mod paint;
pub mod plots;
#[cfg(not(target_arch = "wasm32"))]
pub mod render;
pub mod scene3d;
pub mod session;
pub mod studio;
#[cfg(target_arch = "wasm32")]
pub mod web;

pub use app::StudioApp;
pub use session::{Session, View};
pub use studio::Studio;
