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
    pub arm: Option<ArmStatus>,
    /// An arm run being computed over frames: fraction done and stage.
    pub arm_progress: Option<(f64, &'static str)>,
    pub arm_cancelled: bool,
    pub characters: Option<CharacterStatus>,
    pub command_bar_screen: Option<[f32; 2]>,
    pub speak_button_screen: Option<[f32; 2]>,
    /// The DS view's field and rollout (when it is shown).
    pub ds: Option<crate::views::DsStatus>,
    /// The Representations view's measured table (when it was shown).
    pub representations: Vec<crate::views::RepresentationRow>,
    /// The Policies mode (when it is shown).
    pub policies: Option<crate::views::PolicyStatus>,
}

/// The character mode: the library, what was written, what was recognised.
#[derive(Clone, Debug, Default, Serialize)]
pub struct CharacterStatus {
    pub taught: String,
    pub library: Vec<String>,
    pub library_error: Option<String>,
    pub learn_ms: f64,
    pub written: Vec<WrittenStatus>,
    /// Ranked candidates of the last `recognise`.
    pub recognised: Vec<(String, f64)>,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct WrittenStatus {
    pub character: String,
    pub strokes: Vec<String>,
    /// Each composed stroke's mean DTW distance to its layout (box units).
    pub layout_distances: Vec<f64>,
    /// Layout strokes nothing in the library matches (1-based).
    pub missing: Vec<usize>,
    pub error: Option<String>,
}

/// The arm's run and playback.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ArmStatus {
    pub error: Option<String>,
    pub time: f64,
    pub duration: f64,
    pub playing: bool,
    /// 1-based trial shown, of `trials`.
    pub trial: usize,
    pub trials: usize,
    pub rmse_first: Option<f64>,
    pub rmse_last: Option<f64>,
    pub tip_rmse_mm: Vec<f64>,
    pub ik_max_error_mm: f64,
    pub ink_runs: usize,
    pub ink_points: usize,
    pub compute_ms: f64,
    /// The 3D renderer is installed.
    pub gpu: bool,
    /// The scene's samples per pixel (`scene3d::scene_samples`: 1 in the
    /// page on a software rasteriser) and whether the adapter is one.
    pub samples: u32,
    pub software_rasteriser: bool,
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
            intro: studio.ui.nav.intro(studio.mode()),
            empty_state: crate::views::panel(studio.ui.view.view)
                .empty_state(studio)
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
            arm: arm_status(studio),
            arm_progress: studio
                .derived
                .arm_progress()
                .map(|p| (p.fraction(), p.stage)),
            arm_cancelled: studio.derived.arm_cancelled(),
            characters: character_status(studio),
            command_bar_screen: studio.ui.command_bar_at,
            speak_button_screen: studio.ui.speak_button_at,
            ds: (studio.ui.view.view == crate::session::View::Ds)
                .then(|| crate::views::ds::status(studio)),
            representations: studio.derived.representations.rows.clone(),
            policies: (studio.ui.view.view == crate::session::View::Policies)
                .then(|| crate::views::policies::status(studio)),
        }
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }
}

fn arm_status(studio: &Studio) -> Option<ArmStatus> {
    let arm = studio.derived.arm()?;
    let run = match &arm.run {
        Ok(run) => run,
        Err(e) => {
            return Some(ArmStatus {
                error: Some(e.to_string()),
                ..ArmStatus::default()
            })
        }
    };
    let shown = run.trial_index(studio.doc.content().arm.shown_trial);
    let playback = &studio.ui.arm_playback;
    let time = playback.time.min(run.duration());
    let ink = run.ink(shown, time);
    Some(ArmStatus {
        error: None,
        time,
        duration: run.duration(),
        playing: playback.playing,
        trial: shown + 1,
        trials: run.trials.len(),
        rmse_first: run.trials.first().map(|t| t.rmse),
        rmse_last: run.trials.last().map(|t| t.rmse),
        tip_rmse_mm: run.tip_rmse.iter().map(|r| r * 1e3).collect(),
        ik_max_error_mm: run.writing.max_tip_error() * 1e3,
        ink_runs: ink.len(),
        ink_points: ink.iter().map(Vec::len).sum(),
        compute_ms: arm.seconds * 1e3,
        gpu: studio.ui.gpu_scene.is_some(),
        samples: studio.ui.gpu_scene.map_or(0, |g| g.samples),
        software_rasteriser: studio.ui.gpu_scene.is_some_and(|g| g.software),
    })
}

fn character_status(studio: &Studio) -> Option<CharacterStatus> {
    let work = studio.derived.characters()?;
    let content = studio.doc.content();
    let (taught, library, library_error) = match &work.library {
        Ok(l) => (
            l.taught.clone(),
            l.primitives.iter().map(|p| p.name.clone()).collect(),
            None,
        ),
        Err(e) => (String::new(), Vec::new(), Some(e.to_string())),
    };
    let written = content
        .characters
        .written
        .iter()
        .zip(&work.compositions)
        .map(|(c, comp)| match comp {
            Ok(comp) => WrittenStatus {
                character: c.to_string(),
                strokes: comp.strokes.iter().map(|s| s.primitive.clone()).collect(),
                layout_distances: comp.strokes.iter().map(|s| s.layout_distance).collect(),
                missing: comp.missing.iter().map(|m| m.layout_stroke + 1).collect(),
                error: None,
            },
            Err(e) => WrittenStatus {
                character: c.to_string(),
                error: Some(e.to_string()),
                ..WrittenStatus::default()
            },
        })
        .collect();
    Some(CharacterStatus {
        taught,
        library,
        library_error,
        learn_ms: work.seconds * 1e3,
        written,
        recognised: studio
            .ui
            .recognition
            .as_ref()
            .map(|r| {
                r.characters
                    .iter()
                    .map(|c| (c.character.clone(), c.distance))
                    .collect()
            })
            .unwrap_or_default(),
    })
}
