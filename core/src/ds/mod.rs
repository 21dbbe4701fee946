//! Stable dynamical systems learned from demonstrations that end at one
//! point: `ẋ = f(x)`, time-invariant, every start attracted to `x*`.
//!
//! - [`Seds`] (Khansari-Zadeh & Billard 2011): GMR of `ẋ` on `x` from a GMM on
//!   `(x, ẋ)`, `f(x) = Σₖ hₖ(x)(Aₖx + bₖ)`, with the stability conditions
//!   `Aₖ + Aₖᵀ ≺ 0`, `bₖ = −Aₖx*` **enforced by the parameterisation**:
//!   `Aₖ = −(BₖBₖᵀ + εI) + (Sₖ − Sₖᵀ)`, and the joint covariance built as
//!   `Σẋx = AₖΣx`, `Σẋ = AₖΣxAₖᵀ + CₖCₖᵀ`, so every parameter vector is a valid
//!   GMM and a stable DS. Objective: the joint log-likelihood or the velocity
//!   MSE (the paper's two), minimised by L-BFGS from the unconstrained EM fit
//!   projected onto the constraints. (argmin's L-BFGS does not build for
//!   wasm32 here — its `rand` → `getrandom` needs a target cfg flag — so a
//!   small L-BFGS on nalgebra is in [`crate::optim::lbfgs`].)
//! - [`ClfDm`] (Khansari-Zadeh & Billard 2014, with a learned quadratic
//!   control Lyapunov function `V = x̃ᵀPx̃`, `x̃ = x − x*`): the accurate,
//!   unconstrained GMR, vanishing at `x*`, corrected only where it would not
//!   decrease `V` fast enough: `f = f̂ + u`, `u = −((∇Vᵀf̂ + γV)/‖∇V‖²)∇V`
//!   when `∇Vᵀf̂ + γV > 0`. **Guarantee**: `V̇ = ∇Vᵀf ≤ −γV` everywhere, so
//!   `V(t) ≤ V(0)e^{−γt}`: global exponential stability of `x*`. `P` is
//!   learned to make the demonstrations violate `V̇ < 0` as little as
//!   possible (which keeps the correction small).
//!
//! Both work in a normalised frame (`x*` at the origin, positions and
//! velocities divided by their spreads) and integrate with RK4 at a stated
//! step ([`Rollout`]).

mod clf_dm;
mod lpv_ds;
mod mixture;
mod movement;
mod rollout;
mod seds;
mod streamlines;

pub use clf_dm::*;
pub use lpv_ds::*;
pub use mixture::*;
pub use rollout::*;
pub use seds::*;
pub use streamlines::*;

use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, Error, Result};
use crate::gmm::GmmParams;
use crate::trajectory::Stroke;

/// A time-invariant dynamical system with an attractor.
pub trait DynamicalSystem {
    fn dim(&self) -> usize;
    fn attractor(&self) -> &[f64];
    /// `ẋ` at `x` (in the demonstrations' units).
    fn velocity(&self, x: &[f64]) -> Vec<f64>;
}

/// Demonstrations prepared for a DS: positions and velocities (every
/// `subsample`-th sample), the common end point, the frame's scales.
#[derive(Clone, Debug, PartialEq)]
pub struct DsData {
    pub dim: usize,
    pub positions: Vec<DVector<f64>>,
    pub velocities: Vec<DVector<f64>>,
    pub attractor: DVector<f64>,
    /// How far the demos' ends lie from their mean (the largest), and the
    /// demos' extent (largest bounding-box side).
    pub end_spread: f64,
    pub extent: f64,
    /// How far each demo was translated to end at the attractor (0 under
    /// [`EndAlignment::Refuse`]).
    pub end_shifts: Vec<f64>,
    /// The demos as fitted (translated, see [`EndAlignment`]).
    pub demos: Vec<Stroke>,
    /// The demos' mean start and mean duration (what a reproduction starts
    /// from and takes).
    pub start: DVector<f64>,
    pub duration: f64,
    position_scale: f64,
    velocity_scale: f64,
}

/// Demos' ends may spread this much (share of their extent) and still
/// count as one attractor, under [`EndAlignment::Refuse`].
pub const END_TOLERANCE: f64 = 0.05;

/// A stable DS has one attractor: what is done with demos that do not end
/// at one point (drawn or recorded demos never quite do).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum EndAlignment {
    /// Translate each demo so that it ends at the demos' mean end — what
    /// the SEDS and LPV-DS codes do to their data (every LASA demo is
    /// shifted to end at the origin); the demos' shapes and the spread of
    /// their starts are kept. The default: refusing turned away every
    /// held-out set of handwritten letters tried (ends 5.2–9.3 % apart).
    #[default]
    MeanEnd,
    /// Translate each demo so that it ends at this point.
    At(Vec<f64>),
    /// Refuse demos whose ends lie more than [`END_TOLERANCE`] of the
    /// extent from their mean (and use them as they are otherwise).
    Refuse,
}

impl EndAlignment {
    pub fn label(&self) -> &'static str {
        match self {
            Self::MeanEnd => "translated to end at their mean end",
            Self::At(_) => "translated to end at the chosen attractor",
            Self::Refuse => "used as drawn (refused when their ends differ)",
        }
    }
}

/// The attractor the demos are translated to end at (`None`: left as they
/// are).
fn alignment_target(ends: &EndAlignment, mean_end: &DVector<f64>) -> Result<Option<DVector<f64>>> {
    match ends {
        EndAlignment::MeanEnd => Ok(Some(mean_end.clone())),
        EndAlignment::At(point) => {
            if point.len() != mean_end.len() {
                return Err(Error::DimensionMismatch {
                    expected: mean_end.len(),
                    got: point.len(),
                });
            }
            ensure_finite("DS attractor", point, point.len())?;
            Ok(Some(DVector::from_column_slice(point)))
        }
        EndAlignment::Refuse => Ok(None),
    }
}

impl DsData {
    /// [`Self::with_ends`] under [`EndAlignment::MeanEnd`].
    pub fn new(demos: &[Stroke], subsample: usize) -> Result<Self> {
        Self::with_ends(demos, subsample, &EndAlignment::default())
    }

    /// Positions and velocities of every `subsample`-th sample of `demos`,
    /// their ends met at one attractor as `alignment` says.
    pub fn with_ends(demos: &[Stroke], subsample: usize, alignment: &EndAlignment) -> Result<Self> {
        let first = demos.first().ok_or(Error::NoDemonstrations)?;
        let dim = first.dim();
        let mut ends = DVector::zeros(dim);
        let (mut lo, mut hi) = (vec![f64::INFINITY; dim], vec![f64::NEG_INFINITY; dim]);
        for (i, d) in demos.iter().enumerate() {
            if d.dim() != dim {
                return Err(Error::DimensionMismatch {
                    expected: dim,
                    got: d.dim(),
                });
            }
            if d.len() < 3 {
                return Err(Error::invalid(
                    "demos",
                    format!(
                        "demo {} has {} samples; a DS needs at least 3 (for velocities)",
                        i + 1,
                        d.len()
                    ),
                ));
            }
            ensure_finite("DS demo", d.positions(), dim)?;
            ends += DVector::from_column_slice(d.point(d.len() - 1));
            for (k, (a, b)) in d.bounds().into_iter().enumerate() {
                lo[k] = lo[k].min(a);
                hi[k] = hi[k].max(b);
            }
        }
        let mean_end = ends / demos.len() as f64;
        let extent = (0..dim).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
        if !(extent.is_finite() && extent > 0.0) {
            return Err(Error::invalid("demos", "the demos do not move"));
        }
        let end_of = |d: &Stroke| DVector::from_column_slice(d.point(d.len() - 1));
        let end_spread = demos
            .iter()
            .map(|d| (end_of(d) - &mean_end).norm())
            .fold(0.0, f64::max);
        let attractor = match alignment_target(alignment, &mean_end)? {
            Some(target) => target,
            None => {
                if end_spread > END_TOLERANCE * extent {
                    return Err(Error::invalid(
                        "demos",
                        format!(
                            "the demos do not end at a common point: their ends lie up to \
                             {end_spread:.3} from their mean ({:.1} % of the demos' extent, at \
                             most {:.0} %); translating each to end at their mean end fits them",
                            100.0 * end_spread / extent,
                            100.0 * END_TOLERANCE
                        ),
                    ));
                }
                mean_end
            }
        };
        let translate = !matches!(alignment, EndAlignment::Refuse);
        let mut end_shifts = Vec::with_capacity(demos.len());
        let demos: Vec<Stroke> = demos
            .iter()
            .map(|d| {
                if !translate {
                    end_shifts.push(0.0);
                    return Ok(d.clone());
                }
                let shift = &attractor - end_of(d);
                end_shifts.push(shift.norm());
                let positions: Vec<f64> = d
                    .positions()
                    .chunks_exact(dim)
                    .flat_map(|p| p.iter().zip(shift.iter()).map(|(x, s)| x + s))
                    .collect();
                Stroke::new(dim, d.times().to_vec(), positions)
            })
            .collect::<Result<_>>()?;
        let demos = &demos[..];
        let mut positions = Vec::new();
        let mut velocities = Vec::new();
        for d in demos {
            let v = d.velocity()?;
            for i in (0..d.len()).step_by(subsample.max(1)) {
                positions.push(DVector::from_column_slice(d.point(i)));
                velocities.push(DVector::from_column_slice(&v[i * dim..(i + 1) * dim]));
            }
        }
        ensure_finite(
            "DS velocities",
            &velocities
                .iter()
                .flat_map(|v| v.iter().copied())
                .collect::<Vec<_>>(),
            dim,
        )?;
        let n = positions.len() as f64;
        let position_scale = (positions
            .iter()
            .map(|p| (p - &attractor).norm_squared())
            .sum::<f64>()
            / n)
            .sqrt()
            .max(f64::MIN_POSITIVE);
        let velocity_scale = (velocities.iter().map(|v| v.norm_squared()).sum::<f64>() / n)
            .sqrt()
            .max(f64::MIN_POSITIVE);
        let start = demos
            .iter()
            .map(|d| DVector::from_column_slice(d.point(0)))
            .fold(DVector::zeros(dim), |a, b| a + b)
            / demos.len() as f64;
        let duration = demos.iter().map(Stroke::duration).sum::<f64>() / demos.len() as f64;
        Ok(Self {
            dim,
            positions,
            velocities,
            attractor,
            end_spread,
            extent,
            end_shifts,
            start,
            duration,
            demos: demos.to_vec(),
            position_scale,
            velocity_scale,
        })
    }

    /// The normalised positions and velocities and the unconstrained EM
    /// fit of a `k`-component GMM on `(x, ẋ)` — where both models start.
    #[allow(clippy::type_complexity)]
    fn joint_gmm(
        &self,
        k: usize,
        seed: u64,
    ) -> Result<(Vec<DVector<f64>>, Vec<DVector<f64>>, crate::gmm::Gmm)> {
        let (x, v) = self.normalised();
        if x.len() < k {
            return Err(Error::TooManyComponents { k, n: x.len() });
        }
        let rows: Vec<f64> = x
            .iter()
            .zip(&v)
            .flat_map(|(p, q)| p.iter().chain(q.iter()).copied().collect::<Vec<_>>())
            .collect();
        let mut params = GmmParams::new(k);
        params.seed = seed;
        let gmm = params.fit(&rows, 2 * self.dim)?.model;
        Ok((x, v, gmm))
    }

    /// `(x − x*)/s_x` and `ẋ/s_v`, the frame the models are fitted in.
    fn normalised(&self) -> (Vec<DVector<f64>>, Vec<DVector<f64>>) {
        (
            self.positions
                .iter()
                .map(|p| (p - &self.attractor) / self.position_scale)
                .collect(),
            self.velocities
                .iter()
                .map(|v| v / self.velocity_scale)
                .collect(),
        )
    }
}

/// Where a DS model's normalised frame sits — `x̃ = (x − x*)/s_x` and
/// `ẋ = s_v f̃(x̃)` — and the demos' mean start and duration (what a
/// reproduction starts from and takes). Serialised flat into its model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DsFrame {
    pub dim: usize,
    pub attractor: Vec<f64>,
    pub start: Vec<f64>,
    pub duration: f64,
    pub position_scale: f64,
    pub velocity_scale: f64,
    /// The farthest a demo was translated to end at the attractor, as a
    /// share of the demos' extent ([`EndAlignment`]; 0 in models saved
    /// before it was recorded).
    #[serde(default)]
    pub end_shift_share: f64,
}

impl DsFrame {
    /// The frame of `data`'s demos.
    pub fn of(data: &DsData) -> Self {
        Self {
            dim: data.dim,
            attractor: data.attractor.iter().copied().collect(),
            start: data.start.iter().copied().collect(),
            duration: data.duration,
            position_scale: data.position_scale,
            velocity_scale: data.velocity_scale,
            end_shift_share: data.end_shifts.iter().copied().fold(0.0, f64::max) / data.extent,
        }
    }

    /// `x` in the normalised frame.
    pub fn normalise(&self, x: &[f64]) -> DVector<f64> {
        normalise(x, &self.attractor, self.position_scale)
    }
}

/// A DS model that is a field `f̃` in its normalised [`DsFrame`]: every
/// such model is a [`DynamicalSystem`] and moves to a new attractor by
/// moving its frame.
pub trait FramedField: Clone {
    fn frame(&self) -> &DsFrame;
    fn frame_mut(&mut self) -> &mut DsFrame;
    /// `f̃(x̃)`, the field in the normalised frame.
    fn normalised_velocity(&self, xn: &DVector<f64>) -> DVector<f64>;

    /// The same field with its attractor at `goal` (the field translates).
    fn moved_to(&self, goal: &[f64]) -> Result<Self> {
        check_point(goal, self.frame().dim)?;
        let mut moved = self.clone();
        moved.frame_mut().attractor = goal.to_vec();
        Ok(moved)
    }
}

impl<T: FramedField> DynamicalSystem for T {
    fn dim(&self) -> usize {
        self.frame().dim
    }

    fn attractor(&self) -> &[f64] {
        &self.frame().attractor
    }

    fn velocity(&self, x: &[f64]) -> Vec<f64> {
        let frame = self.frame();
        self.normalised_velocity(&frame.normalise(x))
            .iter()
            .map(|v| v * frame.velocity_scale)
            .collect()
    }
}

/// `(x − x*)/s`: a point in a model's normalised frame.
fn normalise(x: &[f64], attractor: &[f64], scale: f64) -> DVector<f64> {
    DVector::from_iterator(
        attractor.len(),
        x.iter().zip(attractor).map(|(a, b)| (a - b) / scale),
    )
}

pub(crate) fn check_point(x: &[f64], dim: usize) -> Result<()> {
    if x.len() != dim {
        return Err(Error::DimensionMismatch {
            expected: dim,
            got: x.len(),
        });
    }
    ensure_finite("DS point", x, dim)
}
