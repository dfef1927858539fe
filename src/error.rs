//! Error types shared by all stages, and their mapping to exit codes.
//!
//! Bad input (a malformed file, an unknown name, a value out of range) is an [`Error::Input`]
//! and exits 2 with one line naming the file, the line or field, and what was expected.
//! Everything else (a failed write, a drive the vehicle could not finish in a batch) exits 1.
//!
//! Messages quote input (paths, cell text, names): every control character in them (newline,
//! CR, ESC, ...) is escaped when the error is displayed ([`escape_controls`]), so a message is
//! always one line and never drives the terminal.

use std::path::Path;

/// Result alias for the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A user-supplied input is wrong: `source` names the file or flag, `location` the line,
    /// field or element, `expected` says what would have been accepted.
    #[error(
        "{}: {}{sep}{}",
        escape_controls(source_name),
        escape_controls(location),
        escape_controls(expected),
        sep = if location.is_empty() { "" } else { ": " }
    )]
    Input { source_name: String, location: String, expected: String },
    /// An output could not be written.
    #[error("{}: {}", escape_controls(path), escape_controls(message))]
    Output { path: String, message: String },
    /// A model could not run (inconsistent parameters detected only at run time).
    #[error("{}", escape_controls(.0))]
    Model(String),
}

/// `text` with every control character escaped (`\n`, `\r`, `\t`, `\e` for ESC, `\u{..}`
/// for the rest, C1 controls and DEL included), so that a message quoting input stays on one
/// line and cannot colour or move the terminal. Text without controls is borrowed unchanged.
pub fn escape_controls(text: &str) -> std::borrow::Cow<'_, str> {
    if !text.chars().any(char::is_control) {
        return std::borrow::Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        match c {
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            '\u{1b}' => out.push_str("\\e"),
            c if c.is_control() => out.push_str(&format!("\\u{{{:x}}}", c as u32)),
            c => out.push(c),
        }
    }
    std::borrow::Cow::Owned(out)
}

/// A number for a message: finite values as Rust prints them, anything else in words (a
/// message never shows `NaN` or `inf`).
pub fn number_text(value: f64) -> String {
    if value.is_finite() && value.abs() >= 1e15 {
        // A hostile value stays readable in a one-line message (`2.8e302`, not 300 digits).
        format!("{value:.3e}")
    } else if value.is_finite() {
        format!("{value}")
    } else if value.is_nan() {
        "not a number".to_string()
    } else if value > 0.0 {
        "too large to represent".to_string()
    } else {
        "too small to represent".to_string()
    }
}

impl Error {
    /// Bad input in `source` (a file path or a flag such as `--vehicle`).
    pub fn input(source: impl AsRef<str>, location: impl Into<String>, expected: impl Into<String>) -> Self {
        Error::Input { source_name: source.as_ref().to_string(), location: location.into(), expected: expected.into() }
    }

    /// Bad input in the file at `path`.
    pub fn input_file(path: &Path, location: impl Into<String>, expected: impl Into<String>) -> Self {
        Self::input(path.display().to_string(), location, expected)
    }

    /// Failure writing `path`.
    pub fn output(path: &Path, message: impl std::fmt::Display) -> Self {
        Error::Output { path: path.display().to_string(), message: message.to_string() }
    }

    /// The process exit code this error maps to (2 for bad input, 1 otherwise).
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Input { .. } => 2,
            Error::Output { .. } | Error::Model(_) => 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_escape_control_characters() {
        let err = Error::input("a\nb.csv", "line 2", "x = \"\u{1b}[31mred\r\": expected a number");
        let text = err.to_string();
        assert!(!text.chars().any(char::is_control), "{text:?}");
        assert_eq!(text, "a\\nb.csv: line 2: x = \"\\e[31mred\\r\": expected a number");
        assert_eq!(escape_controls("tab\there\u{7f}\u{85}"), "tab\\there\\u{7f}\\u{85}");
        assert!(matches!(escape_controls("plain"), std::borrow::Cow::Borrowed(_)));
        assert_eq!(number_text(f64::NAN), "not a number");
        assert_eq!(number_text(1.5), "1.5");
        assert_eq!(number_text(1e12), "1000000000000");
        assert_eq!(number_text(2.7777e302), "2.778e302");
    }
}
