//! The Gaussian HMM against hmmlearn 0.3.3 (`core/scripts/hmm_reference.py`),
//! Viterbi against brute force, Baum-Welch's monotone likelihood, long
//! sequences without underflow, and bad input.
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

use lfd_core::hmm::{Hmm, HmmInit, HmmParams, Topology};
use lfd_core::nalgebra::{DMatrix, DVector};
use lfd_core::trajectory::Rows;
use lfd_core::Error;
use rand::{Rng, SeedableRng};
use serde_json::Value;

fn rows(v: &Value) -> Rows {
    let seq = v.as_array().unwrap();
    let dim = seq[0].as_array().unwrap().len();
    let flat = seq
        .iter()
        .flat_map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()))
        .collect();
    Rows::new(flat, dim).unwrap()
}

fn vector(v: &Value) -> DVector<f64> {
    DVector::from_iterator(
        v.as_array().unwrap().len(),
        v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()),
    )
}

fn matrix(v: &Value) -> DMatrix<f64> {
    let r = v.as_array().unwrap();
    let c = r[0].as_array().unwrap().len();
    DMatrix::from_fn(r.len(), c, |i, j| r[i][j].as_f64().unwrap())
}

fn model(v: &Value) -> Hmm {
    Hmm::new(
        vector(&v["start"]),
        matrix(&v["transitions"]),
        v["means"].as_array().unwrap().iter().map(vector).collect(),
        v["covariances"]
            .as_array()
            .unwrap()
            .iter()
            .map(matrix)
            .collect(),
    )
    .unwrap()
}

/// Relative agreement with hmmlearn. Both compute the same log-space
/// recursions in f64; over a few hundred samples the sums' rounding stays
/// near 1e-13 relative: 1e-9 leaves room and still catches any wrong term.
fn close(a: f64, b: f64, tolerance: f64) -> bool {
    (a - b).abs() <= tolerance * b.abs().max(1.0)
}

#[test]
fn forward_viterbi_posteriors_and_baum_welch_match_hmmlearn() {
    let fixture: Value =
        serde_json::from_str(include_str!("../fixtures/hmmlearn_reference.json")).unwrap();
    for case in fixture["cases"].as_array().unwrap() {
        let name = case["name"].as_str().unwrap();
        let sequences: Vec<Rows> = case["sequences"]
            .as_array()
            .unwrap()
            .iter()
            .map(rows)
            .collect();
        let initial = model(&case["initial_model"]);
        let expected = &case["initial"];
        let total: f64 = sequences
            .iter()
            .map(|s| initial.log_likelihood(s).unwrap())
            .sum();
        assert!(
            close(total, expected["log_likelihood"].as_f64().unwrap(), 1e-9),
            "{name}: {total}"
        );
        let (path, score) = initial.viterbi(&sequences[0]).unwrap();
        let want: Vec<usize> = expected["viterbi_path"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s.as_u64().unwrap() as usize)
            .collect();
        assert_eq!(path, want, "{name}: Viterbi path");
        assert!(close(
            score,
            expected["viterbi_log_probability"].as_f64().unwrap(),
            1e-9
        ));
        let posteriors = initial.posteriors(&sequences[0]).unwrap();
        let want = matrix(&expected["posteriors_first_sequence"]);
        assert!((posteriors - want).amax() < 1e-9, "{name}: posteriors");

        let iterations = case["iterations"].as_u64().unwrap() as usize;
        let fit = HmmParams::new(initial.states())
            .max_iterations(iterations)
            .tolerance(0.0)
            .regularization(0.0)
            .fit_from(initial, &sequences)
            .unwrap();
        let history: Vec<f64> = case["history"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        for (ours, theirs) in fit.history.iter().zip(&history) {
            assert!(close(*ours, *theirs, 1e-9), "{name}: {ours} vs {theirs}");
        }
        let fitted = model(&case["fitted_model"]);
        // Parameters after up to 8 EM steps: each step's rounding feeds the
        // next; 1e-7 is still six orders below any real difference.
        assert!((&fit.model.start - &fitted.start).amax() < 1e-7, "{name}");
        assert!((&fit.model.transitions - &fitted.transitions).amax() < 1e-7);
        for j in 0..fitted.states() {
            assert!((&fit.model.means[j] - &fitted.means[j]).amax() < 1e-7);
            assert!((&fit.model.covariances[j] - &fitted.covariances[j]).amax() < 1e-7);
        }
        assert!(close(
            fit.log_likelihood,
            case["fitted_log_likelihood"].as_f64().unwrap(),
            1e-9
        ));
    }
}

fn random_sequences(seed: u64, count: usize, len: usize) -> Vec<Rows> {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            let values = (0..len)
                .flat_map(|t| {
                    let phase = (t * 3 / len) as f64;
                    [
                        phase * 2.0 + rng.random_range(-0.5..0.5),
                        (phase * 1.3).sin() + rng.random_range(-0.5..0.5),
                    ]
                })
                .collect();
            Rows::new(values, 2).unwrap()
        })
        .collect()
}

#[test]
fn baum_welch_never_decreases_the_likelihood() {
    let sequences = random_sequences(3, 4, 80);
    for topology in [Topology::LeftRight, Topology::Ergodic] {
        for init in [HmmInit::UniformTime, HmmInit::KMeans] {
            let fit = HmmParams::new(4)
                .topology(topology)
                .init(init)
                .max_iterations(40)
                .tolerance(0.0)
                .fit(&sequences)
                .unwrap();
            assert!(fit.history.len() >= 3, "{topology:?} {init:?}");
            for w in fit.history.windows(2) {
                // EM's guarantee, up to the sums' rounding (1e-12 relative).
                assert!(
                    w[1] >= w[0] - 1e-12 * w[0].abs(),
                    "{topology:?} {init:?}: {w:?}"
                );
            }
            // A left-right model keeps its structure.
            if topology == Topology::LeftRight {
                let a = &fit.model.transitions;
                for i in 0..4 {
                    for j in 0..4 {
                        if j < i || j > i + 1 {
                            assert_eq!(a[(i, j)], 0.0);
                        }
                    }
                }
                assert_eq!(fit.model.start[0], 1.0);
                assert!(fit.model.start.iter().skip(1).all(|&p| p == 0.0));
            }
        }
    }
}

/// `ln p(x, path)` of one path, by its definition.
fn joint_log_probability(model: &Hmm, seq: &Rows, path: &[usize]) -> f64 {
    let emission = |j: usize, t: usize| {
        let one = Hmm::new(
            DVector::from_element(1, 1.0),
            DMatrix::from_element(1, 1, 1.0),
            vec![model.means[j].clone()],
            vec![model.covariances[j].clone()],
        )
        .unwrap();
        let x = Rows::new(seq.row(t).to_vec(), seq.dim()).unwrap();
        one.log_likelihood(&x).unwrap()
    };
    let mut total = model.start[path[0]].ln() + emission(path[0], 0);
    for t in 1..path.len() {
        total += model.transitions[(path[t - 1], path[t])].ln() + emission(path[t], t);
    }
    total
}

#[test]
fn viterbi_equals_brute_force_and_the_forward_sum_equals_all_paths() {
    let sequences = random_sequences(11, 1, 6);
    let model = HmmParams::new(3)
        .topology(Topology::Ergodic)
        .max_iterations(3)
        .fit(&random_sequences(12, 3, 30))
        .unwrap()
        .model;
    let seq = &sequences[0];
    let (n, len) = (3usize, seq.len());
    let mut best = (Vec::new(), f64::NEG_INFINITY);
    let mut all = Vec::new();
    for code in 0..n.pow(len as u32) {
        let path: Vec<usize> = (0..len).map(|t| code / n.pow(t as u32) % n).collect();
        let score = joint_log_probability(&model, seq, &path);
        all.push(score);
        if score > best.1 {
            best = (path, score);
        }
    }
    let (path, score) = model.viterbi(seq).unwrap();
    assert_eq!(path, best.0);
    assert!(close(score, best.1, 1e-12));
    // The forward recursion sums the same 729 paths.
    let ll = model.log_likelihood(seq).unwrap();
    assert!(close(ll, lfd_core::hmm::log_sum_exp(&all), 1e-12));
}

#[test]
fn ten_thousand_samples_do_not_underflow() {
    let sequences = random_sequences(5, 1, 10_000);
    let fit = HmmParams::new(3).max_iterations(5).fit(&sequences).unwrap();
    let seq = &sequences[0];
    let ll = fit.model.log_likelihood(seq).unwrap();
    // p(x) itself is far below f64's smallest number (e^-745): only a
    // log-space (or scaled) recursion can return it.
    assert!(ll.is_finite() && ll < -1000.0, "{ll}");
    let posteriors = fit.model.posteriors(seq).unwrap();
    for t in [0, 5000, 9999] {
        assert!((posteriors.row(t).sum() - 1.0).abs() < 1e-9);
    }
    let (path, score) = fit.model.viterbi(seq).unwrap();
    assert!(score.is_finite() && score <= ll);
    assert_eq!(path.len(), 10_000);
    // A one-state model's likelihood is the plain sum of log densities.
    let single = HmmParams::new(1)
        .max_iterations(1)
        .fit(&sequences)
        .unwrap()
        .model;
    let direct: f64 = (0..seq.len())
        .map(|t| {
            let x = Rows::new(seq.row(t).to_vec(), 2).unwrap();
            single.log_likelihood(&x).unwrap()
        })
        .sum();
    let forward = single.log_likelihood(seq).unwrap();
    assert!(close(forward, direct, 1e-12), "{forward} vs {direct}");
}

#[test]
fn bad_input_is_a_typed_error() {
    let good = random_sequences(1, 2, 20);
    let params = HmmParams::new(3);
    assert_eq!(params.fit(&[]).unwrap_err(), Error::NoDemonstrations);
    assert!(matches!(
        params.fit(&[Rows::new(vec![], 2).unwrap()]),
        Err(Error::TooFewSamples { .. })
    ));
    let nan = Rows::new(vec![0.0, f64::NAN, 1.0, 2.0], 2).unwrap();
    assert!(matches!(params.fit(&[nan]), Err(Error::NonFinite { .. })));
    let other = Rows::new(vec![0.0; 9], 3).unwrap();
    assert!(matches!(
        params.fit(&[good[0].clone(), other.clone()]),
        Err(Error::DimensionMismatch { .. })
    ));
    assert!(HmmParams::new(0).fit(&good).is_err());
    assert!(matches!(
        HmmParams::new(50).fit(&good),
        Err(Error::TooManyComponents { k: 50, n: 40 })
    ));
    assert!(HmmParams::new(3)
        .regularization(f64::NAN)
        .fit(&good)
        .is_err());
    // Identical samples: a finite model, not a singular covariance.
    let flat = Rows::new(vec![1.0; 40], 2).unwrap();
    let fit = HmmParams::new(2).fit(std::slice::from_ref(&flat)).unwrap();
    assert!(fit.log_likelihood.is_finite());
    let model = fit.model;
    assert!(matches!(
        model.log_likelihood(&other),
        Err(Error::DimensionMismatch { .. })
    ));
    // A malformed file is refused when it is read.
    let mut json: Value = serde_json::to_value(&model).unwrap();
    assert_eq!(serde_json::from_value::<Hmm>(json.clone()).unwrap(), model);
    json["start"][0][0] = 0.3.into();
    assert!(serde_json::from_value::<Hmm>(json)
        .unwrap_err()
        .to_string()
        .contains("probability distribution"));
}
