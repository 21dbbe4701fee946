//! The page's warm-up of the browser's compilers.
//!
//! A browser runs wasm first in a baseline compiler and recompiles a
//! function with its optimising one (V8: `Liftoff`, then `TurboFan`) once it
//! has run enough; a function never run is compiled at its first call.
//! After the page opens, few frames run until the user acts: so the first
//! stroke is when the per-frame code (egui, epaint, wgpu) and the
//! per-pen-move refit (DTW, EM, GMR) become hot — V8 spent ~450 ms of a
//! core recompiling ~90 functions during a 30-move stroke (traced) — and
//! the arm view's first opening compiled ~220 functions at their first
//! call (~10 ms of its first frame). On two cores that competes with the
//! frames themselves. So for its first frames, while the user has not
//! pressed anything, the page draws frames, runs the refit of a stroke
//! being drawn on a scratch [`Fitter`] (the first demo growing), lays out
//! changing text, then runs the arm view and its side panel unseen (an
//! invisible `Ui`) until the arm's run is computed: the compilation happens
//! before the user's first stroke or first opening of the arm view, and
//! that opening finds its run ready (when nothing changed since).

use crate::fit::Fitter;
use crate::session::View;
use crate::state::Studio;
use lfd_core::trajectory::Stroke;

/// Frames of the refit warm-up: a second at 60 Hz (at 60 frames plus the
/// arm's, the first stroke recompiled ~60 functions in ~180 ms, about what
/// a second stroke does).
pub const REFIT_FRAMES: usize = 60;
/// At most this many frames in all (the arm phase ends when its run is
/// computed, ~10–30 frames).
pub const MAX_FRAMES: usize = 150;
/// The warm-up's arm computation per frame (the arm view's own is 8 ms).
pub const ARM_BUDGET_S: f64 = 0.002;
/// Frames the arm view is shown once its run is computed (its scene).
pub const ARM_SCENE_FRAMES: usize = 5;

/// The worker's warm-up refits of the open session: enough for its
/// k-means, M-step and DTW (which the page's live refit, warm-started,
/// never runs) to reach V8's optimising compiler there, not in the first
/// large session's refit (traced: ~150 ms of compilation beside its
/// frames). Each is ~1 ms once compiled.
pub const WORKER_REFITS: usize = 16;
/// The warm-up jobs' demos: the open session's first (a session restored
/// at start may be large; the sample has five).
pub const WARM_UP_DEMOS: usize = 8;

/// The warm-up's state.
pub struct WarmUp {
    fitter: Fitter,
    frame: usize,
    /// Frames of the arm phase since the arm's run was computed.
    arm_shown: usize,
    /// Seconds of the arm's computation a frame ([`ARM_BUDGET_S`]): how
    /// many frames the arm phase takes depends on the machine's speed, so a
    /// test that counts frames gives it an unbounded budget.
    pub arm_budget_s: f64,
}

impl Default for WarmUp {
    fn default() -> Self {
        Self {
            fitter: Fitter::default(),
            frame: 0,
            arm_shown: 0,
            arm_budget_s: ARM_BUDGET_S,
        }
    }
}

impl WarmUp {
    /// One frame of the warm-up for `studio`, unseen in `ui`. Returns
    /// whether more frames remain. The studio's document and what it shows
    /// are unchanged; its arm run is computed ahead (what the arm view's
    /// first opening would compute).
    pub fn step(&mut self, studio: &mut Studio, ui: &mut egui::Ui) -> bool {
        self.frame += 1;
        if self.frame > MAX_FRAMES {
            return false;
        }
        if self.frame == 1 {
            warm_up_jobs(studio);
        }
        if self.frame <= REFIT_FRAMES {
            return self.refit_frame(studio, ui.ctx());
        }
        // The arm view and its side panel as they would show, at a smaller
        // arm budget a frame; the view and the budget are put back.
        let shown_view = std::mem::replace(&mut studio.ui.view.view, View::Arm);
        let budget = studio.derived.arm_frame_budget.replace(self.arm_budget_s);
        let rect = ui.max_rect();
        ui.push_id("warm-up", |ui| {
            ui.scope_builder(egui::UiBuilder::new().invisible().max_rect(rect), |ui| {
                studio.controls(ui);
                studio.view_ui(ui, View::Arm);
            });
        });
        studio.derived.arm_frame_budget = budget;
        studio.ui.view.view = shown_view;
        match (studio.derived.arm(), studio.derived.arm_progress()) {
            (Some(_), None) => self.arm_shown += 1,
            // No run and none computing: nothing for the arm to write.
            (None, None) => return false,
            _ => {}
        }
        self.arm_shown < ARM_SCENE_FRAMES
    }

    /// The refit of the first demo's first part, as if it were being
    /// drawn, and text that changes every frame as the timings do while
    /// drawing (its shaping, cached per text, runs only then).
    fn refit_frame(&mut self, studio: &Studio, ctx: &egui::Context) -> bool {
        let content = studio.doc.content();
        let Some(demo) = content.demo_strokes().into_iter().next() else {
            return false;
        };
        let len = (2 + self.frame * demo.len() / REFIT_FRAMES).min(demo.len());
        if let Some(prefix) = prefix(&demo, len) {
            self.fitter.preview(content, &prefix);
        }
        let text = format!(
            "{:.3} ms, {} iterations",
            self.frame as f64 * 0.137,
            self.frame
        );
        for font in [
            egui::FontId::proportional(14.0),
            egui::FontId::monospace(12.0),
        ] {
            ctx.fonts_mut(|fonts| fonts.layout_no_wrap(text.clone(), font, egui::Color32::BLACK));
        }
        true
    }
}

/// The job worker's warm-up, and the page's side of opening a session.
/// A fresh worker compiles at their first call the code its jobs run
/// through — decoding the job, the fit, encoding the answer: ~900
/// functions (traced) for a session's refit and autosave, whose
/// compilation ran beside the frames of the first session opened, with
/// V8's recompilation of what became hot. So the worker is started now
/// and runs those jobs, unheard, on the open session's first
/// [`WARM_UP_DEMOS`] demos ([`Jobs::warm_up`]: every fresh worker after a
/// cancel runs them too), and the page reads that session as it would
/// read a file (its JSON through the incremental reader), the result
/// dropped.
///
/// [`Jobs::warm_up`]: crate::jobs::Jobs::warm_up
fn warm_up_jobs(studio: &mut Studio) {
    use crate::jobs::{Job, RefitJob};
    let mut session = studio.session();
    let demos: Vec<_> = session
        .content
        .demos
        .iter()
        .take(WARM_UP_DEMOS)
        .cloned()
        .collect();
    session.content.demos = demos.into();
    session.content.policies = Default::default();
    session.policy = None;
    let text = session.to_json();
    let _ = std::hint::black_box(crate::session::SessionReader::new(text).finish_now());
    let mut jobs = Vec::new();
    if let Some((demos, _)) =
        crate::fit::resampled_for_job(&session.content).filter(|(d, _)| !d.is_empty())
    {
        let refit = Job::Refit(Box::new(RefitJob {
            demos,
            params: session.content.params.clone(),
        }));
        jobs.extend(std::iter::repeat_n(refit, WORKER_REFITS));
    }
    // Every learner of the Policies mode on one expert lap of its task
    // (their first fit in a worker was the slowest frame of an action).
    let task = studio.doc.content().policies.task();
    let lap = task.expert_demos(1, task.lap_steps(), 0.0, 0);
    jobs.extend(
        lfd_core::policy::Learner::all()
            .into_iter()
            .map(|learner| Job::PolicyFit {
                learner,
                data: lap.clone(),
                task: task.clone(),
            }),
    );
    jobs.push(Job::Autosave(Box::new(session)));
    studio.derived.jobs.warm_up(jobs);
}

/// The first `len` samples of `stroke`.
fn prefix(stroke: &Stroke, len: usize) -> Option<Stroke> {
    let dim = stroke.dim();
    Stroke::new(
        dim,
        stroke.times()[..len].to_vec(),
        stroke.positions()[..len * dim].to_vec(),
    )
    .ok()
}
