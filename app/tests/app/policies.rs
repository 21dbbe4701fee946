//! The Policies mode through the UI (kittest): the scripted expert
//! demonstrates, the clone leaves the road, DAgger and CBA keep it on,
//! at comparable numbers of labels; a person drives with the pointer and
//! labels the learner's states for two DAgger iterations; a road is drawn;
//! the session keeps the pairs; the mode's snapshot.
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

use egui::{Pos2, Vec2};
use egui_kittest::Harness;
use lfd_studio::modes::policies::PolicyTool;
use lfd_studio::modes::policies::{self, road_to_screen};
use lfd_studio::{Session, Studio, View};

fn harness() -> Harness<'static, Studio> {
    crate::support::harness_on(
        Session::default(),
        Vec2::new(1200.0, 760.0),
        View::Policies,
        2,
    )
}

#[test]
fn the_lesson_shows_bc_drifting_and_dagger_and_cba_staying_on_the_road() {
    let mut h = harness();
    for step in 0..5 {
        policies::state_mut(h.state_mut()).unwrap().lesson = step;
        policies::apply_lesson_step(h.state_mut(), step);
        h.run_steps(2);
    }
    let status = h.state().status().policies.unwrap();
    assert!(status.fit_error.is_none(), "{status:?}");
    let bc = status.compared.iter().find(|c| c.method == "BC").unwrap();
    let dagger: Vec<_> = status
        .compared
        .iter()
        .filter(|c| c.method == "DAgger")
        .collect();
    let cba: Vec<_> = status
        .compared
        .iter()
        .filter(|c| c.method == "CBA")
        .collect();
    assert_eq!(dagger.len(), 3);
    assert_eq!(cba.len(), 2);
    assert!(bc.metrics.left_road, "the clone stays on the road: {bc:?}");
    assert!(bc.metrics.error_on_own_states > 2.0 * bc.metrics.error_on_teacher_states);
    let last = dagger.last().unwrap();
    assert!(last.metrics.completed, "{last:?}");
    assert!(last.metrics.mean_lateral_error < bc.metrics.mean_lateral_error);
    assert!(cba.last().unwrap().metrics.completed, "{:?}", cba.last());
    // CBA (after DAgger here) asks only where it is unsure: its two laps
    // added fewer labels than one DAgger iteration, which labels a lap.
    let cba_added = cba.last().unwrap().labels - last.labels;
    let dagger_added = dagger[2].labels - dagger[1].labels;
    assert!(cba_added < dagger_added, "{cba_added} vs {dagger_added}");
    // The session keeps the pairs and the learner.
    let saved = Session::from_json(&h.state().session().to_json()).unwrap();
    assert_eq!(saved.content.policies, h.state().content().policies);
}

#[test]
fn sessions_keep_the_fitted_policy_and_links_leave_it_out() {
    let mut studio = Studio::new(Session::default());
    policies::expert_lap(&mut studio);
    let fitted = policies::fitted(&mut studio).unwrap().clone();
    let session = studio.session();
    assert_eq!(session.policy.as_ref().unwrap().driver, fitted);
    let text = session.to_json();
    // Opened, the saved fit is the learner's fit — not a refit: a file
    // whose saved policy was changed by hand (its bandwidth halved) is
    // used as it is, as long as it was fitted on as many pairs.
    let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
    let bandwidth = &mut value["policy"]["driver"]["policy"]["bandwidth"];
    assert_eq!(bandwidth.as_f64(), Some(0.5), "the default learner is LWR");
    *bandwidth = 0.25.into();
    let mut opened = Studio::new(Session::default());
    assert!(opened.open_session_text("saved.json", &value.to_string()));
    let used = policies::fitted(&mut opened).unwrap();
    assert!(
        matches!(used.policy, lfd_core::policy::Policy::Lwr { bandwidth, .. } if bandwidth == 0.25)
    );
    // Saved for other pairs (one more labelled pair): refitted.
    let mut other = value.clone();
    other["policy"]["aggregated_pairs"] = 1.into();
    let mut opened = Studio::new(Session::default());
    assert!(opened.open_session_text("saved.json", &other.to_string()));
    assert_eq!(policies::fitted(&mut opened).unwrap(), &fitted);
    // Bad saved policies are refused whole, the session unchanged.
    let mut bad = value.clone();
    bad["policy"]["driver"]["policy"]["actions"] = serde_json::json!([1.0]);
    let before = opened.content().clone();
    assert!(!opened.open_session_text("bad.json", &bad.to_string()));
    assert_eq!(opened.content(), &before);
    let mut wrong_kind = value.clone();
    wrong_kind["policy"]["driver"]["discrete"] = true.into();
    assert!(Session::from_json(&wrong_kind.to_string()).is_err());
    // A version 2 file (no policy) still opens and refits.
    value["version"] = 2.into();
    value.as_object_mut().unwrap().remove("policy");
    let mut old = Studio::new(Session::default());
    assert!(old.open_session_text("v2.json", &value.to_string()));
    assert_eq!(policies::fitted(&mut old).unwrap(), &fitted);
    // A link carries the pairs, not the fit.
    let link = studio.share_link(None).unwrap();
    let shared = lfd_studio::share::from_fragment(&link).unwrap().unwrap();
    assert!(shared.policy.is_none());
    assert_eq!(shared.content.policies, studio.content().policies);
}

#[test]
fn a_person_drives_with_the_pointer_and_labels_two_dagger_iterations() {
    let mut h = harness();
    policies::start_driving(h.state_mut());
    // Point ahead of the vehicle along the road (it starts heading along
    // the road at arc length 0): hover 30 m ahead of it, frame by frame.
    let task = h.state().content().policies.task();
    for _ in 0..120 {
        let pose = policies::state(h.state())
            .unwrap()
            .driving
            .as_ref()
            .unwrap()
            .pose
            .unwrap();
        let s = task.road.project([pose.x, pose.y]).s;
        let ahead = task.road.point_at(s + 8.0);
        let at = road_to_screen(h.state(), ahead).unwrap_or(Pos2::new(400.0, 300.0));
        h.hover_at(at);
        h.step();
    }
    policies::stop_driving(h.state_mut());
    h.run_steps(1);
    let status = h.state().status().policies.unwrap();
    // 120 frames at 2 frames per step.
    assert_eq!(status.teacher_pairs, 60, "{status:?}");
    policies::roll_out(h.state_mut(), "BC");
    for iteration in 0..2 {
        policies::start_labelling(h.state_mut());
        let total = policies::state(h.state())
            .unwrap()
            .labelling
            .as_ref()
            .unwrap()
            .poses
            .len();
        assert!(total > 0);
        // Hold the button down, pointing ahead of each shown state.
        let first = policies::state(h.state())
            .unwrap()
            .labelling
            .as_ref()
            .unwrap()
            .poses[0];
        let at = road_to_screen(h.state(), [first.x, first.y]).unwrap() + Vec2::new(5.0, 0.0);
        h.drag_at(at);
        for _ in 0..total + 2 {
            let labelling = policies::state(h.state()).unwrap().labelling.clone();
            if let Some(l) = labelling {
                let pose = l.poses[l.labels.len().min(l.poses.len() - 1)];
                let s = task.road.project([pose.x, pose.y]).s;
                let ahead = task.road.point_at(s + 8.0);
                h.hover_at(road_to_screen(h.state(), ahead).unwrap());
            }
            h.step();
        }
        h.drop_at(at);
        h.step();
        let status = h.state().status().policies.unwrap();
        assert!(
            status.labelling.is_none(),
            "iteration {iteration}: {status:?}"
        );
        assert!(
            status.aggregated_pairs >= (iteration + 1) * total.min(10),
            "{status:?}"
        );
    }
    let status = h.state().status().policies.unwrap();
    assert_eq!(
        status
            .compared
            .iter()
            .filter(|c| c.method == "DAgger (you)")
            .count(),
        2
    );
}

#[test]
fn a_drawn_road_replaces_the_track_and_a_bad_one_changes_nothing() {
    let mut h = harness();
    policies::state_mut(h.state_mut()).unwrap().tool = PolicyTool::DrawRoad;
    h.run_steps(1);
    let before = h.state().content().policies.clone();
    // A loop of points on screen (a closed road).
    let centre = Pos2::new(380.0, 380.0);
    let loop_points: Vec<Pos2> = (0..=60)
        .map(|i| {
            let a = std::f32::consts::TAU * i as f32 / 60.0;
            centre + Vec2::new(220.0 * a.cos(), 150.0 * a.sin())
        })
        .collect();
    h.drag_at(loop_points[0]);
    h.step();
    for p in &loop_points[1..] {
        h.hover_at(*p);
        h.step();
    }
    h.drop_at(*loop_points.last().unwrap());
    h.run_steps(2);
    let road = h
        .state()
        .content()
        .policies
        .road
        .clone()
        .expect("a road was drawn");
    assert!(road.closed);
    assert_ne!(Some(road), before.road);
    // A scribble that crosses itself is refused with the reason.
    policies::state_mut(h.state_mut()).unwrap().tool = PolicyTool::DrawRoad;
    let current = h.state().content().policies.clone();
    // A bow tie inside the road canvas.
    let [x0, y0, x1, y1] = policies::state(h.state()).unwrap().canvas_rect.unwrap();
    let at = |u: f32, v: f32| Pos2::new(x0 + u * (x1 - x0), y0 + v * (y1 - y0));
    let scribble = [at(0.3, 0.3), at(0.7, 0.7), at(0.7, 0.3), at(0.3, 0.7)];
    h.drag_at(scribble[0]);
    h.step();
    for p in &scribble[1..] {
        for k in 1..=10 {
            h.hover_at(*p + Vec2::new(k as f32 * 0.1, 0.0));
            h.step();
        }
    }
    h.drop_at(scribble[3]);
    h.run_steps(2);
    assert_eq!(h.state().content().policies, current);
    let notice = h.state().status().notice.unwrap_or_default();
    assert!(notice.contains("crosses itself"), "{notice}");
}

#[test]
fn policies_mode_snapshot() {
    let mut studio = lfd_studio::render::headless_studio(Session::default());
    studio.show_view(View::Policies);
    for step in 0..4 {
        policies::apply_lesson_step(&mut studio, step);
    }
    let mut harness = lfd_studio::render::view_harness(studio, View::Policies, [1000.0, 640.0]);
    harness.run_steps(4);
    harness.snapshot("policies_lesson");
    // The sixth step: the mixtures' and the product's rows, the forward
    // model's error by horizon.
    policies::apply_lesson_step(harness.state_mut(), 4);
    policies::apply_lesson_step(harness.state_mut(), 5);
    harness.set_size(egui::Vec2::new(1000.0, 900.0));
    harness.run_steps(4);
    harness.snapshot("policies_experts");
}

#[test]
fn a_person_teaches_a_cba_lap_where_the_learner_is_unsure() {
    let mut h = harness();
    policies::expert_lap(h.state_mut());
    h.state_mut().edit(|c| c.policies.frames_per_step = 1);
    policies::start_cba_with_user(h.state_mut());
    h.run_steps(1);
    let task = h.state().content().policies.task();
    let ahead_of = |h: &Harness<'static, Studio>| {
        let pose = policies::state(h.state())
            .unwrap()
            .cba
            .as_ref()
            .and_then(|c| c.pose)?;
        let s = task.road.project([pose.x, pose.y]).s;
        road_to_screen(h.state(), task.road.point_at(s + 8.0))
    };
    let start = ahead_of(&h).unwrap();
    h.drag_at(start);
    let mut frames = 0;
    while policies::state(h.state()).unwrap().cba.is_some() && frames < 3000 {
        if let Some(at) = ahead_of(&h) {
            h.hover_at(at);
        }
        h.step();
        frames += 1;
    }
    h.drop_at(start);
    h.step();
    let status = h.state().status().policies.unwrap();
    assert!(status.cba.is_none(), "the lap ended: {status:?}");
    let taught = status
        .compared
        .iter()
        .find(|c| c.method == "CBA (you)")
        .unwrap();
    // It asked, each answer became a pair, and the learner was refitted on them.
    assert!(status.aggregated_pairs > 0, "{status:?}");
    assert_eq!(
        taught.labels,
        status.teacher_pairs + status.aggregated_pairs
    );
    println!(
        "CBA with the user: {} requests in a lap ({frames} frames); the learner alone then: {:?}",
        status.aggregated_pairs, taught.metrics
    );
}

#[test]
fn mixtures_products_and_a_forward_model_from_the_panel() {
    let mut h = harness();
    // The lesson through DAgger and CBA, then its sixth step: both
    // mixtures, the product, the forward model.
    for step in 0..=5 {
        policies::apply_lesson_step(h.state_mut(), step);
        h.run_steps(1);
    }
    let status = h.state().status().policies.unwrap();
    let row = |method: &str| {
        status
            .compared
            .iter()
            .find(|c| c.method == method)
            .unwrap_or_else(|| panic!("no {method} row"))
            .clone()
    };
    let labels = status.teacher_pairs + status.aggregated_pairs;
    let (by_confidence, by_part, product) = (row("MoE"), row("MoE (part)"), row("PoE"));
    for c in [&by_confidence, &by_part, &product] {
        assert_eq!(c.labels, labels, "{c:?}");
        assert!(c.metrics.mean_lateral_error.is_finite(), "{c:?}");
    }
    // The lesson's point: confidence gates pick an expert that is sure of
    // a state that looks alike elsewhere on the road; a gate that knows
    // where the vehicle is keeps it on the road further.
    assert!(
        by_part.metrics.distance_before_leaving > by_confidence.metrics.distance_before_leaving,
        "{by_part:?} vs {by_confidence:?}"
    );
    // The forward model: its error compounds with the horizon, and it is
    // larger on the learner's own lap than on the drive it learned from.
    let forward = status.forward.unwrap();
    let teacher = &forward.on_teacher;
    let learner = forward.on_learner.unwrap();
    assert_eq!(teacher.len(), policies::FORWARD_HORIZON);
    assert!(teacher[teacher.len() - 1] > 5.0 * teacher[0], "{teacher:?}");
    assert!(learner[0] > 2.0 * teacher[0], "{learner:?} vs {teacher:?}");
    eprintln!(
        "MoE {:.1} m, MoE (part) {:.1} m, PoE {:.1} m; forward error 1 step {:.3} → {} steps {:.3} (learner's lap {:.3} → {:.3})",
        by_confidence.metrics.distance_before_leaving,
        by_part.metrics.distance_before_leaving,
        product.metrics.distance_before_leaving,
        teacher[0],
        teacher.len(),
        teacher[teacher.len() - 1],
        learner[0],
        learner[learner.len() - 1]
    );
}
