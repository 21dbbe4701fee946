//! The studio's modes, one folder each, in one registry ([`MODES`]): the
//! mode switcher, the views strip beneath it, the first-start lines, the
//! keys and the fuzzer iterate it. A mode holds its views (each with its own
//! state), answers its commands and has its section of the session's
//! content (checked beside its settings type) and its part of the status.
//!
//! Adding a mode: a [`Mode`] variant (and its views' `View` variants and
//! its `Content` section, in `session`), a folder here implementing
//! [`StudioMode`], one line in [`MODES`] (and its `mod` line), its status
//! part in `status`.

/// The `Any` half of [`StudioMode`], the same in every mode.
macro_rules! mode_as_any {
    () => {
        fn as_any(&self) -> &dyn std::any::Any {
            self
        }
        fn as_any_mut(&mut self) -> &mut dyn std::any::Any {
            self
        }
    };
}

/// A one-view mode's `StudioMode` methods: its `ENTRY` and its one view,
/// held in `self.$view`.
macro_rules! one_view_mode {
    ($view:ident) => {
        fn entry(&self) -> &'static $crate::modes::ModeEntry {
            &ENTRY
        }

        fn views(&self) -> Vec<&dyn $crate::views::ViewPanel> {
            vec![&self.$view]
        }

        fn view_mut(
            &mut self,
            view: $crate::session::View,
        ) -> Option<&mut dyn $crate::views::ViewPanel> {
            $crate::modes::one_view(&mut self.$view, view)
        }

        mode_as_any!();
    };
}

pub mod arm;
pub mod characters;
pub mod ds;
pub mod policies;
pub mod trajectories;

pub use crate::session::Mode;
use crate::session::{Session, View};
use crate::state::mode::ViewPanel;
pub use crate::state::mode::{ModeEntry, ModeSet, Sections, StudioMode};
use crate::state::Studio;

/// A fresh `T` (each view's state at its start), as the registry makes it.
fn boxed<T: StudioMode + Default>() -> Box<dyn StudioMode> {
    Box::<T>::default()
}

/// A mode in the registry: what the UI knows of it, and how to make it.
pub struct Registered {
    pub entry: &'static ModeEntry,
    pub new: fn() -> Box<dyn StudioMode>,
}

/// Every mode, in the order of the switcher.
pub static MODES: [Registered; 5] = [
    Registered {
        entry: &trajectories::ENTRY,
        new: boxed::<trajectories::TrajectoriesMode>,
    },
    Registered {
        entry: &characters::ENTRY,
        new: boxed::<characters::CharactersMode>,
    },
    Registered {
        entry: &ds::ENTRY,
        new: boxed::<ds::DsMode>,
    },
    Registered {
        entry: &policies::ENTRY,
        new: boxed::<policies::PoliciesMode>,
    },
    Registered {
        entry: &arm::ENTRY,
        new: boxed::<arm::ArmMode>,
    },
];

/// The registry entry of `mode`.
pub fn entry(mode: Mode) -> &'static ModeEntry {
    MODES
        .iter()
        .map(|m| m.entry)
        .find(|e| e.mode == mode)
        .unwrap_or(MODES[0].entry)
}

/// The mode `view` belongs to.
pub fn mode_of(view: View) -> Mode {
    MODES
        .iter()
        .map(|m| m.entry)
        .find(|e| e.views.contains(&view))
        .map_or(Mode::Trajectories, |e| e.mode)
}

/// Every view, mode by mode in the switcher's order, each mode's in its
/// strip's order.
pub fn all_views() -> impl Iterator<Item = View> {
    MODES.iter().flat_map(|m| m.entry.views.iter().copied())
}

/// A fresh set of every mode (each view's state at its start).
pub fn mode_set() -> ModeSet {
    ModeSet::new(MODES.iter().map(|m| (m.new)()).collect())
}

impl Studio {
    /// The studio on `session`, with every registered mode.
    pub fn new(session: Session) -> Self {
        Self::with_modes(session, mode_set())
    }
}

/// `view` of a one-view mode, if it is that one.
fn one_view<V: ViewPanel>(held: &mut V, view: View) -> Option<&mut dyn ViewPanel> {
    (held.view() == view).then_some(held as &mut dyn ViewPanel)
}
