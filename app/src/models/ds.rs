//! LPV-DS (Figueroa & Billard 2018) as a movement model: a time-invariant
//! stable field `ẋ = Σₖ γₖ(x) Aₖ(x − x*)` learned from the demos'
//! velocities (resampled, not time-warped: warping would fake the speeds),
//! reproduced from the demos' mean start or a dragged one to the attractor —
//! the goal handle moves the whole field. The DS view shows its streamlines.

use egui::Color32;
use lfd_core::ds::{DsData, EndAlignment, LpvDs, LpvDsParams};
use lfd_core::movement::{MovementModel, ReproduceConfig};
use serde::{Deserialize, Serialize};

use super::{FitInput, Handle, HandleId, TypedModel};
use crate::error::AppError;

/// The component counts the slider offers (BIC chooses up to this).
pub const MAX_K_RANGE: std::ops::RangeInclusive<usize> = 1..=20;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LpvDsSettings {
    /// The most mixture components BIC may choose.
    pub max_k: usize,
    /// Start and attractor (world coordinates); `None`: as demonstrated.
    pub start: Option<[f64; 2]>,
    pub goal: Option<[f64; 2]>,
    /// What is done with demos that end apart (a DS has one attractor):
    /// translated to end at their mean end (SEDS's preprocessing), or
    /// refused beyond 5 % of their extent.
    pub ends: EndAlignment,
}

impl Default for LpvDsSettings {
    /// Up to 8 components: a fit in a few tens of milliseconds at the
    /// studio's sizes (the LASA benchmark uses 30).
    fn default() -> Self {
        Self {
            max_k: 8,
            start: None,
            goal: None,
            ends: EndAlignment::MeanEnd,
        }
    }
}

pub struct LpvDsModel;

fn fit_lpv_ds(input: &FitInput<'_>, s: &LpvDsSettings) -> Result<LpvDs, AppError> {
    let data = DsData::with_ends(input.resampled, 1, &s.ends)?;
    let mut params = LpvDsParams::new(s.max_k);
    params.seed = input.seed;
    Ok(params.fit(&data)?)
}

/// How many durations a DS reproduction may run on to settle.
pub const DS_HORIZON: f64 = 3.0;

impl TypedModel for LpvDsModel {
    type Settings = LpvDsSettings;

    fn id(&self) -> super::ModelId {
        super::ModelId::LpvDs
    }

    fn settings<'a>(&self, all: &'a super::PerModel) -> &'a Self::Settings {
        &all.lpv_ds
    }

    fn settings_mut<'a>(&self, all: &'a mut super::PerModel) -> &'a mut Self::Settings {
        &mut all.lpv_ds
    }

    fn label(&self) -> &'static str {
        "LPV-DS"
    }

    fn hint(&self) -> &'static str {
        "A stable vector field (no clock): drag the start or the attractor; the DS view shows the field."
    }

    fn color(&self) -> Color32 {
        Color32::from_rgb(200, 40, 40)
    }

    fn check(&self, s: &LpvDsSettings) -> Result<(), AppError> {
        crate::limits::check_usize("max_k", s.max_k, &MAX_K_RANGE)?;
        for (name, p) in [("start", s.start), ("goal", s.goal)] {
            if let Some(p) = p {
                crate::limits::check_point(name, &p)?;
            }
        }
        if let EndAlignment::At(p) = &s.ends {
            let point: [f64; 2] = p.as_slice().try_into().map_err(|_| {
                AppError::Session(format!("the attractor has {} coordinates, not 2", p.len()))
            })?;
            crate::limits::check_point("attractor", &point)?;
        }
        Ok(())
    }

    fn fit(
        &self,
        input: &FitInput<'_>,
        s: &LpvDsSettings,
    ) -> Result<Box<dyn MovementModel>, AppError> {
        Ok(Box::new(fit_lpv_ds(input, s)?))
    }

    /// BIC's fits up to K = 8 and the projected gradient: ~40 ms natively
    /// on the sample, more in the page — longer than a frame.
    fn fits_in_background(&self) -> bool {
        true
    }

    fn fit_json(
        &self,
        input: &FitInput<'_>,
        s: &LpvDsSettings,
    ) -> Option<Result<serde_json::Value, AppError>> {
        Some(
            fit_lpv_ds(input, s)
                .and_then(|m| serde_json::to_value(m).map_err(|e| AppError::Job(e.to_string()))),
        )
    }

    fn model_from_json(
        &self,
        fitted: serde_json::Value,
    ) -> Result<Box<dyn MovementModel>, AppError> {
        // (Its deserialisation checks the model.)
        let model: LpvDs = serde_json::from_value(fitted)
            .map_err(|e| AppError::Job(format!("the LPV-DS job's answer: {e}")))?;
        Ok(Box::new(model))
    }

    fn fit_part(&self, s: &LpvDsSettings) -> serde_json::Value {
        serde_json::json!([s.max_k, s.ends])
    }

    fn configure(&self, s: &LpvDsSettings, base: ReproduceConfig, _extent: f64) -> ReproduceConfig {
        ReproduceConfig {
            start: s.start.map(|p| p.to_vec()),
            goal: s.goal.map(|p| p.to_vec()),
            ..base
        }
        .horizon(DS_HORIZON)
    }

    fn settings_ui(&self, ui: &mut egui::Ui, s: &mut LpvDsSettings) {
        ui.add(egui::Slider::new(&mut s.max_k, MAX_K_RANGE).text("max K (BIC)"));
        let mut translate = s.ends != EndAlignment::Refuse;
        ui.checkbox(
            &mut translate,
            "translate each demo to end at their mean end",
        )
        .on_hover_text(
            "A stable field has one attractor. As SEDS prepares its data, each demo is \
                 moved (its shape kept) so that it ends at the demos' mean end; unticked, demos \
                 whose ends lie more than 5% of their extent apart are refused.",
        );
        s.ends = if translate {
            EndAlignment::MeanEnd
        } else {
            EndAlignment::Refuse
        };
        ui.label("Drag the green start and the red attractor.");
        if ui.button("Reset start and attractor").clicked() {
            s.start = None;
            s.goal = None;
        }
    }

    fn handles(&self, s: &LpvDsSettings, model: &dyn MovementModel) -> Vec<Handle> {
        super::start_goal_handles(s.start, s.goal, model)
    }

    fn move_handle(&self, s: &mut LpvDsSettings, handle: HandleId, to: [f64; 2]) {
        super::move_start_goal(&mut s.start, &mut s.goal, handle, to);
    }
}
