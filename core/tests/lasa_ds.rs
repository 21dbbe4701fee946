//! The stable DS on two LASA shapes against their recorded metrics
//! (`core/scripts/lasa_ds_fixture.sh` writes the fixture from the
//! `lasa_ds` example): the same fit and evaluation must give the same
//! numbers (to 1 %: a change of an algorithm shows, rounding does not), and
//! every SEDS matrix keeps its stability condition on real data.
#![cfg(not(target_arch = "wasm32"))]
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

use lfd_core::ds::{ClfDmParams, DsData, SedsObjective, SedsParams};
use lfd_core::lasa::{default_dir, load_shape};
use lfd_core::metrics::{evaluate_ds, DsMetrics};

fn recorded(shape: &str, model: &str) -> DsMetrics {
    include_str!("fixtures/lasa_ds_metrics.json")
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .find(|v| v["shape"] == shape && v["model"] == model)
        .map_or_else(
            || panic!("no record for {shape} {model}"),
            |v| serde_json::from_value(v["metrics"].clone()).unwrap(),
        )
}

fn close(ours: f64, recorded: f64) -> bool {
    (ours - recorded).abs() <= 0.01 * recorded.abs() + 1e-9
}

#[test]
fn two_lasa_shapes_reproduce_their_recorded_metrics() {
    for shape in ["Angle", "CShape"] {
        let demos = load_shape(&default_dir(), shape)
            .unwrap()
            .strokes()
            .unwrap();
        // As the example: every 20th sample, K = 6.
        let data = DsData::new(&demos, 20).unwrap();
        let seds_l = SedsParams::new(6).fit(&data).unwrap().model;
        let seds_m = SedsParams::new(6)
            .objective(SedsObjective::Mse)
            .fit(&data)
            .unwrap()
            .model;
        for e in seds_l
            .stability_eigenvalues()
            .into_iter()
            .chain(seds_m.stability_eigenvalues())
        {
            assert!(e < 0.0, "{shape}: {e}");
        }
        let clf = ClfDmParams::new(6).fit(&data).unwrap();
        for (model, ours) in [
            ("seds_likelihood", evaluate_ds(&seds_l, &demos).unwrap()),
            ("seds_mse", evaluate_ds(&seds_m, &demos).unwrap()),
            ("clf_dm", evaluate_ds(&clf, &demos).unwrap()),
        ] {
            let want = recorded(shape, model);
            for (name, a, b) in [
                ("velocity RMSE", ours.velocity_rmse, want.velocity_rmse),
                (
                    "cosine",
                    ours.cosine_dissimilarity,
                    want.cosine_dissimilarity,
                ),
                ("DTWD", ours.dtwd, want.dtwd),
                ("SEA", ours.sea, want.sea),
                ("final distance", ours.final_distance, want.final_distance),
            ] {
                assert!(close(a, b), "{shape} {model} {name}: {a} vs recorded {b}");
            }
        }
    }
}
