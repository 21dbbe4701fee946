//! The refit loop: turns the session's demos into fitted models with
//! `lfd-core`'s pipeline, warm-starting EM from the last model while the pen
//! moves. No algorithm lives here, only the choice of what to fit when.

use lfd_core::dtw::{align, DtwParams};
use lfd_core::gmm::{select_k_by_bic, Gmm, GmmParams};
use lfd_core::pipeline::{refit, PipelineOutput, PipelineParams, StageTimings};
use lfd_core::trajectory::{time_position_rows, Stroke};

use crate::models::Models;
use crate::session::{FitParams, Session};

/// Seconds from an arbitrary origin: `Instant` natively, `performance.now()`
/// in the browser (where `std::time::Instant` does not exist).
pub fn clock() -> f64 {
    #[cfg(target_arch = "wasm32")]
    {
        web_sys::window()
            .and_then(|w| w.performance())
            .map_or(0.0, |p| p.now() / 1000.0)
    }
    #[cfg(not(target_arch = "wasm32"))]
    {
        use std::sync::OnceLock;
        static START: OnceLock<std::time::Instant> = OnceLock::new();
        START
            .get_or_init(std::time::Instant::now)
            .elapsed()
            .as_secs_f64()
    }
}

/// What kind of refit ran last.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FitKind {
    /// While drawing: the live stroke included, EM warm-started.
    Preview,
    /// On pen-up or a parameter change: from scratch (k-means++ start).
    Full,
}

/// The latest fit and how it went.
#[derive(Default)]
pub struct Fitter {
    pub output: Option<PipelineOutput>,
    /// Why the last fit failed (the previous output is kept and shown).
    pub error: Option<String>,
    /// `(K, BIC)` when K was chosen by BIC.
    pub bic_scores: Vec<(usize, f64)>,
    pub kind: Option<FitKind>,
    /// Wall time of the whole last refit, seconds.
    pub last_seconds: f64,
    /// Demos left out of the fit (fewer than two samples).
    pub skipped: usize,
    pub fits: usize,
    /// DMP, DMP+GMR and ProMP fitted on the same aligned demos.
    pub models: Option<Models>,
}

/// The core pipeline's parameters for the studio's settings and K.
pub fn pipeline_params(p: &FitParams, k: usize) -> PipelineParams {
    PipelineParams {
        resample: p.resample,
        dtw: DtwParams::new().band(p.band),
        reference: p.reference,
        gmm: GmmParams::new(k)
            .regularization(p.regularization)
            .seed(p.seed),
        regression_points: p.resample,
    }
}

impl Fitter {
    /// Refits the session's demos, plus `live` (the stroke being drawn) if
    /// given. A preview warm-starts EM from the previous model.
    pub fn refit(&mut self, session: &Session, live: Option<&Stroke>, kind: FitKind) {
        let start = clock();
        let mut demos: Vec<Stroke> = session.demo_strokes();
        if let Some(stroke) = live {
            demos.push(stroke.clone());
        }
        let total = demos.len();
        demos.retain(|d| d.len() >= 2);
        self.skipped = total - demos.len();
        self.kind = Some(kind);
        if demos.is_empty() {
            self.output = None;
            self.models = None;
            self.error = None;
            self.bic_scores.clear();
            return;
        }
        let result = self.fit_demos(&demos, &session.params, kind);
        match result {
            Ok(out) => {
                self.output = Some(out);
                // The movement models are fitted when a view shows them.
                self.models = None;
                self.ensure_models(session, session.view.view);
                self.error = None;
            }
            Err(e) => self.error = Some(e.to_string()),
        }
        self.fits += 1;
        self.last_seconds = clock() - start;
    }

    fn fit_demos(
        &mut self,
        demos: &[Stroke],
        params: &FitParams,
        kind: FitKind,
    ) -> lfd_core::Result<PipelineOutput> {
        let mut k = params.k;
        if params.choose_k_by_bic && kind == FitKind::Full {
            let base = pipeline_params(params, 1);
            let resampled = demos
                .iter()
                .map(|d| d.resample_time(params.resample))
                .collect::<lfd_core::Result<Vec<_>>>()?;
            let aligned = align(&resampled, base.reference, &base.dtw)?;
            let rows = time_position_rows(&aligned.aligned)?;
            let selection = select_k_by_bic(&base.gmm, &rows, 3, 1..=params.max_k)?;
            self.bic_scores = selection.scores;
            k = selection.best_k;
        } else if params.choose_k_by_bic {
            // Keep the K the last full fit chose while the pen moves.
            k = self.model().map_or(params.k, Gmm::k);
        } else {
            self.bic_scores.clear();
        }
        let warm = match kind {
            FitKind::Preview => self.model().cloned(),
            FitKind::Full => None,
        };
        refit(demos, &pipeline_params(params, k), warm.as_ref(), &clock)
    }

    /// Fits DMP, DMP+GMR and ProMP on the current output when `view` shows
    /// them (the model, DMP, comparison and arm views) and they are missing.
    pub fn ensure_models(&mut self, session: &Session, view: crate::session::View) {
        use crate::session::View;
        let wanted = matches!(
            view,
            View::Model | View::Dmp | View::Compare | View::Arm | View::Joints
        );
        if wanted && self.models.is_none() {
            if let Some(out) = &self.output {
                self.models = Some(Models::fit(out, session));
            }
        }
    }

    /// The fitted mixture, if any.
    pub fn model(&self) -> Option<&Gmm> {
        self.output.as_ref().map(|o| &o.gmm.model)
    }

    /// Per-stage times of the last successful refit.
    pub fn timings(&self) -> Option<StageTimings> {
        self.output.as_ref().map(|o| o.timings)
    }
}

/// Median seconds of `runs` full refits of `session` (at least one), and the
/// stage timings of the median run: the same measurement natively and in
/// the browser, for comparing the two.
pub fn benchmark_refit(session: &Session, runs: usize) -> (f64, Option<StageTimings>) {
    let mut samples: Vec<(f64, Option<StageTimings>)> = (0..runs.max(1))
        .map(|_| {
            let mut fitter = Fitter::default();
            fitter.refit(session, None, FitKind::Full);
            (fitter.last_seconds, fitter.timings())
        })
        .collect();
    samples.sort_by(|a, b| a.0.total_cmp(&b.0));
    samples.swap_remove(samples.len() / 2)
}

/// [`benchmark_refit`] as JSON (milliseconds).
pub fn benchmark_refit_json(session: &Session, runs: usize) -> String {
    let (median, stages) = benchmark_refit(session, runs);
    serde_json::json!({
        "runs": runs.max(1),
        "demos": session.demos.len(),
        "resample": session.params.resample,
        "k": session.params.k,
        "median_refit_ms": median * 1e3,
        "stages_ms": stages.map(|t| serde_json::json!({
            "resample": t.resample * 1e3, "dtw_align": t.dtw_align * 1e3,
            "gmm_em": t.gmm_em * 1e3, "gmr": t.gmr * 1e3,
        })),
    })
    .to_string()
}
