//! The side panel: the learner, the data, the interactive methods.

use lfd_core::policy::{BetaSchedule, Learner, PolicyData};

pub use super::state::PolicyTool;
use crate::state::Studio;

use super::*;

pub(super) fn controls(ui: &mut egui::Ui, state: &mut PolicyViewState, studio: &mut Studio) {
    ui.horizontal(|ui| {
        ui.selectable_value(&mut state.tool, PolicyTool::Steer, "Drive");
        ui.selectable_value(&mut state.tool, PolicyTool::DrawRoad, "Draw road");
    });
    if ui
        .checkbox(&mut state.presentation, "Presentation (large text)")
        .changed()
    {
        ui.ctx()
            .set_zoom_factor(if state.presentation { 1.4 } else { 1.0 });
    }
    let mut learner = studio.doc.content().policies.learner.clone();
    egui::ComboBox::from_label("learner")
        .selected_text(learner.label())
        .show_ui(ui, |ui| {
            for l in Learner::all() {
                let label = l.label();
                ui.selectable_value(&mut learner, l, label);
            }
        });
    if learner != studio.doc.content().policies.learner {
        studio.doc.edit(|c| c.policies.learner = learner);
    }
    let mut threshold = studio.doc.content().policies.cba_threshold;
    if ui
        .add(egui::Slider::new(&mut threshold, 0.0..=1.0).text("CBA c₀"))
        .on_hover_text("CBA: below this confidence the learner asks the teacher")
        .changed()
    {
        studio
            .doc
            .edit_gesture("cba threshold", |c| c.policies.cba_threshold = threshold);
    }
    ui.separator();
    let driving = state.driving.is_some();
    if ui
        .button(if driving {
            "Stop driving"
        } else {
            "Drive a lap yourself"
        })
        .clicked()
    {
        let action = match driving {
            true => PolicyAction::Stop,
            false => PolicyAction::Drive,
        };
        super::operations::perform(state, studio, action);
    }
    if ui.button("The expert drives a lap").clicked() {
        super::operations::perform(state, studio, PolicyAction::ExpertLap);
    }
    if ui.button("Clone and roll out").clicked() {
        super::operations::perform(state, studio, PolicyAction::Clone);
    }
    dagger_schedule(ui, state, studio);
    if ui.button("DAgger iteration (expert labels)").clicked() {
        super::operations::perform(state, studio, PolicyAction::Dagger);
    }
    let labelling = state.labelling.is_some();
    if ui
        .button(if labelling {
            "Done labelling"
        } else {
            "DAgger: label these states yourself"
        })
        .clicked()
    {
        let action = match labelling {
            true => PolicyAction::LabelDone,
            false => PolicyAction::Label,
        };
        super::operations::perform(state, studio, action);
    }
    if ui.button("CBA lap (expert corrects)").clicked() {
        super::operations::perform(state, studio, PolicyAction::Cba);
    }
    if ui
        .button("CBA lap (you correct)")
        .on_hover_text(
            "the learner stops where it is unsure: hold the button and point where it should go",
        )
        .clicked()
    {
        super::operations::perform(state, studio, PolicyAction::CbaYou);
    }
    ui.separator();
    if ui
        .button("Mixture of experts drives")
        .on_hover_text("one learner per third of the road, gated by their confidences")
        .clicked()
    {
        super::operations::perform(state, studio, PolicyAction::Moe);
    }
    if ui
        .button("Product of experts drives")
        .on_hover_text("GMR × GPR: the closed-form product of their Gaussians")
        .clicked()
    {
        super::operations::perform(state, studio, PolicyAction::Poe);
    }
    if ui
        .button("Learn a forward model")
        .on_hover_text("x' = f(x, u) by LWR from the teacher's drive: its error by horizon")
        .clicked()
    {
        super::operations::perform(state, studio, PolicyAction::ForwardModel);
    }
    if ui.button("Clear the pairs").clicked() {
        studio.doc.edit(|c| {
            c.policies.teacher = PolicyData::default();
            c.policies.teacher_poses.clear();
            c.policies.aggregated = PolicyData::default();
            c.policies.aggregated_poses.clear();
        });
        state.compared.clear();
        state.rollout = None;
        state.forward = None;
    }
    let p = &studio.doc.content().policies;
    ui.label(format!(
        "{} teacher pairs, {} labelled since",
        p.teacher.len(),
        p.aggregated.len()
    ));
    ui.separator();
    super::lesson::lesson(ui, state, studio);
}

/// DAgger's β schedule (undoable) and where the iterations stand.
pub(super) fn dagger_schedule(ui: &mut egui::Ui, state: &mut PolicyViewState, studio: &mut Studio) {
    let beta = studio.doc.content().policies.beta;
    let mut decay = match beta {
        BetaSchedule::Decay { p } => Some(p),
        BetaSchedule::ZeroAfterFirst => None,
    };
    ui.horizontal(|ui| {
        ui.label("DAgger β:");
        let mut zero = decay.is_none();
        if ui.radio_value(&mut zero, true, "0 after 1st").clicked() {
            decay = None;
        }
        if ui.radio_value(&mut zero, false, "p^(i-1)").clicked() && decay.is_none() {
            decay = Some(0.5);
        }
    });
    if let Some(p) = decay.as_mut() {
        ui.add(egui::Slider::new(p, 0.0..=1.0).text("p"));
    }
    let chosen = decay.map_or(BetaSchedule::ZeroAfterFirst, |p| BetaSchedule::Decay { p });
    if chosen != beta {
        studio
            .doc
            .edit_gesture("dagger beta", |c| c.policies.beta = chosen);
    }
    let done = super::operations::dagger_iterations(state);
    ui.label(format!(
        "DAgger: {done} iterations run; the next mixes the expert in with β = {:.2}",
        chosen.beta(done + 2)
    ));
}
