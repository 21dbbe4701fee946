//! The studio's state as the browser hook (`window.lfdStatus()`) and the
//! tests read it: one typed, serialisable struct.

use serde::Serialize;

use crate::fit::StagesMs;
use crate::models::HandleId;
use crate::state::Studio;

#[derive(Clone, Debug, Serialize)]
pub struct Status {
    pub demos: usize,
    pub strokes: usize,
    pub drawing: bool,
    pub fitted: bool,
    pub k: Option<usize>,
    pub em_iterations: Option<usize>,
    pub log_likelihood: Option<f64>,
    /// Wall time of the last refit.
    pub fit_ms: f64,
    pub stages_ms: Option<StagesMs>,
    pub fits: usize,
    pub fit_error: Option<String>,
    pub notice: Option<String>,
    pub notice_is_error: bool,
    /// The view shown (its saved name) and its mode's.
    pub view: &'static str,
    pub mode: &'static str,
    /// The navigation on the last frame: the mode switcher's buttons on
    /// screen (in the switcher's order), the rows the toolbar and the
    /// views strip took, whether a widget reached past the window's edge,
    /// and the first-start line shown.
    pub mode_tabs_screen: Vec<[f32; 2]>,
    /// The views strip's tabs: each view's saved name and its place.
    pub view_tabs_screen: Vec<(&'static str, [f32; 2])>,
    pub toolbar_rows: usize,
    pub views_rows: usize,
    pub navigation_clipped: bool,
    pub intro: Option<&'static str>,
    /// What the view shown says to do when it has nothing to show yet.
    pub empty_state: Option<&'static str>,
    /// Tubes are drawn through the half-resolution layer (`tube_layer`).
    pub tube_layer: bool,
    /// GMM ellipses are drawn a quad each (`ellipse_layer`).
    pub ellipse_layer: bool,
    /// The page is warming its optimising compiler up (`warm_up`), and the
    /// warm-up frames run so far.
    pub warming_up: bool,
    pub warm_up_frames: usize,
    /// The document's revision (bumped by every change, undo and redo).
    pub revision: u64,
    pub unsaved: bool,
    pub can_undo: bool,
    pub can_redo: bool,
    /// The selected model's label and id.
    pub model: &'static str,
    pub model_id: &'static str,
    /// The selected model's goal handle (world and screen), start handle.
    pub goal: Option<[f64; 2]>,
    pub goal_screen: Option<[f32; 2]>,
    pub start_screen: Option<[f32; 2]>,
    /// The last point of the selected model's reproduction.
    pub rollout_end: Option<Vec<f64>>,
    /// Its middle point (by sample) on screen.
    pub rollout_middle_screen: Option<[f32; 2]>,
    pub via_points: usize,
    /// The via-points' handles on screen, in order.
    pub via_screen: Vec<[f32; 2]>,
    /// BIC chose the largest K allowed (`None`: K was not chosen by BIC).
    pub bic_at_upper_bound: Option<bool>,
    pub arm: Option<crate::modes::arm::ArmStatus>,
    /// An arm run being computed over frames: fraction done and stage.
    pub arm_progress: Option<(f64, &'static str)>,
    pub arm_cancelled: bool,
    /// Kinesthetic teaching in the arm view: what is recorded so far.
    pub arm_teaching: Option<crate::modes::arm::TeachingStatus>,
    /// The page's WebSocket to a robot bridge.
    pub robot_link: Option<crate::robot_link::LinkState>,
    pub characters: Option<crate::modes::characters::CharacterStatus>,
    pub command_bar_screen: Option<[f32; 2]>,
    pub speak_button_screen: Option<[f32; 2]>,
    /// The DS view's field and rollout (when it is shown).
    pub ds: Option<crate::modes::ds::DsStatus>,
    /// The Representations view's measured table (when it was shown).
    pub representations: Vec<crate::derived::RepresentationRow>,
    /// The jobs under way (fits off the UI thread): their slot, seconds so
    /// far and progress (0…1); answers dropped because a newer job
    /// superseded theirs.
    pub jobs: Vec<(crate::jobs::Slot, f64, f64)>,
    pub jobs_dropped_stale: usize,
    /// Progress reports received for jobs under way since the start, per
    /// slot.
    pub jobs_progress_reports: std::collections::BTreeMap<crate::jobs::Slot, usize>,
    /// Warm-up jobs the backend's fresh runners answered (the page's
    /// worker; never shown as a job's answer), and how many each fresh
    /// runner is given.
    pub jobs_warm_up: (usize, usize),
    /// A full refit of a large session running in the background: seconds
    /// so far (the last fit is shown meanwhile).
    pub refitting: Option<f64>,
    /// While it runs, whether a fit of a subsample is shown (which).
    pub preview_of: Option<crate::fit::SubsamplePreview>,
    /// A large session file being read over frames: how far (0…1).
    pub reading: Option<f64>,
    /// Whether jobs run in the background (a worker, a thread).
    pub jobs_in_background: bool,
    /// The memory this instance holds, MB: the wasm memory in the page
    /// (the job worker's instance is apart), the resident set natively.
    pub memory_mb: Option<f64>,
    /// The Policies mode (when it is shown).
    pub policies: Option<crate::modes::policies::PolicyStatus>,
}

impl Studio {
    /// The status for tests and tooling.
    pub fn status(&self) -> Status {
        Status::of(self)
    }
}

impl Status {
    pub fn of(studio: &Studio) -> Self {
        let content = studio.doc.content();
        let fitter = &studio.derived.fitter;
        let out = fitter.output.as_ref();
        let panel = crate::models::selected(&content.models);
        let fitted = studio.derived.model(panel.id());
        let handles = fitted
            .and_then(|f| f.model.as_ref().ok())
            .map(|m| panel.handles(&content.models, m.as_ref()))
            .unwrap_or_default();
        let find = |id: HandleId| handles.iter().find(|h| h.id == id).map(|h| h.position);
        let screen = |p: Option<[f64; 2]>| {
            let p = p?;
            studio.world_to_screen(p).map(|s| [s.x, s.y])
        };
        let rollout_end = fitted
            .and_then(|f| f.reproduction.as_ref().ok())
            .map(|r| r.trajectory.point(r.trajectory.len() - 1).to_vec());
        let rollout_middle_screen =
            fitted
                .and_then(|f| f.reproduction.as_ref().ok())
                .and_then(|r| {
                    let p = r.trajectory.point(r.trajectory.len() / 2);
                    screen(Some([*p.first()?, *p.get(1)?]))
                });
        let notice = studio.ui.notice.as_ref();
        Self {
            demos: content.demos.len(),
            strokes: content.demos.iter().map(|d| d.strokes().len()).sum(),
            drawing: studio.ui.live.is_some(),
            fitted: out.is_some(),
            k: out.map(|o| o.gmm.model.k()),
            em_iterations: out.map(|o| o.gmm.iterations),
            log_likelihood: out.map(|o| o.gmm.log_likelihood),
            fit_ms: fitter.last_seconds * 1e3,
            stages_ms: fitter.timings().map(StagesMs::from),
            fits: fitter.fits,
            fit_error: fitter.error.as_ref().map(ToString::to_string),
            notice: notice.map(|n| n.text.clone()),
            notice_is_error: notice.is_some_and(|n| n.is_error),
            view: studio.ui.view.view.name(),
            mode: studio.mode().name(),
            mode_tabs_screen: studio.ui.nav.mode_tabs_at.clone(),
            view_tabs_screen: studio
                .ui
                .nav
                .view_tabs_at
                .iter()
                .map(|(v, at)| (v.name(), *at))
                .collect(),
            toolbar_rows: studio.ui.nav.toolbar_rows,
            views_rows: studio.ui.nav.views_rows,
            navigation_clipped: studio.ui.nav.clipped,
            intro: studio
                .ui
                .nav
                .shows_intro(studio.mode())
                .then(|| studio.modes.entry(studio.mode()).intro),
            empty_state: studio
                .modes
                .view(studio.ui.view.view)
                .and_then(|v| v.empty_state(studio))
                .map(|e| e.text),
            tube_layer: studio.ui.tube_layer,
            ellipse_layer: studio.ui.ellipse_layer,
            warming_up: studio.ui.warming_up,
            warm_up_frames: studio.ui.warm_up_frames,
            revision: studio.doc.revision(),
            unsaved: studio.doc.has_unsaved_changes(),
            can_undo: studio.doc.can_undo(),
            can_redo: studio.doc.can_redo(),
            model: panel.label(),
            model_id: panel.id().name(),
            goal: find(HandleId::Goal),
            goal_screen: screen(find(HandleId::Goal)),
            start_screen: screen(find(HandleId::Start)),
            rollout_end,
            rollout_middle_screen,
            via_points: handles
                .iter()
                .filter(|h| matches!(h.id, HandleId::Via(_)))
                .count(),
            via_screen: handles
                .iter()
                .filter(|h| matches!(h.id, HandleId::Via(_)))
                .filter_map(|h| screen(Some(h.position)))
                .collect(),
            bic_at_upper_bound: fitter.bic.as_ref().map(|b| b.at_upper_bound),
            arm: crate::modes::arm::status(studio),
            arm_progress: studio
                .derived
                .arm_progress()
                .map(|p| (p.fraction(), p.stage)),
            arm_cancelled: studio.derived.arm_cancelled(),
            arm_teaching: crate::modes::arm::teaching_status(studio),
            robot_link: crate::modes::arm::link_status(studio),
            characters: crate::modes::characters::status(studio),
            command_bar_screen: studio.ui.command_bar_at,
            speak_button_screen: studio.ui.speak_button_at,
            ds: (studio.ui.view.view == crate::session::View::Ds)
                .then(|| crate::modes::ds::status(studio)),
            representations: studio.derived.representations.rows.clone(),
            jobs: studio
                .derived
                .jobs
                .all_pending()
                .map(|(slot, p)| (slot, crate::platform::clock() - p.started, p.progress))
                .collect(),
            jobs_dropped_stale: studio.derived.jobs.dropped_stale,
            jobs_progress_reports: studio.derived.jobs.progress_reports.clone(),
            jobs_warm_up: studio.derived.jobs.warm_up_progress(),
            refitting: studio
                .derived
                .refitting()
                .map(|since| crate::platform::clock() - since),
            jobs_in_background: studio.derived.jobs.is_background(),
            preview_of: studio.derived.fitter.preview_of,
            memory_mb: memory_bytes().map(|b| b as f64 / 1e6),
            reading: studio.ui.reading.as_ref().map(|(_, r)| r.progress()),
            policies: (studio.ui.view.view == crate::session::View::Policies)
                .then(|| crate::modes::policies::status(studio)),
        }
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }
}

/// The memory of this instance: wasm pages in the page, the resident set
/// natively (Linux `/proc/self/statm`).
pub(crate) fn memory_bytes() -> Option<u64> {
    #[cfg(target_arch = "wasm32")]
    {
        Some(core::arch::wasm32::memory_size(0) as u64 * 65_536)
    }
    #[cfg(not(target_arch = "wasm32"))]
    {
        let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
        let pages: u64 = statm.split_whitespace().nth(1)?.parse().ok()?;
        Some(pages * 4096)
    }
}
