//! ProMP over all demos, conditioned on via-points the user clicks, drags
//! and removes; samples drawn from the conditioned distribution.
//!
//! The via-points' observation noise is relative to the data: a standard
//! deviation of `via_spread` × the demos' extent (default 0.3%: one unit
//! on a 330-unit drawing, what version 1's absolute default gave there), so
//! the default pins the mean equally well whether the demos are drawn in
//! pixels or metres.

use egui::Color32;
use lfd_core::movement::{Imitate, MovementModel, ReproduceConfig, Reproduction};
use lfd_core::promp::{ProMpParams, ViaPoint};
use serde::{Deserialize, Serialize};

use super::{FitInput, Handle, HandleId, TypedModel};
use crate::error::AppError;

/// A via-point the user placed: position at a phase in [0, 1].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViaPointSetting {
    pub phase: f64,
    pub position: [f64; 2],
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ProMpSettings {
    pub basis: usize,
    pub via_points: Vec<ViaPointSetting>,
    /// Via-point standard deviation as a share of the demos' extent.
    pub via_spread: f64,
    /// Samples to draw (0: none) and their seed ("New samples" bumps it).
    pub samples: usize,
    pub sample_seed: u64,
}

impl Default for ProMpSettings {
    fn default() -> Self {
        Self {
            basis: 20,
            via_points: Vec::new(),
            via_spread: 0.003,
            samples: 0,
            sample_seed: 0,
        }
    }
}

pub struct ProMpModel;

impl TypedModel for ProMpModel {
    type Settings = ProMpSettings;

    fn id(&self) -> super::ModelId {
        super::ModelId::ProMp
    }

    fn settings<'a>(&self, all: &'a super::PerModel) -> &'a Self::Settings {
        &all.promp
    }

    fn settings_mut<'a>(&self, all: &'a mut super::PerModel) -> &'a mut Self::Settings {
        &mut all.promp
    }

    fn label(&self) -> &'static str {
        "ProMP"
    }

    fn hint(&self) -> &'static str {
        "Click to add a via-point, drag to move, right-click to remove."
    }

    fn color(&self) -> Color32 {
        Color32::from_rgb(140, 60, 200)
    }

    fn check(&self, s: &ProMpSettings) -> Result<(), AppError> {
        use crate::limits::{self as lim, check_f64, check_point, check_usize};
        check_usize("basis", s.basis, &lim::BASIS)?;
        check_usize("samples", s.samples, &lim::PROMP_SAMPLES)?;
        check_f64("via_spread", s.via_spread, &lim::VIA_SPREAD)?;
        check_usize(
            "via_points (count)",
            s.via_points.len(),
            &(0..=lim::VIA_POINTS),
        )?;
        for (i, v) in s.via_points.iter().enumerate() {
            check_f64(&format!("via_points[{i}].phase"), v.phase, &(0.0..=1.0))?;
            check_point(&format!("via_points[{i}].position"), &v.position)?;
        }
        Ok(())
    }

    fn fit(
        &self,
        input: &FitInput<'_>,
        s: &ProMpSettings,
    ) -> Result<Box<dyn MovementModel>, AppError> {
        Ok(Box::new(
            ProMpParams::new(s.basis).imitate(input.aligned, input.reference)?,
        ))
    }

    fn fit_part(&self, s: &ProMpSettings) -> serde_json::Value {
        serde_json::json!(s.basis)
    }

    fn configure(&self, s: &ProMpSettings, base: ReproduceConfig, extent: f64) -> ReproduceConfig {
        let noise = (s.via_spread * extent).powi(2);
        let vias = s
            .via_points
            .iter()
            .map(|v| ViaPoint {
                phase: v.phase,
                position: v.position.to_vec(),
                velocity: None,
                noise,
            })
            .collect();
        base.via_points(vias)
            .random_samples(s.samples, s.sample_seed)
    }

    fn settings_ui(&self, ui: &mut egui::Ui, s: &mut ProMpSettings) {
        ui.add(egui::Slider::new(&mut s.basis, 5..=60).text("ProMP basis"));
        ui.add(
            egui::Slider::new(&mut s.via_spread, 1e-3..=0.5)
                .logarithmic(true)
                .text("via-point σ (× extent)"),
        );
        ui.horizontal(|ui| {
            ui.add(egui::Slider::new(&mut s.samples, 0..=20).text("samples"));
            if ui.button("New samples").clicked() {
                s.samples = s.samples.max(5);
                s.sample_seed += 1;
            }
        });
        let mut remove = None;
        for (i, v) in s.via_points.iter().enumerate() {
            ui.horizontal(|ui| {
                ui.label(format!(
                    "via {i}: phase {:.2} at ({:.0}, {:.0})",
                    v.phase, v.position[0], v.position[1]
                ));
                if ui.small_button("x").clicked() {
                    remove = Some(i);
                }
            });
        }
        if let Some(i) = remove {
            s.via_points.remove(i);
        }
    }

    fn handles(&self, s: &ProMpSettings, _model: &dyn MovementModel) -> Vec<Handle> {
        s.via_points
            .iter()
            .enumerate()
            .map(|(i, v)| Handle {
                id: HandleId::Via(i),
                position: v.position,
            })
            .collect()
    }

    fn move_handle(&self, s: &mut ProMpSettings, handle: HandleId, to: [f64; 2]) {
        if let HandleId::Via(i) = handle {
            if let Some(v) = s.via_points.get_mut(i) {
                v.position = to;
            }
        }
    }

    fn remove_handle(&self, s: &mut ProMpSettings, handle: HandleId) -> bool {
        match handle {
            HandleId::Via(i) if i < s.via_points.len() => {
                s.via_points.remove(i);
                true
            }
            _ => false,
        }
    }

    /// A via-point where the user clicked, at the phase of the nearest point
    /// of the current mean.
    fn click(&self, s: &mut ProMpSettings, at: [f64; 2], shown: &Reproduction) -> bool {
        let mean = &shown.trajectory;
        let n = shown.movement_samples.min(mean.len());
        if n < 2 {
            return false;
        }
        let distance = |i: usize| {
            let q = mean.point(i);
            (q[0] - at[0]).powi(2) + (q[1] - at[1]).powi(2)
        };
        let nearest = (0..n)
            .min_by(|&a, &b| distance(a).total_cmp(&distance(b)))
            .unwrap_or(0);
        s.via_points.push(ViaPointSetting {
            phase: nearest as f64 / (n - 1) as f64,
            position: at,
        });
        true
    }
}
