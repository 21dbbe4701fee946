//! The command language's interpreter (`teach 木`, `write 不 本`, `record`,
//! `recognise`…, parsed by `lfd_core::command`): typed in the command bar,
//! spoken, or read from a file; each command's outcome is the notice.

use lfd_core::trajectory::Demonstration;

use crate::error::AppError;
use crate::platform::{clock, Notice};
use crate::state::{Recognition, Studio};
use crate::views::View;

impl Studio {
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

    /// Runs a command: `Ok` says what happened, `Err` why nothing did.
    pub fn run_command(
        &mut self,
        command: &lfd_core::command::Command,
    ) -> Result<String, AppError> {
        use crate::characters::{label, layout};
        use crate::limits as lim;
        use lfd_core::command::Command;
        let no_layout = |c: char| AppError::Refused(crate::characters::no_layout(c).to_string());
        match command {
            Command::Teach(c) => {
                let layout = layout(*c).ok_or_else(|| no_layout(*c))?;
                let c = *c;
                self.doc.edit(|content| {
                    content.characters.taught = Some(c);
                    content.characters.names.clear();
                });
                self.ui.view.view = View::Characters;
                self.ui.view.stroke_is_demo = false;
                self.ui.demo_open = false;
                self.ui.recording = true;
                self.ui.camera_fitted = false;
                Ok(format!(
                    "teaching {}: write it ({} strokes, in the numbered order) a few times; `record` starts each new demonstration",
                    layout.character,
                    layout.strokes.len()
                ))
            }
            Command::Record => {
                self.ui.view.stroke_is_demo = false;
                self.ui.recording = true;
                self.ui.query.clear();
                self.next_demo();
                Ok(format!(
                    "recording demonstration {}: draw its strokes, then `stop`",
                    self.content().demos.len() + 1
                ))
            }
            Command::Stop => {
                self.next_demo();
                self.ui.recording = false;
                Ok(format!(
                    "{} demonstrations; what you draw now is recognised (`recognise`), not learned",
                    self.content().demos.len()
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
                self.doc
                    .edit(|content| content.characters.written = chars.clone());
                self.ui.view.view = View::Characters;
                self.ui.writing_started = Some(clock());
                self.ui.camera_fitted = false;
                self.update_derived();
                let work = self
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
                if self.content().characters.written.is_empty() {
                    return Err(AppError::Refused("nothing written yet: `write 不`".into()));
                }
                self.ui.view.view = View::Characters;
                self.ui.writing_started = Some(clock());
                Ok("writing again".into())
            }
            Command::Clear => {
                self.clear();
                self.doc.edit(|content| content.characters.written.clear());
                self.ui.recognition = None;
                self.ui.query.clear();
                Ok("cleared".into())
            }
            Command::Undo => {
                self.undo();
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
                self.doc.edit(|content| match name {
                    "speed" => content.characters.speed = f,
                    _ => content.characters.size = f,
                });
                self.ui.writing_started = Some(clock());
                Ok(format!("{name} ×{f}"))
            }
            Command::Recognise => {
                self.update_derived_for(crate::derived::Needs {
                    characters: true,
                    ..crate::derived::Needs::FIT
                });
                // What was drawn after `stop`, else the last demonstration.
                let drawn = match self.ui.query.is_empty() {
                    false => Demonstration::new(self.ui.query.clone())?,
                    true => self
                        .content()
                        .demos
                        .last()
                        .map(|d| (**d).clone())
                        .ok_or(AppError::Unavailable("draw a character first"))?,
                };
                let work = self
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
                self.ui.recognition = Some(Recognition {
                    characters,
                    strokes,
                });
                Ok(text)
            }
            Command::Rename { from, to } => {
                if to.chars().count() > 16 {
                    return Err(AppError::Refused("a name has at most 16 characters".into()));
                }
                self.update_derived_for(crate::derived::Needs {
                    characters: true,
                    ..crate::derived::Needs::FIT
                });
                let work = self
                    .derived
                    .characters()
                    .ok_or(AppError::Unavailable("no stroke library"))?;
                let mut library = work
                    .library
                    .clone()
                    .map_err(|e| AppError::Refused(format!("no stroke library: {e}")))?;
                library.rename(from, to)?;
                if self.content().characters.taught.is_none() {
                    return Err(AppError::Refused(
                        "teach a character first: the built-in library cannot be renamed".into(),
                    ));
                }
                let names: Vec<String> =
                    library.primitives.iter().map(|p| p.name.clone()).collect();
                self.doc.edit(|content| content.characters.names = names);
                Ok(format!("renamed {from} to {to}"))
            }
        }
    }
}
