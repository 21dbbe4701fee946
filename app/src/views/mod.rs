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
