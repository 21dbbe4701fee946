//! Strokes: resampling, derivatives, smoothing, time normalisation, CSV.
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

use lfd_core::trajectory::{read_csv, time_position_rows, write_csv, Demonstration, Stroke};
use lfd_core::Error;

fn line(n: usize) -> Stroke {
    // x = t², y = 2t over t ∈ [0, 1] with uneven time steps.
    let times: Vec<f64> = (0..n)
        .map(|i| (i as f64 / (n - 1) as f64).powf(1.5))
        .collect();
    let pos = times.iter().flat_map(|t| [t * t, 2.0 * t]).collect();
    Stroke::new(2, times, pos).unwrap()
}

#[test]
fn resample_in_time_is_uniform_and_exact_on_linear_segments() {
    let s = Stroke::new(1, vec![0.0, 1.0, 3.0], vec![0.0, 10.0, 30.0]).unwrap();
    let r = s.resample_time(7).unwrap();
    assert_eq!(r.times(), &[0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0]);
    assert_eq!(r.positions(), &[0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0]);
}

#[test]
fn resample_by_arc_length_spaces_points_evenly() {
    let s = line(50);
    let r = s.resample_arc_length(30).unwrap();
    assert_eq!(r.len(), 30);
    let steps: Vec<f64> = (1..30)
        .map(|i| {
            let (a, b) = (r.point(i - 1), r.point(i));
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
        })
        .collect();
    let mean = steps.iter().sum::<f64>() / steps.len() as f64;
    assert!(
        steps.iter().all(|s| (s - mean).abs() < 0.02 * mean),
        "{steps:?}"
    );
    assert_eq!(r.point(0), s.point(0));
    assert_eq!(r.point(29), s.point(49));
    assert!((r.arc_length() - s.arc_length()).abs() < 1e-3 * s.arc_length());
}

#[test]
fn duplicate_points_and_times_resample_without_nan() {
    let s = Stroke::new(
        2,
        vec![0.0, 0.0, 0.0, 1.0, 1.0],
        vec![1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 2.0, 2.0, 2.0, 2.0],
    )
    .unwrap();
    for r in [
        s.resample_time(9).unwrap(),
        s.resample_arc_length(9).unwrap(),
    ] {
        assert!(r.positions().iter().all(|v| v.is_finite()));
        assert_eq!(r.point(0), &[1.0, 1.0]);
        assert_eq!(r.point(8), &[2.0, 2.0]);
    }
    // A stroke drawn within one event (all times equal) resamples by index.
    let still = Stroke::new(1, vec![5.0; 3], vec![0.0, 1.0, 2.0]).unwrap();
    assert_eq!(
        still.resample_time(5).unwrap().positions(),
        &[0.0, 0.5, 1.0, 1.5, 2.0]
    );
    // A stroke that never moves resamples to the same point.
    let dot = Stroke::new(2, vec![0.0, 0.1], vec![3.0, 4.0, 3.0, 4.0]).unwrap();
    assert!(dot
        .resample_arc_length(4)
        .unwrap()
        .points()
        .all(|p| p == [3.0, 4.0]));
}

#[test]
fn derivatives_match_the_analytic_ones() {
    // x = t², y = 2t: v = (2t, 2), a = (2, 0); second-order differences are
    // exact for quadratics inside, first order at the ends.
    let s = line(200);
    let v = s.velocity().unwrap();
    let a = s.acceleration().unwrap();
    for i in 2..198 {
        let t = s.times()[i];
        assert!((v[2 * i] - 2.0 * t).abs() < 1e-9, "v at {t}");
        assert!((v[2 * i + 1] - 2.0).abs() < 1e-9);
        assert!((a[2 * i] - 2.0).abs() < 1e-6, "a at {t}: {}", a[2 * i]);
        assert!(a[2 * i + 1].abs() < 1e-6);
    }
    let duplicate = Stroke::new(1, vec![0.0, 0.0, 1.0], vec![0.0, 1.0, 2.0]).unwrap();
    assert!(duplicate.velocity().is_err());
}

#[test]
fn savitzky_golay_keeps_polynomials_and_reduces_noise() {
    // A cubic is preserved exactly by a cubic filter, also at the edges.
    let pos: Vec<f64> = (0..40)
        .map(|i| {
            let x = f64::from(i) * 0.1;
            x * x * x - 2.0 * x
        })
        .collect();
    let s = Stroke::uniform(1, 0.1, pos.clone()).unwrap();
    let smoothed = s.smoothed(9, 3).unwrap();
    for (a, b) in smoothed.positions().iter().zip(&pos) {
        assert!((a - b).abs() < 1e-9);
    }
    // Alternating noise on a line is removed by a linear filter.
    let noisy: Vec<f64> = (0..40)
        .map(|i| f64::from(i) + if i % 2 == 0 { 0.5 } else { -0.5 })
        .collect();
    let s = Stroke::uniform(1, 0.1, noisy)
        .unwrap()
        .smoothed(11, 1)
        .unwrap();
    let err: f64 = s.positions()[5..35]
        .iter()
        .enumerate()
        .map(|(i, v)| (v - (i + 5) as f64).abs())
        .fold(0.0, f64::max);
    assert!(err < 0.05, "residual {err}");
    assert!(Stroke::uniform(1, 0.1, vec![0.0; 5])
        .unwrap()
        .smoothed(9, 3)
        .is_err());
    assert!(Stroke::uniform(1, 0.1, vec![0.0; 20])
        .unwrap()
        .smoothed(8, 3)
        .is_err());
}

#[test]
fn time_normalisation() {
    let s = Stroke::new(1, vec![2.0, 3.0, 6.0], vec![0.0, 1.0, 2.0]).unwrap();
    assert_eq!(s.normalized_time().times(), &[0.0, 0.25, 1.0]);
    let still = Stroke::new(1, vec![2.0; 3], vec![0.0, 1.0, 2.0]).unwrap();
    assert_eq!(still.normalized_time().times(), &[0.0, 0.5, 1.0]);
}

#[test]
fn csv_round_trip_with_multi_stroke_demos_and_pressure() {
    let a = Stroke::new(2, vec![0.0, 0.1], vec![0.0, 0.0, 1.0, 0.5])
        .unwrap()
        .with_pressure(vec![0.2, 0.9])
        .unwrap();
    let b = Stroke::new(2, vec![0.3, 0.4, 0.5], vec![2.0, 2.0, 3.0, 3.0, 4.0, 1.0])
        .unwrap()
        .with_pressure(vec![0.5, 0.5, 0.4])
        .unwrap();
    let demos = vec![
        Demonstration::new(vec![a, b.clone()]).unwrap(),
        Demonstration::single(b),
    ];
    let mut bytes = Vec::new();
    write_csv(&demos, &mut bytes).unwrap();
    let text = String::from_utf8(bytes.clone()).unwrap();
    assert!(
        text.starts_with("demo,stroke,t,x,y,pressure\n0,0,0,0,0,0.2\n"),
        "{text}"
    );
    assert_eq!(read_csv(bytes.as_slice()).unwrap(), demos);
}

#[test]
fn csv_reads_three_dimensions_and_rejects_garbage() {
    let text = "demo,stroke,t,x,y,z\n0,0,0,1,2,3\n0,0,1,4,5,6\n1,0,0,0,0,0\n";
    let demos = read_csv(text.as_bytes()).unwrap();
    assert_eq!(demos.len(), 2);
    assert_eq!(demos[0].dim(), 3);
    assert_eq!(demos[0].strokes()[0].point(1), &[4.0, 5.0, 6.0]);
    // Each bad file gets the error that names its problem.
    let header = |e: &Error| matches!(e, Error::Csv(m) if m.contains("header must start"));
    type Expected<'a> = &'a dyn Fn(&Error) -> bool;
    let cases: [(&str, Expected<'_>); 9] = [
        ("", &header),
        ("a,b,c\n1,2,3\n", &header),
        ("demo,stroke,t\n0,0,1\n", &header),
        (
            "demo,stroke,t,x\n0,0,zero,1\n",
            &|e| matches!(e, Error::Csv(m) if m.contains("row 2, column `t`")),
        ),
        (
            "demo,stroke,t,x\n0,0,1\n",
            &|e| matches!(e, Error::Csv(m) if m.contains("3 fields")),
        ),
        (
            "demo,stroke,t,x\n0,0,1,NaN\n",
            &|e| matches!(e, Error::Csv(m) if m.contains("row 2, column `x`: `NaN` is not a finite")),
        ),
        (
            "demo,stroke,t,x\n0,0,1,1\n0,0,0,1\n",
            &|e| matches!(e, Error::Csv(m) if m.contains("demo `0`, stroke `0`: time stamps must")),
        ),
        (
            "demo,stroke,t,x,y\n",
            &|e| matches!(e, Error::Csv(m) if m.contains("no rows")),
        ),
        (
            "demo,stroke,t,x,pressure\n0,0,0,1,0.5\n0,0,1,1,\n",
            &|e| matches!(e, Error::Csv(m) if m.contains("1 of its 2 rows have a pressure")),
        ),
    ];
    for (bad, expected) in cases {
        let err = read_csv(bad.as_bytes()).unwrap_err();
        assert!(expected(&err), "{bad:?} gave {err:?}");
    }
}

#[test]
fn multi_stroke_concatenation_and_space_time_rows() {
    let a = Stroke::new(1, vec![0.0, 1.0], vec![0.0, 1.0]).unwrap();
    let b = Stroke::new(1, vec![0.5, 1.5], vec![5.0, 6.0]).unwrap();
    let demo = Demonstration::new(vec![a, b]).unwrap();
    let joined = demo.concatenated();
    assert_eq!(joined.times(), &[0.0, 1.0, 1.0, 2.0]);
    let rows = time_position_rows(&[joined]).unwrap();
    assert_eq!((rows.dim(), rows.len()), (2, 4));
    assert_eq!(&*rows, &[0.0, 0.0, 1.0, 1.0, 1.0, 5.0, 2.0, 6.0]);
    assert_eq!(rows.row(2), &[1.0, 5.0]);
}

#[test]
fn session_json_is_validated_on_load() {
    let s = line(5);
    let json = serde_json::to_string(&s).unwrap();
    assert_eq!(serde_json::from_str::<Stroke>(&json).unwrap(), s);
    for bad in [
        r#"{"dim":2,"t":[],"pos":[]}"#,
        r#"{"dim":2,"t":[0,1],"pos":[1,2,3]}"#,
        r#"{"dim":0,"t":[0],"pos":[]}"#,
        r#"{"dim":1,"t":[1,0],"pos":[1,2]}"#,
        r#"{"dim":1,"t":[0,1],"pos":[1,2],"pressure":[1]}"#,
    ] {
        assert!(serde_json::from_str::<Stroke>(bad).is_err(), "{bad}");
    }
}

/// Pressure survives a round trip when only some strokes have it, and many
/// demo ids group correctly (linear-time grouping by id).
#[test]
fn csv_keeps_partial_pressure_and_groups_many_ids() {
    let with = Stroke::new(2, vec![0.0, 1.0], vec![0.0, 0.0, 1.0, 1.0])
        .unwrap()
        .with_pressure(vec![0.2, 0.7])
        .unwrap();
    let without = Stroke::new(2, vec![0.0, 1.0], vec![5.0, 5.0, 6.0, 6.0]).unwrap();
    let demos = vec![
        Demonstration::new(vec![with, without.clone()]).unwrap(),
        Demonstration::single(without),
    ];
    let mut bytes = Vec::new();
    write_csv(&demos, &mut bytes).unwrap();
    assert_eq!(read_csv(bytes.as_slice()).unwrap(), demos);
    // 5000 demos of one sample each, ids interleaved with a second stroke.
    let mut text = String::from("demo,stroke,t,x\n");
    for d in 0..5000 {
        text.push_str(&format!("{d},0,0,{d}\n"));
    }
    for d in 0..5000 {
        text.push_str(&format!("{d},1,1,{d}\n"));
    }
    let read = read_csv(text.as_bytes()).unwrap();
    assert_eq!(read.len(), 5000);
    assert!(read
        .iter()
        .enumerate()
        .all(|(d, demo)| demo.strokes().len() == 2 && demo.strokes()[1].point(0) == [d as f64]));
}

/// A stroke's bounds are each coordinate's least and largest value, in 2-D
/// (its own loop) and in 3-D.
#[test]
fn bounds_are_each_coordinates_extremes() {
    for dim in [2usize, 3] {
        let n = 57;
        let times: Vec<f64> = (0..n).map(|i| i as f64).collect();
        let positions: Vec<f64> = (0..n * dim)
            .map(|i| ((i * 7919) % 101) as f64 - 50.0 + i as f64 * 1e-3)
            .collect();
        let stroke = lfd_core::trajectory::Stroke::new(dim, times, positions.clone()).unwrap();
        let expected: Vec<(f64, f64)> = (0..dim)
            .map(|k| {
                let column = positions.iter().skip(k).step_by(dim).copied();
                (
                    column.clone().fold(f64::INFINITY, f64::min),
                    column.fold(f64::NEG_INFINITY, f64::max),
                )
            })
            .collect();
        assert_eq!(stroke.bounds(), expected, "dim {dim}");
    }
}
