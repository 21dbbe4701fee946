//! Keyframes (way points) as a movement model: Douglas–Peucker keyframes of
//! the aligned mean with their covariance across the demos, a cubic spline
//! through them; the user moves any keyframe and adds new ones with a click
//! (at the time of the nearest point of the curve shown).

use egui::Color32;
use lfd_core::keyframes::{KeyframeParams, Keyframes};
use lfd_core::movement::{MovementModel, ReproduceConfig, Reproduction};
use serde::{Deserialize, Serialize};

use super::{FitInput, Handle, HandleId, TypedModel};
use crate::error::AppError;

/// Keyframes the user placed are handles `Via(PLACED_BASE + i)`; extracted
/// ones `Via(i)`.
pub const PLACED_BASE: usize = 10_000;

/// The most keyframes a user may place.
pub const MAX_PLACED: usize = 200;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct KeyframeSettings {
    /// Douglas–Peucker tolerance as a share of the demos' extent.
    pub tolerance: f64,
    /// Extracted keyframes the user moved (index in time order → where).
    pub moved: Vec<MovedKeyframe>,
    /// Keyframes the user added (phase in `[0, 1]` of the movement).
    pub placed: Vec<PlacedKeyframe>,
}

impl Default for KeyframeSettings {
    fn default() -> Self {
        Self {
            tolerance: KeyframeParams::default().tolerance,
            moved: Vec::new(),
            placed: Vec::new(),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MovedKeyframe {
    pub index: usize,
    pub position: [f64; 2],
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlacedKeyframe {
    pub phase: f64,
    pub position: [f64; 2],
}

/// The fitted keyframes and where each came from (the handles' ids).
#[derive(Debug)]
pub struct StudioKeyframes {
    pub keyframes: Keyframes,
    pub ids: Vec<usize>,
}

impl MovementModel for StudioKeyframes {
    fn as_any(&self) -> &dyn std::any::Any {
        self
    }

    fn dim(&self) -> usize {
        self.keyframes.dim
    }

    fn start_goal(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        self.keyframes.start_goal()
    }

    fn reproduce(&self, config: &ReproduceConfig) -> lfd_core::Result<Reproduction> {
        self.keyframes.reproduce(config)
    }

    fn reproduce_fields(&self) -> lfd_core::movement::ReproduceFields {
        self.keyframes.reproduce_fields()
    }
}

pub struct KeyframesModel;

impl TypedModel for KeyframesModel {
    type Settings = KeyframeSettings;

    fn id(&self) -> super::ModelId {
        super::ModelId::Keyframes
    }

    fn settings<'a>(&self, all: &'a super::PerModel) -> &'a Self::Settings {
        &all.keyframes
    }

    fn settings_mut<'a>(&self, all: &'a mut super::PerModel) -> &'a mut Self::Settings {
        &mut all.keyframes
    }

    fn label(&self) -> &'static str {
        "Keyframes"
    }

    fn hint(&self) -> &'static str {
        "Way points of the mean with their spread, a spline through them: drag one, click to add."
    }

    fn color(&self) -> Color32 {
        Color32::from_rgb(150, 120, 0)
    }

    fn check(&self, s: &KeyframeSettings) -> Result<(), AppError> {
        crate::limits::check_f64("tolerance", s.tolerance, &(1e-4..=0.5))?;
        if s.placed.len() > MAX_PLACED {
            return Err(AppError::Session(format!(
                "placed: at most {MAX_PLACED} keyframes, got {}",
                s.placed.len()
            )));
        }
        for m in &s.moved {
            crate::limits::check_point("moved", &m.position)?;
        }
        for p in &s.placed {
            crate::limits::check_f64("placed.phase", p.phase, &(0.0..=1.0))?;
            crate::limits::check_point("placed", &p.position)?;
        }
        Ok(())
    }

    fn fit(
        &self,
        input: &FitInput<'_>,
        s: &KeyframeSettings,
    ) -> Result<Box<dyn MovementModel>, AppError> {
        let params = KeyframeParams {
            tolerance: s.tolerance,
            ..KeyframeParams::default()
        };
        let extracted = params.extract(input.aligned)?;
        let dim = extracted.dim;
        let (t0, duration) = (extracted.times[0], extracted.duration());
        // (time, mean, covariance, handle id), extracted then placed.
        let mut frames: Vec<(f64, Vec<f64>, Vec<f64>, usize)> = extracted
            .times
            .iter()
            .zip(&extracted.means)
            .zip(&extracted.covariances)
            .enumerate()
            .map(|(i, ((t, m), c))| {
                let mean = s
                    .moved
                    .iter()
                    .rev()
                    .find(|mv| mv.index == i)
                    .map_or_else(|| m.clone(), |mv| mv.position[..dim.min(2)].to_vec());
                (*t, mean, c.clone(), i)
            })
            .collect();
        for (i, p) in s.placed.iter().enumerate() {
            let t = t0 + p.phase.clamp(0.0, 1.0) * duration;
            // A placed keyframe at an existing one's time would make the
            // times non-increasing: it moves that keyframe instead.
            let mean = p.position[..dim.min(2)].to_vec();
            match frames
                .iter_mut()
                .find(|f| (f.0 - t).abs() <= 1e-9 * duration.max(1.0))
            {
                Some(f) => f.1 = mean,
                None => frames.push((t, mean, vec![0.0; dim * dim], PLACED_BASE + i)),
            }
        }
        frames.sort_by(|a, b| a.0.total_cmp(&b.0));
        let keyframes = Keyframes::new(
            frames.iter().map(|f| f.0).collect(),
            frames.iter().map(|f| f.1.clone()).collect(),
            Some(frames.iter().map(|f| f.2.clone()).collect()),
        )?;
        Ok(Box::new(StudioKeyframes {
            keyframes,
            ids: frames.iter().map(|f| f.3).collect(),
        }))
    }

    fn fit_part(&self, s: &KeyframeSettings) -> serde_json::Value {
        serde_json::to_value(s).unwrap_or_default()
    }

    fn settings_ui(&self, ui: &mut egui::Ui, s: &mut KeyframeSettings) {
        ui.add(
            egui::Slider::new(&mut s.tolerance, 0.002..=0.2)
                .logarithmic(true)
                .text("Douglas–Peucker tolerance (× extent)"),
        );
        ui.label(
            "Drag a keyframe; click the canvas to add one, right-click one you added to remove it.",
        );
        if ui.button("Reset keyframes").clicked() {
            s.moved.clear();
            s.placed.clear();
        }
    }

    fn handles(&self, _s: &KeyframeSettings, model: &dyn MovementModel) -> Vec<Handle> {
        let Some(k) = model.as_any().downcast_ref::<StudioKeyframes>() else {
            return Vec::new();
        };
        k.keyframes
            .means
            .iter()
            .zip(&k.ids)
            .map(|(m, id)| Handle {
                id: HandleId::Via(*id),
                position: [m[0], m.get(1).copied().unwrap_or(0.0)],
            })
            .collect()
    }

    fn move_handle(&self, s: &mut KeyframeSettings, handle: HandleId, to: [f64; 2]) {
        let HandleId::Via(id) = handle else {
            return;
        };
        if id >= PLACED_BASE {
            if let Some(p) = s.placed.get_mut(id - PLACED_BASE) {
                p.position = to;
            }
        } else {
            s.moved.retain(|m| m.index != id);
            s.moved.push(MovedKeyframe {
                index: id,
                position: to,
            });
        }
    }

    fn remove_handle(&self, s: &mut KeyframeSettings, handle: HandleId) -> bool {
        match handle {
            HandleId::Via(id) if id >= PLACED_BASE && id - PLACED_BASE < s.placed.len() => {
                s.placed.remove(id - PLACED_BASE);
                true
            }
            _ => false,
        }
    }

    /// A keyframe where the user clicked, at the phase of the nearest point
    /// of the curve shown.
    fn click(&self, s: &mut KeyframeSettings, at: [f64; 2], shown: &Reproduction) -> bool {
        let curve = &shown.trajectory;
        let n = shown.movement_samples.min(curve.len());
        if n < 2 || s.placed.len() >= MAX_PLACED {
            return false;
        }
        let distance = |i: usize| {
            let q = curve.point(i);
            (q[0] - at[0]).powi(2) + (q[1] - at[1]).powi(2)
        };
        let nearest = (0..n)
            .min_by(|&a, &b| distance(a).total_cmp(&distance(b)))
            .unwrap_or(0);
        s.placed.push(PlacedKeyframe {
            phase: nearest as f64 / (n - 1) as f64,
            position: at,
        });
        true
    }
}
