//! Confidence-based autonomy (Chernova & Veloso 2009): the learner asks where it is unsure.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::policy::learn::{Learner, PolicyData};
use crate::policy::vehicle::Pose;

use super::*;

/// One lap of confidence-based autonomy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CbaLap {
    pub lap: usize,
    /// Demonstrations the learner asked for in this lap.
    pub requests: usize,
    /// Refits during the lap (the one after it not counted).
    pub refits: usize,
    pub labels: usize,
    pub metrics: DriveMetrics,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CbaRun {
    pub laps: Vec<CbaLap>,
    pub driver: Driver,
    pub data: PolicyData,
    /// Where each pair added to `data` was demonstrated.
    pub poses: Vec<Pose>,
}

/// CBA refits once the pairs have grown by this share since the last fit
/// (at least one pair): after every demonstration while the data are
/// small, then in batches, so a lap of `L` requests from `n₀` pairs costs
/// about `ln((n₀ + L)/n₀) / ln(1 + share)` fits instead of `L`.
pub const CBA_REFIT_GROWTH: f64 = 0.05;

/// The most fit work (see [`Learner::fit_work`]) one CBA lap's refits may
/// take together: two of the largest fits (a second natively). Past it the lap goes on with
/// the last policy, still asking and recording demonstrations (the studio
/// refits on all of them after the lap).
pub const CBA_LAP_FIT_WORK: f64 = 2.0 * crate::policy::learn::MAX_FIT_WORK;

/// Confidence-based autonomy: the learner drives while its confidence is
/// at least `threshold`; below it, it stops and asks — the teacher's action
/// is executed and the pair added, and the policy refitted (Chernova &
/// Veloso refit after each demonstration; here after each while the data
/// are small, then once they grew by [`CBA_REFIT_GROWTH`], within
/// [`CBA_LAP_FIT_WORK`] a lap). `laps` laps, each from the start.
pub fn confidence_based_autonomy(
    task: &Task,
    learner: &Learner,
    initial: &PolicyData,
    threshold: f64,
    laps: usize,
    seed: u64,
    mut label: impl FnMut(Pose) -> f64,
) -> Result<CbaRun> {
    task.check()?;
    initial.check()?;
    if !(threshold.is_finite() && (0.0..=1.0).contains(&threshold)) || laps > 100 {
        return Err(Error::invalid(
            "cba",
            "threshold in [0, 1], at most 100 laps",
        ));
    }
    let mut data = initial.clone();
    let mut poses = Vec::new();
    let mut driver = crate::progress::stage(0.0, 0.1, || Driver::new(learner, &data, task, seed))?;
    let mut fitted_on = data.len();
    let mut out = Vec::new();
    for lap in 1..=laps {
        // The laps share what is left after the first fit; a refit during
        // a lap reports nothing of its own (a stage of no width).
        let share = |l: usize| 0.1 + 0.9 * l as f64 / laps as f64;
        let mut requests = 0;
        let mut failure = None;
        let mut lap_work = 0.0;
        let mut refits = 0;
        let drive = crate::progress::stage(share(lap - 1), share(lap), || {
            task.drive(task.start(0.0), task.lap_steps(), |_, pose, x| {
                let (u, p) = driver.act(task, x);
                if p.confidence >= threshold {
                    return (u, Who::Learner, p.confidence);
                }
                requests += 1;
                let taught = label(pose);
                data.push(x.to_vec(), taught);
                poses.push(pose);
                let grown = data.len() - fitted_on;
                let due = grown as f64 >= (CBA_REFIT_GROWTH * fitted_on as f64).max(1.0);
                let work = learner.fit_work(&data);
                if due && failure.is_none() && lap_work + work <= CBA_LAP_FIT_WORK {
                    lap_work += work;
                    refits += 1;
                    fitted_on = data.len();
                    match crate::progress::stage(0.0, 0.0, || {
                        Driver::new(learner, &data, task, seed)
                    }) {
                        Ok(d) => driver = d,
                        Err(e) => failure = Some(e),
                    }
                }
                (taught, Who::Expert, p.confidence)
            })
        });
        crate::progress::check()?;
        if let Some(e) = failure {
            return Err(e);
        }
        if fitted_on != data.len() {
            driver = Driver::new(learner, &data, task, seed)?;
            fitted_on = data.len();
        }
        let metrics = task.metrics(&drive, &driver, initial);
        out.push(CbaLap {
            lap,
            requests,
            refits,
            labels: data.len(),
            metrics,
        });
    }
    Ok(CbaRun {
        laps: out,
        driver,
        data,
        poses,
    })
}
