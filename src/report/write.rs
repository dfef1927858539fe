//! Writing a report folder atomically, and safe folder names.
//!
//! All files go into a fresh temporary folder beside the target (`.<name>.tmp-HOST-PID-XXXX`);
//! only when every file is written and synced is the new folder swapped into place in one step
//! ([`crate::output::replace_dir`]: `renameat2(RENAME_EXCHANGE)` on Linux, a documented
//! two-rename fallback elsewhere), so the report folder exists, whole, at every instant. A
//! failure at any point before the swap leaves the previous report untouched (the temporary
//! folder is removed); leftovers of a killed run are removed by the next one. A report folder
//! that is a symbolic link is followed: its target is replaced, the link stays.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Longest folder name kept, in bytes.
pub const MAX_NAME_LEN: usize = 80;

/// Turns a route name or file stem into a folder name that stays inside the output folder:
/// ASCII letters, digits, `.`, `_` and `-` only (everything else becomes `-`, runs collapse),
/// lowercase, no leading dots or dashes (so never `.`, `..` or a hidden folder), at most
/// [`MAX_NAME_LEN`] bytes, Windows device names prefixed; `route` when nothing is left.
pub fn sanitize_name(raw: &str) -> String {
    let mut out = String::with_capacity(raw.len().min(MAX_NAME_LEN));
    for c in raw.chars() {
        let c = c.to_ascii_lowercase();
        let keep = c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-');
        let c = if keep { c } else { '-' };
        if c == '-' && out.ends_with('-') {
            continue;
        }
        out.push(c);
    }
    let trimmed = out.trim_start_matches(['.', '-']).trim_end_matches(['-', '.']);
    let mut name: String = trimmed.chars().take(MAX_NAME_LEN).collect();
    while name.ends_with(['-', '.']) {
        name.pop();
    }
    if name.is_empty() {
        return "route".to_string();
    }
    let stem = name.split('.').next().unwrap_or("");
    const DEVICES: [&str; 6] = ["con", "prn", "aux", "nul", "com1", "lpt1"];
    if DEVICES.contains(&stem) {
        name = format!("route-{name}");
    }
    name
}

/// Writes `files` (plain file names, no separators) as the folder `out_dir/name`, replacing a
/// previous report of that name only once the new one is complete. Returns the folder path.
pub fn write_report_dir(out_dir: &Path, name: &str, files: &[(&str, &[u8])]) -> Result<PathBuf> {
    if name != sanitize_name(name) {
        return Err(Error::output(&out_dir.join(name), "report folder name is not sanitised"));
    }
    std::fs::create_dir_all(out_dir)
        .map_err(|err| Error::output(out_dir, format!("cannot create the output folder ({err})")))?;
    let target = crate::output::resolve_target(&out_dir.join(name))
        .map_err(|err| Error::output(&out_dir.join(name), format!("cannot follow the link ({err})")))?;
    let temp = crate::output::temp_dir_beside(&target)?;
    for (file_name, bytes) in files {
        if file_name.is_empty() || file_name.contains(['/', '\\']) || file_name.starts_with('.') {
            return Err(Error::output(&target, format!("invalid report file name {file_name:?}")));
        }
        let path = temp.path().join(file_name);
        let write = || -> std::io::Result<()> {
            let mut file = std::fs::File::create(&path)?;
            file.write_all(bytes)?;
            file.sync_all()
        };
        write().map_err(|err| {
            Error::output(&target.join(file_name), format!("cannot write ({err}); the previous report is unchanged"))
        })?;
    }
    let temp_path = temp.keep();
    if let Err(err) = crate::output::replace_dir(&temp_path, &target) {
        let _ = std::fs::remove_dir_all(&temp_path);
        return Err(Error::output(
            &target,
            format!("cannot put the new report in place ({err}); the previous report is kept"),
        ));
    }
    Ok(out_dir.join(name))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_stay_inside_the_output_folder() {
        for (raw, expected) in [
            ("nagoya", "nagoya"),
            ("Nagoya Castle loop", "nagoya-castle-loop"),
            ("../../etc/passwd", "etc-passwd"),
            ("..", "route"),
            (".hidden", "hidden"),
            ("a/b\\c", "a-b-c"),
            ("<script>alert(1)</script>", "script-alert-1-script"),
            ("名古屋", "route"),
            ("CON", "route-con"),
            ("", "route"),
        ] {
            assert_eq!(sanitize_name(raw), expected, "{raw}");
        }
        let long = "x".repeat(500);
        assert_eq!(sanitize_name(&long).len(), MAX_NAME_LEN);
        assert_eq!(sanitize_name(&sanitize_name("a b..c")), sanitize_name("a b..c"));
    }

    #[test]
    fn replaces_whole_folder_and_leaves_no_temporaries() {
        let dir = tempfile::tempdir().unwrap();
        let first = write_report_dir(dir.path(), "r", &[("index.html", b"one"), ("extra.csv", b"x")]).unwrap();
        write_report_dir(dir.path(), "r", &[("index.html", b"two")]).unwrap();
        assert_eq!(std::fs::read(first.join("index.html")).unwrap(), b"two");
        assert!(!first.join("extra.csv").exists(), "no mix of old and new files");
        let entries: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(entries, vec![std::ffi::OsString::from("r")]);
    }

    #[test]
    fn failure_midway_keeps_the_previous_report() {
        let dir = tempfile::tempdir().unwrap();
        write_report_dir(dir.path(), "r", &[("index.html", b"good")]).unwrap();
        // The second file's name is too long for any file system: the write fails after the
        // first file went into the temporary folder.
        let too_long = "n".repeat(300);
        let err = write_report_dir(dir.path(), "r", &[("index.html", b"new"), (too_long.as_str(), b"x")]).unwrap_err();
        assert!(err.to_string().contains("previous report is unchanged"), "{err}");
        assert_eq!(std::fs::read(dir.path().join("r/index.html")).unwrap(), b"good");
        let entries: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(entries.len(), 1, "{entries:?}");
        assert!(write_report_dir(dir.path(), "../x", &[]).is_err());
    }

    #[cfg(unix)]
    #[test]
    fn a_linked_report_folder_keeps_its_link() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("night-1")).unwrap();
        std::os::unix::fs::symlink("night-1", dir.path().join("last")).unwrap();
        write_report_dir(dir.path(), "last", &[("index.html", b"new")]).unwrap();
        assert!(std::fs::symlink_metadata(dir.path().join("last")).unwrap().file_type().is_symlink());
        assert_eq!(std::fs::read(dir.path().join("night-1/index.html")).unwrap(), b"new");
    }
}
