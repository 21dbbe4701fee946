//! GMR against the closed-form Gaussian conditional, and the envelope's
//! symmetry and positive definiteness.
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

use lfd_core::gmm::{Component, Gmm, GmmParams};
use nalgebra::{DMatrix, DVector};

#[test]
fn one_component_equals_the_gaussian_conditional() {
    // A 4-D Gaussian; condition on dims {0, 2}, predict {1, 3}.
    let a = DMatrix::from_row_slice(
        4,
        4,
        &[
            2.0, 0.3, -0.4, 0.1, 0.0, 1.5, 0.2, 0.7, 0.0, 0.0, 1.1, -0.3, 0.0, 0.0, 0.0, 0.8,
        ],
    );
    let covariance = a.transpose() * &a;
    let mean = DVector::from_column_slice(&[1.0, -2.0, 0.5, 3.0]);
    let gmm = Gmm::new(vec![Component {
        weight: 1.0,
        mean: mean.clone(),
        covariance: covariance.clone(),
    }])
    .unwrap();
    let (inputs, outputs) = ([0usize, 2], [1usize, 3]);
    let gmr = gmm.condition(&inputs, &outputs).unwrap();
    let pick = |rows: &[usize], cols: &[usize]| {
        DMatrix::from_fn(rows.len(), cols.len(), |r, c| {
            covariance[(rows[r], cols[c])]
        })
    };
    let (s_ii, s_oi, s_oo) = (
        pick(&inputs, &inputs),
        pick(&outputs, &inputs),
        pick(&outputs, &outputs),
    );
    let s_ii_inv = s_ii.try_inverse().unwrap();
    let expected_cov = &s_oo - &s_oi * &s_ii_inv * s_oi.transpose();
    for x in [[0.0, 0.0], [1.0, 0.5], [-3.0, 7.0]] {
        let xi = DVector::from_column_slice(&x);
        let mu_i = DVector::from_column_slice(&[mean[0], mean[2]]);
        let mu_o = DVector::from_column_slice(&[mean[1], mean[3]]);
        let expected_mean = &mu_o + &s_oi * &s_ii_inv * (xi - mu_i);
        let p = gmr.predict(&x).unwrap();
        assert!(
            (&p.mean - &expected_mean).amax() < 1e-10,
            "{} vs {expected_mean}",
            p.mean
        );
        assert!((&p.covariance - &expected_cov).amax() < 1e-10);
    }
}

#[test]
fn mixture_prediction_interpolates_between_components() {
    let comp = |t: f64, y: f64| Component {
        weight: 0.5,
        mean: DVector::from_column_slice(&[t, y]),
        covariance: DMatrix::from_row_slice(2, 2, &[0.01, 0.0, 0.0, 0.04]),
    };
    let gmm = Gmm::new(vec![comp(0.0, 0.0), comp(1.0, 2.0)]).unwrap();
    let gmr = gmm.condition(&[0], &[1]).unwrap();
    // Halfway, both components count equally: mean 1, variance adds the
    // spread of the component means (law of total variance).
    let p = gmr.predict(&[0.5]).unwrap();
    assert!((p.mean[0] - 1.0).abs() < 1e-12);
    assert!((p.covariance[(0, 0)] - (0.04 + 1.0)).abs() < 1e-12);
    // Near one component, it dominates.
    assert!(gmr.predict(&[0.0]).unwrap().mean[0].abs() < 1e-6);
    // Far from both: still finite weights (log-sum-exp), no NaN.
    let far = gmr.predict(&[1e6]).unwrap();
    assert!(far.mean[0].is_finite() && far.covariance[(0, 0)].is_finite());
}

#[test]
fn envelope_covariances_are_symmetric_positive_definite() {
    // A spiral in (t, x, y) fitted with six components.
    let rows: Vec<f64> = (0..600)
        .flat_map(|i| {
            let t = f64::from(i) / 599.0;
            let wobble = f64::from(i % 7) * 0.01;
            [
                t,
                (6.0 * t).cos() * (1.0 + t) + wobble,
                (6.0 * t).sin() * (1.0 + t) - wobble,
            ]
        })
        .collect();
    let gmm = GmmParams::new(6).fit(&rows, 3).unwrap().model;
    let gmr = gmm.condition(&[0], &[1, 2]).unwrap();
    let queries: Vec<f64> = (0..300)
        .map(|i| -0.2 + 1.4 * f64::from(i) / 299.0)
        .collect();
    let out = gmr.predict_many(&queries).unwrap();
    assert_eq!(out.len(), 300);
    for i in 0..out.len() {
        let c = DMatrix::from_row_slice(2, 2, out.covariance(i));
        assert!((&c - c.transpose()).amax() < 1e-12);
        let eig = c.symmetric_eigenvalues();
        assert!(eig.min() > 0.0, "query {i}: eigenvalues {eig}");
    }
    // In the data range the mean follows the spiral.
    let i = 150;
    let t = queries[i];
    let truth = [(6.0 * t).cos() * (1.0 + t), (6.0 * t).sin() * (1.0 + t)];
    let m = out.mean(i);
    assert!(((m[0] - truth[0]).powi(2) + (m[1] - truth[1]).powi(2)).sqrt() < 0.15);
}

#[test]
fn predict_many_equals_predict() {
    let rows: Vec<f64> = (0..100)
        .flat_map(|i| {
            let t = f64::from(i) / 99.0;
            [t, t * t, -t]
        })
        .collect();
    let gmm = GmmParams::new(3).fit(&rows, 3).unwrap().model;
    let gmr = gmm.condition(&[1], &[0, 2]).unwrap();
    let batch = gmr.predict_many(&[0.1, 0.4, 0.9]).unwrap();
    for (i, x) in [0.1, 0.4, 0.9].iter().enumerate() {
        let single = gmr.predict(&[*x]).unwrap();
        assert_eq!(single.mean.as_slice(), batch.mean(i));
    }
}
