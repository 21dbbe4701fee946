//! Large sessions (the 1 000 × 1 000): a file read over frames is
//! the session — or the refusal — reading it in one go gives, whatever the
//! file holds (bad values, brackets inside strings, version 1); opened in
//! the studio with jobs in the background, it is read over frames, then a
//! subsample preview is shown at once while the full fit runs as a job,
//! and the canvas draws a stated subsample of the demos.
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

use egui_kittest::kittest::Queryable as _;
use lfd_studio::session::SessionReader;
use lfd_studio::Session;

/// Reads `text` as the studio does over frames, one demo a step.
fn read_stepwise(text: &str) -> (Result<Session, String>, Vec<f64>) {
    let mut reader = SessionReader::new(text.to_owned());
    let mut progress = vec![reader.progress()];
    loop {
        // No budget: one unit of work (a scan chunk, a demo) per step.
        if let Some(done) = reader.step(0.0, &|| 0.0) {
            return (done.map_err(|e| e.to_string()), progress);
        }
        progress.push(reader.progress());
    }
}

fn one_go(text: &str) -> Result<Session, String> {
    Session::from_json(text).map_err(|e| e.to_string())
}

#[test]
fn a_session_read_over_frames_is_the_one_read_in_one_go() {
    let mut named = Session::from_json(lfd_studio::characters::MU_SESSION).unwrap();
    // Brackets, braces, quotes and escapes inside strings after the demos.
    named.content.characters.names = vec!["a]b".into(), "}{\"[\\".into()];
    let big = lfd_studio::bench::scale_session(300, 1000);
    for session in [Session::sample(), named, big] {
        let text = session.to_json();
        let (read, progress) = read_stepwise(&text);
        assert_eq!(read, one_go(&text));
        assert_eq!(read.unwrap(), session);
        assert!(progress.windows(2).all(|w| w[0] <= w[1]), "{progress:?}");
        assert!(progress.len() > session.content.demos.len());
    }
}

#[test]
fn a_bad_large_file_is_refused_as_in_one_go() {
    let text = lfd_studio::bench::scale_session(120, 1000).to_json();
    let demo = |i: usize| {
        let mut at = 0;
        for _ in 0..=i {
            at += text[at..].find("{\"strokes\"").unwrap() + 1;
        }
        at - 1
    };
    let bad_value = {
        let at = demo(57) + text[demo(57)..].find("\"t\":[").unwrap() + 5;
        format!("{}\"soon\",{}", &text[..at], &text[at..])
    };
    let far_point = {
        let at = demo(99) + text[demo(99)..].find("\"pos\":[").unwrap() + 7;
        format!(
            "{}1e12,{}",
            &text[..at],
            &text[at + text[at..].find(',').unwrap() + 1..]
        )
    };
    let unclosed = text[..text.len() / 2].to_owned();
    let mut v1: serde_json::Value = serde_json::from_str(&text).unwrap();
    v1["version"] = 1.into();
    let version_one = v1.to_string();
    for file in [bad_value, far_point, unclosed, version_one] {
        let (read, _) = read_stepwise(&file);
        assert_eq!(
            read,
            one_go(&file),
            "{:.80}",
            read.as_ref().err().map_or("", |e| e)
        );
    }
    let (read, _) = read_stepwise(&{
        let at = demo(57) + text[demo(57)..].find("\"t\":[").unwrap() + 5;
        format!("{}\"soon\",{}", &text[..at], &text[at..])
    });
    let error = read.unwrap_err();
    assert!(error.starts_with("demos[57].strokes[0].t"), "{error}");
}

/// A 400-demo session (over `READ_IN_ONE_GO`) opened where jobs run in the
/// background: read over frames (the status says how far), then a preview
/// fitted on every m-th demo shows at once while the full fit runs as a
/// job; its answer is the fit the UI thread makes of all of them.
#[test]
fn a_large_session_is_read_over_frames_and_previewed_while_it_is_fitted() {
    let session = lfd_studio::bench::scale_session(400, 1000);
    let text = session.to_json();
    assert!(text.len() > lfd_studio::session::READ_IN_ONE_GO);
    let expected = lfd_studio::Studio::new(session.clone())
        .derived
        .fitter
        .output
        .clone()
        .unwrap();
    let (mut h, held) = crate::jobs::held_harness();
    assert!(h.state_mut().open_session_text("big.json", &text));
    h.run_steps(1);
    let reading = h.state().status().reading;
    assert!(reading.is_some_and(|r| r < 1.0), "{reading:?}");
    h.get_by_label_contains("reading big.json");
    for _ in 0..1000 {
        if h.state().ui.reading.is_none() {
            break;
        }
        h.step();
    }
    assert!(h.state().ui.reading.is_none(), "read within 1 000 frames");
    h.run_steps(1);
    assert_eq!(h.state().content().demos.len(), 400);
    let status = h.state().status();
    let preview = status.preview_of.unwrap();
    // 100 samples × K 6 = 600 units a demo, 20 000 units: 33 demos; 400
    // of them in strides of ⌈400 / 33⌉ = 13 → 31 demos.
    assert_eq!((preview.every, preview.shown, preview.of), (13, 31, 400));
    assert!(status.refitting.is_some());
    h.get_by_label_contains("a preview fitted on every 13th demo (31 of 400) is shown");
    held.release();
    h.run_steps(2);
    let status = h.state().status();
    assert!(status.refitting.is_none() && status.preview_of.is_none());
    let got = h.state().derived.fitter.output.clone().unwrap();
    assert_eq!(got.gmm.model, expected.gmm.model);
    assert_eq!(got.regression, expected.regression);
}

#[test]
fn many_demos_are_drawn_as_an_even_subsample_with_the_last() {
    use lfd_studio::paint::{drawn, MAX_DRAWN_DEMOS};
    assert_eq!(drawn(5).collect::<Vec<_>>(), [0, 1, 2, 3, 4]);
    assert_eq!(drawn(MAX_DRAWN_DEMOS).count(), MAX_DRAWN_DEMOS);
    let thousand: Vec<usize> = drawn(1000).collect();
    // Every 10th (0, 10, …, 990) and the last, 999.
    assert_eq!(thousand.len(), 101);
    assert_eq!(&thousand[..3], &[0, 10, 20]);
    assert_eq!(thousand[thousand.len() - 2..], [990, 999]);
    // Every 11th of 1 001: 0, 11, …, 990 (91) and the last, 1 000.
    assert_eq!(drawn(1001).count(), 92);
    assert_eq!(drawn(0).count(), 0);
    // 1 000 demos of 1 000 samples: the samples bound (20 000) sets the
    // stride, every 50th: 0, 50, …, 950 (20) and the last, 999.
    let by_samples: Vec<usize> = lfd_studio::paint::drawn_by(1000, 1_000_000).collect();
    assert_eq!(by_samples.len(), 21);
    assert_eq!(by_samples[1], 50);
}
