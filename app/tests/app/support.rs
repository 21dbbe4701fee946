//! What the UI tests share: the studio in a kittest harness, its status.
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

use egui::Vec2;
use egui_kittest::Harness;
use lfd_studio::{Session, Studio, View};

/// The whole studio UI on `session` at `size` (the HUD hidden so frame
/// times do not change the pictures), after `warm_up` frames.
pub fn harness(session: Session, size: Vec2, warm_up: usize) -> Harness<'static, Studio> {
    let mut studio = Studio::new(session);
    studio.ui.show_hud = false;
    let mut h = Harness::builder()
        .with_size(size)
        .build_ui_state(|ui, studio: &mut Studio| studio.ui(ui), studio);
    h.run_steps(warm_up);
    h
}

/// [`harness`] showing `view` after `then` more frames.
pub fn harness_on(
    session: Session,
    size: Vec2,
    view: View,
    then: usize,
) -> Harness<'static, Studio> {
    let mut h = harness(session, size, 2);
    h.state_mut().show_view(view);
    h.run_steps(then);
    h
}

/// The status as the page's hook reads it (JSON).
pub fn status(h: &Harness<'static, Studio>) -> serde_json::Value {
    serde_json::from_str(&h.state().status().to_json()).unwrap()
}
