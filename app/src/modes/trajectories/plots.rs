//! The plot views: x(t), y(t) with GMM ellipses (Li et al. 2018, Fig. 4),
//! the DMP's forcing term, basis and phase, and EM's log-likelihood (the
//! step-through in the side panel).

use egui::{Color32, Stroke as Pen};
use egui_plot::{FilledArea, Line, Plot, PlotPoints, Polygon, VLine};
use lfd_core::dmp::Dmp;

use crate::derived::{Derived, ModelNeed, Needs};
use crate::fit::Fitter;
use crate::paint::{demo_color, ellipse_points, plane_marginals, ELLIPSE, MEAN};
use crate::state::Studio;
use crate::views::{View, ViewPanel};

pub struct TimeView;

impl ViewPanel for TimeView {
    fn view(&self) -> View {
        View::Time
    }

    fn label(&self) -> &'static str {
        "Time plots"
    }

    fn empty_state(&self, studio: &Studio) -> Option<crate::views::EmptyState> {
        crate::views::no_demos(studio).then_some(crate::views::EmptyState::above("Draw a demonstration (in the Demos or GMR view) to see x(t), y(t) and the GMM in time."))
    }

    fn show(&mut self, ui: &mut egui::Ui, studio: &mut Studio) {
        time_plots(ui, &studio.derived.fitter);
    }
}

/// The forcing term, basis and phase of the DMP learned from the reference.
pub struct DmpView;

impl ViewPanel for DmpView {
    fn view(&self) -> View {
        View::Dmp
    }

    fn label(&self) -> &'static str {
        "DMP plots"
    }

    fn empty_state(&self, studio: &Studio) -> Option<crate::views::EmptyState> {
        crate::views::no_demos(studio).then_some(crate::views::EmptyState::above(
            "Draw a demonstration (in the Demos or GMR view) to see the DMP's forcing term.",
        ))
    }

    fn needs(&self) -> Needs {
        Needs {
            models: ModelNeed::One(crate::models::ModelId::Dmp),
            arm: false,
            characters: false,
        }
    }

    fn show(&mut self, ui: &mut egui::Ui, studio: &mut Studio) {
        dmp_plots(ui, &studio.derived);
    }
}

/// x(t) and y(t) of the aligned demos, the GMM's (t, x) and (t, y) ellipses
/// and the GMR mean ± 2σ.
fn time_plots(ui: &mut egui::Ui, fitter: &Fitter) {
    let Some(out) = fitter.output.as_ref() else {
        // No demos: the view's empty state says what to do; a failed fit
        // is said above the view.
        return;
    };
    let height = (ui.available_height() / 2.0 - 8.0).max(80.0);
    for (axis, name) in [(1usize, "x"), (2, "y")] {
        ui.label(format!(
            "{name}(t): aligned demos, GMM ellipses in (t, {name}), GMR mean ± 2σ"
        ));
        Plot::new(format!("time_{name}"))
            .height(height)
            .allow_scroll(false)
            .x_axis_label("t [s]")
            .y_axis_label(name)
            .show(ui, |plot| {
                let times = &out.query_times;
                let (mut lo, mut hi, mut mid) = (Vec::new(), Vec::new(), Vec::new());
                for (i, t) in times.iter().enumerate() {
                    let m = out.regression.mean(i)[axis - 1];
                    let q = out.regression.output_dim;
                    let var = out.regression.covariance(i)[(axis - 1) * q + axis - 1];
                    let sd = var.max(0.0).sqrt();
                    lo.push(m - 2.0 * sd);
                    hi.push(m + 2.0 * sd);
                    mid.push([*t, m]);
                }
                plot.add(
                    FilledArea::new("GMR ± 2σ", times, &lo, &hi)
                        .fill_color(Color32::from_rgba_unmultiplied(70, 110, 220, 60)),
                );
                let aligned = &out.alignment.aligned;
                for (d, s) in crate::paint::drawn_strokes(aligned).map(|d| (d, &aligned[d])) {
                    let pts: Vec<[f64; 2]> = s
                        .times()
                        .iter()
                        .zip(s.points())
                        .map(|(t, p)| [*t, p[axis - 1]])
                        .collect();
                    plot.line(
                        Line::new(format!("demo {d}"), PlotPoints::from(pts))
                            .color(demo_color(d))
                            .width(1.0),
                    );
                }
                for (k, (mean, cov)) in plane_marginals(&out.gmm.model, [0, axis])
                    .into_iter()
                    .enumerate()
                {
                    let pts = ellipse_points(mean, cov, 1.0, 48);
                    plot.polygon(
                        Polygon::new(format!("component {k}"), PlotPoints::from(pts))
                            .fill_color(Color32::from_rgba_unmultiplied(230, 120, 20, 50))
                            .stroke(Pen::new(1.0, ELLIPSE)),
                    );
                }
                plot.line(
                    Line::new("GMR mean", PlotPoints::from(mid))
                        .color(MEAN)
                        .width(2.0),
                );
            });
    }
}

/// Mean log-likelihood per EM iteration with the shown iteration marked.
pub(crate) fn em_plot(ui: &mut egui::Ui, history: &[f64], current: usize) {
    Plot::new("em_log_likelihood")
        .height(120.0)
        .allow_scroll(false)
        .x_axis_label("EM iteration")
        .y_axis_label("mean log-likelihood")
        .show(ui, |plot| {
            let pts: Vec<[f64; 2]> = history
                .iter()
                .enumerate()
                .map(|(i, v)| [(i + 1) as f64, *v])
                .collect();
            plot.line(Line::new("log-likelihood", PlotPoints::from(pts)).color(MEAN));
            plot.vline(VLine::new("shown", current as f64).color(ELLIPSE));
        });
}

/// DMP internals for the reference demo: the forcing term it needs vs the
/// learned one (per degree of freedom), the basis activations and the
/// canonical phase, all over normalised time.
fn dmp_plots(ui: &mut egui::Ui, derived: &Derived) {
    let (Some(out), Some(fitted)) = (
        derived.fitter.output.as_ref(),
        derived.model(crate::models::ModelId::Dmp),
    ) else {
        if derived.fitter.output.is_some() {
            ui.label("The DMP is not fitted to these demos.");
        }
        return;
    };
    let dmp = match fitted.concrete::<Dmp>() {
        Ok(Some(d)) => d,
        Ok(None) => return,
        Err(e) => {
            ui.colored_label(Color32::from_rgb(200, 30, 30), format!("DMP: {e}"));
            return;
        }
    };
    let reference = &out.alignment.aligned[out.alignment.reference];
    let Ok((phase, targets)) = dmp.params.forcing_target(reference) else {
        return;
    };
    let alpha = dmp.params.alpha_s;
    let u_of = |s: f64| -s.max(1e-300).ln() / alpha;
    let height = (ui.available_height() / 3.0 - 12.0).max(70.0);
    ui.label(
        "Forcing term: target from the reference demo (thin) and learned (thick), per coordinate",
    );
    Plot::new("dmp_forcing")
        .height(height)
        .allow_scroll(false)
        .x_axis_label("t / τ")
        .show(ui, |plot| {
            for (k, target) in targets.iter().enumerate() {
                let color = demo_color(k);
                let pts: Vec<[f64; 2]> = phase
                    .iter()
                    .zip(target)
                    .map(|(s, f)| [u_of(*s), *f])
                    .collect();
                plot.line(
                    Line::new(
                        format!("target {}", ["x", "y"][k.min(1)]),
                        PlotPoints::from(pts),
                    )
                    .color(color)
                    .width(1.0),
                );
                let learned: Vec<[f64; 2]> = phase
                    .iter()
                    .map(|s| [u_of(*s), dmp.forcing(k, *s)])
                    .collect();
                plot.line(
                    Line::new(
                        format!("learned {}", ["x", "y"][k.min(1)]),
                        PlotPoints::from(learned),
                    )
                    .color(color)
                    .width(2.5),
                );
            }
        });
    ui.label(format!(
        "Basis activations psi_i ({} basis functions, centres evenly spaced in time)",
        dmp.params.n_basis
    ));
    Plot::new("dmp_basis")
        .height(height)
        .allow_scroll(false)
        .x_axis_label("t / τ")
        .show(ui, |plot| {
            let us: Vec<f64> = (0..200).map(|i| f64::from(i) / 199.0).collect();
            for i in 0..dmp.params.n_basis {
                let pts: Vec<[f64; 2]> = us
                    .iter()
                    .map(|u| [*u, dmp.activations((-alpha * u).exp())[i]])
                    .collect();
                plot.line(
                    Line::new(format!("psi {i}"), PlotPoints::from(pts))
                        .color(demo_color(i))
                        .width(1.0),
                );
            }
        });
    ui.label(format!(
        "Canonical phase s(t) = exp(-α t / τ), α = {alpha:.2}"
    ));
    Plot::new("dmp_phase")
        .height(height)
        .allow_scroll(false)
        .x_axis_label("t / τ")
        .show(ui, |plot| {
            let pts: Vec<[f64; 2]> = (0..100)
                .map(|i| {
                    let u = f64::from(i) / 99.0;
                    [u, (-alpha * u).exp()]
                })
                .collect();
            plot.line(Line::new("s", PlotPoints::from(pts)).color(MEAN).width(2.0));
        });
}
