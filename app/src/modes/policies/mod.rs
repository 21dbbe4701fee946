//! The Policies mode: a vehicle on a road, a policy cloned from the
//! teacher's state–action pairs, its drift into states the teacher never
//! showed, and the two interactive fixes — DAgger (the scripted expert or
//! the user labels the learner's states) and confidence-based autonomy —
//! compared at equal numbers of expert labels. A guided lesson clicks
//! through it on a projector (presentation: larger text).

mod background;
mod canvas;
pub mod content;
mod lesson;
mod operations;
mod panel;
mod plots;
mod state;
mod status;

use canvas::road_canvas;
use lesson::LESSON;
use operations::cba_frame;
pub use operations::{
    dagger_iterations, expert_lap, fitted, PolicyAction, FORWARD_HORIZON, MIXTURE_PARTS,
};
use panel::controls;
use plots::panels;
pub use status::{road_to_screen, status, PolicyStatus};

use lfd_core::policy::{Pose, Task};

use super::{ModeEntry, Sections, StudioMode};
use crate::derived::Needs;
use crate::state::Studio;
use crate::views::{View, ViewPanel};
pub use state::{
    CbaSession, Compared, Driving, ForwardErrors, Labelling, PolicyTool, PolicyViewState,
};

/// The steering a pointer gives: twice the angle from the vehicle's
/// heading to the pointer, clamped to the vehicle's limit.
pub fn steering(task: &Task, pose: Pose, target: [f64; 2]) -> f64 {
    let bearing = (target[1] - pose.y).atan2(target[0] - pose.x);
    let angle = lfd_core::policy::road::wrap_angle(bearing - pose.heading);
    (2.0 * angle).clamp(-task.vehicle.max_turn_rate, task.vehicle.max_turn_rate)
}

pub static ENTRY: ModeEntry = ModeEntry {
    mode: super::Mode::Policies,
    label: "Policies",
    views: &[View::Policies],
    intro: "Drive a lap (or let the expert), clone it and watch the learner drift off the \
            road, then teach it back with DAgger or CBA — you are the teacher.",
    sections: Sections::NONE,
    content: &["policies", "policy"],
};

#[derive(Default)]
pub struct PoliciesMode {
    pub view: PoliciesView,
}

impl StudioMode for PoliciesMode {
    one_view_mode!(view);
}

/// The view and its state: the tool, a person driving or labelling, the
/// last rollouts and the comparison, the lesson's step.
#[derive(Default)]
pub struct PoliciesView {
    pub state: PolicyViewState,
}

/// The mode's state (`None` while the mode runs).
pub fn state(studio: &Studio) -> Option<&PolicyViewState> {
    studio.mode_state::<PoliciesMode>().map(|m| &m.view.state)
}

/// The mode's state to change (a test's tool, a lesson step).
pub fn state_mut(studio: &mut Studio) -> Option<&mut PolicyViewState> {
    studio
        .mode_state_mut::<PoliciesMode>()
        .map(|m| &mut m.view.state)
}

/// Runs `operation` on the mode's state and the studio (`None` while the
/// mode runs: its own view calls the operations directly).
fn with_state<R>(
    studio: &mut Studio,
    operation: impl FnOnce(&mut PolicyViewState, &mut Studio) -> R,
) -> Option<R> {
    studio.with::<PoliciesMode, R>(|mode, studio| operation(&mut mode.view.state, studio))
}

/// A button of the mode by its name in the page (`expert-lap`, `dagger`…):
/// what the page's JS API, the fuzzer and the tests press.
pub fn action(studio: &mut Studio, name: &str) -> Result<(), crate::error::AppError> {
    with_state(studio, |state, studio| {
        operations::action(state, studio, name)
    })
    .unwrap_or(Err(crate::error::AppError::Unavailable(
        "the Policies mode is busy",
    )))
}

/// The learner alone for a lap, measured, under `method`'s name.
pub fn roll_out(studio: &mut Studio, method: &'static str) {
    with_state(studio, |state, studio| {
        background::roll_out(state, studio, method);
    });
}

/// One DAgger iteration (the scripted expert labels the learner's states).
pub fn dagger_step(studio: &mut Studio) {
    with_state(studio, background::dagger_step);
}

/// The lesson at `step` (what its button does).
pub fn apply_lesson_step(studio: &mut Studio, step: usize) {
    with_state(studio, |state, studio| {
        lesson::apply_lesson_step(state, studio, step);
    });
}

/// A CBA lap taught by the user: the learner drives, asks when unsure.
pub fn start_cba_with_user(studio: &mut Studio) {
    with_state(studio, operations::start_cba_with_user);
}

/// The user labels the learner's last lap (DAgger with the user as the
/// expert).
pub fn start_labelling(studio: &mut Studio) {
    with_state(studio, operations::start_labelling);
}

pub fn finish_labelling(studio: &mut Studio) {
    with_state(studio, operations::finish_labelling);
}

/// The user drives a lap (a demonstration).
pub fn start_driving(studio: &mut Studio) {
    with_state(studio, operations::start_driving);
}

pub fn stop_driving(studio: &mut Studio) {
    with_state(studio, operations::stop_driving);
}

/// While background work runs (the learner's fit, a DAgger iteration):
/// what it is, how long it has taken, what waits for it, and Cancel; once
/// a fit was stopped, a button that fits again.
fn fit_bar(ui: &mut egui::Ui, state: &mut PolicyViewState, studio: &mut Studio) {
    let jobs = &studio.derived.jobs;
    let running = [
        (crate::jobs::Slot::PolicyFit, "fitting the learner"),
        (crate::jobs::Slot::Dagger, "a DAgger iteration"),
        (crate::jobs::Slot::Cba, "a CBA lap"),
        (crate::jobs::Slot::Lap, "the learner's lap"),
    ]
    .into_iter()
    .find_map(|(slot, what)| jobs.pending(slot).map(|p| (what, p.started, p.progress)));
    if let Some((what, since, progress)) = running {
        let waiting: Vec<&str> = state.waiting.iter().map(|a| a.name()).collect();
        let then = match waiting.is_empty() {
            true => String::new(),
            false => format!(" — then {}", waiting.join(", ")),
        };
        let text = format!(
            "{what} in the background: {:.1} s{then}",
            crate::platform::clock() - since
        );
        crate::views::progress_line(ui, progress, text, |ui| {
            if ui.button("Cancel").clicked() {
                background::cancel_fit(state, studio);
            }
        });
    } else if studio.derived.policy.cancelled() {
        ui.horizontal(|ui| {
            ui.label("The learner's fit was stopped.");
            if ui.button("Fit it").clicked() {
                studio.derived.policy.retry();
                let _ = fitted(studio);
            }
        });
    }
}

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

    fn empty_state(&self, studio: &Studio) -> Option<crate::views::EmptyState> {
        studio
            .doc
            .content()
            .policies
            .teacher
            .is_empty()
            .then_some(crate::views::EmptyState::above(
                "Drive a lap: press “Drive a lap yourself” and steer with the pointer, or press \
             “The expert drives a lap”.",
            ))
    }

    fn needs(&self) -> Needs {
        Needs::FIT
    }

    fn show(&mut self, ui: &mut egui::Ui, studio: &mut Studio) {
        background::run_waiting(&mut self.state, studio);
        fit_bar(ui, &mut self.state, studio);
        let task = studio.doc.content().policies.task();
        let height = ui.available_height();
        let width = ui.available_width();
        if width < NARROW_BELOW {
            // Narrow (a small window beside the side panel): the road on
            // top, the plots beneath it, scrolling, their text wrapped.
            road_canvas(ui, &mut self.state, studio, &task, height * 0.5);
            egui::ScrollArea::vertical()
                .id_salt("policy panels")
                .show(ui, |ui| {
                    panels(ui, &mut self.state, studio, &task, height * 0.5);
                });
            return;
        }
        ui.horizontal_top(|ui| {
            ui.vertical(|ui| {
                ui.set_width(width * 0.55);
                road_canvas(ui, &mut self.state, studio, &task, height);
            });
            ui.vertical(|ui| {
                egui::ScrollArea::both()
                    .id_salt("policy panels")
                    .show(ui, |ui| panels(ui, &mut self.state, studio, &task, height));
            });
        });
    }

    fn controls(&mut self, ui: &mut egui::Ui, studio: &mut Studio) {
        controls(ui, &mut self.state, studio);
    }
}
