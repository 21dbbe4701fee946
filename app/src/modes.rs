//! The studio's modes, in one registry ([`MODES`]): the mode switcher, the
//! views strip beneath it, the first-start lines and the fuzzer iterate it.
//! A mode is a group of views over one part of the document (the demos and
//! their models, the taught character, the dynamical system, the policies'
//! road and pairs, the arm); every view belongs to exactly one mode.
//!
//! Adding a mode: a variant of [`Mode`] and one line in [`MODES`] (its
//! views, its first-start line).

use serde::{Deserialize, Serialize};

use crate::session::View;

/// One of the studio's modes (saved by its lowercase name in the
/// preferences).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Demos of one motion and the movement models learned from them.
    Trajectories,
    /// A taught character's strokes, recombined into others.
    Characters,
    /// Stable dynamical systems learned from the demos.
    Ds,
    /// Policies: cloning, distribution shift, DAgger, CBA.
    Policies,
    /// The simulated arm writing the selected model.
    Arm,
}

/// What the UI knows of a mode.
pub struct ModeEntry {
    pub mode: Mode,
    /// The switcher's label.
    pub label: &'static str,
    /// Its views, in the order of the views strip (the first is where the
    /// switcher goes on a first visit).
    pub views: &'static [View],
    /// The first-start line: what the mode is for and what to try.
    pub intro: &'static str,
    /// The side panel's shared sections it shows (its view's own section
    /// is always there).
    pub sections: Sections,
    /// The session file's keys that hold its content (the fuzzer mutates
    /// there; the trajectories' demos and fit are everyone's input).
    pub content: &'static [&'static str],
}

/// The side panel's sections that are not a view's own.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sections {
    /// The pipeline's parameters (DTW, GMM).
    pub fit: bool,
    /// The movement model selector and its settings.
    pub model: bool,
    /// The canvas layers and the drawing mode.
    pub layers: bool,
    /// The demos, each deletable.
    pub demos: bool,
    /// Stepping through EM.
    pub em: bool,
}

impl Sections {
    const ALL: Self = Self {
        fit: true,
        model: true,
        layers: true,
        demos: true,
        em: true,
    };
    const NONE: Self = Self {
        fit: false,
        model: false,
        layers: false,
        demos: false,
        em: false,
    };
}

/// Every mode, in the order of the switcher.
pub static MODES: [ModeEntry; 5] = [
    ModeEntry {
        mode: Mode::Trajectories,
        label: "Trajectories",
        views: &[
            View::Demos,
            View::Gmm,
            View::Gmr,
            View::Dtw,
            View::Time,
            View::Model,
            View::Dmp,
            View::Keyframes,
            View::Compare,
            View::Representations,
        ],
        intro: "Draw one motion a few times: the demos are aligned (DTW), a GMM is fitted and \
                reproduced (GMR); keys 1–6 pick a model (DMP, ProMP, keyframes…).",
        sections: Sections::ALL,
        content: &["demos", "params", "models"],
    },
    ModeEntry {
        mode: Mode::Characters,
        label: "Characters",
        views: &[View::Characters],
        intro: "Teach a character's strokes (type `teach 木`, draw it a few times, `stop`), \
                then `write 不 本`: new characters from the learned strokes.",
        sections: Sections {
            demos: true,
            ..Sections::NONE
        },
        content: &["characters", "demos"],
    },
    ModeEntry {
        mode: Mode::Ds,
        label: "Stable DS",
        views: &[View::Ds],
        intro: "A dynamical system learned from the demos, stable at their end: click to roll \
                out from anywhere, drag the moving point to push it, drag the attractor.",
        sections: Sections {
            demos: true,
            ..Sections::NONE
        },
        content: &["models", "view"],
    },
    ModeEntry {
        mode: Mode::Policies,
        label: "Policies",
        views: &[View::Policies],
        intro: "Drive a lap (or let the expert), clone it and watch the learner drift off the \
                road, then teach it back with DAgger or CBA — you are the teacher.",
        sections: Sections::NONE,
        content: &["policies", "policy"],
    },
    ModeEntry {
        mode: Mode::Arm,
        label: "Arm",
        views: &[View::Arm, View::Joints],
        intro: "A simulated 7-joint Baxter arm writes the selected model: Space plays, drag \
                to orbit, the side panel runs iterative learning control.",
        sections: Sections {
            model: true,
            ..Sections::NONE
        },
        content: &["arm", "view"],
    },
];

impl Mode {
    /// Every mode, in the order of the switcher.
    pub const ALL: [Mode; 5] = [
        Mode::Trajectories,
        Mode::Characters,
        Mode::Ds,
        Mode::Policies,
        Mode::Arm,
    ];

    /// The mode `view` belongs to.
    pub fn of(view: View) -> Self {
        MODES
            .iter()
            .find(|m| m.views.contains(&view))
            .map_or(Mode::Trajectories, |m| m.mode)
    }

    /// Its registry entry.
    pub fn entry(self) -> &'static ModeEntry {
        MODES.iter().find(|m| m.mode == self).unwrap_or(&MODES[0])
    }

    /// The saved (lowercase) name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Trajectories => "trajectories",
            Self::Characters => "characters",
            Self::Ds => "ds",
            Self::Policies => "policies",
            Self::Arm => "arm",
        }
    }

    /// Its place in [`Mode::ALL`].
    pub fn index(self) -> usize {
        Self::ALL.iter().position(|m| *m == self).unwrap_or(0)
    }
}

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
    /// The first-start line to show for `mode`, unless dismissed.
    pub fn intro(&self, mode: Mode) -> Option<&'static str> {
        (!self.preferences.dismissed_intros.contains(&mode)).then(|| mode.entry().intro)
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
