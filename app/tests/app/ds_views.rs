//! The DS, Keyframes and Representations views driven as a user would, on
//! the sample session (five waves that end at one point): a click starts a
//! rollout that reaches the attractor; dragging the moving point mid-way
//! pushes it and it still arrives; dragging the attractor moves the whole
//! field (one undo step) and the rollout follows; SEDS can be shown
//! instead; keyframes are moved and added with the pointer; the
//! representations table is measured and tells the clocked models from the
//! field.
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

use egui::{Pos2, Vec2};
use egui_kittest::Harness;
use lfd_studio::models::{KeyframeSettings, LpvDsSettings, ModelId};
use lfd_studio::modes::ds::{self, DsMethod, DsStatus, RolloutSpeed, ROLLOUT_SPEEDS};
use lfd_studio::{Session, Studio, View};

fn harness(view: View) -> Harness<'static, Studio> {
    crate::support::harness_on(Session::sample(), Vec2::new(1000.0, 700.0), view, 3)
}

fn ds(h: &Harness<'static, Studio>) -> DsStatus {
    h.state().status().ds.unwrap()
}

fn screen(p: [f32; 2]) -> Pos2 {
    Pos2::new(p[0], p[1])
}

/// Runs frames until the rollout is done (at most `frames`), at the
/// fastest playback speed a user can pick (the same RK4 steps, 16 a frame
/// instead of 4, fewer frames to paint in a debug build).
fn run_rollout(h: &mut Harness<'static, Studio>, frames: usize) -> DsStatus {
    ds::state_mut(h.state_mut()).unwrap().speed =
        RolloutSpeed(ROLLOUT_SPEEDS[ROLLOUT_SPEEDS.len() - 1]);
    for _ in 0..frames {
        h.step();
        if ds(h).rollout.as_ref().is_some_and(|r| r.done) {
            break;
        }
    }
    ds(h)
}

fn click(h: &mut Harness<'static, Studio>, at: Pos2) {
    h.hover_at(at);
    h.step();
    h.drag_at(at);
    h.step();
    h.drop_at(at);
    h.step();
}

#[test]
fn a_click_starts_a_rollout_that_reaches_the_attractor_and_a_push_is_recovered() {
    let mut h = harness(View::Ds);
    let status = ds(&h);
    assert!(status.error.is_none(), "{status:?}");
    // The field is drawn; that its lines cover the box is the core's test
    // (`streamlines_cover_every_seed_and_keep_apart`).
    assert!(status.streamlines > 0, "{}", status.streamlines);
    let extent = h.state().content().extent();
    let attractor = status.attractor.unwrap();
    // Far from every demo: left of the canvas' centre, low down.
    let start = Pos2::new(450.0, 600.0);
    click(&mut h, start);
    let s = ds(&h);
    assert!(s.rollout.is_some(), "a click starts a rollout");
    // Mid-way: push the moving point 80 points sideways and let go.
    for _ in 0..10 {
        h.step();
    }
    let head = screen(ds(&h).head_screen.unwrap());
    let pushed_to = head + Vec2::new(80.0, -60.0);
    h.drag_at(head);
    h.step();
    for k in 1..=4 {
        h.hover_at(head + (pushed_to - head) * (k as f32 / 4.0));
        h.step();
    }
    h.drop_at(pushed_to);
    h.step();
    let done = run_rollout(&mut h, 3000);
    let rollout = done.rollout.unwrap();
    assert_eq!(rollout.perturbations, 1);
    assert!(rollout.done);
    // Arrived: within the rollout's stop distance (0.2 % of the extent).
    let d = done.distance_to_attractor.unwrap();
    assert!(
        d <= 2e-3 * extent + 1e-9,
        "{d} from the attractor (extent {extent})"
    );
    // The push is in the trail: a jump of the pushed size.
    let jump = rollout
        .trail
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .fold(0.0, f64::max);
    assert!(jump > 0.02 * extent, "no push in the trail ({jump})");
    assert_eq!(done.attractor.unwrap(), attractor);
}

#[test]
fn dragging_the_attractor_moves_the_field_in_one_undo_step() {
    let mut h = harness(View::Ds);
    let before = ds(&h);
    let from = screen(before.attractor_screen.unwrap());
    let content_before = h.state().content().clone();
    let to = from + Vec2::new(-120.0, 90.0);
    h.drag_at(from);
    h.step();
    for k in 1..=6 {
        h.hover_at(from + (to - from) * (k as f32 / 6.0));
        h.step();
    }
    h.drop_at(to);
    h.step();
    h.step();
    let after = ds(&h);
    let (a, b) = (before.attractor.unwrap(), after.attractor.unwrap());
    let moved = (a[0] - b[0]).hypot(a[1] - b[1]);
    assert!(moved > 10.0, "the attractor moved {moved}");
    // Stored as the LPV-DS goal: the Model view and the arm use it too.
    let settings: LpvDsSettings = h.state().content().models.settings.lpv_ds.clone();
    assert_eq!(settings.goal, Some(b));
    // A rollout now ends at the moved attractor.
    click(&mut h, Pos2::new(500.0, 200.0));
    let done = run_rollout(&mut h, 3000);
    let extent = h.state().content().extent();
    assert!(done.distance_to_attractor.unwrap() <= 2e-3 * extent + 1e-9);
    // Six pointer moves, one undo step: undo puts the attractor back.
    h.state_mut().undo();
    h.run_steps(2);
    assert_eq!(h.state().content(), &content_before);
    assert_eq!(ds(&h).attractor.unwrap(), a);
}

#[test]
fn seds_can_be_shown_instead_and_converges_too() {
    let mut h = harness(View::Ds);
    ds::state_mut(h.state_mut()).unwrap().method = DsMethod::Seds;
    h.run_steps(3);
    let status = ds(&h);
    assert!(status.error.is_none(), "{status:?}");
    assert_eq!(status.method, DsMethod::Seds);
    assert!(status.streamlines > 0);
    click(&mut h, Pos2::new(480.0, 580.0));
    let done = run_rollout(&mut h, 3000);
    let extent = h.state().content().extent();
    let r = done.rollout.as_ref().unwrap();
    // Within 1 % of the extent: SEDS is slow near x* (the demos slow to a
    // stop there, and each component is one linear system through x*), so
    // the last 0.2 % takes it far longer than LPV-DS — up to 3 000 frames
    // (its fit, finite-difference L-BFGS, moves with the EM start's last
    // ulp; the bound does not).
    assert!(
        done.distance_to_attractor.unwrap() <= 1e-2 * extent,
        "{:?} after {} steps, done {}",
        done.distance_to_attractor,
        r.steps,
        r.done
    );
}

#[test]
fn keyframes_are_moved_and_added_with_the_pointer() {
    let mut h = harness(View::Keyframes);
    let kf = |h: &Harness<'static, Studio>| -> KeyframeSettings {
        h.state().content().models.settings.keyframes.clone()
    };
    let shown = h.state().derived.model(ModelId::Keyframes).unwrap();
    let model = shown.model.as_ref().unwrap().clone();
    let k = model
        .as_any()
        .downcast_ref::<lfd_studio::models::StudioKeyframes>()
        .unwrap();
    let count = k.keyframes.means.len();
    assert!(count >= 3, "{count} keyframes");
    // Drag the second keyframe 40 points down.
    let p = k.keyframes.means[1].clone();
    let from = h.state().world_to_screen([p[0], p[1]]).unwrap();
    let to = from + Vec2::new(0.0, 40.0);
    h.drag_at(from);
    h.step();
    for k in 1..=4 {
        h.hover_at(from + (to - from) * (k as f32 / 4.0));
        h.step();
    }
    h.drop_at(to);
    h.run_steps(2);
    let settings = kf(&h);
    assert_eq!(settings.moved.len(), 1);
    assert_eq!(settings.moved[0].index, 1);
    let moved = settings.moved[0].position;
    let world_to = h.state().ui.last_transform.unwrap().to_world(to);
    assert!((moved[1] - world_to[1]).abs() < 1e-6);
    // The reproduction passes through the moved keyframe.
    let r = h.state().derived.model(ModelId::Keyframes).unwrap();
    let curve = r.reproduction.as_ref().unwrap().trajectory.clone();
    let nearest = curve
        .points()
        .map(|q| (q[0] - moved[0]).hypot(q[1] - moved[1]))
        .fold(f64::INFINITY, f64::min);
    let extent = h.state().content().extent();
    assert!(nearest < 0.01 * extent, "{nearest}");
    // A click off the curve, between keyframes 2 and 3, adds one there.
    let shown = h.state().derived.model(ModelId::Keyframes).unwrap();
    let k = shown
        .model
        .as_ref()
        .unwrap()
        .as_any()
        .downcast_ref::<lfd_studio::models::StudioKeyframes>()
        .unwrap();
    let mid_time = 0.5 * (k.keyframes.times[2] + k.keyframes.times[3]);
    let p = k.keyframes.positions_at(&[mid_time]);
    let click_at = h.state().world_to_screen([p[0], p[1]]).unwrap() + Vec2::new(0.0, -25.0);
    click(&mut h, click_at);
    h.run_steps(2);
    assert_eq!(kf(&h).placed.len(), 1);
    let shown = h.state().derived.model(ModelId::Keyframes).unwrap();
    let k = shown
        .model
        .as_ref()
        .unwrap()
        .as_any()
        .downcast_ref::<lfd_studio::models::StudioKeyframes>()
        .unwrap();
    assert_eq!(
        k.keyframes.means.len(),
        count + 1,
        "{:?} {:?}",
        k.keyframes.times,
        k.ids
    );
}

#[test]
fn the_representations_table_is_measured_and_separates_clock_from_field() {
    let mut h = harness(View::Representations);
    h.run_steps(2);
    let rows = h.state().status().representations;
    assert_eq!(rows.len(), lfd_studio::models::MODELS.len());
    let row = |id: ModelId| rows.iter().find(|r| r.model == id).unwrap().clone();
    for r in &rows {
        assert!(r.error.is_none(), "{r:?}");
    }
    // The field has no clock: restarted mid-way it takes the time left.
    let lpv = row(ModelId::LpvDs);
    let ratio = lpv.restart_time_ratio.unwrap();
    assert!((ratio - 1.0).abs() < 0.2, "LPV-DS ratio {ratio}");
    assert!(!lpv.time_dependent && lpv.stable && !lpv.stochastic && lpv.coordinated);
    // The time-indexed models replay their whole duration.
    for id in [
        ModelId::Gmr,
        ModelId::ProMp,
        ModelId::Dmp,
        ModelId::Keyframes,
    ] {
        let r = row(id);
        assert!(r.time_dependent, "{id}: {r:?}");
    }
    // GMR and the ProMP give a variance with the x–y correlation; the DMP
    // neither (its coordinates are separate systems).
    for id in [ModelId::Gmr, ModelId::ProMp] {
        let r = row(id);
        assert!(r.stochastic && r.coordinated, "{id}: {r:?}");
    }
    let dmp = row(ModelId::Dmp);
    assert!(!dmp.stochastic && !dmp.coordinated && dmp.stable, "{dmp:?}");
}

/// A LASA shape loaded as demos (native; the fetched data): seven demos,
/// the studio's 100 samples each, undoable; the DS view fits it and a
/// rollout from a click reaches the attractor at the shape's origin.
#[test]
fn a_lasa_shape_loads_as_demos_and_the_ds_view_fits_it() {
    let mut h = harness(View::Ds);
    let before = h.state().content().clone();
    assert!(h
        .state_mut()
        .load_lasa(&lfd_core::lasa::default_dir(), "Angle"));
    h.run_steps(4);
    let content = h.state().content();
    assert_eq!(content.demos.len(), 7);
    assert!(content.demos.iter().all(|d| d.strokes()[0].len() == 100));
    let status = ds(&h);
    assert!(status.error.is_none(), "{status:?}");
    // LASA's demos end at the origin.
    let a = status.attractor.unwrap();
    assert!(a[0].hypot(a[1]) < 0.5, "{a:?}");
    click(&mut h, Pos2::new(450.0, 200.0));
    let done = run_rollout(&mut h, 3000);
    let extent = h.state().content().extent();
    assert!(done.distance_to_attractor.unwrap() <= 2e-3 * extent + 1e-9);
    assert!(!h
        .state_mut()
        .load_lasa(&lfd_core::lasa::default_dir(), "NoSuchShape"));
    assert_eq!(
        h.state().content().demos.len(),
        7,
        "a failed load changes nothing"
    );
    h.state_mut().undo();
    assert_eq!(h.state().content(), &before);
}

/// Demos drawn to end apart (each sample demo moved by its own offset, the
/// ends 8–9 % of the extent from their mean): the field is learned from
/// them translated to one attractor, and the model panel says so; with the
/// translation unticked (stored in the session) they are refused with the
/// spread named, and ticking it again brings the field back.
#[test]
fn demos_that_end_apart_are_translated_to_one_attractor_or_refused() {
    let mut session = Session::sample();
    let extent = session.content.extent();
    let demos: Vec<lfd_core::trajectory::Demonstration> = session
        .content
        .demo_list()
        .into_iter()
        .enumerate()
        .map(|(i, d)| {
            let angle = i as f64 * 2.4;
            let offset = [0.09 * extent * angle.cos(), 0.09 * extent * angle.sin()];
            let strokes = d
                .strokes()
                .iter()
                .map(|s| {
                    let positions: Vec<f64> = s
                        .positions()
                        .chunks_exact(2)
                        .flat_map(|p| [p[0] + offset[0], p[1] + offset[1]])
                        .collect();
                    lfd_core::trajectory::Stroke::new(2, s.times().to_vec(), positions).unwrap()
                })
                .collect();
            lfd_core::trajectory::Demonstration::new(strokes).unwrap()
        })
        .collect();
    session.content.demos = lfd_studio::session::shared_demos(demos);
    let mut h = crate::support::harness_on(session, Vec2::new(1000.0, 700.0), View::Ds, 3);
    let status = ds(&h);
    assert!(status.error.is_none(), "{status:?}");
    assert!(status.streamlines > 0);
    let warnings = h
        .state()
        .derived
        .model(ModelId::LpvDs)
        .unwrap()
        .model
        .as_ref()
        .unwrap()
        .warnings();
    let share = warnings
        .iter()
        .find_map(|w| match w {
            lfd_core::movement::ModelWarning::EndsTranslated { share } => Some(*share),
            _ => None,
        })
        .expect("the translation is stated");
    assert!(share > 5.0 && share < 12.0, "{share}%");
    // Refused when asked to use them as drawn.
    h.state_mut().edit(|c| {
        c.models.settings.lpv_ds.ends = lfd_core::ds::EndAlignment::Refuse;
    });
    h.run_steps(3);
    let refused = ds(&h).error.unwrap_or_default();
    assert!(
        refused.contains("do not end at a common point"),
        "{refused}"
    );
    let saved = h.state().session().to_json();
    assert!(saved.contains("\"Refuse\""), "the choice is in the session");
    h.state_mut().edit(|c| {
        c.models.settings.lpv_ds.ends = lfd_core::ds::EndAlignment::MeanEnd;
    });
    h.run_steps(3);
    assert!(ds(&h).error.is_none());
}
