//! The studio's benchmarks, the same measurement natively (`lfd-studio
//! bench-refit`, `bench-arm`) and in the browser (`lfdBenchRefit`,
//! `lfdBenchArm`), printed as JSON. The timed work is the core's.

use crate::derived::{Derived, ModelNeed, Needs};
use crate::document::Document;
use crate::platform::clock;
use crate::session::Session;

/// Median of `runs` full refits of the session (milliseconds, JSON).
pub fn refit_json(session: &Session, runs: usize) -> String {
    serde_json::to_string(&crate::fit::benchmark_refit(&session.content, runs)).unwrap_or_default()
}

/// IK along the selected model's movement at 1000 points and a whole arm
/// run with ILC (median of `runs`, milliseconds, JSON).
pub fn arm_json(session: &Session, runs: usize) -> String {
    let doc = Document::new(session.content.clone());
    let mut derived = Derived::default();
    derived.update(
        &doc,
        Needs {
            models: ModelNeed::Selected,
            arm: false,
            characters: false,
        },
        false,
    );
    let content = doc.content();
    let movement = derived
        .selected(content)
        .and_then(|f| f.reproduction.as_ref().ok())
        .and_then(|r| r.movement().ok());
    let demos = derived
        .fitter
        .output
        .as_ref()
        .map(|o| o.alignment.aligned.clone())
        .unwrap_or_default();
    let Some(movement) = movement else {
        return serde_json::json!({ "error": "the session has no fitted model" }).to_string();
    };
    match lfd_core::arm::benchmark_writing(
        &movement,
        &demos,
        &content.arm.run_settings(),
        runs,
        &clock,
    ) {
        Ok(bench) => serde_json::to_string(&bench).unwrap_or_default(),
        Err(e) => serde_json::json!({ "error": e.to_string() }).to_string(),
    }
}
