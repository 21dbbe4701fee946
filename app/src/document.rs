//! The document: the session's [`Content`] with whole-content undo and redo.
//! Every change goes through [`Document::edit`], which records the undo step
//! and bumps the revision; a continuous gesture (a handle drag, a slider
//! drag) is one undo step. "Unsaved changes" = revision ≠ saved revision.

use crate::session::Content;

/// Identifies a continuous gesture: edits with the same key while it lasts
/// share one undo step.
pub type GestureKey = &'static str;

/// Undo steps kept (older ones are dropped).
const UNDO_LIMIT: usize = 200;

pub struct Document {
    content: Content,
    undo: Vec<Content>,
    redo: Vec<Content>,
    revision: u64,
    /// Bumped only when the demonstrations change (what the fit depends on
    /// besides the parameters).
    demos_revision: u64,
    saved_revision: u64,
    gesture: Option<GestureKey>,
}

impl Document {
    pub fn new(content: Content) -> Self {
        Self {
            content,
            undo: Vec::new(),
            redo: Vec::new(),
            revision: 0,
            demos_revision: 0,
            saved_revision: 0,
            gesture: None,
        }
    }

    pub fn content(&self) -> &Content {
        &self.content
    }

    /// Changes the content as one undo step. Returns whether anything
    /// changed (an edit that changes nothing records nothing).
    pub fn edit(&mut self, change: impl FnOnce(&mut Content)) -> bool {
        self.gesture = None;
        self.apply(change, true)
    }

    /// Changes the content as part of the gesture `key`: the first edit of
    /// a gesture records the undo step, later ones extend it until
    /// [`Self::end_gesture`] (the studio ends gestures when no pointer button
    /// is down).
    pub fn edit_gesture(&mut self, key: GestureKey, change: impl FnOnce(&mut Content)) -> bool {
        let starts = self.gesture != Some(key);
        let changed = self.apply(change, starts);
        if changed {
            self.gesture = Some(key);
        }
        changed
    }

    pub fn end_gesture(&mut self) {
        self.gesture = None;
    }

    /// Replaces the whole content (Open, CSV import): undoable.
    pub fn replace(&mut self, content: Content) -> bool {
        self.edit(|c| *c = content)
    }

    fn apply(&mut self, change: impl FnOnce(&mut Content), record: bool) -> bool {
        let before = self.content.clone();
        change(&mut self.content);
        if self.content == before {
            return false;
        }
        if self.content.demos != before.demos {
            self.demos_revision += 1;
        }
        if record {
            self.undo.push(before);
            if self.undo.len() > UNDO_LIMIT {
                self.undo.remove(0);
            }
            self.redo.clear();
        }
        self.revision += 1;
        true
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    /// Restores the content before the last undo step.
    pub fn undo(&mut self) -> bool {
        self.step(false)
    }

    pub fn redo(&mut self) -> bool {
        self.step(true)
    }

    /// Moves one step back (undo) or forward (redo) through the history.
    fn step(&mut self, forward: bool) -> bool {
        self.gesture = None;
        let (from, to) = if forward {
            (&mut self.redo, &mut self.undo)
        } else {
            (&mut self.undo, &mut self.redo)
        };
        let Some(restored) = from.pop() else {
            return false;
        };
        let replaced = std::mem::replace(&mut self.content, restored);
        if replaced.demos != self.content.demos {
            self.demos_revision += 1;
        }
        self.revision += 1;
        to.push(replaced);
        true
    }

    /// Bumped on every change, undo and redo.
    pub fn revision(&self) -> u64 {
        self.revision
    }

    pub fn demos_revision(&self) -> u64 {
        self.demos_revision
    }

    /// The content changed since [`Self::mark_saved`].
    pub fn has_unsaved_changes(&self) -> bool {
        self.revision != self.saved_revision
    }

    pub fn mark_saved(&mut self) {
        self.saved_revision = self.revision;
    }
}
