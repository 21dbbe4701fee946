//! The arm mode: the selected model (or the written characters) written by
//! the simulated 7-joint Baxter arm — IK, PD dynamics, iterative learning
//! control — in 3D, and its joint angles (Li et al. 2018, Fig. 6). Its
//! content is the arm's settings.

pub mod content;
mod status;
mod view;

pub use view::{arm_mesh, toggle_play, ArmView, JointsView};

use super::{ModeEntry, Sections, StudioMode};
use crate::session::View;
use crate::views::ViewPanel;
pub use status::{status, ArmStatus};

pub static ENTRY: ModeEntry = ModeEntry {
    mode: super::Mode::Arm,
    label: "Arm",
    views: &[View::Arm, View::Joints],
    intro: "A simulated 7-joint Baxter arm writes the selected model: Space plays, drag \
            to orbit, the side panel runs iterative learning control.",
    sections: Sections {
        model: true,
        ..Sections::NONE
    },
    content: &["arm", "view"],
};

/// Playback of the arm view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmPlayback {
    pub playing: bool,
    /// Seconds into the writing; past the end shows the finished page.
    pub time: f64,
}

impl Default for ArmPlayback {
    fn default() -> Self {
        Self {
            playing: false,
            time: f64::INFINITY,
        }
    }
}

/// The arm view's playback (`None` while the mode runs).
pub fn playback(studio: &crate::state::Studio) -> Option<&ArmPlayback> {
    studio.mode_state::<ArmMode>().map(|m| &m.arm.playback)
}

/// The playback to change (Space, a snapshot's time).
pub fn playback_mut(studio: &mut crate::state::Studio) -> Option<&mut ArmPlayback> {
    studio
        .mode_state_mut::<ArmMode>()
        .map(|m| &mut m.arm.playback)
}

#[derive(Default)]
pub struct ArmMode {
    arm: ArmView,
    joints: JointsView,
}

impl StudioMode for ArmMode {
    fn entry(&self) -> &'static ModeEntry {
        &ENTRY
    }

    fn views(&self) -> Vec<&dyn ViewPanel> {
        vec![&self.arm, &self.joints]
    }

    fn view_mut(&mut self, view: View) -> Option<&mut dyn ViewPanel> {
        super::one_view(&mut self.arm, view).or_else(|| super::one_view(&mut self.joints, view))
    }

    mode_as_any!();
}
