//! Drives the whole studio through the kittest harness as a user would: drag
//! strokes on the canvas, watch the live fit, undo/redo, load files.
#![allow(clippy::unwrap_used)]

use egui::{Pos2, Vec2};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use lfd_studio::models::{DmpSettings, ModelId, ProMpSettings, ViaPointSetting, MODELS};
use lfd_studio::{Session, Studio, View};

const SIZE: Vec2 = Vec2::new(1000.0, 700.0);

fn harness(session: Session) -> Harness<'static, Studio> {
    crate::support::harness(session, SIZE, 2)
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
            previewed = h.state().derived.fitter.kind == Some(lfd_studio::fit::FitKind::Preview);
        }
    }
    h.drop_at(*points.last().unwrap());
    // One frame: the pen-up's full refit happens within it.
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
    assert!(h.state().derived.fitter.output.is_none());
    let previewed = draw(&mut h, &wave(0.0));
    assert!(
        previewed,
        "a preview fit runs while the first stroke is drawn"
    );
    draw(&mut h, &wave(-15.0));
    draw(&mut h, &wave(15.0));
    let studio = h.state();
    assert_eq!(studio.content().demos.len(), 3);
    let out = studio.derived.fitter.output.as_ref().unwrap();
    assert_eq!(
        studio.derived.fitter.kind,
        Some(lfd_studio::fit::FitKind::Full)
    );
    assert_eq!(out.gmm.model.k(), studio.content().params.k);
    assert!(out.gmm.log_likelihood.is_finite());
    // The frame that took the pen-up shows the full fit of the new demos,
    // not the last preview: the same as a studio opened on them.
    let fresh = Studio::new(studio.session());
    let fresh_ll = fresh
        .derived
        .fitter
        .output
        .as_ref()
        .unwrap()
        .gmm
        .log_likelihood;
    assert_eq!(out.gmm.log_likelihood, fresh_ll);
    // The GMR mean runs from the strokes' start to their end (world units).
    let middle = studio.content().demos[0].strokes()[0].clone();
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
    println!("native refit (3 demos): {}", studio.status().to_json());
}

#[test]
fn undo_redo_delete_clear() {
    let mut h = harness(Session::default());
    draw(&mut h, &wave(0.0));
    draw(&mut h, &wave(20.0));
    let s = h.state_mut();
    assert_eq!(s.content().demos.len(), 2);
    s.undo();
    assert_eq!(s.content().demos.len(), 1);
    s.redo();
    assert_eq!(s.content().demos.len(), 2);
    s.delete_demo(0);
    assert_eq!(s.content().demos.len(), 1);
    s.clear();
    s.update_derived();
    assert!(s.content().demos.is_empty());
    assert!(s.derived.fitter.output.is_none());
    s.undo();
    assert_eq!(s.content().demos.len(), 1, "clear is undoable");
}

#[test]
fn multi_stroke_demos_collect_strokes_until_next_demo() {
    let mut h = harness(Session::default());
    h.state_mut().ui.view.stroke_is_demo = false;
    draw(&mut h, &wave(0.0));
    draw(&mut h, &wave(40.0));
    assert_eq!(h.state().content().demos.len(), 1);
    assert_eq!(h.state().content().demos[0].strokes().len(), 2);
    h.key_press(egui::Key::N);
    h.step();
    draw(&mut h, &wave(-40.0));
    assert_eq!(h.state().content().demos.len(), 2);
}

fn press_undo(h: &mut Harness<'static, Studio>) {
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(2);
}

/// Undo restores the whole previous content — demos and every parameter —
/// after Open, Clear (the toolbar button) and CSV import, through the UI.
#[test]
fn undo_after_open_clear_and_import_restores_the_previous_session_exactly() {
    let mut h = harness(Session::default());
    draw(&mut h, &wave(0.0));
    draw(&mut h, &wave(25.0));
    h.state_mut().edit(|c| {
        c.params.k = 4;
        c.params.band = 7;
        c.models.kind = ModelId::ProMp;
    });
    h.run_steps(2);
    let before = h.state().content().clone();
    // Open: another session with other demos and other parameters.
    let mut other = Session::sample();
    other.content.params.k = 9;
    other.content.params.resample = 150;
    other.content.arm.ilc_trials = 4;
    assert!(h
        .state_mut()
        .open_session_text("other.json", &other.to_json()));
    h.run_steps(2);
    assert_eq!(h.state().content(), &other.content);
    press_undo(&mut h);
    assert_eq!(h.state().content(), &before, "undo after Open");
    // Clear through the toolbar, then the Undo button.
    h.get_by_label("Clear").click();
    h.run_steps(2);
    assert!(h.state().content().demos.is_empty());
    h.get_by_label("Undo").click();
    h.run_steps(2);
    assert_eq!(h.state().content(), &before, "undo after Clear");
    // CSV import replaces the demos only; undo brings them back.
    let csv = Session::sample().content.export_csv().unwrap();
    assert!(h.state_mut().import_csv_text("demos.csv", &csv));
    h.run_steps(2);
    assert_eq!(h.state().content().demos.len(), 5);
    assert_eq!(h.state().content().params, before.params);
    press_undo(&mut h);
    assert_eq!(h.state().content(), &before, "undo after CSV import");
    // And redo goes forward again.
    h.key_press_modifiers(
        egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
        egui::Key::Z,
    );
    h.run_steps(2);
    assert_eq!(h.state().content().demos.len(), 5);
}

#[test]
fn sessions_round_trip_and_bad_files_change_nothing() {
    let mut h = harness(Session::sample());
    let s = h.state_mut();
    let saved = s.session().to_json();
    let revision = s.doc.revision();
    for bad in [
        "not json",
        r#"{"format":"something-else","version":1}"#,
        r#"{"format":"lfd-studio-session","version":4}"#,
        r#"{"format":"lfd-studio-session","version":2,"demos":[{"strokes":[]}]}"#,
        r#"{"format":"lfd-studio-session","version":2,"demos":[{"strokes":[{"dim":2,"t":[0,1],"pos":[0,0,1e400,1]}]}]}"#,
        r#"{"format":"lfd-studio-session","version":2,"params":{"k":0}}"#,
        r#"{"format":"lfd-studio-session","version":2,"models":{"kind":"nonsense"}}"#,
        r#"{"format":"lfd-studio-session","version":2,"models":{"settings":{"dmp":{"basis":1}}}}"#,
        r#"{"format":"lfd-studio-session","version":2,"models":{"settings":{"promp":{"basis":"many"}}}}"#,
    ] {
        assert!(!s.open_session_text("bad.json", bad), "{bad}");
        assert!(s.ui.notice.as_ref().unwrap().is_error);
        assert_eq!(
            s.session().to_json(),
            saved,
            "the current session is untouched"
        );
        assert_eq!(s.doc.revision(), revision);
    }
    assert!(s.open_session_text("good.json", &saved));
    assert_eq!(s.content().demos.len(), 5);
    // CSV out and back in.
    let csv = s.content().export_csv().unwrap();
    assert!(s.import_csv_text("demos.csv", &csv));
    assert_eq!(s.content().demos.len(), 5);
    assert!(!s.import_csv_text("bad.csv", "demo,stroke,t,x,y\n0,0,zero,1,2\n"));
    assert_eq!(s.content().demos.len(), 5);
}

/// A version 1 file (before the model registry) opens with its settings
/// carried over: model, DMP goal and basis, via-points, the arm camera.
#[test]
fn version_one_sessions_are_migrated() {
    let mut v1: serde_json::Value = serde_json::from_str(&Session::sample().to_json()).unwrap();
    v1["version"] = 1.into();
    v1.as_object_mut().unwrap().remove("models");
    v1["models"] = serde_json::json!({
        "kind": "DmpGmr", "dmp_goal": [140.0, 60.0], "dmp_basis": 25, "promp_basis": 15,
        "via_points": [{"phase": 0.5, "position": [1.0, 2.0]}], "via_noise": 4.0,
        "duration_scale": 1.5
    });
    v1["arm"] = serde_json::json!({"ilc_trials": 7, "speed": 2.0, "camera": {"target": [0.1, 0.2, 0.3], "yaw": 1.0, "pitch": 0.5, "distance": 2.0}});
    let session = Session::from_json(&v1.to_string()).unwrap();
    let m = &session.content.models;
    assert_eq!(m.kind, ModelId::DmpGmr);
    assert_eq!(m.duration_scale, 1.5);
    let dmp: DmpSettings = m.settings.dmp_gmr.clone();
    assert_eq!((dmp.goal, dmp.basis), (Some([140.0, 60.0]), 25));
    let promp: ProMpSettings = m.settings.promp.clone();
    assert_eq!(promp.basis, 15);
    assert_eq!(promp.via_points.len(), 1);
    // σ = √4 = 2 world units, relative to the sample's extent.
    let extent = session.content.extent();
    assert!((promp.via_spread * extent - 2.0).abs() < 1e-9);
    assert_eq!(session.content.arm.ilc_trials, 7);
    assert_eq!(session.view.arm_speed, 2.0);
    assert_eq!(session.view.arm_camera.distance, 2.0);
    // Written back as version 2, it reads back the same.
    let again = Session::from_json(&session.to_json()).unwrap();
    assert_eq!(again, session);
}

#[test]
fn one_sample_demos_are_kept_but_not_fitted() {
    let mut h = harness(Session::default());
    let s = h.state_mut();
    s.add_stroke(lfd_core::trajectory::Stroke::new(2, vec![0.0], vec![10.0, 10.0]).unwrap());
    s.update_derived();
    assert_eq!(s.content().demos.len(), 1);
    assert!(s.derived.fitter.output.is_none());
    assert!(s.ui.notice.as_ref().unwrap().text.contains("single sample"));
}

#[test]
fn parameters_change_the_fit() {
    let mut h = harness(Session::sample());
    let s = h.state_mut();
    assert_eq!(s.derived.fitter.model().unwrap().k(), 6);
    s.edit(|c| c.params.k = 3);
    s.update_derived();
    assert_eq!(s.derived.fitter.model().unwrap().k(), 3);
    s.edit(|c| c.params.choose_k_by_bic = true);
    s.update_derived();
    let bic = s.derived.fitter.bic.clone().unwrap();
    let best = bic
        .scores
        .iter()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap()
        .0;
    assert_eq!(s.derived.fitter.model().unwrap().k(), best);
    // The sample's BIC is lowest at K = 10 = max K: the studio says the cap
    // chose (and how it would know otherwise: a lower max K that is not hit).
    assert_eq!(bic.at_upper_bound, best == s.content().params.max_k);
    assert_eq!(s.status().bic_at_upper_bound, Some(bic.at_upper_bound));
    s.start_em_teach();
    let teach = s.derived.teach().unwrap();
    assert_eq!(teach.fit.snapshots.len(), teach.fit.iterations + 1);
}

/// DMP+GMR is fitted with the K the pipeline used, also when BIC chose it.
#[test]
fn dmp_gmr_uses_the_k_bic_chose() {
    let mut h = harness(Session::sample());
    h.state_mut().edit(|c| {
        c.params.choose_k_by_bic = true;
        c.params.max_k = 4;
    });
    h.state_mut().select_model(ModelId::DmpGmr);
    h.run_steps(2);
    let s = h.state();
    let chosen = s.derived.fitter.model().unwrap().k();
    let fitted = s.derived.model(ModelId::DmpGmr).unwrap();
    let model = fitted.model.as_ref().unwrap();
    let dmp_gmr = model
        .as_any()
        .downcast_ref::<lfd_core::dmp::DmpGmr>()
        .unwrap();
    assert_eq!(dmp_gmr.gmm.k(), chosen);
    assert_ne!(
        chosen,
        s.content().params.k,
        "BIC chose another K than the slider's"
    );
}

fn goal_screen(h: &Harness<'static, Studio>) -> Pos2 {
    let g = h
        .state()
        .status()
        .goal_screen
        .expect("a goal handle on screen");
    Pos2::new(g[0], g[1])
}

#[test]
fn dragging_the_dmp_goal_moves_the_rollout_end_in_one_undo_step() {
    let mut h = harness(Session::sample());
    h.key_press(egui::Key::Num2);
    h.step();
    h.step();
    assert_eq!(h.state().content().models.kind, ModelId::Dmp);
    assert_eq!(h.state().ui.view.view, View::Model);
    let from = goal_screen(&h);
    let to = from + Vec2::new(-80.0, 60.0);
    let demos_before = h.state().content().demos.len();
    let before = h.state().content().clone();
    drag_straight(&mut h, from, to, 8);
    h.step();
    let s = h.state();
    assert_eq!(
        s.content().demos.len(),
        demos_before,
        "dragging a handle draws no demo"
    );
    let dmp: DmpSettings = s.content().models.settings.dmp.clone();
    let goal = dmp.goal.expect("the goal moved");
    let status = s.status();
    let end = status.rollout_end.unwrap();
    // Within one world unit of a 320-unit drawing: the rollout settles there.
    assert!(
        ((end[0] - goal[0]).powi(2) + (end[1] - goal[1]).powi(2)).sqrt() < 1.0,
        "rollout ends at {end:?}, goal {goal:?}"
    );
    let g = goal_screen(&h);
    assert!((g.x - to.x).abs() < 2.0 && (g.y - to.y).abs() < 2.0);
    // Eight pointer moves, one undo step: undo puts the goal back.
    press_undo(&mut h);
    assert_eq!(h.state().content(), &before);
    let back = goal_screen(&h);
    assert!((back - from).length() < 2.0, "{back:?} vs {from:?}");
    // One redo brings the whole drag back.
    h.state_mut().redo();
    let redone: DmpSettings = h.state().content().models.settings.dmp.clone();
    assert_eq!(redone.goal, Some(goal));
}

/// The sample session with the ProMP selected and shown.
fn promp_harness() -> Harness<'static, Studio> {
    let mut h = harness(Session::sample());
    h.state_mut().select_model(ModelId::ProMp);
    h.run_steps(2);
    h
}

/// The ProMP's current (conditioned) mean trajectory.
fn promp_mean(h: &Harness<'static, Studio>) -> lfd_core::trajectory::Stroke {
    let fitted = h.state().derived.model(ModelId::ProMp).unwrap();
    fitted.reproduction.as_ref().unwrap().trajectory.clone()
}

fn via_points(h: &Harness<'static, Studio>) -> Vec<ViaPointSetting> {
    h.state().content().models.settings.promp.via_points.clone()
}

#[test]
fn promp_via_points_by_clicking() {
    let mut h = promp_harness();
    let t = promp_mean(&h);
    let p = t.point(t.len() / 3);
    // A via-point 8 world units off the mean (within the demos' spread).
    let target = [p[0], p[1] + 8.0];
    assert_eq!(h.state().status().via_points, 0);
    // Click on the canvas (press and release in place) at the target.
    let at = h.state().world_to_screen(target).unwrap();
    h.drag_at(at);
    h.step();
    h.drop_at(at);
    h.step();
    h.step();
    let vias = via_points(&h);
    assert_eq!(vias.len(), 1);
    let via = vias[0];
    assert!((via.phase - 1.0 / 3.0).abs() < 0.05, "phase {}", via.phase);
    let traj = promp_mean(&h);
    let i = (via.phase * (traj.len() - 1) as f64).round() as usize;
    let q = traj.point(i);
    // The default via-point σ is 0.3% of the extent (≈ 1 unit here), well
    // below the demos' spread there (several units), so conditioning moves
    // the mean most of the 8 units: it passes within 3 of the point.
    assert!(
        ((q[0] - target[0]).powi(2) + (q[1] - target[1]).powi(2)).sqrt() < 3.0,
        "mean {q:?} vs via {target:?}"
    );
}

/// The via-point noise is relative to the data: the same session scaled
/// down 100× (as if drawn in metres instead of centimetres) is pinned to
/// the same share of its extent.
#[test]
fn via_point_noise_is_relative_to_the_data_scale() {
    let miss_share = |scale: f64| {
        let mut session = Session::sample();
        for demo in session.content.demos.iter_mut() {
            let strokes: Vec<_> = demo
                .strokes()
                .iter()
                .map(|s| {
                    let pos = s.positions().iter().map(|v| v * scale).collect();
                    lfd_core::trajectory::Stroke::new(2, s.times().to_vec(), pos).unwrap()
                })
                .collect();
            *demo = lfd_core::trajectory::Demonstration::new(strokes)
                .unwrap()
                .into();
        }
        session.content.models.kind = ModelId::ProMp;
        let mut h = harness(session);
        h.state_mut().show_view(View::Model);
        h.state_mut().update_derived();
        let mean = promp_mean(&h);
        let middle = (mean.len() - 1) / 2;
        let p = mean.point(middle).to_vec();
        let extent = h.state().content().extent();
        // 3% of the extent off the mean: within the demos' spread.
        let target = [p[0], p[1] + 0.03 * extent];
        let phase = middle as f64 / (mean.len() - 1) as f64;
        h.state_mut().edit(|c| {
            c.models.settings.promp.via_points.push(ViaPointSetting {
                phase,
                position: target,
            });
        });
        h.state_mut().update_derived();
        let mean = promp_mean(&h);
        let q = mean.point((phase * (mean.len() - 1) as f64).round() as usize);
        ((q[0] - target[0]).powi(2) + (q[1] - target[1]).powi(2)).sqrt() / extent
    };
    let (big, small) = (miss_share(1.0), miss_share(0.01));
    // Pinned to well under the 3% offset at both scales …
    assert!(big < 0.01 && small < 0.01, "{big} {small}");
    // … and by the same share: within 1% of each other (what is left comes
    // from the absolute ridge terms of the fits, 1e-3 of a unit²). With
    // version 1's absolute noise (variance 1) the small drawing's miss was
    // ~30% of its extent.
    assert!(
        (big - small).abs() < 0.01 * big,
        "same share at both scales: {big} vs {small}"
    );
}

/// Bounds on what each model achieves on the sample, derived rather than
/// chosen: a DMP learns one demo (the reference) to within 1% of the extent
/// (core test), so its RMSE to the mean demo is at most the reference's own
/// distance to the mean plus 1% of the extent; the models over all demos
/// (GMR, DMP+GMR, ProMP) estimate the mean itself and are held to 2% of the
/// extent (measured today: ProMP 0.1%, GMR 1.0%, DMP+GMR 1.6%).
#[test]
fn comparison_has_metrics_for_every_model() {
    let mut h = harness(Session::sample());
    assert!(
        h.state().derived.model(ModelId::Dmp).is_none(),
        "models are fitted only for the views that show them"
    );
    h.state_mut().show_view(View::Compare);
    h.run_steps(2);
    let s = h.state();
    let extent = s.content().extent();
    let out = s.derived.fitter.output.as_ref().unwrap();
    let mean = lfd_core::metrics::mean_stroke(&out.alignment.aligned).unwrap();
    let reference = &out.alignment.aligned[out.alignment.reference];
    let reference_to_mean = lfd_core::metrics::rmse(reference, &mean).unwrap();
    for model in MODELS {
        let fitted = s.derived.model(model.id()).unwrap();
        let m = fitted
            .metrics
            .as_ref()
            .unwrap_or_else(|e| panic!("{}: {e}", model.id()));
        assert!(
            m.rmse.is_finite()
                && m.dtw.is_finite()
                && m.final_error.is_finite()
                && m.jerk.is_finite()
        );
        if model.id() == ModelId::LpvDs {
            // A field has no clock: its timing is its own, so its *path* is
            // held to the demos' own spread — by arc length, no further
            // from the mean path than the furthest demo.
            let by_arc = |s: &lfd_core::trajectory::Stroke| s.resample_arc_length(200).unwrap();
            let mean_path = by_arc(&mean);
            let furthest = out
                .alignment
                .aligned
                .iter()
                .map(|d| lfd_core::metrics::rmse(&by_arc(d), &mean_path).unwrap())
                .fold(0.0, f64::max);
            let r = fitted.reproduction.as_ref().unwrap();
            let path = lfd_core::metrics::rmse(&by_arc(&r.trajectory), &mean_path).unwrap();
            println!("lpv_ds: path RMSE {path:.3} (furthest demo {furthest:.3})");
            assert!(
                path <= furthest,
                "LPV-DS path RMSE {path} > the furthest demo's {furthest}"
            );
            continue;
        }
        let bound = if model.id() == ModelId::Dmp {
            reference_to_mean + 0.01 * extent
        } else {
            0.02 * extent
        };
        println!(
            "{}: RMSE {:.3} (bound {bound:.3}, extent {extent:.1})",
            model.id(),
            m.rmse
        );
        assert!(m.rmse < bound, "{} RMSE {} ≥ {bound}", model.id(), m.rmse);
    }
}

#[test]
fn promp_via_point_drag_and_remove() {
    let mut h = promp_harness();
    let mean = promp_mean(&h);
    let p = mean.point(mean.len() / 2);
    assert!(h.state_mut().click_model([p[0], p[1] + 5.0]));
    h.run_steps(2);
    // Drag it 10 points down on screen.
    let from = h
        .state()
        .world_to_screen(via_points(&h)[0].position)
        .unwrap();
    let to = from + Vec2::new(0.0, 10.0);
    let undo_before = h.state().doc.revision();
    drag_straight(&mut h, from, to, 5);
    let moved = h
        .state()
        .world_to_screen(via_points(&h)[0].position)
        .unwrap();
    assert!(
        (moved - to).length() < 1.5,
        "the via-point follows the pointer: {moved:?} vs {to:?}"
    );
    assert!(h.state().doc.revision() > undo_before);
    assert_eq!(
        h.state().content().demos.len(),
        5,
        "dragging a via-point draws nothing"
    );
    // The conditioned mean follows it.
    let via = via_points(&h)[0];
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
    assert!(via_points(&h).is_empty());
}

/// On the sample, DMP and DMP+GMR with every scaling end on their goal
/// (as demonstrated and moved) at the end of their 3τ rollout, within 10⁻³
/// of the extent (the bound derived in core/tests/core/dmp.rs).
#[test]
fn every_dmp_variant_ends_on_its_goal_on_the_sample() {
    let mut h = harness(Session::sample());
    let extent = h.state().content().extent();
    for id in [ModelId::Dmp, ModelId::DmpGmr] {
        for scaling in lfd_core::dmp::Scaling::ALL {
            for goal in [None, Some([140.0, 60.0])] {
                h.state_mut().edit(|c| {
                    c.models.kind = id;
                    let settings = DmpSettings {
                        scaling,
                        goal,
                        ..DmpSettings::default()
                    };
                    if id == ModelId::Dmp {
                        c.models.settings.dmp = settings;
                    } else {
                        c.models.settings.dmp_gmr = settings;
                    }
                });
                h.state_mut().show_view(View::Model);
                h.state_mut().update_derived();
                let status = h.state().status();
                let (end, want) = (status.rollout_end.unwrap(), status.goal.unwrap());
                let miss = ((end[0] - want[0]).powi(2) + (end[1] - want[1]).powi(2)).sqrt();
                assert!(
                    miss < 1e-3 * extent,
                    "{id} {scaling:?} goal {goal:?}: ends {miss} from {want:?}"
                );
            }
        }
    }
}

/// While the pen moves in the Model view, the preview refit fits the
/// pipeline and the selected model only — not every model.
#[test]
fn the_preview_fits_only_what_the_view_shows() {
    let mut h = harness(Session::sample());
    h.state_mut().select_model(ModelId::Dmp);
    h.run_steps(2);
    let fits_before = h.state().derived.fitter.fits;
    let points: Vec<Pos2> = wave(40.0)
        .into_iter()
        .map(|p| p + Vec2::new(0.0, 120.0))
        .collect();
    h.drag_at(points[0]);
    h.step();
    for p in &points[1..points.len() / 2] {
        h.hover_at(*p);
        h.step();
    }
    let s = h.state();
    assert_eq!(
        s.derived.fitter.kind,
        Some(lfd_studio::fit::FitKind::Preview)
    );
    assert!(s.derived.fitter.fits > fits_before, "a preview refit ran");
    assert!(
        s.derived.model(ModelId::Dmp).is_some(),
        "the selected model follows the pen"
    );
    for other in [ModelId::Gmr, ModelId::DmpGmr, ModelId::ProMp] {
        assert!(
            s.derived.model(other).is_none(),
            "{other} was fitted during the preview"
        );
    }
    h.drop_at(*points.last().unwrap());
    h.run_steps(2);
    assert_eq!(h.state().content().demos.len(), 6);
}

/// A demo whose y ends 1% of its extent from where it starts, the DMP on
/// classic scaling: the studio shows the core's typed warning under the
/// model's settings (and none with the default Hoffmann scaling).
#[test]
fn a_small_classic_amplitude_is_shown_as_a_warning() {
    let n = 120;
    let times: Vec<f64> = (0..n).map(|i| i as f64 / (n - 1) as f64).collect();
    let pos: Vec<f64> = times
        .iter()
        .flat_map(|&t| {
            let s = 10.0 * t.powi(3) - 15.0 * t.powi(4) + 6.0 * t.powi(5);
            [200.0 * s, 100.0 * (std::f64::consts::PI * s).sin() + s]
        })
        .collect();
    let demo = lfd_core::trajectory::Stroke::new(2, times, pos).unwrap();
    let mut session = Session::default();
    session.content.demos =
        lfd_studio::session::shared_demos(vec![lfd_core::trajectory::Demonstration::single(demo)]);
    session.content.models.kind = ModelId::Dmp;
    let mut h = harness(session);
    h.state_mut().show_view(View::Model);
    h.run_steps(2);
    assert!(h
        .query_by_label_contains("classic (g − x₀) scaling a moved goal")
        .is_none());
    h.state_mut().edit(|c| {
        let settings = DmpSettings {
            scaling: lfd_core::dmp::Scaling::Classic,
            ..DmpSettings::default()
        };
        c.models.settings.dmp = settings;
    });
    h.run_steps(3);
    h.get_by_label_contains("coordinate 1 starts and ends 1.0% of its extent apart");
}
