//! Policies: every learner against a closed form or a reference
//! (scikit-learn's logistic regression and linear SVM on fixtures written
//! by `core/scripts/policy_reference.py`), the losses by hand, the MLP's
//! gradient by finite differences, the vehicle's exact integration, the
//! road's geometry and its bad inputs, and — with the scripted expert on
//! the sample road — behavioural cloning's distribution shift against
//! DAgger and confidence-based autonomy.
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

use lfd_core::nalgebra::{DMatrix, DVector};
use lfd_core::policy::learn::Mlp;
use lfd_core::policy::{
    confidence_based_autonomy, dagger, losses, product_of_experts, BetaSchedule, DaggerParams,
    Driver, ForwardModel, Learner, MixtureOfExperts, PolicyData, Pose, Prediction, Road, Task,
    Vehicle, Who,
};

fn linear_data(n: usize, noise: f64) -> PolicyData {
    // A fixed pseudo-random design (no RNG crate needed in the test).
    let mut seed = 12345u64;
    let mut next = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let mut states = Vec::new();
    let mut actions = Vec::new();
    for _ in 0..n {
        let x = vec![next(), next(), next()];
        let y = 0.5 + 2.0 * x[0] - 1.0 * x[1] + 0.25 * x[2] + noise * next();
        states.push(x);
        actions.push(y);
    }
    PolicyData::new(states, actions).unwrap()
}

#[test]
fn least_squares_is_the_normal_equations_solution() {
    let data = linear_data(200, 0.1);
    let policy = Learner::LeastSquares.fit(&data, 0).unwrap();
    // An independent solve: QR of the design matrix.
    let phi = DMatrix::from_fn(
        200,
        4,
        |i, j| if j == 0 { 1.0 } else { data.states[i][j - 1] },
    );
    let y = DVector::from_column_slice(&data.actions);
    let w = phi.clone().svd(true, true).solve(&y, 1e-12).unwrap();
    for probe in [[0.1, 0.2, 0.3], [-0.7, 0.4, 0.9]] {
        let want = w[0] + w[1] * probe[0] + w[2] * probe[1] + w[3] * probe[2];
        let got = policy.predict(&probe).action;
        assert!((got - want).abs() < 1e-8, "{got} vs {want}");
    }
    // Confidence: 1 at the data's centre, lower far from it.
    let near = policy.predict(&[0.0, 0.0, 0.0]).confidence;
    let far = policy.predict(&[30.0, -30.0, 30.0]).confidence;
    assert!(near > 0.95 && far < 0.5 * near, "{near} {far}");
}

#[test]
fn weighted_least_squares_with_zero_weights_ignores_those_pairs() {
    let mut data = linear_data(100, 0.0);
    // Corrupt the second half, then weight it out.
    for a in &mut data.actions[50..] {
        *a += 10.0;
    }
    data.weights = Some((0..100).map(|i| if i < 50 { 1.0 } else { 0.0 }).collect());
    let policy = Learner::WeightedLeastSquares.fit(&data, 0).unwrap();
    let got = policy.predict(&[0.2, 0.1, -0.3]).action;
    let want = 0.5 + 2.0 * 0.2 - 0.1 + 0.25 * -0.3;
    assert!((got - want).abs() < 1e-6, "{got} vs {want}");
}

#[test]
fn l1_ignores_outliers_where_least_squares_does_not() {
    let mut data = linear_data(100, 0.0);
    for i in (0..100).step_by(10) {
        data.actions[i] += 50.0;
    }
    let probe = [0.3, -0.2, 0.5];
    let want = 0.5 + 2.0 * 0.3 + 0.2 + 0.25 * 0.5;
    let l1 = Learner::L1.fit(&data, 0).unwrap().predict(&probe).action;
    let ls = Learner::LeastSquares
        .fit(&data, 0)
        .unwrap()
        .predict(&probe)
        .action;
    // 10 % outliers: the least-absolute-deviation fit passes through the
    // other 90 % exactly (IRLS to 1e-4 of the outliers' size).
    assert!((l1 - want).abs() < 5e-3, "l1 {l1} vs {want}");
    assert!(
        (ls - want).abs() > 1.0,
        "least squares {ls} is pulled by the outliers"
    );
}

#[test]
fn losses_match_hand_computed_values() {
    assert_eq!(losses::quadratic(3.0), 9.0);
    assert_eq!(losses::weighted_quadratic(2.0, 0.5), 2.0);
    assert_eq!(losses::absolute(-2.5), 2.5);
    assert!((losses::hinge(0.3) - 0.7).abs() < 1e-15);
    assert_eq!(losses::hinge(2.0), 0.0);
    assert!((losses::log_loss(&[0.2, 0.8], 1) + 0.8f64.ln()).abs() < 1e-15);
}

#[test]
fn gpr_is_the_closed_form_posterior() {
    let states = vec![vec![0.0], vec![1.0], vec![2.5]];
    let actions = vec![0.3, -0.2, 1.1];
    let data = PolicyData::new(states.clone(), actions.clone()).unwrap();
    let (length, noise) = (0.8, 0.05);
    let policy = Learner::Gpr {
        length_scale: length,
        noise,
        max_points: 100,
    }
    .fit(&data, 0)
    .unwrap();
    // By hand: standardised inputs, signal variance = var(y), noise share.
    let mean_x = 3.5 / 3.0;
    let sd_x = (states.iter().map(|s| (s[0] - mean_x).powi(2)).sum::<f64>() / 3.0).sqrt();
    let z: Vec<f64> = states.iter().map(|s| (s[0] - mean_x) / sd_x).collect();
    let mean_y = actions.iter().sum::<f64>() / 3.0;
    let signal = actions.iter().map(|a| (a - mean_y).powi(2)).sum::<f64>() / 3.0;
    let k = |a: f64, b: f64| signal * (-0.5 * (a - b).powi(2) / (length * length)).exp();
    let gram = DMatrix::from_fn(3, 3, |i, j| {
        k(z[i], z[j]) + if i == j { noise * signal } else { 0.0 }
    });
    let inverse = gram.try_inverse().unwrap();
    let centred = DVector::from_iterator(3, actions.iter().map(|a| a - mean_y));
    for q in [0.4, 1.7, 6.0] {
        let zq = (q - mean_x) / sd_x;
        let kq = DVector::from_iterator(3, z.iter().map(|zi| k(*zi, zq)));
        let mean = mean_y + kq.dot(&(&inverse * &centred));
        let var = signal - kq.dot(&(&inverse * &kq));
        let p = policy.predict(&[q]);
        assert!((p.action - mean).abs() < 1e-10, "{} vs {mean}", p.action);
        assert!((p.std.unwrap().powi(2) - var).abs() < 1e-10);
    }
    // Far from the data: the prior (confidence → 0).
    assert!(policy.predict(&[100.0]).confidence < 1e-6);
}

#[test]
fn the_mlp_gradient_matches_finite_differences_and_it_fits_a_sine() {
    let net = Mlp::new(&[2, 5, 4, 1], 3);
    let x = vec![vec![0.3, -0.1], vec![-0.8, 0.5], vec![0.1, 0.9]];
    let y = vec![0.2, -0.4, 0.7];
    let (_, gw, gb) = net.loss_and_gradient(&x, &y);
    let h = 1e-6;
    for l in 0..net.weights.len() {
        for i in 0..net.weights[l].len() {
            let (mut plus, mut minus) = (net.clone(), net.clone());
            plus.weights[l][i] += h;
            minus.weights[l][i] -= h;
            let fd =
                (plus.loss_and_gradient(&x, &y).0 - minus.loss_and_gradient(&x, &y).0) / (2.0 * h);
            assert!(
                (fd - gw[l][i]).abs() < 1e-8,
                "w[{l}][{i}]: {fd} vs {}",
                gw[l][i]
            );
        }
        for i in 0..net.biases[l].len() {
            let (mut plus, mut minus) = (net.clone(), net.clone());
            plus.biases[l][i] += h;
            minus.biases[l][i] -= h;
            let fd =
                (plus.loss_and_gradient(&x, &y).0 - minus.loss_and_gradient(&x, &y).0) / (2.0 * h);
            assert!((fd - gb[l][i]).abs() < 1e-8);
        }
    }
    // The batch gradient (what training uses) is the same.
    let xm = DMatrix::from_fn(3, 2, |i, j| x[i][j]);
    let (loss, bw, bb) = net.batch_loss_and_gradient(&xm, &DVector::from_column_slice(&y));
    assert!((loss - net.loss_and_gradient(&x, &y).0).abs() < 1e-14);
    for l in 0..gw.len() {
        assert!((&bw[l] - &gw[l]).amax() < 1e-14 && (&bb[l] - &gb[l]).amax() < 1e-14);
    }
    // y = sin(x) on [−π, π]: an ensemble of 16-unit nets within 0.05 RMS.
    let states: Vec<Vec<f64>> = (0..100)
        .map(|i| vec![-3.1 + 6.2 * i as f64 / 99.0])
        .collect();
    let actions: Vec<f64> = states.iter().map(|s| s[0].sin()).collect();
    let data = PolicyData::new(states.clone(), actions.clone()).unwrap();
    let rms_of = |epochs: usize, batch: usize| {
        let policy = Learner::Mlp {
            hidden: vec![16],
            epochs,
            rate: 0.02,
            batch,
        }
        .fit(&data, 1)
        .unwrap();
        (states
            .iter()
            .zip(&actions)
            .map(|(s, a)| (policy.predict(s).action - a).powi(2))
            .sum::<f64>()
            / 100.0)
            .sqrt()
    };
    let rms = rms_of(2000, usize::MAX);
    assert!(rms < 0.05, "MLP RMS {rms}");
    // Mini-batch Adam, 16 pairs a step (7 steps an epoch), reaches the
    // same bound in 300 epochs.
    let rms = rms_of(300, 16);
    assert!(rms < 0.05, "mini-batch MLP RMS {rms}");
    let zero_batch = Learner::Mlp {
        hidden: vec![16],
        epochs: 10,
        rate: 0.02,
        batch: 0,
    };
    assert!(zero_batch.fit(&data, 1).is_err());
}

#[test]
fn every_fitted_policy_survives_a_file_and_malformed_ones_are_refused() {
    let task = Task::default();
    let data = task.expert_demos(1, task.lap_steps(), 0.1, 1);
    let probes: Vec<Vec<f64>> = data.states.iter().step_by(37).cloned().collect();
    for learner in Learner::all() {
        let driver = Driver::new(&learner, &data, &task, 0).unwrap();
        let text = serde_json::to_string(&driver).unwrap();
        let back: Driver = serde_json::from_str(&text).unwrap();
        // What is rebuilt on load (the GMR conditional, the GPR Cholesky
        // factor) is rebuilt by the same arithmetic: bit for bit.
        assert_eq!(back, driver, "{}", learner.label());
        for x in &probes {
            let (a, p) = driver.act(&task, x);
            let (b, q) = back.act(&task, x);
            assert_eq!(
                (a.to_bits(), p.confidence.to_bits()),
                (b.to_bits(), q.confidence.to_bits())
            );
        }
        // A file whose shapes do not chain is an error, never a panic in
        // `predict`: every numeric array cut short by one.
        let value: serde_json::Value = serde_json::from_str(&text).unwrap();
        let mut broken = 0;
        for path in array_paths(&value["policy"], "") {
            let mut bad = value.clone();
            let target = bad["policy"].pointer_mut(&path).unwrap();
            target.as_array_mut().unwrap().pop();
            if serde_json::from_value::<Driver>(bad).is_err() {
                broken += 1;
            } else {
                panic!("{}: {path} one short still loads", learner.label());
            }
        }
        assert!(broken > 0, "{}", learner.label());
        // Out-of-range scalars: each kind's own (a renamed key fails here
        // instead of being skipped).
        let keys: &[&str] = match value["policy"]["kind"].as_str() {
            Some("linear") => &["noise_variance"],
            Some("lwr") => &["bandwidth"],
            Some("gmr") => &["reference_std"],
            Some("gpr") => &["length_scale", "noise", "signal"],
            Some("mlp") => &["target_sd"],
            Some("logistic" | "linear_svm") => &[],
            other => panic!("{}: an unknown policy kind {other:?}", learner.label()),
        };
        for key in keys {
            assert!(
                value["policy"].get(key).is_some(),
                "{}: no `{key}` in {}",
                learner.label(),
                value["policy"]
            );
            let mut bad = value.clone();
            bad["policy"][key] = (-1.0).into();
            assert!(
                serde_json::from_value::<Driver>(bad).is_err(),
                "{key} < 0 loads"
            );
        }
        let mut unknown = value.clone();
        unknown["policy"]["kind"] = "forest".into();
        assert!(serde_json::from_value::<Driver>(unknown).is_err());
    }
}

/// JSON pointers of every array of numbers (or of arrays) under `value`.
fn array_paths(value: &serde_json::Value, at: &str) -> Vec<String> {
    let mut out = Vec::new();
    match value {
        serde_json::Value::Array(items) => {
            let numbers = items.iter().all(serde_json::Value::is_number);
            let arrays = items.iter().all(serde_json::Value::is_array);
            if !items.is_empty() && (numbers || arrays) {
                out.push(at.to_owned());
            }
            for (i, item) in items.iter().enumerate().take(2) {
                out.extend(array_paths(item, &format!("{at}/{i}")));
            }
        }
        serde_json::Value::Object(fields) => {
            for (k, v) in fields {
                out.extend(array_paths(v, &format!("{at}/{k}")));
            }
        }
        _ => {}
    }
    out
}

fn fixture() -> serde_json::Value {
    serde_json::from_str(include_str!("../fixtures/sklearn_policy_reference.json")).unwrap()
}

fn fixture_data(set: &serde_json::Value) -> PolicyData {
    let states: Vec<Vec<f64>> = serde_json::from_value(set["x"].clone()).unwrap();
    let labels: Vec<f64> = serde_json::from_value(set["y"].clone()).unwrap();
    PolicyData::new(states, labels).unwrap()
}

#[test]
fn logistic_regression_matches_scikit_learn() {
    for set in fixture()["sets"].as_array().unwrap() {
        let data = fixture_data(set);
        let policy = Learner::Logistic { c: 1.0 }.fit(&data, 0).unwrap();
        let w = policy.classifier_weights().unwrap();
        let coef: Vec<Vec<f64>> = serde_json::from_value(set["logistic"]["coef"].clone()).unwrap();
        // The same convex optimum: scikit-learn's L-BFGS at tol 1e-12.
        for (k, row) in coef.iter().enumerate() {
            for (j, c) in row.iter().enumerate() {
                assert!(
                    (w[(k, j + 1)] - c).abs() < 1e-5,
                    "{} w[{k}][{j}] {} vs {c}",
                    set["name"],
                    w[(k, j + 1)]
                );
            }
        }
        let probes: Vec<Vec<f64>> =
            serde_json::from_value(set["logistic"]["probes"].clone()).unwrap();
        let want: Vec<Vec<f64>> =
            serde_json::from_value(set["logistic"]["probabilities"].clone()).unwrap();
        for (x, p) in probes.iter().zip(&want) {
            let ours = policy.scores(x).unwrap();
            for (a, b) in ours.iter().zip(p) {
                assert!((a - b).abs() < 1e-6, "{a} vs {b}");
            }
        }
    }
}

#[test]
fn the_hinge_svm_reaches_scikit_learns_objective() {
    for set in fixture()["sets"].as_array().unwrap() {
        let data = fixture_data(set);
        let policy = Learner::LinearSvm { c: 1.0 }.fit(&data, 0).unwrap();
        let w = policy.classifier_weights().unwrap();
        let objectives: Vec<f64> =
            serde_json::from_value(set["svm"]["objectives"].clone()).unwrap();
        for (k, theirs) in objectives.iter().enumerate() {
            // ½‖w̃‖² + C Σ hinge, the bias a penalised weight.
            let norm: f64 = (0..w.ncols()).map(|j| w[(k, j)].powi(2)).sum();
            let hinge: f64 = data
                .states
                .iter()
                .zip(&data.actions)
                .map(|(x, label)| {
                    let t = if *label as usize == k { 1.0 } else { -1.0 };
                    let score = w[(k, 0)] + (0..3).map(|j| w[(k, j + 1)] * x[j]).sum::<f64>();
                    losses::hinge(t * score)
                })
                .sum();
            let ours = 0.5 * norm + hinge;
            // liblinear stopped short of its tolerance here (it warns): ours
            // must be at least as low, and not lower than a hair below (a
            // lower value would mean another objective).
            assert!(
                ours <= theirs * (1.0 + 1e-6),
                "{} class {k}: {ours} vs {theirs}",
                set["name"]
            );
            assert!(
                ours >= theirs * (1.0 - 1e-3),
                "{} class {k}: {ours} vs {theirs}",
                set["name"]
            );
        }
    }
}

#[test]
fn the_vehicle_integrates_exactly_on_straights_and_arcs() {
    let v = Vehicle::default();
    let mut pose = Pose {
        x: 1.0,
        y: 2.0,
        heading: 0.3,
    };
    for _ in 0..1000 {
        pose = v.step(pose, 0.0);
    }
    let d = v.speed * v.dt * 1000.0;
    assert!((pose.x - (1.0 + d * 0.3f64.cos())).abs() < 1e-9);
    assert!((pose.y - (2.0 + d * 0.3f64.sin())).abs() < 1e-9);
    // Constant turn rate: a circle of radius v/ω about the centre left of
    // the start, the heading θ₀ + ωt.
    let omega = 0.7;
    let r = v.speed / omega;
    let start = Pose {
        x: 0.0,
        y: 0.0,
        heading: 0.0,
    };
    let centre = (0.0, r);
    let mut pose = start;
    for step in 1..=1000 {
        pose = v.step(pose, omega);
        let radius = (pose.x - centre.0).hypot(pose.y - centre.1);
        assert!((radius - r).abs() < 1e-9, "step {step}: {radius}");
        let heading = lfd_core::policy::road::wrap_angle(omega * v.dt * step as f64);
        assert!(lfd_core::policy::road::wrap_angle(pose.heading - heading).abs() < 1e-9);
    }
}

#[test]
fn road_geometry_and_bad_roads() {
    // A circle of radius 20 drawn as a 2000-gon (counter-clockwise):
    // curvature 1/20. The estimate differences headings 4 m apart (0.2 rad
    // of turn); each heading is off by at most half a vertex angle
    // (π/2000), so the estimate is within 2 × (π/2000) / 0.2 ≈ 1.6 % (2 %).
    let circle: Vec<[f64; 2]> = (0..2000)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / 2000.0;
            [20.0 * a.cos(), 20.0 * a.sin()]
        })
        .collect();
    let road = Road::new(&circle, 4.0, true).unwrap();
    for s in [0.0, 30.0, 77.0] {
        let k = road.curvature_at(s);
        assert!((k - 0.05).abs() < 0.05 * 0.02, "curvature {k}");
    }
    // Inside the circle is left of the direction of travel.
    let p = road.project([15.0, 0.0]);
    assert!((p.lateral - 5.0).abs() < 0.05, "{p:?}");
    assert!((road.length() - std::f64::consts::TAU * 20.0).abs() < 0.1);
    // Bad roads are typed errors.
    assert!(Road::new(&[[0.0, 0.0]], 4.0, false).is_err());
    assert!(Road::new(&[[0.0, 0.0], [0.0, 0.0]], 4.0, false).is_err());
    assert!(Road::new(&[[0.0, 0.0], [f64::NAN, 1.0]], 4.0, false).is_err());
    assert!(Road::new(&[[0.0, 0.0], [10.0, 0.0]], 0.0, false).is_err());
    let figure_eight: Vec<[f64; 2]> = (0..100)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / 100.0;
            [20.0 * a.sin(), 10.0 * (2.0 * a).sin()]
        })
        .collect();
    let e = Road::new(&figure_eight, 2.0, true).unwrap_err().to_string();
    assert!(e.contains("crosses itself"), "{e}");
    // A road from a file checks itself.
    let json = serde_json::to_string(&Road::sample()).unwrap();
    let back: Road = serde_json::from_str(&json).unwrap();
    assert_eq!(back, Road::sample());
    assert!(
        serde_json::from_str::<Road>(r#"{"centre": [[0,0]], "width": 4, "closed": false}"#)
            .is_err()
    );
}

#[test]
fn bad_policy_data_are_typed_errors() {
    assert!(PolicyData::new(vec![], vec![]).is_err());
    assert!(PolicyData::new(vec![vec![0.0, 1.0]], vec![0.0, 1.0]).is_err());
    assert!(PolicyData::new(vec![vec![f64::NAN]], vec![0.0]).is_err());
    assert!(PolicyData::new(vec![vec![0.0, 1.0], vec![2.0]], vec![0.0, 1.0]).is_err());
    let one = PolicyData::new(vec![vec![0.0, 1.0, 2.0]], vec![0.5]).unwrap();
    // K larger than the data, one class only: errors, not panics.
    assert!(Learner::Gmr { k: 4 }.fit(&one, 0).is_err());
    assert!(Learner::Logistic { c: 1.0 }.fit(&one, 0).is_err());
    assert!(Learner::Lwr { bandwidth: 0.0 }.fit(&one, 0).is_err());
    // The linear learners fit one sample (ridge) without panicking.
    for learner in [Learner::LeastSquares, Learner::L1] {
        let p = learner.fit(&one, 0).unwrap().predict(&[0.0, 1.0, 2.0]);
        assert!(p.action.is_finite());
    }
}

#[test]
fn products_and_mixtures_of_experts_are_the_lecture_formulas() {
    let a = Prediction {
        action: 1.0,
        std: Some(1.0),
        confidence: 1.0,
        class: None,
    };
    let b = Prediction {
        action: 3.0,
        std: Some(1.0),
        confidence: 1.0,
        class: None,
    };
    let c = Prediction {
        action: 3.0,
        std: Some(0.5),
        confidence: 1.0,
        class: None,
    };
    assert_eq!(product_of_experts(&[a, b]), Some((2.0, 0.5)));
    // Precisions 1 and 4: mean (1 + 12)/5, variance 1/5.
    let (m, v) = product_of_experts(&[a, c]).unwrap();
    assert!((m - 2.6).abs() < 1e-12 && (v - 0.2).abs() < 1e-12);
    assert_eq!(product_of_experts(&[Prediction { std: None, ..a }]), None);
    // A mixture of experts trained on the road's two halves: its action is
    // the gate-weighted mean of the experts' actions, each gate the odds
    // c/(1 − c) of the expert's confidence (LWR: its kernel mass).
    let task = Task::default();
    let demos = task.expert_demos(3, task.lap_steps(), 0.05, 7);
    let poses = poses_of(&task, 3, 0.05, 7);
    let mixture = MixtureOfExperts::fit(
        &task,
        &Learner::Lwr { bandwidth: 0.5 },
        &demos,
        &poses,
        2,
        0,
    )
    .unwrap();
    assert_eq!(mixture.experts.len(), 2);
    for x in demos.states.iter().step_by(97) {
        let (u, gate) = mixture.act(&task, x);
        let parts: Vec<(f64, f64)> = mixture
            .experts
            .iter()
            .map(|e| {
                let (u, p) = e.act(&task, x);
                (u, p.confidence)
            })
            .collect();
        let odds = |c: f64| c / (1.0 - c);
        let want = parts.iter().map(|(u, c)| u * odds(*c)).sum::<f64>()
            / parts.iter().map(|(_, c)| odds(*c)).sum::<f64>();
        assert!((u - want).abs() < 1e-12, "{u} vs {want}");
        assert_eq!(gate, parts.iter().map(|p| p.1).fold(0.0, f64::max));
        // Gated by the road part instead: that part's expert alone.
        let pose = poses[demos.states.iter().position(|s| s == x).unwrap()];
        let part = mixture.part_at(&task, pose);
        let i = mixture
            .expert_parts
            .iter()
            .position(|&p| p == part)
            .unwrap();
        assert_eq!(mixture.act_by_part(&task, pose, x).0, parts[i].0);
    }
}

/// The poses of `expert_demos` with the same arguments.
fn poses_of(task: &Task, drives: usize, noise: f64, seed: u64) -> Vec<Pose> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let mut poses = Vec::new();
    for d in 0..drives {
        let lateral = (d as f64 / (drives - 1) as f64 - 0.5) * 0.5 * task.road.width;
        let drive = task.drive(task.start(lateral), task.lap_steps(), |_, pose, _| {
            let jitter = noise * (rng.random::<f64>() * 2.0 - 1.0) * 3f64.sqrt();
            (task.expert_action(pose) + jitter, Who::Expert, 1.0)
        });
        poses.extend(drive.poses);
    }
    poses
}

/// The lecture's story on the sample road with the scripted expert and
/// fixed seeds: cloned from one noise-free demonstration lap, LWR drifts
/// into states it never saw and leaves the road; DAgger (β = 0.5^{i−1})
/// completes the lap within 5 iterations with a small lateral error; CBA
/// asks for fewer demonstrations each lap.
#[test]
fn dagger_fixes_what_behavioural_cloning_breaks_and_cba_asks_less_as_it_learns() {
    let task = Task::default();
    let learner = Learner::Lwr { bandwidth: 0.5 };
    let demos = task.expert_demos(1, task.lap_steps(), 0.0, 0);
    let bc = Driver::new(&learner, &demos, &task, 0).unwrap();
    let bc_drive = task.roll_out(&bc, task.lap_steps());
    let bc_metrics = task.metrics(&bc_drive, &bc, &demos);
    println!("BC: {bc_metrics:?} with {} labels", demos.len());
    assert!(bc_metrics.left_road, "BC stays on the road: {bc_metrics:?}");
    // Distribution shift: the learner errs more on its own states.
    assert!(bc_metrics.error_on_own_states > 2.0 * bc_metrics.error_on_teacher_states);
    let run = dagger(&task, &learner, &demos, &DaggerParams::default(), |pose| {
        task.expert_action(pose)
    })
    .unwrap();
    for it in &run.iterations {
        println!(
            "DAgger {}: β {:.3}, {} labels, {:?}",
            it.iteration, it.beta, it.labels, it.validation
        );
    }
    let best = &run.iterations[run.best];
    assert!(best.validation.completed, "{best:?}");
    // The bound: a quarter of the half-width (0.5 m on the 4 m road).
    assert!(best.validation.mean_lateral_error < 0.25 * 0.5 * task.road.width);
    assert!(run.iterations.len() <= 6);
    // CBA from the same lap: requests per lap fall.
    let cba = confidence_based_autonomy(&task, &learner, &demos, 0.8, 4, 0, |pose| {
        task.expert_action(pose)
    })
    .unwrap();
    let requests: Vec<usize> = cba.laps.iter().map(|l| l.requests).collect();
    println!("CBA requests per lap {requests:?}");
    assert!(requests[3] < requests[0], "{requests:?}");
    assert!(cba.laps[3].metrics.completed, "{:?}", cba.laps[3]);
}

#[test]
fn a_learned_forward_model_errs_more_the_further_it_predicts() {
    let task = Task::default();
    let drive = task.drive(task.start(0.5), task.lap_steps(), |step, pose, _| {
        // Wiggle the wheel so the model sees a spread of actions.
        let u = task.expert_action(pose) + 0.4 * (step as f64 * 0.3).sin();
        (u, Who::Expert, 1.0)
    });
    let model = ForwardModel::fit(&drive, 0.5).unwrap();
    let errors = model.error_by_horizon(&drive, 40);
    println!(
        "forward-model error by horizon: 1 {:.4}, 10 {:.4}, 40 {:.4}",
        errors[0], errors[9], errors[39]
    );
    assert!(errors[0] < 0.05, "{}", errors[0]);
    assert!(errors[39] > 3.0 * errors[0]);
    assert!(ForwardModel::fit(&lfd_core::policy::Drive::default(), 0.5).is_err());
}

#[test]
fn beta_schedules() {
    assert_eq!(BetaSchedule::ZeroAfterFirst.beta(1), 1.0);
    assert_eq!(BetaSchedule::ZeroAfterFirst.beta(2), 0.0);
    let d = BetaSchedule::Decay { p: 0.5 };
    assert_eq!((d.beta(1), d.beta(2), d.beta(3)), (1.0, 0.5, 0.25));
}

/// The coarse-to-fine projection is exact: the same nearest point, arc
/// length and heading as a brute-force scan of every segment (ties to the
/// lowest index), at points on, near and far from the road.
#[test]
fn the_projection_equals_a_brute_force_scan() {
    let road = Road::sample();
    let pts = road.points().to_vec();
    let n = pts.len();
    // (distance², heading) of the first nearest segment.
    let brute = |p: [f64; 2]| -> (f64, f64) {
        let mut best = (f64::INFINITY, 0.0);
        for i in 0..n {
            let (a, b) = (pts[i], pts[(i + 1) % n]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let l2 = dx * dx + dy * dy;
            let t = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0);
            // The implementation's arithmetic, so ties at a shared vertex
            // break the same way.
            let (qx, qy) = (a[0] + t * dx, a[1] + t * dy);
            let d2 = (p[0] - qx).powi(2) + (p[1] - qy).powi(2);
            if d2 < best.0 {
                best = (d2, dy.atan2(dx));
            }
        }
        best
    };
    // The grid covers the road and both sides of it: count where each
    // point fell, so a grid that missed the road would fail.
    let (mut on_road, mut left, mut right) = (0, 0, 0);
    for i in 0..60 {
        for j in 0..40 {
            let p = [-45.0 + 1.5 * i as f64, -25.0 + 1.25 * j as f64];
            let ours = road.project(p);
            match ours.lateral {
                e if e.abs() <= 0.5 * road.width => on_road += 1,
                e if e > 0.0 => left += 1,
                _ => right += 1,
            }
            let (d2, heading) = brute(p);
            assert!(
                (ours.lateral.abs() - d2.sqrt()).abs() < 1e-9,
                "at {p:?}: {ours:?} vs {}",
                d2.sqrt()
            );
            assert_eq!(
                ours.heading,
                heading,
                "at {p:?}: ours {ours:?}, brute d {} h {heading}",
                d2.sqrt()
            );
        }
    }
    assert!(
        on_road > 50 && left > 50 && right > 50,
        "{on_road} {left} {right}"
    );
}

/// The first hang of issue 27: a CBA lap whose learner is never confident
/// (threshold 1, a linear SVM on two teacher pairs) asks at every step.
/// Every request is answered and recorded, but the refits follow the
/// growth rule: from 2 pairs, one per request up to 20 pairs
/// (`1 ≥ 0.05·n` for n < 20), then one per 5 % growth — at most
/// `18 + ln(N/20)/ln(1.05) + 1` for N pairs at the lap's end.
#[test]
fn a_never_confident_cba_lap_asks_every_step_and_refits_geometrically() {
    let task = Task::default();
    let teacher = PolicyData::new(
        vec![vec![0.0, 1.0, 0.0], vec![2.9552e-10, 0.7648, 0.01]],
        vec![0.0, 0.0998],
    )
    .unwrap();
    let run = confidence_based_autonomy(
        &task,
        &Learner::LinearSvm { c: 1.0 },
        &teacher,
        1.0,
        1,
        0,
        |pose| task.expert_action(pose),
    )
    .unwrap();
    let lap = &run.laps[0];
    let steps = lap.requests;
    assert!(steps > 0 && steps <= task.lap_steps(), "{lap:?}");
    assert_eq!(run.data.len(), 2 + steps);
    let n = run.data.len() as f64;
    let bound = 18.0 + (n / 20.0).ln() / 1.05f64.ln() + 1.0;
    println!(
        "{} requests, {} refits (bound {bound:.0})",
        steps, lap.refits
    );
    assert!((lap.refits as f64) <= bound, "{lap:?}");
    assert!(lap.refits >= 18, "{lap:?}");
}

/// The second hang: a straight road 1.4·10⁹ m long would be a lap of
/// 5.6·10⁹ steps; roads are at most `MAX_ROAD_LENGTH` and
/// `MAX_ROAD_WIDTH`, so a lap is at most `MAX_ROAD_LENGTH / (v·dt)` steps.
#[test]
fn roads_are_bounded_so_laps_are() {
    use lfd_core::policy::road::{MAX_DRAWN_POINTS, MAX_ROAD_LENGTH, MAX_ROAD_WIDTH};
    let e = Road::new(&[[0.0, 0.0], [1e9, 1e9]], 4.0, false)
        .unwrap_err()
        .to_string();
    assert!(e.contains("at most 1000 m"), "{e}");
    assert!(Road::new(&[[0.0, 0.0], [MAX_ROAD_LENGTH, 0.0]], 4.0, false).is_ok());
    assert!(Road::new(&[[0.0, 0.0], [MAX_ROAD_LENGTH + 1.0, 0.0]], 4.0, false).is_err());
    assert!(Road::new(&[[0.0, 0.0], [10.0, 0.0]], MAX_ROAD_WIDTH * 2.0, false).is_err());
    let many: Vec<[f64; 2]> = (0..=MAX_DRAWN_POINTS)
        .map(|i| [i as f64 * 0.01, 0.0])
        .collect();
    assert!(Road::new(&many, 4.0, false).is_err());
    let task = Task {
        road: Road::new(&[[0.0, 0.0], [MAX_ROAD_LENGTH, 0.0]], 4.0, false).unwrap(),
        ..Task::default()
    };
    assert_eq!(task.lap_steps(), 4000);
}

/// A fit whose work estimate is over `MAX_FIT_WORK` is refused with what to
/// lower; the estimate is the learner's loop count times the nanoseconds
/// an operation takes (GPR: `(m³/3 + m²(d+1)) / 4`).
#[test]
fn a_fit_beyond_the_work_bound_is_refused_with_what_to_lower() {
    use lfd_core::policy::learn::MAX_FIT_WORK;
    let data = linear_data(3000, 0.1);
    let gpr = Learner::Gpr {
        length_scale: 1.0,
        noise: 0.01,
        max_points: 3000,
    };
    let m = 3000.0f64;
    assert_eq!(gpr.fit_work(&data), 0.25 * (m * m * m / 3.0 + m * m * 4.0));
    let e = gpr.fit(&data, 0).unwrap_err().to_string();
    assert!(e.contains("lower max_points"), "{e}");
    let mlp = Learner::Mlp {
        hidden: vec![256, 256],
        epochs: 100_000,
        rate: 0.01,
        batch: 32,
    };
    assert!(mlp.fit_work(&data) > MAX_FIT_WORK);
    assert!(mlp
        .fit(&data, 0)
        .unwrap_err()
        .to_string()
        .contains("epochs"));
    // The defaults on a lap's worth of pairs are well inside.
    let lap = linear_data(700, 0.1);
    for learner in Learner::all() {
        assert!(learner.fit_work(&lap) < 0.2 * MAX_FIT_WORK, "{learner:?}");
    }
}

/// Non-finite weights never come back as a policy: targets of 1e300 make
/// the normal equations overflow, and the fit says where.
#[test]
fn a_fit_with_non_finite_parameters_is_an_error() {
    let data = PolicyData::new(
        vec![
            vec![1e300, 0.0, 0.0],
            vec![-1e300, 1.0, 0.0],
            vec![0.0, 0.0, 1e300],
        ],
        vec![1e300, -1e300, 1e300],
    )
    .unwrap();
    let e = Learner::LeastSquares.fit(&data, 0).unwrap_err().to_string();
    assert!(e.contains("non-finite") || e.contains("singular"), "{e}");
}

/// The teacher's laps one after another: the longest run between pose
/// jumps of more than two steps (a lap of 5, a jump, a lap of 7, a jump
/// back, 2 more) is the 7.
#[test]
fn the_longest_continuous_run_is_cut_where_the_pose_jumps() {
    let step = 0.25;
    let along = |x0: f64, n: usize| -> Vec<Pose> {
        (0..n)
            .map(|i| Pose {
                x: x0 + i as f64 * step,
                y: 0.0,
                heading: 0.0,
            })
            .collect()
    };
    let mut poses = along(0.0, 5);
    poses.extend(along(100.0, 7));
    poses.extend(along(0.0, 2));
    assert_eq!(
        lfd_core::policy::longest_continuous_run(&poses, step),
        5..12
    );
    assert_eq!(lfd_core::policy::longest_continuous_run(&[], step), 0..0);
    // A step of exactly two steps is not a jump.
    let mut joined = along(0.0, 3);
    joined.extend(along(0.5 + 2.0 * step, 3));
    assert_eq!(
        lfd_core::policy::longest_continuous_run(&joined, step),
        0..6
    );
}

/// A lap's predictions are bounded like a fit (`MAX_LAP_WORK`): GPR's
/// predictive variance costs n²/2 a step, so 1 000 points on the longest
/// road (4 000 steps: ~2·10⁹) are refused with what to lower, while the
/// studio's default (500 points) on the sample road (~660 steps: ~10⁸)
/// drives.
#[test]
fn a_lap_of_predictions_is_bounded_like_a_fit() {
    use lfd_core::policy::learn::MAX_LAP_WORK;
    let data = linear_data(1000, 0.1);
    let gpr = |max_points| Learner::Gpr {
        length_scale: 1.0,
        noise: 0.01,
        max_points,
    };
    let long = Task {
        road: Road::new(&[[0.0, 0.0], [1000.0, 0.0]], 4.0, false).unwrap(),
        ..Task::default()
    };
    assert_eq!(long.lap_steps(), 4000);
    let refused = Driver::new(&gpr(1000), &data, &long, 0)
        .err()
        .unwrap()
        .to_string();
    assert!(refused.contains("lower max_points"), "{refused}");
    let sample = Task::default();
    let driver = Driver::new(&gpr(500), &data, &sample, 0).unwrap();
    let work = sample.lap_steps() as f64 * driver.policy.predict_work();
    assert!(work <= MAX_LAP_WORK, "{work:e}");
    // The bound's arithmetic: 1 000 points, d = 3 (the test's states).
    let fitted = gpr(1000).fit(&data, 0).unwrap();
    assert_eq!(fitted.predict_work(), 0.5 * 1e6 + 10.0 * 1000.0 * 3.0);
}
