//! The movement models fitted on the same aligned demos as the GMM: DMP
//! (reference demo), DMP+GMR and ProMP (all demos). Fitting happens on every
//! refit; dragging a handle only re-runs the cheap reproduction.

use lfd_core::dmp::{Dmp, DmpConfig, DmpGmr, DmpParams};
use lfd_core::gmm::GmmParams;
use lfd_core::metrics::{evaluate, mean_stroke, Metrics};
use lfd_core::pipeline::PipelineOutput;
use lfd_core::promp::{ProMp, ProMpParams, ProMpTrajectory, ViaPoint};
use lfd_core::trajectory::Stroke;

use crate::session::{ModelKind, Session};

/// Fitted models and their current reproductions.
pub struct Models {
    /// The pointwise mean of the aligned demos (what metrics compare with).
    pub mean_demo: Option<Stroke>,
    pub dmp: Result<Dmp, String>,
    pub dmp_gmr: Result<DmpGmr, String>,
    pub promp: Result<ProMp, String>,
    /// The GMR mean as a stroke (time, position).
    pub gmr_mean: Option<Stroke>,
    pub dmp_rollout: Result<Stroke, String>,
    pub dmp_gmr_rollout: Result<Stroke, String>,
    /// The ProMP conditioned on the via-points, and samples of it.
    pub promp_trajectory: Result<ProMpTrajectory, String>,
    pub promp_samples: Vec<Stroke>,
    /// Metrics of each model's reproduction against `mean_demo`.
    pub metrics: Vec<(ModelKind, Result<Metrics, String>)>,
}

/// DMP rollouts run for this many τ.
const ROLLOUT_HORIZON: f64 = 3.0;

/// The part of a reproduction that corresponds to the demonstrated movement:
/// DMP rollouts without their settling tail.
fn movement_part(r: &Stroke, kind: ModelKind, samples: usize) -> lfd_core::Result<Stroke> {
    match kind {
        ModelKind::Dmp | ModelKind::DmpGmr => {
            let n = samples.min(r.len());
            Stroke::new(
                r.dim(),
                r.times()[..n].to_vec(),
                r.positions()[..n * r.dim()].to_vec(),
            )
        }
        _ => Ok(r.clone()),
    }
}

fn text<T>(r: lfd_core::Result<T>) -> Result<T, String> {
    r.map_err(|e| e.to_string())
}

impl Models {
    /// Fits every model on the pipeline's aligned demos, then reproduces.
    pub fn fit(out: &PipelineOutput, session: &Session) -> Self {
        let settings = &session.models;
        let aligned = &out.alignment.aligned;
        let reference = &aligned[out.alignment.reference];
        let dmp_params = DmpParams::new(settings.dmp_basis);
        let gmm = GmmParams::new(session.params.k)
            .regularization(session.params.regularization)
            .seed(session.params.seed);
        let gmr_mean = Stroke::new(
            out.regression.output_dim,
            out.query_times.clone(),
            out.regression.means.clone(),
        )
        .ok();
        let mut models = Self {
            mean_demo: mean_stroke(aligned).ok(),
            dmp: text(dmp_params.fit(reference)),
            dmp_gmr: text(DmpGmr::fit(&dmp_params, &gmm, aligned)),
            promp: text(ProMpParams::new(settings.promp_basis).fit(aligned)),
            gmr_mean,
            dmp_rollout: Err("not fitted".into()),
            dmp_gmr_rollout: Err("not fitted".into()),
            promp_trajectory: Err("not fitted".into()),
            promp_samples: Vec::new(),
            metrics: Vec::new(),
        };
        models.reproduce(session);
        models
    }

    /// Re-runs the reproductions for the session's handles and via-points.
    pub fn reproduce(&mut self, session: &Session) {
        let settings = &session.models;
        let samples = session.params.resample.max(2);
        let config = |tau: f64| DmpConfig {
            start: settings.dmp_start.map(|p| p.to_vec()),
            goal: settings.dmp_goal.map(|p| p.to_vec()),
            tau: Some(tau * settings.duration_scale),
            dt: Some(tau * settings.duration_scale / (samples - 1) as f64),
            // Past τ the phase (1% at τ) has faded: the rollout settles on
            // the goal, which is where the user put the handle.
            horizon: Some(ROLLOUT_HORIZON),
        };
        self.dmp_rollout = match &self.dmp {
            Ok(dmp) => text(dmp.rollout(&config(dmp.tau))),
            Err(e) => Err(e.clone()),
        };
        self.dmp_gmr_rollout = match &self.dmp_gmr {
            Ok(m) => text(m.rollout(&config(m.tau))),
            Err(e) => Err(e.clone()),
        };
        let vias: Vec<ViaPoint> = settings
            .via_points
            .iter()
            .map(|v| ViaPoint {
                phase: v.phase,
                position: v.position.to_vec(),
                velocity: None,
                noise: settings.via_noise,
            })
            .collect();
        self.promp_samples.clear();
        self.promp_trajectory = match &self.promp {
            Ok(promp) => text(promp.condition(&vias)).and_then(|conditioned| {
                let duration = Some(promp.duration * settings.duration_scale);
                if settings.samples > 0 {
                    self.promp_samples = conditioned
                        .sample(settings.samples, samples, duration, settings.sample_seed)
                        .unwrap_or_default();
                }
                text(conditioned.trajectory(samples, duration))
            }),
            Err(e) => Err(e.clone()),
        };
        self.metrics = ModelKind::ALL
            .iter()
            .map(|&kind| {
                let result = match (self.reproduction(kind), &self.mean_demo) {
                    // Compare the movement itself (t ≤ τ), not the settling.
                    (Some(r), Some(mean)) => text(
                        movement_part(r, kind, samples).and_then(|r| evaluate(&r, mean, samples)),
                    ),
                    (None, _) => Err("no reproduction".into()),
                    (_, None) => Err("no mean demo".into()),
                };
                (kind, result)
            })
            .collect();
    }

    /// The trajectory a model reproduces (`None` when it failed).
    pub fn reproduction(&self, kind: ModelKind) -> Option<&Stroke> {
        match kind {
            ModelKind::Gmr => self.gmr_mean.as_ref(),
            ModelKind::Dmp => self.dmp_rollout.as_ref().ok(),
            ModelKind::DmpGmr => self.dmp_gmr_rollout.as_ref().ok(),
            ModelKind::ProMp => self.promp_trajectory.as_ref().ok().map(|t| &t.mean),
        }
    }

    /// The selected model's reproduction without a DMP's settling tail: the
    /// motion the arm writes.
    pub fn movement(&self, session: &Session) -> Option<Stroke> {
        let kind = session.models.kind;
        let r = self.reproduction(kind)?;
        movement_part(r, kind, session.params.resample.max(2)).ok()
    }

    /// The start and goal the DMP handles sit at.
    pub fn dmp_handles(&self, session: &Session, kind: ModelKind) -> Option<([f64; 2], [f64; 2])> {
        let (start, goal) = match kind {
            ModelKind::Dmp => self.dmp.as_ref().ok().map(|d| (&d.start, &d.goal))?,
            ModelKind::DmpGmr => self.dmp_gmr.as_ref().ok().map(|d| (&d.start, &d.goal))?,
            _ => return None,
        };
        let pick = |p: &[f64]| [p[0], p[1]];
        Some((
            session.models.dmp_start.unwrap_or(pick(start)),
            session.models.dmp_goal.unwrap_or(pick(goal)),
        ))
    }
}
