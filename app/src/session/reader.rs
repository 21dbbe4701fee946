//! A large session file read over several frames, so the page keeps
//! painting while it loads (a 1 000 × 1 000-sample session is tens of
//! megabytes of JSON: parsed in one go, a second or more on the UI thread).
//!
//! The file's top-level `demos` array is found by a byte scan (strings and
//! nesting tracked, so a bracket inside a name is not one), each demo is
//! parsed on its own, and the rest of the file — the settings, with an
//! empty `demos` — goes through [`Session::from_json`]'s own reading. The
//! session is then checked as a whole, as a file read in one go is: the
//! same session, or the same refusal, either way (tested).

use std::ops::Range;

use lfd_core::trajectory::Demonstration;

use super::{shared_demos, Session};
use crate::error::AppError;

/// Below this many bytes a file is read in one go: the sample (20 kB)
/// is; a 200-demo session (0.6 MB, ~60 ms in the page) is not.
pub const READ_IN_ONE_GO: usize = 256 * 1024;

/// How much of the scan runs between two looks at the clock.
const SCAN_CHUNK: usize = 256 * 1024;

/// Where the reader is.
enum Phase {
    /// Looking for the demos and where each one starts and ends.
    Scan(Scanner),
    /// Parsing demo `parsed.len()` of `spans`.
    Parse {
        spans: Vec<Range<usize>>,
        /// The file with an empty `demos`.
        rest: String,
        parsed: Vec<Demonstration>,
    },
    /// The session read, to be checked as a whole (a step of its own: a
    /// million samples' check is a frame's work in the page).
    Check(Box<Session>),
    Done,
}

/// A session being read: call [`Self::step`] each frame until it answers.
pub struct SessionReader {
    /// The file's bytes: UTF-8 is checked a demo at a time as it is parsed
    /// (checking 24 MB at once is a long frame in the page of its own).
    text: Vec<u8>,
    phase: Phase,
}

impl SessionReader {
    pub fn new(text: String) -> Self {
        Self::from_bytes(text.into_bytes())
    }

    /// A reader of a file's bytes as they were read.
    pub fn from_bytes(text: Vec<u8>) -> Self {
        Self {
            text,
            phase: Phase::Scan(Scanner::default()),
        }
    }

    /// The whole file as text, to be read in one go.
    fn whole(&self) -> Result<Session, AppError> {
        Session::from_json(utf8(&self.text)?)
    }

    /// Reads for about `budget` seconds of `clock`: `Some` with the session
    /// (or why not) once it is read, `None` while there is more.
    pub fn step(
        &mut self,
        budget: f64,
        clock: &dyn Fn() -> f64,
    ) -> Option<Result<Session, AppError>> {
        let until = clock() + budget;
        loop {
            match &mut self.phase {
                Phase::Scan(scanner) => {
                    let end = (scanner.pos + SCAN_CHUNK).min(self.text.len());
                    match scanner.scan(&self.text, end) {
                        Scanned::More => {}
                        Scanned::NoDemos => {
                            // Not a file this reader knows how to split (a
                            // version 1 file, or malformed): read in one go,
                            // which says what is wrong with it.
                            self.phase = Phase::Done;
                            return Some(self.whole());
                        }
                        Scanned::Demos { array, spans } => {
                            let rest = [&self.text[..array.start], b"[]", &self.text[array.end..]]
                                .concat();
                            let rest = match String::from_utf8(rest) {
                                Ok(rest) if super::is_current_version(&rest) => rest,
                                // A version 1 file's demos are read by its
                                // migration (such files are small), and a
                                // file that is not text says so.
                                _ => {
                                    self.phase = Phase::Done;
                                    return Some(self.whole());
                                }
                            };
                            self.phase = Phase::Parse {
                                parsed: Vec::with_capacity(spans.len()),
                                spans,
                                rest,
                            };
                        }
                    }
                }
                Phase::Parse {
                    spans,
                    rest,
                    parsed,
                } => {
                    let Some(span) = spans.get(parsed.len()) else {
                        match assemble(rest, std::mem::take(parsed)) {
                            Ok(session) => self.phase = Phase::Check(Box::new(session)),
                            Err(e) => {
                                self.phase = Phase::Done;
                                return Some(Err(e));
                            }
                        }
                        // The check runs in the next step.
                        return None;
                    };
                    let demo = utf8(&self.text[span.clone()])
                        .and_then(|text| parse_demo(text, parsed.len()));
                    match demo {
                        Ok(demo) => parsed.push(demo),
                        Err(e) => {
                            self.phase = Phase::Done;
                            return Some(Err(e));
                        }
                    }
                }
                Phase::Check(_) => {
                    if let Phase::Check(session) = std::mem::replace(&mut self.phase, Phase::Done) {
                        return Some(session.check().map(|()| *session));
                    }
                }
                Phase::Done => {
                    return Some(Err(AppError::Session("the file was read already".into())));
                }
            }
            if clock() >= until {
                return None;
            }
        }
    }

    /// Reads the whole file now (the command line, the tests).
    pub fn finish_now(mut self) -> Result<Session, AppError> {
        loop {
            if let Some(done) = self.step(f64::INFINITY, &|| 0.0) {
                return done;
            }
        }
    }

    /// How far it is (0…1): the scan is a fifth of the work, the demos'
    /// parsing the rest (by bytes) but the last hundredth, the check.
    pub fn progress(&self) -> f64 {
        let len = self.text.len().max(1) as f64;
        match &self.phase {
            Phase::Scan(s) => 0.2 * s.pos as f64 / len,
            Phase::Parse { spans, parsed, .. } => {
                let done = spans.get(parsed.len()).map_or(len, |s| s.start as f64);
                0.2 + 0.79 * done / len
            }
            Phase::Check(_) => 0.99,
            Phase::Done => 1.0,
        }
    }

    /// The file's size in bytes.
    pub fn len(&self) -> usize {
        self.text.len()
    }

    pub fn is_empty(&self) -> bool {
        self.text.is_empty()
    }
}

/// The rest of the file (its `demos` emptied) read as a session, the demos
/// put back (checked next).
fn assemble(rest: &str, demos: Vec<Demonstration>) -> Result<Session, AppError> {
    let mut session = Session::from_json_unchecked(rest)?;
    session.content.demos = shared_demos(demos);
    Ok(session)
}

/// `bytes` as text, or the error reading them in one go gives.
fn utf8(bytes: &[u8]) -> Result<&str, AppError> {
    std::str::from_utf8(bytes)
        .map_err(|e| AppError::Session(format!("not a JSON session file: not UTF-8 text ({e})")))
}

/// One demo's JSON, errors located as a whole file's are.
fn parse_demo(text: &str, index: usize) -> Result<Demonstration, AppError> {
    let mut deserializer = serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(&mut deserializer).map_err(|e| {
        let path = e.path().to_string();
        let at = if path == "." {
            format!("demos[{index}]")
        } else {
            format!("demos[{index}].{path}")
        };
        // Without the position in this demo's text (a whole file's error,
        // read through a tree of values, has none either).
        let inner = e.inner();
        let message = inner.to_string();
        let position = format!(" at line {} column {}", inner.line(), inner.column());
        let message = message.strip_suffix(&position).unwrap_or(&message);
        AppError::Session(format!("{at}: {message}"))
    })
}

enum Scanned {
    More,
    NoDemos,
    Demos {
        array: Range<usize>,
        spans: Vec<Range<usize>>,
    },
}

/// The byte scan: nesting depth, strings (with escapes), the last key at
/// the top level, and inside the top-level `demos` array each element's
/// span.
#[derive(Default)]
struct Scanner {
    pos: usize,
    depth: usize,
    in_string: bool,
    escaped: bool,
    /// Where the string being read started (its opening quote).
    string_start: usize,
    /// The last complete string at the top level, and whether a `:` has
    /// followed it (it is then the key of the value to come).
    last_string: Range<usize>,
    demos_key: bool,
    array_start: Option<usize>,
    element_start: Option<usize>,
    spans: Vec<Range<usize>>,
}

impl Scanner {
    fn scan(&mut self, text: &[u8], end: usize) -> Scanned {
        while self.pos < end {
            let i = self.pos;
            let byte = text[i];
            self.pos += 1;
            if self.in_string {
                if self.escaped {
                    self.escaped = false;
                } else if byte == b'\\' {
                    self.escaped = true;
                } else if byte == b'"' {
                    self.in_string = false;
                    if self.depth == 1 {
                        self.last_string = self.string_start..i + 1;
                    }
                }
                continue;
            }
            if byte.is_ascii_whitespace() {
                continue;
            }
            let in_array = self.array_start.is_some();
            if in_array && self.depth == 2 && self.element_start.is_none() && byte != b',' {
                if byte == b']' {
                    // An empty array or a trailing end.
                } else {
                    self.element_start = Some(i);
                }
            }
            match byte {
                b'"' => {
                    self.in_string = true;
                    self.string_start = i;
                }
                b':' if self.depth == 1 => {
                    self.demos_key = &text[self.last_string.clone()] == b"\"demos\"";
                    continue;
                }
                b'{' | b'[' => {
                    if self.depth == 1 && self.demos_key && byte == b'[' {
                        self.array_start = Some(i);
                    } else if self.depth == 0 && byte != b'{' {
                        return Scanned::NoDemos;
                    }
                    self.depth += 1;
                }
                b'}' | b']' => {
                    if self.depth == 0 {
                        return Scanned::NoDemos;
                    }
                    self.depth -= 1;
                    if in_array && self.depth == 1 {
                        // The demos array closed.
                        if let Some(start) = self.element_start.take() {
                            self.spans.push(start..i);
                        }
                        let (Some(array_start), spans) =
                            (self.array_start, std::mem::take(&mut self.spans))
                        else {
                            return Scanned::NoDemos;
                        };
                        return Scanned::Demos {
                            array: array_start..i + 1,
                            spans,
                        };
                    }
                    if self.depth == 0 {
                        // The file ended without a demos array.
                        return Scanned::NoDemos;
                    }
                }
                b',' if in_array && self.depth == 2 => {
                    if let Some(start) = self.element_start.take() {
                        self.spans.push(start..i);
                    }
                }
                _ => {}
            }
            if self.depth == 1 {
                self.demos_key = self.demos_key && byte == b'"';
            }
        }
        if self.pos >= text.len() {
            Scanned::NoDemos
        } else {
            Scanned::More
        }
    }
}
