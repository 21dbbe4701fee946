//! What the Policies mode's buttons and the JS API do to the document
//! (no egui): laps, DAgger, CBA, experts, the forward model, driving and
//! labelling.

use lfd_core::policy::{
    product_of_experts, Drive, Driver, ForwardModel, Learner, MixtureOfExperts, Task, Who,
};

use super::state::{CbaSession, Driving, ForwardErrors, Labelling, PolicyTool};
use crate::error::AppError;
use crate::platform::Notice;
use crate::state::Studio;

use super::background::{
    cancel_fit, cba_lap, dagger_step, record, roll_out, run_waiting, teacher_of,
};
use super::*;

/// The learner fitted on the document's data (cached in `Derived`).
pub fn fitted(studio: &mut Studio) -> Option<&Driver> {
    studio.derived.policy_driver(&studio.doc.content().policies)
}

/// The fitted learner, or a notice saying why there is none (no pairs
/// yet: `no_pairs`; else the fit's error).
pub(super) fn fitted_or_notice(studio: &mut Studio, no_pairs: &str) -> Option<Driver> {
    if let Some(driver) = fitted(studio) {
        return Some(driver.clone());
    }
    let why = match (
        studio.derived.policy.error(),
        studio.derived.policy_fitting(),
    ) {
        (_, Some(_)) => "the learner is being fitted: this runs when it is done".to_owned(),
        (Some(e), None) => format!("the learner cannot be fitted: {e}"),
        (None, None) => no_pairs.to_owned(),
    };
    studio.ui.notice = Some(Notice::error(why));
    None
}

/// Whether `adding` more pairs keep the session within
/// [`crate::limits::POLICY_PAIRS`] (an action that may add a lap of them
/// asks before it starts); else the notice says what to clear.
pub(super) fn room_for(studio: &mut Studio, adding: usize) -> bool {
    let policies = &studio.doc.content().policies;
    let pairs = policies.teacher.len() + policies.aggregated.len();
    let limit = crate::limits::POLICY_PAIRS;
    if pairs + adding <= limit {
        return true;
    }
    studio.ui.notice = Some(Notice::error(format!(
        "{pairs} state–action pairs: this adds up to {adding} more, beyond the {limit} a session holds — clear the labelled pairs first"
    )));
    false
}

/// The scripted expert drives a lap (its pairs become teacher data).
pub fn expert_lap(studio: &mut Studio) {
    let task = studio.doc.content().policies.task();
    if !room_for(studio, task.lap_steps()) {
        return;
    }
    let drive = task.drive(task.start(0.0), task.lap_steps(), |_, pose, _| {
        (task.expert_action(pose), Who::Expert, 1.0)
    });
    studio.doc.edit(|c| {
        for (pose, state) in drive.poses.iter().zip(&drive.states) {
            c.policies
                .teacher
                .push(state.clone(), task.expert_action(*pose));
            c.policies.teacher_poses.push(*pose);
        }
    });
}

/// Parts of the road the mixture's experts are trained on.
pub const MIXTURE_PARTS: usize = 3;

/// A policy for one lap: `(pose if known, observation) → (turn rate,
/// confidence)`.
use crate::jobs::LapPolicy;

/// Records a lap of a policy `act(pose, x) → (turn rate, confidence)`
/// driving alone, as `method` in the comparison.
pub(super) fn record_lap(
    state: &mut PolicyViewState,
    studio: &mut Studio,
    method: &'static str,
    act: &LapPolicy<'_>,
) {
    let policies = &studio.doc.content().policies;
    let labels = policies.training_data().len();
    let (teacher, teacher_poses) = teacher_of(policies);
    let lap = crate::jobs::lap(&policies.task(), act, &teacher, &teacher_poses);
    record(state, method, labels, lap);
}

/// A mixture of experts drives a lap, twice: one learner per third of the
/// road, each fitted on the pairs (the teacher's and the labelled) of
/// states visited there, `π(x) = Σ oᵢ(x)πᵢ(x) / Σ oᵢ(x)` — first gated by
/// the experts' own confidences (row `MoE`), then by where the vehicle is
/// (row `MoE (part)`: the gate knows what the observation does not say).
pub(super) fn mixture_lap(state: &mut PolicyViewState, studio: &mut Studio) {
    let policies = studio.doc.content().policies.clone();
    let task = policies.task();
    // Every pair whose pose is known: the teacher's, and the labelled ones
    // (sessions from before labelled poses were kept have only the former).
    let mut data = policies.teacher.clone();
    let mut poses = policies.teacher_poses.clone();
    if policies.aggregated_poses.len() == policies.aggregated.len() {
        data.extend(&policies.aggregated);
        poses.extend(&policies.aggregated_poses);
    }
    if data.len() != poses.len() || data.is_empty() {
        studio.ui.notice = Some(Notice::error(
            "drive a lap first: the experts are trained on where the teacher drove",
        ));
        return;
    }
    match MixtureOfExperts::fit(&task, &policies.learner, &data, &poses, MIXTURE_PARTS, 0) {
        Ok(moe) => {
            record_lap(state, studio, "MoE", &|_, x| moe.act(&task, x));
            record_lap(state, studio, "MoE (part)", &|pose, x| match pose {
                Some(pose) => moe.act_by_part(&task, pose, x),
                None => moe.act(&task, x),
            });
        }
        Err(e) => studio.ui.notice = Some(Notice::error(format!("mixture of experts: {e}"))),
    }
}

/// A product of two Gaussian experts drives a lap: GMR and GPR fitted on
/// all pairs, combined in closed form (precision-weighted mean); the
/// confidence is the product's σ against the sharper expert's.
pub(super) fn product_lap(state: &mut PolicyViewState, studio: &mut Studio) {
    let policies = studio.doc.content().policies.clone();
    let task = policies.task();
    let data = policies.training_data();
    let experts: Result<Vec<Driver>, _> = Learner::all()
        .into_iter()
        .filter(|l| matches!(l, Learner::Gmr { .. } | Learner::Gpr { .. }))
        .map(|l| Driver::new(&l, &data, &task, 0))
        .collect();
    match experts {
        Ok(experts) => record_lap(state, studio, "PoE", &|_, x| {
            let predictions: Vec<_> = experts.iter().map(|e| e.policy.predict(x)).collect();
            match product_of_experts(&predictions) {
                Some((mean, _)) => {
                    let confidence = predictions.iter().map(|p| p.confidence).fold(0.0, f64::max);
                    (mean, confidence)
                }
                None => (0.0, 0.0),
            }
        }),
        Err(e) => studio.ui.notice = Some(Notice::error(format!("product of experts: {e}"))),
    }
}

/// DAgger iterations run so far (each left a row in the comparison).
pub fn dagger_iterations(state: &PolicyViewState) -> usize {
    state
        .compared
        .iter()
        .filter(|c| c.method == "DAgger")
        .count()
}

/// How far ahead the forward model predicts (steps).
pub const FORWARD_HORIZON: usize = 40;

/// A forward model `x' = f(x, u)` learned (LWR) from the teacher's longest
/// continuous drive; its error by horizon on that drive and on the
/// learner's last lap (states the teacher may never have shown).
pub(super) fn forward_model(state: &mut PolicyViewState, studio: &mut Studio) {
    let policies = &studio.doc.content().policies;
    let task = policies.task();
    let step = task.vehicle.speed * task.vehicle.dt;
    let poses = &policies.teacher_poses;
    let best = lfd_core::policy::longest_continuous_run(poses, step);
    if poses.len() != policies.teacher.len() || best.len() < 3 {
        studio.ui.notice = Some(Notice::error(
            "drive a lap first: the model learns from the teacher's drive",
        ));
        return;
    }
    let teacher_drive = Drive {
        states: policies.teacher.states[best.clone()].to_vec(),
        actions: policies.teacher.actions[best].to_vec(),
        ..Drive::default()
    };
    match ForwardModel::fit(&teacher_drive, 0.5) {
        Ok(model) => {
            let on_teacher = model.error_by_horizon(&teacher_drive, FORWARD_HORIZON);
            let on_learner = state
                .rollout
                .as_ref()
                .map(|(d, _)| model.error_by_horizon(d, FORWARD_HORIZON));
            state.forward = Some(ForwardErrors {
                on_teacher,
                on_learner,
            });
        }
        Err(e) => studio.ui.notice = Some(Notice::error(format!("forward model: {e}"))),
    }
}

/// The mode's buttons (the page's `lfd_policy` hook names them).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PolicyAction {
    Show,
    DrawRoad,
    Steer,
    Drive,
    Stop,
    ExpertLap,
    Clone,
    Dagger,
    Label,
    LabelDone,
    Cba,
    CbaYou,
    Moe,
    Poe,
    ForwardModel,
    LessonNext,
    /// Stops the learner's background fit.
    CancelFit,
}

impl PolicyAction {
    /// Whether it waits its turn behind background work (Cancel, the view
    /// and the pointer's tool do not).
    pub fn waits(self) -> bool {
        !matches!(
            self,
            Self::CancelFit | Self::Show | Self::DrawRoad | Self::Steer
        )
    }

    /// Whether it drives the fitted learner (so waits for its fit).
    pub fn needs_fit(self) -> bool {
        matches!(self, Self::Clone | Self::Dagger | Self::CbaYou)
    }

    pub const ALL: [Self; 17] = [
        Self::Show,
        Self::DrawRoad,
        Self::Steer,
        Self::Drive,
        Self::Stop,
        Self::ExpertLap,
        Self::Clone,
        Self::Dagger,
        Self::Label,
        Self::LabelDone,
        Self::Cba,
        Self::CbaYou,
        Self::Moe,
        Self::Poe,
        Self::ForwardModel,
        Self::LessonNext,
        Self::CancelFit,
    ];

    /// The name the page and the tests use.
    pub fn name(self) -> &'static str {
        match self {
            Self::Show => "show",
            Self::DrawRoad => "draw-road",
            Self::Steer => "steer",
            Self::Drive => "drive",
            Self::Stop => "stop",
            Self::ExpertLap => "expert-lap",
            Self::Clone => "clone",
            Self::Dagger => "dagger",
            Self::Label => "label",
            Self::LabelDone => "label-done",
            Self::Cba => "cba",
            Self::CbaYou => "cba-you",
            Self::Moe => "moe",
            Self::Poe => "poe",
            Self::ForwardModel => "forward-model",
            Self::LessonNext => "lesson-next",
            Self::CancelFit => "cancel-fit",
        }
    }
}

impl std::str::FromStr for PolicyAction {
    type Err = AppError;
    fn from_str(name: &str) -> Result<Self, AppError> {
        Self::ALL
            .into_iter()
            .find(|a| a.name() == name)
            .ok_or_else(|| AppError::Refused(format!("unknown Policies action \"{name}\"")))
    }
}

/// Presses the button `action`: it runs now, or when the background work
/// before it is done ([`run_waiting`]).
pub(super) fn perform(state: &mut PolicyViewState, studio: &mut Studio, action: PolicyAction) {
    if action.waits() {
        state.waiting.push_back(action);
        run_waiting(state, studio);
    } else {
        act(state, studio, action);
    }
}

/// Does what the button `action` does.
pub(super) fn act(state: &mut PolicyViewState, studio: &mut Studio, action: PolicyAction) {
    match action {
        PolicyAction::Show => studio.show_view(View::Policies),
        PolicyAction::DrawRoad => state.tool = PolicyTool::DrawRoad,
        PolicyAction::Steer => state.tool = PolicyTool::Steer,
        PolicyAction::Drive => start_driving(state, studio),
        PolicyAction::Stop => stop_driving(state, studio),
        PolicyAction::ExpertLap => expert_lap(studio),
        PolicyAction::Clone => roll_out(state, studio, "BC"),
        PolicyAction::Dagger => dagger_step(state, studio),
        PolicyAction::Label => start_labelling(state, studio),
        PolicyAction::LabelDone => finish_labelling(state, studio),
        PolicyAction::Cba => cba_lap(state, studio),
        PolicyAction::CbaYou => start_cba_with_user(state, studio),
        PolicyAction::Moe => mixture_lap(state, studio),
        PolicyAction::Poe => product_lap(state, studio),
        PolicyAction::ForwardModel => forward_model(state, studio),
        PolicyAction::CancelFit => cancel_fit(state, studio),
        PolicyAction::LessonNext => {
            let next = (state.lesson + 1).min(LESSON.len() - 1);
            state.lesson = next;
            super::lesson::queue_lesson_step(state, studio, next);
        }
    }
}

/// The button named `name` (see [`PolicyAction::name`]), from the page's
/// hook or a test.
pub(super) fn action(
    state: &mut PolicyViewState,
    studio: &mut Studio,
    name: &str,
) -> Result<(), AppError> {
    perform(state, studio, name.parse()?);
    Ok(())
}

/// Starts a CBA lap with the user teaching.
pub(super) fn start_cba_with_user(state: &mut PolicyViewState, studio: &mut Studio) {
    let lap = studio.doc.content().policies.task().lap_steps();
    if !room_for(studio, lap) {
        return;
    }
    if fitted_or_notice(
        studio,
        "demonstrate first: CBA starts from the teacher's pairs",
    )
    .is_none()
    {
        return;
    }
    let task = studio.doc.content().policies.task();
    state.cba = Some(CbaSession {
        pose: Some(task.start(0.0)),
        ..CbaSession::default()
    });
}

/// One frame of the user-taught CBA lap; `pointer`: where the user points
/// while holding the button.
pub(super) fn cba_frame(
    state: &mut PolicyViewState,
    studio: &mut Studio,
    task: &Task,
    pointer: Option<[f64; 2]>,
) {
    let frames_per_step = studio.doc.content().policies.frames_per_step.max(1);
    let threshold = studio.doc.content().policies.cba_threshold;
    let Some(mut session) = state.cba.take() else {
        return;
    };
    session.frames += 1;
    if session.frames >= frames_per_step {
        session.frames = 0;
        if let (Some(pose), Some(driver)) = (session.pose, fitted(studio).cloned()) {
            let x = task.vehicle.observe(&task.road, pose);
            let (u, p) = driver.act(task, &x);
            let action = if p.confidence >= threshold && !session.waiting {
                Some(u)
            } else {
                session.waiting = true;
                pointer.map(|target| {
                    let taught = steering(task, pose, target);
                    studio.doc.edit(|c| {
                        c.policies.aggregated.push(x.to_vec(), taught);
                        c.policies.aggregated_poses.push(pose);
                    });
                    session.requests += 1;
                    session.waiting = false;
                    taught
                })
            };
            if let Some(a) = action {
                session.poses.push(pose);
                session.confidences.push(p.confidence);
                session.pose = Some(task.vehicle.step(pose, a));
                session.steps += 1;
            }
        }
    }
    if session.steps >= task.lap_steps() {
        let requests = session.requests;
        studio.ui.notice = Some(Notice::info(format!(
            "CBA with you: the learner asked {requests} times this lap"
        )));
        roll_out(state, studio, "CBA (you)");
    } else {
        state.cba = Some(session);
    }
}

/// Starts the user labelling the last rollout's states.
pub(super) fn start_labelling(state: &mut PolicyViewState, studio: &mut Studio) {
    let Some((drive, _)) = &state.rollout else {
        studio.ui.notice = Some(Notice::error("roll the learner out first"));
        return;
    };
    // Every third state, at most 150: a person labels them in seconds.
    let picked: Vec<usize> = (0..drive.poses.len()).step_by(3).take(150).collect();
    let adding = picked.len();
    if !room_for(studio, adding) {
        return;
    }
    let Some((drive, _)) = &state.rollout else {
        return;
    };
    state.labelling = Some(Labelling {
        poses: picked.iter().map(|&i| drive.poses[i]).collect(),
        states: picked.iter().map(|&i| drive.states[i].clone()).collect(),
        labels: Vec::new(),
    });
}

/// The user's labels join the data; the learner is refitted and rolled out.
pub(super) fn finish_labelling(state: &mut PolicyViewState, studio: &mut Studio) {
    let Some(l) = state.labelling.take() else {
        return;
    };
    let n = l.labels.len();
    if n == 0 {
        return;
    }
    studio.doc.edit(|c| {
        for ((s, a), pose) in l.states.iter().zip(&l.labels).zip(&l.poses) {
            c.policies.aggregated.push(s.clone(), *a);
            c.policies.aggregated_poses.push(*pose);
        }
    });
    studio.ui.notice = Some(Notice::info(format!(
        "{n} states labelled; the learner is retrained"
    )));
    roll_out(state, studio, "DAgger (you)");
}

/// Starts the person driving from the road's start.
pub(super) fn start_driving(state: &mut PolicyViewState, studio: &mut Studio) {
    let task = studio.doc.content().policies.task();
    if !room_for(studio, task.lap_steps()) {
        return;
    }
    state.driving = Some(Driving {
        pose: Some(task.start(0.0)),
        ..Driving::default()
    });
}

/// Stops driving: the pairs become the teacher's.
pub(super) fn stop_driving(state: &mut PolicyViewState, studio: &mut Studio) {
    let Some(d) = state.driving.take() else {
        return;
    };
    if d.actions.is_empty() {
        return;
    }
    studio.doc.edit(|c| {
        for ((s, a), p) in d.states.iter().zip(&d.actions).zip(&d.poses) {
            c.policies.teacher.push(s.clone(), *a);
            c.policies.teacher_poses.push(*p);
        }
    });
}
