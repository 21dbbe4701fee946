//! The Policies mode's work that runs as jobs (the learner's lap, a
//! DAgger iteration, a CBA lap), each submitted with the key of what it is
//! computed from and collected when it answers; and the queue of buttons
//! waiting behind that work ([`run_waiting`]).

use lfd_core::policy::{DaggerMix, Pose};

use super::operations::{act, fitted, fitted_or_notice, room_for};
use super::state::Compared;
use super::*;
use crate::jobs::{Job, JobOutput, Slot};
use crate::platform::Notice;

/// Runs the buttons pressed, in order, while no background work is under
/// way (each frame of the view, and after a press): a button that drives
/// the learner waits for its fit, and every button waits for a DAgger
/// iteration computed in the background. With the inline backend all of
/// them run at once.
pub(super) fn run_waiting(state: &mut PolicyViewState, studio: &mut Studio) {
    collect(state, studio);
    while let Some(&action) = state.waiting.front() {
        if BACKGROUND
            .iter()
            .any(|s| studio.derived.jobs.pending(*s).is_some())
        {
            return;
        }
        if action.needs_fit() {
            studio.derived.policy.retry();
            let _ = fitted(studio);
            if studio.derived.policy_fitting().is_some() {
                return;
            }
        }
        state.waiting.pop_front();
        act(state, studio, action);
        collect(state, studio);
    }
}

/// The mode's background work besides the learner's fit.
pub(super) const BACKGROUND: [Slot; 3] = [Slot::Dagger, Slot::Lap, Slot::Cba];

/// Takes in what the background work answered.
fn collect(state: &mut PolicyViewState, studio: &mut Studio) {
    collect_dagger(state, studio);
    collect_cba(state, studio);
    collect_lap(state, studio);
}

/// Stops the background work (the learner's fit, a DAgger iteration) and
/// what waited for it.
pub(super) fn cancel_fit(state: &mut PolicyViewState, studio: &mut Studio) {
    state.waiting.clear();
    state.lap_method = None;
    for slot in BACKGROUND {
        studio.derived.jobs.cancel(slot);
    }
    let policies = &studio.doc.content().policies;
    studio
        .derived
        .policy
        .cancel(policies, &mut studio.derived.jobs);
}

/// Rolls the learner out alone for a lap and records the measures.
pub(super) fn roll_out(state: &mut PolicyViewState, studio: &mut Studio, method: &'static str) {
    let policies = studio.doc.content().policies.clone();
    let Some(driver) = fitted_or_notice(studio, "demonstrate first: the learner has no pairs")
    else {
        return;
    };
    let (teacher, teacher_poses) = teacher_of(&policies);
    let job = Job::Lap(Box::new(crate::jobs::LapJob {
        task: policies.task(),
        driver,
        teacher,
        teacher_poses,
    }));
    state.lap_method = Some(method);
    let key = lap_key(&policies, method);
    studio
        .derived
        .jobs
        .submit(Slot::Lap, &key, job, crate::platform::clock());
    collect_lap(state, studio);
}

/// What a lap is computed from (an answer for anything else is dropped).
fn lap_key(policies: &crate::session::PolicySettings, method: &str) -> String {
    format!("{} lap {method}", crate::derived::PolicyFit::key(policies))
}

/// The lap's answer, once it is there: recorded under its method.
fn collect_lap(state: &mut PolicyViewState, studio: &mut Studio) {
    if !studio.derived.jobs.answered(Slot::Lap) {
        return;
    }
    let Some(method) = state.lap_method else {
        return;
    };
    let policies = &studio.doc.content().policies;
    let key = lap_key(policies, method);
    let Some(answer) = studio.derived.jobs.take(Slot::Lap, &key) else {
        return;
    };
    state.lap_method = None;
    match answer {
        Ok(JobOutput::Lap(lap)) => {
            let labels = policies.teacher.len() + policies.aggregated.len();
            record(state, method, labels, *lap);
        }
        Ok(_) => studio.ui.notice = Some(Notice::error("the lap's job gave something else")),
        Err(e) => studio.ui.notice = Some(Notice::error(format!("{method}: {e}"))),
    }
}

/// A lap recorded: in the comparison and as the rollout shown.
pub(super) fn record(
    state: &mut PolicyViewState,
    method: &'static str,
    labels: usize,
    lap: crate::jobs::Lap,
) {
    state.compared.push(Compared {
        method,
        labels,
        metrics: lap.metrics,
    });
    state.rollout = Some((lap.drive, lap.metrics));
}

/// The teacher's pairs the measures compare with (all pairs when only
/// labelled ones exist) and where they were visited.
pub(super) fn teacher_of(
    policies: &crate::session::PolicySettings,
) -> (lfd_core::policy::PolicyData, Vec<Pose>) {
    if policies.teacher.is_empty() {
        (policies.training_data(), Vec::new())
    } else {
        (policies.teacher.clone(), policies.teacher_poses.clone())
    }
}

/// One DAgger iteration with the scripted expert labelling: the fitted
/// learner π̂ᵢ (cached) and the expert drive the β-mixture, the expert
/// labels the states, the learner is refitted once and driven alone.
pub(super) fn dagger_step(state: &mut PolicyViewState, studio: &mut Studio) {
    let policies = studio.doc.content().policies.clone();
    let task = policies.task();
    if !room_for(studio, task.lap_steps()) {
        return;
    }
    let Some(current) = fitted_or_notice(
        studio,
        "demonstrate first: DAgger starts from the teacher's pairs",
    ) else {
        return;
    };
    let iteration = dagger_iterations(state);
    let data = policies.training_data();
    let teacher = if policies.teacher.is_empty() {
        data.clone()
    } else {
        policies.teacher.clone()
    };
    // β of DAgger's iteration i + 2: iteration 1 is the teacher's data.
    let mix = DaggerMix {
        beta: policies.beta.beta(iteration + 2),
        steps: task.lap_steps(),
        seed: 0,
    };
    let job = Job::Dagger(Box::new(crate::jobs::DaggerJob {
        task,
        learner: policies.learner.clone(),
        current,
        data,
        teacher,
        mix,
        iteration,
    }));
    let key = dagger_key(&policies, iteration);
    studio
        .derived
        .jobs
        .submit(Slot::Dagger, &key, job, crate::platform::clock());
    collect_dagger(state, studio);
}

/// What a DAgger iteration is computed from: the pairs it starts from and
/// its number (an answer for anything else is dropped).
fn dagger_key(policies: &crate::session::PolicySettings, iteration: usize) -> String {
    format!("{} #{iteration}", crate::derived::PolicyFit::key(policies))
}

/// A DAgger iteration's answer, once it is there: its labelled pairs join
/// the document, its refit becomes the cache's, its lap is measured.
fn collect_dagger(state: &mut PolicyViewState, studio: &mut Studio) {
    if !studio.derived.jobs.answered(Slot::Dagger) {
        return;
    }
    let iteration = dagger_iterations(state);
    let key = dagger_key(&studio.doc.content().policies, iteration);
    let Some(answer) = studio.derived.jobs.take(Slot::Dagger, &key) else {
        return;
    };
    match answer {
        Ok(JobOutput::Dagger {
            states,
            actions,
            step,
        }) => {
            studio.doc.edit(|c| {
                for (s, a) in states.iter().zip(&actions) {
                    c.policies.aggregated.push(s.clone(), *a);
                }
                c.policies.aggregated_poses.extend(&step.labelled_poses);
            });
            let policies = &studio.doc.content().policies;
            let labels = policies.teacher.len() + policies.aggregated.len();
            // The refit is the cache's fit of the new data (no second fit).
            studio.derived.policy.set(policies, step.driver);
            state.compared.push(Compared {
                method: "DAgger",
                labels,
                metrics: step.validation,
            });
            state.rollout = Some((step.lap, step.validation));
        }
        Ok(_) => {
            studio.ui.notice = Some(Notice::error("DAgger: the job gave something else"));
        }
        Err(e) => studio.ui.notice = Some(Notice::error(format!("DAgger: {e}"))),
    }
}

/// One lap of confidence-based autonomy with the scripted expert teaching.
pub(super) fn cba_lap(state: &mut PolicyViewState, studio: &mut Studio) {
    let policies = studio.doc.content().policies.clone();
    let task = policies.task();
    if !room_for(studio, task.lap_steps()) {
        return;
    }
    let data = policies.training_data();
    if data.is_empty() {
        studio.ui.notice = Some(Notice::error(
            "demonstrate first: CBA starts from the teacher's pairs",
        ));
        return;
    }
    let (teacher, teacher_poses) = teacher_of(&policies);
    let job = Job::Cba(Box::new(crate::jobs::CbaJob {
        task,
        learner: policies.learner.clone(),
        data,
        threshold: policies.cba_threshold,
        teacher,
        teacher_poses,
    }));
    let key = cba_key(&policies);
    studio
        .derived
        .jobs
        .submit(Slot::Cba, &key, job, crate::platform::clock());
    collect_cba(state, studio);
}

fn cba_key(policies: &crate::session::PolicySettings) -> String {
    format!(
        "{} cba {}",
        crate::derived::PolicyFit::key(policies),
        policies.cba_threshold
    )
}

/// A CBA lap's answer, once it is there: the pairs it asked for join the
/// document, its last refit becomes the cache's, its learner's lap is
/// recorded.
fn collect_cba(state: &mut PolicyViewState, studio: &mut Studio) {
    if !studio.derived.jobs.answered(Slot::Cba) {
        return;
    }
    let key = cba_key(&studio.doc.content().policies);
    let Some(answer) = studio.derived.jobs.take(Slot::Cba, &key) else {
        return;
    };
    match answer {
        Ok(JobOutput::Cba { run, lap }) => {
            let before = {
                let p = &studio.doc.content().policies;
                p.teacher.len() + p.aggregated.len()
            };
            let requests = run.data.len() - before;
            studio.doc.edit(|c| {
                for (s, a) in run.data.states[before..]
                    .iter()
                    .zip(&run.data.actions[before..])
                {
                    c.policies.aggregated.push(s.clone(), *a);
                }
                c.policies.aggregated_poses.extend(&run.poses);
            });
            // CBA's last refit is on all of the data: the cache's fit.
            let policies = &studio.doc.content().policies;
            studio.derived.policy.set(policies, run.driver);
            studio.ui.notice = Some(Notice::info(format!(
                "CBA: the learner asked {requests} times this lap"
            )));
            record(state, "CBA", run.data.len(), *lap);
        }
        Ok(_) => studio.ui.notice = Some(Notice::error("CBA: the job gave something else")),
        Err(e) => studio.ui.notice = Some(Notice::error(format!("CBA: {e}"))),
    }
}
