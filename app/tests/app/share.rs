//! Share links: a session (with the Policies mode's road and pairs) goes
//! into a URL fragment and comes back equal; a session too large for a
//! link and a damaged link are refused with the reason; opening a link
//! opens it at once on a first start, and asks before replacing work in
//! the browser — "Keep my work" changes nothing, "Open" is undoable.
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

use std::cell::RefCell;
use std::rc::Rc;

use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use lfd_studio::platform::{FileRequest, Platform, PlatformEvent};
use lfd_studio::share::{fragment, from_fragment, MAX_LINK_BYTES};
use lfd_studio::{AppError, Session, Studio, StudioApp};

fn taught_session() -> Session {
    let mut studio = Studio::new(Session::sample());
    lfd_studio::modes::policies::expert_lap(&mut studio);
    studio.session()
}

#[test]
fn a_session_survives_the_link_and_bad_links_are_refused() {
    let session = taught_session();
    assert!(session.content.policies.teacher.len() > 100);
    let f = fragment(&session).unwrap();
    assert!(f.len() <= MAX_LINK_BYTES);
    let back = from_fragment(&format!("#{f}")).unwrap().unwrap();
    assert_eq!(back.content, session.content);
    // Not a session link: nothing to do.
    assert!(from_fragment("#section-2").is_none());
    // Damaged: the reason, not a panic.
    let e = from_fragment("#session=!!!not-base64")
        .unwrap()
        .unwrap_err()
        .to_string();
    assert!(e.contains("damaged"), "{e}");
    let truncated = &f[..f.len() / 2];
    assert!(from_fragment(truncated).unwrap().is_err());
    // Too large: random demos do not compress.
    let mut big = Session::sample();
    let mut seed = 7u64;
    let mut next = move || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
        (seed >> 33) as f64 / 1e3
    };
    for _ in 0..60 {
        let n = 1000;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.01).collect();
        let pos: Vec<f64> = (0..2 * n).map(|_| next()).collect();
        let stroke = lfd_core::trajectory::Stroke::new(2, t, pos).unwrap();
        big.content
            .demos
            .push(lfd_core::trajectory::Demonstration::single(stroke).into());
    }
    let e = fragment(&big).unwrap_err().to_string();
    assert!(e.contains("too large for a link"), "{e}");
}

/// A page whose URL carries `fragment`.
struct LinkPage {
    fragment: Option<String>,
    cleared: Rc<RefCell<bool>>,
}

impl Platform for LinkPage {
    fn pick_file(&mut self, _request: FileRequest) {}
    fn offer_file(&mut self, _request: FileRequest, _name: &str, _bytes: Vec<u8>) {}
    fn take_events(&mut self) -> Vec<PlatformEvent> {
        Vec::new()
    }
    fn publish_status(&mut self, _status_json: String) {}
    fn location_fragment(&self) -> Option<String> {
        self.fragment.clone()
    }
    fn clear_fragment(&mut self) {
        *self.cleared.borrow_mut() = true;
    }
    fn ui(&mut self, _ctx: &egui::Context) {}
}

fn app_with_link(
    own: Session,
    link: &Session,
    had_autosave: bool,
) -> (StudioApp, Rc<RefCell<bool>>) {
    let cleared = Rc::new(RefCell::new(false));
    let mut app = StudioApp::with_studio(
        Studio::new(own),
        Box::new(LinkPage {
            fragment: Some(format!("#{}", fragment(link).unwrap())),
            cleared: cleared.clone(),
        }),
    );
    app.open_shared_link(had_autosave);
    (app, cleared)
}

#[test]
fn a_first_start_opens_the_link_and_own_work_is_asked_about() {
    let shared = taught_session();
    // Nothing of the student's own: opened at once.
    let (app, cleared) = app_with_link(Session::sample(), &shared, false);
    assert_eq!(app.studio.content(), &shared.content);
    assert!(app.studio.ui.pending_share.is_none());
    assert!(*cleared.borrow());
    // The student's own work is in the browser: asked, nothing replaced yet.
    let mut own = Session::sample();
    own.content.params.k = 3;
    let (app, _) = app_with_link(own.clone(), &shared, true);
    assert_eq!(app.studio.content(), &own.content);
    assert!(app.studio.ui.pending_share.is_some());
    // Through the UI: "Keep my work" changes nothing.
    let mut h = Harness::builder()
        .with_size(egui::Vec2::new(1100.0, 700.0))
        .build_ui_state(|ui, studio: &mut Studio| studio.ui(ui), app.studio);
    h.run_steps(2);
    h.get_by_label("Keep my work").click();
    h.run_steps(2);
    assert_eq!(h.state().content(), &own.content);
    assert!(h.state().ui.pending_share.is_none());
    // Asked again, "Open the shared session": opened, and Undo brings the
    // student's work back.
    h.state_mut().ui.pending_share = Some(shared.clone());
    h.run_steps(2);
    h.get_by_label("Open the shared session").click();
    h.run_steps(2);
    assert_eq!(h.state().content(), &shared.content);
    h.state_mut().undo();
    assert_eq!(h.state().content(), &own.content);
}

#[test]
fn the_share_link_is_the_page_url_and_the_fragment() {
    let studio = Studio::new(taught_session());
    let link = studio.share_link(Some("http://127.0.0.1:8080/")).unwrap();
    assert!(link.starts_with("http://127.0.0.1:8080/#session="));
    let back = from_fragment(link.split_once('#').unwrap().1)
        .unwrap()
        .unwrap();
    assert_eq!(back.content, studio.session().content);
    let _ = AppError::Unavailable("");
}
