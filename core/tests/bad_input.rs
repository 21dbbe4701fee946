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
        Err(Error::Numerical(_))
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
