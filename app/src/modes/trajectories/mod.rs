//! The trajectories mode: demos of one motion drawn on the canvas, aligned
//! (DTW), a GMM fitted in space-time and reproduced (GMR), and the movement
//! models learned from them (DMP, DMP+GMR, ProMP, keyframes, LPV-DS) —
//! compared, measured against the lecture's table, stepped through EM. Its
//! content is the demos, the fit parameters and the models' settings.

mod compare;
pub mod content;
mod dtw;
mod plots;
mod representations;

pub(crate) use plots::em_plot;
pub use representations::RepresentationRow;

use super::{ModeEntry, Sections, StudioMode};
use crate::session::View;
use crate::views::canvas::CanvasView;
use crate::views::ViewPanel;

pub static ENTRY: ModeEntry = ModeEntry {
    mode: super::Mode::Trajectories,
    label: "Trajectories",
    views: &[
        View::Demos,
        View::Gmm,
        View::Gmr,
        View::Dtw,
        View::Time,
        View::Model,
        View::Dmp,
        View::Keyframes,
        View::Compare,
        View::Representations,
    ],
    intro: "Draw one motion a few times: the demos are aligned (DTW), a GMM is fitted and \
            reproduced (GMR); keys 1–6 pick a model (DMP, ProMP, keyframes…).",
    sections: Sections::ALL,
    content: &["demos", "params", "models"],
};

/// Its views, in the strip's order.
pub struct TrajectoriesMode {
    views: Vec<Box<dyn ViewPanel>>,
}

impl Default for TrajectoriesMode {
    fn default() -> Self {
        let views: Vec<Box<dyn ViewPanel>> = vec![
            Box::new(CanvasView(View::Demos)),
            Box::new(CanvasView(View::Gmm)),
            Box::new(CanvasView(View::Gmr)),
            Box::<dtw::DtwView>::default(),
            Box::new(plots::TimeView),
            Box::new(CanvasView(View::Model)),
            Box::new(plots::DmpView),
            Box::new(CanvasView(View::Keyframes)),
            Box::new(compare::CompareView),
            Box::new(representations::RepresentationsView),
        ];
        Self { views }
    }
}

impl StudioMode for TrajectoriesMode {
    fn entry(&self) -> &'static ModeEntry {
        &ENTRY
    }

    fn views(&self) -> Vec<&dyn ViewPanel> {
        self.views.iter().map(|v| &**v).collect()
    }

    fn view_mut(&mut self, view: View) -> Option<&mut dyn ViewPanel> {
        self.views
            .iter_mut()
            .find(|v| v.view() == view)
            .map(|v| &mut **v as &mut dyn ViewPanel)
    }

    mode_as_any!();
}
