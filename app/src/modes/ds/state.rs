//! The DS view's own state: the method shown, the rollout and its speed,
//! what is being dragged (never saved).

use serde::Serialize;

/// Which stable system the view shows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub enum DsMethod {
    #[default]
    LpvDs,
    Seds,
}

/// The rollout's playback speeds (multiples of [`STEPS_PER_FRAME`]): ×1
/// shows the motion at about the demos' pace; the faster ones show where a
/// slow approach (SEDS near its attractor) ends without waiting for it.
pub const ROLLOUT_SPEEDS: [usize; 3] = [1, 4, 16];
/// The rollout's playback speed: RK4 steps a frame = `STEPS_PER_FRAME ×
/// speed`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RolloutSpeed(pub usize);

impl Default for RolloutSpeed {
    fn default() -> Self {
        Self(ROLLOUT_SPEEDS[0])
    }
}

/// A rollout in the view: its trail, how far it went, perturbations.
#[derive(Clone, Debug, Default, Serialize)]
pub struct DsRollout {
    pub trail: Vec<[f64; 2]>,
    pub steps: usize,
    pub perturbations: usize,
    pub done: bool,
}

/// What is being dragged in the view.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum DsDrag {
    Attractor,
    Point,
}

/// The view's transient state (never saved).
#[derive(Default)]
pub struct DsViewState {
    pub method: DsMethod,
    /// The rollout's playback speed, one of [`ROLLOUT_SPEEDS`] (×1 by default).
    pub speed: RolloutSpeed,
    pub rollout: Option<DsRollout>,
    pub dragging: Option<DsDrag>,
    /// Where the attractor was drawn (screen points, for tests).
    pub attractor_screen: Option<[f32; 2]>,
}
