//! Text from input made safe for a message or a terminal: the one helper every reader and
//! every command uses when it quotes a name, a header, a cell or a value.
//!
//! - [`quote`]: at most [`MAX_QUOTE_CHARS`] characters of the input, control characters
//!   escaped, in double quotes, with the full length named when it was cut
//!   (`"abc..." (first 200 of 209715200 characters)`). A reader names the position (file, line,
//!   field) in the error's location, so a message says where the rest is.
//! - [`escape_controls`]: every control character escaped (`\n`, `\r`, `\t`, `\e`, `\u{..}`),
//!   so text on a terminal stays on its line and cannot colour or move it.
//! - [`bounded`]: both, without quotes, to a given length: [`crate::error::Error`] bounds each
//!   part of every message with it, so no message is longer than about 1 KB whatever a reader
//!   passes ([`MAX_MESSAGE_BYTES`]).

use std::borrow::Cow;

/// Most characters of input quoted in a message.
pub const MAX_QUOTE_CHARS: usize = 200;

/// Longest message an error displays, bytes (the three parts of an input error together).
pub const MAX_MESSAGE_BYTES: usize = 1024;

/// Whether a character is escaped wherever input is quoted: control characters (C0, C1, DEL),
/// the line and paragraph separators U+2028 and U+2029 (which end a line in some viewers and
/// in JavaScript), and the bidirectional controls U+202A-U+202E and U+2066-U+2069 (which
/// reorder the text around them: a right-to-left override makes `exe.txt` read `txt.exe`).
pub fn needs_escape(c: char) -> bool {
    c.is_control() || matches!(c, '\u{2028}' | '\u{2029}' | '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}')
}

/// `text` with every control character escaped (`\n`, `\r`, `\t`, `\e` for ESC, `\u{..}`
/// for the rest, C1 controls and DEL included), and the separators and bidirectional controls
/// of [`needs_escape`] as `\u{..}`, so that a message quoting input stays on one line, reads in
/// its order and cannot colour or move the terminal. Text without them is borrowed unchanged.
/// Generated CSV cells and TOML comments take text from outside through it too.
pub fn escape_controls(text: &str) -> Cow<'_, str> {
    if !text.chars().any(needs_escape) {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        push_escaped(&mut out, c);
    }
    Cow::Owned(out)
}

fn push_escaped(out: &mut String, c: char) {
    match c {
        '\n' => out.push_str("\\n"),
        '\r' => out.push_str("\\r"),
        '\t' => out.push_str("\\t"),
        '\u{1b}' => out.push_str("\\e"),
        c if needs_escape(c) => out.push_str(&format!("\\u{{{:x}}}", c as u32)),
        c => out.push(c),
    }
}

/// `text` for an HTML page (before the template's HTML escaping): as [`escape_controls`], but
/// line feeds, carriage returns and tabs are kept (they are white space in HTML). No raw ESC,
/// NUL, separator or bidirectional control reaches a page.
pub fn escape_for_page(text: &str) -> Cow<'_, str> {
    if !text.chars().any(|c| needs_escape(c) && !matches!(c, '\n' | '\r' | '\t')) {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        match c {
            '\n' | '\r' | '\t' => out.push(c),
            c => push_escaped(&mut out, c),
        }
    }
    Cow::Owned(out)
}

/// `text` escaped and cut to at most `max_bytes` bytes (whole characters; a cut text ends in
/// `...` and says how long the whole was). Reads only what it keeps: cost O(max_bytes), plus
/// one pass to count the characters of a cut text.
pub fn bounded(text: &str, max_bytes: usize) -> Cow<'_, str> {
    if text.len() <= max_bytes && !text.chars().any(needs_escape) {
        return Cow::Borrowed(text);
    }
    let note = format!("... ({} bytes in all)", text.len());
    let room = max_bytes.saturating_sub(note.len());
    let mut out = String::with_capacity(max_bytes.min(text.len() * 2) + 8);
    // Where the text would be cut to make room for the note.
    let mut cut_at: Option<usize> = None;
    for c in text.chars() {
        let before = out.len();
        push_escaped(&mut out, c);
        if cut_at.is_none() && out.len() > room {
            cut_at = Some(before);
        }
        if out.len() > max_bytes {
            out.truncate(cut_at.unwrap_or(before));
            out.push_str(&note);
            break;
        }
    }
    Cow::Owned(out)
}

/// `text` as a message quotes it: escaped, in double quotes, at most [`MAX_QUOTE_CHARS`]
/// characters of it, with the full length named when cut.
pub fn quote(text: &str) -> String {
    let mut out = String::with_capacity(text.len().min(MAX_QUOTE_CHARS * 2) + 2);
    out.push('"');
    let mut taken = 0usize;
    let mut chars = text.chars();
    for c in chars.by_ref() {
        if taken == MAX_QUOTE_CHARS {
            taken += 1;
            break;
        }
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c => push_escaped(&mut out, c),
        }
        taken += 1;
    }
    out.push('"');
    if taken > MAX_QUOTE_CHARS {
        let total = MAX_QUOTE_CHARS + 1 + chars.count();
        out.insert_str(out.len() - 1, "...");
        out.push_str(&format!(" (first {MAX_QUOTE_CHARS} of {total} characters)"));
    }
    out
}

/// [`quote`] for bytes that may not be UTF-8 (invalid sequences shown as U+FFFD). Converts only
/// the first bytes, so a 200 MiB field costs nothing.
pub fn quote_bytes(bytes: &[u8]) -> String {
    let head = &bytes[..bytes.len().min(MAX_QUOTE_CHARS * 4 + 4)];
    let text = String::from_utf8_lossy(head);
    let mut quoted = quote(&text);
    if head.len() < bytes.len() && !quoted.ends_with("characters)") {
        quoted.insert_str(quoted.len() - 1, "...");
    }
    if head.len() < bytes.len() {
        quoted.push_str(&format!(" ({} bytes in all)", bytes.len()));
    }
    quoted
}

/// Most characters of a list of names (a header's columns) in a message.
pub const MAX_LIST_CHARS: usize = 300;

/// Names (a header's columns) for a message, separated by `sep`: each escaped and at most 60
/// characters, the whole at most about [`MAX_LIST_CHARS`], then how many there were in all.
pub fn list<S: AsRef<str>>(items: &[S], sep: &str) -> String {
    let mut out = String::new();
    for (k, item) in items.iter().enumerate() {
        if out.len() >= MAX_LIST_CHARS {
            out.push_str(&format!("{sep}... ({} in all)", items.len()));
            return out;
        }
        if k > 0 {
            out.push_str(sep);
        }
        out.push_str(&bounded(item.as_ref(), 60));
    }
    out
}

/// A string for the terminal: control characters escaped (names from manifests, tracks and
/// files printed by `validate`, `profile`, the portfolio's progress lines).
pub fn terminal(text: &str) -> Cow<'_, str> {
    escape_controls(text)
}

/// `text` cut to at most `max_bytes` bytes on a character boundary (for an owned message part
/// before it is stored: a 200 MiB value never lives on in an error).
pub fn truncate_owned(mut text: String, max_bytes: usize) -> String {
    if text.len() > max_bytes {
        let mut end = max_bytes;
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        let total = text.len();
        text.truncate(end);
        text.push_str(&format!("... ({total} bytes in all)"));
    }
    text
}

/// Lower-case hex of bytes (the SHA-256 digests of inputs, run keys and report folders).
pub fn hex(bytes: &[u8]) -> String {
    use std::fmt::Write;
    let mut out = String::with_capacity(bytes.len() * 2);
    for b in bytes {
        let _ = write!(out, "{b:02x}");
    }
    out
}

/// The lines in first-seen order without repeats (warnings raised alike by several profiles
/// of one route are shown once, on stderr and on the page).
pub fn unique_lines(lines: &[String]) -> Vec<String> {
    let mut seen = std::collections::HashSet::new();
    lines.iter().filter(|l| seen.insert(l.trim().to_string())).cloned().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quotes_are_bounded_and_escaped() {
        assert_eq!(quote("speed"), "\"speed\"");
        assert_eq!(quote("a\"b\n"), "\"a\\\"b\\n\"");
        let long = "x".repeat(10_000);
        let q = quote(&long);
        assert!(q.len() < MAX_QUOTE_CHARS + 60, "{q}");
        assert!(q.ends_with("(first 200 of 10000 characters)"), "{q}");
        let nul = vec![0u8; 1 << 20];
        let q = quote_bytes(&nul);
        assert!(q.len() < 2000 && q.contains("1048576 bytes in all"), "{q}");
        assert!(!q.chars().any(char::is_control));
        assert_eq!(quote(&"y".repeat(MAX_QUOTE_CHARS)).len(), MAX_QUOTE_CHARS + 2);
    }

    #[test]
    fn bounded_keeps_short_text_and_cuts_long_text() {
        assert!(matches!(bounded("plain", 100), Cow::Borrowed(_)));
        assert_eq!(bounded("a\u{1b}b", 100), "a\\eb");
        let controls = "\u{1}".repeat(100_000);
        let cut = bounded(&controls, 500);
        assert!(cut.len() <= 500, "{}", cut.len());
        assert!(cut.ends_with("(100000 bytes in all)"), "{cut}");
        assert_eq!(truncate_owned("é".repeat(10), 5), "éé... (20 bytes in all)");
        assert_eq!(escape_controls("tab\there\u{7f}\u{85}"), "tab\\there\\u{7f}\\u{85}");
        let many: Vec<String> = (0..100_000).map(|k| format!("col{k}")).collect();
        let listed = list(&many, ",");
        assert!(listed.len() < MAX_LIST_CHARS + 80 && listed.ends_with("(100000 in all)"), "{listed}");
        assert_eq!(list(&["a", "b"], ", "), "a, b");
    }

    #[test]
    fn separators_and_bidirectional_controls_are_escaped() {
        assert_eq!(quote("a\u{2028}b\u{202e}c\u{2069}"), "\"a\\u{2028}b\\u{202e}c\\u{2069}\"");
        assert_eq!(escape_controls("x\u{2029}"), "x\\u{2029}");
        assert_eq!(bounded("\u{202a}", 100), "\\u{202a}");
        assert_eq!(escape_for_page("a\nb\u{1b}\u{0}\u{202e}"), "a\nb\\e\\u{0}\\u{202e}");
        assert!(matches!(escape_for_page("plain\ntext"), Cow::Borrowed(_)));
    }
}
