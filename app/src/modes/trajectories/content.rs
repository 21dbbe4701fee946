//! The trajectories mode's section of the session: the fit parameters
//! (the models' settings are the model registry's, `crate::models`), with
//! its check. Below the session, which holds it: it names nothing of the
//! mode above.

use lfd_core::dtw::Reference;
use serde::{Deserialize, Serialize};

use crate::error::AppError;
use crate::limits::{self as lim, check_f64, check_usize};

/// Fit parameters the user controls.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FitParams {
    /// Number of GMM components.
    pub k: usize,
    /// Choose K by BIC over `1..=max_k` instead.
    pub choose_k_by_bic: bool,
    pub max_k: usize,
    /// Sakoe–Chiba band radius in samples.
    pub band: usize,
    pub reference: Reference,
    /// Samples per demonstration after resampling.
    pub resample: usize,
    /// Added to every covariance diagonal.
    pub regularization: f64,
    pub seed: u64,
    /// How EM starts: k-means++ (the default: on LASA it reaches the same
    /// or better log-likelihood more often) or equal time slices.
    pub em_start: lfd_core::gmm::GmmInit,
}

impl Default for FitParams {
    fn default() -> Self {
        Self {
            k: 6,
            choose_k_by_bic: false,
            max_k: 10,
            band: 20,
            reference: Reference::First,
            resample: 100,
            regularization: 1e-3,
            seed: 0,
            em_start: lfd_core::gmm::GmmInit::KMeans,
        }
    }
}

impl FitParams {
    /// `demos`: how many the session holds (the fit's rows grow with them).
    pub fn check(&self, demos: usize) -> Result<(), AppError> {
        let bad = |m: String| AppError::Session(m);
        check_usize("params.k", self.k, &lim::K)?;
        check_usize("params.max_k", self.max_k, &lim::K)?;
        check_usize("params.band", self.band, &lim::BAND)?;
        check_usize("params.resample", self.resample, &lim::RESAMPLE)?;
        if demos * self.resample > lim::FIT_ROWS {
            return Err(bad(format!(
                "{} demos × params.resample {} = {} fit rows, more than a fit may have ({})",
                demos,
                self.resample,
                demos * self.resample,
                lim::FIT_ROWS
            )));
        }
        check_f64(
            "params.regularization",
            self.regularization,
            &lim::REGULARIZATION,
        )?;
        if let Reference::Index(i) = self.reference {
            check_usize("params.reference", i, &(0..=demos.saturating_sub(1)))?;
        }
        Ok(())
    }
}
