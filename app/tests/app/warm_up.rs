//! The page's compiler warm-up (`app/src/warm_up.rs`), driven through the
//! whole app as eframe runs it: its frames, that it leaves the studio's
//! document and view as they were (its arm run computed ahead), and that
//! the user's first press ends it.
#![allow(clippy::unwrap_used)]

use egui_kittest::Harness;
use lfd_studio::platform::{FileRequest, Platform, PlatformEvent};
use lfd_studio::warm_up::{ARM_SCENE_FRAMES, MAX_FRAMES, REFIT_FRAMES};
use lfd_studio::{Session, Studio, StudioApp};

/// A platform that asks for the warm-up, as the page does.
struct WarmingPlatform;

impl Platform for WarmingPlatform {
    fn pick_file(&mut self, _request: FileRequest) {}
    fn offer_file(&mut self, _request: FileRequest, _name: &str, _bytes: Vec<u8>) {}
    fn take_events(&mut self) -> Vec<PlatformEvent> {
        Vec::new()
    }
    fn publish_status(&mut self, _status_json: String) {}
    fn ui(&mut self, _ctx: &egui::Context) {}
    fn warms_up_compiler(&self) -> bool {
        true
    }
}

fn app_harness() -> Harness<'static, StudioApp> {
    Harness::builder()
        .with_size(egui::Vec2::new(1000.0, 700.0))
        .build_eframe(|_| {
            StudioApp::with_studio(Studio::new(Session::sample()), Box::new(WarmingPlatform))
        })
}

#[test]
fn the_warm_up_runs_its_phases_unseen_and_computes_the_arm_ahead() {
    let mut h = app_harness();
    // The arm's run in one frame, so the frame counts below are exact: at
    // the page's 2 ms a frame, how many frames it takes depends on how
    // busy the machine is.
    h.state_mut().warm_up.as_mut().unwrap().arm_budget_s = f64::INFINITY;
    h.step();
    let before = h.state().studio.session();
    let revision = h.state().studio.doc.revision();
    assert!(h.state().studio.ui.warming_up);
    let mut frames = 1;
    while h.state().studio.ui.warming_up && frames <= MAX_FRAMES + 1 {
        h.step();
        frames += 1;
    }
    let studio = &h.state().studio;
    assert!(!studio.ui.warming_up, "the warm-up ends");
    // Both phases ran: the refit frames, then the arm view's: the frame
    // that computes its run shows it first, and the scene is shown for
    // ARM_SCENE_FRAMES in all (the frame that returns "done" is not
    // counted).
    let warm_frames = studio.ui.warm_up_frames;
    assert_eq!(
        warm_frames,
        REFIT_FRAMES + ARM_SCENE_FRAMES - 1,
        "warm-up frames"
    );
    assert!(warm_frames < MAX_FRAMES);
    // Unseen: the studio's session (with its view), revision and fits are
    // as they were (the refits ran on a scratch fitter) ...
    assert_eq!(studio.session(), before);
    assert_eq!(studio.doc.revision(), revision);
    assert_eq!(
        studio.derived.fitter.fits, 1,
        "only the studio's own first fit"
    );
    assert_eq!(studio.ui.view.view, lfd_studio::View::Gmr);
    // ... and its arm run is computed ahead: the arm view's first opening
    // starts no job and shows that run.
    let run_seconds = studio.derived.arm().expect("the arm run is ready").seconds;
    assert!(studio.derived.arm_progress().is_none());
    h.state_mut().studio.ui.view.view = lfd_studio::View::Arm;
    h.step();
    let studio = &h.state().studio;
    assert!(
        studio.derived.arm_progress().is_none(),
        "no job at the opening"
    );
    assert_eq!(
        studio.derived.arm().unwrap().seconds,
        run_seconds,
        "the same run"
    );
    assert!(studio.status().arm.unwrap().duration > 0.0);
}

#[test]
fn the_users_first_press_ends_the_warm_up() {
    let mut h = app_harness();
    h.run_steps(5);
    assert!(h.state().studio.ui.warming_up);
    let frames = h.state().studio.ui.warm_up_frames;
    h.drag_at(egui::Pos2::new(600.0, 400.0));
    h.step();
    assert!(!h.state().studio.ui.warming_up);
    assert_eq!(
        h.state().studio.ui.warm_up_frames,
        frames,
        "the press's frame ran none"
    );
    h.drop_at(egui::Pos2::new(600.0, 400.0));
    h.run_steps(3);
    assert!(!h.state().studio.ui.warming_up, "and it does not come back");
}

/// Runs the app with the warm-up until it ends (or 200 frames).
fn warm_up_frames(studio: Studio) -> (Harness<'static, StudioApp>, usize) {
    let mut h = Harness::builder()
        .with_size(egui::Vec2::new(1000.0, 700.0))
        .build_eframe(|_| StudioApp::with_studio(studio, Box::new(WarmingPlatform)));
    let mut frames = 0;
    while frames < 200 {
        h.step();
        frames += 1;
        if !h.state().studio.ui.warming_up {
            break;
        }
    }
    (h, frames)
}

#[test]
fn the_warm_up_ends_at_once_without_demos_and_takes_a_one_point_demo() {
    // No demos: nothing to refit, so no warm-up frame.
    let (h, frames) = warm_up_frames(Studio::new(Session::default()));
    assert_eq!(frames, 1);
    assert_eq!(h.state().studio.ui.warm_up_frames, 0);
    // A one-point demo first (the refit skips it): the warm-up runs and
    // ends, and the document is as it was (the first frame fits the camera
    // to the demos, as without the warm-up).
    let mut studio = Studio::new(Session::sample());
    studio.edit(|c| {
        let dot = lfd_core::trajectory::Stroke::new(2, vec![0.0], vec![1.0, 2.0]).unwrap();
        c.demos
            .insert(0, lfd_core::trajectory::Demonstration::single(dot).into());
    });
    let before = studio.content().clone();
    let (h, frames) = warm_up_frames(studio);
    assert!(
        !h.state().studio.ui.warming_up,
        "ended after {frames} frames"
    );
    assert!(
        h.state().studio.content() == &before,
        "the document is unchanged"
    );
}
