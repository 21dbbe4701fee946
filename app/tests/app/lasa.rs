//! `lfd-studio lasa` as a user runs it, on two shapes: it exits 0 and every
//! output parses — the CSV (one row per shape × model × set, every number
//! finite), the JSON (results and the summary), the Markdown tables (with
//! the published SEDS row), and both PNG figures (decoded, of the grid's
//! size); bad arguments are refused with the reason.
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

use std::path::PathBuf;
use std::process::Command;

fn lasa(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_lfd-studio"))
        .arg("lasa")
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn the_benchmark_command_on_two_shapes_writes_outputs_that_parse() {
    let out: PathBuf = std::env::temp_dir().join(format!("lfd-lasa-{}", std::process::id()));
    let run = lasa(&["--shapes", "Angle,CShape", "--out", out.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(stdout.contains("SEDS, published (ds-opt)"), "{stdout}");
    // 2 shapes × 8 default models × 2 sets.
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header.len(), 10);
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 32);
    for row in &rows {
        assert_eq!(row.len(), 10, "{row:?}");
        let ds = ["seds", "clf_dm", "lpv_ds"].contains(&row[1]);
        for (i, cell) in row.iter().enumerate().skip(3) {
            // Velocity terms for the DS, position RMSE for the others.
            let expected_empty = match i {
                3 | 4 => !ds,
                8 => ds,
                _ => false,
            };
            if expected_empty {
                assert!(cell.is_empty(), "{row:?} column {}", header[i]);
            } else {
                let v: f64 = cell.parse().unwrap();
                assert!(v.is_finite() && v >= 0.0, "{row:?}");
            }
        }
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(json["results"].as_array().unwrap().len(), 32);
    assert_eq!(json["summary"].as_array().unwrap().len(), 16);
    assert_eq!(json["published_seds"]["train"][0], 3.58);
    assert!(json["seconds"].as_f64().unwrap() > 0.0);
    let markdown = std::fs::read_to_string(out.join("results.md")).unwrap();
    assert!(markdown.contains("| LPV-DS (P-QLF) | 2 |"), "{markdown}");
    assert!(markdown.contains("## Per shape"));
    assert_eq!(markdown.matches("| SEDS, published (ds-opt) |").count(), 2);
    for figure in ["shapes.png", "streamlines.png"] {
        let image = image::open(out.join(figure)).unwrap();
        // Two cells of 220 px in a row at least 900 px wide, under a 40 px
        // legend.
        assert_eq!((image.width(), image.height()), (900, 260), "{figure}");
    }
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn bad_benchmark_arguments_are_refused_with_the_reason() {
    let run = lasa(&[
        "--models",
        "gmr,nope",
        "--no-figures",
        "--out",
        "/tmp/unused",
    ]);
    assert!(!run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("unknown model \"nope\""), "{stderr}");
    let run = lasa(&["--split", "halves", "--no-figures", "--out", "/tmp/unused"]);
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("unknown split"));
    let run = lasa(&[
        "--shapes",
        "NoSuchShape",
        "--models",
        "gmr",
        "--no-figures",
        "--out",
        std::env::temp_dir().join("lfd-lasa-none").to_str().unwrap(),
    ]);
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("NoSuchShape"));
}
