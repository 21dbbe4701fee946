//! Natively, files are opened and saved through the system dialog when the
//! desktop has one, and through the path prompt when it has not or when the
//! dialog fails.

#![allow(clippy::unwrap_used)] // a failed step fails the test loudly, by design

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use lfd_studio::platform::{
    portal_unavailable, FileDialog, FileRequest, NativePlatform, Platform, PlatformEvent,
};

/// A dialog that answers what it is told and records what it was asked.
struct Scripted {
    answer: Result<Option<PathBuf>, String>,
    asked: Mutex<Vec<(FileRequest, String)>>,
}

impl FileDialog for Scripted {
    fn choose(&self, request: FileRequest, name: &str) -> Result<Option<PathBuf>, String> {
        self.asked.lock().unwrap().push((request, name.to_owned()));
        self.answer.clone()
    }
}

fn platform(answer: Result<Option<PathBuf>, String>) -> (NativePlatform, Arc<Scripted>) {
    let dialog = Arc::new(Scripted {
        answer,
        asked: Mutex::new(Vec::new()),
    });
    (NativePlatform::with_dialog(dialog.clone()), dialog)
}

/// Events once the dialog's thread has answered (at most 5 s).
fn answered(platform: &mut NativePlatform) -> Vec<PlatformEvent> {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(5);
    let mut events = Vec::new();
    loop {
        events.extend(platform.take_events());
        if !platform.dialog_open() || std::time::Instant::now() > deadline {
            return events;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lfd-dialog-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn a_chosen_file_is_opened_and_a_save_is_written() {
    let path = scratch("chosen.json");
    std::fs::write(&path, "{\"hello\": 1}").unwrap();
    let (mut native, dialog) = platform(Ok(Some(path.clone())));
    native.pick_file(FileRequest::OpenSession);
    assert!(native.dialog_open());
    let events = answered(&mut native);
    assert_eq!(
        events,
        vec![PlatformEvent::Opened {
            name: path.display().to_string(),
            bytes: b"{\"hello\": 1}".to_vec()
        }]
    );
    assert!(!native.prompt_open());
    assert_eq!(
        dialog.asked.lock().unwrap()[0],
        (FileRequest::OpenSession, "session.json".into())
    );

    let out = scratch("saved.csv");
    let (mut native, dialog) = platform(Ok(Some(out.clone())));
    native.offer_file(FileRequest::ExportCsv, "demos.csv", b"t,x\n".to_vec());
    let events = answered(&mut native);
    assert!(
        matches!(&events[..], [PlatformEvent::Notice(n)] if !n.is_error && n.text.contains("wrote"))
    );
    assert_eq!(std::fs::read(&out).unwrap(), b"t,x\n");
    assert_eq!(dialog.asked.lock().unwrap()[0].1, "demos.csv");
}

#[test]
fn a_cancelled_dialog_does_nothing() {
    let (mut native, _) = platform(Ok(None));
    native.offer_file(FileRequest::SaveSession, "session.json", b"{}".to_vec());
    assert!(answered(&mut native).is_empty());
    assert!(!native.prompt_open() && !native.dialog_open());
}

#[test]
fn without_a_dialog_the_path_prompt_takes_over_and_nothing_is_lost() {
    let (mut native, _) = platform(Err("no portal here".into()));
    native.offer_file(
        FileRequest::SaveSession,
        "mine.json",
        b"{\"demos\":[]}".to_vec(),
    );
    let events = answered(&mut native);
    assert!(
        matches!(&events[..], [PlatformEvent::Notice(n)] if n.text.contains("no portal here") && n.text.contains("type a path")),
        "{events:?}"
    );
    assert!(native.prompt_open(), "the prompt holds the bytes to save");

    // A platform with no dialog at all goes straight to the prompt.
    let mut plain = NativePlatform::default();
    plain.pick_file(FileRequest::ImportCsv);
    assert!(plain.prompt_open() && !plain.dialog_open());
}

#[test]
fn the_portal_needs_a_session_bus() {
    let env = |vars: &'static [(&'static str, &'static str)]| {
        move |key: &str| {
            vars.iter()
                .find(|(k, _)| *k == key)
                .map(|(_, v)| (*v).to_owned())
        }
    };
    assert!(portal_unavailable(env(&[])).is_some());
    assert!(portal_unavailable(env(&[("DBUS_SESSION_BUS_ADDRESS", "")])).is_some());
    assert!(portal_unavailable(env(&[("XDG_RUNTIME_DIR", "/nonexistent-run-dir")])).is_some());
    assert!(portal_unavailable(env(&[(
        "DBUS_SESSION_BUS_ADDRESS",
        "unix:path=/run/user/1000/bus"
    )]))
    .is_none());
}

/// On a machine without a session bus (CI, a bare X server) the real portal
/// dialog says so at once instead of pretending the user cancelled.
#[test]
fn the_real_portal_dialog_refuses_without_a_bus() {
    use lfd_studio::platform::PortalDialog;
    if portal_unavailable(|key| std::env::var(key).ok()).is_none() {
        return; // A desktop with a bus: the dialog would open for real.
    }
    let answer = PortalDialog.choose(FileRequest::OpenSession, "session.json");
    assert!(answer.is_err(), "{answer:?}");
}
