//! A seeded mutation fuzzer over everything that enters the studio from
//! outside: session JSON (structured mutations of the sample — extreme
//! numbers, wrong types, missing and unknown keys, resized arrays — and raw
//! byte damage), CSV imports, and the whole chain a loaded session drives
//! (fit → every model → every view drawn on a CPU-only egui context → the
//! arm). Each case must: not panic, finish within [`CASE_BUDGET_S`], and —
//! when it loads — save and load back equal, with finite fit outputs.
//! `app/tests/fuzz.rs` runs a bounded pass in CI; the long run is
//! `cargo run --release -p lfd-studio --example fuzz -- CASES [SEED]`.

use rand::{Rng, SeedableRng};
use serde_json::Value;

use crate::session::Session;
use crate::studio::Studio;
use crate::views::VIEWS;

/// A case slower than this is a failure (the bound on user-driven work).
pub const CASE_BUDGET_S: f64 = 1.0;

/// What a run found.
#[derive(Debug, Default)]
pub struct Report {
    pub cases: usize,
    /// Sessions that loaded (the rest were refused with an error).
    pub loaded: usize,
    /// Of those, how many drove the whole chain (fit, models, views, arm).
    pub chained: usize,
    pub csv_imported: usize,
    pub slowest_s: f64,
    /// Every property that failed, with the case's seed.
    pub failures: Vec<String>,
}

const EXTREMES: [f64; 14] = [
    0.0, -1.0, 1.0, 2.0, 1e-9, 1e9, 1e39, -1e39, 1e150, 1e308, -1e308, 9000.0, 4e9, 1.8e19,
];

fn mutate_value(v: &mut Value, rng: &mut impl Rng, depth: usize) {
    match v {
        Value::Object(map) if !map.is_empty() => {
            let keys: Vec<String> = map.keys().cloned().collect();
            let key = &keys[rng.random_range(0..keys.len())];
            match rng.random_range(0..10) {
                0 => {
                    map.remove(key);
                }
                1 => {
                    map.insert(format!("{key}s"), Value::Null);
                }
                _ => {
                    if let Some(child) = map.get_mut(key) {
                        mutate_value(child, rng, depth + 1);
                    }
                }
            }
        }
        Value::Array(items) if !items.is_empty() => match rng.random_range(0..8) {
            0 => items.truncate(rng.random_range(0..items.len())),
            1 => {
                let i = rng.random_range(0..items.len());
                let copy = items[i].clone();
                items.insert(i, copy);
            }
            2 if depth > 0 => *v = Value::Array(Vec::new()),
            _ => {
                let i = rng.random_range(0..items.len());
                mutate_value(&mut items[i], rng, depth + 1);
            }
        },
        Value::Number(_) | Value::Bool(_) | Value::Null | Value::String(_) => {
            *v = match rng.random_range(0..10) {
                0 => Value::String("3".into()),
                1 => Value::Bool(true),
                2 => Value::Null,
                3 => serde_json::json!(u64::MAX),
                4 => serde_json::json!(-3),
                _ => serde_json::json!(EXTREMES[rng.random_range(0..EXTREMES.len())]),
            };
        }
        _ => {}
    }
}

/// A mutated session file from `seed`.
pub fn session_case(base: &Value, seed: u64) -> String {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let mut v = base.clone();
    for _ in 0..rng.random_range(1..4) {
        mutate_value(&mut v, &mut rng, 0);
    }
    let mut text = v.to_string();
    if rng.random_range(0..8) == 0 {
        // Raw damage: a cut or a flipped byte (kept valid UTF-8).
        let mut bytes = text.into_bytes();
        let at = rng.random_range(0..bytes.len().max(1));
        if rng.random_bool(0.5) {
            bytes.truncate(at);
        } else if let Some(b) = bytes.get_mut(at) {
            *b = b"0{}[],\":e-9"[rng.random_range(0..11)];
        }
        text = String::from_utf8_lossy(&bytes).into_owned();
    }
    text
}

/// A mutated CSV of `base` (the sample's demos) from `seed`.
pub fn csv_case(base: &str, seed: u64) -> String {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let mut lines: Vec<String> = base.lines().map(str::to_owned).collect();
    for _ in 0..rng.random_range(1..4) {
        let i = rng.random_range(0..lines.len());
        let mut fields: Vec<String> = lines[i].split(',').map(str::to_owned).collect();
        let f = rng.random_range(0..fields.len());
        fields[f] = match rng.random_range(0..7) {
            0 => "NaN".into(),
            1 => String::new(),
            2 => "1e308".into(),
            3 => "x".into(),
            4 => rng.random_range(0..40_000u32).to_string(),
            5 => "-1".into(),
            _ => "pressure".into(),
        };
        if rng.random_range(0..6) == 0 {
            fields.pop();
        }
        lines[i] = fields.join(",");
    }
    lines.join("\n")
}

/// Runs `cases` cases from `seed`; every `chain_every`-th loaded session
/// drives the whole chain (the arm costs tens of milliseconds).
pub fn run(cases: usize, seed: u64, chain_every: usize) -> Report {
    let base: Value = serde_json::from_str(&Session::sample().to_json()).unwrap_or(Value::Null);
    let csv = Session::sample().content.export_csv().unwrap_or_default();
    let mut report = Report::default();
    for case in 0..cases {
        let case_seed = seed.wrapping_mul(1_000_003).wrapping_add(case as u64);
        let started = crate::platform::clock();
        let chain = report.loaded % chain_every.max(1) == 0;
        let outcome = std::panic::catch_unwind(|| one_case(&base, &csv, case_seed, chain));
        let seconds = crate::platform::clock() - started;
        report.cases += 1;
        report.slowest_s = report.slowest_s.max(seconds);
        match outcome {
            Ok(Ok(result)) => {
                report.loaded += usize::from(result.loaded);
                report.chained += usize::from(result.chained);
                report.csv_imported += usize::from(result.csv_imported);
            }
            Ok(Err(failure)) => report.failures.push(format!("seed {case_seed}: {failure}")),
            Err(_) => report.failures.push(format!("seed {case_seed}: panicked")),
        }
        if seconds > CASE_BUDGET_S {
            report
                .failures
                .push(format!("seed {case_seed}: took {seconds:.2} s"));
        }
    }
    report
}

struct CaseResult {
    loaded: bool,
    chained: bool,
    csv_imported: bool,
}

fn one_case(base: &Value, csv: &str, seed: u64, chain: bool) -> Result<CaseResult, String> {
    let text = session_case(base, seed);
    let mut studio = Studio::new(Session::sample());
    let csv_imported = studio.import_csv_text("fuzz.csv", &csv_case(csv, seed));
    let Ok(session) = Session::from_json(&text) else {
        return Ok(CaseResult {
            loaded: false,
            chained: false,
            csv_imported,
        });
    };
    // Save → load: the same session.
    let again = Session::from_json(&session.to_json())
        .map_err(|e| format!("a loaded session does not load back: {e}"))?;
    if again != session {
        return Err("save → load changed the session".into());
    }
    if !chain {
        return Ok(CaseResult {
            loaded: true,
            chained: false,
            csv_imported,
        });
    }
    // The whole chain: every view drawn (CPU only), the arm run.
    let mut studio = Studio::new(session);
    studio.ui.show_hud = false;
    let ctx = egui::Context::default();
    for view in VIEWS {
        let mut output = ctx.run_ui(egui::RawInput::default(), |ui| {
            studio.view_ui(ui, view.view());
        });
        // No renderer here: the textures (the DTW heatmap) are dropped.
        output.textures_delta.clear();
    }
    if let Some(out) = &studio.derived.fitter.output {
        let finite = out.regression.means.iter().all(|v| v.is_finite())
            && out.gmm.log_likelihood.is_finite();
        if !finite {
            return Err("the fit returned non-finite numbers as Ok".into());
        }
    }
    Ok(CaseResult {
        loaded: true,
        chained: true,
        csv_imported,
    })
}
