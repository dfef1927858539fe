//! Atomic output: every file is written to a temporary name beside its target and renamed into
//! place, so a failed run never leaves a half-written file; every output folder (a report, a
//! portfolio) is built in a temporary sibling and swapped into place so that the folder exists,
//! complete, at every instant.
//!
//! Folder replacement ([`replace_dir`]): on Linux one `renameat2(RENAME_EXCHANGE)` swaps the new
//! folder with the old one (the old one then sits under the temporary name and is removed). Where
//! the exchange is not available (another OS, or a file system that refuses it with `EINVAL` /
//! `ENOSYS` / `EOPNOTSUPP`), the fallback is two renames: old -> `.NAME.old-HOST-PID-N`, new ->
//! `NAME`; a run killed between the two leaves the old folder under that name, and the next run
//! that writes `NAME` ([`clean_stale`]) renames it back before anything else.
//!
//! Temporary names carry the host and process id (`.NAME.tmp-HOST-PID-XXXXXX`,
//! `.NAME.old-HOST-PID-N`), so a later run can tell a leftover of a killed run (same host, the
//! process is gone; or older than [`STALE_FOREIGN_AGE`]) from the work of a live one, and removes
//! it. A target that is a symbolic link is followed: the link's target is replaced and the link
//! stays ([`resolve_target`]).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::error::{Error, Result};

/// Writes `bytes` to `path` atomically (temp file in the same folder, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |file| file.write_all(bytes).map_err(|err| Error::output(path, err)))
}

/// [`write_atomic`] for content produced while `fill` runs (a trace written as the run goes):
/// `fill` writes into the temporary file `.NAME.tmp-HOST-PID-XXXXXX` beside `path`; when it
/// fails, the temporary file is removed and `path` is untouched. A killed run's leftover (a
/// half-written trace can be gigabytes) is removed by the next write of the same name
/// ([`clean_stale`]).
pub fn write_atomic_with<T>(path: &Path, fill: impl FnOnce(&mut std::fs::File) -> Result<T>) -> Result<T> {
    let (dir, name) = parent_and_name(path);
    std::fs::create_dir_all(&dir).map_err(|err| Error::output(&dir, err))?;
    if !inside_staging(&dir) {
        clean_stale(&dir, &name);
    }
    let mut file = tempfile::Builder::new()
        .prefix(&sibling_prefix(&name, "tmp"))
        .tempfile_in(&dir)
        .map_err(|err| Error::output(path, err))?;
    let value = fill(file.as_file_mut())?;
    // Temp files are created private (0600); a result file is an ordinary file (0644).
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        file.as_file()
            .set_permissions(std::fs::Permissions::from_mode(0o644))
            .map_err(|err| Error::output(path, err))?;
    }
    file.as_file().sync_all().map_err(|err| Error::output(path, err))?;
    file.persist(path).map_err(|err| Error::output(path, err.error))?;
    Ok(value)
}

/// Age after which a leftover temporary folder of another host (or of an older naming) counts
/// as stale: 24 hours.
pub const STALE_FOREIGN_AGE: Duration = Duration::from_secs(24 * 3600);

/// This machine's name as used in temporary folder names (letters, digits and `-` only).
fn host_name() -> String {
    let raw = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_default();
    let clean: String =
        raw.trim().chars().map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_lowercase() } else { '-' }).collect();
    if clean.is_empty() { "host".to_string() } else { clean.chars().take(40).collect() }
}

/// `.NAME.TAG-HOST-PID-`: the prefix of this process's temporary siblings of `NAME`.
fn sibling_prefix(name: &str, tag: &str) -> String {
    format!(".{name}.{tag}-{}-{}-", host_name(), std::process::id())
}

/// The path that replacing `target` writes: `target` itself, or, when it is a symbolic link
/// (say `reports/last -> 2026-12-14`), the folder it points to, so that the link survives. A
/// dangling link resolves to where it points (created by the replace).
pub fn resolve_target(target: &Path) -> std::io::Result<PathBuf> {
    let mut current = target.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&current) {
            Ok(meta) if meta.file_type().is_symlink() => {
                let link = std::fs::read_link(&current)?;
                current = match current.parent() {
                    Some(parent) if link.is_relative() => parent.join(link),
                    _ => link,
                };
            }
            _ => return Ok(current),
        }
    }
    Err(std::io::Error::other("too many levels of symbolic links"))
}

/// A fresh temporary folder beside `target` (`.NAME.tmp-HOST-PID-XXXXXX`), after removing the
/// stale leftovers of earlier runs ([`clean_stale`]).
pub fn temp_dir_beside(target: &Path) -> Result<tempfile::TempDir> {
    let (parent, name) = parent_and_name(target);
    std::fs::create_dir_all(&parent).map_err(|err| Error::output(&parent, err))?;
    if !inside_staging(&parent) {
        clean_stale(&parent, &name);
    }
    tempfile::Builder::new()
        .prefix(&sibling_prefix(&name, "tmp"))
        .tempdir_in(&parent)
        .map_err(|err| Error::output(target, format!("cannot create a temporary folder ({err})")))
}

/// Whether `folder` lies inside a folder that is itself being staged (a portfolio's route
/// reports): nothing stale can be there, so the scan is skipped (it would cost O(routes) per
/// route).
fn inside_staging(folder: &Path) -> bool {
    folder
        .components()
        .any(|c| c.as_os_str().to_str().is_some_and(|text| text.starts_with('.') && text.contains(".tmp-")))
}

fn parent_and_name(target: &Path) -> (PathBuf, String) {
    let parent = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "output".into());
    (parent, name)
}

/// Puts the complete folder `staged` in place of `target` so that `target` is a whole folder
/// at every instant (see the module documentation for the exchange and its fallback). `staged`
/// must be a sibling of `target` (same file system). The previous contents are removed.
pub fn replace_dir(staged: &Path, target: &Path) -> std::io::Result<()> {
    if std::fs::symlink_metadata(target).is_err() {
        return std::fs::rename(staged, target);
    }
    #[cfg(target_os = "linux")]
    {
        use rustix::fs::{CWD, RenameFlags, renameat_with};
        match renameat_with(CWD, staged, CWD, target, RenameFlags::EXCHANGE) {
            Ok(()) => {
                // `staged` now holds the previous folder, under our temporary name: a kill
                // before it is gone leaves a leftover that the next run removes.
                remove_path(staged);
                return Ok(());
            }
            Err(err)
                if [rustix::io::Errno::INVAL, rustix::io::Errno::NOSYS, rustix::io::Errno::OPNOTSUPP]
                    .contains(&err) => {}
            Err(err) => return Err(err.into()),
        }
    }
    replace_by_two_renames(staged, target)
}

/// The fallback: old folder aside under `.NAME.old-HOST-PID-N`, new one in, old one removed;
/// restored by [`clean_stale`] if the process dies in between.
pub fn replace_by_two_renames(staged: &Path, target: &Path) -> std::io::Result<()> {
    let (parent, name) = parent_and_name(target);
    let prefix = sibling_prefix(&name, "old");
    let mut idx = 0u32;
    let aside = loop {
        let candidate = parent.join(format!("{prefix}{idx}"));
        if std::fs::symlink_metadata(&candidate).is_err() {
            break candidate;
        }
        idx += 1;
    };
    std::fs::rename(target, &aside)?;
    if let Err(err) = std::fs::rename(staged, target) {
        let _ = std::fs::rename(&aside, target);
        return Err(err);
    }
    remove_path(&aside);
    Ok(())
}

fn remove_path(path: &Path) {
    let removed = match std::fs::symlink_metadata(path) {
        Ok(meta) if meta.is_dir() => std::fs::remove_dir_all(path),
        Ok(_) => std::fs::remove_file(path),
        Err(_) => Ok(()),
    };
    if let Err(err) = removed {
        // The new output is in place; a leftover old copy is only clutter, removed next time.
        eprintln!(
            "warning: {}: cannot remove the previous output ({err})",
            crate::text::escape_controls(&path.display().to_string())
        );
    }
}

/// Whether the leftover `entry_name` (a sibling of `NAME`, tag `tmp` or `old`) belongs to no
/// live run: ours (same host) with its process gone, or older than [`STALE_FOREIGN_AGE`].
fn is_stale(rest: &str, meta: &std::fs::Metadata, host: &str) -> bool {
    let old_enough = meta.modified().ok().and_then(|m| m.elapsed().ok()).is_some_and(|age| age >= STALE_FOREIGN_AGE);
    // rest = HOST-PID-XXXX; the host may itself contain dashes.
    if let Some(after_host) = rest.strip_prefix(host).and_then(|r| r.strip_prefix('-'))
        && let Some(pid) = after_host.split('-').next().and_then(|p| p.parse::<u32>().ok())
    {
        if pid == std::process::id() {
            return false;
        }
        if Path::new("/proc/self").exists() {
            return !Path::new("/proc").join(pid.to_string()).exists();
        }
    }
    old_enough
}

/// Removes stale temporary siblings of `parent/NAME` left by killed runs
/// (`.NAME.tmp-*`, `.NAME.old-*`; see [`is_stale`]), first putting a stale `.NAME.old-*` back
/// as `NAME` when `NAME` is missing (a fallback replace killed between its two renames).
/// Best effort: anything it cannot remove stays for the next run.
pub fn clean_stale(parent: &Path, name: &str) {
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    let host = host_name();
    let tmp = format!(".{name}.tmp-");
    let old = format!(".{name}.old-");
    let mut stale_old: Vec<(std::time::SystemTime, PathBuf)> = Vec::new();
    let mut stale_tmp: Vec<PathBuf> = Vec::new();
    for entry in entries.flatten() {
        let file_name = entry.file_name();
        let Some(text) = file_name.to_str() else { continue };
        let (is_old, rest) = if let Some(rest) = text.strip_prefix(&old) {
            (true, rest)
        } else if let Some(rest) = text.strip_prefix(&tmp) {
            (false, rest)
        } else {
            continue;
        };
        let Ok(meta) = std::fs::symlink_metadata(entry.path()) else { continue };
        if !is_stale(rest, &meta, &host) {
            continue;
        }
        if is_old {
            stale_old.push((meta.modified().unwrap_or(std::time::UNIX_EPOCH), entry.path()));
        } else {
            stale_tmp.push(entry.path());
        }
    }
    let target = parent.join(name);
    if std::fs::symlink_metadata(&target).is_err() {
        stale_old.sort();
        if let Some((_, newest)) = stale_old.pop()
            && std::fs::rename(&newest, &target).is_ok()
        {
            eprintln!(
                "warning: {}: restored the previous output left aside by an interrupted run",
                crate::text::escape_controls(&target.display().to_string())
            );
        }
    }
    for (_, path) in stale_old {
        remove_path(&path);
    }
    for path in stale_tmp {
        remove_path(&path);
    }
}

/// The time of a run for report headers and run metadata (RFC 3339, UTC, whole seconds).
pub fn now_rfc3339() -> String {
    let now = time::OffsetDateTime::now_utc();
    let now = now.replace_nanosecond(0).unwrap_or(now);
    now.format(&time::format_description::well_known::Rfc3339).unwrap_or_else(|_| now.unix_timestamp().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_streamed_write_leaves_the_target_untouched() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("trace.csv");
        std::fs::write(&path, "previous").unwrap();
        let err = write_atomic_with(&path, |file| {
            file.write_all(b"half a trace").unwrap();
            Err::<(), _>(Error::input("drive.csv", "line 9", "a number"))
        })
        .unwrap_err();
        assert_eq!(err.exit_code(), 2);
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "previous");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "temporary file left behind");
        // A killed run's half-written temporary file (a process that is gone) is removed by
        // the next write of the same name; another name's is left alone.
        let leftover = dir.path().join(format!(".trace.csv.tmp-{}-4000000001-aBcDeF", host_name()));
        let other = dir.path().join(format!(".other.csv.tmp-{}-4000000001-aBcDeF", host_name()));
        std::fs::write(&leftover, "half").unwrap();
        std::fs::write(&other, "half").unwrap();
        write_atomic(&path, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "new");
        assert!(!leftover.exists(), "stale temporary file kept");
        assert!(other.exists());
    }

    #[test]
    fn replace_swaps_whole_folders_and_follows_links() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out");
        for (round, content) in [b"one".as_slice(), b"two"].iter().enumerate() {
            let staged = temp_dir_beside(&target).unwrap().keep();
            std::fs::write(staged.join("f"), content).unwrap();
            replace_dir(&staged, &target).unwrap();
            assert_eq!(std::fs::read(target.join("f")).unwrap(), *content, "round {round}");
        }
        // The fallback too.
        let staged = temp_dir_beside(&target).unwrap().keep();
        std::fs::write(staged.join("f"), b"three").unwrap();
        replace_by_two_renames(&staged, &target).unwrap();
        assert_eq!(std::fs::read(target.join("f")).unwrap(), b"three");
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, vec![std::ffi::OsString::from("out")]);
        #[cfg(unix)]
        {
            std::fs::create_dir(dir.path().join("night-2")).unwrap();
            std::os::unix::fs::symlink("night-2", dir.path().join("last")).unwrap();
            let resolved = resolve_target(&dir.path().join("last")).unwrap();
            assert_eq!(resolved, dir.path().join("night-2"));
        }
    }

    #[test]
    fn stale_leftovers_are_removed_and_an_aside_folder_restored() {
        let dir = tempfile::tempdir().unwrap();
        // A dead process (pid beyond pid_max) of this host, an old-style name far in the past is
        // kept (not old enough), a live one (ourselves) is kept.
        let host = host_name();
        let dead_tmp = dir.path().join(format!(".r.tmp-{host}-4194999-abc"));
        let dead_old = dir.path().join(format!(".r.old-{host}-4194999-0"));
        let live_tmp = dir.path().join(format!(".r.tmp-{host}-{}-xyz", std::process::id()));
        let other = dir.path().join(".rx.tmp-zzz");
        for d in [&dead_tmp, &dead_old, &live_tmp, &other] {
            std::fs::create_dir(d).unwrap();
        }
        std::fs::write(dead_old.join("index.html"), b"previous").unwrap();
        clean_stale(dir.path(), "r");
        assert_eq!(std::fs::read(dir.path().join("r/index.html")).unwrap(), b"previous", "restored");
        assert!(!dead_tmp.exists() && !dead_old.exists());
        assert!(live_tmp.exists() && other.exists());
    }

    #[test]
    fn atomic_write_replaces_whole_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub/out.txt");
        write_atomic(&path, b"first").unwrap();
        write_atomic(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        let leftovers: Vec<_> = std::fs::read_dir(dir.path().join("sub")).unwrap().collect();
        assert_eq!(leftovers.len(), 1);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            assert_eq!(std::fs::metadata(&path).unwrap().permissions().mode() & 0o777, 0o644);
        }
    }
}
