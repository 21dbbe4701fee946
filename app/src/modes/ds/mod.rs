//! The stable-DS mode: a dynamical system learned from the demos, stable
//! at their end (LPV-DS from the model registry, SEDS fitted on demand),
//! its field, rollouts from a click, pushes and a draggable attractor. Its
//! content is the LPV-DS settings (in the models' section) and the view.

mod state;
mod view;

pub use view::{
    shown_field, status, DsDrag, DsMethod, DsRollout, DsStatus, DsView, DsViewState, RolloutSpeed,
    ShownField, MAX_ROLLOUT_STEPS, ROLLOUT_SPEEDS, STEPS_PER_DURATION, STEPS_PER_FRAME,
};

use super::{ModeEntry, Sections, StudioMode};
use crate::session::View;

pub static ENTRY: ModeEntry = ModeEntry {
    mode: super::Mode::Ds,
    label: "Stable DS",
    views: &[View::Ds],
    intro: "A dynamical system learned from the demos, stable at their end: click to roll \
            out from anywhere, drag the moving point to push it, drag the attractor.",
    sections: Sections {
        demos: true,
        ..Sections::NONE
    },
    content: &["models", "view"],
};

#[derive(Default)]
pub struct DsMode {
    pub view: DsView,
}

/// The view's state (`None` while the mode runs).
pub fn state(studio: &crate::state::Studio) -> Option<&DsViewState> {
    studio.mode_state::<DsMode>().map(|m| &m.view.state)
}

/// The view's state to change (a test's method or speed).
pub fn state_mut(studio: &mut crate::state::Studio) -> Option<&mut DsViewState> {
    studio.mode_state_mut::<DsMode>().map(|m| &mut m.view.state)
}

impl StudioMode for DsMode {
    one_view_mode!(view);
}
