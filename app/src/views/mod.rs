//! What the modes' views share: the [`ViewPanel`] interface and the
//! [`EmptyState`] words (defined beside the studio's state, which holds the
//! views), and the drawing plane ([`canvas`]) that the trajectories' five
//! canvas views and the characters view draw on. Each view lives in its
//! mode's folder (`crate::modes`), which holds it with its state.

pub mod canvas;

use crate::state::Studio;

pub use crate::session::View;
pub use crate::state::mode::{EmptyState, ViewPanel};

/// Whether the session has no demonstrations. A stroke being drawn does
/// not count: a hint above a view stays until the pen is lifted, so the
/// view does not move (and lose the drag) under the pen.
pub fn no_demos(studio: &Studio) -> bool {
    studio.doc.content().demos.is_empty()
}

/// A line for work under way: a spinner, its progress bar (0…1) and what
/// it is; `then` adds to the line (a Cancel). It repaints while shown.
pub fn progress_line<R>(
    ui: &mut egui::Ui,
    progress: f64,
    text: String,
    then: impl FnOnce(&mut egui::Ui) -> R,
) -> R {
    ui.ctx().request_repaint();
    ui.horizontal(|ui| {
        ui.spinner();
        ui.add(
            egui::ProgressBar::new(progress as f32)
                .desired_width(80.0)
                .show_percentage(),
        );
        ui.label(text);
        then(ui)
    })
    .inner
}
