//! The one movement-model interface: every model (GMR, DMP, DMP+GMR, ProMP)
//! imitates the same aligned demos and reproduces through the same calls;
//! GMR through it is exactly the pipeline's regression.
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

use lfd_core::dmp::{Dmp, DmpGmrParams, DmpParams};
use lfd_core::dtw::{DtwParams, Reference};
use lfd_core::gmm::GmmParams;
use lfd_core::metrics::{evaluate, mean_stroke};
use lfd_core::movement::{Imitate, MovementModel, ReproduceConfig, TimeGmrParams};
use lfd_core::pipeline::{refit, PipelineParams};
use lfd_core::promp::{ProMpParams, ViaPoint};
use lfd_core::trajectory::Stroke;
use lfd_core::Error;

/// Five smooth 2-D demos, 150 samples over 1.2 s, differing in amplitude.
fn demos() -> Vec<Stroke> {
    (0..5)
        .map(|k| {
            let n = 150;
            let times: Vec<f64> = (0..n).map(|i| 1.2 * i as f64 / (n - 1) as f64).collect();
            let a = 30.0 + 3.0 * k as f64;
            let pos = times
                .iter()
                .flat_map(|t| {
                    let u = t / 1.2;
                    let s = 10.0 * u.powi(3) - 15.0 * u.powi(4) + 6.0 * u.powi(5);
                    [100.0 * s, a * (std::f64::consts::TAU * s).sin() + 10.0 * s]
                })
                .collect();
            Stroke::new(2, times, pos).unwrap()
        })
        .collect()
}

fn models(demos: &[Stroke]) -> Vec<(&'static str, Box<dyn MovementModel>)> {
    let gmm = GmmParams::new(6).regularization(1e-3);
    vec![
        (
            "GMR",
            Box::new(
                TimeGmrParams { gmm: gmm.clone() }
                    .imitate(demos, 0)
                    .unwrap(),
            ),
        ),
        (
            "DMP",
            Box::new(DmpParams::new(30).imitate(demos, 0).unwrap()),
        ),
        (
            "DMP+GMR",
            Box::new(
                DmpGmrParams {
                    dmp: DmpParams::new(30),
                    gmm,
                }
                .imitate(demos, 0)
                .unwrap(),
            ),
        ),
        (
            "ProMP",
            Box::new(ProMpParams::new(20).imitate(demos, 0).unwrap()),
        ),
    ]
}

#[test]
fn every_model_reproduces_through_the_same_interface() {
    let demos = demos();
    let mean = mean_stroke(&demos).unwrap();
    let extent = 100.0;
    for (name, model) in models(&demos) {
        assert_eq!(model.dim(), 2, "{name}");
        let r = model.reproduce(&ReproduceConfig::new(150)).unwrap();
        assert_eq!(r.movement_samples, 150, "{name}");
        let movement = r.movement().unwrap();
        assert_eq!(movement.len(), 150, "{name}");
        assert!(
            (movement.duration() - 1.2).abs() < 1e-9,
            "{name}: {}",
            movement.duration()
        );
        // The shared metrics work on any of them; each follows the demos'
        // mean (the demos differ by ±6 units around it; the DMP learns demo
        // 0, 6 units from the mean at the peaks).
        let m = evaluate(&movement, &mean, 150).unwrap();
        let bound = if name == "DMP" {
            6.0 + 0.01 * extent
        } else {
            0.02 * extent
        };
        assert!(m.rmse < bound, "{name}: RMSE {}", m.rmse);
        // Models with a distribution report a covariance per sample.
        match name {
            "GMR" | "ProMP" => assert_eq!(r.covariances.as_ref().unwrap().len(), 150 * 4),
            _ => assert!(r.covariances.is_none()),
        }
        // Start and goal only where the model takes them.
        assert_eq!(
            model.start_goal().is_some(),
            name.starts_with("DMP"),
            "{name}"
        );
        // The concrete type is there for views that need it.
        assert_eq!(
            model.as_any().downcast_ref::<Dmp>().is_some(),
            name == "DMP"
        );
        // A twice slower reproduction traces the same path.
        let slow = model
            .reproduce(&ReproduceConfig::new(150).duration_scale(2.0))
            .unwrap()
            .movement()
            .unwrap();
        assert!((slow.duration() - 2.4).abs() < 1e-9);
        let apart = lfd_core::metrics::rmse(&slow, &movement).unwrap();
        assert!(
            apart < 1e-3 * extent,
            "{name}: slower path differs by {apart}"
        );
    }
}

#[test]
fn gmr_through_the_interface_is_the_pipelines_regression() {
    let demos = demos();
    let params = PipelineParams {
        resample: 150,
        dtw: DtwParams::new().band(20),
        reference: Reference::First,
        gmm: GmmParams::new(6).regularization(1e-3),
        regression_points: 150,
    };
    let out = refit(&demos, &params, None, &|| 0.0).unwrap();
    let reference = &out.alignment.aligned[out.alignment.reference];
    let gmr = lfd_core::movement::TimeGmr::new(
        out.gmm.model.clone(),
        reference.start_time(),
        reference.end_time(),
    )
    .unwrap();
    let r = gmr.reproduce(&ReproduceConfig::new(150)).unwrap();
    assert_eq!(r.trajectory.positions(), out.regression.means.as_slice());
    assert_eq!(r.covariances.unwrap(), out.regression.covariances);
}

#[test]
fn configurations_reach_the_models_that_take_them() {
    let demos = demos();
    let all = models(&demos);
    // A new goal: the DMPs end there (3τ by default), GMR and ProMP ignore it.
    let goal = vec![80.0, 40.0];
    for (name, model) in &all {
        let r = model
            .reproduce(&ReproduceConfig::new(100).start_goal(None, Some(goal.clone())))
            .unwrap();
        let end = r.trajectory.point(r.trajectory.len() - 1);
        let miss = ((end[0] - goal[0]).powi(2) + (end[1] - goal[1]).powi(2)).sqrt();
        if name.starts_with("DMP") {
            assert!(miss < 0.1, "{name} ends {miss} from the goal");
            assert_eq!(
                r.trajectory.len(),
                3 * 99 + 1,
                "{name}: three τ at 100 per τ"
            );
        } else {
            assert!(miss > 10.0, "{name} has no goal to go to");
        }
    }
    // Via-points and samples: the ProMP passes through, draws its samples.
    // At phase 0.25 the demos' y spreads over their amplitudes (30…42): a
    // point 3 above the mean there is within reach.
    let promp = &all[3].1;
    let prior = promp.reproduce(&ReproduceConfig::new(101)).unwrap();
    let at = prior.trajectory.point(25).to_vec();
    let via = ViaPoint {
        phase: 0.25,
        position: vec![at[0], at[1] + 3.0],
        velocity: None,
        noise: 1e-4,
    };
    let r = promp
        .reproduce(
            &ReproduceConfig::new(101)
                .via_points(vec![via])
                .random_samples(4, 7),
        )
        .unwrap();
    let p = r.trajectory.point(25);
    assert!(
        (p[0] - at[0]).abs() < 0.05 && (p[1] - at[1] - 3.0).abs() < 0.05,
        "{p:?} vs {at:?}"
    );
    assert_eq!(r.random.len(), 4);
    // Configurations no model can use are typed errors.
    for bad in [
        ReproduceConfig::new(1),
        ReproduceConfig::new(100).duration_scale(0.0),
        ReproduceConfig::new(100).duration_scale(f64::NAN),
        ReproduceConfig::new(100).horizon(0.5),
    ] {
        for (name, model) in &all {
            assert!(
                matches!(model.reproduce(&bad), Err(Error::InvalidParameter { .. })),
                "{name}: {bad:?}"
            );
        }
    }
}

/// Each model says which configuration fields it reads
/// (`reproduce_fields`): changing a field it reads changes its
/// reproduction, changing one it ignores leaves it bit for bit the same.
#[test]
fn each_model_reads_exactly_the_fields_it_says() {
    use lfd_core::ds::LpvDsParams;
    use lfd_core::keyframes::KeyframeParams;
    use lfd_core::movement::ReproduceFields;
    let demos = demos();
    let mut all = models(&demos);
    all.push((
        "keyframes",
        Box::new(KeyframeParams::default().imitate(&demos, 0).unwrap()),
    ));
    // The demos all end at (100, 10): one attractor.
    all.push((
        "LPV-DS",
        Box::new(LpvDsParams::new(3).imitate(&demos, 0).unwrap()),
    ));
    let base = ReproduceConfig::new(60);
    let via = ViaPoint {
        phase: 0.5,
        position: vec![50.0, 13.0],
        velocity: None,
        noise: 1e-3,
    };
    type Changed = (&'static str, fn(&ReproduceFields) -> bool, ReproduceConfig);
    let changes: Vec<Changed> = vec![
        (
            "duration_scale",
            |f| f.duration_scale,
            base.clone().duration_scale(1.5),
        ),
        (
            "start_goal",
            |f| f.start_goal,
            base.clone()
                .start_goal(Some(vec![5.0, -5.0]), Some(vec![90.0, 30.0])),
        ),
        ("horizon", |f| f.horizon, base.clone().horizon(5.0)),
        (
            "via_points",
            |f| f.via_points,
            base.clone().via_points(vec![via]),
        ),
        (
            "random_samples",
            |f| f.random_samples,
            base.clone().random_samples(3, 11),
        ),
    ];
    for (name, model) in &all {
        let fields = model.reproduce_fields();
        let plain = model.reproduce(&base).unwrap();
        for (field, reads, config) in &changes {
            let changed = model.reproduce(config).unwrap();
            let same = changed.trajectory == plain.trajectory && changed.random == plain.random;
            assert_eq!(
                !same,
                reads(&fields),
                "{name}: `{field}` {} the reproduction but the model says it {}",
                if same { "leaves" } else { "changes" },
                if reads(&fields) {
                    "reads it"
                } else {
                    "ignores it"
                }
            );
        }
    }
}
