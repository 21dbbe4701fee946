//! The live refit every view of the studio stands on: resample the
//! demonstrations → DTW-align them to a reference → fit a GMM on
//! `(t, position)` → GMR along time. The benchmark times exactly this.
//!
//! `std::time::Instant` does not exist on `wasm32-unknown-unknown`, so the
//! caller passes a clock (seconds as `f64`): `Instant` natively,
//! `performance.now()` in the browser.

use serde::{Deserialize, Serialize};

use crate::dtw::{align, Alignment, DtwParams, Reference};
use crate::error::{Error, Result};
use crate::gmm::{Gmm, GmmFit, GmmParams};
use crate::gmr::GmrTrajectory;
use crate::trajectory::{time_position_rows, Stroke};

/// Everything the refit needs besides the demonstrations.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PipelineParams {
    /// Samples per demonstration after resampling (uniform in time).
    pub resample: usize,
    /// DTW parameters (band radius, cost).
    pub dtw: DtwParams,
    /// Which demonstration the others are aligned to.
    pub reference: Reference,
    /// GMM fit on `(t, position)` rows.
    pub gmm: GmmParams,
    /// Number of GMR query times along the reference's duration.
    pub regression_points: usize,
}

impl Default for PipelineParams {
    fn default() -> Self {
        Self {
            resample: 200,
            dtw: DtwParams::new().band(20),
            reference: Reference::First,
            gmm: GmmParams::new(6),
            regression_points: 200,
        }
    }
}

/// Seconds spent per stage.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTimings {
    pub resample: f64,
    pub dtw_align: f64,
    pub gmm_em: f64,
    pub gmr: f64,
}

impl StageTimings {
    /// Sum of the stages.
    pub fn total(&self) -> f64 {
        self.resample + self.dtw_align + self.gmm_em + self.gmr
    }
}

/// What one refit produces (serde: a refit can run in a worker).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PipelineOutput {
    pub resampled: Vec<Stroke>,
    pub alignment: Alignment,
    pub gmm: GmmFit,
    /// Query times of the regression, `(regression_points,)`.
    pub query_times: Vec<f64>,
    /// GMR of position on time at `query_times`.
    pub regression: GmrTrajectory,
    pub timings: StageTimings,
}

/// Runs the refit. `warm_start` is the previous model (same K): EM starts
/// from it instead of k-means. `clock` returns seconds.
pub fn refit(
    demos: &[Stroke],
    params: &PipelineParams,
    warm_start: Option<&Gmm>,
    clock: &dyn Fn() -> f64,
) -> Result<PipelineOutput> {
    if demos.is_empty() {
        return Err(Error::NoDemonstrations);
    }
    if params.regression_points < 2 {
        return Err(Error::below(
            "regression_points",
            params.regression_points,
            2,
        ));
    }
    let t0 = clock();
    let resampled = demos
        .iter()
        .map(|d| d.resample_time(params.resample))
        .collect::<Result<Vec<_>>>()?;
    let resample_seconds = clock() - t0;
    let mut out = refit_resampled(resampled, params, warm_start, clock)?;
    out.timings.resample = resample_seconds;
    Ok(out)
}

/// [`refit`] of demos already resampled to `params.resample` samples (what
/// a job is sent: a tenth of a 1 000-sample session's bytes).
pub fn refit_resampled(
    resampled: Vec<Stroke>,
    params: &PipelineParams,
    warm_start: Option<&Gmm>,
    clock: &dyn Fn() -> f64,
) -> Result<PipelineOutput> {
    if resampled.is_empty() {
        return Err(Error::NoDemonstrations);
    }
    if params.regression_points < 2 {
        return Err(Error::below(
            "regression_points",
            params.regression_points,
            2,
        ));
    }
    let mut timings = StageTimings::default();
    let t1 = clock();
    let alignment = align(&resampled, params.reference, &params.dtw)?;
    crate::progress::report(0.1)?;
    let t2 = clock();
    let rows = time_position_rows(&alignment.aligned)?;
    let dim = rows.dim();
    // EM is nearly all of a cold refit's work (see the benchmark's stages).
    let gmm = crate::progress::stage(0.1, 0.98, || match warm_start {
        Some(previous) => params.gmm.fit_warm_rows(&rows, previous),
        None => params.gmm.fit_rows(&rows),
    })?;
    let t3 = clock();
    let reference = &alignment.aligned[alignment.reference];
    let (start, end) = (reference.start_time(), reference.end_time());
    let n = params.regression_points;
    let query_times: Vec<f64> = (0..n)
        .map(|i| start + (end - start) * i as f64 / (n - 1) as f64)
        .collect();
    let outputs: Vec<usize> = (1..dim).collect();
    let regression = gmm
        .model
        .condition(&[0], &outputs)?
        .predict_many(&query_times)?;
    let t4 = clock();
    timings.dtw_align = t2 - t1;
    timings.gmm_em = t3 - t2;
    timings.gmr = t4 - t3;
    Ok(PipelineOutput {
        resampled,
        alignment,
        gmm,
        query_times,
        regression,
        timings,
    })
}
