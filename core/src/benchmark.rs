//! The LASA benchmark: every movement model on the LASA shapes, scored with
//! the LASA literature's metrics ([`crate::metrics::evaluate_ds_with`] for
//! the dynamical systems, the same rollout terms for the time-indexed
//! models), on ds-opt's protocol (Figueroa & Billard 2018): demos thinned to
//! every second sample, the DS fitted on every fourth, rollouts from each
//! demo's 20th sample at 0.01 s until the speed falls below 0.1 mm/s.
//! Native only (it reads the LASA files); `lfd-studio lasa` runs it.

use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::ds::{
    ClfDm, ClfDmParams, DsData, DynamicalSystem, LpvDs, LpvDsParams, Seds, SedsObjective,
    SedsParams,
};
use crate::dtw::{align, DtwParams, Reference};
use crate::error::{Error, Result};
use crate::lasa::LasaShape;
use crate::metrics::{evaluate_ds_with, mean_stroke, DsProtocol};
use crate::movement::{Imitate, MovementModel, ReproduceConfig};
use crate::trajectory::Stroke;

/// The models the benchmark knows, in the order its tables list them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BenchModel {
    Gmr,
    Dmp,
    DmpGmr,
    ProMp,
    Keyframes,
    /// SEDS with the velocity-MSE objective (the better of the two here).
    Seds,
    /// SEDS with the likelihood objective (not in the default run: 2× the
    /// time of the rest together).
    SedsLikelihood,
    ClfDm,
    LpvDs,
}

impl BenchModel {
    pub const ALL: [BenchModel; 9] = [
        Self::Gmr,
        Self::Dmp,
        Self::DmpGmr,
        Self::ProMp,
        Self::Keyframes,
        Self::Seds,
        Self::SedsLikelihood,
        Self::ClfDm,
        Self::LpvDs,
    ];

    /// What `lfd-studio lasa` runs without `--models`.
    pub const DEFAULT: [BenchModel; 8] = [
        Self::Gmr,
        Self::Dmp,
        Self::DmpGmr,
        Self::ProMp,
        Self::Keyframes,
        Self::Seds,
        Self::ClfDm,
        Self::LpvDs,
    ];

    pub fn id(self) -> &'static str {
        match self {
            Self::Gmr => "gmr",
            Self::Dmp => "dmp",
            Self::DmpGmr => "dmp_gmr",
            Self::ProMp => "promp",
            Self::Keyframes => "keyframes",
            Self::Seds => "seds",
            Self::SedsLikelihood => "seds_likelihood",
            Self::ClfDm => "clf_dm",
            Self::LpvDs => "lpv_ds",
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            Self::Gmr => "GMR",
            Self::Dmp => "DMP",
            Self::DmpGmr => "DMP+GMR",
            Self::ProMp => "ProMP",
            Self::Keyframes => "Keyframes",
            Self::Seds => "SEDS (MSE)",
            Self::SedsLikelihood => "SEDS (likelihood)",
            Self::ClfDm => "CLF-DM",
            Self::LpvDs => "LPV-DS (P-QLF)",
        }
    }

    pub fn parse(id: &str) -> Result<Self> {
        Self::ALL.into_iter().find(|m| m.id() == id).ok_or_else(|| {
            let known: Vec<&str> = Self::ALL.iter().map(|m| m.id()).collect();
            Error::invalid(
                "model",
                format!("unknown model {id:?}; known: {}", known.join(", ")),
            )
        })
    }

    /// A time-invariant dynamical system (velocity metrics apply).
    pub fn is_ds(self) -> bool {
        matches!(
            self,
            Self::Seds | Self::SedsLikelihood | Self::ClfDm | Self::LpvDs
        )
    }
}

/// Which demos are fitted and which are scored.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Split {
    /// Fit on all 7, score on all 7.
    All,
    /// Fit on demos 1, 3, 5, 7; score on them ("train") and on 2, 4, 6
    /// ("test").
    TrainTest,
    /// ds-opt's: fit on demos 1–4; score on them and on 5–7.
    DsOpt,
}

impl Split {
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "all" => Ok(Self::All),
            "train-test" => Ok(Self::TrainTest),
            "ds-opt" => Ok(Self::DsOpt),
            other => Err(Error::invalid(
                "split",
                format!("unknown split {other:?}; known: all, train-test, ds-opt"),
            )),
        }
    }

    pub fn id(self) -> &'static str {
        match self {
            Self::All => "all",
            Self::TrainTest => "train-test",
            Self::DsOpt => "ds-opt",
        }
    }

    /// `(fit, [(set, scored)])` indices into the 7 demos.
    #[allow(clippy::type_complexity)]
    fn sets(self, n: usize) -> (Vec<usize>, Vec<(Set, Vec<usize>)>) {
        let all: Vec<usize> = (0..n).collect();
        match self {
            Self::All => (all.clone(), vec![(Set::Train, all)]),
            Self::TrainTest => {
                let (train, test): (Vec<usize>, Vec<usize>) = all.iter().partition(|i| *i % 2 == 0);
                (train.clone(), vec![(Set::Train, train), (Set::Test, test)])
            }
            Self::DsOpt => {
                let cut = n.min(4);
                let train: Vec<usize> = (0..cut).collect();
                let test: Vec<usize> = (cut..n).collect();
                (train.clone(), vec![(Set::Train, train), (Set::Test, test)])
            }
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Set {
    Train,
    Test,
}

impl Set {
    pub fn id(self) -> &'static str {
        match self {
            Self::Train => "train",
            Self::Test => "test",
        }
    }
}

/// One model's scores on one set of one shape. The velocity terms exist
/// for the dynamical systems, the position RMSE (vs the aligned mean of the
/// scored demos) for the time-indexed models; DTWD, SEA and the final
/// distance for both (a time-indexed reproduction starts at each demo's
/// first sample and ends at the fitted demos' mean end; GMR and the ProMP
/// have no start to set, so their one mean reproduction meets every demo).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LasaMetrics {
    pub velocity_rmse: Option<f64>,
    pub cosine_dissimilarity: Option<f64>,
    pub dtwd: f64,
    pub sea: f64,
    pub final_distance: f64,
    pub position_rmse: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scored {
    pub shape: String,
    pub model: BenchModel,
    pub set: Set,
    pub metrics: LasaMetrics,
    /// Fit time (s) on this machine.
    pub fit_seconds: f64,
}

/// A fitted dynamical system, for the streamline figures.
#[derive(Clone, Debug)]
pub enum FittedDs {
    Seds(Seds),
    ClfDm(ClfDm),
    LpvDs(LpvDs),
}

impl DynamicalSystem for FittedDs {
    fn dim(&self) -> usize {
        self.system().dim()
    }
    fn attractor(&self) -> &[f64] {
        self.system().attractor()
    }
    fn velocity(&self, x: &[f64]) -> Vec<f64> {
        self.system().velocity(x)
    }
}

impl FittedDs {
    fn system(&self) -> &dyn DynamicalSystem {
        match self {
            Self::Seds(m) => m,
            Self::ClfDm(m) => m,
            Self::LpvDs(m) => m,
        }
    }
}

/// Everything one shape's run produced: scores, and for the figures the
/// fitted demos, each model's reproductions (one per scored demo of the
/// first set) and the fitted fields.
#[derive(Clone, Debug)]
pub struct ShapeRun {
    pub shape: String,
    pub scored: Vec<Scored>,
    pub demos: Vec<Stroke>,
    pub reproductions: Vec<(BenchModel, Vec<Stroke>)>,
    pub fields: Vec<(BenchModel, FittedDs)>,
}

/// Samples per demo the time-indexed models are fitted on (as the studio).
pub const RESAMPLE: usize = 200;

/// Runs `models` on one shape.
pub fn run_shape(shape: &LasaShape, models: &[BenchModel], split: Split) -> Result<ShapeRun> {
    let raw = shape.strokes()?;
    // ds-opt's thinning: 1000 samples → 500.
    let demos = raw.iter().map(|d| d.every(2)).collect::<Result<Vec<_>>>()?;
    let (fit_ids, sets) = split.sets(demos.len());
    let pick = |ids: &[usize]| -> Vec<Stroke> { ids.iter().map(|&i| demos[i].clone()).collect() };
    let fitted = pick(&fit_ids);
    if fitted.is_empty() {
        return Err(Error::NoDemonstrations);
    }
    let protocol = DsProtocol::ds_opt();
    // As ds-opt's protocol: the demos as recorded, the attractor their mean
    // end (LASA's ends lie within a few per cent of one another).
    let data = DsData::with_ends(&fitted, 2, &crate::ds::EndAlignment::Refuse)?;
    let attractor: Vec<f64> = data.attractor.iter().copied().collect();
    let resampled = fitted
        .iter()
        .map(|d| d.resample_time(RESAMPLE))
        .collect::<Result<Vec<_>>>()?;
    let alignment = align(&resampled, Reference::First, &DtwParams::new().band(20))?;
    let mut run = ShapeRun {
        shape: shape.name.clone(),
        scored: Vec::new(),
        demos: fitted.clone(),
        reproductions: Vec::new(),
        fields: Vec::new(),
    };
    for &model in models {
        let started = Instant::now();
        if model.is_ds() {
            let field = match model {
                BenchModel::Seds => FittedDs::Seds(
                    SedsParams::new(6)
                        .objective(SedsObjective::Mse)
                        .fit(&data)?
                        .model,
                ),
                BenchModel::SedsLikelihood => FittedDs::Seds(SedsParams::new(6).fit(&data)?.model),
                BenchModel::ClfDm => FittedDs::ClfDm(ClfDmParams::new(6).fit(&data)?),
                _ => FittedDs::LpvDs(LpvDsParams::default().fit(&data)?),
            };
            let fit_seconds = started.elapsed().as_secs_f64();
            for (set, ids) in &sets {
                let m = evaluate_ds_with(&field, &pick(ids), &protocol)?;
                run.scored.push(Scored {
                    shape: shape.name.clone(),
                    model,
                    set: *set,
                    metrics: LasaMetrics {
                        velocity_rmse: Some(m.velocity_rmse),
                        cosine_dissimilarity: Some(m.cosine_dissimilarity),
                        dtwd: m.dtwd,
                        sea: m.sea,
                        final_distance: m.final_distance,
                        position_rmse: None,
                    },
                    fit_seconds,
                });
            }
            let rollouts = fitted
                .iter()
                .map(|d| ds_rollout(&field, d, &protocol))
                .collect::<Result<Vec<_>>>()?;
            run.reproductions.push((model, rollouts));
            run.fields.push((model, field));
        } else {
            let movement = fit_time_indexed(model, &alignment.aligned, alignment.reference)?;
            let fit_seconds = started.elapsed().as_secs_f64();
            for (set, ids) in &sets {
                let scored = pick(ids);
                let reproductions = scored
                    .iter()
                    .map(|d| reproduce_from(movement.as_ref(), d, &attractor))
                    .collect::<Result<Vec<_>>>()?;
                let metrics =
                    time_indexed_metrics(movement.as_ref(), &scored, &reproductions, &attractor)?;
                if *set == Set::Train {
                    run.reproductions.push((model, reproductions));
                }
                run.scored.push(Scored {
                    shape: shape.name.clone(),
                    model,
                    set: *set,
                    metrics,
                    fit_seconds,
                });
            }
        }
    }
    Ok(run)
}

fn ds_rollout(field: &FittedDs, demo: &Stroke, protocol: &DsProtocol) -> Result<Stroke> {
    crate::ds::Rollout {
        dt: protocol.dt.unwrap_or(0.01),
        max_steps: protocol.max_steps.unwrap_or(3000),
        stop_distance: 0.0,
        stop_speed: protocol.stop_speed.unwrap_or(0.1),
    }
    .run(
        field,
        demo.point(protocol.start_index.min(demo.len() - 1)),
        |_, _| {},
    )
}

/// The studio's defaults for each time-indexed model.
fn fit_time_indexed(
    model: BenchModel,
    aligned: &[Stroke],
    reference: usize,
) -> Result<Box<dyn MovementModel>> {
    use crate::gmm::GmmParams;
    Ok(match model {
        BenchModel::Gmr => Box::new(
            crate::movement::TimeGmrParams {
                gmm: GmmParams::new(6),
            }
            .imitate(aligned, reference)?,
        ),
        BenchModel::Dmp => Box::new(crate::dmp::DmpParams::default().imitate(aligned, reference)?),
        BenchModel::DmpGmr => Box::new(
            crate::dmp::DmpGmrParams {
                dmp: crate::dmp::DmpParams::default(),
                gmm: GmmParams::new(6),
            }
            .imitate(aligned, reference)?,
        ),
        BenchModel::ProMp => {
            Box::new(crate::promp::ProMpParams::default().imitate(aligned, reference)?)
        }
        _ => Box::new(crate::keyframes::KeyframeParams::default().imitate(aligned, reference)?),
    })
}

/// A reproduction from `demo`'s first sample to `goal`, at `demo`'s sample
/// count over the demos' duration.
fn reproduce_from(model: &dyn MovementModel, demo: &Stroke, goal: &[f64]) -> Result<Stroke> {
    let config = ReproduceConfig::new(demo.len())
        .start_goal(Some(demo.point(0).to_vec()), Some(goal.to_vec()))
        .horizon(1.0);
    model.reproduce(&config)?.movement()
}

fn time_indexed_metrics(
    model: &dyn MovementModel,
    scored: &[Stroke],
    reproductions: &[Stroke],
    goal: &[f64],
) -> Result<LasaMetrics> {
    let n = scored.len() as f64;
    let (mut dtwd, mut sea, mut final_distance) = (0.0, 0.0, 0.0);
    for (demo, r) in scored.iter().zip(reproductions) {
        dtwd += crate::dtw::dtw(
            r.positions(),
            demo.positions(),
            demo.dim(),
            &DtwParams::new(),
        )?
        .distance;
        sea += crate::metrics::swept_error_area(r, demo)?;
        final_distance += crate::trajectory::distance(r.point(r.len() - 1), goal);
    }
    // Position RMSE of the as-demonstrated reproduction vs the aligned mean
    // of the scored demos.
    let resampled = scored
        .iter()
        .map(|d| d.resample_time(RESAMPLE))
        .collect::<Result<Vec<_>>>()?;
    let aligned = align(&resampled, Reference::First, &DtwParams::new().band(20))?;
    let mean = mean_stroke(&aligned.aligned)?;
    let plain = model
        .reproduce(&ReproduceConfig::new(RESAMPLE).horizon(1.0))?
        .movement()?;
    let position_rmse = crate::metrics::evaluate(&plain, &mean, RESAMPLE)?.rmse;
    Ok(LasaMetrics {
        velocity_rmse: None,
        cosine_dissimilarity: None,
        dtwd: dtwd / n,
        sea: sea / n,
        final_distance: final_distance / n,
        position_rmse: Some(position_rmse),
    })
}

/// ds-opt's published SEDS (Figueroa & Billard 2018, the 26 single-pattern
/// shapes): velocity RMSE, cosine dissimilarity, DTWD, on the fitted demos
/// (1–4) and on the held-out ones (5–7).
pub const PUBLISHED_SEDS_TRAIN: [f64; 3] = [3.58, 0.066, 2782.0];
pub const PUBLISHED_SEDS_TEST: [f64; 3] = [6.34, 0.099, 3954.0];

/// The multi-pattern shapes are left out of the published means.
pub fn single_pattern(shape: &str) -> bool {
    !shape.starts_with("Multi_Models")
}

/// Mean and (population) standard deviation.
pub fn mean_sd(values: &[f64]) -> (f64, f64) {
    if values.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let sd = (values.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
    (mean, sd)
}
