//! The studio's views, in one registry ([`VIEWS`]): the tab bar, the key
//! bindings, the CLI's `--view` values, the headless renderer and the
//! snapshot tests all iterate it (as egui's demo library lists its demos
//! once). A view says what it needs computed ([`Needs`]) and shows itself.
//!
//! Adding a view: a variant of [`View`] (its saved name), a file here
//! implementing [`ViewPanel`], and one line in [`VIEWS`].

mod arm;
mod canvas;
mod characters;
mod compare;
pub mod ds;
mod dtw;
mod plots;
pub mod policies;
pub mod representations;

use crate::derived::Needs;
use crate::state::Studio;

pub use crate::derived::RepresentationCache;
pub use crate::session::View;
pub use arm::{arm_mesh, toggle_play};
pub use ds::{DsDrag, DsMethod, DsRollout, DsStatus, DsViewState, RolloutSpeed, ROLLOUT_SPEEDS};
pub use policies::{PolicyStatus, PolicyTool, PolicyViewState};
pub use representations::RepresentationRow;

/// One view of the studio.
pub trait ViewPanel: Sync {
    fn view(&self) -> View;
    /// The tab's label.
    fn label(&self) -> &'static str;
    /// The key that opens it, if any.
    fn key(&self) -> Option<egui::Key> {
        None
    }
    /// What must be computed for it.
    fn needs(&self) -> Needs {
        Needs::FIT
    }
    /// Shows the view in the space given (the headless renderer calls this).
    fn show(&self, ui: &mut egui::Ui, studio: &mut Studio);
    /// Its section of the side panel, if it has one.
    fn controls(&self, _ui: &mut egui::Ui, _studio: &mut Studio) {}
    /// What to do, when the view has nothing to show yet ("draw a
    /// stroke", "teach 木", "drive a lap").
    fn empty_state(&self, _studio: &Studio) -> Option<EmptyState> {
        None
    }
}

/// A view's words for when it has nothing to show.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EmptyState {
    pub text: &'static str,
    /// Over the middle of the view (a canvas waiting for strokes: the
    /// words take no room, so the canvas does not move when they go)
    /// rather than in a line above it.
    pub over_content: bool,
}

impl EmptyState {
    pub const fn above(text: &'static str) -> Self {
        Self {
            text,
            over_content: false,
        }
    }

    pub const fn over(text: &'static str) -> Self {
        Self {
            text,
            over_content: true,
        }
    }
}

/// Whether the session has no demonstrations. A stroke being drawn does
/// not count: a hint above a view stays until the pen is lifted, so the
/// view does not move (and lose the drag) under the pen.
fn no_demos(studio: &Studio) -> bool {
    studio.doc.content().demos.is_empty()
}

/// Every view, in the order of the tab bar.
pub static VIEWS: &[&dyn ViewPanel] = &[
    &canvas::CanvasView(View::Demos),
    &canvas::CanvasView(View::Gmm),
    &canvas::CanvasView(View::Gmr),
    &dtw::DtwView,
    &plots::TimeView,
    &canvas::CanvasView(View::Model),
    &plots::DmpView,
    &compare::CompareView,
    &arm::ArmView,
    &arm::JointsView,
    &characters::CharactersView,
    &ds::DsView,
    &canvas::CanvasView(View::Keyframes),
    &representations::RepresentationsView,
    &policies::PoliciesView,
];

/// The registry entry of `view`.
pub fn panel(view: View) -> &'static dyn ViewPanel {
    VIEWS
        .iter()
        .copied()
        .find(|p| p.view() == view)
        .unwrap_or(VIEWS[0])
}

pub(crate) use plots::em_plot;
