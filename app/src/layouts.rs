//! The shipped character layouts (hanzi-writer-data medians, fetched at
//! build time by `assets/layouts/fetch.sh`) and how the UI names a
//! character: below the session (which checks a taught character against
//! them) and the character mode.

use std::sync::OnceLock;

use lfd_core::character::{layouts_from_json, Layout};

use crate::error::AppError;

const LAYOUTS: &str = include_str!("../../assets/layouts/layouts.json");

/// The other characters in the font subset: stroke names, the Chinese
/// command verbs, punctuation (`assets/fonts/ui-characters.txt`).
const UI_CHARACTERS: &str = include_str!("../../assets/fonts/ui-characters.txt");

pub fn layouts() -> &'static [Layout] {
    static LAYOUTS_PARSED: OnceLock<Vec<Layout>> = OnceLock::new();
    LAYOUTS_PARSED.get_or_init(|| layouts_from_json(LAYOUTS).unwrap_or_default())
}

pub fn layout(c: char) -> Option<&'static Layout> {
    let mut buffer = [0u8; 4];
    let key = c.encode_utf8(&mut buffer);
    layouts().iter().find(|l| l.character == *key)
}

/// The shipped characters, for messages.
pub fn shipped() -> String {
    layouts().iter().map(|l| l.character.as_str()).collect()
}

/// A character as the UI can show it: itself when the font has it (every
/// shipped layout does), else its code point — never an empty box.
pub fn label(c: char) -> String {
    if c.is_ascii() || layout(c).is_some() || UI_CHARACTERS.contains(c) {
        c.to_string()
    } else {
        format!("U+{:04X}", c as u32)
    }
}

/// Text as the UI can show it: every character through [`label`].
pub fn printable(text: &str) -> String {
    text.chars()
        .map(|c| {
            if c.is_ascii() || c.is_whitespace() {
                c.to_string()
            } else {
                label(c)
            }
        })
        .collect()
}

/// The error for a character without a shipped layout.
pub fn no_layout(c: char) -> AppError {
    AppError::Format(format!(
        "{} has no layout (the studio ships {})",
        label(c),
        shipped()
    ))
}
