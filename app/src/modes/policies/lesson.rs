//! The guided lesson, a step per click.

pub use super::state::PolicyTool;
use crate::state::Studio;

use super::*;

/// The guided lesson: each step sets the studio up and says what to watch.
pub(super) const LESSON: [(&str, &str); 7] = [
    ("Demonstrate", "The expert drives the sample road once. Its state–action pairs are the whole training set: lateral offset, heading error, curvature ahead → turn rate."),
    ("Clone", "Behavioural cloning: a regressor (LWR) fitted to the teacher's pairs, then driving alone. Watch where it leaves the road — the states there were never demonstrated."),
    ("Why it drifts", "The learner's error on the states it visited itself is many times its error on the teacher's states: the distribution shift (ALVINN's car leaving the road)."),
    ("DAgger", "Three DAgger iterations: the learner drives, the expert labels every state it visited, the data are aggregated, the learner retrained. Compare the curve with BC's at the same number of labels."),
    ("Confidence-based autonomy", "The learner drives while it is confident and asks for a demonstration where it is not; each lap it asks less."),
    ("Mixtures and models", "A mixture of three experts, each trained on a third of the road: gated by the experts' own confidences it leaves the road soon — an expert is sure of a state that looks the same elsewhere on the road — while gated by where the vehicle is it drives much further. A product of experts (GMR × GPR) combines two Gaussian policies in closed form. A forward model x' = f(x, u) learned from the teacher's drive: small error one step ahead, compounding over 40 steps, and larger on the learner's own lap."),
    ("Your turn", "Draw your own road (Draw road), drive it with the pointer, clone, and label the learner's states yourself."),
];

pub(super) fn lesson(ui: &mut egui::Ui, state: &mut PolicyViewState, studio: &mut Studio) {
    ui.heading("Lesson");
    let step = state.lesson.min(LESSON.len() - 1);
    let (title, text) = LESSON[step];
    ui.label(egui::RichText::new(format!("{}. {title}", step + 1)).strong());
    ui.label(text);
    ui.horizontal(|ui| {
        if ui.button("Restart").clicked() {
            state.lesson = 0;
            apply_lesson_step(state, studio, 0);
        }
        if step + 1 < LESSON.len() && ui.button("Next step").clicked() {
            state.lesson = step + 1;
            apply_lesson_step(state, studio, step + 1);
        }
    });
}

/// Sets the studio up for a lesson step: its buttons, queued (they run
/// in order, each after the background work before it).
pub(super) fn queue_lesson_step(state: &mut PolicyViewState, studio: &mut Studio, step: usize) {
    let press = |state: &mut PolicyViewState, actions: &[PolicyAction]| {
        state.waiting.extend(actions.iter().copied());
    };
    match step {
        0 => {
            studio.doc.edit(|c| {
                c.policies = crate::session::PolicySettings::default().into();
            });
            state.compared.clear();
            state.rollout = None;
            state.waiting.clear();
            expert_lap(studio);
        }
        1 | 2 => {
            if state.rollout.is_none() {
                press(state, &[PolicyAction::Clone]);
            }
        }
        3 => press(state, &[PolicyAction::Dagger; 3]),
        4 => press(state, &[PolicyAction::Cba; 2]),
        5 => press(
            state,
            &[
                PolicyAction::Moe,
                PolicyAction::Poe,
                PolicyAction::ForwardModel,
            ],
        ),
        _ => state.tool = PolicyTool::DrawRoad,
    }
}

/// A lesson step, run as far as the background work allows.
pub(super) fn apply_lesson_step(state: &mut PolicyViewState, studio: &mut Studio, step: usize) {
    queue_lesson_step(state, studio, step);
    super::background::run_waiting(state, studio);
}
