//! The characters mode's part of the status: the library, what was
//! written, what was recognised.

use serde::Serialize;

use crate::state::Studio;

/// The character mode: the library, what was written, what was recognised.
#[derive(Clone, Debug, Default, Serialize)]
pub struct CharacterStatus {
    pub taught: String,
    pub library: Vec<String>,
    pub library_error: Option<String>,
    /// Demos left out of the library (1-based) and why.
    pub left_out: Vec<(usize, String)>,
    pub learn_ms: f64,
    pub written: Vec<WrittenStatus>,
    /// Ranked candidates of the last `recognise`.
    pub recognised: Vec<(String, f64)>,
    /// The library is being learned in the background (what is shown is
    /// the last one), and the commands waiting for it.
    pub learning: bool,
    pub waiting: usize,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct WrittenStatus {
    pub character: String,
    pub strokes: Vec<String>,
    /// Each composed stroke's mean DTW distance to its layout (box units).
    pub layout_distances: Vec<f64>,
    /// Layout strokes nothing in the library matches (1-based).
    pub missing: Vec<usize>,
    pub error: Option<String>,
}

pub fn status(studio: &Studio) -> Option<CharacterStatus> {
    let learning = studio.derived.library_learning().is_some();
    let waiting = super::state(studio).map_or(0, |s| s.waiting.len());
    let Some(work) = studio.derived.characters() else {
        // The first library still being learned: only that.
        return learning.then(|| CharacterStatus {
            learning,
            waiting,
            ..CharacterStatus::default()
        });
    };
    let content = studio.doc.content();
    let (taught, library, library_error) = match &work.library {
        Ok(l) => (
            l.taught.clone(),
            l.primitives.iter().map(|p| p.name.clone()).collect(),
            None,
        ),
        Err(e) => (String::new(), Vec::new(), Some(e.to_string())),
    };
    let left_out = work
        .library
        .as_ref()
        .map(|l| {
            l.left_out
                .iter()
                .map(|o| (o.demo + 1, o.reason.clone()))
                .collect()
        })
        .unwrap_or_default();
    let written = content
        .characters
        .written
        .iter()
        .zip(&work.compositions)
        .map(|(c, comp)| match comp {
            Ok(comp) => WrittenStatus {
                character: c.to_string(),
                strokes: comp.strokes.iter().map(|s| s.primitive.clone()).collect(),
                layout_distances: comp.strokes.iter().map(|s| s.layout_distance).collect(),
                missing: comp.missing.iter().map(|m| m.layout_stroke + 1).collect(),
                error: None,
            },
            Err(e) => WrittenStatus {
                character: c.to_string(),
                error: Some(e.to_string()),
                ..WrittenStatus::default()
            },
        })
        .collect();
    Some(CharacterStatus {
        taught,
        library,
        library_error,
        left_out,
        learn_ms: work.seconds * 1e3,
        written,
        recognised: super::state(studio)
            .and_then(|s| s.recognition.as_ref())
            .map(|r| {
                r.characters
                    .iter()
                    .map(|c| (c.character.clone(), c.distance))
                    .collect()
            })
            .unwrap_or_default(),
        learning,
        waiting,
    })
}
