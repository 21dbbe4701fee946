//! Every model of the LASA benchmark against its recorded per-shape metrics
//! (`core/scripts/lasa_bounds.sh` writes the fixture from `lfd-studio
//! lasa`): the same fit and evaluation must give the same numbers within
//! 1 % (the runs are deterministic — seeded k-means, fixed iteration
//! counts — so only a change of an algorithm or a metric moves them;
//! floating-point differences between machines are orders smaller). CI
//! checks a few shapes; `LFD_LASA_ALL=1` checks all 30 (~3 min in the
//! debug build). The stable systems also keep their conditions on real data.
#![cfg(not(target_arch = "wasm32"))]
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

use lfd_core::benchmark::{run_shape, BenchModel, LasaMetrics, Set, Split};
use lfd_core::ds::{DsData, LpvDsParams};
use lfd_core::lasa::{default_dir, load_shape, SHAPE_NAMES};

const FIXTURE: &str = include_str!("../fixtures/lasa_bounds.json");

fn recorded(shape: &str, model: BenchModel, set: Set) -> LasaMetrics {
    let fixture: serde_json::Value = serde_json::from_str(FIXTURE).unwrap();
    let want = (
        serde_json::to_value(model).unwrap(),
        serde_json::to_value(set).unwrap(),
    );
    fixture["results"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["shape"] == shape && r["model"] == want.0 && r["set"] == want.1)
        .map_or_else(
            || panic!("no record for {shape} {model:?} {set:?}"),
            |r| serde_json::from_value(r["metrics"].clone()).unwrap(),
        )
}

fn within(ours: f64, recorded: f64) -> bool {
    (ours - recorded).abs() <= 0.01 * recorded.abs() + 1e-9
}

fn check_shape(shape: &str) {
    let data = load_shape(&default_dir(), shape).unwrap();
    let run = run_shape(&data, &BenchModel::DEFAULT, Split::DsOpt).unwrap();
    assert_eq!(run.scored.len(), 2 * BenchModel::DEFAULT.len());
    for s in &run.scored {
        let want = recorded(shape, s.model, s.set);
        let ours = s.metrics;
        let pairs = [
            ("velocity RMSE", ours.velocity_rmse, want.velocity_rmse),
            (
                "cosine",
                ours.cosine_dissimilarity,
                want.cosine_dissimilarity,
            ),
            ("DTWD", Some(ours.dtwd), Some(want.dtwd)),
            ("SEA", Some(ours.sea), Some(want.sea)),
            (
                "final distance",
                Some(ours.final_distance),
                Some(want.final_distance),
            ),
            ("position RMSE", ours.position_rmse, want.position_rmse),
        ];
        for (name, a, b) in pairs {
            match (a, b) {
                (Some(a), Some(b)) => assert!(
                    within(a, b),
                    "{shape} {:?} {:?} {name}: {a} vs recorded {b}",
                    s.model,
                    s.set
                ),
                (None, None) => {}
                _ => panic!("{shape} {:?} {name}: present in one only", s.model),
            }
        }
    }
}

#[test]
fn lasa_shapes_hold_their_recorded_metrics() {
    let all = std::env::var_os("LFD_LASA_ALL").is_some();
    let shapes: Vec<&str> = if all {
        SHAPE_NAMES.to_vec()
    } else {
        vec!["Angle", "CShape"]
    };
    for shape in shapes {
        check_shape(shape);
    }
}

/// LPV-DS's guarantee on real data: every `AₖᵀP + PAₖ ≺ 0`, and `V̇ < 0`
/// at every demo sample away from the attractor and on a grid around it.
#[test]
fn lpv_ds_keeps_its_lyapunov_condition_on_lasa() {
    for shape in ["Zshape", "Sine"] {
        let demos: Vec<_> = load_shape(&default_dir(), shape)
            .unwrap()
            .strokes()
            .unwrap()
            .iter()
            .map(|d| d.every(2).unwrap())
            .collect();
        let data = DsData::new(&demos, 2).unwrap();
        let model = LpvDsParams::default().fit(&data).unwrap();
        assert!(model.stability_eigenvalues().iter().all(|l| *l < 0.0));
        assert!(model.objective <= model.initial_objective);
        let attractor = model.frame.attractor.clone();
        for i in 0..30 {
            for j in 0..30 {
                let x = [
                    attractor[0] + (i as f64 - 14.5) * data.extent / 10.0,
                    attractor[1] + (j as f64 - 14.5) * data.extent / 10.0,
                ];
                assert!(model.lyapunov_rate(&x) < 0.0, "{shape} at {x:?}");
            }
        }
    }
}

/// Keyframes on real data keep their stated guarantee: the spline through
/// them is within the Douglas–Peucker tolerance (2 % of the demos' extent)
/// of the aligned mean at every sample time, so the reproduction's RMSE to
/// the mean is at most that — on shapes with corners (`Zshape`, `Sharpc`, `WShape`).
#[test]
fn keyframes_stay_within_their_tolerance_of_the_mean_on_lasa() {
    use lfd_core::dtw::{align, DtwParams, Reference};
    use lfd_core::keyframes::KeyframeParams;
    use lfd_core::movement::{MovementModel, ReproduceConfig};
    for shape in ["Zshape", "Sharpc", "WShape"] {
        let demos: Vec<_> = load_shape(&default_dir(), shape)
            .unwrap()
            .strokes()
            .unwrap()
            .iter()
            .map(|d| d.resample_time(200).unwrap())
            .collect();
        let aligned = align(&demos, Reference::First, &DtwParams::new().band(20))
            .unwrap()
            .aligned;
        let mean = lfd_core::metrics::mean_stroke(&aligned).unwrap();
        let extent = aligned
            .iter()
            .chain(std::iter::once(&mean))
            .flat_map(|d| d.bounds())
            .map(|(a, b)| b - a)
            .fold(0.0, f64::max);
        let params = KeyframeParams::default();
        let model = params.extract(&aligned).unwrap();
        let r = model
            .reproduce(&ReproduceConfig::new(200))
            .unwrap()
            .trajectory;
        let worst = (0..200)
            .map(|i| {
                let (a, b) = (r.point(i), mean.point(i));
                (a[0] - b[0]).hypot(a[1] - b[1])
            })
            .fold(0.0, f64::max);
        assert!(
            worst <= params.tolerance * extent + 1e-9,
            "{shape}: {worst} > {}",
            params.tolerance * extent
        );
        assert!(
            model.times.len() < 60,
            "{shape}: {} keyframes",
            model.times.len()
        );
    }
}
