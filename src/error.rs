//! Error types shared by all stages, and their mapping to exit codes.
//!
//! Bad input (a malformed file, an unknown name, a value out of range) is an [`Error::Input`]
//! and exits 2 with one line naming the file, the line or field, and what was expected.
//! An output that could not be written (disk full, read-only file system, permission) is an
//! [`Error::Output`] and exits 3 ([`EXIT_OUTPUT`]): nothing of the run is published (a
//! scheduler must not treat it as "complete, some routes failed"). Everything else (a drive
//! the vehicle could not finish in a batch) exits 1.
//!
//! Messages quote input (paths, cell text, names): every control character in them (newline,
//! CR, ESC, ...) is escaped when the error is displayed ([`crate::text::escape_controls`]), so a message is
//! always one line and never drives the terminal.

use std::path::Path;

/// Exit code of a run whose output could not be written (the previous output is kept).
pub const EXIT_OUTPUT: u8 = 3;

/// Result alias for the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A user-supplied input is wrong: `source` names the file or flag, `location` the line,
    /// field or element, `expected` says what would have been accepted.
    #[error(
        "{}: {}{sep}{}",
        bounded(source_name, MAX_SOURCE_BYTES),
        bounded(location, MAX_LOCATION_BYTES),
        bounded(expected, MAX_EXPECTED_BYTES),
        sep = if location.is_empty() { "" } else { ": " }
    )]
    Input { source_name: String, location: String, expected: String },
    /// An output could not be written (disk full, read-only, permission): exit 3, nothing of
    /// the run is published.
    #[error("{}: {}", bounded(path, MAX_SOURCE_BYTES), bounded(message, MAX_EXPECTED_BYTES))]
    Output { path: String, message: String },
    /// A model could not run (inconsistent parameters detected only at run time).
    #[error("{}", bounded(.0, MAX_EXPECTED_BYTES))]
    Model(String),
}

use crate::text::{bounded, truncate_owned};

/// Longest source name, location and expectation of a message, bytes (together within
/// [`crate::text::MAX_MESSAGE_BYTES`]).
pub const MAX_SOURCE_BYTES: usize = 240;
pub const MAX_LOCATION_BYTES: usize = 160;
pub const MAX_EXPECTED_BYTES: usize = 560;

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
        // Owned parts are cut before they are stored: a 200 MiB header never lives on in an error.
        Error::Input {
            source_name: truncate_owned(source.as_ref().chars().take(MAX_SOURCE_BYTES).collect(), MAX_SOURCE_BYTES),
            location: truncate_owned(location.into(), MAX_LOCATION_BYTES * 2),
            expected: truncate_owned(expected.into(), MAX_EXPECTED_BYTES * 2),
        }
    }

    /// Bad input in the file at `path`.
    pub fn input_file(path: &Path, location: impl Into<String>, expected: impl Into<String>) -> Self {
        Self::input(path.display().to_string(), location, expected)
    }

    /// Failure writing `path`.
    pub fn output(path: &Path, message: impl std::fmt::Display) -> Self {
        Error::Output {
            path: truncate_owned(path.display().to_string(), MAX_SOURCE_BYTES * 2),
            message: truncate_owned(message.to_string(), MAX_EXPECTED_BYTES * 2),
        }
    }

    /// The process exit code this error maps to: 2 for bad input, 3 when an output could not
    /// be written ([`EXIT_OUTPUT`]), 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Input { .. } => 2,
            Error::Output { .. } => EXIT_OUTPUT,
            Error::Model(_) => 1,
        }
    }
}

/// Turns a TOML/serde error into a one-line input error with the line number.
pub fn toml_error(source: &str, text: &str, err: &toml::de::Error) -> Error {
    let location = match err.span() {
        Some(span) => format!("line {}", text[..span.start.min(text.len())].matches('\n').count() + 1),
        None => String::new(),
    };
    // The toml crate's message can quote a whole value (a 20 MiB string): bounded here.
    let message = bounded(err.message().trim(), 400).into_owned();
    Error::input(source, location, message)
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
        assert!(matches!(crate::text::escape_controls("plain"), std::borrow::Cow::Borrowed(_)));
        assert_eq!(number_text(f64::NAN), "not a number");
        assert_eq!(number_text(1.5), "1.5");
        assert_eq!(number_text(1e12), "1000000000000");
        assert_eq!(number_text(2.7777e302), "2.778e302");
    }

    #[test]
    fn messages_are_bounded_whatever_the_parts() {
        let huge = "\0".repeat(10 << 20);
        let err = Error::input(&huge, huge.clone(), huge.clone());
        let text = err.to_string();
        assert!(text.len() <= crate::text::MAX_MESSAGE_BYTES, "{}", text.len());
        assert!(Error::output(Path::new("x"), "disk full").exit_code() == 3);
    }
}
