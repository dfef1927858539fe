//! Error types shared by all stages, and their mapping to exit codes.
//!
//! Bad input (a malformed file, an unknown name, a value out of range) is an [`Error::Input`]
//! and exits 2 with one line naming the file, the line or field, and what was expected.
//! Everything else (a failed write, a drive the vehicle could not finish in a batch) exits 1.

use std::path::Path;

/// Result alias for the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A user-supplied input is wrong: `source` names the file or flag, `location` the line,
    /// field or element, `expected` says what would have been accepted.
    #[error("{source_name}: {location}{sep}{expected}", sep = if location.is_empty() { "" } else { ": " })]
    Input { source_name: String, location: String, expected: String },
    /// An output could not be written.
    #[error("{path}: {message}")]
    Output { path: String, message: String },
    /// A model could not run (inconsistent parameters detected only at run time).
    #[error("{0}")]
    Model(String),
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

/// Reads a whole input file, mapping I/O failures to an input error naming the file.
pub fn read_input_file(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|err| Error::input_file(path, "", format!("cannot read file ({err})")))
}

/// Reads a whole input file as UTF-8 text (a leading byte-order mark is dropped).
pub fn read_input_text(path: &Path) -> Result<String> {
    let bytes = read_input_file(path)?;
    let text = String::from_utf8(bytes).map_err(|err| {
        Error::input_file(path, format!("byte {}", err.utf8_error().valid_up_to()), "valid UTF-8 text")
    })?;
    Ok(text.strip_prefix('\u{feff}').map(str::to_string).unwrap_or(text))
}
