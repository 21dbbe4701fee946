//! DTW against a brute-force dynamic programme, dtaidistance's published
//! values, and the path's defining properties.
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

use lfd_core::dtw::{align, barycenter, dtw, medoid, DtwCost, DtwParams, DtwWarning, Reference};
use lfd_core::trajectory::Stroke;

/// The textbook O(N·M) recursion over the full matrix, band by masking.
fn brute_force(a: &[f64], b: &[f64], dim: usize, band: Option<usize>, cost: DtwCost) -> f64 {
    let (n, m) = (a.len() / dim, b.len() / dim);
    let mut d = vec![vec![f64::INFINITY; m + 1]; n + 1];
    d[0][0] = 0.0;
    for i in 1..=n {
        for j in 1..=m {
            if let Some(r) = band {
                if i.abs_diff(j) > r {
                    continue;
                }
            }
            let sq: f64 = (0..dim)
                .map(|k| (a[(i - 1) * dim + k] - b[(j - 1) * dim + k]).powi(2))
                .sum();
            let c = match cost {
                DtwCost::Sum => sq.sqrt(),
                DtwCost::SqrtOfSquares => sq,
            };
            d[i][j] = c + d[i - 1][j - 1].min(d[i - 1][j]).min(d[i][j - 1]);
        }
    }
    match cost {
        DtwCost::Sum => d[n][m],
        DtwCost::SqrtOfSquares => d[n][m].sqrt(),
    }
}

fn check_path(path: &[(usize, usize)], n: usize, m: usize) {
    assert_eq!(path.first(), Some(&(0, 0)));
    assert_eq!(path.last(), Some(&(n - 1, m - 1)));
    for w in path.windows(2) {
        let (di, dj) = (w[1].0 - w[0].0, w[1].1 - w[0].1);
        assert!(
            di <= 1 && dj <= 1 && di + dj >= 1,
            "step {w:?} is not monotone and continuous"
        );
    }
}

fn path_cost(a: &[f64], b: &[f64], dim: usize, path: &[(usize, usize)]) -> f64 {
    path.iter()
        .map(|&(i, j)| {
            (0..dim)
                .map(|k| (a[i * dim + k] - b[j * dim + k]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .sum()
}

#[test]
fn identical_and_shifted_sequences() {
    let a = [0.0, 1.0, 2.0, 3.0, 4.0];
    let r = dtw(&a, &a, 1, &DtwParams::new()).unwrap();
    assert_eq!(r.distance, 0.0);
    assert_eq!(r.path, vec![(0, 0), (1, 1), (2, 2), (3, 3), (4, 4)]);
    // A repeated sample is absorbed by warping.
    let b = [0.0, 1.0, 1.0, 2.0, 3.0, 4.0];
    let r = dtw(&a, &b, 1, &DtwParams::new()).unwrap();
    assert_eq!(r.distance, 0.0);
    check_path(&r.path, 5, 6);
}

#[test]
fn hand_computed_two_dimensional_value() {
    // a = (0,0),(1,0); b = (0,1): both a-points match b's only point.
    let a = [0.0, 0.0, 1.0, 0.0];
    let b = [0.0, 1.0];
    let r = dtw(&a, &b, 2, &DtwParams::new()).unwrap();
    assert!((r.distance - (1.0 + 2f64.sqrt())).abs() < 1e-12);
    let r = dtw(&a, &b, 2, &DtwParams::new().cost(DtwCost::SqrtOfSquares)).unwrap();
    assert!((r.distance - 3f64.sqrt()).abs() < 1e-12);
}

#[test]
fn path_cost_equals_distance_and_matrix_corner() {
    let a: Vec<f64> = (0..40)
        .flat_map(|i| [f64::from(i).sin(), f64::from(i) * 0.1])
        .collect();
    let b: Vec<f64> = (0..31)
        .flat_map(|i| [(f64::from(i) * 1.3).sin(), f64::from(i) * 0.13])
        .collect();
    let r = dtw(&a, &b, 2, &DtwParams::new().band(12).keep_matrix(true)).unwrap();
    check_path(&r.path, 40, 31);
    assert!((path_cost(&a, &b, 2, &r.path) - r.distance).abs() < 1e-9);
    let m = r.matrix.unwrap();
    assert_eq!((m.rows, m.cols), (40, 31));
    assert!((m.get(39, 30) - r.distance).abs() < 1e-12);
    // Outside the band the matrix is infinite, inside finite.
    assert!(m.get(0, 20).is_infinite());
    assert!(m.get(20, 20).is_finite());
    assert!(r.path.iter().all(|&(i, j)| i.abs_diff(j) <= 12));
}

#[test]
fn band_at_least_the_longer_length_equals_unbanded() {
    let a: Vec<f64> = (0..23).map(|i| (f64::from(i) * 0.4).cos()).collect();
    let b: Vec<f64> = (0..17).map(|i| (f64::from(i) * 0.5).cos() + 0.1).collect();
    let free = dtw(&a, &b, 1, &DtwParams::new()).unwrap();
    for band in [23, 24, 100] {
        let banded = dtw(&a, &b, 1, &DtwParams::new().band(band)).unwrap();
        assert_eq!(banded.distance, free.distance);
        assert_eq!(banded.path, free.path);
    }
}

#[test]
fn too_narrow_band_is_widened_with_a_warning() {
    let a: Vec<f64> = (0..30).map(f64::from).collect();
    let b: Vec<f64> = (0..20).map(|i| f64::from(i) * 1.5).collect();
    let r = dtw(&a, &b, 1, &DtwParams::new().band(2)).unwrap();
    assert_eq!(r.band, Some(10));
    assert_eq!(
        r.warning,
        Some(DtwWarning::BandWidened {
            requested: 2,
            used: 10
        })
    );
    assert!(r.warning.unwrap().to_string().contains("widened to 10"));
    check_path(&r.path, 30, 20);
    assert!(r.distance.is_finite());
    assert_eq!(r.distance, brute_force(&a, &b, 1, Some(10), DtwCost::Sum));
    // Band zero on equal lengths is the Euclidean (lock-step) distance.
    let c: Vec<f64> = (0..30).map(|i| f64::from(i) + 0.5).collect();
    let r = dtw(&a, &c, 1, &DtwParams::new().band(0)).unwrap();
    assert!(r.warning.is_none());
    assert!((r.distance - 15.0).abs() < 1e-12);
}

#[test]
fn matches_dtaidistance_fixtures() {
    let fixtures: serde_json::Value =
        serde_json::from_str(include_str!("../fixtures/dtaidistance_fixtures.json")).unwrap();
    let cases = fixtures["cases"].as_array().unwrap();
    assert!(cases.len() >= 15);
    let vec = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    for case in cases {
        let dim = case["dim"].as_u64().unwrap() as usize;
        let (a, b) = (vec(&case["a"]), vec(&case["b"]));
        let params = DtwParams::new().cost(DtwCost::SqrtOfSquares);
        let ours = dtw(&a, &b, dim, &params).unwrap().distance;
        let theirs = case["unbanded"].as_f64().unwrap();
        assert!(
            (ours - theirs).abs() < 1e-9 * theirs.max(1.0),
            "{ours} vs {theirs}"
        );
        if let Some(window) = case.get("window") {
            let radius = window.as_u64().unwrap() as usize - 1;
            let ours = dtw(&a, &b, dim, &params.band(radius)).unwrap().distance;
            let theirs = case["banded"].as_f64().unwrap();
            assert!(
                (ours - theirs).abs() < 1e-9 * theirs.max(1.0),
                "banded {ours} vs {theirs}"
            );
        }
    }
}

fn stroke(points: &[f64]) -> Stroke {
    Stroke::uniform(2, 0.01, points.to_vec()).unwrap()
}

#[test]
fn alignment_puts_every_demo_on_the_reference_time_base() {
    let reference: Vec<f64> = (0..50)
        .flat_map(|i| {
            let s = f64::from(i) / 49.0;
            [s, s * s]
        })
        .collect();
    // The same curve traversed with a different speed profile and length.
    let slow: Vec<f64> = (0..70)
        .flat_map(|i| {
            let s = (f64::from(i) / 69.0).powi(2);
            [s, s * s]
        })
        .collect();
    let demos = [stroke(&reference), stroke(&slow)];
    let out = align(&demos, Reference::First, &DtwParams::new().band(30)).unwrap();
    assert_eq!(out.reference, 0);
    assert_eq!(out.distances[0], 0.0);
    for a in &out.aligned {
        assert_eq!(a.len(), 50);
        assert_eq!(a.times(), demos[0].times());
    }
    // After warping, the slow demo lies on the reference far better than
    // lock-step comparison would.
    let lockstep: f64 = (0..50)
        .map(|i| {
            let j = i * 69 / 49;
            ((reference[2 * i] - slow[2 * j]).powi(2)
                + (reference[2 * i + 1] - slow[2 * j + 1]).powi(2))
            .sqrt()
        })
        .sum::<f64>();
    let warped: f64 = (0..50)
        .map(|i| {
            let p = out.aligned[1].point(i);
            ((reference[2 * i] - p[0]).powi(2) + (reference[2 * i + 1] - p[1]).powi(2)).sqrt()
        })
        .sum::<f64>();
    assert!(
        warped < 0.2 * lockstep,
        "warped {warped} vs lock-step {lockstep}"
    );
}

/// Bad input through the lanes gets the error one DTW at a time gives.
#[test]
fn many_at_once_refuses_what_one_by_one_refuses() {
    use lfd_core::dtw::{dtw_strokes, dtw_to_many};
    let params = DtwParams::new().band(3);
    let a = stroke(&[0.0, 0.0, 1.0, 1.0, 2.0, 2.0]);
    assert!(dtw_to_many(&a, &[], &params).unwrap().is_empty());
    let three_d = Stroke::uniform(3, 0.01, vec![0.0; 9]).unwrap();
    let err = dtw_to_many(&a, &[&a, &three_d], &params).unwrap_err();
    assert_eq!(
        err.to_string(),
        dtw_strokes(&a, &three_d, &params).unwrap_err().to_string()
    );
    // Squared distances that overflow: refused, in a group of two (the lanes).
    let huge = stroke(&[1e300, -1e300, -1e300, 1e300, 1e300, 1e300]);
    let lanes = dtw_to_many(&a, &[&huge, &huge], &params).unwrap_err();
    let alone = dtw_strokes(&a, &huge, &params).unwrap_err();
    assert_eq!(lanes.to_string(), alone.to_string());
    assert!(lanes.to_string().contains("overflowed"), "{lanes}");
}

#[test]
fn medoid_and_barycenter() {
    let make = |offset: f64| -> Stroke {
        stroke(
            &(0..30)
                .flat_map(|i| [f64::from(i) * 0.1, offset])
                .collect::<Vec<_>>(),
        )
    };
    let demos = [make(0.0), make(1.0), make(2.0), make(10.0)];
    // Summed distances: 1.0 has 1+1+9 = 11 (×30), 2.0 has 2+1+8 = 11 too;
    // 1.0 comes first on the tie... make it unique with the fourth demo.
    let params = DtwParams::new().band(5);
    let m = medoid(&demos[..3], &params).unwrap();
    assert_eq!(m, 1);
    assert_eq!(
        align(&demos[..3], Reference::Medoid, &params)
            .unwrap()
            .reference,
        1
    );
    // DBA of parallel lines converges to their mean line (offset 1).
    let mean = barycenter(&demos[..3], None, 10, 1e-12, &params).unwrap();
    for p in mean.points() {
        assert!((p[1] - 1.0).abs() < 1e-12);
    }
    assert_eq!(mean.len(), 30);
    assert!(align(&demos, Reference::Index(9), &params).is_err());
}

#[cfg(not(target_arch = "wasm32"))]
mod properties {
    use super::*;
    use lfd_core::dtw::{dtw_strokes, dtw_to_many};
    use proptest::prelude::*;

    fn sequence(dim: usize) -> impl Strategy<Value = Vec<f64>> {
        (1usize..14).prop_flat_map(move |n| proptest::collection::vec(-100.0..100.0f64, n * dim))
    }

    fn case() -> impl Strategy<Value = (usize, Vec<f64>, Vec<f64>)> {
        (1usize..4).prop_flat_map(|dim| (Just(dim), sequence(dim), sequence(dim)))
    }

    proptest! {
        #[test]
        fn equals_brute_force((dim, a, b) in case(), band in proptest::option::of(0usize..16),
                              sqrt in any::<bool>()) {
            let cost = if sqrt { DtwCost::SqrtOfSquares } else { DtwCost::Sum };
            let mut params = DtwParams::new().cost(cost);
            params.band = band;
            let r = dtw(&a, &b, dim, &params).unwrap();
            let (n, m) = (a.len() / dim, b.len() / dim);
            let expected = brute_force(&a, &b, dim, r.band, cost);
            prop_assert!((r.distance - expected).abs() <= 1e-9 * expected.max(1.0),
                "{} vs {}", r.distance, expected);
            check_path(&r.path, n, m);
            if let Some(radius) = r.band {
                prop_assert!(r.path.iter().all(|&(i, j)| i.abs_diff(j) <= radius));
                prop_assert!(radius >= n.abs_diff(m));
            }
            if let Some(requested) = band {
                // Unconstrained answer when the band covers everything.
                if requested >= n.max(m) {
                    prop_assert_eq!(r.distance, brute_force(&a, &b, dim, None, cost));
                }
            }
        }
    }

    /// Up to 20 sequences of two or three lengths: groups larger than the
    /// lane count, groups of one, and lengths that need the band widened.
    fn many() -> impl Strategy<Value = (usize, Vec<f64>, Vec<Vec<f64>>)> {
        (1usize..5, 1usize..12, 1usize..12).prop_flat_map(|(dim, n, m)| {
            let lengths =
                proptest::collection::vec(prop_oneof![Just(m), Just(n), Just(m + 3)], 0..20);
            (
                Just(dim),
                proptest::collection::vec(-100.0..100.0f64, n * dim),
                lengths.prop_flat_map(move |ls| {
                    ls.into_iter()
                        .map(|l| proptest::collection::vec(-100.0..100.0f64, l * dim))
                        .collect::<Vec<_>>()
                }),
            )
        })
    }

    proptest! {
        /// The side-by-side lanes give what one DTW at a time gives, bit for
        /// bit (distance, path, band, warning), in the input's order.
        #[test]
        fn many_at_once_equals_one_by_one((dim, a, others) in many(),
                                          band in proptest::option::of(0usize..16),
                                          sqrt in any::<bool>()) {
            let cost = if sqrt { DtwCost::SqrtOfSquares } else { DtwCost::Sum };
            let mut params = DtwParams::new().cost(cost);
            params.band = band;
            let stroke = |v: &Vec<f64>| Stroke::uniform(dim, 0.01, v.clone()).unwrap();
            let a = stroke(&a);
            let others: Vec<Stroke> = others.iter().map(stroke).collect();
            let refs: Vec<&Stroke> = others.iter().collect();
            let together = dtw_to_many(&a, &refs, &params).unwrap();
            prop_assert_eq!(together.len(), others.len());
            for (b, result) in others.iter().zip(&together) {
                let alone = dtw_strokes(&a, b, &params).unwrap();
                prop_assert_eq!(result.distance.to_bits(), alone.distance.to_bits());
                prop_assert_eq!(result, &alone);
            }
        }
    }
}
