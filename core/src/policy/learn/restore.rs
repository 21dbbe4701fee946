//! Checks of a loaded policy, and what is rebuilt rather than saved.

use crate::error::{Error, Result};

use super::regression::gpr_kernel_cholesky;
use super::*;

/// `Err` naming `what` unless `ok`.
pub(super) fn require(ok: bool, what: &str) -> Result<()> {
    if ok {
        Ok(())
    } else {
        Err(Error::invalid("policy", what.to_owned()))
    }
}

pub(super) fn all_finite<'a>(values: impl IntoIterator<Item = &'a f64>) -> bool {
    values.into_iter().all(|v| v.is_finite())
}

impl Scaler {
    fn check(&self) -> Result<()> {
        require(
            !self.mean.is_empty()
                && self.mean.len() == self.sd.len()
                && all_finite(&self.mean)
                && self.sd.iter().all(|s| s.is_finite() && *s > 0.0),
            "the input scaling needs one finite mean and sd > 0 per dimension",
        )
    }
}

impl Policy {
    pub fn restore(&mut self) -> Result<()> {
        let d = self.input_dim();
        require(d >= 1, "a policy reads at least one state dimension")?;
        match self {
            Self::Linear {
                w,
                inverse_gram,
                noise_variance,
            } => require(
                inverse_gram.shape() == (d + 1, d + 1)
                    && all_finite(w.iter().chain(inverse_gram.iter()))
                    && noise_variance.is_finite()
                    && *noise_variance >= 0.0,
                "a linear policy needs d + 1 weights, a (d + 1)² Gram inverse and a noise variance ≥ 0",
            ),
            Self::Lwr {
                scaler,
                states,
                actions,
                bandwidth,
            } => {
                scaler.check()?;
                require(
                    !states.is_empty()
                        && states.len() == actions.len()
                        && states.iter().all(|s| s.len() == d && all_finite(s))
                        && all_finite(actions.iter())
                        && bandwidth.is_finite()
                        && *bandwidth > 0.0,
                    "an LWR policy needs its pairs (one action per d-dimensional state) and a bandwidth > 0",
                )
            }
            Self::Gmr {
                gmm,
                gmr,
                reference_std,
            } => {
                require(
                    reference_std.is_finite() && *reference_std > 0.0,
                    "a GMR policy needs a reference σ > 0",
                )?;
                *gmr = gmm.condition(&(0..d).collect::<Vec<_>>(), &[d])?;
                Ok(())
            }
            Self::Gpr {
                scaler,
                states,
                alpha,
                cholesky,
                length_scale,
                noise,
                signal,
                mean,
            } => {
                scaler.check()?;
                require(
                    !states.is_empty()
                        && states.len() <= 5000
                        && alpha.len() == states.len()
                        && states.iter().all(|s| s.len() == d && all_finite(s))
                        && all_finite(alpha.iter())
                        && [*length_scale, *noise, *signal].iter().all(|v| v.is_finite() && *v > 0.0)
                        && mean.is_finite(),
                    "a GPR policy needs at most 5000 d-dimensional states, one weight each, and length scale, noise, signal > 0",
                )?;
                *cholesky = gpr_kernel_cholesky(states, *length_scale, *noise, *signal)?.l();
                Ok(())
            }
            Self::Mlp {
                scaler,
                nets,
                target_mean,
                target_sd,
            } => {
                scaler.check()?;
                require(
                    !nets.is_empty()
                        && target_mean.is_finite()
                        && target_sd.is_finite()
                        && *target_sd > 0.0,
                    "an MLP policy needs at least one net and a target sd > 0",
                )?;
                for net in nets.iter() {
                    let mut width = d;
                    require(
                        !net.weights.is_empty() && net.weights.len() == net.biases.len(),
                        "an MLP needs one bias vector per weight matrix",
                    )?;
                    for (w, b) in net.weights.iter().zip(&net.biases) {
                        require(
                            w.ncols() == width
                                && b.len() == w.nrows()
                                && w.nrows() >= 1
                                && all_finite(w.iter().chain(b.iter())),
                            "an MLP's layers must chain (each matrix's columns = the previous layer's width)",
                        )?;
                        width = w.nrows();
                    }
                    require(width == 1, "an MLP policy has one output")?;
                }
                Ok(())
            }
            Self::Logistic { w } | Self::LinearSvm { w } => require(
                w.nrows() >= 2 && w.nrows() <= 64 && all_finite(w.iter()),
                "a classifier needs 2…64 classes of finite weights",
            ),
        }
    }
}
