//! EM: recovery of known parameters, monotone likelihood, determinism, BIC,
//! warm starts and snapshots.
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

use lfd_core::gmm::{select_k_by_bic, GmmParams};
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

/// `n` samples of each of the given 2-D Gaussians (mean, lower Cholesky factor).
fn sample(blobs: &[([f64; 2], [[f64; 2]; 2])], n: usize, seed: u64) -> Vec<f64> {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let mut out = Vec::new();
    for (mean, l) in blobs {
        for _ in 0..n {
            let z0: f64 = StandardNormal.sample(&mut rng);
            let z1: f64 = StandardNormal.sample(&mut rng);
            out.push(mean[0] + l[0][0] * z0);
            out.push(mean[1] + l[1][0] * z0 + l[1][1] * z1);
        }
    }
    out
}

const BLOBS: [([f64; 2], [[f64; 2]; 2]); 3] = [
    ([0.0, 0.0], [[1.0, 0.0], [0.5, 0.5]]),
    ([8.0, 1.0], [[0.5, 0.0], [0.0, 1.5]]),
    ([2.0, 9.0], [[1.2, 0.0], [-0.8, 0.4]]),
];

#[test]
fn recovers_known_means_and_covariances() {
    let data = sample(&BLOBS, 3000, 7);
    let fit = GmmParams::new(3).fit(&data, 2).unwrap();
    assert!(fit.converged);
    for (mean, l) in &BLOBS {
        let truth_mean = DVector::from_column_slice(mean);
        let lm = DMatrix::from_row_slice(2, 2, &[l[0][0], l[0][1], l[1][0], l[1][1]]);
        let truth_cov = &lm * lm.transpose();
        let c = fit
            .model
            .components()
            .iter()
            .min_by(|a, b| {
                (&a.mean - &truth_mean)
                    .norm()
                    .total_cmp(&(&b.mean - &truth_mean).norm())
            })
            .unwrap();
        assert!(
            (&c.mean - &truth_mean).norm() < 0.1,
            "mean {} vs {truth_mean}",
            c.mean
        );
        assert!(
            (&c.covariance - &truth_cov).amax() < 0.15,
            "cov {} vs {truth_cov}",
            c.covariance
        );
        assert!((c.weight - 1.0 / 3.0).abs() < 0.01);
    }
}

#[test]
fn log_likelihood_never_decreases() {
    let data = sample(&BLOBS, 300, 3);
    for seed in 0..5 {
        let fit = GmmParams::new(4)
            .seed(seed)
            .tolerance(0.0)
            .max_iterations(60)
            .fit(&data, 2)
            .unwrap();
        assert_eq!(fit.reseeded, 0);
        assert_eq!(fit.iterations, 60);
        for w in fit.history.windows(2) {
            assert!(w[1] >= w[0] - 1e-12, "seed {seed}: {} then {}", w[0], w[1]);
        }
        assert!(fit.log_likelihood >= *fit.history.last().unwrap() - 1e-12);
    }
}

#[test]
fn same_seed_same_model_other_seed_other_start() {
    let data = sample(&BLOBS, 200, 11);
    let a = GmmParams::new(5).seed(42).fit(&data, 2).unwrap();
    let b = GmmParams::new(5).seed(42).fit(&data, 2).unwrap();
    assert_eq!(a, b);
    let c = GmmParams::new(5)
        .seed(43)
        .record_snapshots(true)
        .fit(&data, 2)
        .unwrap();
    let a0 = GmmParams::new(5)
        .seed(42)
        .record_snapshots(true)
        .fit(&data, 2)
        .unwrap();
    assert_ne!(c.snapshots[0], a0.snapshots[0]);
}

#[test]
fn snapshots_record_every_iteration() {
    let data = sample(&BLOBS, 100, 5);
    let fit = GmmParams::new(3)
        .record_snapshots(true)
        .fit(&data, 2)
        .unwrap();
    assert_eq!(fit.snapshots.len(), fit.iterations + 1);
    assert_eq!(fit.snapshots.last().unwrap(), &fit.model);
    for (i, snapshot) in fit.snapshots.iter().take(fit.iterations).enumerate() {
        let ll = snapshot.mean_log_likelihood(&data).unwrap();
        assert!((ll - fit.history[i]).abs() < 1e-9, "iteration {i}");
    }
}

#[test]
fn warm_start_from_the_optimum_converges_at_once() {
    let data = sample(&BLOBS, 300, 9);
    let cold = GmmParams::new(3).tolerance(1e-8).fit(&data, 2).unwrap();
    let warm = GmmParams::new(3)
        .tolerance(1e-8)
        .fit_warm(&data, 2, &cold.model)
        .unwrap();
    assert!(warm.iterations <= 2, "{} iterations", warm.iterations);
    assert!((warm.log_likelihood - cold.log_likelihood).abs() < 1e-7);
    // A model of another K is no warm start: it falls back to a cold fit.
    let other = GmmParams::new(2).fit_warm(&data, 2, &cold.model).unwrap();
    assert_eq!(other.model.k(), 2);
}

#[test]
fn bic_chooses_the_true_number_of_components() {
    let data = sample(&BLOBS, 300, 13);
    let sel = select_k_by_bic(&GmmParams::new(6), &data, 2).unwrap();
    assert_eq!(sel.best_k, 3, "scores {:?}", sel.scores);
    assert_eq!(sel.scores.len(), 6);
    let n = data.len() as f64 / 2.0;
    let expected = -2.0 * sel.fit.log_likelihood * n + (2.0 + 6.0 + 9.0) * n.ln();
    assert!((sel.fit.model.bic(&data).unwrap() - expected).abs() < 1e-6);
}

#[test]
fn serde_round_trip_and_validation() {
    let data = sample(&BLOBS, 50, 1);
    let model = GmmParams::new(3).fit(&data, 2).unwrap().model;
    let json = serde_json::to_string(&model).unwrap();
    let back: lfd_core::gmm::Gmm = serde_json::from_str(&json).unwrap();
    assert_eq!(back, model);
    // A covariance that is not positive definite is refused on load.
    let mut bad: serde_json::Value = serde_json::from_str(&json).unwrap();
    bad["components"][0]["covariance"] = serde_json::json!([[-1.0, 0.0, 0.0, 1.0], 2, 2]);
    let err = serde_json::from_value::<lfd_core::gmm::Gmm>(bad).unwrap_err();
    assert!(err.to_string().contains("positive definite"), "{err}");
}

#[test]
fn time_slices_start_em_at_each_slice_s_mean() {
    use lfd_core::gmm::GmmInit;
    // 300 points on t ∈ [0, 1] (x = sin 4t): K = 3 slices of 100 points.
    let data: Vec<f64> = (0..300)
        .flat_map(|i| {
            let t = f64::from(i) / 299.0;
            [t, (4.0 * t).sin()]
        })
        .collect();
    let fit = GmmParams::new(3)
        .init(GmmInit::TimeSlices)
        .record_snapshots(true)
        .fit(&data, 2)
        .unwrap();
    let start = &fit.snapshots[0];
    for (c, component) in start.components().iter().enumerate() {
        let slice: Vec<&[f64]> = data
            .chunks_exact(2)
            .filter(|p| ((p[0] * 3.0) as usize).min(2) == c)
            .collect();
        let mean_t = slice.iter().map(|p| p[0]).sum::<f64>() / slice.len() as f64;
        assert!((component.mean[0] - mean_t).abs() < 1e-12);
        assert!((component.weight - slice.len() as f64 / 300.0).abs() < 1e-12);
    }
    assert!(fit.log_likelihood.is_finite());
    // Parameters saved before the option existed start by k-means.
    let old: GmmParams = serde_json::from_str(
        r#"{"k":3,"tolerance":0.001,"max_iterations":100,"regularization":1e-6,"seed":0,"kmeans_iterations":300,"record_snapshots":false}"#,
    )
    .unwrap();
    assert_eq!(old.init, GmmInit::KMeans);
}
