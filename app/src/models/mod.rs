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

use std::collections::BTreeMap;

use egui::Color32;
use lfd_core::gmm::Gmm;
use lfd_core::movement::{MovementModel, ReproduceConfig, Reproduction};
use lfd_core::trajectory::Stroke;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::error::AppError;

pub use dmp::DmpSettings;
pub use ds::LpvDsSettings;
pub use keyframes::{KeyframeSettings, PlacedKeyframe, StudioKeyframes};
pub use promp::{ProMpSettings, ViaPointSetting};

/// The selected movement model and every model's own settings, keyed by the
/// model's id in the registry ([`MODELS`]). Each panel reads
/// and writes its own typed settings; a model without an entry uses its
/// defaults.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelSettings {
    /// The id of the selected model (`gmr`, `dmp`, `dmp_gmr`, `promp`, …).
    pub kind: String,
    /// Duration relative to the demonstrations (DMP τ, ProMP phase speed).
    pub duration_scale: f64,
    pub settings: BTreeMap<String, serde_json::Value>,
}

impl Default for ModelSettings {
    fn default() -> Self {
        Self {
            kind: "gmr".into(),
            duration_scale: 1.0,
            settings: BTreeMap::new(),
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

/// The panel of the model with `id`.
pub fn model(id: &str) -> Option<&'static dyn StudioModel> {
    MODELS.iter().copied().find(|m| m.id() == id)
}

/// The selected model's panel (the first one when the id is unknown).
pub fn selected(settings: &ModelSettings) -> &'static dyn StudioModel {
    model(&settings.kind).unwrap_or(MODELS[0])
}

/// Checks a loaded session's model settings: a known selected model and
/// settings every panel can read.
pub fn check_settings(settings: &ModelSettings) -> Result<(), AppError> {
    if model(&settings.kind).is_none() {
        let known: Vec<&str> = MODELS.iter().map(|m| m.id()).collect();
        return Err(AppError::Session(format!(
            "unknown model \"{}\" (known: {})",
            settings.kind,
            known.join(", ")
        )));
    }
    for m in MODELS {
        m.check(settings)?;
    }
    Ok(())
}

/// What every model is fitted on: the pipeline's DTW-aligned demos and its
/// mixture (whose K is the one actually used, also when BIC chose it).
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
    fn id(&self) -> &'static str;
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
    type Settings: Serialize + DeserializeOwned + Default + Clone + PartialEq;
    fn id(&self) -> &'static str;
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

/// The typed settings of model `id` (its defaults when absent or unreadable;
/// loading a session checks they are readable).
pub fn typed_settings<S: DeserializeOwned + Default>(settings: &ModelSettings, id: &str) -> S {
    settings
        .settings
        .get(id)
        .and_then(|v| serde_json::from_value(v.clone()).ok())
        .unwrap_or_default()
}

/// Stores the typed settings of model `id`.
pub fn store_settings<S: Serialize>(settings: &mut ModelSettings, id: &str, typed: &S) {
    if let Ok(value) = serde_json::to_value(typed) {
        settings.settings.insert(id.to_owned(), value);
    }
}

impl<T: TypedModel> Adapter<T> {
    fn get(&self, settings: &ModelSettings) -> T::Settings {
        typed_settings(settings, self.0.id())
    }

    /// Applies `change` to the typed settings; stores them only if changed.
    fn update<R>(
        &self,
        settings: &mut ModelSettings,
        change: impl FnOnce(&mut T::Settings) -> R,
    ) -> (R, bool) {
        let before = self.get(settings);
        let mut typed = before.clone();
        let result = change(&mut typed);
        let changed = typed != before;
        if changed {
            store_settings(settings, self.0.id(), &typed);
        }
        (result, changed)
    }
}

impl<T: TypedModel> StudioModel for Adapter<T> {
    fn id(&self) -> &'static str {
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
        let id = self.0.id();
        let typed = match settings.settings.get(id) {
            None => T::Settings::default(),
            Some(value) => serde_json::from_value(value.clone())
                .map_err(|e| AppError::Session(format!("models.settings.{id}: {e}")))?,
        };
        self.0
            .check(&typed)
            .map_err(|e| AppError::Session(format!("models.settings.{id}: {e}")))
    }

    fn fit(
        &self,
        input: &FitInput<'_>,
        settings: &ModelSettings,
    ) -> Result<Box<dyn MovementModel>, AppError> {
        self.0.fit(input, &self.get(settings))
    }

    fn fit_key(&self, settings: &ModelSettings) -> String {
        self.0.fit_part(&self.get(settings)).to_string()
    }

    fn configure(&self, settings: &ModelSettings, samples: usize, extent: f64) -> ReproduceConfig {
        let base = ReproduceConfig::new(samples).duration_scale(settings.duration_scale);
        self.0.configure(&self.get(settings), base, extent)
    }

    fn settings_ui(&self, ui: &mut egui::Ui, settings: &mut ModelSettings) -> bool {
        self.update(settings, |s| self.0.settings_ui(ui, s)).1
    }

    fn handles(&self, settings: &ModelSettings, model: &dyn MovementModel) -> Vec<Handle> {
        self.0.handles(&self.get(settings), model)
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
