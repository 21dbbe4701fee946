//! A robot's recording opened in the studio, as a user drops the file on
//! the page: a Baxter joint recording of 一 then a lift becomes one more
//! demonstration cut at the lift (undoable), the notice says what was read
//! and what was ignored; a bad file changes nothing and names the row.
#![allow(clippy::unwrap_used)] // a failed step fails the test loudly, by design

use egui::Vec2;
use lfd_core::arm::{Arm, IkOptions, IkTarget, JointTrajectory, Page};
use lfd_studio::Session;

/// A 6 cm bar on the default page, a 3 cm lift, a second 3 cm bar: the
/// joint recorder's file (`time,left_s0,…,left_w2,left_gripper`).
fn recorded() -> String {
    let (arm, page) = (Arm::baxter_left(), Page::default());
    let mut path: Vec<(f64, f64, f64)> = (0..80)
        .map(|i| (-0.03 + 0.06 * f64::from(i) / 79.0, 0.0, 0.0))
        .collect();
    path.extend((1..=10).map(|i| {
        let s = f64::from(i) / 11.0;
        (
            0.03 - 0.06 * s,
            -0.02 * s,
            0.03 * (std::f64::consts::PI * s).sin(),
        )
    }));
    path.extend((0..40).map(|i| (-0.03 + 0.03 * f64::from(i) / 39.0, -0.02, 0.0)));
    let targets: Vec<IkTarget> = path
        .iter()
        .map(|&(u, v, h)| IkTarget {
            tip: page.point(u, v, h),
            axis: Some(-page.normal()),
        })
        .collect();
    let seed = arm
        .solve_ik(&targets[0], &Arm::writing_posture(), &IkOptions::default())
        .joints;
    let joints = arm
        .follow(&targets, &seed, &IkOptions::default())
        .into_iter()
        .map(|s| s.joints)
        .collect();
    let csv = JointTrajectory { dt: 0.01, joints }.to_csv();
    // The recorder's extra gripper column.
    csv.lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                format!("{l},left_gripper\n")
            } else {
                format!("{l},100.0\n")
            }
        })
        .collect()
}

#[test]
fn a_joint_recording_is_added_as_a_demonstration_cut_at_its_lift() {
    let mut h = crate::support::harness(Session::sample(), Vec2::new(900.0, 600.0), 2);
    let before = h.state().content().demos.len();
    h.state_mut()
        .open_bytes("kinesthetic.csv", recorded().into_bytes());
    h.run_steps(2);
    let content = h.state().content().clone();
    assert_eq!(content.demos.len(), before + 1);
    let added = content.demos.last().unwrap();
    assert_eq!(added.strokes().len(), 2);
    // 60 mm and 30 mm long on the page, in the canvas's millimetres.
    let length = |k: usize| {
        let s = &added.strokes()[k];
        let (a, b) = (s.point(0), s.point(s.len() - 1));
        (b[0] - a[0]).hypot(b[1] - a[1])
    };
    assert!((length(0) - 60.0).abs() < 1.0 && (length(1) - 30.0).abs() < 1.0);
    let notice = crate::support::status(&h)["notice"]
        .as_str()
        .unwrap()
        .to_owned();
    assert!(
        notice.contains("2 strokes by pen contact") && notice.contains("left_gripper"),
        "{notice}"
    );
    // One undo step takes it back out.
    h.state_mut().undo();
    h.run_steps(1);
    assert_eq!(h.state().content().demos.len(), before);
    // A bad row: nothing changes, and the row is named.
    let mut bad: Vec<String> = recorded().lines().map(str::to_owned).collect();
    bad[5] = bad[5]
        .replacen(',', ",oops,", 1)
        .replacen(",oops,", ",x", 1);
    let before = h.state().content().clone();
    h.state_mut()
        .open_bytes("bad.csv", bad.join("\n").into_bytes());
    h.run_steps(1);
    assert_eq!(h.state().content(), &before);
    let notice = crate::support::status(&h)["notice"]
        .as_str()
        .unwrap()
        .to_owned();
    assert!(notice.contains("row 6"), "{notice}");
}

/// The fuzzer's two recordings (which it mutates a third of its CSV cases
/// from) import as they are: a joint one and an end-effector one, each one
/// more demonstration.
#[test]
fn the_fuzzers_recordings_import_unmutated() {
    for (i, text) in lfd_studio::fuzz::recording_bases().iter().enumerate() {
        let mut studio = lfd_studio::Studio::new(Session::sample());
        let before = studio.content().demos.len();
        assert!(
            studio.import_csv_text("base.csv", text),
            "base {i}: {:?}",
            studio.ui.notice
        );
        assert_eq!(studio.content().demos.len(), before + 1, "base {i}");
    }
}
