//! The movement models the studio offers, in one registry ([`MODELS`]):
//! the model selector, the keys 1…n, the comparison view, the arm, the
//! session check and the snapshot tests all iterate it. Each model is one
//! file here implementing [`TypedModel`] on top of an `lfd-core` model
//! (which implements `lfd_core::movement::MovementModel`); its settings are
//! its own serde struct, stored in the session under its id.
//!
//! Adding a model: a core module implementing `Imitate` + `MovementModel`,
//! a file here implementing [`TypedModel`], and one line in [`MODELS`].

mod dmp;
mod ds;
mod gmr;
mod keyframes;
mod promp;

use egui::Color32;
use lfd_core::gmm::Gmm;
use lfd_core::movement::{MovementModel, ReproduceConfig, Reproduction};
use lfd_core::trajectory::Stroke;
use serde::{Deserialize, Serialize};

use crate::error::AppError;

pub use dmp::DmpSettings;
pub use ds::LpvDsSettings;
pub use keyframes::{KeyframeSettings, PlacedKeyframe, StudioKeyframes};
pub use promp::{ProMpSettings, ViaPointSetting};

/// A model of the registry, by name (saved as its lowercase id).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum ModelId {
    #[serde(rename = "gmr")]
    Gmr,
    #[serde(rename = "dmp")]
    Dmp,
    #[serde(rename = "dmp_gmr")]
    DmpGmr,
    #[serde(rename = "promp")]
    ProMp,
    #[serde(rename = "keyframes")]
    Keyframes,
    #[serde(rename = "lpv_ds")]
    LpvDs,
}

impl ModelId {
    /// Every id, in the registry's order.
    pub const ALL: [ModelId; 6] = [
        Self::Gmr,
        Self::Dmp,
        Self::DmpGmr,
        Self::ProMp,
        Self::Keyframes,
        Self::LpvDs,
    ];

    /// The saved name (the session's `models.kind`, the status's
    /// `model_id`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Gmr => "gmr",
            Self::Dmp => "dmp",
            Self::DmpGmr => "dmp_gmr",
            Self::ProMp => "promp",
            Self::Keyframes => "keyframes",
            Self::LpvDs => "lpv_ds",
        }
    }

    /// The id saved as `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|id| id.name() == name)
    }
}

impl std::fmt::Display for ModelId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The selected movement model and every model's own settings, typed (a
/// model without an entry in a file uses its defaults).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelSettings {
    /// The selected model.
    pub kind: ModelId,
    /// Duration relative to the demonstrations (DMP τ, ProMP phase speed).
    pub duration_scale: f64,
    pub settings: PerModel,
}

/// Each model's settings, under its id.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PerModel {
    /// GMR has no settings (older files hold `null` here).
    #[serde(skip_serializing)]
    pub gmr: (),
    pub dmp: DmpSettings,
    pub dmp_gmr: DmpSettings,
    pub promp: ProMpSettings,
    pub keyframes: KeyframeSettings,
    pub lpv_ds: LpvDsSettings,
}

impl Default for ModelSettings {
    fn default() -> Self {
        Self {
            kind: ModelId::Gmr,
            duration_scale: 1.0,
            settings: PerModel::default(),
        }
    }
}

/// Every model, in the order of the selector and the keys 1, 2, 3, …
pub static MODELS: &[&dyn StudioModel] = &[
    &Adapter(gmr::GmrModel),
    &Adapter(dmp::DmpModel { combined: false }),
    &Adapter(dmp::DmpModel { combined: true }),
    &Adapter(promp::ProMpModel),
    &Adapter(keyframes::KeyframesModel),
    &Adapter(ds::LpvDsModel),
];

/// The panel of the model `id` (every id has one: tested).
pub fn model(id: ModelId) -> &'static dyn StudioModel {
    MODELS
        .iter()
        .copied()
        .find(|m| m.id() == id)
        .unwrap_or(MODELS[0])
}

/// The selected model's panel.
pub fn selected(settings: &ModelSettings) -> &'static dyn StudioModel {
    model(settings.kind)
}

/// Checks a loaded session's model settings: what each model requires of
/// its own.
pub fn check_settings(settings: &ModelSettings) -> Result<(), AppError> {
    for m in MODELS {
        m.check(settings)?;
    }
    Ok(())
}

/// What every model is fitted on: the pipeline's DTW-aligned demos and its
/// mixture (whose K is the one actually used, also when BIC chose it).
/// [`FitInput`] owned, for a fit that runs as a job.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OwnedFitInput {
    pub aligned: Vec<Stroke>,
    pub resampled: Vec<Stroke>,
    pub reference: usize,
    pub gmm: Gmm,
    pub regularization: f64,
    pub seed: u64,
}

impl OwnedFitInput {
    pub fn of(input: &FitInput<'_>) -> Self {
        Self {
            aligned: input.aligned.to_vec(),
            resampled: input.resampled.to_vec(),
            reference: input.reference,
            gmm: input.gmm.clone(),
            regularization: input.regularization,
            seed: input.seed,
        }
    }

    pub fn input(&self) -> FitInput<'_> {
        FitInput {
            aligned: &self.aligned,
            resampled: &self.resampled,
            reference: self.reference,
            gmm: &self.gmm,
            regularization: self.regularization,
            seed: self.seed,
        }
    }
}

pub struct FitInput<'a> {
    pub aligned: &'a [Stroke],
    /// The demos resampled in time but not warped (what a dynamical system
    /// learns velocities from).
    pub resampled: &'a [Stroke],
    pub reference: usize,
    pub gmm: &'a Gmm,
    /// The fit's covariance regularisation and seed (for models with a GMM
    /// of their own).
    pub regularization: f64,
    pub seed: u64,
}

/// Something on the canvas the user can drag.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum HandleId {
    Start,
    Goal,
    Via(usize),
}

/// A handle where it is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Handle {
    pub id: HandleId,
    pub position: [f64; 2],
}

/// The start and goal handles of a model with both (DMPs, LPV-DS): where
/// the user put them, else where the model has them.
pub fn start_goal_handles(
    start: Option<[f64; 2]>,
    goal: Option<[f64; 2]>,
    model: &dyn MovementModel,
) -> Vec<Handle> {
    let Some((model_start, model_goal)) = model.start_goal() else {
        return Vec::new();
    };
    let pick = |p: &[f64]| [p[0], p.get(1).copied().unwrap_or(0.0)];
    vec![
        Handle {
            id: HandleId::Start,
            position: start.unwrap_or(pick(&model_start)),
        },
        Handle {
            id: HandleId::Goal,
            position: goal.unwrap_or(pick(&model_goal)),
        },
    ]
}

/// Moves the start or goal setting for a start/goal handle.
pub fn move_start_goal(
    start: &mut Option<[f64; 2]>,
    goal: &mut Option<[f64; 2]>,
    handle: HandleId,
    to: [f64; 2],
) {
    match handle {
        HandleId::Start => *start = Some(to),
        HandleId::Goal => *goal = Some(to),
        HandleId::Via(_) => {}
    }
}

/// The interface the studio uses; implemented for every [`TypedModel`] by
/// [`Adapter`], which keeps the settings typed inside.
pub trait StudioModel: Sync {
    fn id(&self) -> ModelId;
    fn label(&self) -> &'static str;
    /// One line under the selector: what to do with this model.
    fn hint(&self) -> &'static str;
    fn color(&self) -> Color32;
    fn check(&self, settings: &ModelSettings) -> Result<(), AppError>;
    fn fit(
        &self,
        input: &FitInput<'_>,
        settings: &ModelSettings,
    ) -> Result<Box<dyn MovementModel>, AppError>;
    /// The settings a fit depends on, as a comparable key (the rest only
    /// changes the reproduction).
    fn fit_key(&self, settings: &ModelSettings) -> String;
    /// Whether a fit can take longer than a frame: then it runs as a job
    /// where jobs run in the background ([`Self::fit_json`] in the job,
    /// [`Self::model_from_json`] with its answer).
    fn fits_in_background(&self) -> bool;
    /// The fitted model as JSON (what a job sends back).
    fn fit_json(
        &self,
        input: &FitInput<'_>,
        settings: &ModelSettings,
    ) -> Result<serde_json::Value, AppError>;
    /// The model a job sent back.
    fn model_from_json(
        &self,
        fitted: serde_json::Value,
    ) -> Result<Box<dyn MovementModel>, AppError>;
    /// The reproduction for the settings, `samples` over the movement.
    fn configure(&self, settings: &ModelSettings, samples: usize, extent: f64) -> ReproduceConfig;
    /// The side-panel settings; returns whether they changed.
    fn settings_ui(&self, ui: &mut egui::Ui, settings: &mut ModelSettings) -> bool;
    fn handles(&self, settings: &ModelSettings, model: &dyn MovementModel) -> Vec<Handle>;
    fn move_handle(&self, settings: &mut ModelSettings, handle: HandleId, to: [f64; 2]);
    fn remove_handle(&self, settings: &mut ModelSettings, handle: HandleId) -> bool;
    /// A click on the canvas (not on a handle); returns whether it was used.
    fn click(&self, settings: &mut ModelSettings, at: [f64; 2], shown: &Reproduction) -> bool;
}

/// A model's behaviour in the studio, with its own settings type.
pub trait TypedModel: Sync {
    type Settings: Serialize + Default + Clone + PartialEq;
    fn id(&self) -> ModelId;
    /// Its settings among every model's.
    fn settings<'a>(&self, all: &'a PerModel) -> &'a Self::Settings;
    fn settings_mut<'a>(&self, all: &'a mut PerModel) -> &'a mut Self::Settings;
    fn label(&self) -> &'static str;
    fn hint(&self) -> &'static str;
    fn color(&self) -> Color32;

    fn check(&self, _settings: &Self::Settings) -> Result<(), AppError> {
        Ok(())
    }
    fn fit(
        &self,
        input: &FitInput<'_>,
        settings: &Self::Settings,
    ) -> Result<Box<dyn MovementModel>, AppError>;
    /// The part of the settings the fit depends on (default: none).
    fn fit_part(&self, _settings: &Self::Settings) -> serde_json::Value {
        serde_json::Value::Null
    }
    /// A fit that can take longer than a frame: the fitted model as JSON,
    /// for a job (`None`, the default: the model is fitted inline).
    fn fit_json(
        &self,
        _input: &FitInput<'_>,
        _settings: &Self::Settings,
    ) -> Option<Result<serde_json::Value, AppError>> {
        None
    }
    /// The model [`Self::fit_json`] gave.
    fn model_from_json(
        &self,
        _fitted: serde_json::Value,
    ) -> Result<Box<dyn MovementModel>, AppError> {
        Err(AppError::Job(format!(
            "{} is not fitted as a job",
            self.label()
        )))
    }
    /// Whether [`Self::fit_json`] is offered.
    fn fits_in_background(&self) -> bool {
        false
    }
    fn configure(
        &self,
        _settings: &Self::Settings,
        base: ReproduceConfig,
        _extent: f64,
    ) -> ReproduceConfig {
        base
    }
    fn settings_ui(&self, _ui: &mut egui::Ui, _settings: &mut Self::Settings) {}
    fn handles(&self, _settings: &Self::Settings, _model: &dyn MovementModel) -> Vec<Handle> {
        Vec::new()
    }
    fn move_handle(&self, _settings: &mut Self::Settings, _handle: HandleId, _to: [f64; 2]) {}
    fn remove_handle(&self, _settings: &mut Self::Settings, _handle: HandleId) -> bool {
        false
    }
    fn click(&self, _settings: &mut Self::Settings, _at: [f64; 2], _shown: &Reproduction) -> bool {
        false
    }
}

/// Adapts a [`TypedModel`] to the registry's [`StudioModel`].
pub struct Adapter<T>(pub T);

impl<T: TypedModel> Adapter<T> {
    fn get<'a>(&self, settings: &'a ModelSettings) -> &'a T::Settings {
        self.0.settings(&settings.settings)
    }

    /// Applies `change` to the typed settings; says whether they changed.
    fn update<R>(
        &self,
        settings: &mut ModelSettings,
        change: impl FnOnce(&mut T::Settings) -> R,
    ) -> (R, bool) {
        let typed = self.0.settings_mut(&mut settings.settings);
        let before = typed.clone();
        let result = change(typed);
        let changed = *typed != before;
        (result, changed)
    }
}

impl<T: TypedModel> StudioModel for Adapter<T> {
    fn id(&self) -> ModelId {
        self.0.id()
    }

    fn label(&self) -> &'static str {
        self.0.label()
    }

    fn hint(&self) -> &'static str {
        self.0.hint()
    }

    fn color(&self) -> Color32 {
        self.0.color()
    }

    fn check(&self, settings: &ModelSettings) -> Result<(), AppError> {
        self.0
            .check(self.get(settings))
            .map_err(|e| AppError::Session(format!("models.settings.{}: {e}", self.0.id().name())))
    }

    fn fit(
        &self,
        input: &FitInput<'_>,
        settings: &ModelSettings,
    ) -> Result<Box<dyn MovementModel>, AppError> {
        self.0.fit(input, self.get(settings))
    }

    fn fit_key(&self, settings: &ModelSettings) -> String {
        self.0.fit_part(self.get(settings)).to_string()
    }

    fn fits_in_background(&self) -> bool {
        self.0.fits_in_background()
    }

    fn fit_json(
        &self,
        input: &FitInput<'_>,
        settings: &ModelSettings,
    ) -> Result<serde_json::Value, AppError> {
        self.0
            .fit_json(input, self.get(settings))
            .unwrap_or_else(|| {
                Err(AppError::Job(format!(
                    "{} is not fitted as a job",
                    self.0.label()
                )))
            })
    }

    fn model_from_json(
        &self,
        fitted: serde_json::Value,
    ) -> Result<Box<dyn MovementModel>, AppError> {
        self.0.model_from_json(fitted)
    }

    fn configure(&self, settings: &ModelSettings, samples: usize, extent: f64) -> ReproduceConfig {
        let base = ReproduceConfig::new(samples).duration_scale(settings.duration_scale);
        self.0.configure(self.get(settings), base, extent)
    }

    fn settings_ui(&self, ui: &mut egui::Ui, settings: &mut ModelSettings) -> bool {
        self.update(settings, |s| self.0.settings_ui(ui, s)).1
    }

    fn handles(&self, settings: &ModelSettings, model: &dyn MovementModel) -> Vec<Handle> {
        self.0.handles(self.get(settings), model)
    }

    fn move_handle(&self, settings: &mut ModelSettings, handle: HandleId, to: [f64; 2]) {
        self.update(settings, |s| self.0.move_handle(s, handle, to));
    }

    fn remove_handle(&self, settings: &mut ModelSettings, handle: HandleId) -> bool {
        self.update(settings, |s| self.0.remove_handle(s, handle)).0
    }

    fn click(&self, settings: &mut ModelSettings, at: [f64; 2], shown: &Reproduction) -> bool {
        self.update(settings, |s| self.0.click(s, at, shown)).0
    }
}
