//! Writes `core/tests/fixtures/lasa_gmm_reference.json`: for every LASA
//! shape, scikit-learn's mean log-likelihood (from `sklearn_lasa_ll.json`,
//! made by `core/scripts/make_fixtures.py`) beside ours, with the same data
//! preparation (every 10th sample, rows (t, x, y), K = 6, tol 1e-3, reg
//! 1e-6, seed 0). `core/tests/core/lasa.rs` holds every shape to its recorded
//! value, so a regression on any one shape fails.
//!
//! ```sh
//! cargo run --release -p lfd-core --example lasa_reference
//! ```
#![allow(clippy::unwrap_used, clippy::print_stdout)]

use lfd_core::gmm::GmmParams;
use lfd_core::lasa::{default_dir, load_shape, SHAPE_NAMES};

fn main() {
    let here = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
    let sklearn: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(here.join("sklearn_lasa_ll.json")).unwrap())
            .unwrap();
    let dir = default_dir();
    let mut shapes = serde_json::Map::new();
    for name in SHAPE_NAMES {
        let rows = lfd_core::lasa::subsampled_rows(&load_shape(&dir, name).unwrap(), 10).unwrap();
        let fit = GmmParams::new(6).fit_rows(&rows).unwrap();
        let theirs = sklearn["shapes"][name]["mean_log_likelihood"]
            .as_f64()
            .unwrap();
        println!(
            "{name:>20}: ours {:.5} ({} it), scikit-learn {theirs:.5}",
            fit.log_likelihood, fit.iterations
        );
        shapes.insert(
            name.to_string(),
            serde_json::json!({
                "ours": fit.log_likelihood,
                "ours_iterations": fit.iterations,
                "sklearn": theirs,
            }),
        );
    }
    let out = serde_json::json!({
        "about": "mean log-likelihood per sample, K = 6, every 10th LASA sample; written by core/examples/lasa_reference.rs",
        "sklearn_source": sklearn["source"],
        "shapes": shapes,
    });
    let path = here.join("lasa_gmm_reference.json");
    std::fs::write(&path, serde_json::to_string_pretty(&out).unwrap() + "\n").unwrap();
    println!("wrote {}", path.display());
}
