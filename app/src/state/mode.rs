//! What a mode and a view are to the studio: the [`StudioMode`] and
//! [`ViewPanel`] interfaces, and the [`ModeSet`] the studio holds its modes
//! in. The modes themselves (`crate::modes`, one folder each) are above the
//! state: they implement these and hold their views, which hold their own
//! state (`&mut self`, as egui's demo windows own theirs).

use std::any::Any;

use lfd_core::command::Command;

use super::Studio;
use crate::derived::Needs;
use crate::error::AppError;
use crate::platform::Notice;
use crate::session::{Mode, View};

/// One view of the studio, held (with its state) by its mode.
pub trait ViewPanel: Send {
    fn view(&self) -> View;
    /// The tab's label.
    fn label(&self) -> &'static str;
    /// The key that opens it, if any.
    fn key(&self) -> Option<egui::Key> {
        None
    }
    /// What must be computed for it.
    fn needs(&self) -> Needs {
        Needs::FIT
    }
    /// Shows the view in the space given (the headless renderer calls this).
    fn show(&mut self, ui: &mut egui::Ui, studio: &mut Studio);
    /// Its section of the side panel, if it has one.
    fn controls(&mut self, _ui: &mut egui::Ui, _studio: &mut Studio) {}
    /// What to do, when the view has nothing to show yet ("draw a
    /// stroke", "teach 木", "drive a lap").
    fn empty_state(&self, _studio: &Studio) -> Option<EmptyState> {
        None
    }
}

/// A view's words for when it has nothing to show.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EmptyState {
    pub text: &'static str,
    /// Over the middle of the view (a canvas waiting for strokes: the
    /// words take no room, so the canvas does not move when they go)
    /// rather than in a line above it.
    pub over_content: bool,
}

impl EmptyState {
    pub const fn above(text: &'static str) -> Self {
        Self {
            text,
            over_content: false,
        }
    }

    pub const fn over(text: &'static str) -> Self {
        Self {
            text,
            over_content: true,
        }
    }
}

/// What the UI knows of a mode without asking it anything.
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
    pub const ALL: Self = Self {
        fit: true,
        model: true,
        layers: true,
        demos: true,
        em: true,
    };
    pub const NONE: Self = Self {
        fit: false,
        model: false,
        layers: false,
        demos: false,
        em: false,
    };
}

/// A mode: its views (with their state) and the commands it answers. Its content is a section of the session's
/// `Content` with its own check; its status part is its own type.
pub trait StudioMode: Any + Send {
    fn entry(&self) -> &'static ModeEntry;
    /// Its views, in the order of [`ModeEntry::views`].
    fn views(&self) -> Vec<&dyn ViewPanel>;
    fn view_mut(&mut self, view: View) -> Option<&mut dyn ViewPanel>;
    /// Runs `command` if this mode answers it (`None`: not its command):
    /// `Ok` says what happened, `Err` why nothing did.
    fn command(
        &mut self,
        _studio: &mut Studio,
        _command: &Command,
    ) -> Option<Result<String, AppError>> {
        None
    }
    fn as_any(&self) -> &dyn Any;
    fn as_any_mut(&mut self) -> &mut dyn Any;
}

/// The studio's modes, in the switcher's order. A mode is taken out while
/// it runs (its view shows, its command runs), so it can borrow the rest of
/// the studio mutably; the only downcast to a mode's own type is here.
pub struct ModeSet {
    modes: Vec<Option<Box<dyn StudioMode>>>,
    entries: Vec<&'static ModeEntry>,
    /// What each view needs computed, read once: a mode's own command or
    /// view brings the derived results up to date while it is taken out.
    needs: Vec<(View, Needs)>,
}

impl ModeSet {
    pub fn new(modes: Vec<Box<dyn StudioMode>>) -> Self {
        let entries = modes.iter().map(|m| m.entry()).collect();
        let needs = modes
            .iter()
            .flat_map(|m| m.views())
            .map(|v| (v.view(), v.needs()))
            .collect();
        Self {
            modes: modes.into_iter().map(Some).collect(),
            entries,
            needs,
        }
    }

    /// What `view` needs computed (the fit alone for a view no mode has).
    pub fn needs(&self, view: View) -> Needs {
        self.needs
            .iter()
            .find(|(v, _)| *v == view)
            .map_or(Needs::FIT, |(_, n)| *n)
    }

    /// Every mode's entry, in the switcher's order.
    pub fn entries(&self) -> &[&'static ModeEntry] {
        &self.entries
    }

    /// The entry of `mode` (the first mode's when it is not registered).
    pub fn entry(&self, mode: Mode) -> &'static ModeEntry {
        self.entries
            .iter()
            .find(|e| e.mode == mode)
            .copied()
            .unwrap_or(self.entries[0])
    }

    /// The mode `view` belongs to.
    pub fn mode_of(&self, view: View) -> Mode {
        self.entries
            .iter()
            .find(|e| e.views.contains(&view))
            .map_or(self.entries[0].mode, |e| e.mode)
    }

    fn index(&self, mode: Mode) -> Option<usize> {
        self.entries.iter().position(|e| e.mode == mode)
    }

    /// The modes not running now.
    fn present(&self) -> impl Iterator<Item = &dyn StudioMode> {
        self.modes.iter().flatten().map(|m| &**m)
    }

    /// The view `view` (`None` while its mode runs, or if no mode has it).
    pub fn view(&self, view: View) -> Option<&dyn ViewPanel> {
        self.present()
            .flat_map(|m| m.views())
            .find(|v| v.view() == view)
    }

    /// Every view not running now, in the switcher's and the strips' order.
    pub fn all_views(&self) -> Vec<&dyn ViewPanel> {
        self.present().flat_map(|m| m.views()).collect()
    }

    /// The mode of type `T`.
    pub fn get<T: StudioMode>(&self) -> Option<&T> {
        self.present().find_map(|m| m.as_any().downcast_ref())
    }

    /// The mode of type `T`, to change.
    pub fn get_mut<T: StudioMode>(&mut self) -> Option<&mut T> {
        self.modes
            .iter_mut()
            .flatten()
            .find_map(|m| m.as_any_mut().downcast_mut())
    }

    fn take(&mut self, index: usize) -> Option<Box<dyn StudioMode>> {
        self.modes.get_mut(index)?.take()
    }

    fn put(&mut self, index: usize, mode: Box<dyn StudioMode>) {
        self.modes[index] = Some(mode);
    }

    fn position_of<T: StudioMode>(&self) -> Option<usize> {
        self.modes
            .iter()
            .position(|m| m.as_ref().is_some_and(|m| m.as_any().is::<T>()))
    }
}

impl Studio {
    /// Runs `f` on `mode` and the rest of the studio (`None` when the mode
    /// is running already, as when a view's show calls back).
    pub fn with_mode<R>(
        &mut self,
        mode: Mode,
        f: impl FnOnce(&mut dyn StudioMode, &mut Studio) -> R,
    ) -> Option<R> {
        let index = self.modes.index(mode)?;
        let mut taken = self.modes.take(index)?;
        let result = f(&mut *taken, self);
        self.modes.put(index, taken);
        Some(result)
    }

    /// Runs `f` on the mode of type `T` and the rest of the studio.
    pub fn with<T: StudioMode, R>(
        &mut self,
        f: impl FnOnce(&mut T, &mut Studio) -> R,
    ) -> Option<R> {
        let index = self.modes.position_of::<T>()?;
        let mut taken = self.modes.take(index)?;
        let result = taken.as_any_mut().downcast_mut().map(|m| f(m, self));
        self.modes.put(index, taken);
        result
    }

    /// The mode of type `T` (its state, for the status and the tests).
    pub fn mode_state<T: StudioMode>(&self) -> Option<&T> {
        self.modes.get()
    }

    /// The mode of type `T`, to change (a test's setting of its state).
    pub fn mode_state_mut<T: StudioMode>(&mut self) -> Option<&mut T> {
        self.modes.get_mut()
    }

    /// Runs `f` on `view` and the rest of the studio.
    pub fn with_view<R>(
        &mut self,
        view: View,
        f: impl FnOnce(&mut dyn ViewPanel, &mut Studio) -> R,
    ) -> Option<R> {
        let mode = self.modes.mode_of(view);
        self.with_mode(mode, |m, studio| m.view_mut(view).map(|v| f(v, studio)))
            .flatten()
    }

    /// Runs one line of the command language; the outcome is the notice.
    pub fn run_command_line(&mut self, line: &str) {
        let notice = match lfd_core::command::parse(line) {
            Ok(Some(command)) => match self.run_command(&command) {
                Ok(text) => Notice::info(text),
                Err(e) => Notice::error(e.to_string()),
            },
            Ok(None) => return,
            Err(e) => Notice::error(format!(
                "`{}`: {}",
                crate::characters::printable(line.trim()),
                crate::characters::printable(&e.to_string())
            )),
        };
        self.ui.notice = Some(notice);
    }

    /// Runs a command in the mode that answers it: `Ok` says what
    /// happened, `Err` why nothing did.
    pub fn run_command(&mut self, command: &Command) -> Result<String, AppError> {
        let modes: Vec<Mode> = self.modes.entries().iter().map(|e| e.mode).collect();
        modes
            .into_iter()
            .find_map(|mode| {
                self.with_mode(mode, |m, studio| m.command(studio, command))
                    .flatten()
            })
            .unwrap_or_else(|| Err(AppError::Refused(format!("no mode answers {command:?}"))))
    }

    /// What the view shown needs computed.
    pub fn shown_needs(&self) -> Needs {
        self.modes.needs(self.ui.view.view)
    }
}
