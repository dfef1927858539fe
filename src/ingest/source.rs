//! The provenance of an input file: its path, SHA-256 and size, recorded in every result row
//! and report.

use std::path::Path;

use serde::Serialize;
use sha2::{Digest, Sha256};

use crate::error::Result;

/// An input file and its hash.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SourceFile {
    pub path: String,
    pub sha256: String,
    pub size_bytes: u64,
}

impl SourceFile {
    /// Hashes a file (SHA-256 of its bytes).
    /// Streams the file through the hash (inputs can be gigabytes: never held whole).
    pub fn read(path: &Path) -> Result<SourceFile> {
        use std::io::Read as _;
        let mut file = crate::input_file::open_streamed(path)?;
        let mut hasher = Sha256::new();
        let mut buffer = vec![0u8; 1 << 16];
        let mut size_bytes = 0u64;
        loop {
            let n = file
                .read(&mut buffer)
                .map_err(|err| crate::error::Error::input_file(path, "", format!("cannot read file ({err})")))?;
            if n == 0 {
                break;
            }
            hasher.update(&buffer[..n]);
            size_bytes += n as u64;
        }
        let sha256 = crate::text::hex(&hasher.finalize());
        Ok(SourceFile { path: path.display().to_string(), sha256, size_bytes })
    }

    pub fn from_bytes(path: &str, bytes: &[u8]) -> SourceFile {
        let sha256 = crate::text::hex(&Sha256::digest(bytes));
        SourceFile { path: path.to_string(), sha256, size_bytes: bytes.len() as u64 }
    }
}
