//! Regression images of every view of the sample session, rendered headless
//! with wgpu (lavapipe without a GPU) through the renderer the CLI uses.
//! `UPDATE_SNAPSHOTS=1 cargo test -p lfd-studio --test snapshots` rewrites them.
#![allow(clippy::unwrap_used)]

use lfd_studio::render::{headless_studio, render_view, view_harness};
use lfd_studio::{Session, View};

fn snapshot(view: View) {
    let mut harness = view_harness(headless_studio(Session::sample()), view, [640.0, 480.0]);
    harness.run_steps(4);
    harness.snapshot(format!("view_{}", view.name()));
}

#[test]
fn view_demos() {
    snapshot(View::Demos);
}

#[test]
fn view_gmm() {
    snapshot(View::Gmm);
}

#[test]
fn view_gmr() {
    snapshot(View::Gmr);
}

#[test]
fn view_dtw() {
    snapshot(View::Dtw);
}

#[test]
fn view_time() {
    snapshot(View::Time);
}

#[test]
fn view_dmp() {
    snapshot(View::Dmp);
}

#[test]
fn view_compare() {
    snapshot(View::Compare);
}

/// The sample with a model selected and its handles moved.
fn model_session(kind: lfd_studio::session::ModelKind) -> Session {
    let mut session = Session::sample();
    session.models.kind = kind;
    session.models.dmp_goal = Some([140.0, 60.0]);
    session.models.via_points = vec![
        lfd_studio::session::ViaPointSetting {
            phase: 0.3,
            position: [-108.0, -50.0],
        },
        lfd_studio::session::ViaPointSetting {
            phase: 0.7,
            position: [108.0, 95.0],
        },
    ];
    session.models.samples = 5;
    session
}

#[test]
fn view_model_dmp() {
    let mut harness = view_harness(
        headless_studio(model_session(lfd_studio::session::ModelKind::Dmp)),
        View::Model,
        [640.0, 480.0],
    );
    harness.run_steps(4);
    harness.snapshot("view_model_dmp");
}

#[test]
fn view_model_dmp_gmr() {
    let mut harness = view_harness(
        headless_studio(model_session(lfd_studio::session::ModelKind::DmpGmr)),
        View::Model,
        [640.0, 480.0],
    );
    harness.run_steps(4);
    harness.snapshot("view_model_dmp_gmr");
}

#[test]
fn view_model_promp() {
    let mut harness = view_harness(
        headless_studio(model_session(lfd_studio::session::ModelKind::ProMp)),
        View::Model,
        [640.0, 480.0],
    );
    harness.run_steps(4);
    harness.snapshot("view_model_promp");
}

#[test]
fn whole_studio() {
    let mut harness = egui_kittest::Harness::builder()
        .with_size(egui::Vec2::new(1100.0, 700.0))
        .wgpu()
        .build_ui_state(
            |ui, studio: &mut lfd_studio::Studio| studio.ui(ui),
            headless_studio(Session::sample()),
        );
    harness.run_steps(4);
    harness.snapshot("studio");
}

#[test]
fn renders_are_deterministic_and_not_blank() {
    let a = render_view(Session::sample(), View::Gmr, [320, 240]).unwrap();
    let b = render_view(Session::sample(), View::Gmr, [320, 240]).unwrap();
    assert_eq!(a.as_raw(), b.as_raw(), "same session, same bytes");
    let background = a.get_pixel(5, 5);
    let different = a.pixels().filter(|p| *p != background).count();
    assert!(
        different > 320 * 240 / 20,
        "only {different} non-background pixels"
    );
}
