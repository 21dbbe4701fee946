//! The LASA loader and EM against scikit-learn on every LASA shape (native:
//! the data live in files fetched by core/scripts/fetch-lasa.sh).
#![cfg(not(target_arch = "wasm32"))]
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

use lfd_core::gmm::GmmParams;
use lfd_core::lasa::{default_dir, load_shape, parse_shape, SHAPE_NAMES};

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
/// each demo, rows (t, x, y), K = 6, tol 1e-3, reg 1e-6.
#[test]
fn em_matches_scikit_learn_on_lasa() {
    let fixtures: serde_json::Value =
        serde_json::from_str(include_str!("fixtures/sklearn_lasa_ll.json")).unwrap();
    let dir = default_dir();
    let mut within = 0;
    let mut report = Vec::new();
    for name in SHAPE_NAMES {
        let shape = load_shape(&dir, name).unwrap();
        let mut rows = Vec::new();
        for d in &shape.demos {
            for i in (0..d.times.len()).step_by(10) {
                rows.extend([d.times[i], d.positions[2 * i], d.positions[2 * i + 1]]);
            }
        }
        let fit = GmmParams::new(6).fit(&rows, 3).unwrap();
        let theirs = fixtures["shapes"][name]["mean_log_likelihood"]
            .as_f64()
            .unwrap();
        let ok = fit.log_likelihood >= theirs - 0.01 * theirs.abs();
        within += usize::from(ok);
        report.push(format!(
            "{name}: ours {:.4} sklearn {theirs:.4} {}",
            fit.log_likelihood,
            if ok { "ok" } else { "BELOW" }
        ));
    }
    println!(
        "{}\n{within}/30 shapes within 1% of scikit-learn or better",
        report.join("\n")
    );
    assert!(
        within >= 25,
        "only {within}/30 shapes within 1%:\n{}",
        report.join("\n")
    );
}
