//! The Policies mode: a vehicle on a road, a policy cloned from the
//! teacher's state–action pairs, its drift into states the teacher never
//! showed, and the two interactive fixes — DAgger (the scripted expert or
//! the user labels the learner's states) and confidence-based autonomy —
//! compared at equal numbers of expert labels. A guided lesson clicks
//! through it on a projector (presentation: larger text).

mod canvas;
mod lesson;
mod operations;
mod panel;
mod plots;
mod status;

use canvas::road_canvas;
pub use lesson::*;
pub use operations::*;
use panel::controls;
use plots::panels;
pub use status::*;

use lfd_core::policy::{Pose, Task};

use super::{View, ViewPanel};
use crate::derived::Needs;
use crate::state::Studio;
pub use crate::view_state::{
    CbaSession, Compared, Driving, ForwardErrors, Labelling, PolicyTool, PolicyViewState,
};

/// The steering a pointer gives: twice the angle from the vehicle's
/// heading to the pointer, clamped to the vehicle's limit.
pub fn steering(task: &Task, pose: Pose, target: [f64; 2]) -> f64 {
    let bearing = (target[1] - pose.y).atan2(target[0] - pose.x);
    let angle = lfd_core::policy::road::wrap_angle(bearing - pose.heading);
    (2.0 * angle).clamp(-task.vehicle.max_turn_rate, task.vehicle.max_turn_rate)
}

pub struct PoliciesView;

/// Below this width (points) the road and the plots are stacked.
const NARROW_BELOW: f32 = 640.0;

impl ViewPanel for PoliciesView {
    fn view(&self) -> View {
        View::Policies
    }

    fn label(&self) -> &'static str {
        "Policies"
    }

    fn key(&self) -> Option<egui::Key> {
        Some(egui::Key::P)
    }

    fn empty_state(&self, studio: &Studio) -> Option<super::EmptyState> {
        studio
            .doc
            .content()
            .policies
            .teacher
            .is_empty()
            .then_some(super::EmptyState::above(
                "Drive a lap: press “Drive a lap yourself” and steer with the pointer, or press \
             “The expert drives a lap”.",
            ))
    }

    fn needs(&self) -> Needs {
        Needs::FIT
    }

    fn show(&self, ui: &mut egui::Ui, studio: &mut Studio) {
        let task = studio.doc.content().policies.task();
        let height = ui.available_height();
        let width = ui.available_width();
        if width < NARROW_BELOW {
            // Narrow (a small window beside the side panel): the road on
            // top, the plots beneath it, scrolling, their text wrapped.
            road_canvas(ui, studio, &task, height * 0.5);
            egui::ScrollArea::vertical()
                .id_salt("policy panels")
                .show(ui, |ui| panels(ui, studio, &task, height * 0.5));
            return;
        }
        ui.horizontal_top(|ui| {
            ui.vertical(|ui| {
                ui.set_width(width * 0.55);
                road_canvas(ui, studio, &task, height);
            });
            ui.vertical(|ui| {
                egui::ScrollArea::both()
                    .id_salt("policy panels")
                    .show(ui, |ui| panels(ui, studio, &task, height));
            });
        });
    }

    fn controls(&self, ui: &mut egui::Ui, studio: &mut Studio) {
        controls(ui, studio);
    }
}
