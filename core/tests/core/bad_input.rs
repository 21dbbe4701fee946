//! Bad input gets a typed error or a finite result — never a panic, never an
//! endless loop (peers' reports: tslearn #354 NaN/empty loops forever,
//! dtaidistance #131 tiny window, gmr #27 non-PSD/NaN).
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

use lfd_core::dtw::{align, dtw, DtwParams, Reference};
use lfd_core::gmm::{select_k_by_bic, GmmParams};
use lfd_core::pipeline::{refit, PipelineParams};
use lfd_core::trajectory::Stroke;
use lfd_core::Error;

fn no_clock() -> f64 {
    0.0
}

#[test]
fn empty_and_one_sample_strokes() {
    assert_eq!(
        Stroke::new(2, vec![], vec![]),
        Err(Error::TooFewSamples { needed: 1, got: 0 })
    );
    let one = Stroke::new(2, vec![0.0], vec![1.0, 2.0]).unwrap();
    assert!(matches!(
        one.resample_time(10),
        Err(Error::TooFewSamples { .. })
    ));
    assert!(matches!(
        one.resample_arc_length(10),
        Err(Error::TooFewSamples { .. })
    ));
    assert!(matches!(one.velocity(), Err(Error::TooFewSamples { .. })));
    // DTW of one-sample sequences is well defined.
    assert_eq!(
        dtw(&[1.0, 2.0], &[1.0, 2.0], 2, &DtwParams::new())
            .unwrap()
            .distance,
        0.0
    );
    assert!(matches!(
        dtw(&[], &[1.0], 1, &DtwParams::new()),
        Err(Error::TooFewSamples { .. })
    ));
    // The live pipeline refuses a one-sample demo with a clear error.
    let err = refit(&[one], &PipelineParams::default(), None, &no_clock).unwrap_err();
    assert!(matches!(err, Error::TooFewSamples { .. }), "{err}");
    assert!(matches!(
        refit(&[], &PipelineParams::default(), None, &no_clock),
        Err(Error::NoDemonstrations)
    ));
}

#[test]
fn nan_and_infinity_are_refused_everywhere() {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert!(matches!(
            Stroke::new(1, vec![0.0, 1.0], vec![0.0, bad]),
            Err(Error::NonFinite { index: 1, .. })
        ));
        assert!(matches!(
            Stroke::new(1, vec![0.0, bad], vec![0.0, 1.0]),
            Err(Error::NonFinite { .. })
        ));
        assert!(matches!(
            dtw(&[0.0, bad], &[0.0], 1, &DtwParams::new()),
            Err(Error::NonFinite { .. })
        ));
        assert!(matches!(
            GmmParams::new(1).fit(&[0.0, bad, 1.0, 2.0], 2),
            Err(Error::NonFinite { .. })
        ));
        let mut s = Stroke::new(1, vec![0.0], vec![0.0]).unwrap();
        assert!(s.push(1.0, &[bad], None).is_err());
        assert!(s.push(bad, &[1.0], None).is_err());
        assert_eq!(
            s.len(),
            1,
            "a refused sample loses nothing and adds nothing"
        );
    }
    let model = GmmParams::new(1)
        .fit(&[0.0, 1.0, 2.0, 3.0], 1)
        .unwrap()
        .model;
    let gmr = model.condition(&[0], &[0]);
    assert!(gmr.is_err(), "overlapping inputs/outputs");
    let two_d = GmmParams::new(1)
        .fit(&[0.0, 1.0, 2.0, 3.0, 4.0, 4.0], 2)
        .unwrap()
        .model;
    let gmr = two_d.condition(&[0], &[1]).unwrap();
    assert!(matches!(
        gmr.predict(&[f64::NAN]),
        Err(Error::NonFinite { .. })
    ));
    assert!(matches!(
        GmmParams::new(1).tolerance(f64::NAN).fit(&[0.0], 1),
        Err(Error::InvalidParameter { .. })
    ));
}

#[test]
fn identical_samples_fit_finitely() {
    let data = vec![3.0; 3 * 50];
    let fit = GmmParams::new(4).fit(&data, 3).unwrap();
    assert!(fit.log_likelihood.is_finite());
    for c in fit.model.components() {
        assert!(c.mean.iter().all(|v| (v - 3.0).abs() < 1e-9));
        assert!(c.covariance.iter().all(|v| v.is_finite()));
    }
    let gmr = fit.model.condition(&[0], &[1, 2]).unwrap();
    let p = gmr.predict(&[3.0]).unwrap();
    assert!(p.mean.iter().all(|v| (v - 3.0).abs() < 1e-9));
    // DTW of constant sequences, alignment of identical demos.
    let s = Stroke::new(2, vec![0.0; 10], vec![1.0; 20]).unwrap();
    let al = align(
        &[s.clone(), s.clone()],
        Reference::Medoid,
        &DtwParams::new().band(1),
    )
    .unwrap();
    assert_eq!(al.distances, vec![0.0, 0.0]);
    let out = refit(&[s.clone(), s], &PipelineParams::default(), None, &no_clock).unwrap();
    assert!(out.regression.means.iter().all(|v| v.is_finite()));
}

#[test]
fn collinear_points_fit_finitely() {
    // Points on a line in 3-D: every covariance is singular without
    // regularisation.
    let data: Vec<f64> = (0..200)
        .flat_map(|i| {
            let s = f64::from(i);
            [s, 2.0 * s, -s]
        })
        .collect();
    for reg in [1e-6, 0.0] {
        let fit = GmmParams::new(5).regularization(reg).fit(&data, 3).unwrap();
        assert!(fit.log_likelihood.is_finite(), "reg {reg}");
        let gmr = fit.model.condition(&[0], &[1, 2]).unwrap();
        let p = gmr.predict(&[100.0]).unwrap();
        // Singular covariances are regularised by jitter, so the line is
        // followed to a relative 1e-5, not exactly.
        assert!(
            (p.mean[0] - 200.0).abs() < 1e-2 && (p.mean[1] + 100.0).abs() < 1e-2,
            "{}",
            p.mean
        );
    }
}

#[test]
fn huge_coordinates_stay_finite() {
    let demos: Vec<Stroke> = (0..3)
        .map(|d| {
            let pos = (0..100).flat_map(|i| {
                let s = f64::from(i) / 99.0;
                [1e9 * s + 1e6 * f64::from(d), 1e9 * (3.0 * s).sin()]
            });
            Stroke::uniform(2, 0.01, pos.collect()).unwrap()
        })
        .collect();
    let out = refit(&demos, &PipelineParams::default(), None, &no_clock).unwrap();
    assert!(out.gmm.log_likelihood.is_finite());
    assert!(out
        .regression
        .means
        .iter()
        .chain(&out.regression.covariances)
        .all(|v| v.is_finite()));
    // Beyond what f64 can square, a clear error rather than inf/NaN.
    let huge = [1e200, 0.0, -1e200, 0.0];
    assert!(matches!(
        dtw(&huge[..2], &huge[2..], 2, &DtwParams::new()),
        Err(Error::Numerical {
            what: lfd_core::NumericalFailure::Overflow(_),
            ..
        })
    ));
}

#[test]
fn demos_of_different_dimension() {
    let a = Stroke::new(2, vec![0.0, 1.0], vec![0.0; 4]).unwrap();
    let b = Stroke::new(3, vec![0.0, 1.0], vec![0.0; 6]).unwrap();
    assert!(matches!(
        align(&[a.clone(), b.clone()], Reference::First, &DtwParams::new()),
        Err(Error::DimensionMismatch { .. })
    ));
    assert!(matches!(
        refit(
            &[a.clone(), b.clone()],
            &PipelineParams::default(),
            None,
            &no_clock
        ),
        Err(Error::DimensionMismatch { .. })
    ));
    assert!(lfd_core::trajectory::Demonstration::new(vec![a, b]).is_err());
    assert!(matches!(
        dtw(&[0.0; 5], &[0.0; 4], 2, &DtwParams::new()),
        Err(Error::ShapeMismatch { .. })
    ));
}

#[test]
fn k_larger_than_the_data() {
    assert_eq!(
        GmmParams::new(5).fit(&[0.0, 1.0, 2.0], 1).unwrap_err(),
        Error::TooManyComponents { k: 5, n: 3 }
    );
    assert!(matches!(
        GmmParams::new(0).fit(&[0.0], 1),
        Err(Error::InvalidParameter { .. })
    ));
    // K = N works: one point per component.
    let fit = GmmParams::new(3).fit(&[0.0, 5.0, 10.0], 1).unwrap();
    assert!(fit.log_likelihood.is_finite());
    // BIC skips Ks the data cannot support instead of failing.
    let sel = select_k_by_bic(&GmmParams::new(9), &[0.0, 1.0, 2.0, 10.0], 1).unwrap();
    assert!(sel.scores.iter().all(|(k, _)| *k <= 4));
    // The pipeline with more components than samples says so.
    let s = Stroke::new(1, vec![0.0, 1.0], vec![0.0, 1.0]).unwrap();
    let params = PipelineParams {
        resample: 3,
        gmm: GmmParams::new(10),
        ..PipelineParams::default()
    };
    assert!(matches!(
        refit(&[s], &params, None, &no_clock),
        Err(Error::TooManyComponents { k: 10, n: 3 })
    ));
}

#[test]
fn tiny_band_never_gives_a_wrong_answer() {
    // dtaidistance #131: a window smaller than the length difference.
    let a: Vec<f64> = (0..100).map(f64::from).collect();
    let b: Vec<f64> = (0..10).map(|i| f64::from(i) * 11.0).collect();
    let r = dtw(&a, &b, 1, &DtwParams::new().band(1)).unwrap();
    assert!(r.warning.is_some());
    assert!(r.distance.is_finite());
    assert_eq!(r.path.last(), Some(&(99, 9)));
}

/// Numbers that would allocate without bound, run for minutes or overflow
/// come back as typed errors (the classes of the robustness run): the work
/// is bounded before any allocation, outputs are finite or an error.
#[test]
fn unbounded_work_and_overflow_are_typed_errors() {
    use lfd_core::arm::{
        iterative_learning_control, plan_writing, Arm, JointDynamics, Page, PageMapping, PenMotion,
    };
    use lfd_core::dmp::{DmpConfig, DmpParams};
    use lfd_core::metrics::evaluate;
    use lfd_core::promp::ProMpParams;
    let line = |scale: f64, duration: f64| {
        let times: Vec<f64> = (0..50).map(|i| duration * f64::from(i) / 49.0).collect();
        let pos = times
            .iter()
            .flat_map(|t| [scale * t / duration, scale * (t / duration).powi(2)])
            .collect();
        Stroke::new(2, times, pos).unwrap()
    };
    let invalid = |r: Result<(), Error>| matches!(r, Err(Error::InvalidParameter { .. }));
    // Counts: resampling, basis functions, ProMP draws, ILC trials, horizons.
    assert!(invalid(line(1.0, 1.0).resample_time(usize::MAX).map(drop)));
    assert!(invalid(
        DmpParams::new(usize::MAX).fit(&line(1.0, 1.0)).map(drop)
    ));
    assert!(invalid(
        ProMpParams::new(usize::MAX)
            .fit(&[line(1.0, 1.0)])
            .map(drop)
    ));
    let promp = ProMpParams::new(10)
        .fit(&[line(1.0, 1.0), line(1.1, 1.0)])
        .unwrap();
    assert!(invalid(promp.sample(4_000_000_000, 100, None, 0).map(drop)));
    assert!(invalid(promp.trajectory(usize::MAX, None).map(drop)));
    let dmp = DmpParams::new(20).fit(&line(1.0, 1.0)).unwrap();
    assert!(invalid(
        dmp.rollout(&DmpConfig::new().horizon(1e7)).map(drop)
    ));
    let arm = Arm::baxter_left();
    let page = Page::default();
    let mapping = PageMapping::fit(&[line(100.0, 1.0)], &page, 0.7, true).unwrap();
    for (stroke, dt) in [(line(100.0, 1.0), 1e-9), (line(100.0, 2e9), 0.01)] {
        let motion = PenMotion {
            dt,
            ..PenMotion::default()
        };
        assert!(
            invalid(plan_writing(&[stroke], &page, &mapping, &motion).map(drop)),
            "dt {dt}"
        );
    }
    let plan = plan_writing(&[line(100.0, 1.0)], &page, &mapping, &PenMotion::default()).unwrap();
    let writing = arm
        .write(
            &plan,
            &Arm::writing_posture(),
            &lfd_core::arm::IkOptions::default(),
        )
        .unwrap();
    let dynamics = JointDynamics::baxter(&arm, &Arm::writing_posture(), 12.0, 0.9).unwrap();
    assert!(invalid(
        iterative_learning_control(&dynamics, &writing.commanded, 100_000, 1.0).map(drop)
    ));
    // Overflow: interpolating near ±f64::MAX, squaring 1e160, GMR far away.
    let huge = Stroke::new(2, vec![0.0, 1.0], vec![-1e308, 1e308, 1e308, -1e308]).unwrap();
    assert!(matches!(
        huge.resample_time(5),
        Err(Error::NonFinite { .. })
    ));
    let big = line(1e160, 1.0);
    let overflow = evaluate(&big, &line(-1e160, 1.0), 50);
    assert!(
        matches!(
            overflow,
            Err(Error::Numerical {
                what: lfd_core::NumericalFailure::Overflow(_),
                ..
            })
        ),
        "{overflow:?}"
    );
    let rows = lfd_core::trajectory::time_position_rows(&[line(1.0, 1.0)]).unwrap();
    let gmm = GmmParams::new(2).fit_rows(&rows).unwrap().model;
    let gmr = gmm.condition(&[0], &[1, 2]).unwrap();
    assert!(matches!(
        gmr.predict_many(&[1e300]),
        Err(Error::Numerical {
            what: lfd_core::NumericalFailure::NonFinite,
            ..
        })
    ));
    let loose = GmmParams::new(2).regularization(1e308).fit_rows(&rows);
    if let Ok(fit) = loose {
        let r = fit
            .model
            .condition(&[0], &[1, 2])
            .unwrap()
            .predict_many(&[0.5]);
        assert!(r.is_err(), "infinite covariances come back as an error");
    }
}

/// A deserialised ProMP whose weights do not fit its dimension is an error,
/// not a panic (the core promises a malformed file is an `Error`).
#[test]
fn a_malformed_promp_is_an_error() {
    let s = Stroke::new(1, vec![0.0, 0.5, 1.0], vec![0.0, 1.0, 0.0]).unwrap();
    let mut promp = lfd_core::promp::ProMpParams::new(5)
        .fit(&[s.clone(), s])
        .unwrap();
    promp.dim = 3;
    assert!(matches!(
        promp.trajectory(10, None),
        Err(Error::ShapeMismatch { .. })
    ));
    assert!(matches!(
        promp.sample(2, 10, None, 0),
        Err(Error::ShapeMismatch { .. })
    ));
    assert!(promp
        .condition(&[])
        .is_ok_and(|p| p.trajectory(10, None).is_err()));
}

/// Every model the core serialises is checked when it is read back: a file
/// whose shapes, values or keys are wrong is an error at load time (with the
/// reason), not a panic or a NaN at the first rollout; a model's own file
/// reads back equal.
#[test]
fn malformed_model_files_are_errors_at_load_time() {
    use lfd_core::arm::{Arm, JointDynamics, Page};
    use lfd_core::dmp::{Dmp, DmpGmr, DmpParams};
    use lfd_core::gmm::Gmm;
    use lfd_core::movement::{Imitate, TimeGmr, TimeGmrParams};
    use lfd_core::promp::{ProMp, ProMpParams};
    use serde_json::{json, Value};

    let demos: Vec<Stroke> = (0..3)
        .map(|k| {
            let t: Vec<f64> = (0..50).map(|i| i as f64 / 49.0).collect();
            let pos = t
                .iter()
                .flat_map(|&t| [t * 10.0, (t * 3.0).sin() + 0.1 * k as f64])
                .collect();
            Stroke::new(2, t, pos).unwrap()
        })
        .collect();

    /// `value` with one field replaced (a JSON pointer) must not load as `T`;
    /// the error must mention `needle`.
    fn refused<T: serde::de::DeserializeOwned>(
        good: &Value,
        pointer: &str,
        bad: Value,
        needle: &str,
    ) {
        let mut value = good.clone();
        *value.pointer_mut(pointer).unwrap() = bad;
        let err = serde_json::from_value::<T>(value)
            .err()
            .unwrap()
            .to_string();
        assert!(
            err.contains(needle),
            "{pointer}: `{err}` should mention `{needle}`"
        );
    }
    fn round_trip<
        T: serde::Serialize + serde::de::DeserializeOwned + PartialEq + std::fmt::Debug,
    >(
        model: &T,
    ) -> Value {
        let value = serde_json::to_value(model).unwrap();
        assert_eq!(&serde_json::from_value::<T>(value.clone()).unwrap(), model);
        value
    }

    let dmp = round_trip(&DmpParams::new(20).fit(&demos[0]).unwrap());
    refused::<Dmp>(&dmp, "/weights", json!([1.0, 2.0]), "weights");
    refused::<Dmp>(&dmp, "/dim", json!(3), "weights");
    refused::<Dmp>(&dmp, "/tau", json!(-1.0), "tau");
    refused::<Dmp>(&dmp, "/goal", json!([1.0]), "dimension");
    refused::<Dmp>(&dmp, "/widths/0", json!(-2.0), "widths");
    refused::<Dmp>(&dmp, "/samples", json!(0), "samples");
    refused::<Dmp>(&dmp, "/params/n_basis", json!(100_000), "n_basis");
    refused::<Dmp>(&dmp, "/params/alpha_z", json!(0.0), "alpha_z");
    let mut extra = dmp.clone();
    extra["weightz"] = json!([]);
    assert!(serde_json::from_value::<Dmp>(extra)
        .unwrap_err()
        .to_string()
        .contains("unknown field `weightz`"));

    let dmp_gmr =
        round_trip(&DmpGmr::fit(&DmpParams::new(15), &GmmParams::new(3), &demos).unwrap());
    refused::<DmpGmr>(&dmp_gmr, "/dim", json!(1), "dimension");
    refused::<DmpGmr>(&dmp_gmr, "/start", json!([0.0, 1.0, 0.0]), "dimension");
    refused::<DmpGmr>(&dmp_gmr, "/gmm/components/0/weight", json!(-1.0), "weight");

    let promp = round_trip(&ProMpParams::new(8).fit(&demos).unwrap());
    refused::<ProMp>(&promp, "/dim", json!(3), "ProMP weights");
    refused::<ProMp>(&promp, "/duration", json!(0.0), "duration");
    refused::<ProMp>(
        &promp,
        "/demo_weights/1",
        json!([[1.0], 1, null]),
        "demo weights",
    );
    refused::<ProMp>(&promp, "/params/width", json!(-1.0), "width");
    let mut asymmetric = promp.clone();
    // nalgebra stores a matrix as [data, rows, cols], column-major.
    asymmetric["covariance"][0][1] = json!(5.0);
    assert!(serde_json::from_value::<ProMp>(asymmetric).is_err());

    let time_gmr = round_trip(
        &TimeGmrParams {
            gmm: GmmParams::new(3),
        }
        .imitate(&demos, 0)
        .unwrap(),
    );
    refused::<TimeGmr>(&time_gmr, "/end_time", json!(-5.0), "start < end");
    refused::<Gmm>(&time_gmr["gmm"], "/dim", json!(5), "dimension");

    let arm = round_trip(&Arm::baxter_left());
    refused::<Arm>(&arm, "/joints/2/min", json!(10.0), "min ≤ max");
    let page = round_trip(&Page::default());
    refused::<Page>(&page, "/right", json!([2.0, 0.0, 0.0]), "unit");
    let dynamics = round_trip(
        &JointDynamics::baxter(
            &Arm::baxter_left(),
            &lfd_core::arm::Joints::zeros(),
            20.0,
            1.0,
        )
        .unwrap(),
    );
    refused::<JointDynamics>(&dynamics, "/inertia/0", json!(-1.0), "");

    // Unknown keys inside a stroke or a demonstration are refused too.
    let stroke = serde_json::to_value(&demos[0]).unwrap();
    let mut misspelt = stroke.clone();
    misspelt["presure"] = json!([]);
    assert!(serde_json::from_value::<Stroke>(misspelt)
        .unwrap_err()
        .to_string()
        .contains("unknown field `presure`"));
    let demo = json!({ "strokes": [stroke], "colour": "red" });
    assert!(serde_json::from_value::<lfd_core::trajectory::Demonstration>(demo).is_err());
}

/// A parameter out of its range says which, its value and the range as
/// numbers (not only in words): what a UI needs to clamp or to point at it.
#[test]
fn an_invalid_parameter_carries_its_name_value_and_range() {
    let err = lfd_core::ds::SedsParams::new(60).check().unwrap_err();
    assert_eq!(
        err,
        Error::InvalidParameter {
            name: "k",
            value: Some(60.0),
            expected: lfd_core::Expected::Range {
                min: 1.0,
                max: 50.0
            },
        }
    );
    assert_eq!(
        err.to_string(),
        "invalid parameter `k`: must be 1…50, got 60"
    );
    let err = lfd_core::hmm::HmmParams::new(4)
        .regularization(-1.0)
        .check()
        .unwrap_err();
    assert!(
        matches!(
            err,
            Error::InvalidParameter {
                name: "regularization",
                value: Some(v),
                expected: lfd_core::Expected::AtLeast(min),
            } if v == -1.0 && min == 0.0
        ),
        "{err:?}"
    );
}
