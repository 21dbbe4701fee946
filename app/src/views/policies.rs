//! The Policies mode: a vehicle on a road, a policy cloned from the
//! teacher's state–action pairs, its drift into states the teacher never
//! showed, and the two interactive fixes — DAgger (the scripted expert or
//! the user labels the learner's states) and confidence-based autonomy —
//! compared at equal numbers of expert labels. A guided lesson clicks
//! through it on a projector (presentation: larger text).

use egui::{Color32, PointerButton, Pos2, Sense, Stroke, Vec2};
use egui_plot::{Legend, Line, Plot, PlotPoints, Points};
use lfd_core::policy::{
    confidence_based_autonomy, product_of_experts, BetaSchedule, DaggerMix, Drive, Driver,
    ForwardModel, Learner, MixtureOfExperts, PolicyData, Pose, Task, Who,
};
use serde::Serialize;

use super::{View, ViewPanel};
use crate::derived::Needs;
use crate::platform::Notice;
use crate::state::Studio;
pub use crate::view_state::{
    CbaSession, Compared, Driving, ForwardErrors, Labelling, PolicyTool, PolicyViewState,
};

/// The steering a pointer gives: twice the angle from the vehicle's
/// heading to the pointer, clamped to the vehicle's limit.
pub fn steering(task: &Task, pose: Pose, target: [f64; 2]) -> f64 {
    let bearing = (target[1] - pose.y).atan2(target[0] - pose.x);
    let angle = lfd_core::policy::road::wrap_angle(bearing - pose.heading);
    (2.0 * angle).clamp(-task.vehicle.max_turn_rate, task.vehicle.max_turn_rate)
}

pub struct PoliciesView;

impl ViewPanel for PoliciesView {
    fn view(&self) -> View {
        View::Policies
    }

    fn label(&self) -> &'static str {
        "Policies"
    }

    fn key(&self) -> Option<egui::Key> {
        Some(egui::Key::P)
    }

    fn needs(&self) -> Needs {
        Needs::FIT
    }

    fn show(&self, ui: &mut egui::Ui, studio: &mut Studio) {
        let task = studio.doc.content().policies.task();
        let height = ui.available_height();
        ui.horizontal_top(|ui| {
            let width = ui.available_width();
            ui.vertical(|ui| {
                ui.set_width(width * 0.55);
                road_canvas(ui, studio, &task, height);
            });
            ui.vertical(|ui| {
                egui::ScrollArea::both()
                    .id_salt("policy panels")
                    .show(ui, |ui| panels(ui, studio, &task, height));
            });
        });
    }

    fn controls(&self, ui: &mut egui::Ui, studio: &mut Studio) {
        controls(ui, studio);
    }
}

/// The learner fitted on the document's data (cached in `Derived`).
pub fn fitted(studio: &mut Studio) -> Option<&Driver> {
    studio.derived.policy.get(&studio.doc.content().policies)
}

/// The fitted learner, or a notice saying why there is none (no pairs
/// yet: `no_pairs`; else the fit's error).
fn fitted_or_notice(studio: &mut Studio, no_pairs: &str) -> Option<Driver> {
    if let Some(driver) = fitted(studio) {
        return Some(driver.clone());
    }
    let why = match studio.derived.policy.error() {
        Some(e) => format!("the learner cannot be fitted: {e}"),
        None => no_pairs.to_owned(),
    };
    studio.ui.notice = Some(Notice::error(why));
    None
}

/// Whether `adding` more pairs keep the session within
/// [`crate::limits::POLICY_PAIRS`] (an action that may add a lap of them
/// asks before it starts); else the notice says what to clear.
fn room_for(studio: &mut Studio, adding: usize) -> bool {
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

/// Rolls the learner out alone for a lap and records the measures.
pub fn roll_out(studio: &mut Studio, method: &'static str) {
    let task = studio.doc.content().policies.task();
    let Some(driver) = fitted_or_notice(studio, "demonstrate first: the learner has no pairs")
    else {
        return;
    };
    record_lap(studio, method, &|_, x| {
        let (u, p) = driver.act(&task, x);
        (u, p.confidence)
    });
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

/// One DAgger iteration with the scripted expert labelling: the fitted
/// learner π̂ᵢ (cached) and the expert drive the β-mixture, the expert
/// labels the states, the learner is refitted once and driven alone.
pub fn dagger_step(studio: &mut Studio) {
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
    let iteration = studio
        .ui
        .policies
        .compared
        .iter()
        .filter(|c| c.method == "DAgger")
        .count();
    let mut data = policies.training_data();
    let before = data.len();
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
    let mut rng = <rand_pcg::Pcg64 as rand::SeedableRng>::seed_from_u64(iteration as u64);
    match lfd_core::policy::dagger_step(
        &task,
        &policies.learner,
        &current,
        &mut data,
        &teacher,
        mix,
        &mut rng,
        |pose| task.expert_action(pose),
    ) {
        Ok(step) => {
            studio.doc.edit(|c| {
                for (s, a) in data.states[before..].iter().zip(&data.actions[before..]) {
                    c.policies.aggregated.push(s.clone(), *a);
                }
                c.policies.aggregated_poses.extend(&step.labelled_poses);
            });
            // The refit is the cache's fit of the new data (no second fit).
            studio
                .derived
                .policy
                .set(&studio.doc.content().policies, step.driver);
            studio.ui.policies.compared.push(Compared {
                method: "DAgger",
                labels: data.len(),
                metrics: step.validation,
            });
            studio.ui.policies.rollout = Some((step.lap, step.validation));
        }
        Err(e) => studio.ui.notice = Some(Notice::error(format!("DAgger: {e}"))),
    }
}

/// One lap of confidence-based autonomy with the scripted expert teaching.
pub fn cba_lap(studio: &mut Studio) {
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
    match confidence_based_autonomy(
        &task,
        &policies.learner,
        &data,
        policies.cba_threshold,
        1,
        0,
        |pose| task.expert_action(pose),
    ) {
        Ok(run) => {
            let new: Vec<(Vec<f64>, f64)> = run.data.states[data.len()..]
                .iter()
                .cloned()
                .zip(run.data.actions[data.len()..].iter().copied())
                .collect();
            let requests = new.len();
            studio.doc.edit(|c| {
                for (s, a) in new {
                    c.policies.aggregated.push(s, a);
                }
                c.policies.aggregated_poses.extend(&run.poses);
            });
            // CBA's last refit is on all of the data: the cache's fit.
            studio
                .derived
                .policy
                .set(&studio.doc.content().policies, run.driver);
            studio.ui.notice = Some(Notice::info(format!(
                "CBA: the learner asked {requests} times this lap"
            )));
            roll_out(studio, "CBA");
        }
        Err(e) => studio.ui.notice = Some(Notice::error(format!("CBA: {e}"))),
    }
}

/// Parts of the road the mixture's experts are trained on.
pub const MIXTURE_PARTS: usize = 3;

/// A policy for one lap: `(pose if known, observation) → (turn rate,
/// confidence)`.
type LapPolicy<'a> = dyn Fn(Option<Pose>, &[f64]) -> (f64, f64) + 'a;

/// Records a lap of a policy `act(pose, x) → (turn rate, confidence)`
/// driving alone, as `method` in the comparison.
fn record_lap(studio: &mut Studio, method: &'static str, act: &LapPolicy<'_>) {
    let policies = &studio.doc.content().policies;
    let task = policies.task();
    let labels = policies.training_data().len();
    // The error on the teacher's states: on all pairs when only labelled
    // ones exist.
    let (teacher, teacher_poses) = if policies.teacher.is_empty() {
        (policies.training_data(), Vec::new())
    } else {
        (policies.teacher.clone(), policies.teacher_poses.clone())
    };
    let drive = task.drive(task.start(0.0), task.lap_steps(), |_, pose, x| {
        let (u, c) = act(Some(pose), x);
        (u, Who::Learner, c)
    });
    let metrics = task.metrics_of(
        &drive,
        &|pose, x: &[f64]| act(pose, x).0,
        &teacher,
        Some(&teacher_poses),
    );
    studio.ui.policies.compared.push(Compared {
        method,
        labels,
        metrics,
    });
    studio.ui.policies.rollout = Some((drive, metrics));
}

/// A mixture of experts drives a lap, twice: one learner per third of the
/// road, each fitted on the pairs (the teacher's and the labelled) of
/// states visited there, `π(x) = Σ oᵢ(x)πᵢ(x) / Σ oᵢ(x)` — first gated by
/// the experts' own confidences (row `MoE`), then by where the vehicle is
/// (row `MoE (part)`: the gate knows what the observation does not say).
pub fn mixture_lap(studio: &mut Studio) {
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
            record_lap(studio, "MoE", &|_, x| moe.act(&task, x));
            record_lap(studio, "MoE (part)", &|pose, x| match pose {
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
pub fn product_lap(studio: &mut Studio) {
    let policies = studio.doc.content().policies.clone();
    let task = policies.task();
    let data = policies.training_data();
    let experts: Result<Vec<Driver>, _> = Learner::all()
        .into_iter()
        .filter(|l| matches!(l, Learner::Gmr { .. } | Learner::Gpr { .. }))
        .map(|l| Driver::new(&l, &data, &task, 0))
        .collect();
    match experts {
        Ok(experts) => record_lap(studio, "PoE", &|_, x| {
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

/// How far ahead the forward model predicts (steps).
pub const FORWARD_HORIZON: usize = 40;

/// A forward model `x' = f(x, u)` learned (LWR) from the teacher's longest
/// continuous drive; its error by horizon on that drive and on the
/// learner's last lap (states the teacher may never have shown).
pub fn forward_model(studio: &mut Studio) {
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
            let on_learner = studio
                .ui
                .policies
                .rollout
                .as_ref()
                .map(|(d, _)| model.error_by_horizon(d, FORWARD_HORIZON));
            studio.ui.policies.forward = Some(ForwardErrors {
                on_teacher,
                on_learner,
            });
        }
        Err(e) => studio.ui.notice = Some(Notice::error(format!("forward model: {e}"))),
    }
}

/// The mode's buttons by name (the page's `lfd_policy` hook): `show`,
/// `draw-road`, `steer`, `drive`, `stop`, `expert-lap`, `clone`,
/// `dagger`, `label`, `label-done`, `cba`, `cba-you`, `moe`, `poe`,
/// `forward-model`, `lesson-next`.
pub fn action(studio: &mut Studio, name: &str) -> Result<(), String> {
    match name {
        "show" => studio.show_view(View::Policies),
        "draw-road" => studio.ui.policies.tool = PolicyTool::DrawRoad,
        "steer" => studio.ui.policies.tool = PolicyTool::Steer,
        "drive" => start_driving(studio),
        "stop" => stop_driving(studio),
        "expert-lap" => expert_lap(studio),
        "clone" => roll_out(studio, "BC"),
        "dagger" => dagger_step(studio),
        "label" => start_labelling(studio),
        "label-done" => finish_labelling(studio),
        "cba" => cba_lap(studio),
        "cba-you" => start_cba_with_user(studio),
        "moe" => mixture_lap(studio),
        "poe" => product_lap(studio),
        "forward-model" => forward_model(studio),
        "lesson-next" => {
            let next = (studio.ui.policies.lesson + 1).min(LESSON.len() - 1);
            studio.ui.policies.lesson = next;
            apply_lesson_step(studio, next);
        }
        other => return Err(format!("unknown Policies action \"{other}\"")),
    }
    Ok(())
}

/// Starts a CBA lap with the user teaching.
pub fn start_cba_with_user(studio: &mut Studio) {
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
    studio.ui.policies.cba = Some(CbaSession {
        pose: Some(task.start(0.0)),
        ..CbaSession::default()
    });
}

/// One frame of the user-taught CBA lap; `pointer`: where the user points
/// while holding the button.
fn cba_frame(studio: &mut Studio, task: &Task, pointer: Option<[f64; 2]>) {
    let frames_per_step = studio.doc.content().policies.frames_per_step.max(1);
    let threshold = studio.doc.content().policies.cba_threshold;
    let Some(mut session) = studio.ui.policies.cba.take() else {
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
        roll_out(studio, "CBA (you)");
    } else {
        studio.ui.policies.cba = Some(session);
    }
}

/// Starts the user labelling the last rollout's states.
pub fn start_labelling(studio: &mut Studio) {
    let Some((drive, _)) = &studio.ui.policies.rollout else {
        studio.ui.notice = Some(Notice::error("roll the learner out first"));
        return;
    };
    // Every third state, at most 150: a person labels them in seconds.
    let picked: Vec<usize> = (0..drive.poses.len()).step_by(3).take(150).collect();
    let adding = picked.len();
    if !room_for(studio, adding) {
        return;
    }
    let Some((drive, _)) = &studio.ui.policies.rollout else {
        return;
    };
    studio.ui.policies.labelling = Some(Labelling {
        poses: picked.iter().map(|&i| drive.poses[i]).collect(),
        states: picked.iter().map(|&i| drive.states[i].clone()).collect(),
        labels: Vec::new(),
    });
}

/// The user's labels join the data; the learner is refitted and rolled out.
pub fn finish_labelling(studio: &mut Studio) {
    let Some(l) = studio.ui.policies.labelling.take() else {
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
    roll_out(studio, "DAgger (you)");
}

/// Starts the person driving from the road's start.
pub fn start_driving(studio: &mut Studio) {
    let task = studio.doc.content().policies.task();
    if !room_for(studio, task.lap_steps()) {
        return;
    }
    studio.ui.policies.driving = Some(Driving {
        pose: Some(task.start(0.0)),
        ..Driving::default()
    });
}

/// Stops driving: the pairs become the teacher's.
pub fn stop_driving(studio: &mut Studio) {
    let Some(d) = studio.ui.policies.driving.take() else {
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

fn controls(ui: &mut egui::Ui, studio: &mut Studio) {
    let state = &mut studio.ui.policies;
    ui.horizontal(|ui| {
        ui.selectable_value(&mut state.tool, PolicyTool::Steer, "Drive");
        ui.selectable_value(&mut state.tool, PolicyTool::DrawRoad, "Draw road");
    });
    if ui
        .checkbox(&mut state.presentation, "Presentation (large text)")
        .changed()
    {
        ui.ctx()
            .set_zoom_factor(if state.presentation { 1.4 } else { 1.0 });
    }
    let mut learner = studio.doc.content().policies.learner.clone();
    egui::ComboBox::from_label("learner")
        .selected_text(learner.label())
        .show_ui(ui, |ui| {
            for l in Learner::all() {
                let label = l.label();
                ui.selectable_value(&mut learner, l, label);
            }
        });
    if learner != studio.doc.content().policies.learner {
        studio.doc.edit(|c| c.policies.learner = learner);
    }
    let mut threshold = studio.doc.content().policies.cba_threshold;
    if ui
        .add(egui::Slider::new(&mut threshold, 0.0..=1.0).text("CBA confidence c₀"))
        .changed()
    {
        studio
            .doc
            .edit_gesture("cba threshold", |c| c.policies.cba_threshold = threshold);
    }
    ui.separator();
    let driving = studio.ui.policies.driving.is_some();
    if ui
        .button(if driving {
            "Stop driving"
        } else {
            "Drive a lap yourself"
        })
        .clicked()
    {
        if driving {
            stop_driving(studio);
        } else {
            start_driving(studio);
        }
    }
    if ui.button("The expert drives a lap").clicked() {
        expert_lap(studio);
    }
    if ui.button("Clone and roll out").clicked() {
        roll_out(studio, "BC");
    }
    dagger_schedule(ui, studio);
    if ui.button("DAgger iteration (expert labels)").clicked() {
        dagger_step(studio);
    }
    let labelling = studio.ui.policies.labelling.is_some();
    if ui
        .button(if labelling {
            "Done labelling"
        } else {
            "DAgger: label these states yourself"
        })
        .clicked()
    {
        if labelling {
            finish_labelling(studio);
        } else {
            start_labelling(studio);
        }
    }
    if ui.button("CBA lap (expert corrects)").clicked() {
        cba_lap(studio);
    }
    if ui
        .button("CBA lap (you correct)")
        .on_hover_text(
            "the learner stops where it is unsure: hold the button and point where it should go",
        )
        .clicked()
    {
        start_cba_with_user(studio);
    }
    ui.separator();
    if ui
        .button("Mixture of experts drives")
        .on_hover_text("one learner per third of the road, gated by their confidences")
        .clicked()
    {
        mixture_lap(studio);
    }
    if ui
        .button("Product of experts drives")
        .on_hover_text("GMR × GPR: the closed-form product of their Gaussians")
        .clicked()
    {
        product_lap(studio);
    }
    if ui
        .button("Learn a forward model")
        .on_hover_text("x' = f(x, u) by LWR from the teacher's drive: its error by horizon")
        .clicked()
    {
        forward_model(studio);
    }
    if ui.button("Clear the pairs").clicked() {
        studio.doc.edit(|c| {
            c.policies.teacher = PolicyData::default();
            c.policies.teacher_poses.clear();
            c.policies.aggregated = PolicyData::default();
            c.policies.aggregated_poses.clear();
        });
        studio.ui.policies.compared.clear();
        studio.ui.policies.rollout = None;
        studio.ui.policies.forward = None;
    }
    let p = &studio.doc.content().policies;
    ui.label(format!(
        "{} teacher pairs, {} labelled since",
        p.teacher.len(),
        p.aggregated.len()
    ));
    ui.separator();
    lesson(ui, studio);
}

/// DAgger's β schedule (undoable) and where the iterations stand.
fn dagger_schedule(ui: &mut egui::Ui, studio: &mut Studio) {
    let beta = studio.doc.content().policies.beta;
    let mut decay = match beta {
        BetaSchedule::Decay { p } => Some(p),
        BetaSchedule::ZeroAfterFirst => None,
    };
    ui.horizontal(|ui| {
        ui.label("DAgger β:");
        let mut zero = decay.is_none();
        if ui.radio_value(&mut zero, true, "0 after 1st").clicked() {
            decay = None;
        }
        if ui.radio_value(&mut zero, false, "p^(i-1)").clicked() && decay.is_none() {
            decay = Some(0.5);
        }
    });
    if let Some(p) = decay.as_mut() {
        ui.add(egui::Slider::new(p, 0.0..=1.0).text("p"));
    }
    let chosen = decay.map_or(BetaSchedule::ZeroAfterFirst, |p| BetaSchedule::Decay { p });
    if chosen != beta {
        studio
            .doc
            .edit_gesture("dagger beta", |c| c.policies.beta = chosen);
    }
    let done = studio
        .ui
        .policies
        .compared
        .iter()
        .filter(|c| c.method == "DAgger")
        .count();
    ui.label(format!(
        "DAgger: {done} iterations run; the next mixes the expert in with β = {:.2}",
        chosen.beta(done + 2)
    ));
}

/// The guided lesson: each step sets the studio up and says what to watch.
const LESSON: [(&str, &str); 7] = [
    ("Demonstrate", "The expert drives the sample road once. Its state–action pairs are the whole training set: lateral offset, heading error, curvature ahead → turn rate."),
    ("Clone", "Behavioural cloning: a regressor (LWR) fitted to the teacher's pairs, then driving alone. Watch where it leaves the road — the states there were never demonstrated."),
    ("Why it drifts", "The learner's error on the states it visited itself is many times its error on the teacher's states: the distribution shift (ALVINN's car leaving the road)."),
    ("DAgger", "Three DAgger iterations: the learner drives, the expert labels every state it visited, the data are aggregated, the learner retrained. Compare the curve with BC's at the same number of labels."),
    ("Confidence-based autonomy", "The learner drives while it is confident and asks for a demonstration where it is not; each lap it asks less."),
    ("Mixtures and models", "A mixture of three experts, each trained on a third of the road: gated by the experts' own confidences it leaves the road soon — an expert is sure of a state that looks the same elsewhere on the road — while gated by where the vehicle is it drives much further. A product of experts (GMR × GPR) combines two Gaussian policies in closed form. A forward model x' = f(x, u) learned from the teacher's drive: small error one step ahead, compounding over 40 steps, and larger on the learner's own lap."),
    ("Your turn", "Draw your own road (Draw road), drive it with the pointer, clone, and label the learner's states yourself."),
];

fn lesson(ui: &mut egui::Ui, studio: &mut Studio) {
    ui.heading("Lesson");
    let step = studio.ui.policies.lesson.min(LESSON.len() - 1);
    let (title, text) = LESSON[step];
    ui.label(egui::RichText::new(format!("{}. {title}", step + 1)).strong());
    ui.label(text);
    ui.horizontal(|ui| {
        if ui.button("Restart").clicked() {
            studio.ui.policies.lesson = 0;
            apply_lesson_step(studio, 0);
        }
        if step + 1 < LESSON.len() && ui.button("Next step").clicked() {
            studio.ui.policies.lesson = step + 1;
            apply_lesson_step(studio, step + 1);
        }
    });
}

/// Sets the studio up for a lesson step.
pub fn apply_lesson_step(studio: &mut Studio, step: usize) {
    match step {
        0 => {
            studio.doc.edit(|c| {
                c.policies = crate::session::PolicySettings::default().into();
            });
            studio.ui.policies.compared.clear();
            studio.ui.policies.rollout = None;
            expert_lap(studio);
        }
        1 | 2 => {
            if studio.ui.policies.rollout.is_none() {
                roll_out(studio, "BC");
            }
        }
        3 => {
            for _ in 0..3 {
                dagger_step(studio);
            }
        }
        4 => {
            for _ in 0..2 {
                cba_lap(studio);
            }
        }
        5 => {
            mixture_lap(studio);
            product_lap(studio);
            forward_model(studio);
        }
        _ => studio.ui.policies.tool = PolicyTool::DrawRoad,
    }
}

/// The road canvas: road, teacher trails, the learner's trail coloured by
/// confidence, the vehicle; drawing and steering with the pointer.
fn road_canvas(ui: &mut egui::Ui, studio: &mut Studio, task: &Task, height: f32) {
    let size = Vec2::new(ui.available_width(), (height * 0.98).max(100.0));
    let (response, painter) = ui.allocate_painter(size, Sense::click_and_drag());
    let rect = response.rect;
    painter.rect_filled(rect, 0.0, crate::theme::BACKGROUND);
    // Fit the road's box.
    let points = task.road.points();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in points {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let pad = task.road.width * 2.0;
    let span = ((hi[0] - lo[0]) + 2.0 * pad)
        .max((hi[1] - lo[1]) + 2.0 * pad)
        .max(1e-6);
    let scale = (rect.width().min(rect.height()) as f64 / span) as f32;
    let centre = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
    studio.ui.policies.frame = Some((rect.center(), centre, scale));
    studio.ui.policies.canvas_rect = Some([rect.min.x, rect.min.y, rect.max.x, rect.max.y]);
    let to_screen = |p: [f64; 2]| {
        rect.center()
            + Vec2::new(
                ((p[0] - centre[0]) as f32) * scale,
                -((p[1] - centre[1]) as f32) * scale,
            )
    };
    let to_world = |s: Pos2| {
        [
            centre[0] + f64::from((s.x - rect.center().x) / scale),
            centre[1] - f64::from((s.y - rect.center().y) / scale),
        ]
    };
    pointer(ui, studio, task, &response, &to_world);
    // The road: tarmac as a wide line, the centre dashed.
    let mut ring: Vec<Pos2> = points.iter().map(|p| to_screen(*p)).collect();
    if task.road.closed {
        if let Some(first) = ring.first().copied() {
            ring.push(first);
        }
    }
    painter.add(egui::Shape::line(
        ring.clone(),
        Stroke::new(task.road.width as f32 * scale, Color32::from_gray(215)),
    ));
    painter.add(egui::Shape::dashed_line(
        &ring,
        Stroke::new(1.0, Color32::from_gray(150)),
        6.0,
        6.0,
    ));
    let state = &studio.ui.policies;
    let teacher = &studio.doc.content().policies.teacher_poses;
    let trail: Vec<Pos2> = teacher.iter().map(|p| to_screen([p.x, p.y])).collect();
    for chunk in trail.chunks(400) {
        painter.add(egui::Shape::line(
            chunk.to_vec(),
            Stroke::new(1.5, Color32::from_rgb(90, 90, 90)),
        ));
    }
    if let Some((drive, _)) = &state.rollout {
        for (w, c) in drive.poses.windows(2).zip(&drive.confidences) {
            let colour = crate::paint::speed_colour(*c as f32);
            painter.line_segment(
                [to_screen([w[0].x, w[0].y]), to_screen([w[1].x, w[1].y])],
                Stroke::new(2.5, colour),
            );
        }
    }
    // A drive in progress: its trail and the vehicle.
    let drive_in_progress = |poses: &[Pose], pose: Option<Pose>, colour: Color32| {
        let trail: Vec<Pos2> = poses.iter().map(|p| to_screen([p.x, p.y])).collect();
        painter.add(egui::Shape::line(trail, Stroke::new(2.0, colour)));
        if let Some(pose) = pose {
            vehicle(&painter, to_screen([pose.x, pose.y]), pose.heading, colour);
        }
    };
    if let Some(d) = &state.driving {
        drive_in_progress(&d.poses, d.pose, Color32::from_rgb(30, 90, 200));
    }
    if let Some(l) = &state.labelling {
        let i = l.labels.len().min(l.poses.len().saturating_sub(1));
        if let Some(pose) = l.poses.get(i) {
            vehicle(
                &painter,
                to_screen([pose.x, pose.y]),
                pose.heading,
                Color32::from_rgb(200, 120, 0),
            );
        }
        painter.text(
            rect.left_top() + Vec2::new(8.0, 8.0),
            egui::Align2::LEFT_TOP,
            format!(
                "Hold the button and point where it should steer: {}/{} labelled",
                l.labels.len(),
                l.poses.len()
            ),
            egui::FontId::proportional(14.0),
            Color32::BLACK,
        );
    }
    if let Some(c) = &state.cba {
        drive_in_progress(&c.poses, c.pose, Color32::from_rgb(120, 60, 160));
        if c.waiting {
            painter.text(
                rect.left_top() + Vec2::new(8.0, 8.0),
                egui::Align2::LEFT_TOP,
                "The learner is unsure here: hold the button and point where it should go",
                egui::FontId::proportional(14.0),
                Color32::BLACK,
            );
        }
    }
    if !state.drawn_road.is_empty() {
        let line: Vec<Pos2> = state.drawn_road.iter().map(|p| to_screen(*p)).collect();
        painter.add(egui::Shape::line(line, Stroke::new(2.0, Color32::BLACK)));
    }
    if studio.ui.policies.driving.is_some()
        || studio.ui.policies.labelling.is_some()
        || studio.ui.policies.cba.is_some()
    {
        ui.ctx().request_repaint();
    }
}

fn vehicle(painter: &egui::Painter, at: Pos2, heading: f64, colour: Color32) {
    let (c, s) = (heading.cos() as f32, -(heading.sin() as f32));
    let forward = Vec2::new(c, s);
    let side = Vec2::new(-s, c);
    let tip = at + forward * 10.0;
    let left = at - forward * 6.0 + side * 5.0;
    let right = at - forward * 6.0 - side * 5.0;
    painter.add(egui::Shape::convex_polygon(
        vec![tip, left, right],
        colour,
        Stroke::new(1.0, Color32::BLACK),
    ));
}

fn pointer(
    ui: &egui::Ui,
    studio: &mut Studio,
    task: &Task,
    response: &egui::Response,
    to_world: &dyn Fn(Pos2) -> [f64; 2],
) {
    let hover = ui.input(|i| i.pointer.hover_pos());
    match studio.ui.policies.tool {
        PolicyTool::DrawRoad => {
            if response.drag_started_by(PointerButton::Primary) {
                if let Some(p) = ui.input(|i| i.pointer.press_origin()) {
                    studio.ui.policies.drawn_road = vec![to_world(p)];
                }
            }
            if response.dragged_by(PointerButton::Primary) {
                if let Some(p) = response.interact_pointer_pos() {
                    studio.ui.policies.drawn_road.push(to_world(p));
                }
            }
            if response.drag_stopped() {
                let drawn = std::mem::take(&mut studio.ui.policies.drawn_road);
                let closed = drawn.len() > 2 && {
                    let (a, b) = (drawn[0], drawn[drawn.len() - 1]);
                    (a[0] - b[0]).hypot(a[1] - b[1]) < 2.0 * task.road.width
                };
                match lfd_core::policy::Road::new(&drawn, task.road.width, closed) {
                    Ok(road) => {
                        studio.doc.edit(|c| {
                            c.policies.road = Some(road);
                            // States are relative to the road, but a new road is a new task.
                            c.policies.teacher = PolicyData::default();
                            c.policies.teacher_poses.clear();
                            c.policies.aggregated = PolicyData::default();
                            c.policies.aggregated_poses.clear();
                        });
                        studio.ui.policies.rollout = None;
                        studio.ui.policies.compared.clear();
                        studio.ui.policies.tool = PolicyTool::Steer;
                    }
                    Err(e) => {
                        studio.ui.notice =
                            Some(Notice::error(format!("that road cannot be driven: {e}")));
                    }
                }
            }
        }
        PolicyTool::Steer => {
            let frames_per_step = studio.doc.content().policies.frames_per_step.max(1);
            let lap = task.lap_steps();
            if let Some(d) = studio.ui.policies.driving.as_mut() {
                d.frames += 1;
                if d.frames >= frames_per_step {
                    d.frames = 0;
                    if let (Some(pose), Some(target)) = (d.pose, hover.map(to_world)) {
                        let omega = steering(task, pose, target);
                        let x = task.vehicle.observe(&task.road, pose);
                        d.states.push(x.to_vec());
                        d.actions.push(omega);
                        d.poses.push(pose);
                        d.last_turn_rate = omega;
                        d.pose = Some(task.vehicle.step(pose, omega));
                        d.steps += 1;
                    }
                }
                if d.steps >= lap {
                    stop_driving(studio);
                }
                return;
            }
            let held = ui.input(|i| i.pointer.primary_down()) && response.hovered();
            if studio.ui.policies.cba.is_some() {
                let pointer = if held { hover.map(to_world) } else { None };
                cba_frame(studio, task, pointer);
                return;
            }
            if let (Some(l), true) = (studio.ui.policies.labelling.as_mut(), held) {
                let i = l.labels.len();
                if let (Some(pose), Some(target)) = (l.poses.get(i), hover.map(to_world)) {
                    l.labels.push(steering(task, *pose, target));
                }
                if l.labels.len() >= l.poses.len() {
                    finish_labelling(studio);
                }
            }
        }
    }
}

/// The metrics table, the comparison plot and the visited states.
fn panels(ui: &mut egui::Ui, studio: &mut Studio, _task: &Task, height: f32) {
    let state = &studio.ui.policies;
    ui.heading("BC, DAgger, CBA and experts");
    egui::Grid::new("policy metrics")
        .striped(true)
        .show(ui, |ui| {
            for h in [
                "method",
                "labels",
                "lateral (m)",
                "on road (m)",
                "off road",
                "error own / teacher",
            ] {
                ui.label(egui::RichText::new(h).strong());
            }
            ui.end_row();
            for c in state.compared.iter().rev().take(8) {
                let m = &c.metrics;
                ui.label(c.method);
                ui.label(c.labels.to_string());
                ui.label(format!("{:.2}", m.mean_lateral_error));
                ui.label(format!(
                    "{:.0}{}",
                    m.distance_before_leaving,
                    if m.completed { " (lap)" } else { "" }
                ));
                ui.label(format!("{:.0} %", 100.0 * m.off_road_fraction));
                ui.label(format!(
                    "{:.2} / {:.2}",
                    m.error_on_own_states, m.error_on_teacher_states
                ));
                ui.end_row();
            }
        });
    if state.compared.is_empty() {
        ui.label(
            "No rollouts yet: let the expert (or yourself) drive a lap, then clone and roll out.",
        );
    }
    ui.add_space(8.0);
    let series = |method: &str| -> Vec<[f64; 2]> {
        state
            .compared
            .iter()
            .filter(|c| c.method == method)
            .map(|c| [c.labels as f64, c.metrics.mean_lateral_error])
            .collect()
    };
    let (bc, dagger, cba) = (series("BC"), series("DAgger"), series("CBA"));
    let (moe, moe_part, poe) = (series("MoE"), series("MoE (part)"), series("PoE"));
    // Room for the forward model's plot when it is shown.
    let plot_height = if state.forward.is_some() { 0.22 } else { 0.3 } * height;
    Plot::new("policy comparison")
        .height(plot_height.max(80.0))
        .legend(Legend::default())
        .x_axis_label("expert labels")
        .y_axis_label("mean lateral error (m)")
        .show(ui, |plot| {
            plot.points(Points::new("BC", PlotPoints::from(bc)).radius(5.0));
            plot.line(Line::new("DAgger", PlotPoints::from(dagger)));
            plot.line(Line::new("CBA", PlotPoints::from(cba)));
            plot.points(Points::new("MoE", PlotPoints::from(moe)).radius(5.0));
            plot.points(Points::new("MoE (part)", PlotPoints::from(moe_part)).radius(5.0));
            plot.points(Points::new("PoE", PlotPoints::from(poe)).radius(5.0));
        });
    // Where the learner went vs where the teacher showed.
    let teacher: Vec<[f64; 2]> = studio
        .doc
        .content()
        .policies
        .teacher
        .states
        .iter()
        .step_by(2)
        .map(|s| [s[0], s[1]])
        .collect();
    let learner: Vec<[f64; 2]> = state
        .rollout
        .as_ref()
        .map(|(d, _)| d.states.iter().map(|s| [s[0], s[1]]).collect())
        .unwrap_or_default();
    Plot::new("visited states")
        .height(plot_height.max(80.0))
        .legend(Legend::default())
        .x_axis_label("lateral offset (m)")
        .y_axis_label("heading error (rad)")
        .show(ui, |plot| {
            plot.points(
                Points::new("teacher's states", PlotPoints::from(teacher))
                    .color(Color32::from_gray(120))
                    .radius(1.5),
            );
            plot.points(
                Points::new("learner's states", PlotPoints::from(learner))
                    .color(Color32::from_rgb(200, 40, 40))
                    .radius(1.5),
            );
        });
    if let Some(forward) = &state.forward {
        // log₁₀: the learner's lap errs 10× more, both curves stay visible.
        let curve = |errors: &[f64]| -> Vec<[f64; 2]> {
            errors
                .iter()
                .enumerate()
                .map(|(h, e)| [(h + 1) as f64, e.max(1e-12).log10()])
                .collect()
        };
        ui.label(format!(
            "forward model x' = f(x, u): error {:.3} one step ahead, {:.3} at {FORWARD_HORIZON} steps",
            forward.on_teacher.first().copied().unwrap_or(f64::NAN),
            forward.on_teacher.last().copied().unwrap_or(f64::NAN),
        ));
        Plot::new("forward model")
            .height(plot_height.max(80.0))
            .legend(Legend::default())
            .x_axis_label("steps predicted ahead")
            .y_axis_label("log₁₀ prediction error")
            .show(ui, |plot| {
                plot.line(Line::new(
                    "on the teacher's drive",
                    PlotPoints::from(curve(&forward.on_teacher)),
                ));
                if let Some(on_learner) = &forward.on_learner {
                    plot.line(Line::new(
                        "on the learner's lap",
                        PlotPoints::from(curve(on_learner)),
                    ));
                }
            });
    }
}

/// What the status reports of the mode.
#[derive(Clone, Debug, Serialize)]
pub struct PolicyStatus {
    pub road_length: f64,
    pub teacher_pairs: usize,
    pub aggregated_pairs: usize,
    pub learner: &'static str,
    pub driving_steps: Option<usize>,
    pub labelling: Option<(usize, usize)>,
    /// A user-taught CBA lap: steps, requests, waiting for the user.
    pub cba: Option<(usize, usize, bool)>,
    pub compared: Vec<Compared>,
    pub forward: Option<ForwardErrors>,
    pub lesson: usize,
    pub fit_error: Option<String>,
    pub canvas_rect: Option<[f32; 4]>,
    pub road_closed: bool,
}

pub fn status(studio: &Studio) -> PolicyStatus {
    let p = &studio.doc.content().policies;
    let s = &studio.ui.policies;
    PolicyStatus {
        road_length: p.road().length(),
        teacher_pairs: p.teacher.len(),
        aggregated_pairs: p.aggregated.len(),
        learner: p.learner.label(),
        driving_steps: s.driving.as_ref().map(|d| d.steps),
        labelling: s
            .labelling
            .as_ref()
            .map(|l| (l.labels.len(), l.poses.len())),
        cba: s.cba.as_ref().map(|c| (c.steps, c.requests, c.waiting)),
        compared: s.compared.clone(),
        forward: s.forward.clone(),
        lesson: s.lesson,
        fit_error: studio.derived.policy.error().map(str::to_owned),
        canvas_rect: s.canvas_rect,
        road_closed: p.road().closed,
    }
}

/// The screen point of a world point on the last road canvas.
pub fn road_to_screen(studio: &Studio, p: [f64; 2]) -> Option<Pos2> {
    let (c, centre, scale) = studio.ui.policies.frame?;
    Some(
        c + Vec2::new(
            ((p[0] - centre[0]) as f32) * scale,
            -((p[1] - centre[1]) as f32) * scale,
        ),
    )
}
