//! DMPs: reproduction accuracy, convergence to any goal (also start = goal),
//! time scaling, DMP + GMR against single-demo DMPs, bad input.
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

use lfd_core::dmp::{DmpConfig, DmpGmr, DmpParams, Regression, Scaling};
use lfd_core::gmm::GmmParams;
use lfd_core::metrics::{mean_stroke, rmse};
use lfd_core::trajectory::Stroke;

/// A smooth 2-D writing-like motion over `duration` seconds, 200 samples.
fn demo(amplitude: f64, phase_shift: f64) -> Stroke {
    let n = 200;
    let duration = 1.5;
    let times: Vec<f64> = (0..n)
        .map(|i| duration * i as f64 / (n - 1) as f64)
        .collect();
    let pos = times
        .iter()
        .flat_map(|t| {
            let u = t / duration;
            let s = 10.0 * u.powi(3) - 15.0 * u.powi(4) + 6.0 * u.powi(5);
            [
                100.0 * s,
                amplitude * (std::f64::consts::TAU * s + phase_shift).sin()
                    - amplitude * phase_shift.sin()
                    + 20.0 * s,
            ]
        })
        .collect();
    Stroke::new(2, times, pos).unwrap()
}

fn extent(s: &Stroke) -> f64 {
    s.bounds().iter().map(|(a, b)| b - a).fold(0.0, f64::max)
}

#[test]
fn reproduces_its_demonstration_within_one_percent() {
    let d = demo(40.0, 0.0);
    for scaling in [Scaling::Classic, Scaling::Hoffmann] {
        // Least squares reaches 1% with 30 basis functions; locally weighted
        // regression (each weight fitted alone) needs more.
        for (regression, n_basis) in [(Regression::LeastSquares, 30), (Regression::Lwr, 60)] {
            let dmp = DmpParams::new(n_basis)
                .scaling(scaling)
                .regression(regression)
                .fit(&d)
                .unwrap();
            let out = dmp
                .rollout(&DmpConfig {
                    dt: Some(d.duration() / 199.0),
                    ..DmpConfig::default()
                })
                .unwrap();
            assert_eq!(out.len(), 200);
            let err = rmse(&out, &d).unwrap();
            assert!(
                err < 0.01 * extent(&d),
                "{scaling:?}/{regression:?}: RMSE {err} vs extent {}",
                extent(&d)
            );
        }
    }
}

#[test]
fn doubling_tau_traces_the_same_path_in_twice_the_time() {
    let d = demo(40.0, 0.0);
    let dmp = DmpParams::new(30).fit(&d).unwrap();
    let fast = dmp
        .rollout(&DmpConfig {
            tau: Some(d.duration()),
            dt: Some(0.01),
            ..Default::default()
        })
        .unwrap();
    let slow = dmp
        .rollout(&DmpConfig {
            tau: Some(2.0 * d.duration()),
            dt: Some(0.02),
            ..Default::default()
        })
        .unwrap();
    assert_eq!(fast.len(), slow.len());
    assert!((slow.duration() - 2.0 * fast.duration()).abs() < 1e-9);
    let err = rmse(&fast, &slow).unwrap();
    assert!(err < 1e-3 * extent(&d), "paths differ by {err}");
}

#[test]
fn goal_change_and_start_equals_goal() {
    let d = demo(40.0, 0.0);
    let dmp = DmpParams::new(30).fit(&d).unwrap();
    // The goal moved toward the start (movement_primitives #70): no blow-up.
    let goal = vec![10.0, 5.0];
    let out = dmp
        .rollout(&DmpConfig {
            goal: Some(goal.clone()),
            horizon: Some(2.0),
            ..Default::default()
        })
        .unwrap();
    let end = out.point(out.len() - 1);
    assert!(
        (end[0] - goal[0]).abs() < 0.5 && (end[1] - goal[1]).abs() < 0.5,
        "{end:?}"
    );
    let peak = out
        .points()
        .map(|p| p[0].abs().max(p[1].abs()))
        .fold(0.0, f64::max);
    assert!(
        peak < 3.0 * extent(&d),
        "rollout stays bounded, peak {peak}"
    );
}

#[test]
fn a_demo_that_returns_to_its_start() {
    // pydmps #5: start = goal in the demonstration.
    let n = 150;
    let times: Vec<f64> = (0..n).map(|i| i as f64 / (n - 1) as f64).collect();
    // A loop drawn from rest to rest (minimum-jerk progress along it).
    let pos: Vec<f64> = times
        .iter()
        .flat_map(|t| {
            let s = std::f64::consts::TAU * (10.0 * t.powi(3) - 15.0 * t.powi(4) + 6.0 * t.powi(5));
            [30.0 * s.sin(), 30.0 * (1.0 - s.cos())]
        })
        .collect();
    let circle = Stroke::new(2, times, pos).unwrap();
    // Classic scaling cannot learn it and says so.
    let err = DmpParams::new(30)
        .scaling(Scaling::Classic)
        .fit(&circle)
        .unwrap_err();
    assert!(err.to_string().contains("Hoffmann"), "{err}");
    // Hoffmann scaling learns and reproduces it.
    let dmp = DmpParams::new(40)
        .scaling(Scaling::Hoffmann)
        .fit(&circle)
        .unwrap();
    let out = dmp
        .rollout(&DmpConfig {
            dt: Some(1.0 / 149.0),
            ..Default::default()
        })
        .unwrap();
    assert!(rmse(&out, &circle).unwrap() < 0.02 * extent(&circle));
}

#[test]
fn dmp_gmr_reproduces_the_mean_better_than_any_single_demo_dmp() {
    let demos: Vec<Stroke> = [
        (35.0, 0.0),
        (45.0, 0.2),
        (40.0, -0.2),
        (38.0, 0.1),
        (42.0, -0.1),
    ]
    .iter()
    .map(|&(a, p)| demo(a, p))
    .collect();
    let mean = mean_stroke(&demos).unwrap();
    let config = DmpConfig {
        start: Some(mean.point(0).to_vec()),
        goal: Some(mean.point(mean.len() - 1).to_vec()),
        dt: Some(mean.duration() / 199.0),
        ..Default::default()
    };
    let params = DmpParams::new(30);
    let combined = DmpGmr::fit(&params, &GmmParams::new(8).regularization(1e-4), &demos).unwrap();
    let combined_err = rmse(&combined.rollout(&config).unwrap(), &mean).unwrap();
    for (i, d) in demos.iter().enumerate() {
        let single = params.fit(d).unwrap();
        let single_err = rmse(&single.rollout(&config).unwrap(), &mean).unwrap();
        assert!(
            combined_err < single_err,
            "demo {i}: DMP+GMR {combined_err} vs single {single_err}"
        );
    }
}

#[test]
fn bad_input_is_a_typed_error() {
    let one = Stroke::new(2, vec![0.0], vec![1.0, 2.0]).unwrap();
    assert!(DmpParams::new(30).fit(&one).is_err());
    let frozen = Stroke::new(1, vec![0.0, 0.0, 0.0], vec![1.0, 2.0, 3.0]).unwrap();
    assert!(DmpParams::new(30).fit(&frozen).is_err(), "zero duration");
    assert!(DmpParams::new(1).fit(&demo(40.0, 0.0)).is_err());
    let dmp = DmpParams::new(30).fit(&demo(40.0, 0.0)).unwrap();
    for config in [
        DmpConfig {
            tau: Some(0.0),
            ..Default::default()
        },
        DmpConfig {
            tau: Some(f64::NAN),
            ..Default::default()
        },
        DmpConfig {
            goal: Some(vec![f64::NAN, 0.0]),
            ..Default::default()
        },
        DmpConfig {
            goal: Some(vec![1.0]),
            ..Default::default()
        },
        DmpConfig {
            dt: Some(-1.0),
            ..Default::default()
        },
    ] {
        assert!(dmp.rollout(&config).is_err(), "{config:?}");
    }
}

#[cfg(not(target_arch = "wasm32"))]
mod properties {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        #[test]
        fn converges_to_any_goal(sx in -200.0..200.0f64, sy in -200.0..200.0f64,
                                 gx in -200.0..200.0f64, gy in -200.0..200.0f64,
                                 same in any::<bool>(), hoffmann in any::<bool>()) {
            let d = demo(40.0, 0.0);
            let scaling = if hoffmann { Scaling::Hoffmann } else { Scaling::Classic };
            let dmp = DmpParams::new(30).scaling(scaling).fit(&d).unwrap();
            let start = vec![sx, sy];
            let goal = if same { start.clone() } else { vec![gx, gy] };
            let out = dmp.rollout(&DmpConfig { start: Some(start), goal: Some(goal.clone()), horizon: Some(3.0), ..Default::default() }).unwrap();
            let end = out.point(out.len() - 1);
            let scale = 1.0 + (goal[0].abs() + goal[1].abs());
            prop_assert!((end[0] - goal[0]).abs() < 1e-2 * scale && (end[1] - goal[1]).abs() < 1e-2 * scale,
                "end {:?} goal {:?}", end, goal);
            prop_assert!(out.positions().iter().all(|v| v.is_finite()));
        }
    }
}
