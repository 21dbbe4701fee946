//! `ProMP`s: the weight distribution, exact via-point conditioning, sampling,
//! time scaling, bad input.
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

use lfd_core::promp::{ProMpParams, ViaPoint};
use lfd_core::trajectory::Stroke;
use nalgebra::{DMatrix, DVector};

/// Seven demos whose speed, amplitude, offset and phase vary independently
/// (so the weight distribution has room for several via-points).
fn demos() -> Vec<Stroke> {
    (0..7)
        .map(|k| {
            let kf = k as f64;
            let n = 120 + 10 * k;
            let (a, offset) = (30.0 + 5.0 * (1.3 * kf).sin(), 3.0 * (2.1 * kf).cos());
            let (speed, shift) = (50.0 + 4.0 * (0.7 * kf + 1.0).sin(), 0.2 * (1.9 * kf).sin());
            let times: Vec<f64> = (0..n).map(|i| 2.0 * i as f64 / (n - 1) as f64).collect();
            let pos = times
                .iter()
                .flat_map(|t| {
                    let pi = std::f64::consts::PI;
                    [
                        speed * t + 2.0 * (pi * t / 2.0 + kf).sin(),
                        a * (pi * t + shift).sin() + offset,
                    ]
                })
                .collect();
            Stroke::new(2, times, pos).unwrap()
        })
        .collect()
}

#[test]
fn mean_is_the_average_of_the_demo_weights() {
    let promp = ProMpParams::new(20).fit(&demos()).unwrap();
    let avg = promp
        .demo_weights
        .iter()
        .fold(DVector::zeros(40), |a, w| a + w)
        / 7.0;
    assert!((&promp.mean - avg).amax() < 1e-12);
    // Each demo's weights reproduce it: the demos are one period of a sine
    // plus a line over the phase, which 20 Gaussian basis functions fit to
    // well under 1% of the extent (~100 units); a wrong basis, phase or
    // weight layout misses by tens of units.
    for (demo, weights) in demos().iter().zip(&promp.demo_weights) {
        let single = lfd_core::promp::ProMp {
            mean: weights.clone(),
            ..promp.clone()
        };
        let phases: Vec<f64> = demo.times().iter().map(|t| t / 2.0).collect();
        let fitted = single.trajectory_at(&phases, Some(2.0)).unwrap().mean;
        let err = lfd_core::metrics::rmse(&fitted, demo).unwrap();
        let extent = demo.bounds().iter().map(|(a, b)| b - a).fold(0.0, f64::max);
        assert!(err < 0.01 * extent, "demo reproduced to {err} of {extent}");
    }
    let t = promp.trajectory(100, None).unwrap();
    assert_eq!(t.mean.len(), 100);
    assert!((t.mean.duration() - 2.0).abs() < 1e-9);
    // The mean trajectory lies between the demos (at t = 0.5 s, y ≈ a ≈ 30).
    let quarter = t.mean.point(25);
    assert!(quarter[1] > 22.0 && quarter[1] < 40.0, "{quarter:?}");
}

#[test]
fn conditioning_passes_through_via_points_and_none_changes_nothing() {
    let promp = ProMpParams::new(20).fit(&demos()).unwrap();
    assert_eq!(promp.condition(&[]).unwrap(), promp);
    let vias = [
        ViaPoint {
            phase: 0.3,
            position: vec![32.0, 35.0],
            velocity: None,
            noise: 1e-4,
        },
        ViaPoint {
            phase: 1.0,
            position: vec![102.0, 4.0],
            velocity: None,
            noise: 1e-4,
        },
    ];
    let conditioned = promp.condition(&vias).unwrap();
    let t = conditioned.trajectory(101, None).unwrap();
    for via in &vias {
        let i = (via.phase * 100.0).round() as usize;
        let p = t.mean.point(i);
        for k in 0..2 {
            assert!(
                (p[k] - via.position[k]).abs() < 0.05,
                "at {}: {p:?} vs {:?}",
                via.phase,
                via.position
            );
        }
        // The tube pinches at the via-point.
        assert!(t.covariances[i * 4] < 1e-3);
    }
    // With a large noise the via-point pulls only a little.
    let loose = promp
        .condition(&[ViaPoint {
            phase: 0.3,
            position: vec![30.0, 60.0],
            velocity: None,
            noise: 1e6,
        }])
        .unwrap();
    let before = promp.trajectory(101, None).unwrap().mean.point(30)[1];
    let after = loose.trajectory(101, None).unwrap().mean.point(30)[1];
    assert!((after - before).abs() < 1.0);
    // A via-point 8 units off the mean, with the noise of the demos' own
    // spread there (σ ≈ 1), moves the mean at its phase by at least half the
    // offset (exact conditioning moves it by σ²_prior / (σ²_prior + σ²) of
    // it, and the prior spread at phase 0.3 is several units).
    let prior = promp.trajectory(101, None).unwrap();
    let at = prior.mean.point(30).to_vec();
    let firm = promp
        .condition(&[ViaPoint {
            phase: 0.3,
            position: vec![at[0], at[1] + 8.0],
            velocity: None,
            noise: 1.0,
        }])
        .unwrap();
    let moved = firm.trajectory(101, None).unwrap().mean.point(30)[1] - at[1];
    assert!((4.0..=8.0).contains(&moved), "moved {moved} of 8");
}

#[test]
fn velocity_via_point() {
    let promp = ProMpParams::new(20).fit(&demos()).unwrap();
    let prior = promp.trajectory(201, None).unwrap();
    let v0 = prior.mean.velocity().unwrap();
    let p0 = prior.mean.point(100).to_vec();
    // Ask for a velocity a little off the mean, within the demos' spread.
    let wanted = [v0[200] + 3.0, v0[201] - 5.0];
    let conditioned = promp
        .condition(&[ViaPoint {
            phase: 0.5,
            position: p0,
            velocity: Some(wanted.to_vec()),
            noise: 1e-6,
        }])
        .unwrap();
    let v = conditioned
        .trajectory(201, None)
        .unwrap()
        .mean
        .velocity()
        .unwrap();
    assert!(
        (v[200] - wanted[0]).abs() < 0.3 && (v[201] - wanted[1]).abs() < 0.3,
        "velocity {:?} vs {wanted:?}",
        &v[200..202]
    );
}

#[test]
fn samples_have_the_weight_covariance() {
    let promp = ProMpParams::new(5).fit(&demos()).unwrap();
    let n = 20000;
    let w = promp.sample_weights(n, 7).unwrap();
    let mean = w.iter().fold(DVector::zeros(10), |a, x| a + x) / n as f64;
    let mut cov = DMatrix::zeros(10, 10);
    for x in &w {
        let d = x - &mean;
        cov += &d * d.transpose();
    }
    cov /= (n - 1) as f64;
    let scale = promp.covariance.amax();
    assert!((&mean - &promp.mean).amax() < 0.05 * scale.sqrt() + 1e-9);
    assert!(
        (&cov - &promp.covariance).amax() < 0.05 * scale,
        "sample covariance off"
    );
    // Trajectory samples: seeded and reproducible, in the requested duration.
    let a = promp.sample(3, 50, Some(4.0), 1).unwrap();
    assert_eq!(a, promp.sample(3, 50, Some(4.0), 1).unwrap());
    assert!((a[0].duration() - 4.0).abs() < 1e-12);
}

#[test]
fn time_scaling_through_the_phase() {
    let promp = ProMpParams::new(20).fit(&demos()).unwrap();
    let a = promp.trajectory(50, Some(1.0)).unwrap();
    let b = promp.trajectory(50, Some(3.0)).unwrap();
    assert_eq!(a.mean.positions(), b.mean.positions());
    assert!((b.mean.duration() - 3.0).abs() < 1e-12);
}

#[test]
fn bad_input_is_a_typed_error() {
    let one = Stroke::new(2, vec![0.0], vec![1.0, 2.0]).unwrap();
    assert!(ProMpParams::new(20).fit(&[one]).is_err());
    assert!(ProMpParams::new(20).fit(&[]).is_err());
    assert!(ProMpParams::new(1).fit(&demos()).is_err());
    let promp = ProMpParams::new(20).fit(&demos()).unwrap();
    for via in [
        ViaPoint {
            phase: 1.5,
            position: vec![0.0, 0.0],
            velocity: None,
            noise: 0.1,
        },
        ViaPoint {
            phase: 0.5,
            position: vec![f64::NAN, 0.0],
            velocity: None,
            noise: 0.1,
        },
        ViaPoint {
            phase: 0.5,
            position: vec![0.0],
            velocity: None,
            noise: 0.1,
        },
        ViaPoint {
            phase: 0.5,
            position: vec![0.0, 0.0],
            velocity: None,
            noise: -1.0,
        },
    ] {
        assert!(promp.condition(&[via]).is_err());
    }
    assert!(promp.trajectory(10, Some(0.0)).is_err());
    // A single demo still gives a (regularised) distribution.
    let single = ProMpParams::new(10).fit(&demos()[..1]).unwrap();
    assert!(single
        .trajectory(20, None)
        .unwrap()
        .covariances
        .iter()
        .all(|v| v.is_finite()));
}
