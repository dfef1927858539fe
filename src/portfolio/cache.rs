//! Run keys, the portfolio's metadata file (`portfolio.json`) and the cache of a previous output.
//!
//! A run key is the SHA-256 of everything a run's numbers depend on: tool version, model and
//! step, the route file's content hash, the profile (name, or the profile file's hash), the
//! seed, the fully resolved scenario, the fully resolved vehicle and the mode. A run whose key
//! is found in the previous output's `results.parquet` is reused instead of recomputed. A route's
//! report is reused (hard-linked) when the keys of all its runs and the report version match.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::manifest::hex;
use super::results::{Row, Status, read_rows};
use crate::error::{Error, Result};
use crate::model::Mode;

/// Name of the metadata file in every portfolio output.
pub const META_FILE: &str = "portfolio.json";

/// The run key (hex SHA-256) of one run.
#[allow(clippy::too_many_arguments)]
pub fn run_key(
    step_s: f64,
    route_sha256: &str,
    profile_key: &str,
    seed: Option<u64>,
    scenario_key: &str,
    vehicle_key: &str,
    mode: Mode,
) -> String {
    let text = format!(
        "routes2report {}\nmodel avm\nstep_s {step_s:?}\nroute {route_sha256}\nprofile {profile_key}\nseed {seed:?}\nmode {mode}\n[scenario]\n{scenario_key}\n[vehicle]\n{vehicle_key}",
        env!("CARGO_PKG_VERSION")
    );
    hex(&Sha256::digest(text.as_bytes()))
}

/// The key of a route's report: the report version plus the keys of all its runs.
pub fn report_key(report_version: &str, run_keys: &[&str]) -> String {
    let mut hasher = Sha256::new();
    hasher.update(report_version.as_bytes());
    for key in run_keys {
        hasher.update(b"\n");
        hasher.update(key.as_bytes());
    }
    hex(&hasher.finalize())
}

/// One route in `portfolio.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RouteMeta {
    pub id: String,
    pub folder: String,
    /// The report page relative to the output folder, or empty.
    pub report: String,
    pub report_key: String,
    /// Why the report could not be rendered, or empty.
    pub report_error: String,
}

/// `portfolio.json`: what a later run, `merge` and the index need besides the rows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Meta {
    pub tool_version: String,
    pub manifest: String,
    pub manifest_sha256: String,
    /// `[i, n]` for a shard folder.
    pub shard: Option<[usize; 2]>,
    pub total_runs: usize,
    pub skipped: Vec<String>,
    pub change_threshold_pct: f64,
    pub routes: Vec<RouteMeta>,
    /// SHA-256 over everything the whole portfolio's numbers depend on (tool version, manifest,
    /// every route's content, vehicles, scenarios, profiles, step; see
    /// [`super::plan::Plan::input_identity`]): `merge` recomputes it from the manifest and refuses
    /// a shard whose identity differs (a stale shard). Empty in files of older versions.
    #[serde(default)]
    pub input_identity: String,
    /// For a shard folder: the manifest's path relative to this folder, so that `merge` can find
    /// it without `--manifest` when the layout is unchanged.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub manifest_from_output: Option<String>,
}

impl Meta {
    /// Reads `DIR/portfolio.json`.
    pub fn read(dir: &Path) -> Result<Meta> {
        let path = dir.join(META_FILE);
        let text = crate::input_file::read_input_text(&path)?;
        serde_json::from_str(&text).map_err(|err| {
            Error::input_file(
                &path,
                format!("line {}", err.line()),
                format!("a portfolio.json written by routes2report ({err})"),
            )
        })
    }

    pub fn to_json(&self) -> String {
        // Plain data always serialises.
        serde_json::to_string_pretty(self).expect("metadata serialises") + "\n"
    }
}

/// Results and reports of a previous output, by key.
#[derive(Debug, Default)]
pub struct Cache {
    /// The previous output folder.
    pub dir: PathBuf,
    rows: HashMap<String, Row>,
    reports: HashMap<String, RouteMeta>,
}

impl Cache {
    /// The cache of the previous output in `dir`; empty when there is none (or it is unreadable,
    /// which only costs a recomputation).
    pub fn load(dir: &Path) -> Cache {
        let mut cache = Cache { dir: dir.to_path_buf(), ..Cache::default() };
        let Ok(meta) = Meta::read(dir) else {
            return cache;
        };
        if meta.tool_version != env!("CARGO_PKG_VERSION") {
            return cache;
        }
        if let Ok(rows) = read_rows(&dir.join("results.parquet")) {
            for row in rows {
                if row.status() != Status::Failed && !row.run_key().is_empty() {
                    cache.rows.insert(row.run_key().to_string(), row);
                }
            }
        }
        for route in meta.routes {
            if route.report_error.is_empty() && !route.report.is_empty() {
                cache.reports.insert(route.folder.clone(), route);
            }
        }
        cache
    }

    pub fn row(&self, key: &str) -> Option<&Row> {
        if key.is_empty() { None } else { self.rows.get(key) }
    }

    /// The previous report of a route folder when its key matches.
    pub fn report(&self, folder: &str, key: &str) -> Option<&RouteMeta> {
        self.reports.get(folder).filter(|r| r.report_key == key)
    }
}

/// Deepest folder nesting [`link_tree`] follows (a report is two levels deep).
pub const MAX_LINK_DEPTH: usize = 8;

/// Recreates the tree `from` under `to` with hard links (copies where links fail, e.g. across
/// file systems). The source stays untouched. The source is untrusted (a previous output, a
/// shard folder): `from` itself and everything in it must be real folders and regular files:
/// a symbolic link, device, FIFO or socket anywhere is refused (an `InvalidData` error naming
/// it), nothing is followed out of the tree, and nesting stops at [`MAX_LINK_DEPTH`].
pub fn link_tree(from: &Path, to: &Path) -> std::io::Result<()> {
    let meta = std::fs::symlink_metadata(from)?;
    if !meta.file_type().is_dir() {
        return Err(refused(from, &meta));
    }
    link_tree_at(from, to, 0)
}

fn refused(path: &Path, meta: &std::fs::Metadata) -> std::io::Error {
    std::io::Error::new(
        std::io::ErrorKind::InvalidData,
        format!("{}: {} (only folders and regular files are taken)", path.display(), crate::input_file::file_kind(meta)),
    )
}

fn link_tree_at(from: &Path, to: &Path, depth: usize) -> std::io::Result<()> {
    if depth > MAX_LINK_DEPTH {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("{}: folders nested deeper than {MAX_LINK_DEPTH} levels", from.display()),
        ));
    }
    std::fs::create_dir_all(to)?;
    for entry in std::fs::read_dir(from)? {
        let entry = entry?;
        let source = entry.path();
        let target = to.join(entry.file_name());
        // Not following links: the entry's own type.
        let meta = std::fs::symlink_metadata(&source)?;
        let kind = meta.file_type();
        if kind.is_dir() {
            link_tree_at(&source, &target, depth + 1)?;
        } else if kind.is_file() {
            if std::fs::hard_link(&source, &target).is_err() {
                copy_regular(&source, &target)?;
            }
        } else {
            return Err(refused(&source, &meta));
        }
    }
    Ok(())
}

/// Copies a regular file, refusing anything else (checked on the opened file, so a swap of
/// the path for a link or device after the check is caught).
fn copy_regular(source: &Path, target: &Path) -> std::io::Result<()> {
    let mut file = std::fs::File::open(source)?;
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(refused(source, &meta));
    }
    let mut out = std::fs::File::create(target)?;
    std::io::copy(&mut file, &mut out)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(unix)]
    #[test]
    fn link_tree_takes_only_folders_and_regular_files() {
        let dir = tempfile::tempdir().unwrap();
        let from = dir.path().join("from");
        std::fs::create_dir_all(from.join("sub")).unwrap();
        std::fs::write(from.join("sub/index.html"), b"page").unwrap();
        link_tree(&from, &dir.path().join("to")).unwrap();
        assert_eq!(std::fs::read(dir.path().join("to/sub/index.html")).unwrap(), b"page");
        std::os::unix::fs::symlink("/etc", from.join("sub/etc")).unwrap();
        let err = link_tree(&from, &dir.path().join("to2")).unwrap_err();
        assert_eq!(err.kind(), std::io::ErrorKind::InvalidData);
        assert!(err.to_string().contains("a symbolic link"), "{err}");
        assert!(!dir.path().join("to2/sub/etc").exists());
        std::os::unix::fs::symlink("/etc", dir.path().join("linked")).unwrap();
        assert!(link_tree(&dir.path().join("linked"), &dir.path().join("to3")).is_err());
    }

    #[test]
    fn keys_change_with_every_input() {
        let base = run_key(0.1, "r", "p1", None, "s", "v", Mode::Ice);
        assert_eq!(base, run_key(0.1, "r", "p1", None, "s", "v", Mode::Ice));
        for other in [
            run_key(0.2, "r", "p1", None, "s", "v", Mode::Ice),
            run_key(0.1, "r2", "p1", None, "s", "v", Mode::Ice),
            run_key(0.1, "r", "p2", None, "s", "v", Mode::Ice),
            run_key(0.1, "r", "p1", Some(1), "s", "v", Mode::Ice),
            run_key(0.1, "r", "p1", None, "s2", "v", Mode::Ice),
            run_key(0.1, "r", "p1", None, "s", "v2", Mode::Ice),
            run_key(0.1, "r", "p1", None, "s", "v", Mode::Hybrid),
        ] {
            assert_ne!(base, other);
        }
        assert_ne!(report_key("1", &["a", "b"]), report_key("1", &["ab"]));
    }
}
