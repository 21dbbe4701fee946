//! The characters mode's commands (`teach 木`, `write 不 本`, `record`,
//! `recognise`…, parsed by `lfd_core::command`): typed in the command bar,
//! spoken, or read from a file; each command's outcome is the notice.

use lfd_core::trajectory::Demonstration;

use super::{CharacterState, Recognition};
use crate::error::AppError;
use crate::platform::clock;
use crate::state::Studio;
use crate::views::View;

/// Runs a command: `Ok` says what happened, `Err` why nothing did.
pub(super) fn run(
    state: &mut CharacterState,
    studio: &mut Studio,
    command: &lfd_core::command::Command,
) -> Result<String, AppError> {
    use crate::characters::{label, layout};
    use crate::limits as lim;
    use lfd_core::command::Command;
    let no_layout = |c: char| AppError::Refused(crate::characters::no_layout(c).to_string());
    if matches!(
        command,
        Command::Write(_) | Command::Recognise | Command::Rename { .. }
    ) {
        // These read the library: one being learned in the background is
        // waited for (the command runs when it answers, see `run_waiting`).
        studio.update_derived_for(crate::derived::Needs {
            characters: true,
            ..crate::derived::Needs::FIT
        });
        if let Some(learning) = studio.derived.library_learning() {
            let progress = learning.progress;
            state.waiting.push_back(command.clone());
            studio.ui.view.view = View::Characters;
            return Ok(format!(
                "the stroke library is being learned in the background ({:.0} %): the command runs when it is done",
                100.0 * progress
            ));
        }
    }
    match command {
        Command::Teach(c) => {
            let layout = layout(*c).ok_or_else(|| no_layout(*c))?;
            let c = *c;
            studio.doc.edit(|content| {
                content.characters.taught = Some(c);
                content.characters.names.clear();
            });
            studio.ui.view.view = View::Characters;
            studio.ui.view.stroke_is_demo = false;
            studio.ui.demo_open = false;
            state.recording = true;
            studio.ui.camera_fitted = false;
            Ok(format!(
                    "teaching {}: write it ({} strokes, in the numbered order) a few times; `record` starts each new demonstration",
                    layout.character,
                    layout.strokes.len()
                ))
        }
        Command::Record => {
            studio.ui.view.stroke_is_demo = false;
            state.recording = true;
            state.query.clear();
            studio.next_demo();
            Ok(format!(
                "recording demonstration {}: draw its strokes, then `stop`",
                studio.content().demos.len() + 1
            ))
        }
        Command::Stop => {
            studio.next_demo();
            state.recording = false;
            Ok(format!(
                "{} demonstrations; what you draw now is recognised (`recognise`), not learned",
                studio.content().demos.len()
            ))
        }
        Command::Write(chars) => {
            if chars.len() > lim::WRITTEN {
                return Err(AppError::Refused(format!(
                    "at most {} characters at once",
                    lim::WRITTEN
                )));
            }
            if let Some(c) = chars.iter().find(|c| layout(**c).is_none()) {
                return Err(no_layout(*c));
            }
            let chars = chars.clone();
            studio
                .doc
                .edit(|content| content.characters.written = chars.clone());
            studio.ui.view.view = View::Characters;
            state.writing_started = Some(clock());
            studio.ui.camera_fitted = false;
            studio.update_derived();
            let work = studio
                .derived
                .characters()
                .ok_or(AppError::Unavailable("nothing was composed"))?;
            let library = work
                .library
                .as_ref()
                .map_err(|e| AppError::Refused(format!("no stroke library: {e}")))?;
            let mut said = Vec::new();
            for (c, composition) in chars.iter().zip(&work.compositions) {
                match composition {
                    Ok(comp) if comp.is_complete() => {
                        said.push(format!("{} ({} strokes)", label(*c), comp.strokes.len()));
                    }
                    Ok(comp) => {
                        let missing: Vec<String> = comp
                            .missing
                            .iter()
                            .map(|m| {
                                format!(
                                    "stroke {} (closest: {}, {:.2})",
                                    m.layout_stroke + 1,
                                    m.closest,
                                    m.distance
                                )
                            })
                            .collect();
                        said.push(format!("{} lacks {}", label(*c), missing.join(", ")));
                    }
                    Err(e) => said.push(format!("{}: {e}", label(*c))),
                }
            }
            Ok(format!(
                "writing from {}'s strokes: {}",
                library.taught,
                said.join("; ")
            ))
        }
        Command::Play => {
            if studio.content().characters.written.is_empty() {
                return Err(AppError::Refused("nothing written yet: `write 不`".into()));
            }
            studio.ui.view.view = View::Characters;
            state.writing_started = Some(clock());
            Ok("writing again".into())
        }
        Command::Clear => {
            studio.clear();
            studio
                .doc
                .edit(|content| content.characters.written.clear());
            state.recognition = None;
            state.query.clear();
            Ok("cleared".into())
        }
        Command::Undo => {
            studio.undo();
            Ok("undone".into())
        }
        Command::Speed(f) | Command::Size(f) => {
            let (range, name) = match command {
                Command::Speed(_) => (&lim::CHARACTER_SPEED, "speed"),
                _ => (&lim::CHARACTER_SIZE, "size"),
            };
            if !range.contains(f) {
                return Err(AppError::Refused(format!(
                    "{name} {f} is outside {}…{}",
                    range.start(),
                    range.end()
                )));
            }
            let f = *f;
            studio.doc.edit(|content| match name {
                "speed" => content.characters.speed = f,
                _ => content.characters.size = f,
            });
            state.writing_started = Some(clock());
            Ok(format!("{name} ×{f}"))
        }
        Command::Recognise => {
            studio.update_derived_for(crate::derived::Needs {
                characters: true,
                ..crate::derived::Needs::FIT
            });
            // What was drawn after `stop`, else the last demonstration.
            let drawn = match state.query.is_empty() {
                false => Demonstration::new(state.query.clone())?,
                true => studio
                    .content()
                    .demos
                    .last()
                    .map(|d| (**d).clone())
                    .ok_or(AppError::Unavailable("draw a character first"))?,
            };
            let work = studio
                .derived
                .characters()
                .ok_or(AppError::Unavailable("no stroke library"))?;
            let library = work
                .library
                .as_ref()
                .map_err(|e| AppError::Refused(format!("no stroke library: {e}")))?;
            let characters = library.recognise(&drawn, crate::characters::layouts())?;
            let strokes = drawn
                .strokes()
                .iter()
                .map(|s| library.classify(s))
                .collect::<Result<Vec<_>, _>>()?;
            let text = match characters.first() {
                Some(best) => format!(
                    "that is {} (distance {:.3}; strokes {})",
                    best.character,
                    best.distance,
                    best.stroke_sequence.join(" ")
                ),
                None => format!(
                    "no character the library can write has {} strokes",
                    drawn.strokes().len()
                ),
            };
            state.recognition = Some(Recognition {
                characters,
                strokes,
            });
            Ok(text)
        }
        Command::Rename { from, to } => {
            if to.chars().count() > 16 {
                return Err(AppError::Refused("a name has at most 16 characters".into()));
            }
            studio.update_derived_for(crate::derived::Needs {
                characters: true,
                ..crate::derived::Needs::FIT
            });
            let work = studio
                .derived
                .characters()
                .ok_or(AppError::Unavailable("no stroke library"))?;
            let mut library = work
                .library
                .clone()
                .map_err(|e| AppError::Refused(format!("no stroke library: {e}")))?;
            library.rename(from, to)?;
            if studio.content().characters.taught.is_none() {
                return Err(AppError::Refused(
                    "teach a character first: the built-in library cannot be renamed".into(),
                ));
            }
            let names: Vec<String> = library.primitives.iter().map(|p| p.name.clone()).collect();
            studio.doc.edit(|content| content.characters.names = names);
            Ok(format!("renamed {from} to {to}"))
        }
    }
}

/// Runs the commands that waited for the library, once it is learned; the
/// last one's outcome is the notice.
pub(super) fn run_waiting(state: &mut CharacterState, studio: &mut Studio) {
    while studio.derived.library_learning().is_none() {
        let Some(command) = state.waiting.pop_front() else {
            return;
        };
        studio.ui.notice = Some(match run(state, studio, &command) {
            Ok(text) => crate::platform::Notice::info(text),
            Err(e) => crate::platform::Notice::error(e.to_string()),
        });
    }
}
