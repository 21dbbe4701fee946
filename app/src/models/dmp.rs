//! DMP (learned from the reference demo) and DMP+GMR (one DMP whose forcing
//! term is GMR over all demos, Li et al. 2018): the same settings — basis
//! count, amplitude scaling, the draggable start and goal.
//!
//! The studio's default scaling is Hoffmann 2009: it stays bounded when a
//! coordinate starts where it ends and when the goal moves toward the
//! start, where the classic `(g − x₀)` scaling blows up; the spatial scaling
//! (Koutras & Doulgeri 2020) is offered for keeping the shape when the goal
//! moves sideways.

use egui::Color32;
use lfd_core::dmp::DmpGmrParams;
use lfd_core::dmp::{DmpParams, Scaling};
use lfd_core::gmm::GmmParams;
use lfd_core::movement::{Imitate, MovementModel, ReproduceConfig};
use serde::{Deserialize, Serialize};

use super::{FitInput, Handle, HandleId, TypedModel};
use crate::error::AppError;

/// The basis counts the slider offers.
pub const BASIS_RANGE: std::ops::RangeInclusive<usize> = 5..=80;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DmpSettings {
    /// Basis functions per coordinate.
    pub basis: usize,
    pub scaling: Scaling,
    /// Start and goal (world coordinates); `None`: as demonstrated.
    pub start: Option<[f64; 2]>,
    pub goal: Option<[f64; 2]>,
}

impl Default for DmpSettings {
    fn default() -> Self {
        Self {
            basis: 30,
            scaling: Scaling::Hoffmann,
            start: None,
            goal: None,
        }
    }
}

/// DMP (`combined: false`, learned from the reference demo) or DMP+GMR
/// (`combined: true`, GMR over the forcing terms of all demos).
pub struct DmpModel {
    pub combined: bool,
}

impl TypedModel for DmpModel {
    type Settings = DmpSettings;

    fn id(&self) -> super::ModelId {
        if self.combined {
            super::ModelId::DmpGmr
        } else {
            super::ModelId::Dmp
        }
    }

    fn settings<'a>(&self, all: &'a super::PerModel) -> &'a Self::Settings {
        if self.combined {
            &all.dmp_gmr
        } else {
            &all.dmp
        }
    }

    fn settings_mut<'a>(&self, all: &'a mut super::PerModel) -> &'a mut Self::Settings {
        if self.combined {
            &mut all.dmp_gmr
        } else {
            &mut all.dmp
        }
    }

    fn label(&self) -> &'static str {
        if self.combined {
            "DMP+GMR"
        } else {
            "DMP"
        }
    }

    fn hint(&self) -> &'static str {
        if self.combined {
            "One DMP whose forcing term is GMR over all demos (Li et al. 2018)."
        } else {
            "A DMP learned from the reference demonstration."
        }
    }

    fn color(&self) -> Color32 {
        crate::theme::MEAN
    }

    fn check(&self, s: &DmpSettings) -> Result<(), AppError> {
        crate::limits::check_usize("basis", s.basis, &crate::limits::BASIS)?;
        for (name, p) in [("start", s.start), ("goal", s.goal)] {
            if let Some(p) = p {
                crate::limits::check_point(name, &p)?;
            }
        }
        Ok(())
    }

    fn fit(
        &self,
        input: &FitInput<'_>,
        s: &DmpSettings,
    ) -> Result<Box<dyn MovementModel>, AppError> {
        let dmp = DmpParams::new(s.basis).scaling(s.scaling);
        if !self.combined {
            return Ok(Box::new(dmp.imitate(input.aligned, input.reference)?));
        }
        // The K the pipeline used (also when BIC chose it), not the slider's.
        let gmm = GmmParams::new(input.gmm.k())
            .regularization(input.regularization)
            .seed(input.seed);
        let model = DmpGmrParams { dmp, gmm }.imitate(input.aligned, input.reference)?;
        Ok(Box::new(model))
    }

    fn fit_part(&self, s: &DmpSettings) -> serde_json::Value {
        serde_json::json!([s.basis, s.scaling])
    }

    fn configure(&self, s: &DmpSettings, base: ReproduceConfig, _extent: f64) -> ReproduceConfig {
        ReproduceConfig {
            start: s.start.map(|p| p.to_vec()),
            goal: s.goal.map(|p| p.to_vec()),
            ..base
        }
    }

    fn settings_ui(&self, ui: &mut egui::Ui, s: &mut DmpSettings) {
        ui.add(egui::Slider::new(&mut s.basis, BASIS_RANGE).text("DMP basis"));
        egui::ComboBox::from_label("scaling")
            .selected_text(s.scaling.label())
            .show_ui(ui, |ui| {
                for scaling in Scaling::ALL {
                    ui.selectable_value(&mut s.scaling, scaling, scaling.label());
                }
            });
        ui.label("Drag the green start and red goal handles.");
        if ui.button("Reset start and goal").clicked() {
            s.start = None;
            s.goal = None;
        }
    }

    fn handles(&self, s: &DmpSettings, model: &dyn MovementModel) -> Vec<Handle> {
        super::start_goal_handles(s.start, s.goal, model)
    }

    fn move_handle(&self, s: &mut DmpSettings, handle: HandleId, to: [f64; 2]) {
        super::move_start_goal(&mut s.start, &mut s.goal, handle, to);
    }
}
