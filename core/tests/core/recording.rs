//! Recordings robots write: Baxter's joint recorder layout (and the
//! studio's export, a generic file, a subset of joints), end-effector
//! `time,x,y,z` on a tilted plane found by PCA, and bad files with located
//! errors.
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

use lfd_core::arm::{Arm, IkOptions, IkTarget, Joints, Page};
use lfd_core::nalgebra::Vector3;
use lfd_core::recording::{
    is_recording, EndEffectorRecording, JointRecording, WritingPlane, CONTACT,
};

/// The strokes of 十 on the page (metres from its centre: a 6 cm bar, then
/// a 6 cm post), 100 samples each, with a 3 cm lift between them: the page
/// point and height of each sample.
fn shi_on_the_page() -> Vec<(f64, f64, f64)> {
    let mut path = Vec::new();
    for i in 0..100 {
        path.push((-0.03 + 0.06 * f64::from(i) / 99.0, 0.0, 0.0));
    }
    for i in 1..=20 {
        let s = f64::from(i) / 21.0;
        let lift = 0.03 * (std::f64::consts::PI * s).sin();
        path.push((0.03 * (1.0 - s), 0.03 * s, lift));
    }
    for i in 0..100 {
        path.push((0.0, 0.03 - 0.06 * f64::from(i) / 99.0, 0.0));
    }
    path
}

/// Joint angles along 十 by the arm's IK (the pen into the page), as a
/// writer at 100 Hz whose clock jitters by ±2 ms.
fn shi_joints(arm: &Arm, page: &Page) -> (Vec<f64>, Vec<Joints>) {
    let targets: Vec<IkTarget> = shi_on_the_page()
        .iter()
        .map(|&(u, v, h)| IkTarget {
            tip: page.point(u, v, h),
            axis: Some(-page.normal()),
        })
        .collect();
    let seed = arm
        .solve_ik(&targets[0], &Arm::writing_posture(), &IkOptions::default())
        .joints;
    let solutions = arm.follow(&targets, &seed, &IkOptions::default());
    assert!(solutions.iter().all(|s| s.converged));
    let times = (0..targets.len())
        .map(|i| 12.5 + 0.01 * i as f64 + 0.002 * ((i * 7 % 5) as f64 / 4.0 - 0.5))
        .collect();
    (times, solutions.iter().map(|s| s.joints).collect())
}

/// The joint recorder's layout: both arms, grippers, `%f` times.
fn baxter_csv(times: &[f64], joints: &[Joints]) -> String {
    let arm = |side: &str| {
        ["s0", "s1", "e0", "e1", "w0", "w1", "w2"]
            .iter()
            .map(|j| format!("{side}_{j}"))
            .collect::<Vec<_>>()
            .join(",")
    };
    let mut out = format!(
        "time,{},left_gripper,{},right_gripper\n",
        arm("left"),
        arm("right")
    );
    for (t, q) in times.iter().zip(joints) {
        let left: Vec<String> = q.iter().map(|v| format!("{v}")).collect();
        out.push_str(&format!(
            "{t:.6},{},100.0,0.1,-0.5,0.2,1.0,0.3,0.9,0.0,0.0\n",
            left.join(",")
        ));
    }
    out
}

/// A Baxter recording of 十 reads back as two strokes (the lift cut out by
/// the tip's height) whose points are the page points written, in
/// millimetres with y down, to the IK's tip tolerance; the other arm and
/// the grippers are ignored and reported.
#[test]
fn a_baxter_joint_recording_becomes_the_strokes_it_wrote() {
    let (arm, page) = (Arm::baxter_left(), Page::default());
    let (times, joints) = shi_joints(&arm, &page);
    let text = baxter_csv(&times, &joints);
    assert!(is_recording(&text));
    let recording = JointRecording::from_csv(&text).unwrap();
    assert_eq!(recording.arm, "left");
    assert_eq!(recording.times[0], 0.0);
    assert_eq!(
        recording.ignored,
        [
            "left_gripper",
            "right_s0",
            "right_s1",
            "right_e0",
            "right_e1",
            "right_w0",
            "right_w1",
            "right_w2",
            "right_gripper"
        ]
    );
    let (demo, report) = recording.demonstration(&arm, &page).unwrap();
    assert_eq!(demo.strokes().len(), 2, "{}", report.summary());
    assert_eq!(report.samples, 220);
    assert!(report.held.is_empty());
    // Pen-down samples: 100 each, plus any lift sample still within the
    // contact height (the lift's first and last: 3 cm · sin(π/21) = 4.5 mm).
    let written: Vec<[f64; 2]> = shi_on_the_page()
        .iter()
        .filter(|p| p.2 <= CONTACT)
        .map(|&(u, v, _)| [1e3 * u, -1e3 * v])
        .collect();
    let read: Vec<[f64; 2]> = demo
        .strokes()
        .iter()
        .flat_map(|s| s.points().map(|p| [p[0], p[1]]).collect::<Vec<_>>())
        .collect();
    assert_eq!(read.len(), written.len());
    // The IK converged within its position tolerance (metres → mm).
    let tolerance = 1e3 * IkOptions::default().position_tolerance;
    for (a, b) in read.iter().zip(&written) {
        let miss = (a[0] - b[0]).hypot(a[1] - b[1]);
        assert!(miss <= tolerance * (1.0 + 1e-9), "{miss} mm off");
    }
}

/// The studio's export (`time,left_s0,…`), a generic seven-column file, the
/// right arm alone, and a file without W2 (held at 0, reported).
#[test]
fn other_joint_layouts_are_read() {
    let (arm, page) = (Arm::baxter_left(), Page::default());
    let (times, joints) = shi_joints(&arm, &page);
    let rows = |names: &str, skip_w2: bool| {
        let mut out = format!("time,{names}\n");
        for (t, q) in times.iter().zip(&joints) {
            let n = if skip_w2 { 6 } else { 7 };
            let values: Vec<String> = q.iter().take(n).map(|v| v.to_string()).collect();
            out.push_str(&format!("{t},{}\n", values.join(",")));
        }
        out
    };
    let generic = JointRecording::from_csv(&rows("j1,j2,j3,j4,j5,j6,j7", false)).unwrap();
    assert_eq!(generic.arm, "generic");
    assert_eq!(generic.joints, joints);
    let right = JointRecording::from_csv(&rows(
        "right_s0,right_s1,right_e0,right_e1,right_w0,right_w1,right_w2",
        false,
    ))
    .unwrap();
    assert_eq!(right.arm, "right");
    assert_eq!(right.joints, joints);
    let without_w2 = JointRecording::from_csv(&rows(
        "left_s0,left_s1,left_e0,left_e1,left_w0,left_w1",
        true,
    ))
    .unwrap();
    assert!(without_w2.joints.iter().all(|q| q[6] == 0.0));
    let (_, report) = without_w2.demonstration(&arm, &page).unwrap();
    assert_eq!(report.held, ["W2"]);
    // The studio's own export writes `time`, which reads back.
    let trajectory = lfd_core::arm::JointTrajectory {
        dt: 0.01,
        joints: joints.clone(),
    };
    let exported = JointRecording::from_csv(&trajectory.to_csv()).unwrap();
    assert_eq!(exported.arm, "left");
    for (a, b) in exported.joints.iter().zip(&joints) {
        assert!((a - b).amax() < 1e-12);
    }
}

/// Writing on a tilted plane (normal (0.2, 0.1, 1), normalised) with a 4 cm
/// lift between two strokes (its first sample 6 mm up, beyond the contact
/// height) and ±0.2 mm of noise along the normal: the
/// plane is found within 0.5° (the noise over a 6 cm extent tilts a least
/// squares plane by ~0.2 mm / 6 cm ≈ 0.2°), its residual is the noise's
/// RMS (0.2 mm / √3 for uniform noise, within 20 %), and the strokes keep
/// their in-plane lengths (6 cm each) to the noise.
#[test]
fn an_end_effector_recording_finds_its_writing_plane() {
    let normal = Vector3::new(0.2, 0.1, 1.0).normalize();
    let right = Vector3::new(1.0, 0.0, -0.2).normalize();
    let up = normal.cross(&right);
    let origin = Vector3::new(0.6, 0.2, -0.2);
    let mut text = String::from("time,x,y,z,qx,qy,qz,qw\n");
    let noise = |i: usize| 2e-4 * (((i * 7919) % 1000) as f64 / 500.0 - 1.0);
    for (i, (u, v, h)) in shi_on_the_page().into_iter().enumerate() {
        let h = if h > 0.0 { h * 4.0 / 3.0 } else { h };
        let p = origin + right * u + up * v + normal * (h + noise(i));
        text.push_str(&format!(
            "{},{},{},{},0,0,0,1\n",
            0.01 * i as f64,
            p.x,
            p.y,
            p.z
        ));
    }
    let recording = EndEffectorRecording::from_csv(&text).unwrap();
    assert_eq!(recording.ignored, ["qx", "qy", "qz", "qw"]);
    let (demo, report, plane) = recording.demonstration().unwrap();
    let found = Vector3::from(plane.normal);
    let angle = found.dot(&normal).clamp(-1.0, 1.0).acos().to_degrees();
    assert!(angle < 0.5, "normal off by {angle}°");
    let expected = 2e-4 / 3f64.sqrt();
    assert!(
        (plane.residual - expected).abs() < 0.2 * expected,
        "residual {} vs {expected}",
        plane.residual
    );
    assert_eq!(demo.strokes().len(), 2, "{}", report.summary());
    for s in demo.strokes() {
        let (a, b) = (s.point(0), s.point(s.len() - 1));
        let length = (b[0] - a[0]).hypot(b[1] - a[1]);
        assert!((length - 60.0).abs() < 1.0, "stroke of {length} mm");
    }
    // In a plane fitted to a line there is none.
    let line = "time,x,y,z\n0,0,0,0\n1,1,0,0\n2,2,0,0\n3,3,0,0\n";
    assert!(WritingPlane::fit(&EndEffectorRecording::from_csv(line).unwrap().points).is_err());
}

/// Bad files: the row (line of the file), the column and its name.
#[test]
fn a_bad_recording_says_where() {
    let head = "time,left_s0,left_s1,left_e0,left_e1,left_w0,left_w1,left_w2\n";
    let good = "0.0,0,0,0,0,0,0,0\n0.01,0,0,0,0,0,0,0\n";
    let bad_number = format!("{head}{good}0.02,0,0,abc,0,0,0,0\n");
    let e = JointRecording::from_csv(&bad_number)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("row 4") && e.contains("column 4") && e.contains("left_e0"),
        "{e}"
    );
    let nan = format!("{head}{good}0.02,0,0,0,0,NaN,0,0\n");
    let e = JointRecording::from_csv(&nan).unwrap_err().to_string();
    assert!(e.contains("row 4") && e.contains("left_w0"), "{e}");
    let backwards = format!("{head}{good}0.005,0,0,0,0,0,0,0\n");
    let e = JointRecording::from_csv(&backwards)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("row 4") && e.contains("does not come after"),
        "{e}"
    );
    let short_row = format!("{head}{good}0.02,0,0\n");
    let e = JointRecording::from_csv(&short_row)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("row 4") && e.contains("3 values for 8 columns"),
        "{e}"
    );
    let e = JointRecording::from_csv("t,a,b\n0,1,2\n1,2,3\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("first column is `time`"), "{e}");
    let e = JointRecording::from_csv("time,a,b\n0,1,2\n1,2,3\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("no joint columns"), "{e}");
    assert!(JointRecording::from_csv(&format!("{head}0,0,0,0,0,0,0,0\n")).is_err());
    let e = EndEffectorRecording::from_csv("time,x,y\n0,1,2\n1,2,3\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("`z` is missing"), "{e}");
    // A pen that never comes down.
    let (arm, page) = (Arm::baxter_left(), Page::default());
    let up = format!("{head}0,0,0,0,0,0,0,0\n1,0.1,0,0,0,0,0,0\n");
    let e = JointRecording::from_csv(&up)
        .unwrap()
        .demonstration(&arm, &page)
        .unwrap_err()
        .to_string();
    assert!(e.contains("never touches"), "{e}");
    assert!(!is_recording("demo,stroke,t,x,y\n"));
}
