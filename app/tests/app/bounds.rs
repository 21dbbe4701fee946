//! Issue 27: the modes' work is bounded and every action leaves a session
//! that saves and opens equal. The two sessions that hung the page (a CBA
//! lap whose linear SVM is never confident; a clone on a road 1.4·10⁹ m
//! long) and their classes: roads over `MAX_ROAD_LENGTH`, sessions over
//! `POLICY_PAIRS`, fits over `MAX_FIT_WORK`, pair sets with stray states
//! or weights, a camera zoom the UI rounded out of range.
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

use lfd_studio::fuzz::modes::saves_and_opens_equal;
use lfd_studio::modes::policies;
use lfd_studio::{Session, Studio};

/// The first hang, as filed: a CBA lap with a linear SVM on two teacher
/// pairs on the sample track, threshold 1 (the SVM's confidence
/// `1 − exp(−margin)` never reaches it: every step asks).
const NEVER_CONFIDENT_CBA: &str = r#"{"demos":[],"format":"lfd-studio-session","models":{"duration_scale":4.0,"kind":"lpv_ds","settings":{"lpv_ds":{"goal":null,"max_k":20,"start":null}}},"policies":{"aggregated":{"actions":[],"states":[]},"aggregated_poses":[],"beta":{"kind":"decay","p":2.0},"cba_threshold":1.0,"frames_per_step":2,"learner":{"c":1.0,"kind":"linear_svm"},"road":null,"teacher":{"actions":[0.0,0.09983341664682815],"states":[[0.0,1.0,0.0],[2.9552020666133954e-10,0.7648421872844885,0.01]]},"teacher_poses":[{"heading":0.0,"x":0.0,"y":0.0},{"heading":0.0,"x":1.0,"y":0.0}]},"version":3}"#;

/// The second, as filed: GMR cloned on a straight road 1.4·10⁹ m long.
const ENDLESS_ROAD: &str = r#"{"demos":[],"format":"lfd-studio-session","policies":{"aggregated":{"actions":[],"states":[]},"aggregated_poses":[],"beta":{"kind":"decay","p":2.0},"cba_threshold":1.0,"frames_per_step":2,"learner":{"k":4,"kind":"gmr"},"road":{"centre":[[0.0,0.0],[1000000000.0,1000000000.0]],"closed":false,"width":4.0},"teacher":{"actions":[0.0,0.09983341664682815,0.19866933079506122,0.2955202066613396,0.3894183423086505],"states":[[0.0,1.0,0.0],[295520206.6613395,0.7648421872844885,0.01],[564642473.3950354,0.16996714290024104,0.02],[783326909.6274832,-0.5048461045998571,0.03],[932039085.9672263,-0.9422223406686581,0.04]]},"teacher_poses":[{"heading":0.0,"x":0.0,"y":0.0},{"heading":0.0,"x":1.0,"y":0.0},{"heading":0.0,"x":2.0,"y":0.0},{"heading":0.0,"x":3.0,"y":0.0},{"heading":0.0,"x":4.0,"y":0.0}]},"version":3}"#;

fn notice(studio: &Studio) -> String {
    studio
        .ui
        .notice
        .as_ref()
        .map(|n| n.text.clone())
        .unwrap_or_default()
}

/// The filed β (`p = 2`) is outside 0…1: the first session is refused on
/// it; with a valid β the CBA lap runs to its end and its pairs save.
#[test]
fn the_never_confident_cba_lap_finishes_and_saves() {
    let e = Session::from_json(NEVER_CONFIDENT_CBA)
        .unwrap_err()
        .to_string();
    assert!(e.contains("policies.beta.p is 2"), "{e}");
    let fixed = NEVER_CONFIDENT_CBA.replace(r#""p":2.0"#, r#""p":0.5"#);
    let mut studio = Studio::new(Session::from_json(&fixed).unwrap());
    policies::action(&mut studio, "cba").unwrap();
    let said = notice(&studio);
    assert!(said.starts_with("CBA: the learner asked"), "{said}");
    let policies = &studio.content().policies;
    let lap = policies.task().lap_steps();
    // Every step asked (the SVM is never sure); the lap stays one lap.
    assert!(
        policies.aggregated.len() <= lap,
        "{}",
        policies.aggregated.len()
    );
    assert!(policies.aggregated.len() > 10, "{said}");
    assert_eq!(policies.aggregated.len(), policies.aggregated_poses.len());
    saves_and_opens_equal(&studio).unwrap();
}

/// A road over 1 km is refused when the file is read, naming the field
/// and the bound; the filed teacher's states (10⁸ m off a 4 m road) on the
/// sample track clone and roll out within a lap.
#[test]
fn the_endless_road_is_refused_on_opening_and_its_pairs_clone_within_a_lap() {
    let e = Session::from_json(ENDLESS_ROAD).unwrap_err().to_string();
    assert!(
        e.contains("policies") && e.contains("a road may be at most 1000 m"),
        "{e}"
    );
    let sample_track = ENDLESS_ROAD
        .replace(
            r#"{"centre":[[0.0,0.0],[1000000000.0,1000000000.0]],"closed":false,"width":4.0}"#,
            "null",
        )
        .replace(r#""p":2.0"#, r#""p":0.5"#);
    let mut studio = Studio::new(Session::from_json(&sample_track).unwrap());
    policies::action(&mut studio, "clone").unwrap();
    let fit_error = notice(&studio);
    match &policies::state(&studio).unwrap().rollout {
        Some((drive, _)) => {
            assert!(drive.poses.len() <= studio.content().policies.task().lap_steps());
        }
        // GMR with K = 4 on 5 pairs: an error the user reads, or a lap.
        None => assert!(!fit_error.is_empty()),
    }
    saves_and_opens_equal(&studio).unwrap();
}

fn with_policies(change: impl FnOnce(&mut serde_json::Value)) -> Result<Session, String> {
    let mut v: serde_json::Value = serde_json::from_str(&Session::sample().to_json()).unwrap();
    change(&mut v["policies"]);
    Session::from_json(&v.to_string()).map_err(|e| e.to_string())
}

/// The limits' edges: a 1 km road opens and a lap on it is 4 000 steps;
/// pair sets with a stray state or weight (which a later push would pair
/// wrongly) are refused; more than `POLICY_PAIRS` pairs are refused.
#[test]
fn policy_content_is_held_to_its_limits_on_opening() {
    let road = with_policies(|p| {
        p["road"] = serde_json::json!({"centre": [[0.0, 0.0], [1000.0, 0.0]], "closed": false, "width": 4.0});
    })
    .unwrap();
    assert_eq!(road.content.policies.task().lap_steps(), 4000);
    let stray_state = with_policies(|p| {
        p["aggregated"] = serde_json::json!({"states": [[]], "actions": []});
    })
    .unwrap_err();
    assert!(
        stray_state.contains("policies.aggregated: 1 states and 0 weights but no actions"),
        "{stray_state}"
    );
    let stray_weights = with_policies(|p| {
        p["aggregated"] = serde_json::json!({"states": [], "actions": [], "weights": [1.0, 2.0]});
    })
    .unwrap_err();
    assert!(
        stray_weights.contains("0 states and 2 weights"),
        "{stray_weights}"
    );
    let limit = lfd_studio::limits::POLICY_PAIRS;
    let too_many = with_policies(|p| {
        let n = limit + 1;
        p["teacher"] = serde_json::json!({
            "states": vec![[0.0, 0.0, 0.0]; n],
            "actions": vec![0.0; n],
        });
    })
    .unwrap_err();
    assert!(
        too_many.contains("more than a session may hold (10000)"),
        "{too_many}"
    );
}

/// An action that would add a lap of pairs beyond `POLICY_PAIRS` says so
/// and changes nothing.
#[test]
fn an_action_past_the_pair_limit_is_refused_and_changes_nothing() {
    let limit = lfd_studio::limits::POLICY_PAIRS;
    let session = with_policies(|p| {
        let n = limit - 10;
        let states: Vec<[f64; 3]> = (0..n).map(|i| [(i % 7) as f64 * 0.1, 0.0, 0.0]).collect();
        p["teacher"] = serde_json::json!({"states": states, "actions": vec![0.0; n]});
    })
    .unwrap();
    let mut studio = Studio::new(session);
    let revision = studio.doc.revision();
    for name in ["expert-lap", "dagger", "cba", "drive"] {
        policies::action(&mut studio, name).unwrap();
        let said = notice(&studio);
        assert!(
            said.contains("beyond the 10000 a session holds"),
            "{name}: {said}"
        );
        assert_eq!(studio.doc.revision(), revision, "{name}");
    }
}

/// A learner whose fit is over the work bound (GPR on every pair of an
/// expert lap with 5 000 points allowed) is refused with what to lower,
/// and the session still saves.
#[test]
fn a_fit_over_the_work_bound_is_a_notice_not_a_freeze() {
    let mut studio = Studio::new(Session::sample());
    policies::action(&mut studio, "expert-lap").unwrap();
    policies::action(&mut studio, "expert-lap").unwrap();
    policies::action(&mut studio, "expert-lap").unwrap();
    studio.edit(|c| {
        c.policies.learner = lfd_core::policy::Learner::Gpr {
            length_scale: 1.0,
            noise: 0.01,
            max_points: 5000,
        }
    });
    policies::action(&mut studio, "clone").unwrap();
    let said = notice(&studio);
    assert!(said.contains("lower max_points"), "{said}");
    saves_and_opens_equal(&studio).unwrap();
}

/// The camera fit rounds its zoom to f32: it lands inside the range a
/// session may hold, however small the screen or large the demos.
#[test]
fn the_ui_keeps_the_camera_inside_the_saved_range() {
    use lfd_studio::limits::{clamp_zoom, ZOOM};
    for z in [0.0, 1e-300, 1e-7, 1e-6, 1.0, 1e7, f64::INFINITY, f64::NAN] {
        let stored = f64::from(clamp_zoom(z));
        assert!(ZOOM.contains(&stored), "{z} → {stored}");
    }
    // 1e-6 itself rounds below 1e-6 in f32: the UI never stores it.
    assert!(f64::from(1e-6_f32) < 1e-6);
}
