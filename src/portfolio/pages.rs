//! A route's report folder as a proven set of files: `routes/<route>/SHA256SUMS` records the
//! SHA-256 of every file of the folder (the `sha256sum` format, so `sha256sum -c SHA256SUMS`
//! checks it by hand), written when the pages are rendered.
//!
//! A folder is taken from elsewhere (a previous output being reused, a shard being merged) only
//! through [`copy_verified`]: the folder must hold exactly the recorded files, real folders and
//! regular files only (no symbolic link, device, FIFO or socket; nothing followed out of the
//! tree; at most [`MAX_DEPTH`] levels), each file is copied (never hard-linked: the published
//! output shares no inode with its source) while it is hashed, and a file whose bytes differ
//! from the record is refused. A refusal is [`CopyError::Invalid`] (reuse recomputes the
//! route, merge refuses the shard); a failed write is [`CopyError::Write`] (exit 3).

use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use crate::error::{Error, Result};
use crate::text::hex;

/// The record of a route folder's files.
pub const SUMS_FILE: &str = "SHA256SUMS";

/// Deepest folder nesting of a route folder (a page per scenario is one level down).
pub const MAX_DEPTH: usize = 4;

/// Most files in one route folder (a page per scenario: four files each).
pub const MAX_FILES: usize = 4096;

/// Why a folder was not taken.
#[derive(Debug)]
pub enum CopyError {
    /// The source folder is not what its record says (missing, changed, extra or special files).
    Invalid(String),
    /// The copy could not be written.
    Write(Error),
}

/// The files under `dir` (relative paths with `/`), refusing anything but folders and regular
/// files.
fn list_files(dir: &Path) -> std::result::Result<Vec<String>, String> {
    let meta = std::fs::symlink_metadata(dir).map_err(|err| format!("{}: missing ({err})", dir.display()))?;
    if !meta.file_type().is_dir() {
        return Err(format!("{}: {}, not a folder", dir.display(), crate::input_file::file_kind(&meta)));
    }
    let mut files = Vec::new();
    list_into(dir, "", 0, &mut files)?;
    files.sort();
    Ok(files)
}

fn list_into(dir: &Path, prefix: &str, depth: usize, files: &mut Vec<String>) -> std::result::Result<(), String> {
    if depth > MAX_DEPTH {
        return Err(format!("{}: folders nested deeper than {MAX_DEPTH} levels", dir.display()));
    }
    let entries = std::fs::read_dir(dir).map_err(|err| format!("{}: {err}", dir.display()))?;
    for entry in entries {
        let entry = entry.map_err(|err| format!("{}: {err}", dir.display()))?;
        let Some(name) = entry.file_name().to_str().map(str::to_string) else {
            return Err(format!("{}: a file name that is not UTF-8", dir.display()));
        };
        let path = entry.path();
        let meta = std::fs::symlink_metadata(&path).map_err(|err| format!("{}: {err}", path.display()))?;
        let relative = format!("{prefix}{name}");
        if meta.file_type().is_dir() {
            list_into(&path, &format!("{relative}/"), depth + 1, files)?;
        } else if meta.file_type().is_file() {
            files.push(relative);
        } else {
            return Err(format!(
                "{}: {} (only folders and regular files are taken)",
                path.display(),
                crate::input_file::file_kind(&meta)
            ));
        }
        if files.len() > MAX_FILES {
            return Err(format!("{}: more than {MAX_FILES} files", dir.display()));
        }
    }
    Ok(())
}

/// SHA-256 of a file's bytes.
fn file_sha256(path: &Path) -> std::io::Result<String> {
    let mut file = std::fs::File::open(path)?;
    let mut hasher = Sha256::new();
    std::io::copy(&mut file, &mut hasher)?;
    Ok(hex(&hasher.finalize()))
}

/// Writes `dir/SHA256SUMS` for every file under `dir` (after its pages are rendered).
pub fn record(dir: &Path) -> Result<()> {
    let files = list_files(dir).map_err(|err| Error::output(dir, err))?;
    let mut text = String::new();
    for file in files.iter().filter(|f| f.as_str() != SUMS_FILE) {
        let sum = file_sha256(&dir.join(file)).map_err(|err| Error::output(&dir.join(file), err))?;
        text.push_str(&format!("{sum}  {file}\n"));
    }
    crate::output::write_atomic(&dir.join(SUMS_FILE), text.as_bytes())
}

/// The record of `dir`: relative path -> SHA-256.
fn read_record(dir: &Path) -> std::result::Result<BTreeMap<String, String>, String> {
    let path = dir.join(SUMS_FILE);
    let text = crate::input_file::read_input_text(&path).map_err(|err| err.to_string())?;
    let mut sums = BTreeMap::new();
    for (n, line) in text.lines().enumerate() {
        let bad = || format!("{}: line {}: a line \"SHA256  PATH\" as sha256sum writes it", path.display(), n + 1);
        let (sum, file) = line.split_once("  ").ok_or_else(bad)?;
        let plain = !file.is_empty()
            && file.split('/').all(|p| !p.is_empty() && p != "." && p != ".." && !p.contains(['\\', ':']));
        if sum.len() != 64 || !sum.bytes().all(|b| b.is_ascii_hexdigit()) || !plain || file == SUMS_FILE {
            return Err(bad());
        }
        sums.insert(file.to_string(), sum.to_ascii_lowercase());
    }
    Ok(sums)
}

/// Copies the route folder `from` to `to` if it holds exactly its recorded files, each with
/// its recorded hash, and every page of `pages` (paths relative to `from`) is one of them.
/// Returns the files copied. `to` is left out (removed) when the folder is refused.
pub fn copy_verified(from: &Path, to: &Path, pages: &[&str]) -> std::result::Result<Vec<String>, CopyError> {
    // The listing first: it refuses links and special files before anything is read.
    let mut present = list_files(from).map_err(CopyError::Invalid)?;
    let sums = read_record(from).map_err(CopyError::Invalid)?;
    present.retain(|f| f != SUMS_FILE);
    let recorded: Vec<&String> = sums.keys().collect();
    if present.iter().collect::<Vec<_>>() != recorded {
        let missing: Vec<&str> = sums.keys().filter(|f| !present.contains(f)).map(String::as_str).take(3).collect();
        let extra: Vec<&str> = present.iter().filter(|f| !sums.contains_key(*f)).map(String::as_str).take(3).collect();
        return Err(CopyError::Invalid(format!(
            "{}: the files do not match {SUMS_FILE} (missing: {}; not recorded: {})",
            from.display(),
            if missing.is_empty() { "none".to_string() } else { missing.join(", ") },
            if extra.is_empty() { "none".to_string() } else { extra.join(", ") },
        )));
    }
    if let Some(page) = pages.iter().find(|p| !sums.contains_key(**p)) {
        return Err(CopyError::Invalid(format!("{}: the report page {page} is missing", from.display())));
    }
    let copied = copy_all(from, to, &sums);
    if copied.is_err() {
        let _ = std::fs::remove_dir_all(to);
    }
    copied?;
    Ok(sums.into_keys().collect())
}

fn copy_all(from: &Path, to: &Path, sums: &BTreeMap<String, String>) -> std::result::Result<(), CopyError> {
    for (file, sum) in sums {
        copy_checked(&from.join(file), &to.join(file), sum)?;
    }
    let record = std::fs::read(from.join(SUMS_FILE)).map_err(|err| CopyError::Invalid(err.to_string()))?;
    let target = to.join(SUMS_FILE);
    std::fs::write(&target, record).map_err(|err| CopyError::Write(Error::output(&target, err)))
}

/// Copies one regular file (checked on the opened file, so a swap for a link or device after
/// the listing is caught), hashing it on the way; refuses it if the hash differs.
fn copy_checked(source: &Path, target: &Path, sum: &str) -> std::result::Result<(), CopyError> {
    let invalid = |err: std::io::Error| CopyError::Invalid(format!("{}: {err}", source.display()));
    let write = |err: std::io::Error| CopyError::Write(Error::output(target, err));
    let mut file = std::fs::File::open(source).map_err(invalid)?;
    let meta = file.metadata().map_err(invalid)?;
    if !meta.is_file() {
        return Err(CopyError::Invalid(format!("{}: not a regular file", source.display())));
    }
    if let Some(parent) = target.parent() {
        std::fs::create_dir_all(parent).map_err(write)?;
    }
    let mut out = std::fs::File::create(target).map_err(write)?;
    let mut hasher = Sha256::new();
    let mut buffer = vec![0u8; 64 * 1024];
    loop {
        let n = file.read(&mut buffer).map_err(invalid)?;
        if n == 0 {
            break;
        }
        hasher.update(&buffer[..n]);
        out.write_all(&buffer[..n]).map_err(write)?;
    }
    out.sync_all().map_err(write)?;
    if hex(&hasher.finalize()) != sum {
        return Err(CopyError::Invalid(format!("{}: its bytes differ from {SUMS_FILE}", source.display())));
    }
    Ok(())
}

/// The route folder of `folder` inside an output folder.
pub fn route_dir(output: &Path, folder: &str) -> PathBuf {
    output.join("routes").join(folder)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_recorded_unchanged_files_are_copied() {
        let dir = tempfile::tempdir().unwrap();
        let from = dir.path().join("from");
        std::fs::create_dir_all(from.join("01-a")).unwrap();
        std::fs::write(from.join("index.html"), b"page").unwrap();
        std::fs::write(from.join("01-a/index.html"), b"page a").unwrap();
        record(&from).unwrap();
        let copied = copy_verified(&from, &dir.path().join("to"), &["index.html"]).unwrap();
        assert_eq!(copied, vec!["01-a/index.html".to_string(), "index.html".to_string()]);
        assert_eq!(std::fs::read(dir.path().join("to/01-a/index.html")).unwrap(), b"page a");
        #[cfg(unix)]
        {
            use std::os::unix::fs::MetadataExt;
            assert_eq!(std::fs::metadata(dir.path().join("to/index.html")).unwrap().nlink(), 1, "a copy");
        }
        let refused = |to: &str| match copy_verified(&from, &dir.path().join(to), &["index.html"]) {
            Err(CopyError::Invalid(text)) => text,
            other => panic!("{other:?}"),
        };
        std::fs::write(from.join("index.html"), b"edited").unwrap();
        assert!(refused("t1").contains("differ"));
        assert!(!dir.path().join("t1").exists());
        std::fs::remove_file(from.join("index.html")).unwrap();
        assert!(refused("t2").contains("missing: index.html"));
        record(&from).unwrap();
        assert!(refused("t3").contains("page index.html is missing"));
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink("/etc/passwd", from.join("index.html")).unwrap();
            assert!(refused("t4").contains("symbolic link"));
        }
    }
}
