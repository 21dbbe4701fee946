//! The comparison plots beside the road.

use egui::Color32;
use egui_plot::{Legend, Line, Plot, PlotPoints, Points};
use lfd_core::policy::Task;

use crate::state::Studio;

use super::*;

/// The metrics table, the comparison plot and the visited states.
/// A plot shorter than its vertical axis label would draw the label over
/// the text above it.
const MIN_PLOT_HEIGHT: f32 = 140.0;

pub(super) fn panels(
    ui: &mut egui::Ui,
    state: &mut PolicyViewState,
    studio: &mut Studio,
    _task: &Task,
    height: f32,
) {
    ui.heading("BC, DAgger, CBA and experts");
    // The table scrolls sideways on its own where it is wider than the
    // space (the text around it wraps).
    egui::ScrollArea::horizontal()
        .id_salt("policy metrics scroll")
        .show(ui, |ui| metrics_table(ui, state));
    if state.compared.is_empty() {
        ui.label(
            "No rollouts yet: let the expert (or yourself) drive a lap, then clone and roll out.",
        );
    }
    ui.add_space(8.0);
    let series = |method: &str| -> Vec<[f64; 2]> {
        state
            .compared
            .iter()
            .filter(|c| c.method == method)
            .map(|c| [c.labels as f64, c.metrics.mean_lateral_error])
            .collect()
    };
    let (bc, dagger, cba) = (series("BC"), series("DAgger"), series("CBA"));
    let (moe, moe_part, poe) = (series("MoE"), series("MoE (part)"), series("PoE"));
    // Room for the forward model's plot when it is shown.
    let plot_height = if state.forward.is_some() { 0.22 } else { 0.3 } * height;
    Plot::new("policy comparison")
        .height(plot_height.max(MIN_PLOT_HEIGHT))
        .legend(Legend::default())
        .x_axis_label("expert labels")
        .y_axis_label("mean lateral error (m)")
        .show(ui, |plot| {
            plot.points(Points::new("BC", PlotPoints::from(bc)).radius(5.0));
            plot.line(Line::new("DAgger", PlotPoints::from(dagger)));
            plot.line(Line::new("CBA", PlotPoints::from(cba)));
            plot.points(Points::new("MoE", PlotPoints::from(moe)).radius(5.0));
            plot.points(Points::new("MoE (part)", PlotPoints::from(moe_part)).radius(5.0));
            plot.points(Points::new("PoE", PlotPoints::from(poe)).radius(5.0));
        });
    // Where the learner went vs where the teacher showed.
    let teacher: Vec<[f64; 2]> = studio
        .doc
        .content()
        .policies
        .teacher
        .states
        .iter()
        .step_by(2)
        .map(|s| [s[0], s[1]])
        .collect();
    let learner: Vec<[f64; 2]> = state
        .rollout
        .as_ref()
        .map(|(d, _)| d.states.iter().map(|s| [s[0], s[1]]).collect())
        .unwrap_or_default();
    Plot::new("visited states")
        .height(plot_height.max(MIN_PLOT_HEIGHT))
        .legend(Legend::default())
        .x_axis_label("lateral offset (m)")
        .y_axis_label("heading error (rad)")
        .show(ui, |plot| {
            plot.points(
                Points::new("teacher's states", PlotPoints::from(teacher))
                    .color(Color32::from_gray(120))
                    .radius(1.5),
            );
            plot.points(
                Points::new("learner's states", PlotPoints::from(learner))
                    .color(Color32::from_rgb(200, 40, 40))
                    .radius(1.5),
            );
        });
    if let Some(forward) = &state.forward {
        // log₁₀: the learner's lap errs 10× more, both curves stay visible.
        let curve = |errors: &[f64]| -> Vec<[f64; 2]> {
            errors
                .iter()
                .enumerate()
                .map(|(h, e)| [(h + 1) as f64, e.max(1e-12).log10()])
                .collect()
        };
        ui.label(format!(
            "forward model x' = f(x, u): error {:.3} one step ahead, {:.3} at {FORWARD_HORIZON} steps",
            forward.on_teacher.first().copied().unwrap_or(f64::NAN),
            forward.on_teacher.last().copied().unwrap_or(f64::NAN),
        ));
        Plot::new("forward model")
            .height(plot_height.max(MIN_PLOT_HEIGHT))
            .legend(Legend::default())
            .x_axis_label("steps predicted ahead")
            .y_axis_label("log₁₀ prediction error")
            .show(ui, |plot| {
                plot.line(Line::new(
                    "on the teacher's drive",
                    PlotPoints::from(curve(&forward.on_teacher)),
                ));
                if let Some(on_learner) = &forward.on_learner {
                    plot.line(Line::new(
                        "on the learner's lap",
                        PlotPoints::from(curve(on_learner)),
                    ));
                }
            });
    }
}

/// The comparison table: the last eight rollouts' metrics.
fn metrics_table(ui: &mut egui::Ui, state: &PolicyViewState) {
    egui::Grid::new("policy metrics")
        .striped(true)
        .show(ui, |ui| {
            for h in [
                "method",
                "labels",
                "lateral (m)",
                "on road (m)",
                "off road",
                "error own / teacher",
            ] {
                ui.label(egui::RichText::new(h).strong());
            }
            ui.end_row();
            for c in state.compared.iter().rev().take(8) {
                let m = &c.metrics;
                ui.label(c.method);
                ui.label(c.labels.to_string());
                ui.label(format!("{:.2}", m.mean_lateral_error));
                ui.label(format!(
                    "{:.0}{}",
                    m.distance_before_leaving,
                    if m.completed { " (lap)" } else { "" }
                ));
                ui.label(format!("{:.0} %", 100.0 * m.off_road_fraction));
                ui.label(format!(
                    "{:.2} / {:.2}",
                    m.error_on_own_states, m.error_on_teacher_states
                ));
                ui.end_row();
            }
        });
}
