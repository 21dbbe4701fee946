//! Drives the whole studio through the kittest harness as a user would: drag
//! strokes on the canvas, watch the live fit, undo/redo, load files.
#![allow(clippy::unwrap_used)]

use egui::{Pos2, Vec2};
use egui_kittest::Harness;
use lfd_studio::{Session, Studio, View};

const SIZE: Vec2 = Vec2::new(1000.0, 700.0);

fn harness(session: Session) -> Harness<'static, Studio> {
    let mut studio = Studio::new(session);
    studio.show_hud = false;
    let mut h = Harness::builder()
        .with_size(SIZE)
        .build_ui_state(|ui, studio: &mut Studio| studio.ui(ui), studio);
    h.run_steps(2);
    h
}

/// A wave across the canvas (the central panel is right of the 250-pt controls).
fn wave(dy: f32) -> Vec<Pos2> {
    (0..=24)
        .map(|i| {
            let s = i as f32 / 24.0;
            Pos2::new(
                420.0 + 420.0 * s,
                380.0 + dy - 90.0 * (std::f32::consts::TAU * s).sin(),
            )
        })
        .collect()
}

/// Drags through `points`; returns whether a preview fit ran mid-stroke.
fn draw(h: &mut Harness<'static, Studio>, points: &[Pos2]) -> bool {
    h.drag_at(points[0]);
    h.step();
    let mut previewed = false;
    for (i, p) in points.iter().enumerate().skip(1) {
        h.hover_at(*p);
        h.step();
        if i == points.len() / 2 {
            previewed = h.state().fitter.kind == Some(lfd_studio::fit::FitKind::Preview);
        }
    }
    h.drop_at(*points.last().unwrap());
    h.step();
    h.step();
    previewed
}

/// Presses at `from`, moves to `to` in `steps` steps, releases.
fn drag_straight(h: &mut Harness<'static, Studio>, from: Pos2, to: Pos2, steps: usize) {
    h.drag_at(from);
    h.step();
    for k in 1..=steps {
        h.hover_at(from + (to - from) * (k as f32 / steps as f32));
        h.step();
    }
    h.drop_at(to);
    h.step();
}

#[test]
fn drawing_strokes_fits_live_and_the_tube_follows_the_pen() {
    let mut h = harness(Session::default());
    assert!(h.state().fitter.output.is_none());
    let previewed = draw(&mut h, &wave(0.0));
    assert!(
        previewed,
        "a preview fit runs while the first stroke is drawn"
    );
    draw(&mut h, &wave(-15.0));
    draw(&mut h, &wave(15.0));
    let studio = h.state();
    assert_eq!(studio.session.demos.len(), 3);
    let out = studio.fitter.output.as_ref().unwrap();
    assert_eq!(studio.fitter.kind, Some(lfd_studio::fit::FitKind::Full));
    assert_eq!(out.gmm.model.k(), studio.session.params.k);
    assert!(out.gmm.log_likelihood.is_finite());
    // The GMR mean runs from the strokes' start to their end (world units).
    let middle = studio.session.demos[0].strokes()[0].clone();
    let start = middle.point(0);
    let end = middle.point(middle.len() - 1);
    let first = out.regression.mean(0);
    let last = out.regression.mean(out.regression.len() - 1);
    let dist = |a: &[f64], b: &[f64]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    let extent = dist(start, end);
    assert!(extent > 100.0, "the stroke spans the canvas ({extent})");
    assert!(
        dist(first, start) < 0.1 * extent,
        "GMR starts at the strokes' start"
    );
    assert!(
        dist(last, end) < 0.1 * extent,
        "GMR ends at the strokes' end"
    );
    println!("native refit (3 demos): {}", studio.status_json());
}

#[test]
fn undo_redo_delete_clear() {
    let mut h = harness(Session::default());
    draw(&mut h, &wave(0.0));
    draw(&mut h, &wave(20.0));
    let s = h.state_mut();
    assert_eq!(s.session.demos.len(), 2);
    s.undo();
    assert_eq!(s.session.demos.len(), 1);
    s.redo();
    assert_eq!(s.session.demos.len(), 2);
    s.delete_demo(0);
    assert_eq!(s.session.demos.len(), 1);
    s.clear();
    assert!(s.session.demos.is_empty());
    assert!(s.fitter.output.is_none());
    s.undo();
    assert_eq!(s.session.demos.len(), 1, "clear is undoable");
}

#[test]
fn multi_stroke_demos_collect_strokes_until_next_demo() {
    let mut h = harness(Session::default());
    h.state_mut().session.view.stroke_is_demo = false;
    draw(&mut h, &wave(0.0));
    draw(&mut h, &wave(40.0));
    assert_eq!(h.state().session.demos.len(), 1);
    assert_eq!(h.state().session.demos[0].strokes().len(), 2);
    h.key_press(egui::Key::N);
    h.step();
    draw(&mut h, &wave(-40.0));
    assert_eq!(h.state().session.demos.len(), 2);
}

#[test]
fn sessions_round_trip_and_bad_files_change_nothing() {
    let mut h = harness(Session::sample());
    let s = h.state_mut();
    let saved = s.session.to_json();
    let generation = s.generation;
    for bad in [
        "not json",
        r#"{"format":"something-else","version":1}"#,
        r#"{"format":"lfd-studio-session","version":2}"#,
        r#"{"format":"lfd-studio-session","version":1,"demos":[{"strokes":[]}]}"#,
        r#"{"format":"lfd-studio-session","version":1,"demos":[{"strokes":[{"dim":2,"t":[0,1],"pos":[0,0,1e400,1]}]}]}"#,
        r#"{"format":"lfd-studio-session","version":1,"params":{"k":0}}"#,
    ] {
        assert!(!s.open_session_text("bad.json", bad), "{bad}");
        assert!(s.notice.as_ref().unwrap().is_error);
        assert_eq!(
            s.session.to_json(),
            saved,
            "the current session is untouched"
        );
        assert_eq!(s.generation, generation);
    }
    assert!(s.open_session_text("good.json", &saved));
    assert_eq!(s.session.demos.len(), 5);
    // CSV out and back in.
    let csv = s.session.export_csv().unwrap();
    assert!(s.import_csv_text("demos.csv", &csv));
    assert_eq!(s.session.demos.len(), 5);
    assert!(!s.import_csv_text("bad.csv", "demo,stroke,t,x,y\n0,0,zero,1,2\n"));
    assert_eq!(s.session.demos.len(), 5);
}

#[test]
fn one_sample_demos_are_kept_but_not_fitted() {
    let mut h = harness(Session::default());
    let s = h.state_mut();
    s.add_stroke(lfd_core::trajectory::Stroke::new(2, vec![0.0], vec![10.0, 10.0]).unwrap());
    assert_eq!(s.session.demos.len(), 1);
    assert!(s.fitter.output.is_none());
    assert!(s.notice.as_ref().unwrap().text.contains("single sample"));
}

#[test]
fn parameters_change_the_fit() {
    let mut h = harness(Session::sample());
    let s = h.state_mut();
    assert_eq!(s.fitter.model().unwrap().k(), 6);
    s.session.params.k = 3;
    s.refit();
    assert_eq!(s.fitter.model().unwrap().k(), 3);
    s.session.params.choose_k_by_bic = true;
    s.refit();
    assert!(!s.fitter.bic_scores.is_empty());
    let best = s
        .fitter
        .bic_scores
        .iter()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap()
        .0;
    assert_eq!(s.fitter.model().unwrap().k(), best);
    s.start_em_teach();
    let teach = s.teach.as_ref().unwrap();
    assert_eq!(teach.fit.snapshots.len(), teach.fit.iterations + 1);
}

#[test]
fn dragging_the_dmp_goal_moves_the_rollout_end() {
    let mut h = harness(Session::sample());
    h.key_press(egui::Key::Num2);
    h.step();
    h.step();
    assert_eq!(
        h.state().session.models.kind,
        lfd_studio::session::ModelKind::Dmp
    );
    assert_eq!(h.state().session.view.view, View::Model);
    let status: serde_json::Value = serde_json::from_str(&h.state().status_json()).unwrap();
    let goal = status["dmp_goal_screen"].as_array().unwrap();
    let from = Pos2::new(
        goal[0].as_f64().unwrap() as f32,
        goal[1].as_f64().unwrap() as f32,
    );
    let to = from + Vec2::new(-80.0, 60.0);
    let demos_before = h.state().session.demos.len();
    drag_straight(&mut h, from, to, 8);
    h.step();
    let s = h.state();
    assert_eq!(
        s.session.demos.len(),
        demos_before,
        "dragging a handle draws no demo"
    );
    let goal = s.session.models.dmp_goal.expect("the goal moved");
    let end = s
        .fitter
        .models
        .as_ref()
        .unwrap()
        .reproduction(lfd_studio::session::ModelKind::Dmp)
        .unwrap();
    let end = end.point(end.len() - 1);
    // Within one world unit of a 320-unit drawing: the rollout settles there.
    assert!(
        ((end[0] - goal[0]).powi(2) + (end[1] - goal[1]).powi(2)).sqrt() < 1.0,
        "rollout ends at {end:?}, goal {goal:?}"
    );
    let screen: serde_json::Value = serde_json::from_str(&s.status_json()).unwrap();
    let g = screen["dmp_goal_screen"].as_array().unwrap();
    assert!(
        (g[0].as_f64().unwrap() as f32 - to.x).abs() < 2.0
            && (g[1].as_f64().unwrap() as f32 - to.y).abs() < 2.0
    );
}

/// The sample session with the ProMP selected and shown.
fn promp_harness() -> Harness<'static, Studio> {
    let mut h = harness(Session::sample());
    h.state_mut()
        .select_model(lfd_studio::session::ModelKind::ProMp);
    h.run_steps(2);
    h
}

/// The ProMP's current (conditioned) mean trajectory.
fn promp_mean(h: &Harness<'static, Studio>) -> lfd_core::trajectory::Stroke {
    let models = h.state().fitter.models.as_ref().unwrap();
    models.promp_trajectory.as_ref().unwrap().mean.clone()
}

#[test]
fn promp_via_points_by_clicking() {
    let mut h = promp_harness();
    let t = promp_mean(&h);
    let p = t.point(t.len() / 3);
    // A via-point 8 world units off the mean (within the demos' spread).
    let target = [p[0], p[1] + 8.0];
    let status: serde_json::Value = serde_json::from_str(&h.state().status_json()).unwrap();
    assert_eq!(status["via_points"], 0);
    // Click on the canvas (press and release in place) at the target.
    let at = h.state().world_to_screen(target).unwrap();
    h.drag_at(at);
    h.step();
    h.drop_at(at);
    h.step();
    h.step();
    let s = h.state();
    assert_eq!(s.session.models.via_points.len(), 1);
    let via = s.session.models.via_points[0];
    assert!((via.phase - 1.0 / 3.0).abs() < 0.05, "phase {}", via.phase);
    let traj = s
        .fitter
        .models
        .as_ref()
        .unwrap()
        .promp_trajectory
        .as_ref()
        .unwrap();
    let i = (via.phase * (traj.mean.len() - 1) as f64).round() as usize;
    let q = traj.mean.point(i);
    assert!(
        ((q[0] - target[0]).powi(2) + (q[1] - target[1]).powi(2)).sqrt() < 3.0,
        "mean {q:?} vs via {target:?}"
    );
}

#[test]
fn comparison_has_metrics_for_every_model() {
    let mut h = harness(Session::sample());
    assert!(
        h.state().fitter.models.is_none(),
        "models are fitted only for the views that show them"
    );
    h.state_mut().session.view.view = View::Compare;
    h.run_steps(2);
    let models = h.state().fitter.models.as_ref().unwrap();
    assert_eq!(models.metrics.len(), 4);
    for (kind, m) in &models.metrics {
        let m = m.as_ref().unwrap_or_else(|e| panic!("{kind:?}: {e}"));
        assert!(
            m.rmse.is_finite()
                && m.dtw.is_finite()
                && m.final_error.is_finite()
                && m.jerk.is_finite()
        );
        assert!(
            m.rmse < 40.0,
            "{kind:?} reproduces the mean demo (RMSE {})",
            m.rmse
        );
    }
}

#[test]
fn promp_via_point_drag_and_remove() {
    let mut h = promp_harness();
    let mean = promp_mean(&h);
    let p = mean.point(mean.len() / 2);
    h.state_mut().add_via_point([p[0], p[1] + 5.0]);
    h.run_steps(2);
    // Drag it 10 points down on screen.
    let from = h
        .state()
        .world_to_screen(h.state().session.models.via_points[0].position)
        .unwrap();
    let to = from + Vec2::new(0.0, 10.0);
    drag_straight(&mut h, from, to, 5);
    let moved = h
        .state()
        .world_to_screen(h.state().session.models.via_points[0].position)
        .unwrap();
    assert!(
        (moved - to).length() < 1.5,
        "the via-point follows the pointer: {moved:?} vs {to:?}"
    );
    assert_eq!(
        h.state().session.demos.len(),
        5,
        "dragging a via-point draws nothing"
    );
    // The conditioned mean follows it.
    let via = h.state().session.models.via_points[0];
    let traj = promp_mean(&h);
    let q = traj.point((via.phase * (traj.len() - 1) as f64).round() as usize);
    assert!(((q[0] - via.position[0]).powi(2) + (q[1] - via.position[1]).powi(2)).sqrt() < 3.0);
    // Right-click removes it.
    h.event(egui::Event::PointerButton {
        pos: moved,
        button: egui::PointerButton::Secondary,
        pressed: true,
        modifiers: egui::Modifiers::NONE,
    });
    h.step();
    h.event(egui::Event::PointerButton {
        pos: moved,
        button: egui::PointerButton::Secondary,
        pressed: false,
        modifiers: egui::Modifiers::NONE,
    });
    h.step();
    h.step();
    assert!(h.state().session.models.via_points.is_empty());
}
