//! The navigation between modes and views: what the user dismissed once
//! ([`Preferences`], kept beside the autosave), each mode's last view, and
//! where the last frame put the switcher and the views strip. The modes
//! themselves are in `crate::modes`.

use serde::{Deserialize, Serialize};

use crate::session::{Mode, View};

/// What the user chose once and the studio remembers across sessions and
/// starts (kept beside the autosave, not in the session file: opening
/// somebody's file does not bring their choices).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Preferences {
    /// The modes whose first-start line was dismissed.
    pub dismissed_intros: std::collections::BTreeSet<Mode>,
}

impl Preferences {
    /// The storage key beside the autosaved session.
    pub const STORAGE_KEY: &'static str = "lfd-studio-preferences";

    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }

    /// Unreadable preferences are the defaults (nothing of the user's work
    /// is in them).
    pub fn from_json(text: &str) -> Self {
        serde_json::from_str(text).unwrap_or_default()
    }
}

/// The navigation's state: the preferences, each mode's last view, and
/// where the last frame put the switcher (for the status and the tests).
#[derive(Clone, Debug, Default)]
pub struct Navigation {
    pub preferences: Preferences,
    /// The view each mode showed last (the switcher returns there).
    pub last_view: std::collections::BTreeMap<Mode, View>,
    /// The switcher's buttons on screen, in [`Mode::ALL`] order.
    pub mode_tabs_at: Vec<[f32; 2]>,
    /// The views strip's tabs on screen, in its order.
    pub view_tabs_at: Vec<(View, [f32; 2])>,
    /// Rows the toolbar and the views strip wrapped into on the last frame,
    /// and whether a widget of either reached past the window's edge.
    pub toolbar_rows: usize,
    pub views_rows: usize,
    pub clipped: bool,
}

impl Navigation {
    /// Whether `mode`'s first-start line is still to be shown.
    pub fn shows_intro(&self, mode: Mode) -> bool {
        !self.preferences.dismissed_intros.contains(&mode)
    }
}

/// How many rows `rects` (widgets laid out left to right, wrapping) take:
/// a widget starting below the previous one's middle starts a row.
pub fn rows_of(rects: &[egui::Rect]) -> usize {
    let mut rows = 0;
    let mut row_bottom = f32::NEG_INFINITY;
    for r in rects {
        if r.min.y >= row_bottom - 0.5 * r.height() {
            rows += 1;
        }
        row_bottom = row_bottom.max(r.max.y);
    }
    rows
}
