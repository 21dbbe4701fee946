//! The shared metrics against values derived by hand.
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

use lfd_core::metrics::{evaluate, mean_squared_jerk, mean_stroke, rmse};
use lfd_core::trajectory::Stroke;

#[test]
fn hand_computed_values() {
    let times: Vec<f64> = (0..8).map(f64::from).collect();
    let a = Stroke::new(1, times.clone(), (0..8).map(f64::from).collect()).unwrap();
    let b = Stroke::new(1, times, (1..9).map(f64::from).collect()).unwrap();
    assert!((rmse(&a, &b).unwrap() - 1.0).abs() < 1e-12);
    let m = evaluate(&a, &b, 8).unwrap();
    assert!((m.final_error - 1.0).abs() < 1e-12);
    // DTW warps b = a + 1 onto a: only the two end matches cost 1 each.
    assert!((m.dtw - 2.0).abs() < 1e-12);
    assert!(m.jerk < 1e-18, "a line has no jerk");
    assert_eq!(mean_stroke(&[a.clone(), b]).unwrap().point(0), &[0.5]);
    assert!(rmse(&a, &Stroke::new(1, vec![0.0], vec![0.0]).unwrap()).is_err());
}

#[test]
fn jerk_of_a_cubic() {
    // x = t³ has jerk 6 everywhere; finite differences are exact inside.
    let times: Vec<f64> = (0..200).map(|i| f64::from(i) * 0.01).collect();
    let pos: Vec<f64> = times.iter().map(|t| t * t * t).collect();
    let s = Stroke::new(1, times, pos).unwrap();
    let j = mean_squared_jerk(&s).unwrap();
    // The value is 36 up to rounding: the differences of t³ sampled at 0.01
    // carry ~1e-16 relative error per sample, amplified by 1/h³ = 1e6 over
    // three differences, so 36.000000000016 here; 1e-9 is far below any
    // formula error (a wrong stencil or a missing factor is off by > 1e-2).
    assert!((j - 36.0).abs() < 1e-9, "{j}");
    let line = Stroke::new(
        1,
        (0..50).map(f64::from).collect(),
        (0..50).map(f64::from).collect(),
    )
    .unwrap();
    assert!(mean_squared_jerk(&line).unwrap() < 1e-18);
}
