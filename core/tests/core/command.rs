//! The command language: every command, and malformed lines → an error with
//! the column and what was expected.
#![allow(clippy::unwrap_used)]

use lfd_core::command::{parse, parse_script, Command};

#[test]
fn every_command_parses() {
    let cases = [
        ("teach 木", Command::Teach('木')),
        ("  TEACH   木  ", Command::Teach('木')),
        ("record", Command::Record),
        ("stop", Command::Stop),
        ("play", Command::Play),
        ("write 不", Command::Write(vec!['不'])),
        ("write 不 本 十", Command::Write(vec!['不', '本', '十'])),
        ("write不本", Command::Write(vec!['不', '本'])),
        ("clear", Command::Clear),
        ("undo", Command::Undo),
        ("speed 1.5", Command::Speed(1.5)),
        ("size 0.8 # smaller", Command::Size(0.8)),
        ("recognise", Command::Recognise),
        ("Recognize", Command::Recognise),
        (
            "rename 捺 点",
            Command::Rename {
                from: "捺".into(),
                to: "点".into(),
            },
        ),
    ];
    for (line, command) in cases {
        assert_eq!(parse(line).unwrap(), Some(command), "{line}");
    }
    // What a zh-CN speech recogniser writes.
    for (line, command) in [
        ("写不本", Command::Write(vec!['不', '本'])),
        ("写 十", Command::Write(vec!['十'])),
        ("教木", Command::Teach('木')),
        ("识别", Command::Recognise),
        ("速度 2", Command::Speed(2.0)),
        ("停止", Command::Stop),
    ] {
        assert_eq!(parse(line).unwrap(), Some(command), "{line}");
    }
    assert_eq!(parse("写").unwrap_err().expected, "the characters to write");
    assert_eq!(parse("   # a comment").unwrap(), None);
    assert_eq!(parse("").unwrap(), None);
}

#[test]
fn a_bad_line_says_where_and_what_was_expected() {
    let cases = [
        ("wirte 不", 1, "one of teach, record", "`wirte`"),
        ("write", 6, "the characters to write", "the end of the line"),
        ("write 不 x", 9, "a Chinese character", "`x`"),
        ("teach 木本", 8, "one character", "`本`"),
        ("teach", 6, "the character to teach", "the end of the line"),
        ("speed fast", 7, "a speed factor", "`fast`"),
        ("speed -2", 7, "a speed factor", "`-2`"),
        ("speed 1e400", 7, "a speed factor", "`1e400`"),
        ("size", 5, "a size factor", "the end of the line"),
        ("speed 2 3", 9, "the end of the line", "`3`"),
        ("play now", 6, "the end of the line", "`now`"),
        ("rename 捺", 9, "the new name", "the end of the line"),
        ("42", 1, "one of teach", "`4`"),
    ];
    for (line, column, expected, found) in cases {
        let e = parse(line).unwrap_err();
        assert_eq!(e.column, column, "{line}: {e}");
        assert!(e.expected.contains(expected), "{line}: {e}");
        assert_eq!(e.found, found, "{line}: {e}");
    }
}

#[test]
fn a_script_names_its_bad_line() {
    let script = "teach 木\n# five demos\nrecord\nstop\n\nwrite 不 本\n";
    assert_eq!(
        parse_script(script).unwrap(),
        vec![
            Command::Teach('木'),
            Command::Record,
            Command::Stop,
            Command::Write(vec!['不', '本'])
        ]
    );
    let (line, e) = parse_script("record\nstop\nwrite hello\n").unwrap_err();
    assert_eq!(line, 3);
    assert_eq!(e.column, 7);
}
