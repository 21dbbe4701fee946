//! The mode's status (for tests and the page's JS API).

use egui::{Pos2, Vec2};
use serde::Serialize;

use super::state::{Compared, ForwardErrors, PolicyViewState};
use crate::state::Studio;

/// What the status reports of the mode.
#[derive(Clone, Debug, Serialize)]
pub struct PolicyStatus {
    pub road_length: f64,
    pub teacher_pairs: usize,
    pub aggregated_pairs: usize,
    pub learner: &'static str,
    pub driving_steps: Option<usize>,
    pub labelling: Option<(usize, usize)>,
    /// A user-taught CBA lap: steps, requests, waiting for the user.
    pub cba: Option<(usize, usize, bool)>,
    pub compared: Vec<Compared>,
    pub forward: Option<ForwardErrors>,
    pub lesson: usize,
    pub fit_error: Option<String>,
    pub canvas_rect: Option<[f32; 4]>,
    pub road_closed: bool,
    /// The buttons waiting for background work, in order.
    pub waiting: Vec<&'static str>,
    pub fit_cancelled: bool,
}

pub fn status(studio: &Studio) -> PolicyStatus {
    let p = &studio.doc.content().policies;
    let fresh = PolicyViewState::default();
    let s = super::state(studio).unwrap_or(&fresh);
    PolicyStatus {
        road_length: p.road().length(),
        teacher_pairs: p.teacher.len(),
        aggregated_pairs: p.aggregated.len(),
        learner: p.learner.label(),
        driving_steps: s.driving.as_ref().map(|d| d.steps),
        labelling: s
            .labelling
            .as_ref()
            .map(|l| (l.labels.len(), l.poses.len())),
        cba: s.cba.as_ref().map(|c| (c.steps, c.requests, c.waiting)),
        compared: s.compared.clone(),
        forward: s.forward.clone(),
        lesson: s.lesson,
        fit_error: studio.derived.policy.error().map(ToString::to_string),
        canvas_rect: s.canvas_rect,
        road_closed: p.road().closed,
        waiting: s.waiting.iter().map(|a| a.name()).collect(),
        fit_cancelled: studio.derived.policy.cancelled(),
    }
}

/// The screen point of a world point on the last road canvas.
pub fn road_to_screen(studio: &Studio, p: [f64; 2]) -> Option<Pos2> {
    let (c, centre, scale) = super::state(studio)?.frame?;
    Some(
        c + Vec2::new(
            ((p[0] - centre[0]) as f32) * scale,
            -((p[1] - centre[1]) as f32) * scale,
        ),
    )
}
