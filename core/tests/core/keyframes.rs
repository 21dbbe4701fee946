//! Keyframes: Douglas–Peucker keeps the corners of a polyline, the spline
//! passes through the mean keyframes at their times and is C² continuous,
//! the keyframe variance is the demos' sample covariance, new ends move the
//! reproduction, and the reproduction follows the aligned mean within the
//! tolerance the keyframes were extracted at.
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

use lfd_core::keyframes::{douglas_peucker, KeyframeParams, Keyframes};
use lfd_core::movement::{MovementModel, ReproduceConfig};
use lfd_core::trajectory::Stroke;

#[test]
fn douglas_peucker_keeps_the_corners() {
    // An L-shaped polyline sampled densely: 0→(10,0)→(10,10).
    let mut points = Vec::new();
    for i in 0..=20 {
        points.extend([i as f64 * 0.5, 0.0]);
    }
    for i in 1..=20 {
        points.extend([10.0, i as f64 * 0.5]);
    }
    assert_eq!(
        douglas_peucker(&points, 2, 0.1, 100).unwrap(),
        vec![0, 20, 40]
    );
    // A cap keeps only the ends.
    assert_eq!(douglas_peucker(&points, 2, 0.1, 2).unwrap(), vec![0, 40]);
    assert!(douglas_peucker(&points[..2], 2, 0.1, 10).is_err());
    assert!(douglas_peucker(&[0.0, f64::NAN, 1.0, 1.0], 2, 0.1, 10).is_err());
}

fn aligned_waves() -> Vec<Stroke> {
    (0..4)
        .map(|k| {
            let t: Vec<f64> = (0..200).map(|i| i as f64 / 199.0 * 2.0).collect();
            let pos = t
                .iter()
                .flat_map(|&ti| [100.0 * ti, 40.0 * (2.0 * ti).sin() + 3.0 * k as f64])
                .collect();
            Stroke::new(2, t, pos).unwrap()
        })
        .collect()
}

#[test]
fn the_reproduction_passes_through_the_keyframes_and_follows_the_mean() {
    let demos = aligned_waves();
    let params = KeyframeParams::default();
    let model = params.extract(&demos).unwrap();
    assert!(model.times.len() >= 3 && model.times.len() <= params.max_keyframes);
    // Through every mean keyframe at its time.
    let at = model.positions_at(&model.times);
    for (j, m) in model.means.iter().enumerate() {
        assert!((at[2 * j] - m[0]).abs() < 1e-9 && (at[2 * j + 1] - m[1]).abs() < 1e-9);
    }
    // The variance across demos: y is offset by 0, 3, 6, 9 → var 11.25.
    for c in &model.covariances {
        assert!(c[0].abs() < 1e-9 && (c[3] - 11.25).abs() < 1e-9, "{c:?}");
    }
    // C²: second differences agree across a knot (from both sides).
    let knot = model.times[1];
    let h = 1e-3;
    let second = |t: f64| {
        let p = model.positions_at(&[t - h, t, t + h]);
        (p[1] - 2.0 * p[3] + p[5]) / (h * h)
    };
    assert!(
        (second(knot - 2.0 * h) - second(knot + 2.0 * h)).abs()
            < 1e-2 * second(knot).abs().max(1.0)
    );
    // The keyframes' polyline is within the Douglas–Peucker tolerance
    // (2 % of the 200-unit extent) of the mean everywhere; on a path this
    // smooth the spline through the same points is too (measured 0.7 %).
    let r = model.reproduce(&ReproduceConfig::new(200)).unwrap();
    let mean = lfd_core::metrics::mean_stroke(&demos).unwrap();
    let rmse = lfd_core::metrics::rmse(&r.trajectory, &mean).unwrap();
    assert!(rmse < params.tolerance * 200.0, "RMSE {rmse}");
    assert!(r.covariances.as_ref().unwrap().len() == 200 * 4);
    // New ends move the reproduction's ends.
    let mut moved = ReproduceConfig::new(50);
    moved.start = Some(vec![-10.0, 5.0]);
    moved.goal = Some(vec![250.0, 20.0]);
    let r = model.reproduce(&moved).unwrap();
    assert_eq!(r.trajectory.point(0), &[-10.0, 5.0]);
    assert_eq!(r.trajectory.point(49), &[250.0, 20.0]);
}

#[test]
fn bad_keyframes_are_typed_errors() {
    assert!(Keyframes::new(vec![0.0], vec![vec![1.0, 2.0]], None).is_err());
    assert!(Keyframes::new(vec![0.0, 0.0], vec![vec![1.0, 2.0], vec![2.0, 3.0]], None).is_err());
    assert!(Keyframes::new(vec![0.0, 1.0], vec![vec![1.0, 2.0], vec![2.0]], None).is_err());
    assert!(Keyframes::new(
        vec![0.0, 1.0],
        vec![vec![1.0, f64::NAN], vec![2.0, 3.0]],
        None
    )
    .is_err());
    let placed = Keyframes::new(
        vec![0.0, 1.0, 3.0],
        vec![vec![0.0, 0.0], vec![1.0, 2.0], vec![4.0, 0.0]],
        None,
    )
    .unwrap();
    let json = serde_json::to_value(&placed).unwrap();
    assert_eq!(
        serde_json::from_value::<Keyframes>(json.clone()).unwrap(),
        placed
    );
    let mut bad = json;
    bad["times"] = serde_json::json!([0.0, 2.0, 1.0]);
    assert!(serde_json::from_value::<Keyframes>(bad).is_err());
    let params = KeyframeParams {
        tolerance: -1.0,
        ..KeyframeParams::default()
    };
    assert!(params.extract(&aligned_waves()).is_err());
    let mut uneven = aligned_waves();
    uneven[1] = uneven[1].resample_time(50).unwrap();
    assert!(KeyframeParams::default().extract(&uneven).is_err());
}
