//! Headless rendering: a session's view drawn offscreen with wgpu (Mesa
//! lavapipe on a machine without a GPU) through the same [`Studio::view_ui`]
//! the window uses. Deterministic bytes for regression images.

use crate::error::AppError;
use crate::session::{Session, View};
use crate::studio::Studio;

/// A studio for `session` as the headless renderer shows it (no timing HUD,
/// whose numbers differ run to run).
pub fn headless_studio(session: Session) -> Studio {
    let mut studio = Studio::new(session);
    studio.ui.show_hud = false;
    studio
}

/// A harness drawing one view of `studio`, `size` logical points, on wgpu
/// (the predictable renderer options of kittest's default, with the 3D
/// view's pipelines installed).
pub fn view_harness<'a>(
    studio: Studio,
    view: View,
    size: [f32; 2],
) -> egui_kittest::Harness<'a, Studio> {
    gpu_harness(studio, size, move |ui, studio| {
        egui::CentralPanel::default_margins().show(ui, |ui| studio.view_ui(ui, view));
    })
}

/// A harness drawing the whole studio (toolbar, side panel, the view
/// shown), as [`view_harness`] draws one view.
pub fn studio_harness<'a>(studio: Studio, size: [f32; 2]) -> egui_kittest::Harness<'a, Studio> {
    gpu_harness(studio, size, |ui, studio| studio.ui(ui))
}

fn gpu_harness<'a>(
    mut studio: Studio,
    size: [f32; 2],
    draw: impl FnMut(&mut egui::Ui, &mut Studio) + 'a,
) -> egui_kittest::Harness<'a, Studio> {
    let render_state = egui_kittest::wgpu::create_render_state(
        egui_kittest::wgpu::default_wgpu_setup(),
        eframe::egui_wgpu::RendererOptions::PREDICTABLE,
    );
    studio.ui.gpu_scene = Some(crate::scene3d::install(&render_state));
    studio.ui.tube_layer = crate::tube_layer::install(&render_state);
    studio.ui.ellipse_layer = crate::ellipse_layer::install(&render_state);
    egui_kittest::Harness::builder()
        .with_size(egui::Vec2::new(size[0], size[1]))
        .renderer(egui_kittest::wgpu::WgpuTestRenderer::from_render_state(
            render_state,
        ))
        .build_ui_state(draw, studio)
}

/// Renders `view` of `session` at `size` pixels.
pub fn render_view(
    session: Session,
    view: View,
    size: [u32; 2],
) -> Result<image::RgbaImage, AppError> {
    render_studio(headless_studio(session), view, size)
}

/// Renders `view` of a studio as it stands (e.g. after commands ran).
pub fn render_studio(
    studio: Studio,
    view: View,
    size: [u32; 2],
) -> Result<image::RgbaImage, AppError> {
    let mut harness = view_harness(studio, view, [size[0] as f32, size[1] as f32]);
    // A few frames: the first lays out, later ones settle plot bounds.
    harness.run_steps(4);
    harness
        .render()
        .map_err(|e| AppError::io("cannot render", view.name(), e))
}
