//! The studio's command language (Li et al. 2018 drove the robot by spoken
//! commands turned into text): one command per line, typed, spoken or read
//! from a file.
//!
//! ```text
//! teach 木        record        stop        play        clear     undo
//! write 不 本 十  speed 1.5     size 0.8    recognise   rename 捺 点
//! ```
//!
//! Words are case-insensitive; `recognize` and `write不` (no space) are
//! accepted, and so are the Chinese verbs a zh-CN speech recogniser writes
//! (`写不本`, `教木`, `识别`, `清除`, `撤销`, `播放`, `开始`, `停止`, `速度 2`,
//! `大小 0.8`, `改名 捺 点`); `#` starts a comment. A bad line is a [`ParseError`] with the
//! column and what was expected there.

use serde::{Deserialize, Serialize};

/// One command.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Command {
    /// Start teaching a character: its layout is shown, demos are recorded.
    Teach(char),
    /// Start / stop recording demonstrations.
    Record,
    Stop,
    /// Write the last composition again (animated).
    Play,
    /// Compose these characters from the library and write them.
    Write(Vec<char>),
    Clear,
    Undo,
    /// Writing speed and size relative to the demonstrations.
    Speed(f64),
    Size(f64),
    /// Name what was just drawn.
    Recognise,
    Rename {
        from: String,
        to: String,
    },
}

/// Where a line stopped making sense.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, thiserror::Error)]
#[error("column {column}: expected {expected}, found {found}")]
pub struct ParseError {
    /// 1-based, in characters.
    pub column: usize,
    pub expected: String,
    pub found: String,
}

/// Chinese synonyms of the verbs.
const CHINESE_VERBS: [(&str, &str); 11] = [
    ("识别", "recognise"),
    ("清除", "clear"),
    ("撤销", "undo"),
    ("播放", "play"),
    ("开始", "record"),
    ("停止", "stop"),
    ("速度", "speed"),
    ("大小", "size"),
    ("改名", "rename"),
    ("写", "write"),
    ("教", "teach"),
];

const VERBS: &str =
    "one of teach, record, stop, play, write, clear, undo, speed, size, recognise, rename";

/// Parses one line (`Ok(None)`: blank or a comment).
pub fn parse(line: &str) -> Result<Option<Command>, ParseError> {
    let chars: Vec<char> = line.chars().collect();
    let end = chars.iter().position(|&c| c == '#').unwrap_or(chars.len());
    let mut at = 0;
    let skip_space = |at: &mut usize| {
        while *at < end && chars[*at].is_whitespace() {
            *at += 1;
        }
    };
    skip_space(&mut at);
    if at == end {
        return Ok(None);
    }
    let verb_start = at;
    while at < end && chars[at].is_ascii_alphabetic() {
        at += 1;
    }
    let mut verb: String = chars[verb_start..at]
        .iter()
        .collect::<String>()
        .to_lowercase();
    // A Chinese verb (what a zh-CN speech recogniser writes: 写不本).
    if verb.is_empty() {
        let rest: String = chars[verb_start..end].iter().collect();
        if let Some((word, english)) = CHINESE_VERBS.iter().find(|(w, _)| rest.starts_with(w)) {
            at = verb_start + word.chars().count();
            verb = (*english).to_owned();
        }
    }
    let found = |from: usize, to: usize| -> String {
        if from >= end {
            "the end of the line".into()
        } else {
            format!("`{}`", chars[from..to.min(end)].iter().collect::<String>())
        }
    };
    let error = |column: usize, expected: &str, found: String| ParseError {
        column: column + 1,
        expected: expected.into(),
        found,
    };
    // The arguments: whitespace-separated words.
    let mut words: Vec<(usize, String)> = Vec::new();
    let mut i = at;
    loop {
        skip_space(&mut i);
        if i >= end {
            break;
        }
        let start = i;
        while i < end && !chars[i].is_whitespace() {
            i += 1;
        }
        words.push((start, chars[start..i].iter().collect()));
    }
    let no_arguments = |command: Command| match words.first() {
        None => Ok(Some(command)),
        Some((column, word)) => Err(error(*column, "the end of the line", format!("`{word}`"))),
    };
    let factor = |what: &str| -> Result<f64, ParseError> {
        let Some((column, word)) = words.first() else {
            return Err(error(
                end,
                &format!("a {what} factor (a number > 0)"),
                found(end, end),
            ));
        };
        let value: f64 = word
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite() && *v > 0.0 && *v <= 100.0)
            .ok_or_else(|| {
                error(
                    *column,
                    &format!("a {what} factor (a number in (0, 100])"),
                    format!("`{word}`"),
                )
            })?;
        if let Some((column, word)) = words.get(1) {
            return Err(error(*column, "the end of the line", format!("`{word}`")));
        }
        Ok(value)
    };
    let characters = |words: &[(usize, String)]| -> Result<Vec<char>, ParseError> {
        let mut out = Vec::new();
        for (column, word) in words {
            for (k, c) in word.chars().enumerate() {
                if !is_han(c) {
                    return Err(error(column + k, "a Chinese character", format!("`{c}`")));
                }
                out.push(c);
            }
        }
        Ok(out)
    };
    match verb.as_str() {
        "" => Err(error(verb_start, VERBS, found(verb_start, verb_start + 1))),
        "teach" => {
            let chars = characters(&words)?;
            match chars.as_slice() {
                [c] => Ok(Some(Command::Teach(*c))),
                [] => Err(error(end, "the character to teach", found(end, end))),
                _ => Err(error(
                    words[0].0 + 1,
                    "one character (teach one at a time)",
                    found(words[0].0 + 1, words[0].0 + 2),
                )),
            }
        }
        "write" => {
            let chars = characters(&words)?;
            if chars.is_empty() {
                return Err(error(end, "the characters to write", found(end, end)));
            }
            Ok(Some(Command::Write(chars)))
        }
        "record" => no_arguments(Command::Record),
        "stop" => no_arguments(Command::Stop),
        "play" => no_arguments(Command::Play),
        "clear" => no_arguments(Command::Clear),
        "undo" => no_arguments(Command::Undo),
        "recognise" | "recognize" => no_arguments(Command::Recognise),
        "speed" => Ok(Some(Command::Speed(factor("speed")?))),
        "size" => Ok(Some(Command::Size(factor("size")?))),
        "rename" => match words.as_slice() {
            [(_, from), (_, to)] => Ok(Some(Command::Rename {
                from: from.clone(),
                to: to.clone(),
            })),
            [] => Err(error(
                end,
                "the primitive to rename and its new name",
                found(end, end),
            )),
            [_] => Err(error(end, "the new name", found(end, end))),
            [_, _, (column, word), ..] => {
                Err(error(*column, "the end of the line", format!("`{word}`")))
            }
        },
        _ => Err(error(verb_start, VERBS, found(verb_start, at))),
    }
}

/// A CJK unified ideograph (the characters layouts exist for).
fn is_han(c: char) -> bool {
    matches!(c as u32, 0x4E00..=0x9FFF | 0x3400..=0x4DBF | 0x2E80..=0x2FDF | 0xF900..=0xFAFF)
}

/// A file of commands, one per line; the first bad line is an error with
/// its 1-based line number.
pub fn parse_script(text: &str) -> Result<Vec<Command>, (usize, ParseError)> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if let Some(command) = parse(line).map_err(|e| (i + 1, e))? {
            out.push(command);
        }
    }
    Ok(out)
}
