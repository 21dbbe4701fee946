//! The LASA loader and EM against scikit-learn on every LASA shape (native:
//! the data live in files fetched by core/scripts/fetch-lasa.sh).
#![cfg(not(target_arch = "wasm32"))]
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

use lfd_core::gmm::GmmParams;
use lfd_core::lasa::{default_dir, load_shape, parse_shape, subsampled_rows, SHAPE_NAMES};

#[test]
fn loads_every_shape() {
    let dir = default_dir();
    for name in SHAPE_NAMES {
        let shape = load_shape(&dir, name).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(shape.demos.len(), 7, "{name}");
        for d in &shape.demos {
            assert_eq!(d.times.len(), 1000);
            assert_eq!(d.positions.len(), 2000);
            assert!(d.dt > 0.0);
        }
        // LASA demos end at the origin (the attractor).
        let strokes = shape.strokes().unwrap();
        let end = strokes[0].point(999);
        assert!(
            end[0].abs() < 1.0 && end[1].abs() < 1.0,
            "{name}: ends at {end:?}"
        );
    }
}

#[test]
fn malformed_files_are_errors() {
    for bytes in [
        &b""[..],
        &b"MATLAB 5.0 MAT-file, garbage"[..],
        &[0u8; 300][..],
    ] {
        assert!(parse_shape(bytes, "junk").is_err());
    }
    let err = load_shape(std::path::Path::new("/nonexistent"), "Angle").unwrap_err();
    assert!(err.to_string().contains("fetch-lasa.sh"), "{err}");
}

/// Same preparation as `core/scripts/make_fixtures.py`: every 10th sample of
/// each demo, rows (t, x, y), K = 6, tol 1e-3, reg 1e-6, seed 0. Every shape
/// is held to the value recorded by `core/examples/lasa_reference.rs`
/// (beside scikit-learn's): EM is seeded and deterministic, so a change can
/// only come from rounding, which moves where EM stops by at most one
/// iteration — and at convergence one iteration changes the mean
/// log-likelihood by less than the stopping tolerance, 1e-3.
#[test]
fn em_matches_the_recorded_reference_on_every_lasa_shape() {
    let reference: serde_json::Value =
        serde_json::from_str(include_str!("../fixtures/lasa_gmm_reference.json")).unwrap();
    let sklearn: serde_json::Value =
        serde_json::from_str(include_str!("../fixtures/sklearn_lasa_ll.json")).unwrap();
    let tolerance = 1e-3;
    let dir = default_dir();
    let mut failures = Vec::new();
    let (mut ours_sum, mut recorded_sum, mut sklearn_sum) = (0.0, 0.0, 0.0);
    for name in SHAPE_NAMES {
        let rows = subsampled_rows(&load_shape(&dir, name).unwrap(), 10).unwrap();
        let fit = GmmParams::new(6).fit_rows(&rows).unwrap();
        let recorded = reference["shapes"][name]["ours"].as_f64().unwrap();
        let theirs = sklearn["shapes"][name]["mean_log_likelihood"]
            .as_f64()
            .unwrap();
        // The fixture's peer column is the peer's own file, not a copy.
        assert_eq!(reference["shapes"][name]["sklearn"].as_f64(), Some(theirs));
        ours_sum += fit.log_likelihood;
        recorded_sum += recorded;
        sklearn_sum += theirs;
        if fit.log_likelihood < recorded - tolerance {
            failures.push(format!(
                "{name}: {:.5} < recorded {recorded:.5} (scikit-learn {theirs:.5})",
                fit.log_likelihood
            ));
        }
    }
    assert!(failures.is_empty(), "regressed:\n{}", failures.join("\n"));
    let n = SHAPE_NAMES.len() as f64;
    println!(
        "mean over 30 shapes: ours {:.5}, recorded {:.5}, scikit-learn {:.5}",
        ours_sum / n,
        recorded_sum / n,
        sklearn_sum / n
    );
    assert!(ours_sum / n >= recorded_sum / n - tolerance);
    // The aggregate stays within 1% of the peer's (the criterion of the
    // scikit-learn comparison; recorded: 0.17% below, from Leaf_2, Line,
    // Multi_Models_2 and Worm, where the two runs reach other local optima).
    assert!(ours_sum / n >= sklearn_sum / n - 0.01 * (sklearn_sum / n).abs());
}

/// Every DMP variant, learned from LASA handwriting nobody here tuned them
/// on, settles on its goal by 3τ — as demonstrated (the origin) and with the
/// goal moved by a fifth of the shape's extent. The bound, 10⁻³ of the
/// extent, is the one derived in `core/tests/core/dmp.rs`: the forcing term has
/// faded to ≤ 10⁻⁴ of its value at τ and the spring's transient to e^(−25).
#[test]
fn every_dmp_variant_ends_on_its_goal_at_three_tau_on_lasa() {
    use lfd_core::dmp::{DmpConfig, DmpGmr, DmpParams, Scaling};
    use lfd_core::dtw::{align, DtwParams, Reference};
    let dir = default_dir();
    let mut report = Vec::new();
    for name in ["Angle", "CShape", "Sshape", "Worm", "Leaf_2", "heee"] {
        let strokes = load_shape(&dir, name).unwrap().strokes().unwrap();
        let resampled: Vec<_> = strokes
            .iter()
            .map(|s| s.resample_time(200).unwrap())
            .collect();
        let aligned = align(&resampled, Reference::First, &DtwParams::new().band(20))
            .unwrap()
            .aligned;
        let extent = aligned[0]
            .bounds()
            .iter()
            .map(|(a, b)| b - a)
            .fold(0.0, f64::max);
        for scaling in Scaling::ALL {
            let params = DmpParams::new(30).scaling(scaling);
            let single = params.fit(&aligned[0]).unwrap();
            let combined =
                DmpGmr::fit(&params, &GmmParams::new(6).regularization(1e-3), &aligned).unwrap();
            for moved in [false, true] {
                let goal = moved.then(|| vec![0.2 * extent, -0.2 * extent]);
                let config = DmpConfig {
                    goal: goal.clone(),
                    ..DmpConfig::new().horizon(3.0)
                };
                for (model, out, own_goal) in [
                    ("DMP", single.rollout(&config).unwrap(), &single.goal),
                    (
                        "DMP+GMR",
                        combined.rollout(&config).unwrap(),
                        &combined.goal,
                    ),
                ] {
                    let want = goal.clone().unwrap_or_else(|| own_goal.clone());
                    let end = out.point(out.len() - 1);
                    let miss = ((end[0] - want[0]).powi(2) + (end[1] - want[1]).powi(2)).sqrt();
                    if miss >= 1e-3 * extent {
                        report.push(format!(
                            "{name} {model} {scaling:?} moved={moved}: {miss:.4} of {extent:.1}"
                        ));
                    }
                }
            }
        }
    }
    assert!(report.is_empty(), "missed the goal:\n{}", report.join("\n"));
}
