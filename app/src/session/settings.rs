//! The view state and the canvas layers, each with its check (the ranges and
//! cross-field rules serde cannot express, with the path of what is wrong).

use serde::{Deserialize, Serialize};

use super::View;
use crate::error::AppError;
use crate::limits::{self as lim, check_f64, check_point};
use crate::scene3d::OrbitCamera;

/// Which layers the canvas draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Layers {
    pub raw: bool,
    pub aligned: bool,
    pub ellipses: bool,
    pub regression: bool,
}

impl Default for Layers {
    fn default() -> Self {
        Self {
            raw: true,
            aligned: false,
            ellipses: true,
            regression: true,
        }
    }
}

/// Camera over the drawing plane: world point `center` sits at the canvas
/// centre, `zoom` screen points per world unit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    pub center: [f32; 2],
    pub zoom: f32,
}

impl Default for Camera {
    fn default() -> Self {
        Self {
            center: [0.0, 0.0],
            zoom: 1.0,
        }
    }
}

/// What the user looks at: saved with the session, never undone.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ViewState {
    pub view: View,
    pub layers: Layers,
    pub camera: Camera,
    /// The two demos the DTW view compares.
    pub dtw_pair: (usize, usize),
    /// Each pointer-down → up is a new demo (else strokes join the current demo).
    pub stroke_is_demo: bool,
    /// The 3D arm view's camera and playback speed (× real time).
    pub arm_camera: OrbitCamera,
    pub arm_speed: f64,
}

impl Default for ViewState {
    fn default() -> Self {
        Self {
            view: View::Gmr,
            layers: Layers::default(),
            camera: Camera::default(),
            dtw_pair: (0, 1),
            stroke_is_demo: true,
            arm_camera: OrbitCamera::default(),
            arm_speed: 1.0,
        }
    }
}

impl ViewState {
    /// The cameras and the playback speed.
    pub(crate) fn check(&self) -> Result<(), AppError> {
        check_f64("view.camera.zoom", f64::from(self.camera.zoom), &lim::ZOOM)?;
        check_point("view.camera.center", &self.camera.center.map(f64::from))?;
        let cam = &self.arm_camera;
        check_f64(
            "view.arm_camera.distance",
            f64::from(cam.distance),
            &lim::ARM_DISTANCE,
        )?;
        check_point("view.arm_camera.target", &cam.target.map(f64::from))?;
        check_point(
            "view.arm_camera.yaw/pitch",
            &[f64::from(cam.yaw), f64::from(cam.pitch)],
        )?;
        check_f64("view.arm_speed", self.arm_speed, &lim::ARM_SPEED)?;
        Ok(())
    }
}
