//! The refit loop: turns the content's demos into the pipeline's fit with
//! `lfd-core` (resample → DTW → GMM → GMR), memoised on the demos' revision
//! and the fit parameters; while the pen moves, a preview refit includes the
//! live stroke and warm-starts EM from the last model. No algorithm lives
//! here, only the choice of what to fit when.

use lfd_core::dtw::{align, DtwParams, Reference};
use lfd_core::gmm::{select_k_by_bic, Gmm, GmmParams};
use lfd_core::pipeline::{refit, PipelineOutput, PipelineParams, StageTimings};
use lfd_core::trajectory::{time_position_rows, Stroke};

use crate::clock::clock;
use crate::error::AppError;
use crate::session::{Content, FitParams};

/// What kind of refit ran last.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum FitKind {
    /// While drawing: the live stroke included, EM warm-started.
    Preview,
    /// On pen-up or a parameter change: from scratch (k-means++ start).
    Full,
}

/// How BIC chose K on the last full fit.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BicChoice {
    /// `(K, BIC)` for every K tried.
    pub scores: Vec<(usize, f64)>,
    pub best_k: usize,
    /// The best K was the largest allowed: the cap chose, not the criterion.
    pub at_upper_bound: bool,
}

/// The latest fit and how it went.
#[derive(Default)]
pub struct Fitter {
    pub output: Option<PipelineOutput>,
    /// Why the last fit failed (the previous output is kept and shown).
    pub error: Option<AppError>,
    pub bic: Option<BicChoice>,
    pub kind: Option<FitKind>,
    /// Wall time of the whole last refit, seconds.
    pub last_seconds: f64,
    /// Demos left out of the fit (fewer than two samples).
    pub skipped: usize,
    pub fits: usize,
    /// Bumped whenever `output` changes: what the models are keyed on.
    pub serial: u64,
    /// The demos' revision and the parameters of the last full fit.
    key: Option<(u64, FitParams)>,
    /// A full fit running as a job: its key and when it started.
    pub refitting: Option<(String, f64)>,
    /// What is shown meanwhile, when it is a fit of a subsample.
    pub preview_of: Option<SubsamplePreview>,
}

/// A preview fitted on every `every`-th demo: `shown` of `of`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SubsamplePreview {
    pub every: usize,
    pub shown: usize,
    pub of: usize,
}

/// A full refit over this many units of EM work (demos × samples ×
/// components) runs as a job where jobs run in the background: about 5 ms
/// of EM in the page at the sample's rate (3 000 units: 0.6 ms), so the
/// drawing sessions of a lesson (≤ 20 demos of 100 samples, K = 6:
/// 12 000) stay on the UI thread, refitted in the frame of the pen-up.
pub const BACKGROUND_REFIT_WORK: usize = 20_000;

/// The demos a fit uses (those with at least two samples) and how many
/// were left out.
fn fit_demos_of(content: &Content, live: Option<&Stroke>) -> (Vec<Stroke>, usize) {
    let mut demos: Vec<Stroke> = content.demo_strokes();
    if let Some(stroke) = live {
        demos.push(stroke.clone());
    }
    let total = demos.len();
    demos.retain(|d| d.len() >= 2);
    let skipped = total - demos.len();
    (demos, skipped)
}

/// EM's work of a refit: rows × components (BIC tries K = 1…`max_k`).
pub fn refit_work(demos: usize, params: &FitParams) -> usize {
    let components = if params.choose_k_by_bic {
        params.max_k * (params.max_k + 1) / 2
    } else {
        params.k
    };
    demos * params.resample * components
}

/// A full fit from scratch (k-means++ start) of `demos`, K chosen by BIC
/// when asked: what the UI thread and a job both run.
pub fn full_fit(
    demos: &[Stroke],
    params: &FitParams,
    clock: &dyn Fn() -> f64,
) -> lfd_core::Result<(PipelineOutput, Option<BicChoice>)> {
    check_work(demos.len(), params)?;
    full_fit_resampled(resample_all(demos, params)?, params, clock)
}

/// Every demo resampled to the fit's sample count (what a refit job is
/// sent instead of the demos themselves).
pub fn resample_all(demos: &[Stroke], params: &FitParams) -> lfd_core::Result<Vec<Stroke>> {
    demos
        .iter()
        .map(|d| d.resample_time(params.resample))
        .collect()
}

/// [`full_fit`] of demos [`resample_all`] gave, without the live fit's
/// bound on EM's work: what a job runs (with progress, cancellable), so a
/// session beyond the bound is fitted in the background, not refused.
pub fn full_fit_resampled(
    resampled: Vec<Stroke>,
    params: &FitParams,
    clock: &dyn Fn() -> f64,
) -> lfd_core::Result<(PipelineOutput, Option<BicChoice>)> {
    let mut k = params.k;
    let mut bic = None;
    if params.choose_k_by_bic {
        let base = pipeline_params(params, params.max_k);
        let aligned = align(&resampled, base.reference, &base.dtw)?;
        let rows = time_position_rows(&aligned.aligned)?;
        // Σ K of BIC's fits against one of K: most of the work.
        let selection =
            lfd_core::progress::stage(0.0, 0.8, || select_k_by_bic(&base.gmm, &rows, rows.dim()))?;
        k = selection.best_k;
        bic = Some(BicChoice {
            scores: selection.scores,
            best_k: selection.best_k,
            at_upper_bound: selection.at_upper_bound,
        });
    }
    let from = if bic.is_some() { 0.8 } else { 0.0 };
    let out = lfd_core::progress::stage(from, 1.0, || {
        lfd_core::pipeline::refit_resampled(resampled, &pipeline_params(params, k), None, clock)
    })?;
    Ok((out, bic))
}

/// The stride of the demos a preview fits while a large session's full
/// fit runs in the background: every `m`-th demo, `m` the least that keeps
/// the preview's EM work within [`BACKGROUND_REFIT_WORK`] (a fit of a
/// few milliseconds on the UI thread).
pub fn preview_subsample(demos: usize, params: &FitParams) -> usize {
    let per_demo = refit_work(1, params).max(1);
    let fits = (BACKGROUND_REFIT_WORK / per_demo).max(1);
    demos.div_ceil(fits).max(1)
}

/// EM's work bounded, so one refit stays near a fifth of a second natively.
fn check_work(demos: usize, params: &FitParams) -> lfd_core::Result<()> {
    let work = refit_work(demos, params);
    if work > crate::limits::FIT_WORK {
        return Err(lfd_core::Error::invalid(
            "resample",
            format!(
                "{demos} demos × {} samples × {} components is {work} units of EM work, more \
                 than a live fit does ({}): lower the resample count or K",
                params.resample,
                work / (demos * params.resample).max(1),
                crate::limits::FIT_WORK
            ),
        ));
    }
    Ok(())
}

/// The core pipeline's parameters for the studio's settings and K.
pub fn pipeline_params(p: &FitParams, k: usize) -> PipelineParams {
    PipelineParams {
        resample: p.resample,
        dtw: DtwParams::new().band(p.band),
        reference: p.reference,
        gmm: GmmParams::new(k)
            .regularization(p.regularization)
            .seed(p.seed)
            .init(p.em_start),
        regression_points: p.resample,
    }
}

impl Fitter {
    /// A full refit when the demos or the parameters changed since the last.
    /// Returns whether it ran.
    pub fn ensure(&mut self, content: &Content, demos_revision: u64) -> bool {
        let key = (demos_revision, content.params.clone());
        if self.key.as_ref() == Some(&key) {
            return false;
        }
        self.key = Some(key);
        self.run(content, None, FitKind::Full);
        true
    }

    /// A refit including the stroke being drawn, warm-started. The next
    /// [`Self::ensure`] fits from scratch again.
    pub fn preview(&mut self, content: &Content, live: &Stroke) {
        self.key = None;
        self.run(content, Some(live), FitKind::Preview);
    }

    fn run(&mut self, content: &Content, live: Option<&Stroke>, kind: FitKind) {
        let start = clock();
        let (demos, skipped) = fit_demos_of(content, live);
        self.skipped = skipped;
        self.kind = Some(kind);
        if demos.is_empty() {
            self.output = None;
            self.error = None;
            self.bic = None;
            self.serial += 1;
            return;
        }
        match self.fit_demos(&demos, &content.params, kind) {
            Ok(out) => {
                self.output = Some(out);
                self.error = None;
            }
            Err(e) => self.error = Some(e.into()),
        }
        self.serial += 1;
        self.fits += 1;
        self.last_seconds = clock() - start;
    }

    fn fit_demos(
        &mut self,
        demos: &[Stroke],
        params: &FitParams,
        kind: FitKind,
    ) -> lfd_core::Result<PipelineOutput> {
        if kind == FitKind::Full {
            let (out, bic) = full_fit(demos, params, &clock)?;
            self.bic = bic;
            return Ok(out);
        }
        check_work(demos.len(), params)?;
        // Keep the K the last full fit chose while the pen moves.
        let k = match params.choose_k_by_bic {
            true => self.model().map_or(params.k, Gmm::k),
            false => params.k,
        };
        if !params.choose_k_by_bic {
            self.bic = None;
        }
        let warm = self.model().cloned();
        let mut pipeline = pipeline_params(params, k);
        // The medoid compares every pair of demos: it is found on full fits
        // only; a preview (the live stroke last) keeps the last full fit's.
        if let (Reference::Medoid, Some(out)) = (params.reference, self.output.as_ref()) {
            pipeline.reference = Reference::Index(out.alignment.reference);
        }
        refit(demos, &pipeline, warm.as_ref(), &clock)
    }

    /// A full refit of `content` to run as a job, when one is due and
    /// large (over [`BACKGROUND_REFIT_WORK`]): its key and the demos. The
    /// fit's key is taken now, so it is not asked again while it runs.
    pub fn background_refit(
        &mut self,
        content: &Content,
        demos_revision: u64,
    ) -> Option<(String, Vec<Stroke>, FitParams)> {
        let key = (demos_revision, content.params.clone());
        if self.key.as_ref() == Some(&key) {
            return None;
        }
        // Counted first, without copying the demos: a small refit runs here.
        let samples = |d: &lfd_core::trajectory::Demonstration| {
            d.strokes().iter().map(Stroke::len).sum::<usize>()
        };
        let fitted = content.demos.iter().filter(|d| samples(d) >= 2).count();
        if fitted == 0 || refit_work(fitted, &content.params) <= BACKGROUND_REFIT_WORK {
            return None;
        }
        let (resampled, skipped) = resampled_for_job(content)?;
        let name = format!("{demos_revision} {:?}", content.params);
        self.key = Some(key);
        self.skipped = skipped;
        self.refitting = Some((name.clone(), clock()));
        if self.output.is_none() {
            self.preview_subsample(&resampled, &content.params);
        }
        Some((name, resampled, content.params.clone()))
    }

    /// Shows a fit of every m-th demo ([`preview_subsample`]) while the
    /// full fit runs: a large session just opened shows something at once.
    fn preview_subsample(&mut self, resampled: &[Stroke], params: &FitParams) {
        let every = preview_subsample(resampled.len(), params);
        let sub: Vec<Stroke> = resampled.iter().step_by(every).cloned().collect();
        let shown = sub.len();
        if let Ok((out, bic)) = full_fit_resampled(sub, params, &clock) {
            self.output = Some(out);
            self.bic = bic;
            self.error = None;
            self.serial += 1;
            self.preview_of = Some(SubsamplePreview {
                every,
                shown,
                of: resampled.len(),
            });
        }
    }

    /// A background refit's answer (for the key it was asked with).
    pub fn finish_background(
        &mut self,
        result: Result<(PipelineOutput, Option<BicChoice>), String>,
    ) {
        let started = self.refitting.take().map_or(clock(), |(_, t)| t);
        self.kind = Some(FitKind::Full);
        self.preview_of = None;
        match result {
            Ok((out, bic)) => {
                self.output = Some(out);
                self.bic = bic;
                self.error = None;
            }
            Err(e) => self.error = Some(AppError::Job(e)),
        }
        self.serial += 1;
        self.fits += 1;
        self.last_seconds = clock() - started;
    }

    /// Forgets the last fit (another session was opened: its fit is not
    /// this one's to show while a large refit runs).
    pub fn forget(&mut self) {
        self.output = None;
        self.error = None;
        self.serial += 1;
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

/// Median milliseconds of full refits, and the stages of the median run.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RefitBenchmark {
    pub runs: usize,
    pub demos: usize,
    pub resample: usize,
    pub k: usize,
    pub median_refit_ms: f64,
    /// The mean: finer than the median where the clock is coarse (the
    /// page's `performance.now` ticks in 0.1 ms).
    pub mean_refit_ms: f64,
    pub stages_ms: Option<StagesMs>,
}

/// Stage times in milliseconds.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct StagesMs {
    pub resample: f64,
    pub dtw_align: f64,
    pub gmm_em: f64,
    pub gmr: f64,
    pub total: f64,
}

impl From<StageTimings> for StagesMs {
    fn from(t: StageTimings) -> Self {
        Self {
            resample: t.resample * 1e3,
            dtw_align: t.dtw_align * 1e3,
            gmm_em: t.gmm_em * 1e3,
            gmr: t.gmr * 1e3,
            total: t.total() * 1e3,
        }
    }
}

/// `runs` full refits of `content` (at least one): the same measurement
/// natively (`lfd-studio bench-refit`) and in the browser (`lfdBenchRefit`).
pub fn benchmark_refit(content: &Content, runs: usize) -> RefitBenchmark {
    let mut samples: Vec<(f64, Option<StageTimings>)> = (0..runs.max(1))
        .map(|_| {
            let mut fitter = Fitter::default();
            fitter.ensure(content, 0);
            (fitter.last_seconds, fitter.timings())
        })
        .collect();
    let mean = samples.iter().map(|s| s.0).sum::<f64>() / samples.len() as f64;
    samples.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (median, stages) = samples.swap_remove(samples.len() / 2);
    RefitBenchmark {
        runs: runs.max(1),
        demos: content.demos.len(),
        resample: content.params.resample,
        k: content.params.k,
        median_refit_ms: median * 1e3,
        mean_refit_ms: mean * 1e3,
        stages_ms: stages.map(StagesMs::from),
    }
}

/// The demos as a refit job carries them: resampled here (a single-stroke
/// demo straight from the session, not copied first), so the job carries
/// a tenth of a 1 000-sample session; and how many demos were left out
/// (under two samples). `None` when a demo cannot be resampled (then it is
/// fitted, and refused, here).
pub fn resampled_for_job(content: &Content) -> Option<(Vec<Stroke>, usize)> {
    let mut skipped = 0;
    let mut resampled = Vec::with_capacity(content.demos.len());
    for demo in content.demos.iter() {
        let joined;
        let stroke = match demo.strokes() {
            [one] => one,
            _ => {
                joined = demo.concatenated();
                &joined
            }
        };
        if stroke.len() < 2 {
            skipped += 1;
            continue;
        }
        resampled.push(stroke.resample_time(content.params.resample).ok()?);
    }
    Some((resampled, skipped))
}
