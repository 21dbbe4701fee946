//! GMR of position on time: the pipeline's own mixture conditioned on time
//! (the mean and covariance tube). Nothing to set or drag.

use egui::Color32;
use lfd_core::movement::{MovementModel, TimeGmr};

use super::{FitInput, TypedModel};
use crate::error::AppError;

pub struct GmrModel;

impl TypedModel for GmrModel {
    type Settings = ();

    fn id(&self) -> super::ModelId {
        super::ModelId::Gmr
    }

    fn settings<'a>(&self, all: &'a super::PerModel) -> &'a Self::Settings {
        &all.gmr
    }

    fn settings_mut<'a>(&self, all: &'a mut super::PerModel) -> &'a mut Self::Settings {
        &mut all.gmr
    }

    fn label(&self) -> &'static str {
        "GMR"
    }

    fn hint(&self) -> &'static str {
        "The GMM's conditional mean and covariance along time."
    }

    fn color(&self) -> Color32 {
        crate::theme::TUBE
    }

    fn fit(&self, input: &FitInput<'_>, _: &()) -> Result<Box<dyn MovementModel>, AppError> {
        let reference = input
            .aligned
            .get(input.reference)
            .ok_or(AppError::Unavailable("no aligned demonstrations"))?;
        Ok(Box::new(TimeGmr::new(
            input.gmm.clone(),
            reference.start_time(),
            reference.end_time(),
        )?))
    }
}
