//! The stable dynamical systems on the LASA handwriting set: SEDS (both
//! objectives) and CLF-DM on every shape, with the LASA literature's
//! metrics (`lfd_core::metrics::evaluate_ds`), beside the published SEDS
//! numbers (ds-opt's evaluation over the 26 single-pattern shapes).
//!
//! `cargo run --release -p lfd-core --example lasa_ds -- [--split all|train-test] [--shapes A,B,…] [--json]`
//! (LASA fetched by `core/scripts/fetch-lasa.sh`, as the tests do).

use std::time::Instant;

use lfd_core::ds::{ClfDmParams, DsData, SedsObjective, SedsParams};
use lfd_core::lasa::{default_dir, load_shape, SHAPE_NAMES};
use lfd_core::metrics::{evaluate_ds, DsMetrics};
use lfd_core::trajectory::Stroke;

/// ds-opt (Figueroa & Billard 2018, Table 2) report for SEDS on the 26
/// single-pattern LASA shapes: velocity RMSE, cosine dissimilarity, DTWD on
/// the training demos, then on held-out demos.
const PUBLISHED_SEDS_TRAIN: [f64; 3] = [3.58, 0.066, 2782.0];
const PUBLISHED_SEDS_TEST: [f64; 3] = [6.34, 0.099, 3954.0];

/// LASA demos are 1000 samples: every 20th is what the models see.
const SUBSAMPLE: usize = 20;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let split = value("--split").unwrap_or_else(|| "all".into());
    let shapes: Vec<String> = match value("--shapes") {
        Some(list) => list.split(',').map(str::to_owned).collect(),
        None => SHAPE_NAMES.iter().map(|s| (*s).to_owned()).collect(),
    };
    let json = args.iter().any(|a| a == "--json");
    let dir = default_dir();
    let started = Instant::now();
    let models = ["seds_likelihood", "seds_mse", "clf_dm"];
    let mut rows: Vec<(String, &str, DsMetrics, f64)> = Vec::new();
    // Two shapes at a time: this machine has two cores.
    let results = std::sync::Mutex::new(&mut rows);
    let next = std::sync::atomic::AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for _ in 0..2 {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                let Some(name) = shapes.get(i) else { break };
                match run_shape(&dir, name, &split, &models) {
                    Ok(found) => {
                        if let Ok(mut r) = results.lock() {
                            r.extend(
                                found
                                    .into_iter()
                                    .map(|(m, x, s)| (name.to_string(), m, x, s)),
                            );
                        }
                    }
                    Err(e) => eprintln!("{name}: {e}"),
                }
            });
        }
    });
    rows.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.cmp(b.1)));
    if json {
        for (shape, model, m, seconds) in &rows {
            println!(
                "{}",
                serde_json::json!({"shape": shape, "model": model, "metrics": m, "fit_s": seconds})
            );
        }
    } else {
        println!(
            "shape            model             vRMSE   cos     DTWD      SEA       final   fit s"
        );
        for (shape, model, m, seconds) in &rows {
            println!(
                "{shape:<16} {model:<16} {:7.2} {:6.3} {:9.1} {:9.1} {:7.3} {seconds:6.2}",
                m.velocity_rmse, m.cosine_dissimilarity, m.dtwd, m.sea, m.final_distance
            );
        }
    }
    let single = |s: &str| !s.starts_with("Multi_Models");
    println!();
    println!(
        "mean ± sd over the {} single-pattern shapes ({} split):",
        rows.iter()
            .filter(|r| single(&r.0))
            .map(|r| &r.0)
            .collect::<std::collections::BTreeSet<_>>()
            .len(),
        split
    );
    for model in models {
        let pick = |f: fn(&DsMetrics) -> f64| -> (f64, f64) {
            let v: Vec<f64> = rows
                .iter()
                .filter(|r| r.1 == model && single(&r.0))
                .map(|r| f(&r.2))
                .collect();
            let n = v.len().max(1) as f64;
            let mean = v.iter().sum::<f64>() / n;
            let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
            (mean, sd)
        };
        let (v, vs) = pick(|m| m.velocity_rmse);
        let (c, cs) = pick(|m| m.cosine_dissimilarity);
        let (d, ds) = pick(|m| m.dtwd);
        println!(
            "  {model:<16} vRMSE {v:.2} ± {vs:.2}   cos {c:.3} ± {cs:.3}   DTWD {d:.0} ± {ds:.0}"
        );
    }
    let published = if split == "all" {
        PUBLISHED_SEDS_TRAIN
    } else {
        PUBLISHED_SEDS_TEST
    };
    println!(
        "  published SEDS   vRMSE {:.2}          cos {:.3}           DTWD {:.0}   (ds-opt, {} demos)",
        published[0],
        published[1],
        published[2],
        if split == "all" { "training" } else { "held-out" }
    );
    println!("whole run: {:.1} s", started.elapsed().as_secs_f64());
    Ok(())
}

fn run_shape(
    dir: &std::path::Path,
    name: &str,
    split: &str,
    models: &[&'static str],
) -> Result<Vec<(&'static str, DsMetrics, f64)>, lfd_core::Error> {
    let demos = load_shape(dir, name)?.strokes()?;
    let (train, test): (Vec<Stroke>, Vec<Stroke>) = match split {
        // Fit on demos 1, 3, 5, 7; score on 2, 4, 6.
        "train-test" => {
            let (a, b): (Vec<_>, Vec<_>) =
                demos.into_iter().enumerate().partition(|(i, _)| i % 2 == 0);
            (
                a.into_iter().map(|x| x.1).collect(),
                b.into_iter().map(|x| x.1).collect(),
            )
        }
        _ => (demos.clone(), demos),
    };
    let data = DsData::new(&train, SUBSAMPLE)?;
    let mut out = Vec::new();
    for &model in models {
        let t0 = Instant::now();
        let metrics = match model {
            "seds_likelihood" => evaluate_ds(&SedsParams::new(6).fit(&data)?.model, &test)?,
            "seds_mse" => evaluate_ds(
                &SedsParams::new(6)
                    .objective(SedsObjective::Mse)
                    .fit(&data)?
                    .model,
                &test,
            )?,
            _ => evaluate_ds(&ClfDmParams::new(6).fit(&data)?, &test)?,
        };
        out.push((model, metrics, t0.elapsed().as_secs_f64()));
    }
    Ok(out)
}
